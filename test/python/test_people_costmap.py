"""The ROS-free people costmap core (map_tracking.navigation.costmap) on scripted tracks, no master."""
import math

import numpy as np
import pytest

from map_tracking.navigation.costmap import (CONFIRMED, ConfigError, CostmapConfig, PeopleCostmap, TracksInput,
                                             TrackState, costmap_config_from_params)

COV = np.diag([0.01, 0.01, 0.01, 0.04, 0.04, 0.01]).ravel().tolist()
FIXED = dict(mode='fixed', width=12.0, height=8.0, origin_x=-2.0, origin_y=-4.0, resolution=0.1)


def track(tid=1, pos=(0.0, 0.0), vel=(0.0, 0.0), tsu=0.0, state=CONFIRMED, cov=COV):
    return TrackState(tid, [pos[0], pos[1], 1.0], [vel[0], vel[1], 0.0], cov, state, tsu)


def msg(stamp, *tracks, frame='map'):
    return TracksInput(stamp, frame, list(tracks))


def cell(result, x, y):
    i = int(math.floor((x - result.origin_x) / result.resolution))
    j = int(math.floor((y - result.origin_y) / result.resolution))
    return int(result.grid[j, i])


def fixed(**kw):
    return PeopleCostmap(CostmapConfig(**{**FIXED, **kw}))


def test_standing_person_is_lethal_at_its_position_and_free_far_away():
    r = fixed().update(msg(0.0, track(pos=(1.0, 1.0))), 0.0)
    assert r.status == 'ok' and r.painted_tracks == 1 and r.grid.dtype == np.int8
    assert r.grid.shape == (80, 120)
    assert cell(r, 1.0, 1.0) == 100
    assert cell(r, 1.3, 1.0) == 100                   # inside body_radius 0.35
    assert 0 < cell(r, 1.5, 1.0) < 100                # Gaussian fall-off outside the body
    assert cell(r, 4.0, 1.0) == 0 and cell(r, 1.0, -3.0) == 0
    assert r.grid.min() == 0                          # known everywhere: 0 where no person is


def test_cost_peaks_along_the_predicted_path_and_decays_with_prediction_time():
    # 2 m/s along x: predictions every 0.25 s are 0.5 m apart.
    r = fixed(lethal_max_staleness=-1.0).update(msg(0.0, track(pos=(0.0, 0.0), vel=(2.0, 0.0))), 0.0)
    on_path = [cell(r, 2.0 * tau, 0.0) for tau in (0.0, 0.5, 1.0, 1.5, 2.0)]
    assert on_path[0] == 99
    assert all(a > b for a, b in zip(on_path, on_path[1:])), on_path
    assert on_path[4] == pytest.approx(99 * math.exp(-1.0), abs=2)     # exp(-tau / prediction_decay_time)
    assert cell(r, 2.0, 0.0) > cell(r, 2.0, 1.0)       # peak on the path, not beside it
    assert cell(r, -1.5, 0.0) == 0                     # nothing behind the person
    assert cell(r, 5.5, 0.0) == 0                      # nothing beyond the horizon (4 m + body + spread)


def test_prediction_starts_at_the_grid_stamp_not_the_tracks_stamp():
    costmap = fixed(lethal_max_staleness=-1.0, hold_time=1.0)
    r = costmap.update(msg(0.0, track(pos=(0.0, 0.0), vel=(2.0, 0.0))), 0.5)
    # The person is now at x = 1 (0.5 s after the tracks' stamp): strongest there, weaker at the old spot.
    row = r.grid[int((0.0 - r.origin_y) / r.resolution)]
    xs = r.origin_x + (np.arange(len(row)) + 0.5) * r.resolution
    peak_x = xs[row == row.max()]
    assert peak_x.min() >= 1.0 - 0.35 - 1e-6 and peak_x.max() <= 1.0 + 0.35 + 1e-6
    assert cell(r, 0.0, 0.0) < cell(r, 1.0, 0.0)


def test_covariance_spreads_the_cost():
    narrow = fixed().update(msg(0.0, track(pos=(1.0, 0.0))), 0.0)
    wide_cov = np.diag([0.25, 0.01, 0.01, 0.04, 0.04, 0.01]).ravel().tolist()   # 0.5 m std in x
    wide = fixed().update(msg(0.0, track(pos=(1.0, 0.0), cov=wide_cov)), 0.0)
    assert cell(wide, 2.0, 0.0) > cell(narrow, 2.0, 0.0)
    assert cell(wide, 1.0, 0.7) == cell(narrow, 1.0, 0.7)       # y spread unchanged
    # The velocity covariance widens later predictions: compare the width at tau = 2 s.
    mover = dict(pos=(0.0, 0.0), vel=(2.0, 0.0))
    sure = fixed().update(msg(0.0, track(**mover, cov=np.diag([.01, .01, .01, 1e-4, 1e-4, .01]).ravel())), 0.0)
    unsure = fixed().update(msg(0.0, track(**mover, cov=np.diag([.01, .01, .01, .2, .2, .01]).ravel())), 0.0)
    assert cell(unsure, 4.0, 0.9) > cell(sure, 4.0, 0.9)


def test_cost_decays_with_staleness():
    values = [cell(fixed(lethal_max_staleness=-1.0).update(msg(0.0, track(tsu=tsu)), 0.0), 0.0, 0.0)
              for tsu in (0.0, 0.5, 1.0, 2.0)]
    assert values[0] == 99
    assert all(a > b for a, b in zip(values, values[1:])), values
    assert values[2] == pytest.approx(99 * math.exp(-1.0), abs=1)
    # Beyond max_time_since_update the track is not painted; a stale track is not lethal.
    assert fixed().update(msg(0.0, track(tsu=3.0)), 0.0).grid.max() == 0
    assert cell(fixed().update(msg(0.0, track(tsu=0.6)), 0.0), 0.0, 0.0) < 100


def test_tentative_tracks_and_other_labels_are_skipped_when_configured():
    tentative = track(state=0)
    assert fixed().update(msg(0.0, tentative), 0.0).grid.max() == 0
    assert fixed(confirmed_only=False).update(msg(0.0, tentative), 0.0).grid.max() == 100
    chair = track()
    chair.label = 'chair'
    assert fixed(labels=('person',)).update(msg(0.0, chair), 0.0).grid.max() == 0


def test_deleted_track_clears_at_once_no_ghost():
    costmap = fixed()
    a, b = track(1, pos=(0.0, 0.0)), track(2, pos=(5.0, 0.0))
    r = costmap.update(msg(0.0, a, b), 0.0)
    assert cell(r, 0.0, 0.0) == 100 and cell(r, 5.0, 0.0) == 100
    r = costmap.update(msg(0.1, b), 0.1)               # the tracker deleted track 1
    assert cell(r, 5.0, 0.0) == 100
    assert (r.grid[:, :int((3.0 - r.origin_x) / r.resolution)] == 0).all()   # nothing left of track 1
    r = costmap.update(msg(0.2), 0.2)                  # and track 2
    assert r.grid.max() == 0 and r.grid.min() == 0 and len(r.points) == 0


def test_moving_person_leaves_no_trail():
    costmap = fixed(horizon=0.0)
    for k in range(20):
        r = costmap.update(msg(0.1 * k, track(pos=(0.2 * k, 0.0), vel=(2.0, 0.0))), 0.1 * k)
    assert cell(r, 3.8, 0.0) == 100
    assert cell(r, 0.0, 0.0) == 0 and cell(r, 2.0, 0.0) == 0


def _walk(costmap, missing=(), missed_detection=()):
    """A person walking at 1 m/s, tracks at 15 Hz; `missing`: steps without a tracks message; `missed_detection`:
    steps where the tracker coasts (time_since_update grows)."""
    results, tsu = [], 0.0
    for k in range(30):
        t = k / 15.0
        tsu = tsu + 1 / 15.0 if k in missed_detection else 0.0
        tracks = None if k in missing else msg(t, track(pos=(t, 0.0), vel=(1.0, 0.0), tsu=tsu))
        results.append(costmap.update(tracks, t))
    return results


def _flicker(results, k):
    """Cells on before and after step k but off at step k."""
    before, now, after = (results[i].grid > 0 for i in (k - 1, k, k + 1))
    return int((before & after & ~now).sum())


def test_one_missing_tracks_message_makes_no_flicker():
    ref = _walk(fixed())
    held = _walk(fixed(), missing={15})
    # The held message predicted forward gives (nearly) the same grid; the person's body stays lethal. The
    # held message is 1/15 s older: staleness weight exp(-1/15) = 0.94, i.e. at most ~6 of 99 weaker.
    assert cell(held[15], 1.0, 0.0) == 100
    diff = held[15].grid.astype(int) - ref[15].grid.astype(int)
    assert int(np.abs(diff).max()) <= 7
    assert not (ref[15].grid > 0)[held[15].grid == 0].any()      # no cell of the reference switched off
    assert _flicker(held, 15) == 0
    # Negative control: without the hold the grid goes empty for one message (the flicker we avoid).
    no_hold = _walk(fixed(hold_time=0.0), missing={15})
    assert no_hold[15].grid.max() == 0 and no_hold[16].grid.max() == 100
    assert _flicker(no_hold, 15) > 100


def test_one_missed_detection_makes_no_flicker():
    ref = _walk(fixed())
    coast = _walk(fixed(), missed_detection={15})
    assert cell(coast[15], 1.0, 0.0) == 100
    diff = coast[15].grid.astype(int) - ref[15].grid.astype(int)
    assert diff.max() <= 0 and diff.min() >= -10          # a little weaker, not gone
    assert _flicker(coast, 15) == 0
    # Negative control: without hysteresis (mark = clear) the blob's rim does flicker.
    no_hysteresis = _walk(fixed(mark_threshold=5, clear_threshold=5, staleness_decay_time=0.1),
                          missed_detection={15})
    assert _flicker(no_hysteresis, 15) > 0


def test_hysteresis_keeps_weak_cells_on_until_clear_threshold():
    # A cell valued between clear_threshold (5) and mark_threshold (10) is on only if it was on before.
    costmap = fixed(prediction_decay_time=0.0, horizon=0.0)
    strong = costmap.update(msg(0.0, track(tsu=0.0)), 0.0)
    weak_after = costmap.update(msg(0.1, track(tsu=1.2)), 0.1)      # weight exp(-1.2) ~ 0.3
    fresh = fixed(prediction_decay_time=0.0, horizon=0.0).update(msg(0.1, track(tsu=1.2)), 0.1)
    assert (weak_after.grid > 0).sum() > (fresh.grid > 0).sum()
    assert ((fresh.grid > 0) & (weak_after.grid == 0)).sum() == 0
    assert (strong.grid > 0).sum() >= (weak_after.grid > 0).sum()
    kept = weak_after.grid[(weak_after.grid > 0) & (fresh.grid == 0)]
    assert kept.min() >= 5 and kept.max() < 10


def test_rolling_window_follows_the_robot():
    costmap = PeopleCostmap(CostmapConfig(mode='rolling', width=6.0, height=4.0, resolution=0.1))
    r = costmap.update(msg(0.0, track(pos=(10.0, 0.0))), 0.0, robot_xy=(0.0, 0.0))
    assert r.grid.shape == (40, 60)
    assert r.origin_x == pytest.approx(-3.0) and r.origin_y == pytest.approx(-2.0)
    assert r.grid.max() == 0 and r.painted_tracks == 1     # outside the window: painted nowhere, no crash
    assert len(r.points) > 0                               # but still in the cloud
    r = costmap.update(msg(0.1, track(pos=(10.0, 0.0))), 0.1, robot_xy=(9.03, 0.51))
    assert r.origin_x == pytest.approx(6.0) and r.origin_y == pytest.approx(-1.5)   # snapped to cells
    assert cell(r, 10.0, 0.0) == 100
    with pytest.raises(ValueError):
        costmap.update(None, 0.2, robot_xy=None)


def test_fixed_map_bounds_and_a_person_on_the_edge():
    r = fixed().update(msg(0.0, track(pos=(-2.0, -4.0)), track(2, pos=(9.9, 3.9))), 0.0)
    assert r.origin_x == pytest.approx(-2.0) and r.origin_y == pytest.approx(-4.0)
    assert r.grid[0, 0] == 100 and r.grid[-1, -1] == 100


def test_unknown_before_tracks_and_after_timeout():
    costmap = fixed(tracks_timeout=1.0)
    r = costmap.update(None, 0.0)
    assert r.status == 'no tracks yet' and (r.grid == -1).all()
    assert (costmap.update(msg(0.1), 0.1).grid == 0).all()
    r = costmap.update(None, 1.5)
    assert r.status == 'tracks timed out' and (r.grid == -1).all()


def test_bad_input_is_reported_not_fatal():
    nan_pos = track(1, pos=(float('nan'), 0.0))
    nan_vel = track(2, pos=(3.0, 0.0), vel=(float('nan'), 0.0))
    not_psd = track(3, pos=(6.0, 0.0), cov=np.diag([-1.0, 0.01, 0.01, -0.5, 0.04, 0.01]).ravel().tolist())
    nan_cov = track(4, pos=(8.0, 2.0), cov=[float('nan')] * 36)
    short_cov = track(5, pos=(8.0, -2.0), cov=[0.1] * 5)
    r = fixed().update(msg(0.0, nan_pos, nan_vel, not_psd, nan_cov, short_cov), 0.0)
    assert r.painted_tracks == 4
    text = ' '.join(r.problems)
    assert 'track 1: position not finite' in text and 'track 2: velocity not finite' in text
    assert 'track 4: covariance' in text and 'track 5: covariance' in text
    for x, y in ((3.0, 0.0), (6.0, 0.0), (8.0, 2.0), (8.0, -2.0)):
        assert cell(r, x, y) == 100
    assert np.isfinite(r.points).all()
    wrong_frame = fixed().update(msg(0.0, track(), frame='odom'), 0.0)
    assert 'frame' in wrong_frame.problems[0] and wrong_frame.status == 'no tracks yet'


def test_time_jump_back_resets():
    costmap = fixed()
    costmap.update(msg(5.0, track()), 5.0)
    r = costmap.update(None, 1.0)
    assert 'jumped back' in r.problems[0] and r.status == 'no tracks yet'


def test_cloud_has_current_and_predicted_positions_with_body_rings():
    r = fixed(cloud_horizon=0.5, cloud_ring_points=4).update(msg(0.0, track(pos=(1.0, 0.0), vel=(1.0, 0.0))), 0.0)
    assert r.points.dtype == np.float32 and r.points.shape == (3 * 5, 3)      # tau 0, 0.25, 0.5 x (1 + 4)
    centres = r.points[::5]
    np.testing.assert_allclose(centres[:, 0], [1.0, 1.25, 1.5], atol=1e-6)
    np.testing.assert_allclose(centres[:, 2], 1.0)
    ring = r.points[1:5, :2] - centres[0, :2]
    np.testing.assert_allclose(np.linalg.norm(ring, axis=1), 0.35, atol=1e-6)
    assert fixed(cloud_z=0.4).update(msg(0.0, track()), 0.0).points[:, 2].max() == pytest.approx(0.4)


def test_config_validation_names_key_and_allowed_values():
    with pytest.raises(ConfigError, match='~mode'):
        costmap_config_from_params({'mode': 'sliding'})
    with pytest.raises(ConfigError, match='~resolution'):
        costmap_config_from_params({'resolution': 0.0})
    with pytest.raises(ConfigError, match='mark_threshold'):
        costmap_config_from_params({'mark_threshold': 1, 'clear_threshold': 3})
    with pytest.raises(ConfigError, match='~horizon'):
        costmap_config_from_params({'horizon': 'long'})
    with pytest.raises(ConfigError, match='unknown parameter'):
        costmap_config_from_params({'horizn': 1.0})
    assert costmap_config_from_params({'labels': ['person'], 'width': 4}).labels == ('person',)


def test_shipped_yaml_matches_the_defaults():
    import os
    import yaml
    path = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'people_costmap.yaml')
    with open(path) as f:
        params = yaml.safe_load(f)
    node_only = {k: params.pop(k) for k in ('publish_rate', 'robot_frame', 'warn_throttle')}
    assert node_only['publish_rate'] > 0
    params['labels'] = tuple(params['labels'])
    assert costmap_config_from_params(params) == CostmapConfig()


def test_hysteresis_state_moves_with_the_rolling_window():
    # The same weakening person seen from a robot that stands still and from one that drives 0.3 m, 0.2 m:
    # in world coordinates the cells kept on by the hysteresis must be the same.
    def run(robot_path):
        costmap = PeopleCostmap(CostmapConfig(mode='rolling', width=6.0, height=6.0, horizon=0.0,
                                              prediction_decay_time=0.0))
        results = [costmap.update(msg(0.1 * k, track(pos=(1.0, 0.5), tsu=tsu)), 0.1 * k, robot)
                   for k, (tsu, robot) in enumerate(zip((0.0, 1.2), robot_path))]
        return results[-1]
    still, moving = run([(0.0, 0.0), (0.0, 0.0)]), run([(0.0, 0.0), (0.3, 0.2)])
    assert moving.origin_x == pytest.approx(still.origin_x + 0.3)
    world = [(x, y) for x in np.arange(-0.5, 2.5, 0.1) + 0.05 for y in np.arange(-1.0, 2.0, 0.1) + 0.05]
    assert sum(cell(still, x, y) > 0 for x, y in world) > 0
    assert all(cell(still, x, y) == cell(moving, x, y) for x, y in world)


def test_one_message_of_thousands_of_tracks_paints_only_max_tracks_nearest_the_centre():
    # 2000 people in a ring 5..9 m from the centre of the fixed map (x 4, y 0), 10 in the middle (at most 1.5 m).
    rng = np.random.default_rng(3)
    angles, radii = rng.uniform(0, 2 * np.pi, 2000), rng.uniform(5.0, 9.0, 2000)
    far = [track(100 + i, pos=(4.0 + r * math.cos(a), r * math.sin(a))) for i, (a, r) in enumerate(zip(angles, radii))]
    near = [track(1 + i, pos=(3.0 + 0.3 * i, -0.5 + 0.1 * i)) for i in range(10)]
    tentative = [track(5000 + i, pos=(4.0, 0.0), state=0) for i in range(3000)]   # not painted: not counted
    costmap = fixed(max_tracks=10)
    r = costmap.update(msg(0.0, *(far + tentative + near)), 0.0)
    assert r.painted_tracks == 10
    assert r.problems[0] == '2010 tracks to paint, more than max_tracks (10): painted the 10 nearest to the window centre'
    for t in near:
        assert cell(r, t.position[0], t.position[1]) == 100
    assert not any(cell(r, t.position[0], t.position[1]) for t in far
                   if -2.0 < t.position[0] < 10.0 and -4.0 < t.position[1] < 4.0)
    # Under the cap nothing changes and nothing is said.
    r = fixed(max_tracks=10).update(msg(0.0, *near), 0.0)
    assert r.painted_tracks == 10 and r.problems == []


def test_problems_of_one_message_are_bounded():
    bad = [track(i, pos=(float('nan'), 0.0)) for i in range(1000)]
    r = fixed(max_tracks=1000).update(msg(0.0, *bad), 0.0)
    assert len(r.problems) == 11
    assert r.problems[-1] == '990 more problem(s) with this tracks message'
