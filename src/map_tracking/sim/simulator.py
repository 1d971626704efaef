"""ROS-free stepping core of the RGB-D simulator (adapter: simulator_node; entry point: rgbd_simulator).

    sim = Simulator(SimConfig(seed=1))
    state = sim.step(t)                  # world at sim time t (s)
    frame = sim.render('front', t)       # colour rgb8, depth 16UC1 mm, K, per-camera ground truth

Deterministic: the same config (seed included) gives the same states and images at the same t.
"""
import math
from dataclasses import dataclass, field, fields
from typing import Any, Dict, List, Mapping, Tuple

import numpy as np

from map_tracking.sim.render import (CameraConfig, CameraFrame, GroundTruthObject, Renderer, camera_pose,
                                     default_cameras, optical_frame)
from map_tracking.sim.world import (ConfigError, Localization, LocalizationConfig, PeopleConfig, PersonState,
                                    RobotPath, RobotPathConfig, WorldConfig, make_appearances, make_people, se2,
                                    se2_params)

__all__ = ['SimConfig', 'Simulator', 'SimState', 'CameraConfig', 'CameraFrame', 'GroundTruthObject',
           'PersonState', 'WorldConfig', 'RobotPathConfig', 'PeopleConfig', 'LocalizationConfig', 'ConfigError',
           'optical_frame']


@dataclass
class SimConfig:
    seed: int = 0
    world: WorldConfig = field(default_factory=WorldConfig)
    robot: RobotPathConfig = field(default_factory=RobotPathConfig)
    cameras: List[CameraConfig] = field(default_factory=default_cameras)
    people: PeopleConfig = field(default_factory=PeopleConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> 'SimConfig':
        """From the nested yaml layout of config/rgbd_simulator.yaml (unknown keys are errors; missing keys
        keep their defaults). cameras: a list of maps, each with a name; raises ConfigError."""
        d = dict(d or {})
        cfg = cls()
        for key in list(d):
            if key == 'seed':
                cfg.seed = _typed('seed', d.pop(key), int)
            elif key == 'cameras':
                cams = d.pop(key)
                if not isinstance(cams, (list, tuple)) or not cams:
                    raise ConfigError(f'cameras: expected a non-empty list of camera maps, got {cams!r}')
                defaults = {c.name: c for c in default_cameras()}
                cfg.cameras = []
                for i, c in enumerate(cams):
                    if not isinstance(c, Mapping) or not isinstance(c.get('name'), str):
                        raise ConfigError(f'cameras[{i}]: expected a map with a name, got {c!r}')
                    # front and back start from their default mounts; other names from CameraConfig()
                    cfg.cameras.append(_fill(defaults.get(c['name'], CameraConfig(name=c['name'])), c,
                                             f'cameras[{i}]'))
            elif key in ('world', 'robot', 'people', 'localization'):
                setattr(cfg, key, _fill(getattr(cfg, key), d.pop(key), key))
        if d:
            raise ConfigError(f'unknown simulator keys {sorted(d)}; allowed: seed, world, robot, cameras, people, '
                              f'localization')
        cfg.validate()
        return cfg

    def validate(self):
        w = self.world
        if w.length <= 1.0 or w.width <= 1.0 or w.wall_height <= 1.0:
            raise ConfigError(f'world: length, width, wall_height must be > 1 m, got {w}')
        colours = (w.wall_color, w.floor_color, w.ceiling_color)
        if any(len(c) != 3 or not all(0.0 <= x <= 255.0 for x in c) for c in colours):
            raise ConfigError(f'world: wall_color, floor_color, ceiling_color must be [r, g, b] in 0..255, got '
                              f'{colours}')
        if not (w.panel_width > 0.0 and w.tile_size > 0.0 and 0.0 <= w.panel_contrast <= 0.95
                and 0.0 <= w.tile_contrast <= 1.0):
            raise ConfigError(f'world: panel_width, tile_size must be > 0 m, panel_contrast in 0..0.95, tile_contrast '
                              f'in 0..1; got {w}')
        if self.robot.mode not in ('parked', 'waypoints'):
            raise ConfigError(f"robot/mode: {self.robot.mode!r}; allowed: 'parked', 'waypoints'")
        if self.robot.mode == 'waypoints' and (not self.robot.waypoints or self.robot.speed <= 0):
            raise ConfigError('robot: mode waypoints needs a non-empty robot/waypoints and robot/speed > 0')
        for p in (tuple(self.robot.start[:2]),) + tuple(tuple(q) for q in self.robot.waypoints):
            if abs(p[0]) >= w.length / 2 or abs(p[1]) >= w.width / 2:
                raise ConfigError(f'robot: point {p} is outside the hallway '
                                  f'(|x| < {w.length / 2}, |y| < {w.width / 2})')
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names) or not all(names):
            raise ConfigError(f'cameras: names must be non-empty and unique, got {names}')
        for c in self.cameras:
            if c.width < 8 or c.height < 8 or c.rate <= 0 or c.max_range <= c.min_range or c.hfov_deg <= 0 \
                    or not 0 < c.render_scale <= 1 or not 0 <= c.hole_probability <= 1:
                raise ConfigError(f'cameras/{c.name}: width, height >= 8, rate > 0, max_range > min_range, '
                                  f'0 < render_scale <= 1, 0 <= hole_probability <= 1; got {c}')
        if self.people.count < 0:
            raise ConfigError(f'people/count: {self.people.count}; allowed: >= 0')


def _typed(key, value, kind):
    try:
        if (kind is bool) != isinstance(value, bool):
            raise TypeError
        if kind is int and isinstance(value, float) and not value.is_integer():
            raise TypeError
        return kind(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{key}: {value!r} is not a {kind.__name__}') from None


def _fill(obj, values, prefix):
    if not isinstance(values, Mapping):
        raise ConfigError(f'{prefix}: expected a map, got {values!r}')
    known = {f.name: f for f in fields(obj)}
    for k, v in values.items():
        if k not in known:
            raise ConfigError(f'{prefix}/{k}: unknown key; allowed: {", ".join(known)}')
        current = getattr(obj, k)
        if isinstance(current, tuple):
            if not isinstance(v, (list, tuple)):
                raise ConfigError(f'{prefix}/{k}: expected a list, got {v!r}')
            try:
                v = tuple(tuple(float(x) for x in e) if isinstance(e, (list, tuple)) else
                          (e if isinstance(e, str) else float(e)) for e in v)
            except (TypeError, ValueError):
                raise ConfigError(f'{prefix}/{k}: expected a list of numbers or [x, y] pairs, got {v!r}') from None
        elif isinstance(current, bool):
            v = _typed(f'{prefix}/{k}', v, bool)
        elif isinstance(current, float) and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        elif isinstance(current, (int, float, str)):
            v = _typed(f'{prefix}/{k}', v, type(current))
        setattr(obj, k, v)
    return obj


@dataclass
class SimState:
    t: float                                # s, sim time
    robot_pose: Tuple[float, float, float]  # true base_link in map: x, y (m), yaw (rad)
    odom_pose: Tuple[float, float, float]   # base_link in odom (odometry, drifting)
    map_to_odom: Tuple[float, float, float]     # the published map -> odom (localization estimate)
    people: List[PersonState]
    camera_poses: Dict[str, np.ndarray]     # name -> true T_map_optical (4x4)
    robot_velocity: Tuple[float, float] = (0.0, 0.0)    # m/s, map


class Simulator:
    """The world, the robot and its cameras; see the module docstring."""

    def __init__(self, config: SimConfig):
        config.validate()
        self.config = config
        self.robot = RobotPath(config.robot)
        self.localization = Localization(config.localization, config.seed)
        self._people, self.people_source = make_people(config.world, config.people, self.robot,
                                                       config.robot.radius, config.seed)
        self.appearances = make_appearances(config.people.count, config.people,
                                            np.random.default_rng([config.seed, 1]))
        self.cameras = {c.name: c for c in config.cameras}
        self._renderers = {c.name: Renderer(c, config.world, self.appearances) for c in config.cameras}
        self._index = {c.name: i for i, c in enumerate(config.cameras)}
        self._state = None

    @property
    def camera_names(self) -> List[str]:
        return [c.name for c in self.config.cameras]

    def step(self, t: float) -> SimState:
        """Advance the world to sim time t (s); an earlier t than the last one re-simulates (deterministic)."""
        t = float(t)
        if self._state is not None and self._state.t == t:
            return self._state
        pose = self.robot.pose(t)
        T_true = se2(*pose)
        T_odom_base = self.localization.odom_from_map(t) @ T_true
        T_map_odom = self.localization.error(t) @ T_true @ np.linalg.inv(T_odom_base)
        pos, vel = self._people.state(t)
        people = []
        for i in range(len(pos)):
            hgt = self.appearances[i].height
            v = (float(vel[i, 0]), float(vel[i, 1]))
            yaw = math.atan2(v[1], v[0]) if math.hypot(*v) > 0.05 else 0.0
            people.append(PersonState(id=i + 1, position=(float(pos[i, 0]), float(pos[i, 1]), hgt / 2.0),
                                      velocity=v, yaw=yaw, height=hgt, radius=self.config.people.radius))
        self._state = SimState(t=t, robot_pose=pose, odom_pose=se2_params(T_odom_base),
                               map_to_odom=se2_params(T_map_odom), people=people,
                               camera_poses={c.name: camera_pose(c, pose) for c in self.config.cameras},
                               robot_velocity=self.robot.velocity(t))
        return self._state

    def render(self, camera: str, t: float) -> CameraFrame:
        """The frame of `camera` at sim time t: images, K, per-camera ground truth (true poses)."""
        if camera not in self._renderers:
            raise KeyError(f'unknown camera {camera!r}; cameras: {self.camera_names}')
        state = self.step(t)
        rng = np.random.default_rng([self.config.seed, 13, self._index[camera], int(round(t * 1e6)) & 0x7FFFFFFFFFFF])
        frame = self._renderers[camera].render(state.robot_pose, [(p, p.id - 1) for p in state.people], rng)
        frame.t = float(t)
        return frame
