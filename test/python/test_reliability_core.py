"""Reliability of the ROS-free cores (issue 10), no master needed.

- the tracker core (through its bindings) with 1000 objects at once: one confirmed track each, ids kept;
- bad detections (NaN / inf positions, non-finite covariance, embeddings of the wrong length) in the middle of
  a running tracker: rejected with a reason, counted, and the existing tracks untouched;
- batches with stamps from the far past / the future and out of order across cameras, through the reorder buffer;
- the gate core under thousands of random add/remove requests: its table always equals a plain model.

The long versions (1000 objects for 100 frames, with timings printed) run only with MAP_TRACKING_LOAD_TESTS=1.
"""
import math
import os
import random
import time

import numpy as np
import pytest

from map_tracking.gate.core import GateCore

try:
    from map_tracking.tracking import (AssociationOutcome, Detection, DetectionBatch, Tracker, TrackerConfig,
                                       TrackStatus)
except ImportError as error:  # not built, or devel/setup.bash not sourced
    Tracker = None
    _IMPORT_ERROR = str(error)

LOAD = os.environ.get('MAP_TRACKING_LOAD_TESTS') == '1'
LOAD_REASON = 'load test: run with MAP_TRACKING_LOAD_TESTS=1 (e.g. MAP_TRACKING_LOAD_TESTS=1 /usr/bin/python3 -m ' \
              'pytest -s test/python/test_reliability_core.py)'

needs_tracker = pytest.mark.skipif(Tracker is None, reason='map_tracking.tracking bindings not importable; build '
                                   'the workspace and source devel/setup.bash')


def grid(n, spacing=2.0):
    """n positions on a square grid, spacing m apart (far beyond every gate)."""
    side = int(math.ceil(math.sqrt(n)))
    return np.array([[spacing * (i % side), spacing * (i // side), 1.0] for i in range(n)])


def crowd_batch(t, positions, camera='front', dim=8):
    dets = []
    for i, p in enumerate(positions):
        e = np.zeros(dim)
        e[i % dim] = 1.0
        dets.append(Detection(list(p), covariance=np.eye(3) * 0.01, embedding=list(e), index=i))
    return DetectionBatch(t, camera, 'bbox', dets)


def run_crowd(n, frames, rate=15.0):
    tracker = Tracker(TrackerConfig(reorder_latency=0.0))
    base = grid(n)
    velocity = np.array([0.3, 0.0, 0.0])
    times = []
    for k in range(frames):
        t = k / rate
        batch = crowd_batch(t, base + velocity * t)
        start = time.perf_counter()
        result = tracker.update(batch)
        times.append(time.perf_counter() - start)
        assert result.batches_processed == 1
    return tracker, base + velocity * (frames - 1) / rate, times


@needs_tracker
def test_tracker_with_1000_objects_confirms_each_once():
    n = 1000
    tracker, last, times = run_crowd(n, frames=4)
    tracks = tracker.tracks()
    assert len(tracks) == n
    assert all(t.status == TrackStatus.CONFIRMED for t in tracks)
    assert sorted(t.id for t in tracks) == list(range(1, n + 1)), 'one id per object, none replaced'
    positions = np.array(sorted((tuple(t.position) for t in tracks)))
    np.testing.assert_allclose(positions, np.array(sorted(map(tuple, last))), atol=0.05)
    assert tracker.stats.tracks_created == n
    print(f'1000 objects: update {1e3 * np.median(times[1:]):.1f} ms (median of {len(times) - 1} frames)')


@needs_tracker
@pytest.mark.skipif(not LOAD, reason=LOAD_REASON)
def test_load_tracker_with_1000_objects_for_100_frames():
    n, frames = 1000, 100
    tracker, _, times = run_crowd(n, frames=frames)
    assert tracker.num_tracks == n
    assert tracker.stats.tracks_created == n, 'no object lost its track over 100 frames'
    times = np.array(times[3:]) * 1e3
    print(f'LOAD tracker core, {n} objects with 8-d embeddings, {frames} frames at 15 Hz: update median '
          f'{np.median(times):.1f} ms, p95 {np.percentile(times, 95):.1f} ms, max {times.max():.1f} ms')


@needs_tracker
def test_bad_detections_in_a_running_tracker_are_counted_and_change_no_track():
    tracker = Tracker(TrackerConfig(reorder_latency=0.0))
    good = lambda t: Detection([1.0 + 0.5 * t, 2.0, 1.0], covariance=np.eye(3) * 0.01, embedding=[1, 0, 0, 0],
                               index=0)
    for k in range(5):
        tracker.update(DetectionBatch(k / 10, 'front', 'bbox', [good(k / 10)]))
    (before,) = tracker.tracks()
    assert before.status == TrackStatus.CONFIRMED
    nan, inf = float('nan'), float('inf')
    bad = [
        Detection([nan, 2.0, 1.0], index=1),
        Detection([1.0, inf, 1.0], index=2),
        Detection([1.0, 2.0, 1.0], covariance=np.diag([0.01, nan, 0.01]), index=3),
        Detection([1.0, 2.0, 1.0], covariance=np.diag([0.01, inf, 0.01]), index=4),
        Detection([1.3, 2.0, 1.0], embedding=[1, 0, 0, 0, 0, 0, 0, 0], index=5),   # 8-d, the tracker uses 4-d
        Detection([1.3, 2.0, 1.0], embedding=[1, 0], index=6),                     # 2-d
        Detection([1.3, 2.0, 1.0], embedding=[nan, 0, 0, 0], index=7),              # non-finite embedding
    ]
    t = 0.5
    result = tracker.update(DetectionBatch(t, 'front', 'bbox', [good(t)] + bad))
    outcomes = {o.index: o for o in result.detections}
    assert outcomes[0].outcome == AssociationOutcome.MATCHED and outcomes[0].track_id == before.id
    for d in bad:
        o = outcomes[d.index]
        assert o.outcome == AssociationOutcome.INVALID, f'detection {d.index} was not rejected: {o.outcome}'
        assert o.reason, f'detection {d.index} rejected without a reason'
    assert 'expected 4' in outcomes[5].reason and 'expected 4' in outcomes[6].reason
    assert tracker.stats.detections_invalid == len(bad)
    (after,) = tracker.tracks()
    assert after.id == before.id and after.hits == before.hits + 1
    assert after.position[0] == pytest.approx(1.25, abs=0.05)


@needs_tracker
def test_stamps_far_past_future_and_out_of_order_across_cameras():
    """The reorder buffer of the core: out of order within the latency is processed in stamp order; older
    than the last processed stamp is late (dropped, counted); a non-finite stamp is invalid."""
    tracker = Tracker(TrackerConfig(reorder_latency=0.1))
    person = lambda t, camera: DetectionBatch(t, camera, 'bbox', [
        Detection([1.0 + 0.5 * t, 2.0, 1.0], covariance=np.eye(3) * 0.01, index=0)])
    # front at t, side at t - 0.05 arriving after it (a slower camera): both processed, in stamp order.
    for k in range(10):
        t = 1.0 + k / 10
        assert tracker.add_batch(person(t, 'front'))
        assert tracker.add_batch(person(t - 0.05, 'side'))
        tracker.process(t + 0.05)
    assert tracker.stats.batches_late == 0
    tracker.process(3.0)
    assert tracker.stats.batches_processed == 20
    (track,) = tracker.tracks()
    assert track.status == TrackStatus.CONFIRMED
    # Far past: older than what was processed -> late, counted, the track is untouched.
    assert not tracker.add_batch(person(-1000.0, 'side'))
    assert tracker.stats.batches_late == 1
    assert not tracker.add_batch(person(float('nan'), 'side'))
    assert tracker.stats.batches_invalid == 1
    assert [t.id for t in tracker.tracks()] == [track.id]


def test_gate_core_stays_consistent_under_random_requests():
    cameras = [f'cam{i}' for i in range(4)]
    detectors = [f'det{i}' for i in range(3)]
    core = GateCore(cameras, detectors)
    model = {c: set() for c in cameras}
    subscribed = set()
    rng = random.Random(7)
    for step in range(5000):
        camera = rng.choice(cameras + ['nope'])
        detector = rng.choice(detectors + ['nope'])
        add = rng.random() < 0.5
        decision = (core.add if add else core.remove)(camera, detector)
        valid = camera in model and detector in detectors
        expected = valid and ((detector not in model[camera]) if add else (detector in model[camera]))
        assert decision.success == expected, (step, camera, detector, add, decision.message)
        if expected:
            was_empty = not model[camera]
            (model[camera].add if add else model[camera].discard)(detector)
            assert decision.subscribe == (add and was_empty)
            assert decision.unsubscribe == (not add and not model[camera])
            if decision.subscribe:
                assert camera not in subscribed
                subscribed.add(camera)
            if decision.unsubscribe:
                subscribed.remove(camera)
        else:
            assert not decision.subscribe and not decision.unsubscribe
        # A frame now and then: counted on the open connections only.
        if step % 7 == 0:
            for d in core.detectors_of(camera):
                core.count_forwarded(camera, d)
            core.count_dropped(rng.choice(cameras), 'test')
        listed = {(s.camera, s.detector) for s in core.connections()}
        assert listed == {(c, d) for c in cameras for d in model[c]}
        assert subscribed == {c for c in cameras if model[c]}


def test_warn_throttle_per_kind_of_problem():
    from map_tracking.warn_throttle import MAX_KINDS, WarnThrottle, reason_kind
    assert reason_kind('track 17: position not finite, skipped') == 'track #: position not finite, skipped'
    throttle = WarnThrottle(5.0)
    first = throttle.filter(['track 1: position not finite, skipped', 'track 2: position not finite, skipped',
                             'track 3: velocity not finite, painted as standing'], 0.0)
    # One warning per kind, and a second kind is not hidden by the first.
    assert first == ['track 1: position not finite, skipped', 'track 3: velocity not finite, painted as standing']
    assert throttle.filter(['track 4: position not finite, skipped'], 4.9) == []
    assert throttle.filter(['track 5: position not finite, skipped'], 5.0) == [
        'track 5: position not finite, skipped (2 more of this kind since the last such warning)']
    # A flood of kinds shares one throttle past MAX_KINDS.
    flood = WarnThrottle(5.0)
    assert len(flood.filter([f'kind {"x" * i}' for i in range(MAX_KINDS + 100)], 0.0)) == MAX_KINDS + 1
