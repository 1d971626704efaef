"""CenterNet detector core: configuration, one batched forward pass, decoded detections (no rospy).

``CenterNetDetector(config).detect(images)`` runs ``preprocess -> infer -> postprocess`` on a list of
RGB uint8 frames of any sizes as ONE forward pass and returns, per frame, the detections in original
pixels. The model is built and loaded once, in eval mode, and run under ``torch.no_grad()``.

The forward pass runs in torch (``runtime`` eager or torchscript) or in onnxruntime (``onnxruntime``: the
loaded model exported to ONNX, cached; ``onnxruntime_int8``: a statically quantised network made by
``quantize_detector`` from the same weights). Where onnxruntime cannot run the model (not installed, an op
it lacks, no int8 file for these weights) the detector falls back -- to torchscript, or from int8 to fp32
-- and says why in ``runtime_note``; ``runtime`` is then what actually runs.
"""
import functools
import os
import time
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch

from . import checkpoint as ckpt
from .decode import ctdet_decode, multi_pose_decode
from .labels import COCO_CLASSES, COCO_KEYPOINT_FLIP_PAIRS
from .models.registry import ARCHS, DOWN_RATIO, TASKS, build_model, official_weights
from .preprocess import preprocess, transform_preds


@dataclass
class Detection2D:
    box: Tuple[float, float, float, float]   # x1, y1, x2, y2 in original colour pixels
    score: float
    class_id: int                            # model class index (COCO 0-based for official models)
    label: str                               # e.g. 'person'
    keypoints: Optional[np.ndarray] = None   # (17, 3) float32: u, v, score in original pixels (multi_pose)


@dataclass
class CenterNetConfig:
    model: str = 'resdcn18'          # resdcn18 | dla34 | mobilenetv2
    task: str = 'ctdet'              # ctdet | multi_pose
    weights: Optional[str] = None    # checkpoint path; None = random init (tests/benchmarks only)
    input_size: int = 512            # network input (square, multiple of 32), affine-resized keeping aspect
    score_threshold: float = 0.3
    labels: Optional[Sequence[str]] = None   # class names to keep; None = all
    max_detections: int = 100        # top-K
    device: str = 'cpu'
    num_classes: Optional[int] = None  # None: the weights file's heatmap head, else 80 ctdet (COCO) / 1 multi_pose
    # torch intra-op threads for CPU inference (process-wide: torch.set_num_threads). None = all cores
    # (os.cpu_count()); Debian's torch otherwise starts with 1. 0 = leave torch's setting alone.
    num_threads: Optional[int] = None
    dcn_backend: str = 'auto'        # auto | torchvision | torch (pure-torch DCNv2 sampling)
    # How the forward pass runs (bench_detector --runtime/--channels-last/--fp16 measure each):
    # eager | torchscript (torch.jit.trace + freeze, one trace per batch shape) | onnxruntime (fp32, exported
    # at start-up into onnx_cache) | onnxruntime_int8 (the int8 network int8_model); onnxruntime: CPU only.
    runtime: str = 'eager'
    channels_last: bool = False      # NHWC memory format for the convolutions (torch runtimes)
    fp16: bool = False               # half precision; CUDA only
    onnx_cache: Optional[str] = None   # folder of the exported networks; None = onnx_backend.cache_dir()
    # int8 network (quantize_detector's output); None = int8_model_path(weights, input_size) beside the weights
    int8_model: Optional[str] = None
    # Flip test (the official CenterNet --flip_test): each frame and its mirror image in one forward pass, their
    # heatmaps (as probabilities) and sizes averaged, the offsets the frame's own; for multi_pose the keypoints'
    # displacements and heatmaps too, left and right swapped. About twice the inference.
    flip_test: bool = False


RUNTIMES = ('eager', 'torchscript', 'onnxruntime', 'onnxruntime_int8')
ORT_RUNTIMES = ('onnxruntime', 'onnxruntime_int8')


def int8_model_path(weights: Optional[str], input_size: int) -> Optional[str]:
    """Where quantize_detector writes, and the detector looks for, the int8 network of `weights`:
    models/x.pth -> models/x.int8_<input_size>.onnx."""
    if not weights:
        return None
    return f'{os.path.splitext(weights)[0]}.int8_{int(input_size)}.onnx'


class ConfigError(ValueError):
    """A CenterNetConfig value is not usable; the message names the field, the value and what is allowed."""


def class_names(task: str, num_classes: int) -> Tuple[str, ...]:
    if task == 'ctdet' and num_classes == len(COCO_CLASSES):
        return COCO_CLASSES
    if task == 'multi_pose' and num_classes == 1:
        return ('person',)
    return tuple(f'class_{i}' for i in range(num_classes))


def validate_config(config: CenterNetConfig) -> None:
    if config.model not in ARCHS:
        raise ConfigError(f'model {config.model!r}: expected one of {tuple(ARCHS)}')
    if config.task not in TASKS:
        raise ConfigError(f'task {config.task!r}: expected one of {TASKS}')
    if not isinstance(config.input_size, int) or config.input_size < 32 or config.input_size % 32:
        raise ConfigError(f'input_size {config.input_size!r}: expected a positive multiple of 32')
    if not 0.0 <= float(config.score_threshold) <= 1.0:
        raise ConfigError(f'score_threshold {config.score_threshold!r}: expected a value in [0, 1]')
    if not isinstance(config.max_detections, int) or config.max_detections < 1:
        raise ConfigError(f'max_detections {config.max_detections!r}: expected an integer >= 1')
    if config.num_classes is not None and (not isinstance(config.num_classes, int) or config.num_classes < 1):
        raise ConfigError(f'num_classes {config.num_classes!r}: expected None or an integer >= 1')
    if config.num_threads is not None and (not isinstance(config.num_threads, int) or config.num_threads < 0):
        raise ConfigError(f'num_threads {config.num_threads!r}: expected None, 0 or a positive integer')
    if not (config.device == 'cpu' or config.device.startswith('cuda')):
        raise ConfigError(f'device {config.device!r}: expected cpu, cuda or cuda:N')
    if config.runtime not in RUNTIMES:
        raise ConfigError(f'runtime {config.runtime!r}: expected one of {RUNTIMES}')
    if config.runtime in ORT_RUNTIMES and config.device != 'cpu':
        raise ConfigError(f'runtime {config.runtime}: onnxruntime runs on the CPU here (its CPU provider); use '
                          f'torchscript on {config.device}')
    if config.fp16 and not config.device.startswith('cuda'):
        raise ConfigError('fp16: half precision is for CUDA devices only (CPU half convolutions are slow or '
                          'missing); set device cuda or fp16 false')
    if config.device.startswith('cuda') and not torch.cuda.is_available():
        raise ConfigError(f'device {config.device!r}: CUDA is not available to this torch ({torch.__version__})')


def missing_weights_message(config: CenterNetConfig) -> str:
    off = official_weights(config.model, config.task)
    where = (f'download the official {off.file} from {off.url}' if off is not None else
             f'there is no official {config.model}/{config.task} checkpoint: train one (e.g. the mobilenetv2 '
             f'training of issue 6) or pick one of the official configurations')
    return f'CenterNet weights file {config.weights!r} not found ({config.model}/{config.task}): {where}'


@functools.lru_cache(maxsize=None)
def _swapped_channels(channels: int, per_joint: int, device: str) -> torch.Tensor:
    order = list(range(channels // per_joint))
    for a, b in COCO_KEYPOINT_FLIP_PAIRS:
        order[a], order[b] = order[b], order[a]
    return torch.tensor([per_joint * j + c for j in order for c in range(per_joint)], device=device)


def _swap_joints(x: torch.Tensor, per_joint: int) -> torch.Tensor:
    """Channels of 17 joints (per_joint channels each) with every left/right pair swapped (a new tensor)."""
    return x.index_select(1, _swapped_channels(x.shape[1], per_joint, str(x.device)))


def flip_merge(out: Dict[str, torch.Tensor], n: int) -> Dict[str, torch.Tensor]:
    """Head outputs of 2n frames (n frames, then their mirror images) -> those of the n frames, as the official
    flip test merges them: heatmap probabilities and sizes averaged with the mirror's (mirrored back), the
    offsets the frame's own (a mirrored offset is not the frame's). Keypoints (multi_pose): the mirror's joint
    displacements with x negated and its joint heatmaps, each with left and right swapped, averaged in too.
    Heatmaps are returned as logits again."""
    def mean_probability(key, mirror):
        p = out[key][:n].sigmoid().add_(mirror.sigmoid()).mul_(0.5)
        return torch.logit(p, eps=1e-6)
    merged = {'hm': mean_probability('hm', out['hm'][n:].flip(3)),
              'wh': 0.5 * (out['wh'][:n] + out['wh'][n:].flip(3))}
    if 'hps' in out:
        hps = _swap_joints(out['hps'][n:].flip(3), 2)
        hps[:, 0::2] *= -1.0
        merged['hps'] = 0.5 * (out['hps'][:n] + hps)
    if 'hm_hp' in out:
        merged['hm_hp'] = mean_probability('hm_hp', _swap_joints(out['hm_hp'][n:].flip(3), 1))
    for key, value in out.items():
        if key not in merged:
            merged[key] = value[:n]
    return merged


class CenterNetDetector:
    def __init__(self, config: CenterNetConfig):
        validate_config(config)
        self.config = config
        file_classes, file_names = None, None
        if config.weights is not None and config.num_classes is None and os.path.isfile(config.weights):
            file_classes, file_names = ckpt.checkpoint_classes(config.weights, config.task)
        self.num_classes = config.num_classes or file_classes or (80 if config.task == 'ctdet' else 1)
        self.class_names = tuple(file_names) if file_names else class_names(config.task, self.num_classes)
        self.keep_classes: Optional[torch.Tensor] = None
        if config.labels is not None:
            labels = [config.labels] if isinstance(config.labels, str) else list(config.labels)
            unknown = [l for l in labels if l not in self.class_names]
            if unknown or not labels:
                raise ConfigError(f'labels {labels!r}: unknown {unknown} '
                                  f'(model classes: {", ".join(self.class_names)})')
            self.keep_classes = torch.tensor(sorted({self.class_names.index(l) for l in labels}), dtype=torch.long)
        if config.device == 'cpu' and config.num_threads != 0:
            torch.set_num_threads(config.num_threads or os.cpu_count() or 1)
        self.device = torch.device(config.device)
        self.model = build_model(config.model, config.task, self.num_classes, dcn_backend=config.dcn_backend)
        self.load_report: Optional[ckpt.LoadReport] = None
        if config.weights is not None:
            if not os.path.isfile(config.weights):
                raise FileNotFoundError(missing_weights_message(config))
            self.load_report = ckpt.load_checkpoint(self.model, config.weights)
        self.model.to(self.device).eval()
        # What runs the forward pass: config.runtime, or what it fell back to (runtime_note says why).
        self.runtime = config.runtime
        self.runtime_note = ''
        self.onnx_path: Optional[str] = None
        self.onnx_cached = False
        self._ort = None
        if config.runtime in ORT_RUNTIMES:
            self._setup_onnxruntime()   # before channels_last: the export wants the plain NCHW model
        if config.fp16:
            self.model.half()
        if config.channels_last and self._ort is None:
            self.model.to(memory_format=torch.channels_last)
        self._traced: Dict[Tuple[int, ...], torch.nn.Module] = {}
        if self.keep_classes is not None:
            self.keep_classes = self.keep_classes.to(self.device)
        self.last_timing: Dict[str, float] = {'preprocess': 0.0, 'inference': 0.0, 'postprocess': 0.0}

    def _setup_onnxruntime(self) -> None:
        from . import onnx_backend as ob
        cfg = self.config
        threads = 0 if cfg.num_threads == 0 else (cfg.num_threads or os.cpu_count() or 1)
        heads = list(self.model.heads)
        notes = []
        try:
            ob.import_onnxruntime()
            digest = ob.weights_digest(self.model)
            if cfg.runtime == 'onnxruntime_int8':
                path = cfg.int8_model or int8_model_path(cfg.weights, cfg.input_size)
                try:
                    self._ort = self._int8_session(path, digest, threads, heads)
                    self.onnx_path = path
                    return
                except ob.OrtUnavailable as e:
                    notes.append(f'{e}; running the fp32 network in onnxruntime instead')
                    self.runtime = 'onnxruntime'
            self.onnx_path, self.onnx_cached = ob.cached_export(
                self.model, cfg.model, cfg.task, self.num_classes, cfg.input_size, cfg.onnx_cache, digest)
            self._ort = ob.OrtForward(self.onnx_path, threads, heads)
        except ob.OrtUnavailable as e:
            notes.append(f'runtime {cfg.runtime}: {e}; running the model in torch (torchscript) instead')
            self.runtime = 'torchscript'
            self._ort = None
        self.runtime_note = '; '.join(notes)

    def _int8_session(self, path: Optional[str], digest: str, threads: int, heads):
        from . import onnx_backend as ob
        if not path or not os.path.isfile(path):
            raise ob.OrtUnavailable(f'no int8 network {path!r} for these weights (make it with quantize_detector)')
        session = ob.OrtForward(path, threads, heads)
        made_from = session.metadata.get('weights_sha256')
        size = session.metadata.get('input_size')
        if made_from != digest or size != str(self.config.input_size):
            raise ob.OrtUnavailable(
                f'int8 network {path} was made from other weights or another input size (weights sha256 '
                f'{str(made_from)[:12]}..., input {size}; these weights {digest[:12]}..., input '
                f'{self.config.input_size}): run quantize_detector again')
        return session

    @property
    def output_size(self) -> int:
        return self.config.input_size // DOWN_RATIO

    def _sync(self) -> None:
        if self.device.type == 'cuda':   # timing only: CUDA ops are asynchronous
            torch.cuda.synchronize(self.device)

    def _input(self, batch: torch.Tensor) -> torch.Tensor:
        x = batch.to(self.device)
        if self.config.fp16:
            x = x.half()
        if self.config.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        return x

    def _scripted(self, x: torch.Tensor) -> torch.nn.Module:
        """A frozen trace of the model for this input shape (traces may bake in shapes, so one per shape)."""
        key = tuple(x.shape)
        if key not in self._traced:
            import warnings
            with warnings.catch_warnings():   # shape checks become constants: intended, one trace per shape
                warnings.simplefilter('ignore', torch.jit.TracerWarning)
                traced = torch.jit.trace(self.model, x, strict=False, check_trace=False)
            self._traced[key] = torch.jit.freeze(traced)
        return self._traced[key]

    def forward(self, batch: torch.Tensor) -> Dict[str, torch.Tensor]:
        """Raw head outputs (logits, float32) for a normalised NCHW batch; with flip_test, those of the
        frames and their mirror images merged (flip_merge)."""
        if not self.config.flip_test:
            return self._forward(batch)
        with torch.no_grad():
            return flip_merge(self._forward(torch.cat([batch, batch.flip(3)], 0)), batch.shape[0])

    def _forward(self, batch: torch.Tensor) -> Dict[str, torch.Tensor]:
        if self._ort is not None:
            out = self._ort.forward(batch.detach().cpu().numpy())
            return {k: torch.from_numpy(v) for k, v in out.items()}
        with torch.no_grad():
            x = self._input(batch)
            out = self._scripted(x)(x) if self.runtime == 'torchscript' else self.model(x)
            return {k: v.float() for k, v in out.items()} if self.config.fp16 else out

    def detect(self, images: Sequence[np.ndarray]) -> List[List[Detection2D]]:
        t0 = time.perf_counter()
        images = list(images)
        if not images:
            self.last_timing = {'preprocess': 0.0, 'inference': 0.0, 'postprocess': 0.0}
            return []
        batch, metas = preprocess(images, self.config.input_size)
        x = torch.from_numpy(batch).to(self.device)
        self._sync()
        t1 = time.perf_counter()
        out = self.forward(x)
        self._sync()
        t2 = time.perf_counter()
        results = self.postprocess(out, metas)
        t3 = time.perf_counter()
        self.last_timing = {'preprocess': t1 - t0, 'inference': t2 - t1, 'postprocess': t3 - t2}
        return results

    def postprocess(self, out: Dict[str, torch.Tensor], metas) -> List[List[Detection2D]]:
        with torch.no_grad():
            hm = out['hm'].sigmoid()
            if self.keep_classes is not None:
                # Restrict the top-K to the kept classes (identical to the official top-K when all are kept).
                hm = hm.index_select(1, self.keep_classes)
            k = self.config.max_detections
            kps = kp_scores = None
            if self.config.task == 'multi_pose':
                boxes, scores, clses, kps, kp_scores = multi_pose_decode(
                    hm, out['wh'], out['hps'], out.get('reg'), out['hm_hp'].sigmoid(), out.get('hp_offset'), k=k)
            else:
                boxes, scores, clses = ctdet_decode(hm, out['wh'], out.get('reg'), k=k)
            if self.keep_classes is not None:
                clses = self.keep_classes[clses]
            boxes, scores, clses = boxes.cpu().numpy(), scores.cpu().numpy(), clses.cpu().numpy()
            if kps is not None:
                kps, kp_scores = kps.cpu().numpy(), kp_scores.cpu().numpy()
        out_size = self.output_size
        results: List[List[Detection2D]] = []
        for i, meta in enumerate(metas):
            keep = np.nonzero(scores[i] >= self.config.score_threshold)[0]
            b = transform_preds(boxes[i, keep].reshape(-1, 2, 2), meta, out_size, out_size).reshape(-1, 4)
            kp = None
            if kps is not None:
                kp = transform_preds(kps[i, keep], meta, out_size, out_size)
            dets = []
            for n, idx in enumerate(keep):
                cls = int(clses[i, idx])
                keypoints = None
                if kp is not None:
                    keypoints = np.concatenate([kp[n], kp_scores[i, idx][:, None]], axis=1).astype(np.float32)
                dets.append(Detection2D(box=tuple(float(v) for v in b[n]), score=float(scores[i, idx]),
                                        class_id=cls, label=self.class_names[cls], keypoints=keypoints))
            results.append(dets)
        return results
