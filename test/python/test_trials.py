"""run_trials (map_tracking.evaluation.trials): the offline paper experiment through the simulated
detector core, the tracker bindings and the online evaluator."""
import math

import numpy as np
import pytest

try:
    from map_tracking.tracking import TrackerConfig
except ImportError as error:
    pytest.skip(f'map_tracking.tracking bindings not importable ({error}); build the workspace and source '
                f'devel/setup.bash', allow_module_level=True)

from map_tracking.evaluation import trials


def test_two_trial_smoke_run_gives_finite_metrics(tmp_path):
    out = tmp_path / 'table.md'
    assert trials.main(['--trials', '2', '--frames', '40', '--output', str(out)]) == 0
    text = out.read_text()
    assert 'SIMULATED' in text and '| all |' in text
    specs = trials.make_specs(2, 40, 0)
    per_type, overall = trials.run_all(specs, trials.DETECTOR_CONFIGS)
    for r in overall.values():
        assert r.clear.frames == 80
        assert all(math.isfinite(v) for v in (r.mota, r.motp, r.idf1))
        assert r.clear.tp > 0
    csv = tmp_path / 'table.csv'
    assert trials.main(['--trials', '1', '--frames', '20', '--output', str(csv)]) == 0
    assert csv.read_text().startswith('detector,trials,frames,mota')


def test_design_covers_the_eight_trial_types():
    specs = trials.make_specs(40, 150, 0)
    assert sum(s.frames for s in specs) == 6000
    assert {(s.robot, s.people, s.path) for s in specs} == set(trials.TRIAL_TYPES)
    assert len(trials.TRIAL_TYPES) == 8 and len({s.seed for s in specs}) == 40


def test_crossing_passes_through_the_blind_spot():
    """The 'crossing' person is seen by the front camera, then by neither, then by the back camera."""
    rig = trials.default_rig()
    rng = np.random.default_rng(0)
    paths, heights = trials.people_paths('stationary', 1, 'crossing', 10.0, rng)
    seen = []
    for k in range(150):
        t = k / 15.0
        views, _ = trials.ground_truth_views(rig, (0.0, 0.0, 0.0), np.array([paths[0](t)]), heights)
        seen.append(tuple(c for c, rec in views.items() if any(r.visible_fraction >= trials.VISIBLE_MIN for r in rec)))
    runs = [s for i, s in enumerate(seen) if i == 0 or s != seen[i - 1]]
    assert runs == [('front',), (), ('back',)]


def test_perfect_detector_gives_mota_one_and_no_id_switches():
    config = TrackerConfig(n_init=1)   # confirmed at the first detection: no FN while a track is tentative
    for spec in trials.make_specs(8, 90, 5):
        if spec.path != 'in_view' or spec.people != 1:
            continue
        r = trials.run_trial(spec, trials.perfect_detector_config(), config)
        assert r.clear.idsw == 0, spec.name
        assert r.mota == pytest.approx(1.0), (spec.name, r.summary())
        assert r.motp > 0.98


def test_noisy_detector_does_worse_than_the_perfect_one():
    spec = trials.make_specs(3, 90, 1)[2]   # stationary, two people in view (they occlude each other)
    perfect = trials.run_trial(spec, trials.perfect_detector_config())
    noisy = trials.run_trial(spec, trials.SimDetectorConfig(detect_prob=0.6, false_positive_rate=0.5,
                                                            noise_b=0.05))
    assert noisy.mota < perfect.mota
    assert noisy.motp < perfect.motp


def test_camera_rig_is_the_simulators():
    render = pytest.importorskip('map_tracking.sim.render', reason='simulator core not importable')
    rig = trials.default_rig()
    cams = render.default_cameras()
    assert [c.name for c in cams] == [m.name for m in rig.cameras]
    for c, m in zip(cams, rig.cameras):
        for base in [(0.0, 0.0, 0.0), (1.0, 2.0, 0.7)]:
            np.testing.assert_allclose(trials.camera_pose(m, base), render.camera_pose(c, base), atol=1e-12)
    fx, _, cx, cy = cams[0].intrinsics()
    assert (rig.fx, rig.cx, rig.cy) == pytest.approx((fx, cx, cy))


def test_cnn_detector_on_rendered_frames_tracks_a_person_in_view():
    """The CNN path of run_trials: rendered images -> shipped CenterNet -> depth lift -> tracker."""
    import os
    from map_tracking.detection.pipeline import package_dir
    weights = os.path.join(package_dir(), 'models', 'centernet_mobilenetv2_person.pth')
    if not os.path.isfile(weights):
        pytest.skip(f'no committed detector weights at {weights} (train them with train_detector)')
    torch = pytest.importorskip('torch')
    torch.set_num_threads(1)
    from map_tracking.evaluation.trials_cnn import CnnTrialConfig, build_pipeline
    pipeline = build_pipeline(CnnTrialConfig(input_size=256, embedder='histogram', threads=1))
    spec = trials.make_specs(1, 25, 3)[0]          # stationary robot, one person walking across the front view
    assert (spec.robot, spec.people, spec.path) == ('stationary', 1, 'in_view')
    r = trials.run_trial(spec, pipeline, TrackerConfig(n_init=2))
    assert r.clear.idsw == 0 and r.mota > 0.5, r.summary()
    assert r.motp > 0.5   # within 0.5 m on average: the 3D lift from the rendered depth works


def test_tracker_params_override_the_defaults_and_bad_ones_are_refused(tmp_path, capsys):
    from map_tracking.tracking import SecondStageMetric
    c = trials.tracker_config_from(['second_stage_max_cosine_distance=0.4', 'n_init=5',
                                    'second_stage_metric=mahalanobis'])
    assert c.second_stage_max_cosine_distance == pytest.approx(0.4) and c.track.n_init == 5
    assert c.second_stage_metric == SecondStageMetric.MAHALANOBIS
    assert c.max_age == TrackerConfig().max_age          # the rest stays at the defaults
    for bad, why in (('n_init', 'KEY=VALUE'), ('no_such_key=1', 'unknown key'),
                     ('validate=1', 'unknown key'), ('n_init=many', 'expected an integer'),
                     ('second_stage_max_cosine_distance=3', 'second_stage_max_cosine_distance'),
                     ('second_stage_metric=cosine', 'allowed: euclidean, mahalanobis')):
        with pytest.raises(ValueError, match=why):
            trials.tracker_config_from([bad])
    # the command says so and exits 2, before running anything
    assert trials.main(['--trials', '1', '--frames', '5', '--tracker-param', 'max_age=-1']) == 2
    assert 'max_age' in capsys.readouterr().err


def test_tracker_param_reaches_the_trials(tmp_path):
    """The same trial with a tracker that confirms at the first hit and with one that never confirms within
    the trial: the override must change what is tracked (and the header says which values were used)."""
    out = tmp_path / 'table.md'
    assert trials.main(['--trials', '1', '--frames', '20', '--config', 'sim (no embeddings)',
                        '--tracker-param', 'n_init=1000', '--output', str(out)]) == 0
    text = out.read_text()
    assert 'config/tracker.yaml with n_init=1000' in text
    # no track is ever confirmed: nothing is tracked, so every ground-truth row is a miss (MOTA 0)
    row = [line for line in text.splitlines() if line.startswith('| sim (no embeddings) | all |')][0]
    cells = [c.strip() for c in row.strip('|').split('|')]
    assert float(cells[3]) == pytest.approx(0.0) and int(cells[9]) == 0       # MOTA, FP


def test_with_a_perfect_detector_the_tracker_keeps_every_visible_person_through_the_blind_spot():
    """The reference row: people crossing from the front camera through the blind spot into the back camera, and
    two people occluding each other, detected perfectly -- the tracker's own losses are no ID switch and no
    interruption while a person is visible (what Frag still counts is the ground truth dropping hidden people)."""
    specs = [s for s in trials.make_specs(8, 150, 0) if s.robot == 'stationary' and s.people == 2]
    assert {s.path for s in specs} == {'in_view', 'crossing'}
    for spec in specs:
        r = trials.run_trial(spec, trials.DETECTOR_CONFIGS[trials.PERFECT_CONFIG])
        assert r.clear.idsw == 0, spec.name
        assert r.clear.frag_present == 0, (spec.name, r.summary())
        assert r.clear.fp == 0, spec.name
    # negative control: without the blind-spot memory (tracks dropped after 0.5 s) the crossing people come back
    # under new ids
    crossing = [s for s in specs if s.path == 'crossing'][0]
    short = trials.tracker_config_from(['max_age=0.5', 'reid_max_age=0'])
    assert trials.run_trial(crossing, trials.DETECTOR_CONFIGS[trials.PERFECT_CONFIG], short).clear.idsw > 0


def _walker_frames(missed=(), clutter=None, n=60, rate=15.0):
    """One person walking along x at 1 m/s, 3 m ahead of one camera, detected exactly every frame except those in
    ``missed``; ``clutter``: a frame -> (x, y) of a detection that is nobody."""
    from map_tracking.tracking import Detection, DetectionBatch
    frames = []
    for f in range(n):
        t = f / rate
        p = np.array([t, 3.0, 0.85])
        dets = [] if f in missed else [Detection(p, np.eye(3) * 0.01, 'person', [], index=0, score=0.9)]
        if clutter and f in clutter:
            dets.append(Detection(np.array([*clutter[f], 0.85]), np.eye(3) * 0.01, 'person', [], index=1, score=0.9))
        frames.append(trials.TrialFrame(t, [DetectionBatch(t, 'front', 'sim_detector', dets)], [1], p[None],
                                        np.array([True])))
    return frames


def test_visible_fragmentation_causes_name_what_was_near_the_unmatched_person():
    """A person missed by the detector for 1 s while visible: their track coasts (unpublished) and is matched again
    -- one visible fragmentation, the detector's miss with the track held; the counts equal the table's column.
    Negative controls: detected every frame, nothing; with a detection 0.9 m from the person in two of the
    missed frames and still no published track there, the cause is 'detected, not published'."""
    missed = set(range(20, 35))
    frames = _walker_frames(missed)
    causes = trials.visible_fragmentation_causes(frames)
    assert causes == {trials.FRAG_CAUSES[0]: 0, trials.FRAG_CAUSES[1]: 1, trials.FRAG_CAUSES[2]: 0}
    assert sum(causes.values()) == trials.score_trial(frames).clear.frag_present == 1
    assert sum(trials.visible_fragmentation_causes(_walker_frames()).values()) == 0
    near = {f: (f / 15.0, 3.9) for f in (25, 26)}      # 0.9 m beside the person, inside the gap
    causes = trials.visible_fragmentation_causes(_walker_frames(missed, near))
    assert causes[trials.FRAG_CAUSES[0]] == 1 and sum(causes.values()) == 1


def test_frag_causes_flag_adds_the_causes_table(tmp_path, capsys):
    out = tmp_path / 't.md'
    assert trials.main(['--trials', '2', '--frames', '40', '--config', 'sim + embeddings (128-d)', '--frag-causes',
                        '--output', str(out)]) == 0
    text = out.read_text()
    assert 'Causes of the visible fragmentations' in text and '| sim + embeddings (128-d) |' in text.split('Causes')[1]
