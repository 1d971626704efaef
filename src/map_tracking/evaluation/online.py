"""Online evaluation of a running tracker against the simulator's ground truth (ROS-free part of the
``mot_evaluator`` node; see evaluation/node.py).

    ev = OnlineEvaluation(OnlineEvalConfig(max_distance=1.0))
    ev.add_ground_truth(stamp, ids, xyz, visible)          # every ground_truth message (map frame)
    ev.add_tracks(stamp, ids, xyz, confirmed)               # every tracks message (map frame)
    ev.result()                                             # MotResult (CLEAR MOT, IDF1, HOTA)

Pairing: each tracks message is evaluated at ITS stamp against the ground truth linearly interpolated
between the two ground-truth messages around that stamp (people walk smoothly; the simulator publishes
ground truth at its camera rate). A tracks message is held back until ground truth at or after its stamp
has arrived and the next tracks message (another stamp) has come, since the tracker may publish several
messages of one stamp (one per camera batch): the last of them is scored. Call flush() at the end. It is
skipped (counted, with a reason) when the bracketing ground-truth samples are more than
``max_gap`` apart, when it is older than all kept ground truth, or when its stamp does not increase.

What counts:
* ground truth: only people visible to some camera at that instant (``visible``; in the ROS message
  Track.last_camera non-empty) must be tracked;
* hypotheses: CONFIRMED tracks only (``confirmed_only``);
* a track whose nearest ground-truth person is an invisible one within ``max_distance`` (and no visible
  one is nearer) is ignored rather than counted as a false positive (``ignore_invisible``): a tracker
  rightly keeps a person for a moment after they walk into a blind spot (the MOTChallenge devkit removes
  hypotheses matched to distractors the same way).
Matching is by Euclidean distance in the ground plane (x, y of the map frame), ``max_distance`` metres.
"""
import bisect
import collections
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..params import Param, ParamTable
from .evaluator import Evaluator, EvaluatorConfig, MotResult


@dataclass
class OnlineEvalConfig:
    max_distance: float = 1.0        # m, match threshold (3D MOT 2015 benchmark)
    max_gap: float = 0.5             # s, largest spacing of the two ground-truth samples used to interpolate
    history: float = 10.0            # s of ground truth kept for pairing
    confirmed_only: bool = True
    ignore_invisible: bool = True
    hota: bool = True

    def validate(self) -> None:
        for key, ok, allowed in (('max_distance', self.max_distance > 0, '> 0'),
                                 ('max_gap', self.max_gap > 0, '> 0'),
                                 ('history', self.history > self.max_gap, '> max_gap')):
            if not ok:
                raise ValueError(f'{key}: got {getattr(self, key)!r}, allowed: {allowed}')


_E = OnlineEvalConfig
# The mot_evaluator node's private parameters, in the order of config/mot_evaluator.yaml (which documents each in
# full; a test checks that the two agree). Matching defaults are OnlineEvalConfig's; duration, output_dir,
# summary_period and rate_topics are the adapter's (evaluation/node.py).
MOT_EVALUATOR_PARAMS = ParamTable('mot_evaluator', 'config/mot_evaluator.yaml', [
    Param('duration', 'float', 0.0, 'ROS time after which the results are written and the node ends; 0 = until '
          'shutdown', 's', low=0.0),
    Param('output_dir', 'str', '/tmp/map_tracking_eval', 'folder for metrics.txt, metrics.json, trajectories.png',
          nonempty=True, expect='a directory path'),
    Param('summary_period', 'float', 5.0, 'ROS time between two ~summary messages', 's', low=0.0, low_open=True),
    Param('max_distance', 'float', _E.max_distance, 'a track matches a person within this distance', 'm',
          low=0.0, low_open=True),
    Param('max_gap', 'float', _E.max_gap, 'largest spacing of the two ground-truth messages interpolated', 's',
          low=0.0, low_open=True),
    Param('confirmed_only', 'bool', _E.confirmed_only, 'score CONFIRMED tracks only'),
    Param('ignore_invisible', 'bool', _E.ignore_invisible, 'ignore tracks on people no camera sees'),
    Param('rate_topics', 'str_list', ['front/color/image_raw', 'back/color/image_raw', 'sim_detector/rgbd',
                                      'sim_detector/detections', 'detections', 'tracks'],
          'topics whose achieved rate is reported', expect='a list of topics'),
])


@dataclass
class GroundTruthSample:
    stamp: float
    ids: List[int]
    xyz: np.ndarray       # (N, 3)
    visible: np.ndarray   # (N,) bool


class GroundTruthBuffer:
    """Ground-truth samples in stamp order, interpolated at any stamp inside them."""

    def __init__(self, history: float = 10.0):
        self.history = history
        self.samples: List[GroundTruthSample] = []
        self._stamps: List[float] = []

    def add(self, sample: GroundTruthSample) -> None:
        if self._stamps and sample.stamp <= self._stamps[-1]:
            if sample.stamp < self._stamps[-1] - self.history:   # time jumped back (bag loop): start over
                self.samples, self._stamps = [], []
            else:
                return   # duplicate or out of order: keep the first
        self.samples.append(sample)
        self._stamps.append(sample.stamp)
        while self._stamps and self._stamps[0] < sample.stamp - self.history:
            self.samples.pop(0)
            self._stamps.pop(0)

    @property
    def newest(self) -> Optional[float]:
        return self._stamps[-1] if self._stamps else None

    def at(self, stamp: float, max_gap: float) -> Tuple[Optional[GroundTruthSample], str]:
        """(sample at stamp, '') or (None, reason)."""
        if not self._stamps:
            return None, 'no ground truth yet'
        i = bisect.bisect_left(self._stamps, stamp)
        if i < len(self._stamps) and abs(self._stamps[i] - stamp) < 1e-9:
            return self.samples[i], ''
        if i == 0:
            return None, 'older than the kept ground truth'
        if i == len(self._stamps):
            return None, 'newer than the ground truth'
        a, b = self.samples[i - 1], self.samples[i]
        if b.stamp - a.stamp > max_gap:
            return None, f'ground truth gap of {b.stamp - a.stamp:.2f} s'
        w = (stamp - a.stamp) / (b.stamp - a.stamp)
        near = a if w < 0.5 else b
        index_b = {k: j for j, k in enumerate(b.ids)}
        ids, xyz, visible = [], [], []
        for j, k in enumerate(a.ids):
            if k in index_b:
                ids.append(k)
                xyz.append((1 - w) * a.xyz[j] + w * b.xyz[index_b[k]])
                visible.append(bool((a if near is a else b).visible[j if near is a else index_b[k]]))
        return GroundTruthSample(stamp, ids, np.asarray(xyz, float).reshape(-1, 3),
                                 np.asarray(visible, bool)), ''


class OnlineEvaluation:
    """Pairs tracks with ground truth (see the module docstring) and feeds the Evaluator."""

    def __init__(self, config: Optional[OnlineEvalConfig] = None, record_matches: bool = False):
        """``record_matches``: keep, per scored frame, (stamp, the visible ground-truth ids, {ground-truth id:
        track id} of its matches) in ``matches`` (for diagnoses such as trials.visible_fragmentation_causes)."""
        self.config = config or OnlineEvalConfig()
        self.matches: Optional[List[Tuple[float, List[int], Dict[int, int]]]] = [] if record_matches else None
        self.config.validate()
        self.evaluator = Evaluator(EvaluatorConfig(matching='distance', max_distance=self.config.max_distance,
                                                   hota=self.config.hota))
        self.gt = GroundTruthBuffer(self.config.history)
        self.waiting: collections.deque = collections.deque()   # tracks messages waiting for ground truth
        self.skipped: Dict[str, int] = collections.Counter()
        self.last_stamp: Optional[float] = None
        self.evaluated = 0
        self.ignored_hypotheses = 0
        # Trajectories for the plot: id -> list of (t, x, y).
        self.gt_paths: Dict[int, List[Tuple[float, float, float]]] = collections.defaultdict(list)
        self.track_paths: Dict[int, List[Tuple[float, float, float]]] = collections.defaultdict(list)

    def add_ground_truth(self, stamp: float, ids: Sequence[int], xyz, visible) -> None:
        xyz = np.asarray(xyz, float).reshape(-1, 3)
        sample = GroundTruthSample(float(stamp), [int(i) for i in ids], xyz, np.asarray(visible, bool).reshape(-1))
        if len(sample.ids) != len(xyz) or len(sample.visible) != len(xyz):
            raise ValueError(f'ground truth: {len(sample.ids)} ids, {len(xyz)} positions, '
                             f'{len(sample.visible)} visibility flags')
        self.gt.add(sample)
        for i, p in zip(sample.ids, xyz):
            self.gt_paths[i].append((sample.stamp, float(p[0]), float(p[1])))
        self._drain()

    def add_tracks(self, stamp: float, ids: Sequence[int], xyz, confirmed) -> None:
        """confirmed: (N,) bool, the tracks reported CONFIRMED (the tracker's output rule): only they are scored
        (with ``confirmed_only``) and drawn."""
        xyz = np.asarray(xyz, float).reshape(-1, 3)
        confirmed = np.asarray(confirmed, bool).reshape(-1)
        if len(ids) != len(xyz) or len(confirmed) != len(xyz):
            raise ValueError(f'tracks: {len(ids)} ids, {len(xyz)} positions, {len(confirmed)} states')
        if not np.isfinite(xyz).all():
            self.skipped['non-finite track position'] += 1
            return
        keep = confirmed if self.config.confirmed_only else np.ones(len(ids), bool)
        item = (float(stamp), [int(i) for i, k in zip(ids, keep) if k], xyz[keep])
        if self.waiting and self.waiting[-1][0] == item[0]:
            self.waiting[-1] = item   # a later message of the same stamp (another camera's batch) supersedes
        else:
            self.waiting.append(item)
        self._drain()

    def _drain(self, final: bool = False) -> None:
        """Evaluate the waiting tracks messages that have ground truth around them and are final: a later
        message with another stamp has arrived (or ``final``)."""
        newest = self.gt.newest
        while self.waiting and newest is not None and self.waiting[0][0] <= newest and \
                (final or len(self.waiting) > 1):
            self._evaluate(*self.waiting.popleft())
        # Tracks that can never be paired (no ground truth for a long time) must not pile up.
        while len(self.waiting) > 1000:
            self.waiting.popleft()
            self.skipped['no ground truth'] += 1

    def _evaluate(self, stamp: float, ids: List[int], xyz: np.ndarray) -> None:
        if self.last_stamp is not None and stamp <= self.last_stamp:
            self.skipped['stamp not increasing'] += 1
            return
        gt, reason = self.gt.at(stamp, self.config.max_gap)
        if gt is None:
            self.skipped[reason] += 1
            return
        hyp_xy = xyz[:, :2]
        gt_xy = gt.xyz[:, :2]
        keep = np.ones(len(ids), bool)
        if self.config.ignore_invisible and len(ids) and len(gt.ids) and not gt.visible.all():
            d = np.linalg.norm(hyp_xy[:, None, :] - gt_xy[None, :, :], axis=2)
            nearest = d.argmin(axis=1)
            keep = ~((~gt.visible[nearest]) & (d[np.arange(len(ids)), nearest] <= self.config.max_distance))
            self.ignored_hypotheses += int((~keep).sum())
        vis = gt.visible
        visible_ids = [gt.ids[j] for j in np.flatnonzero(vis)]
        pairs = self.evaluator.update(stamp, visible_ids, gt_xy[vis], [i for i, k in zip(ids, keep) if k],
                                      hyp_xy[keep])
        if self.matches is not None:
            self.matches.append((stamp, visible_ids, dict(pairs)))
        self.last_stamp = stamp
        self.evaluated += 1
        for i, p in zip(ids, xyz):
            self.track_paths[i].append((stamp, float(p[0]), float(p[1])))

    def flush(self) -> None:
        """Evaluate what can still be evaluated (at the end of a run)."""
        self._drain(final=True)

    def result(self) -> MotResult:
        return self.evaluator.result()

    def summary_line(self) -> str:
        r = self.result()
        return (f'frames {r.clear.frames}  MOTA {r.mota:.3f}  MOTP {r.motp:.3f}  IDSW {r.clear.idsw}  '
                f'Frag {r.clear.frag}  IDF1 {r.idf1:.3f}  FP {r.clear.fp}  FN {r.clear.fn}')


class RateMeter:
    """Achieved rate of a stream: messages per second between the first and the last arrival."""

    def __init__(self):
        self.count = 0
        self.first: Optional[float] = None
        self.last: Optional[float] = None

    def tick(self, t: float) -> None:
        self.count += 1
        if self.first is None:
            self.first = t
        self.last = t

    @property
    def rate(self) -> float:
        if self.count < 2 or self.last <= self.first:
            return 0.0
        return (self.count - 1) / (self.last - self.first)


def format_report(result: MotResult, rates: Dict[str, Tuple[float, float, int]], extra: str = '') -> str:
    """The demo's summary: the headline metrics, then per topic (sim-time Hz, wall Hz, messages)."""
    c = result.clear
    lines = ['MOT evaluation (distance matching in the map ground plane, 1 m unless configured)',
             f'  frames                 {c.frames}',
             f'  MOTA                   {result.mota:.3f}',
             f'  MOTP (1 - d/1 m)       {result.motp:.3f}   mean distance {result.mean_distance:.3f} m',
             f'  ID switches            {c.idsw}',
             f'  fragmentations         {c.frag}',
             f'  IDF1                   {result.idf1:.3f}',
             f'  FP / FN / GT dets      {c.fp} / {c.fn} / {c.tp + c.fn}',
             f'  MT / PT / ML           {c.mt} / {c.pt} / {c.ml}']
    if rates:
        width = max(len(t) for t in rates)
        lines.append('Achieved rates (Hz of sim time, Hz of wall time, messages):')
        for topic, (sim_hz, wall_hz, n) in rates.items():
            lines.append(f'  {topic.ljust(width)}  {sim_hz:6.2f}  {wall_hz:6.2f}  {n:6d}')
    if extra:
        lines.append(extra)
    return '\n'.join(lines)


def _segments(pts, max_gap: float) -> List[np.ndarray]:
    """(t, x, y) points split where consecutive stamps are more than max_gap apart."""
    a = np.asarray(pts, float).reshape(-1, 3)
    if not len(a):
        return []
    cuts = np.flatnonzero(np.diff(a[:, 0]) > max_gap) + 1
    return [s for s in np.split(a, cuts) if len(s)]


def plot_trajectories(path: str, gt_paths, track_paths, title: str = '', max_gap: float = 0.5) -> str:
    """Top-down plot (PNG): ground truth in grey, tracks coloured by id (like the paper's Fig. 5).
    matplotlib (Agg) when installed, else OpenCV drawing. Returns the backend used."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return _plot_cv(path, gt_paths, track_paths)
    fig, ax = plt.subplots(figsize=(8, 6), dpi=100)
    for n, (k, pts) in enumerate(sorted(gt_paths.items())):
        for a in _segments(pts, max_gap):
            ax.plot(a[:, 1], a[:, 2], '-', color='0.75', linewidth=4, solid_capstyle='round', zorder=1,
                    label='ground truth' if n == 0 else None)
            n += 1
    cmap = plt.get_cmap('tab20')
    for n, (k, pts) in enumerate(sorted(track_paths.items())):
        colour = cmap(n % 20)
        segments = _segments(pts, max_gap)
        for a in segments:
            ax.plot(a[:, 1], a[:, 2], '-', color=colour, linewidth=1.5, zorder=2)
        if segments:
            ax.annotate(str(k), (segments[-1][-1, 1], segments[-1][-1, 2]), color=colour, fontsize=8, zorder=3)
    ax.set_xlabel('x (m, map)')
    ax.set_ylabel('y (m, map)')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, linewidth=0.3)
    ax.set_title(title or 'Tracks (colour = track id) and ground truth (grey)')
    if gt_paths:
        ax.legend(loc='upper right', fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return 'matplotlib'


def _plot_cv(path, gt_paths, track_paths) -> str:
    import cv2
    pts = [p for d in (gt_paths, track_paths) for v in d.values() for p in v]
    img = np.full((600, 800, 3), 255, np.uint8)
    if pts:
        a = np.asarray(pts)[:, 1:]
        lo, hi = a.min(axis=0) - 0.5, a.max(axis=0) + 0.5
        s = min(780 / max(hi[0] - lo[0], 1e-3), 580 / max(hi[1] - lo[1], 1e-3))

        def px(x, y):
            return int(10 + (x - lo[0]) * s), int(590 - (y - lo[1]) * s)
        for v in gt_paths.values():
            for _, x, y in v:
                cv2.circle(img, px(x, y), 1, (180, 180, 180), -1)
        for k, v in track_paths.items():
            colour = tuple(int(c) for c in np.random.default_rng(k).integers(0, 200, 3))
            for (_, x0, y0), (_, x1, y1) in zip(v, v[1:]):
                cv2.line(img, px(x0, y0), px(x1, y1), colour, 2)
    cv2.imwrite(path, img)
    return 'opencv'
