"""``benchmark_mot``: the real-data benchmark (no ROS master needed).

    benchmark_mot [run] [--data DIR] [--out DIR] [--config config/benchmark_mot.yaml]
                  [--sequences PETS09-S2L1 TUD-Stadtmitte | SEQ_FOLDER ...] [--ground CAMERA_MODEL | fit_gt]
                  [--detections DET.txt ...] [--detections-min-score S] [--references TRACKER.txt ...]
                  [--no-detector] [--no-wildtrack]
    benchmark_mot fit-homography --gt SEQ/gt/gt.txt --out H.yaml [--ransac 0.5]
    benchmark_mot tune [--data DIR] [--out tune.json] [--write] [--objective world|iou|both]
                  # propose config/tracker.yaml's values from the TRAIN sequences (--write: put them there)
    benchmark_mot noise [--data DIR] [--out noise.json]   # the synthetic sets' detection noise, measured on TRAIN
    benchmark_mot wildtrack [--data DIR] [--out DIR]

``run`` prints one table per sequence (world metrics at 1 m, plus the 2D IoU MOTA / IDF1 / IDs) with the rows
ours online + public det, ours online + SORT FRCNN det, ours online + our detector (what the tracker node
publishes, with config/tracker.yaml's values: mot_benchmark.run_tracker), the same motion-only, the detection
ceiling of each detection source (oracle.py: a perfect tracker on the same detections, without and with ideal
gap filling), SORT and DeepSORT (where their output exists) and, with --peers, the trackers of peers.py on the
same detections; then a loss breakdown of each row (misses without a detection,
inside a track gap, from unconfirmed tracks, other; false positives away from / near a person; IDs); the
Wildtrack table (global tracker vs per-camera trackers merged afterwards); and writes ``results.md``,
``results.json``, the MOT files of every row, the homography it fitted and ``pets_trajectories.png`` to the
output folder.

Any MOTChallenge-layout sequence runs too: ``--sequences`` takes a sequence folder (with ``seqinfo.ini``) as well
as a name of the config's ``sequences``, with its camera model from ``--ground`` (a Tsai xml, a homography file of
``fit-homography``, an OpenCV camera file, or ``fit_gt``); ``--detections`` adds rows for any MOT-format detection
file and ``--references`` scores any other tracker's MOT output with the same code. Without world columns in its
``gt/gt.txt`` (MOT16 and later) the world ground truth is the annotated boxes' foot points through the camera
model (said in the table's heading); without ``gt/gt.txt`` the tracks are written and not scored.
"""
import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import List, Optional

import numpy as np

from ..detection.embedding import EMBEDDERS
from ..training.data import data_root as default_data_root, repo_root
from . import oracle
from ..geometry.cameras import CalibrationError, camera_from_homography, camera_view, fit_homography_from_gt, \
    load_ground_model
from .mot_benchmark import tracking_area

APPEARANCE = tuple(e for e in EMBEDDERS if e != 'none')   # --embedder: motion only has its own rows

COLUMNS = ('MOTA', 'IDF1', 'MOTP', 'IDs', 'FM', 'FP', 'FN', 'MT', 'PT', 'ML', 'Rcll', 'Prcn', 'HOTA')
IOU_COLUMNS = ('MOTA', 'IDF1', 'IDs')
_COUNTS = ('IDs', 'FM', 'FP', 'FN', 'MT', 'PT', 'ML', 'GT')


def load_config(path) -> dict:
    import yaml
    with open(path) as f:
        cfg = yaml.safe_load(f) or {}
    for key in ('run', 'min_score', 'sequences'):
        if key not in cfg:
            raise ValueError(f'{path}: missing key {key!r}')
    if 'tracker' in cfg or 'online' in cfg:
        raise ValueError(f'{path}: the tracker\'s values live in config/tracker.yaml only (found a '
                         f'{"tracker" if "tracker" in cfg else "online"} section here)')
    return cfg


def _resolve(path: str, base: Path) -> Path:
    p = Path(path)
    return p if p.is_absolute() else base / p


def _fmt(key: str, v) -> str:
    if v is None:
        return '-'
    if key in _COUNTS:
        return str(int(v))
    if isinstance(v, float) and np.isnan(v):
        return '-'
    return f'{100 * v:.1f}'


def _cells(r: dict, metrics: str) -> List[str]:
    """A row's cells: its ``metrics`` ('world' or 'area') columns, and for 'world' the 2D ones and the tracker
    time too."""
    cells = [r['name'], *(_fmt(k, r[metrics].get(k)) for k in COLUMNS)]
    if metrics == 'world':
        cells += [*(_fmt(k, r['iou'].get(k)) for k in IOU_COLUMNS),
                  '-' if r.get('tracker_s') is None else f"{r['tracker_s']:.2f}"]
    return cells


def markdown_table(rows: List[dict], metrics: str = 'world') -> str:
    """``metrics``: the rows' world metrics ('world') with the 2D ones and the tracker time, or the world
    metrics in the sequence's tracking area alone ('area')."""
    head = ['row', *COLUMNS, *(('IoU MOTA', 'IoU IDF1', 'IoU IDs', 'tracker s') if metrics == 'world' else ())]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    lines += ['| ' + ' | '.join(_cells(r, metrics)) + ' |' for r in rows]
    return '\n'.join(lines)


def text_table(rows: List[dict], metrics: str = 'world') -> str:
    head = ['row', *COLUMNS, *(('iMOTA', 'iIDF1', 'iIDs', 'trk s') if metrics == 'world' else ())]
    table = [head] + [_cells(r, metrics) for r in rows]
    w = [max(len(t[i]) for t in table) for i in range(len(head))]
    return '\n'.join(' '.join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(t)) for t in table)


def area_label(area) -> str:
    x0, x1, y0, y1 = area
    return (f'x {x0:g}..{x1:g} m, y {y0:g}..{y1:g} m (world metrics with ground truth and tracks both cut to '
            f'it)')


def _summary(result) -> dict:
    return {k: (float(v) if isinstance(v, (float, np.floating)) else int(v)) for k, v in result.summary().items()}


def detection_label(path, taken=()) -> str:
    """The row label of a detection file given by ``--detections``: '<file stem> det' ('<folder> det' for a
    sequence's ``det/det.txt``), made unique against ``taken``."""
    path = Path(path)
    stem = path.parent.parent.name if path.stem == 'det' and path.parent.name == 'det' else path.stem
    label, k = f'{stem or "file"} det', 2
    while label in taken:
        label, k = f'{stem} det ({k})', k + 1
    return label


def resolve_sequences(specs, cfg: dict, data: Path, ground: Optional[str] = None) -> List[tuple]:
    """``--sequences`` items -> [(name, sequence folder, its config entry)]. An item is a name of the config's
    ``sequences`` (its folder is DATA/mot/NAME) or a MOTChallenge sequence folder (with seqinfo.ini; its config
    entry is the config's for its name, if any). ``ground`` (``--ground``) gives the camera model -- a
    calibration or homography file, or fit_gt -- of every item, and is needed for a folder the config does not
    know."""
    configured = cfg.get('sequences') or {}
    if ground is not None and ground != 'fit_gt':
        if not Path(ground).is_file():
            raise ValueError(f'--ground: no file {ground} (a Tsai .xml, a homography or OpenCV camera .yaml/.json, '
                             f'or fit_gt)')
        ground = str(Path(ground).resolve())      # relative to where the command runs, not to DATA
    out = []
    for spec in specs:
        folder = Path(spec)
        if (folder / 'seqinfo.ini').is_file():
            from .mot_benchmark import Sequence
            name = Sequence.load(folder).name
        elif spec in configured:
            name, folder = spec, data / 'mot' / spec
        else:
            raise ValueError(f'sequence {spec!r}: neither a MOTChallenge sequence folder (no seqinfo.ini there) '
                             f'nor a sequence of the config (have: {", ".join(configured) or "none"})')
        seq_cfg = dict(configured.get(name) or {})
        if ground is not None:
            seq_cfg['ground'] = ground
        if 'ground' not in seq_cfg:
            raise ValueError(f'sequence {name!r} ({folder}): no camera model; give --ground (a Tsai .xml, a '
                             f'homography .yaml/.json of fit-homography, an OpenCV camera .yaml/.json, or fit_gt)')
        try:                               # checked before any sequence runs, not minutes into the command
            tracking_area(seq_cfg.get('tracking_area'))
        except ValueError as err:
            raise ValueError(f'sequence {name!r}: {err}') from None
        out.append((name, folder, seq_cfg))
    return out


def run_sequence(name: str, seq_cfg: dict, cfg: dict, data: Path, out: Path, embedder, detector_cfg: Optional[dict],
                 log=print, folder: Optional[Path] = None, detections=(), references=(), peers=None) -> dict:
    """The rows of one sequence. ``folder``: the sequence (default DATA/mot/NAME); ``detections``: extra
    (label, MOT detection file, min score) sources; ``references``: extra other trackers' MOT files, scored as
    SORT's and DeepSORT's are; ``peers``: keys of benchmark.peers' trackers ([] all) to run on every source."""
    from . import mot_benchmark as mb
    seq = mb.Sequence.load(folder if folder is not None else data / 'mot' / name)
    gt = mb.read_mot(seq.gt_path) if seq.gt_path.is_file() else None
    ground_spec = seq_cfg['ground']
    if ground_spec == 'fit_gt':
        if gt is None:
            raise ValueError(f'{name}: ground fit_gt needs {seq.gt_path} (with world columns)')
        fit = fit_homography_from_gt(seq.gt_path, ransac_threshold=seq_cfg.get('ransac_threshold', 0.5))
        model = fit.model
        model.save(out / f'{name}_homography.yaml')
        log(f'{name}: homography fitted to the ground truth foot points: {fit.inliers.sum()} inliers, '
            f'RMS {fit.rms:.3f} m, median {fit.median:.3f} m -> {out / (name + "_homography.yaml")}')
        try:   # its camera, for implied heights (principal point at the image centre, square pixels)
            model = replace(model, P=camera_from_homography(model.H, seq.width, seq.height))
        except CalibrationError as err:
            log(f'{name}: {err}: no implied heights, the height gate keeps every detection')
    else:
        model = load_ground_model(_resolve(ground_spec, data))
    run_base = mb.RunConfig(**cfg['run'])
    view = camera_view(model, seq.width, seq.height)
    world_gt = cfg.get('world_gt', 'all')
    max_d = float(cfg.get('max_distance', 1.0))
    area = tracking_area(seq_cfg.get('tracking_area'))      # checked by resolve_sequences
    world_source = 'ground truth'
    if gt is None:
        log(f'{name}: no {seq.gt_path}: tracks are written, not scored')
    else:
        if gt.layout == 'mot16' and world_gt != 'devkit':
            # MOT16+ ground truth holds vehicles, static people and distractors: only the devkit's pedestrian
            # rows are people to track
            log(f'{name}: MOT16-layout ground truth: world metrics on its devkit rows (pedestrians, conf != 0)')
            world_gt = 'devkit'
        if not np.isfinite(gt.world).all(axis=1).any():
            gt = mb.reference_world(gt, model)
            world_source = 'annotated boxes through the camera model'
            log(f'{name}: the ground truth has no world columns: its world positions are its boxes\' foot '
                f'points through the camera model')
    lift = mb.ground_lift(model, run_base)
    rows = []
    timings = {}

    breakdown = []

    def add(row_name, hyp, tracker_s=None, file=None):
        scored = gt is not None
        rows.append({'name': row_name, 'world': _summary(mb.score_world(gt, hyp, max_d, world_gt)) if scored else {},
                     'iou': _summary(mb.score_iou(gt, hyp)) if scored else {}, 'tracker_s': tracker_s,
                     'file': None if file is None else str(file)})
        if scored and area is not None:
            rows[-1]['area'] = _summary(mb.score_world(gt, hyp, max_d, world_gt, area))

    sources = {'public det': seq.det_path,
               'SORT FRCNN det': data / 'public_detections' / 'sort_frcnn' / name / 'det' / 'det.txt'}
    min_scores = {'public det': cfg['min_score']['public'], 'SORT FRCNN det': cfg['min_score']['sort_frcnn'],
                  'our detector': cfg['min_score']['ours']}
    scales = {'public det': float(cfg.get('score_scale', {}).get('public', 1.0)),
              'SORT FRCNN det': float(cfg.get('score_scale', {}).get('sort_frcnn', 1.0)),
              'our detector': float(cfg.get('score_scale', {}).get('ours', 1.0))}
    for label, path, min_score in detections:
        sources[label], min_scores[label], scales[label] = Path(path), min_score, 1.0
    if detector_cfg is not None and not (seq.path / 'img1').is_dir():
        log(f'{name}: no images ({seq.path / "img1"}); "our detector" rows skipped')
        detector_cfg = None
    if detector_cfg is not None:
        cache = out / 'detections' / f'{name}_ours.txt'
        t0 = time.perf_counter()
        table, spent = mb.detect_sequence(seq, str(_resolve(detector_cfg['weights'], repo_root())),
                                          int(detector_cfg.get('input_size', 384)),
                                          float(detector_cfg.get('score_threshold', 0.05)),
                                          detector_cfg.get('model', 'mobilenetv2'),
                                          flip_test=bool(detector_cfg.get('flip_test', False)))
        mb.write_det(table, cache)
        timings['detector_s'] = spent
        log(f'{name}: our detector on {seq.length} images in {time.perf_counter() - t0:.1f} s -> {cache}')
        sources['our detector'] = cache
    tracks_for_plot = None
    for label, path in sources.items():
        if not Path(path).is_file():
            log(f'{name}: no {label} ({path}); row skipped')
            continue
        dets = mb.read_mot(path)
        min_score = float(min_scores[label])
        if len(dets) and not (dets.conf >= min_score).any():
            log(f'{name}: every {label} detection scores below its min_score {min_score:g} (scores '
                f'{dets.conf.min():g}..{dets.conf.max():g}): its rows are empty; another scale? give the file '
                f'with --detections and --detections-min-score')
        t0 = time.perf_counter()
        frames = mb.gate_heights(mb.prepare_detections(seq, dets, lift, min_score, embedder,
                                                       cues=mb.height_cues(model, run_base)),
                                 run_base.height_range, run_base.short_boxes)
        timings[f'prepare {label} s'] = time.perf_counter() - t0
        scaled = replace(run_base, score_scale=scales[label])
        variants = [(f'ours online + {label}', scaled)]
        if label != 'our detector':
            variants.append((f'ours online motion-only + {label}', replace(scaled, appearance=False)))
        for row_name, rc in variants:
            res = mb.run_tracker(frames, seq.fps, rc, record=True, view=view)
            f = out / name / (row_name.replace(' ', '_').replace('+', 'with') + '.txt')
            mb.write_mot(res.table, f)
            add(row_name, res.table, res.tracker_seconds, f)
            if row_name == 'ours online + SORT FRCNN det':
                tracks_for_plot = res.table
            if gt is None:
                continue
            breakdown.append({'name': row_name, **oracle.loss_breakdown(gt, frames, res.table, res.record, max_d,
                                                                        world_gt)})
        if peers is not None:     # --peers: other people's trackers on the same detections (benchmark/peers.py)
            from .peers import peer_rows
            for row_name, table, spent, f in peer_rows(seq, label, path, min_score, model, out / name / 'peers',
                                                       peers, log=log):
                add(row_name, table, spent, f)
        if gt is None:
            continue
        # The ceiling of these detections (oracle.py): a perfect tracker, without and with ideal gap filling.
        for row_name, interp in ((f'detection ceiling, {label}', False),
                                 (f'detection ceiling + ideal gap filling, {label}', True)):
            table = oracle.oracle_tracks(gt, frames, max_d, world_gt, interpolate=interp)
            add(row_name, table)
            breakdown.append({'name': row_name, **oracle.loss_breakdown(
                gt, frames, table, _oracle_record(oracle.oracle_assignment(gt, frames, max_d, world_gt)), max_d,
                world_gt)})
    refs = [(ref_name, data / 'reference' / sub / f'{name}.txt') for ref_name, sub in (('SORT', 'sort'),
                                                                                        ('DeepSORT', 'deepsort'))]
    refs += [(Path(path).stem, Path(path)) for path in references]
    for ref_name, path in refs:
        if path.is_file() and gt is not None:
            add(ref_name, mb.reference_world(mb.read_mot(path), model), None, path)
    return {'sequence': name, 'folder': str(seq.path), 'ground': str(ground_spec), 'fps': seq.fps,
            'frames': seq.length, 'rows': rows, 'timings': timings, 'world_gt': world_gt,
            'world_gt_source': world_source if gt is not None else None, 'scored': gt is not None,
            'max_distance': max_d, 'tracking_area': None if area is None else list(area), 'breakdown': breakdown,
            '_plot': (gt, tracks_for_plot)}


def _oracle_record(assign) -> list:
    return [(f, j, gid) for f, a in assign.items() for j, gid in a.items()]


BREAKDOWN_COLUMNS = ('GT', 'TP', 'FN', 'FN no det', 'FN no det, inside a track gap', 'FN det unconfirmed',
                     'FN det other', 'FP', 'FP no gt', 'FP near gt', 'IDs', 'FM')


def breakdown_table(rows: List[dict], markdown: bool = False) -> str:
    """The loss breakdown (oracle.loss_breakdown) of each row."""
    head = ['row', *BREAKDOWN_COLUMNS]
    table = [head] + [[r['name'], *(str(int(r[k])) for k in BREAKDOWN_COLUMNS)] for r in rows]
    if markdown:
        return '\n'.join(['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
                         + ['| ' + ' | '.join(t) + ' |' for t in table[1:]])
    w = [max(len(t[i]) for t in table) for i in range(len(head))]
    return '\n'.join(' '.join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(t)) for t in table)


def plot_trajectories(gt, tracks, path, title: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 7), dpi=110)
    for tid in np.unique(gt.ids):
        m = gt.ids == tid
        ax.plot(gt.world[m, 0], gt.world[m, 1], color='0.75', lw=3, zorder=1)
    cmap = plt.get_cmap('tab20')
    if tracks is not None:
        for k, tid in enumerate(np.unique(tracks.ids)):
            m = tracks.ids == tid
            ax.plot(tracks.world[m, 0], tracks.world[m, 1], '-', color=cmap(k % 20), lw=1.2, zorder=2)
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run_wildtrack(cfg: dict, data: Path, log=print) -> Optional[dict]:
    from . import wildtrack as wt
    root = data / 'wildtrack'
    if not (root / 'annotations_positions').is_dir():
        log(f'wildtrack: {root} absent; skipped')
        return None
    wcfg = wt.WildtrackConfig(**{k: v for k, v in cfg.get('wildtrack', {}).items() if k != 'tracker'},
                              tracker=dict(cfg.get('wildtrack', {}).get('tracker', {})))
    cams = wt.load_cameras(root)
    frames = wt.load_annotations(root)
    t0 = time.perf_counter()
    g, spent = wt.run_global(frames, cams, wcfg)
    t1 = time.perf_counter()
    merged, raw = wt.run_per_camera(frames, cams, wcfg)
    t2 = time.perf_counter()
    rows = [{'name': 'one global tracker (7 cameras)', 'world': _summary(wt.score(frames, g)), 'iou': {},
             'tracker_s': spent},
            {'name': 'per-camera trackers, merged afterwards', 'world': _summary(wt.score(frames, merged)),
             'iou': {}, 'tracker_s': t2 - t1},        # tracking and merging
            {'name': 'per-camera trackers, not merged', 'world': _summary(wt.score(frames, {
                f: {i: p for i, (k, p) in enumerate(d.items())} for f, d in raw.items()})), 'iou': {},
             'tracker_s': None}]
    n_det = sum(len(b) for f in frames for b in f.boxes.values())
    log(f'wildtrack: {len(frames)} frames, {n_det} annotated boxes in 7 cameras; global {t1 - t0:.1f} s, '
        f'per-camera {t2 - t1:.1f} s')
    return {'sequence': 'Wildtrack', 'frames': len(frames), 'boxes': n_det, 'rows': rows}


def cmd_run(args) -> int:
    t_start = time.perf_counter()
    data = Path(args.data) if args.data else default_data_root()
    cfg = load_config(args.config)
    sequences = resolve_sequences(args.sequences or list(cfg['sequences']), cfg, data, args.ground)
    if not (data / 'mot').is_dir() and not all((folder / 'seqinfo.ini').is_file() for _, folder, _ in sequences):
        print(f'benchmark_mot: no data at {data} (give --data or set MAP_TRACKING_DATA, or give sequence folders '
              f'with --sequences)', file=sys.stderr)
        return 2
    if (args.detections or args.references) and len(sequences) != 1:
        print('benchmark_mot: --detections and --references hold one sequence\'s frames: give exactly one '
              f'sequence with --sequences (got {len(sequences)})', file=sys.stderr)
        return 2
    for option, paths in (('--detections', args.detections), ('--references', args.references)):
        missing = [p for p in paths or [] if not Path(p).is_file()]
        if missing:
            print(f'benchmark_mot: {option}: no file {", ".join(missing)}', file=sys.stderr)
            return 2
    if args.peers is not None:      # unknown names and absent environments fail now, not minutes in
        from .peers import check_peers
        check_peers(args.peers)
    extra = []        # (label, file, min score) of each --detections file
    for path in args.detections or []:
        extra.append((detection_label(path, [e[0] for e in extra]), Path(path), float(args.detections_min_score)))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import torch
    torch.set_num_threads(args.threads)
    from ..detection.embedding import make_embedder
    emb_name = args.embedder or cfg.get('embedder', 'cnn')
    embedder = make_embedder(emb_name, str(_resolve(cfg.get('reid_weights', 'models/reid_mot.pt'), repo_root())))
    detector_cfg = None if args.no_detector else cfg.get('detector')
    results = []
    for name, folder, seq_cfg in sequences:
        r = run_sequence(name, seq_cfg, cfg, data, out, embedder, detector_cfg, folder=folder, detections=extra,
                         references=args.references or [], peers=args.peers)
        gt, tracks = r.pop('_plot')
        if name.startswith('PETS') and gt is not None:
            plot_trajectories(gt, tracks, out / 'pets_trajectories.png',
                              f'{name}: ours online + SORT FRCNN det (colour = track), ground truth grey')
        if not r['scored']:
            print(f'\n## {name}: no ground truth, not scored; tracks written to {out / name}')
            results.append(r)
            continue
        source = '' if r['world_gt_source'] == 'ground truth' else f', world gt: {r["world_gt_source"]}'
        print(f'\n## {name} (world: distance <= {r["max_distance"]:g} m, gt rows: {r["world_gt"]}{source}; '
              f'iMOTA/iIDF1/iIDs: 2D IoU >= 0.5)')
        print(text_table(r['rows']))
        print(f'\nwhere the rows lose (world, gt rows; oracle.py: "no det" = no detection within '
              f'{r["max_distance"]:g} m of the person in that frame)')
        print(breakdown_table(r['breakdown']))
        if r['tracking_area']:
            print(f'\n{name} in its tracking area {area_label(r["tracking_area"])}')
            print(text_table(r['rows'], 'area'))
        results.append(r)
    if not args.no_wildtrack:
        w = run_wildtrack(cfg, data)
        if w is not None:
            print('\n## Wildtrack (7 cameras, annotated boxes -> ground; distance <= 1 m to the annotated positions)')
            print(text_table(w['rows']))
            results.append(w)
    total = time.perf_counter() - t_start
    tracker_total = sum(r.get('tracker_s') or 0 for s in results for r in s['rows'])
    print(f'\nwhole command {total:.1f} s; inside the tracker {tracker_total:.2f} s '
          f'({100 * tracker_total / total:.1f} %)')
    md = [f'# benchmark_mot results\n\nembedder: {emb_name}; whole command {total:.1f} s, tracker '
          f'{tracker_total:.2f} s ({100 * tracker_total / total:.1f} %)\n']
    for r in results:
        if not r.get('scored', True):
            md.append(f'## {r["sequence"]}\n\nNo ground truth: not scored; tracks in {out / r["sequence"]}.\n')
            continue
        source = r.get('world_gt_source')
        note = '' if source in (None, 'ground truth') else f'World ground truth: {source}.\n\n'
        md.append(f'## {r["sequence"]}\n\n{note}' + markdown_table(r['rows']) + '\n')
        if r.get('breakdown'):
            md.append('Where the rows lose:\n\n' + breakdown_table(r['breakdown'], markdown=True) + '\n')
        if r.get('tracking_area'):
            md.append(f'In its tracking area {area_label(r["tracking_area"])}:\n\n'
                      + markdown_table(r['rows'], 'area') + '\n')
    (out / 'results.md').write_text('\n'.join(md))
    (out / 'results.json').write_text(json.dumps({'results': results, 'seconds': total,
                                                  'tracker_seconds': tracker_total, 'config': cfg}, indent=1))
    print(f'wrote {out / "results.md"}, {out / "results.json"}')
    return 0


def cmd_fit(args) -> int:
    try:
        fit = fit_homography_from_gt(args.gt, ransac_threshold=args.ransac if args.ransac > 0 else None)
    except (OSError, ValueError, CalibrationError) as e:
        print(f'benchmark_mot fit-homography: {e}', file=sys.stderr)
        return 2
    fit.model.save(args.out)
    print(f'{args.gt}: {int(fit.inliers.sum())}/{len(fit.inliers)} inliers, RMS {fit.rms:.4f} m, '
          f'median error {fit.median:.4f} m -> {args.out}')
    return 0


def cmd_tune(args) -> int:
    import torch
    torch.set_num_threads(args.threads)
    from ..detection.embedding import make_embedder
    from .mot_benchmark import RunConfig
    data = Path(args.data) if args.data else default_data_root()
    cfg = load_config(args.config)
    emb_name = args.embedder or cfg.get('embedder', 'cnn')   # the embedder the tuned values will run with
    embedder = make_embedder(emb_name, str(_resolve(cfg.get('reid_weights', 'models/reid_mot.pt'), repo_root())))
    configured = RunConfig(**cfg['run'])
    min_scores, scales = cfg['min_score'], cfg.get('score_scale', {})
    if args.detector:
        from .tune import detector_sweep
        sweep = detector_sweep(data, str(_resolve(cfg['detector']['weights'], repo_root())),
                               [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], configured, embedder, args.cache,
                               int(cfg['detector'].get('input_size', 384)), metric=args.objective,
                               new_track_min_scores=args.new_track_min_scores or (),
                               flip_test=bool(cfg['detector'].get('flip_test', False)))
        best = max(sweep, key=lambda r: r['score'])
        report = {'min_score_ours': best['min_score'], 'sweep_ours': sweep}
        if 'new_track_min_score' in best:
            report['new_track_min_score'] = best['new_track_min_score']
    elif args.ablation:
        from .tune import ablation
        report = {'config': str(args.config), 'rows': ablation(data, embedder, min_scores, scales,
                                                               metric=args.objective,
                                                               synthetic=not args.no_synthetic,
                                                               trials=not args.no_trials)}
    elif args.score_only:
        from .tune import score_config
        report = {'config': str(args.config), 'rows': score_config(
            data, embedder, configured, min_scores, scales, args.decimate, args.objective,
            synthetic=not args.no_synthetic, breakdown=args.breakdown, trials=not args.no_trials)}
    else:
        from .tune import COUPLED_KEYS, tune, write_tracker_yaml
        report = tune(data, embedder, min_scores, scales, metric=args.objective, synthetic=not args.no_synthetic,
                      coupled=() if args.single_keys else COUPLED_KEYS, trials=not args.no_trials)
        if args.write and report['changed']:
            written = write_tracker_yaml(report['changed'])
            print(f'wrote {", ".join(written)} to config/tracker.yaml (train objective '
                  f'{report["train_objective_start"]["score"]:.4f} -> {report["train_objective"]["score"]:.4f}); '
                  f'the C++ defaults of TrackerConfig must follow (test_tracker_config.py checks)', file=sys.stderr)
    report['embedder'] = emb_name
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        Path(args.out).write_text(text + '\n')
    return 0


def cmd_noise(args) -> int:
    from .tune import noise_report
    data = Path(args.data) if args.data else default_data_root()
    cfg = load_config(args.config)
    min_score = float(cfg['min_score']['sort_frcnn']) if args.min_score is None else args.min_score
    report = noise_report(data, min_score)

    def line(name, r):
        runs = r['miss_runs']
        return (f'{name:<44} recall by hidden {" / ".join(f"{v:.2f}" for v in r["recall_by_hidden"])}; '
                f'miss persistence {r["miss_persistence"]:.2f}; error correlation x / foot / log h '
                f'{" / ".join(f"{v:.2f}" for v in r["error_correlation"])}; jitter {r["sigma_x_rel"]:.3f} / '
                f'{r["sigma_foot_rel"]:.3f} / {r["sigma_log_height"]:.3f}; miss runs {runs["count"]}, mean '
                f'{runs["mean_s"]:.2f} s, {100 * runs["over_1s"]:.0f} % over 1 s')
    print(f'SORT\'s train detections at score >= {min_score:g} (synthetic.measure_detection_noise):')
    for name, r in report['real'].items():
        print(line(name, r))
    if report['synthetic'] is not None:
        print(line('synthetic train sequences (re-measured)', report['synthetic']))
        print(line('  the same, frames independent (before)', report['synthetic, independent frames']))
    else:
        print(f'synthetic train sequences: none (no train trajectories under {data / "trajectories"})')
    if args.out:
        Path(args.out).write_text(json.dumps(report, indent=1) + '\n')
    return 0


def cmd_wildtrack(args) -> int:
    data = Path(args.data) if args.data else default_data_root()
    w = run_wildtrack(load_config(args.config), data)
    if w is None:
        return 2
    print(text_table(w['rows']))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='benchmark_mot', description=__doc__.split('\n')[0])
    sub = p.add_subparsers(dest='command')
    default_cfg = str(repo_root() / 'config' / 'benchmark_mot.yaml')
    r = sub.add_parser('run', help='the benchmark tables (default)')
    r.add_argument('--data', help='shared data folder (default $MAP_TRACKING_DATA or ../shared/data)')
    r.add_argument('--out', default='benchmark_results', help='output folder (default ./benchmark_results)')
    r.add_argument('--config', default=default_cfg)
    r.add_argument('--sequences', nargs='+',
                   help="names of the config's sequences (under DATA/mot) or MOTChallenge sequence folders")
    r.add_argument('--ground', help='camera model of the given sequences: a Tsai calibration .xml, a homography '
                                    '.yaml/.json (fit-homography), an OpenCV camera .yaml/.json (type: opencv, K, '
                                    'dist, rvec or R, tvec, unit), or fit_gt (fitted to the ground truth\'s world '
                                    'columns); overrides the config')
    r.add_argument('--detections', nargs='+', metavar='DET', help='MOT-format detection files: rows '
                   '"ours online + <name> det" (with motion-only and the detection ceiling) for each sequence')
    r.add_argument('--detections-min-score', type=float, default=0.0,
                   help='score threshold of the --detections files (default 0: all)')
    r.add_argument('--references', nargs='+', metavar='TRACKS', help="other trackers' MOT outputs, scored "
                   'through the camera model as SORT\'s are (row name: the file stem)')
    r.add_argument('--embedder', choices=APPEARANCE, help='override the config')
    r.add_argument('--no-detector', action='store_true', help='skip the "ours + our detector" rows')
    r.add_argument('--no-wildtrack', action='store_true')
    r.add_argument('--threads', type=int, default=1, help='torch CPU threads (default 1)')
    r.add_argument('--peers', nargs='*', metavar='PEER',
                   help='also the peer trackers (benchmark/peers.py; all, or the given keys) on every detection '
                        'source, rows "peer: <tracker> + <source>"; needs tools/peers/setup.sh (docs/peers.md)')
    f = sub.add_parser('fit-homography', help='image -> ground homography from a MOT15 gt file')
    f.add_argument('--gt', required=True)
    f.add_argument('--out', required=True, help='.yaml or .json')
    f.add_argument('--ransac', type=float, default=0.5, help='RANSAC threshold in m (0: plain least squares)')
    t = sub.add_parser('tune', help='choose parameters on the train sequences')
    t.add_argument('--data')
    t.add_argument('--out')
    t.add_argument('--threads', type=int, default=1)
    t.add_argument('--detector', action='store_true',
                   help="only the min_score of our detector, with the config's tracker parameters")
    t.add_argument('--new-track-min-scores', nargs='+', type=float, metavar='S',
                   help="with --detector: also each min_score with the tracker's new_track_min_score at each S "
                        'above it (the low-score stage fed by the weaker detections)')
    t.add_argument('--config', default=default_cfg)
    t.add_argument('--write', action='store_true',
                   help='put the proposed values into config/tracker.yaml (comments kept)')
    t.add_argument('--single-keys', action='store_true',
                   help='the descent moves one key at a time only; by default the coupled key pairs of '
                        'tune.COUPLED_KEYS also move jointly')
    t.add_argument('--ablation', action='store_true',
                   help="no search: the train objective of config/tracker.yaml's values and with each tracker "
                        "feature switched the other way (tune.FEATURES), and without the camera views")
    t.add_argument('--score-only', action='store_true',
                   help="no search: the train objective of config/tracker.yaml's values (with --decimate)")
    t.add_argument('--decimate', type=int, nargs='+', default=[1],
                   help='--score-only: also at 1/K of the frame rate, for each K (default 1)')
    t.add_argument('--breakdown', action='store_true',
                   help='--score-only: also where the configuration loses on the train sets (the loss breakdown '
                        'of the benchmark tables, summed over the real and over the synthetic sets)')
    t.add_argument('--embedder', choices=APPEARANCE,
                   help="appearance the parameters are tuned with (default: the config's embedder)")
    t.add_argument('--cache', default='/tmp', help='folder for our detector\'s train detections')
    t.add_argument('--no-synthetic', action='store_true',
                   help='leave out the synthetic elevated-camera train sequences (benchmark.synthetic): the '
                        'objective of the tunes before they existed')
    t.add_argument('--no-trials', action='store_true',
                   help='leave out the simulated trials (tune.train_trials) of the objective')
    t.add_argument('--objective', choices=('world', 'iou', 'both'), default='world',
                   help='world: ground-plane MOTA/IDF1 at 1 m against the pseudo world ground truth (default); '
                        'iou: the 2D IoU metrics; both: their mean')
    n = sub.add_parser('noise', help="the detection noise measured on the train detections and re-measured on "
                                     "the synthetic train sequences (TRAIN only)")
    n.add_argument('--data')
    n.add_argument('--config', default=default_cfg)
    n.add_argument('--min-score', type=float, help="SORT-detection threshold (default: the config's)")
    n.add_argument('--out', help='also write the report as json')
    w = sub.add_parser('wildtrack', help='the Wildtrack table only')
    w.add_argument('--data')
    w.add_argument('--config', default=default_cfg)
    from .peers import add_subparser as add_peers_parser
    add_peers_parser(sub, default_cfg)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ('run', 'fit-homography', 'tune', 'noise', 'wildtrack', 'peers', '-h', '--help'):
        argv = ['run'] + argv
    args = build_parser().parse_args(argv)
    try:
        from .peers import cmd_peers
        return {'run': cmd_run, 'fit-homography': cmd_fit, 'tune': cmd_tune, 'noise': cmd_noise,
                'wildtrack': cmd_wildtrack, 'peers': cmd_peers}[
            args.command](args)
    except (OSError, ValueError, CalibrationError) as e:
        print(f'benchmark_mot: {e}', file=sys.stderr)
        return 2


__all__ = ['main', 'build_parser']
