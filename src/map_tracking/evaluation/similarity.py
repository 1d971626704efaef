"""Pairwise similarity between ground-truth objects and hypotheses of one frame.

Two kinds of data, one convention: every metric works on a similarity in [0, 1] (1 = perfect) and
a boolean "may be matched" mask; CLEAR MOT in the py-motmetrics convention also needs a distance.

- Image boxes ``(x, y, w, h)`` in pixels (MOTChallenge layout): similarity = IoU, matchable when
  IoU >= ``min_iou`` (devkit default 0.5), distance = 1 - IoU.
- Points in a metric frame (the map frame; 2D or 3D, metres): Euclidean distance ``d``, matchable
  when d <= ``max_distance`` (default 1 m, as the 3D MOT 2015 benchmark), similarity
  ``1 - d / max_distance`` clipped at 0 (so MOTP = 1 - mean distance / max_distance, the devkit's 3D
  convention; HOTA's localisation thresholds alpha then mean d <= (1 - alpha) * max_distance).
"""
from dataclasses import dataclass

import numpy as np

_EPS = np.finfo(float).eps


def box_iou(gt_boxes: np.ndarray, hyp_boxes: np.ndarray) -> np.ndarray:
    """IoU matrix (N, M) of boxes given as rows (x, y, w, h); degenerate boxes have IoU 0."""
    a = np.asarray(gt_boxes, dtype=float).reshape(-1, 4)
    b = np.asarray(hyp_boxes, dtype=float).reshape(-1, 4)
    ax0, ay0 = a[:, 0:1], a[:, 1:2]
    ax1, ay1 = ax0 + a[:, 2:3], ay0 + a[:, 3:4]
    bx0, by0 = b[:, 0], b[:, 1]
    bx1, by1 = bx0 + b[:, 2], by0 + b[:, 3]
    inter = (np.clip(np.minimum(ax1, bx1) - np.maximum(ax0, bx0), 0, None)
             * np.clip(np.minimum(ay1, by1) - np.maximum(ay0, by0), 0, None))
    area_a = a[:, 2] * a[:, 3]
    area_b = b[:, 2] * b[:, 3]
    union = area_a[:, None] + area_b[None, :] - inter
    ok = (union > _EPS) & (area_a[:, None] > _EPS) & (area_b[None, :] > _EPS)
    return np.where(ok, inter / np.where(ok, union, 1.0), 0.0)


def point_distance(gt_points: np.ndarray, hyp_points: np.ndarray) -> np.ndarray:
    """Euclidean distance matrix (N, M) between rows of two point arrays of equal dimension."""
    a = np.asarray(gt_points, dtype=float)
    b = np.asarray(hyp_points, dtype=float)
    return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2))


@dataclass
class FrameScores:
    """What the metrics need of one frame: all arrays (N, M), rows = ground truth, columns = hypotheses."""
    similarity: np.ndarray   # in [0, 1]
    matchable: np.ndarray    # bool: the pair is within the matching threshold
    distance: np.ndarray     # 1 - IoU, or metres (py-motmetrics' MOTP averages it)


def iou_scores(gt_boxes, hyp_boxes, min_iou: float = 0.5) -> FrameScores:
    iou = box_iou(gt_boxes, hyp_boxes)
    return FrameScores(iou, iou >= min_iou - _EPS, 1.0 - iou)


def distance_scores(gt_points, hyp_points, max_distance: float = 1.0) -> FrameScores:
    d = point_distance(gt_points, hyp_points)
    return FrameScores(np.clip(1.0 - d / max_distance, 0.0, 1.0), d <= max_distance, d)
