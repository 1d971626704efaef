"""CenterNet models: official layouts, strict checkpoint round trips, DCNv2, pre-processing, batching.

The official key/shape/dtype lists come from ``centernet_official_layout/`` in the shared data folder
(env MAP_TRACKING_DATA, default ../shared/data next to the repository); the layout tests skip without it.
"""
import json
import os
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from map_tracking.detection import checkpoint as ckpt
from map_tracking.detection.centernet import (CenterNetConfig, CenterNetDetector, ConfigError, Detection2D)
from map_tracking.detection.labels import COCO_CLASSES, COCO_KEYPOINTS
from map_tracking.detection.models import build_model
from map_tracking.detection.models.dcn import DCN, deform_conv2d, deform_conv2d_torch, torchvision_available
from map_tracking.detection.models.mobilenet import load_torchvision_backbone
from map_tracking.detection.preprocess import (MEAN_BGR, STD_BGR, affine_meta, get_affine_transform,
                                               preprocess, transform_preds)

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get('MAP_TRACKING_DATA', REPO.parent / 'shared' / 'data'))
LAYOUT_DIR = DATA / 'centernet_official_layout'

OFFICIAL = {   # released file -> (our model, task)
    'ctdet_coco_resdcn18': ('resdcn18', 'ctdet'),
    'ctdet_coco_dla_2x': ('dla34', 'ctdet'),
    'multi_pose_dla_3x': ('dla34', 'multi_pose'),
}


@pytest.fixture(scope='module', autouse=True)
def threads():
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope='module')
def models():
    """One instance of each official configuration per module (building DLA-34 is not free)."""
    torch.manual_seed(0)
    return {name: build_model(*cfg).eval() for name, cfg in OFFICIAL.items()}


def layout(name):
    path = LAYOUT_DIR / f'{name}.json'
    if not path.is_file():
        pytest.skip(f'official layout {path} not found (set MAP_TRACKING_DATA to the shared data folder)')
    with open(path) as f:
        return json.load(f)


def randomise(model, seed):
    """Random weights with sane BN statistics, so forward outputs depend on every tensor."""
    g = torch.Generator().manual_seed(seed)
    sd = model.state_dict()
    for k, v in sd.items():
        if v.dtype == torch.int64:
            v.fill_(int(torch.randint(0, 10000, (1,), generator=g)))
        elif k.endswith('running_var'):
            v.copy_(torch.rand(v.shape, generator=g) + 0.5)
        elif k.endswith('running_mean') or k.endswith('.bias'):
            v.copy_(torch.randn(v.shape, generator=g) * 0.1)
        elif v.dim() > 1:
            fan_in = v[0].numel()
            v.copy_(torch.randn(v.shape, generator=g) * (1.0 / fan_in) ** 0.5)
        else:
            v.copy_(1.0 + 0.1 * torch.randn(v.shape, generator=g))
    return model


# ------------------------------------------------------------------ official layouts and checkpoints

@pytest.mark.parametrize('name', list(OFFICIAL))
def test_state_dict_matches_official_layout(models, name):
    ref = layout(name)
    ours = [[k, list(v.shape), str(v.dtype).replace('torch.', '')] for k, v in models[name].state_dict().items()]
    assert len(ours) == ref['notes']['num_state_dict_entries'] == len(ref['state_dict'])
    theirs = [[k, list(s), t] for k, s, t in ref['state_dict']]
    assert ours == theirs         # same keys, same order, same shapes, same dtypes
    assert sum(p.numel() for p in models[name].parameters()) == ref['num_params']
    assert dict(models[name].heads) == ref['config']['heads']


@pytest.mark.parametrize('name', list(OFFICIAL))
def test_official_layout_checkpoint_reloads_strictly(models, name, tmp_path):
    # Runs without the data folder too; the layout test above compares the keys with the JSON lists.
    ref = layout(name) if (LAYOUT_DIR / f'{name}.json').is_file() else None
    model = randomise(models[name], seed=len(name))
    path = str(tmp_path / f'{name}.pth')
    # The released files: {'epoch', 'state_dict'}, no 'module.' prefix, legacy (pre-zip) serialisation.
    torch.save({'epoch': 140, 'state_dict': model.state_dict()}, path, _use_new_zipfile_serialization=False)
    saved = torch.load(path, map_location='cpu')
    assert sorted(saved) == ['epoch', 'state_dict']
    if ref is not None:
        assert [[k, list(v.shape), str(v.dtype).replace('torch.', '')] for k, v in saved['state_dict'].items()] == \
            [[k, list(s), t] for k, s, t in ref['state_dict']]
    fresh = build_model(*OFFICIAL[name]).eval()
    report = ckpt.load_checkpoint(fresh, path)
    assert report.epoch == 140 and report.filled_unused == [] and not report.stripped_prefix
    for k, v in model.state_dict().items():
        assert torch.equal(v, fresh.state_dict()[k]), k
    x = torch.randn(1, 3, 64, 96, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        a, b = model(x), fresh(x)
    heads = ref['config']['heads'] if ref is not None else model.heads
    assert list(a) == list(heads)
    for head in a:
        assert a[head].shape == (1, heads[head], 16, 24)
        assert torch.equal(a[head], b[head]), head
        assert torch.isfinite(a[head]).all()


def test_module_prefix_is_accepted(models, tmp_path):
    model = models['ctdet_coco_resdcn18']
    path = str(tmp_path / 'dp.pth')
    torch.save({'epoch': 3, 'state_dict': {'module.' + k: v for k, v in model.state_dict().items()}}, path)
    fresh = build_model('resdcn18', 'ctdet')
    report = ckpt.load_checkpoint(fresh, path)
    assert report.stripped_prefix and report.epoch == 3
    assert all(torch.equal(v, fresh.state_dict()[k]) for k, v in model.state_dict().items())


def test_bare_state_dict_and_optimizer_entries_are_accepted(models, tmp_path):
    model = models['ctdet_coco_resdcn18']
    bare = str(tmp_path / 'bare.pth')
    torch.save(model.state_dict(), bare)
    assert ckpt.load_checkpoint(build_model('resdcn18', 'ctdet'), bare).epoch is None
    with_opt = str(tmp_path / 'last.pth')
    opt = torch.optim.Adam(model.parameters())
    torch.save({'epoch': 7, 'state_dict': model.state_dict(), 'optimizer': opt.state_dict()}, with_opt)
    # torch 1.13's safe unpickler rejects the optimizer's floats: a clear error, or an explicit opt-in.
    with pytest.raises(ValueError, match='allow_pickle=True'):
        ckpt.load_checkpoint(build_model('resdcn18', 'ctdet'), with_opt)
    assert ckpt.load_checkpoint(build_model('resdcn18', 'ctdet'), with_opt, allow_pickle=True).epoch == 7


def test_wrong_architecture_names_missing_and_unexpected_keys(models, tmp_path):
    path = str(tmp_path / 'resdcn18.pth')
    ckpt.save_checkpoint(models['ctdet_coco_resdcn18'], path, epoch=1)
    with pytest.raises(ckpt.CheckpointMismatchError) as err:
        ckpt.load_checkpoint(build_model('dla34', 'ctdet'), path)
    msg = str(err.value)
    assert 'dla34/ctdet' in msg and 'missing keys' in msg and 'unexpected keys' in msg
    assert 'base.base_layer.0.weight' in msg and 'conv1.weight' in msg
    assert 'base.base_layer.0.weight' in err.value.missing and 'deconv_layers.0.weight' in err.value.unexpected


def test_wrong_task_names_missing_keys_and_shape_mismatches(models):
    with pytest.raises(ckpt.CheckpointMismatchError) as err:
        ckpt.load_checkpoint(models['multi_pose_dla_3x'], models['ctdet_coco_dla_2x'].state_dict())
    msg = str(err.value)
    assert 'hps.0.weight' in msg and 'hm_hp.2.bias' in msg
    assert 'hm.2.weight [80, 256, 1, 1] vs [1, 256, 1, 1]' in msg
    assert err.value.unexpected == []


def test_dla_unused_base_fc_is_handled_explicitly(models, tmp_path):
    model = models['ctdet_coco_dla_2x']
    assert model.unused_keys == ('base.fc.weight', 'base.fc.bias')
    x = torch.randn(1, 3, 64, 64)
    with torch.no_grad():
        before = model(x)['hm'].clone()
        model.base.fc.weight.add_(1.0)     # forward never uses base.fc
        after = model(x)['hm']
    assert torch.equal(before, after)
    path = str(tmp_path / 'no_fc.pth')
    ckpt.save_checkpoint(model, path, epoch=230, include_unused=False)
    assert 'base.fc.weight' not in torch.load(path)['state_dict']
    fresh = build_model('dla34', 'ctdet')
    report = ckpt.load_checkpoint(fresh, path)
    assert report.filled_unused == ['base.fc.weight', 'base.fc.bias'] and report.epoch == 230
    with torch.no_grad():
        assert torch.equal(fresh.eval()(x)['hm'], after)
    # For an architecture without unused keys, a missing key is an error.
    sd = models['ctdet_coco_resdcn18'].state_dict()
    sd.pop('hm.2.bias')
    with pytest.raises(ckpt.CheckpointMismatchError, match='1 missing keys: hm.2.bias'):
        ckpt.load_checkpoint(build_model('resdcn18', 'ctdet'), sd)


def test_missing_weights_file_names_file_and_download(tmp_path):
    path = str(tmp_path / 'ctdet_coco_dla_2x.pth')
    with pytest.raises(FileNotFoundError) as err:
        CenterNetDetector(CenterNetConfig(model='dla34', weights=path, num_threads=1))
    assert path in str(err.value) and 'drive.google.com' in str(err.value)
    assert 'ctdet_coco_dla_2x.pth' in str(err.value)
    with pytest.raises(FileNotFoundError, match='no official mobilenetv2/ctdet'):
        CenterNetDetector(CenterNetConfig(model='mobilenetv2', weights=path, num_threads=1))


def test_detector_loads_official_layout_checkpoint(models, tmp_path):
    path = str(tmp_path / 'ctdet_coco_resdcn18.pth')
    ckpt.save_checkpoint(models['ctdet_coco_resdcn18'], path, epoch=140, legacy_format=True)
    det = CenterNetDetector(CenterNetConfig(model='resdcn18', weights=path, input_size=64, num_threads=1))
    assert det.load_report.epoch == 140 and not det.model.training
    assert all(torch.equal(v, det.model.state_dict()[k]) for k, v in models['ctdet_coco_resdcn18'].state_dict().items())


def test_number_and_names_of_classes_come_from_the_weights_file(tmp_path):
    torch.manual_seed(0)
    model = build_model('mobilenetv2', 'ctdet', 1)
    sd = {k: v.half() if v.is_floating_point() else v for k, v in model.state_dict().items()}
    ours = str(tmp_path / 'person.pth')
    torch.save({'epoch': 3, 'state_dict': sd, 'classes': ['person']}, ours)
    assert ckpt.checkpoint_classes(ours, 'ctdet') == (1, ['person'])
    det = CenterNetDetector(CenterNetConfig(model='mobilenetv2', weights=ours, input_size=64, num_threads=1,
                                            labels=['person']))
    assert det.num_classes == 1 and det.class_names == ('person',)
    # no names stored: the count still comes from the heatmap head, the names are generic
    bare = str(tmp_path / 'bare.pth')
    torch.save({'epoch': 3, 'state_dict': sd}, bare)
    det = CenterNetDetector(CenterNetConfig(model='mobilenetv2', weights=bare, input_size=64, num_threads=1))
    assert det.num_classes == 1 and det.class_names == ('class_0',)
    # names that do not fit the head are not trusted
    torch.save({'epoch': 3, 'state_dict': sd, 'classes': ['person', 'car']}, bare)
    assert ckpt.checkpoint_classes(bare, 'ctdet') == (1, None)


@pytest.mark.parametrize('runtime, channels_last', [('torchscript', False), ('eager', True), ('torchscript', True)])
def test_torchscript_and_channels_last_give_the_eager_outputs(runtime, channels_last):
    torch.manual_seed(0)
    ref = CenterNetDetector(CenterNetConfig(model='mobilenetv2', weights=None, input_size=64, num_threads=1,
                                            num_classes=1))
    alt = CenterNetDetector(CenterNetConfig(model='mobilenetv2', weights=None, input_size=64, num_threads=1,
                                            num_classes=1, runtime=runtime, channels_last=channels_last))
    alt.model.load_state_dict(ref.model.state_dict())
    for n in (1, 3, 1):                       # a new batch shape gets its own trace; the old one is reused
        x = torch.randn(n, 3, 64, 64)
        a, b = ref.forward(x), alt.forward(x)
        assert set(a) == set(b)
        for k in a:
            assert torch.allclose(a[k], b[k], atol=1e-4, rtol=1e-4), k
    assert len(alt._traced) == (2 if runtime == 'torchscript' else 0)


def test_fp16_needs_cuda_and_unknown_runtime_is_rejected():
    with pytest.raises(ConfigError, match='fp16'):
        CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=64, num_threads=1, fp16=True))
    with pytest.raises(ConfigError, match='runtime'):
        CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=64, num_threads=1, runtime='onnx'))


def test_committed_person_detector_loads_with_its_class_name():
    path = os.path.join(os.path.dirname(__file__), '..', '..', 'models', 'centernet_mobilenetv2_person.pth')
    if not os.path.isfile(path):
        pytest.skip(f'no committed detector weights at {path} (train them with train_detector)')
    det = CenterNetDetector(CenterNetConfig(model='mobilenetv2', weights=path, input_size=128, num_threads=1,
                                            labels=['person']))
    assert det.class_names == ('person',) and det.load_report is not None
    out = det.detect([np.zeros((96, 128, 3), np.uint8)])
    assert len(out) == 1


# ------------------------------------------------------------------ DCNv2

def _dcn_inputs(seed, c=5, h=9, w=11, o=4, offset_scale=3.0, stride=1):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(2, c, h, w, generator=g)
    ho, wo = (h + 2 - 3) // stride + 1, (w + 2 - 3) // stride + 1
    offset = torch.randn(2, 18, ho, wo, generator=g) * offset_scale   # many taps land outside the image
    mask = torch.rand(2, 9, ho, wo, generator=g)
    weight = torch.randn(o, c, 3, 3, generator=g)
    bias = torch.randn(o, generator=g)
    return x, offset, mask, weight, bias


@pytest.mark.parametrize('stride', [1, 2])
def test_pure_torch_dcn_matches_torchvision(stride):
    if not torchvision_available():
        pytest.skip('torchvision.ops.deform_conv2d is not importable: nothing to compare against')
    x, offset, mask, weight, bias = _dcn_inputs(0, stride=stride)
    a = deform_conv2d(x, offset, weight, bias, stride=stride, padding=1, mask=mask, backend='torchvision')
    b = deform_conv2d_torch(x, offset, weight, bias, stride=stride, padding=1, mask=mask)
    assert a.shape == b.shape
    assert torch.allclose(a, b, atol=1e-4, rtol=1e-4), (a - b).abs().max()
    # Integer offsets pointing exactly at other pixels and fractional ones near the border.
    off2 = torch.round(offset)
    a = deform_conv2d(x, off2, weight, bias, stride=stride, padding=1, mask=mask, backend='torchvision')
    b = deform_conv2d_torch(x, off2, weight, bias, stride=stride, padding=1, mask=mask)
    assert torch.allclose(a, b, atol=1e-4, rtol=1e-4)


@pytest.mark.parametrize('backend', ['torch', 'torchvision'])
def test_dcn_with_zero_offsets_and_unit_mask_is_plain_conv(backend):
    if backend == 'torchvision' and not torchvision_available():
        pytest.skip('torchvision.ops.deform_conv2d is not importable')
    x, offset, mask, weight, bias = _dcn_inputs(1)
    zero = torch.zeros_like(offset)
    out = deform_conv2d(x, zero, weight, bias, padding=1, mask=torch.ones_like(mask), backend=backend)
    assert torch.allclose(out, F.conv2d(x, weight, bias, padding=1), atol=1e-5)
    # The DCN module: offsets/mask logits start at zero, so mask = sigmoid(0) = 0.5 on every tap.
    dcn = DCN(5, 4, backend=backend)
    ref = F.conv2d(x, dcn.weight, None, padding=1) * 0.5 + dcn.bias.view(1, -1, 1, 1)
    with torch.no_grad():
        assert torch.allclose(dcn(x), ref, atol=1e-5)
        dcn.conv_offset_mask.bias[18:].fill_(30.0)          # mask -> 1
        assert torch.allclose(dcn(x), F.conv2d(x, dcn.weight, dcn.bias, padding=1), atol=1e-5)


def test_dcn_uses_official_offset_layout():
    """conv_offset_mask output is split o1, o2, m; offset = cat(o1, o2) with channel 2k = dy of tap k."""
    dcn = DCN(1, 1, backend='torch')
    x = torch.zeros(1, 1, 5, 5)
    x[0, 0, 3, 2] = 1.0                                   # a single bright pixel at (y=3, x=2)
    with torch.no_grad():
        dcn.weight.zero_()
        dcn.weight[0, 0, 1, 1] = 1.0                      # centre tap only: out(y, x) = mask * in(y+dy, x+dx)
        dcn.bias.zero_()
        dcn.conv_offset_mask.bias.zero_()
        dcn.conv_offset_mask.bias[8] = 1.0                # o1 channel 8 -> offset channel 8 = dy of tap 4
        dcn.conv_offset_mask.bias[18:].fill_(30.0)
        out = dcn(x)
    assert out[0, 0, 2, 2] == pytest.approx(1.0, abs=1e-5)    # reads (2+1, 2)
    assert out[0, 0, 3, 2] == pytest.approx(0.0, abs=1e-5)


# ------------------------------------------------------------------ MobileNetV2

def test_mobilenetv2_backbone_loads_torchvision_layout():
    from torchvision.models import mobilenet_v2
    tv = mobilenet_v2(weights=None)
    sd = tv.state_dict()
    assert any(k.startswith('classifier.') for k in sd)
    model = build_model('mobilenetv2', 'ctdet').eval()
    load_torchvision_backbone(model, sd)
    for k, v in model.base.state_dict().items():
        assert torch.equal(v, sd[k]), k
    with torch.no_grad():
        out = model(torch.randn(1, 3, 96, 64))
    assert {k: tuple(v.shape) for k, v in out.items()} == {'hm': (1, 80, 24, 16), 'wh': (1, 2, 24, 16),
                                                            'reg': (1, 2, 24, 16)}


# ------------------------------------------------------------------ pre-processing

def test_affine_keeps_aspect_and_inverts():
    meta = affine_meta(480, 640)
    assert meta.center == (320.0, 240.0) and meta.scale == 640.0
    t = get_affine_transform(meta.center, meta.scale, 512, 512)
    assert np.allclose(t, [[0.8, 0, 0], [0, 0.8, 64]])          # 640x480 -> 512x384, centred vertically
    pts = np.array([[0.0, 0.0], [640.0, 480.0], [100.0, 33.0]])
    grid = pts * 128 / 640 + [0, 16]                              # the same map on the 128 output grid
    assert np.allclose(transform_preds(grid, meta, 128, 128), pts)


def test_preprocess_rgb_to_bgr_normalisation_and_border():
    img = np.zeros((60, 120, 3), np.uint8)
    img[..., 0] = 255                                  # pure red in RGB
    batch, metas = preprocess([img], 64)
    assert batch.shape == (1, 3, 64, 64) and batch.dtype == np.float32
    inside = batch[0, :, 32, 32]                       # channel order BGR: red is channel 2
    assert inside == pytest.approx([(0 - MEAN_BGR[0]) / STD_BGR[0], (0 - MEAN_BGR[1]) / STD_BGR[1],
                                    (1 - MEAN_BGR[2]) / STD_BGR[2]], abs=1e-5)
    border = batch[0, :, 2, 32]                        # 120x60 -> 64x32 rows 16..47: zero border above
    assert border == pytest.approx(list(-MEAN_BGR / STD_BGR), abs=1e-5)
    assert metas[0].width == 120 and metas[0].height == 60


def test_fast_preprocess_equals_the_reference_port():
    from map_tracking.detection.preprocess import preprocess_reference
    rng = np.random.default_rng(3)
    images = [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8), rng.integers(0, 256, (300, 200, 3), dtype=np.uint8)]
    a, ma = preprocess(images, 128)
    b, mb = preprocess_reference(images, 128)
    assert a.shape == b.shape == (2, 3, 128, 128) and np.abs(a - b).max() < 1e-5
    assert [m.scale for m in ma] == [m.scale for m in mb]


def test_preprocess_rejects_bad_images():
    with pytest.raises(ValueError, match='image 1: expected RGB uint8'):
        preprocess([np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4), np.uint8)], 32)
    with pytest.raises(ValueError, match='image 0'):
        preprocess([np.zeros((4, 4, 3), np.float32)], 32)


# ------------------------------------------------------------------ detector: batching, config

def _frames():
    rng = np.random.default_rng(5)
    frames = []
    for h, w in [(120, 160), (96, 200), (128, 128), (150, 90)]:
        img = rng.integers(0, 60, (h, w, 3), dtype=np.uint8)
        y, x = rng.integers(10, h - 40), rng.integers(10, w - 40)
        img[y:y + 30, x:x + 25] = rng.integers(150, 255, 3, dtype=np.uint8)   # a bright object
        frames.append(img)
    return frames


@pytest.mark.parametrize('model,task,size', [('resdcn18', 'ctdet', 128), ('dla34', 'multi_pose', 64),
                                             ('mobilenetv2', 'ctdet', 128)])
def test_batch_of_four_equals_four_single_passes(model, task, size):
    torch.manual_seed(0)
    det = CenterNetDetector(CenterNetConfig(model=model, task=task, input_size=size, score_threshold=0.0,
                                            max_detections=20, num_threads=2))
    randomise(det.model, seed=3)
    det.model.eval()
    frames = _frames()
    batched = det.detect(frames)
    assert set(det.last_timing) == {'preprocess', 'inference', 'postprocess'}
    singles = [det.detect([f])[0] for f in frames]
    assert len(batched) == 4
    for b, s, f in zip(batched, singles, frames):
        assert len(b) == len(s) == 20
        assert all(isinstance(d, Detection2D) for d in b)
        assert [d.class_id for d in b] == [d.class_id for d in s]
        assert np.allclose([d.box for d in b], [d.box for d in s], atol=1e-3)
        assert np.allclose([d.score for d in b], [d.score for d in s], atol=1e-5)
        assert len({d.box for d in b}) > 1            # not a degenerate output
        if task == 'multi_pose':
            assert all(d.keypoints.shape == (17, 3) and d.label == 'person' for d in b)
            assert np.allclose(np.stack([d.keypoints for d in b]), np.stack([d.keypoints for d in s]), atol=1e-3)
        else:
            assert all(d.keypoints is None and d.label == COCO_CLASSES[d.class_id] for d in b)
    assert det.detect([]) == []


def test_num_threads_is_set_explicitly():
    before = torch.get_num_threads()
    try:
        CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=64, num_threads=1))
        assert torch.get_num_threads() == 1
        CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=64, num_threads=None))
        assert torch.get_num_threads() == (os.cpu_count() or 1)
    finally:
        torch.set_num_threads(before)


@pytest.mark.parametrize('field,value,match', [
    ('model', 'yolo', "model 'yolo'"), ('task', 'seg', "task 'seg'"), ('input_size', 500, 'input_size 500'),
    ('labels', ['persn'], "unknown \\['persn'\\]"), ('score_threshold', 1.5, 'score_threshold 1.5'),
    ('device', 'tpu', "device 'tpu'"), ('max_detections', 0, 'max_detections 0')])
def test_bad_config_fails_with_field_and_value(field, value, match):
    with pytest.raises(ConfigError, match=match):
        CenterNetDetector(CenterNetConfig(**{'model': 'mobilenetv2', 'num_threads': 0, field: value}))


def test_label_tables():
    assert len(COCO_CLASSES) == 80 and COCO_CLASSES[0] == 'person' and COCO_CLASSES[-1] == 'toothbrush'
    assert len(COCO_KEYPOINTS) == 17 and COCO_KEYPOINTS[:3] == ('nose', 'left_eye', 'right_eye')
    assert COCO_KEYPOINTS[-1] == 'right_ankle'


def test_bench_prints_table(capsys):
    from map_tracking.detection.bench import main
    before = torch.get_num_threads()
    try:
        assert main(['--configs', 'mobilenetv2', 'resdcn18:ctdet', '--input-size', '64', '--repeats', '1',
                     '--cameras', '1', '2', '--threads', '1']) == 0
    finally:
        torch.set_num_threads(before)
    out = capsys.readouterr().out
    assert 'torch ' + torch.__version__ in out and '(1 threads)' in out
    assert '| mobilenetv2 ctdet | 64 |' in out and '| resdcn18 ctdet | 64 | 2 |' in out
    assert '2 cams: Hz (img/s)' in out
