"""The detector's onnxruntime runtimes: parity with torch, the export cache, DCN, int8 files, fallbacks.

Tests that run onnxruntime skip when it is not importable (`make build` installs it into the workspace's
private folder, on PYTHONPATH after sourcing devel/setup.bash); the fallback tests run either way.
"""
import builtins
import os
from pathlib import Path

import numpy as np
import pytest
import torch

from map_tracking.detection import onnx_backend as ob
from map_tracking.detection.centernet import (CenterNetConfig, CenterNetDetector, ConfigError, int8_model_path)
from map_tracking.detection.pipeline import ConfigError as ParamError, detector_params

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / 'models' / 'centernet_mobilenetv2_person.pth'

try:
    import onnxruntime  # noqa: F401
    HAVE_ORT = True
except ImportError:
    HAVE_ORT = False
try:
    import onnx  # noqa: F401
    HAVE_ONNX = True
except ImportError:
    HAVE_ONNX = False
needs_ort = pytest.mark.skipif(not HAVE_ORT, reason='onnxruntime not importable: `make build` installs it into '
                                                    '<workspace>/pydeps (source devel/setup.bash)')
needs_onnx = pytest.mark.skipif(not (HAVE_ORT and HAVE_ONNX),
                                reason='onnxruntime and onnx not importable: `make build` installs them into '
                                       '<workspace>/pydeps (source devel/setup.bash)')


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv('MAP_TRACKING_CACHE', str(tmp_path / 'cache'))
    before = torch.get_num_threads()
    yield tmp_path / 'cache' / 'onnx'
    torch.set_num_threads(before)


def _frames(n=4, seed=0):
    """Frames with bright blobs of several sizes (something for a random network to respond to)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        img = rng.integers(0, 60, (240 + 40 * i, 320, 3), dtype=np.uint8)
        for _ in range(4):
            x, y = rng.integers(0, 280), rng.integers(0, 180)
            img[y:y + 40, x:x + 20] = rng.integers(120, 255, 3, dtype=np.uint8)
        out.append(img)
    return out


def _randomise(model, seed):
    """Weights with sane BN statistics and non-zero DCN offsets, so every tensor shapes the outputs."""
    g = torch.Generator().manual_seed(seed)
    for k, v in model.state_dict().items():
        if not v.is_floating_point():
            continue
        if k.endswith('running_var'):
            v.copy_(torch.rand(v.shape, generator=g) + 0.5)
        elif k.endswith('running_mean') or k.endswith('.bias'):
            v.copy_(torch.randn(v.shape, generator=g) * 0.1)
        elif v.dim() > 1:
            v.copy_(torch.randn(v.shape, generator=g) * (1.0 / v[0].numel()) ** 0.5)
        else:
            v.copy_(1.0 + 0.1 * torch.randn(v.shape, generator=g))
    return model


def _assert_same_detections(a, b, score_atol=1e-4, box_atol=2e-2):
    """Same detections within rounding. A detection whose score is within score_atol of the threshold may be
    kept by one runtime only, and near-equal scores may swap places: matched by box, not by rank."""
    assert len(a) == len(b)
    for da, db in zip(a, b):
        assert abs(len(da) - len(db)) <= 1
        for d in da:
            near = [e for e in db if np.abs(np.subtract(e.box, d.box)).max() <= box_atol and e.class_id == d.class_id]
            assert near or d.score < min((e.score for e in db), default=1.0) + score_atol, d
            if near:
                assert min(abs(e.score - d.score) for e in near) <= score_atol
                if d.keypoints is not None:
                    e = min(near, key=lambda e: abs(e.score - d.score))
                    assert np.allclose(d.keypoints, e.keypoints, atol=box_atol)


@needs_ort
def test_shipped_detector_gives_torch_detections_in_onnxruntime(cache):
    common = dict(model='mobilenetv2', weights=str(SHIPPED), input_size=384, num_threads=2, labels=['person'],
                  score_threshold=0.05)
    ref = CenterNetDetector(CenterNetConfig(runtime='torchscript', channels_last=True, **common))
    det = CenterNetDetector(CenterNetConfig(runtime='onnxruntime', **common))
    assert det.runtime == 'onnxruntime' and det.runtime_note == '' and not det.onnx_cached
    assert Path(det.onnx_path).parent == cache and Path(det.onnx_path + '.json').is_file()
    frames = _frames()
    x = torch.randn(4, 3, 384, 384)
    a, b = ref.forward(x), det.forward(x)
    assert set(a) == set(b) == {'hm', 'wh', 'reg'}
    for k in a:
        assert b[k].dtype == torch.float32 and b[k].shape == a[k].shape
        assert float((a[k] - b[k]).abs().max()) < 1e-3, k
    batched = det.detect(frames)
    _assert_same_detections(ref.detect(frames), batched)
    assert sum(len(d) for d in batched) > 0
    # a batch of 4 equals 4 single passes (dynamic batch)
    _assert_same_detections(batched, [det.detect([f])[0] for f in frames], score_atol=1e-5)


@needs_ort
def test_flip_test_gives_torch_detections_in_onnxruntime(cache):
    common = dict(model='mobilenetv2', weights=str(SHIPPED), input_size=384, num_threads=2, labels=['person'],
                  score_threshold=0.05, flip_test=True)
    ref = CenterNetDetector(CenterNetConfig(runtime='torchscript', channels_last=True, **common))
    det = CenterNetDetector(CenterNetConfig(runtime='onnxruntime', **common))
    frames = _frames()
    flipped = det.detect(frames)
    _assert_same_detections(ref.detect(frames), flipped)
    plain = CenterNetDetector(CenterNetConfig(runtime='onnxruntime', **{**common, 'flip_test': False})).detect(frames)
    assert sum(len(d) for d in flipped) > 0
    assert any(abs(a.score - b.score) > 1e-3 for fa, fb in zip(plain, flipped) for a, b in zip(fa, fb)), \
        'negative control: the flip test changes the scores'


@needs_ort
def test_export_is_cached_by_weights_and_input_size(cache):
    torch.manual_seed(0)
    cfg = dict(model='mobilenetv2', weights=None, num_classes=1, num_threads=1, runtime='onnxruntime')
    a = CenterNetDetector(CenterNetConfig(input_size=64, **cfg))
    b2 = CenterNetDetector(CenterNetConfig(input_size=64, **cfg))   # other random weights: another file
    assert not a.onnx_cached and not b2.onnx_cached and a.onnx_path != b2.onnx_path
    torch.manual_seed(0)
    again = CenterNetDetector(CenterNetConfig(input_size=64, **cfg))
    assert again.onnx_cached and again.onnx_path == a.onnx_path
    other_size = CenterNetDetector(CenterNetConfig(input_size=96, **cfg))
    assert other_size.onnx_path != a.onnx_path
    assert sorted(p.name for p in cache.glob('*.onnx')) == sorted({Path(d.onnx_path).name
                                                                    for d in (a, b2, other_size)})


@needs_onnx
@pytest.mark.parametrize('model,task,size', [('resdcn18', 'ctdet', 128), ('dla34', 'multi_pose', 64)])
def test_dcn_models_run_onnxruntime_deformconv_with_torch_outputs(model, task, size, tmp_path):
    torch.manual_seed(0)
    common = dict(model=model, task=task, input_size=size, num_threads=2, score_threshold=0.0, max_detections=20)
    ref = CenterNetDetector(CenterNetConfig(runtime='eager', **common))
    _randomise(ref.model, 5).eval()
    weights = str(tmp_path / 'w.pth')
    torch.save({'epoch': 1, 'state_dict': ref.model.state_dict()}, weights)
    det = CenterNetDetector(CenterNetConfig(runtime='onnxruntime', weights=weights, **common))
    assert det.runtime == 'onnxruntime', det.runtime_note
    import onnx as onnx_pkg
    graph = onnx_pkg.load(det.onnx_path)
    assert 'DeformConv' in {n.op_type for n in graph.graph.node}
    assert {o.domain: o.version for o in graph.opset_import}[''] == ob.DCN_OPSET
    x = torch.randn(2, 3, size, size)
    a, b = ref.forward(x), det.forward(x)
    for k in a:
        scale = float(a[k].abs().max()) + 1e-6
        assert float((a[k] - b[k]).abs().max()) <= 1e-4 * max(1.0, scale), k
    frames = _frames(2)
    _assert_same_detections(ref.detect(frames), det.detect(frames), box_atol=5e-2)


def _without_onnxruntime(monkeypatch):
    """From now on in this test, `import onnxruntime` fails as on a machine without it."""
    real_import = builtins.__import__

    def no_ort(name, *args, **kwargs):
        if name == 'onnxruntime' or name.startswith('onnxruntime.'):
            raise ImportError('No module named onnxruntime (test)')
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, '__import__', no_ort)


def test_without_onnxruntime_the_detector_runs_torchscript_and_says_why(monkeypatch):
    _without_onnxruntime(monkeypatch)
    torch.manual_seed(0)
    for runtime in ('onnxruntime', 'onnxruntime_int8'):
        det = CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=64, num_threads=1, num_classes=1,
                                                runtime=runtime, channels_last=True))
        assert det.runtime == 'torchscript' and det.onnx_path is None
        assert 'onnxruntime is not importable' in det.runtime_note and 'make build' in det.runtime_note
        conv = next(p for p in det.model.parameters() if p.dim() == 4)   # channels_last as configured
        assert conv.is_contiguous(memory_format=torch.channels_last)
        out = det.forward(torch.randn(1, 3, 64, 64))
        assert out['hm'].shape == (1, 1, 16, 16)


def test_onnxruntime_is_cpu_only_and_the_node_accepts_its_names(tmp_path):
    with pytest.raises(ConfigError, match='onnxruntime runs on the CPU'):
        CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=64, runtime='onnxruntime', device='cuda'))
    for runtime in ('onnxruntime', 'onnxruntime_int8', 'torchscript', 'eager'):
        p = detector_params({'weights': 'random', 'model': 'mobilenetv2', 'runtime': runtime}, str(tmp_path))
        assert p.centernet['runtime'] == runtime
    with pytest.raises(ParamError, match='runtime'):
        detector_params({'weights': 'random', 'runtime': 'tensorrt'}, str(tmp_path))
    from map_tracking.detection import centernet, pipeline
    assert pipeline.RUNTIMES == centernet.RUNTIMES      # the node's list (no torch import) is the core's
    assert int8_model_path('/a/models/x.pth', 384) == '/a/models/x.int8_384.onnx'
    assert int8_model_path(None, 384) is None


@needs_ort
def test_int8_runtime_without_its_file_runs_fp32_onnxruntime_and_says_so(tmp_path):
    torch.manual_seed(0)
    det = CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=64, num_threads=1, num_classes=1,
                                            runtime='onnxruntime_int8', int8_model=str(tmp_path / 'none.onnx')))
    assert det.runtime == 'onnxruntime' and 'no int8 network' in det.runtime_note and 'quantize_detector' in \
        det.runtime_note


@needs_onnx
def test_int8_network_loads_only_for_its_weights_and_size(tmp_path):
    from map_tracking.training.data import Sample
    from map_tracking.training.quantize_detector import QuantConfig, quantize
    from map_tracking.detection.preprocess import preprocess
    torch.manual_seed(0)
    base = dict(model='mobilenetv2', input_size=64, num_threads=1, num_classes=1, score_threshold=0.0,
                max_detections=10)
    fp32 = CenterNetDetector(CenterNetConfig(runtime='eager', **base))
    _randomise(fp32.model, 7).eval()
    weights = str(tmp_path / 'w.pth')
    torch.save({'epoch': 1, 'state_dict': fp32.model.state_dict()}, weights)
    calib = [Sample(boxes=np.zeros((0, 4), np.float32), image=f, source=f'synthetic/{i}')
             for i, f in enumerate(_frames(6, seed=1))]
    out = str(tmp_path / 'net.int8_64.onnx')
    summary = quantize(QuantConfig(weights='', input_size=64, out=out, sequences=(), calib_sim=0), calib=calib,
                       detector=fp32)
    assert summary['out'] == out and summary['calibration_frames'] == 6
    assert summary['weights_sha256'] == ob.weights_digest(fp32.model)
    import onnx as onnx_pkg
    ops = {n.op_type for n in onnx_pkg.load(out).graph.node}
    assert {'QuantizeLinear', 'DequantizeLinear'} <= ops
    # the heads' last convolutions stay fp32 by default (their weights are plain initializers); fp32_heads False
    # (--int8-heads) quantises them too (their weights then come out of a DequantizeLinear)
    def head_convs_and_producers(path):
        g = onnx_pkg.load(path).graph
        return [n for n in g.node if n.op_type == 'Conv'], {o: n.op_type for n in g.node for o in n.output}, \
            {o.name for o in g.output}

    convs, producer, outputs = head_convs_and_producers(out)
    heads = [n for n in convs if set(n.output) & outputs]   # fp32 heads: the convolutions write the outputs
    assert len(heads) == 3 and {producer.get(n.input[1]) for n in heads} == {None}   # weights: initializers
    all_int8 = str(tmp_path / 'all.int8_64.onnx')
    quantize(QuantConfig(weights='', input_size=64, out=all_int8, sequences=(), calib_sim=0, fp32_heads=False),
             calib=calib, detector=fp32)
    convs, producer, _ = head_convs_and_producers(all_int8)
    names = {n.name for n in heads}
    assert {producer.get(n.input[1]) for n in convs if n.name in names} == {'DequantizeLinear'}

    q = CenterNetDetector(CenterNetConfig(runtime='onnxruntime_int8', int8_model=out, weights=weights, **base))
    assert q.runtime == 'onnxruntime_int8', q.runtime_note
    x = torch.from_numpy(preprocess([c.image for c in calib[:2]], 64)[0])
    a, b = fp32.forward(x), q.forward(x)
    for k in a:   # int8 is an approximation: close to fp32 relative to the output's range, not equal
        assert float((a[k] - b[k]).abs().max()) < 0.15 * (float(a[k].abs().max()) + 1e-3), k
    # other weights (the random init of a new detector) or another input size: fp32 instead, with the reason
    other = CenterNetDetector(CenterNetConfig(runtime='onnxruntime_int8', int8_model=out, **base))
    assert other.runtime == 'onnxruntime' and 'other weights' in other.runtime_note


@needs_ort
def test_bench_detector_puts_the_runtimes_side_by_side(capsys):
    from map_tracking.detection.bench import main
    assert main(['--configs', 'mobilenetv2', '--input-size', '64', '--repeats', '1', '--cameras', '1', '2',
                 '--threads', '1', '--runtime', 'torchscript', 'onnxruntime', '--channels-last', 'on']) == 0
    out = capsys.readouterr().out
    rows = [line.split('|') for line in out.splitlines() if line.startswith('| mobilenetv2 ctdet [')]
    detail = [r for r in rows if len(r) > 12]
    assert [r[1].strip() for r in detail] == ['mobilenetv2 ctdet [torchscript channels_last]',
                                              'mobilenetv2 ctdet [onnxruntime]'] * 2
    assert 'onnxruntime ' in out.splitlines()[0]          # the version in the header
    for r in detail:
        assert float(r[11].strip().rstrip('x')) > 0 and float(r[12]) < 1e-3   # speed-up; max |difference|
    assert [float(r[11].strip().rstrip('x')) for r in detail][::2] == [1.0, 1.0]   # the reference row


def test_bench_pipeline_refuses_an_onnxruntime_row_that_would_run_torch(monkeypatch, tmp_path):
    from map_tracking.runtime.bench_pipeline import default_setups, runtime_problem
    setups = default_setups()
    assert runtime_problem(setups['torchscript']) == ''
    with monkeypatch.context() as m:
        _without_onnxruntime(m)
        assert 'fall back to torch' in runtime_problem(setups['onnxruntime'])
        assert 'fall back to torch' in runtime_problem(setups['torchscript_ort_reid'])
    if HAVE_ORT:
        missing = setups['onnxruntime_int8']
        missing.weights = str(tmp_path / 'w.pth')
        assert 'no int8 network' in runtime_problem(missing)
        assert runtime_problem(setups['onnxruntime']) == ''


# ---- the re-ID CNN ---------------------------------------------------------------------------------------------
SHIPPED_REID = REPO / 'models' / 'reid_mot.pt'


def _crops(n=7, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (int(rng.integers(40, 200)), int(rng.integers(20, 100)), 3), np.uint8)
            for _ in range(n)]


@needs_ort
@pytest.mark.parametrize('flip', [False, True])
def test_reid_cnn_gives_torch_embeddings_in_onnxruntime(cache, flip):
    from map_tracking.detection.embedding import CnnEmbedder
    ref = CnnEmbedder(str(SHIPPED_REID), flip_average=flip)
    ort_emb = CnnEmbedder(str(SHIPPED_REID), flip_average=flip, runtime='onnxruntime', threads=1)
    assert ref.runtime == 'torch' and ort_emb.runtime == 'onnxruntime' and ort_emb.runtime_note == ''
    assert str(ort_emb.onnx_path).startswith(str(cache)) and os.path.isfile(ort_emb.onnx_path)
    crops = _crops()
    a, b = ref.embed(crops), ort_emb.embed(crops)
    assert a.shape == b.shape == (7, 128)
    np.testing.assert_allclose(b, a, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), 1.0, atol=1e-5)
    assert np.abs(a[0] - a[1]).max() > 1e-2            # different crops, different embeddings (not a constant)
    assert ort_emb.embed([]).shape == (0, 128)
    again = CnnEmbedder(str(SHIPPED_REID), runtime='onnxruntime', threads=1)   # the cached file, no export
    assert again.onnx_path == ort_emb.onnx_path


@needs_ort
def test_reid_export_is_keyed_by_the_weights(cache, tmp_path):
    from map_tracking.detection.embedding import CnnEmbedder, build_cnn_model
    torch.manual_seed(1)
    other = build_cnn_model('deepsort')
    torch.save({'state_dict': other.state_dict(), 'arch': 'deepsort'}, tmp_path / 'other.pt')
    a = CnnEmbedder(str(SHIPPED_REID), runtime='onnxruntime', threads=1)
    b = CnnEmbedder(str(tmp_path / 'other.pt'), runtime='onnxruntime', threads=1)
    assert a.onnx_path != b.onnx_path
    np.testing.assert_allclose(b.embed(_crops(3)), CnnEmbedder(str(tmp_path / 'other.pt')).embed(_crops(3)),
                               atol=1e-5)


def test_without_onnxruntime_the_reid_cnn_runs_torch_and_says_why(monkeypatch):
    from map_tracking.detection.embedding import CnnEmbedder
    _without_onnxruntime(monkeypatch)
    emb = CnnEmbedder(str(SHIPPED_REID), runtime='onnxruntime')
    assert emb.runtime == 'torch' and emb.onnx_path is None
    assert 'onnxruntime is not importable' in emb.runtime_note and 'make build' in emb.runtime_note
    assert emb.embed(_crops(2)).shape == (2, 128)
    with pytest.raises(ValueError, match='runtime'):
        CnnEmbedder(str(SHIPPED_REID), runtime='tensorrt')


def test_embedder_runtime_follows_the_detector_runtime_unless_set(tmp_path):
    def params(**kw):
        return detector_params({'weights': 'random', 'model': 'mobilenetv2', 'embedder': 'cnn',
                                'embedder_weights': str(SHIPPED_REID), **kw}, str(tmp_path))
    assert params().embedder_runtime == 'torch'                          # torchscript detector
    assert params(runtime='onnxruntime').embedder_runtime == 'onnxruntime'
    assert params(runtime='onnxruntime_int8').embedder_runtime == 'onnxruntime'
    assert params(runtime='onnxruntime', embedder_runtime='torch').embedder_runtime == 'torch'
    assert params(embedder_runtime='onnxruntime').embedder_runtime == 'onnxruntime'
    assert params(runtime='eager', device='cuda').embedder_runtime == 'torch'
    with pytest.raises(ParamError, match='embedder_runtime'):
        params(embedder_runtime='onnxruntime', device='cuda')
    with pytest.raises(ParamError, match='embedder_runtime'):
        params(embedder_runtime='tensorrt')
