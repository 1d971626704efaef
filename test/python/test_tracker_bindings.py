"""The tracker core through its Python bindings: API, bad input, and agreement with the
independent numpy + scipy reference implementation of the same algorithm (bench.py)."""
import math

import numpy as np
import pytest

try:
    from map_tracking.tracking import (AssociationOutcome, Detection, DetectionBatch, Tracker,
                                       TrackerConfig, TrackStatus, solve_assignment)
except ImportError as error:  # not built, or devel/setup.bash not sourced
    pytest.skip(f'map_tracking.tracking bindings not importable ({error}); build the workspace '
                f'and source devel/setup.bash', allow_module_level=True)


def test_config_keywords_defaults_and_validation():
    config = TrackerConfig(n_init=2, max_age=1.5)
    assert config.track.n_init == 2 and config.max_age == 1.5
    assert TrackerConfig().gating_threshold == pytest.approx(7.8147)
    assert TrackerConfig().validate() == ''
    with pytest.raises(KeyError, match='bogus'):
        TrackerConfig(bogus=1)
    with pytest.raises(ValueError, match='max_age'):
        Tracker(TrackerConfig(max_age=-1.0))


def test_update_tracks_and_predict():
    tracker = Tracker(TrackerConfig(reorder_latency=0.0))
    for k in range(16):
        t = k / 15.0
        result = tracker.update(DetectionBatch(t, 'front', 'bbox', [Detection([t, 2.0, 1.0], index=7)]))
        assert [o.index for o in result.detections] == [7]
        assert result.detections[0].track_id == 1
    (track,) = tracker.tracks()
    assert track.status == TrackStatus.CONFIRMED and track.confirmed
    assert track.velocity[0] == pytest.approx(1.0, abs=0.1)
    assert track.history.shape == (16, 3)
    (later,) = tracker.predict(2.0)
    assert later.position[0] == pytest.approx(track.position[0] + track.velocity[0], abs=1e-9)
    assert tracker.tracks()[0].position[0] == track.position[0], 'predict() changes nothing'


def test_bad_detections_are_rejected_with_reasons():
    tracker = Tracker(TrackerConfig(reorder_latency=0.0))
    bad_cov = np.diag([0.01, 0.01, -0.5])
    result = tracker.update(DetectionBatch(0.0, 'front', 'bbox', [
        Detection([float('nan'), 0, 0], index=0),
        Detection([1, 0, 0], covariance=bad_cov, index=1),
        Detection([2, 0, 0], embedding=[1, 0, 0], index=2),
        Detection([3, 0, 0], embedding=[1, 0], index=3),  # wrong length vs the first one seen
    ]))
    outcomes = {o.index: o for o in result.detections}
    assert outcomes[0].outcome == AssociationOutcome.INVALID and 'position' in outcomes[0].reason
    assert outcomes[1].outcome == AssociationOutcome.INVALID and 'semi-definite' in outcomes[1].reason
    assert outcomes[2].outcome == AssociationOutcome.NEW_TRACK
    assert outcomes[3].outcome == AssociationOutcome.INVALID and 'expected 3' in outcomes[3].reason
    assert tracker.stats.detections_invalid == 3
    assert tracker.num_tracks == 1


def test_from_arrays_checks_shapes():
    z = np.zeros((2, 3))
    batch = DetectionBatch.from_arrays(1.0, 'front', 'bbox', ['person', 'chair'], z,
                                       np.stack([np.eye(3)] * 2), np.ones((2, 4), np.float32), [5, 6])
    assert len(batch) == 2
    assert [d.label for d in batch.detections] == ['person', 'chair']
    assert [d.index for d in batch.detections] == [5, 6]
    with pytest.raises(ValueError):
        DetectionBatch.from_arrays(1.0, 'front', 'bbox', 'person', np.zeros((2, 2)))
    with pytest.raises(ValueError):
        DetectionBatch.from_arrays(1.0, 'front', 'bbox', 'person', z, np.zeros((3, 3, 3)))


def test_solve_assignment_matches_scipy_on_random_gated_matrices():
    scipy_optimize = pytest.importorskip('scipy.optimize', reason='scipy is needed for the reference')
    rng = np.random.default_rng(3)
    for _ in range(50):
        cost = rng.uniform(0, 1, (rng.integers(1, 9), rng.integers(1, 9)))
        cost[rng.uniform(size=cost.shape) < 0.3] = np.inf
        feasible = cost <= 0.6
        rows, cols = scipy_optimize.linear_sum_assignment(np.where(feasible, cost - 0.6, 0.0))
        expected = sum(cost[r, c] - 0.6 for r, c in zip(rows, cols) if feasible[r, c])
        got = solve_assignment(np.where(np.isfinite(cost), cost, 1e18), 0.6)
        assert sum(cost[r, c] - 0.6 for r, c in got) == pytest.approx(expected, abs=1e-9)


def test_core_agrees_with_the_numpy_reference_implementation():
    """The benchmark's numpy + scipy ReferenceTracker implements the same algorithm
    independently; on 40 moving objects over 60 frames both give every detection the same id."""
    pytest.importorskip('scipy.optimize', reason='scipy is needed for the reference')
    from map_tracking.tracking.bench import run_size
    from map_tracking.tracking import TrackerConfig
    # the scenario's objects turn harder than walkers: the acceleration noise of a random-motion model
    figures = run_size(40, seed=5, frames=(20, 40), config=TrackerConfig(
        reorder_latency=0.0, same_source_duplicate_distance=0.0, n_init_time=0.0, recovery_max_distance=0.0,
        accel_noise_xy=1.5))
    assert figures['agreement'] == 1.0
    assert figures['tracks'] == 40


def test_core_agrees_with_the_reference_with_appearance_in_the_second_stage():
    """The same agreement with the second stage's appearance veto and cost on (tracker.h, step 5), and a
    cascade so strict (cosine 0.01) that the second stage makes most of the matches."""
    pytest.importorskip('scipy.optimize', reason='scipy is needed for the reference')
    from map_tracking.tracking.bench import run_size
    # the rules the reference does not implement off (tracking.bench.run_size), a random-motion model's noise
    config = TrackerConfig(reorder_latency=0.0, max_cosine_distance=0.01, second_stage_max_cosine_distance=0.5,
                           second_stage_appearance_weight=1.0, same_source_duplicate_distance=0.0, n_init_time=0.0,
                           new_track_min_score=0.0, reid_max_age=0.0, recovery_max_distance=0.0, accel_noise_xy=1.5)
    assert config.validate() == ''
    figures = run_size(40, seed=5, frames=(20, 40), config=config)
    assert figures['agreement'] == 1.0
    assert 40 <= figures['tracks'] <= 44      # the veto may split off a track: both implementations alike
    with pytest.raises(ValueError, match='second_stage_appearance_weight'):
        Tracker(TrackerConfig(second_stage_appearance_weight=-0.5))


def test_reset_restarts_time_but_not_ids():
    tracker = Tracker(TrackerConfig(reorder_latency=0.0))
    tracker.update(DetectionBatch(100.0, 'front', 'bbox', [Detection([0, 0, 0])]))
    tracker.reset()
    assert tracker.num_tracks == 0 and math.isinf(tracker.last_stamp)
    result = tracker.update(DetectionBatch(1.0, 'front', 'bbox', [Detection([0, 0, 0])]))
    assert result.detections[0].track_id == 2
    assert tracker.stats.resets == 1 and tracker.stats.batches_late == 0
