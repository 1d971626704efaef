"""The evaluator against published numbers on the shared reference data.

Data: env MAP_TRACKING_DATA, default ../shared/data next to the repository (see its README,
section reference/); every test skips with the missing path when it is absent.

1. py-motmetrics 1.4.0's own test expectations on its TUD-Campus / TUD-Stadtmitte files (IoU 0.5).
   - definitions='motmetrics' reproduces every column, MOTP included (py-motmetrics: mean 1 - IoU);
   - the default devkit definitions give the same IDF1 ... MOTA on these files (their MT/PT/ML and
     Frag definitions happen to agree here) and MOTP = mean IoU = 1 - py-motmetrics' value.
2. SORT's published devkit table on SORT's own output (reference/sort) against the MOT15 ground
   truth, devkit definitions: TUD-Campus and KITTI-17 as in SORT's README, PETS09-S2L1 as stated
   in the data README. On TUD-Campus py-motmetrics' definitions give MT 5 / PT 3 / FM 14 instead
   of the devkit's 6 / 2 / 9, with the same MOTA, FP, FN and IDs.
3. DeepSORT's devkit-style scores on reference/deepsort (data README).
"""
import os
from pathlib import Path

import pytest

from map_tracking.evaluation import EvaluatorConfig, evaluate_mot_files

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get('MAP_TRACKING_DATA', REPO.parent / 'shared' / 'data'))
IOU = EvaluatorConfig(matching='iou', min_iou=0.5)
MOTMETRICS = EvaluatorConfig(matching='iou', min_iou=0.5, definitions='motmetrics')


def need(*parts) -> Path:
    path = DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f'reference data {path} not found (set MAP_TRACKING_DATA to the shared data folder)')
    return path


# --- 1. py-motmetrics' expected values ----------------------------------------------------------
COLUMNS = ('IDF1', 'IDP', 'IDR', 'Rcll', 'Prcn', 'GT', 'MT', 'PT', 'ML', 'FP', 'FN', 'IDs', 'FM', 'MOTA', 'MOTP')
MOTMETRICS_EXPECTED = {
    'TUD-Campus': (0.557659, 0.729730, 0.451253, 0.582173, 0.941441, 8, 1, 6, 1, 13, 150, 7, 7, 0.526462, 0.277201),
    'TUD-Stadtmitte': (0.644619, 0.819760, 0.531142, 0.608997, 0.939920, 10, 5, 4, 1, 45, 452, 7, 6, 0.564014,
                       0.345904),
    'OVERALL': (0.624296, 0.799176, 0.512211, 0.602640, 0.940268, 18, 6, 10, 2, 58, 602, 14, 13, 0.555116,
                0.330177),
}


def motmetrics_results(config):
    results = {}
    for seq in ('TUD-Campus', 'TUD-Stadtmitte'):
        folder = need('reference', 'motmetrics', seq)
        results[seq] = evaluate_mot_files(folder / 'gt.txt', folder / 'test.txt', config)
    results['OVERALL'] = results['TUD-Campus'] + results['TUD-Stadtmitte']
    return {name: r.summary() for name, r in results.items()}


def assert_columns(summary, expected, columns):
    for column in columns:
        value = expected[COLUMNS.index(column)]
        if isinstance(value, int):
            assert summary[column] == value, column
        else:
            assert summary[column] == pytest.approx(value, abs=1e-6), column


@pytest.fixture(scope='module')
def motmetrics_mode():
    return motmetrics_results(MOTMETRICS)


@pytest.fixture(scope='module')
def devkit_mode():
    return motmetrics_results(IOU)


@pytest.mark.parametrize('seq', list(MOTMETRICS_EXPECTED))
def test_motmetrics_definitions_reproduce_its_expected_values(motmetrics_mode, seq):
    assert_columns(motmetrics_mode[seq], MOTMETRICS_EXPECTED[seq], COLUMNS)


@pytest.mark.parametrize('seq', list(MOTMETRICS_EXPECTED))
def test_devkit_definitions_on_the_motmetrics_files(devkit_mode, seq):
    expected = MOTMETRICS_EXPECTED[seq]
    assert_columns(devkit_mode[seq], expected, COLUMNS[:-1])
    assert devkit_mode[seq]['MOTP'] == pytest.approx(1 - expected[-1], abs=1e-6)   # mean IoU


# --- 2. SORT's published table (devkit) ---------------------------------------------------------
# MOTA, MOTP, IDF1, HOTA in percent with one decimal; the rest exact.
SORT_TABLE = {
    'TUD-Campus': dict(MOTA=62.7, MOTP=73.7, FP=15, FN=113, IDs=6, FM=9, MT=6, PT=2, ML=0),
    'KITTI-17': dict(MOTA=60.2, MOTP=72.3, FP=38, FN=225, IDs=9, FM=16, MT=1, PT=8, ML=0),
    'PETS09-S2L1': dict(MOTA=61.9, MOTP=67.7, IDs=103, FM=190, IDF1=35.1, HOTA=30.6, MT=8, PT=11, ML=0),
}
PERCENT = ('MOTA', 'MOTP', 'IDF1', 'HOTA')


def sort_result(seq, config=IOU):
    return evaluate_mot_files(need('mot', seq, 'gt', 'gt.txt'), need('reference', 'sort', f'{seq}.txt'), config)


@pytest.mark.parametrize('seq', list(SORT_TABLE))
def test_sort_published_table(seq):
    summary = sort_result(seq).summary()
    for column, value in SORT_TABLE[seq].items():
        if column in PERCENT:
            assert round(100 * summary[column], 1) == value, column
        else:
            assert summary[column] == value, column


def test_conf_zero_ground_truth_is_ignored_as_the_devkit_does():
    # KITTI-17's MOT15 ground truth has 99 rows with conf 0; scored, they would add misses.
    kept = sort_result('KITTI-17')
    everything = evaluate_mot_files(need('mot', 'KITTI-17', 'gt', 'gt.txt'), need('reference', 'sort', 'KITTI-17.txt'),
                                    IOU, preprocess=False)
    assert kept.clear.fn == 225
    assert everything.num_gt_dets == kept.num_gt_dets + 99
    assert everything.clear.fn > kept.clear.fn


def test_motmetrics_definitions_on_sort_output_differ_only_where_documented():
    devkit = sort_result('TUD-Campus').summary()
    motmetrics = sort_result('TUD-Campus', MOTMETRICS).summary()
    assert (motmetrics['MT'], motmetrics['PT'], motmetrics['FM']) == (5, 3, 14)
    assert (devkit['MT'], devkit['PT'], devkit['FM']) == (6, 2, 9)
    for column in ('MOTA', 'FP', 'FN', 'IDs'):
        assert motmetrics[column] == devkit[column], column


# --- 3. DeepSORT's devkit-style scores ----------------------------------------------------------
def test_deepsort_reference_scores():
    results = {seq: evaluate_mot_files(need('mot', seq, 'gt', 'gt.txt'), need('reference', 'deepsort', f'{seq}.txt'),
                                       IOU)
               for seq in ('KITTI-17', 'TUD-Campus', 'TUD-Stadtmitte')}
    expected = {'KITTI-17': (52.4, 8), 'TUD-Campus': (49.9, 11), 'TUD-Stadtmitte': (52.0, 14)}
    for seq, (mota, idsw) in expected.items():
        assert (round(100 * results[seq].mota, 1), results[seq].clear.idsw) == (mota, idsw), seq
    total = results['KITTI-17'] + results['TUD-Campus'] + results['TUD-Stadtmitte']
    assert (round(100 * total.mota, 1), round(100 * total.idf1, 1), total.clear.idsw) == (51.8, 57.2, 33)
