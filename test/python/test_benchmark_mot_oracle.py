"""The benchmark's detection ceiling (a perfect tracker on given detections) and its loss breakdown, on a
hand-made case whose numbers are counted by hand; the frame-step-aware gap interpolation of the ceiling's ideal
gap filling; the tune's objective and descent."""
import numpy as np
import pytest

from map_tracking.benchmark import oracle
from map_tracking.benchmark.mot_benchmark import FrameDetections, score_world
from map_tracking.benchmark.oracle import interpolate_rows
from map_tracking.evaluation.mot_io import MotTable


def _table(rows):
    """rows: (frame, id, x, y) -> a MOT15 table with world columns (boxes unused here), frame-sorted."""
    rows = sorted(rows, key=lambda r: (r[0], r[1]))
    k = len(rows)
    return MotTable(np.array([r[0] for r in rows], float), np.array([r[1] for r in rows], np.int64),
                    np.tile([0.0, 0.0, 10.0, 20.0], (k, 1)), np.array([r[2:4] for r in rows], float).reshape(k, 2),
                    np.ones(k), None, 'mot15')


# Two people walking along x, 1 m per frame: person 1 at (f, 0), person 2 at (f, 5), frames 1..4.
GT = _table([(f, pid, f, y) for f in range(1, 5) for pid, y in ((1, 0.0), (2, 5.0))])


def _frames():
    """Detections (x, y) per frame. Frame 1: both people (0.1 m off) and a false detection far away;
    frame 2: person 1 only (person 2 missed); frame 3: person 1 1.5 m off (beyond 1 m: no use), person 2;
    frame 4: both, plus a second detection 0.5 m from person 1 (one-to-one: only the closer is assigned)."""
    dets = {1: [(1.1, 0.0), (1.0, 5.1), (10.0, 10.0)],
            2: [(2.0, 0.1)],
            3: [(3.0, 1.5), (3.0, 5.0)],
            4: [(4.0, 0.5), (4.0, 0.1), (4.0, 4.9)]}
    out = []
    for f in range(1, 5):
        xy = np.array(dets[f], float)
        pos = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)
        out.append(FrameDetections(f, np.tile([0.0, 0.0, 10.0, 20.0], (len(xy), 1)), np.ones(len(xy)), pos,
                                   np.tile(np.eye(3) * 0.01, (len(xy), 1, 1))))
    return out


def test_oracle_assignment_is_one_to_one_within_the_distance():
    a = oracle.oracle_assignment(GT, _frames(), max_distance=1.0)
    assert a[1] == {0: 1, 1: 2}                 # the false detection (index 2) is dropped
    assert a[2] == {0: 1}
    assert a[3] == {1: 2}                       # 1.5 m off: not assigned
    assert a[4] == {1: 1, 2: 2}                 # the closer of the two detections of person 1


def test_detection_ceiling_counted_by_hand():
    frames = _frames()
    r = score_world(GT, oracle.oracle_tracks(GT, frames, 1.0))
    # 8 gt rows; assigned: 2 + 1 + 1 + 2 = 6; misses: person 2 in frame 2, person 1 in frame 3
    assert (r.clear.tp, r.clear.fn, r.clear.fp, r.clear.idsw) == (6, 2, 0, 0)
    assert r.mota == pytest.approx(0.75)
    assert r.idf1 == pytest.approx(2 * 6 / (2 * 6 + 2))
    # ideal gap filling: both misses lie between two assigned frames and are interpolated onto the person
    ri = score_world(GT, oracle.oracle_tracks(GT, frames, 1.0, interpolate=True))
    assert (ri.clear.tp, ri.clear.fn, ri.clear.fp) == (8, 0, 0)
    assert ri.mota == pytest.approx(1.0) and ri.idf1 == pytest.approx(1.0)
    # a tighter threshold changes the ceiling: at 0.05 m only the exact detection (3, 5) counts
    r5 = score_world(GT, oracle.oracle_tracks(GT, frames, 0.05), max_distance=0.05)
    assert (r5.clear.tp, r5.clear.fp) == (1, 0)


def test_loss_breakdown_counted_by_hand():
    frames = _frames()
    # A tracker's output: person 1 as track 7 in frames 1, 2, 4 (exact); person 2 as track 8 in frame 1 and,
    # 1.5 m off, in frame 4; a false track 10 in frame 1. Person 2's detection of frame 3 went to track 9,
    # never output (a tentative track).
    hyp = _table([(1, 7, 1.0, 0.0), (2, 7, 2.0, 0.0), (4, 7, 4.0, 0.0),
                  (1, 8, 1.0, 5.0), (4, 8, 4.0, 6.5), (1, 10, 10.0, 10.0)])
    record = [(1, 0, 7), (1, 1, 8), (1, 2, 10), (2, 0, 7), (3, 1, 9), (4, 1, 7), (4, 2, 8)]
    b = oracle.loss_breakdown(GT, frames, hyp, record, 1.0)
    assert b['GT'] == 8 and b['TP'] == 4 and b['FN'] == 4
    assert b['FN no det'] == 2 and b['FN no det, inside a track gap'] == 2   # p2 f2, p1 f3
    assert b['FN det unconfirmed'] == 1                                    # p2 f3 (track 9)
    assert b['FN det other'] == 1                                          # p2 f4: track 8 output 1.5 m off
    assert b['FP'] == 2 and b['FP no gt'] == 2 and b['FP near gt'] == 0
    assert b['IDs'] == 0
    # the counts add up
    assert b['TP'] + b['FN'] == b['GT']
    assert b['FN no det'] + b['FN det unconfirmed'] + b['FN det other'] == b['FN']
    # a second track on person 1 in frame 2, 0.3 m away: an FP near a person
    hyp2 = _table([*zip(hyp.frame.astype(int), hyp.ids, hyp.world[:, 0], hyp.world[:, 1]), (2, 11, 2.3, 0.0)])
    b2 = oracle.loss_breakdown(GT, frames, hyp2, record, 1.0)
    assert b2['FP'] == 3 and b2['FP near gt'] == 1


def test_ceiling_breakdown_has_only_detection_misses():
    frames = _frames()
    table = oracle.oracle_tracks(GT, frames, 1.0)
    rec = [(f, j, gid) for f, a in oracle.oracle_assignment(GT, frames, 1.0).items() for j, gid in a.items()]
    b = oracle.loss_breakdown(GT, frames, table, rec, 1.0)
    assert b['FN'] == b['FN no det'] == 2 and b['FP'] == 0 and b['FN det unconfirmed'] == 0


def test_tracker_n_init_time_through_the_bindings():
    """The tentative life cycle in seconds too (TrackerConfig.n_init_time; 0 = n_init hits alone)."""
    try:
        from map_tracking.tracking import Detection, DetectionBatch, Tracker, TrackerConfig
    except ImportError as e:
        pytest.skip(f'map_tracking.tracking bindings not importable ({e}); build the workspace and source '
                    f'devel/setup.bash')
    def confirmed_after(fps, **kw):
        tr = Tracker(TrackerConfig(**{'reorder_latency': 0.0, 'n_init_time': 0.0, **kw}))
        for k in range(40):
            tr.update(DetectionBatch(k / fps, 'cam', 'det', [Detection([0.1 * k / fps, 0.0, 0.0])]))
            if any(s.confirmed for s in tr.tracks()):
                return k + 1                  # hits
        return None

    assert confirmed_after(7.0, n_init=5) == 5 and confirmed_after(30.0, n_init=5) == 5
    # 0.3 s as well as the hits: 5 hits at 7 Hz (the 4th, 3/7 = 0.43 s, spans it already), 10 hits at 30 Hz
    # (9/30 = 0.3 s)
    assert confirmed_after(7.0, n_init=5, n_init_time=0.3) == 5
    assert confirmed_after(30.0, n_init=5, n_init_time=0.3) == 10
    assert confirmed_after(7.0, n_init=2, n_init_time=0.3) == 4
    with pytest.raises(ValueError, match='n_init_time'):
        Tracker(TrackerConfig(n_init_time=-1.0))


def test_ideal_gap_filling_writes_only_frames_of_the_sequence():
    # a track seen at frames 1 and 7 of a sequence that keeps every 2nd frame (1, 3, 5, 7)
    rows = [(1, 4, np.zeros(4), np.array([0.0, 0.0])), (7, 4, np.full(4, 6.0), np.array([6.0, 0.0]))]
    every = interpolate_rows(rows, 10)
    assert sorted(r[0] for r in every) == [1, 2, 3, 4, 5, 6, 7]
    odd = interpolate_rows(rows, 10, frames=[1, 3, 5, 7])
    assert sorted(r[0] for r in odd) == [1, 3, 5, 7]
    np.testing.assert_allclose([r[3][0] for r in sorted(odd, key=lambda r: r[0])], [0, 2, 4, 6])
    assert len(interpolate_rows(rows, 4, frames=[1, 3, 5, 7])) == 2          # the gap (5 numbers) is too long


# --- the tune's world objective on train sequences ------------------------------------------------------------
def test_train_world_ground_truth_and_distractor_rule():
    from map_tracking.geometry.cameras import HomographyGround
    from map_tracking.benchmark.tune import score_world_train, with_ground_truth_world
    # level camera: y = 500 / (v - 200), x = (u - 320) / (v - 200)
    model = HomographyGround(np.array([[1.0, 0.0, -320.0], [0.0, 0.0, 500.0], [0.0, 1.0, -200.0]]))
    boxes = np.array([[300.0, 200.0, 40.0, 100.0],      # feet at (320, 300): (0, 5) m
                      [100.0, 220.0, 40.0, 80.0],       # feet at (120, 300): (-2, 5) m, a distractor (class 7)
                      [500.0, 100.0, 40.0, 90.0]])      # feet at (520, 190): above the horizon -> NaN
    gt = MotTable(np.ones(3), np.array([1, 2, 3]), boxes, np.full((3, 2), np.nan), np.ones(3),
                  np.array([1, 7, 1]), 'mot16')
    gw = with_ground_truth_world(gt, model)
    np.testing.assert_allclose(gw.world[:2], [[0.0, 5.0], [-2.0, 5.0]])
    assert np.isnan(gw.world[2]).all()
    # hypotheses: one on the person (0.3 m off), one on the distractor's box (dropped, not a FP), one 3 m off
    hyp = MotTable(np.ones(3), np.array([10, 11, 12]), np.array([boxes[0], boxes[1], [0.0, 0.0, 5.0, 5.0]]),
                   np.array([[0.3, 5.0], [-2.0, 5.0], [3.0, 5.0]]), np.ones(3), None, 'mot15')
    res = score_world_train(gw, hyp)
    assert res.clear.tp == 1 and res.clear.fp == 1 and res.clear.fn == 0
    # without the distractor rule (no classes), the distractor row is a ground-truth row like any other
    plain = with_ground_truth_world(MotTable(gt.frame, gt.ids, gt.boxes, gt.world, gt.conf, None, 'mot15'), model)
    res2 = score_world_train(plain, hyp)
    assert res2.clear.tp == 2 and res2.clear.fp == 1


def test_tune_objective_rejects_an_unknown_metric():
    from map_tracking.benchmark.tune import objective
    with pytest.raises(ValueError, match='allowed: world, iou, both'):
        objective([], None, 'mota')


def test_decimated_train_sets_keep_every_kth_frame_and_its_ground_truth_only():
    from types import SimpleNamespace

    from map_tracking.benchmark.mot_benchmark import RunConfig
    from map_tracking.benchmark.tune import _rate, decimated, objective
    seq = SimpleNamespace(fps=4.0, synthetic=False, view=None)   # the fields of mot_benchmark.Sequence the tune reads
    (s, gt, kept), = decimated([(seq, GT, _frames())], 2)
    assert s is seq and [fd.frame for fd in kept] == [1, 3]
    assert sorted(set(gt.frame.tolist())) == [1, 3] and len(gt) == 4
    assert _rate(4.0, kept) == 2.0 and _rate(4.0, _frames()) == 4.0
    (_, gt1, kept1), = decimated([(seq, GT, _frames())], 1)
    assert len(gt1) == len(GT) and len(kept1) == 4
    # frames 1 and 3 with n_init 1: both people confirmed at once and the far false detection too (FP in frame 1;
    # missed in frame 3, it coasts, which coast_after 0 does not publish); person 1's detection 1.5 m off in
    # frame 3 (FN + FP): TP 3, FN 1, FP 2 of 4 rows -> MOTA 0.25. Scored against the whole ground truth instead,
    # frames 2 and 4 add 4 misses (0.125).
    run = RunConfig(appearance=False, tracker={'n_init': 1, 'max_euclidean_distance': 3.0, 'n_init_time': 0.0,
                                               'same_source_duplicate_distance': 0.0, 'coast_after': 0.0})
    assert objective(decimated([(seq, GT, _frames())], 2), run)['MOTA'] == pytest.approx(0.25)
    assert objective([(seq, GT, kept)], run)['MOTA'] == pytest.approx(0.125)
    for bad in (0, 1.5, -2):
        with pytest.raises(ValueError, match='integer >= 1'):
            decimated([(seq, GT, _frames())], bad)


def test_identity_breakdown_counted_by_hand():
    """Two people, 8 frames, each detection exactly on its person: track 10 follows person 1 for 4 frames and
    person 2 for 4 (one switch), tracks 11 and 12 hold the other halves (4 detections of each person off their
    main track); track 13 (2 detections, never output) counts for neither; a change lasting fewer than
    min_run detections is no switch."""
    gt = _table([(f, pid, f, y) for f in range(1, 9) for pid, y in ((1, 0.0), (2, 5.0))])
    frames = [FrameDetections(f, np.tile([0.0, 0.0, 10.0, 20.0], (2, 1)), np.ones(2),
                              np.array([[f, 0.0, 0.0], [f, 5.0, 0.0]]), np.tile(np.eye(3) * 0.01, (2, 1, 1)))
              for f in range(1, 9)]
    record = ([(f, 0, 10) for f in range(1, 5)] + [(f, 1, 10) for f in range(5, 9)] + [(f, 1, 11) for f in range(1, 5)]
              + [(f, 0, 12) for f in range(5, 9)] + [(f, 0, 13) for f in (1, 2)])
    hyp = _table([(f, 10, 0.0, 0.0) for f in range(1, 9)] + [(1, 11, 0.0, 0.0), (5, 12, 0.0, 0.0)])
    assert oracle.identity_breakdown(gt, frames, hyp, record) == {'person switches': 1, 'off the main track': 8}
    assert oracle.identity_breakdown(gt, frames, hyp, record, min_run=5)['person switches'] == 0
    single = [(f, 0, 10) for f in range(1, 9)] + [(f, 1, 11) for f in range(1, 9)]
    assert oracle.identity_breakdown(gt, frames, hyp, single) == {'person switches': 0, 'off the main track': 0}


def test_same_source_duplicate_rule_through_the_bindings():
    """A second box near a confirmed track that the same frame updated starts no track (0 = off: two tracks)."""
    try:
        from map_tracking.tracking import Detection, DetectionBatch, Tracker, TrackerConfig
    except ImportError as e:
        pytest.skip(f'map_tracking.tracking bindings not importable ({e}); build the workspace and source '
                    f'devel/setup.bash')
    def tracks_after(same_source_duplicate_distance=0.0):
        tr = Tracker(TrackerConfig(reorder_latency=0.0, n_init=1, n_init_time=0.0,
                                   same_source_duplicate_distance=same_source_duplicate_distance))
        tr.update(DetectionBatch(0.0, 'cam', 'det', [Detection([2.0, 0.0, 0.0])]))
        for k in range(1, 5):
            tr.update(DetectionBatch(k / 7.0, 'cam', 'det', [Detection([2.0, 0.0, 0.0]), Detection([2.0, 0.4, 0.0])]))
        return len(tr.tracks())

    assert tracks_after() == 2 and tracks_after(same_source_duplicate_distance=0.75) == 1
    assert tracks_after(same_source_duplicate_distance=0.3) == 2
    with pytest.raises(ValueError, match='same_source_duplicate_distance'):
        Tracker(TrackerConfig(same_source_duplicate_distance=-1.0))


# --- the coordinate descent over the tracker's keys -------------------------------------------------------------
def _walk_with_a_miss():
    """One person walking 0.5 m per frame at 1 fps, missed in frame 4."""
    from types import SimpleNamespace
    gt = _table([(f, 1, 0.5 * f, 0.0) for f in range(1, 7)])
    frames = [FrameDetections(f, np.array([[0.0, 0.0, 10.0, 20.0]]), np.ones(1), np.array([[0.5 * f, 0.0, 0.0]]),
                              np.eye(3)[None] * 0.01) for f in (1, 2, 3, 5, 6)]
    frames.insert(3, FrameDetections(4, np.zeros((0, 4)), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3, 3))))
    return [(SimpleNamespace(fps=1.0, synthetic=False, view=None), gt, frames)]


def test_the_published_output_rule_decides_what_a_row_holds():
    """A confirmed track missed for one frame (at 1 fps) is in that frame's row only when coast_after allows the
    missed frame itself (> 0): the benchmark writes what the node publishes as CONFIRMED, nothing filled in
    afterwards."""
    from map_tracking.benchmark.mot_benchmark import RunConfig
    from map_tracking.benchmark.tune import objective
    sets = _walk_with_a_miss()
    quick = {'n_init': 1, 'n_init_time': 0.0}
    assert objective(sets, RunConfig(appearance=False, tracker={**quick, 'coast_after': 0.0}))['MOTA'] == \
        pytest.approx(5 / 6)
    assert objective(sets, RunConfig(appearance=False, tracker={**quick, 'coast_after': 0.5}))['MOTA'] == \
        pytest.approx(1.0)


def test_coordinate_descent_moves_tracker_keys_of_its_grid_only():
    from map_tracking.benchmark.mot_benchmark import RunConfig
    from map_tracking.benchmark.tune import coordinate_descent, objective
    sets = _walk_with_a_miss()
    base = RunConfig(appearance=False, tracker={'n_init': 1, 'n_init_time': 0.0, 'coast_after': 0.0})
    grid = {'coast_after': [0.0, 0.5, 1.0], 'n_init': [1, 2]}
    end = coordinate_descent(sets, base, passes=1, log=lambda *_: None, grid=grid)
    assert end.tracker == {'n_init': 1, 'n_init_time': 0.0, 'coast_after': 0.5}
    assert objective(sets, end)['MOTA'] == pytest.approx(1.0)
    assert (end.appearance, end.score_scale) == (base.appearance, base.score_scale)


def test_coupled_keys_move_together_where_one_at_a_time_cannot(monkeypatch):
    """A step that pays only with a partner value other than the current one (each key alone changes nothing) is
    out of reach of single-key moves and found by a joint move; a pair with a key outside the grid is skipped, and
    a joint gain under the margin moves nothing."""
    from map_tracking.benchmark import tune as tune_mod
    from map_tracking.benchmark.mot_benchmark import RunConfig
    gain = {'value': 0.01}

    def fake_objective(sets, config, metric='world', trials=()):
        on = config.tracker.get('reid_max_age') == 5.0 and config.tracker.get('reid_max_cosine_distance') == 0.3
        score = 0.8 + (gain['value'] if on else 0.0)
        return {'MOTA': score, 'IDF1': score, 'score': score}
    monkeypatch.setattr(tune_mod, 'objective', fake_objective)
    grid = {'reid_max_age': [0.0, 5.0], 'reid_max_cosine_distance': [0.2, 0.3]}
    pair = [('reid_max_age', 'reid_max_cosine_distance')]
    base = RunConfig(tracker={'reid_max_age': 0.0, 'reid_max_cosine_distance': 0.2})
    quiet = dict(passes=1, log=lambda *_: None, grid=grid)
    assert tune_mod.coordinate_descent([], base, **quiet) == base
    joint = tune_mod.coordinate_descent([], base, coupled=pair, **quiet)
    assert joint.tracker == {'reid_max_age': 5.0, 'reid_max_cosine_distance': 0.3}
    assert tune_mod.coordinate_descent([], base, coupled=[('reid_max_age', 'n_init')], **quiet) == base
    gain['value'] = 0.002                                          # under the 0.003 margin
    assert tune_mod.coordinate_descent([], base, coupled=pair, **quiet) == base
    assert all(a in tune_mod.TRACKER_GRID and b in tune_mod.TRACKER_GRID for a, b in tune_mod.COUPLED_KEYS)


def test_ablation_switches_each_feature_against_the_yaml(monkeypatch):
    """`tune --ablation`: the yaml's values, without views, and each FEATURES entry switched -- every row is the
    objective of the values it names (a fake objective records what it was given)."""
    from map_tracking.benchmark import tune as tune_mod
    from map_tracking.tracking.config import tracker_values
    seen = []

    def fake_objective(sets, config, metric='world', trials=()):
        seen.append((config.views, dict(config.tracker)))
        return {'MOTA': 0.5, 'IDF1': 0.5, 'score': 0.5 + 0.01 * len(seen)}
    monkeypatch.setattr(tune_mod, 'objective', fake_objective)
    monkeypatch.setattr(tune_mod, 'train_sets', lambda *a, **k: [])
    monkeypatch.setattr(tune_mod, 'train_trials', lambda *a, **k: [])
    rows = tune_mod.ablation(None, None, {}, {}, log=lambda *_: None)
    assert len(rows) == 2 + len(tune_mod.FEATURES)
    assert seen[0] == (True, {}) and seen[1] == (False, {})
    values = tracker_values()
    assert seen[2] == (True, {'coast_after': values['max_age']})
    assert {'reid_max_age': 0.0} in [t for _, t in seen]
    assert rows[3]['score'] == pytest.approx(0.54)          # the 4th objective the fake was asked for
