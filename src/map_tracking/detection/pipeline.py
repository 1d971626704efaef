"""Per-batch detection pipeline (ROS-free): detect -> 3D lift -> torso direction -> crops -> embeddings.

``DetectionPipeline.process(frames)`` takes a batch of frames from several cameras, runs the detector ONCE on all
colour images (one forward pass), then lifts, orients, crops and embeds the detections of each frame. It returns
one ``FrameResult`` per input frame, in input order, with plain numpy data and timings; frames that cannot be used
(bad encoding, size mismatch, bad intrinsics, no valid depth, missing extrinsic) come back with ``problem`` set
and no objects, and are not sent to the detector.

The detector is any object with ``detect(images: Sequence[np.ndarray]) -> List[List[Detection2D]]`` and a
``last_timing`` dict (centernet.CenterNetDetector); the embedder follows embedding.Embedder (or is None).
"""
import os
import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np

from .crops import crop
from .embedding import EMBEDDERS
from .ground_plane import GroundPlaneConfig, GroundPlaneError, lift_boxes
from .lift import DEPTH_ENCODINGS, DepthLifter, LiftConfig, LiftError, depth_to_metres, Intrinsics
from .pose import TorsoConfig, torso_direction

# The detector's forward-pass runtimes (centernet.RUNTIMES; not imported from there: it imports torch).
RUNTIMES = ('eager', 'torchscript', 'onnxruntime', 'onnxruntime_int8')

COLOR_ENCODINGS = ('rgb8', 'bgr8')
# depth: the median depth around the box centre (the paper's lift; frames without depth are dropped);
# ground_plane: the foot point on the floor (ground_plane.py), for every frame, depth or not;
# auto: depth where the frame has a depth image, the ground plane where it has none (a camera without depth).
LIFT_MODES = ('depth', 'ground_plane', 'auto')


@dataclass
class PipelineConfig:
    lift: LiftConfig = field(default_factory=LiftConfig)
    torso: TorsoConfig = field(default_factory=TorsoConfig)
    crop_size: Tuple[int, int] = (64, 128)   # (width, height) of crops in the results; (0, 0) = no crops
    embed_crop_size: Tuple[int, int] = (64, 128)   # crop size given to the embedder when crop_size is (0, 0)
    drop_without_depth: bool = True          # False: keep such detections, flagged (position None)
    lift_mode: str = 'depth'                 # one of LIFT_MODES
    ground: GroundPlaneConfig = field(default_factory=GroundPlaneConfig)


@dataclass
class FrameInput:
    """One colour + depth frame. Depth is in `depth_encoding` units (see lift.py)."""
    camera: str
    stamp: Any                     # passed through untouched (the adapter's rospy.Time)
    color: np.ndarray              # RGB uint8 H x W x 3
    depth: Optional[np.ndarray]    # uint16 (16UC1) or float32 (32FC1), H' x W'; None: a camera without depth
    depth_encoding: str
    color_K: np.ndarray            # 3x3 or 9 numbers
    depth_K: np.ndarray
    color_frame_id: str
    depth_frame_id: str
    color_to_depth: Optional[np.ndarray] = None   # 4x4; needed when the frame ids differ
    up: Optional[np.ndarray] = None               # up direction in the colour optical frame; None = -y
    # The floor in the colour optical frame, (unit normal n pointing up, offset d): n . X + d = 0. Needed by
    # the ground-plane lift (ground_plane.plane_from_transform of the adapter's ~ground_frame).
    ground_plane: Optional[Tuple[np.ndarray, float]] = None

    @property
    def registered(self) -> bool:
        return self.depth_frame_id == self.color_frame_id


@dataclass
class ObjectResult:
    detection: Any                         # Detection2D
    position: Optional[np.ndarray]         # (3,) m in the colour optical frame; None = no valid depth (flagged)
    covariance: Optional[np.ndarray]       # (3, 3) m^2; None with position None
    keypoints_3d: Optional[np.ndarray] = None     # (17, 3) m, 0 where not valid
    keypoints_valid: Optional[np.ndarray] = None  # (17,) bool: score >= threshold and lifted
    orientation: Optional[np.ndarray] = None      # (4,) x, y, z, w torso direction quaternion
    orientation_source: str = ''
    crop: Optional[np.ndarray] = None              # RGB uint8 crop_size[1] x crop_size[0] x 3
    embedding: Optional[np.ndarray] = None         # (D,) unit norm


@dataclass
class FrameResult:
    camera: str
    stamp: Any
    frame_id: str
    objects: List[ObjectResult] = field(default_factory=list)
    problem: Optional[str] = None           # why the frame was not processed
    dropped_without_depth: int = 0          # detections dropped for lack of valid depth
    flagged_without_depth: int = 0          # detections kept without a position
    timings: Dict[str, float] = field(default_factory=dict)   # s: detector stages (whole batch), lift, crops, embed


def image_from_buffer(encoding: str, height: int, width: int, step: int, data, is_bigendian: bool = False
                      ) -> np.ndarray:
    """numpy view/copy of a sensor_msgs/Image buffer: RGB uint8 (rgb8/bgr8), uint16 (16UC1), float32 (32FC1).
    Raises ValueError naming the problem (unsupported encoding, data too short)."""
    channels, dtype = {'rgb8': (3, np.uint8), 'bgr8': (3, np.uint8), '16UC1': (1, np.uint16),
                       '32FC1': (1, np.float32)}.get(encoding, (0, None))
    if dtype is None:
        raise ValueError(f"unsupported image encoding '{encoding}' "
                         f"(expected {', '.join(COLOR_ENCODINGS + DEPTH_ENCODINGS)})")
    itemsize = np.dtype(dtype).itemsize
    row = width * channels * itemsize
    if height <= 0 or width <= 0:
        raise ValueError(f'empty {encoding} image ({width}x{height})')
    if step < row or len(data) < step * height:
        raise ValueError(f'{encoding} image data too short: {len(data)} bytes, step {step} for {width}x{height}')
    buf = np.frombuffer(data, dtype=np.uint8, count=step * height).reshape(height, step)[:, :row]
    arr = np.ascontiguousarray(buf).view(np.dtype(dtype).newbyteorder('>' if is_bigendian else '<'))
    arr = arr.astype(dtype, copy=False).reshape((height, width, channels) if channels > 1 else (height, width))
    if encoding == 'bgr8':
        arr = arr[:, :, ::-1]
    return np.ascontiguousarray(arr)


def lifts_on_ground(frame: FrameInput, lift_mode: str) -> bool:
    """Whether `frame` is lifted onto the ground plane (else by its depth) under `lift_mode`."""
    return lift_mode == 'ground_plane' or (lift_mode == 'auto' and frame.depth is None)


def _intrinsics_problem(name: str, K) -> Optional[str]:
    try:
        Intrinsics.from_K(K)
    except LiftError as e:
        return f'{name} {e}'
    except (TypeError, ValueError) as e:
        return f'{name} intrinsics unusable: {e}'
    return None


def frame_problem(frame: FrameInput, lift_mode: str = 'depth') -> Optional[str]:
    """Why the frame cannot be processed, or None."""
    c, d = frame.color, frame.depth
    if not isinstance(c, np.ndarray) or c.ndim != 3 or c.shape[2] != 3 or c.dtype != np.uint8 or c.size == 0:
        return f'colour image must be RGB uint8 H x W x 3, got {getattr(c, "shape", None)}'
    if lifts_on_ground(frame, lift_mode):
        problem = _intrinsics_problem('colour', frame.color_K)
        if problem:
            return problem
        if frame.ground_plane is None:
            return 'no ground plane for the ground-plane lift (is tf of ~ground_frame to the camera published?)'
        return None
    if d is None:
        return ('no depth image (a camera without depth): ~lift_mode ground_plane or auto lifts its detections '
                'onto the ground plane')
    if frame.depth_encoding not in DEPTH_ENCODINGS:
        return f"unsupported depth encoding '{frame.depth_encoding}' (expected {' or '.join(DEPTH_ENCODINGS)})"
    if not isinstance(d, np.ndarray) or d.ndim != 2 or d.size == 0:
        return f'depth image must be 2-D, got {getattr(d, "shape", None)}'
    if frame.registered and d.shape != c.shape[:2]:
        return (f'registered depth {d.shape[1]}x{d.shape[0]} and colour {c.shape[1]}x{c.shape[0]} differ in size')
    for name, K in (('colour', frame.color_K), ('depth', frame.depth_K)):
        problem = _intrinsics_problem(name, K)
        if problem:
            return problem
    if not frame.registered and frame.color_to_depth is None:
        return (f"depth frame '{frame.depth_frame_id}' differs from colour frame '{frame.color_frame_id}' "
                f"and no colour->depth extrinsic is known")
    return None


class DetectionPipeline:
    def __init__(self, detector, config: PipelineConfig = PipelineConfig(), embedder=None):
        config.lift.validate()
        self.detector = detector
        self.config = config
        self.embedder = embedder

    def process(self, frames: Sequence[FrameInput]) -> List[FrameResult]:
        results = [FrameResult(f.camera, f.stamp, f.color_frame_id) for f in frames]
        usable = []
        depths = {}
        for i, f in enumerate(frames):
            problem = frame_problem(f, self.config.lift_mode)
            if problem is None and lifts_on_ground(f, self.config.lift_mode):
                depths[i] = None
            elif problem is None:
                try:
                    depth_m = depth_to_metres(f.depth, f.depth_encoding)
                    if not np.isfinite(depth_m).any():
                        problem = 'depth image has no valid pixel'
                    depths[i] = depth_m
                except LiftError as e:
                    problem = str(e)
            if problem:
                results[i].problem = problem
            else:
                usable.append(i)
        if not usable:
            return results

        t0 = time.perf_counter()
        detections = self.detector.detect([frames[i].color for i in usable])
        t_detect = time.perf_counter() - t0
        batch_timing = dict(getattr(self.detector, 'last_timing', {}) or {})
        batch_timing.setdefault('detect', t_detect)
        patches = []   # (result, object index, crop) of every frame: ONE embedder call for the whole batch
        for i, dets in zip(usable, detections):
            results[i].timings.update(batch_timing)
            patches += self._frame(frames[i], depths[i], dets, results[i])
        t0 = time.perf_counter()
        if self.embedder is not None and patches:
            emb = self.embedder.embed([c for _, _, c in patches])
            for (res, k, _), e in zip(patches, emb):
                res.objects[k].embedding = e
        share = (time.perf_counter() - t0) / max(1, len(usable))   # the batch's embedding time, per frame
        for i in usable:
            results[i].timings['embed'] = share
        return results

    def _keep(self, valid: bool, result: FrameResult) -> bool:
        """Whether a detection with (valid) or without a position goes on; counts the ones without."""
        if valid:
            return True
        if self.config.drop_without_depth:
            result.dropped_without_depth += 1
            return False
        result.flagged_without_depth += 1
        return True

    def _lift_on_ground(self, frame: FrameInput, dets, result: FrameResult) -> None:
        """The foot point of each box on the floor: a position for every box that stands on it in range.
        Keypoints are not lifted (no depth), so there is no torso direction."""
        normal, offset = frame.ground_plane
        try:
            positions, covariances, valid = lift_boxes([d.box for d in dets], frame.color_K, normal, offset,
                                                       self.config.ground)
        except GroundPlaneError as e:
            result.problem = str(e)
            return
        for det, position, covariance, ok in zip(dets, positions, covariances, valid):
            if not self._keep(ok, result):
                continue
            obj = ObjectResult(det, position if ok else None, covariance if ok else None)
            if det.keypoints is not None:
                n = len(det.keypoints)
                obj.keypoints_3d, obj.keypoints_valid = np.zeros((n, 3)), np.zeros(n, dtype=bool)
            result.objects.append(obj)

    def _lift_with_depth(self, frame: FrameInput, depth_m: np.ndarray, dets, result: FrameResult) -> None:
        """The median depth around each box centre; keypoints the same way, and the torso direction from them."""
        cfg = self.config
        try:
            lifter = DepthLifter(cfg.lift, depth_m, frame.color_K, frame.depth_K,
                                 None if frame.registered else frame.color_to_depth)
        except LiftError as e:
            result.problem = str(e)
            return
        for det in dets:
            p = lifter.lift_box(det.box)
            if not self._keep(p.valid, result):
                continue
            obj = ObjectResult(det, p.position, p.covariance)
            if det.keypoints is not None:
                kps = np.asarray(det.keypoints, dtype=np.float64)
                seen = kps[:, 2] >= cfg.torso.keypoint_score_threshold
                obj.keypoints_3d, obj.keypoints_valid, _ = lifter.lift_points(kps[:, :2], seen)
                torso = torso_direction(obj.keypoints_3d, obj.keypoints_valid, kps[:, 2], frame.up, cfg.torso)
                if torso is not None:
                    obj.orientation, obj.orientation_source = torso.quaternion, torso.source
            result.objects.append(obj)

    def _frame(self, frame: FrameInput, depth_m: Optional[np.ndarray], dets, result: FrameResult) -> list:
        """Lift, torso and crops of one frame into `result`; returns (result, object index, crop) to embed.
        depth_m None: the frame is lifted onto the ground plane."""
        cfg = self.config
        t0 = time.perf_counter()
        if depth_m is None:
            self._lift_on_ground(frame, dets, result)
        else:
            self._lift_with_depth(frame, depth_m, dets, result)
        if result.problem:
            return []
        t1 = time.perf_counter()

        want_crops = cfg.crop_size[0] > 0 and cfg.crop_size[1] > 0
        size = cfg.crop_size if want_crops else cfg.embed_crop_size
        patches = []
        if want_crops or self.embedder is not None:
            patches = [crop(frame.color, o.detection.box, size) for o in result.objects]
        if want_crops:
            for o, c in zip(result.objects, patches):
                o.crop = c
        t2 = time.perf_counter()
        result.timings.update(lift=t1 - t0, crops=t2 - t1)
        if self.embedder is None:
            return []
        return [(result, k, c) for k, c in enumerate(patches) if c is not None]


def annotate(image: np.ndarray, result: FrameResult) -> np.ndarray:
    """RGB debug image: boxes with label, score and depth; keypoints (green: lifted, red: not lifted)."""
    out = np.ascontiguousarray(image).copy()
    for o in result.objects:
        d = o.detection
        x1, y1, x2, y2 = (int(round(v)) for v in d.box)
        colour = (0, 200, 0) if o.position is not None else (220, 0, 0)
        cv2.rectangle(out, (x1, y1), (x2, y2), colour, 2)
        text = f'{d.label} {d.score:.2f}'
        if o.position is not None:
            text += f' {o.position[2]:.2f}m'
        cv2.putText(out, text, (x1, max(y1 - 4, 10)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
        if d.keypoints is not None and o.keypoints_valid is not None:
            for (u, v, _), ok in zip(np.asarray(d.keypoints), o.keypoints_valid):
                cv2.circle(out, (int(round(u)), int(round(v))), 3, (0, 255, 0) if ok else (255, 0, 0), -1)
    return out


# -- node parameters (validated here, without ROS, so that wrong values fail loudly and testably) --------
class ConfigError(ValueError):
    """A detector parameter has a value the node cannot use; the message names key, value and what is allowed."""


PARAM_KEYS = ('model', 'task', 'weights', 'seed', 'input_size', 'score_threshold', 'max_detections', 'labels',
              'device', 'num_threads', 'batch_timeout', 'depth_window', 'depth_window_min', 'depth_window_max',
              'keypoint_window', 'min_depth', 'max_depth', 'drop_without_depth', 'depth_noise_a', 'depth_noise_b',
              'pixel_sigma', 'keypoint_score_threshold', 'up_frame', 'tf_timeout', 'crop_size', 'embedder',
              'embedder_weights', 'diagnostics_period', 'runtime', 'channels_last', 'fp16', 'batch_early_close',
              'lift_mode', 'ground_frame', 'ground_body_height', 'ground_height_sigma', 'ground_pixel_sigma',
              'ground_pixel_sigma_rel', 'ground_max_range', 'max_image_pixels')


@dataclass
class DetectorParams:
    """Everything the detector node reads from its private parameters (see config/detector.yaml)."""
    centernet: Dict[str, Any]          # keyword arguments of centernet.CenterNetConfig
    random_weights: bool               # ~weights: random (tests / benchmarks only)
    seed: int
    pipeline: PipelineConfig
    embedder: str
    embedder_weights: str
    batch_timeout: float
    batch_early_close: bool
    up_frame: str
    tf_timeout: float
    diagnostics_period: float
    ground_frame: str = 'base_footprint'
    max_image_pixels: int = 4096 * 4096   # width x height of a colour or depth image, at most


def _number(params, key, default, low=None, high=None, integer=False, low_open=False):
    value = params.get(key, default)
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)
    if integer:
        ok = ok and float(value).is_integer()
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value <= high
    if not ok:
        kind = 'an integer' if integer else 'a number'
        rng = ''
        if low is not None:
            rng += f" {'>' if low_open else '>='} {low}"
        if high is not None:
            rng += f"{' and' if rng else ''} <= {high}"
        raise ConfigError(f'~{key}: got {value!r}, expected {kind}{rng}')
    return int(value) if integer else float(value)


ACTIVE_CAMERA_S = 1.0   # a camera with a frame in the last second is streaming: the batch window waits for it


def batch_window_closed(now: float, deadline: float, last_seen: Dict[str, float], pending, early: bool) -> bool:
    """Whether the batch window ends now: at its deadline, or (early) once every streaming camera -- one
    with a frame in the last ACTIVE_CAMERA_S -- has a frame waiting, since waiting longer only adds latency
    (with one camera, no wait at all)."""
    if now >= deadline:
        return True
    if not early:
        return False
    streaming = {c for c, t in last_seen.items() if now - t < ACTIVE_CAMERA_S}
    return streaming <= set(pending)


def package_dir() -> str:
    """The map_tracking package folder (the source tree holding models/, config/, launch/)."""
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__)))))


def resolve_weights_path(path, base: str):
    """A relative weights path is relative to the package folder `base` (so the yaml can name models/...)."""
    if isinstance(path, str) and path and path != 'random' and not os.path.isabs(path):
        return os.path.normpath(os.path.join(base, os.path.expanduser(path)))
    return path


def detector_params(params, base: Optional[str] = None) -> DetectorParams:
    """Validate the node's private parameters (a plain dict, keys without '~').

    Relative ``weights`` / ``embedder_weights`` are resolved against `base` (default: the package folder)."""
    base = base or package_dir()
    params = dict(params)
    for key in ('weights', 'embedder_weights'):
        if key in params:
            params[key] = resolve_weights_path(params[key], base)
    weights = params.get('weights', '')
    if not isinstance(weights, str) or not weights:
        raise ConfigError("~weights: not set. Give the checkpoint path (official CenterNet model zoo files, e.g. "
                          "ctdet_coco_resdcn18.pth), or 'random' for tests/benchmarks only")
    random_weights = weights == 'random'
    labels = params.get('labels', [])
    if isinstance(labels, str):
        labels = [labels] if labels else []
    if not isinstance(labels, (list, tuple)) or not all(isinstance(l, str) and l for l in labels):
        raise ConfigError(f'~labels: got {labels!r}, expected a list of class names ([] = all classes)')
    device = params.get('device', 'cpu')
    if not isinstance(device, str) or not (device == 'cpu' or device.startswith('cuda')):
        raise ConfigError(f'~device: got {device!r}, expected cpu, cuda or cuda:N')
    for key in ('model', 'task'):
        if not isinstance(params.get(key, 'x'), str):
            raise ConfigError(f'~{key}: got {params[key]!r}, expected a string')
    threads = _number(params, 'num_threads', 0, low=0, integer=True)
    runtime = params.get('runtime', 'torchscript')
    if runtime not in RUNTIMES:
        raise ConfigError(f"~runtime: got {runtime!r}, allowed: {', '.join(RUNTIMES)}")
    flags = {}
    for key, default in (('channels_last', True), ('fp16', False)):
        flags[key] = params.get(key, default)
        if not isinstance(flags[key], bool):
            raise ConfigError(f'~{key}: got {flags[key]!r}, expected true or false')
    if flags['fp16'] and not device.startswith('cuda'):
        raise ConfigError('~fp16: true needs ~device cuda (half precision is for GPUs)')
    centernet = dict(model=params.get('model', 'resdcn18'), task=params.get('task', 'ctdet'),
                     weights=None if random_weights else weights,
                     input_size=_number(params, 'input_size', 512, low=32, integer=True),
                     score_threshold=_number(params, 'score_threshold', 0.3, 0.0, 1.0),
                     labels=list(labels) or None,
                     max_detections=_number(params, 'max_detections', 100, low=1, integer=True),
                     device=device, num_threads=threads or None, runtime=runtime, **flags)
    if centernet['input_size'] % 32:
        raise ConfigError(f"~input_size: got {centernet['input_size']}, expected a multiple of 32")

    crop_size = params.get('crop_size', [64, 128])
    if (not isinstance(crop_size, (list, tuple)) or len(crop_size) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in crop_size)
            or (min(crop_size) == 0 and max(crop_size) != 0)):
        raise ConfigError(f'~crop_size: got {crop_size!r}, expected [width, height] in pixels ([0, 0] = no crops)')
    drop = params.get('drop_without_depth', True)
    if not isinstance(drop, bool):
        raise ConfigError(f'~drop_without_depth: got {drop!r}, expected true or false')
    lift = LiftConfig(
        window_fraction=_number(params, 'depth_window', 0.2, low=0.0, low_open=True),
        window_min=_number(params, 'depth_window_min', 3, low=1, integer=True),
        window_max=_number(params, 'depth_window_max', 31, low=1, integer=True),
        keypoint_window=_number(params, 'keypoint_window', 5, low=1, integer=True),
        min_depth=_number(params, 'min_depth', 0.1, low=0.0),
        max_depth=_number(params, 'max_depth', 20.0, low=0.0, low_open=True),
        noise_a=_number(params, 'depth_noise_a', 0.005, low=0.0),
        noise_b=_number(params, 'depth_noise_b', 0.0025, low=0.0),
        pixel_sigma=_number(params, 'pixel_sigma', 2.0, low=0.0, low_open=True))
    try:
        lift.validate()
    except LiftError as e:
        raise ConfigError(f'~{e}') from e
    torso = TorsoConfig(keypoint_score_threshold=_number(params, 'keypoint_score_threshold', 0.3, 0.0, 1.0))
    embedder = params.get('embedder', 'histogram')
    if embedder not in EMBEDDERS:
        raise ConfigError(f"~embedder: got {embedder!r}, allowed: {', '.join(EMBEDDERS)}")
    embedder_weights = params.get('embedder_weights', '')
    if embedder in ('cnn', 'fused') and (not isinstance(embedder_weights, str) or not embedder_weights):
        raise ConfigError(f"~embedder_weights: required with ~embedder: {embedder} (a weights file of the "
                          f"appearance CNN, e.g. models/reid_mot.pt); use ~embedder: histogram without weights")
    lift_mode = params.get('lift_mode', 'depth')
    if lift_mode not in LIFT_MODES:
        raise ConfigError(f"~lift_mode: got {lift_mode!r}, allowed: {', '.join(LIFT_MODES)}")
    ground_frame = params.get('ground_frame', 'base_footprint')
    if not isinstance(ground_frame, str) or not ground_frame:
        raise ConfigError(f'~ground_frame: got {ground_frame!r}, expected the tf frame whose z = 0 plane is the floor')
    ground = GroundPlaneConfig(
        body_height=_number(params, 'ground_body_height', 0.9, low=0.0),
        height_sigma=_number(params, 'ground_height_sigma', 0.15, low=0.0, low_open=True),
        pixel_sigma=_number(params, 'ground_pixel_sigma', 2.0, low=0.0, low_open=True),
        pixel_sigma_rel=_number(params, 'ground_pixel_sigma_rel', 0.02, low=0.0),
        max_range=_number(params, 'ground_max_range', 30.0, low=0.0, low_open=True))
    up_frame = params.get('up_frame', '')
    if not isinstance(up_frame, str):
        raise ConfigError(f'~up_frame: got {up_frame!r}, expected a tf frame name or "" (camera level)')
    early = params.get('batch_early_close', True)
    if not isinstance(early, bool):
        raise ConfigError(f'~batch_early_close: got {early!r}, expected true or false')
    return DetectorParams(
        centernet=centernet, random_weights=random_weights,
        seed=_number(params, 'seed', 0, low=0, integer=True),
        pipeline=PipelineConfig(lift=lift, torso=torso, crop_size=(crop_size[0], crop_size[1]),
                                drop_without_depth=drop, lift_mode=lift_mode, ground=ground),
        embedder=embedder, embedder_weights=embedder_weights or '',
        batch_timeout=_number(params, 'batch_timeout', 0.05, low=0.0), batch_early_close=early,
        up_frame=up_frame, tf_timeout=_number(params, 'tf_timeout', 0.05, low=0.0),
        diagnostics_period=_number(params, 'diagnostics_period', 1.0, low=0.0, low_open=True),
        ground_frame=ground_frame,
        max_image_pixels=_number(params, 'max_image_pixels', 4096 * 4096, low=1, integer=True))
