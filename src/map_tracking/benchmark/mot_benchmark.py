"""The offline MOT benchmark runner (ROS-free): detections -> ground plane -> appearance -> tracker -> scores.

One sequence in MOTChallenge layout (``img1/``, ``gt/gt.txt``, ``seqinfo.ini``) and a ground model
(ground_plane.py) give:

1. detections: a MOT-format file (the sequence's ``det/det.txt``, SORT's Faster R-CNN detections, ...) or our
   CenterNet detector run on the images (``detect_sequence``, cached as a MOT file);
2. ``min_score``: detections below it are dropped (one threshold per detection source, chosen on train data);
3. the foot point of each box (bottom centre) -> the ground plane through the camera model, with the
   covariance of a pixel noise ``pixel_sigma + pixel_sigma_rel * box height`` propagated through the
   projection's Jacobian (far people get larger covariance), z = 0 with ``sigma_z``;
4. an appearance embedding of the image crop (CnnEmbedder / HistogramEmbedder; none for motion only);
5. the C++ tracker, one DetectionBatch per frame at stamp = frame / fps;
6. output: every confirmed track updated in the frame, with its filtered ground position and the box of the
   detection it was matched to (for the 2D IoU metrics); ``backfill_tentative`` also writes the frames of a
   track before it was confirmed (offline only: the track is known to be real once confirmed);
   ``interpolate_max_gap`` (s) fills short gaps of a track linearly (offline only; 0 = off);
   ``coast_output`` (s; online) also outputs a confirmed track missed for at most that long, at its predicted
   position with its last box (0 = off); ``stitch_max_gap`` (s; offline) joins a track that ends to one that
   starts within that time, near its extrapolation and with a similar mean embedding (``stitch``; 0 = off),
   and with ``stitch_max_overlap`` (s) also one that started shortly before it ended, near it meanwhile;
   before it, ``cleave_max_cosine`` (offline) cuts a track where its appearance changes (``cleave``; 0 = off);
   after it, ``dedup_distance`` (offline) relabels a short track that duplicates a longer one as it (``dedup``);
7. scores: CLEAR MOT, IDF1 and HOTA in world coordinates (distance <= 1 m, as the 3D MOT 2015 benchmark) and
   the 2D IoU metrics (IoU >= 0.5), by ``evaluation.Evaluator``, the same code for every row.

Other trackers' MOT files (reference/sort, reference/deepsort) are scored the same way: the foot points of
their boxes are mapped to the ground through the same camera model (``reference_world``).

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
from .ground_plane import GroundModel, foot_points, ground_positions, head_positions


SHORT_BOXES = ('head', 'drop')


@dataclass
class RunConfig:
    """How detections become tracks. ``tracker``: TrackerConfig keywords (config/tracker.yaml)."""
    min_score: float = 0.0
    pixel_sigma: float = 2.0         # px, foot-point noise
    pixel_sigma_rel: float = 0.02    # extra px per px of box height
    sigma_z: float = 0.1             # m, std of the (fixed) height
    appearance: bool = True          # use the embeddings (False: motion only)
    backfill_tentative: bool = True
    interpolate_max_gap: float = 0.0  # s; 0: off
    coast_output: float = 0.0        # s; a confirmed track missed for at most this long is output predicted
    stitch_max_gap: float = 0.0      # s; offline: join a track that ends to one that starts within it (0: off)
    stitch_max_distance: float = 1.5  # m, between their constant-velocity extrapolations to the gap's middle
    stitch_max_cosine: float = 0.3   # appearance: cosine distance of their mean embeddings (with appearance)
    # s; offline: stitching also joins a track to one that started at most this long before it ended -- two
    # tracks of one person that coexist briefly at a hand-over (a duplicate box fed the second); 0: off
    stitch_max_overlap: float = 0.0
    stitch_overlap_distance: float = 1.0  # m, their mean distance over the frames they share
    # m; offline, after stitching: a lone track that lies within a gap of a stitched track (give or take
    # stitch_absorb_slack s at either end) and near the straight path across that gap is relabelled as that
    # track (mot_benchmark.absorb); 0: off
    stitch_absorb_distance: float = 0.0
    stitch_absorb_slack: float = 0.0  # s
    smooth: bool = False             # offline: each track's positions from a constant-velocity RTS smoother
    # m/s^2, the smoother's process noise (protocol 15); None: the tracker's accel_noise_xy. Why a key of its
    # own: the tracker's value sets how far its gates reach for a person who turns (a miss there breaks a
    # track), the smoother's only how closely the output follows the detections
    smooth_accel_noise: Optional[float] = None
    # offline, before stitching: a track is cut where the mean embeddings of its cleave_window detections before
    # and after a point differ by more than this cosine distance -- one track that went from one person to
    # another (stitching may then join each piece to its person's other pieces); 0: off
    cleave_max_cosine: float = 0.0
    cleave_window: int = 5
    # m; offline, after stitching: a track that lies within a longer one's life (give or take dedup_slack s),
    # near its path (mean distance) and with a similar mean embedding (dedup_max_cosine) is a duplicate of
    # it and is relabelled as it (mot_benchmark.dedup; with appearance only); 0: off
    dedup_distance: float = 0.0
    dedup_slack: float = 0.5          # s
    dedup_max_cosine: float = 0.1
    # offline, after stitching and deduplication: an output track fed by fewer than this many detections is
    # dropped (mot_benchmark.drop_short_tracks) -- the offline counterpart of confirmation, judged on the whole
    # life of the track instead of its first frames; 0: off
    min_track_detections: int = 0
    # (min, max) m: the implied person height (ground_plane.implied_heights) of a plausible box; a taller one
    # is dropped, a shorter one is handled by short_boxes; None = off; detections without an implied height
    # (no 3D model, box cut by the image edge) are kept as they are
    height_range: Optional[Tuple[float, float]] = None
    # a box too short for a person: 'head' -- its feet are hidden or cut off, so its position comes from its
    # top edge at person_height (ground_plane.head_positions) where that ray reaches it, else it stays as it
    # is; 'drop' -- discarded
    short_boxes: str = 'head'
    person_height: float = 1.7        # m, prior of a person's height for the head lift
    person_height_sigma: float = 0.1  # m, its std (adults of both sexes)
    tracker: Dict[str, float] = field(default_factory=dict)

    def __post_init__(self):
        if self.short_boxes not in SHORT_BOXES:
            raise ValueError(f'short_boxes: got {self.short_boxes!r}, allowed: {", ".join(SHORT_BOXES)}')
        if not (self.stitch_max_overlap >= 0.0 and self.stitch_overlap_distance > 0.0):
            raise ValueError(f'stitch_max_overlap, stitch_overlap_distance: expected >= 0 and > 0, got '
                             f'{self.stitch_max_overlap}, {self.stitch_overlap_distance}')
        if not (self.stitch_absorb_distance >= 0.0 and self.stitch_absorb_slack >= 0.0):
            raise ValueError(f'stitch_absorb_distance, stitch_absorb_slack: expected >= 0, got '
                             f'{self.stitch_absorb_distance}, {self.stitch_absorb_slack}')
        if not (0.0 <= self.cleave_max_cosine <= 2.0 and self.cleave_window >= 1):
            raise ValueError(f'cleave_max_cosine, cleave_window: expected 0..2 and >= 1, got '
                             f'{self.cleave_max_cosine}, {self.cleave_window}')
        if not (self.dedup_distance >= 0.0 and self.dedup_slack >= 0.0 and 0.0 <= self.dedup_max_cosine <= 2.0):
            raise ValueError(f'dedup_distance, dedup_slack, dedup_max_cosine: expected >= 0, >= 0 and 0..2, got '
                             f'{self.dedup_distance}, {self.dedup_slack}, {self.dedup_max_cosine}')
        if self.smooth_accel_noise is not None and not float(self.smooth_accel_noise) > 0.0:
            raise ValueError(f'smooth_accel_noise: expected > 0 (m/s^2) or None, got {self.smooth_accel_noise!r}')
        if not (isinstance(self.min_track_detections, (int, np.integer)) and self.min_track_detections >= 0):
            raise ValueError(f'min_track_detections: expected an integer >= 0, got {self.min_track_detections!r}')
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


def online_config(config: RunConfig) -> RunConfig:
    """What a live node would publish: the same tracker without the offline steps (no backfill of tentative
    frames, no cleaving, no stitching, no deduplication, no dropping of short tracks, no smoothing, no
    interpolation); coasting output is online and stays."""
    return replace(config, backfill_tentative=False, stitch_max_gap=0.0, smooth=False, interpolate_max_gap=0.0,
                   cleave_max_cosine=0.0, dedup_distance=0.0, min_track_detections=0)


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


def run_tracker(frames: List[FrameDetections], fps: float, config: RunConfig, record: bool = False
                ) -> TrackOutput:
    """Feed the prepared detections to the C++ tracker; one batch per frame at stamp = frame / fps.
    ``record``: also return the track each detection went to (for oracle.loss_breakdown)."""
    from ..tracking import AssociationOutcome, Detection, DetectionBatch, Tracker, TrackerConfig
    kwargs = dict(config.tracker)
    kwargs.setdefault('reorder_latency', 0.0)
    kwargs['duplicate_time_window'] = 0.0   # one camera: no multi-camera duplicate rule
    tracker = Tracker(TrackerConfig(**kwargs))
    rows: List[Tuple[int, int, np.ndarray, np.ndarray]] = []
    pending: Dict[int, list] = {}
    confirmed: set = set()
    spent = 0.0
    fates: List[Tuple[int, int, int]] = []
    last_box: Dict[int, np.ndarray] = {}
    matched_outcomes = (AssociationOutcome.MATCHED, AssociationOutcome.NEW_TRACK)
    for fd in frames:
        dets = []
        for i in range(len(fd.boxes)):
            emb = fd.embeddings[i].tolist() if (config.appearance and fd.embeddings is not None) else []
            dets.append(Detection(fd.positions[i].tolist(), covariance=fd.covariances[i], embedding=emb, index=i,
                                  score=float(fd.scores[i])))
        t0 = time.perf_counter()
        result = tracker.update(DetectionBatch(fd.frame / fps, 'camera', 'det', dets))
        states = tracker.tracks()
        spent += time.perf_counter() - t0
        box_of = {o.track_id: o.index for o in result.detections if o.outcome in matched_outcomes}
        fates.extend((fd.frame, int(i), int(t)) for t, i in box_of.items())
        for s in states:
            if s.id not in box_of or s.time_since_update > 1e-9:
                if (config.coast_output > 0 and s.confirmed and s.id in last_box
                        and 1e-9 < s.time_since_update <= config.coast_output + 1e-6):
                    rows.append((fd.frame, int(s.id), last_box[s.id].copy(), np.array(s.position[:2], float)))
                continue
            last_box[s.id] = fd.boxes[box_of[s.id]]
            rec = (fd.frame, int(s.id), fd.boxes[box_of[s.id]].copy(), np.array(s.position[:2], float))
            if s.confirmed:
                if s.id not in confirmed:
                    confirmed.add(s.id)
                    if config.backfill_tentative:
                        rows.extend(pending.pop(s.id, []))
                rows.append(rec)
            else:
                pending.setdefault(s.id, []).append(rec)
        for d in result.deleted_track_ids:
            pending.pop(d, None)
            last_box.pop(d, None)
    if config.cleave_max_cosine > 0 and config.appearance:
        rows, fates = cleave(rows, fates, frames, config.cleave_max_cosine, config.cleave_window)
    if config.stitch_max_gap > 0:
        rows, root = stitch(rows, fps, config.stitch_max_gap, config.stitch_max_distance,
                            config.stitch_max_cosine if config.appearance else None,
                            _track_embeddings(frames, fates) if config.appearance else {},
                            config.stitch_max_overlap, config.stitch_overlap_distance)
        if config.stitch_absorb_distance > 0:
            rows, root = absorb(rows, root, fps, config.stitch_absorb_distance, config.stitch_absorb_slack)
        fates = [(f, j, root.get(t, t)) for f, j, t in fates]
    if config.dedup_distance > 0 and config.appearance:
        rows, fates = dedup(rows, fates, frames, fps, config.dedup_distance, config.dedup_slack,
                            config.dedup_max_cosine)
    if config.min_track_detections > 0:
        rows = drop_short_tracks(rows, fates, config.min_track_detections)
    if config.smooth:
        rows = smooth_tracks(rows, fates, frames, fps, smoother_accel_noise(config))
    if config.interpolate_max_gap > 0:
        rows = interpolate(rows, int(round(config.interpolate_max_gap * fps)), [fd.frame for fd in frames])
    return TrackOutput(rows_to_table(rows), spent, len(frames), fates if record else None)



def smoother_accel_noise(config: RunConfig) -> float:
    """The smoother's process noise (m/s^2): smooth_accel_noise, else the tracker's accel_noise_xy."""
    if config.smooth_accel_noise is not None:
        return float(config.smooth_accel_noise)
    if 'accel_noise_xy' in config.tracker:
        return float(config.tracker['accel_noise_xy'])
    from ..tracking import TrackerConfig
    return float(TrackerConfig().accel_noise_xy)


def rts_smooth(times: np.ndarray, z: np.ndarray, r: np.ndarray, accel_noise: float,
               initial_speed_sigma: float = 2.0) -> np.ndarray:
    """Rauch-Tung-Striebel smoothing of 2D positions ``z`` (N, 2) with covariances ``r`` (N, 2, 2) at
    ``times`` (N,, increasing, s) under the constant-velocity model with white acceleration noise
    ``accel_noise`` (m/s^2 per axis, the tracker's ``accel_noise_xy``). Returns the smoothed positions (N, 2).
    Why: the filtered position at a frame uses only the past, so it lags at turns and carries each
    detection's foot-point noise; offline, the future detections are known too."""
    n = len(times)
    x = np.zeros((n, 4))
    p = np.zeros((n, 4, 4))
    xp = np.zeros((n, 4))
    pp = np.zeros((n, 4, 4))
    fs = np.zeros((n, 4, 4))
    h = np.hstack([np.eye(2), np.zeros((2, 2))])
    q2 = accel_noise ** 2
    for k in range(n):
        if k == 0:
            xp[0] = np.r_[z[0], 0.0, 0.0]
            pp[0] = np.diag([1e6, 1e6, initial_speed_sigma ** 2, initial_speed_sigma ** 2])
            f = np.eye(4)
        else:
            dt = float(times[k] - times[k - 1])
            f = np.eye(4)
            f[0, 2] = f[1, 3] = dt
            qa = np.array([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt ** 2]]) * q2
            qm = np.zeros((4, 4))
            qm[np.ix_([0, 2], [0, 2])] = qa
            qm[np.ix_([1, 3], [1, 3])] = qa
            xp[k] = f @ x[k - 1]
            pp[k] = f @ p[k - 1] @ f.T + qm
        fs[k] = f
        s = h @ pp[k] @ h.T + r[k]
        gain = pp[k] @ h.T @ np.linalg.inv(s)
        x[k] = xp[k] + gain @ (z[k] - h @ xp[k])
        p[k] = (np.eye(4) - gain @ h) @ pp[k]
    xs = x.copy()
    ps = p.copy()
    for k in range(n - 2, -1, -1):
        c = p[k] @ fs[k + 1].T @ np.linalg.inv(pp[k + 1])
        xs[k] = x[k] + c @ (xs[k + 1] - xp[k + 1])
        ps[k] = p[k] + c @ (ps[k + 1] - pp[k + 1]) @ c.T
    return xs[:, :2]


def smooth_tracks(rows, fates, frames: List[FrameDetections], fps: float, accel_noise: float):
    """Offline: replace the position of each output row by the RTS-smoothed position of its track
    (``rts_smooth`` over the ground positions and covariances of the detections the track was matched to,
    ``fates``). Rows without a detection of their own (coasted) keep theirs."""
    by_frame = {fd.frame: fd for fd in frames}
    meas: Dict[int, list] = {}
    for f, j, tid in fates:
        meas.setdefault(tid, []).append((f, j))
    smoothed: Dict[Tuple[int, int], np.ndarray] = {}
    for tid, ms in meas.items():
        ms = sorted(set(ms))
        t = np.array([f / fps for f, _ in ms])
        z = np.array([by_frame[f].positions[j][:2] for f, j in ms], float)
        r = np.array([by_frame[f].covariances[j][:2, :2] for f, j in ms], float)
        for (f, _), pos in zip(ms, rts_smooth(t, z, r, accel_noise)):
            smoothed[(tid, f)] = pos
    return [(r[0], r[1], r[2], smoothed.get((r[1], r[0]), r[3])) for r in rows]


def _unit(v) -> np.ndarray:
    """v / |v| (a zero vector as it is)."""
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _track_embeddings(frames: List[FrameDetections], fates) -> Dict[int, np.ndarray]:
    """Track id -> the normalised mean of the unit embeddings of its detections."""
    by_frame = {fd.frame: fd for fd in frames}
    sums: Dict[int, np.ndarray] = {}
    for f, j, tid in fates:
        e = by_frame[f].embeddings
        if e is not None and j < len(e):
            sums[tid] = sums.get(tid, 0.0) + _unit(e[j])
    return {t: _unit(v) for t, v in sums.items() if np.linalg.norm(v) > 0}


def cleave(rows, fates, frames: List[FrameDetections], max_cosine: float, window: int):
    """Offline: cut a track where its appearance changes -- the cosine distance between the mean unit
    embeddings of the ``window`` detections before a point and the ``window`` from it on exceeds ``max_cosine``
    (at the largest such change, then again in each piece; a piece keeps at least ``window`` detections). The
    rows and fates from the cut's frame on get a new track id. Returns (rows, fates)."""
    by_frame = {fd.frame: fd for fd in frames}
    seqs: Dict[int, list] = {}
    for f, j, tid in fates:
        e = by_frame[f].embeddings
        if e is not None and j < len(e):
            seqs.setdefault(tid, []).append((f, _unit(e[j])))

    def cuts(seq) -> List[int]:
        n = len(seq)
        if n < 2 * window:
            return []
        emb = np.array([v for _, v in seq])
        best, at = -1.0, None
        for i in range(window, n - window + 1):
            d = 1.0 - float(_unit(emb[i - window:i].mean(axis=0)) @ _unit(emb[i:i + window].mean(axis=0)))
            if d > best:
                best, at = d, i
        if best <= max_cosine:
            return []
        return cuts(seq[:at]) + [seq[at][0]] + cuts(seq[at:])

    next_id = max([int(r[1]) for r in rows] + [int(t) for _, _, t in fates] + [0]) + 1
    pieces: Dict[int, Tuple[List[int], List[int]]] = {}     # track -> (cut frames, ids of its pieces)
    for tid, seq in seqs.items():
        seq.sort(key=lambda x: x[0])
        at = cuts(seq)
        if at:
            pieces[tid] = (at, [tid] + list(range(next_id, next_id + len(at))))
            next_id += len(at)

    def new_id(tid, frame):
        if tid not in pieces:
            return tid
        at, ids = pieces[tid]
        return ids[int(np.searchsorted(at, frame, side='right'))]
    return ([(r[0], new_id(r[1], r[0]), r[2], r[3]) for r in rows],
            [(f, j, new_id(t, f)) for f, j, t in fates])


def stitch(rows, fps: float, max_gap: float, max_distance: float, max_cosine: Optional[float] = None,
           embeddings: Optional[Dict[int, np.ndarray]] = None, max_overlap: float = 0.0,
           overlap_distance: float = 1.0):
    """Offline track stitching: a track that ends is joined to one that starts at most ``max_gap`` s later
    when their constant-velocity extrapolations to the middle of the gap (each track's velocity over its
    last / first second) are within ``max_distance`` m; with ``max_overlap`` > 0 also to one that started at
    most that many seconds before it ended (and ends after it) when the two are within ``overlap_distance`` m
    on average over the frames they share. Why the overlap: one person's track often hands over to a second
    track of the same person that a duplicate box (on part of the person) started a moment before; the two
    coexist for a few frames, so a join that needs a gap cannot chain them, and the first track is then
    joined across the second's life to a later piece, whose interpolated gap duplicates the second track.
    With ``max_cosine`` and embeddings of both, their mean embeddings must be within that cosine distance.
    Closest pairs first (metres either way); a track gets at most one successor and one predecessor; the
    joined rows take the first track's id, and in frames the two share the earlier track's row is kept
    (interpolation may then fill a gap). Returns the rows and the map track id -> id after joining."""
    by_id = _rows_by_track(rows)
    ends = {}
    for tid, rs in by_id.items():
        n = max(2, int(round(fps)) + 1)        # rows of about one second
        ends[tid] = (rs[0][0] / fps, rs[-1][0] / fps, np.asarray(rs[0][3], float), np.asarray(rs[-1][3], float),
                     _velocity(rs[:n], fps), _velocity(rs[-n:], fps))
    embeddings = embeddings or {}
    pairs = []
    for a, (a_start, a_end, _, pa, _, va) in ends.items():
        for b, (b_start, b_end, pb, _, vb, _) in ends.items():
            gap = b_start - a_end
            if a == b:
                continue
            if 0 < gap <= max_gap + 1e-9:
                d = float(np.linalg.norm((pa + va * gap / 2) - (pb - vb * gap / 2)))
                if d > max_distance:
                    continue
            elif max_overlap > 0 and -max_overlap - 1e-9 <= gap <= 0 and a_start < b_start and a_end < b_end:
                d = _mean_shared_distance(by_id[a], by_id[b])
                if d is None or d > overlap_distance:
                    continue
            else:
                continue
            if max_cosine is not None and a in embeddings and b in embeddings:
                if 1.0 - float(embeddings[a] @ embeddings[b]) > max_cosine:
                    continue
            pairs.append((d, a, b))
    succ, pred = {}, {}
    for d, a, b in sorted(pairs):
        if a in succ or b in pred:
            continue
        succ[a], pred[b] = b, a             # a successor starts and ends later: no cycle
    root = {}
    for tid in by_id:
        r = tid
        while r in pred:
            r = pred[r]
        root[tid] = r
    # one row per frame and joined track: where two joined tracks share frames, the earlier track's row
    out, taken = [], set()
    for r in sorted(rows, key=lambda r: (ends[r[1]][0], r[0])):
        key = (r[0], root[r[1]])
        if key not in taken:
            taken.add(key)
            out.append((r[0], root[r[1]], r[2], r[3]))
    return out, root


def absorb(rows, root: Dict[int, int], fps: float, max_distance: float, slack: float = 0.0):
    """Offline, after ``stitch`` (its rows and its map track id -> joined id): a lone track (nothing was joined
    to it) whose life lies within a gap between two rows of a stitched track -- strictly inside it, or with
    ``slack`` > 0 starting and ending at most ``slack`` s beyond it -- and whose rows are within
    ``max_distance`` m on average of the straight line across that gap, is relabelled as the stitched track;
    in frames the two share the stitched track's row is kept. Why: stitching joins the pieces either side of
    the gap, so a short track of the same person inside it (one the joins could not chain: its velocity over
    a few rows is noise) stays beside the gap's interpolation, which duplicates it, and the person's
    identity switches to it and back. Each lone track joins at most one stitched track, the first (lowest
    id, earliest gap) that admits it. Returns the rows and the updated map."""
    by_id = _rows_by_track(rows)
    members: Dict[int, int] = {}
    for v in root.values():
        members[v] = members.get(v, 0) + 1
    lone = sorted(t for t in by_id if members.get(t, 1) == 1)
    stitched = sorted(t for t in by_id if members.get(t, 1) > 1)
    relabel: Dict[int, int] = {}
    s = slack * fps
    for host in stitched:
        rs = by_id[host]
        for a, b in zip(rs, rs[1:]):
            if b[0] - a[0] <= 1:
                continue
            for c in lone:
                cr = by_id[c]
                if c in relabel or cr[0][0] < a[0] - s - 1e-9 or cr[-1][0] > b[0] + s + 1e-9:
                    continue
                if slack == 0 and (cr[0][0] <= a[0] or cr[-1][0] >= b[0]):
                    continue
                # each row against the point of the straight path across the gap at its frame (the gap's
                # ends before and after it)
                w = np.clip((np.array([r[0] for r in cr], float) - a[0]) / (b[0] - a[0]), 0.0, 1.0)[:, None]
                path = (1 - w) * np.asarray(a[3], float) + w * np.asarray(b[3], float)
                if float(np.linalg.norm(path - np.array([r[3] for r in cr], float), axis=1).mean()) <= max_distance:
                    relabel[c] = host
    if not relabel:
        return rows, root
    return _merge_relabelled(rows, relabel), {t: relabel.get(v, v) for t, v in root.items()}


def dedup(rows, fates, frames: List[FrameDetections], fps: float, max_distance: float, slack: float,
          max_cosine: float):
    """Offline, after stitching: a track that duplicates a longer one is relabelled as it. A track C is a
    duplicate of a longer track H (more rows) when C's life lies within H's, give or take ``slack`` s at
    either end, C's rows are within ``max_distance`` m on average of H's path at their frames (H's own rows
    there, or the straight line between its rows either side; held at H's first / last position beyond its
    ends), and their mean embeddings are within ``max_cosine`` (cosine distance). In frames the two share, H's
    row is kept; C's other rows fill H's gaps. Why: a second track on one person -- started by a second box
    on the person, or by its detection while its track coasted -- is confirmed beside the first; both are
    output, so one of them is a false positive in every frame they share and an identity switch if the
    evaluator's match moves to it. The appearance test keeps two people walking together apart. Shortest
    tracks are decided first, each against the nearest admissible host; a host is never one already
    relabelled. Returns (rows, fates) with the relabelled ids."""
    by_id = _rows_by_track(rows)
    emb = _track_embeddings(frames, fates)
    s = slack * fps
    paths = {t: (np.array([r[0] for r in rs], float), np.array([np.asarray(r[3], float)[:2] for r in rs]))
             for t, rs in by_id.items()}
    relabel: Dict[int, int] = {}
    for c in sorted(by_id, key=lambda t: (len(by_id[t]), t)):
        if c not in emb:
            continue
        cf, cp = paths[c]
        best = None
        for h, (hf, hp) in paths.items():
            if h == c or h in relabel or len(hf) <= len(cf) or h not in emb:
                continue
            if cf[0] < hf[0] - s - 1e-9 or cf[-1] > hf[-1] + s + 1e-9:
                continue
            if 1.0 - float(emb[c] @ emb[h]) > max_cosine:
                continue
            on_path = np.stack([np.interp(cf, hf, hp[:, 0]), np.interp(cf, hf, hp[:, 1])], axis=1)
            d = float(np.linalg.norm(on_path - cp, axis=1).mean())
            if d <= max_distance and (best is None or d < best[0]):
                best = (d, h)
        if best is not None:
            relabel[c] = best[1]
    if not relabel:
        return rows, fates

    def host(t):
        while t in relabel:
            t = relabel[t]
        return t
    target = {c: host(c) for c in relabel}
    return _merge_relabelled(rows, target), [(f, j, target.get(t, t)) for f, j, t in fates]


def drop_short_tracks(rows, fates, min_detections: int):
    """Offline, after stitching and deduplication: the rows of every track fed by fewer than
    ``min_detections`` detections (``fates``, with the final track ids) are dropped. Why: a false detection
    that repeats for a few frames is confirmed like a person (confirmation sees only a track's first
    frames), and so is a short second track on a person that no later step joined; both are false positives
    in every frame they are output. A person seen for a few frames only is lost with them: the threshold
    weighs the two (it counts detections, not seconds, so a sequence that ends soon after a person appears
    keeps them as a longer-lived track would). Rows without a fate (coasting) count for nothing."""
    count: Dict[int, int] = {}
    for _, _, t in fates:
        count[t] = count.get(t, 0) + 1
    return [r for r in rows if count.get(r[1], 0) >= min_detections]


def _merge_relabelled(rows, target: Dict[int, int]):
    """The rows with each track of ``target`` (id -> id it joins) relabelled; in a frame where the joined track
    already has a row, that row is kept and the relabelled one dropped."""
    out = [r for r in rows if r[1] not in target]
    taken = {(r[0], r[1]) for r in out}
    for r in rows:
        if r[1] in target and (r[0], target[r[1]]) not in taken:
            taken.add((r[0], target[r[1]]))
            out.append((r[0], target[r[1]], r[2], r[3]))
    return out


def _rows_by_track(rows) -> Dict[int, list]:
    """Output rows (frame, track id, box, position) grouped by track id, each track's in frame order."""
    by_id: Dict[int, list] = {}
    for r in rows:
        by_id.setdefault(r[1], []).append(r)
    for rs in by_id.values():
        rs.sort(key=lambda r: r[0])
    return by_id


def _mean_shared_distance(rs_a, rs_b) -> Optional[float]:
    """Mean ground distance of two tracks' rows over the frames both have (None: no such frame)."""
    at = {r[0]: np.asarray(r[3], float) for r in rs_a}
    d = [float(np.linalg.norm(at[r[0]] - np.asarray(r[3], float))) for r in rs_b if r[0] in at]
    return float(np.mean(d)) if d else None


def _velocity(rs, fps: float) -> np.ndarray:
    if len(rs) < 2 or rs[-1][0] == rs[0][0]:
        return np.zeros(2)
    return (np.asarray(rs[-1][3], float) - np.asarray(rs[0][3], float)) / ((rs[-1][0] - rs[0][0]) / fps)


def interpolate(rows, max_gap_frames: int, frames: Optional[List[int]] = None):
    """Linear interpolation of box and position over gaps of at most max_gap_frames frame numbers, written
    only at the sequence's frames (``frames``; None: every frame number -- wrong for a sequence that keeps
    every 2nd frame, such as MOT16-09-half, whose skipped numbers have no ground truth)."""
    allowed = None if frames is None else set(int(f) for f in frames)
    out = list(rows)
    for tid, rs in _rows_by_track(rows).items():
        for a, b in zip(rs, rs[1:]):
            gap = b[0] - a[0] - 1
            if 0 < gap <= max_gap_frames:
                for k in range(1, gap + 1):
                    if allowed is not None and a[0] + k not in allowed:
                        continue
                    w = k / (gap + 1)
                    out.append((a[0] + k, tid, (1 - w) * a[2] + w * b[2], (1 - w) * a[3] + w * b[3]))
    return out


def rows_to_table(rows) -> MotTable:
    rows = sorted(rows, key=lambda r: (r[0], r[1]))
    k = len(rows)
    frame = np.array([r[0] for r in rows], float)
    ids = np.array([r[1] for r in rows], np.int64)
    boxes = np.array([r[2] for r in rows], float).reshape(k, 4)
    world = np.array([r[3] for r in rows], float).reshape(k, 2)
    return MotTable(frame, ids, boxes, world, np.ones(k), None, 'mot15')


def write_mot(table: MotTable, path) -> None:
    """MOT15 layout: frame, id, x, y, w, h, 1, wx, wy, -1 (world columns in metres)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'w') as f:
        for i in range(len(table)):
            x, y, w, h = table.boxes[i]
            wx, wy = (table.world[i] if np.isfinite(table.world[i]).all() else (-1, -1))
            f.write(f'{int(table.frame[i])},{int(table.ids[i])},{x:.2f},{y:.2f},{w:.2f},{h:.2f},1,'
                    f'{wx:.4f},{wy:.4f},-1\n')


def table_from_detections(frames: List[int], dets_per_frame) -> MotTable:
    """MOT det table from per-frame lists of (x1, y1, x2, y2, score)."""
    rows = [(f, -1, np.array([d[0], d[1], d[2] - d[0], d[3] - d[1]]), d[4]) for f, ds in zip(frames, dets_per_frame)
            for d in ds]
    k = len(rows)
    return MotTable(np.array([r[0] for r in rows], float), np.full(k, -1, np.int64),
                    np.array([r[2] for r in rows], float).reshape(k, 4), np.full((k, 2), np.nan),
                    np.array([r[3] for r in rows], float), None, 'mot15')


def write_det(table: MotTable, path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'w') as f:
        for i in range(len(table)):
            x, y, w, h = table.boxes[i]
            f.write(f'{int(table.frame[i])},-1,{x:.2f},{y:.2f},{w:.2f},{h:.2f},{table.conf[i]:.5f},-1,-1,-1\n')


def detect_sequence(seq: Sequence, weights: str, input_size: int = 384, score_threshold: float = 0.05,
                    model: str = 'mobilenetv2', num_threads: int = 1) -> Tuple[MotTable, float]:
    """Our CenterNet person detector on every image of the sequence -> (MOT det table, seconds spent)."""
    from ..detection.centernet import CenterNetConfig, CenterNetDetector
    det = CenterNetDetector(CenterNetConfig(model=model, weights=weights, input_size=input_size,
                                            score_threshold=score_threshold, num_threads=num_threads,
                                            max_detections=100))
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


__all__ = ['RunConfig', 'Sequence', 'FrameDetections', 'prepare_detections', 'ground_lift',
           'run_tracker', 'online_config', 'interpolate', 'stitch', 'rts_smooth', 'smooth_tracks', 'write_mot', 'write_det', 'detect_sequence', 'score_world',
           'score_iou',
           'reference_world', 'read_mot', 'TrackOutput', 'table_from_detections']
