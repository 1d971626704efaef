"""CLEAR MOT (Bernardin & Stiefelhagen 2008) accumulated frame by frame.

Two sets of definitions, chosen by ``definitions``:

``'devkit'`` (default): the MOTChallenge devkit as TrackEval implements it.
  - Matching per frame: one optimal assignment (Hungarian) that maximises
    ``1000 * [hypothesis was this object's match in the previous frame] + similarity`` over the
    matchable pairs: a match of the previous frame that is still within the threshold is kept,
    the rest is matched for the best total similarity.
  - "Previous frame" is the previous frame that had both objects and hypotheses: a frame with no
    ground truth or no hypothesis at all leaves the previous matches in place (as TrackEval).
  - IDSW: a matched object whose hypothesis differs from the one it was last matched to, any
    number of frames ago.
  - Frag: per object, the number of times its tracking (re)starts, minus one; any frame in which
    it is unmatched or absent interrupts it.
  - MT / PT / ML: tracked ratio > 80 % / >= 20 % and not MT / the rest.
  - MOTP: mean similarity of the matches (IoU; for points 1 - d / max_distance).

``'motmetrics'``: py-motmetrics 1.4.0 (``MOTAccumulator``), for comparison with numbers produced by it.
  - Matching per frame: first keep each object's last match (however long ago) when that
    hypothesis is present and within the threshold, objects in input order; then assign the rest
    for the maximum number of matches at the minimum total distance.
  - IDSW as above. Frag: per object, the number of tracked -> missed transitions between its first
    and last tracked frame, counted over the frames where it is present (absence is no gap).
  - MT / PT / ML: >= 80 % / [20 %, 80 %) / < 20 %. MOTP: mean distance (1 - IoU, or metres).

MOTA = 1 - (FN + FP + IDSW) / GT in both.

The accumulator works on integer indices (0, 1, 2, ... in order of appearance) for objects and
hypotheses; :class:`map_tracking.evaluation.Evaluator` maps the caller's ids onto them.
"""
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .similarity import FrameScores

DEFINITIONS = ('devkit', 'motmetrics')

_CONTINUATION_BONUS = 1000.0
# Added to every matchable pair's assignment score in the devkit matching so that a matchable pair
# of similarity 0 (a point exactly at max_distance) still beats a non-matchable one; IoU pairs have
# similarity >= min_iou > 0 and get no bonus, which keeps the devkit objective exact for boxes.
_POINT_MATCH_BONUS = 1e-6


@dataclass(frozen=True)
class ClearCounts:
    """Summable CLEAR MOT counts of one sequence (or several, see :meth:`__add__`)."""
    frames: int = 0
    tp: int = 0
    fn: int = 0
    fp: int = 0
    idsw: int = 0
    frag: int = 0
    mt: int = 0
    pt: int = 0
    ml: int = 0
    similarity_sum: float = 0.0   # over the matches (devkit MOTP numerator)
    distance_sum: float = 0.0     # over the matches (py-motmetrics MOTP numerator)
    # tracked -> missed transitions counted over the frames where the object is present only (absence is no
    # gap), whatever the definitions: the fragmentations a tracker causes when the ground truth drops an object
    # whenever nobody can see it (the simulated trials)
    frag_present: int = 0

    def __add__(self, other: 'ClearCounts') -> 'ClearCounts':
        return ClearCounts(*(getattr(self, f) + getattr(other, f) for f in self.__dataclass_fields__))


def _grow(array: np.ndarray, size: int, fill) -> np.ndarray:
    if size <= array.shape[0]:
        return array
    grown = np.full(max(size, 2 * array.shape[0]), fill, dtype=array.dtype)
    grown[:array.shape[0]] = array
    return grown


class ClearMotAccumulator:
    """CLEAR MOT state over one sequence; feed frames in order with :meth:`update`."""

    def __init__(self, definitions: str = 'devkit', point_matching: bool = False):
        if definitions not in DEFINITIONS:
            raise ValueError(f"definitions: got {definitions!r}, allowed: {', '.join(DEFINITIONS)}")
        self.definitions = definitions
        self._bonus = _POINT_MATCH_BONUS if point_matching else 0.0
        self._frames = self._tp = self._fn = self._fp = self._idsw = 0
        self._sim_sum = self._dist_sum = 0.0
        self._num_gt = 0
        self._gt_count = np.zeros(16, int)        # frames present
        self._matched_count = np.zeros(16, int)   # frames matched
        self._last_hyp = np.full(16, -1)          # hypothesis of the last match, ever (IDSW)
        # devkit: hypothesis of the match in the previous frame (-1: none); tracking (re)starts
        self._prev_step_hyp = np.full(16, -1)
        self._starts = np.zeros(16, int)
        # motmetrics: tracked before; inside a run of misses; fragments
        self._tracked_before = np.zeros(16, bool)
        self._in_miss_run = np.zeros(16, bool)
        self._frag = np.zeros(16, int)

    def _reserve(self, num_gt: int) -> None:
        if num_gt <= self._num_gt:
            return
        self._num_gt = num_gt
        self._gt_count = _grow(self._gt_count, num_gt, 0)
        self._matched_count = _grow(self._matched_count, num_gt, 0)
        self._last_hyp = _grow(self._last_hyp, num_gt, -1)
        self._prev_step_hyp = _grow(self._prev_step_hyp, num_gt, -1)
        self._starts = _grow(self._starts, num_gt, 0)
        self._tracked_before = _grow(self._tracked_before, num_gt, False)
        self._in_miss_run = _grow(self._in_miss_run, num_gt, False)
        self._frag = _grow(self._frag, num_gt, 0)

    def update(self, gt: np.ndarray, hyp: np.ndarray, scores: FrameScores):
        """One frame: object indices (N,), hypothesis indices (M,), their scores (N, M).

        Returns the matches as (object indices, hypothesis indices)."""
        gt = np.asarray(gt, dtype=int)
        hyp = np.asarray(hyp, dtype=int)
        if gt.size:
            self._reserve(int(gt.max()) + 1)
        self._frames += 1
        if self.definitions == 'devkit':
            rows, cols = self._match_devkit(gt, hyp, scores)
        else:
            rows, cols = self._match_motmetrics(gt, hyp, scores)
        mg, mh = gt[rows], hyp[cols]
        prev = self._last_hyp[mg]
        self._idsw += int(np.count_nonzero((prev >= 0) & (prev != mh)))
        self._last_hyp[mg] = mh
        self._gt_count[gt] += 1
        self._matched_count[mg] += 1
        self._tp += len(rows)
        self._fn += len(gt) - len(rows)
        self._fp += len(hyp) - len(rows)
        self._sim_sum += float(scores.similarity[rows, cols].sum()) if len(rows) else 0.0
        self._dist_sum += float(scores.distance[rows, cols].sum()) if len(rows) else 0.0
        self._update_motmetrics_frag(gt, mg)
        return mg, mh

    def _match_devkit(self, gt, hyp, scores):
        empty = np.zeros(0, int)
        if len(gt) == 0 or len(hyp) == 0:
            return empty, empty          # no reset of the previous-frame matches (TrackEval)
        continuing = hyp[None, :] == self._prev_step_hyp[gt][:, None]
        score = np.where(scores.matchable,
                         _CONTINUATION_BONUS * continuing + scores.similarity + self._bonus, 0.0)
        rows, cols = linear_sum_assignment(score, maximize=True)
        ok = scores.matchable[rows, cols]
        rows, cols = rows[ok], cols[ok]
        mg = gt[rows]
        was_tracked = self._prev_step_hyp[mg] >= 0
        self._starts[mg] += ~was_tracked
        self._prev_step_hyp[:] = -1
        self._prev_step_hyp[mg] = hyp[cols]
        return rows, cols

    def _match_motmetrics(self, gt, hyp, scores):
        n, m = len(gt), len(hyp)
        rows, cols = [], []
        if n and m:
            free_h = np.ones(m, bool)
            free_g = np.ones(n, bool)
            for i in range(n):            # 1. carry forward established correspondences, in order
                h_prev = self._last_hyp[gt[i]]
                if h_prev < 0:
                    continue
                js = np.flatnonzero(free_h & (hyp == h_prev))
                if js.size and scores.matchable[i, js[0]]:
                    free_g[i] = free_h[js[0]] = False
                    rows.append(i)
                    cols.append(js[0])
            # 2. the rest: most matches, then least total distance (invalid edges made expensive)
            valid = scores.matchable & free_g[:, None] & free_h[None, :]
            if valid.any():
                dist = scores.distance
                large = 2 * min(n, m) * (np.abs(dist[valid]).max() + 1) + 1
                r, c = linear_sum_assignment(np.where(valid, dist, large))
                ok = valid[r, c]
                rows.extend(r[ok])
                cols.extend(c[ok])
        rows = np.asarray(rows, dtype=int)
        cols = np.asarray(cols, dtype=int)
        return rows, cols

    def _update_motmetrics_frag(self, gt, matched_gt):
        n = self._num_gt
        tracked = np.zeros(n, bool)
        tracked[matched_gt] = True
        present = np.zeros(n, bool)
        present[gt] = True
        in_miss_run = self._in_miss_run[:n]      # views: the updates below write through
        tracked_before = self._tracked_before[:n]
        self._frag[:n] += tracked & in_miss_run
        in_miss_run[tracked] = False
        tracked_before[tracked] = True
        in_miss_run[present & ~tracked & tracked_before] = True

    def counts(self) -> ClearCounts:
        n = self._num_gt
        seen = self._gt_count[:n] > 0
        ratio = self._matched_count[:n][seen] / self._gt_count[:n][seen]
        if self.definitions == 'devkit':
            mt = int(np.count_nonzero(ratio > 0.8))
            pt = int(np.count_nonzero(ratio >= 0.2)) - mt
            frag = int(np.clip(self._starts[:n] - 1, 0, None).sum())
        else:
            mt = int(np.count_nonzero(ratio >= 0.8))
            pt = int(np.count_nonzero((ratio >= 0.2) & (ratio < 0.8)))
            frag = int(self._frag[:n].sum())
        return ClearCounts(frames=self._frames, tp=self._tp, fn=self._fn, fp=self._fp, idsw=self._idsw,
                           frag=frag, mt=mt, pt=pt, ml=int(seen.sum()) - mt - pt,
                           similarity_sum=self._sim_sum, distance_sum=self._dist_sum,
                           frag_present=int(self._frag[:n].sum()))
