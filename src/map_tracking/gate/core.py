"""ROS-free core of the camera gate.

The gate keeps, per camera, the list of detectors that receive its frames. It decides when the
adapter must subscribe to a camera (its first detector arrives) and unsubscribe (its last one
leaves), validates frames, and counts what it forwarded and dropped per connection. It holds no
ROS objects and no clock; the adapter calls it under one lock.
"""
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

from ..params import Param, ParamTable

COLOR_ENCODINGS = ('rgb8', 'bgr8')
DEPTH_ENCODINGS = ('16UC1', '32FC1')
_BYTES_PER_PIXEL = {'rgb8': 3, 'bgr8': 3, '16UC1': 2, '32FC1': 4}

SYNC_MODES = ('exact', 'approximate')
# Default ~max_image_pixels: 4096 x 4096, above any RGB-D camera (RealSense colour is at most 1920 x 1080). Every
# frame is serialised once per detector and decoded, converted and cropped by it in time that grows with its
# pixels, which only the transport limits (1 GB a message): a frame above the cap is dropped here, with a reason.
MAX_IMAGE_PIXELS = 4096 * 4096


class ConfigError(ValueError):
    """A parameter has a value the gate cannot use; the message names key, value and what is allowed."""


@dataclass(frozen=True)
class CameraTopics:
    """Input topics of one camera (relative names resolve in the gate's namespace)."""
    color: str
    depth: str
    color_info: str
    # Empty when depth is registered to colour and has no info topic of its own: the colour
    # camera info is then forwarded as depth_info too.
    depth_info: str = ''

    @property
    def has_depth(self) -> bool:
        """False for a camera without depth (depth: ""): its frames carry an empty depth image, for a
        detector with ~lift_mode ground_plane or auto."""
        return bool(self.depth)

    @classmethod
    def realsense_defaults(cls, camera: str) -> 'CameraTopics':
        """The topic names of realsense2_camera with align_depth enabled, for camera namespace `camera`."""
        return cls(color=f'{camera}/color/image_raw',
                   depth=f'{camera}/aligned_depth_to_color/image_raw',
                   color_info=f'{camera}/color/camera_info',
                   depth_info=f'{camera}/aligned_depth_to_color/camera_info')


@dataclass(frozen=True)
class GateConfig:
    cameras: Dict[str, CameraTopics]
    detectors: Tuple[str, ...]
    connections: Tuple[Tuple[str, str], ...] = ()
    sync: str = 'approximate'
    slop: float = 0.03          # s, approximate sync only
    queue_size: int = 5         # per input topic of the synchroniser
    max_image_pixels: int = MAX_IMAGE_PIXELS   # width x height of a colour or depth image, at most


_TOPIC_KEYS = ('color', 'depth', 'color_info', 'depth_info')

# The camera gate's private parameters, in the order of config/camera_gate.yaml (which documents each in full; a
# test checks that the two agree). Defaults are GateConfig's; the structure of cameras, detectors and connections
# is checked in gate_config_from_params.
CAMERA_GATE_PARAMS = ParamTable('camera_gate', 'config/camera_gate.yaml', [
    Param('cameras', 'any', doc='camera name -> its topics (color, depth, color_info, depth_info; each defaults to '
          'the realsense2_camera name); depth "" = a camera without depth; a list of names takes all the defaults',
          expect='a non-empty map camera name -> topics (or a list of names for the RealSense defaults)'),
    Param('detectors', 'any', doc='the detectors the gate may feed, on `<detector>/rgbd`',
          expect='a non-empty list of unique detector names'),
    Param('connections', 'any', list(GateConfig.connections), 'connections opened at start-up, '
          '{camera: NAME, detector: NAME} each', expect='a list of {camera: NAME, detector: NAME}'),
    Param('sync', 'str', GateConfig.sync, 'pairing of colour, depth and camera info', choices=SYNC_MODES),
    Param('slop', 'float', GateConfig.slop, 'largest stamp difference in one approximate-sync set', 's', low=0.0,
          low_open=True),
    Param('queue_size', 'int', GateConfig.queue_size, 'messages kept per input topic while waiting for a match',
          low=1),
    Param('max_image_pixels', 'int', GateConfig.max_image_pixels,
          'most pixels of a colour or depth image; larger frames are dropped', low=1),
])
PARAM_KEYS = CAMERA_GATE_PARAMS.names


def _camera_topics(name: str, value) -> CameraTopics:
    defaults = CameraTopics.realsense_defaults(name)
    if value is None:
        return defaults
    if not isinstance(value, Mapping):
        raise ConfigError(f"~cameras/{name}: expected a map with keys {', '.join(_TOPIC_KEYS)} "
                          f"(each optional), got {value!r}")
    unknown = sorted(set(value) - set(_TOPIC_KEYS))
    if unknown:
        raise ConfigError(f"~cameras/{name}: unknown key(s) {unknown}; allowed: {', '.join(_TOPIC_KEYS)}")
    topics = {k: value.get(k, getattr(defaults, k)) for k in _TOPIC_KEYS}
    for key, topic in topics.items():
        if not isinstance(topic, str) or (not topic and key not in ('depth', 'depth_info')):
            raise ConfigError(f"~cameras/{name}/{key}: expected a topic name, got {topic!r}")
    if not topics['depth'] and 'depth_info' not in value:
        topics['depth_info'] = ''      # no depth: the RealSense default depth_info does not apply either
    if not topics['depth'] and topics['depth_info']:
        raise ConfigError(f"~cameras/{name}: depth_info {topics['depth_info']!r} given without a depth topic "
                          f"(depth: \"\" is a camera without depth)")
    return CameraTopics(**topics)


def gate_config_from_params(params: Mapping) -> GateConfig:
    """Validate the gate's private parameters (a plain dict) into a GateConfig."""
    cameras_param = params.get('cameras')
    if isinstance(cameras_param, (list, tuple)):
        cameras_param = {name: None for name in cameras_param}
    if not isinstance(cameras_param, Mapping) or not cameras_param:
        raise ConfigError(f"~cameras: expected a non-empty map camera name -> topics (or a list of "
                          f"names for the RealSense defaults), got {cameras_param!r}")
    cameras = {}
    for name, value in cameras_param.items():
        if not isinstance(name, str) or not name or '/' in name:
            raise ConfigError(f"~cameras: camera name {name!r} must be a non-empty string without '/'")
        cameras[name] = _camera_topics(name, value)

    detectors = params.get('detectors')
    if (not isinstance(detectors, (list, tuple)) or not detectors
            or not all(isinstance(d, str) and d for d in detectors)):
        raise ConfigError(f"~detectors: expected a non-empty list of detector names, got {detectors!r}")
    if len(set(detectors)) != len(detectors):
        raise ConfigError(f"~detectors: names must be unique, got {list(detectors)!r}")

    connections = []
    for entry in params.get('connections') or []:
        if not isinstance(entry, Mapping) or set(entry) != {'camera', 'detector'}:
            raise ConfigError(f"~connections: each entry must be {{camera: NAME, detector: NAME}}, got {entry!r}")
        connections.append((entry['camera'], entry['detector']))

    v = CAMERA_GATE_PARAMS.read(params, ConfigError, only=('sync', 'slop', 'queue_size', 'max_image_pixels'))
    return GateConfig(cameras=cameras, detectors=tuple(detectors), connections=tuple(connections), **v)


@dataclass(frozen=True)
class ImageFacts:
    """What the gate checks of a sensor_msgs/Image, without the message type."""
    encoding: str
    width: int
    height: int
    step: int
    data_size: int

    @classmethod
    def of(cls, image) -> 'ImageFacts':
        return cls(image.encoding, image.width, image.height, image.step, len(image.data))


def _image_problem(kind: str, image: ImageFacts, allowed: Sequence[str], max_pixels: int) -> Optional[str]:
    if image.width == 0 or image.height == 0 or image.data_size == 0:
        return f'empty {kind} image ({image.width}x{image.height}, {image.data_size} bytes)'
    if image.encoding not in allowed:
        return f"unsupported {kind} encoding '{image.encoding}' (expected {' or '.join(allowed)})"
    if image.width * image.height > max_pixels:
        return f'{kind} image {image.width}x{image.height} has more than ~max_image_pixels = {max_pixels} pixels'
    row = image.width * _BYTES_PER_PIXEL[image.encoding]
    if image.step < row or image.data_size < image.step * image.height:
        return (f'{kind} image data too short: {image.data_size} bytes, step {image.step} for '
                f'{image.width}x{image.height} {image.encoding}')
    return None


def frame_problem(color: ImageFacts, depth: Optional[ImageFacts],
                  max_pixels: int = MAX_IMAGE_PIXELS) -> Optional[str]:
    """Why a colour/depth pair cannot be forwarded, or None when it is fine. depth None: a camera without
    depth, only the colour image is checked. max_pixels: ~max_image_pixels, per image."""
    if depth is None:
        return _image_problem('colour', color, COLOR_ENCODINGS, max_pixels)
    problem = (_image_problem('colour', color, COLOR_ENCODINGS, max_pixels)
               or _image_problem('depth', depth, DEPTH_ENCODINGS, max_pixels))
    if problem:
        return problem
    if (color.width, color.height) != (depth.width, depth.height):
        return (f'colour {color.width}x{color.height} and depth {depth.width}x{depth.height} '
                f'differ in size')
    return None


@dataclass
class ConnectionCounters:
    forwarded: int = 0
    dropped: int = 0
    last_drop_reason: str = ''


@dataclass(frozen=True)
class Decision:
    """The outcome of a service request, and what the adapter must do about subscriptions."""
    success: bool
    message: str
    subscribe: bool = False     # the camera got its first detector: create its subscribers
    unsubscribe: bool = False   # the camera lost its last detector: unregister its subscribers


@dataclass(frozen=True)
class ConnectionState:
    camera: str
    detector: str
    counters: ConnectionCounters


class GateCore:
    """Camera -> detector connection table with per-connection counters."""

    def __init__(self, cameras: Iterable[str], detectors: Iterable[str]):
        self._cameras = tuple(sorted(cameras))
        self._detectors = tuple(detectors)
        # camera -> {detector: counters}; insertion order = order of opening.
        self._connections: Dict[str, Dict[str, ConnectionCounters]] = {c: {} for c in self._cameras}

    @property
    def cameras(self) -> Tuple[str, ...]:
        return self._cameras

    @property
    def detectors(self) -> Tuple[str, ...]:
        return self._detectors

    def _unknown(self, camera: str, detector: str) -> Optional[str]:
        if camera not in self._connections:
            return f"unknown camera '{camera}' (configured: {', '.join(self._cameras)})"
        if detector not in self._detectors:
            return f"unknown detector '{detector}' (configured: {', '.join(self._detectors)})"
        return None

    def add(self, camera: str, detector: str) -> Decision:
        problem = self._unknown(camera, detector)
        if problem:
            return Decision(False, problem)
        targets = self._connections[camera]
        if detector in targets:
            return Decision(False, f"connection {camera} -> {detector} already open")
        first = not targets
        targets[detector] = ConnectionCounters()
        return Decision(True, f"opened {camera} -> {detector}", subscribe=first)

    def remove(self, camera: str, detector: str) -> Decision:
        problem = self._unknown(camera, detector)
        if problem:
            return Decision(False, problem)
        targets = self._connections[camera]
        if detector not in targets:
            return Decision(False, f"connection {camera} -> {detector} not open")
        del targets[detector]
        last = not targets
        suffix = f"; unsubscribed from camera '{camera}'" if last else ''
        return Decision(True, f"closed {camera} -> {detector}{suffix}", unsubscribe=last)

    def detectors_of(self, camera: str) -> Tuple[str, ...]:
        return tuple(self._connections.get(camera, ()))

    def count_forwarded(self, camera: str, detector: str) -> None:
        counters = self._connections.get(camera, {}).get(detector)
        if counters is not None:
            counters.forwarded += 1

    def count_dropped(self, camera: str, reason: str, detector: Optional[str] = None) -> None:
        """A frame of `camera` dropped: on every connection of the camera, or on the one to `detector`."""
        for name, counters in self._connections.get(camera, {}).items():
            if detector is None or name == detector:
                counters.dropped += 1
                counters.last_drop_reason = reason

    def connections(self) -> List[ConnectionState]:
        """Open connections, sorted by camera then detector, with a snapshot of their counters."""
        return [ConnectionState(camera, detector, ConnectionCounters(**vars(counters)))
                for camera in self._cameras
                for detector, counters in sorted(self._connections[camera].items())]
