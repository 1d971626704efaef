"""ROS-free core of the people costmap: tracks in, an occupancy grid of where people are and will be.

Each usable track (confirmed by default) paints cost along its constant-velocity prediction
mu(tau) = p + v * (offset + tau), tau = 0, time_step, ..., horizon, where offset is the age of the tracks
message at the grid's stamp. Every prediction is a body disk (radius body_radius) at full strength
surrounded by a Gaussian fall-off with the track's xy position covariance propagated by its velocity
covariance, Sigma(t) = P_pp + t (P_pv + P_vp) + t^2 P_vv (t = offset + tau). Its strength decays with
prediction time, exp(-tau / prediction_decay_time), and with staleness,
exp(-(time_since_update + offset) / staleness_decay_time).

Costs follow nav_msgs/OccupancyGrid and costmap conventions: 0 free (no person near), 1..inscribed_cost
graded cost, lethal_cost on the current body of a recently seen person, -1 unknown. -1 is used for the
whole grid only while there is no information at all (no tracks message yet, or none for
tracks_timeout: the tracker is gone); every cell inside the window is otherwise known (0 = no person).

Temporal consistency: the last tracks message is kept for hold_time, predicted forward, when no new one
comes (a late or lost message makes no flicker); a track missing from a *received* message was deleted
by the tracker and its cells clear at once (no ghost obstacles). A cell turns on at mark_threshold and
stays on down to clear_threshold (hysteresis against flicker at the edges of a person's blob).

No rospy, no clock: time comes in as explicit stamps (float seconds).
"""
import math
import time
from dataclasses import dataclass, field, fields
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..params import Param, ParamTable

CONFIRMED = 1       # map_tracking/Track.CONFIRMED
MODES = ('rolling', 'fixed')
UNKNOWN = -1


class ConfigError(ValueError):
    """A parameter has a value the costmap cannot use; the message names key, value and what is allowed."""


@dataclass(frozen=True)
class CostmapConfig:
    frame: str = 'map'                  # expected frame of the tracks ('' = take the tracks' frame)
    mode: str = 'rolling'               # 'rolling' (window centred on the robot) or 'fixed'
    width: float = 10.0                 # m, window / map size in x
    height: float = 10.0                # m, in y
    resolution: float = 0.1             # m per cell
    origin_x: float = 0.0               # m, fixed mode: lower-left corner of the map
    origin_y: float = 0.0
    horizon: float = 2.0                # s, last prediction time
    time_step: float = 0.25             # s between predictions
    body_radius: float = 0.35           # m, painted at full strength around each prediction
    covariance_scale: float = 1.0       # multiplies the propagated std (spreading)
    min_std: float = 0.05               # m, covariance eigenvalues clipped to [min_std^2, max_std^2]
    max_std: float = 0.5                # m
    cutoff_sigmas: float = 2.5          # fall-off evaluated up to this Mahalanobis distance
    prediction_decay_time: float = 2.0  # s, strength exp(-tau / T); 0 = no decay
    staleness_decay_time: float = 1.0   # s, strength exp(-staleness / T); 0 = no decay
    max_time_since_update: float = 2.5  # s, staler tracks are not painted
    confirmed_only: bool = True
    labels: Tuple[str, ...] = ()        # labels painted; empty = all
    lethal_cost: int = 100
    inscribed_cost: int = 99
    lethal_max_staleness: float = 0.5   # s, body at tau=0 is lethal while staleness <= this; <0 = never
    mark_threshold: int = 10            # a cell turns on at this cost ...
    clear_threshold: int = 5            # ... and off below this one (hysteresis)
    hold_time: float = 0.5              # s, the last tracks message is kept this long without a new one
    tracks_timeout: float = 5.0         # s without tracks: the grid becomes unknown (-1)
    cloud_horizon: float = 1.0          # s, predictions up to this time go into the cloud
    cloud_ring_points: int = 8          # points on the body circle per cloud position (0 = centre only)
    cloud_z: float = -1.0               # m, height of the cloud points; < 0 = the track's z
    max_tracks: int = 100               # most tracks painted per grid (the nearest to the window centre)


_C = CostmapConfig
# The people_costmap node's private parameters, in the order of config/people_costmap.yaml (which documents each
# in full; a test checks that the two agree). The core's defaults are CostmapConfig's; publish_rate, robot_frame
# and warn_throttle are the adapter's (navigation/node.py). Ranges that involve two keys are checked in validate().
PEOPLE_COSTMAP_PARAMS = ParamTable('people_costmap', 'config/people_costmap.yaml', [
    Param('publish_rate', 'float', 10.0, 'grids per second (ROS time)', 'Hz', low=0.0, low_open=True, high=100.0),
    Param('hold_time', 'float', _C.hold_time, 'a tracks message is predicted forward this long without a newer one',
          's', low=0.0),
    Param('tracks_timeout', 'float', _C.tracks_timeout, 'no tracks for this long: the grid is unknown (-1); '
          '>= hold_time', 's', low=0.0),
    Param('frame', 'str', _C.frame, 'the tracking frame of tracks, grid and cloud; "" = the tracks\' frame'),
    Param('mode', 'str', _C.mode, 'rolling window around robot_frame, or a fixed map', choices=MODES),
    Param('robot_frame', 'str', 'base_link', 'the robot frame the rolling window is centred on'),
    Param('width', 'float', _C.width, 'size of the window / map in x; resolution .. 4000 cells', 'm', low=0.0,
          low_open=True),
    Param('height', 'float', _C.height, 'size in y; resolution .. 4000 cells', 'm', low=0.0, low_open=True),
    Param('resolution', 'float', _C.resolution, 'cell size', 'm', low=0.0, low_open=True),
    Param('origin_x', 'float', _C.origin_x, 'fixed mode: lower-left corner of the map in frame', 'm'),
    Param('origin_y', 'float', _C.origin_y, 'fixed mode: lower-left corner of the map in frame', 'm'),
    Param('confirmed_only', 'bool', _C.confirmed_only, 'paint only CONFIRMED tracks'),
    Param('labels', 'str_list', list(_C.labels), 'track labels painted; [] = every label'),
    Param('max_tracks', 'int', _C.max_tracks, 'most tracks painted per grid (the nearest to the window centre)',
          low=1, high=100000),
    Param('max_time_since_update', 'float', _C.max_time_since_update, 'staler tracks are not painted', 's',
          low=0.0),
    Param('horizon', 'float', _C.horizon, 'last prediction time; 0 = current positions only', 's', low=0.0,
          high=10.0),
    Param('time_step', 'float', _C.time_step, 'time between painted predictions', 's', low=0.0, low_open=True),
    Param('body_radius', 'float', _C.body_radius, 'disk painted at full strength around each prediction', 'm',
          low=0.0),
    Param('covariance_scale', 'float', _C.covariance_scale, 'multiplies the propagated position std', low=0.0,
          low_open=True),
    Param('min_std', 'float', _C.min_std, 'covariance eigenvalues clipped to [min_std^2, max_std^2]', 'm', low=0.0,
          low_open=True),
    Param('max_std', 'float', _C.max_std, 'see min_std; >= min_std', 'm', low=0.0, low_open=True),
    Param('cutoff_sigmas', 'float', _C.cutoff_sigmas, 'fall-off evaluated up to this Mahalanobis distance',
          low=0.0, low_open=True),
    Param('prediction_decay_time', 'float', _C.prediction_decay_time,
          'strength exp(-tau / T) of a prediction tau ahead; 0 = no decay', 's', low=0.0),
    Param('staleness_decay_time', 'float', _C.staleness_decay_time,
          'strength exp(-staleness / T); 0 = no decay', 's', low=0.0),
    Param('lethal_cost', 'int', _C.lethal_cost, 'value of the current body of a recently seen person', low=1,
          high=100),
    Param('inscribed_cost', 'int', _C.inscribed_cost, 'value of strength 1 elsewhere; <= lethal_cost', low=1),
    Param('lethal_max_staleness', 'float', _C.lethal_max_staleness,
          'the body is lethal while the track is at most this stale; < 0 = never lethal', 's'),
    Param('mark_threshold', 'int', _C.mark_threshold, 'a cell turns on at this value; <= inscribed_cost', low=0),
    Param('clear_threshold', 'int', _C.clear_threshold, 'and off below this one; <= mark_threshold', low=0),
    Param('cloud_horizon', 'float', _C.cloud_horizon, 'predictions up to this time go into the cloud', 's',
          low=0.0),
    Param('cloud_ring_points', 'int', _C.cloud_ring_points, 'points on the body circle per cloud position', low=0,
          high=64),
    Param('cloud_z', 'float', _C.cloud_z, 'height of the cloud points; < 0 = the track\'s z', 'm'),
    Param('warn_throttle', 'float', 5.0, 'time between repeated warnings of one kind', 's', low=0.0),
])
MAX_PROBLEMS = 10   # reasons reported per grid; the rest are counted in one more line
PARAM_KEYS = tuple(f.name for f in fields(CostmapConfig))    # the core's keys; the others are the adapter's
NODE_KEYS = tuple(k for k in PEOPLE_COSTMAP_PARAMS.names if k not in PARAM_KEYS)


def _check(ok, key, value, allowed):
    if not ok:
        raise ConfigError(f'~{key}: got {value!r}, allowed: {allowed}')


def costmap_config_from_params(params) -> CostmapConfig:
    """A validated CostmapConfig from a {key: value} dict of the core's keys (missing keys keep their defaults)."""
    unknown = sorted(set(params) - set(PARAM_KEYS))
    if unknown:
        raise ConfigError(f"~{unknown[0]}: unknown parameter, known: {', '.join(PARAM_KEYS)}")
    values = PEOPLE_COSTMAP_PARAMS.read(params, ConfigError, only=PARAM_KEYS)
    values['labels'] = tuple(values['labels'])
    config = CostmapConfig(**values)
    validate(config)
    return config


def validate(c: CostmapConfig) -> None:
    """Each key against its declared range (PEOPLE_COSTMAP_PARAMS), then the ranges that involve two keys."""
    for key in PARAM_KEYS:
        PEOPLE_COSTMAP_PARAMS[key].validate(getattr(c, key) if key != 'labels' else list(c.labels), ConfigError)
    for key in ('width', 'height'):
        value = getattr(c, key)
        _check(value >= c.resolution and value / c.resolution <= 4000, key, value,
               f'resolution ({c.resolution}) .. 4000 cells')
    _check(c.max_std >= c.min_std, 'max_std', c.max_std, f'>= min_std ({c.min_std})')
    _check(c.tracks_timeout >= c.hold_time, 'tracks_timeout', c.tracks_timeout, f'>= hold_time ({c.hold_time})')
    _check(c.inscribed_cost <= c.lethal_cost, 'inscribed_cost', c.inscribed_cost,
           f'1 .. lethal_cost ({c.lethal_cost})')
    _check(0 <= c.clear_threshold <= c.mark_threshold <= c.inscribed_cost, 'mark_threshold / clear_threshold',
           (c.mark_threshold, c.clear_threshold), '0 <= clear_threshold <= mark_threshold <= inscribed_cost')


@dataclass
class TrackState:
    """The fields of one map_tracking/Track the costmap uses (positions in the tracking frame)."""
    id: int
    position: Sequence[float]           # x, y, z (m)
    velocity: Sequence[float]           # vx, vy, vz (m/s)
    covariance: Sequence[float]         # row-major 6x6 of (x, y, z, vx, vy, vz)
    state: int = CONFIRMED
    time_since_update: float = 0.0      # s, at the tracks stamp
    label: str = 'person'


@dataclass
class TracksInput:
    """One map_tracking/Tracks message: the stamp (s) its states refer to, its frame and tracks."""
    stamp: float
    frame: str
    tracks: List[TrackState]


@dataclass
class CostmapResult:
    grid: np.ndarray            # int8 (rows = y, cols = x), 0..100, -1 unknown; cell (0, 0) at the origin
    origin_x: float             # m, lower-left corner of cell (0, 0) in frame
    origin_y: float
    resolution: float
    frame: str
    stamp: float                # s, the time the grid refers to
    points: np.ndarray          # (N, 3) float32 current and predicted people positions in frame
    painted_tracks: int = 0
    status: str = 'ok'          # 'ok', 'no tracks yet', 'tracks timed out'
    problems: List[str] = field(default_factory=list)   # one reason per bad or skipped input


def _xy_covariance(track: TrackState, problems: List[str]):
    """(P_pp, P_pv, P_vv) xy blocks, or an isotropic fallback with a reason when the covariance is unusable."""
    cov = np.asarray(track.covariance, dtype=float).ravel()
    if cov.size != 36 or not np.all(np.isfinite(cov)):
        problems.append(f'track {track.id}: covariance not 36 finite values, using min_std')
        return None
    c = cov.reshape(6, 6)
    c = 0.5 * (c + c.T)
    return c[0:2, 0:2], c[0:2, 3:5], c[3:5, 3:5]


def _clipped_inverse(sigma: np.ndarray, min_var: float, max_var: float):
    """For (K, 2, 2) symmetric sigma: its eigenvalues clipped to [min_var, max_var] (a non-PSD input made
    usable) as (small, big), and the inverse of the clipped matrices (K, 2, 2). Closed form, vectorised."""
    a, b, d = sigma[:, 0, 0], 0.5 * (sigma[:, 0, 1] + sigma[:, 1, 0]), sigma[:, 1, 1]
    mean, radius = 0.5 * (a + d), np.sqrt(0.25 * (a - d) ** 2 + b * b)
    big = np.clip(mean + radius, min_var, max_var)
    small = np.clip(mean - radius, min_var, max_var)
    theta = 0.5 * np.arctan2(2 * b, a - d)          # direction of the big eigenvector
    cs, sn = np.cos(theta), np.sin(theta)
    ib, is_ = 1.0 / big, 1.0 / small
    inv = np.empty_like(sigma)
    inv[:, 0, 0] = cs * cs * ib + sn * sn * is_
    inv[:, 1, 1] = sn * sn * ib + cs * cs * is_
    inv[:, 0, 1] = inv[:, 1, 0] = cs * sn * (ib - is_)
    return small, big, inv


class PeopleCostmap:
    """Turns successive tracks messages into occupancy grids; holds the last tracks and the hysteresis state."""

    def __init__(self, config: CostmapConfig):
        validate(config)
        self.config = config
        self.nx = int(round(config.width / config.resolution))
        self.ny = int(round(config.height / config.resolution))
        self._tracks: Optional[TracksInput] = None
        self._tracks_received_at: Optional[float] = None   # grid stamp of the update that brought them
        self._on: Optional[np.ndarray] = None               # hysteresis: cells currently on
        self._on_origin: Optional[Tuple[int, int]] = None   # their origin in cells
        self._last_stamp: Optional[float] = None
        n = max(config.cloud_ring_points, 0)
        angles = np.arange(n) * (2 * np.pi / n) if n else np.zeros(0)
        self._ring = np.stack([np.cos(angles), np.sin(angles)], axis=1) * config.body_radius

    def reset(self):
        """Forget the tracks and the hysteresis state (e.g. after a jump back in time)."""
        self._tracks = self._tracks_received_at = self._on = self._on_origin = self._last_stamp = None

    # --- geometry ----------------------------------------------------------------------------------
    def origin_cells(self, robot_xy) -> Tuple[int, int]:
        """Origin of the grid in whole cells of the frame (rolling windows snap to the resolution)."""
        c = self.config
        if c.mode == 'fixed':
            return int(round(c.origin_x / c.resolution)), int(round(c.origin_y / c.resolution))
        return (int(math.floor((robot_xy[0] - c.width / 2) / c.resolution + 0.5)),
                int(math.floor((robot_xy[1] - c.height / 2) / c.resolution + 0.5)))

    def update(self, tracks: Optional[TracksInput], stamp: float,
               robot_xy: Optional[Sequence[float]] = None) -> CostmapResult:
        """The grid at `stamp` (s). `tracks`: a newly received tracks message, or None when none came since
        the last call (the held one is used). `robot_xy`: the robot in the frame (rolling mode only)."""
        c = self.config
        problems: List[str] = []
        if c.mode == 'rolling' and (robot_xy is None or not all(math.isfinite(v) for v in robot_xy[:2])):
            raise ValueError(f'rolling mode needs a finite robot_xy, got {robot_xy!r}')
        if self._last_stamp is not None and stamp < self._last_stamp:
            problems.append(f'time jumped back by {self._last_stamp - stamp:.3f} s: state reset')
            self.reset()
        self._last_stamp = stamp
        if tracks is not None:
            frame_ok = not c.frame or tracks.frame == c.frame
            if not frame_ok:
                problems.append(f"tracks in frame '{tracks.frame}', expected '{c.frame}': dropped")
            elif not math.isfinite(tracks.stamp):
                problems.append('tracks stamp not finite: dropped')
            else:
                if tracks.stamp > stamp + 1.0:
                    problems.append(f'tracks stamp {tracks.stamp - stamp:.3f} s in the future: painted as now')
                self._tracks = tracks
                self._tracks_received_at = stamp
        ox, oy = self.origin_cells(robot_xy)
        frame = c.frame or (self._tracks.frame if self._tracks else '')
        if self._tracks is None or stamp - self._tracks_received_at > c.tracks_timeout:
            status = 'no tracks yet' if self._tracks is None else 'tracks timed out'
            self._on = None
            return CostmapResult(np.full((self.ny, self.nx), UNKNOWN, np.int8), ox * c.resolution,
                                 oy * c.resolution, c.resolution, frame, stamp, np.zeros((0, 3), np.float32),
                                 0, status, problems)
        held = self._tracks if stamp - self._tracks_received_at <= c.hold_time else None
        cost = np.zeros((self.ny, self.nx), np.float32)
        lethal = np.zeros((self.ny, self.nx), bool)
        points: List[np.ndarray] = []
        painted = 0
        if held is not None:
            offset = max(stamp - held.stamp, 0.0)
            for track in self._within_cap(held.tracks, ox, oy, problems):
                if self._paint(track, offset, ox, oy, cost, lethal, points, problems):
                    painted += 1
        if len(problems) > MAX_PROBLEMS:
            problems[MAX_PROBLEMS:] = [f'{len(problems) - MAX_PROBLEMS} more problem(s) with this tracks message']
        grid = np.rint(cost * c.inscribed_cost).astype(np.int16)
        grid[lethal] = c.lethal_cost
        on = grid >= c.mark_threshold
        prev = self._shifted_on(ox, oy)
        if prev is not None:
            on |= prev & (grid >= max(c.clear_threshold, 1))
        self._on, self._on_origin = on, (ox, oy)
        grid = np.where(on, grid, 0).astype(np.int8)
        cloud = np.concatenate(points).astype(np.float32) if points else np.zeros((0, 3), np.float32)
        return CostmapResult(grid, ox * c.resolution, oy * c.resolution, c.resolution, frame, stamp, cloud,
                             painted, 'ok', problems)

    def _shifted_on(self, ox, oy):
        """The previous on-mask re-indexed to a window with origin (ox, oy) cells (rolling window moves)."""
        if self._on is None:
            return None
        dx, dy = ox - self._on_origin[0], oy - self._on_origin[1]
        if dx == 0 and dy == 0:
            return self._on
        out = np.zeros_like(self._on)
        if abs(dx) >= self.nx or abs(dy) >= self.ny:
            return out
        src = self._on[max(dy, 0):self.ny + min(dy, 0), max(dx, 0):self.nx + min(dx, 0)]
        out[max(-dy, 0):self.ny + min(-dy, 0), max(-dx, 0):self.nx + min(-dx, 0)] = src
        return out

    def _wanted(self, track: TrackState) -> bool:
        c = self.config
        return not (c.confirmed_only and track.state != CONFIRMED) and not (c.labels and track.label not in c.labels)

    def _within_cap(self, tracks: Sequence[TrackState], ox, oy, problems) -> List[TrackState]:
        """The tracks to paint: those wanted (state, label), at most max_tracks of them -- painting costs
        about 2 ms per track on every grid while the message is held, so one message of thousands would stall
        the node -- the nearest to the window centre (the people that matter to the robot) when there are more."""
        c = self.config
        wanted = [t for t in tracks if self._wanted(t)]
        if len(wanted) <= c.max_tracks:
            return wanted
        cx, cy = ox * c.resolution + c.width / 2, oy * c.resolution + c.height / 2

        def distance(t):
            d = math.hypot(float(t.position[0]) - cx, float(t.position[1]) - cy) if len(t.position) >= 2 else math.inf
            return d if math.isfinite(d) else math.inf

        problems.append(f'{len(wanted)} tracks to paint, more than max_tracks ({c.max_tracks}): painted the '
                        f'{c.max_tracks} nearest to the window centre')
        return sorted(wanted, key=distance)[:c.max_tracks]

    def _paint(self, track: TrackState, offset, ox, oy, cost, lethal, points, problems) -> bool:
        c = self.config
        if not self._wanted(track):
            return False
        p = np.asarray(track.position, dtype=float)[:3]
        if p.size < 3 or not np.all(np.isfinite(p)):
            problems.append(f'track {track.id}: position not finite, skipped')
            return False
        v = np.asarray(track.velocity, dtype=float)[:3]
        if v.size < 3 or not np.all(np.isfinite(v)):
            problems.append(f'track {track.id}: velocity not finite, painted as standing')
            v = np.zeros(3)
        tsu = float(track.time_since_update)
        if not math.isfinite(tsu) or tsu < 0:
            problems.append(f'track {track.id}: time_since_update {tsu!r}, skipped')
            return False
        staleness = tsu + offset
        if staleness > c.max_time_since_update:
            return False
        blocks = _xy_covariance(track, problems)
        w_stale = math.exp(-staleness / c.staleness_decay_time) if c.staleness_decay_time > 0 else 1.0
        res = c.resolution
        taus = np.arange(int(math.floor(c.horizon / c.time_step + 1e-9)) + 1) * c.time_step
        t = offset + taus
        mu = p[None, :2] + t[:, None] * v[None, :2]                         # (K, 2)
        if blocks is None:
            pp, pv, vv = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2))
        else:
            pp, pv, vv = blocks
        sym = pv + pv.T
        sigma = (pp[None] + t[:, None, None] * sym[None] + (t * t)[:, None, None] * vv[None]) * c.covariance_scale ** 2
        l_small, l_big, inv = _clipped_inverse(sigma, c.min_std ** 2, c.max_std ** 2)
        z = p[2] if c.cloud_z < 0 else c.cloud_z
        in_cloud = taus <= c.cloud_horizon + 1e-9
        for m in mu[in_cloud]:
            xy = np.vstack([m[None, :], m + self._ring]) if len(self._ring) else m[None, :]
            points.append(np.column_stack([xy, np.full(len(xy), z)]))
        w_pred = np.exp(-taus / c.prediction_decay_time) if c.prediction_decay_time > 0 else np.ones_like(taus)
        peak = w_pred * w_stale                                               # (K,)
        reach = c.body_radius + c.cutoff_sigmas * np.sqrt(l_big)              # (K,)
        # One box per prediction (a union box over the whole path would evaluate ~3x the cells).
        lethal_now = 0 <= c.lethal_max_staleness and staleness <= c.lethal_max_staleness
        cut2, radius = c.cutoff_sigmas ** 2, c.body_radius
        for k in range(len(taus)):
            mx, my, r = float(mu[k, 0]), float(mu[k, 1]), float(reach[k])
            i0 = max(int(math.floor((mx - r) / res)) - ox, 0)
            i1 = min(int(math.floor((mx + r) / res)) - ox + 1, self.nx)
            j0 = max(int(math.floor((my - r) / res)) - oy, 0)
            j1 = min(int(math.floor((my + r) / res)) - oy + 1, self.ny)
            if i0 >= i1 or j0 >= j1:
                continue
            dx = ((np.arange(i0, i1) + ox + 0.5) * res - mx)[None, :]
            dy = ((np.arange(j0, j1) + oy + 0.5) * res - my)[:, None]
            dist = np.sqrt(dx * dx + dy * dy)
            shrink = np.maximum(1.0 - radius / np.maximum(dist, 1e-12), 0.0)
            rx, ry = dx * shrink, dy * shrink
            a, b, d = inv[k, 0, 0], inv[k, 0, 1], inv[k, 1, 1]
            m2 = a * rx * rx + 2 * b * rx * ry + d * ry * ry
            value = np.where(m2 <= cut2, peak[k] * np.exp(-0.5 * m2), 0.0)
            window = cost[j0:j1, i0:i1]
            np.maximum(window, value, out=window)
            if k == 0 and lethal_now:
                lethal[j0:j1, i0:i1] |= dist <= radius
        return True
        dx = ((np.arange(i0, i1) + ox + 0.5) * res)[None, None, :] - mu[:, 0, None, None]   # (K, 1, W)
        dy = ((np.arange(j0, j1) + oy + 0.5) * res)[None, :, None] - mu[:, 1, None, None]   # (K, H, 1)
        dist = np.sqrt(dx * dx + dy * dy)                                                   # (K, H, W)
        shrink = np.maximum(1.0 - c.body_radius / np.maximum(dist, 1e-12), 0.0)
        rx, ry = dx * shrink, dy * shrink
        m2 = (inv[:, 0, 0, None, None] * rx * rx + 2 * inv[:, 0, 1, None, None] * rx * ry
              + inv[:, 1, 1, None, None] * ry * ry)
        value = np.where(m2 <= c.cutoff_sigmas ** 2, peak[:, None, None] * np.exp(-0.5 * m2), 0.0).max(axis=0)
        window = cost[j0:j1, i0:i1]
        np.maximum(window, value, out=window)
        if 0 <= c.lethal_max_staleness and staleness <= c.lethal_max_staleness:
            lethal[j0:j1, i0:i1] |= dist[0] <= c.body_radius
        return True


def scripted_tracks(n: int, stamp: float = 0.0, seed: int = 0, spread: float = 4.0) -> TracksInput:
    """n confirmed walking people within +-spread m of the origin (tests and the benchmark)."""
    rng = np.random.default_rng(seed)
    tracks = []
    for i in range(n):
        cov = np.diag([0.02, 0.02, 0.01, 0.1, 0.1, 0.01])
        cov[0, 3] = cov[3, 0] = cov[1, 4] = cov[4, 1] = 0.01
        tracks.append(TrackState(i + 1, [*rng.uniform(-spread, spread, 2), 1.0], [*rng.uniform(-1.2, 1.2, 2), 0.0],
                                 cov.ravel().tolist(), CONFIRMED, float(rng.uniform(0, 0.2))))
    return TracksInput(stamp, 'map', tracks)


def benchmark(counts=(1, 10, 100), repeats: int = 20, config: Optional[CostmapConfig] = None, convert=None):
    """[(n tracks, mean ms, max ms)] of update() (+ convert(result), e.g. the node's message building)."""
    config = config or CostmapConfig()
    rows = []
    for n in counts:
        costmap = PeopleCostmap(config)
        tracks = scripted_tracks(n)
        times = []
        for r in range(repeats + 2):
            msg = TracksInput(tracks.stamp + 0.1 * r, tracks.frame, tracks.tracks)
            start = time.perf_counter()
            result = costmap.update(msg, msg.stamp + 0.05, (0.1 * r, 0.0))
            if convert is not None:
                convert(result)
            times.append(time.perf_counter() - start)
        times = np.array(times[2:]) * 1e3
        rows.append((n, float(times.mean()), float(times.max())))
    return rows
