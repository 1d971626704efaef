"""Seeded training augmentation in the style of the official ctdet sampler (no rospy).

One affine warp (no rotation) of the image into the square network input: random scale of the
crop window (s = max(h, w) * U{0.6 .. 1.3} by default, ``scales``), random crop centre inside the image
away from a border, horizontal flip with probability 0.5, then colour jitter (brightness, contrast,
saturation in random order, +-0.4, as the official ``color_aug``) on the warped image. Boxes follow the same map and are
clipped to the input; boxes left with less than ``min_size`` pixels of width or height are dropped.
``augment(..., train=False)`` is the evaluation warp (centre, s = max(h, w): identical to
``detection.preprocess``).
"""
from typing import Optional, Tuple

import cv2
import numpy as np

from map_tracking.detection.preprocess import MEAN_BGR, STD_BGR, get_affine_transform

SCALES = np.arange(0.6, 1.4, 0.1)


def scale_choices(low: float, high: float, step: float = 0.1) -> np.ndarray:
    """The crop-window scales drawn from: low, low + step, ... below high (SCALES = scale_choices(0.6, 1.4)).
    Scales above 1 shrink the people (a window larger than the image: small, far people); below 1 enlarge."""
    if not 0.0 < low < high:
        raise ValueError(f'scale range [{low}, {high}): expected 0 < low < high')
    return np.arange(low, high - 1e-9, step) if high - low > step else np.array([low])


def _border(border: int, size: int) -> int:
    i = 1
    while size - border // i <= border // i:
        i *= 2
    return border // i


def warp_boxes(boxes: np.ndarray, trans: np.ndarray) -> np.ndarray:
    b = np.asarray(boxes, np.float32).reshape(-1, 4).copy()
    b[:, [0, 2]] = b[:, [0, 2]] * trans[0, 0] + trans[0, 2]
    b[:, [1, 3]] = b[:, [1, 3]] * trans[1, 1] + trans[1, 2]
    return b


def color_jitter(img: np.ndarray, rng: np.random.Generator, var: float = 0.4) -> np.ndarray:
    """Brightness, contrast, saturation (random order) on an RGB uint8 image -> RGB uint8."""
    x = img.astype(np.float32) / 255.0
    gray = x @ np.array([0.299, 0.587, 0.114], np.float32)
    for op in rng.permutation(3):
        alpha = 1.0 + rng.uniform(-var, var)
        if op == 0:
            x = x * alpha
        elif op == 1:
            x = x * alpha + (1 - alpha) * gray.mean()
        else:
            x = x * alpha + (1 - alpha) * gray[..., None]
        gray = x @ np.array([0.299, 0.587, 0.114], np.float32)
    return (np.clip(x, 0, 1) * 255.0 + 0.5).astype(np.uint8)


def augment(img: np.ndarray, boxes: np.ndarray, input_size: int, rng: Optional[np.random.Generator] = None,
            train: bool = True, flip: bool = True, color: bool = True, min_size: float = 2.0,
            scales: np.ndarray = SCALES) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGB uint8 image + boxes [N, 4] -> (warped RGB uint8 [S, S, 3], boxes in input pixels, kept index)."""
    h, w = img.shape[:2]
    c = np.array([w / 2.0, h / 2.0], np.float64)
    s = float(max(h, w))
    boxes = np.asarray(boxes, np.float32).reshape(-1, 4).copy()
    if train:
        if rng is None:
            raise ValueError('augment(train=True) needs a numpy Generator (seeded) as rng')
        s *= float(rng.choice(scales))
        wb, hb = _border(128, w), _border(128, h)
        c[0] = rng.integers(wb, max(wb + 1, w - wb))
        c[1] = rng.integers(hb, max(hb + 1, h - hb))
        if flip and rng.random() < 0.5:
            img = img[:, ::-1]
            c[0] = w - c[0]
            boxes[:, [0, 2]] = w - boxes[:, [2, 0]]
    trans = get_affine_transform(c, s, input_size, input_size)
    out = cv2.warpAffine(np.ascontiguousarray(img), trans, (input_size, input_size), flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    b = np.clip(warp_boxes(boxes, trans), 0, input_size)
    keep = np.nonzero(((b[:, 2] - b[:, 0]) >= min_size) & ((b[:, 3] - b[:, 1]) >= min_size))[0]
    if train and color:
        out = color_jitter(out, rng)
    return out, b[keep], keep


def mosaic(tiles, grid: int = 2) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """grid x grid tiles (RGB uint8 image, boxes [N, 4], ignore boxes [M, 4]) -> (one RGB image, its boxes, its
    ignore boxes): each tile resized to the first one's size and placed row by row. Real people, as small as a
    camera farther away (or higher up) would see them, among the real backgrounds of the other tiles instead of
    a blank border."""
    if grid < 1 or len(tiles) != grid * grid:
        raise ValueError(f'mosaic: expected {grid * grid} tiles for a {grid} x {grid} grid, got {len(tiles)}')
    th, tw = tiles[0][0].shape[:2]
    canvas = np.zeros((grid * th, grid * tw, 3), np.uint8)
    boxes, ignore = [], []
    for k, (img, b, ign) in enumerate(tiles):
        h, w = img.shape[:2]
        y0, x0 = (k // grid) * th, (k % grid) * tw
        canvas[y0:y0 + th, x0:x0 + tw] = img if (h, w) == (th, tw) else cv2.resize(img, (tw, th),
                                                                                    interpolation=cv2.INTER_AREA)
        scale = np.array([tw / w, th / h, tw / w, th / h], np.float32)
        offset = np.array([x0, y0, x0, y0], np.float32)
        boxes.append(np.asarray(b, np.float32).reshape(-1, 4) * scale + offset)
        ignore.append(np.asarray(ign, np.float32).reshape(-1, 4) * scale + offset)
    return canvas, np.concatenate(boxes, 0), np.concatenate(ignore, 0)


def normalize(rgb: np.ndarray) -> np.ndarray:
    """RGB uint8 [S, S, 3] -> float32 [3, S, S] normalised as detection.preprocess (BGR mean/std)."""
    bgr = rgb[:, :, ::-1].astype(np.float32)
    return ((bgr / 255.0 - MEAN_BGR) / STD_BGR).transpose(2, 0, 1).astype(np.float32)
