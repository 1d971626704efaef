"""Reading MOTChallenge-style text files and scoring a tracker's file against ground truth.

Accepted line layouts (comma or white-space separated; lines starting with '#' are skipped):
  - MOT15:   frame, id, x, y, w, h, conf, wx, wy, wz     (wx, wy: ground-plane metres; -1, -1: unknown)
  - MOT16+:  frame, id, x, y, w, h, conf, class, visibility
  - points:  frame_or_stamp, id, x, y[, z]                (positions in metres, e.g. the map frame)

Ground-truth filtering follows the devkit (TrackEval's MotChallenge2DBox): rows with conf = 0 are
ignored; for MOT16+ files only class 1 (pedestrian) is kept, and hypothesis boxes that match
(IoU >= 0.5, one optimal assignment per frame) a distractor (classes 2, 7, 8, 12: person on
vehicle, static person, distractor, reflection) are removed before scoring. MOT15 files have no
classes; the tracker's file is taken as it is.
"""
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional, Tuple, Union

import numpy as np
from scipy.optimize import linear_sum_assignment

from .evaluator import Evaluator, EvaluatorConfig, MotResult
from .similarity import box_iou

PEDESTRIAN = 1
DISTRACTOR_CLASSES = (2, 7, 8, 12)
_EPS = np.finfo(float).eps


class MotFormatError(ValueError):
    """A file that is not in one of the accepted layouts; the message names the file and line."""


@dataclass
class MotTable:
    """The rows of one file, sorted by frame (stable: file order within a frame)."""
    frame: np.ndarray        # (K,) float: frame number or stamp
    ids: np.ndarray          # (K,) int
    boxes: np.ndarray        # (K, 4) x, y, w, h (NaN for point files)
    world: np.ndarray        # (K, 2|3) wx, wy (MOT15) or x, y[, z] (points); NaN where unknown
    conf: np.ndarray         # (K,) (1 where the layout has none)
    classes: Optional[np.ndarray]   # (K,) int, MOT16+ only
    layout: str              # 'mot15', 'mot16', 'points'

    def __len__(self):
        return self.frame.shape[0]

    def select(self, mask: np.ndarray) -> 'MotTable':
        return MotTable(self.frame[mask], self.ids[mask], self.boxes[mask], self.world[mask], self.conf[mask],
                        None if self.classes is None else self.classes[mask], self.layout)


def read_mot(path: Union[str, Path]) -> MotTable:
    path = Path(path)
    rows = []
    width = None
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith('#'):
                continue
            try:
                values = [float(v) for v in re.split(r'[,\s]+', line) if v]
            except ValueError:
                raise MotFormatError(f'{path}:{n}: not a list of numbers: {line!r}') from None
            if width is None:
                width = len(values)
                if width not in (4, 5, 9, 10) and not 7 <= width:
                    raise MotFormatError(f'{path}:{n}: {width} columns; expected 4-5 (points), 9 (MOT16+) '
                                         'or 10 (MOT15)')
            if len(values) != width:
                raise MotFormatError(f'{path}:{n}: {len(values)} columns, the first line had {width}')
            rows.append(values)
    a = np.asarray(rows, dtype=float).reshape(-1, width or 10)
    order = np.argsort(a[:, 0], kind='stable')
    a = a[order]
    k = a.shape[0]
    if width in (4, 5):
        layout = 'points'
        boxes = np.full((k, 4), np.nan)
        world = a[:, 2:width]
        conf = np.ones(k)
        classes = None
    else:
        layout = 'mot16' if width == 9 else 'mot15'
        boxes = a[:, 2:6]
        conf = a[:, 6] if width > 6 else np.ones(k)
        classes = a[:, 7].astype(int) if layout == 'mot16' else None
        world = a[:, 7:9].copy() if layout == 'mot15' else np.full((k, 2), np.nan)
        world[(world == -1).all(axis=1)] = np.nan      # MOT15: -1, -1 = not known
    ids = a[:, 1]
    if not np.all(ids == np.round(ids)):
        raise MotFormatError(f'{path}: ids must be integers')
    return MotTable(a[:, 0], ids.astype(np.int64), boxes, world, conf, classes, layout)


def _frames(table: MotTable) -> dict:
    """frame value -> slice of the table's rows."""
    values, start, count = np.unique(table.frame, return_index=True, return_counts=True)
    return {v: slice(s, s + c) for v, s, c in zip(values.tolist(), start.tolist(), count.tolist())}


def distractor_matches(gt_boxes: np.ndarray, gt_classes: np.ndarray, hyp_boxes: np.ndarray,
                       min_iou: float = 0.5) -> np.ndarray:
    """Mask over hypotheses matched (optimal assignment on IoU >= min_iou) to a distractor box."""
    remove = np.zeros(len(hyp_boxes), bool)
    if len(gt_boxes) == 0 or len(hyp_boxes) == 0:
        return remove
    iou = box_iou(gt_boxes, hyp_boxes)
    iou[iou < min_iou - _EPS] = 0.0
    rows, cols = linear_sum_assignment(iou, maximize=True)
    ok = iou[rows, cols] > _EPS
    rows, cols = rows[ok], cols[ok]
    remove[cols[np.isin(gt_classes[rows], DISTRACTOR_CLASSES)]] = True
    return remove


def mot_frames(gt: MotTable, hyp: MotTable, world: bool = False, preprocess: bool = True
               ) -> Iterator[Tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """(frame, gt ids, gt data, hyp ids, hyp data) over the union of frames, devkit-filtered.

    Data are boxes, or with ``world=True`` the world columns (MOT15 wx, wy; point files' x, y[, z])."""
    gt_frames, hyp_frames = _frames(gt), _frames(hyp)
    empty = slice(0, 0)
    for frame in sorted(set(gt_frames) | set(hyp_frames)):
        g = gt.select(np.arange(len(gt))[gt_frames.get(frame, empty)])
        h = hyp.select(np.arange(len(hyp))[hyp_frames.get(frame, empty)])
        hyp_keep = np.ones(len(h), bool)
        gt_keep = np.ones(len(g), bool)
        if preprocess:
            if g.classes is not None and not world:
                hyp_keep = ~distractor_matches(g.boxes, g.classes, h.boxes)
            gt_keep = g.conf != 0
            if g.classes is not None:
                gt_keep &= g.classes == PEDESTRIAN
        g, h = g.select(gt_keep), h.select(hyp_keep)
        if world:
            yield frame, g.ids, g.world, h.ids, h.world
        else:
            yield frame, g.ids, g.boxes, h.ids, h.boxes


def evaluate_mot_files(gt_path, hyp_path, config: EvaluatorConfig = EvaluatorConfig(matching='iou'),
                       world: bool = False, preprocess: bool = True) -> MotResult:
    """Score a tracker's MOTChallenge file against a ground-truth file."""
    gt, hyp = read_mot(gt_path), read_mot(hyp_path)
    if world or gt.layout == 'points':
        world = True
        if config.matching != 'distance':
            raise ValueError('world / point coordinates need matching=distance')
        if gt.layout == 'mot16' or hyp.layout == 'mot16':
            raise MotFormatError('MOT16+ files carry no world coordinates')
    elif config.matching != 'iou':
        raise ValueError('image boxes need matching=iou (use world=True for ground-plane positions)')
    evaluator = Evaluator(config)
    for frame, gi, gd, hi, hd in mot_frames(gt, hyp, world=world, preprocess=preprocess):
        if world:
            bad = ~np.isfinite(hd).all(axis=1)
            if bad.any():
                raise MotFormatError(f'{hyp_path}: frame {frame:g} has hypotheses without world coordinates')
            bad = ~np.isfinite(gd).all(axis=1)
            if bad.any():
                raise MotFormatError(f'{gt_path}: frame {frame:g} has ground truth without world coordinates')
        evaluator.update(frame, gi.tolist(), gd, hi.tolist(), hd)
    return evaluator.result()
