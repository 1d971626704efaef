"""The benchmark's detection ceiling (a perfect tracker on given detections) and its loss breakdown, on a
hand-made case whose numbers are counted by hand; and the frame-step-aware gap interpolation."""
import numpy as np
import pytest

from map_tracking.benchmark import oracle
from map_tracking.benchmark.mot_benchmark import FrameDetections, interpolate, score_world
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


def test_interpolation_writes_only_frames_of_the_sequence():
    # a track seen at frames 1 and 7 of a sequence that keeps every 2nd frame (1, 3, 5, 7)
    rows = [(1, 4, np.zeros(4), np.array([0.0, 0.0])), (7, 4, np.full(4, 6.0), np.array([6.0, 0.0]))]
    every = interpolate(rows, 10)
    assert sorted(r[0] for r in every) == [1, 2, 3, 4, 5, 6, 7]
    odd = interpolate(rows, 10, frames=[1, 3, 5, 7])
    assert sorted(r[0] for r in odd) == [1, 3, 5, 7]
    np.testing.assert_allclose([r[3][0] for r in sorted(odd, key=lambda r: r[0])], [0, 2, 4, 6])
    assert len(interpolate(rows, 4, frames=[1, 3, 5, 7])) == 2          # the gap (5 numbers) is too long


def test_stitch_joins_a_broken_track_by_motion_and_appearance():
    from map_tracking.benchmark.mot_benchmark import stitch
    fps = 10.0
    box = np.zeros(4)
    # one person walking 1 m/s along x, lost for frames 11..15 (0.6 s between the two tracks' rows); track 3
    # starts at the same time 10 m away
    rows = ([(f, 1, box, np.array([0.1 * f, 0.0])) for f in range(1, 11)]
            + [(f, 2, box, np.array([0.1 * f, 0.0])) for f in range(16, 26)]
            + [(f, 3, box, np.array([0.1 * f, 10.0])) for f in range(16, 26)])
    joined, root = stitch(rows, fps, max_gap=1.0, max_distance=1.0)
    assert root == {1: 1, 2: 1, 3: 3}
    assert sorted({r[1] for r in joined}) == [1, 3] and len(joined) == len(rows)
    # the gap is longer than max_gap: nothing joined
    assert stitch(rows, fps, max_gap=0.5, max_distance=1.0)[1] == {1: 1, 2: 2, 3: 3}
    # the extrapolation matters: a track that starts where the person stood 0.6 s before is 0.6 m off
    back = rows[:10] + [(f, 2, box, np.array([0.1 * f - 0.6, 0.0])) for f in range(16, 26)]
    assert stitch(back, fps, 1.0, max_distance=0.5)[1][2] == 2
    assert stitch(back, fps, 1.0, max_distance=0.7)[1][2] == 1
    # appearance veto: orthogonal mean embeddings are cosine distance 1 apart
    emb = {1: np.array([1.0, 0.0]), 2: np.array([0.0, 1.0]), 3: np.array([1.0, 0.0])}
    assert stitch(rows, fps, 1.0, 1.0, max_cosine=0.3, embeddings=emb)[1][2] == 2
    emb[2] = np.array([0.96, 0.28])
    assert stitch(rows, fps, 1.0, 1.0, max_cosine=0.3, embeddings=emb)[1][2] == 1


def test_stitch_joins_tracks_of_one_person_that_overlap_briefly():
    """Protocol 9: a hand-over to a second track of the same person that coexists with the first for a few
    frames. Without the overlap join the first track is joined across the second's life to a later piece
    (and interpolation would duplicate the second); with it the three pieces chain, one row per frame."""
    from map_tracking.benchmark.mot_benchmark import interpolate, stitch
    fps = 10.0
    box = np.zeros(4)

    def walk(tid, frames, dy=0.0):
        return [(f, tid, box, np.array([0.1 * f, dy])) for f in frames]

    # person walking 1 m/s along x: track 1 frames 1-20, track 2 (0.05 m beside) 18-44, track 3 (0.3 m beside)
    # 43-60; track 4 is a neighbour 3 m away over frames 15-35
    rows = (walk(1, range(1, 21)) + walk(2, range(18, 45), 0.05) + walk(3, range(43, 61), 0.3)
            + walk(4, range(15, 36), 3.0))
    # no overlap join (the default): 1 -> 3 over the 2.2 s gap, 2 stays alone beside it
    joined, root = stitch(rows, fps, max_gap=4.0, max_distance=1.0)
    assert root == {1: 1, 2: 2, 3: 1, 4: 4}
    filled = interpolate(joined, 40)
    assert sum(1 for r in filled if r[1] == 1 and 21 <= r[0] <= 42) == 22      # the gap, beside track 2
    # overlap join: 1 -> 2 (3 frames shared, 0.05 m apart), then 2 -> 3 (2 frames shared, 0.25 m apart)
    joined, root = stitch(rows, fps, 4.0, 1.0, max_overlap=0.5, overlap_distance=0.5)
    assert root == {1: 1, 2: 1, 3: 1, 4: 4}
    frames_1 = sorted(r[0] for r in joined if r[1] == 1)
    assert frames_1 == list(range(1, 61))
    # in the shared frames the earlier track's row is kept
    assert all(r[3][1] == 0.0 for r in joined if r[1] == 1 and 18 <= r[0] <= 20)
    assert all(r[3][1] == 0.05 for r in joined if r[1] == 1 and 43 <= r[0] <= 44)
    assert len(joined) == len(rows) - 5
    # too long a shared time, too far apart meanwhile, or different appearance: not joined
    assert stitch(rows, fps, 4.0, 1.0, max_overlap=0.15, overlap_distance=0.5)[1][2] == 2
    assert stitch(rows, fps, 4.0, 1.0, max_overlap=0.5, overlap_distance=0.04)[1][2] == 2
    emb = {1: np.array([1.0, 0.0]), 2: np.array([0.0, 1.0]), 3: np.array([1.0, 0.0]), 4: np.array([1.0, 0.0])}
    assert stitch(rows, fps, 4.0, 1.0, 0.3, emb, max_overlap=0.5, overlap_distance=0.5)[1][2] == 2
    # the neighbour shares frames with tracks 1 and 2 but is 3 m away: never joined, even when generous
    assert stitch(rows, fps, 4.0, 1.0, max_overlap=4.0, overlap_distance=2.0)[1][4] == 4
    # a track wholly inside another's life is no successor (it neither starts nor ends later)
    inside = walk(1, range(1, 41)) + walk(5, range(10, 20), 0.05)
    assert stitch(inside, fps, 4.0, 1.0, max_overlap=4.0, overlap_distance=1.0)[1] == {1: 1, 5: 5}
    from map_tracking.benchmark.mot_benchmark import RunConfig
    with pytest.raises(ValueError, match='stitch_max_overlap'):
        RunConfig(stitch_max_overlap=-1.0)


def test_absorb_relabels_a_lone_track_inside_a_stitched_gap():
    """Protocol 10: a short track of the same person inside the gap of a stitched track becomes part of it
    (no duplicate beside the interpolated gap, no identity switch to it and back); a neighbour, a track off
    the path, or one reaching beyond the gap (without slack) stays as it is."""
    from map_tracking.benchmark.mot_benchmark import RunConfig, absorb
    fps = 10.0
    box = np.zeros(4)

    def walk(tid, frames, dy=0.0):
        return [(f, tid, box, np.array([0.1 * f, dy])) for f in frames]

    # stitched: track 3 (frames 41-60) was joined to track 1 (1-20); inside the gap: track 2 (26-32, 0.2 m
    # beside the path), track 4 (24-34, a neighbour 3 m away), track 5 (17-23, starts 0.3 s before the gap)
    rows = (walk(1, range(1, 21)) + walk(1, range(41, 61)) + walk(2, range(26, 33), 0.2)
            + walk(4, range(24, 35), 3.0) + walk(5, range(17, 24), 0.1))
    root = {1: 1, 3: 1, 2: 2, 4: 4, 5: 5}
    out, new_root = absorb(rows, root, fps, max_distance=1.0)
    assert new_root == {1: 1, 3: 1, 2: 1, 4: 4, 5: 5}
    assert sorted(r[0] for r in out if r[1] == 1) == list(range(1, 21)) + list(range(26, 33)) + list(range(41, 61))
    assert len(out) == len(rows)
    # with slack track 5 joins too; in the frames it shares with track 1 (17-20) track 1's row is kept
    out, new_root = absorb(rows, root, fps, max_distance=1.0, slack=0.5)
    assert new_root[5] == 1 and new_root[4] == 4
    assert all(r[3][1] == 0.0 for r in out if r[1] == 1 and 17 <= r[0] <= 20)
    assert sorted(r[0] for r in out if r[1] == 1)[:27] == list(range(1, 24)) + list(range(26, 30))
    assert len(out) == len(rows) - 4
    # too far from the path: nothing joins; and a lone track is never a host
    assert absorb(rows, root, fps, max_distance=0.15)[1] == root
    lone_only = walk(7, range(1, 21)) + walk(7, range(41, 61)) + walk(8, range(26, 33))
    assert absorb(lone_only, {7: 7, 8: 8}, fps, max_distance=1.0)[1] == {7: 7, 8: 8}
    with pytest.raises(ValueError, match='stitch_absorb'):
        RunConfig(stitch_absorb_distance=-1.0)


def test_tracker_n_init_time_through_the_bindings():
    """The optional tentative life cycle in seconds (TrackerConfig.n_init_time, default 0 = n_init hits)."""
    try:
        from map_tracking.tracking import Detection, DetectionBatch, Tracker, TrackerConfig
    except ImportError as e:
        pytest.skip(f'map_tracking.tracking bindings not importable ({e}); build the workspace and source '
                    f'devel/setup.bash')
    assert TrackerConfig().n_init_time == 0.0

    def confirmed_after(fps, **kw):
        tr = Tracker(TrackerConfig(reorder_latency=0.0, **kw))
        for k in range(40):
            tr.update(DetectionBatch(k / fps, 'cam', 'det', [Detection([0.1 * k / fps, 0.0, 0.0])]))
            if any(s.confirmed for s in tr.tracks()):
                return k + 1                  # hits
        return None

    assert confirmed_after(7.0, n_init=5) == 5 and confirmed_after(30.0, n_init=5) == 5
    # 0.3 s: 4 hits at 7 Hz (3/7 = 0.43 s), 10 hits at 30 Hz (9/30 = 0.3 s); n_init is not used
    assert confirmed_after(7.0, n_init=5, n_init_time=0.3) == 4
    assert confirmed_after(30.0, n_init=5, n_init_time=0.3) == 10
    with pytest.raises(ValueError, match='n_init_time'):
        Tracker(TrackerConfig(n_init_time=-1.0))


# --- offline RTS smoothing ----------------------------------------------------------------------------------
def _noisy_walk(n=60, fps=7.0, sigma=0.3, seed=3):
    """A person walking at 1.2 m/s along a straight line, seen at `fps` with foot-point noise `sigma` m."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fps
    truth = np.stack([1.2 * t, 0.5 * t], axis=1)
    z = truth + rng.normal(0.0, sigma, truth.shape)
    r = np.tile(np.eye(2) * sigma ** 2, (n, 1, 1))
    return t, truth, z, r


def test_rts_smoother_is_exact_on_a_noiseless_constant_velocity_track():
    from map_tracking.benchmark.mot_benchmark import rts_smooth
    t = np.array([0.0, 0.1, 0.2, 0.5, 0.9, 1.0])                    # uneven steps (a gap)
    z = np.stack([2.0 + 1.5 * t, -1.0 + 0.3 * t], axis=1)
    out = rts_smooth(t, z, np.tile(np.eye(2) * 1e-6, (len(t), 1, 1)), accel_noise=0.5)
    np.testing.assert_allclose(out, z, atol=1e-3)


def test_rts_smoother_reduces_foot_point_noise_and_follows_the_measurements_with_large_process_noise():
    from map_tracking.benchmark.mot_benchmark import rts_smooth
    t, truth, z, r = _noisy_walk()
    raw = np.sqrt(np.mean(np.sum((z - truth) ** 2, axis=1)))
    smooth = np.sqrt(np.mean(np.sum((rts_smooth(t, z, r, 0.5) - truth) ** 2, axis=1)))
    assert smooth < 0.5 * raw                                        # 0.42 m -> well under 0.21 m
    # negative control: with a huge process noise the model trusts each measurement, and nothing is smoothed
    loose = rts_smooth(t, z, r, 1e4)
    assert np.abs(loose - z).max() < 0.1 * 0.3


def test_rts_smoother_follows_a_turn_better_than_the_measurements():
    from map_tracking.benchmark.mot_benchmark import rts_smooth
    rng = np.random.default_rng(8)
    t = np.arange(80) / 7.0
    ang = np.where(t < 5.0, 0.0, (t - 5.0) * 0.4)                    # walks straight, then turns at 0.4 rad/s
    vel = np.stack([np.cos(ang), np.sin(ang)], axis=1) * 1.2
    truth = np.cumsum(vel / 7.0, axis=0)
    z = truth + rng.normal(0.0, 0.3, truth.shape)
    out = rts_smooth(t, z, np.tile(np.eye(2) * 0.09, (80, 1, 1)), 0.5)
    err = np.linalg.norm(out - truth, axis=1)
    assert err.max() < 0.6 and err.mean() < np.linalg.norm(z - truth, axis=1).mean()


def test_smooth_tracks_replaces_matched_rows_only():
    from map_tracking.benchmark.mot_benchmark import smooth_tracks
    t, truth, z, r = _noisy_walk(n=20, fps=10.0)
    frames = [FrameDetections(k + 1, np.zeros((1, 4)), np.ones(1), np.array([[*z[k], 0.0]]),
                              np.array([np.pad(r[k], (0, 1))])) for k in range(20)]
    rows = [(k + 1, 7, np.zeros(4), z[k].copy()) for k in range(20)]
    coasted = (21, 7, np.zeros(4), np.array([99.0, 99.0]))         # no detection of its own
    fates = [(k + 1, 0, 7) for k in range(20)]
    out = smooth_tracks(rows + [coasted], fates, frames, 10.0, 0.5)
    assert len(out) == 21
    assert np.array_equal(out[-1][3], coasted[3])
    got = np.array([o[3] for o in out[:20]])
    assert np.linalg.norm(got - truth, axis=1).mean() < np.linalg.norm(z - truth, axis=1).mean()
    # a track id without fates is left as it is
    assert np.array_equal(smooth_tracks(rows, [], frames, 10.0, 0.5)[3][3], rows[3][3])


def test_smoother_process_noise_is_its_own_key_or_the_trackers():
    """Protocol 15: run.smooth_accel_noise sets the smoother's process noise; None falls back to the tracker's
    accel_noise_xy; a smaller noise follows the detections less closely; bad values are refused."""
    from map_tracking.benchmark.mot_benchmark import RunConfig, smoother_accel_noise, run_tracker
    assert smoother_accel_noise(RunConfig(tracker={'accel_noise_xy': 0.7})) == 0.7
    assert smoother_accel_noise(RunConfig(smooth_accel_noise=0.15, tracker={'accel_noise_xy': 0.7})) == 0.15
    t, truth, z, r = _noisy_walk(n=40, fps=10.0, sigma=0.3)
    frames = [FrameDetections(k + 1, np.zeros((1, 4)), np.ones(1), np.array([[*z[k], 0.0]]),
                              np.array([np.pad(r[k], (0, 1))])) for k in range(40)]
    cfg = dict(appearance=False, smooth=True, tracker={'n_init': 1, 'accel_noise_xy': 3.0,
                                                       'max_euclidean_distance': 3.0})
    def error(**kw):
        out = run_tracker(frames, 10.0, RunConfig(**cfg, **kw)).table
        assert len(np.unique(out.ids)) == 1 and len(out) == 40
        return np.linalg.norm(out.world[np.argsort(out.frame)] - truth, axis=1).mean()
    # on a straight walk a smaller process noise smooths more, and so lands nearer the truth
    assert error(smooth_accel_noise=0.1) < error() - 0.02
    assert error(smooth_accel_noise=3.0) == pytest.approx(error())
    for bad in (0.0, -1.0):
        with pytest.raises(ValueError, match='smooth_accel_noise'):
            RunConfig(smooth_accel_noise=bad)


# --- the tune's world objective on train sequences ------------------------------------------------------------
def test_train_world_ground_truth_and_distractor_rule():
    from map_tracking.benchmark.ground_plane import HomographyGround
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


def test_online_rows_drop_every_offline_step():
    from map_tracking.benchmark.mot_benchmark import RunConfig, online_config
    offline = RunConfig(backfill_tentative=True, stitch_max_gap=4.0, smooth=True, interpolate_max_gap=3.0,
                        coast_output=0.5, tracker={'n_init': 5})
    on = online_config(offline)
    assert (on.backfill_tentative, on.stitch_max_gap, on.smooth, on.interpolate_max_gap) == (False, 0.0, False, 0.0)
    assert on.coast_output == 0.5 and on.tracker == {'n_init': 5}        # online parts are kept


def test_decimated_train_sets_keep_every_kth_frame_and_its_ground_truth_only():
    from types import SimpleNamespace

    from map_tracking.benchmark.mot_benchmark import RunConfig
    from map_tracking.benchmark.tune import _rate, decimated, objective
    seq = SimpleNamespace(fps=4.0, synthetic=False)   # the fields of mot_benchmark.Sequence that the tune reads
    (s, gt, kept), = decimated([(seq, GT, _frames())], 2)
    assert s is seq and [fd.frame for fd in kept] == [1, 3]
    assert sorted(set(gt.frame.tolist())) == [1, 3] and len(gt) == 4
    assert _rate(4.0, kept) == 2.0 and _rate(4.0, _frames()) == 4.0
    (_, gt1, kept1), = decimated([(seq, GT, _frames())], 1)
    assert len(gt1) == len(GT) and len(kept1) == 4
    # frames 1 and 3: both people confirmed (n_init 2, backfilled), person 1 1.5 m off in frame 3 (FN + FP),
    # the far false detection never confirmed: TP 3, FN 1, FP 1 of 4 rows -> MOTA 0.5. Scored against the
    # whole ground truth instead, frames 2 and 4 would add 4 misses (0.25).
    run = RunConfig(appearance=False, backfill_tentative=True, tracker={'n_init': 2, 'max_euclidean_distance': 3.0})
    assert objective(decimated([(seq, GT, _frames())], 2), run)['MOTA'] == pytest.approx(0.5)
    assert objective([(seq, GT, kept)], run)['MOTA'] == pytest.approx(0.25)
    for bad in (0, 1.5, -2):
        with pytest.raises(ValueError, match='integer >= 1'):
            decimated([(seq, GT, _frames())], bad)


def test_online_rows_take_the_online_section_of_the_config():
    from map_tracking.benchmark.cli import online_run_config
    from map_tracking.benchmark.mot_benchmark import RunConfig, online_config
    offline = RunConfig(backfill_tentative=True, stitch_max_gap=4.0, smooth=True, interpolate_max_gap=3.0,
                        tracker={'n_init': 5, 'max_age': 1.0})
    assert online_run_config(offline, {}) == online_config(offline)            # no section: the offline values
    on = online_run_config(offline, {'online': {'tracker': {'max_age': 3.0}, 'coast_output': 0.5}})
    assert on.tracker == {'max_age': 3.0}        # the whole tracker set: n_init back to its default, not 5
    assert on.coast_output == 0.5 and not on.smooth and on.stitch_max_gap == 0.0 and not on.backfill_tentative
    with pytest.raises(ValueError, match='unknown key.*smooth'):
        online_run_config(offline, {'online': {'smooth': True}})


def test_coordinate_descent_searches_only_the_given_grid():
    """With the online grid the descent can move coast_output and tracker values, never an offline step. One
    person walks 0.5 m per frame at 1 fps and is missed in frame 4: a confirmed track coasting through it fills
    the miss (coast_output 0.5 s is no frame; 1 s is one), which backfill or interpolation would also do."""
    from types import SimpleNamespace

    from map_tracking.benchmark.mot_benchmark import RunConfig, online_config
    from map_tracking.benchmark.tune import coordinate_descent, objective
    gt = _table([(f, 1, 0.5 * f, 0.0) for f in range(1, 7)])
    frames = [FrameDetections(f, np.array([[0.0, 0.0, 10.0, 20.0]]), np.ones(1), np.array([[0.5 * f, 0.0, 0.0]]),
                              np.eye(3)[None] * 0.01) for f in (1, 2, 3, 5, 6)]
    frames.insert(3, FrameDetections(4, np.zeros((0, 4)), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3, 3))))
    sets = [(SimpleNamespace(fps=1.0, synthetic=False), gt, frames)]
    base = online_config(RunConfig(appearance=False, tracker={'n_init': 1}))
    grid = {'coast_output': [0.0, 0.5, 1.0], 'n_init': [1, 2]}
    end = coordinate_descent(sets, base, passes=1, log=lambda *_: None, grid=grid)
    assert objective(sets, base)['MOTA'] == pytest.approx(5 / 6)
    assert end.coast_output == 1.0 and objective(sets, end)['MOTA'] == pytest.approx(1.0)
    # every other field is the base's: no offline step was switched on
    assert (end.backfill_tentative, end.smooth, end.stitch_max_gap, end.interpolate_max_gap) == \
        (False, False, 0.0, 0.0)
    assert end.tracker == {'n_init': 1}


def test_coupled_keys_move_together_where_one_at_a_time_cannot(monkeypatch):
    """Protocol 11: a step that pays only with a partner value other than the current one (here: absorption
    at 1 m with 0.5 s slack; each key alone changes nothing) is out of reach of single-key moves and found by a
    joint move; a pair with a key outside the grid is skipped, and a joint gain under the margin moves nothing."""
    from map_tracking.benchmark import tune as tune_mod
    from map_tracking.benchmark.mot_benchmark import RunConfig
    gain = {'value': 0.01}

    def fake_objective(sets, config, metric='world'):
        on = config.stitch_absorb_distance == 1.0 and config.stitch_absorb_slack == 0.5
        score = 0.8 + (gain['value'] if on else 0.0)
        return {'MOTA': score, 'IDF1': score, 'score': score}
    monkeypatch.setattr(tune_mod, 'objective', fake_objective)
    grid = {'stitch_absorb_distance': [0.0, 1.0], 'stitch_absorb_slack': [0.0, 0.5]}
    pair = [('stitch_absorb_distance', 'stitch_absorb_slack')]
    base = RunConfig()
    quiet = dict(passes=1, log=lambda *_: None, grid=grid)
    single = tune_mod.coordinate_descent([], base, **quiet)
    assert (single.stitch_absorb_distance, single.stitch_absorb_slack) == (0.0, 0.0)
    joint = tune_mod.coordinate_descent([], base, coupled=pair, **quiet)
    assert (joint.stitch_absorb_distance, joint.stitch_absorb_slack) == (1.0, 0.5)
    skipped = tune_mod.coordinate_descent([], base, coupled=[('stitch_absorb_distance', 'cleave_window')], **quiet)
    assert skipped == base
    gain['value'] = 0.002                                          # under the 0.003 margin
    assert tune_mod.coordinate_descent([], base, coupled=pair, **quiet) == base
    assert all(a in tune_mod.RUN_GRID and b in tune_mod.RUN_GRID for a, b in tune_mod.COUPLED_KEYS)


def _embedded_frames(embeddings):
    """One detection per frame (frames 1..n) with the given 2-d embeddings."""
    out = []
    for f, e in enumerate(embeddings, start=1):
        out.append(FrameDetections(f, np.array([[0.0, 0.0, 10.0, 20.0]]), np.ones(1), np.array([[f, 0.0, 0.0]]),
                                   np.eye(3)[None] * 0.01, np.array([e], float)))
    return out


def test_cleave_cuts_a_track_where_its_appearance_changes():
    from map_tracking.benchmark.mot_benchmark import cleave
    a, b = [1.0, 0.0], [0.0, 1.0]                        # two people, orthogonal embeddings (cosine distance 1)
    frames = _embedded_frames([a] * 6 + [b] * 6)
    rows = [(f, 7, np.zeros(4), np.array([f, 0.0])) for f in range(1, 13)] + [(13, 7, np.zeros(4), np.zeros(2))]
    fates = [(f, 0, 7) for f in range(1, 13)]
    new_rows, new_fates = cleave(rows, fates, frames, max_cosine=0.5, window=3)
    ids = {f: t for f, t, _, _ in new_rows}
    assert {ids[f] for f in range(1, 7)} == {7} and len({ids[f] for f in range(7, 14)}) == 1
    assert ids[7] != 7 and ids[13] == ids[7]          # the cut at frame 7; a later row (no fate) follows
    assert [t for _, _, t in new_fates] == [ids[f] for f in range(1, 13)]
    # negative controls: a track that keeps its appearance, a threshold above the change, a track too short
    same = _embedded_frames([a] * 12)
    assert cleave(rows, fates, same, 0.5, 3) == (rows, fates)
    assert cleave(rows, fates, frames, 1.5, 3)[1] == fates
    assert cleave(rows, fates, frames, 0.5, 7)[1] == fates       # 12 detections < 2 windows of 7


def test_cleave_cuts_every_change_and_keeps_other_tracks():
    from map_tracking.benchmark.mot_benchmark import cleave
    a, b = [1.0, 0.0], [0.0, 1.0]
    frames = _embedded_frames([a] * 4 + [b] * 4 + [a] * 4)   # a -> b -> a: two cuts, three pieces
    fates = [(f, 0, 1) for f in range(1, 13)]
    rows = [(f, 1, np.zeros(4), np.zeros(2)) for f in range(1, 13)]
    _, out = cleave(rows, fates, frames, 0.5, 3)
    pieces = [t for _, _, t in out]
    assert pieces[:4] == [1] * 4 and len(set(pieces)) == 3 and pieces[4:8] == [pieces[4]] * 4
    assert pieces[8] not in (1, pieces[4])


def test_online_rows_and_validation_of_the_cleave():
    from map_tracking.benchmark.mot_benchmark import RunConfig, online_config
    assert online_config(RunConfig(cleave_max_cosine=0.5)).cleave_max_cosine == 0.0
    with pytest.raises(ValueError, match='cleave_max_cosine'):
        RunConfig(cleave_max_cosine=-0.1)
    with pytest.raises(ValueError, match='cleave_window'):
        RunConfig(cleave_window=0)


def test_dedup_relabels_a_short_duplicate_of_a_longer_track():
    """Protocol 12: a short track on the same person as a longer one (near its path, the same appearance,
    within its life) becomes part of it -- the longer track's row is kept where both have one, the short
    one's other rows fill its gaps; a neighbour who looks different, a track off the path, one reaching beyond
    the host's life (without slack) and a track without a longer host stay as they are."""
    from map_tracking.benchmark.mot_benchmark import RunConfig, dedup, online_config
    fps = 10.0
    box = np.zeros(4)
    a, b = [1.0, 0.0], [0.0, 1.0]                        # two looks, orthogonal (cosine distance 1)
    frames = _embedded_frames([a] * 70)                  # one detection per frame, look a ...
    frames = [fd if fd.frame < 60 else FrameDetections(fd.frame, fd.boxes, fd.scores, fd.positions, fd.covariances,
                                                         np.array([b])) for fd in frames]   # ... b from frame 60

    def walk(tid, fs, dy=0.0):
        return [(f, tid, box, np.array([0.1 * f, dy])) for f in fs]

    # host 1: frames 1-40 with a gap 21-25; 2: its duplicate (18-27, 0.3 m beside it); 3: same look, 3 m away;
    # 4: starts inside 1's life and ends 0.4 s after it; 5: looks different (its detections at frames 60-65)
    rows = (walk(1, [f for f in range(1, 41) if not 21 <= f <= 25]) + walk(2, range(18, 28), 0.3)
            + walk(3, range(10, 20), 3.0) + walk(4, range(36, 45), 0.1))
    fates = [(r[0], 0, r[1]) for r in rows]
    host_rows = len([r for r in rows if r[1] == 1])
    out, out_fates = dedup(rows, fates, frames, fps, max_distance=1.0, slack=0.0, max_cosine=0.1)
    ids = {r[1] for r in out}
    assert ids == {1, 3, 4}
    assert sorted(r[0] for r in out if r[1] == 1) == list(range(1, 41))     # the gap filled by track 2's rows
    assert all(r[3][1] == 0.0 for r in out if r[1] == 1 and not 21 <= r[0] <= 25)   # the host's rows kept
    assert len([r for r in out if r[1] == 1]) == host_rows + 5
    assert {t for _, _, t in out_fates} == {1, 3, 4}                       # track 2's detections are now 1's
    # with slack, track 4 (0.4 s past the host's end) joins too; too far from the path nothing joins
    out, _ = dedup(rows, fates, frames, fps, max_distance=1.0, slack=0.5, max_cosine=0.1)
    assert {r[1] for r in out} == {1, 3}
    assert dedup(rows, fates, frames, fps, max_distance=0.2, slack=0.0, max_cosine=0.1) == (rows, fates)
    # a different look: no join; and the longer track is the host, never the other way round
    other = walk(1, range(1, 41)) + walk(5, range(60, 66), 0.2)
    other = [(f, t, bx, np.array([0.1 * min(f, 40), p[1]])) for f, t, bx, p in other]   # 5 beside 1's end
    other_fates = [(r[0], 0, r[1]) for r in other]
    assert dedup(other, other_fates, frames, fps, 1.0, 10.0, 0.1)[0] == other
    assert {r[1] for r in dedup(other, other_fates, frames, fps, 1.0, 10.0, 2.0)[0]} == {1}
    # the online rows never deduplicate; bad values are refused
    assert online_config(RunConfig(dedup_distance=1.0)).dedup_distance == 0.0
    for bad in ({'dedup_distance': -1.0}, {'dedup_slack': -0.5}, {'dedup_max_cosine': 2.5}):
        with pytest.raises(ValueError, match='dedup'):
            RunConfig(**bad)


def test_drop_short_tracks_counts_the_detections_of_each_final_track():
    """Protocol 14: a track fed by fewer than min_track_detections detections is dropped, rows and all; a
    track's detections count under its final id (a stitched or deduplicated piece adds to its host), coasting
    rows count for nothing, and a track at the threshold stays."""
    from map_tracking.benchmark.mot_benchmark import RunConfig, drop_short_tracks, online_config
    box = np.zeros(4)
    rows = [(f, t, box, np.zeros(2)) for t, fs in ((1, range(1, 11)), (2, range(1, 4)), (3, range(20, 26)))
            for f in fs]
    # track 3 has 6 rows but only 3 detections (3 rows coast); 4 detections of a piece joined to 1 count for 1
    fates = [(f, 0, 1) for f in range(1, 7)] + [(f, 1, 1) for f in range(7, 11)] + \
        [(f, 2, 2) for f in range(1, 4)] + [(f, 3, 3) for f in range(20, 23)]
    assert {r[1] for r in drop_short_tracks(rows, fates, 4)} == {1}
    assert {r[1] for r in drop_short_tracks(rows, fates, 3)} == {1, 2, 3}         # at the threshold: kept
    assert {r[1] for r in drop_short_tracks(rows, fates, 11)} == set()
    assert len(drop_short_tracks(rows, fates, 10)) == 10                          # 1's rows, all of them
    # through run_tracker: a lone false detection repeated for 5 frames is confirmed, then dropped at 6
    from map_tracking.benchmark.mot_benchmark import run_tracker
    frames = []
    for f in range(1, 31):
        pos = [[0.1 * f, 0.0, 0.0]] + ([[5.0, 5.0, 0.0]] if f <= 5 else [])
        frames.append(FrameDetections(f, np.tile([0.0, 0.0, 10.0, 20.0], (len(pos), 1)), np.ones(len(pos)),
                                      np.array(pos), np.tile(np.eye(3) * 0.01, (len(pos), 1, 1)), None))
    cfg = dict(appearance=False, tracker={'n_init': 2, 'max_age': 0.2})
    kept = run_tracker(frames, 10.0, RunConfig(**cfg)).table
    dropped = run_tracker(frames, 10.0, RunConfig(min_track_detections=6, **cfg)).table
    assert len(np.unique(kept.ids)) == 2 and len(np.unique(dropped.ids)) == 1
    assert np.all(dropped.world[:, 0] < 4.0) and len(dropped) == 30
    # the online rows never drop short tracks (they cannot know a track's length); bad values are refused
    assert online_config(RunConfig(min_track_detections=8)).min_track_detections == 0
    for bad in (-1, 2.5):
        with pytest.raises(ValueError, match='min_track_detections'):
            RunConfig(min_track_detections=bad)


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
    """Protocol 13: a second box near a confirmed track that the same frame updated starts no track (off by
    default: two tracks)."""
    try:
        from map_tracking.tracking import Detection, DetectionBatch, Tracker, TrackerConfig
    except ImportError as e:
        pytest.skip(f'map_tracking.tracking bindings not importable ({e}); build the workspace and source '
                    f'devel/setup.bash')
    assert TrackerConfig().same_source_duplicate_distance == 0.0

    def tracks_after(**kw):
        tr = Tracker(TrackerConfig(reorder_latency=0.0, n_init=1, **kw))
        tr.update(DetectionBatch(0.0, 'cam', 'det', [Detection([2.0, 0.0, 0.0])]))
        for k in range(1, 5):
            tr.update(DetectionBatch(k / 7.0, 'cam', 'det', [Detection([2.0, 0.0, 0.0]), Detection([2.0, 0.4, 0.0])]))
        return len(tr.tracks())

    assert tracks_after() == 2 and tracks_after(same_source_duplicate_distance=0.75) == 1
    assert tracks_after(same_source_duplicate_distance=0.3) == 2
    with pytest.raises(ValueError, match='same_source_duplicate_distance'):
        Tracker(TrackerConfig(same_source_duplicate_distance=-1.0))
