"""The ground-plane lift (ROS-free, numpy only): a box's foot point on the floor, lifted to the body centre, with
its covariance. One function, ``lift_feet``, for every camera model: the detector node's monocular mode
(``lift_boxes``: a rectified pinhole camera and the floor plane from tf, below) and the real-data benchmark
(``cameras.ground_positions``: calibrated cameras with lens distortion and homographies) both call it; each
model contributes only where a foot pixel's ray meets the floor and the derivative of that point.

The pinhole model, for cameras without depth:

A person stands on the ground: the bottom centre of its box (the foot point, pixel ``(u, v)``) is where the
viewing ray meets the ground plane. With the colour intrinsics K (rectified image, no distortion), the ray in
the camera's optical frame is ``r = K^-1 [u, v, 1]``. The ground plane is given in the same optical frame by
its unit normal ``n`` (pointing up, away from the ground) and offset ``d``: points X with ``n . X + d = 0``.
The adapter gets both from tf (the transform of the ground frame, e.g. ``base_link`` whose z = 0 is the floor,
into the camera frame; ``plane_from_transform``). The foot point is ``F = s r`` with ``s = -d / (n . r)``,
valid when ``s > 0`` (the ray points down to the ground in front of the camera, i.e. below the horizon), and
the reported position is the body centre ``P = F + body_height * n`` (default 0.9 m: the same point the depth
lift measures on the torso).

Covariance: the foot pixel has an isotropic noise ``sigma = pixel_sigma + pixel_sigma_rel * box height``
(pixels); its effect is propagated through the Jacobian of the ray-plane intersection ``dF/d(u, v)``
(closed form: ``dF/du = s (I - r n^T / (n . r)) K^-1 e_u`` and likewise for v), giving a rank-2
covariance in the plane that grows with the distance (about with s^2 / f along the viewing direction:
far people get larger covariance). The height of the body centre above the foot is uncertain by
``height_sigma`` along n, which makes the 3x3 covariance positive definite.

Boxes whose foot ray does not meet the ground in front of the camera, or meets it farther than
``max_range``, get no position (``valid`` False): a position is never invented.
"""
from dataclasses import dataclass
from typing import Tuple

import numpy as np


class GroundPlaneError(ValueError):
    """Input the ground-plane lift cannot use (bad K, bad plane); the message says why."""


@dataclass
class GroundPlaneConfig:
    body_height: float = 0.9         # m, height of the reported body centre above the foot point
    height_sigma: float = 0.15       # m, std of that height (along the plane normal)
    pixel_sigma: float = 2.0         # px, noise of the foot pixel
    pixel_sigma_rel: float = 0.02    # noise added per pixel of box height (a box's bottom edge is less sure)
    max_range: float = 30.0          # m, farther foot points are rejected (near the horizon)

    def validate(self) -> None:
        checks = [('body_height', self.body_height >= 0, '>= 0'),
                  ('height_sigma', self.height_sigma > 0, '> 0 (the covariance would be singular)'),
                  ('pixel_sigma', self.pixel_sigma > 0, '> 0'),
                  ('pixel_sigma_rel', self.pixel_sigma_rel >= 0, '>= 0'),
                  ('max_range', self.max_range > 0, '> 0')]
        for key, ok, allowed in checks:
            if not ok:
                raise GroundPlaneError(f'{key}: got {getattr(self, key)!r}, allowed: {allowed}')


def plane_from_transform(R_cam_ground, t_cam_ground) -> Tuple[np.ndarray, float]:
    """The plane z = 0 of a ground frame, in the camera frame: (unit normal n, offset d), n . X + d = 0.

    (R, t) maps ground-frame points into the camera frame, X_cam = R X_ground + t (the tf transform of the
    ground frame expressed in the camera frame). n is the ground frame's z axis (up), d = -n . t."""
    R = np.asarray(R_cam_ground, float).reshape(3, 3)
    t = np.asarray(t_cam_ground, float).reshape(3)
    if not (np.isfinite(R).all() and np.isfinite(t).all()):
        raise GroundPlaneError('ground transform: contains NaN or infinite values')
    n = R[:, 2] / np.linalg.norm(R[:, 2])
    return n, float(-n @ t)


def _check(K, normal, offset) -> Tuple[np.ndarray, np.ndarray, float]:
    K = np.asarray(K, float).reshape(3, 3)
    if not np.isfinite(K).all() or K[0, 0] <= 0 or K[1, 1] <= 0 or abs(K[2, 2] - 1) > 1e-9:
        raise GroundPlaneError(f'K: expected a pinhole matrix with fx, fy > 0 and K[2, 2] = 1, got {K.tolist()}')
    n = np.asarray(normal, float).reshape(3)
    norm = np.linalg.norm(n)
    if not np.isfinite(n).all() or norm < 1e-9:
        raise GroundPlaneError(f'plane normal: expected a finite non-zero 3-vector, got {n.tolist()}')
    if not np.isfinite(offset):
        raise GroundPlaneError(f'plane offset: expected a finite number, got {offset!r}')
    return K, n / norm, float(offset) / norm


def foot_pixels(boxes_xyxy) -> np.ndarray:
    """(N, 2) bottom centres of boxes x1, y1, x2, y2."""
    b = np.asarray(boxes_xyxy, float).reshape(-1, 4)
    return np.stack([0.5 * (b[:, 0] + b[:, 2]), np.maximum(b[:, 1], b[:, 3])], axis=1)


def intersect_ground(uv, K, normal, offset) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Foot pixels (N, 2) -> ground points F (N, 3) in the camera frame, the ray scale s (N,) and the Jacobians
    dF/d(u, v) (N, 3, 2). Rows with s <= 0 (no intersection in front of the camera) are NaN."""
    K, n, d = _check(K, normal, offset)
    uv = np.asarray(uv, float).reshape(-1, 2)
    Kinv = np.linalg.inv(K)
    r = np.concatenate([uv, np.ones((len(uv), 1))], axis=1) @ Kinv.T       # (N, 3) rays
    nr = r @ n
    with np.errstate(divide='ignore', invalid='ignore'):
        s = -d / nr
    bad = ~(s > 0) | ~np.isfinite(s)
    F = s[:, None] * r
    # dF/du = s (I - r n^T / (n.r)) Kinv[:, 0], likewise v (derivative of s r with s = -d / (n.r)).
    with np.errstate(divide='ignore', invalid='ignore'):
        P = np.eye(3)[None] - np.einsum('ni,j->nij', r, n) / nr[:, None, None]
    J = s[:, None, None] * np.einsum('nij,jk->nik', P, Kinv[:, :2])
    F[bad] = np.nan
    J[bad] = np.nan
    s = np.where(bad, np.nan, s)
    return F, s, J


def lift_feet(feet, jacobians, up, box_heights, pixel_sigma: float, pixel_sigma_rel: float, body_height: float,
              height_sigma: float) -> Tuple[np.ndarray, np.ndarray]:
    """The lift itself, for any camera model. feet (N, 3): where the foot pixels' rays meet the floor; jacobians
    (N, 3, 2): d(foot)/d(u, v); up (3,): the floor's unit normal in the same frame; box_heights (N,) px. Returns
    the body centres ``feet + body_height * up`` (N, 3) and their covariances (N, 3, 3): the foot pixel's
    isotropic noise ``pixel_sigma + pixel_sigma_rel * box height`` through the Jacobian, plus ``height_sigma``
    along ``up`` (the body centre's height above the foot)."""
    up = np.asarray(up, float).reshape(3)
    sigma = pixel_sigma + pixel_sigma_rel * np.asarray(box_heights, float)
    pos = feet + body_height * up[None, :]
    cov = np.einsum('nik,njk->nij', jacobians, jacobians) * (sigma ** 2)[:, None, None]
    cov = cov + height_sigma ** 2 * np.outer(up, up)[None]
    return pos, cov


def lift_boxes(boxes_xyxy, K, normal, offset, config: GroundPlaneConfig = GroundPlaneConfig()
               ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes (N, 4: x1, y1, x2, y2 pixels) -> body-centre positions (N, 3) and covariances (N, 3, 3) in the
    camera frame, and a validity mask (N,). Invalid rows are NaN."""
    config.validate()
    K, n, d = _check(K, normal, offset)
    b = np.asarray(boxes_xyxy, float).reshape(-1, 4)
    F, s, J = intersect_ground(foot_pixels(b), K, n, d)
    valid = np.isfinite(F).all(axis=1) & (np.linalg.norm(F, axis=1) <= config.max_range)
    pos, cov = lift_feet(F, J, n, np.abs(b[:, 3] - b[:, 1]), config.pixel_sigma, config.pixel_sigma_rel,
                         config.body_height, config.height_sigma)
    pos[~valid] = np.nan
    cov[~valid] = np.nan
    return pos, cov, valid


__all__ = ['GroundPlaneConfig', 'GroundPlaneError', 'plane_from_transform', 'foot_pixels', 'intersect_ground',
           'lift_feet', 'lift_boxes']
