"""Appearance embeddings of object crops (ROS-free, pluggable).

Every embedder follows the ``Embedder`` protocol: ``embed(crops) -> (N, D) float32`` with unit L2 rows, so the
tracker's cosine distance is ``1 - dot``. Crops are RGB uint8 H x W x 3 arrays (any size; see crops.py).

- ``HistogramEmbedder`` (no weights): joint HSV histograms of the crop's upper and lower halves (for a person:
  upper body and legs). Each half's histogram is L1-normalised and square-rooted, the two are concatenated and
  divided by sqrt(2): the dot product of two embeddings is then the mean Bhattacharyya coefficient of the halves.
- ``CnnEmbedder``: a small siamese CNN in DeepSORT's style (128 x 64 RGB crop -> 128-d unit vector), loaded
  from a torch weights file written by ``train_reid``. Two architectures (the file names its own, ``arch``):
  ``mobilenetv2`` (default of ``train_reid``, ``models/reid_mot.pt``): the ImageNet-initialised MobileNetV2
  features up to the 320-channel stride-32 stage, average-pooled over an upper and a lower half (the
  histogram's body/legs split, learnt), a 128-d fully connected layer and batch-norm; ``deepsort``: the layout
  of nwojke/deep_sort's mars-small128 network (two 3x3 convolutions, max-pool, six residual blocks
  32-32-64-64-128-128, a 128-d fully connected layer and batch-norm). Both end L2-normalised.

- ``FusedEmbedder``: both, each part scaled so that the dot product of two fused embeddings is the weighted mean
  of the two dot products (``histogram_weight`` on the histogram's): the cosine distance is the weighted mean
  of the two distances. Colour and the learnt features fail in different scenes (similar clothes; a network
  trained on other people), so the mean is less often fooled than either.

``make_embedder(name, weights)`` builds one from the node parameters ('histogram' | 'cnn' | 'fused' | 'none').
"""
import os
from typing import List, Optional, Protocol, Sequence, Tuple

import cv2
import numpy as np


class Embedder(Protocol):
    dim: int

    def embed(self, crops: List[np.ndarray]) -> np.ndarray:
        """(N, dim) float32, unit L2 norm per row; N = len(crops) (0 rows for no crops)."""
        ...


def _check_crop(i: int, c: np.ndarray) -> None:
    if c is None or c.ndim != 3 or c.shape[2] != 3 or c.shape[0] < 2 or c.shape[1] < 1 or c.dtype != np.uint8:
        shape = None if c is None else (c.shape, c.dtype)
        raise ValueError(f'crop {i}: expected an RGB uint8 image of at least 2 x 1 pixels, got {shape}')


class HistogramEmbedder:
    """Weight-free fallback: normalised HSV histograms of the upper and lower crop halves."""

    def __init__(self, bins: Tuple[int, int, int] = (8, 4, 4)):
        if len(bins) != 3 or min(bins) < 1:
            raise ValueError(f'histogram bins must be 3 positive integers (H, S, V), got {bins!r}')
        self.bins = tuple(int(b) for b in bins)
        self.dim = 2 * self.bins[0] * self.bins[1] * self.bins[2]

    def _half(self, hsv: np.ndarray) -> np.ndarray:
        # OpenCV 8-bit HSV: H in [0, 180), S and V in [0, 256).
        hist = cv2.calcHist([hsv], [0, 1, 2], None, list(self.bins), [0, 180, 0, 256, 0, 256]).reshape(-1)
        total = float(hist.sum())
        return np.sqrt(hist / total) if total > 0 else np.full(hist.size, 1.0 / np.sqrt(hist.size))

    def embed(self, crops: List[np.ndarray]) -> np.ndarray:
        out = np.zeros((len(crops), self.dim), np.float32)
        for i, c in enumerate(crops):
            _check_crop(i, c)
            hsv = cv2.cvtColor(np.ascontiguousarray(c), cv2.COLOR_RGB2HSV)
            mid = hsv.shape[0] // 2
            v = np.concatenate([self._half(hsv[:mid]), self._half(hsv[mid:])]) / np.sqrt(2.0)
            out[i] = v / np.linalg.norm(v)
        return out


# -- CNN -------------------------------------------------------------------------------------------------
CNN_INPUT_SIZE = (64, 128)   # (width, height), as DeepSORT
CNN_MEAN = (0.485, 0.456, 0.406)   # RGB, [0, 1] scale (ImageNet statistics)
CNN_STD = (0.229, 0.224, 0.225)
CNN_DIM = 128


CNN_ARCHS = ('mobilenetv2', 'deepsort')
CNN_RUNTIMES = ('torch', 'onnxruntime')
# torchvision mobilenet_v2().features[:MOBILENET_STAGES]: through the 320-channel stride-32 block (the
# 1280-channel 1x1 expansion of the classifier is left out: 410 k parameters that only ImageNet needs).
MOBILENET_STAGES = 18
MOBILENET_CHANNELS = 320


def _build_cnn(arch: str = 'deepsort'):
    import torch
    from torch import nn

    if arch not in CNN_ARCHS:
        raise ValueError(f"re-ID CNN architecture {arch!r} unknown, allowed: {', '.join(CNN_ARCHS)}")
    if arch == 'mobilenetv2':
        from torchvision.models import mobilenet_v2

        class MobileNetReid(nn.Module):
            """128 x 64 RGB crop -> 128-d unit vector; `features` has torchvision's key layout."""

            def __init__(self):
                super().__init__()
                self.features = mobilenet_v2(weights=None).features[:MOBILENET_STAGES]
                self.fc = nn.Linear(2 * MOBILENET_CHANNELS, CNN_DIM)
                self.bn = nn.BatchNorm1d(CNN_DIM)

            def forward(self, x):
                x = nn.functional.adaptive_avg_pool2d(self.features(x), (2, 1))   # upper, lower half
                x = self.bn(self.fc(torch.flatten(x, 1)))
                return nn.functional.normalize(x, dim=1)

        return MobileNetReid()

    class Residual(nn.Module):
        def __init__(self, cin: int, cout: int, downsample: bool):
            super().__init__()
            stride = 2 if downsample else 1
            self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
            self.bn1 = nn.BatchNorm2d(cout)
            self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
            self.bn2 = nn.BatchNorm2d(cout)
            self.project = (nn.Conv2d(cin, cout, 1, stride, bias=False)
                            if downsample or cin != cout else None)

        def forward(self, x):
            y = nn.functional.elu(self.bn1(self.conv1(x)))
            y = self.bn2(self.conv2(y))
            return nn.functional.elu(y + (x if self.project is None else self.project(x)))

    class DeepSortNet(nn.Module):
        """128 x 64 RGB crop -> 128-d unit vector."""

        def __init__(self):
            super().__init__()
            self.stem = nn.Sequential(
                nn.Conv2d(3, 32, 3, 1, 1, bias=False), nn.BatchNorm2d(32), nn.ELU(),
                nn.Conv2d(32, 32, 3, 1, 1, bias=False), nn.BatchNorm2d(32), nn.ELU(),
                nn.MaxPool2d(3, 2, 1))
            self.blocks = nn.Sequential(
                Residual(32, 32, False), Residual(32, 32, False),
                Residual(32, 64, True), Residual(64, 64, False),
                Residual(64, 128, True), Residual(128, 128, False))
            self.fc = nn.Linear(128 * 16 * 8, CNN_DIM)
            self.bn = nn.BatchNorm1d(CNN_DIM)

        def forward(self, x):
            x = self.blocks(self.stem(x))
            x = self.bn(self.fc(torch.flatten(x, 1)))
            return nn.functional.normalize(x, dim=1)

    return DeepSortNet()


def build_cnn_model(arch: str = 'deepsort'):
    """The (untrained) CnnEmbedder network of `arch` (CNN_ARCHS), e.g. to train it or to write a weights file."""
    return _build_cnn(arch)


def weights_arch(state) -> str:
    """The architecture a loaded weights file names (files without one are the original 'deepsort' layout)."""
    if isinstance(state, dict):
        arch = state.get('arch') or (state.get('meta') or {}).get('arch')
        if arch:
            return str(arch)
    return 'deepsort'


class CnnEmbedder:
    """DeepSORT-style siamese CNN. weights: a torch file holding the state_dict or {'state_dict', 'arch', ...}.

    flip_average: embed each crop and its mirror image and average the two (then re-normalise): a person
    seen walking left or right gets one embedding; twice the forward cost. None: what the weights file's
    meta['flip_average'] says (False when absent).

    runtime: 'torch' or 'onnxruntime' (the loaded network exported to ONNX, cached as the detector's is, and run
    by onnxruntime's CPU provider with ``threads`` threads, 0 = its default; the same embeddings within
    rounding). Where onnxruntime is missing or cannot run it, the network runs in torch and ``runtime_note``
    says why; ``runtime`` is what actually runs."""

    def __init__(self, weights: str, device: str = 'cpu', batch_size: int = 32,
                 flip_average: Optional[bool] = None, runtime: str = 'torch', threads: int = 0,
                 onnx_cache: Optional[str] = None):
        import torch
        if not weights or not os.path.isfile(weights):
            raise FileNotFoundError(
                f"CNN embedder weights file not found: '{weights}'. The package ships models/reid_mot.pt "
                f"(train your own with `rosrun map_tracking train_reid`); or use ~embedder: histogram "
                f"(no weights needed).")
        self.device = torch.device(device)
        state = torch.load(weights, map_location='cpu')
        self.arch = weights_arch(state)
        meta = state.get('meta') if isinstance(state, dict) else None
        self.flip_average = bool((meta or {}).get('flip_average', False)) if flip_average is None \
            else bool(flip_average)
        try:
            self.model = _build_cnn(self.arch)
        except ValueError as e:
            raise ValueError(f"CNN embedder weights '{weights}': {e}") from e
        if isinstance(state, dict) and 'state_dict' in state:
            state = state['state_dict']
        state = {k[7:] if k.startswith('module.') else k: v for k, v in state.items()}
        try:
            self.model.load_state_dict(state, strict=True)
        except RuntimeError as e:
            raise ValueError(f"CNN embedder weights '{weights}' do not fit the {self.arch} network: {e}") from e
        self.model.to(self.device).float().eval()
        if runtime not in CNN_RUNTIMES:
            raise ValueError(f"CNN embedder runtime {runtime!r}: allowed {', '.join(CNN_RUNTIMES)}")
        self.runtime, self.runtime_note, self.onnx_path = 'torch', '', None
        self._ort = None
        if runtime == 'onnxruntime':
            self._setup_onnxruntime(int(threads), onnx_cache, device)
        self.dim = CNN_DIM
        self.batch_size = int(batch_size)
        self._mean = np.array(CNN_MEAN, np.float32)
        self._std = np.array(CNN_STD, np.float32)

    def _setup_onnxruntime(self, threads: int, onnx_cache: Optional[str], device: str) -> None:
        if device != 'cpu':
            self.runtime_note = f're-ID CNN: onnxruntime runs on the CPU here, not {device}; running it in torch'
            return
        from . import onnx_backend as ob
        try:
            w, h = CNN_INPUT_SIZE
            self.onnx_path, _ = ob.cached_embedder_export(self.model, self.arch, h, w, onnx_cache)
            self._ort = ob.OrtForward(self.onnx_path, threads, ['embedding'])
            self.runtime = 'onnxruntime'
        except ob.OrtUnavailable as e:
            self.runtime_note = f're-ID CNN: {e}; running it in torch instead'

    def _batch(self, crops: Sequence[np.ndarray]) -> np.ndarray:
        """Normalised NCHW float32 array of the crops at the network's input size."""
        w, h = CNN_INPUT_SIZE
        batch = np.stack([cv2.resize(np.ascontiguousarray(c), (w, h), interpolation=cv2.INTER_LINEAR)
                          for c in crops]).astype(np.float32) / 255.0
        batch = (batch - self._mean) / self._std
        return np.ascontiguousarray(batch.transpose(0, 3, 1, 2))

    def _forward(self, x: np.ndarray) -> np.ndarray:
        if self._ort is not None:
            return self._ort.forward(x)['embedding']
        import torch
        with torch.no_grad():
            return self.model(torch.from_numpy(x).to(self.device)).cpu().numpy()

    def embed(self, crops: List[np.ndarray]) -> np.ndarray:
        for i, c in enumerate(crops):
            _check_crop(i, c)
        out = np.zeros((len(crops), self.dim), np.float32)
        for start in range(0, len(crops), self.batch_size):
            part = crops[start:start + self.batch_size]
            x = self._batch(part)
            if self.flip_average:   # one forward pass over the crops and their mirror images
                both = self._forward(np.concatenate([x, x[:, :, :, ::-1]]))
                e = both[:len(part)] + both[len(part):]
                e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
            else:
                e = self._forward(x)
            out[start:start + len(part)] = e
        return out


class FusedEmbedder:
    """Histogram and CNN embeddings side by side: [sqrt(w) h, sqrt(1 - w) c] with w = histogram_weight, so that
    fused(a) . fused(b) = w h_a.h_b + (1 - w) c_a.c_b (unit rows, since h and c are unit rows)."""

    def __init__(self, histogram: HistogramEmbedder, cnn: CnnEmbedder, histogram_weight: float = 0.5):
        if not 0.0 <= histogram_weight <= 1.0:
            raise ValueError(f'histogram_weight must be in [0, 1], got {histogram_weight!r}')
        self.histogram, self.cnn = histogram, cnn
        self.histogram_weight = float(histogram_weight)
        self.dim = histogram.dim + cnn.dim

    def embed(self, crops: List[np.ndarray]) -> np.ndarray:
        w = self.histogram_weight
        return np.concatenate([np.sqrt(w) * self.histogram.embed(crops),
                               np.sqrt(1.0 - w) * self.cnn.embed(crops)], axis=1).astype(np.float32)


EMBEDDERS = ('histogram', 'cnn', 'fused', 'none')


def make_embedder(name: str, weights: Optional[str] = None, device: str = 'cpu', runtime: str = 'torch',
                  threads: int = 0) -> Optional[Embedder]:
    """runtime, threads: the re-ID CNN's (CnnEmbedder), for cnn and fused."""
    if name == 'histogram':
        return HistogramEmbedder()
    if name == 'cnn':
        return CnnEmbedder(weights or '', device=device, runtime=runtime, threads=threads)
    if name == 'fused':
        return FusedEmbedder(HistogramEmbedder(), CnnEmbedder(weights or '', device=device, runtime=runtime,
                                                               threads=threads))
    if name == 'none':
        return None
    raise ValueError(f"~embedder: got {name!r}, allowed: {', '.join(EMBEDDERS)}")
