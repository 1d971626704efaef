"""CenterNet ctdet training targets, as the official ``datasets/sample/ctdet.py`` builds them.

For each box (already in output-grid coordinates, stride 4): the centre c, its integer cell ci;
a gaussian peak of radius ``gaussian_radius((ceil(h), ceil(w)), 0.7)`` drawn at ci into the class
heatmap (element-wise max, peak = 1 exactly at ci); ``wh = (w, h)`` and ``reg = c - ci`` stored at
slot k with ``ind = ci_y * W + ci_x`` and ``reg_mask = 1``.

``gaussian_radius`` is the official formula verbatim (CornerNet's three quadratic cases with the
official code's ``r = (b + sqrt(b^2 - 4ac)) / 2`` roots, not ``/ 2a``), so a model trained here sees
the same targets as one trained with the official code.
"""
import math
from typing import Dict

import numpy as np


def gaussian_radius(det_size, min_overlap: float = 0.7) -> float:
    height, width = det_size
    a1 = 1
    b1 = height + width
    c1 = width * height * (1 - min_overlap) / (1 + min_overlap)
    r1 = (b1 + math.sqrt(b1 ** 2 - 4 * a1 * c1)) / 2
    a2 = 4
    b2 = 2 * (height + width)
    c2 = (1 - min_overlap) * width * height
    r2 = (b2 + math.sqrt(b2 ** 2 - 4 * a2 * c2)) / 2
    a3 = 4 * min_overlap
    b3 = -2 * min_overlap * (height + width)
    c3 = (min_overlap - 1) * width * height
    r3 = (b3 + math.sqrt(b3 ** 2 - 4 * a3 * c3)) / 2
    return min(r1, r2, r3)


def gaussian2d(shape, sigma: float = 1.0) -> np.ndarray:
    m, n = [(ss - 1.) / 2. for ss in shape]
    y, x = np.ogrid[-m:m + 1, -n:n + 1]
    h = np.exp(-(x * x + y * y) / (2 * sigma * sigma))
    h[h < np.finfo(h.dtype).eps * h.max()] = 0
    return h


def draw_umich_gaussian(heatmap: np.ndarray, center, radius: int, k: float = 1.0) -> np.ndarray:
    diameter = 2 * radius + 1
    gaussian = gaussian2d((diameter, diameter), sigma=diameter / 6)
    x, y = int(center[0]), int(center[1])
    height, width = heatmap.shape[0:2]
    left, right = min(x, radius), min(width - x, radius + 1)
    top, bottom = min(y, radius), min(height - y, radius + 1)
    masked_heatmap = heatmap[y - top:y + bottom, x - left:x + right]
    masked_gaussian = gaussian[radius - top:radius + bottom, radius - left:radius + right]
    if min(masked_gaussian.shape) > 0 and min(masked_heatmap.shape) > 0:
        np.maximum(masked_heatmap, masked_gaussian * k, out=masked_heatmap)
    return heatmap


def ctdet_targets(boxes: np.ndarray, out_w: int, out_h: int, num_classes: int = 1, max_objs: int = 128,
                  classes=None) -> Dict[str, np.ndarray]:
    """boxes [N, 4] x1, y1, x2, y2 on the output grid -> hm [C, H, W], wh/reg [K, 2], ind [K], reg_mask [K].

    Boxes are clipped to the grid ([0, W-1] x [0, H-1], as the official code); empty ones are skipped.
    """
    hm = np.zeros((num_classes, out_h, out_w), np.float32)
    wh = np.zeros((max_objs, 2), np.float32)
    reg = np.zeros((max_objs, 2), np.float32)
    ind = np.zeros((max_objs,), np.int64)
    reg_mask = np.zeros((max_objs,), np.float32)
    boxes = np.asarray(boxes, np.float32).reshape(-1, 4)
    k = 0
    for n, b in enumerate(boxes):
        if k >= max_objs:
            break
        b = b.copy()
        b[[0, 2]] = np.clip(b[[0, 2]], 0, out_w - 1)
        b[[1, 3]] = np.clip(b[[1, 3]], 0, out_h - 1)
        h, w = b[3] - b[1], b[2] - b[0]
        if h <= 0 or w <= 0:
            continue
        radius = max(0, int(gaussian_radius((math.ceil(h), math.ceil(w)))))
        ct = np.array([(b[0] + b[2]) / 2, (b[1] + b[3]) / 2], np.float32)
        ct_int = ct.astype(np.int32)
        cls = 0 if classes is None else int(classes[n])
        draw_umich_gaussian(hm[cls], ct_int, radius)
        wh[k] = w, h
        ind[k] = ct_int[1] * out_w + ct_int[0]
        reg[k] = ct - ct_int
        reg_mask[k] = 1
        k += 1
    return {'hm': hm, 'wh': wh, 'reg': reg, 'ind': ind, 'reg_mask': reg_mask}
