"""The mot_evaluator node's ROS-free part (map_tracking.evaluation.online): pairing tracks with ground truth
by stamp, what counts (visible people, confirmed tracks), rates, report and plot."""
import numpy as np
import pytest

from map_tracking.evaluation.online import (GroundTruthBuffer, GroundTruthSample, OnlineEvalConfig,
                                            OnlineEvaluation, RateMeter, format_report, plot_trajectories)


def walk(t):
    return np.array([[1.0 * t, 0.0, 0.9], [5.0, 2.0 - 0.5 * t, 0.9]])


def feed_gt(ev, stamps, visible=(True, True), path=walk):
    for t in stamps:
        ev.add_ground_truth(t, [1, 2], path(t), list(visible))


def test_tracks_between_ground_truth_samples_are_scored_against_the_interpolation():
    ev = OnlineEvaluation()
    feed_gt(ev, [0.0, 0.2, 0.4, 0.6])
    # tracks at stamps between the ground-truth samples, exactly on the interpolated path
    for t in (0.1, 0.3, 0.5):
        ev.add_tracks(t, [7, 8], walk(t), [True, True])
    ev.flush()
    r = ev.result()
    assert r.clear.frames == 3 and r.clear.tp == 6 and r.clear.fp == 0 and r.clear.fn == 0
    assert r.mean_distance == pytest.approx(0.0, abs=1e-9)
    assert r.mota == 1.0


def test_nearest_sample_would_be_wrong_interpolation_is_exact():
    buf = GroundTruthBuffer()
    buf.add(GroundTruthSample(0.0, [1], np.array([[0.0, 0, 0]]), np.array([True])))
    buf.add(GroundTruthSample(1.0, [1], np.array([[2.0, 0, 0]]), np.array([True])))
    s, reason = buf.at(0.25, max_gap=2.0)
    assert reason == '' and s.xyz[0, 0] == pytest.approx(0.5)
    assert buf.at(0.25, max_gap=0.5)[0] is None           # samples too far apart
    assert buf.at(-1.0, 2.0)[1].startswith('older')


def test_tracks_wait_for_ground_truth_and_are_skipped_with_a_reason():
    ev = OnlineEvaluation()
    ev.add_tracks(0.1, [1], walk(0.1)[:1], [True])         # no ground truth yet: waits
    assert ev.evaluated == 0 and len(ev.waiting) == 1
    feed_gt(ev, [0.0])
    assert ev.evaluated == 0                               # ground truth only before the stamp: still waits
    feed_gt(ev, [0.2])
    assert ev.evaluated == 0                               # may still be superseded by a same-stamp message
    ev.add_tracks(0.15, [1], walk(0.15)[:1], [True])
    assert ev.evaluated == 1 and len(ev.waiting) == 1
    ev.flush()
    assert ev.evaluated == 2 and not ev.waiting
    ev.add_tracks(0.1, [1], walk(0.1)[:1], [True])         # not increasing
    feed_gt(ev, [0.4])
    ev.flush()
    assert ev.skipped['stamp not increasing'] == 1


def test_the_last_message_of_one_stamp_is_scored():
    """The tracker publishes once per camera batch: two messages with one stamp, the second complete."""
    ev = OnlineEvaluation()
    feed_gt(ev, [0.0, 0.1, 0.2])
    ev.add_tracks(0.05, [1], walk(0.05)[:1], [True])       # after the front batch: person 2 not yet updated
    ev.add_tracks(0.05, [1, 2], walk(0.05), [True, True])  # after the back batch
    ev.flush()
    r = ev.result()
    assert r.clear.frames == 1 and r.clear.tp == 2 and r.clear.fn == 0


def test_only_visible_people_must_be_tracked_and_only_confirmed_tracks_count():
    ev = OnlineEvaluation()
    feed_gt(ev, [0.0, 0.1, 0.2], visible=(True, False))
    # person 2 is invisible: no FN for it; a tentative track far away is not an FP
    ev.add_tracks(0.05, [1, 9], np.vstack([walk(0.05)[:1], [[20.0, 20.0, 0.9]]]), [True, False])
    ev.flush()
    r = ev.result()
    assert (r.clear.tp, r.clear.fn, r.clear.fp) == (1, 0, 0)
    ev.add_tracks(0.15, [], np.zeros((0, 3)), [])
    ev.flush()
    r = ev.result()
    assert (r.clear.tp, r.clear.fn, r.clear.fp) == (1, 1, 0)  # the visible person missed


def test_a_track_coasting_on_an_invisible_person_is_ignored_not_a_false_positive():
    ev = OnlineEvaluation()
    feed_gt(ev, [0.0, 0.1], visible=(True, False))
    ev.add_tracks(0.05, [1, 2], walk(0.05) + [0.2, 0, 0], [True, True])
    ev.flush()
    r = ev.result()
    assert r.clear.fp == 0 and ev.ignored_hypotheses == 1
    strict = OnlineEvaluation(OnlineEvalConfig(ignore_invisible=False))
    feed_gt(strict, [0.0, 0.1], visible=(True, False))
    strict.add_tracks(0.05, [1, 2], walk(0.05) + [0.2, 0, 0], [True, True])
    strict.flush()
    assert strict.result().clear.fp == 1


def test_id_switch_and_distance_threshold():
    ev = OnlineEvaluation()
    feed_gt(ev, [k * 0.1 for k in range(11)])
    for k in range(10):
        t = k * 0.1 + 0.05
        ids = [1, 2] if k < 5 else [3, 2]                # person 1 changes track id half-way
        ev.add_tracks(t, ids, walk(t) + [[0.5, 0, 0], [1.5, 0, 0]], [True, True])   # 2nd beyond 1 m
    ev.flush()
    r = ev.result()
    assert r.clear.idsw == 1
    assert r.clear.tp == 10 and r.clear.fp == 10 and r.clear.fn == 10


def test_bad_input_is_rejected_with_a_message():
    ev = OnlineEvaluation()
    with pytest.raises(ValueError, match='ids'):
        ev.add_ground_truth(0.0, [1, 2], np.zeros((1, 3)), [True])
    ev.add_tracks(0.0, [1], [[np.nan, 0, 0]], [True])
    assert ev.skipped['non-finite track position'] == 1


def test_rate_meter_and_report(tmp_path):
    m = RateMeter()
    for k in range(31):
        m.tick(10.0 + k / 15.0)
    assert m.rate == pytest.approx(15.0)
    assert RateMeter().rate == 0.0
    ev = OnlineEvaluation()
    feed_gt(ev, [0.0, 0.1, 0.2])
    ev.add_tracks(0.05, [4, 5], walk(0.05), [True, False])   # 5 not CONFIRMED: neither scored nor drawn
    ev.flush()
    assert set(ev.track_paths) == {4} and set(ev.gt_paths) == {1, 2}
    text = format_report(ev.result(), {'/tracks': (15.0, 14.0, 30)})
    for word in ('frames', 'MOTA', 'MOTP', 'ID switches', 'fragmentations', 'IDF1', '/tracks'):
        assert word in text
    png = tmp_path / 'traj.png'
    backend = plot_trajectories(str(png), ev.gt_paths, ev.track_paths)
    assert backend in ('matplotlib', 'opencv')
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_sim_detector_stamp_pairer():
    pytest.importorskip('rospy', reason='rospy not importable (use /usr/bin/python3 with ROS)')
    try:
        from map_tracking.sim.sim_detector_node import StampPairer
    except ImportError as e:
        pytest.skip(f'map_tracking messages not built / devel not sourced: {e}')
    p = StampPairer(queue_size=2, tolerance=1e-3)
    assert p.add_frame('front', 1.0, 'f1') is None
    assert p.add_view('back', 1.0, 'vb') is None           # other camera: no pair
    assert p.add_view('front', 1.0005, 'v1') == ('f1', 'v1')
    assert p.add_view('front', 2.0, 'v2') is None
    assert p.add_frame('front', 2.0, 'f2') == ('f2', 'v2')
    for k in range(3):
        p.add_frame('front', 3.0 + k, k)
    assert p.dropped == 1                                   # queue of 2 per camera
