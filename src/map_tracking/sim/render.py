"""ROS-free RGB-D cameras of the simulator: vectorised numpy ray casting of a hallway with people.

Rendering assumes a level camera (no pitch or roll), so every image column is one vertical plane of rays:
the intersection with a vertical surface (wall, body cylinder) depends on the column only, and a body
part covers one row interval per column. Rendering costs a few column-vector solves and, per body
part, boolean work over its own bounding columns; the floor and ceiling are one solve per row.

A camera pitched down (``pitch``, e.g. a camera high on a wall looking at a crowd) is a rotation about
its optical x axis, so its image is a homography of a level image from the same point: the level image is
rendered on a virtual sensor large enough to hold every pitched ray, then resampled (colour bilinear,
depth and labels nearest; depth converted to the pitched z). Ground-truth boxes are projected with the
pitched camera itself.

Optical frame convention (REP 103): x right, y down, z forward; depth is the z coordinate (m), as a
RealSense reports it. Pixel (u, v) has its centre at integer coordinates; K = [fx 0 cx; 0 fy cy; 0 0 1].
"""
import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

try:
    import cv2
except ImportError:  # pragma: no cover - opencv is a declared dependency; nearest upsampling fallback
    cv2 = None

# Columns of R_link_optical are the optical axes expressed in the camera link (x fwd, y left, z up).
R_LINK_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# The same rotation as a quaternion (x, y, z, w), for the static link -> optical transform.
Q_LINK_OPTICAL = (-0.5, 0.5, -0.5, 0.5)


@dataclass
class CameraConfig:
    name: str = 'front'
    # Mount pose of <name>_link on base_link: m and rad (no roll).
    x: float = 0.0
    y: float = 0.0
    z: float = 0.82
    yaw: float = 0.0
    pitch: float = 0.0          # rad, > 0 looks down; |pitch| + half the vertical field of view < 80 deg
    width: int = 640
    height: int = 480
    # Intrinsics in pixels; 0 = derived: fx = fy from hfov_deg, cx, cy at the image centre.
    fx: float = 0.0
    fy: float = 0.0
    cx: float = 0.0
    cy: float = 0.0
    hfov_deg: float = 65.0      # used only when fx is 0
    rate: float = 15.0          # Hz, frames per second of sim time (used by the node)
    min_range: float = 0.3      # m, nearer depth reads 0 (hole)
    max_range: float = 6.0      # m, farther depth reads 0; ground truth lists objects up to this depth
    depth_noise_a: float = 0.001    # m, depth noise sigma = a + b z^2
    depth_noise_b: float = 0.0025   # 1/m
    hole_probability: float = 0.005         # per pixel, random dropouts
    edge_hole_probability: float = 0.3      # per pixel on a depth edge (> 0.25 m jump), as stereo shows
    # Render at width * render_scale (0 < s <= 1) and upsample (nearest): cheaper, blockier; depth noise,
    # holes, K and ground-truth boxes stay at full resolution.
    render_scale: float = 1.0

    def intrinsics(self) -> Tuple[float, float, float, float]:
        fx = self.fx if self.fx > 0 else self.width / (2.0 * math.tan(math.radians(self.hfov_deg) / 2.0))
        fy = self.fy if self.fy > 0 else fx
        cx = self.cx if self.cx > 0 else (self.width - 1) / 2.0
        cy = self.cy if self.cy > 0 else (self.height - 1) / 2.0
        return fx, fy, cx, cy

    def K(self) -> np.ndarray:
        fx, fy, cx, cy = self.intrinsics()
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def default_cameras() -> List[CameraConfig]:
    """Front (yaw 0) and back (yaw pi) RGB-D cameras, 0.82 m above the floor, as in the paper."""
    return [CameraConfig(name='front', x=0.2, yaw=0.0), CameraConfig(name='back', x=-0.2, yaw=math.pi)]


@dataclass
class GroundTruthObject:
    """One object as one camera sees it (mirrors map_tracking/GroundTruthObject)."""
    id: int
    label: str
    visible_fraction: float     # 0..1 of the full projected area: inside the image and not occluded
    x1: float                   # box of the full (unoccluded) projection, clipped to the image, pixels
    y1: float
    x2: float
    y2: float
    position: Tuple[float, float, float]    # m, body centre at half height, optical frame


@dataclass
class CameraFrame:
    camera: str
    t: float
    frame_id: str               # <camera>_color_optical_frame
    color: np.ndarray           # H x W x 3 uint8, rgb8
    depth: np.ndarray           # H x W uint16, mm (16UC1); 0 = hole or out of range
    K: np.ndarray               # 3 x 3
    objects: List[GroundTruthObject]
    T_map_optical: np.ndarray   # 4 x 4, true pose of the optical frame in map
    labels: Optional[np.ndarray] = None   # H x W uint16 person id per pixel (0 = scene), full resolution


def optical_frame(camera: str) -> str:
    return f'{camera}_color_optical_frame'


def pitch_rotation(pitch: float) -> np.ndarray:
    """R (3x3) taking a pitched optical frame's vectors into the level optical frame at the same point: a
    rotation about optical x; the pitched optical axis is (0, sin p, cos p) in the level frame (down for p > 0)."""
    c, s = math.cos(pitch), math.sin(pitch)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def camera_pose(cam: CameraConfig, base: Tuple[float, float, float], level: bool = False) -> np.ndarray:
    """T_map_optical (4x4) of `cam` for base_link at (x, y, yaw) in map; level: as if cam.pitch were 0."""
    bx, by, byaw = base
    c, s = math.cos(byaw), math.sin(byaw)
    yaw = byaw + cam.yaw
    R = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = R @ R_LINK_OPTICAL
    if cam.pitch and not level:
        T[:3, :3] = T[:3, :3] @ pitch_rotation(cam.pitch)
    T[:3, 3] = [bx + c * cam.x - s * cam.y, by + s * cam.x + c * cam.y, cam.z]
    return T


# Body layout, as fractions of the person's height h (radii in m).
LEG_TOP = 0.47
TORSO_TOP_OFFSET = 0.20     # m below the top of the head
HEAD_RADIUS = 0.10
LEG_RADIUS = 0.075
LEG_OFFSET = 0.09           # m, each leg's centre from the body axis, across the walking direction
TORSO_RADIUS = 0.20
BODY_RADIUS = 0.25          # encloses all parts: used for the ground-truth box

_WALL, _FLOOR, _CEIL = 0, 1, 2
_N_SCENE = 3
SHADES = 64         # quantised shading levels of a surface colour


def _shade_level(m):
    """Shade factor(s) in [0, 1] to a level 0 .. SHADES - 1."""
    return np.rint(np.clip(m, 0.0, 1.0) * (SHADES - 1)).astype(np.int32)
_LEGS, _TORSO, _STRIPE, _HEAD = 0, 1, 2, 3


def _cylinder_hits(o, h, centre, radius):
    """Near intersection depth per column of rays o + z h (h: (W, 2)) with a vertical cylinder; inf = miss.
    Also returns the horizontal hit points (W, 2)."""
    d = o - centre
    A = h[:, 0] ** 2 + h[:, 1] ** 2
    B = 2.0 * (d[0] * h[:, 0] + d[1] * h[:, 1])
    C = d[0] ** 2 + d[1] ** 2 - radius ** 2
    disc = B * B - 4.0 * A * C
    with np.errstate(invalid='ignore'):
        z = (-B - np.sqrt(disc)) / (2.0 * A)
    z = np.where((disc >= 0.0) & (z > 0.0), z, np.inf)
    return z


class Renderer:
    """Renders one camera. The scene (world geometry and the people's appearances) is fixed per instance."""

    def __init__(self, cam: CameraConfig, world, appearances):
        if not 0.0 < cam.render_scale <= 1.0:
            raise ValueError(f'cameras/{cam.name}/render_scale: {cam.render_scale}; allowed: 0 < s <= 1')
        self.cam, self.world = cam, world
        self.fx, self.fy, self.cx, self.cy = cam.intrinsics()
        self._level: Optional['Renderer'] = None
        if cam.pitch:
            self._setup_pitch(appearances)
        s = cam.render_scale
        self.rw, self.rh = max(1, int(round(cam.width * s))), max(1, int(round(cam.height * s)))
        sx, sy = self.rw / cam.width, self.rh / cam.height
        # Render-resolution pixel centres mapped to full-resolution pixel coordinates.
        u = (np.arange(self.rw) + 0.5) / sx - 0.5
        v = (np.arange(self.rh) + 0.5) / sy - 0.5
        self.a = ((u - self.cx) / self.fx).astype(np.float64)      # per column: x/z
        self.b = ((v - self.cy) / self.fy).astype(np.float64)      # per row: y/z (down)
        self.vv = np.arange(self.rh, dtype=np.float64)[:, None]
        self.v_of_row = v
        self._scale_y = sy
        self.appearances = appearances
        lut = [world.wall_color, world.floor_color, world.ceiling_color]
        for ap in appearances:
            lut += [ap.trousers, ap.shirt, ap.stripe_color, ap.skin]
        lut = np.array(lut, np.float64)
        # colour of (surface, shade level): uint8 rows indexed by surface * SHADES + level
        self.lut = np.clip(np.rint(lut[:, None, :] * (np.arange(SHADES) / (SHADES - 1))[None, :, None]), 0, 255)
        self.lut = self.lut.astype(np.uint8).reshape(-1, 3)
        self._bg_key, self._bg = None, None
        # banks of noise: each frame reads a seeded random window (cheaper than drawing H x W numbers)
        n = cam.width * cam.height
        bank_rng = np.random.default_rng([cam.width, cam.height, 17])
        self._normal_bank = bank_rng.standard_normal(4 * n, dtype=np.float32)
        self._uniform_bank = bank_rng.random(4 * n, dtype=np.float32)

    def _setup_pitch(self, appearances) -> None:
        """The level renderer on a virtual sensor that holds every ray of the pitched image, and the
        resampling maps (pitched pixel -> virtual pixel) with the depth factor."""
        import dataclasses
        cam = self.cam
        half_vfov = math.atan(max(self.cy, cam.height - 1 - self.cy) / self.fy)
        if abs(cam.pitch) + half_vfov >= math.radians(80.0):
            raise ValueError(f'cameras/{cam.name}/pitch: {cam.pitch} rad; allowed: |pitch| + half the vertical field '
                             f'of view ({math.degrees(half_vfov):.0f} deg) < 80 deg')
        R = pitch_rotation(cam.pitch)
        uu, vv = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
        rays = np.stack([(uu - self.cx) / self.fx, (vv - self.cy) / self.fy, np.ones_like(uu)], -1) @ R.T
        a, b = rays[..., 0] / rays[..., 2], rays[..., 1] / rays[..., 2]   # level x/z, y/z of each pitched pixel
        # The virtual sensor also holds the principal point (CameraConfig reads cx, cy <= 0 as "centre").
        u_min, u_max = min(-1, math.floor(self.fx * a.min()) - 2), max(1, math.ceil(self.fx * a.max()) + 2)
        v_min, v_max = min(-1, math.floor(self.fy * b.min()) - 2), max(1, math.ceil(self.fy * b.max()) + 2)
        virtual = dataclasses.replace(cam, pitch=0.0, width=int(u_max - u_min + 1), height=int(v_max - v_min + 1),
                                      fx=self.fx, fy=self.fy, cx=float(-u_min), cy=float(-v_min))
        self._level = Renderer(virtual, self.world, appearances)
        self._map_u = (self.fx * a - u_min).astype(np.float32)
        self._map_v = (self.fy * b - v_min).astype(np.float32)
        self._depth_factor = (1.0 / rays[..., 2]).astype(np.float32)   # pitched z = level z / (level ray z)

    def _row_of(self, v_full):
        """Fractional render row of a full-resolution row coordinate."""
        return (np.asarray(v_full) + 0.5) * self._scale_y - 0.5

    def _background(self, T):
        """Depth (float32 m) and colour index (uint16: surface * SHADES + shade) of the empty hallway seen
        from T_map_optical; cached for the last pose (a parked robot renders it once)."""
        key = tuple(np.round(T[:3, :].ravel(), 12))
        if self._bg_key == key:
            return self._bg
        w, pz = self.world, self.cam.z
        o, fwd, right = T[:2, 3], T[:2, 2], T[:2, 0]
        h = fwd[None, :] + self.a[:, None] * right[None, :]
        b = self.b
        z_wall = np.full(self.rw, np.inf)
        along = np.zeros(self.rw)
        with np.errstate(divide='ignore', invalid='ignore'):
            for axis, half in ((0, w.length / 2), (1, w.width / 2)):
                for sign in (-1.0, 1.0):
                    z = (sign * half - o[axis]) / h[:, axis]
                    better = (z > 0) & (z < z_wall)
                    z_wall = np.where(better, z, z_wall)
                    along = np.where(better, o[1 - axis] + z * h[:, 1 - axis], along)
            z_floor = np.where(b > 1e-9, pz / b, np.inf)
            z_ceil = np.where(b < -1e-9, (pz - w.wall_height) / b, np.inf)
        # per-pixel work in float32 (half the memory traffic of float64)
        f32 = np.float32
        z_wall, along = z_wall.astype(f32), along.astype(f32)
        z_floor, z_ceil, b = z_floor.astype(f32), z_ceil.astype(f32), b.astype(f32)
        hx, hy = h[:, 0].astype(f32), h[:, 1].astype(f32)
        z_plane = np.minimum(z_floor, z_ceil)
        wall_px = z_wall[None, :] <= z_plane[:, None]
        floor_row = np.isfinite(z_floor)[:, None]
        D = np.where(wall_px, z_wall[None, :], z_plane[:, None])
        S = np.where(wall_px, _WALL, np.where(floor_row, _FLOOR, _CEIL)).astype(np.int32)
        # texture: wall panels, a skirting and a rail; floor tiles; light falls off with distance
        height = f32(pz) - D * b[:, None]
        panel = (np.floor(along / f32(w.panel_width)).astype(np.int32) % 2).astype(f32)
        wall_mod = f32(0.95 - w.panel_contrast) + f32(w.panel_contrast) * panel[None, :] \
            - f32(0.25) * (height < 0.12) - f32(0.15) * ((height > 0.95) & (height < 1.05))
        tile = f32(w.tile_size)
        tiles = (np.floor((f32(o[0]) + D * hx[None, :]) / tile).astype(np.int32)
                 + np.floor((f32(o[1]) + D * hy[None, :]) / tile).astype(np.int32)) % 2
        floor_mod = f32(1.0 - w.tile_contrast) + f32(w.tile_contrast) * tiles.astype(f32)
        M = np.where(wall_px, wall_mod, np.where(floor_row, floor_mod, f32(1.0)))
        M /= f32(1.0) + f32(0.04) * np.minimum(D, f32(50.0))
        C = (S * SHADES + _shade_level(M)).astype(np.uint16)
        self._bg_key, self._bg = key, (D.astype(np.float32), C)
        return self._bg

    def render(self, base_pose, people, rng: np.random.Generator) -> CameraFrame:
        """people: list of (PersonState, Appearance index). Returns the frame (objects filled)."""
        if self._level is not None:
            color_v, depth_v, labels_v, records, counts = self._level._draw(base_pose, people)
            nearest = dict(interpolation=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
            color = cv2.remap(color_v, self._map_u, self._map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
            depth_m = cv2.remap(depth_v, self._map_u, self._map_v, **nearest) * self._depth_factor
            labels = cv2.remap(labels_v, self._map_u, self._map_v, **nearest)
            # occlusion from the virtual image (it holds the whole pitched view), truncation from the pitched box
            return self._frame(camera_pose(self.cam, base_pose), color, self._sense(depth_m, rng), labels, records,
                               counts)
        color, depth_m, labels, records, counts = self._draw(base_pose, people)
        return self._frame(camera_pose(self.cam, base_pose), color, self._sense(depth_m, rng), labels, records,
                           counts)

    def _draw(self, base_pose, people):
        """Colour, depth (m) and person labels at full resolution of a level camera, with (person, own pixel
        count) records and the visible pixel count per person id."""
        cam = self.cam
        T = camera_pose(cam, base_pose, level=True)
        o = T[:2, 3].copy()
        pz = cam.z
        fwd = T[:2, 2].copy()       # optical z in map (horizontal, level camera)
        right = T[:2, 0].copy()     # optical x in map
        h = fwd[None, :] + self.a[:, None] * right[None, :]   # (W, 2) horizontal ray per unit depth
        b = self.b
        D0, C0 = self._background(T)
        D, C = D0.copy(), C0.copy()
        L = np.zeros((self.rh, self.rw), np.uint16)

        # --- people
        records = []
        for st, k in people:
            ap = self.appearances[k]
            qx, qy = st.position[0], st.position[1]
            hgt = st.height
            base_s = _N_SCENE + 4 * k
            c, s_ = math.cos(st.yaw), math.sin(st.yaw)
            side = np.array([-s_, c])
            parts = [(np.array([qx, qy]) + LEG_OFFSET * side, LEG_RADIUS, 0.0, LEG_TOP * hgt, _LEGS),
                     (np.array([qx, qy]) - LEG_OFFSET * side, LEG_RADIUS, 0.0, LEG_TOP * hgt, _LEGS),
                     (np.array([qx, qy]), TORSO_RADIUS, LEG_TOP * hgt, hgt - TORSO_TOP_OFFSET, _TORSO)]
            own = np.zeros((self.rh, self.rw), bool)
            own_cols = [self.rw, 0]
            for centre, radius, zb, zt, part in parts:
                z = _cylinder_hits(o, h, centre, radius)
                cols = np.nonzero(np.isfinite(z))[0]
                if len(cols) == 0:
                    continue
                u0, u1 = cols[0], cols[-1] + 1
                zc = z[u0:u1]
                v0 = self._row_of(self.cy + self.fy * (pz - zt) / zc)
                v1 = self._row_of(self.cy + self.fy * (pz - zb) / zc)
                r0 = max(0, int(math.floor(np.min(v0)))); r1 = min(self.rh, int(math.ceil(np.max(v1))) + 1)
                if r0 >= r1:
                    continue
                vv = self.vv[r0:r1]
                mask = (vv >= v0[None, :]) & (vv <= v1[None, :]) & np.isfinite(zc)[None, :]
                own[r0:r1, u0:u1] |= mask
                own_cols = [min(own_cols[0], u0), max(own_cols[1], u1)]
                win = mask & (zc[None, :] < D[r0:r1, u0:u1])
                # Lambert-like shading from the hit normal
                hit = o[None, :] + zc[:, None] * h[u0:u1]
                n = (hit - centre[None, :]) / radius
                hn = h[u0:u1] / np.hypot(h[u0:u1, 0], h[u0:u1, 1])[:, None]
                shade = _shade_level(0.45 + 0.55 * np.clip(-(n * hn).sum(axis=1), 0.0, 1.0))
                cid = np.broadcast_to(((base_s + part) * SHADES + shade)[None, :], win.shape)
                if part == _TORSO and ap.stripes:
                    hh = pz - zc[None, :] * b[r0:r1, None]
                    band = np.floor((hh - zb) / (zt - zb) * (2 * ap.stripes)).astype(np.int64) % 2
                    cid = np.where(band == 1, cid + (_STRIPE - _TORSO) * SHADES, cid)
                Dv, Cv, Lv = D[r0:r1, u0:u1], C[r0:r1, u0:u1], L[r0:r1, u0:u1]
                Dv[win] = np.broadcast_to(zc[None, :], win.shape)[win]
                Cv[win] = cid[win]
                Lv[win] = st.id
            # head: a sphere, solved per pixel inside the columns of its enclosing vertical cylinder
            hc = np.array([qx, qy, hgt - HEAD_RADIUS])
            zcol = _cylinder_hits(o, h, hc[:2], HEAD_RADIUS)
            cols = np.nonzero(np.isfinite(zcol))[0]
            if len(cols):
                u0, u1 = cols[0], cols[-1] + 1
                zmin = np.min(zcol[u0:u1])
                ztop = self._row_of(self.cy + self.fy * (pz - hgt) / zmin)
                zbot = self._row_of(self.cy + self.fy * (pz - hgt + 2 * HEAD_RADIUS) / zmin)
                r0 = max(0, int(math.floor(min(ztop, zbot))) - 1)
                r1 = min(self.rh, int(math.ceil(max(ztop, zbot))) + 2)
                if r0 < r1:
                    hx, hy = h[u0:u1, 0][None, :], h[u0:u1, 1][None, :]
                    hzv = -b[r0:r1, None]
                    dx, dy, dz = o[0] - hc[0], o[1] - hc[1], pz - hc[2]
                    A = hx ** 2 + hy ** 2 + hzv ** 2
                    B = 2.0 * (dx * hx + dy * hy + dz * hzv)
                    cq = dx * dx + dy * dy + dz * dz - HEAD_RADIUS ** 2
                    disc = B * B - 4.0 * A * cq
                    with np.errstate(invalid='ignore'):
                        zs = (-B - np.sqrt(disc)) / (2.0 * A)
                    mask = (disc >= 0.0) & (zs > 0.0)
                    own[r0:r1, u0:u1] |= mask
                    own_cols = [min(own_cols[0], u0), max(own_cols[1], u1)]
                    win = mask & (zs < D[r0:r1, u0:u1])
                    Dv, Cv, Lv = D[r0:r1, u0:u1], C[r0:r1, u0:u1], L[r0:r1, u0:u1]
                    Dv[win] = zs[win]
                    Cv[win] = (base_s + _HEAD) * SHADES + int(_shade_level(0.9))
                    Lv[win] = st.id
            records.append((st, int(own.sum())))

        # --- colour, depth at full resolution
        color_r = self.lut[C]
        if (self.rw, self.rh) != (cam.width, cam.height):
            color = _upsample(color_r, cam.width, cam.height)
            depth_m = _upsample(D, cam.width, cam.height)
            labels = _upsample(L, cam.width, cam.height)
        else:
            color, depth_m, labels = color_r, D, L
        counts = np.bincount(L.ravel(), minlength=1 + max([st.id for st, _ in records] + [0]))
        return color, depth_m, labels, records, counts

    def _frame(self, T, color, depth, labels, records, counts) -> CameraFrame:
        """The frame with its ground truth: boxes projected with T (this camera's pose)."""
        cam = self.cam
        objects = []
        T_opt_map = np.linalg.inv(T)
        for st, own_px in records:
            p = T_opt_map @ np.array([st.position[0], st.position[1], st.position[2], 1.0])
            if not 0.0 < p[2] <= cam.max_range:
                continue
            box = self._box(T_opt_map, st)
            if box is None:
                continue
            full, clipped = box
            full_area = (full[2] - full[0]) * (full[3] - full[1])
            clip_area = (clipped[2] - clipped[0]) * (clipped[3] - clipped[1])
            if clip_area <= 0.0:
                continue
            vis = float(counts[st.id]) / own_px * min(1.0, clip_area / max(full_area, 1e-9)) if own_px else 0.0
            objects.append(GroundTruthObject(id=st.id, label='person', visible_fraction=float(min(1.0, vis)),
                                             x1=clipped[0], y1=clipped[1], x2=clipped[2], y2=clipped[3],
                                             position=(float(p[0]), float(p[1]), float(p[2]))))
        return CameraFrame(camera=cam.name, t=0.0, frame_id=optical_frame(cam.name), color=color, depth=depth,
                           K=cam.K(), objects=objects, T_map_optical=T, labels=labels)

    def _box(self, T_opt_map, st):
        """(full box, clipped box) of the body's enclosing cylinder, pixels; None when entirely behind."""
        ang = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
        ring = np.stack([st.position[0] + BODY_RADIUS * np.cos(ang), st.position[1] + BODY_RADIUS * np.sin(ang)], 1)
        pts = np.concatenate([np.column_stack([ring, np.zeros(24), np.ones(24)]),
                              np.column_stack([ring, np.full(24, st.height), np.ones(24)])])
        q = (T_opt_map @ pts.T)[:3]
        if np.all(q[2] <= 0.05):
            return None
        z = np.maximum(q[2], 0.05)
        u = self.fx * q[0] / z + self.cx
        v = self.fy * q[1] / z + self.cy
        full = (float(u.min()), float(v.min()), float(u.max()), float(v.max()))
        W, H = self.cam.width, self.cam.height
        clipped = (min(max(full[0], 0.0), W), min(max(full[1], 0.0), H),
                   min(max(full[2], 0.0), W), min(max(full[3], 0.0), H))
        return full, clipped

    def _sense(self, depth_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Noise (sigma = a + b z^2), edge and random holes, range limits; uint16 millimetres."""
        cam = self.cam
        z = depth_m
        hgt, wid = z.shape
        n = hgt * wid
        k0, k1 = rng.integers(0, 3 * n, 2)
        noise = self._normal_bank[k0:k0 + n].reshape(hgt, wid)
        holes = self._uniform_bank[k1:k1 + n].reshape(hgt, wid)
        noisy = z * z
        noisy *= cam.depth_noise_b
        noisy += cam.depth_noise_a
        noisy *= noise
        noisy += z
        bad = holes < cam.hole_probability
        bad |= z < cam.min_range
        bad |= z > cam.max_range
        if cam.edge_hole_probability > 0.0:
            jump = np.abs(z[:, 1:] - z[:, :-1]) > 0.25
            edge = np.zeros(z.shape, bool)
            edge[:, 1:] |= jump
            edge[:, :-1] |= jump
            # disjoint from the random holes: the top edge_hole_probability of the same uniform numbers
            edge &= holes > 1.0 - cam.edge_hole_probability
            bad |= edge
        noisy *= 1000.0
        np.clip(noisy, 0.0, 65535.0, out=noisy)
        noisy += 0.5
        mm = noisy.astype(np.uint16)
        mm[bad] = 0
        return mm


def _upsample(img, width, height):
    if cv2 is not None:
        return cv2.resize(img, (width, height), interpolation=cv2.INTER_NEAREST)
    rows = np.minimum((np.arange(height) * img.shape[0]) // height, img.shape[0] - 1)
    cols = np.minimum((np.arange(width) * img.shape[1]) // width, img.shape[1] - 1)
    return img[rows][:, cols]
