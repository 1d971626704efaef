"""Identity metrics IDF1 / IDP / IDR (Ristani et al. 2016), as the MOTChallenge devkit and TrackEval.

Every object id is assigned to at most one hypothesis id for the whole sequence, by one optimal
assignment that maximises the number of frames in which the pair is matchable (within the
threshold); IDTP is that number, IDFN = all ground-truth detections - IDTP, IDFP = all hypothesis
detections - IDTP. (Minimising IDFN + IDFP over the square (N+M) problem of TrackEval is the same
optimum.) py-motmetrics defines them the same way.
"""
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .similarity import FrameScores


@dataclass(frozen=True)
class IdentityCounts:
    idtp: int = 0
    idfn: int = 0
    idfp: int = 0

    def __add__(self, other: 'IdentityCounts') -> 'IdentityCounts':
        return IdentityCounts(self.idtp + other.idtp, self.idfn + other.idfn, self.idfp + other.idfp)


class IdentityAccumulator:
    """Counts matchable (object, hypothesis) pairs per frame; solves the global assignment at the end."""

    def __init__(self):
        self._pairs = []          # int64 keys object << 32 | hypothesis, one entry per matchable pair-frame
        self._num_gt_dets = 0
        self._num_hyp_dets = 0

    def update(self, gt: np.ndarray, hyp: np.ndarray, scores: FrameScores) -> None:
        self._num_gt_dets += len(gt)
        self._num_hyp_dets += len(hyp)
        r, c = np.nonzero(scores.matchable)
        if r.size:
            self._pairs.append((np.asarray(gt, np.int64)[r] << 32) | np.asarray(hyp, np.int64)[c])

    def counts(self) -> IdentityCounts:
        idtp = 0
        if self._pairs:
            keys, n = np.unique(np.concatenate(self._pairs), return_counts=True)
            g_ids, g = np.unique(keys >> 32, return_inverse=True)
            h_ids, h = np.unique(keys & 0xFFFFFFFF, return_inverse=True)
            together = np.zeros((g_ids.size, h_ids.size))
            together[g, h] = n
            rows, cols = linear_sum_assignment(together, maximize=True)
            idtp = int(together[rows, cols].sum())
        return IdentityCounts(idtp, self._num_gt_dets - idtp, self._num_hyp_dets - idtp)
