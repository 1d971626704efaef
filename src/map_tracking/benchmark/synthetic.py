"""Synthetic train sequences for the benchmark's tune: real train trajectories seen by an elevated static camera.

The train sequences of the tune (TUD-Campus, KITTI-17, MOT16-09-half) are short (71-263 frames), at 10-30 fps,
from low or moving cameras. None is like a surveillance camera above a square: static, elevated, pitched down,
a long crowd crossing it at a few frames per second -- the setting of PETS09-S2L1, which is held out and may not
be tuned on. This module builds such sequences from data that may be tuned on:

- **motion**: the real pedestrian trajectories of the *train* trajectory sets (ETH seq_eth, UCY zara01 and
  zara02; metres, 2.5 Hz), linearly interpolated to ``fps``; per scene the ``window`` seconds with the most
  people;
- **camera**: a pinhole ``height`` metres up, pitched down at the scene centre, facing the scene's wide side,
  its distance chosen so that the scene's width fills the image (``ElevatedCamera``, ``place_camera``): a
  reasoned camera, not any held-out calibration;
- **detections**: a noise model *measured* on the train detections (SORT's Faster R-CNN on TUD-Campus and
  KITTI-17 at the tune's score threshold; ``measure_detection_noise``): box jitter relative to the box height,
  how many frames a false positive persists, the recall by the fraction of a
  person hidden behind nearer people (``recall_by_hidden``) and two kinds of false positive: background
  clutter (overlapping nobody) per frame, and boxes on part of a person (``near_fp_per_person``; IoU >= 0.1
  with a person's box but not a match: a box cut at an occluder, a second box on one person), placed as the
  measured ones were relative to their person (``near_fp_offsets``). Most real false positives are of the second
  kind (61-94 % on the train sequences). Without ``recall_by_hidden`` a person more than half hidden is not
  detected and the others with ``recall_visible``. The detector's errors also last, as measured: a person
  missed is likely missed again (``miss_persistence``, a two-state Markov chain per person that keeps the
  recall of each hidden-fraction bin) and its box errors persist (``error_correlation``, AR(1) per person);
  with both at 0 every frame is drawn independently.

- **appearance** (``appearance_bank``, ``with_appearance``): no images, so each synthetic person
  is given a real *train* identity: the embeddings of the real train detections matched to one ground-truth
  person of TUD-Campus, KITTI-17 or MOT16-09-half (with the tune's embedder), walked through in their frame
  order (back and forth); a false positive gets the embedding of a real unmatched train detection. The cosine
  distances within and between identities are then the embedder's own on real crops of people. A box on
  part of a person takes that person's identity: measured on the train sequences, such a box's embedding is
  near its person's detection in the same frame (median cosine distance 0.21 with the re-ID CNN, 0.11 with
  the histogram) and far from the next person's (0.66, 0.29).

They inform the motion and life-cycle parameters (n_init, max_age, acceleration noise, gates, gap filling,
stitching) and, through the borrowed embeddings, the appearance thresholds. The tune counts them together as
ONE train sequence (their mean), next to the three real ones: their appearance is borrowed and their
detector failures modelled, so they should not outvote real data.
"""
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Dict, List, Optional, Sequence as Seq, Tuple

import numpy as np

from ..evaluation.mot_io import MotTable
from ..geometry.cameras import HomographyGround
from .mot_benchmark import Sequence

BOX_ASPECT = 0.41            # width / height of a pedestrian box (MOTChallenge boxes)
HIDDEN_EDGES = (0.25, 0.5, 0.75)   # bins of DetectionNoise.recall_by_hidden: [0, .25), [.25, .5), [.5, .75), [.75, 1]
NEAR_IOU = 0.1               # an unmatched detection overlapping a person's box at least this much is "near" it
TRAIN_TRAJECTORY_SETS = ('eth/seq_eth', 'ucy/zara01', 'ucy/zara02')   # data README: train


@dataclass
class DetectionNoise:
    """How a real detector errs, relative to the ground-truth boxes (measure_detection_noise)."""
    recall_visible: float = 0.9      # P(detected) for a person at most half hidden by nearer people
    # P(detected) by the hidden fraction, one value per bin of HIDDEN_EDGES; None: recall_visible up to half
    # hidden, nobody beyond
    recall_by_hidden: Optional[Tuple[float, ...]] = None
    fp_per_frame: float = 0.3        # background false positives per frame (overlapping nobody's box)
    near_fp_per_person: float = 0.0  # false positives on part of a person, per person and frame
    # (K, 3): (x error, foot error) / box height and log(height ratio) of each measured near false positive
    # relative to its person's box; None or empty: no near false positives
    near_fp_offsets: Optional[np.ndarray] = None
    fp_mean_length: float = 1.5      # frames a false positive persists (mean of a geometric law, >= 1)
    sigma_x_rel: float = 0.04        # std of the box centre's x error / box height
    sigma_foot_rel: float = 0.04     # std of the box bottom's y error / box height
    sigma_log_height: float = 0.06   # std of log(detected height / true height)
    # Temporal structure, over correlation_interval seconds: a person's misses persist --
    # P(miss | missed before) - P(miss | detected before) (0: independent frames); and the
    # correlation of a person's (x, foot, log height) errors (0: independent). Synthesised as a two-state
    # Markov chain and AR(1) processes per person, converted to the sequence's frame interval by
    # value ** (frame interval / correlation_interval).
    miss_persistence: float = 0.0
    error_correlation: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    correlation_interval: float = 1.0 / 7.5

    @property
    def temporal(self) -> bool:
        return self.miss_persistence > 0 or any(c > 0 for c in self.error_correlation)


@dataclass
class ElevatedCamera:
    """A pinhole camera at ``position`` (m, z up), looking along ``yaw`` (rad) and pitched down by ``pitch``."""
    position: np.ndarray
    yaw: float
    pitch: float
    focal: float = 700.0
    width: int = 960
    height: int = 540

    def __post_init__(self):
        self.position = np.asarray(self.position, float).reshape(3)
        cy, sy, cp, sp = math.cos(self.yaw), math.sin(self.yaw), math.cos(self.pitch), math.sin(self.pitch)
        forward = np.array([cy * cp, sy * cp, -sp])
        right = np.array([sy, -cy, 0.0])
        down = np.cross(forward, right)
        self.R = np.stack([right, down, forward])           # world -> camera
        self.K = np.array([[self.focal, 0.0, self.width / 2.0], [0.0, self.focal, self.height / 2.0],
                           [0.0, 0.0, 1.0]])

    def project(self, points) -> Tuple[np.ndarray, np.ndarray]:
        """(N, 3) world points -> (N, 2) pixels and (N,) depth along the optical axis (m)."""
        pc = (np.asarray(points, float).reshape(-1, 3) - self.position) @ self.R.T
        z = pc[:, 2]
        with np.errstate(divide='ignore', invalid='ignore'):
            uv = (pc[:, :2] / z[:, None]) * self.focal + self.K[:2, 2]
        return uv, z

    def ground_model(self) -> HomographyGround:
        """image pixels -> ground (z = 0): the inverse of K [r1 r2 t]; with the projection K [R | t] (heights)."""
        t = -self.R @ self.position
        g = self.K @ np.column_stack([self.R[:, 0], self.R[:, 1], t])
        return HomographyGround(np.linalg.inv(g), self.K @ np.column_stack([self.R, t]))


def place_camera(xy: np.ndarray, height: float = 6.0, focal: float = 700.0, width: int = 960,
                 image_height: int = 540, min_distance: float = 6.0) -> ElevatedCamera:
    """A camera facing the wide side of the positions ``xy`` (N, 2): it looks along their narrow principal axis
    at their centre, from far enough for the 5-95 % range along the wide axis to fill the image width."""
    centre = np.median(xy, axis=0)
    _, vecs = np.linalg.eigh(np.cov((xy - centre).T))
    wide, narrow = vecs[:, 1], vecs[:, 0]
    spread = np.subtract(*np.percentile((xy - centre) @ wide, [95, 5]))
    distance = max(min_distance, (spread / 2.0) / (width / 2.0 / focal))
    yaw = math.atan2(narrow[1], narrow[0])
    back = centre - distance * narrow
    return ElevatedCamera(np.array([back[0], back[1], height]), yaw, math.atan2(height, distance), focal,
                          width, image_height)


def busiest_window(tracks: Dict[int, np.ndarray], window: float, step: float = 5.0) -> float:
    """Start time (s) of the ``window`` seconds with the most person-samples."""
    t = np.concatenate([tr[:, 0] for tr in tracks.values()])
    starts = np.arange(t.min(), max(t.min(), t.max() - window) + 1e-9, step)
    counts = [np.count_nonzero((t >= s) & (t < s + window)) for s in starts]
    return float(starts[int(np.argmax(counts))])


def _positions_at(tracks: Dict[int, np.ndarray], t: float) -> Tuple[List[int], np.ndarray]:
    ids, xy = [], []
    for tid, tr in tracks.items():
        if tr[0, 0] <= t <= tr[-1, 0]:
            ids.append(tid)
            xy.append([np.interp(t, tr[:, 0], tr[:, 1]), np.interp(t, tr[:, 0], tr[:, 2])])
    return ids, np.asarray(xy, float).reshape(-1, 2)


def person_boxes(camera: ElevatedCamera, xy: np.ndarray, heights: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Boxes (N, 4: x, y, w, h) of people standing at ``xy`` with ``heights`` (m), and their camera depth."""
    n = len(xy)
    foot, z = camera.project(np.column_stack([xy, np.zeros(n)]))
    head, _ = camera.project(np.column_stack([xy, heights]))
    h = foot[:, 1] - head[:, 1]
    w = BOX_ASPECT * h
    return np.column_stack([foot[:, 0] - w / 2, foot[:, 1] - h, w, h]), z


def hidden_fraction(boxes: np.ndarray, samples: int = 8) -> np.ndarray:
    """For each box, the fraction of it covered by boxes whose bottom edge is lower in the image (people nearer
    the camera, on a ground plane), on a samples x 2*samples grid of points."""
    n = len(boxes)
    out = np.zeros(n)
    if n < 2:
        return out
    gx = (np.arange(samples) + 0.5) / samples
    gy = (np.arange(2 * samples) + 0.5) / (2 * samples)
    bottom = boxes[:, 1] + boxes[:, 3]
    for i in range(n):
        nearer = np.flatnonzero(bottom > bottom[i])
        if not len(nearer):
            continue
        px = (boxes[i, 0] + gx * boxes[i, 2])[None, :, None]
        py = (boxes[i, 1] + gy * boxes[i, 3])[:, None, None]
        b = boxes[nearer]
        inside = ((px >= b[:, 0]) & (px <= b[:, 0] + b[:, 2]) & (py >= b[:, 1]) & (py <= b[:, 1] + b[:, 3]))
        out[i] = inside.any(axis=2).mean()
    return out


def synthesize(name: str, tracks: Dict[int, np.ndarray], camera: ElevatedCamera, noise: DetectionNoise,
               fps: float = 7.5, window: float = 60.0, start: Optional[float] = None, seed: int = 0,
               source: Path = Path(os.devnull)) -> Tuple[Sequence, MotTable, MotTable]:
    """The sequence (``source``: the trajectories' folder; it has no img1/, so its frames are 1..length), the
    ground truth (MOT15 rows with world x, y: every person whose feet are in the image) and the detections of
    ``window`` seconds of ``tracks`` ({id: (k, 3) t, x, y}) seen by ``camera`` at ``fps`` (their id column: the
    person a detection is of -- its box, or a near false positive on part of it -- and -1 for clutter)."""
    rng = np.random.default_rng(seed)
    start = busiest_window(tracks, window) if start is None else start
    length = int(round(window * fps))
    heights = {tid: float(np.clip(rng.normal(1.72, 0.07), 1.5, 1.95)) for tid in tracks}
    xy_all = np.concatenate([tr[:, 1:3] for tr in tracks.values()])
    lo, hi = np.percentile(xy_all, [5, 95], axis=0)
    gt_rows, det_rows = [], []
    clutter: List[Tuple[np.ndarray, int]] = []     # (box, frames left) of persistent false positives
    near: List[Tuple[int, np.ndarray, int]] = []    # (person, offset, frames left) of persistent near ones
    birth_rate = noise.fp_per_frame / max(noise.fp_mean_length, 1.0)
    # per person: missed in its previous frame, and its box error state (standard units)
    missed: Dict[int, bool] = {}
    error: Dict[int, np.ndarray] = {}
    step = (1.0 / fps) / noise.correlation_interval
    persistence = max(noise.miss_persistence, 0.0) ** step
    rho = np.clip(np.asarray(noise.error_correlation, float), 0.0, 1.0) ** step
    sigmas = np.array([noise.sigma_x_rel, noise.sigma_foot_rel, noise.sigma_log_height])
    for f in range(1, length + 1):
        ids, xy = _positions_at(tracks, start + (f - 1) / fps)
        boxes, depth = person_boxes(camera, xy, np.array([heights[i] for i in ids]))
        foot_u, foot_v = boxes[:, 0] + boxes[:, 2] / 2, boxes[:, 1] + boxes[:, 3]
        seen = (depth > 0.5) & (foot_u >= 0) & (foot_u < camera.width) & (foot_v >= 0) & (foot_v < camera.height)
        ids = [i for i, s in zip(ids, seen) if s]
        xy, boxes = xy[seen], boxes[seen]
        for tid, b, p in zip(ids, boxes, xy):
            gt_rows.append([f, tid, *b, 1.0, p[0], p[1]])
        hidden = hidden_fraction(boxes)
        for tid, b, hid in zip(ids, boxes, hidden):
            if not noise.temporal:      # independent frames (the same draws as without the temporal fields)
                if rng.uniform() < _recall(noise, hid):
                    det_rows.append([f, tid, *_jitter(b, noise, rng), 1.0, -1.0, -1.0])   # id: its person (for
                    # with_appearance; the tracker never sees it)
                continue
            p_miss = 1.0 - _recall(noise, hid)
            if tid in missed:
                p_miss = p_miss + persistence * (1.0 - p_miss) if missed[tid] else p_miss * (1.0 - persistence)
            missed[tid] = bool(rng.uniform() < p_miss)
            e = rng.normal(0.0, 1.0, 3)
            if tid in error:
                e = rho * error[tid] + np.sqrt(1.0 - rho ** 2) * e
            error[tid] = e
            if not missed[tid]:
                det_rows.append([f, tid, *_displace(b, *(e * sigmas)), 1.0, -1.0, -1.0])
        box_of = dict(zip(ids, boxes))
        for tid, off, _ in near:
            if tid in box_of:
                det_rows.append([f, tid, *_offset(box_of[tid], off), 1.0, -1.0, -1.0])
        near = [(tid, off, left - 1) for tid, off, left in near if left > 1 and tid in box_of]
        if ids and noise.near_fp_offsets is not None and len(noise.near_fp_offsets):
            for _ in range(rng.poisson(noise.near_fp_per_person * len(ids) / max(noise.fp_mean_length, 1.0))):
                tid = ids[int(rng.integers(len(ids)))]
                off = noise.near_fp_offsets[int(rng.integers(len(noise.near_fp_offsets)))]
                det_rows.append([f, tid, *_offset(box_of[tid], off), 1.0, -1.0, -1.0])
                left = int(rng.geometric(1.0 / max(noise.fp_mean_length, 1.0)))
                if left > 1:
                    near.append((tid, off, left - 1))
        for _ in range(rng.poisson(birth_rate)):
            # a false positive where a person could stand: a person-sized box at a random point of the scene
            p = rng.uniform(lo, hi)[None]
            b, z = person_boxes(camera, p, np.array([1.7]))
            if z[0] > 0.5 and 0 <= b[0, 0] + b[0, 2] / 2 < camera.width and 0 <= b[0, 1] + b[0, 3] < camera.height:
                clutter.append((b[0], int(rng.geometric(1.0 / max(noise.fp_mean_length, 1.0)))))
        for b, _ in clutter:
            det_rows.append([f, -1, *_jitter(b, noise, rng), 1.0, -1.0, -1.0])
        clutter = [(b, left - 1) for b, left in clutter if left > 1]
    seq = Sequence(name, Path(source), fps, length, camera.width, camera.height, synthetic=True)
    return seq, _table(gt_rows, world=True), _table(det_rows, world=False)


def _recall(noise: DetectionNoise, hidden: float) -> float:
    if noise.recall_by_hidden is None:
        return noise.recall_visible if hidden <= 0.5 else 0.0
    return float(noise.recall_by_hidden[int(np.searchsorted(HIDDEN_EDGES, hidden, side='right'))])


def _offset(box: np.ndarray, off: np.ndarray) -> np.ndarray:
    """A person's box moved by a measured near-false-positive offset (x, foot) / height, log height ratio."""
    x, y, w, h = box
    cx, bottom, h2 = x + w / 2 + off[0] * h, y + h + off[1] * h, h * math.exp(off[2])
    return np.array([cx - BOX_ASPECT * h2 / 2, bottom - h2, BOX_ASPECT * h2, h2])


def _jitter(box: np.ndarray, noise: DetectionNoise, rng) -> np.ndarray:
    return _displace(box, rng.normal(0, noise.sigma_x_rel), rng.normal(0, noise.sigma_foot_rel),
                     rng.normal(0, noise.sigma_log_height))


def _displace(box: np.ndarray, dx_rel: float, dfoot_rel: float, dlogh: float) -> np.ndarray:
    """A box with its centre's x and its bottom moved by these fractions of its height, its height scaled by
    exp(dlogh), and a pedestrian's aspect."""
    x, y, w, h = box
    cx, bottom = x + w / 2 + dx_rel * h, y + h + dfoot_rel * h
    h2 = h * math.exp(dlogh)
    w2 = BOX_ASPECT * h2
    return np.array([cx - w2 / 2, bottom - h2, w2, h2])


def _table(rows: list, world: bool) -> MotTable:
    a = np.asarray(rows, float).reshape(-1, 9)
    order = np.argsort(a[:, 0], kind='stable')
    a = a[order]
    w = a[:, 7:9] if world else np.full((len(a), 2), np.nan)
    return MotTable(a[:, 0], a[:, 1].astype(int), a[:, 2:6], w, a[:, 6], None, 'mot15')


def match_boxes(gt_boxes: np.ndarray, det_boxes: np.ndarray, iou_threshold: float = 0.5
                ) -> List[Tuple[int, int]]:
    """(ground-truth index, detection index) pairs: one-to-one, optimal on IoU, each at least ``iou_threshold``."""
    if not len(gt_boxes) or not len(det_boxes):
        return []
    from scipy.optimize import linear_sum_assignment
    from ..evaluation.similarity import box_iou
    iou = box_iou(gt_boxes, det_boxes)
    rows, cols = linear_sum_assignment(-iou)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if iou[r, c] >= iou_threshold]


def measure_detection_noise(pairs: Seq[tuple], iou_threshold: float = 0.5,
                            interval: float = 1.0 / 7.5) -> Dict[str, float]:
    """DetectionNoise's fields from (ground truth, detections at the tune's threshold[, frame rate]) of real
    train sequences: per frame the detections are matched one-to-one to the ground-truth boxes (optimal on IoU,
    >= 0.5); an unmatched detection is a near false positive when it overlaps a ground-truth box by IoU >=
    NEAR_IOU (its offset is taken from the box it overlaps most), else background clutter. A bin of
    recall_by_hidden with no person gets 0. With the frame rate, the temporal fields over the lag of
    that sequence nearest ``interval`` seconds (at least one frame; frame numbers, so a sequence that keeps
    every n-th frame must give its rate per frame number): miss_persistence from the pairs of a person's frames
    in the same hidden-fraction bin, error_correlation (Pearson, errors clipped at 3 robust stds) from the
    pairs where both are matched; pooled over the sequences. Without frame rates they stay 0."""
    from ..evaluation.similarity import box_iou
    visible_hits = visible_total = 0
    fp_count = frames = people = 0
    bin_hits, bin_total = np.zeros(len(HIDDEN_EDGES) + 1), np.zeros(len(HIDDEN_EDGES) + 1)
    dx, dfoot, dlogh = [], [], []
    near_offsets = []
    fp_runs: List[int] = []
    lags = []                  # per sequence with a frame rate: (lag frames, {person: {frame: (hit, bin, error)}})
    for pair in pairs:
        gt, det = pair[0], pair[1]
        fps = pair[2] if len(pair) > 2 else None
        people_seen: Dict[int, Dict[int, tuple]] = {}
        if fps:
            lags.append((max(1, int(round(interval * fps))), people_seen))
        gt = gt.select(gt.conf != 0)
        previous_fp = np.zeros((0, 4))
        previous_run = np.zeros(0, int)
        every = np.concatenate([gt.frame, det.frame])
        for f in np.arange(every.min(), every.max() + 1) if len(every) else []:   # a gap ends a run
            g = gt.boxes[gt.frame == f]
            g_ids = gt.ids[gt.frame == f]
            d = det.boxes[det.frame == f]
            frames += 1
            matched_d = np.zeros(len(d), bool)
            matched_g = np.zeros(len(g), bool)
            err = np.full((len(g), 3), np.nan)
            for r, c in match_boxes(g, d, iou_threshold):
                matched_g[r] = matched_d[c] = True
                gh = g[r, 3]
                err[r] = ((d[c, 0] + d[c, 2] / 2 - g[r, 0] - g[r, 2] / 2) / gh,
                          (d[c, 1] + d[c, 3] - g[r, 1] - g[r, 3]) / gh, math.log(d[c, 3] / gh))
                dx.append(err[r, 0])
                dfoot.append(err[r, 1])
                dlogh.append(err[r, 2])
            hidden = hidden_fraction(g)
            bins = np.searchsorted(HIDDEN_EDGES, hidden, side='right')
            if fps:
                for i, hit, b, e in zip(g_ids, matched_g, bins, err):
                    people_seen.setdefault(int(i), {})[int(f)] = (bool(hit), int(b), e)
            visible = hidden <= 0.5
            visible_total += int(visible.sum())
            visible_hits += int((visible & matched_g).sum())
            people += len(g)
            np.add.at(bin_total, bins, 1)
            np.add.at(bin_hits, bins[matched_g], 1)
            fps_ = d[~matched_d]
            if len(fps_) and len(g):
                iou = box_iou(fps_, g)
                best = iou.argmax(axis=1)
                for j in np.flatnonzero(iou[np.arange(len(fps_)), best] >= NEAR_IOU):
                    b, gb = fps_[j], g[best[j]]
                    near_offsets.append(((b[0] + b[2] / 2 - gb[0] - gb[2] / 2) / gb[3],
                                         (b[1] + b[3] - gb[1] - gb[3]) / gb[3], math.log(b[3] / gb[3])))
            fp_count += len(fps_)
            # persistence: a false positive continues one of the previous frame's when their IoU >= 0.5
            run = np.ones(len(fps_), int)
            continued = np.zeros(len(previous_fp), bool)
            if len(fps_) and len(previous_fp):
                iou = box_iou(fps_, previous_fp)
                best = iou.argmax(axis=1)
                cont = iou[np.arange(len(fps_)), best] >= iou_threshold
                run[cont] = previous_run[best[cont]] + 1
                continued[best[cont]] = True
            fp_runs.extend(previous_run[~continued].tolist())
            previous_fp, previous_run = fps_, run
        fp_runs.extend(previous_run.tolist())

    def robust_std(v):
        v = np.asarray(v, float)
        return float(1.4826 * np.median(np.abs(v - np.median(v)))) if len(v) else 0.0
    recall_by_hidden = np.where(bin_total > 0, bin_hits / np.maximum(bin_total, 1), 0.0)
    # temporal structure: pairs (frame, frame + lag) of one person
    after = np.zeros((2, 2))          # [missed before, missed after] counts, same hidden bin
    pairs_e = []
    for lag, seen in lags:
        # errors about the sequence's own median: a sequence's constant offset (its annotation's box convention)
        # is not a person's error persisting, and pooling sequences would count it as one
        errs = [e for per_frame in seen.values() for hit, _, e in per_frame.values() if hit]
        centre = np.median(np.asarray(errs), axis=0) if errs else np.zeros(3)
        for per_frame in seen.values():
            for f, (hit, b, e) in per_frame.items():
                nxt = per_frame.get(f + lag)
                if nxt is None:
                    continue
                if nxt[1] == b:
                    after[int(not hit), int(not nxt[0])] += 1
                if hit and nxt[0]:
                    pairs_e.append((e - centre, nxt[2] - centre))
    miss_persistence = 0.0
    if after[0].sum() and after[1].sum():
        miss_persistence = float(np.clip(after[1, 1] / after[1].sum() - after[0, 1] / after[0].sum(), 0.0, 1.0))
    error_correlation = (0.0, 0.0, 0.0)
    if len(pairs_e) > 2:
        a = np.array([p[0] for p in pairs_e])
        b = np.array([p[1] for p in pairs_e])
        corr = []
        for k, v in enumerate((dx, dfoot, dlogh)):
            lim = 3.0 * max(robust_std(v), 1e-9)
            x, y = np.clip(a[:, k], -lim, lim), np.clip(b[:, k], -lim, lim)
            c = np.corrcoef(x, y)[0, 1] if x.std() > 0 and y.std() > 0 else 0.0
            corr.append(float(np.clip(c, 0.0, 1.0)))
        error_correlation = tuple(corr)
    return {'recall_visible': visible_hits / max(visible_total, 1),
            'recall_by_hidden': tuple(float(r) for r in recall_by_hidden),
            'fp_per_frame': (fp_count - len(near_offsets)) / max(frames, 1),
            'near_fp_per_person': len(near_offsets) / max(people, 1),
            'near_fp_offsets': np.asarray(near_offsets, float).reshape(-1, 3),
            'fp_mean_length': float(np.mean(fp_runs)) if fp_runs else 1.0,
            'sigma_x_rel': robust_std(dx), 'sigma_foot_rel': robust_std(dfoot),
            'sigma_log_height': robust_std(dlogh),
            'miss_persistence': miss_persistence, 'error_correlation': error_correlation,
            'correlation_interval': float(interval)}


def miss_runs(gt: MotTable, det: MotTable, fps: float, iou_threshold: float = 0.5) -> np.ndarray:
    """Seconds of each run of consecutive frames in which a ground-truth person (conf != 0) has no detection
    matched to it (optimal per frame on IoU, >= ``iou_threshold``); a run's frames are the person's own
    annotated frames, each worth its sequence's frame step (the median gap between frame numbers) / ``fps``."""
    gt = gt.select(gt.conf != 0)
    steps = np.diff(np.unique(gt.frame))
    frame_s = (float(np.median(steps)) if len(steps) else 1.0) / fps
    hit: Dict[int, List[Tuple[int, bool]]] = {}
    for f in np.unique(gt.frame):
        sel = gt.frame == f
        g, ids, d = gt.boxes[sel], gt.ids[sel], det.boxes[det.frame == f]
        matched = np.zeros(len(g), bool)
        matched[[r for r, _ in match_boxes(g, d, iou_threshold)]] = True
        for i, m in zip(ids, matched):
            hit.setdefault(int(i), []).append((int(f), bool(m)))
    runs = []
    for frames in hit.values():
        n = 0
        for _, m in sorted(frames):
            if not m:
                n += 1
            elif n:
                runs.append(n * frame_s)
                n = 0
        if n:
            runs.append(n * frame_s)
    return np.asarray(runs, float)


def synthetic_train_sets(data_root, noise: DetectionNoise, fps: float = 7.5, window: float = 60.0,
                         seed: int = 0) -> List[Tuple[Sequence, MotTable, MotTable, HomographyGround]]:
    """One synthetic sequence per train trajectory set that exists under data_root/trajectories (none when the
    folder is missing): (sequence, ground truth with world x, y, detections, camera ground model)."""
    from ..sim.world import load_obsmat
    out = []
    for k, rel in enumerate(TRAIN_TRAJECTORY_SETS):
        path = Path(data_root) / 'trajectories' / rel / 'obsmat.txt'
        if not path.is_file():
            continue
        tracks = load_obsmat(str(path))
        start = busiest_window(tracks, window)
        xy = np.concatenate([tr[(tr[:, 0] >= start) & (tr[:, 0] < start + window), 1:3] for tr in tracks.values()])
        camera = place_camera(xy)
        seq, gt, det = synthesize(f'synthetic:{rel}', tracks, camera, noise, fps, window, start, seed + k,
                                  path.parent)
        out.append((seq, gt, det, camera.ground_model()))
    return out


MIN_BANK_CROPS = 5   # an identity with fewer matched detections is not used (too few views to walk through)


def appearance_bank(real_sets, iou_threshold: float = 0.5) -> Tuple[List[np.ndarray], np.ndarray]:
    """From prepared real train sets ((sequence, ground truth, frames with embeddings), tune.prepare): per
    ground-truth person, the embeddings (K, D) of the detections matched to it (optimal per frame on IoU, >=
    ``iou_threshold``) in frame order, for persons with at least MIN_BANK_CROPS of them; and the embeddings of
    the unmatched detections (false positives; (M, D))."""
    identities: List[np.ndarray] = []
    false = []
    for k, (seq, gt, frames) in enumerate(real_sets):
        g_all = gt.select(gt.conf != 0)
        per_id: Dict[int, list] = {}
        for fd in frames:
            if fd.embeddings is None or not len(fd.boxes):
                continue
            g = g_all.select(g_all.frame == fd.frame)
            matched = np.zeros(len(fd.boxes), bool)
            for r, c in match_boxes(g.boxes, fd.boxes, iou_threshold):
                matched[c] = True
                per_id.setdefault(int(g.ids[r]), []).append(fd.embeddings[c])
            false.extend(fd.embeddings[~matched])
        identities.extend(np.asarray(v, float) for _, v in sorted(per_id.items()) if len(v) >= MIN_BANK_CROPS)
    dim = identities[0].shape[1] if identities else 0
    return identities, np.asarray(false, float).reshape(-1, dim)


def with_appearance(frames, detections: MotTable, bank: List[np.ndarray], false: np.ndarray, seed: int = 0):
    """The prepared frames of a synthetic sequence with an embedding per detection: the person of each
    detection (the id column of ``detections``, as ``synthesize`` writes it) is given one identity of ``bank``
    (a seeded permutation; identities are reused only when the sequence has more people than the bank), and
    its k-th detection takes that identity's embeddings in order, back and forth; a false positive (id < 0)
    takes a random row of ``false``. Frames are matched to the table by their boxes (prepare_detections copies
    them)."""
    if not bank:
        raise ValueError('with_appearance: the appearance bank is empty (no real train detection matched a person)')
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(bank))
    people = sorted(int(i) for i in np.unique(detections.ids) if i >= 0)
    identity = {pid: bank[order[k % len(bank)]] for k, pid in enumerate(people)}
    seen: Dict[int, int] = {}
    out = []
    for fd in frames:
        rows = np.flatnonzero(detections.frame == fd.frame)
        emb = np.zeros((len(fd.boxes), bank[0].shape[1]))
        for j, box in enumerate(fd.boxes):
            hit = rows[np.all(np.isclose(detections.boxes[rows], box), axis=1)]
            pid = int(detections.ids[hit[0]]) if len(hit) else -1
            if pid < 0:
                emb[j] = false[rng.integers(len(false))] if len(false) else bank[rng.integers(len(bank))][0]
                continue
            views = identity[pid]
            k = seen.get(pid, 0)
            seen[pid] = k + 1
            period = max(2 * len(views) - 2, 1)               # 0, 1, ..., K-1, K-2, ..., 1, 0, 1, ...
            i = k % period
            emb[j] = views[i if i < len(views) else period - i]
        out.append(replace(fd, embeddings=emb))
    return out
