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
from ..geometry.ground_plane import GroundPlaneConfig, GroundPlaneError, lift_boxes
from .lift import DEPTH_ENCODINGS, DepthLifter, LiftConfig, LiftError, depth_to_metres, Intrinsics
from .pose import TorsoConfig, torso_direction
from ..params import Param, ParamTable

# The detector's forward-pass runtimes (centernet.RUNTIMES; not imported from there: it imports torch).
RUNTIMES = ('eager', 'torchscript', 'onnxruntime', 'onnxruntime_int8')
EMBEDDER_RUNTIMES = ('auto', 'torch', 'onnxruntime')   # the re-ID CNN's (embedding.CNN_RUNTIMES and auto)

COLOR_ENCODINGS = ('rgb8', 'bgr8')
# depth: the median depth around the box centre (the paper's lift; frames without depth are dropped);
# ground_plane: the foot point on the floor (geometry/ground_plane.py), for every frame, depth or not;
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
    # the ground-plane lift (geometry.ground_plane.plane_from_transform of the adapter's ~ground_frame).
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


# -- node parameters (declared and validated here, without ROS, so that wrong values fail loudly and testably) --
class ConfigError(ValueError):
    """A detector parameter has a value the node cannot use; the message names key, value and what is allowed."""


def _crop_size_ok(v) -> bool:
    return (isinstance(v, (list, tuple)) and len(v) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in v)
            and (min(v) > 0 or max(v) == 0))


_LIFT, _GROUND, _TORSO, _PIPE = LiftConfig, GroundPlaneConfig, TorsoConfig, PipelineConfig
# The detector's private parameters, in the order of config/detector.yaml (which documents each in full; a
# test checks that the two agree). Defaults of the lift, the ground plane, the torso and the pipeline are
# their config dataclasses' (lift.py, geometry/ground_plane.py, pose.py, PipelineConfig above).
DETECTOR_PARAMS = ParamTable('detector', 'config/detector.yaml', [
    # CenterNet
    # Without the yaml the node keeps the official CenterNet configuration (resdcn18, 512 px, weights required);
    # config/detector.yaml ships our own person detector (`shipped`).
    Param('model', 'str', 'resdcn18', 'backbone: mobilenetv2 (our person detector), resdcn18 or dla34',
          shipped='mobilenetv2'),
    Param('task', 'str', 'ctdet', 'ctdet (boxes) or multi_pose (people with 17 keypoints: torso directions)'),
    Param('weights', 'str', doc='checkpoint file, relative to the package; "random": random weights (tests only)',
          expect='a checkpoint path or random', shipped='models/centernet_mobilenetv2_person.pth'),
    Param('seed', 'int', 0, 'torch seed of weights: random', low=0),
    Param('input_size', 'int', 512, 'network input side (square, a multiple of 32)', 'px', low=32,
          check=lambda v: v % 32 == 0, expect='an integer >= 32, a multiple of 32 (px)', shipped=384),
    Param('score_threshold', 'float', 0.3, 'detections below this score are dropped', low=0.0, high=1.0,
          shipped=0.5),
    Param('max_detections', 'int', 100, 'top-K detections per frame before the threshold', low=1),
    Param('flip_test', 'bool', False, 'each frame and its mirror image in one pass, heatmaps and sizes (and '
                                      'keypoints) averaged; about twice the inference'),
    Param('labels', 'str_list', [], 'class names to keep; [] = all classes',
          check=lambda v: all(v), expect='a list of class names ([] = all classes)'),
    Param('device', 'str', 'cpu', 'torch device', check=lambda v: v == 'cpu' or v.startswith('cuda'),
          expect='cpu, cuda or cuda:N'),
    Param('num_threads', 'int', 0, 'torch CPU threads (process-wide); 0 = all cores', low=0),
    Param('runtime', 'str', 'torchscript', 'how the forward pass runs', choices=RUNTIMES, shipped='onnxruntime'),
    Param('channels_last', 'bool', True, 'NHWC memory format for the convolutions (torch runtimes)'),
    Param('fp16', 'bool', False, 'half-precision forward pass (CUDA only)'),
    Param('batch_timeout', 'float', 0.05, 'wall time to gather frames of several cameras into one batch', 's',
          low=0.0),
    Param('batch_early_close', 'bool', True, 'close the batch window once every streaming camera has a frame'),
    # 3D lift
    Param('depth_window', 'float', _LIFT.window_fraction,
          'side of the depth square, a fraction of min(box width, height)', low=0.0, low_open=True),
    Param('depth_window_min', 'int', _LIFT.window_min, 'smallest side of the depth square', 'px', low=1),
    Param('depth_window_max', 'int', _LIFT.window_max, 'largest side of the depth square', 'px', low=1),
    Param('keypoint_window', 'int', _LIFT.keypoint_window, 'side of the depth square of a keypoint', 'px', low=1),
    Param('min_depth', 'float', _LIFT.min_depth, 'smallest valid depth', 'm', low=0.0),
    Param('max_depth', 'float', _LIFT.max_depth, 'largest valid depth', 'm', low=0.0, low_open=True),
    Param('drop_without_depth', 'bool', _PIPE.drop_without_depth,
          'drop a detection without valid depth (false: publish it flagged, position unknown)'),
    Param('lift_mode', 'str', _PIPE.lift_mode, 'depth, the floor (ground_plane) or depth where there is any (auto)',
          choices=LIFT_MODES),
    Param('ground_frame', 'str', 'base_footprint', 'tf frame whose z = 0 plane is the floor', nonempty=True,
          expect='the tf frame whose z = 0 plane is the floor'),
    Param('ground_body_height', 'float', _GROUND.body_height, 'reported position above the foot point', 'm',
          low=0.0),
    Param('ground_height_sigma', 'float', _GROUND.height_sigma, 'std of that height', 'm', low=0.0, low_open=True),
    Param('ground_pixel_sigma', 'float', _GROUND.pixel_sigma, 'noise of the foot pixel', 'px', low=0.0,
          low_open=True),
    Param('ground_pixel_sigma_rel', 'float', _GROUND.pixel_sigma_rel, 'foot pixel noise per pixel of box height',
          low=0.0),
    Param('ground_max_range', 'float', _GROUND.max_range, 'farther foot points have no position', 'm', low=0.0,
          low_open=True),
    Param('depth_noise_a', 'float', _LIFT.noise_a, 'sigma_z = depth_noise_a + depth_noise_b z^2', 'm', low=0.0),
    Param('depth_noise_b', 'float', _LIFT.noise_b, 'see depth_noise_a', '1/m', low=0.0),
    Param('pixel_sigma', 'float', _LIFT.pixel_sigma, 'noise of the image position (box centre, keypoint)', 'px',
          low=0.0, low_open=True),
    # pose
    Param('keypoint_score_threshold', 'float', _TORSO.keypoint_score_threshold,
          'keypoints at or above this score are lifted and used for the torso direction', low=0.0, high=1.0),
    Param('up_frame', 'str', '', 'tf frame whose +z is up, for the torso direction; "" = the camera is level',
          expect='a tf frame name or "" (camera level)'),
    Param('tf_timeout', 'float', 0.05, 'longest wait for a tf lookup', 's', low=0.0),
    # crops and embeddings
    Param('crop_size', 'any', list(_PIPE.crop_size), '[width, height] of the crop in each detection; [0, 0] = none',
          'px', check=_crop_size_ok, expect='[width, height] in pixels ([0, 0] = no crops)'),
    Param('embedder', 'str', 'histogram', 'appearance embedding per detection', choices=EMBEDDERS, shipped='cnn'),
    Param('embedder_weights', 'str', '', 'weights of the cnn / fused embedder, relative to the package',
          shipped='models/reid_mot.pt'),
    Param('embedder_runtime', 'str', 'auto', "how the re-ID CNN runs; auto = onnxruntime when ~runtime is "
          "onnxruntime*, else torch", choices=EMBEDDER_RUNTIMES),
    Param('diagnostics_period', 'float', 1.0, 'time between /diagnostics messages', 's', low=0.0, low_open=True),
    Param('max_image_pixels', 'int', 4096 * 4096, 'most pixels of a colour or depth image; larger frames are dropped',
          low=1),
])
PARAM_KEYS = DETECTOR_PARAMS.names


@dataclass
class DetectorParams:
    """Everything the detector node reads from its private parameters (see DETECTOR_PARAMS)."""
    centernet: Dict[str, Any]          # keyword arguments of centernet.CenterNetConfig
    random_weights: bool               # ~weights: random (tests / benchmarks only)
    seed: int
    pipeline: PipelineConfig
    embedder: str
    embedder_weights: str
    embedder_runtime: str              # torch | onnxruntime (auto resolved)
    batch_timeout: float
    batch_early_close: bool
    up_frame: str
    tf_timeout: float
    diagnostics_period: float
    ground_frame: str
    max_image_pixels: int              # width x height of a colour or depth image, at most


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
    """Validate the node's private parameters (a plain dict, keys without '~'; absent keys take their
    DETECTOR_PARAMS default). Relative ``weights`` / ``embedder_weights`` are resolved against `base`
    (default: the package folder)."""
    base = base or package_dir()
    params = dict(params)
    if isinstance(params.get('labels'), str):   # one name given as a string
        params['labels'] = [params['labels']] if params['labels'] else []
    weights = params.get('weights', '')
    if not isinstance(weights, str) or not weights:
        raise ConfigError("~weights: not set. Give the checkpoint path (official CenterNet model zoo files, e.g. "
                          "ctdet_coco_resdcn18.pth), or 'random' for tests/benchmarks only")
    v = DETECTOR_PARAMS.read(params, ConfigError)
    for key in ('weights', 'embedder_weights'):
        v[key] = resolve_weights_path(v[key], base)
    random_weights = v['weights'] == 'random'
    if v['fp16'] and not v['device'].startswith('cuda'):
        raise ConfigError('~fp16: true needs ~device cuda (half precision is for GPUs)')
    centernet = dict(model=v['model'], task=v['task'], weights=None if random_weights else v['weights'],
                     input_size=v['input_size'], score_threshold=v['score_threshold'],
                     labels=list(v['labels']) or None, max_detections=v['max_detections'], device=v['device'],
                     num_threads=v['num_threads'] or None, runtime=v['runtime'], channels_last=v['channels_last'],
                     fp16=v['fp16'], flip_test=v['flip_test'])
    lift = LiftConfig(window_fraction=v['depth_window'], window_min=v['depth_window_min'],
                      window_max=v['depth_window_max'], keypoint_window=v['keypoint_window'],
                      min_depth=v['min_depth'], max_depth=v['max_depth'], noise_a=v['depth_noise_a'],
                      noise_b=v['depth_noise_b'], pixel_sigma=v['pixel_sigma'])
    try:
        lift.validate()
    except LiftError as e:
        raise ConfigError(f'~{e}') from e
    if v['embedder'] in ('cnn', 'fused') and not v['embedder_weights']:
        raise ConfigError(f"~embedder_weights: required with ~embedder: {v['embedder']} (a weights file of the "
                          f"appearance CNN, e.g. models/reid_mot.pt); use ~embedder: histogram without weights")
    if v['runtime'].startswith('onnxruntime') and v['device'] != 'cpu':
        raise ConfigError(f"~runtime: {v['runtime']} runs on the CPU here (onnxruntime's CPU provider); use "
                          f"torchscript with ~device {v['device']} (robot.launch and detector.launch do for "
                          f"device:=cuda)")
    embedder_runtime = v['embedder_runtime']
    if embedder_runtime == 'auto':   # an onnxruntime detector is on the CPU (refused above otherwise)
        embedder_runtime = 'onnxruntime' if v['runtime'].startswith('onnxruntime') else 'torch'
    elif embedder_runtime == 'onnxruntime' and v['device'] != 'cpu':
        raise ConfigError(f"~embedder_runtime: onnxruntime runs on the CPU here (its CPU provider); use torch "
                          f"with ~device {v['device']}")
    ground = GroundPlaneConfig(body_height=v['ground_body_height'], height_sigma=v['ground_height_sigma'],
                               pixel_sigma=v['ground_pixel_sigma'], pixel_sigma_rel=v['ground_pixel_sigma_rel'],
                               max_range=v['ground_max_range'])
    pipeline = PipelineConfig(lift=lift, torso=TorsoConfig(keypoint_score_threshold=v['keypoint_score_threshold']),
                              crop_size=(v['crop_size'][0], v['crop_size'][1]),
                              drop_without_depth=v['drop_without_depth'], lift_mode=v['lift_mode'], ground=ground)
    return DetectorParams(
        centernet=centernet, random_weights=random_weights, seed=v['seed'], pipeline=pipeline,
        embedder=v['embedder'], embedder_weights=v['embedder_weights'],
        embedder_runtime=embedder_runtime, batch_timeout=v['batch_timeout'],
        batch_early_close=v['batch_early_close'], up_frame=v['up_frame'], tf_timeout=v['tf_timeout'],
        diagnostics_period=v['diagnostics_period'], ground_frame=v['ground_frame'],
        max_image_pixels=v['max_image_pixels'])
