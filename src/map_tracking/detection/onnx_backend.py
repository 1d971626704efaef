"""ONNX Runtime back end of the CenterNet detector (no rospy): export, cache, sessions.

``OrtForward`` runs a CenterNet network in onnxruntime's CPU provider and returns the same head outputs
(logits) as the torch model, so the decoding is shared; the re-ID CNN of embedding.CnnEmbedder runs the same
way (``cached_embedder_export``). The network is exported from the *loaded* model
with ``torch.onnx.export`` (opset 13, dynamic batch, fixed square input) into a cache file whose name is a
hash of everything the file depends on: the weights (a digest of the loaded state dict), the architecture,
task, class count, input size, opset, the torch and onnxruntime versions and this module's export version.
A second start with the same weights loads the cached file (no export).

Deformable convolution (resdcn18, dla34): onnxruntime has a ``DeformConv`` kernel (ONNX opset 19). torch
1.13 exports at most opset 17, so the DCN layers are traced through torchvision's op, exported as a
placeholder node of a private domain, and the graph is then converted to opset 19 with the ``onnx``
package and the placeholders renamed to ``DeformConv``. Without torchvision, ``onnx`` or a runtime with
``DeformConv`` this raises ``OrtUnavailable`` naming the reason, and the detector runs the model in torch.

onnxruntime is not a Debian package: ``make build`` installs it (with ``onnx``) into the workspace's private
folder (tools/install_pydeps.sh); see docs/runtime.md.
"""
import contextlib
import hashlib
import json
import os
import tempfile
import warnings
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch

EXPORT_VERSION = 1          # bump when the exported graph changes for the same inputs (invalidates caches)
OPSET = 13                  # plain models
DCN_OPSET = 19              # ONNX's DeformConv
_DCN_DOMAIN = 'map_tracking_dcn'
INSTALL_HINT = ('install it with `make build` (tools/install_pydeps.sh: onnxruntime into the workspace\'s private '
                'folder, on PYTHONPATH after sourcing devel/setup.bash); see docs/runtime.md')


class OrtUnavailable(RuntimeError):
    """onnxruntime cannot run this model here; the message says why (the detector then runs torch)."""


def import_onnxruntime():
    """The onnxruntime module, or raise OrtUnavailable with the reason and how to install it."""
    try:
        import onnxruntime
    except ImportError as e:
        raise OrtUnavailable(f'onnxruntime is not importable ({e}): {INSTALL_HINT}') from None
    return onnxruntime


def cache_dir() -> str:
    """$MAP_TRACKING_CACHE/onnx, else $XDG_CACHE_HOME (default ~/.cache)/map_tracking/onnx."""
    root = os.environ.get('MAP_TRACKING_CACHE')
    if not root:
        root = os.path.join(os.environ.get('XDG_CACHE_HOME') or os.path.expanduser('~/.cache'), 'map_tracking')
    return os.path.join(root, 'onnx')


def weights_digest(model: torch.nn.Module) -> str:
    """sha256 of the model's state dict as loaded (names, dtypes, shapes, values): the same weights give the
    same digest whatever file layout or storage precision they came from."""
    h = hashlib.sha256()
    for name, t in model.state_dict().items():
        t = t.detach().cpu().contiguous()
        h.update(f'{name}|{t.dtype}|{tuple(t.shape)}|'.encode())
        h.update(t.numpy().tobytes() if t.dtype != torch.bfloat16 else t.float().numpy().tobytes())
    return h.hexdigest()


def has_dcn(model: torch.nn.Module) -> bool:
    from .models.dcn import DCN
    return any(isinstance(m, DCN) for m in model.modules())


class _Heads(torch.nn.Module):
    """The model with a tuple of head outputs in `names` order (ONNX outputs are positional)."""

    def __init__(self, model: torch.nn.Module, names: Sequence[str]):
        super().__init__()
        self.model = model
        self.names = tuple(names)

    def forward(self, x):
        out = self.model(x)
        return tuple(out[k] for k in self.names)


def _register_dcn_symbolic() -> None:
    """torchvision::deform_conv2d -> a placeholder node (private domain) carrying DeformConv's attributes."""
    from torch.onnx import register_custom_op_symbolic
    from torch.onnx import symbolic_helper as sh

    @sh.parse_args('v', 'v', 'v', 'v', 'v', 'i', 'i', 'i', 'i', 'i', 'i', 'i', 'i', 'b')
    def deform_conv2d(g, x, weight, offset, mask, bias, s_h, s_w, p_h, p_w, d_h, d_w, n_wg, n_og, use_mask):
        # kernel_shape is left out: DeformConv infers it from the weight.
        args = [x, weight, offset, bias] + ([mask] if use_mask else [])
        return g.op(f'{_DCN_DOMAIN}::DeformConv', *args, strides_i=[s_h, s_w], pads_i=[p_h, p_w, p_h, p_w],
                    dilations_i=[d_h, d_w], group_i=n_wg, offset_group_i=n_og)

    register_custom_op_symbolic('torchvision::deform_conv2d', deform_conv2d, OPSET)


def _dcn_to_opset19(path: str) -> None:
    """Convert the exported graph to opset 19 and make the placeholders ONNX DeformConv nodes (in place)."""
    try:
        import onnx
        from onnx import version_converter
    except ImportError as e:
        raise OrtUnavailable(f'the onnx package is not importable ({e}); it is needed to export deformable '
                             f'convolution for onnxruntime: {INSTALL_HINT}') from None
    model = onnx.load(path)
    model = version_converter.convert_version(model, DCN_OPSET)
    for node in model.graph.node:
        if node.domain == _DCN_DOMAIN:
            node.domain = ''
    keep = [o for o in model.opset_import if o.domain != _DCN_DOMAIN]
    del model.opset_import[:]
    model.opset_import.extend(keep)
    onnx.checker.check_model(model)
    onnx.save(model, path)


@contextlib.contextmanager
def _written_beside(path: str):
    """A temporary file in path's folder, renamed to path when the block succeeds and removed either way:
    a concurrent reader (two nodes starting at once) never sees half a file."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix='.onnx.tmp', dir=folder)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _cached(prefix: str, key: Dict[str, object], folder: Optional[str], export) -> Tuple[str, bool]:
    """(path of the cache file named by prefix and a hash of key, whether it was there); export(path) makes it
    when absent, with a .json beside it saying what it was made from (for a person looking at the cache)."""
    name = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]
    path = os.path.join(folder or cache_dir(), f'{prefix}_{name}.onnx')
    if os.path.isfile(path):
        return path, True
    export(path)
    with open(path + '.json', 'w') as f:
        json.dump(key, f, indent=1, sort_keys=True)
    return path, False


def export_onnx(model: torch.nn.Module, input_size: int, path: str) -> None:
    """Export `model` (eval mode, CPU, NCHW) for a dynamic batch of input_size x input_size images to `path`.

    Writes to a temporary file in the same folder first and renames it (_written_beside)."""
    names = list(model.heads)
    dcn = has_dcn(model)
    if dcn:
        from .models.dcn import DCN, torchvision_available
        if not torchvision_available():
            raise OrtUnavailable('exporting deformable convolution needs torchvision.ops.deform_conv2d '
                                 '(python3-torchvision), which is not importable')
        _register_dcn_symbolic()
        dcn_layers = [m for m in model.modules() if isinstance(m, DCN)]
        backends = [m.backend for m in dcn_layers]
    was_training = model.training
    try:
        if dcn:   # trace torchvision's op: it has the symbolic above (the pure-torch sampling would be inlined)
            for m in dcn_layers:
                m.backend = 'torchvision'
        wrapper = _Heads(model, names).eval()
        dynamic = {'input': {0: 'batch'}, **{n: {0: 'batch'} for n in names}}
        with _written_beside(path) as tmp, torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter('ignore')   # tracer warnings about shape checks turned constants: intended
            torch.onnx.export(wrapper, torch.zeros(1, 3, input_size, input_size), tmp, opset_version=OPSET,
                              input_names=['input'], output_names=names, dynamic_axes=dynamic,
                              do_constant_folding=True,
                              custom_opsets={_DCN_DOMAIN: 1} if dcn else None)
            if dcn:
                _dcn_to_opset19(tmp)
    finally:
        if dcn:
            for m, b in zip(dcn_layers, backends):
                m.backend = b
        model.train(was_training)


def cache_key(model: torch.nn.Module, arch: str, task: str, num_classes: int, input_size: int,
              ort_version: str, digest: Optional[str] = None) -> Dict[str, object]:
    return {'arch': arch, 'task': task, 'num_classes': int(num_classes), 'input_size': int(input_size),
            'weights_sha256': digest or weights_digest(model), 'opset': DCN_OPSET if has_dcn(model) else OPSET,
            'torch': torch.__version__, 'onnxruntime': ort_version, 'export_version': EXPORT_VERSION}


def cached_export(model: torch.nn.Module, arch: str, task: str, num_classes: int, input_size: int,
                  folder: Optional[str] = None, digest: Optional[str] = None) -> Tuple[str, bool]:
    """(path of the exported fp32 network, whether it came from the cache). Exports when absent."""
    ort = import_onnxruntime()
    key = cache_key(model, arch, task, num_classes, input_size, ort.__version__, digest)
    return _cached(f'centernet_{arch}_{task}_{input_size}', key, folder,
                   lambda path: export_onnx(model, input_size, path))


def export_embedder(model: torch.nn.Module, height: int, width: int, path: str) -> None:
    """Export a re-ID network (crops [N, 3, height, width] -> 'embedding' [N, D]) with a dynamic batch, written
    to a temporary file first and renamed (_written_beside)."""
    was_training = model.training
    try:
        model.eval()
        with _written_beside(path) as tmp, torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter('ignore')
            torch.onnx.export(model, torch.zeros(1, 3, height, width), tmp, opset_version=OPSET,
                              input_names=['input'], output_names=['embedding'],
                              dynamic_axes={'input': {0: 'batch'}, 'embedding': {0: 'batch'}},
                              do_constant_folding=True)
    finally:
        model.train(was_training)


def cached_embedder_export(model: torch.nn.Module, arch: str, height: int, width: int,
                           folder: Optional[str] = None) -> Tuple[str, bool]:
    """(path of the exported re-ID network, whether it came from the cache), keyed like cached_export."""
    ort = import_onnxruntime()
    key = {'kind': 'reid', 'arch': arch, 'input': [int(height), int(width)], 'weights_sha256': weights_digest(model),
           'opset': OPSET, 'torch': torch.__version__, 'onnxruntime': ort.__version__,
           'export_version': EXPORT_VERSION}
    return _cached(f'reid_{arch}_{height}x{width}', key, folder,
                   lambda path: export_embedder(model, height, width, path))


def session_options(ort, threads: int):
    so = ort.SessionOptions()
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.intra_op_num_threads = int(threads)   # 0: onnxruntime's default (one per physical core)
    so.inter_op_num_threads = 1
    # Idle worker threads sleep instead of spinning: the detector shares the cores with the gate, the
    # transformer and the tracker, which would otherwise wait behind busy-waiting threads between batches.
    so.add_session_config_entry('session.intra_op.allow_spinning', '0')
    return so


class OrtForward:
    """An onnxruntime CPU session of an exported network (a CenterNet, a re-ID CNN):
    ``forward(x [N, 3, H, W] float32) -> {output name: array}``."""

    def __init__(self, path: str, threads: int = 0, expect_heads: Optional[Sequence[str]] = None):
        ort = import_onnxruntime()
        try:
            self.session = ort.InferenceSession(path, session_options(ort, threads),
                                                providers=['CPUExecutionProvider'])
        except Exception as e:   # e.g. an op this onnxruntime lacks (DeformConv before 1.2x)
            raise OrtUnavailable(f'onnxruntime {ort.__version__} cannot load {path}: {str(e).splitlines()[0]}') \
                from None
        self.path = path
        self.version = ort.__version__
        self.input_name = self.session.get_inputs()[0].name
        self.output_names: List[str] = [o.name for o in self.session.get_outputs()]
        if expect_heads is not None and sorted(self.output_names) != sorted(expect_heads):
            raise OrtUnavailable(f'{path}: outputs {self.output_names}, the model has heads {list(expect_heads)}')
        self.metadata: Dict[str, str] = dict(self.session.get_modelmeta().custom_metadata_map)

    def forward(self, x: np.ndarray) -> Dict[str, np.ndarray]:
        outs = self.session.run(self.output_names, {self.input_name: np.ascontiguousarray(x, dtype=np.float32)})
        return dict(zip(self.output_names, outs))
