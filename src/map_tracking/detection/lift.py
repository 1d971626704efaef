"""3D lift of 2D detections from a depth image (ROS-free).

Depth semantics follow image_geometry / depth_image_proc:
  - ``16UC1``: millimetres, 0 = invalid;
  - ``32FC1``: metres, NaN (and +-inf, <= 0) = invalid.

A box is lifted from the **median of the valid depth in a small square around the box centre**. The square's side
is ``window_fraction * min(box width, box height)`` pixels, clamped to ``[window_min, window_max]`` and made odd,
so it scales with the box but stays on the object's core (a person's torso, not the background around it).

Registered depth (depth frame_id == colour frame_id, same pixel grid): the square is taken at the colour pixel
itself and the point is back-projected with the colour intrinsics K:
    X = (u - cx) z / fx,  Y = (v - cy) z / fy,  Z = z.

Unregistered depth: the colour pixel defines a ray ``r = K_c^-1 [u, v, 1]`` in the colour optical frame. The depth
pixel that sees the same surface depends on the unknown depth (parallax), so it is found by a fixed-point
iteration: start at ``initial_depth``, put the point on the ray at that depth, transform it with the colour->depth
extrinsic ``T_dc`` (4x4, maps colour-frame points into the depth frame), project it with the depth K, take the
window median there, back-project that depth pixel in the depth frame, transform the 3D point back to the colour
frame and use its z as the next depth; stop when the depth pixel moves less than half a pixel (at most
``unregistered_iterations`` steps). The result is placed **on the colour ray** at the converged z, so a detection
stays at its box centre in the colour image. This is exact for a locally fronto-parallel surface and a good
approximation for the small colour/depth baselines of RGB-D cameras (a few cm): the window median already smooths
the surface. Lens distortion is ignored in both cases (rectified images / D = 0 assumed, as depth_image_proc does
for registered depth).

Covariance: the measured depth has sigma_z = noise_a + noise_b * z^2 (structured-light / stereo noise grows with
z^2); the image position has sigma_px pixels of uncertainty (the pixel footprint at depth z is z / f metres, so
lateral noise grows with z). Both are propagated through the back-projection Jacobian of (u, v, z) -> (X, Y, Z),
giving a full 3x3 covariance (x and y correlate with z off the optical axis). It is always positive definite.

A box (or keypoint) whose window holds no valid depth gets **no position**: the caller drops it or flags it
(position unknown) -- a position is never invented.
"""
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

DEPTH_ENCODINGS = ('16UC1', '32FC1')


class LiftError(ValueError):
    """Input the lift cannot use (bad encoding, bad intrinsics, bad extrinsic); the message says why."""


@dataclass
class LiftConfig:
    window_fraction: float = 0.2     # side of the depth square as a fraction of min(box w, h)
    window_min: int = 3              # px, smallest square side (odd)
    window_max: int = 31             # px, largest square side (odd)
    keypoint_window: int = 5         # px, square side for keypoints (fixed: keypoints have no size)
    min_valid_fraction: float = 0.0  # fraction of valid pixels the square needs (0 = at least one)
    min_depth: float = 0.1           # m, depths outside [min_depth, max_depth] count as invalid
    max_depth: float = 20.0          # m
    noise_a: float = 0.005           # m, sigma_z = noise_a + noise_b * z^2
    noise_b: float = 0.0025          # 1/m
    pixel_sigma: float = 2.0         # px, uncertainty of the image position (box centre / keypoint)
    initial_depth: float = 2.0       # m, start of the unregistered fixed-point iteration
    unregistered_iterations: int = 5

    def validate(self) -> None:
        checks = [
            ('window_fraction', self.window_fraction > 0, '> 0'),
            ('window_min', int(self.window_min) >= 1, '>= 1'),
            ('window_max', int(self.window_max) >= int(self.window_min), '>= window_min'),
            ('keypoint_window', int(self.keypoint_window) >= 1, '>= 1'),
            ('min_valid_fraction', 0.0 <= self.min_valid_fraction <= 1.0, 'in [0, 1]'),
            ('min_depth', self.min_depth >= 0, '>= 0'),
            ('max_depth', self.max_depth > self.min_depth, '> min_depth'),
            ('noise_a', self.noise_a >= 0, '>= 0'),
            ('noise_b', self.noise_b >= 0, '>= 0'),
            ('noise_a + noise_b', self.noise_a + self.noise_b > 0, '> 0 (a zero depth noise makes the '
                                                                   'covariance singular)'),
            ('pixel_sigma', self.pixel_sigma > 0, '> 0'),
            ('initial_depth', self.initial_depth > 0, '> 0'),
            ('unregistered_iterations', int(self.unregistered_iterations) >= 1, '>= 1'),
        ]
        for key, ok, allowed in checks:
            if not ok:
                raise LiftError(f'lift parameter {key}: got {getattr(self, key, None)!r}, must be {allowed}')


@dataclass(frozen=True)
class Intrinsics:
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_K(cls, K) -> 'Intrinsics':
        """From a 3x3 matrix or the 9 row-major numbers of sensor_msgs/CameraInfo.K."""
        K = np.asarray(K, dtype=np.float64).reshape(-1)
        if K.size != 9:
            raise LiftError(f'intrinsics K must have 9 entries, got {K.size}')
        intr = cls(float(K[0]), float(K[4]), float(K[2]), float(K[5]))
        problem = intr.problem()
        if problem:
            raise LiftError(problem)
        return intr

    def problem(self) -> Optional[str]:
        values = (self.fx, self.fy, self.cx, self.cy)
        if not all(np.isfinite(values)):
            return f'intrinsics not finite: fx={self.fx} fy={self.fy} cx={self.cx} cy={self.cy}'
        if self.fx <= 0 or self.fy <= 0:
            return f'intrinsics focal length not positive: fx={self.fx} fy={self.fy}'
        return None

    def backproject(self, u, v, z) -> np.ndarray:
        return np.array([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], dtype=np.float64)

    def project(self, p) -> Tuple[float, float]:
        return self.fx * p[0] / p[2] + self.cx, self.fy * p[1] / p[2] + self.cy


def depth_to_metres(depth: np.ndarray, encoding: str) -> np.ndarray:
    """Depth image as float32 metres with NaN where invalid."""
    if encoding == '16UC1':
        if depth.dtype != np.uint16:
            raise LiftError(f'16UC1 depth must be uint16, got {depth.dtype}')
        metres = depth.astype(np.float32) * np.float32(0.001)
        metres[depth == 0] = np.nan
        return metres
    if encoding == '32FC1':
        if depth.dtype != np.float32:
            raise LiftError(f'32FC1 depth must be float32, got {depth.dtype}')
        metres = depth.astype(np.float32, copy=True)
        metres[~np.isfinite(metres) | (metres <= 0)] = np.nan
        return metres
    raise LiftError(f"unsupported depth encoding '{encoding}' (expected {' or '.join(DEPTH_ENCODINGS)})")


@dataclass
class LiftedPoint:
    """A lifted image point; position/covariance are None when there was no valid depth."""
    position: Optional[np.ndarray] = None     # (3,) m, colour optical frame
    covariance: Optional[np.ndarray] = None   # (3, 3) m^2
    depth_pixels: int = 0                     # valid depth pixels the median used

    @property
    def valid(self) -> bool:
        return self.position is not None


def _odd(n: int) -> int:
    n = max(1, int(n))
    return n if n % 2 == 1 else n + 1


class DepthLifter:
    """Lifts colour pixels of one frame to 3D.

    depth_m: float32 metres, NaN invalid (see depth_to_metres). color_K / depth_K: 3x3 or 9 numbers.
    color_to_depth: None for registered depth; else the 4x4 transform mapping colour-frame points into the depth
    frame (the adapter builds it from tf: the pose of the colour frame in the depth frame).
    """

    def __init__(self, config: LiftConfig, depth_m: np.ndarray, color_K, depth_K=None,
                 color_to_depth: Optional[np.ndarray] = None):
        if depth_m.ndim != 2:
            raise LiftError(f'depth image must be 2-D, got shape {depth_m.shape}')
        self.config = config
        self.depth = depth_m
        self.color = Intrinsics.from_K(color_K)
        self.registered = color_to_depth is None
        if self.registered:
            self.depth_intr = self.color
            self.T_dc = None
        else:
            self.depth_intr = Intrinsics.from_K(color_K if depth_K is None else depth_K)
            T = np.asarray(color_to_depth, dtype=np.float64)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise LiftError(f'colour->depth extrinsic must be a finite 4x4 matrix, got shape {T.shape}')
            R = T[:3, :3]
            if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) <= 0:
                raise LiftError('colour->depth extrinsic rotation is not a proper rotation matrix')
            self.T_dc = T
            self.T_cd = np.linalg.inv(T)

    # -- depth sampling ----------------------------------------------------------------------------
    def window_median(self, u: float, v: float, side: int) -> Tuple[Optional[float], int]:
        """Median of valid depth in a side x side square centred on depth pixel (u, v); (None, 0) if none."""
        h, w = self.depth.shape
        if not (np.isfinite(u) and np.isfinite(v)):
            return None, 0
        half = _odd(side) // 2
        # Pixel (i, j) covers [j, j+1) x [i, i+1): the pixel containing (u, v) is floor().
        cu, cv = int(np.floor(u)), int(np.floor(v))
        x0, x1 = max(cu - half, 0), min(cu + half + 1, w)
        y0, y1 = max(cv - half, 0), min(cv + half + 1, h)
        if x0 >= x1 or y0 >= y1:
            return None, 0
        patch = self.depth[y0:y1, x0:x1]
        cfg = self.config
        good = np.isfinite(patch) & (patch >= cfg.min_depth) & (patch <= cfg.max_depth)
        n = int(np.count_nonzero(good))
        if n == 0 or n < cfg.min_valid_fraction * _odd(side) ** 2:
            return None, n
        return float(np.median(patch[good])), n

    def box_window(self, box) -> int:
        x1, y1, x2, y2 = box
        cfg = self.config
        side = cfg.window_fraction * min(abs(x2 - x1), abs(y2 - y1))
        if not self.registered:
            side *= self.depth_intr.fx / self.color.fx   # box size in depth pixels
        return _odd(int(np.clip(round(side), cfg.window_min, cfg.window_max)))

    # -- lifting -------------------------------------------------------------------------------------
    def lift_pixel(self, u: float, v: float, side: int) -> LiftedPoint:
        """Lift colour pixel (u, v) with a depth square of the given side (depth pixels)."""
        if self.registered:
            z, n = self.window_median(u, v, side)
        else:
            z, n = self._unregistered_depth(u, v, side)
        if z is None:
            return LiftedPoint(depth_pixels=n)
        return LiftedPoint(self.color.backproject(u, v, z), self.covariance(u, v, z), n)

    def lift_box(self, box) -> LiftedPoint:
        x1, y1, x2, y2 = box
        return self.lift_pixel(0.5 * (x1 + x2), 0.5 * (y1 + y2), self.box_window(box))

    def lift_points(self, uv: np.ndarray, use: Optional[np.ndarray] = None):
        """Lift (N, 2) colour pixels with the keypoint window. Returns (N, 3) positions (0 where invalid),
        (N,) bool valid and the list of LiftedPoint. Points with use[i] False are not lifted."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        use = np.ones(len(uv), bool) if use is None else np.asarray(use, bool)
        if self.registered:
            return self._lift_points_registered(uv, use)
        positions = np.zeros((len(uv), 3))
        valid = np.zeros(len(uv), bool)
        points = []
        for i, (u, v) in enumerate(uv):
            p = self.lift_pixel(u, v, self.config.keypoint_window) if use[i] else LiftedPoint()
            points.append(p)
            if p.valid:
                positions[i], valid[i] = p.position, True
        return positions, valid, points

    def _lift_points_registered(self, uv: np.ndarray, use: np.ndarray):
        """Vectorised lift_points for registered depth: the same window medians, all points at once."""
        cfg = self.config
        n = len(uv)
        positions = np.zeros((n, 3))
        valid = np.zeros(n, bool)
        points = [LiftedPoint() for _ in range(n)]
        ok = use & np.all(np.isfinite(uv), axis=1)
        idx = np.nonzero(ok)[0]
        if len(idx):
            h, w = self.depth.shape
            half = _odd(cfg.keypoint_window) // 2
            offsets = np.arange(-half, half + 1)
            cu = np.floor(uv[idx, 0]).astype(np.int64)
            cv = np.floor(uv[idx, 1]).astype(np.int64)
            cols = cu[:, None] + offsets[None, :]                     # (m, side)
            rows = cv[:, None] + offsets[None, :]
            inside = ((rows >= 0) & (rows < h))[:, :, None] & ((cols >= 0) & (cols < w))[:, None, :]
            patch = self.depth[np.clip(rows, 0, h - 1)[:, :, None], np.clip(cols, 0, w - 1)[:, None, :]]
            good = inside & np.isfinite(patch) & (patch >= cfg.min_depth) & (patch <= cfg.max_depth)
            count = good.reshape(len(idx), -1).sum(axis=1)
            enough = (count > 0) & (count >= cfg.min_valid_fraction * _odd(cfg.keypoint_window) ** 2)
            # Median per row: invalid pixels sort last (NaN), so the valid ones are the first count[k].
            ordered = np.sort(np.where(good, patch, np.nan).reshape(len(idx), -1), axis=1)
            k = np.nonzero(enough)[0]
            c = count[k]
            z = ((ordered[k, (c - 1) // 2] + ordered[k, c // 2]) / 2).astype(np.float64)   # as np.median
            sel = idx[k]
            u, v = uv[sel, 0], uv[sel, 1]
            intr = self.color
            positions[sel] = np.column_stack([(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z])
            valid[sel] = True
            covs = self.covariances(u, v, z)
            for j, i in enumerate(sel):
                points[i] = LiftedPoint(positions[i].copy(), covs[j], int(c[j]))
        return positions, valid, points

    def _unregistered_depth(self, u: float, v: float, side: int) -> Tuple[Optional[float], int]:
        ray = np.array([(u - self.color.cx) / self.color.fx, (v - self.color.cy) / self.color.fy, 1.0])
        z = self.config.initial_depth
        last_pixel = None
        best: Tuple[Optional[float], int] = (None, 0)
        for _ in range(int(self.config.unregistered_iterations)):
            p_d = self.T_dc[:3, :3] @ (ray * z) + self.T_dc[:3, 3]
            if p_d[2] <= 1e-6:
                return None, 0
            ud, vd = self.depth_intr.project(p_d)
            z_d, n = self.window_median(ud, vd, side)
            if z_d is None:
                return best if best[0] is not None else (None, n)
            q_d = self.depth_intr.backproject(ud, vd, z_d)          # measured surface point, depth frame
            q_c = self.T_cd[:3, :3] @ q_d + self.T_cd[:3, 3]
            if q_c[2] <= 1e-6:
                return None, 0
            z = float(q_c[2])
            best = (z, n)
            if last_pixel is not None and np.hypot(ud - last_pixel[0], vd - last_pixel[1]) < 0.5:
                break
            last_pixel = (ud, vd)
        return best

    def covariance(self, u: float, v: float, z: float) -> np.ndarray:
        return self.covariances(np.array([u]), np.array([v]), np.array([z]))[0]

    def covariances(self, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(N, 3, 3) covariances of back-projected pixels: J diag(s_px^2, s_px^2, s_z^2) J^T."""
        cfg = self.config
        c = self.color
        u, v, z = (np.asarray(a, dtype=np.float64) for a in (u, v, z))
        sp2 = cfg.pixel_sigma ** 2
        sz2 = (cfg.noise_a + cfg.noise_b * z * z) ** 2
        # Jacobian of (u, v, z) -> (X, Y, Z): [[z/fx, 0, (u-cx)/fx], [0, z/fy, (v-cy)/fy], [0, 0, 1]].
        ax, ay = (u - c.cx) / c.fx, (v - c.cy) / c.fy
        cov = np.empty((len(z), 3, 3))
        cov[:, 0, 0] = (z / c.fx) ** 2 * sp2 + ax * ax * sz2
        cov[:, 1, 1] = (z / c.fy) ** 2 * sp2 + ay * ay * sz2
        cov[:, 2, 2] = sz2
        cov[:, 0, 1] = cov[:, 1, 0] = ax * ay * sz2
        cov[:, 0, 2] = cov[:, 2, 0] = ax * sz2
        cov[:, 1, 2] = cov[:, 2, 1] = ay * sz2
        return cov


def unknown_covariance() -> np.ndarray:
    """The message convention for an unknown position: -1 variances, 0 elsewhere."""
    return -np.eye(3)
