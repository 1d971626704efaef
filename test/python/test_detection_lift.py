"""3D lift against hand-computed geometry, and the per-batch pipeline with a stand-in detector."""
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pytest

from map_tracking.detection.lift import (DepthLifter, Intrinsics, LiftConfig, LiftError, depth_to_metres)
from map_tracking.detection.pipeline import (DetectionPipeline, FrameInput, PipelineConfig, annotate,
                                             frame_problem, image_from_buffer)
from map_tracking.detection.embedding import HistogramEmbedder

FX, FY, CX, CY = 500.0, 520.0, 320.0, 240.0
K = np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
W, H = 640, 480


def plane(z: float, encoding: str) -> np.ndarray:
    if encoding == '16UC1':
        return np.full((H, W), int(round(z * 1000)), np.uint16)
    return np.full((H, W), z, np.float32)


def expected(u, v, z):
    return np.array([(u - CX) * z / FX, (v - CY) * z / FY, z])


# -- depth conversion ------------------------------------------------------------------------------------
def test_16uc1_is_millimetres_with_zero_invalid():
    d = np.array([[0, 1500], [3000, 65535]], np.uint16)
    m = depth_to_metres(d, '16UC1')
    assert np.isnan(m[0, 0])
    np.testing.assert_allclose(m[0, 1], 1.5)
    np.testing.assert_allclose(m[1, 0], 3.0)


def test_32fc1_is_metres_with_nan_inf_and_nonpositive_invalid():
    d = np.array([[np.nan, 2.5], [np.inf, -1.0], [0.0, 0.7]], np.float32)
    m = depth_to_metres(d, '32FC1')
    assert np.isnan(m[[0, 1, 1, 2], [0, 0, 1, 0]]).all()
    np.testing.assert_allclose(m[[0, 2], [1, 1]], [2.5, 0.7])


def test_bad_depth_encoding_or_dtype_raises():
    with pytest.raises(LiftError, match='unsupported depth encoding'):
        depth_to_metres(np.zeros((2, 2), np.uint16), 'mono8')
    with pytest.raises(LiftError, match='uint16'):
        depth_to_metres(np.zeros((2, 2), np.float32), '16UC1')


# -- registered lift -------------------------------------------------------------------------------------
@pytest.mark.parametrize('encoding', ['16UC1', '32FC1'])
@pytest.mark.parametrize('box', [(300, 200, 340, 300), (10, 20, 110, 220), (500, 400, 600, 470)])
def test_plane_backprojects_box_centre(encoding, box):
    lifter = DepthLifter(LiftConfig(), depth_to_metres(plane(3.0, encoding), encoding), K)
    p = lifter.lift_box(box)
    u, v = 0.5 * (box[0] + box[2]), 0.5 * (box[1] + box[3])
    np.testing.assert_allclose(p.position, expected(u, v, 3.0), atol=1e-6)


@pytest.mark.parametrize('encoding', ['16UC1', '32FC1'])
def test_median_ignores_holes(encoding):
    depth = plane(2.0, encoding)
    # Window of the box below: side = 0.2 * 50 = 10 -> 11 px around (320, 240). Holes and a few far outliers.
    invalid = 0 if encoding == '16UC1' else np.nan
    depth[235:246, 315:326][::2, ::2] = invalid          # 36 of 121 pixels invalid
    depth[240, 316:320] = 9000 if encoding == '16UC1' else 9.0   # 4 outliers
    lifter = DepthLifter(LiftConfig(), depth_to_metres(depth, encoding), K)
    box = (295, 215, 345, 265)
    assert lifter.box_window(box) == 11
    p = lifter.lift_box(box)
    np.testing.assert_allclose(p.position, expected(320, 240, 2.0), atol=1e-6)
    assert p.depth_pixels == 121 - 36


def test_median_of_two_depths_is_the_majority_depth():
    depth = np.full((H, W), 4.0, np.float32)
    depth[230:251, 310:331] = 1.5   # 21 x 21 object core
    lifter = DepthLifter(LiftConfig(window_fraction=0.2, window_max=31), depth, K)
    box = (270, 190, 370, 290)       # 100 px box -> 21 px window: all object
    assert lifter.box_window(box) == 21
    assert lifter.lift_box(box).position[2] == pytest.approx(1.5)
    # A 4x larger window sees mostly background.
    lifter = DepthLifter(LiftConfig(window_fraction=0.8, window_max=81), depth, K)
    assert lifter.box_window(box) == 81
    assert lifter.lift_box(box).position[2] == pytest.approx(4.0)


def test_window_scales_with_box_and_is_clamped_and_odd():
    lifter = DepthLifter(LiftConfig(window_fraction=0.2, window_min=3, window_max=31), plane(1.0, '32FC1'), K)
    assert lifter.box_window((0, 0, 5, 400)) == 3        # 1 px -> min 3
    assert lifter.box_window((0, 0, 60, 400)) == 13      # 12 -> odd 13
    assert lifter.box_window((0, 0, 400, 400)) == 31     # 80 -> max 31


@pytest.mark.parametrize('encoding', ['16UC1', '32FC1'])
def test_no_valid_depth_gives_no_position(encoding):
    depth = plane(2.0, encoding)
    depth[200:281, 280:361] = 0 if encoding == '16UC1' else np.nan
    lifter = DepthLifter(LiftConfig(), depth_to_metres(depth, encoding), K)
    p = lifter.lift_box((300, 220, 340, 260))
    assert not p.valid and p.position is None and p.covariance is None


def test_out_of_range_depth_is_invalid_and_box_outside_image_gives_nothing():
    lifter = DepthLifter(LiftConfig(min_depth=0.3, max_depth=10.0), plane(12.0, '32FC1'), K)
    assert not lifter.lift_box((300, 220, 340, 260)).valid
    lifter = DepthLifter(LiftConfig(), plane(2.0, '32FC1'), K)
    assert not lifter.lift_box((700, 500, 760, 560)).valid
    # A box centre just inside the border uses the part of the window inside the image.
    p = lifter.lift_box((630, 470, 650, 490))
    np.testing.assert_allclose(p.position, expected(640, 480, 2.0))


def test_min_valid_fraction():
    depth = plane(2.0, '32FC1')
    depth[235:246, 315:326] = np.nan
    depth[240, 320] = 2.0                      # one valid pixel of 121
    box = (295, 215, 345, 265)
    assert DepthLifter(LiftConfig(), depth, K).lift_box(box).valid
    assert not DepthLifter(LiftConfig(min_valid_fraction=0.1), depth, K).lift_box(box).valid


def test_covariance_from_noise_model():
    cfg = LiftConfig(noise_a=0.01, noise_b=0.002, pixel_sigma=2.0)
    for z in (1.0, 3.0, 6.0):
        lifter = DepthLifter(cfg, plane(z, '32FC1'), K)
        # At the principal point x, y and z decouple.
        p = lifter.lift_box((CX - 20, CY - 20, CX + 20, CY + 20))
        sigma_z = 0.01 + 0.002 * z * z
        np.testing.assert_allclose(np.diag(p.covariance), [(2.0 * z / FX) ** 2, (2.0 * z / FY) ** 2, sigma_z ** 2])
        np.testing.assert_allclose(p.covariance - np.diag(np.diag(p.covariance)), 0, atol=1e-15)
        # Off axis: x correlates with z, still symmetric positive definite.
        q = lifter.lift_box((500, 400, 540, 440))
        assert q.covariance[0, 2] > 0 and q.covariance[1, 2] > 0
        u, v = 520.0, 420.0
        J = np.array([[z / FX, 0, (u - CX) / FX], [0, z / FY, (v - CY) / FY], [0, 0, 1]])
        np.testing.assert_allclose(q.covariance, J @ np.diag([4.0, 4.0, sigma_z ** 2]) @ J.T, rtol=1e-12)
        np.testing.assert_allclose(q.covariance, q.covariance.T)
        assert np.all(np.linalg.eigvalsh(q.covariance) > 0)
    # sigma_z grows with z^2.
    var = [DepthLifter(cfg, plane(z, '32FC1'), K).lift_box((300, 220, 340, 260)).covariance[2, 2]
           for z in (1, 2, 4)]
    assert var[0] < var[1] < var[2]


def test_keypoints_are_lifted_the_same_way():
    depth = plane(2.5, '32FC1')
    depth[100:110, 100:110] = np.nan
    lifter = DepthLifter(LiftConfig(keypoint_window=5), depth, K)
    uv = np.array([[320.0, 240.0], [104.0, 104.0], [400.0, 300.0]])
    pos, valid, _ = lifter.lift_points(uv, use=np.array([True, True, False]))
    assert valid.tolist() == [True, False, False]
    np.testing.assert_allclose(pos[0], expected(320, 240, 2.5))
    np.testing.assert_allclose(pos[1:], 0)


def test_bad_intrinsics_raise():
    for bad in (np.zeros(9), [np.nan, 0, 1, 0, 1, 1, 0, 0, 1], [500, 0, 320, 0, -5, 240, 0, 0, 1]):
        with pytest.raises(LiftError):
            Intrinsics.from_K(bad)


# -- unregistered lift -----------------------------------------------------------------------------------
def render_depth(T_dc: np.ndarray, K_d: np.ndarray, depth_of_colour_point) -> np.ndarray:
    """Depth image of the depth camera for a scene given as a function colour-frame (x, y) -> z on planes
    z = const (a piecewise fronto-parallel scene in the colour frame); solved per pixel by fixed point."""
    T_cd = np.linalg.inv(T_dc)
    fx, fy, cx, cy = K_d[0, 0], K_d[1, 1], K_d[0, 2], K_d[1, 2]
    vv, uu = np.mgrid[0:H, 0:W].astype(np.float64) + 0.5
    rays = np.stack([(uu - cx) / fx, (vv - cy) / fy, np.ones_like(uu)], -1)       # depth frame, z = 1
    dirs = rays @ T_cd[:3, :3].T                                                  # colour frame
    origin = T_cd[:3, 3]
    out = np.full((H, W), np.nan, np.float32)
    for z_plane in sorted(set(depth_of_colour_point(None, None))):   # nearest plane first
        s = (z_plane - origin[2]) / dirs[..., 2]                     # depth-frame z of the hit
        pts = origin + dirs * s[..., None]
        hit = np.isnan(out) & (depth_of_colour_point(pts[..., 0], pts[..., 1]) == z_plane) & (s > 0)
        out[hit] = s[hit]
    return out


def scene(x, y):
    """A 0.4 m square at z = 1.5 m in front of a wall at z = 4 m (colour frame)."""
    if x is None:
        return [1.5, 4.0]
    return np.where((np.abs(x) < 0.2) & (np.abs(y) < 0.2), 1.5, 4.0)


def translation(tx, ty=0.0, tz=0.0):
    T = np.eye(4)
    T[:3, 3] = [tx, ty, tz]
    return T


def test_unregistered_translation_finds_the_object_through_parallax():
    # Depth camera 0.5 m to the right of the colour camera (exaggerated baseline): p_d = p_c - (0.5, 0, 0).
    T_dc = translation(-0.5)
    K_d = np.array([[450.0, 0, 330.0], [0, 450.0, 250.0], [0, 0, 1]])
    depth = render_depth(T_dc, K_d, scene)
    box = (CX - 40, CY - 40, CX + 40, CY + 40)   # the square's image in the colour camera
    lifter = DepthLifter(LiftConfig(), depth, K, K_d, T_dc)
    np.testing.assert_allclose(lifter.lift_box(box).position, expected(CX, CY, 1.5), atol=1e-3)
    # Treating the same depth image as registered reads the wall: the extrinsic matters.
    assert DepthLifter(LiftConfig(), depth, K).lift_box(box).position[2] == pytest.approx(4.0)


def test_unregistered_rotation_and_translation_on_a_plane():
    a = np.deg2rad(8.0)
    T_dc = np.eye(4)
    T_dc[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T_dc[:3, 3] = [-0.05, 0.01, 0.02]
    K_d = np.array([[480.0, 0, 320.0], [0, 480.0, 240.0], [0, 0, 1]])
    depth = render_depth(T_dc, K_d, lambda x, y: [3.0] if x is None else np.full(np.shape(x), 3.0))
    lifter = DepthLifter(LiftConfig(), depth, K, K_d, T_dc)
    for u, v in ((CX, CY), (200.0, 150.0), (450.0, 330.0)):
        p = lifter.lift_box((u - 30, v - 30, u + 30, v + 30))
        np.testing.assert_allclose(p.position, expected(u, v, 3.0), atol=5e-3)


def test_bad_extrinsic_raises():
    with pytest.raises(LiftError, match='4x4'):
        DepthLifter(LiftConfig(), plane(2.0, '32FC1'), K, K, np.eye(3))
    T = np.eye(4)
    T[0, 0] = 2.0
    with pytest.raises(LiftError, match='rotation'):
        DepthLifter(LiftConfig(), plane(2.0, '32FC1'), K, K, T)


def test_lift_config_validation_names_the_key():
    with pytest.raises(LiftError, match='window_fraction'):
        LiftConfig(window_fraction=0).validate()
    with pytest.raises(LiftError, match='noise_a \\+ noise_b'):
        LiftConfig(noise_a=0, noise_b=0).validate()


# -- image buffers ---------------------------------------------------------------------------------------
def test_image_from_buffer_encodings_and_padding():
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    padded = np.zeros((2, 12), np.uint8)
    padded[:, :9] = rgb.reshape(2, 9)
    np.testing.assert_array_equal(image_from_buffer('rgb8', 2, 3, 12, padded.tobytes()), rgb)
    np.testing.assert_array_equal(image_from_buffer('bgr8', 2, 3, 9, rgb.tobytes()), rgb[:, :, ::-1])
    d16 = np.array([[1, 2], [3, 65535]], np.uint16)
    np.testing.assert_array_equal(image_from_buffer('16UC1', 2, 2, 4, d16.tobytes()), d16)
    np.testing.assert_array_equal(image_from_buffer('16UC1', 2, 2, 4, d16.astype('>u2').tobytes(), True), d16)
    d32 = np.array([[1.5, np.nan]], np.float32)
    np.testing.assert_array_equal(image_from_buffer('32FC1', 1, 2, 8, d32.tobytes()), d32)
    with pytest.raises(ValueError, match='unsupported'):
        image_from_buffer('mono16', 1, 1, 2, b'\0\0')
    with pytest.raises(ValueError, match='too short'):
        image_from_buffer('rgb8', 2, 2, 6, b'\0' * 6)


# -- pipeline with a stand-in detector -------------------------------------------------------------------
@dataclass
class Det:
    """Same fields as centernet.Detection2D (the pipeline only reads attributes)."""
    box: tuple
    score: float
    class_id: int
    label: str
    keypoints: Optional[np.ndarray] = None


class StandInDetector:
    """Returns the given boxes for every image and records the batches it was called with."""

    def __init__(self, per_image):
        self.per_image = per_image
        self.calls = []
        self.last_timing = {}

    def detect(self, images):
        self.calls.append([im.shape for im in images])
        self.last_timing = {'preprocess': 0.001, 'inference': 0.002, 'postprocess': 0.003}
        return [list(self.per_image) for _ in images]


def frame(camera='front', encoding='32FC1', z=3.0, **kw):
    color = np.zeros((H, W, 3), np.uint8)
    color[:240] = (200, 30, 30)
    color[240:] = (30, 30, 200)
    args = dict(camera=camera, stamp=12.5, color=color, depth=plane(z, encoding), depth_encoding=encoding,
                color_K=K.reshape(-1), depth_K=K.reshape(-1), color_frame_id=f'{camera}_optical',
                depth_frame_id=f'{camera}_optical')
    args.update(kw)
    return FrameInput(**args)


BOXES = [Det((280, 140, 360, 340), 0.9, 0, 'person'), Det((20, 20, 60, 100), 0.5, 56, 'chair')]


def test_pipeline_runs_one_batch_and_lifts_every_frame():
    det = StandInDetector(BOXES)
    pipe = DetectionPipeline(det, PipelineConfig(crop_size=(32, 64)), HistogramEmbedder())
    frames = [frame('a', '32FC1', 3.0), frame('b', '16UC1', 2.0), frame('c', '32FC1', 1.0)]
    results = pipe.process(frames)
    assert len(det.calls) == 1 and len(det.calls[0]) == 3      # one forward pass for the whole batch
    assert [r.camera for r in results] == ['a', 'b', 'c']
    for r, z in zip(results, (3.0, 2.0, 1.0)):
        assert r.problem is None and r.frame_id == f'{r.camera}_optical' and r.stamp == 12.5
        assert len(r.objects) == 2
        np.testing.assert_allclose(r.objects[0].position, expected(320, 240, z), atol=1e-6)
        np.testing.assert_allclose(r.objects[1].position, expected(40, 60, z), atol=1e-6)
        for o in r.objects:
            assert o.crop.shape == (64, 32, 3) and o.crop.dtype == np.uint8
            assert o.embedding.shape == (256,) and np.linalg.norm(o.embedding) == pytest.approx(1.0, abs=1e-5)
            assert np.all(np.linalg.eigvalsh(o.covariance) > 0)
        assert {'preprocess', 'inference', 'postprocess', 'lift', 'crops', 'embed'} <= set(r.timings)


@pytest.mark.parametrize('bad, reason', [
    (dict(depth_encoding='mono8'), 'unsupported depth encoding'),
    (dict(depth=np.zeros((240, 320), np.float32)), 'differ in size'),
    (dict(color_K=np.zeros(9)), 'colour intrinsics'),
    (dict(depth_K=np.full(9, np.nan)), 'depth intrinsics'),
    (dict(depth=np.full((H, W), np.nan, np.float32)), 'no valid pixel'),
    (dict(depth=np.zeros((H, W), np.uint16), depth_encoding='16UC1'), 'no valid pixel'),
    (dict(depth=np.zeros((H, W), np.uint16)), 'float32'),
    (dict(color=np.zeros((H, W), np.uint8)), 'colour image'),
    (dict(depth_frame_id='depth_optical'), 'extrinsic'),
])
def test_bad_frames_are_reported_and_not_detected(bad, reason):
    det = StandInDetector(BOXES)
    results = DetectionPipeline(det).process([frame('good'), frame('bad', **bad)])
    assert results[0].problem is None and len(results[0].objects) == 2
    assert reason in results[1].problem and results[1].objects == []
    assert len(det.calls) == 1 and len(det.calls[0]) == 1


def test_all_bad_frames_skip_the_detector():
    det = StandInDetector(BOXES)
    results = DetectionPipeline(det).process([frame(color_K=np.zeros(9))])
    assert results[0].problem and det.calls == []


def test_detection_without_depth_dropped_or_flagged():
    depth = plane(3.0, '32FC1')
    depth[:120, :120] = np.nan                        # the chair's centre (40, 60) has no depth
    drop = DetectionPipeline(StandInDetector(BOXES), PipelineConfig(drop_without_depth=True))
    r = drop.process([frame(depth=depth)])[0]
    assert [o.detection.label for o in r.objects] == ['person'] and r.dropped_without_depth == 1
    flag = DetectionPipeline(StandInDetector(BOXES), PipelineConfig(drop_without_depth=False))
    r = flag.process([frame(depth=depth)])[0]
    assert [o.detection.label for o in r.objects] == ['person', 'chair'] and r.flagged_without_depth == 1
    assert r.objects[1].position is None and r.objects[1].covariance is None


def test_pose_detections_get_keypoints_and_torso_direction():
    # A person facing the camera at 3 m: the left shoulder appears on the image right.
    kps = np.zeros((17, 3), np.float32)
    kps[:, 2] = 0.05                                   # not seen
    kps[0] = (320, 150, 0.9)                           # nose
    kps[5] = (350, 190, 0.9)                           # left shoulder
    kps[6] = (290, 190, 0.9)                           # right shoulder
    person = Det((260, 120, 380, 400), 0.8, 0, 'person', kps)
    r = DetectionPipeline(StandInDetector([person]), PipelineConfig(crop_size=(0, 0))).process([frame()])[0]
    o = r.objects[0]
    assert o.keypoints_valid.tolist() == [True] + [False] * 4 + [True, True] + [False] * 10
    np.testing.assert_allclose(o.keypoints_3d[5], expected(350, 190, 3.0), atol=1e-6)
    from map_tracking.detection.pose import rotate
    np.testing.assert_allclose(rotate(o.orientation, [1, 0, 0]), [0, 0, -1], atol=1e-9)   # towards camera
    assert o.crop is None and o.embedding is None


def test_annotate_draws_on_a_copy():
    r = DetectionPipeline(StandInDetector(BOXES)).process([frame()])[0]
    img = frame().color
    out = annotate(img, r)
    assert out.shape == img.shape and not np.array_equal(out, img)
    assert np.array_equal(img, frame().color)


def test_frame_problem_none_for_a_good_frame():
    assert frame_problem(frame()) is None


# -- node parameters -------------------------------------------------------------------------------------
def test_detector_params_defaults_and_random_weights():
    from map_tracking.detection.pipeline import detector_params
    p = detector_params({'weights': 'random', 'seed': 4, 'labels': ['person'], 'crop_size': [0, 0]})
    assert p.random_weights and p.centernet['weights'] is None and p.seed == 4
    assert p.centernet['labels'] == ['person'] and p.pipeline.crop_size == (0, 0)
    assert p.pipeline.lift.window_fraction == 0.2 and p.embedder == 'histogram'
    p = detector_params({'weights': '/x/ctdet_coco_resdcn18.pth', 'depth_noise_b': 0.01, 'batch_timeout': 0})
    assert not p.random_weights and p.centernet['weights'] == '/x/ctdet_coco_resdcn18.pth'
    assert p.pipeline.lift.noise_b == 0.01 and p.batch_timeout == 0.0
    assert p.max_image_pixels == 4096 * 4096
    assert detector_params({'weights': 'random', 'max_image_pixels': 1000}).max_image_pixels == 1000


@pytest.mark.parametrize('params, key', [
    ({}, '~weights'),
    ({'weights': 'random', 'input_size': 100}, '~input_size'),
    ({'weights': 'random', 'score_threshold': 1.5}, '~score_threshold'),
    ({'weights': 'random', 'crop_size': [64]}, '~crop_size'),
    ({'weights': 'random', 'embedder': 'cnn'}, '~embedder_weights'),
    ({'weights': 'random', 'embedder': 'sift'}, '~embedder'),
    ({'weights': 'random', 'depth_window': 0}, '~depth_window'),
    ({'weights': 'random', 'depth_window_min': 9, 'depth_window_max': 5}, 'window_max'),
    ({'weights': 'random', 'drop_without_depth': 'yes'}, '~drop_without_depth'),
    ({'weights': 'random', 'device': 'tpu'}, '~device'),
    ({'weights': 'random', 'runtime': 'onnx'}, '~runtime'),
    ({'weights': 'random', 'fp16': True}, '~fp16'),
    ({'weights': 'random', 'channels_last': 'yes'}, '~channels_last'),
    ({'weights': 'random', 'lift_mode': 'stereo'}, '~lift_mode'),
    ({'weights': 'random', 'ground_frame': ''}, '~ground_frame'),
    ({'weights': 'random', 'ground_height_sigma': 0}, '~ground_height_sigma'),
    ({'weights': 'random', 'ground_max_range': -1}, '~ground_max_range'),
    ({'weights': 'random', 'labels': 'person,chair'.split(',') + [3]}, '~labels'),
    ({'weights': 'random', 'max_image_pixels': 0}, '~max_image_pixels'),
])
def test_detector_params_errors_name_the_key(params, key):
    from map_tracking.detection.pipeline import ConfigError, detector_params
    with pytest.raises(ConfigError, match=key.replace('~', '~?')):
        detector_params(params)


# -- with the real (random-weight) CenterNet ---------------------------------------------------------------
def test_pipeline_with_centernet_runs_one_forward_pass_for_the_batch():
    torch = pytest.importorskip('torch')
    centernet = pytest.importorskip('map_tracking.detection.centernet',
                                    reason='centernet.py (the other half of issue 4) is not importable')
    torch.manual_seed(0)
    det = centernet.CenterNetDetector(centernet.CenterNetConfig(
        model='resdcn18', weights=None, input_size=64, score_threshold=0.0, max_detections=5, num_threads=1))
    calls = []
    forward = det.model.forward
    det.model.forward = lambda x: calls.append(tuple(x.shape)) or forward(x)
    frames = [frame('a', '32FC1', 3.0), frame('b', '16UC1', 2.0), frame('c', '32FC1', 1.0)]
    results = DetectionPipeline(det, PipelineConfig(), HistogramEmbedder()).process(frames)
    assert len(calls) == 1 and calls[0][0] == 3
    for r, z in zip(results, (3.0, 2.0, 1.0)):
        assert r.problem is None and len(r.objects) > 0
        for o in r.objects:
            x1, y1, x2, y2 = o.detection.box
            np.testing.assert_allclose(o.position, expected(0.5 * (x1 + x2), 0.5 * (y1 + y2), z), atol=1e-6)


def test_vectorised_keypoint_lift_equals_the_per_pixel_lift():
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.5, 6.0, (H, W)).astype(np.float32)
    depth[rng.random((H, W)) < 0.4] = np.nan
    depth[50:80, 50:80] = np.nan
    lifter = DepthLifter(LiftConfig(keypoint_window=5, min_valid_fraction=0.2), depth, K)
    uv = np.column_stack([rng.uniform(-5, W + 5, 300), rng.uniform(-5, H + 5, 300)])
    uv[:5] = [[64, 64], [0, 0], [W - 0.5, H - 0.5], [np.nan, 10], [W + 3, 10]]
    use = rng.random(300) < 0.9
    pos, valid, points = lifter.lift_points(uv, use)
    assert 50 < valid.sum() < 300 and not valid[[0, 3, 4]].any()
    for i, (u, v) in enumerate(uv):
        ref = lifter.lift_pixel(u, v, 5) if use[i] else None
        if ref is None or not ref.valid:
            assert not valid[i] and not points[i].valid
        else:
            assert valid[i]
            np.testing.assert_allclose(pos[i], ref.position)
            np.testing.assert_allclose(points[i].covariance, ref.covariance)
            assert points[i].depth_pixels == ref.depth_pixels


def test_every_documented_parameter_is_known_and_the_yaml_loads():
    import os
    import yaml
    from map_tracking.detection.pipeline import PARAM_KEYS, detector_params
    path = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'detector.yaml')
    with open(path) as f:
        params = yaml.safe_load(f)
    assert sorted(params) == sorted(PARAM_KEYS)
    p = detector_params(params)           # the shipped yaml names the shipped weights, relative to the package
    assert os.path.isfile(p.centernet['weights']) and p.centernet['model'] == 'mobilenetv2'
    assert p.centernet['weights'].endswith(os.path.join('models', 'centernet_mobilenetv2_person.pth'))
    assert p.centernet['input_size'] % 32 == 0 and p.batch_timeout == 0.05
    if p.embedder == 'cnn':
        assert os.path.isfile(p.embedder_weights)
    params['weights'] = ''
    with pytest.raises(Exception, match='~weights: not set'):
        detector_params(params)           # no weights: the node must say so


def test_relative_weights_resolve_against_the_package_and_absolute_ones_stay(tmp_path):
    from map_tracking.detection.pipeline import detector_params
    p = detector_params({'weights': 'models/x.pth', 'embedder': 'cnn', 'embedder_weights': 'models/r.pt'},
                        str(tmp_path))
    assert p.centernet['weights'] == str(tmp_path / 'models' / 'x.pth')
    assert p.embedder_weights == str(tmp_path / 'models' / 'r.pt')
    p = detector_params({'weights': '/abs/w.pth'}, str(tmp_path))
    assert p.centernet['weights'] == '/abs/w.pth'
    assert detector_params({'weights': 'random'}, str(tmp_path)).random_weights


def test_batch_window_closes_early_once_every_streaming_camera_has_a_frame():
    from map_tracking.detection.pipeline import batch_window_closed
    seen = {'a': 9.5, 'b': 9.8, 'old': 5.0}          # 'old' last sent 5 s ago: not streaming
    assert not batch_window_closed(10.0, 10.05, seen, {'a'}, True)     # b is streaming: wait for it
    assert batch_window_closed(10.0, 10.05, seen, {'a', 'b'}, True)    # every streaming camera is in
    assert batch_window_closed(10.0, 10.05, {'a': 10.0}, {'a'}, True)  # one camera: no wait
    assert not batch_window_closed(10.0, 10.05, seen, {'a', 'b'}, False)   # full window
    assert batch_window_closed(10.06, 10.05, seen, {'a'}, False)       # deadline


# -- monocular ground-plane lift in the pipeline (cameras without depth) -----------------------------------
def level_camera_plane(height):
    """The floor seen by a level camera `height` m above it: optical y points down, so the floor is y = height
    (n = (0, -1, 0) points up, n . X + d = 0 with d = height)."""
    return np.array([0.0, -1.0, 0.0]), float(height)


def foot_on_floor(u, v, height):
    """Where the ray of pixel (u, v) meets the floor y = height of a level camera (optical frame)."""
    z = FY * height / (v - CY)
    return np.array([(u - CX) * z / FX, height, z])


ON_FLOOR = [Det((280, 140, 360, 340), 0.9, 0, 'person'), Det((500, 260, 540, 400), 0.7, 0, 'person')]


@pytest.mark.parametrize('mode', ['ground_plane', 'auto'])
def test_a_frame_without_depth_is_lifted_onto_the_ground(mode):
    from map_tracking.geometry.ground_plane import GroundPlaneConfig
    pipe = DetectionPipeline(StandInDetector(ON_FLOOR), PipelineConfig(crop_size=(32, 64), lift_mode=mode,
                                                                       ground=GroundPlaneConfig(body_height=0.9)))
    f = frame('mono', depth=None, depth_encoding='', ground_plane=level_camera_plane(1.2))
    (r,) = pipe.process([f])
    assert r.problem is None and len(r.objects) == 2
    for o, (x1, y1, x2, y2) in zip(r.objects, [b.box for b in ON_FLOOR]):
        foot = foot_on_floor(0.5 * (x1 + x2), y2, 1.2)
        np.testing.assert_allclose(o.position, foot + [0.0, -0.9, 0.0], atol=1e-9)   # 0.9 m above the foot
        assert np.all(np.linalg.eigvalsh(o.covariance) > 0) and o.crop.shape == (64, 32, 3)


def test_a_foot_above_the_horizon_has_no_position_and_is_dropped_or_flagged():
    up = Det((300, 50, 340, 200), 0.8, 0, 'person')       # bottom row 200 < cy 240: the ray goes up
    for drop in (True, False):
        pipe = DetectionPipeline(StandInDetector([up, BOXES[0]]),
                                 PipelineConfig(lift_mode='ground_plane', drop_without_depth=drop))
        (r,) = pipe.process([frame('mono', depth=None, ground_plane=level_camera_plane(1.2))])
        assert r.problem is None
        assert (r.dropped_without_depth, r.flagged_without_depth) == ((1, 0) if drop else (0, 1))
        positions = [o.position for o in r.objects]
        assert len(positions) == (1 if drop else 2) and positions[-1] is not None
        if not drop:
            assert positions[0] is None and r.objects[0].covariance is None


def test_far_people_get_a_larger_ground_covariance():
    near, far = Det((300, 200, 340, 460), 0.9, 0, 'person'), Det((310, 230, 330, 300), 0.9, 0, 'person')
    pipe = DetectionPipeline(StandInDetector([near, far]), PipelineConfig(lift_mode='ground_plane'))
    (r,) = pipe.process([frame('mono', depth=None, ground_plane=level_camera_plane(1.2))])
    c_near, c_far = (np.linalg.eigvalsh(o.covariance).max() for o in r.objects)
    assert r.objects[1].position[2] > 3 * r.objects[0].position[2] and c_far > 10 * c_near


def test_ground_plane_mode_ignores_depth_and_depth_mode_refuses_a_frame_without_depth():
    with_depth = frame('rgbd', '32FC1', 2.0, ground_plane=level_camera_plane(1.2))
    (r,) = DetectionPipeline(StandInDetector(BOXES[:1]), PipelineConfig(lift_mode='ground_plane')).process(
        [with_depth])
    x1, y1, x2, y2 = BOXES[0].box
    np.testing.assert_allclose(r.objects[0].position, foot_on_floor(0.5 * (x1 + x2), y2, 1.2) + [0, -0.9, 0],
                               atol=1e-9)
    # auto: depth where there is depth, the floor where there is none -- both in one batch.
    det = StandInDetector(BOXES[:1])
    a, b = DetectionPipeline(det, PipelineConfig(lift_mode='auto')).process(
        [with_depth, frame('mono', depth=None, ground_plane=level_camera_plane(1.2))])
    assert len(det.calls) == 1 and len(det.calls[0]) == 2
    np.testing.assert_allclose(a.objects[0].position, expected(320, 240, 2.0), atol=1e-6)
    np.testing.assert_allclose(b.objects[0].position, r.objects[0].position, atol=1e-9)
    # depth (default): a frame without depth is refused with the way out named.
    (c,) = DetectionPipeline(StandInDetector(BOXES), PipelineConfig()).process([frame('mono', depth=None)])
    assert 'no depth image' in c.problem and 'ground_plane or auto' in c.problem and not c.objects


def test_ground_lift_without_a_plane_is_a_problem_not_a_crash():
    (r,) = DetectionPipeline(StandInDetector(BOXES), PipelineConfig(lift_mode='auto')).process(
        [frame('mono', depth=None)])
    assert 'no ground plane' in r.problem


def test_ground_parameters_reach_the_pipeline():
    from map_tracking.detection.pipeline import detector_params
    p = detector_params({'weights': 'random', 'lift_mode': 'auto', 'ground_frame': 'base_link',
                         'ground_body_height': 1.0, 'ground_max_range': 12.0})
    assert p.pipeline.lift_mode == 'auto' and p.ground_frame == 'base_link'
    assert p.pipeline.ground.body_height == 1.0 and p.pipeline.ground.max_range == 12.0
    assert detector_params({'weights': 'random'}).pipeline.lift_mode == 'depth'
