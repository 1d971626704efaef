"""The synthetic elevated-camera train sequences of the benchmark's tune (benchmark.synthetic)."""
import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from map_tracking.benchmark import synthetic as S
from map_tracking.geometry.cameras import foot_points
from map_tracking.evaluation.mot_io import MotTable

NO_NOISE = S.DetectionNoise(recall_visible=1.0, fp_per_frame=0.0, fp_mean_length=1.0, sigma_x_rel=0.0,
                            sigma_foot_rel=0.0, sigma_log_height=0.0)


def camera(distance=10.0, height=6.0, yaw=0.0):
    return S.ElevatedCamera(np.array([-distance * math.cos(yaw), -distance * math.sin(yaw), height]), yaw,
                            math.atan2(height, distance))


def test_camera_looks_at_the_origin_and_its_ground_model_inverts_the_projection():
    for yaw in (0.0, 1.0, -2.5):
        cam = camera(yaw=yaw)
        uv, z = cam.project([[0.0, 0.0, 0.0]])
        np.testing.assert_allclose(uv[0], [cam.width / 2, cam.height / 2], atol=1e-9)
        assert z[0] == pytest.approx(math.hypot(10.0, 6.0))
        xy = np.array([[1.0, 2.0], [-3.0, 0.5], [4.0, -1.0]])
        uv, _ = cam.project(np.column_stack([xy, np.zeros(3)]))
        np.testing.assert_allclose(cam.ground_model().image_to_ground(uv), xy, atol=1e-9)
    # Right of the viewing direction is right in the image; farther along it is higher in the image.
    cam = camera()
    uv, _ = cam.project([[0.0, -1.0, 0.0], [3.0, 0.0, 0.0]])
    assert uv[0, 0] > cam.width / 2 and uv[1, 1] < cam.height / 2


def test_person_boxes_stand_on_their_feet_and_shrink_with_distance():
    cam = camera()
    boxes, depth = S.person_boxes(cam, np.array([[0.0, 0.0], [5.0, 0.0]]), np.array([1.7, 1.7]))
    np.testing.assert_allclose(cam.ground_model().image_to_ground(foot_points(boxes)), [[0, 0], [5, 0]], atol=1e-9)
    assert boxes[1, 3] < boxes[0, 3] and depth[1] > depth[0]
    np.testing.assert_allclose(boxes[:, 2], S.BOX_ASPECT * boxes[:, 3])


def test_hidden_fraction_by_hand():
    boxes = np.array([[0, 0, 10, 20],      # far (bottom 20), half covered by the next one
                      [5, 5, 10, 20],      # bottom 25: covers the right half of box 0 below y 5 ...
                      [100, 0, 10, 20],    # alone
                      [200, 0, 10, 20],    # far, inside the big near box below
                      [190, -10, 40, 60]], float)
    h = S.hidden_fraction(boxes, samples=20)
    assert h[0] == pytest.approx(0.5 * 0.75, abs=0.03)   # x in [5, 10] and y in [5, 20]
    assert h[1] == 0.0 and h[2] == 0.0 and h[4] == 0.0
    assert h[3] == 1.0


def two_walkers():
    """Person 1 walks across the camera's view through its target point (the origin); person 2 stands 0.8 m
    behind that point (farther from the camera), so person 1 hides it around t = 2 s."""
    t = np.array([0.0, 4.0])
    return {1: np.column_stack([t, [0.0, 0.0], [-2.0, 2.0]]),
            2: np.column_stack([t, [0.8, 0.8], [0.0, 0.0]])}


def test_synthesize_without_noise_detects_exactly_the_unhidden_people():
    cam = camera()
    seq, gt, det = S.synthesize('t', two_walkers(), cam, NO_NOISE, fps=5.0, window=4.0, start=0.0)
    assert seq.length == 20 and seq.frames() == list(range(1, 21)) and seq.synthetic
    assert sorted(set(gt.ids)) == [1, 2] and len(gt) == 40
    np.testing.assert_allclose(cam.ground_model().image_to_ground(foot_points(gt.boxes)), gt.world, atol=1e-9)
    # every detection is a ground-truth box; person 2 (behind) is missed around t = 2 s (frame 11)
    for f in range(1, 21):
        g, d = gt.boxes[gt.frame == f], det.boxes[det.frame == f]
        for b in d:
            assert np.abs(g - b).max(axis=1).min() < 1e-9
        hidden = S.hidden_fraction(g)
        assert len(d) == int((hidden <= 0.5).sum())
    assert len(det.boxes[det.frame == 11]) == 1 and len(det) < len(gt)
    # seeded: the same call gives the same sequence
    _, gt2, det2 = S.synthesize('t', two_walkers(), cam, NO_NOISE, fps=5.0, window=4.0, start=0.0)
    np.testing.assert_array_equal(det.boxes, det2.boxes)


def test_synthesize_false_positives_persist_for_their_mean_length():
    noise = replace(NO_NOISE, recall_visible=0.0, fp_per_frame=2.0, fp_mean_length=4.0)
    _, gt, det = S.synthesize('t', two_walkers(), camera(), noise, fps=5.0, window=4.0, start=0.0, seed=3)
    assert len(det) > 0 and len(gt) == 40
    measured = S.measure_detection_noise([(MotTable(gt.frame[:0], gt.ids[:0], gt.boxes[:0], gt.world[:0],
                                                    gt.conf[:0], None, 'mot15'), det)])
    assert measured['recall_visible'] == 0.0
    assert 1.0 < measured['fp_mean_length']          # clutter boxes repeat (a negative control: length 1 gives 1)
    one = replace(noise, fp_mean_length=1.0)
    _, _, det1 = S.synthesize('t', two_walkers(), camera(), one, fps=5.0, window=4.0, start=0.0, seed=3)
    empty = MotTable(gt.frame[:0], gt.ids[:0], gt.boxes[:0], gt.world[:0], gt.conf[:0], None, 'mot15')
    assert S.measure_detection_noise([(empty, det1)])['fp_mean_length'] < measured['fp_mean_length']


def table(rows):
    a = np.asarray(rows, float)
    return MotTable(a[:, 0], a[:, 1].astype(int), a[:, 2:6], np.full((len(a), 2), np.nan), np.ones(len(a)), None,
                    'mot15')


def test_measure_detection_noise_counted_by_hand():
    # two people over 3 frames; person 2 missed in frame 2; a false positive in frames 2 and 3 (one of 2 frames);
    # the detections of person 1 are shifted right by 10 % and down by 5 % of the 100 px box height
    gt = table([[f, i, x, 0, 40, 100] for f in (1, 2, 3) for i, x in ((1, 0), (2, 200))])
    det = table([[f, -1, 10, 5, 40, 100] for f in (1, 2, 3)] + [[1, -1, 200, 0, 40, 100], [3, -1, 200, 0, 40, 100]]
                + [[2, -1, 500, 0, 40, 100], [3, -1, 502, 0, 40, 100]])
    m = S.measure_detection_noise([(gt, det)])
    assert m['recall_visible'] == pytest.approx(5 / 6)
    assert m['fp_per_frame'] == pytest.approx(2 / 3)
    assert m['fp_mean_length'] == pytest.approx(2.0)
    # person 2's errors are 0, person 1's 0.1 and 0.05: robust std of [0.1, 0.1, 0.1, 0, 0] is 0
    assert m['sigma_x_rel'] == pytest.approx(0.0) and m['sigma_log_height'] == pytest.approx(0.0)


def test_place_camera_faces_the_wide_side_and_sees_the_scene():
    rng = np.random.default_rng(0)
    xy = np.column_stack([rng.uniform(-10, 10, 400), rng.uniform(3, 7, 400)])   # wide along x
    cam = S.place_camera(xy)
    assert abs(math.sin(cam.yaw)) > 0.99          # looks along y
    uv, z = cam.project(np.column_stack([xy, np.zeros(len(xy))]))
    inside = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    assert inside.mean() > 0.85


def data_root():
    root = os.environ.get('MAP_TRACKING_DATA', str(Path(__file__).resolve().parents[2].parent / 'shared' / 'data'))
    if not os.path.isdir(os.path.join(root, 'trajectories', 'eth', 'seq_eth')):
        pytest.skip(f'no train trajectories under {root} (set MAP_TRACKING_DATA to the shared data folder)')
    return root


def test_synthetic_train_sets_from_the_real_trajectories():
    root = data_root()
    sets = S.synthetic_train_sets(root, S.DetectionNoise())
    assert [s[0].name for s in sets] == [f'synthetic:{r}' for r in S.TRAIN_TRAJECTORY_SETS]
    for seq, gt, det, model in sets:
        per_frame = len(gt) / seq.length
        assert seq.length == 450 and per_frame > 4, (seq.name, per_frame)      # a crowd, for a minute
        assert 0.4 * len(gt) < len(det) < len(gt)
        np.testing.assert_allclose(model.image_to_ground(foot_points(gt.boxes)), gt.world, atol=1e-6)


def test_objective_counts_the_synthetic_sets_as_one():
    try:
        from map_tracking.benchmark.tune import objective
        from map_tracking.benchmark.mot_benchmark import RunConfig, ground_lift, prepare_detections
        import map_tracking.tracking  # noqa: F401  (the C++ bindings)
    except ImportError as e:
        pytest.skip(f'map_tracking.tracking bindings not importable ({e}); build the workspace and source '
                    f'devel/setup.bash')
    cam = camera()
    run = RunConfig(appearance=False)
    sets = []
    for k, recall in enumerate((1.0, 0.7, 0.4)):
        seq, gt, det = S.synthesize(f's{k}', two_walkers(), cam, replace(NO_NOISE, recall_visible=recall),
                                    fps=5.0, window=4.0, start=0.0, seed=k)
        sets.append((seq, gt, prepare_detections(seq, det, ground_lift(cam.ground_model(), run), 0.0, None)))
    real = (replace(sets[0][0], synthetic=False), sets[0][1], sets[0][2])
    one = [objective([s], run)['score'] for s in (real, sets[1], sets[2])]
    assert len(set(np.round(one, 6))) == 3                     # three different scores
    both = objective([real, sets[1], sets[2]], run)
    assert both['score'] == pytest.approx((one[0] + (one[1] + one[2]) / 2) / 2)
    assert both['score_real'] == pytest.approx(one[0])
    assert both['score_synthetic'] == pytest.approx((one[1] + one[2]) / 2)
    # without a synthetic set it is the plain mean, and no split is reported
    plain = objective([real, (replace(sets[1][0], synthetic=False), *sets[1][1:])], run)
    assert plain['score'] == pytest.approx((one[0] + one[1]) / 2) and 'score_real' not in plain


def test_synthesize_writes_the_person_of_each_detection_and_minus_one_for_clutter():
    noise = replace(NO_NOISE, fp_per_frame=1.0)
    _, gt, det = S.synthesize('t', two_walkers(), camera(), noise, fps=5.0, window=4.0, start=0.0, seed=1)
    for f, pid, box in zip(det.frame, det.ids, det.boxes):
        g = gt.select(gt.frame == f)
        if pid >= 0:
            assert np.abs(g.boxes[g.ids == pid] - box).max() < 1e-9          # exactly its person's box
        else:
            assert not (np.abs(g.boxes - box).max(axis=1) < 1e-9).any()      # clutter is nobody's box
    assert (det.ids < 0).any() and (det.ids >= 0).any()


def _prepared(gt_rows, det_boxes_per_frame, embeddings_per_frame):
    """A real-looking prepared set: ground truth (frame, id, box) and frames of detections with embeddings."""
    from map_tracking.benchmark.mot_benchmark import FrameDetections
    g = np.asarray(gt_rows, float)
    gt = MotTable(g[:, 0], g[:, 1].astype(int), g[:, 2:6], np.full((len(g), 2), np.nan), np.ones(len(g)), None,
                  'mot15')
    frames = []
    for f, (boxes, emb) in enumerate(zip(det_boxes_per_frame, embeddings_per_frame), start=1):
        n = len(boxes)
        frames.append(FrameDetections(f, np.asarray(boxes, float).reshape(n, 4), np.ones(n), np.zeros((n, 3)),
                                      np.tile(np.eye(3), (n, 1, 1)), np.asarray(emb, float).reshape(n, 2)))
    return None, gt, frames


def test_appearance_bank_groups_matched_detections_by_person_and_keeps_false_ones():
    a, b = [0.0, 0.0, 10.0, 20.0], [100.0, 0.0, 10.0, 20.0]
    gt_rows = [[f, pid, *box] for f in range(1, 7) for pid, box in ((1, a), (2, b))]
    # person 1 detected in all 6 frames, person 2 in 4 (fewer than MIN_BANK_CROPS = 5: not used), one false
    boxes = [[a, b], [a, b], [a, b], [a, b, [300.0, 0, 10, 20]], [a], [a]]
    emb = [[[1, f], [2, f]][:len(bx)] + ([[9, 9]] if len(bx) == 3 else []) for f, bx in enumerate(boxes)]
    bank, false = S.appearance_bank([_prepared(gt_rows, boxes, emb)])
    assert len(bank) == 1
    np.testing.assert_array_equal(bank[0], [[1, f] for f in range(6)])     # person 1's, in frame order
    np.testing.assert_array_equal(false, [[9, 9]])


def test_with_appearance_gives_each_person_one_identity_walked_back_and_forth():
    from map_tracking.benchmark.mot_benchmark import FrameDetections
    bank = [np.array([[1.0, 0], [1.0, 1], [1.0, 2]]), np.array([[2.0, 0], [2.0, 1], [2.0, 2]])]
    false = np.array([[9.0, 9.0]])
    boxes = {1: [7, 0, 10, 20], 2: [50, 0, 10, 20]}
    rows, frames = [], []
    for f in range(1, 7):
        fb = [boxes[1], boxes[2]] + ([[300, 0, 10, 20]] if f == 3 else [])
        rows += [[f, 1, *boxes[1]], [f, 2, *boxes[2]]] + ([[f, -1, 300, 0, 10, 20]] if f == 3 else [])
        n = len(fb)
        frames.append(FrameDetections(f, np.asarray(fb, float), np.ones(n), np.zeros((n, 3)),
                                      np.tile(np.eye(3), (n, 1, 1))))
    a = np.asarray(rows, float)
    det = MotTable(a[:, 0], a[:, 1].astype(int), a[:, 2:6], np.full((len(a), 2), np.nan), np.ones(len(a)), None,
                   'mot15')
    out = S.with_appearance(frames, det, bank, false, seed=0)
    first = [fd.embeddings[0] for fd in out]
    second = [fd.embeddings[1] for fd in out]
    assert len({e[0] for e in first}) == 1 and len({e[0] for e in second}) == 1   # one identity per person
    assert first[0][0] != second[0][0]                                            # two people, two identities
    assert [e[1] for e in first] == [0, 1, 2, 1, 0, 1]                            # back and forth
    np.testing.assert_array_equal(out[2].embeddings[2], [9.0, 9.0])              # the false positive
    no_false = S.with_appearance(frames, det, bank, np.zeros((0, 2)), seed=0)     # none: a bank identity's view
    assert any(np.array_equal(no_false[2].embeddings[2], v[0]) for v in bank)
    assert frames[0].embeddings is None                                            # the input is not modified
    with pytest.raises(ValueError, match='empty'):
        S.with_appearance(frames, det, [], false)


def test_measure_detection_noise_splits_false_positives_and_bins_recall_by_hidden_fraction():
    # frame 1: person 1 alone and detected, person 2 (far, bottom 100) fully inside the near person 3's box
    # (bottom 160) and missed, person 3 detected; a box on the upper half of person 1 (a near false positive)
    # and one on nobody (clutter). Frame 2: person 1 only, missed.
    gt = table([[1, 1, 0, 0, 40, 100], [1, 2, 310, 20, 20, 80], [1, 3, 300, 0, 60, 160],
                [2, 1, 0, 0, 40, 100]])
    det = table([[1, -1, 0, 0, 40, 100], [1, -1, 300, 0, 60, 160], [1, -1, 4, 0, 40, 50],
                 [1, -1, 600, 0, 40, 100]])
    m = S.measure_detection_noise([(gt, det)])
    # hidden fractions: persons 1, 3 and frame 2's person 1 are unhidden (2 of 3 detected), person 2 hidden
    np.testing.assert_allclose(m['recall_by_hidden'], [2 / 3, 0.0, 0.0, 0.0])
    assert m['fp_per_frame'] == pytest.approx(1 / 2)              # the clutter box, over 2 frames
    assert m['near_fp_per_person'] == pytest.approx(1 / 4)       # one near box over 4 person-frames
    # its offset from person 1's box: centre +4 px, foot -50 px (of 100), half the height
    np.testing.assert_allclose(m['near_fp_offsets'], [[0.04, -0.5, math.log(0.5)]])


def test_recall_by_hidden_fraction_replaces_the_half_hidden_rule():
    cam = camera()
    # person 2 is (partly) hidden around t = 2 s: with the old rule it is missed when more than half hidden;
    # with recall 1 in every bin it is detected in every frame, with recall 0 in the bins above 0.25 only when
    # at most a quarter hidden
    _, gt, det_all = S.synthesize('t', two_walkers(), cam, replace(NO_NOISE, recall_by_hidden=(1, 1, 1, 1)),
                                  fps=5.0, window=4.0, start=0.0)
    assert len(det_all) == len(gt)
    _, _, det_q = S.synthesize('t', two_walkers(), cam, replace(NO_NOISE, recall_by_hidden=(1, 0, 0, 0)),
                               fps=5.0, window=4.0, start=0.0)
    _, _, det_old = S.synthesize('t', two_walkers(), cam, NO_NOISE, fps=5.0, window=4.0, start=0.0)
    assert len(det_q) < len(det_old) < len(det_all)
    for f in range(1, 21):
        hidden = S.hidden_fraction(gt.boxes[gt.frame == f])
        assert (det_q.frame == f).sum() == int((hidden < 0.25).sum())


def test_near_false_positives_follow_their_person_with_the_measured_offset_and_persist():
    off = np.array([[0.0, -0.5, math.log(0.5)]])                  # the upper half of the person's box
    noise = replace(NO_NOISE, recall_visible=0.0, near_fp_per_person=0.5, near_fp_offsets=off,
                    fp_mean_length=3.0)
    _, gt, det = S.synthesize('t', two_walkers(), camera(), noise, fps=5.0, window=4.0, start=0.0, seed=2)
    assert len(det) > 0
    for f, pid, box in zip(det.frame, det.ids, det.boxes):
        g = gt.boxes[(gt.frame == f) & (gt.ids == pid)][0]       # written with its person's id
        np.testing.assert_allclose(box, [g[0] + g[2] / 2 - S.BOX_ASPECT * g[3] / 4, g[1], S.BOX_ASPECT * g[3] / 2,
                                         g[3] / 2], atol=1e-9)
    # they persist: more rows than births would give at length 1 (negative control: fp_mean_length 1)
    short = replace(noise, fp_mean_length=1.0, near_fp_per_person=0.5 / 3.0)
    _, _, det1 = S.synthesize('t', two_walkers(), camera(), short, fps=5.0, window=4.0, start=0.0, seed=2)
    runs = lambda d: sum(1 for pid in set(d.ids) for f in d.frame[d.ids == pid] if f - 1 in d.frame[d.ids == pid])
    assert runs(det) > runs(det1)
    # no offsets, no near false positives
    assert len(S.synthesize('t', two_walkers(), camera(), replace(noise, near_fp_offsets=None), fps=5.0,
                            window=4.0, start=0.0, seed=2)[2]) == 0


def test_the_measured_train_noise_has_near_false_positives():
    """On the real train detections most false positives lie on part of a person (data README: TUD-Campus,
    KITTI-17 with SORT's detections at the tune's threshold 0.7)."""
    root = data_root()
    from map_tracking.evaluation.mot_io import read_mot
    pairs = []
    for name in ('TUD-Campus', 'KITTI-17'):
        d = read_mot(f'{root}/public_detections/sort_frcnn/{name}/det/det.txt')
        pairs.append((read_mot(f'{root}/mot/{name}/gt/gt.txt'), d.select(d.conf >= 0.7)))
    m = S.measure_detection_noise(pairs)
    frames = 71 + 145
    people = sum(int((g.conf != 0).sum()) for g, _ in pairs)
    assert m['near_fp_per_person'] * people > m['fp_per_frame'] * frames      # more near than clutter
    r = m['recall_by_hidden']
    assert r[0] > r[3] and r[0] > 0.7 and r[3] < 0.4                         # hidden people are missed more
    # some near boxes are cut well above the feet (an occluder hides the legs)
    assert np.percentile(m['near_fp_offsets'][:, 1], 10) < -0.25


# --- protocol 8: the temporal structure of a detector's errors ----------------------------------------------
def test_measure_temporal_fields_counted_by_hand():
    # one person alone, always within the same hidden bin, over 6 frames: detected, detected, missed, missed,
    # detected, detected; its x error +4 px, +4, -, -, -4, -4 of its 100 px height; a second person always
    # detected, x error +4, +4, +4, -4, -4, -4
    hits = [True, True, False, False, True, True]
    gt = table([[f, 1, 0, 0, 40, 100] for f in range(1, 7)] + [[f, 2, 300, 0, 40, 100] for f in range(1, 7)])
    det = table([[f, -1, 4 if f < 4 else -4, 0, 40, 100] for f, h in zip(range(1, 7), hits) if h]
                + [[f, -1, 304 if f < 4 else 296, 0, 40, 100] for f in range(1, 7)])
    m = S.measure_detection_noise([(gt, det, 7.5)])
    # lag 1: person 1 gives from hits 1->2 hit, 2->3 miss, 5->6 hit, from misses 3->4 miss, 4->5 hit; person 2
    # 5 hit -> hit pairs: P(miss | hit) = 1/8, P(miss | miss) = 1/2
    assert m['miss_persistence'] == pytest.approx(1 / 2 - 1 / 8)
    # x errors (sequence median 0) of the pairs with both detected, by hand
    a = [0.04, -0.04, 0.04, 0.04, 0.04, -0.04, -0.04]
    b = [0.04, -0.04, 0.04, 0.04, -0.04, -0.04, -0.04]
    assert m['error_correlation'][0] == pytest.approx(np.corrcoef(a, b)[0, 1])
    assert m['error_correlation'][1:] == (0.0, 0.0)              # foot and height errors are constant
    assert m['correlation_interval'] == pytest.approx(1 / 7.5)
    # at 25 fps the lag nearest 1/7.5 s is 3 frames: 1->4 miss, 2->5 hit, 3->6 hit (from a miss) and person 2's
    # 3 hit -> hit pairs: P(miss | hit) = 1/5, P(miss | miss) = 0 -> no persistence (clipped at 0)
    assert S.measure_detection_noise([(gt, det, 25.0)])['miss_persistence'] == 0.0
    # without a frame rate there is no lag: the fields stay 0 (the model before protocol 8)
    m0 = S.measure_detection_noise([(gt, det)])
    assert m0['miss_persistence'] == 0.0 and m0['error_correlation'] == (0.0, 0.0, 0.0)


def _walkers_apart(n=6, seconds=60.0):
    """n people side by side, 1.5 m apart across the view, walking slowly towards the camera: nobody hides
    anybody."""
    t = np.array([0.0, seconds])
    return {i: np.column_stack([t, [2.0, -2.0], [1.5 * (i - (n + 1) / 2)] * 2]) for i in range(1, n + 1)}


def test_synthesize_gives_the_measured_temporal_structure_and_keeps_the_recall():
    noise = replace(NO_NOISE, recall_by_hidden=(0.8, 0.8, 0.8, 0.8), sigma_x_rel=0.04, sigma_foot_rel=0.05,
                    sigma_log_height=0.06, miss_persistence=0.6, error_correlation=(0.5, 0.4, 0.3))
    iid = replace(noise, miss_persistence=0.0, error_correlation=(0.0, 0.0, 0.0))
    got = {}
    for name, nz, fps in (('temporal', noise, 7.5), ('iid', iid, 7.5), ('temporal 15 fps', noise, 15.0)):
        _, gt, det = S.synthesize('t', _walkers_apart(), camera(), nz, fps=fps, window=60.0, start=0.0, seed=4)
        got[name] = S.measure_detection_noise([(gt, det, fps)], interval=1 / 7.5)
    t, i, t15 = got['temporal'], got['iid'], got['temporal 15 fps']
    assert t['recall_visible'] == pytest.approx(0.8, abs=0.03) and i['recall_visible'] == pytest.approx(0.8, abs=0.03)
    assert t['miss_persistence'] == pytest.approx(0.6, abs=0.08)
    np.testing.assert_allclose(t['error_correlation'], (0.5, 0.4, 0.3), atol=0.08)
    # negative control: the independent model has neither
    assert i['miss_persistence'] < 0.08 and max(i['error_correlation']) < 0.08
    # at 15 fps the values hold over the same 1/7.5 s (lag 2 frames): converted per frame, not per frame count
    assert t15['miss_persistence'] == pytest.approx(0.6, abs=0.08)
    np.testing.assert_allclose(t15['error_correlation'], (0.5, 0.4, 0.3), atol=0.08)
    # zero temporal fields select the independent-frames path (the draws of the model before protocol 8)
    assert not iid.temporal and noise.temporal


def test_the_measured_train_noise_is_temporally_correlated():
    """On the real train detections (SORT's, TUD-Campus at 25 fps and KITTI-17 at 10 fps) a person missed is
    likely missed again 1/7.5 s later, and box errors persist."""
    root = data_root()
    from map_tracking.evaluation.mot_io import read_mot
    pairs = []
    for name, fps in (('TUD-Campus', 25.0), ('KITTI-17', 10.0)):
        d = read_mot(f'{root}/public_detections/sort_frcnn/{name}/det/det.txt')
        pairs.append((read_mot(f'{root}/mot/{name}/gt/gt.txt'), d.select(d.conf >= 0.7), fps))
    m = S.measure_detection_noise(pairs)
    assert 0.4 < m['miss_persistence'] < 0.9
    assert all(0.2 < c < 0.7 for c in m['error_correlation'])


def test_miss_runs_counted_by_hand():
    # person 1 over frames 1..6 at 10 fps: hit, miss, miss, hit, miss, miss (a run of 2 and one of 2 at the end);
    # person 2 always detected; a detection elsewhere matches nobody
    hits = [True, False, False, True, False, False]
    gt = table([[f, 1, 0, 0, 40, 100] for f in range(1, 7)] + [[f, 2, 300, 0, 40, 100] for f in range(1, 7)])
    det = table([[f, -1, 0, 0, 40, 100] for f, h in zip(range(1, 7), hits) if h]
                + [[f, -1, 300, 0, 40, 100] for f in range(1, 7)] + [[2, -1, 600, 0, 40, 100]])
    np.testing.assert_allclose(sorted(S.miss_runs(gt, det, 10.0)), [0.2, 0.2])
    # a sequence keeping every 2nd frame number: each kept frame is worth 2 / fps
    gt2 = table([[2 * f, 1, 0, 0, 40, 100] for f in range(1, 7)])
    det2 = table([[2 * f, -1, 0, 0, 40, 100] for f, h in zip(range(1, 7), hits) if h])
    np.testing.assert_allclose(sorted(S.miss_runs(gt2, det2, 10.0)), [0.4, 0.4])
    assert len(S.miss_runs(gt, gt, 10.0)) == 0                    # detected throughout: no runs


def test_noise_command_reproduces_the_protocol_figures(tmp_path, capsys):
    """`benchmark_mot noise`: the measured train noise and the synthetic sets re-measured, with and without the
    temporal structure (protocol 8)."""
    root = data_root()
    import json
    from map_tracking.benchmark.cli import main
    assert main(['noise', '--data', root, '--out', str(tmp_path / 'noise.json')]) == 0
    assert 'miss persistence' in capsys.readouterr().out
    r = json.loads((tmp_path / 'noise.json').read_text())
    assert r['min_score'] == 0.7 and {'TUD-Campus', 'KITTI-17', 'pooled'} <= set(r['real'])
    real, syn, indep = r['real']['pooled'], r['synthetic'], r['synthetic, independent frames']
    # the synthetic sets carry the measured persistence; the independent model has only what occlusion gives
    assert abs(syn['miss_persistence'] - real['miss_persistence']) < 0.1 < real['miss_persistence'] - indep[
        'miss_persistence']
    assert min(syn['error_correlation']) > 0.2 > max(indep['error_correlation'])
    assert syn['miss_runs']['over_1s'] > 2 * indep['miss_runs']['over_1s']
