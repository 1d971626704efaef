"""The peer trackers' plumbing (benchmark/peers.py, tools/peers/peer_io.py): peer selection and row names, the
environment check and its message, score normalisation, the runners' detection file, reading a runner's
tracks back, a subprocess run through a stand-in runner, the command line. Without the peers' virtualenvs
(tools/peers/setup.sh) all of this runs; the tests of the real peer libraries skip, saying why."""
import json
import os
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from map_tracking.benchmark import peers as P
from map_tracking.geometry.cameras import HomographyGround
from map_tracking.benchmark.mot_benchmark import Sequence
from map_tracking.evaluation.mot_io import MotTable

REPO = Path(__file__).resolve().parents[2]
# a ground model: 1 px = 0.01 m, the image's row v grows with y
MODEL = HomographyGround(np.diag([0.01, 0.01, 1.0]))


def _table(rows) -> MotTable:
    a = np.asarray(rows, float).reshape(-1, 10)
    world = a[:, 7:9].copy()
    world[(world == -1).all(axis=1)] = np.nan
    return MotTable(a[:, 0], a[:, 1].astype(np.int64), a[:, 2:6], world, a[:, 6], None, 'mot15')


def _sequence(tmp_path, length=20, fps=10.0) -> Sequence:
    folder = tmp_path / 'SYN'
    folder.mkdir()
    return Sequence('SYN', folder, fps, length, 640, 480)


def _walkers(length=20):
    """Detections of two people walking apart on the image (x, y, w, h), one per frame each, score 0..150."""
    rows = []
    for f in range(1, length + 1):
        rows.append([f, -1, 100 + 5 * f, 200, 40, 100, 50.0 + f, -1, -1, -1])
        rows.append([f, -1, 500 - 5 * f, 220, 40, 100, 80.0, -1, -1, -1])
    return _table(rows)


def _fake_venv(root: Path, name: str) -> None:
    """A stand-in peer environment whose python is this test's (numpy is all a stand-in runner needs)."""
    (root / name / 'bin').mkdir(parents=True)
    os.symlink(sys.executable, root / name / 'bin' / 'python')
    (root / name / '.complete').touch()


# --- names and selection -----------------------------------------------------------------------------------
def test_peers_are_selected_by_key_in_table_order_and_unknown_keys_fail():
    assert [p.key for p in P.select_peers(None)] == list(P.PEER_KEYS)
    assert [p.key for p in P.select_peers([])] == list(P.PEER_KEYS)
    assert [p.key for p in P.select_peers(['norfair-image', 'boxmot-ocsort'])] == ['boxmot-ocsort', 'norfair-image']
    with pytest.raises(ValueError, match='unknown peer.*sort-ish.*have: boxmot-bytetrack'):
        P.select_peers(['sort-ish'])
    assert len(set(P.PEER_KEYS)) == len(P.PEER_KEYS)


def test_row_names_say_peer_tracker_and_detection_source():
    peer = next(p for p in P.PEERS if p.key == 'boxmot-bytetrack')
    assert P.row_name(peer, 'SORT FRCNN det') == 'peer: boxmot ByteTrack + SORT FRCNN det'
    # the appearance peers say which embedder they ran with; the motion-only ones say nothing of one
    for p in P.PEERS:
        assert ('ImageNet MobileNetV2' in p.label) == (p.key in ('boxmot-botsort', 'boxmot-deepocsort',
                                                                 'boxmot-strongsort', 'deepsort-realtime'))
    assert len({p.label for p in P.PEERS}) == len(P.PEERS)


# --- environments ------------------------------------------------------------------------------------------
def test_an_absent_environment_names_the_setup_command(tmp_path):
    with pytest.raises(P.PeerEnvironmentMissing, match=r'tools/peers/setup.sh boxmot') as err:
        P.venv_python('boxmot', tmp_path)
    assert str(tmp_path / 'boxmot') in str(err.value)
    assert isinstance(err.value, OSError)        # the benchmark command reports it and exits 2
    # a setup that did not finish (no .complete) counts as absent
    (tmp_path / 'norfair' / 'bin').mkdir(parents=True)
    (tmp_path / 'norfair' / 'bin' / 'python').touch()
    with pytest.raises(P.PeerEnvironmentMissing, match='setup.sh norfair'):
        P.venv_python('norfair', tmp_path)
    (tmp_path / 'norfair' / '.complete').touch()
    assert P.venv_python('norfair', tmp_path) == tmp_path / 'norfair' / 'bin' / 'python'


def test_check_peers_checks_only_the_environments_the_selection_needs(tmp_path):
    _fake_venv(tmp_path, 'norfair')
    assert [p.key for p in P.check_peers(['norfair-image', 'supervision-bytetrack'], tmp_path)] == [
        'supervision-bytetrack', 'norfair-image']
    with pytest.raises(P.PeerEnvironmentMissing, match='setup.sh boxmot'):
        P.check_peers(['norfair-image', 'boxmot-ocsort'], tmp_path)


def test_the_peers_root_comes_from_the_argument_the_environment_or_build_peers(monkeypatch, tmp_path):
    monkeypatch.delenv('MAP_TRACKING_PEERS', raising=False)
    assert P.peers_root() == REPO / 'build' / 'peers'
    monkeypatch.setenv('MAP_TRACKING_PEERS', str(tmp_path))
    assert P.peers_root() == tmp_path
    assert P.peers_root(tmp_path / 'x') == tmp_path / 'x'


# --- what the runners get ------------------------------------------------------------------------------------
def test_scores_outside_0_1_become_1_and_probabilities_stay():
    s, rule = P.normalise_scores(np.array([0.5, 0.99, 1.0, 0.0]))
    np.testing.assert_array_equal(s, [0.5, 0.99, 1.0, 0.0])
    assert 'as given' in rule
    for acf in (np.array([0.09, 37.2, 117.9]), np.array([-0.5, 0.3, 4.6])):     # ACF, DPM
        s, rule = P.normalise_scores(acf)
        np.testing.assert_array_equal(s, np.ones(3))
        assert 'set to 1' in rule
    assert len(P.normalise_scores(np.zeros(0))[0]) == 0


def test_job_detections_filter_by_min_score_and_carry_foot_points_on_the_ground():
    dets = _table([[1, -1, 10, 20, 30, 40, 5.0, -1, -1, -1],
                   [1, -1, 100, 200, 30, 40, 50.0, -1, -1, -1],
                   [2, -1, 0, 0, 10, 10, 120.0, -1, -1, -1]])
    rows, rule = P.job_detections(dets, 10.0, MODEL)
    assert 'set to 1' in rule                    # decided on the whole source, not on what the filter kept
    np.testing.assert_array_equal(rows[:, 0], [1, 2])
    np.testing.assert_array_equal(rows[:, 2:6], [[100, 200, 30, 40], [0, 0, 10, 10]])
    np.testing.assert_array_equal(rows[:, 6], [1.0, 1.0])
    # foot point: bottom centre (115, 240) px -> (1.15, 2.4) m
    np.testing.assert_allclose(rows[0, 7:9], [1.15, 2.40])
    np.testing.assert_allclose(rows[1, 7:9], [0.05, 0.10])


def test_the_update_rate_counts_the_frames_a_sequence_keeps():
    assert P.update_rate(30.0, range(1, 526, 2)) == 15.0          # MOT16-09-half: every 2nd frame
    assert P.update_rate(25.0, range(1, 72)) == 25.0
    assert P.update_rate(7.0, [1]) == 7.0


# --- what comes back ---------------------------------------------------------------------------------------
def test_an_image_trackers_boxes_go_to_the_ground_through_the_model(tmp_path):
    f = tmp_path / 'tracks.txt'
    f.write_text('1,3,100,200,30,40,1,-1,-1,-1\n2,3,110,200,30,40,0.9,-1,-1,-1\n')
    t = P.read_tracks(f, MODEL)
    np.testing.assert_array_equal(t.ids, [3, 3])
    np.testing.assert_allclose(t.world, [[1.15, 2.4], [1.25, 2.4]])      # foot points, as reference_world


def test_a_ground_trackers_own_positions_are_kept_and_must_be_there(tmp_path):
    f = tmp_path / 'tracks.txt'
    f.write_text('1,3,100,200,30,40,1,7.5,8.25,-1\n')
    np.testing.assert_allclose(P.read_tracks(f, MODEL, ground=True).world, [[7.5, 8.25]])
    f.write_text('1,3,100,200,30,40,1,7.5,8.25,-1\n2,3,100,200,30,40,1,-1,-1,-1\n')
    with pytest.raises(ValueError, match='world positions'):
        P.read_tracks(f, MODEL, ground=True)
    f.write_text('1,3,100,200,30,40,1,1,1\n')       # 9 columns: MOT16, no world columns
    with pytest.raises(ValueError, match='10-column'):
        P.read_tracks(f, MODEL)


# --- a run through a stand-in runner -------------------------------------------------------------------------
FAKE_RUNNER = textwrap.dedent('''
    """A stand-in peer: each detection is its own track (id = its row in the frame + 1); with the option
    fail, it exits 3 after printing a message."""
    import sys
    sys.path.insert(0, {peer_io!r})
    from peer_io import TrackWriter, empty_detections, load_job, read_detections
    job = load_job()
    dets = read_detections(job['det'])
    for spec in job['trackers']:
        if spec['options'].get('fail'):
            print('stand-in runner: asked to fail', file=sys.stderr)
            sys.exit(3)
        out = TrackWriter(spec['out'])
        for frame in job['frames']:
            boxes, scores, ground = dets.get(int(frame), empty_detections())
            out.start()
            out.end()
            for k, (b, s, g) in enumerate(zip(boxes, scores, ground)):
                out.write(frame, k + 1, b, s, ground=g if spec['name'] == 'ground' else None)
        out.close('stand-in', '0', dict(spec['options']), job_fps=job['fps'], job_frames=len(job['frames']))
''')


def _stand_in(tmp_path, **options):
    runner = tmp_path / 'fake_runner.py'
    runner.write_text(FAKE_RUNNER.format(peer_io=str(REPO / 'tools' / 'peers')))
    _fake_venv(tmp_path / 'envs', 'fake')
    return [P.Peer('fake-image', 'stand-in image', 'fake', str(runner), 'image', options=dict(options)),
            P.Peer('fake-ground', 'stand-in ground', 'fake', str(runner), 'ground', ground=True)]


def test_run_peers_writes_a_job_runs_the_runner_and_reads_its_tracks_back(tmp_path):
    seq = _sequence(tmp_path)
    runs = P.run_peers(seq, _walkers(), 60.0, MODEL, tmp_path / 'out', _stand_in(tmp_path), tmp_path / 'envs',
                       tag='SORT_FRCNN_det', log=lambda m: None)
    assert [r.peer.key for r in runs] == ['fake-image', 'fake-ground']
    image, ground = runs
    # min_score 60 keeps the second walker in every frame and the first from frame 10 on (score 50 + f)
    assert len(image.table) == 20 + 11
    assert image.file == tmp_path / 'out' / 'SYN_SORT_FRCNN_det_fake-image.txt'
    assert image.meta['job_fps'] == 10.0 and image.meta['job_frames'] == 20
    # the image row: foot points through the model; the ground row: the positions the runner was given --
    # the same foot points, so both agree here
    np.testing.assert_allclose(image.table.world, ground.table.world, atol=1e-4)
    first = image.table.select(image.table.frame == 1)
    np.testing.assert_allclose(first.world, [[(495 + 20) * 0.01, 3.2]], atol=1e-4)
    job = json.loads((tmp_path / 'out' / 'SYN_SORT_FRCNN_det_fake_runner.job.json').read_text())
    assert job['frames'] == list(range(1, 21)) and job['images'] is None and 'set to 1' in job['score_rule']
    assert [t['name'] for t in job['trackers']] == ['image', 'ground']       # one process for both


def test_a_failing_runner_raises_with_its_output(tmp_path):
    seq = _sequence(tmp_path)
    with pytest.raises(P.PeerRunError, match=r'exited 3(.|\n)*asked to fail'):
        P.run_peers(seq, _walkers(), 0.0, MODEL, tmp_path / 'out', _stand_in(tmp_path, fail=True),
                    tmp_path / 'envs', log=lambda m: None)


def test_peer_rows_name_each_row_for_the_source(tmp_path, monkeypatch):
    seq = _sequence(tmp_path)
    det = tmp_path / 'det.txt'
    det.write_text(''.join(f'{f},-1,{100 + f},200,40,100,0.9,-1,-1,-1\n' for f in range(1, 21)))
    monkeypatch.setattr(P, 'PEERS', tuple(_stand_in(tmp_path)))
    rows = P.peer_rows(seq, 'SORT FRCNN det', det, 0.5, MODEL, tmp_path / 'out', None, tmp_path / 'envs',
                       log=lambda m: None)
    assert [r[0] for r in rows] == ['peer: stand-in image + SORT FRCNN det', 'peer: stand-in ground + SORT FRCNN det']
    assert all(len(r[1]) == 20 and np.isfinite(r[1].world).all() for r in rows)


def test_peer_rows_skip_the_peers_that_need_images_where_there_are_none(tmp_path, monkeypatch):
    seq = _sequence(tmp_path)
    det = tmp_path / 'det.txt'
    det.write_text('1,-1,100,200,40,100,0.9,-1,-1,-1\n')
    monkeypatch.setattr(P, 'PEERS', (P.Peer('fake-app', 'stand-in', 'fake', 'x.py', 'image', images=True),))
    said = []
    assert P.peer_rows(seq, 'det', det, 0.0, MODEL, tmp_path / 'out', None, tmp_path / 'envs',
                       log=said.append) == []
    assert 'no images' in said[0] and 'fake-app' in said[0]


def test_images_are_required_where_a_peer_needs_them(tmp_path):
    seq = _sequence(tmp_path)
    peers = [P.Peer('fake-app', 'stand-in', 'fake', 'x.py', 'image', images=True)]
    _fake_venv(tmp_path / 'envs', 'fake')
    with pytest.raises(ValueError, match='no images'):
        P.run_peers(seq, _walkers(), 0.0, MODEL, tmp_path / 'out', peers, tmp_path / 'envs')


def test_a_file_stem_keeps_letters_digits_dots_and_dashes():
    assert P.file_stem('synthetic:ucy/zara01') == 'synthetic_ucy_zara01'
    assert P.file_stem('MOT16-09-half') == 'MOT16-09-half'


def test_the_synthetic_variant_runs_the_peers_without_images_on_the_tunes_synthetic_sets(tmp_path, monkeypatch):
    """The synthetic variants score the peers that need no images on the sequences tune.synthetic_sets makes (here
    one, of two walkers seen by an elevated camera, no detection noise), each variant with its source's noise;
    a peer that needs images is left out, saying so; file names hold no ':' or '/'."""
    import math
    from map_tracking.benchmark import synthetic as S, tune
    cam = S.ElevatedCamera(np.array([-10.0, 0.0, 6.0]), 0.0, math.atan2(6.0, 10.0))
    walkers = {1: np.array([[0.0, 0.0, -2.0], [4.0, 0.0, 2.0]]), 2: np.array([[0.0, 3.0, -2.0], [4.0, 3.0, 2.0]])}
    noise = S.DetectionNoise(recall_visible=1.0, fp_per_frame=0.0, fp_mean_length=1.0, sigma_x_rel=0.0,
                             sigma_foot_rel=0.0, sigma_log_height=0.0)
    asked = []

    def synthetic_sets(data_root, source, min_score):
        asked.append((source, min_score))
        seq, gt, det = S.synthesize('synthetic:two/walkers', walkers, cam, noise, fps=5.0, window=4.0, start=0.0)
        return [(seq, gt, det, cam.ground_model())]

    def prepare(data_root, source, embedder, min_score, extra=(), synthetic=False):
        """tune.prepare's synthetic sets: the frames our tracker gets (no real sets, no appearance here)."""
        from map_tracking.benchmark.mot_benchmark import ground_lift, height_cues, prepare_detections
        from map_tracking.geometry.cameras import camera_view
        out = []
        for seq, gt, det, model in synthetic_sets(data_root, source, min_score):
            frames = prepare_detections(seq, det, ground_lift(model, rc), 0.0, None, cues=height_cues(model, rc))
            seq.view = camera_view(model, seq.width, seq.height)
            out.append((seq, gt, frames))
        return out

    from map_tracking.benchmark.mot_benchmark import RunConfig
    rc = RunConfig()
    monkeypatch.setattr(tune, 'synthetic_sets', synthetic_sets)
    monkeypatch.setattr(tune, 'prepare', prepare)
    peers = _stand_in(tmp_path)[:1] + [P.Peer('fake-app', 'stand-in app', 'fake', 'x.py', 'image', images=True)]
    said = []
    cfg = {'min_score': {'sort_frcnn': 0.7, 'public': 10.0}}
    report = P.train_table(tmp_path / 'no-data', cfg, peers, tmp_path / 'work', tmp_path / 'envs',
                           variants=['synthetic', 'synthetic_public'], ours=(None, rc, {}, True), log=said.append)
    assert list(report) == ['synthetic', 'synthetic_public']
    assert asked[::2] == [('sort_frcnn', 0.7), ('public', 10.0)]      # (each variant: ours, then the peers)
    assert any('no images' in m and 'fake-app' in m for m in said)
    for variant, source in P.SYNTHETIC_VARIANTS.items():
        v = report[variant]
        assert [s['sequence'] for s in v['sets']] == ['synthetic:two/walkers'] and source in v['sets'][0]['detections']
        assert list(v['rows']) == [P.OURS_ROW, P.OURS_MOTION_ROW, 'stand-in image']
        # the stand-in's ids are the detections' rows in their frame: the two walkers, found exactly, keep them
        cell = v['rows']['stand-in image']['synthetic:two/walkers']
        assert cell['MOTA'] == pytest.approx(1.0) and cell['IDF1'] == pytest.approx(1.0)
        # ours: the same two people, each found once confirmed (n_init frames missed at the start); no
        # embeddings here, so the motion-only row is the same
        ours, motion = (v['rows'][r]['synthetic:two/walkers'] for r in (P.OURS_ROW, P.OURS_MOTION_ROW))
        assert 0.8 < ours['MOTA'] < 1.0 and ours['IDF1'] > 0.8 and motion == ours
    assert (tmp_path / 'work' / 'synthetic' / 'synthetic_two_walkers_synthetic_fake-image.txt').is_file()


# --- the command line ----------------------------------------------------------------------------------------
def test_the_run_flag_and_the_peers_command_parse():
    from map_tracking.benchmark.cli import build_parser
    p = build_parser()
    assert p.parse_args(['run']).peers is None
    assert p.parse_args(['run', '--peers']).peers == []
    assert p.parse_args(['run', '--peers', 'norfair-image']).peers == ['norfair-image']
    a = p.parse_args(['peers', '--train', '--peers', 'boxmot-ocsort', '--norfair-ground-thresholds', '1', '2'])
    assert a.train and a.peers == ['boxmot-ocsort'] and a.norfair_ground_thresholds == [1.0, 2.0]
    a = p.parse_args(['peers', '--train', '--ours', '--motion-only', '--variants', 'synthetic', 'synthetic_public'])
    assert a.ours and a.motion_only and a.variants == ['synthetic', 'synthetic_public']
    assert not p.parse_args(['peers', '--train']).motion_only
    with pytest.raises(SystemExit):
        p.parse_args(['peers'])          # --train is the only mode, and it is said


def test_run_with_peers_but_no_environment_stops_before_any_work(tmp_path, monkeypatch, capsys):
    from map_tracking.benchmark.cli import main
    folder = tmp_path / 'SEQ'
    folder.mkdir()
    (folder / 'seqinfo.ini').write_text('[Sequence]\nname=SEQ\nframeRate=10\nseqLength=3\nimWidth=64\n'
                                        'imHeight=48\n')
    h = tmp_path / 'h.yaml'
    MODEL.save(h)
    monkeypatch.setenv('MAP_TRACKING_PEERS', str(tmp_path / 'none'))
    rc = main(['run', '--sequences', str(folder), '--ground', str(h), '--peers', '--no-detector',
               '--no-wildtrack', '--out', str(tmp_path / 'out')])
    assert rc == 2
    assert 'tools/peers/setup.sh' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()


# --- the real peers (skip without their environments) ---------------------------------------------------------
def _env_or_skip(name):
    if os.environ.get('CI'):
        pytest.skip('the peer trackers never run in CI (optional environments; docs/peers.md)')
    try:
        return P.venv_python(name)
    except P.PeerEnvironmentMissing as err:
        pytest.skip(f'peer environment {name!r} absent (optional, never in CI): {err}')


@pytest.mark.parametrize('key', ['supervision-bytetrack', 'norfair-image', 'norfair-ground', 'boxmot-bytetrack',
                                 'boxmot-ocsort'])
def test_a_motion_peer_follows_two_walkers_with_two_tracks(tmp_path, key):
    peer = next(p for p in P.PEERS if p.key == key)
    _env_or_skip(peer.venv)
    seq = _sequence(tmp_path, length=30)
    (run,) = P.run_peers(seq, _walkers(30), 0.0, MODEL, tmp_path / 'out', [peer], log=lambda m: None)
    t = run.table
    assert run.meta['library'] in ('supervision', 'norfair', 'boxmot') and run.meta['frames'] == 30
    late = t.select(t.frame >= 10)             # every peer has confirmed both by then
    assert len(np.unique(late.ids)) == 2, late.ids
    for tid in np.unique(late.ids):            # each track stays on one walker: x falls or rises throughout
        x = late.world[late.ids == tid, 0]
        assert np.all(np.diff(x) > 0) or np.all(np.diff(x) < 0)
    assert np.isfinite(t.world).all()
