"""Camera models that map an image point to the ground plane and back (ROS-free, numpy only).

Three models, one interface (``GroundModel``): ``image_to_ground(uv) -> (N, 2)`` metres on the ground plane
z = 0 of the world frame, ``ground_to_image(xy) -> (N, 2)`` pixels, and ``ground_covariance(uv, sigma_px)``
-> (N, 2, 2), the covariance of the ground point for an isotropic pixel noise (first order: J diag(s^2) J^T
with J the 2x2 Jacobian of image -> ground at that pixel, by central differences; a far person's foot pixel
spans more metres, so far people get a larger covariance).

- ``TsaiCamera``: the Tsai model of the PETS 2009 calibration files (``View_00N.xml``; R. Willson's
  conventions): world (mm) -> camera ``Xc = R Xw + T`` with ``R = Rz(rz) Ry(ry) Rx(rx)``; undistorted sensor
  point ``xu = f Xc / Zc`` (mm); radial distortion ``xu = xd (1 + kappa1 rd^2)``; pixels
  ``u = sx xd / dpx + cx``, ``v = yd / dpy + cy``. Results are returned in metres (world mm / 1000).
- ``HomographyGround``: a 3x3 H with ``[x, y, 1] ~ H [u, v, 1]`` (image pixels -> ground metres), e.g. fitted
  by ``fit_homography`` from ground-truth foot points and their world coordinates (TUD-Stadtmitte).
- ``OpenCvCamera``: K, distortion, rvec, tvec of an OpenCV calibration (Wildtrack). ``unit`` is the length
  unit of the extrinsic (Wildtrack: centimetres, ``unit=0.01``), results are metres.

``fit_homography(image_points, world_points)``: normalised DLT (Hartley), optionally inside RANSAC.

Heights: a model that can project 3D points (``world_to_image``: Tsai, OpenCV, and a homography that carries
its camera's projection matrix ``P`` -- the level train cameras, the synthetic cameras, or
``camera_from_homography``) gives ``implied_heights(boxes)``: how tall a person standing at a box's foot point
must be for the box's top edge to be where it is; and ``image_to_plane(uv, z)``, the ray's point at height z,
which ``head_positions`` uses to place a person whose feet are hidden by the top of its box. A detection too
tall for anyone (a poster, a reflection, a box over two people) can then be dropped and one too short lifted
by its head (``mot_benchmark.gate_heights``).
"""
import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Tuple

import numpy as np

from .ground_plane import lift_feet


class CalibrationError(ValueError):
    """A calibration file or matrix that cannot be used; the message says which and why."""


def _points(p, what: str = 'points') -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f'{what}: expected (N, 2), got shape {a.shape}')
    return a


class GroundModel:
    """Image <-> ground plane. Subclasses implement image_to_ground and ground_to_image."""

    def image_to_ground(self, uv) -> np.ndarray:   # pragma: no cover - interface
        raise NotImplementedError

    def ground_to_image(self, xy) -> np.ndarray:   # pragma: no cover - interface
        raise NotImplementedError

    def world_to_image(self, xyz) -> np.ndarray:
        """(N, 3) world points (m, z up from the ground) -> (N, 2) pixels; a model without 3D raises."""
        raise NotImplementedError(f'{type(self).__name__}: no 3D projection (ground plane only)')

    def image_to_plane(self, uv, z: float) -> np.ndarray:
        """(N, 2) pixels -> (N, 2) x, y (m) where their rays meet the horizontal plane at height z (m); NaN
        where they do not meet it in front of the camera. z = 0 is image_to_ground; other heights need 3D."""
        if z == 0.0:
            return self.image_to_ground(uv)
        raise NotImplementedError(f'{type(self).__name__}: no 3D projection (ground plane only)')

    @property
    def has_heights(self) -> bool:
        """Whether ``implied_heights`` can answer (the model projects 3D points)."""
        return type(self).world_to_image is not GroundModel.world_to_image

    def implied_heights(self, boxes_xywh, iterations: int = 8) -> np.ndarray:
        """(N,) metres: the height z at which the vertical through each box's ground foot point projects onto
        the row of the box's top edge (secant iterations on z: for a pinhole the row is a Moebius function of
        z, so a few suffice). NaN where the foot point is not on the ground or the model has no 3D."""
        b = np.asarray(boxes_xywh, float).reshape(-1, 4)
        out = np.full(len(b), np.nan)
        if not len(b) or not self.has_heights:
            return out
        xy = self.image_to_ground(foot_points(b))
        ok = np.isfinite(xy).all(axis=1)
        if not ok.any():
            return out
        xy, top = xy[ok], b[ok, 1]

        def row(z):
            return self.world_to_image(np.column_stack([xy, z]))[:, 1]
        z0, z1 = np.zeros(len(xy)), np.full(len(xy), 2.0)
        r0, r1 = row(z0) - top, row(z1) - top
        with np.errstate(divide='ignore', invalid='ignore'):
            for _ in range(iterations):
                step = np.where(np.abs(r1 - r0) > 1e-12, r1 * (z1 - z0) / (r1 - r0), 0.0)
                z0, r0 = z1, r1
                z1 = z1 - step
                r1 = row(z1) - top
        z1[~(np.abs(r1) < 0.5)] = np.nan      # did not converge within half a pixel (behind the camera, ...)
        out[np.flatnonzero(ok)] = z1
        return out

    def ground_jacobian(self, uv, step: float = 0.5, z: float = 0.0) -> np.ndarray:
        """(N, 2, 2): d(x, y) / d(u, v) at each pixel (central differences, `step` pixels) of its ray's point on
        the plane at height z (m; 0: the ground)."""
        uv = _points(uv)
        du = np.array([step, 0.0])
        dv = np.array([0.0, step])
        ju = (self.image_to_plane(uv + du, z) - self.image_to_plane(uv - du, z)) / (2 * step)
        jv = (self.image_to_plane(uv + dv, z) - self.image_to_plane(uv - dv, z)) / (2 * step)
        return np.stack([ju, jv], axis=2)

    def ground_covariance(self, uv, sigma_px, z: float = 0.0) -> np.ndarray:
        """(N, 2, 2) covariance (m^2) of the ground point (or, with z, the point at height z m) of each pixel for
        an isotropic pixel noise sigma_px (a scalar or one per point)."""
        uv = _points(uv)
        j = self.ground_jacobian(uv, z=z)
        s2 = np.broadcast_to(np.asarray(sigma_px, float) ** 2, (len(uv),))
        return np.einsum('nij,nkj->nik', j, j) * s2[:, None, None]


def _ray_to_plane(centre: np.ndarray, directions: np.ndarray, z: float) -> np.ndarray:
    """(N, 2) x, y where the rays centre + t d (t > 0) meet the plane at height z (world units); NaN where a ray
    is parallel to it or points away."""
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (z - centre[2]) / directions[:, 2]
    p = centre[None, :] + t[:, None] * directions
    p[~(t > 0)] = np.nan
    return p[:, :2]


# ---------------------------------------------------------------------------------------------------------
# Tsai (PETS 2009)
# ---------------------------------------------------------------------------------------------------------
def tsai_rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """R = Rz(rz) Ry(ry) Rx(rx), as in Willson's Tsai calibration code."""
    sa, ca = np.sin(rx), np.cos(rx)
    sb, cb = np.sin(ry), np.cos(ry)
    sg, cg = np.sin(rz), np.cos(rz)
    return np.array([[cb * cg, cg * sa * sb - ca * sg, sa * sg + ca * cg * sb],
                     [cb * sg, sa * sb * sg + ca * cg, ca * sb * sg - cg * sa],
                     [-sb, cb * sa, ca * cb]])


@dataclass
class TsaiCamera(GroundModel):
    focal: float        # mm
    kappa1: float       # 1/mm^2
    cx: float           # px
    cy: float           # px
    sx: float           # horizontal scale factor
    dpx: float          # mm per px (effective, = dx * ncx / nfx)
    dpy: float          # mm per px
    R: np.ndarray       # (3, 3) world -> camera
    T: np.ndarray       # (3,) mm
    width: int = 0
    height: int = 0
    unit: float = 1e-3  # world length unit in metres (PETS: mm)

    @classmethod
    def from_xml(cls, path) -> 'TsaiCamera':
        path = Path(path)
        try:
            root = ET.parse(path).getroot()
            g, i, e = root.find('Geometry'), root.find('Intrinsic'), root.find('Extrinsic')
            if g is None or i is None or e is None:
                raise CalibrationError(f'{path}: expected <Geometry>, <Intrinsic> and <Extrinsic> elements')
            f = lambda el, k: float(el.attrib[k])  # noqa: E731
            dx, ncx, nfx, dy = f(g, 'dx'), f(g, 'ncx'), f(g, 'nfx'), f(g, 'dy')
            dpx = float(g.attrib['dpx']) if 'dpx' in g.attrib else dx * ncx / nfx
            dpy = float(g.attrib['dpy']) if 'dpy' in g.attrib else dy
            return cls(focal=f(i, 'focal'), kappa1=f(i, 'kappa1'), cx=f(i, 'cx'), cy=f(i, 'cy'), sx=f(i, 'sx'),
                       dpx=dpx, dpy=dpy, R=tsai_rotation(f(e, 'rx'), f(e, 'ry'), f(e, 'rz')),
                       T=np.array([f(e, 'tx'), f(e, 'ty'), f(e, 'tz')]),
                       width=int(float(g.attrib.get('width', 0))), height=int(float(g.attrib.get('height', 0))))
        except (ET.ParseError, KeyError, ValueError) as err:
            if isinstance(err, CalibrationError):
                raise
            raise CalibrationError(f'{path}: not a Tsai calibration file ({err})') from None

    @property
    def centre(self) -> np.ndarray:
        """Camera centre in world units."""
        return -self.R.T @ self.T

    def distorted_sensor(self, uv) -> np.ndarray:
        uv = _points(uv)
        return np.stack([self.dpx * (uv[:, 0] - self.cx) / self.sx, self.dpy * (uv[:, 1] - self.cy)], axis=1)

    def undistort_sensor(self, xd: np.ndarray) -> np.ndarray:
        r2 = (xd ** 2).sum(axis=1, keepdims=True)
        return xd * (1.0 + self.kappa1 * r2)

    def distort_sensor(self, xu: np.ndarray, iterations: int = 30) -> np.ndarray:
        """Inverse of undistort_sensor (fixed point xd = xu / (1 + k |xd|^2), converges for |k r^2| << 1)."""
        xd = xu.copy()
        for _ in range(iterations):
            xd = xu / (1.0 + self.kappa1 * (xd ** 2).sum(axis=1, keepdims=True))
        return xd

    def rays(self, uv) -> np.ndarray:
        """(N, 3) world-frame directions of the rays through the pixels (not normalised)."""
        xu = self.undistort_sensor(self.distorted_sensor(uv))
        dc = np.concatenate([xu, np.full((len(xu), 1), self.focal)], axis=1)
        return dc @ self.R      # = (R^T dc^T)^T

    def image_to_ground(self, uv) -> np.ndarray:
        return self.image_to_plane(uv, 0.0)

    def image_to_plane(self, uv, z: float) -> np.ndarray:
        return _ray_to_plane(self.centre, self.rays(uv), z / self.unit) * self.unit

    def world_to_image(self, xyz) -> np.ndarray:
        """(N, 3) world points in metres -> (N, 2) pixels (NaN behind the camera)."""
        w = np.asarray(xyz, float).reshape(-1, 3) / self.unit
        pc = w @ self.R.T + self.T
        with np.errstate(divide='ignore', invalid='ignore'):
            xu = self.focal * pc[:, :2] / pc[:, 2:3]
        xd = self.distort_sensor(xu)
        uv = np.stack([self.sx * xd[:, 0] / self.dpx + self.cx, xd[:, 1] / self.dpy + self.cy], axis=1)
        uv[~(pc[:, 2] > 0)] = np.nan
        return uv

    def ground_to_image(self, xy) -> np.ndarray:
        xy = _points(xy)
        return self.world_to_image(np.concatenate([xy, np.zeros((len(xy), 1))], axis=1))


# ---------------------------------------------------------------------------------------------------------
# Homography
# ---------------------------------------------------------------------------------------------------------
def _apply_h(H: np.ndarray, p: np.ndarray) -> np.ndarray:
    q = np.concatenate([p, np.ones((len(p), 1))], axis=1) @ H.T
    with np.errstate(divide='ignore', invalid='ignore'):
        return q[:, :2] / q[:, 2:3]


@dataclass
class HomographyGround(GroundModel):
    H: np.ndarray       # (3, 3): [x, y, 1] ~ H [u, v, 1], image pixels -> ground metres
    # (3, 4) optional: the camera's projection [u, v, 1] ~ P [x, y, z, 1] (world metres, z up), scaled as
    # K [R | t] (its third coordinate is the depth), consistent with H (columns 0, 1, 3 ~ H^-1); without it the
    # model has no 3D (no implied_heights)
    P: Optional[np.ndarray] = None

    def __post_init__(self):
        self.H = np.asarray(self.H, float).reshape(3, 3)
        if not np.isfinite(self.H).all() or abs(np.linalg.det(self.H)) < 1e-300:
            raise CalibrationError('homography: expected a finite, invertible 3x3 matrix')
        self.H_inv = np.linalg.inv(self.H)
        if self.P is not None:
            self.P = np.asarray(self.P, float).reshape(3, 4)
            if not np.isfinite(self.P).all():
                raise CalibrationError('homography: the projection matrix P must be finite')
            g = self.P[:, [0, 1, 3]]
            g = g / np.linalg.norm(g)
            h = self.H_inv / np.linalg.norm(self.H_inv)
            if min(np.abs(g - h).max(), np.abs(g + h).max()) > 1e-6:
                raise CalibrationError('homography: P does not map the ground plane as H^-1 does')

    @property
    def has_heights(self) -> bool:
        return self.P is not None

    def image_to_plane(self, uv, z: float) -> np.ndarray:
        if z == 0.0 or self.P is None:
            return super().image_to_plane(uv, z)
        g = np.column_stack([self.P[:, 0], self.P[:, 1], self.P[:, 2] * z + self.P[:, 3]])
        xy = _apply_h(np.linalg.inv(g), _points(uv))
        depth = np.column_stack([xy, np.full(len(xy), z), np.ones(len(xy))]) @ self.P[2]
        xy[~(depth > 0)] = np.nan
        return xy

    def world_to_image(self, xyz) -> np.ndarray:
        if self.P is None:
            return super().world_to_image(xyz)
        w = np.asarray(xyz, float).reshape(-1, 3)
        q = np.concatenate([w, np.ones((len(w), 1))], axis=1) @ self.P.T
        with np.errstate(divide='ignore', invalid='ignore'):
            uv = q[:, :2] / q[:, 2:3]
        uv[~(q[:, 2] > 0)] = np.nan      # behind the camera (P = K [R | t]: the third row is the depth)
        return uv

    def image_to_ground(self, uv) -> np.ndarray:
        return _apply_h(self.H, _points(uv))

    def ground_to_image(self, xy) -> np.ndarray:
        return _apply_h(self.H_inv, _points(xy))

    def to_dict(self) -> dict:
        return {'type': 'homography', 'maps': 'image pixels (u, v) -> ground plane metres (x, y)',
                'H': [[float(v) for v in row] for row in self.H]}

    def save(self, path) -> None:
        """json (.json) or yaml (any other suffix; the yaml is written by hand, no PyYAML needed)."""
        path = Path(path)
        d = self.to_dict()
        if path.suffix == '.json':
            path.write_text(json.dumps(d, indent=2) + '\n')
        else:
            rows = '\n'.join(f'  - [{", ".join(repr(v) for v in row)}]' for row in d['H'])
            path.write_text(f"# {d['maps']}: [x, y, 1] ~ H [u, v, 1]\ntype: homography\nH:\n{rows}\n")

    @classmethod
    def load(cls, path) -> 'HomographyGround':
        return cls.from_dict(_read_json_or_yaml(path), path)

    @classmethod
    def from_dict(cls, d, source='') -> 'HomographyGround':
        try:
            return cls(np.asarray(d['H'], float))
        except (KeyError, TypeError, ValueError) as err:
            raise CalibrationError(f'{source}: not a homography file ({err})') from None


def _read_json_or_yaml(path):
    """The parsed content of a camera-model file: json by its suffix, else yaml."""
    import yaml
    path = Path(path)
    text = path.read_text()
    try:
        return json.loads(text) if path.suffix == '.json' else yaml.safe_load(text)
    except (ValueError, yaml.YAMLError) as err:
        raise CalibrationError(f'{path}: not json/yaml ({err})') from None


def _normaliser(p: np.ndarray) -> np.ndarray:
    """Hartley: translate to the centroid, scale to a mean distance of sqrt(2)."""
    c = p.mean(axis=0)
    d = np.sqrt(((p - c) ** 2).sum(axis=1)).mean()
    s = np.sqrt(2) / d if d > 0 else 1.0
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])


def _dlt(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    Ts, Td = _normaliser(src), _normaliser(dst)
    s = _apply_h(Ts, src)
    d = _apply_h(Td, dst)
    n = len(s)
    A = np.zeros((2 * n, 9))
    A[0::2, 0:2] = s
    A[0::2, 2] = 1
    A[0::2, 6:8] = -d[:, :1] * s
    A[0::2, 8] = -d[:, 0]
    A[1::2, 3:5] = s
    A[1::2, 5] = 1
    A[1::2, 6:8] = -d[:, 1:2] * s
    A[1::2, 8] = -d[:, 1]
    _, _, vt = np.linalg.svd(A)
    Hn = vt[-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[2, 2] if abs(H[2, 2]) > 1e-12 else H / np.linalg.norm(H)


@dataclass
class HomographyFit:
    H: np.ndarray
    inliers: np.ndarray         # (N,) bool
    rms: float                  # m, RMS ground error of the inliers
    median: float               # m, median ground error of all points

    @property
    def model(self) -> HomographyGround:
        return HomographyGround(self.H)


def fit_homography(image_points, world_points, ransac_threshold: Optional[float] = None,
                   iterations: int = 2000, seed: int = 0) -> HomographyFit:
    """H with [x, y, 1] ~ H [u, v, 1] from >= 4 correspondences (normalised DLT, least squares in algebraic
    error). With ``ransac_threshold`` (metres on the ground), RANSAC on minimal 4-point samples first, then a
    refit on the inliers."""
    src, dst = _points(image_points, 'image_points'), _points(world_points, 'world_points')
    if len(src) != len(dst):
        raise ValueError(f'got {len(src)} image points and {len(dst)} world points')
    ok = np.isfinite(src).all(axis=1) & np.isfinite(dst).all(axis=1)
    src, dst = src[ok], dst[ok]
    if len(src) < 4:
        raise ValueError(f'a homography needs at least 4 finite correspondences, got {len(src)}')
    inliers = np.ones(len(src), bool)
    if ransac_threshold is not None:
        rng = np.random.default_rng(seed)
        best = -1
        for _ in range(int(iterations)):
            pick = rng.choice(len(src), 4, replace=False)
            try:
                H = _dlt(src[pick], dst[pick])
            except np.linalg.LinAlgError:
                continue
            err = np.linalg.norm(_apply_h(H, src) - dst, axis=1)
            inl = err <= ransac_threshold
            if inl.sum() > best:
                best, inliers = inl.sum(), inl
        if inliers.sum() < 4:
            raise ValueError('RANSAC found fewer than 4 inliers; raise ransac_threshold')
    H = _dlt(src[inliers], dst[inliers])
    err = np.linalg.norm(_apply_h(H, src) - dst, axis=1)
    full = np.zeros(len(ok), bool)
    full[np.flatnonzero(ok)[inliers]] = True
    return HomographyFit(H, full, float(np.sqrt(np.mean(err[inliers] ** 2))), float(np.median(err)))


def camera_from_homography(H, width: int, height: int) -> np.ndarray:
    """The projection matrix P (3, 4) of the camera behind a ground homography H (image -> ground, metres),
    assuming square pixels, no skew and the principal point at the image centre (the usual case; a fitted
    homography alone cannot say more): with K = [[f, 0, cx], [0, f, cy], [0, 0, 1]], K^-1 H^-1 = s [r1 r2 t],
    and r1 . r2 = 0, |r1| = |r2| each give f^2 (Zhang's constraints); r3 = +-r1 x r2, the sign that puts the
    camera above the ground (z up on its side). Raises CalibrationError when no positive f^2 comes out (the
    image plane parallel to the ground: heights are then unobservable)."""
    g = np.linalg.inv(np.asarray(H, float).reshape(3, 3))
    c = np.array([[1.0, 0.0, -width / 2.0], [0.0, 1.0, -height / 2.0], [0.0, 0.0, 1.0]])
    a = c @ g
    h1, h2 = a[:, 0], a[:, 1]
    est, wts = [], []
    for num, den in ((-(h1[0] * h2[0] + h1[1] * h2[1]), h1[2] * h2[2]),
                     (-(h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2), h1[2] ** 2 - h2[2] ** 2)):
        if abs(den) > 1e-15 and num / den > 0:
            est.append(num / den)
            wts.append(den ** 2)
    if not est:
        raise CalibrationError('homography: no focal length is consistent with it (image plane parallel to '
                               'the ground?); heights are unobservable')
    f = float(np.sqrt(np.average(est, weights=wts)))
    K = np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])
    m = np.linalg.inv(K) @ g
    scale = 2.0 / (np.linalg.norm(m[:, 0]) + np.linalg.norm(m[:, 1]))
    m = m * scale
    if m[2, 2] < 0:                       # the ground origin in front of the camera: positive depth
        m = -m
    r1, r2, t = m[:, 0], m[:, 1], m[:, 2]
    r3 = np.cross(r1, r2)
    r3 /= np.linalg.norm(r3)
    R = np.column_stack([r1, r2, r3])
    if (-np.linalg.solve(R, t))[2] < 0:   # camera centre below the ground: z points the other way
        r3 = -r3
    return K @ np.column_stack([r1, r2, r3, t])


def foot_points(boxes_xywh) -> np.ndarray:
    """Bottom centre (u, v) of MOT boxes (x, y, w, h)."""
    b = np.asarray(boxes_xywh, float).reshape(-1, 4)
    return np.stack([b[:, 0] + 0.5 * b[:, 2], b[:, 1] + b[:, 3]], axis=1)


def fit_homography_from_gt(gt_path, ransac_threshold: Optional[float] = 0.5) -> HomographyFit:
    """Fit image -> ground from a MOT15 ground-truth file: foot points (bottom centre of each box) against
    the world columns wx, wy (metres); rows without world coordinates are skipped."""
    from ..evaluation.mot_io import read_mot
    gt = read_mot(gt_path)
    if gt.layout != 'mot15':
        raise ValueError(f'{gt_path}: needs a MOT15 file with world columns (wx, wy), got layout {gt.layout}')
    keep = (gt.conf != 0) & np.isfinite(gt.world).all(axis=1)
    if keep.sum() < 4:
        raise ValueError(f'{gt_path}: fewer than 4 rows with world coordinates')
    return fit_homography(foot_points(gt.boxes[keep]), gt.world[keep, :2], ransac_threshold=ransac_threshold)


# ---------------------------------------------------------------------------------------------------------
# OpenCV calibration (Wildtrack)
# ---------------------------------------------------------------------------------------------------------
def _rodrigues(rvec) -> np.ndarray:
    r = np.asarray(rvec, float).reshape(3)
    theta = np.linalg.norm(r)
    if theta < 1e-12:
        return np.eye(3)
    k = r / theta
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * Kx + (1 - np.cos(theta)) * Kx @ Kx


def _opencv_numbers(node) -> np.ndarray:
    data = node.find('data')
    text = data.text if data is not None else node.text
    return np.array([float(v) for v in (text or '').split()])


@dataclass
class OpenCvCamera(GroundModel):
    K: np.ndarray               # (3, 3)
    dist: np.ndarray            # (k1, k2, p1, p2[, k3])
    R: np.ndarray               # (3, 3) world -> camera
    t: np.ndarray               # (3,) in `unit`
    unit: float = 0.01          # metres per world unit of the extrinsic (Wildtrack: cm)
    name: str = ''

    @classmethod
    def from_xml(cls, intrinsic_path, extrinsic_path, unit: float = 0.01, name: str = '') -> 'OpenCvCamera':
        try:
            ri, re_ = ET.parse(intrinsic_path).getroot(), ET.parse(extrinsic_path).getroot()
            K = _opencv_numbers(ri.find('camera_matrix')).reshape(3, 3)
            dnode = ri.find('distortion_coefficients')
            dist = _opencv_numbers(dnode) if dnode is not None else np.zeros(5)
            rvec = _opencv_numbers(re_.find('rvec'))
            tvec = _opencv_numbers(re_.find('tvec'))
            if rvec.size != 3 or tvec.size != 3:
                raise ValueError(f'rvec/tvec need 3 values, got {rvec.size}/{tvec.size}')
        except (ET.ParseError, AttributeError, ValueError) as err:
            raise CalibrationError(f'{intrinsic_path} / {extrinsic_path}: not an OpenCV calibration ({err})') \
                from None
        return cls(K, dist, _rodrigues(rvec), tvec, unit, name)

    def _distort(self, xn: np.ndarray) -> np.ndarray:
        d = np.zeros(5)
        d[:min(5, self.dist.size)] = self.dist[:5]
        k1, k2, p1, p2, k3 = d
        x, y = xn[:, 0], xn[:, 1]
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
        return np.stack([x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                         y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y], axis=1)

    def _undistort(self, xd: np.ndarray, iterations: int = 20) -> np.ndarray:
        if not np.any(self.dist):
            return xd
        xn = xd.copy()
        for _ in range(iterations):
            xn = xn + (xd - self._distort(xn))
        return xn

    def world_to_image(self, xyz_m) -> np.ndarray:
        w = np.asarray(xyz_m, float).reshape(-1, 3) / self.unit
        pc = w @ self.R.T + self.t
        with np.errstate(divide='ignore', invalid='ignore'):
            xn = pc[:, :2] / pc[:, 2:3]
        xd = self._distort(xn)
        uv = xd @ self.K[:2, :2].T + self.K[:2, 2]
        uv[~(pc[:, 2] > 0)] = np.nan
        return uv

    def ground_to_image(self, xy) -> np.ndarray:
        xy = _points(xy)
        return self.world_to_image(np.concatenate([xy, np.zeros((len(xy), 1))], axis=1))

    def image_to_ground(self, uv) -> np.ndarray:
        return self.image_to_plane(uv, 0.0)

    def image_to_plane(self, uv, z: float) -> np.ndarray:
        uv = _points(uv)
        xd = (uv - self.K[:2, 2]) @ np.linalg.inv(self.K[:2, :2]).T
        xn = self._undistort(xd)
        dc = np.concatenate([xn, np.ones((len(xn), 1))], axis=1)
        return _ray_to_plane(-self.R.T @ self.t, dc @ self.R, z / self.unit) * self.unit


def opencv_camera_from_dict(d: dict, source='') -> OpenCvCamera:
    """An OpenCvCamera from ``type: opencv`` with ``K`` (3x3 px), ``dist`` (k1, k2, p1, p2[, k3]; optional),
    the world -> camera rotation as ``rvec`` (Rodrigues) or ``R`` (3x3), ``tvec`` (world origin in the camera
    frame, in world units) and ``unit`` (metres per world unit; default 1). The world's z axis points up from
    the ground plane z = 0."""
    try:
        K = np.asarray(d['K'], float).reshape(3, 3)
        dist = np.asarray(d.get('dist', np.zeros(5)), float).reshape(-1)
        if 'R' in d:
            R = np.asarray(d['R'], float).reshape(3, 3)
        else:
            R = _rodrigues(np.asarray(d['rvec'], float).reshape(3))
        t = np.asarray(d['tvec'], float).reshape(3)
        unit = float(d.get('unit', 1.0))
    except (KeyError, TypeError, ValueError) as err:
        raise CalibrationError(f'{source}: not an OpenCV camera (type: opencv needs K, rvec or R, tvec; {err!r})') \
            from None
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(R)) and np.all(np.isfinite(t)) and unit > 0):
        raise CalibrationError(f'{source}: OpenCV camera values must be finite and unit > 0')
    if abs(np.linalg.det(R) - 1.0) > 1e-3 or np.abs(R @ R.T - np.eye(3)).max() > 1e-3:
        raise CalibrationError(f'{source}: R is not a rotation (det {np.linalg.det(R):.4f})')
    return OpenCvCamera(K, dist, R, t, unit, str(d.get('name', '')))


def load_ground_model(path) -> GroundModel:
    """A ground model from a file: a Tsai xml (PETS 2009); a json/yaml homography (written by
    HomographyGround.save, ``H``); or a json/yaml OpenCV camera (``type: opencv``; opencv_camera_from_dict)."""
    path = Path(path)
    if path.suffix == '.xml':
        return TsaiCamera.from_xml(path)
    d = _read_json_or_yaml(path)
    if isinstance(d, dict) and d.get('type') == 'opencv':
        return opencv_camera_from_dict(d, path)
    return HomographyGround.from_dict(d, path)


def ground_positions(model: GroundModel, boxes_xywh, sigma_px: float = 2.0, sigma_rel: float = 0.0,
                     z: float = 0.0, sigma_z: float = 0.1) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Foot points of MOT boxes -> ground positions (N, 3) at height z, covariances (N, 3, 3) and a validity
    mask: the one lift (ground_plane.lift_feet) with z as the body height and sigma_z as its std. The foot pixel's noise is ``sigma_px + sigma_rel * box height`` (a box's bottom edge is less
    certain for large boxes, and a truncated box even more); z gets sigma_z."""
    b = np.asarray(boxes_xywh, float).reshape(-1, 4)
    uv = foot_points(b)
    xy = model.image_to_ground(uv)
    feet = np.concatenate([xy, np.zeros((len(b), 1))], axis=1)
    jacobians = np.zeros((len(b), 3, 2))
    if len(b):
        jacobians[:, :2, :] = model.ground_jacobian(uv)
    pos, cov = lift_feet(feet, jacobians, (0.0, 0.0, 1.0), b[:, 3], sigma_px, sigma_rel, z, sigma_z)
    valid = np.isfinite(pos).all(axis=1) & np.isfinite(cov).all(axis=(1, 2))
    return pos, cov, valid


def head_positions(model: GroundModel, boxes_xywh, person_height: float = 1.7, sigma_height: float = 0.1,
                   sigma_px: float = 2.0, sigma_rel: float = 0.0, sigma_z: float = 0.1
                   ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground positions from the top of the boxes instead of their feet, for boxes whose feet are hidden or
    cut off: the top-centre pixel's ray meets the plane at ``person_height`` above the person's feet. Returns
    positions (N, 3) at z = 0, covariances (N, 3, 3) and a validity mask, like ground_positions; the
    covariance adds the height prior's ``sigma_height`` through d(x, y)/dz to the pixel noise (``sigma_px +
    sigma_rel * box height`` through d(x, y)/d(u, v)). Needs a model with 3D (``has_heights``)."""
    b = np.asarray(boxes_xywh, float).reshape(-1, 4)
    n = len(b)
    pos, cov = np.zeros((n, 3)), np.zeros((n, 3, 3))
    if not n:
        return pos, cov, np.zeros(0, bool)
    uv = np.stack([b[:, 0] + 0.5 * b[:, 2], b[:, 1]], axis=1)
    xy = model.image_to_plane(uv, person_height)
    dz = 0.05
    jz = (model.image_to_plane(uv, person_height + dz) - model.image_to_plane(uv, person_height - dz)) / (2 * dz)
    cov[:, :2, :2] = model.ground_covariance(uv, sigma_px + sigma_rel * b[:, 3], z=person_height) \
        + np.einsum('ni,nj->nij', jz, jz) * sigma_height ** 2
    cov[:, 2, 2] = sigma_z ** 2
    pos[:, :2] = xy
    valid = np.isfinite(xy).all(axis=1) & np.isfinite(cov).all(axis=(1, 2))
    return pos, cov, valid


def pinhole(model: GroundModel) -> Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(K (3, 3) px, R (3, 3) world -> camera, camera centre (3,) m) of a model's camera, lens distortion left out
    (what a visibility test needs); None for a ground-only homography."""
    if isinstance(model, TsaiCamera):
        K = np.array([[model.focal * model.sx / model.dpx, 0.0, model.cx], [0.0, model.focal / model.dpy, model.cy],
                      [0.0, 0.0, 1.0]])
        return K, np.asarray(model.R, float), model.centre * model.unit
    if isinstance(model, OpenCvCamera):
        R = np.asarray(model.R, float)
        return np.asarray(model.K, float), R, -R.T @ np.asarray(model.t, float) * model.unit
    if isinstance(model, HomographyGround) and model.P is not None:
        from scipy.linalg import rq
        P = np.asarray(model.P, float)
        P = P * np.sign(np.linalg.det(P[:, :3]))
        K, R = rq(P[:, :3])
        D = np.diag(np.sign(np.diag(K)))
        K, R = K @ D, D @ R
        t = np.linalg.solve(K, P[:, 3])
        return K / K[2, 2], R, -R.T @ t
    return None


def camera_view(model: GroundModel, width: int, height: int, max_range: float = float('inf')):
    """The tracker's view of the model's camera (tracking.CameraView: its pose in the world frame and pinhole
    intrinsics, ``width`` x ``height`` px, up to ``max_range`` m), or None where the model has no camera (a
    ground-only homography) or the image size is unknown."""
    cam = pinhole(model)
    if cam is None or not (width > 0 and height > 0):
        return None
    from ..tracking import CameraView
    K, R, centre = cam
    T = np.eye(4)
    T[:3, :3] = R.T
    T[:3, 3] = centre
    return CameraView(T, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), int(width), int(height),
                      0.1, float(max_range))


__all__ = ['camera_view', 'pinhole', 'CalibrationError', 'GroundModel', 'TsaiCamera', 'HomographyGround', 'HomographyFit', 'OpenCvCamera',
           'opencv_camera_from_dict', 'camera_from_homography', 'fit_homography', 'fit_homography_from_gt',
           'foot_points', 'head_positions', 'load_ground_model', 'ground_positions', 'tsai_rotation']
