"""Wildtrack: seven calibrated, overlapping cameras -> ONE global tracker vs per-camera trackers (ROS-free).

Input: ``annotations_positions/*.json`` (400 frames at 2 Hz; the file name is the frame number of the 10 fps
video, so stamp = frame / 10 s) and ``calibrations/{intrinsic_zero,extrinsic}`` (OpenCV K, distortion,
rvec, tvec in **centimetres**; the annotation grid ``positionID`` gives metres:
``X = -3.0 + 0.025 * (id % 480)``, ``Y = -9.0 + 0.025 * (id // 480)``; the calibration unit is checked by
projecting the annotated ground points into the views: with unit = 0.01 m the ground error of the annotated
boxes' foot points is about 0.1 m, with 1 m it would be 100 times larger).

Detections: every annotated box of every camera (``xmin..xmax, ymin..ymax``, -1 = not visible) becomes one
detection of that camera: its foot point (bottom centre) -> the ground through that camera's calibration,
covariance from the pixel noise via the projection's Jacobian (geometry/cameras.py). There are no images in the
data set, so association is motion only.

- ``run_global``: the cameras' batches are fed camera by camera, each at the annotation frame's stamp, into
  one tracker (the multi-camera duplicate rule of the tracker merges a person seen by several cameras).
  Output per frame: every track the tracker reports Confirmed (the output rule of tracker.h), at its position.
- ``run_per_camera``: one tracker per camera on the same detections; the tracks are merged afterwards: two
  tracks of different cameras are the same person when they coexist for at least ``merge_min_overlap``
  frames and their mean distance over those frames is below ``merge_distance`` (union-find over all such
  pairs, closest pairs first, never joining two tracks of one camera that coexist); the merged identity's
  position in a frame is the mean of its member tracks' positions in that frame.

Scores: MOTA and IDF1 (and the rest of CLEAR MOT) against the annotated ground positions, within 1 m.
"""
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..evaluation.evaluator import Evaluator, EvaluatorConfig, MotResult
from ..geometry.cameras import OpenCvCamera

CAMERAS = ('CVLab1', 'CVLab2', 'CVLab3', 'CVLab4', 'IDIAP1', 'IDIAP2', 'IDIAP3')
VIDEO_FPS = 10.0
GRID_WIDTH = 480


def position_to_ground(position_id) -> np.ndarray:
    """Wildtrack positionID -> (x, y) metres."""
    p = np.asarray(position_id, np.int64)
    return np.stack([-3.0 + 0.025 * (p % GRID_WIDTH), -9.0 + 0.025 * (p // GRID_WIDTH)], axis=-1).astype(float)


@dataclass
class WildtrackFrame:
    frame: int
    stamp: float
    gt_ids: np.ndarray               # (P,)
    gt_xy: np.ndarray                # (P, 2) m
    boxes: Dict[int, np.ndarray]     # camera index -> (N, 4) x1, y1, x2, y2
    box_person: Dict[int, np.ndarray]   # camera index -> (N,) personID (for diagnostics only)


def load_cameras(root, names=CAMERAS, unit: float = 0.01, intrinsic: str = 'intrinsic_zero') -> List[OpenCvCamera]:
    root = Path(root) / 'calibrations'
    return [OpenCvCamera.from_xml(root / intrinsic / f'intr_{n}.xml', root / 'extrinsic' / f'extr_{n}.xml',
                                  unit=unit, name=n) for n in names]


def load_annotations(root, num_cameras: int = len(CAMERAS), limit: Optional[int] = None) -> List[WildtrackFrame]:
    files = sorted((Path(root) / 'annotations_positions').glob('*.json'))
    if not files:
        raise FileNotFoundError(f'{root}: no annotations_positions/*.json')
    out = []
    for path in files[:limit]:
        frame = int(path.stem)
        try:
            people = json.loads(path.read_text())
        except ValueError as e:
            raise ValueError(f'{path}: not JSON ({e})') from None
        ids, pos = [], []
        boxes = {c: [] for c in range(num_cameras)}
        who = {c: [] for c in range(num_cameras)}
        for p in people:
            ids.append(int(p['personID']))
            pos.append(int(p['positionID']))
            for v in p.get('views', []):
                c = int(v['viewNum'])
                if c >= num_cameras or min(v['xmin'], v['ymin'], v['xmax'], v['ymax']) < 0:
                    continue
                boxes[c].append((v['xmin'], v['ymin'], v['xmax'], v['ymax']))
                who[c].append(int(p['personID']))
        out.append(WildtrackFrame(frame, frame / VIDEO_FPS, np.asarray(ids, np.int64),
                                  position_to_ground(pos).reshape(-1, 2),
                                  {c: np.asarray(b, float).reshape(-1, 4) for c, b in boxes.items()},
                                  {c: np.asarray(w, np.int64) for c, w in who.items()}))
    return out


@dataclass
class WildtrackConfig:
    pixel_sigma: float = 3.0         # px foot-point noise (HD images)
    pixel_sigma_rel: float = 0.02    # per px of box height
    sigma_z: float = 0.1
    max_range: float = 60.0          # m from the ground origin; farther foot points (near the horizon) dropped
    merge_distance: float = 1.0      # m, per-camera merge
    merge_min_overlap: int = 2       # frames
    tracker: Dict[str, float] = field(default_factory=dict)


def camera_detections(cam: OpenCvCamera, boxes_xyxy: np.ndarray, config: WildtrackConfig
                      ) -> Tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3), covariances (N, 3, 3)) of the valid foot points of one camera's boxes."""
    from ..geometry.cameras import ground_positions
    b = np.asarray(boxes_xyxy, float).reshape(-1, 4)
    xywh = np.concatenate([b[:, :2], b[:, 2:] - b[:, :2]], axis=1)
    pos, cov, valid = ground_positions(cam, xywh, config.pixel_sigma, config.pixel_sigma_rel, 0.0, config.sigma_z)
    valid &= np.linalg.norm(pos[:, :2], axis=1) <= config.max_range
    return pos[valid], cov[valid]


def _tracker(config: WildtrackConfig, global_mode: bool):
    from ..tracking import Tracker
    from ..tracking.config import tracker_config
    kw = dict(config.tracker)
    kw['reorder_latency'] = 0.0
    if not global_mode:
        kw['duplicate_time_window'] = 0.0
    return Tracker(tracker_config(kw))


def _feed(tracker, stamp: float, cam_name: str, pos, cov):
    from ..tracking import Detection, DetectionBatch
    dets = [Detection(pos[i].tolist(), covariance=cov[i], index=i) for i in range(len(pos))]
    return tracker.update(DetectionBatch(stamp, cam_name, 'annotations', dets))


def run_global(frames: List[WildtrackFrame], cams: List[OpenCvCamera], config: WildtrackConfig
               ) -> Tuple[Dict[int, Dict[int, np.ndarray]], float]:
    """frame -> {track id: (x, y)}; and the seconds spent in the tracker."""
    import time
    tracker = _tracker(config, True)
    out: Dict[int, Dict[int, np.ndarray]] = {}
    spent = 0.0
    for fr in frames:
        t0 = time.perf_counter()
        for c, cam in enumerate(cams):
            pos, cov = camera_detections(cam, fr.boxes.get(c, np.zeros((0, 4))), config)
            _feed(tracker, fr.stamp, cam.name or f'cam{c}', pos, cov)
        states = tracker.tracks(confirmed_only=True)
        spent += time.perf_counter() - t0
        out[fr.frame] = {int(s.id): np.array(s.position[:2]) for s in states}
    return out, spent


def run_per_camera(frames: List[WildtrackFrame], cams: List[OpenCvCamera], config: WildtrackConfig
                   ) -> Tuple[Dict[int, Dict[int, np.ndarray]], Dict[int, Dict[Tuple[int, int], np.ndarray]]]:
    """(merged output frame -> {identity: (x, y)}, raw per-camera output frame -> {(camera, id): (x, y)})."""
    raw: Dict[int, Dict[Tuple[int, int], np.ndarray]] = {fr.frame: {} for fr in frames}
    for c, cam in enumerate(cams):
        tracker = _tracker(config, False)
        for fr in frames:
            pos, cov = camera_detections(cam, fr.boxes.get(c, np.zeros((0, 4))), config)
            _feed(tracker, fr.stamp, cam.name or f'cam{c}', pos, cov)
            for s in tracker.tracks(confirmed_only=True):
                raw[fr.frame][(c, int(s.id))] = np.array(s.position[:2])
    return merge_tracks(raw, config.merge_distance, config.merge_min_overlap), raw


def merge_tracks(raw: Dict[int, Dict[Tuple[int, int], np.ndarray]], merge_distance: float, min_overlap: int
                 ) -> Dict[int, Dict[int, np.ndarray]]:
    """Union-find merge of per-camera tracks (see the module docstring)."""
    keys = sorted({k for f in raw.values() for k in f})
    index = {k: i for i, k in enumerate(keys)}
    sums: Dict[Tuple[int, int], List[float]] = {}
    for f in raw.values():
        items = list(f.items())
        for a in range(len(items)):
            for b in range(a + 1, len(items)):
                (ka, pa), (kb, pb) = items[a], items[b]
                if ka[0] == kb[0]:
                    continue
                key = (index[ka], index[kb]) if index[ka] < index[kb] else (index[kb], index[ka])
                s = sums.setdefault(key, [0.0, 0])
                s[0] += float(np.linalg.norm(pa - pb))
                s[1] += 1
    pairs = sorted((s[0] / s[1], a, b) for (a, b), s in sums.items() if s[1] >= min_overlap
                   and s[0] / s[1] < merge_distance)
    parent = list(range(len(keys)))
    members: Dict[int, set] = {i: {i} for i in range(len(keys))}

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    # two tracks of one camera that coexist are different people: never put them in one identity
    frames_of: Dict[int, set] = {}
    for fnum, f in raw.items():
        for k in f:
            frames_of.setdefault(index[k], set()).add(fnum)
    for _, a, b in pairs:
        ra, rb = find(a), find(b)
        if ra == rb:
            continue
        conflict = any(keys[i][0] == keys[j][0] and frames_of[i] & frames_of[j]
                       for i in members[ra] for j in members[rb])
        if conflict:
            continue
        parent[rb] = ra
        members[ra] |= members.pop(rb)
    out: Dict[int, Dict[int, np.ndarray]] = {}
    for fnum, f in raw.items():
        acc: Dict[int, List[np.ndarray]] = {}
        for k, p in f.items():
            acc.setdefault(find(index[k]) + 1, []).append(p)
        out[fnum] = {i: np.mean(ps, axis=0) for i, ps in acc.items()}
    return out


def score(frames: List[WildtrackFrame], hyp: Dict[int, Dict[int, np.ndarray]], max_distance: float = 1.0
          ) -> MotResult:
    ev = Evaluator(EvaluatorConfig(matching='distance', max_distance=max_distance))
    for fr in frames:
        h = hyp.get(fr.frame, {})
        ids = list(h)
        ev.update(fr.stamp, fr.gt_ids.tolist(), fr.gt_xy, ids, np.array([h[i] for i in ids]).reshape(-1, 2))
    return ev.result()


__all__ = ['CAMERAS', 'position_to_ground', 'load_cameras', 'load_annotations', 'WildtrackConfig',
           'WildtrackFrame', 'camera_detections', 'run_global', 'run_per_camera', 'merge_tracks', 'score']
