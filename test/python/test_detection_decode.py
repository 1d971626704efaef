"""Decoding of CenterNet outputs on hand-made heatmaps (map_tracking.detection.decode / centernet)."""
import numpy as np
import pytest
import torch

from map_tracking.detection.centernet import CenterNetConfig, CenterNetDetector
from map_tracking.detection.decode import ctdet_decode, multi_pose_decode, nms, topk
from map_tracking.detection.preprocess import affine_meta

H = W = 32


def maps(classes=3, wh=(6.0, 4.0), reg=(0.0, 0.0)):
    hm = torch.zeros(1, classes, H, W)
    whm = torch.zeros(1, 2, H, W)
    whm[0, 0], whm[0, 1] = wh
    regm = torch.zeros(1, 2, H, W)
    regm[0, 0], regm[0, 1] = reg
    return hm, whm, regm


def test_box_from_peak_size_and_offset_is_exact():
    hm, wh, reg = maps()
    hm[0, 0, 5, 10] = 0.9          # class 0 at x=10, y=5
    hm[0, 2, 15, 20] = 0.8         # class 2 at x=20, y=15
    wh[0, :, 5, 10] = torch.tensor([6.0, 4.0])
    wh[0, :, 15, 20] = torch.tensor([2.0, 8.0])
    reg[0, :, 5, 10] = torch.tensor([0.25, 0.5])
    reg[0, :, 15, 20] = torch.tensor([0.75, 0.0])
    boxes, scores, clses = ctdet_decode(hm, wh, reg, k=5)
    assert boxes.shape == (1, 5, 4)
    assert scores[0, :2].tolist() == pytest.approx([0.9, 0.8])
    assert clses[0, :2].tolist() == [0, 2]
    assert boxes[0, 0].tolist() == pytest.approx([10.25 - 3, 5.5 - 2, 10.25 + 3, 5.5 + 2])
    assert boxes[0, 1].tolist() == pytest.approx([20.75 - 1, 15 - 4, 20.75 + 1, 15 + 4])
    assert scores[0, 2:].tolist() == [0.0, 0.0, 0.0]


def test_nms_suppresses_neighbours_but_keeps_separate_peaks():
    hm, wh, reg = maps(classes=1)
    hm[0, 0, 5, 10] = 0.9
    hm[0, 0, 5, 11] = 0.85     # 8-neighbour of a higher peak: suppressed
    hm[0, 0, 6, 9] = 0.6       # diagonal neighbour: suppressed
    hm[0, 0, 5, 13] = 0.7      # two cells away: its 3x3 window holds no larger value, kept
    kept = nms(hm)
    assert kept[0, 0, 5, 11] == 0 and kept[0, 0, 6, 9] == 0
    assert kept[0, 0, 5, 10] == pytest.approx(0.9) and kept[0, 0, 5, 13] == pytest.approx(0.7)
    boxes, scores, _ = ctdet_decode(hm, wh, reg, k=3)
    assert scores[0].tolist() == pytest.approx([0.9, 0.7, 0.0])
    centres = ((boxes[0, :2, 0] + boxes[0, :2, 2]) / 2).tolist()
    assert centres == pytest.approx([10.0, 13.0])


def test_top_k_limit_and_order_over_all_classes():
    hm, wh, reg = maps(classes=4)
    rng = np.random.default_rng(3)
    values = rng.permutation(np.linspace(0.2, 0.95, 40))
    peaks = []
    for n, v in enumerate(values):       # 40 peaks on a grid of separated cells, spread over classes
        y, x, c = 2 + 3 * (n // 8), 2 + 3 * (n % 8), n % 4
        hm[0, c, y, x] = float(v)
        peaks.append((float(v), c, x, y))
    k = 10
    boxes, scores, clses = ctdet_decode(hm, wh, reg, k=k)
    best = sorted(peaks, reverse=True)[:k]
    assert scores.shape == (1, k)
    assert scores[0].tolist() == pytest.approx([p[0] for p in best])
    assert clses[0].tolist() == [p[1] for p in best]
    cx = ((boxes[0, :, 0] + boxes[0, :, 2]) / 2).tolist()
    assert cx == pytest.approx([p[2] for p in best])


def test_topk_smaller_grid_than_k():
    hm = torch.zeros(1, 2, 4, 4)
    hm[0, 1, 2, 3] = 0.5
    s, inds, clses, ys, xs = topk(hm, 100)     # 2 classes x 16 cells < 100: returns all 32
    assert s.shape == (1, 32) and s[0, 0] == pytest.approx(0.5)
    assert (clses[0, 0].item(), ys[0, 0].item(), xs[0, 0].item(), inds[0, 0].item()) == (1, 2, 3, 11)


def pose_maps():
    j = 17
    hm = torch.zeros(1, 1, H, W)
    wh = torch.zeros(1, 2, H, W)
    hps = torch.zeros(1, 2 * j, H, W)
    reg = torch.zeros(1, 2, H, W)
    hm_hp = torch.zeros(1, j, H, W)
    hp_off = torch.zeros(1, 2, H, W)
    hm[0, 0, 16, 16] = 0.9
    wh[0, :, 16, 16] = torch.tensor([10.0, 10.0])          # box [11, 11, 21, 21]
    reg[0, :, 16, 16] = torch.tensor([0.5, 0.25])          # box centre offset must NOT move the joints
    box = [11.5, 11.25, 21.5, 21.25]
    for n in range(j):                                     # every joint regressed to (18, 13)
        hps[0, 2 * n, 16, 16], hps[0, 2 * n + 1, 16, 16] = 2.0, -3.0
    return hm, wh, hps, reg, hm_hp, hp_off, box


def test_pose_keypoints_snap_to_nearest_hm_hp_peak_within_box():
    hm, wh, hps, reg, hm_hp, hp_off, box = pose_maps()
    # joint 0: nearest valid peak at (19, 13) with offset -> snapped; a farther peak at (15, 15);
    #          (18, 13) right on the regressed joint is a neighbour of the 0.5 peak: removed by NMS.
    hm_hp[0, 0, 13, 19] = 0.5
    hm_hp[0, 0, 13, 18] = 0.4
    hm_hp[0, 0, 15, 15] = 0.6
    hp_off[0, :, 13, 19] = torch.tensor([0.25, 0.5])
    # joint 1: the only peak is outside the box -> regressed kept
    hm_hp[0, 1, 25, 25] = 0.9
    # joint 2: inside the box but farther than 0.3 * max(w, h) = 3 -> regressed kept
    hm_hp[0, 2, 20, 12] = 0.9
    # joint 3: close but below the 0.1 peak threshold -> regressed kept
    hm_hp[0, 3, 13, 18] = 0.05
    # joint 4: no peak at all; hm_hp value at the regressed cell becomes its score
    boxes, scores, clses, kps, kp_scores = multi_pose_decode(hm, wh, hps, reg, hm_hp, hp_off, k=4)
    assert boxes[0, 0].tolist() == pytest.approx(box)
    assert scores[0, 0] == pytest.approx(0.9) and clses[0, 0] == 0
    assert kps.shape == (1, 4, 17, 2) and kp_scores.shape == (1, 4, 17)
    assert kps[0, 0, 0].tolist() == pytest.approx([19.25, 13.5])
    assert kp_scores[0, 0, 0] == pytest.approx(0.5)
    for n in (1, 2, 3, 4, 16):
        assert kps[0, 0, n].tolist() == pytest.approx([18.0, 13.0]), n
    assert kp_scores[0, 0, 3] == pytest.approx(0.05)      # hm_hp at the regressed cell
    assert kp_scores[0, 0, 4] == pytest.approx(0.0)


def test_pose_without_hm_hp_keeps_regressed_joints():
    hm, wh, hps, reg, _, _, _ = pose_maps()
    _, scores, _, kps, kp_scores = multi_pose_decode(hm, wh, hps, reg, None, None, k=2)
    assert kps[0, 0, 5].tolist() == pytest.approx([18.0, 13.0])
    assert kp_scores[0, 0, 5] == pytest.approx(scores[0, 0].item())


def logit(p):
    p = torch.as_tensor(p, dtype=torch.float32).clamp(1e-6, 1 - 1e-6)
    return torch.log(p / (1 - p))


@pytest.fixture(scope='module')
def detector():
    # A cheap model; only postprocess() is used, with hand-made head outputs for a 512 input (128 grid).
    return CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=512, score_threshold=0.3,
                                             num_threads=1))


def ctdet_outputs(peaks, g=128, classes=80):
    hm = torch.full((1, classes, g, g), -20.0)
    wh = torch.zeros(1, 2, g, g)
    reg = torch.zeros(1, 2, g, g)
    for p, c, x, y, w, h in peaks:
        hm[0, c, y, x] = logit(p)
        wh[0, :, y, x] = torch.tensor([w, h])
    return {'hm': hm, 'wh': wh, 'reg': reg}


def test_boxes_mapped_back_to_original_pixels(detector):
    meta = affine_meta(480, 640)                  # c = (320, 240), s = 640: 5 original px per grid cell
    out = ctdet_outputs([(0.9, 0, 64, 64, 10.0, 20.0), (0.5, 2, 70, 40, 4.0, 4.0), (0.2, 0, 20, 20, 4.0, 4.0)])
    dets = detector.postprocess(out, [meta])[0]
    assert [d.label for d in dets] == ['person', 'car']            # 0.2 is below score_threshold 0.3
    assert dets[0].box == pytest.approx((320 - 25, 240 - 50, 320 + 25, 240 + 50))
    assert dets[0].score == pytest.approx(0.9, abs=1e-5) and dets[0].class_id == 0
    assert dets[0].keypoints is None
    assert dets[1].box == pytest.approx((320 + 6 * 5 - 10, 240 - 24 * 5 - 10, 320 + 6 * 5 + 10, 240 - 24 * 5 + 10))


def test_labels_filter_keeps_only_requested_classes():
    det = CenterNetDetector(CenterNetConfig(model='mobilenetv2', input_size=512, score_threshold=0.3,
                                            labels=['person', 'dog'], max_detections=2, num_threads=1))
    # Three strong cars would fill a top-2 over all classes; the filter restricts top-K to the kept ones.
    out = ctdet_outputs([(0.95, 2, 10, 10, 4, 4), (0.94, 2, 30, 10, 4, 4), (0.93, 2, 50, 10, 4, 4),
                         (0.6, 0, 64, 64, 4, 4), (0.5, 16, 90, 90, 4, 4)])
    dets = det.postprocess(out, [affine_meta(512, 512)])[0]
    assert [(d.label, d.class_id) for d in dets] == [('person', 0), ('dog', 16)]


def test_pose_keypoints_mapped_back_to_original_pixels():
    det = CenterNetDetector(CenterNetConfig(model='mobilenetv2', task='multi_pose', input_size=128,
                                            score_threshold=0.3, num_threads=1))
    hm, wh, hps, reg, hm_hp, hp_off, box = pose_maps()       # 32 grid = 128 input / 4
    hm_hp[0, 0, 13, 19] = 0.5
    hp_off[0, :, 13, 19] = torch.tensor([0.25, 0.5])
    out = {'hm': logit(hm), 'wh': wh, 'hps': hps, 'reg': reg, 'hm_hp': logit(hm_hp), 'hp_offset': hp_off}
    meta = affine_meta(64, 320)       # c = (160, 32), s = 320: 10 px per grid cell, grid centre 16
    dets = det.postprocess(out, [meta])[0]
    assert len(dets) == 1 and dets[0].label == 'person'
    to_px = lambda x, y: (160 + (x - 16) * 10, 32 + (y - 16) * 10)   # noqa: E731
    assert dets[0].box == pytest.approx(to_px(box[0], box[1]) + to_px(box[2], box[3]), abs=1e-3)
    kp = dets[0].keypoints
    assert kp.shape == (17, 3) and kp.dtype == np.float32
    assert kp[0].tolist() == pytest.approx(list(to_px(19.25, 13.5)) + [0.5], abs=1e-3)
    assert kp[1, :2].tolist() == pytest.approx(list(to_px(18, 13)), abs=1e-3)


# ---------------------------------------------------------------- flip test (~flip_test)
def test_flip_merge_averages_probabilities_and_sizes_with_the_mirror_and_keeps_the_offsets():
    from map_tracking.detection.centernet import flip_merge
    g = 8
    hm = torch.full((2, 1, g, g), -20.0)
    hm[0, 0, 2, 1] = logit(0.8)             # the frame: a peak at x = 1
    hm[1, 0, 2, g - 2] = logit(0.4)         # its mirror image: the same place, mirrored (x = g - 2)
    wh = torch.zeros(2, 2, g, g)
    wh[0, :, 2, 1] = torch.tensor([4.0, 8.0])
    wh[1, :, 2, g - 2] = torch.tensor([6.0, 10.0])
    reg = torch.rand(2, 2, g, g)
    out = flip_merge({'hm': hm, 'wh': wh, 'reg': reg}, 1)
    assert float(out['hm'][0, 0, 2, 1].sigmoid()) == pytest.approx(0.6, abs=1e-5)
    assert out['wh'][0, :, 2, 1].tolist() == [5.0, 9.0]
    assert torch.equal(out['reg'], reg[:1])
    # negative control: the mirror's peak is not left where it lies in the mirror image
    assert float(out['hm'][0, 0, 2, g - 2].sigmoid()) < 1e-5


def test_flip_test_detector_sees_a_frame_and_its_mirror_image_alike():
    common = dict(model='mobilenetv2', input_size=128, score_threshold=0.0, num_threads=1, num_classes=1)
    torch.manual_seed(0)
    plain = CenterNetDetector(CenterNetConfig(**common))
    flip = CenterNetDetector(CenterNetConfig(flip_test=True, **common))
    with torch.no_grad():                     # a network whose heads respond to where things are
        for param in plain.model.parameters():
            param.add_(0.05 * torch.randn_like(param))
    flip.model.load_state_dict(plain.model.state_dict())
    x = torch.randn(2, 3, 128, 128)
    hm = lambda det, t: det.forward(t)['hm'].sigmoid()                          # noqa: E731
    merged = hm(flip, x)
    expected = 0.5 * (hm(plain, x) + hm(plain, x.flip(3)).flip(3))
    assert merged.shape == (2, 1, 32, 32) and torch.allclose(merged, expected, atol=1e-5)
    assert torch.allclose(hm(flip, x.flip(3)), merged.flip(3), atol=1e-5)       # mirror-symmetric by construction
    assert not torch.allclose(hm(plain, x.flip(3)), hm(plain, x).flip(3), atol=1e-3)   # the plain network is not
    assert len(flip.detect([np.zeros((96, 128, 3), np.uint8)])) == 1


def test_flip_merge_mirrors_the_keypoints_and_swaps_left_and_right():
    from map_tracking.detection.centernet import flip_merge
    g, n = 8, 1
    out = {'hm': torch.full((2, 1, g, g), -20.0), 'wh': torch.zeros(2, 2, g, g),
           'hps': torch.zeros(2, 34, g, g), 'hm_hp': torch.full((2, 17, g, g), -20.0),
           'reg': torch.zeros(2, 2, g, g), 'hp_offset': torch.rand(2, 2, g, g)}
    out['hps'][1, 10:12, 2, g - 2] = torch.tensor([3.0, 2.0])     # the mirror: left shoulder (5) 3 px right, 2 down
    out['hm_hp'][1, 5, 2, g - 2] = logit(0.8)
    merged = flip_merge(out, n)
    assert merged['hps'][0, 12:14, 2, 1].tolist() == [-1.5, 1.0]   # the frame's right shoulder (6): 3 px left
    assert merged['hps'][0, 10:12, 2, 1].tolist() == [0.0, 0.0]
    assert float(merged['hm_hp'][0, 6, 2, 1].sigmoid()) == pytest.approx(0.4, abs=1e-5)
    assert float(merged['hm_hp'][0, 5, 2, 1].sigmoid()) < 1e-5
    assert torch.equal(merged['hp_offset'], out['hp_offset'][:1])


def test_flip_test_pose_detector_is_mirror_symmetric_in_its_keypoints():
    from map_tracking.detection.labels import COCO_KEYPOINT_FLIP_PAIRS
    common = dict(model='mobilenetv2', task='multi_pose', input_size=128, score_threshold=0.0, num_threads=1)
    torch.manual_seed(1)
    plain = CenterNetDetector(CenterNetConfig(**common))
    with torch.no_grad():
        for param in plain.model.parameters():
            param.add_(0.05 * torch.randn_like(param))
    flip = CenterNetDetector(CenterNetConfig(flip_test=True, **common))
    flip.model.load_state_dict(plain.model.state_dict())
    x = torch.randn(1, 3, 128, 128)
    order = list(range(17))
    for a, b in COCO_KEYPOINT_FLIP_PAIRS:
        order[a], order[b] = order[b], order[a]

    def mirrored(hps):                       # what a frame's keypoint displacements are in its mirror image
        m = hps.flip(3).reshape(1, 17, 2, 32, 32)[:, order].clone()
        m[:, :, 0] *= -1
        return m.reshape(1, 34, 32, 32)
    a, b = flip.forward(x), flip.forward(x.flip(3))
    assert torch.allclose(b['hps'], mirrored(a['hps']), atol=1e-4)
    assert torch.allclose(b['hm_hp'].sigmoid(), a['hm_hp'].sigmoid().flip(3)[:, order], atol=1e-5)
    pa, pb = plain.forward(x), plain.forward(x.flip(3))
    assert not torch.allclose(pb['hps'], mirrored(pa['hps']), atol=1e-2)   # negative control: the plain network
    assert len(flip.detect([np.zeros((96, 128, 3), np.uint8)])[0]) > 0


def test_flip_test_parameter_reaches_the_detector_config():
    from map_tracking.detection.pipeline import detector_params
    for task in ('ctdet', 'multi_pose'):
        assert detector_params({'weights': 'random', 'model': 'mobilenetv2', 'task': task,
                                'flip_test': True}).centernet['flip_test']
    assert not detector_params({'weights': 'random', 'model': 'mobilenetv2'}).centernet['flip_test']
