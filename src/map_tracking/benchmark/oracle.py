"""The detection ceiling and the loss breakdown of the benchmark (ROS-free).

``oracle_tracks``: what a perfect tracker would output from a set of detections, mapped to the ground exactly
as the benchmark maps them (``prepare_detections``): in each frame, the detections are assigned one-to-one to
the ground-truth people within ``max_distance`` (optimal assignment on ground distance), each assigned
detection is output at its own ground position with the id of its person, every other detection is dropped.
Scored by the same code (``score_world``) it gives the ceiling of MOTA / IDF1 on those detections (FP = 0,
IDs = 0; the misses are the people no detection reaches). ``interpolate=True`` adds ideal gap filling: every
gap between two assigned frames of a person is filled by linear interpolation of the two detections'
positions (scored like every other row: a filled point > 1 m from the person is a miss and a false positive).

``loss_breakdown``: where a tracker's output loses against that ceiling, counted per ground-truth row and per
output row, from the per-detection fate the tracker reports (``run_tracker(..., record=True)``):

- ``FN no det``: no detection within ``max_distance`` of the person in that frame (the ceiling's misses);
  ``of which inside a track gap`` -- the person has assigned detections before and after (what gap filling
  or coasting could recover);
- ``FN det unconfirmed``: the person's detection fed a track that was never confirmed (a tentative track
  deleted before n_init hits) or was not output (a tentative frame);
- ``FN det other``: the person's detection fed an output track, but the evaluator did not match that row to
  the person (its filtered position > max_distance away, or the row was matched to another person);
- ``FP no gt``: output rows with no ground-truth person within max_distance (a false detection confirmed, or
  a position the filter pulled away); ``FP near gt``: output rows near a person but not matched (a second
  track on one person, an identity conflict);
- ``IDs``, ``FM``: the evaluator's.

``identity_breakdown``: how the tracks carry identity, from the same per-detection fates, each detection given
its person by the ceiling's assignment: ``person switches`` -- a track's detections change person and stay
with the new one for at least 3 detections; ``off the main track`` -- detections of a person that fed an output
track other than the one that holds most of that person's detections (a second track on the person, a
fragment not joined).
"""
from typing import Dict, List, Optional

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..evaluation.mot_io import MotTable, mot_frames


def _gt_by_frame(gt: MotTable, world_gt: str = 'all') -> Dict[int, tuple]:
    """frame -> (gt ids, gt world (N, 2)) with the benchmark's world-gt filtering, finite rows only."""
    empty = MotTable(np.zeros(0), np.zeros(0, np.int64), np.zeros((0, 4)), np.zeros((0, 2)), np.zeros(0),
                     None, 'mot15')
    out = {}
    for frame, gi, gd, _, _ in mot_frames(gt, empty, world=True, preprocess=world_gt == 'devkit'):
        ok = np.isfinite(gd).all(axis=1)
        out[int(frame)] = (np.asarray(gi)[ok], np.asarray(gd, float)[ok])
    return out


def assign_detections(gt_ids: np.ndarray, gt_xy: np.ndarray, det_xy: np.ndarray, max_distance: float):
    """One frame: optimal one-to-one assignment of detections to people within max_distance.
    Returns a list of (gt index, det index)."""
    if len(gt_ids) == 0 or len(det_xy) == 0:
        return []
    d = np.linalg.norm(gt_xy[:, None, :] - det_xy[None, :, :2], axis=2)
    big = 1e6
    cost = np.where(d <= max_distance, d, big)
    r, c = linear_sum_assignment(cost)
    return [(int(i), int(j)) for i, j in zip(r, c) if cost[i, j] < big]


def oracle_assignment(gt: MotTable, frames, max_distance: float = 1.0, world_gt: str = 'all'
                      ) -> Dict[int, Dict[int, int]]:
    """frame -> {det index: gt id} for the prepared detections (FrameDetections list)."""
    gtf = _gt_by_frame(gt, world_gt)
    out = {}
    for fd in frames:
        gi, gxy = gtf.get(int(fd.frame), (np.zeros(0), np.zeros((0, 2))))
        out[int(fd.frame)] = {j: int(gi[i]) for i, j in assign_detections(gi, gxy, fd.positions, max_distance)}
    return out


def oracle_tracks(gt: MotTable, frames, max_distance: float = 1.0, world_gt: str = 'all',
                  interpolate: bool = False) -> MotTable:
    """The perfect tracker's output on these detections (see the module doc) as a MOT15 table."""
    from .mot_benchmark import rows_to_table
    assign = oracle_assignment(gt, frames, max_distance, world_gt)
    rows = []
    for fd in frames:
        for j, gid in assign[int(fd.frame)].items():
            rows.append((int(fd.frame), gid, fd.boxes[j].astype(float), fd.positions[j, :2].astype(float)))
    if interpolate:
        rows = interpolate_rows(rows, 10 ** 9, [fd.frame for fd in frames])
    return rows_to_table(rows)


def loss_breakdown(gt: MotTable, frames, hyp: MotTable, record: List[tuple], max_distance: float = 1.0,
                   world_gt: str = 'all') -> Dict[str, int]:
    """Counts (see the module doc). ``record``: (frame, det index, track id) for every detection the tracker
    associated or turned into a track (run_tracker's record)."""
    from ..evaluation.evaluator import Evaluator, EvaluatorConfig
    assign = oracle_assignment(gt, frames, max_distance, world_gt)
    gtf = _gt_by_frame(gt, world_gt)
    track_of = {(f, j): t for f, j, t in record}
    out_ids = {}
    for f, tid in zip(hyp.frame.astype(int), hyp.ids.astype(int)):
        out_ids.setdefault(int(f), set()).add(int(tid))
    # which (frame, gt id) the evaluator matched, and to which hyp id
    ev = Evaluator(EvaluatorConfig(matching='distance', max_distance=max_distance, hota=False))
    matched: Dict[tuple, int] = {}
    unmatched_hyp = []
    for frame, gi, gd, hi, hd in mot_frames(gt, hyp, world=True, preprocess=world_gt == 'devkit'):
        okg = np.isfinite(gd).all(axis=1)
        okh = np.isfinite(hd).all(axis=1)
        gi, gd, hi, hd = np.asarray(gi)[okg], gd[okg], np.asarray(hi)[okh], hd[okh]
        pairs = ev.update(frame, gi.tolist(), gd, hi.tolist(), hd)
        for g, h in pairs:
            matched[(int(frame), int(g))] = int(h)
        used = {int(h) for _, h in pairs}
        for k, h in enumerate(hi):
            if int(h) not in used:
                near = len(gd) and np.min(np.linalg.norm(gd - hd[k], axis=1)) <= max_distance
                unmatched_hyp.append(bool(near))
    res = ev.result().summary()
    # gt rows with an assigned detection, per person: the span of frames with one
    det_of = {}
    for f, a in assign.items():
        for j, gid in a.items():
            det_of[(f, gid)] = j
    span = {}
    for (f, gid) in det_of:
        lo, hi_ = span.get(gid, (f, f))
        span[gid] = (min(lo, f), max(hi_, f))
    counts = {'GT': 0, 'TP': 0, 'FN': 0, 'FN no det': 0, 'FN no det, inside a track gap': 0,
              'FN det unconfirmed': 0, 'FN det other': 0, 'FP': len(unmatched_hyp),
              'FP no gt': int(sum(not n for n in unmatched_hyp)), 'FP near gt': int(sum(unmatched_hyp)),
              'IDs': int(res['IDs']), 'FM': int(res['FM'])}
    for f, (gi, _) in gtf.items():
        for gid in gi:
            gid = int(gid)
            counts['GT'] += 1
            if (f, gid) in matched:
                counts['TP'] += 1
                continue
            counts['FN'] += 1
            if (f, gid) not in det_of:
                counts['FN no det'] += 1
                s = span.get(gid)
                if s is not None and s[0] < f < s[1]:
                    counts['FN no det, inside a track gap'] += 1
                continue
            t = track_of.get((f, det_of[(f, gid)]))
            if t is None or t not in out_ids.get(f, ()):
                counts['FN det unconfirmed'] += 1
            else:
                counts['FN det other'] += 1
    return counts


def identity_breakdown(gt: MotTable, frames, hyp: MotTable, record: List[tuple], max_distance: float = 1.0,
                       world_gt: str = 'all', min_run: int = 3) -> Dict[str, int]:
    """Counts (see the module doc); ``record`` as for loss_breakdown, with the output's final track ids."""
    who = oracle_assignment(gt, frames, max_distance, world_gt)
    out_ids = set(int(t) for t in hyp.ids)
    people_of: Dict[int, list] = {}
    per_person: Dict[int, Dict[int, int]] = {}
    for f, j, t in sorted(record):
        p = who.get(int(f), {}).get(int(j))
        if p is None:
            continue
        people_of.setdefault(int(t), []).append(p)
        if int(t) in out_ids:
            counts = per_person.setdefault(p, {})
            counts[int(t)] = counts.get(int(t), 0) + 1
    switches = 0
    for people in people_of.values():
        runs: List[list] = []
        for p in people:
            if runs and runs[-1][0] == p:
                runs[-1][1] += 1
            else:
                runs.append([p, 1])
        kept = [p for p, n in runs if n >= min_run]
        switches += sum(1 for a, b in zip(kept, kept[1:]) if a != b)
    off_main = sum(sum(c.values()) - max(c.values()) for c in per_person.values() if c)
    return {'person switches': int(switches), 'off the main track': int(off_main)}




def _rows_by_track(rows) -> Dict[int, list]:
    """Output rows (frame, track id, box, position) grouped by track id, each track's in frame order."""
    by_id: Dict[int, list] = {}
    for r in rows:
        by_id.setdefault(r[1], []).append(r)
    for rs in by_id.values():
        rs.sort(key=lambda r: r[0])
    return by_id


def interpolate_rows(rows, max_gap_frames: int, frames: Optional[List[int]] = None):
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


__all__ = ['assign_detections', 'oracle_assignment', 'oracle_tracks', 'loss_breakdown', 'identity_breakdown', 'interpolate_rows']
