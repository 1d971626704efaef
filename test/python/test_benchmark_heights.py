"""Implied person heights and the height gate of the real-data benchmark: each camera model recovers the
height of a person drawn through its own projection, a bare homography says it cannot, the camera behind a
homography is recovered, the head lift puts a person whose feet are cut off back on its feet, and the gate
drops exactly the boxes nobody could fill, re-lifts the too short ones (and does nothing when off)."""
import os
from pathlib import Path

import numpy as np
import pytest

from map_tracking.geometry.cameras import (CalibrationError, HomographyGround, OpenCvCamera, TsaiCamera,
                                                 camera_from_homography, head_positions, load_ground_model)
from map_tracking.benchmark.mot_benchmark import (FrameDetections, RunConfig, gate_heights, height_cues,
                                                  prepare_detections)
from map_tracking.benchmark.synthetic import ElevatedCamera
from map_tracking.benchmark.tune import level_camera_homography
from map_tracking.evaluation.mot_io import MotTable

DATA = Path(os.environ.get('MAP_TRACKING_DATA', Path(__file__).resolve().parents[2].parent / 'shared' / 'data'))

XY = np.array([[1.0, 0.0], [3.0, 2.0], [-2.0, -3.0], [0.5, 4.0]])
HEIGHTS = np.array([1.6, 1.8, 2.0, 0.9])


def _boxes(model, xy=XY, heights=HEIGHTS, centre='foot'):
    """x, y, w, h boxes whose top edge is the head's row and bottom edge the foot's row, centred on the foot's
    column (or the head's: a vertical seen from a turned camera is not quite vertical in the image)."""
    foot = model.world_to_image(np.column_stack([xy, np.zeros(len(xy))]))
    head = model.world_to_image(np.column_stack([xy, heights]))
    u = (foot if centre == 'foot' else head)[:, 0]
    return np.column_stack([u - 10, head[:, 1], np.full(len(xy), 20.0), foot[:, 1] - head[:, 1]])


def _elevated():
    return ElevatedCamera(np.array([1.0, -12.0, 6.0]), 1.3, 0.4, 700.0, 960, 540)


def _models():
    synthetic = _elevated().ground_model()
    R = np.array([[1.0, 0.0, 0.0], [0.0, -0.5, -np.sqrt(3) / 2], [0.0, np.sqrt(3) / 2, -0.5]])   # pitched 30 deg
    opencv = OpenCvCamera(np.array([[800.0, 0, 640], [0, 800.0, 360], [0, 0, 1]]), np.array([-0.1, 0.01, 0, 0]),
                          R, -R @ np.array([0.0, -900.0, 700.0]), unit=0.01)
    C = np.array([0.0, -15000.0, 10000.0])
    z = -C / np.linalg.norm(C)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    Rt = np.stack([x, np.cross(z, x), z])
    tsai = TsaiCamera(focal=5.5, kappa1=5e-3, cx=384.0, cy=288.0, sx=1.09, dpx=0.0051, dpy=0.00465, R=Rt,
                      T=-Rt @ C, width=768, height=576)
    return synthetic, opencv, tsai


def test_each_3d_model_recovers_the_height_it_drew():
    for model in _models():
        assert model.has_heights
        np.testing.assert_allclose(model.implied_heights(_boxes(model)), HEIGHTS, atol=2e-3)


def test_image_to_plane_inverts_the_projection_at_any_height():
    for model in _models():
        for z in (0.0, 1.7):
            uv = model.world_to_image(np.column_stack([XY, np.full(len(XY), z)]))
            np.testing.assert_allclose(model.image_to_plane(uv, z), XY, atol=1e-3)


def test_head_lift_puts_a_person_with_cut_off_feet_back_on_them():
    for model in _models():
        boxes = _boxes(model, heights=np.full(len(XY), 1.7), centre='head')
        cut = boxes.copy()
        cut[:, 3] *= 0.5                  # the lower half hidden: the foot point is wrong, the top is not
        pos, cov, valid = head_positions(model, cut, person_height=1.7)
        assert valid.all()
        np.testing.assert_allclose(pos[:, :2], XY, atol=1e-3)
        assert (np.linalg.norm(model.image_to_ground(np.stack([cut[:, 0] + cut[:, 2] / 2,
                                                                 cut[:, 1] + cut[:, 3]], axis=1)) - XY, axis=1)
                > 0.5).all()              # negative control: the cut box's own foot point is far off
        # the height prior's uncertainty widens the covariance
        _, wider, _ = head_positions(model, cut, person_height=1.7, sigma_height=0.3)
        assert (np.trace(wider[:, :2, :2], axis1=1, axis2=2) > np.trace(cov[:, :2, :2], axis1=1, axis2=2)).all()


def test_a_bare_homography_has_no_heights_and_its_camera_is_recovered():
    cam = _elevated()
    bare = HomographyGround(cam.ground_model().H)
    assert not bare.has_heights
    assert np.isnan(bare.implied_heights(_boxes(cam.ground_model()))).all()
    with pytest.raises(NotImplementedError):
        bare.world_to_image([[0.0, 0.0, 0.0]])
    P = camera_from_homography(bare.H, 960, 540)
    truth = cam.K @ np.column_stack([cam.R, -cam.R @ cam.position])
    np.testing.assert_allclose(P / P[2, 3], truth / truth[2, 3], rtol=1e-6, atol=1e-9)
    recovered = HomographyGround(bare.H, P)
    np.testing.assert_allclose(recovered.implied_heights(_boxes(cam.ground_model())), HEIGHTS, atol=2e-3)


def test_a_model_without_3d_says_so_instead_of_failing():
    from map_tracking.geometry.cameras import GroundModel

    class GroundOnly(GroundModel):          # a ground-plane-only model, as a user might add
        def image_to_ground(self, uv):
            return np.asarray(uv, float) * 0.01

    m = GroundOnly()
    assert not m.has_heights
    assert np.isnan(m.implied_heights([[0.0, 0.0, 10.0, 20.0]])).all()
    assert height_cues(m, RunConfig()) is None


def test_camera_from_homography_refuses_a_camera_looking_straight_down():
    # image plane parallel to the ground: an affine H (no focal length is observable from it)
    with pytest.raises(CalibrationError):
        camera_from_homography(np.array([[0.01, 0.0, -3.2], [0.0, 0.01, -2.4], [0.0, 0.0, 1.0]]), 640, 480)


def test_a_projection_that_disagrees_with_the_homography_is_refused():
    cam = _elevated()
    g = cam.ground_model()
    wrong = g.P.copy()
    wrong[:, 3] += 5.0
    with pytest.raises(CalibrationError):
        HomographyGround(g.H, wrong)


def test_level_train_camera_heights_follow_the_box_height_formula():
    # level camera 1.2 m up, f = 500 px, horizon at row 200 (as test_level_camera_homography...)
    rng = np.random.default_rng(4)
    Z, X = rng.uniform(3, 20, 200), rng.uniform(-4, 4, 200)
    v, h = 200 + 500 * 1.2 / Z, 500 * 1.7 / Z
    u = 320 + 500 * X / Z
    boxes = np.stack([u - 0.2 * h, v - h, 0.4 * h, h], axis=1)
    gt = MotTable(np.arange(200.0), np.arange(200), boxes, np.full((200, 2), np.nan), np.ones(200), None, 'mot15')
    model, v_h, hc = level_camera_homography(gt, 500.0, 320.0, 640, 480)
    np.testing.assert_allclose(model.implied_heights(boxes), 1.7, atol=0.01)
    tall = boxes.copy()
    tall[:, 1] -= tall[:, 3]          # twice as tall a box on the same feet
    tall[:, 3] *= 2
    np.testing.assert_allclose(model.implied_heights(tall), hc * tall[:, 3] / (v - v_h), rtol=1e-3)


def _frame(heights):
    n = len(heights)
    return FrameDetections(1, np.tile([0.0, 0.0, 10.0, 20.0], (n, 1)), np.arange(n, dtype=float),
                           np.zeros((n, 3)), np.tile(np.eye(3), (n, 1, 1)), np.eye(n),
                           np.asarray(heights, float))


def test_gate_drops_only_known_heights_outside_the_range():
    fd = _frame([1.7, 0.6, 3.5, np.nan, 1.2, 2.3])
    kept = gate_heights([fd], (1.2, 2.3), 'drop')[0]
    np.testing.assert_array_equal(kept.scores, [0.0, 3.0, 4.0, 5.0])        # the boundaries stay, NaN stays
    np.testing.assert_array_equal(kept.embeddings, np.eye(6)[[0, 3, 4, 5]])  # every field follows the mask
    assert gate_heights([fd], None)[0] is fd                                   # off: untouched
    no_heights = FrameDetections(1, fd.boxes, fd.scores, fd.positions, fd.covariances)
    assert len(gate_heights([no_heights], (1.2, 2.3))[0].scores) == 6          # a model without 3D: all kept


def test_gate_lifts_short_boxes_by_their_heads_and_keeps_those_without_one():
    fd = _frame([1.7, 0.6, 3.5, 0.8])
    head = np.array([[9.0, 9.0, 0.0], [5.0, 6.0, 0.0], [9.0, 9.0, 0.0], [np.nan, np.nan, 0.0]])
    fd = FrameDetections(fd.frame, fd.boxes, fd.scores, fd.positions, fd.covariances, fd.embeddings, fd.heights,
                         head, np.tile(np.eye(3) * 4.0, (4, 1, 1)))
    kept = gate_heights([fd], (1.2, 2.3), 'head')[0]
    np.testing.assert_array_equal(kept.scores, [0.0, 1.0, 3.0])          # only the tall one goes
    np.testing.assert_array_equal(kept.positions, np.zeros((3, 3)) + [[0, 0, 0], [5, 6, 0], [0, 0, 0]])
    np.testing.assert_array_equal(kept.covariances[1], np.eye(3) * 4.0)   # only the short one with a head moves
    np.testing.assert_array_equal(kept.covariances[2], np.eye(3))
    assert fd.positions[1].tolist() == [0.0, 0.0, 0.0]          # the input is not modified
    with pytest.raises(ValueError, match='short_boxes'):
        gate_heights([fd], (1.2, 2.3), 'shrink')


def test_height_range_is_validated():
    assert RunConfig(height_range=[1.0, 2.5]).height_range == (1.0, 2.5)
    for bad in ([2.0, 1.0], [-1.0, 2.0], [1.5, 1.5]):
        with pytest.raises(ValueError, match='height_range'):
            RunConfig(height_range=bad)
    with pytest.raises(ValueError, match='short_boxes'):
        RunConfig(short_boxes='keep')
    with pytest.raises(ValueError, match='person_height'):
        RunConfig(person_height_sigma=0.0)


def test_prepare_detections_leaves_boxes_cut_by_the_image_edge_without_a_height(tmp_path):
    from map_tracking.benchmark.mot_benchmark import Sequence, ground_lift
    cam = _elevated()
    model = cam.ground_model()
    xy = np.array([[0.0, 0.0], [2.0, 1.0], [-1.0, 2.0]])
    boxes = _boxes(model, xy, np.array([1.7, 1.7, 1.7]), centre='head')
    boxes[1, 3] += 540.0 - (boxes[1, 1] + boxes[1, 3]) - 1.0     # bottom 1 px above the image's lower edge
    boxes[2, 3] += boxes[2, 1] - 1.0                              # top at row 1
    boxes[2, 1] = 1.0
    dets = MotTable(np.ones(3), -np.ones(3, np.int64), boxes, np.full((3, 2), np.nan), np.ones(3), None, 'mot15')
    seq = Sequence('cut', tmp_path, 10.0, 1, 960, 540)
    fd = prepare_detections(seq, dets, ground_lift(model, RunConfig()), 0.0, cues=height_cues(model, RunConfig()),
                            frames=[1])[0]
    assert fd.heights[0] == pytest.approx(1.7, abs=0.01)
    assert np.isnan(fd.heights[1:]).all()
    np.testing.assert_allclose(fd.head_positions[0, :2], xy[0], atol=0.01)
    assert height_cues(HomographyGround(model.H), RunConfig()) is None     # no 3D: no cues


@pytest.mark.skipif(not ((DATA / 'calibration' / 'pets2009' / 'View_001.xml').is_file()
                         and (DATA / 'mot' / 'PETS09-S2L1' / 'gt' / 'gt.txt').is_file()),
                    reason='shared data absent (MAP_TRACKING_DATA or ../shared/data): no PETS 2009 calibration '
                           'or PETS09-S2L1 ground truth')
def test_pets_view_001_gives_adult_heights_to_its_ground_truth_boxes():
    """PETS09-S2L1's annotated people, through its Tsai calibration: adult heights (a calibration check, not a
    tuning: the gate's candidates were fixed before this and are not tuned on held-out data)."""
    from map_tracking.evaluation.mot_io import read_mot
    gt = read_mot(DATA / 'mot' / 'PETS09-S2L1' / 'gt' / 'gt.txt')
    model = load_ground_model(DATA / 'calibration' / 'pets2009' / 'View_001.xml')
    b = gt.boxes[(gt.boxes[:, 1] > 2) & (gt.boxes[:, 1] + gt.boxes[:, 3] < 574)]
    h = model.implied_heights(b)
    assert np.isfinite(h).mean() > 0.99
    assert 1.5 < np.nanmedian(h) < 1.95
