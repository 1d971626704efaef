"""The evaluator: feed it frame by frame, read CLEAR MOT, identity and HOTA metrics at the end.

    ev = Evaluator(EvaluatorConfig(matching='distance', max_distance=1.0))
    for stamp, gt_ids, gt_xy, hyp_ids, hyp_xy in frames:
        ev.update(stamp, gt_ids, gt_xy, hyp_ids, hyp_xy)
    print(ev.result().mota)

ROS-free and clock-free: the caller passes each frame's stamp (seconds) or frame number, which
must increase strictly. Ids are any hashable values (ints, strings), unique within a frame.
"""
from dataclasses import dataclass
from typing import Hashable, List, Mapping, Optional, Tuple

import numpy as np

from .clear_mot import DEFINITIONS, ClearCounts, ClearMotAccumulator
from .hota import HotaAccumulator, HotaCounts
from .identity import IdentityAccumulator, IdentityCounts
from .similarity import FrameScores, distance_scores, iou_scores

MATCHINGS = ('distance', 'iou')


class ConfigError(ValueError):
    """A configuration value the evaluator cannot use; the message names key, value and what is allowed."""


class InputError(ValueError):
    """A frame the evaluator cannot use (wrong shapes, duplicate ids, non-finite values, old stamp)."""


@dataclass(frozen=True)
class EvaluatorConfig:
    # 'distance': positions (N, 2) or (N, 3) in one metric frame (the map frame), metres;
    # 'iou': image boxes (N, 4) as (x, y, w, h), pixels.
    matching: str = 'distance'
    max_distance: float = 1.0     # m; a pair matches when distance <= max_distance (matching='distance')
    min_iou: float = 0.5          # a pair matches when IoU >= min_iou (matching='iou')
    # 'devkit': MOTChallenge devkit / TrackEval definitions; 'motmetrics': py-motmetrics 1.4.0's.
    definitions: str = 'devkit'
    # HOTA needs every frame kept until result(); switch it off for very long unattended runs.
    hota: bool = True

    def __post_init__(self):
        if self.matching not in MATCHINGS:
            raise ConfigError(f"matching: got {self.matching!r}, allowed: {', '.join(MATCHINGS)}")
        if self.definitions not in DEFINITIONS:
            raise ConfigError(f"definitions: got {self.definitions!r}, allowed: {', '.join(DEFINITIONS)}")
        if not (isinstance(self.max_distance, (int, float)) and np.isfinite(self.max_distance)
                and self.max_distance > 0):
            raise ConfigError(f"max_distance: expected metres > 0, got {self.max_distance!r}")
        if not (isinstance(self.min_iou, (int, float)) and 0 < self.min_iou <= 1):
            raise ConfigError(f"min_iou: expected a value in (0, 1], got {self.min_iou!r}")

    @property
    def threshold(self) -> float:
        return float(self.max_distance if self.matching == 'distance' else self.min_iou)


@dataclass(frozen=True)
class MotResult:
    """Metrics of one sequence, or of several added with ``+`` (counts summed as TrackEval does)."""
    config: EvaluatorConfig
    clear: ClearCounts
    identity: IdentityCounts
    hota_counts: Optional[HotaCounts]

    def __add__(self, other: 'MotResult') -> 'MotResult':
        if (self.config.matching, self.config.definitions) != (other.config.matching, other.config.definitions):
            raise ValueError('cannot combine results of different matching or definitions')
        hota = (self.hota_counts + other.hota_counts
                if self.hota_counts is not None and other.hota_counts is not None else None)
        return MotResult(self.config, self.clear + other.clear, self.identity + other.identity, hota)

    # --- CLEAR MOT --------------------------------------------------------------------------------
    @property
    def num_gt_dets(self) -> int:
        return self.clear.tp + self.clear.fn

    @property
    def num_hyp_dets(self) -> int:
        return self.clear.tp + self.clear.fp

    @property
    def num_gt_ids(self) -> int:
        return self.clear.mt + self.clear.pt + self.clear.ml

    @property
    def mota(self) -> float:
        """1 - (FN + FP + IDSW) / GT, written as TrackEval does: (TP - FP - IDSW) / max(1, GT)."""
        c = self.clear
        return (c.tp - c.fp - c.idsw) / max(1, c.tp + c.fn)

    @property
    def moda(self) -> float:
        c = self.clear
        return (c.tp - c.fp) / max(1, c.tp + c.fn)

    @property
    def motp(self) -> float:
        """devkit: mean similarity of the matches (IoU, or 1 - d / max_distance), higher is better;
        motmetrics: mean distance of the matches (1 - IoU, or metres), lower is better."""
        c = self.clear
        total = c.similarity_sum if self.config.definitions == 'devkit' else c.distance_sum
        return total / max(1, c.tp)

    @property
    def mean_distance(self) -> float:
        """Mean distance of the matches: metres (matching='distance') or 1 - IoU; NaN without matches."""
        return self.clear.distance_sum / self.clear.tp if self.clear.tp else float('nan')

    @property
    def recall(self) -> float:
        return self.clear.tp / max(1, self.num_gt_dets)

    @property
    def precision(self) -> float:
        return self.clear.tp / max(1, self.num_hyp_dets)

    # --- identity ---------------------------------------------------------------------------------
    @property
    def idf1(self) -> float:
        i = self.identity
        return i.idtp / max(1.0, i.idtp + 0.5 * i.idfp + 0.5 * i.idfn)

    @property
    def idp(self) -> float:
        return self.identity.idtp / max(1, self.identity.idtp + self.identity.idfp)

    @property
    def idr(self) -> float:
        return self.identity.idtp / max(1, self.identity.idtp + self.identity.idfn)

    # --- HOTA (NaN when switched off) -------------------------------------------------------------
    def _hota_mean(self, name: str) -> float:
        return float(np.mean(getattr(self.hota_counts, name))) if self.hota_counts is not None else float('nan')

    @property
    def hota(self) -> float:
        return self._hota_mean('hota')

    @property
    def det_a(self) -> float:
        return self._hota_mean('det_a')

    @property
    def ass_a(self) -> float:
        return self._hota_mean('ass_a')

    @property
    def loc_a(self) -> float:
        return self._hota_mean('loc_a')

    def summary(self) -> dict:
        """The headline numbers (ratios in [0, 1], counts as ints)."""
        c = self.clear
        return {'IDF1': self.idf1, 'IDP': self.idp, 'IDR': self.idr, 'Rcll': self.recall,
                'Prcn': self.precision, 'GT': self.num_gt_ids, 'MT': c.mt, 'PT': c.pt, 'ML': c.ml,
                'FP': c.fp, 'FN': c.fn, 'IDs': c.idsw, 'FM': c.frag, 'MOTA': self.mota,
                'MOTP': self.motp, 'HOTA': self.hota, 'DetA': self.det_a, 'AssA': self.ass_a,
                'LocA': self.loc_a, 'Frames': c.frames,
                **({'Dist[m]': self.mean_distance} if self.config.matching == 'distance' else {})}


_COUNT_KEYS = ('GT', 'MT', 'PT', 'ML', 'FP', 'FN', 'IDs', 'FM', 'Frames')
_METRE_KEYS = ('Dist[m]',)


def format_table(results: Mapping[str, MotResult], percent: bool = True) -> str:
    """A plain-text table, one row per named result (ratios in percent unless ``percent=False``;
    distances in metres)."""
    rows = [(name, r.summary()) for name, r in results.items()]
    if not rows:
        return ''
    keys = list(rows[0][1])
    name_w = max(len('sequence'), *(len(n) for n, _ in rows))

    def cell(r, k, v):
        if k in _COUNT_KEYS:
            return str(int(v))
        if np.isnan(v):
            return '-'
        if k in _METRE_KEYS or (k == 'MOTP' and r.config.matching == 'distance'
                                and r.config.definitions == 'motmetrics'):
            return f'{v:.3f}'        # metres, never scaled
        return f'{100 * v:.1f}' if percent else f'{v:.6f}'

    table = [['sequence'] + keys] + [[n] + [cell(results[n], k, s[k]) for k in keys] for n, s in rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(keys) + 1)]
    widths[0] = name_w
    return '\n'.join(' '.join(v.ljust(w) if i == 0 else v.rjust(w) for i, (v, w) in enumerate(zip(r, widths)))
                     for r in table)


def _id_list(ids) -> list:
    """Ids as a list of plain Python values (numpy scalars become ints / strings)."""
    if isinstance(ids, (list, tuple)):
        return [i.item() if isinstance(i, np.generic) else i for i in ids]
    return np.asarray(ids).reshape(-1).tolist()


class Evaluator:
    """Accumulates one sequence; see the module docstring."""

    def __init__(self, config: EvaluatorConfig = EvaluatorConfig()):
        self.config = config
        self._clear = ClearMotAccumulator(config.definitions, point_matching=config.matching == 'distance')
        self._identity = IdentityAccumulator()
        self._hota = HotaAccumulator() if config.hota else None
        self._gt_index = {}
        self._hyp_index = {}
        self._last_stamp = None

    @property
    def frames(self) -> int:
        return self._clear.counts().frames

    @staticmethod
    def _indices(ids: List[Hashable], table: dict) -> np.ndarray:
        out = np.empty(len(ids), np.int64)
        for k, i in enumerate(ids):
            idx = table.get(i)
            if idx is None:
                idx = table[i] = len(table)
            out[k] = idx
        return out

    def _data(self, data, n: int, what: str) -> np.ndarray:
        a = np.asarray(data, dtype=float)
        if n == 0 and a.size == 0:
            return a.reshape(0, 4 if self.config.matching == 'iou' else 2)
        if a.ndim != 2 or a.shape[0] != n:
            raise InputError(f'{what}: expected one row per id ({n}), got an array of shape {a.shape}')
        if self.config.matching == 'iou' and a.shape[1] != 4:
            raise InputError(f'{what}: matching=iou expects boxes (x, y, w, h), got {a.shape[1]} columns')
        if self.config.matching == 'distance' and a.shape[1] not in (2, 3):
            raise InputError(f'{what}: matching=distance expects positions (x, y[, z]) in metres, '
                             f'got {a.shape[1]} columns')
        if not np.isfinite(a).all():
            raise InputError(f'{what}: contains NaN or infinite values')
        return a

    def scores(self, gt_data, hyp_data) -> FrameScores:
        """The similarity of one frame's ground truth and hypotheses under this evaluator's matching."""
        if self.config.matching == 'iou':
            return iou_scores(gt_data, hyp_data, self.config.min_iou)
        return distance_scores(gt_data, hyp_data, self.config.max_distance)

    def update(self, stamp: float, gt_ids, gt_data, hyp_ids, hyp_data) -> List[Tuple[Hashable, Hashable]]:
        """Add one frame: ground-truth ids and positions/boxes, hypothesis ids and positions/boxes.

        Returns the frame's CLEAR MOT matches as (ground-truth id, hypothesis id) pairs. Raises
        InputError (and changes nothing) for malformed input."""
        gt_ids, hyp_ids = _id_list(gt_ids), _id_list(hyp_ids)
        g = self._data(gt_data, len(gt_ids), 'ground truth')
        h = self._data(hyp_data, len(hyp_ids), 'hypotheses')
        if g.size and h.size and g.shape[1] != h.shape[1]:
            raise InputError(f'ground truth has {g.shape[1]} columns, hypotheses {h.shape[1]}')
        return self.update_scores(stamp, gt_ids, hyp_ids, self.scores(g, h))

    def update_scores(self, stamp: float, gt_ids, hyp_ids, scores: FrameScores) -> List[Tuple[Hashable, Hashable]]:
        """As :meth:`update`, with the frame's similarity already computed (rows = gt, columns = hyp)."""
        gt_ids, hyp_ids = _id_list(gt_ids), _id_list(hyp_ids)
        n, m = len(gt_ids), len(hyp_ids)
        if any(np.shape(a) != (n, m) for a in (scores.similarity, scores.matchable, scores.distance)):
            raise InputError(f'scores: expected ({n}, {m}) arrays')
        try:
            t = float(stamp)
        except (TypeError, ValueError):
            t = float('nan')
        if not np.isfinite(t):
            raise InputError(f'stamp: expected a finite number (seconds or a frame number), got {stamp!r}')
        if self._last_stamp is not None and not t > self._last_stamp:
            raise InputError(f'stamp {stamp!r} does not follow the previous frame {self._last_stamp!r}')
        for ids, what in ((gt_ids, 'ground-truth'), (hyp_ids, 'hypothesis')):
            if len(set(ids)) != len(ids):
                raise InputError(f'{what} ids must be unique within a frame, got {list(ids)!r}')
        self._last_stamp = t
        g = self._indices(gt_ids, self._gt_index)
        h = self._indices(hyp_ids, self._hyp_index)
        mg, mh = self._clear.update(g, h, scores)
        self._identity.update(g, h, scores)
        if self._hota is not None:
            self._hota.update(g, h, scores)
        gt_of = {v: k for k, v in zip(gt_ids, g.tolist())}
        hyp_of = {v: k for k, v in zip(hyp_ids, h.tolist())}
        return [(gt_of[a], hyp_of[b]) for a, b in zip(mg.tolist(), mh.tolist())]

    def result(self) -> MotResult:
        return MotResult(self.config, self._clear.counts(), self._identity.counts(),
                         self._hota.counts() if self._hota is not None else None)
