"""Object crops for the message and the embedders (ROS-free).

A crop is the box cut out of the colour image (boxes in original colour pixels x1, y1, x2, y2; the crop covers
every pixel the box touches, clipped to the image; swapped corners are sorted) and resized to a fixed
(width, height) with cv2.INTER_AREA when shrinking and INTER_LINEAR when growing. The aspect ratio is not
kept: a fixed size is what DeepSORT-style embedders take (64 x 128 for people).
"""
from typing import List, Optional, Sequence, Tuple

import cv2
import numpy as np


def clip_box(box, width: int, height: int) -> Optional[Tuple[int, int, int, int]]:
    """Integer pixel bounds of the box inside the image, or None when nothing of it is inside."""
    x1, y1, x2, y2 = (float(b) for b in box)
    if not all(np.isfinite([x1, y1, x2, y2])):
        return None
    x1, x2 = min(x1, x2), max(x1, x2)
    y1, y2 = min(y1, y2), max(y1, y2)
    # A degenerate box (zero size, e.g. from an untrained model) keeps at least the pixel of its centre.
    ix1, iy1 = int(np.floor(x1)), int(np.floor(y1))
    ix2, iy2 = max(int(np.ceil(x2)), ix1 + 1), max(int(np.ceil(y2)), iy1 + 1)
    ix1, iy1, ix2, iy2 = max(ix1, 0), max(iy1, 0), min(ix2, width), min(iy2, height)
    if ix2 <= ix1 or iy2 <= iy1:
        return None
    return ix1, iy1, ix2, iy2


def crop(image: np.ndarray, box, size: Tuple[int, int]) -> Optional[np.ndarray]:
    """Crop of `box` resized to size = (width, height); None when the box is outside the image."""
    bounds = clip_box(box, image.shape[1], image.shape[0])
    if bounds is None:
        return None
    x1, y1, x2, y2 = bounds
    patch = image[y1:y2, x1:x2]
    w, h = int(size[0]), int(size[1])
    shrink = patch.shape[1] > w or patch.shape[0] > h
    return cv2.resize(patch, (w, h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def crops(image: np.ndarray, boxes: Sequence, size: Tuple[int, int]) -> List[Optional[np.ndarray]]:
    return [crop(image, box, size) for box in boxes]
