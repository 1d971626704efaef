"""The real-data MOT benchmark runner (ROS-free): detections -> ground plane -> appearance -> tracker -> scores.

One sequence in MOTChallenge layout (``img1/``, ``gt/gt.txt``, ``seqinfo.ini``) and a ground model
(geometry/cameras.py) give:

1. detections: a MOT-format file (the sequence's ``det/det.txt``, SORT's Faster R-CNN detections, ...) or our
   CenterNet detector run on the images (``detect_sequence``, cached as a MOT file);
2. ``min_score``: detections below it are dropped (one floor per detection source); ``score_scale`` maps the
   source's scores onto the 0..1 confidence the tracker's ``new_track_min_score`` is written in;
3. the foot point of each box (bottom centre) -> the ground plane through the camera model, with the
   covariance of a pixel noise ``pixel_sigma + pixel_sigma_rel * box height`` propagated through the
   projection's Jacobian (far people get larger covariance), z = 0 with ``sigma_z``;
4. an appearance embedding of the image crop (CnnEmbedder / HistogramEmbedder; none for motion only);
5. the C++ tracker with config/tracker.yaml's values (``tracking.config.tracker_config``), one DetectionBatch
   per frame at stamp = frame / fps, carrying the camera's view (``geometry.cameras.camera_view``) where the model
   has one;
6. output: what the tracker node publishes -- at every frame, the tracks the tracker reports Confirmed (the
   output rule of tracker.h: confirmed and updated within coast_after seconds), at their filtered (or, while
   coasting within coast_after, predicted) ground position, with the box of the detection each was last matched
   to (for the 2D IoU metrics). Nothing is smoothed, filled or joined afterwards;
7. scores: CLEAR MOT, IDF1 and HOTA in world coordinates (distance <= 1 m, as the 3D MOT 2015 benchmark) and
   the 2D IoU metrics (IoU >= 0.5), by ``evaluation.Evaluator``, the same code for every row.

Other trackers' MOT files (reference/sort, reference/deepsort, the peers of peers.py) are scored the same way:
the foot points of their boxes are mapped to the ground through the same camera model (``reference_world``).

Ground-truth rows for the world metrics: ``world_gt='all'`` keeps every row of gt.txt (the figures of issue 7,
e.g. SORT on PETS09-S2L1 MOTA 0.717, are measured so); ``'devkit'`` drops conf = 0 rows like the 2D devkit.
"""
import configparser
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from ..evaluation.evaluator import Evaluator, EvaluatorConfig, MotResult
from ..evaluation.mot_io import MotTable, mot_frames, read_mot
from ..geometry.cameras import GroundModel, foot_points, ground_positions, head_positions


SHORT_BOXES = ('head', 'drop')


@dataclass
class RunConfig:
    """How detections become tracks. ``tracker``: TrackerConfig values that replace config/tracker.yaml's (the tune's
    candidates; empty: the yaml's, which is what the node runs)."""
    min_score: float = 0.0
    score_scale: float = 1.0         # tracker score = min(1, detection score * score_scale)
    pixel_sigma: float = 2.0         # px, foot-point noise
    pixel_sigma_rel: float = 0.02    # extra px per px of box height
    sigma_z: float = 0.1             # m, std of the (fixed) height
    appearance: bool = True          # use the embeddings (False: motion only)
    views: bool = True               # pass the camera's view with every batch (where the model has one)
    # (min, max) m: the implied person height (cameras.implied_heights) of a plausible box; a taller one
    # is dropped, a shorter one is handled by short_boxes; None = off; detections without an implied height
    # (no 3D model, box cut by the image edge) are kept as they are
    height_range: Optional[Tuple[float, float]] = None
    # a box too short for a person: 'head' -- its feet are hidden or cut off, so its position comes from its
    # top edge at person_height (cameras.head_positions) where that ray reaches it, else it stays as it
    # is; 'drop' -- discarded
    short_boxes: str = 'head'
    person_height: float = 1.7        # m, prior of a person's height for the head lift
    person_height_sigma: float = 0.1  # m, its std (adults of both sexes)
    tracker: Dict[str, object] = field(default_factory=dict)

    def __post_init__(self):
        if self.short_boxes not in SHORT_BOXES:
            raise ValueError(f'short_boxes: got {self.short_boxes!r}, allowed: {", ".join(SHORT_BOXES)}')
        if not float(self.score_scale) > 0.0:
            raise ValueError(f'score_scale: expected > 0, got {self.score_scale!r}')
        if not (self.person_height > 0 and self.person_height_sigma > 0):
            raise ValueError(f'person_height, person_height_sigma: expected > 0, got {self.person_height}, '
                             f'{self.person_height_sigma}')
        if self.height_range is not None:
            lo, hi = (float(v) for v in self.height_range)
            if not 0.0 <= lo < hi:
                raise ValueError(f'height_range: expected [min, max] with 0 <= min < max (m), got '
                                 f'{list(self.height_range)}')
            self.height_range = (lo, hi)


@dataclass
class Sequence:
    name: str
    path: Path
    fps: float
    length: int
    width: int
    height: int
    image_ext: str = '.jpg'
    synthetic: bool = False   # made by benchmark.synthetic: no images, path is its trajectories' folder
    view: Optional[object] = None   # tracking.CameraView of its camera model (cameras.camera_view), if any

    @classmethod
    def load(cls, path) -> 'Sequence':
        path = Path(path)
        ini = path / 'seqinfo.ini'
        if not ini.is_file():
            raise FileNotFoundError(f'{path}: no seqinfo.ini (expected a MOTChallenge sequence folder)')
        cp = configparser.ConfigParser()
        cp.read(ini)
        s = cp['Sequence']
        return cls(s.get('name', path.name).strip(), path, float(s['frameRate']), int(s['seqLength']),
                   int(s.get('imWidth', 0)), int(s.get('imHeight', 0)), s.get('imExt', '.jpg').strip())

    @property
    def gt_path(self) -> Path:
        return self.path / 'gt' / 'gt.txt'

    @property
    def det_path(self) -> Path:
        return self.path / 'det' / 'det.txt'

    def image_path(self, frame: int) -> Path:
        return self.path / 'img1' / f'{int(frame):06d}{self.image_ext}'

    def frames(self) -> List[int]:
        """Frame numbers with an image (all of 1..length when there are no images)."""
        img = self.path / 'img1'
        if img.is_dir():
            found = sorted(int(p.stem) for p in img.glob(f'*{self.image_ext}') if p.stem.isdigit())
            if found:
                return found
        return list(range(1, self.length + 1))


@dataclass
class FrameDetections:
    frame: int
    boxes: np.ndarray        # (N, 4) x, y, w, h
    scores: np.ndarray       # (N,)
    positions: np.ndarray    # (N, 3) m
    covariances: np.ndarray  # (N, 3, 3)
    embeddings: Optional[np.ndarray] = None   # (N, D)
    heights: Optional[np.ndarray] = None      # (N,) m, implied person height (NaN: unknown)
    head_positions: Optional[np.ndarray] = None     # (N, 3) m, from the box top (head_positions; NaN: none)
    head_covariances: Optional[np.ndarray] = None   # (N, 3, 3)

    def select(self, keep: np.ndarray) -> 'FrameDetections':
        def pick(a):
            return None if a is None else a[keep]
        return FrameDetections(self.frame, self.boxes[keep], self.scores[keep], self.positions[keep],
                               self.covariances[keep], pick(self.embeddings), pick(self.heights),
                               pick(self.head_positions), pick(self.head_covariances))


EDGE_MARGIN = 2.0   # px: a box this close to the image's top or bottom edge is cut; its implied height unknown


def gate_heights(frames: List[FrameDetections], height_range: Optional[Tuple[float, float]],
                 short_boxes: str = 'head') -> List[FrameDetections]:
    """The frames with the implied-height gate applied: a detection whose implied height (m) is known and
    above ``height_range`` is dropped (nobody is that tall: a false detection, or a box over two people); one
    below it -- ``short_boxes='head'``: its feet are hidden or cut off, so it takes its head-lifted position
    (``head_positions``) where it has one, and is left as it is where its top ray cannot reach a person's
    height (a child, someone sitting, or a camera model off near its horizon: no better answer); ``'drop'``:
    dropped. Unknown heights (NaN) are kept as they are. None: the frames unchanged."""
    if height_range is None:
        return frames
    if short_boxes not in SHORT_BOXES:
        raise ValueError(f'short_boxes: got {short_boxes!r}, allowed: {", ".join(SHORT_BOXES)}')
    lo, hi = height_range
    out = []
    for fd in frames:
        if fd.heights is None:
            out.append(fd)
            continue
        with np.errstate(invalid='ignore'):
            tall, short = fd.heights > hi, fd.heights < lo
        if short_boxes == 'drop':
            out.append(fd.select(~(tall | short)))
            continue
        if short.any() and fd.head_positions is not None:
            relift = short & np.isfinite(fd.head_positions).all(axis=1)
            pos, cov = fd.positions.copy(), fd.covariances.copy()
            pos[relift], cov[relift] = fd.head_positions[relift], fd.head_covariances[relift]
            fd = replace(fd, positions=pos, covariances=cov)
        out.append(fd.select(~tall))
    return out


def height_cues(model: GroundModel, config: RunConfig) -> Optional[Callable]:
    """For prepare_detections: boxes -> (implied heights (N,), head-lifted positions (N, 3), their covariances
    (N, 3, 3)) through ``model`` with ``config``'s height prior and pixel noise; None for a model without 3D."""
    if not model.has_heights:
        return None

    def cues(boxes):
        pos, cov, valid = head_positions(model, boxes, config.person_height, config.person_height_sigma,
                                         config.pixel_sigma, config.pixel_sigma_rel, config.sigma_z)
        pos[~valid] = np.nan
        return model.implied_heights(boxes), pos, cov
    return cues


def _load_rgb(path: Path) -> Optional[np.ndarray]:
    if not path.is_file():      # no image (a sequence without img1/): no crop, and no OpenCV warning
        return None
    import cv2
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    return None if img is None else np.ascontiguousarray(img[:, :, ::-1])


def prepare_detections(seq: Sequence, dets: MotTable, lift: Callable, min_score: float,
                       embedder=None, frames: Optional[List[int]] = None,
                       cues: Optional[Callable] = None) -> List[FrameDetections]:
    """Per frame: the detections >= min_score with a ground position (``lift(boxes) -> pos, cov, valid``)
    and, with an embedder, the embedding of each crop (frames without an image get none); with ``cues``
    (``height_cues``), each box's implied person height -- NaN for a box within EDGE_MARGIN of the image's top
    or bottom edge (cut: its height says nothing) -- and its head-lifted position."""
    from ..detection.crops import crop
    frames = frames if frames is not None else seq.frames()
    keep = dets.conf >= min_score
    table = dets.select(keep)
    by_frame: Dict[int, np.ndarray] = {}
    fr = table.frame.astype(int)
    for i, f in enumerate(fr):
        by_frame.setdefault(int(f), []).append(i)
    out = []
    for f in frames:
        idx = np.asarray(by_frame.get(int(f), []), int)
        boxes = table.boxes[idx].reshape(-1, 4)
        pos, cov, valid = lift(boxes)
        boxes, pos, cov = boxes[valid], pos[valid], cov[valid]
        scores = table.conf[idx][valid]
        hts = hpos = hcov = None
        if cues is not None:
            hts, hpos, hcov = cues(boxes)
            hts = np.asarray(hts, float).reshape(len(boxes))
            if seq.height > 0:
                hts[(boxes[:, 1] < EDGE_MARGIN) | (boxes[:, 1] + boxes[:, 3] > seq.height - EDGE_MARGIN)] = np.nan
        emb = None
        if embedder is not None and len(boxes):
            img = _load_rgb(seq.image_path(f))
            if img is not None:
                xyxy = np.concatenate([boxes[:, :2], boxes[:, :2] + boxes[:, 2:]], axis=1)
                cs = [crop(img, b, (64, 128)) for b in xyxy]
                ok = np.array([c is not None for c in cs])
                boxes, pos, cov, scores = boxes[ok], pos[ok], cov[ok], scores[ok]
                if hts is not None:
                    hts, hpos, hcov = hts[ok], hpos[ok], hcov[ok]
                emb = embedder.embed([c for c in cs if c is not None]) if ok.any() else None
        out.append(FrameDetections(int(f), boxes, scores, pos, cov, emb, hts, hpos, hcov))
    return out


def ground_lift(model: GroundModel, config: RunConfig) -> Callable:
    return lambda boxes: ground_positions(model, boxes, config.pixel_sigma, config.pixel_sigma_rel,
                                          0.0, config.sigma_z)


@dataclass
class TrackOutput:
    table: MotTable                 # frame, id, box, world x, y (layout mot15)
    tracker_seconds: float          # wall time inside Tracker.update
    frames: int
    # (frame, detection index, track id) of every detection matched or turned into a track (record=True)
    record: Optional[List[Tuple[int, int, int]]] = None


def benchmark_tracker_config(config: RunConfig):
    """The TrackerConfig of a benchmark run: config/tracker.yaml with ``config.tracker`` on top; one camera, so no
    reorder wait and no multi-camera duplicate rule."""
    from ..tracking.config import tracker_config
    return tracker_config(config.tracker, reorder_latency=0.0, duplicate_time_window=0.0)


def run_tracker(frames: List[FrameDetections], fps: float, config: RunConfig, record: bool = False,
                view=None) -> TrackOutput:
    """Feed the prepared detections to the C++ tracker, one batch per frame at stamp = frame / fps (with the
    camera's ``view``, a tracking.CameraView, when given and ``config.views``), and write what the node would
    publish: every track reported Confirmed at that frame. ``record``: also return the track each detection
    went to (for oracle.loss_breakdown)."""
    from ..tracking import AssociationOutcome, Detection, DetectionBatch, Tracker
    tracker = Tracker(benchmark_tracker_config(config))
    view = view if config.views else None
    rows: List[Tuple[int, int, np.ndarray, np.ndarray]] = []
    spent = 0.0
    fates: List[Tuple[int, int, int]] = []
    last_box: Dict[int, np.ndarray] = {}
    matched_outcomes = (AssociationOutcome.MATCHED, AssociationOutcome.NEW_TRACK)
    scale = float(config.score_scale)
    for fd in frames:
        dets = []
        for i in range(len(fd.boxes)):
            emb = fd.embeddings[i].tolist() if (config.appearance and fd.embeddings is not None) else []
            dets.append(Detection(fd.positions[i].tolist(), covariance=fd.covariances[i], embedding=emb, index=i,
                                  score=float(min(1.0, max(0.0, fd.scores[i] * scale)))))
        t0 = time.perf_counter()
        result = tracker.update(DetectionBatch(fd.frame / fps, 'camera', 'det', dets, view))
        states = tracker.tracks(confirmed_only=True)
        spent += time.perf_counter() - t0
        box_of = {o.track_id: o.index for o in result.detections if o.outcome in matched_outcomes}
        fates.extend((fd.frame, int(i), int(t)) for t, i in box_of.items())
        for tid, i in box_of.items():
            last_box[tid] = fd.boxes[i]
        for s in states:
            if s.id in last_box:
                rows.append((fd.frame, int(s.id), last_box[s.id].copy(), np.array(s.position[:2], float)))
    return TrackOutput(rows_to_table(rows), spent, len(frames), fates if record else None)


def rows_to_table(rows) -> MotTable:
    rows = sorted(rows, key=lambda r: (r[0], r[1]))
    k = len(rows)
    frame = np.array([r[0] for r in rows], float)
    ids = np.array([r[1] for r in rows], np.int64)
    boxes = np.array([r[2] for r in rows], float).reshape(k, 4)
    world = np.array([r[3] for r in rows], float).reshape(k, 2)
    return MotTable(frame, ids, boxes, world, np.ones(k), None, 'mot15')


def _write_lines(table: MotTable, path, line) -> None:
    """One text line per row of the table, line(i) without its newline (the folder is made)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'w') as f:
        f.writelines(line(i) + '\n' for i in range(len(table)))


def write_mot(table: MotTable, path) -> None:
    """MOT15 layout: frame, id, x, y, w, h, 1, wx, wy, -1 (world columns in metres)."""
    def line(i):
        x, y, w, h = table.boxes[i]
        wx, wy = (table.world[i] if np.isfinite(table.world[i]).all() else (-1, -1))
        return (f'{int(table.frame[i])},{int(table.ids[i])},{x:.2f},{y:.2f},{w:.2f},{h:.2f},1,'
                f'{wx:.4f},{wy:.4f},-1')
    _write_lines(table, path, line)


def table_from_detections(frames: List[int], dets_per_frame) -> MotTable:
    """MOT det table from per-frame lists of (x1, y1, x2, y2, score)."""
    rows = [(f, -1, np.array([d[0], d[1], d[2] - d[0], d[3] - d[1]]), d[4]) for f, ds in zip(frames, dets_per_frame)
            for d in ds]
    k = len(rows)
    return MotTable(np.array([r[0] for r in rows], float), np.full(k, -1, np.int64),
                    np.array([r[2] for r in rows], float).reshape(k, 4), np.full((k, 2), np.nan),
                    np.array([r[3] for r in rows], float), None, 'mot15')


def write_det(table: MotTable, path) -> None:
    """MOT det layout: frame, -1, x, y, w, h, score, -1, -1, -1."""
    def line(i):
        x, y, w, h = table.boxes[i]
        return f'{int(table.frame[i])},-1,{x:.2f},{y:.2f},{w:.2f},{h:.2f},{table.conf[i]:.5f},-1,-1,-1'
    _write_lines(table, path, line)


def detect_sequence(seq: Sequence, weights: str, input_size: int = 384, score_threshold: float = 0.05,
                    model: str = 'mobilenetv2', num_threads: int = 1,
                    flip_test: bool = False) -> Tuple[MotTable, float]:
    """Our CenterNet person detector on every image of the sequence -> (MOT det table, seconds spent)."""
    from ..detection.centernet import CenterNetConfig, CenterNetDetector
    det = CenterNetDetector(CenterNetConfig(model=model, weights=weights, input_size=input_size,
                                            score_threshold=score_threshold, num_threads=num_threads,
                                            max_detections=100, flip_test=flip_test))
    frames, per_frame = [], []
    t0 = time.perf_counter()
    for f in seq.frames():
        img = _load_rgb(seq.image_path(f))
        if img is None:
            continue
        (ds,) = det.detect([img])
        frames.append(f)
        per_frame.append([(*d.box, d.score) for d in ds if d.label == 'person' or len(det.class_names) == 1])
    return table_from_detections(frames, per_frame), time.perf_counter() - t0


# ------------------------------------------------------------------------------------------------------
# Scoring
# ------------------------------------------------------------------------------------------------------
def tracking_area(value) -> Optional[Tuple[float, float, float, float]]:
    """A sequence's ``tracking_area`` config value, checked: None, or [x_min, x_max, y_min, y_max] in metres
    (world frame) with min < max."""
    if value is None:
        return None
    try:
        area = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f'tracking_area: got {value!r}, expected [x_min, x_max, y_min, y_max] in m') from None
    if len(area) != 4 or not all(np.isfinite(area)) or not (area[0] < area[1] and area[2] < area[3]):
        raise ValueError(f'tracking_area: got {value!r}, expected [x_min, x_max, y_min, y_max] in m with '
                         'min < max')
    return area


def in_area(table: MotTable, area: Tuple[float, float, float, float]) -> MotTable:
    """The rows whose ground position lies in ``area`` ([x_min, x_max, y_min, y_max], m, bounds included): the
    cut the PETS 2009 3D evaluations apply to ground truth and tracks alike (motutils' cutGTToTrackingArea /
    cutStateToTrackingArea). Rows without a ground position are dropped."""
    x, y = table.world[:, 0], table.world[:, 1]
    with np.errstate(invalid='ignore'):
        keep = (x >= area[0]) & (x <= area[1]) & (y >= area[2]) & (y <= area[3])
    return table.select(keep)


def score_world(gt: MotTable, hyp: MotTable, max_distance: float = 1.0, world_gt: str = 'all',
                area: Optional[Tuple[float, float, float, float]] = None) -> MotResult:
    """CLEAR MOT / IDF1 / HOTA on the ground plane (hyp.world, gt.world), matching within max_distance m.
    ``area``: ground truth and tracks are both cut to it first (in_area)."""
    if world_gt not in ('all', 'devkit'):
        raise ValueError(f"world_gt: got {world_gt!r}, allowed: all, devkit")
    if area is not None:
        gt, hyp = in_area(gt, area), in_area(hyp, area)
    ev = Evaluator(EvaluatorConfig(matching='distance', max_distance=max_distance))
    for frame, gi, gd, hi, hd in mot_frames(gt, hyp, world=True, preprocess=world_gt == 'devkit'):
        okg = np.isfinite(gd).all(axis=1)
        okh = np.isfinite(hd).all(axis=1)
        ev.update(frame, gi[okg].tolist(), gd[okg], hi[okh].tolist(), hd[okh])
    return ev.result()


def score_iou(gt: MotTable, hyp: MotTable, min_iou: float = 0.5) -> MotResult:
    """The 2D MOTChallenge metrics on the boxes (devkit preprocessing)."""
    ev = Evaluator(EvaluatorConfig(matching='iou', min_iou=min_iou))
    for frame, gi, gd, hi, hd in mot_frames(gt, hyp, world=False):
        ev.update(frame, gi.tolist(), gd, hi.tolist(), hd)
    return ev.result()


def reference_world(hyp: MotTable, model: GroundModel) -> MotTable:
    """Another tracker's output with its boxes' foot points mapped to the ground through `model`."""
    out = MotTable(hyp.frame, hyp.ids, hyp.boxes, model.image_to_ground(foot_points(hyp.boxes)), hyp.conf,
                   hyp.classes, hyp.layout)
    return out


__all__ = ['RunConfig', 'Sequence', 'FrameDetections', 'prepare_detections', 'ground_lift', 'benchmark_tracker_config',
           'run_tracker', 'write_mot', 'write_det', 'detect_sequence', 'score_world', 'score_iou', 'reference_world',
           'read_mot', 'TrackOutput', 'table_from_detections']
