"""The evaluator's ROS-free core on small hand-made cases whose answers are worked out by hand.

Where the MOTChallenge devkit (TrackEval) and py-motmetrics disagree, each test says which
definition it checks; 'devkit' is the default."""
import io
import math
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

from map_tracking.evaluation import (ConfigError, Evaluator, EvaluatorConfig, InputError, MotFormatError,
                                     box_iou, evaluate_mot_files, format_table, point_distance, read_mot)
from map_tracking.evaluation.cli import main as cli_main

FAR = (50.0, 50.0)


def run(frames, **config):
    """frames: list of ({gt_id: (x, y)}, {hyp_id: (x, y)}); frame numbers 1, 2, ..."""
    ev = Evaluator(EvaluatorConfig(**config))
    for t, (gt, hyp) in enumerate(frames, 1):
        ev.update(t, list(gt), list(gt.values()), list(hyp), list(hyp.values()))
    return ev.result()


# --- similarity ---------------------------------------------------------------------------------
def test_box_iou_of_known_overlaps():
    gt = np.array([[0, 0, 2, 2], [10, 10, 1, 1]], float)
    hyp = np.array([[0, 0, 2, 2], [1, 0, 2, 2], [0, 0, 0, 5]], float)
    np.testing.assert_allclose(box_iou(gt, hyp), [[1, 1 / 3, 0], [0, 0, 0]])


def test_point_distance_is_euclidean_in_2d_and_3d():
    np.testing.assert_allclose(point_distance([[0, 0]], [[3, 4], [0, 0]]), [[5, 0]])
    np.testing.assert_allclose(point_distance([[0, 0, 0]], [[1, 2, 2]]), [[3]])


# --- CLEAR MOT ----------------------------------------------------------------------------------
def test_perfect_tracking_scores_one_everywhere():
    frames = [({1: (0, 0), 2: (5, 0)}, {7: (0, 0), 8: (5, 0)})] * 4
    r = run(frames)
    assert (r.clear.tp, r.clear.fn, r.clear.fp, r.clear.idsw, r.clear.frag) == (8, 0, 0, 0, 0)
    assert (r.clear.mt, r.clear.pt, r.clear.ml) == (2, 0, 0)
    assert r.mota == r.motp == r.idf1 == 1.0
    assert r.hota == pytest.approx(1.0)
    assert r.mean_distance == 0.0


def test_an_id_switch_costs_one_idsw_and_half_the_idf1():
    # object 1 is followed by hypothesis 10 for two frames, then by hypothesis 20.
    frames = [({1: (0, 0)}, {10: (0, 0)})] * 2 + [({1: (0, 0)}, {20: (0, 0)})] * 2
    for definitions in ('devkit', 'motmetrics'):
        r = run(frames, definitions=definitions)
        assert (r.clear.tp, r.clear.fn, r.clear.fp, r.clear.idsw, r.clear.frag) == (4, 0, 0, 1, 0)
        assert r.mota == pytest.approx(0.75)
        # one gt id can own only one hypothesis id: IDTP 2 of 4 + 4 detections
        assert (r.identity.idtp, r.identity.idfn, r.identity.idfp) == (2, 2, 2)
        assert r.idf1 == pytest.approx(0.5)


def test_a_fragmentation_a_miss_and_a_false_positive():
    # frame 3: the hypothesis is 2 m away (beyond 1 m): one FN and one FP; tracking resumes after.
    frames = [({1: (0, 0)}, {10: (0, 0)})] * 2 + [({1: (0, 0)}, {10: (2, 0)})] + [({1: (0, 0)}, {10: (0, 0)})]
    for definitions in ('devkit', 'motmetrics'):
        r = run(frames, definitions=definitions)
        assert (r.clear.tp, r.clear.fn, r.clear.fp, r.clear.idsw, r.clear.frag) == (3, 1, 1, 0, 1)
        assert r.mota == pytest.approx(0.5)


def test_false_positives_lower_mota_and_precision():
    frames = [({1: (0, 0)}, {10: (0, 0), 11: FAR})] * 2 + [({}, {12: FAR})]
    r = run(frames)
    assert (r.clear.tp, r.clear.fn, r.clear.fp) == (2, 0, 3)
    assert r.mota == pytest.approx(1 - 3 / 2)
    assert r.precision == pytest.approx(2 / 5)


def test_mota_without_ground_truth_is_zero_minus_the_false_positives():
    # TrackEval's form (TP - FP - IDSW) / max(1, GT): no ground truth at all gives 0, or less.
    assert run([({}, {})]).mota == 0.0
    assert run([({}, {10: FAR})] * 2).mota == -2.0


def test_a_match_within_the_threshold_is_kept_over_a_closer_hypothesis():
    # frame 2: hypothesis 20 is closer (0.1 m) than the previous match 10 (0.6 m): 10 is kept.
    frames = [({1: (0, 0)}, {10: (0, 0), 20: FAR}),
              ({1: (0, 0)}, {10: (0.6, 0), 20: (0.1, 0)})]
    for definitions in ('devkit', 'motmetrics'):
        ev = Evaluator(EvaluatorConfig(definitions=definitions))
        ev.update(1, [1], [[0, 0]], [10, 20], [[0, 0], FAR])
        assert ev.update(2, [1], [[0, 0]], [10, 20], [[0.6, 0], [0.1, 0]]) == [(1, 10)]
        r = run(frames, definitions=definitions)
        assert (r.clear.idsw, r.clear.fp) == (0, 2)
    # once 10 leaves the 1 m gate the closer one takes over: an id switch
    r = run(frames + [({1: (0, 0)}, {10: (1.2, 0), 20: (0.1, 0)})])
    assert r.clear.idsw == 1


def test_distance_threshold_is_in_metres_and_inclusive():
    r = run([({1: (0, 0), 2: (10, 0), 3: (20, 0)}, {7: (1.0, 0), 8: (10, 1.01), 9: (20.3, 0.4)})])
    assert (r.clear.tp, r.clear.fn, r.clear.fp) == (2, 1, 1)       # 1.0 m and 0.5 m match, 1.01 m not
    assert r.mean_distance == pytest.approx(0.75)
    assert r.motp == pytest.approx(1 - 0.75)                       # devkit 3D: 1 - mean d / threshold
    r = run([({1: (0, 0)}, {7: (1.5, 0)})], max_distance=2.0)
    assert r.clear.tp == 1 and r.motp == pytest.approx(0.25)
    r = run([({1: (0, 0, 0)}, {7: (0, 0, 0.9)})])                   # 3D positions
    assert r.clear.tp == 1


def test_devkit_and_motmetrics_matching_objectives_differ():
    # object 1 sits on hypothesis 10 (0 m) and is 0.9 m from 20; object 2 is 0.9 m from 10 only.
    # devkit: best total similarity -> 1-10 alone (1.0 > 0.1 + 0.1); motmetrics: most matches.
    frame = [({1: (0, 0), 2: (-0.9, 0)}, {10: (0, 0), 20: (0.9, 0)})]
    assert run(frame).clear.tp == 1
    assert run(frame, definitions='motmetrics').clear.tp == 2


def test_absence_interrupts_tracking_for_the_devkit_only():
    # object 1 is not annotated in frame 3 (object 2 and its hypothesis are).
    frames = [({1: (0, 0), 2: (5, 0)}, {10: (0, 0), 20: (5, 0)})] * 2 + \
             [({2: (5, 0)}, {20: (5, 0)})] + [({1: (0, 0), 2: (5, 0)}, {10: (0, 0), 20: (5, 0)})]
    assert run(frames).clear.frag == 1                       # devkit: a new start after the gap
    assert run(frames, definitions='motmetrics').clear.frag == 0  # motmetrics: only misses count


def test_a_frame_without_any_hypothesis_does_not_break_the_devkit_continuity():
    # TrackEval skips such a frame for the matching state: the miss counts, the fragment does not.
    frames = [({1: (0, 0)}, {10: (0, 0)})] * 2 + [({1: (0, 0)}, {})] + [({1: (0, 0)}, {10: (0, 0)})]
    r = run(frames)
    assert (r.clear.fn, r.clear.frag) == (1, 0)
    assert run(frames, definitions='motmetrics').clear.frag == 1


def test_mostly_tracked_is_strictly_above_80_percent_for_the_devkit():
    # tracked 4 of 5 frames (80 %): devkit PT, motmetrics MT; 1 of 5 (20 %): PT for both.
    frames = [({1: (0, 0), 2: (5, 0)}, {10: (0, 0), 20: (5, 0)})] + \
             [({1: (0, 0), 2: (5, 0)}, {10: (0, 0)})] * 3 + [({1: (0, 0), 2: (5, 0)}, {})]
    r = run(frames)
    assert (r.clear.mt, r.clear.pt, r.clear.ml) == (0, 2, 0)
    r = run(frames, definitions='motmetrics')
    assert (r.clear.mt, r.clear.pt, r.clear.ml) == (1, 1, 0)
    r = run([({1: (0, 0)}, {})] * 5)
    assert (r.clear.mt, r.clear.pt, r.clear.ml) == (0, 0, 1)


def test_motp_is_mean_iou_for_the_devkit_and_mean_one_minus_iou_for_motmetrics():
    ev = {d: Evaluator(EvaluatorConfig(matching='iou', definitions=d)) for d in ('devkit', 'motmetrics')}
    for e in ev.values():
        e.update(1, [1], [[0, 0, 2, 2]], [5], [[0, 0, 2, 1.5]])      # IoU 0.75
        e.update(2, [1], [[0, 0, 2, 2]], [5], [[0, 0, 2, 2]])        # IoU 1
        e.update(3, [1], [[0, 0, 2, 2]], [5], [[1.5, 0, 2, 2]])      # IoU 1/7: no match
    assert ev['devkit'].result().motp == pytest.approx(0.875)
    assert ev['motmetrics'].result().motp == pytest.approx(0.125)
    assert ev['devkit'].result().clear.fn == 1


# --- identity and HOTA --------------------------------------------------------------------------
def test_idf1_uses_one_global_assignment():
    # object 1 is hypothesis 10 for 3 frames, then 20 once; object 2 is 30 once, then 20 twice.
    frames = [({1: (0, 0)}, {10: (0, 0)})] * 3 + [({1: (0, 0), 2: (5, 0)}, {20: (0, 0), 30: (5, 0)})] + \
             [({2: (5, 0)}, {20: (5, 0)})] * 2
    r = run(frames)
    # best: 1-10 (3 frames) + 2-20 (2 frames) = 5, of 7 gt and 7 hypothesis detections
    assert r.identity.idtp == 5
    assert r.idf1 == pytest.approx(2 * 5 / 14)
    assert r.idp == pytest.approx(5 / 7) and r.idr == pytest.approx(5 / 7)
    assert r.clear.idsw == 2          # frame-level: 1 goes 10 -> 20, 2 goes 30 -> 20


def test_hota_of_a_perfectly_localised_id_switch():
    # DetA 1; each true positive's pair has 1 TPA, and 1 FNA: AssA 1/2 -> HOTA sqrt(1/2)
    r = run([({1: (0, 0)}, {10: (0, 0)}), ({1: (0, 0)}, {20: (0, 0)})])
    assert r.det_a == pytest.approx(1.0)
    assert r.ass_a == pytest.approx(0.5)
    assert r.hota == pytest.approx(math.sqrt(0.5))
    assert r.loc_a == pytest.approx(1.0)


def test_hota_averages_over_localisation_thresholds():
    # 0.5 m off with a 1 m threshold: similarity 0.5 passes alpha 0.05 ... 0.50 (10 of 19)
    r = run([({1: (0, 0)}, {10: (0.5, 0)})] * 3)
    assert r.hota == pytest.approx(10 / 19)
    assert r.clear.tp == 3 and r.mota == 1.0
    assert math.isnan(run([({1: (0, 0)}, {10: (0, 0)})], hota=False).hota)


def test_results_add_up_over_sequences():
    a = run([({1: (0, 0)}, {10: (0, 0)})] * 2)
    b = run([({1: (0, 0)}, {10: FAR})] * 2)
    total = a + b
    assert (total.clear.tp, total.clear.fn, total.clear.fp, total.num_gt_ids) == (2, 2, 2, 2)
    assert total.mota == pytest.approx(0.0)
    assert total.idf1 == pytest.approx(0.5)
    # HOTA: TP 2, FN 2, FP 2 -> DetA 1/3; the true positives' association is perfect -> AssA 1
    assert total.det_a == pytest.approx(1 / 3)
    assert total.ass_a == pytest.approx(1.0)
    assert total.hota == pytest.approx(math.sqrt(1 / 3))


# --- the frame-by-frame API ---------------------------------------------------------------------
def test_ids_may_be_strings_and_updates_return_the_matches():
    ev = Evaluator()
    assert ev.update(0.0, ['alice', 'bob'], [[0, 0], [3, 0]], ['t1'], [[3.2, 0]]) == [('bob', 't1')]
    assert ev.update(0.1, [], np.zeros((0, 2)), ['t1'], [[3.2, 0]]) == []
    r = ev.result()
    assert (r.clear.tp, r.clear.fn, r.clear.fp, r.clear.frames) == (1, 1, 1, 2)


@pytest.mark.parametrize('args, match', [
    ((1, [1, 1], [[0, 0], [1, 1]], [], []), 'unique'),
    ((1, [1], [[0, 0, 0, 0, 0]], [], []), 'columns'),
    ((1, [1, 2], [[0, 0]], [], []), 'one row per id'),
    ((1, [1], [[np.nan, 0]], [], []), 'NaN'),
    ((1, [1], [[0, 0]], [2], [[0, 0, 0]]), 'columns'),
    ((float('nan'), [], [], [], []), 'stamp'),
    (('now', [], [], [], []), 'stamp'),
])
def test_bad_frames_are_refused_with_a_reason_and_change_nothing(args, match):
    ev = Evaluator()
    with pytest.raises(InputError, match=match):
        ev.update(*args)
    ev.update(5, [1], [[0, 0]], [2], [[0, 0]])
    assert ev.result().clear.tp == 1 and ev.result().clear.frames == 1


def test_stamps_must_increase():
    ev = Evaluator()
    ev.update(2.0, [], [], [], [])
    with pytest.raises(InputError, match='does not follow'):
        ev.update(2.0, [], [], [], [])


@pytest.mark.parametrize('kwargs, key', [
    ({'matching': 'mahalanobis'}, 'matching'), ({'definitions': 'clear'}, 'definitions'),
    ({'max_distance': 0.0}, 'max_distance'), ({'min_iou': 1.5}, 'min_iou')])
def test_bad_configuration_names_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        EvaluatorConfig(**kwargs)


# --- files and the command line -----------------------------------------------------------------
def write(path, rows):
    path.write_text(''.join(','.join(str(v) for v in r) + '\n' for r in rows))
    return path


def test_mot_files_follow_the_devkit_ground_truth_filter(tmp_path):
    # MOT16+ layout: a conf=0 row and a distractor (class 8) are ignored, and the hypothesis on
    # the distractor is removed rather than counted as a false positive.
    gt = write(tmp_path / 'gt.txt', [
        (1, 1, 0, 0, 10, 20, 1, 1, 1.0), (1, 2, 100, 0, 10, 20, 0, 1, 1.0), (1, 3, 200, 0, 10, 20, 1, 8, 1.0),
        (2, 1, 1, 0, 10, 20, 1, 1, 1.0)])
    hyp = write(tmp_path / 'hyp.txt', [
        (1, 5, 0, 0, 10, 20, 1, -1, -1, -1), (1, 6, 200, 0, 10, 20, 1, -1, -1, -1),
        (2, 5, 1, 0, 10, 20, 1, -1, -1, -1), (2, 7, 300, 0, 10, 20, 1, -1, -1, -1)])
    assert read_mot(gt).layout == 'mot16' and read_mot(hyp).layout == 'mot15'
    r = evaluate_mot_files(gt, hyp)
    assert (r.clear.tp, r.clear.fn, r.clear.fp, r.num_gt_ids) == (2, 0, 1, 1)
    r = evaluate_mot_files(gt, hyp, preprocess=False)
    assert (r.clear.tp, r.clear.fn, r.clear.fp, r.num_gt_ids) == (3, 1, 1, 3)


def test_point_files_and_world_columns_match_by_distance(tmp_path):
    gt = write(tmp_path / 'gt.csv', [(0.0, 1, 0.0, 0.0), (0.5, 1, 0.1, 0.0), (1.0, 1, 0.2, 0.0)])
    hyp = write(tmp_path / 'hyp.csv', [(0.0, 4, 0.3, 0.0), (0.5, 4, 0.1, 0.8), (1.0, 4, 2.0, 0.0)])
    r = evaluate_mot_files(gt, hyp, EvaluatorConfig(matching='distance'))
    assert (r.clear.tp, r.clear.fn, r.clear.fp) == (2, 1, 1)
    assert r.mean_distance == pytest.approx(0.55)
    with pytest.raises(ValueError, match='matching=distance'):
        evaluate_mot_files(gt, hyp, EvaluatorConfig(matching='iou'))
    gt15 = write(tmp_path / 'gt15.txt', [(1, 1, 0, 0, 10, 20, 1, 3.0, 4.0, 0)])
    hyp15 = write(tmp_path / 'hyp15.txt', [(1, 2, 500, 0, 10, 20, 1, 3.5, 4.0, 0)])
    r = evaluate_mot_files(gt15, hyp15, EvaluatorConfig(matching='distance'), world=True)
    assert r.clear.tp == 1 and r.mean_distance == pytest.approx(0.5)
    assert evaluate_mot_files(gt15, hyp15).clear.tp == 0        # the boxes do not overlap
    no_world = write(tmp_path / 'no_world.txt', [(1, 2, 0, 0, 10, 20, 1, -1, -1, -1)])
    with pytest.raises(MotFormatError, match='without world coordinates'):
        evaluate_mot_files(gt15, no_world, EvaluatorConfig(matching='distance'), world=True)


def test_malformed_files_are_reported_with_file_and_line(tmp_path):
    bad = tmp_path / 'bad.txt'
    bad.write_text('1,1,0,0,10,20,1,-1,-1,-1\n2,1,0,0,10\n')
    with pytest.raises(MotFormatError, match='bad.txt:2'):
        read_mot(bad)
    bad.write_text('1,1,x,0,10,20,1,-1,-1,-1\n')
    with pytest.raises(MotFormatError, match='not a list of numbers'):
        read_mot(bad)


def test_command_line_prints_the_table(tmp_path):
    seq = tmp_path / 'SEQ' / 'gt'
    seq.mkdir(parents=True)
    gt = write(seq / 'gt.txt', [(f, 1, 0, 0, 10, 20, 1, -1, -1, -1) for f in (1, 2, 3, 4)])
    hyp = write(tmp_path / 'hyp.txt', [(f, 9 if f < 3 else 8, 0, 0, 10, 20, 1, -1, -1, -1) for f in (1, 2, 3, 4)])
    out = io.StringIO()
    with redirect_stdout(out):
        assert cli_main(['--gt', str(gt), '--hyp', str(hyp), '--gt', str(gt), '--hyp', str(gt)]) == 0
    # the same sequence twice gets two rows
    lines = out.getvalue().splitlines()
    assert lines[0].startswith('# matching: IoU >= 0.5; definitions: devkit')
    header = lines[1].split()
    seq_row = dict(zip(header, lines[2].split()))
    assert seq_row['sequence'] == 'SEQ' and seq_row['IDs'] == '1' and seq_row['MOTA'] == '75.0'
    assert lines[3].split()[0] == 'SEQ#2' and dict(zip(header, lines[3].split()))['MOTA'] == '100.0'
    assert lines[4].split()[0] == 'OVERALL'
    err = io.StringIO()
    with redirect_stderr(err):
        assert cli_main(['--gt', str(gt), '--hyp', str(tmp_path / 'missing.txt')]) == 2
    assert 'missing.txt' in err.getvalue()


def test_format_table_prints_fractions_on_request():
    r = run([({1: (0, 0)}, {10: (0, 0)})] * 2 + [({1: (0, 0)}, {20: (0, 0)})] * 2)
    text = format_table({'s': r}, percent=False)
    row = dict(zip(*(line.split() for line in text.splitlines())))
    assert row['MOTA'] == '0.750000' and row['Dist[m]'] == '0.000'
