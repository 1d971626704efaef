"""The real-data benchmark's pieces: the offline runner on a synthetic sequence, Wildtrack parsing; and, with the
shared data, PETS09-S2L1's calibration and the scoring of SORT's output against the issue's figures. The camera
models and the lift: test_geometry.py."""
import json
import os
from pathlib import Path

import numpy as np
import pytest

from map_tracking.geometry.cameras import HomographyGround, TsaiCamera, fit_homography_from_gt, foot_points

DATA = Path(os.environ.get('MAP_TRACKING_DATA', Path(__file__).resolve().parents[2].parent / 'shared' / 'data'))


def _bindings():
    try:
        import map_tracking.tracking  # noqa: F401
    except ImportError as e:
        pytest.skip(f'map_tracking.tracking bindings not importable ({e}); build the workspace and source '
                    f'devel/setup.bash')


# --- the runner on a synthetic sequence ------------------------------------------------------------------
def _synthetic_sequence(tmp_path, remove=None):
    """3 people walking across a 640 x 480 view for 30 frames at 10 fps; ground = a homography; gt with
    world columns; det = the gt boxes (perfect detections)."""
    seq = tmp_path / 'SYN-01'
    (seq / 'gt').mkdir(parents=True)
    (seq / 'det').mkdir()
    (seq / 'seqinfo.ini').write_text('[Sequence]\nname=SYN-01\nimDir=img1\nframeRate=10\nseqLength=30\n'
                                     'imWidth=640\nimHeight=480\nimExt=.jpg\n')
    g = HomographyGround(np.array([[0.02, 0.0, -6.0], [0.0, 0.05, -10.0], [0.0, 0.0, 1.0]]))
    gt, det = [], []
    for f in range(1, 31):
        for pid, (u0, v0, du) in enumerate([(60, 300, 12), (580, 380, -10), (100, 450, 8)], 1):
            u, v = u0 + du * f, v0
            w, h = 30.0, 80.0
            wx, wy = g.image_to_ground([[u, v]])[0]
            gt.append(f'{f},{pid},{u - w / 2},{v - h},{w},{h},1,{wx},{wy},0')
            if remove != (f, pid):
                det.append(f'{f},-1,{u - w / 2},{v - h},{w},{h},0.9,-1,-1,-1')
    (seq / 'gt' / 'gt.txt').write_text('\n'.join(gt) + '\n')
    (seq / 'det' / 'det.txt').write_text('\n'.join(det) + '\n')
    return seq, g


def _run(seq_dir, g, tracker=None):
    from map_tracking.benchmark import mot_benchmark as mb
    seq = mb.Sequence.load(seq_dir)
    cfg = mb.RunConfig(appearance=False, tracker={'n_init': 2, 'n_init_time': 0.0, 'max_age': 1.0, **(tracker or {})})
    frames = mb.prepare_detections(seq, mb.read_mot(seq.det_path), mb.ground_lift(g, cfg), 0.5, None)
    out = mb.run_tracker(frames, seq.fps, cfg)
    gt = mb.read_mot(seq.gt_path)
    return mb.score_world(gt, out.table), mb.score_iou(gt, out.table), out


def test_runner_perfect_detections_give_mota_1(tmp_path):
    _bindings()
    seq, g = _synthetic_sequence(tmp_path)
    world, iou, out = _run(seq, g, {'n_init': 1})
    assert world.mota == pytest.approx(1.0) and world.idf1 == pytest.approx(1.0)
    assert iou.mota == pytest.approx(1.0)
    assert len(np.unique(out.table.ids)) == 3
    # as the node publishes it: the first frame of each track (tentative, n_init = 2) is not there
    world_2, _, _ = _run(seq, g)
    assert world_2.clear.fn == 3 and world_2.mota < 1.0


def test_runner_loses_points_with_a_removed_detection(tmp_path):
    _bindings()
    seq, g = _synthetic_sequence(tmp_path, remove=(15, 2))
    world, iou, _ = _run(seq, g, {'n_init': 1, 'coast_after': 0.0})
    assert world.clear.fn == 1 and world.mota < 1.0 and iou.mota < 1.0
    # the confirmed track missed for one frame (0.1 s) is still published CONFIRMED, at its predicted position,
    # while coast_after allows it
    world_c, _, out_c = _run(seq, g, {'n_init': 1, 'coast_after': 0.05})
    assert world_c.clear.fn == 0 and world_c.mota == pytest.approx(1.0)
    assert len(out_c.table) == 90


def test_reference_output_scored_through_the_camera_model(tmp_path):
    from map_tracking.benchmark import mot_benchmark as mb
    seq, g = _synthetic_sequence(tmp_path)
    gt = mb.read_mot(seq / 'gt' / 'gt.txt')
    ref = mb.read_mot(seq / 'gt' / 'gt.txt')          # a perfect "tracker": the gt boxes themselves
    ref.world[:] = np.nan                             # world unknown: must come from the boxes
    r = mb.score_world(gt, mb.reference_world(ref, g))
    assert r.mota == pytest.approx(1.0)
    shifted = mb.reference_world(ref, HomographyGround(g.H @ np.array([[1, 0, 80], [0, 1, 0], [0, 0, 1]])))
    assert mb.score_world(gt, shifted).mota < 0.0     # 80 px = 1.6 m off: every point missed


# --- Wildtrack ----------------------------------------------------------------------------------------
def test_wildtrack_parsing_and_global_tracker_on_a_tiny_fake(tmp_path):
    from map_tracking.benchmark import wildtrack as wt
    assert wt.position_to_ground(480 * 10 + 40).tolist() == pytest.approx([-3.0 + 1.0, -9.0 + 0.25])
    root = tmp_path / 'wildtrack'
    (root / 'annotations_positions').mkdir(parents=True)
    for sub in ('intrinsic_zero', 'extrinsic'):
        (root / 'calibrations' / sub).mkdir(parents=True)
    K = '1000 0 960 0 1000 540 0 0 1'
    # two cameras 5 m (500 cm) up at x = -10 m and x = +10 m... (world in cm), looking at the origin
    import cv2
    cams = []
    for k, cx in enumerate((-1000.0, 1000.0)):
        C = np.array([cx, -1000.0, 500.0])
        z = -C / np.linalg.norm(C)
        x = np.cross(z, [0, 0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        rvec = cv2.Rodrigues(R)[0].ravel()
        t = -R @ C
        name = f'CAM{k}'
        (root / 'calibrations' / 'intrinsic_zero' / f'intr_{name}.xml').write_text(
            f'<?xml version="1.0"?><opencv_storage><camera_matrix type_id="opencv-matrix"><rows>3</rows>'
            f'<cols>3</cols><dt>d</dt><data>{K}</data></camera_matrix><distortion_coefficients '
            f'type_id="opencv-matrix"><rows>5</rows><cols>1</cols><dt>d</dt><data>0 0 0 0 0</data>'
            f'</distortion_coefficients></opencv_storage>')
        (root / 'calibrations' / 'extrinsic' / f'extr_{name}.xml').write_text(
            f'<?xml version="1.0"?><opencv_storage><rvec>{" ".join(map(str, rvec))}</rvec>'
            f'<tvec>{" ".join(map(str, t))}</tvec></opencv_storage>')
        cams.append(name)
    cameras = wt.load_cameras(root, names=cams)
    for i in range(12):                                # one person walking along x at 2 Hz
        X, Y = -2.0 + 0.5 * i, 1.0
        pid = int(round((X + 3.0) / 0.025)) + 480 * int(round((Y + 9.0) / 0.025))
        views = []
        for c in cameras:
            u, v = c.ground_to_image([[X, Y]])[0]
            views.append({'viewNum': len(views), 'xmin': int(round(u - 20)), 'xmax': int(round(u + 20)),
                          'ymin': int(round(v - 150)), 'ymax': int(round(v))})
        (root / 'annotations_positions' / f'{5 * i:08d}.json').write_text(
            json.dumps([{'personID': 7, 'positionID': pid, 'views': views}]))
    frames = wt.load_annotations(root, num_cameras=2)
    assert len(frames) == 12 and frames[1].stamp == pytest.approx(0.5)
    pos, _ = wt.camera_detections(cameras[0], frames[3].boxes[0], wt.WildtrackConfig())
    np.testing.assert_allclose(pos[0, :2], frames[3].gt_xy[0], atol=0.05)
    _bindings()
    cfg = wt.WildtrackConfig(tracker={'n_init': 2})
    g, _ = wt.run_global(frames, cameras, cfg)
    rg = wt.score(frames, g)
    assert rg.clear.fp == 0 and rg.clear.idsw == 0 and rg.mota > 0.85     # one identity for both views
    merged, raw = wt.run_per_camera(frames, cameras, cfg)
    assert len({k for f in raw.values() for k in f}) == 2                   # one track per camera ...
    assert len({k for f in merged.values() for k in f}) == 1                # ... merged into one person
    unmerged = {f: {i: p for i, (k, p) in enumerate(d.items())} for f, d in raw.items()}
    assert wt.score(frames, unmerged).clear.fp > 0


# --- real data (skips without /work/shared/data) -------------------------------------------------------------
PETS = DATA / 'mot' / 'PETS09-S2L1'


def _need_pets():
    if not (PETS / 'gt' / 'gt.txt').is_file() or not (DATA / 'calibration' / 'pets2009' / 'View_001.xml').is_file():
        pytest.skip(f'shared data absent ({PETS}); set MAP_TRACKING_DATA to run the real-data checks')


def test_pets_view_001_maps_gt_foot_points_onto_the_world_columns():
    _need_pets()
    from map_tracking.evaluation.mot_io import read_mot
    cam = TsaiCamera.from_xml(DATA / 'calibration' / 'pets2009' / 'View_001.xml')
    gt = read_mot(PETS / 'gt' / 'gt.txt')
    err = np.linalg.norm(cam.image_to_ground(foot_points(gt.boxes)) - gt.world, axis=1)
    assert np.median(err) < 0.2 and np.percentile(err, 95) < 0.35, (np.median(err), np.percentile(err, 95))


def test_sort_on_pets_through_the_fitted_homography_matches_the_issue_figure():
    _need_pets()
    ref = DATA / 'reference' / 'sort' / 'PETS09-S2L1.txt'
    if not ref.is_file():
        pytest.skip(f'{ref} absent')
    from map_tracking.benchmark import mot_benchmark as mb
    model = fit_homography_from_gt(PETS / 'gt' / 'gt.txt').model
    r = mb.score_world(mb.read_mot(PETS / 'gt' / 'gt.txt'), mb.reference_world(mb.read_mot(ref), model),
                       1.0, world_gt='all')
    # issue 7: MOTA 0.717, IDF1 0.378, 105 ID switches, 156 fragmentations
    assert r.mota == pytest.approx(0.717, abs=0.005)
    assert r.idf1 == pytest.approx(0.378, abs=0.005)
    assert abs(r.clear.idsw - 105) <= 3
    assert abs(r.clear.frag - 156) <= 5


def test_level_camera_homography_recovers_horizon_and_camera_height():
    from map_tracking.benchmark.tune import level_camera_homography
    from map_tracking.evaluation.mot_io import MotTable
    # level camera 1.2 m up, f = 500 px, horizon at row 200: a 1.7 m person at distance Z has feet at
    # v = 200 + 500 * 1.2 / Z and a box of 500 * 1.7 / Z px.
    rng = np.random.default_rng(4)
    Z = rng.uniform(3, 20, 200)
    X = rng.uniform(-4, 4, 200)
    v = 200 + 500 * 1.2 / Z
    h = 500 * 1.7 / Z + rng.normal(0, 0.5, 200)
    u = 320 + 500 * X / Z
    boxes = np.stack([u - 0.2 * h, v - h, 0.4 * h, h], axis=1)
    gt = MotTable(np.arange(200.0), np.arange(200), boxes, np.full((200, 2), np.nan), np.ones(200), None, 'mot15')
    model, v_h, hc = level_camera_homography(gt, 500.0, 320.0, 640, 480)
    assert v_h == pytest.approx(200.0, abs=2.0) and hc == pytest.approx(1.2, abs=0.03)
    xy = model.image_to_ground(foot_points(boxes))
    assert np.median(np.abs(xy[:, 1] - Z) / Z) < 0.03 and np.median(np.abs(xy[:, 0] - X)) < 0.1


def test_benchmark_command_end_to_end_on_a_synthetic_data_folder(tmp_path, capsys):
    _bindings()
    data = tmp_path / 'data'
    (data / 'mot').mkdir(parents=True)
    seq, g = _synthetic_sequence(data / 'mot')
    g.save(data / 'SYN-01_H.yaml')
    ref = data / 'reference' / 'sort'
    ref.mkdir(parents=True)
    (ref / 'SYN-01.txt').write_text((seq / 'gt' / 'gt.txt').read_text())   # a perfect "SORT"
    cfg = tmp_path / 'bench.yaml'
    cfg.write_text('sequences:\n  SYN-01: {ground: SYN-01_H.yaml, tracking_area: [-10, 10, 0, 10]}\n'
                   'max_distance: 1.0\nworld_gt: all\n'
                   'min_score: {public: 0.5, sort_frcnn: 0.5, ours: 0.5}\nembedder: histogram\nrun: {}\n')
    from map_tracking.benchmark.cli import main
    out = tmp_path / 'out'
    assert main(['--data', str(data), '--config', str(cfg), '--out', str(out), '--no-detector',
                 '--no-wildtrack']) == 0
    printed = capsys.readouterr().out
    assert '## SYN-01' in printed and 'no SORT FRCNN det' in printed and 'row skipped' in printed
    res = json.loads((out / 'results.json').read_text())['results'][0]
    rows = {r['name']: r for r in res['rows']}
    assert set(rows) == {'ours online + public det', 'ours online motion-only + public det',
                         'detection ceiling, public det', 'detection ceiling + ideal gap filling, public det',
                         'SORT'}
    # perfect detections: the ceiling is 1; the row is what the node publishes with config/tracker.yaml's values
    # (run_tracker on the same detections), which misses only the first frames of each track, before confirmation
    assert rows['detection ceiling, public det']['world']['MOTA'] == pytest.approx(1.0)
    from map_tracking.benchmark import mot_benchmark as mb
    sq = mb.Sequence.load(seq)
    direct = mb.run_tracker(mb.prepare_detections(sq, mb.read_mot(sq.det_path), mb.ground_lift(g, mb.RunConfig()),
                                                  0.5, None), sq.fps, mb.RunConfig(appearance=False))
    online = rows['ours online + public det']['world']
    assert online['MOTA'] == pytest.approx(mb.score_world(mb.read_mot(sq.gt_path), direct.table).mota)
    assert online['FP'] == 0 and online['IDs'] == 0 and 0 < online['FN'] <= 9
    bd = {b['name']: b for b in res['breakdown']}
    assert bd['ours online + public det']['FN det unconfirmed'] == online['FN']
    assert 'where the rows lose' in printed and 'Where the rows lose' in (out / 'results.md').read_text()
    assert rows['SORT']['world']['MOTA'] == pytest.approx(1.0) and rows['SORT']['iou']['MOTA'] == pytest.approx(1.0)
    assert '| ours online + public det |' in (out / 'results.md').read_text()
    assert (out / 'SYN-01' / 'ours_online_with_public_det.txt').is_file()
    # the tracking area keeps persons 1 and 2 (y = 5 and 9 m) and cuts person 3 (y = 12.5 m)
    assert res['tracking_area'] == [-10, 10, 0, 10]
    assert rows['SORT']['area']['GT'] == 2 and rows['SORT']['world']['GT'] == 3
    assert rows['SORT']['area']['MOTA'] == pytest.approx(1.0)
    assert 'In its tracking area x -10..10 m, y 0..10 m' in (out / 'results.md').read_text()


def test_world_scores_in_a_tracking_area_cut_ground_truth_and_tracks_alike(tmp_path):
    """Person 1 (y = 5 m) and 2 (y = 9 m) walk inside the area y <= 10 m, person 3 (y = 12.5 m) outside it; the
    tracks are the ground truth plus a false track at y = 15 m. In the full table the false track costs 30
    false positives; in the area both it and person 3 are cut, and the rest is perfect."""
    from map_tracking.benchmark import mot_benchmark as mb
    seq, _ = _synthetic_sequence(tmp_path)
    gt = mb.read_mot(seq / 'gt' / 'gt.txt')
    far = mb.MotTable(np.arange(1.0, 31.0), np.full(30, 9), np.tile([[0.0, 0.0, 30.0, 80.0]], (30, 1)),
                      np.tile([[0.0, 15.0]], (30, 1)), np.ones(30), None, 'mot15')
    hyp = mb.MotTable(*(np.concatenate([getattr(gt, k), getattr(far, k)]) for k in ('frame', 'ids', 'boxes',
                                                                                      'world', 'conf')),
                      None, 'mot15')
    hyp = hyp.select(np.argsort(hyp.frame, kind='stable'))        # a MotTable is sorted by frame
    full = mb.score_world(gt, hyp)
    assert full.clear.fp == 30 and full.clear.fn == 0 and full.mota == pytest.approx(1 - 30 / 90)
    area = mb.tracking_area([-10, 10, 0, 10])
    cut = mb.score_world(gt, hyp, area=area)
    assert cut.mota == pytest.approx(1.0) and cut.clear.fp == 0 and cut.num_gt_ids == 2
    assert len(mb.in_area(gt, area)) == 60
    assert mb.tracking_area(None) is None
    for bad in ([0, 1, 2], [1, 0, 0, 1], 'abc', [0, 1, 0, float('nan')]):
        with pytest.raises(ValueError, match='tracking_area'):
            mb.tracking_area(bad)


_BENCH_CFG = ('sequences: {}\nmax_distance: 1.0\nworld_gt: all\nmin_score: {public: 0.5, sort_frcnn: 0.5, ours: 0.5}\n'
              'embedder: histogram\nrun: {}\n')


def _any_sequence(tmp_path):
    """A sequence folder outside any data folder and not in the config, its homography file, a config."""
    seq, g = _synthetic_sequence(tmp_path / 'elsewhere')
    g.save(tmp_path / 'H.yaml')
    cfg = tmp_path / 'bench.yaml'
    cfg.write_text(_BENCH_CFG)
    return seq, g, cfg


def test_benchmark_command_on_any_sequence_folder_with_any_detection_and_tracker_files(tmp_path, capsys):
    """Issue 7 §1: "any MOT-format file" -- a sequence the config does not know (--sequences FOLDER, its camera
    model from --ground), a detection file of its own (--detections) and another tracker's output
    (--references), with no shared data folder at all."""
    _bindings()
    seq, g, cfg = _any_sequence(tmp_path)
    lines = (seq / 'det' / 'det.txt').read_text().split()
    good = tmp_path / 'mydetector.txt'
    good.write_text('\n'.join(lines) + '\n')
    # a detector that loses person 2 after frame 10 and adds a low-score false positive each frame
    lossy = tmp_path / 'lossy.txt'
    kept = [ln for ln in lines if not (ln.split(',')[0] != '' and int(ln.split(',')[0]) > 10
                                       and ln.split(',')[3] == '300.0' and float(ln.split(',')[2]) < 600)]
    fps = [f'{f},-1,300,100,30,80,0.2,-1,-1,-1' for f in range(1, 31)]
    lossy.write_text('\n'.join(kept + fps) + '\n')
    weak = tmp_path / 'weak.txt'                                      # all below --detections-min-score
    weak.write_text('\n'.join(fps) + '\n')
    tracker = tmp_path / 'mytracker.txt'
    tracker.write_text((seq / 'gt' / 'gt.txt').read_text())          # a perfect other tracker
    from map_tracking.benchmark.cli import main
    out = tmp_path / 'out'
    assert main(['--data', str(tmp_path / 'no_data_here'), '--config', str(cfg), '--out', str(out),
                 '--sequences', str(seq), '--ground', str(tmp_path / 'H.yaml'), '--detections', str(good),
                 str(lossy), str(weak), '--detections-min-score', '0.5', '--references', str(tracker),
                 '--no-detector', '--no-wildtrack']) == 0
    printed = capsys.readouterr().out
    assert '## SYN-01' in printed
    assert 'every weak det detection scores below its min_score 0.5 (scores 0.2..0.2)' in printed
    rows = {r['name']: r for r in json.loads((out / 'results.json').read_text())['results'][0]['rows']}
    for label in ('mydetector det', 'lossy det'):
        assert {f'ours online + {label}', f'ours online motion-only + {label}', f'detection ceiling, {label}'} \
            <= set(rows)
    # perfect detections: only the frames before each track's confirmation are missed
    mine = rows['ours online + mydetector det']['world']
    assert mine['FP'] == 0 and mine['IDs'] == 0 and mine['MOTA'] > 0.9
    assert rows['ours online + public det']['world'] == mine          # the folder's det/det.txt: the same boxes
    # the lost person's 20 frames are misses (but the few its coasting track still covers); the 0.2-score false
    # positives are below --detections-min-score
    lossy_row = rows['ours online + lossy det']['world']
    assert mine['FN'] + 10 <= lossy_row['FN'] <= mine['FN'] + 20 and lossy_row['FP'] == 0
    assert rows['mytracker']['world']['MOTA'] == pytest.approx(1.0)
    assert (out / 'SYN-01' / 'ours_online_with_mydetector_det.txt').is_file()


def test_benchmark_command_world_truth_from_boxes_without_world_columns(tmp_path, capsys):
    """A MOT16-layout ground truth (no world columns): the world ground truth is its boxes' foot points
    through the camera model, said so in the heading; rows of other classes are not people to track; detections
    80 px (1.6 m) off the people then miss every match (negative control: that world is self-consistent with
    the camera model, so it scores the tracking, not the calibration)."""
    _bindings()
    seq, g, cfg = _any_sequence(tmp_path)
    mot16 = []
    for ln in (seq / 'gt' / 'gt.txt').read_text().split():
        f, i, x, y, w, h = ln.split(',')[:6]
        mot16.append(f'{f},{i},{x},{y},{w},{h},1,1,1.0')
        mot16.append(f'{f},{int(i) + 100},{float(x) + 200},{y},{w},{h},1,3,1.0')   # a car (class 3)
    (seq / 'gt' / 'gt.txt').write_text('\n'.join(mot16) + '\n')
    from map_tracking.benchmark.cli import main
    args = ['--config', str(cfg), '--sequences', str(seq), '--no-detector', '--no-wildtrack']
    assert main(args + ['--out', str(tmp_path / 'a'), '--ground', str(tmp_path / 'H.yaml')]) == 0
    printed = capsys.readouterr().out
    assert 'world gt: annotated boxes through the camera model' in printed and 'gt rows: devkit' in printed
    res = json.loads((tmp_path / 'a' / 'results.json').read_text())['results'][0]
    rows = {r['name']: r for r in res['rows']}
    ours = rows['ours online + public det']
    assert ours['world']['GT'] == 3                                  # people; the 3 cars are not counted
    assert ours['world']['FP'] == 0 and ours['world']['MOTA'] > 0.9 and ours['iou']['MOTA'] > 0.9
    assert 'World ground truth: annotated boxes' in (tmp_path / 'a' / 'results.md').read_text()
    shifted = []
    for ln in (seq / 'det' / 'det.txt').read_text().split():
        f, i, x, *rest = ln.split(',')
        shifted.append(','.join([f, i, str(float(x) + 80), *rest]))
    (seq / 'det' / 'det.txt').write_text('\n'.join(shifted) + '\n')
    assert main(args + ['--out', str(tmp_path / 'b'), '--ground', str(tmp_path / 'H.yaml')]) == 0
    off = {r['name']: r for r in json.loads((tmp_path / 'b' / 'results.json').read_text())['results'][0]['rows']}
    assert off['ours online + public det']['world']['FN'] == 90 and off['ours online + public det']['world']['MOTA'] < 0


def test_benchmark_command_without_ground_truth_writes_tracks_unscored(tmp_path, capsys):
    _bindings()
    seq, g, cfg = _any_sequence(tmp_path)
    (seq / 'gt' / 'gt.txt').unlink()
    from map_tracking.benchmark.cli import main
    out = tmp_path / 'out'
    assert main(['--config', str(cfg), '--out', str(out), '--sequences', str(seq), '--ground',
                 str(tmp_path / 'H.yaml'), '--no-detector', '--no-wildtrack']) == 0
    printed = capsys.readouterr().out
    assert 'not scored' in printed
    tracks = (out / 'SYN-01' / 'ours_online_with_public_det.txt').read_text().split()
    assert 80 <= len(tracks) < 90 and len({t.split(',')[1] for t in tracks}) == 3   # but the unconfirmed starts
    assert 'not scored' in (out / 'results.md').read_text()
    # fit_gt needs the ground truth it fits to
    assert main(['--config', str(cfg), '--out', str(out), '--sequences', str(seq), '--ground', 'fit_gt',
                 '--no-detector', '--no-wildtrack']) == 2
    assert 'fit_gt needs' in capsys.readouterr().err


def test_benchmark_command_refuses_unknown_sequences_and_missing_files(tmp_path, capsys):
    seq, g, cfg = _any_sequence(tmp_path)
    from map_tracking.benchmark.cli import main
    base = ['--config', str(cfg), '--out', str(tmp_path / 'out'), '--no-detector', '--no-wildtrack']
    cases = [
        (['--sequences', 'NOPE-01', '--data', str(tmp_path)], 'neither a MOTChallenge sequence folder'),
        (['--sequences', str(seq)], 'no camera model; give --ground'),
        (['--sequences', str(seq), '--ground', str(tmp_path / 'missing.yaml')], '--ground: no file'),
        (['--sequences', str(seq), str(seq), '--ground', str(tmp_path / 'H.yaml'), '--detections',
          str(seq / 'det' / 'det.txt')], 'give exactly one sequence'),
        (['--sequences', str(seq), '--ground', str(tmp_path / 'H.yaml'), '--detections',
          str(tmp_path / 'missing.txt')], '--detections: no file'),
        (['--sequences', str(seq), '--ground', str(tmp_path / 'H.yaml'), '--references',
          str(tmp_path / 'missing.txt')], '--references: no file'),
    ]
    for extra, message in cases:
        assert main(base + extra) == 2, extra
        assert message in capsys.readouterr().err, extra
    # a bad tracking area is refused before anything runs
    bad = tmp_path / 'bad_area.yaml'
    bad.write_text(_BENCH_CFG.replace('sequences: {}', 'sequences: {SYN-01: {tracking_area: [1, 0, 0, 1]}}'))
    assert main(['--config', str(bad), '--out', str(tmp_path / 'out2'), '--no-detector', '--no-wildtrack',
                 '--sequences', str(seq), '--ground', str(tmp_path / 'H.yaml')]) == 2
    assert "sequence 'SYN-01': tracking_area" in capsys.readouterr().err
    assert not (tmp_path / 'out2' / 'results.md').exists()


def test_detection_labels_are_named_by_file_and_unique():
    from map_tracking.benchmark.cli import detection_label
    assert detection_label('/x/y/frcnn.txt') == 'frcnn det'
    assert detection_label('/data/MOT17-04/det/det.txt') == 'MOT17-04 det'
    assert detection_label('/a/frcnn.txt', ['frcnn det']) == 'frcnn det (2)'


def test_tune_score_only_breakdown_accounts_for_every_train_row(tmp_path):
    """`tune --score-only --breakdown`: where the configuration loses on train, by the loss breakdown of the
    benchmark tables; its counts must add up (TP + FN = GT, the FP and FN causes sum to FP and FN), and its
    ground truth must be the objective's: the devkit's rows (conf != 0, pedestrians), not MOT16's vehicles or
    KITTI-17's ignored rows."""
    _bindings()
    if not (DATA / 'mot' / 'TUD-Campus').is_dir():
        pytest.skip(f'no train sequences under {DATA} (set MAP_TRACKING_DATA to the shared data folder)')
    from map_tracking.benchmark.cli import main
    out = tmp_path / 'scored.json'
    assert main(['tune', '--score-only', '--breakdown', '--embedder', 'histogram', '--no-synthetic',
                 '--data', str(DATA), '--out', str(out)]) == 0
    row = json.loads(out.read_text())['rows'][0]
    b = row['breakdown']['real']
    assert set(row['breakdown']) == {'real'}
    assert b['TP'] + b['FN'] == b['GT'] > 1000
    assert b['FN no det'] + b['FN det unconfirmed'] + b['FN det other'] == b['FN']
    assert b['FP no gt'] + b['FP near gt'] == b['FP']
    assert b['FN no det, inside a track gap'] <= b['FN no det']
    from map_tracking.benchmark import mot_benchmark as mb
    from map_tracking.benchmark.tune import EXTRA_TRACKER_SETS, TRAIN_SETS
    from map_tracking.evaluation.mot_io import PEDESTRIAN
    devkit_rows = 0
    # every real train set: SORT's detections, MOT16-09-half's, and the public ACF detections of the first two
    for seq_name in [s[0] for s in TRAIN_SETS['sort_frcnn'] + EXTRA_TRACKER_SETS + TRAIN_SETS['public']]:
        gt = mb.read_mot(DATA / 'mot' / seq_name / 'gt' / 'gt.txt')
        keep = gt.conf != 0
        if gt.classes is not None:
            keep &= gt.classes == PEDESTRIAN
        devkit_rows += int(keep.sum())
    assert b['GT'] == devkit_rows
