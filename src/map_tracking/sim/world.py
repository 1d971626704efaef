"""ROS-free world of the RGB-D simulator: a hallway, the robot's path, and people walking in it.

Frames: `map` has its origin at the hallway's centre, x along the hallway, y across it, z up.
Everything here is a pure function of the configuration, the seed and the time t (s, sim time):
people are advanced with a fixed internal step, so the same seed gives the same world at the same t
whatever the sequence of queried times (a query earlier than the last one re-simulates from 0).
"""
import math
import os
from dataclasses import dataclass, replace
from typing import Dict, List, Tuple

import numpy as np


class ConfigError(ValueError):
    """A simulator parameter has a value it cannot use; the message names key, value and what is allowed."""


# ------------------------------------------------------------------------------------------------
# Configuration
# ------------------------------------------------------------------------------------------------
@dataclass
class WorldConfig:
    length: float = 14.0        # m, hallway extent along map x (centred on the map origin)
    width: float = 5.0          # m, hallway extent along map y (centred)
    wall_height: float = 2.8    # m, also the ceiling height
    # Surfaces: base colours (RGB 0..255) and two textures: wall panels whose shade alternates between 0.95 and
    # 0.95 - panel_contrast, floor tiles (a checker) between 1 and 1 - tile_contrast.
    wall_color: Tuple[float, float, float] = (196.0, 190.0, 172.0)
    floor_color: Tuple[float, float, float] = (120.0, 104.0, 86.0)
    ceiling_color: Tuple[float, float, float] = (225.0, 225.0, 228.0)
    panel_width: float = 1.2    # m, wall panels
    panel_contrast: float = 0.1
    tile_size: float = 0.6      # m, floor tiles
    tile_contrast: float = 0.2


@dataclass
class RobotPathConfig:
    mode: str = 'parked'        # 'parked' (stays at start) or 'waypoints' (drives a closed loop)
    start: Tuple[float, float, float] = (0.0, 0.0, 0.0)     # x, y (m), yaw (rad) in map
    waypoints: Tuple[Tuple[float, float], ...] = ()        # (x, y) in map, visited after start, then back
    speed: float = 0.4          # m/s along the path (waypoints mode)
    radius: float = 0.35        # m, people keep clear of a disc of this radius around base_link


@dataclass
class PeopleConfig:
    count: int = 4
    source: str = 'auto'        # 'auto' (data when present, else model), 'data' (required), 'model'
    data_dir: str = ''          # trajectories folder; '' = $MAP_TRACKING_DATA/trajectories or ../shared/data
    train_sets: Tuple[str, ...] = ('eth/seq_eth', 'ucy/zara01', 'ucy/zara02')
    min_track_duration: float = 8.0    # s, data mode: shorter real tracks are not used
    speed_mean: float = 1.2     # m/s, model mode desired walking speed (per person, +- speed_std)
    speed_std: float = 0.15
    radius: float = 0.25        # m, body radius used for avoidance and for staying off the walls
    height_range: Tuple[float, float] = (1.55, 1.95)   # m, uniform per person


@dataclass
class LocalizationConfig:
    """map -> odom. Odometry drifts from the true pose (drift_xy m/s in a seeded direction, drift_yaw
    rad/s); the published map -> odom corrects the drift up to a localization error (white noise,
    noise_xy m and noise_yaw rad standard deviation, redrawn every noise_period s). All 0: exact tf."""
    drift_xy: float = 0.01
    drift_yaw: float = 0.001
    noise_xy: float = 0.02
    noise_yaw: float = 0.005
    noise_period: float = 0.2


# ------------------------------------------------------------------------------------------------
# 2D helpers
# ------------------------------------------------------------------------------------------------
def se2(x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def se2_params(m: np.ndarray) -> Tuple[float, float, float]:
    return float(m[0, 2]), float(m[1, 2]), float(math.atan2(m[1, 0], m[0, 0]))


def default_data_dir() -> str:
    """$MAP_TRACKING_DATA/trajectories, else ../shared/data/trajectories relative to the repository."""
    env = os.environ.get('MAP_TRACKING_DATA')
    if env:
        return os.path.join(env, 'trajectories')
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__)))))
    return os.path.join(os.path.dirname(repo), 'shared', 'data', 'trajectories')


# ------------------------------------------------------------------------------------------------
# Robot
# ------------------------------------------------------------------------------------------------
class RobotPath:
    """The true pose of base_link in map as a function of time (piecewise linear closed loop)."""

    def __init__(self, config: RobotPathConfig):
        self._cfg = config
        pts = [tuple(config.start[:2])] + [tuple(p) for p in config.waypoints]
        self._pts = np.array(pts, float)
        if config.mode == 'waypoints' and len(pts) >= 2:
            seg = np.roll(self._pts, -1, axis=0) - self._pts
            self._len = np.hypot(seg[:, 0], seg[:, 1])
            self._cum = np.concatenate([[0.0], np.cumsum(self._len)])
        else:
            self._len = None

    def pose(self, t: float) -> Tuple[float, float, float]:
        cfg = self._cfg
        if self._len is None or self._cum[-1] <= 0.0:
            return float(cfg.start[0]), float(cfg.start[1]), float(cfg.start[2])
        s = (cfg.speed * t) % self._cum[-1]
        i = int(np.searchsorted(self._cum, s, side='right') - 1)
        i = min(max(i, 0), len(self._len) - 1)
        while self._len[i] <= 0.0:
            i = (i + 1) % len(self._len)
        a = self._pts[i]
        b = self._pts[(i + 1) % len(self._pts)]
        f = (s - self._cum[i]) / self._len[i]
        p = a + f * (b - a)
        return float(p[0]), float(p[1]), float(math.atan2(b[1] - a[1], b[0] - a[0]))

    def velocity(self, t: float, dt: float = 1e-3) -> Tuple[float, float]:
        x0, y0, _ = self.pose(t)
        x1, y1, _ = self.pose(t + dt)
        return (x1 - x0) / dt, (y1 - y0) / dt


class Localization:
    """Odometry drift and the localization error of the published map -> odom (see LocalizationConfig)."""

    def __init__(self, config: LocalizationConfig, seed: int):
        self._cfg = config
        self._seed = seed
        direction = np.random.default_rng([seed, 7]).uniform(-math.pi, math.pi)
        self._dir = (math.cos(direction), math.sin(direction))

    def odom_from_map(self, t: float) -> np.ndarray:
        """D(t): the drift, T_odom_base = D(t) * T_map_base_true."""
        c = self._cfg
        return se2(c.drift_xy * t * self._dir[0], c.drift_xy * t * self._dir[1], c.drift_yaw * t)

    def error(self, t: float) -> np.ndarray:
        """E(t): the localization error, published T_map_base = E(t) * T_map_base_true."""
        c = self._cfg
        if c.noise_xy <= 0.0 and c.noise_yaw <= 0.0:
            return np.eye(3)
        k = int(math.floor(t / c.noise_period)) if c.noise_period > 0 else int(round(t * 1e6))
        n = np.random.default_rng([self._seed, 11, k & 0x7FFFFFFF]).standard_normal(3)
        return se2(c.noise_xy * n[0], c.noise_xy * n[1], c.noise_yaw * n[2])


# ------------------------------------------------------------------------------------------------
# People
# ------------------------------------------------------------------------------------------------
@dataclass
class Appearance:
    """How one person looks: colours are rgb8 triples."""
    height: float
    shirt: Tuple[int, int, int]
    trousers: Tuple[int, int, int]
    skin: Tuple[int, int, int]
    stripes: int                # 0 = plain shirt, else number of horizontal stripes on the torso
    stripe_color: Tuple[int, int, int]


def _hsv_rgb(h: float, s: float, v: float) -> Tuple[int, int, int]:
    i = int(h * 6.0) % 6
    f = h * 6.0 - math.floor(h * 6.0)
    p, q, r = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    rgb = [(v, r, p), (q, v, p), (p, v, r), (p, q, v), (r, p, v), (v, p, q)][i]
    return tuple(int(round(255 * c)) for c in rgb)


def vary_surfaces(world: WorldConfig, rng: np.random.Generator) -> WorldConfig:
    """`world` with other surfaces drawn from rng: colours of any hue (walls and ceiling from pale to dark and
    mostly unsaturated, floors darker), panels 0.3-3 m wide and tiles 0.2-1.5 m, each from flat to strongly
    contrasted. Training renders with one hallway's surfaces teach a detector that hallway's background."""
    return replace(
        world,
        wall_color=tuple(float(c) for c in _hsv_rgb(rng.uniform(), rng.uniform(0.0, 0.5), rng.uniform(0.3, 0.95))),
        floor_color=tuple(float(c) for c in _hsv_rgb(rng.uniform(), rng.uniform(0.0, 0.6), rng.uniform(0.15, 0.7))),
        ceiling_color=tuple(float(c) for c in _hsv_rgb(rng.uniform(), rng.uniform(0.0, 0.2), rng.uniform(0.6, 0.95))),
        panel_width=float(rng.uniform(0.3, 3.0)), panel_contrast=float(rng.uniform(0.0, 0.4)),
        tile_size=float(rng.uniform(0.2, 1.5)), tile_contrast=float(rng.uniform(0.0, 0.5)))


def make_appearances(n: int, config: PeopleConfig, rng: np.random.Generator) -> List[Appearance]:
    """Distinct appearances: shirt hues spread around the colour wheel (golden-ratio steps)."""
    out = []
    h0 = rng.uniform()
    for i in range(n):
        hue = (h0 + i * 0.618034) % 1.0
        shirt = _hsv_rgb(hue, rng.uniform(0.55, 0.95), rng.uniform(0.55, 0.95))
        trousers = _hsv_rgb((hue + rng.uniform(0.3, 0.7)) % 1.0, rng.uniform(0.2, 0.7), rng.uniform(0.15, 0.5))
        skin = _hsv_rgb(rng.uniform(0.03, 0.09), rng.uniform(0.3, 0.6), rng.uniform(0.45, 0.95))
        out.append(Appearance(height=float(rng.uniform(*config.height_range)), shirt=shirt, trousers=trousers,
                              skin=skin, stripes=int(rng.choice([0, 0, 3, 4, 5])),
                              stripe_color=_hsv_rgb((hue + 0.5) % 1.0, 0.2, 0.95)))
    return out


@dataclass
class PersonState:
    id: int                                # counted from 1, as in the ground_truth Tracks
    position: Tuple[float, float, float]   # m, map: centre of the body at half height
    velocity: Tuple[float, float]          # m/s, map
    yaw: float                             # rad, walking direction in map
    height: float                          # m
    radius: float                          # m


class SocialForcePeople:
    """The built-in pedestrian model: each person walks to a random goal at its own speed, pushed away
    from the others, the robot and the walls (Helbing-style exponential forces); overlaps are resolved
    after every step, so bodies never interpenetrate. A new goal is drawn when one is reached."""

    DT = 0.05           # s, integration step
    TAU = 0.5           # s, relaxation time towards the desired velocity
    A_PEOPLE, B_PEOPLE = 2.5, 0.35
    A_WALL, B_WALL = 3.0, 0.2

    def __init__(self, n: int, world: WorldConfig, people: PeopleConfig, robot: RobotPath, robot_radius: float,
                 seed: int):
        self._n, self._w, self._p, self._robot, self._rr, self._seed = n, world, people, robot, robot_radius, seed
        self.reset()

    def reset(self):
        self._rng = np.random.default_rng([self._seed, 3])
        n, p = self._n, self._p
        self._v0 = np.clip(self._rng.normal(p.speed_mean, p.speed_std, n), 0.4, 2.0)
        pos = []
        rx, ry, _ = self._robot.pose(0.0)
        for _ in range(n):
            for _ in range(1000):
                q = self._random_point()
                if all(np.hypot(*(q - o)) > 2.5 * p.radius for o in pos) and \
                        math.hypot(q[0] - rx, q[1] - ry) > self._rr + p.radius + 0.3:
                    break
            pos.append(q)
        self._pos = np.array(pos, float).reshape(n, 2)
        self._vel = np.zeros((n, 2))
        self._goal = np.array([self._random_point() for _ in range(n)]).reshape(n, 2)
        self._k = 0
        self._prev = (self._pos.copy(), self._vel.copy())

    def _random_point(self) -> np.ndarray:
        m = self._p.radius + 0.3
        return np.array([self._rng.uniform(-self._w.length / 2 + m, self._w.length / 2 - m),
                         self._rng.uniform(-self._w.width / 2 + m, self._w.width / 2 - m)])

    def _step(self):
        p, w, n = self._p, self._w, self._n
        t = self._k * self.DT
        to_goal = self._goal - self._pos
        dist = np.hypot(to_goal[:, 0], to_goal[:, 1])
        for i in np.nonzero(dist < 0.5)[0]:
            self._goal[i] = self._random_point()
        to_goal = self._goal - self._pos
        dist = np.maximum(np.hypot(to_goal[:, 0], to_goal[:, 1]), 1e-6)
        force = ((to_goal / dist[:, None]) * self._v0[:, None] - self._vel) / self.TAU
        # people and the robot, as discs
        rx, ry, _ = self._robot.pose(t)
        centres = np.vstack([self._pos, [[rx, ry]]])
        radii = np.concatenate([np.full(n, p.radius), [self._rr]])
        d = self._pos[:, None, :] - centres[None, :, :]
        dn = np.maximum(np.hypot(d[..., 0], d[..., 1]), 1e-6)
        mag = self.A_PEOPLE * np.exp((p.radius + radii[None, :] - dn) / self.B_PEOPLE)
        mag[np.arange(n), np.arange(n)] = 0.0
        force += np.sum(mag[..., None] * d / dn[..., None], axis=1)
        # walls
        for axis, half in ((0, w.length / 2), (1, w.width / 2)):
            for sign in (-1.0, 1.0):
                gap = np.maximum(half - sign * self._pos[:, axis], 1e-3)
                force[:, axis] -= sign * self.A_WALL * np.exp((p.radius - gap) / self.B_WALL)
        self._vel += force * self.DT
        speed = np.hypot(self._vel[:, 0], self._vel[:, 1])
        vmax = 1.3 * self._v0
        scale = np.where(speed > vmax, vmax / np.maximum(speed, 1e-9), 1.0)
        self._vel *= scale[:, None]
        new = self._pos + self._vel * self.DT
        new = self._resolve(new, rx, ry)
        self._vel = (new - self._pos) / self.DT
        self._pos = new
        self._k += 1

    def _resolve(self, pos, rx, ry):
        """Push overlapping bodies apart (a few projection sweeps) and keep them inside the walls."""
        p, w, n = self._p, self._w, self._n
        lim = np.array([w.length / 2 - p.radius, w.width / 2 - p.radius])
        for _ in range(4):
            for i in range(n):
                for j in range(i + 1, n):
                    d = pos[i] - pos[j]
                    dn = math.hypot(*d)
                    if dn < 2 * p.radius:
                        u = d / dn if dn > 1e-9 else np.array([1.0, 0.0])
                        pos[i] += 0.5 * (2 * p.radius - dn) * u
                        pos[j] -= 0.5 * (2 * p.radius - dn) * u
                d = pos[i] - np.array([rx, ry])
                dn = math.hypot(*d)
                if dn < p.radius + self._rr:
                    u = d / dn if dn > 1e-9 else np.array([0.0, 1.0])
                    pos[i] += (p.radius + self._rr - dn) * u
            pos = np.clip(pos, -lim, lim)
        return pos

    def state(self, t: float):
        """(positions n x 2, velocities n x 2) at time t, interpolated between internal steps."""
        k = int(math.floor(t / self.DT + 1e-9))
        if k < self._k - 1:
            self.reset()
        while self._k < k + 1:
            self._prev = (self._pos.copy(), self._vel.copy())
            self._step()
        # now self._k == k + 1: prev is step k, current is step k + 1
        f = (t - k * self.DT) / self.DT
        pos = (1 - f) * self._prev[0] + f * self._pos
        return pos, self._vel.copy()


def load_obsmat(path: str) -> Dict[int, np.ndarray]:
    """An ETH/UCY obsmat.txt as {track id: array (k, 3) of t (s), x, y (m)}; annotations are 2.5 Hz
    (0.4 s between consecutive annotated frames of a track, whatever the frame number step)."""
    raw = np.loadtxt(path)
    frames = np.unique(raw[:, 0])
    step = float(np.median(np.diff(frames))) if len(frames) > 1 else 1.0
    tracks = {}
    for tid in np.unique(raw[:, 1]):
        rows = raw[raw[:, 1] == tid]
        rows = rows[np.argsort(rows[:, 0])]
        tracks[int(tid)] = np.column_stack([(rows[:, 0] - frames[0]) / step * 0.4, rows[:, 2], rows[:, 4]])
    return tracks


class DataPeople:
    """People replaying real trajectories from the train sets, fitted into the hallway: each person gets a
    different real track (at least min_track_duration long), rotated so its overall direction runs along
    the hallway, centred at a seeded offset, squeezed to fit between the walls, and played back and forth
    (ping-pong) with a seeded phase so it exists at every t. Real tracks are not made to avoid each other."""

    def __init__(self, n: int, world: WorldConfig, people: PeopleConfig, data_dir: str, seed: int):
        tracks = []
        for name in people.train_sets:
            path = os.path.join(data_dir, name, 'obsmat.txt')
            if not os.path.isfile(path):
                raise ConfigError(f'people/train_sets: {path} not found')
            for tr in load_obsmat(path).values():
                if len(tr) >= 3 and tr[-1, 0] - tr[0, 0] >= people.min_track_duration:
                    tracks.append(tr)
        if len(tracks) < n:
            raise ConfigError(f'people/count: {n} people but only {len(tracks)} usable tracks in {data_dir}')
        rng = np.random.default_rng([seed, 5])
        chosen = rng.choice(len(tracks), n, replace=False)
        hl = world.length / 2 - people.radius - 0.1
        hw = world.width / 2 - people.radius - 0.1
        self._tracks = []
        for k, idx in enumerate(chosen):
            tr = tracks[int(idx)]
            t = tr[:, 0] - tr[0, 0]
            xy = tr[:, 1:3] - tr[:, 1:3].mean(axis=0)
            d = tr[-1, 1:3] - tr[0, 1:3]
            a = -math.atan2(d[1], d[0]) + (math.pi if rng.uniform() < 0.5 else 0.0)
            c, s = math.cos(a), math.sin(a)
            xy = xy @ np.array([[c, s], [-s, c]])
            for axis, half in ((0, hl), (1, hw)):
                span = np.max(np.abs(xy[:, axis]))
                if span > half:
                    xy[:, axis] *= half / span
                room = half - np.max(np.abs(xy[:, axis]))
                xy[:, axis] += rng.uniform(-room, room) if room > 0 else 0.0
            self._tracks.append((t, xy, rng.uniform(0.0, 2.0 * t[-1])))

    def state(self, t: float):
        n = len(self._tracks)
        pos, vel = np.zeros((n, 2)), np.zeros((n, 2))
        for i, (tt, xy, phase) in enumerate(self._tracks):
            period = 2.0 * tt[-1]
            u = (t + phase) % period
            forward = u <= tt[-1]
            tau = u if forward else period - u
            pos[i] = [np.interp(tau, tt, xy[:, 0]), np.interp(tau, tt, xy[:, 1])]
            j = min(max(int(np.searchsorted(tt, tau, side='right') - 1), 0), len(tt) - 2)
            v = (xy[j + 1] - xy[j]) / max(tt[j + 1] - tt[j], 1e-6)
            vel[i] = v if forward else -v
        return pos, vel


def make_people(world: WorldConfig, people: PeopleConfig, robot: RobotPath, robot_radius: float, seed: int):
    """(model, source used: 'data' or 'model')."""
    if people.source not in ('auto', 'data', 'model'):
        raise ConfigError(f"people/source: {people.source!r}; allowed: 'auto', 'data', 'model'")
    if people.source != 'model':
        data_dir = people.data_dir or default_data_dir()
        present = all(os.path.isfile(os.path.join(data_dir, s, 'obsmat.txt')) for s in people.train_sets)
        if present:
            return DataPeople(people.count, world, people, data_dir, seed), 'data'
        if people.source == 'data':
            raise ConfigError(f"people/source: 'data' but the train sets {list(people.train_sets)} are not all "
                              f"under {data_dir!r}")
    return SocialForcePeople(people.count, world, people, robot, robot_radius, seed), 'model'
