"""HOTA (Luiten et al., IJCV 2021) as TrackEval computes it, averaged over 19 localisation thresholds.

For each alpha in 0.05, 0.10, ..., 0.95:
  - per frame, one optimal assignment maximising ``A(object, hypothesis) * similarity``, where A is
    the global alignment score of the two ids (their soft Jaccard over the whole sequence), and a
    pair counts as a true positive when its similarity >= alpha;
  - DetA = TP / (TP + FN + FP); AssA = mean over true positives of TPA / (TPA + FNA + FPA) of the
    pair; HOTA_alpha = sqrt(DetA * AssA); LocA = mean similarity of the true positives.
HOTA, DetA, AssA, LocA are the means over alpha. The matching needs the whole sequence (A is
global), so the accumulator keeps every frame's ids and similarities until :meth:`counts`.
"""
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from .similarity import FrameScores

ALPHAS = np.arange(0.05, 0.99, 0.05)
_EPS = np.finfo(float).eps


def _zeros():
    return np.zeros(len(ALPHAS))


@dataclass(frozen=True)
class HotaCounts:
    """Per-alpha sums; AssA, AssRe, AssPr and LocA are kept as sums over true positives so that
    sequences add up as TrackEval combines them (weighted by their true positives)."""
    tp: np.ndarray = field(default_factory=_zeros)
    fn: np.ndarray = field(default_factory=_zeros)
    fp: np.ndarray = field(default_factory=_zeros)
    ass_a_sum: np.ndarray = field(default_factory=_zeros)
    ass_re_sum: np.ndarray = field(default_factory=_zeros)
    ass_pr_sum: np.ndarray = field(default_factory=_zeros)
    loc_sum: np.ndarray = field(default_factory=_zeros)

    def __add__(self, other: 'HotaCounts') -> 'HotaCounts':
        return HotaCounts(*(getattr(self, f) + getattr(other, f) for f in self.__dataclass_fields__))

    def _per_tp(self, values):
        return values / np.maximum(1.0, self.tp)

    @property
    def det_a(self):
        return self.tp / np.maximum(1.0, self.tp + self.fn + self.fp)

    @property
    def det_re(self):
        return self.tp / np.maximum(1.0, self.tp + self.fn)

    @property
    def det_pr(self):
        return self.tp / np.maximum(1.0, self.tp + self.fp)

    @property
    def ass_a(self):
        return self._per_tp(self.ass_a_sum)

    @property
    def ass_re(self):
        return self._per_tp(self.ass_re_sum)

    @property
    def ass_pr(self):
        return self._per_tp(self.ass_pr_sum)

    @property
    def loc_a(self):
        return np.maximum(1e-10, self.loc_sum) / np.maximum(1e-10, self.tp)

    @property
    def hota(self):
        return np.sqrt(self.det_a * self.ass_a)


def _lookup(sorted_keys: np.ndarray, values: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """values[k] for each key (0 for keys not in sorted_keys)."""
    if sorted_keys.size == 0:
        return np.zeros(keys.shape)
    pos = np.clip(np.searchsorted(sorted_keys, keys), 0, sorted_keys.size - 1)
    return np.where(sorted_keys[pos] == keys, values[pos], 0.0)


class HotaAccumulator:

    def __init__(self):
        self._frames = []          # (object indices, hypothesis indices, similarity)

    def update(self, gt: np.ndarray, hyp: np.ndarray, scores: FrameScores) -> None:
        self._frames.append((np.asarray(gt, np.int64), np.asarray(hyp, np.int64),
                             np.asarray(scores.similarity, float)))

    def counts(self) -> HotaCounts:
        gt_count, hyp_count = {}, {}
        # Pass 1: soft co-occurrence of every id pair, normalised per frame (TrackEval's sim_iou).
        pair_keys, pair_w = [], []
        for gt, hyp, sim in self._frames:
            for ids, table in ((gt, gt_count), (hyp, hyp_count)):
                for i in ids.tolist():
                    table[i] = table.get(i, 0) + 1
            if gt.size == 0 or hyp.size == 0:
                continue
            denom = sim.sum(0)[None, :] + sim.sum(1)[:, None] - sim
            w = np.where(denom > _EPS, sim / np.where(denom > _EPS, denom, 1.0), 0.0)
            r, c = np.nonzero(w)
            pair_keys.append((gt[r] << 32) | hyp[c])
            pair_w.append(w[r, c])
        g_max = max(gt_count, default=-1) + 1
        h_max = max(hyp_count, default=-1) + 1
        g_cnt = np.zeros(g_max)
        g_cnt[list(gt_count)] = list(gt_count.values())
        h_cnt = np.zeros(h_max)
        h_cnt[list(hyp_count)] = list(hyp_count.values())
        if pair_keys:
            keys, inv = np.unique(np.concatenate(pair_keys), return_inverse=True)
            potential = np.bincount(inv, weights=np.concatenate(pair_w))
            kg, kh = keys >> 32, keys & 0xFFFFFFFF
            alignment = potential / (g_cnt[kg] + h_cnt[kh] - potential)
        else:
            keys = np.zeros(0, np.int64)
            alignment = np.zeros(0)

        # Pass 2: per-frame matching for the best alignment-weighted similarity, then thresholds.
        tp, fn, fp, loc = _zeros(), _zeros(), _zeros(), _zeros()
        matched_keys, matched_sim = [], []
        for gt, hyp, sim in self._frames:
            if gt.size == 0 or hyp.size == 0:
                fp += hyp.size
                fn += gt.size
                continue
            a = _lookup(keys, alignment, (gt[:, None] << 32) | hyp[None, :])
            rows, cols = linear_sum_assignment(a * sim, maximize=True)
            s = sim[rows, cols]
            ok = s[None, :] >= ALPHAS[:, None] - _EPS        # (alphas, matches)
            k = ok.sum(1)
            tp += k
            fn += gt.size - k
            fp += hyp.size - k
            loc += (ok * s[None, :]).sum(1)
            matched_keys.append((gt[rows] << 32) | hyp[cols])
            matched_sim.append(s)
        ass_a, ass_re, ass_pr = _zeros(), _zeros(), _zeros()
        if matched_keys:
            mk = np.concatenate(matched_keys)
            ms = np.concatenate(matched_sim)
            for a_i, alpha in enumerate(ALPHAS):
                sel = ms >= alpha - _EPS
                if not sel.any():
                    continue
                pk, n = np.unique(mk[sel], return_counts=True)
                gc, hc = g_cnt[pk >> 32], h_cnt[pk & 0xFFFFFFFF]
                ass_a[a_i] = np.sum(n * n / np.maximum(1.0, gc + hc - n))
                ass_re[a_i] = np.sum(n * n / np.maximum(1.0, gc))
                ass_pr[a_i] = np.sum(n * n / np.maximum(1.0, hc))
        return HotaCounts(tp, fn, fp, ass_a, ass_re, ass_pr, loc)
