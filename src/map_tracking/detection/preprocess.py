"""Pre-processing as the official CenterNet test code does it (``fix_res``, scale 1, no flip).

Each image is warped by an affine map that keeps its aspect ratio into the square network input:
centre c = (w/2, h/2), scale s = max(h, w), cv2.INTER_LINEAR, zero border. Normalisation is
``(img/255 - mean)/std`` on **BGR** channels (the official code feeds cv2.imread's BGR images); our
images are RGB, so the channels are reversed first. Outputs are then mapped back to original pixels
with the inverse affine of the output grid (``transform_preds``).
"""
from dataclasses import dataclass
from typing import List, Sequence, Tuple

import cv2
import numpy as np

# COCO / COCO-HP dataset-class values used by the official test.py/main.py, in BGR order.
MEAN_BGR = np.array([0.40789654, 0.44719302, 0.47026115], dtype=np.float32)
STD_BGR = np.array([0.28863828, 0.27408164, 0.27809835], dtype=np.float32)


@dataclass(frozen=True)
class AffineMeta:
    """How one original image maps into the network input (and back)."""
    center: Tuple[float, float]   # c, original pixels
    scale: float                  # s = max(h, w), original pixels
    height: int                   # original image size
    width: int


def get_affine_transform(center, scale: float, out_w: int, out_h: int, inv: bool = False) -> np.ndarray:
    """The official get_affine_transform for rot=0 and shift=0, in closed form (2x3, float64).

    Forward: p_out = k (p - c) + (out_w/2, out_h/2), k = out_w / scale (the same k in x and y).
    """
    cx, cy = float(center[0]), float(center[1])
    k = out_w / float(scale)
    if not inv:
        return np.array([[k, 0.0, out_w / 2.0 - k * cx], [0.0, k, out_h / 2.0 - k * cy]])
    ki = 1.0 / k
    return np.array([[ki, 0.0, cx - ki * out_w / 2.0], [0.0, ki, cy - ki * out_h / 2.0]])


def affine_meta(height: int, width: int) -> AffineMeta:
    return AffineMeta(center=(width / 2.0, height / 2.0), scale=float(max(height, width)),
                      height=int(height), width=int(width))


def transform_preds(coords: np.ndarray, meta: AffineMeta, out_w: int, out_h: int) -> np.ndarray:
    """Map points [..., 2] (x, y) on the output grid (out_w x out_h) back to original pixels."""
    t = get_affine_transform(meta.center, meta.scale, out_w, out_h, inv=True)
    coords = np.asarray(coords, dtype=np.float64)
    out = np.empty_like(coords)
    out[..., 0] = t[0, 0] * coords[..., 0] + t[0, 2]
    out[..., 1] = t[1, 1] * coords[..., 1] + t[1, 2]
    return out


def check_image(image, index: int = 0) -> None:
    """Raise ValueError unless image is an RGB uint8 HxWx3 array with H, W >= 1."""
    if not isinstance(image, np.ndarray):
        raise ValueError(f'image {index}: expected a numpy array, got {type(image).__name__}')
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f'image {index}: expected RGB uint8 HxWx3, got dtype {image.dtype} shape {image.shape}')


def preprocess_reference(images: Sequence[np.ndarray], input_size: int,
                         mean_bgr: np.ndarray = MEAN_BGR, std_bgr: np.ndarray = STD_BGR
                         ) -> Tuple[np.ndarray, List[AffineMeta]]:
    """The line-by-line port of the official pre-processing (BGR copy, warp, normalise, transpose): the
    reference that tests and ``bench_detector --preprocess`` compare ``preprocess`` against."""
    batch = np.empty((len(images), 3, input_size, input_size), dtype=np.float32)
    metas: List[AffineMeta] = []
    for i, img in enumerate(images):
        check_image(img, i)
        meta = affine_meta(img.shape[0], img.shape[1])
        trans = get_affine_transform(meta.center, meta.scale, input_size, input_size)
        bgr = np.ascontiguousarray(img[:, :, ::-1])
        warped = cv2.warpAffine(bgr, trans, (input_size, input_size), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        batch[i] = ((warped.astype(np.float32) / 255.0 - mean_bgr.astype(np.float32)) /
                    std_bgr.astype(np.float32)).transpose(2, 0, 1)
        metas.append(meta)
    return batch, metas


def preprocess(images: Sequence[np.ndarray], input_size: int,
               mean_bgr: np.ndarray = MEAN_BGR, std_bgr: np.ndarray = STD_BGR
               ) -> Tuple[np.ndarray, List[AffineMeta]]:
    """RGB uint8 images of any sizes -> (float32 NCHW batch [N, 3, input_size, input_size], metas)."""
    batch = np.empty((len(images), 3, input_size, input_size), dtype=np.float32)
    metas: List[AffineMeta] = []
    scale = (1.0 / (255.0 * std_bgr)).astype(np.float32)
    offset = (mean_bgr / std_bgr).astype(np.float32)
    for i, img in enumerate(images):
        check_image(img, i)
        meta = affine_meta(img.shape[0], img.shape[1])
        trans = get_affine_transform(meta.center, meta.scale, input_size, input_size)
        # Warp the RGB image as it is and take the channels apart afterwards: no copy of the full frame for
        # the BGR order, and the normalisation writes straight into the batch (identical values; 3-4x faster
        # than warping a BGR copy and transposing, bench_pipeline's preprocess stage).
        warped = cv2.warpAffine(img, trans, (input_size, input_size), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        planes = cv2.split(warped)                       # R, G, B planes
        for c in range(3):                               # batch channel c (B, G, R) = RGB plane 2 - c
            # (x/255 - mean)/std == x * 1/(255 std) - mean/std, per BGR channel.
            np.multiply(planes[2 - c], scale[c], out=batch[i, c], casting='unsafe')
            batch[i, c] -= offset[c]
        metas.append(meta)
    return batch, metas
