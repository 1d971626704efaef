"""``benchmark_mot``: the real-data benchmark (no ROS master needed).

    benchmark_mot [run] [--data DIR] [--out DIR] [--config config/benchmark_mot.yaml]
                  [--sequences PETS09-S2L1 TUD-Stadtmitte] [--no-detector] [--no-wildtrack]
    benchmark_mot fit-homography --gt SEQ/gt/gt.txt --out H.yaml [--ransac 0.5]
    benchmark_mot tune [--data DIR] [--out tune.json] [--from-config] [--objective world|iou|both]
                  # choose the parameters on the TRAIN sequences
    benchmark_mot wildtrack [--data DIR] [--out DIR]

``run`` prints one table per sequence (world metrics at 1 m, plus the 2D IoU MOTA / IDF1 / IDs) with the rows
ours + public det, ours + SORT's Faster R-CNN det, ours + our detector, ours motion-only, ours online (no
backfill, stitching, smoothing or interpolation: what a live node publishes), the detection ceiling of each
detection source (oracle.py: a perfect tracker on the same detections, without and with ideal gap filling),
SORT and DeepSORT (where its output exists); then a loss breakdown of each row (misses without a detection,
inside a track gap, from unconfirmed tracks, other; false positives away from / near a person; IDs); the
Wildtrack table (global tracker vs per-camera trackers merged afterwards); and writes ``results.md``,
``results.json``, the MOT files of every row, the homography it fitted and ``pets_trajectories.png`` to the
output folder.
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
from .ground_plane import CalibrationError, camera_from_homography, fit_homography_from_gt, load_ground_model

APPEARANCE = tuple(e for e in EMBEDDERS if e != 'none')   # --embedder: motion only has its own rows

COLUMNS = ('MOTA', 'IDF1', 'MOTP', 'IDs', 'FM', 'FP', 'FN', 'MT', 'PT', 'ML', 'Rcll', 'Prcn', 'HOTA')
IOU_COLUMNS = ('MOTA', 'IDF1', 'IDs')
_COUNTS = ('IDs', 'FM', 'FP', 'FN', 'MT', 'PT', 'ML', 'GT')


def load_config(path) -> dict:
    import yaml
    with open(path) as f:
        cfg = yaml.safe_load(f) or {}
    for key in ('run', 'tracker', 'min_score', 'sequences'):
        if key not in cfg:
            raise ValueError(f'{path}: missing key {key!r}')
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


def markdown_table(rows: List[dict]) -> str:
    head = ['row', *COLUMNS, 'IoU MOTA', 'IoU IDF1', 'IoU IDs', 'tracker s']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for r in rows:
        cells = [r['name'], *(_fmt(k, r['world'].get(k)) for k in COLUMNS),
                 *(_fmt(k, r['iou'].get(k)) for k in IOU_COLUMNS),
                 '-' if r.get('tracker_s') is None else f"{r['tracker_s']:.2f}"]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def text_table(rows: List[dict]) -> str:
    head = ['row', *COLUMNS, 'iMOTA', 'iIDF1', 'iIDs', 'trk s']
    table = [head] + [[r['name'], *(_fmt(k, r['world'].get(k)) for k in COLUMNS),
                       *(_fmt(k, r['iou'].get(k)) for k in IOU_COLUMNS),
                       '-' if r.get('tracker_s') is None else f"{r['tracker_s']:.2f}"] for r in rows]
    w = [max(len(t[i]) for t in table) for i in range(len(head))]
    return '\n'.join(' '.join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(t)) for t in table)


def _summary(result) -> dict:
    return {k: (float(v) if isinstance(v, (float, np.floating)) else int(v)) for k, v in result.summary().items()}


def online_run_config(run_base, cfg: dict):
    """The "ours online" rows' RunConfig: ``online_config`` of the offline values; with an ``online`` section in
    the config (``tune --online``), its ``tracker`` values -- the whole tracker configuration of these rows (a key
    it lacks takes config/tracker.yaml's default, not the offline value) -- and its ``coast_output``."""
    from . import mot_benchmark as mb
    online = mb.online_config(run_base)
    section = cfg.get('online')
    if not section:
        return online
    unknown = set(section) - {'tracker', 'coast_output'}
    if unknown:
        raise ValueError(f'online: unknown key(s) {", ".join(sorted(unknown))} (allowed: tracker, coast_output)')
    return replace(online, tracker=dict(section.get('tracker') or {}),
                   coast_output=float(section.get('coast_output', online.coast_output)))


def run_sequence(name: str, seq_cfg: dict, cfg: dict, data: Path, out: Path, embedder, detector_cfg: Optional[dict],
                 log=print) -> dict:
    from . import mot_benchmark as mb
    seq = mb.Sequence.load(data / 'mot' / name)
    gt = mb.read_mot(seq.gt_path)
    ground_spec = seq_cfg['ground']
    if ground_spec == 'fit_gt':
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
    run_base = mb.RunConfig(**cfg['run'], tracker=dict(cfg['tracker']))
    world_gt = cfg.get('world_gt', 'all')
    max_d = float(cfg.get('max_distance', 1.0))
    lift = mb.ground_lift(model, run_base)
    rows = []
    timings = {}

    breakdown = []

    def add(row_name, hyp, tracker_s=None, file=None):
        rows.append({'name': row_name, 'world': _summary(mb.score_world(gt, hyp, max_d, world_gt)),
                     'iou': _summary(mb.score_iou(gt, hyp)), 'tracker_s': tracker_s,
                     'file': None if file is None else str(file)})

    sources = {'public det': seq.det_path,
               'SORT FRCNN det': data / 'public_detections' / 'sort_frcnn' / name / 'det' / 'det.txt'}
    source_key = {'public det': 'public', 'SORT FRCNN det': 'sort_frcnn', 'our detector': 'ours'}
    if detector_cfg is not None:
        cache = out / 'detections' / f'{name}_ours.txt'
        t0 = time.perf_counter()
        table, spent = mb.detect_sequence(seq, str(_resolve(detector_cfg['weights'], repo_root())),
                                          int(detector_cfg.get('input_size', 384)),
                                          float(detector_cfg.get('score_threshold', 0.05)),
                                          detector_cfg.get('model', 'mobilenetv2'))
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
        min_score = float(cfg['min_score'][source_key[label]])
        t0 = time.perf_counter()
        frames = mb.gate_heights(mb.prepare_detections(seq, dets, lift, min_score, embedder,
                                                       cues=mb.height_cues(model, run_base)),
                                 run_base.height_range, run_base.short_boxes)
        timings[f'prepare {label} s'] = time.perf_counter() - t0
        variants = [('ours + ' + label, run_base)]
        if label in ('public det', 'SORT FRCNN det'):
            variants.append((f'ours motion-only + {label}', replace(run_base, appearance=False)))
        online = online_run_config(run_base, cfg)
        if online != run_base:
            variants.append((f'ours online + {label}', online))
        for row_name, rc in variants:
            res = mb.run_tracker(frames, seq.fps, rc, record=True)
            f = out / name / (row_name.replace(' ', '_').replace('+', 'with') + '.txt')
            mb.write_mot(res.table, f)
            add(row_name, res.table, res.tracker_seconds, f)
            breakdown.append({'name': row_name, **oracle.loss_breakdown(gt, frames, res.table, res.record, max_d,
                                                                        world_gt)})
            if row_name == 'ours + SORT FRCNN det':
                tracks_for_plot = res.table
        # The ceiling of these detections (oracle.py): a perfect tracker, without and with ideal gap filling.
        for row_name, interp in ((f'detection ceiling, {label}', False),
                                 (f'detection ceiling + ideal gap filling, {label}', True)):
            table = oracle.oracle_tracks(gt, frames, max_d, world_gt, interpolate=interp)
            add(row_name, table)
            breakdown.append({'name': row_name, **oracle.loss_breakdown(
                gt, frames, table, _oracle_record(oracle.oracle_assignment(gt, frames, max_d, world_gt)), max_d,
                world_gt)})
    for ref_name, folder in (('SORT', 'sort'), ('DeepSORT', 'deepsort')):
        path = data / 'reference' / folder / f'{name}.txt'
        if path.is_file():
            add(ref_name, mb.reference_world(mb.read_mot(path), model), None, path)
    return {'sequence': name, 'ground': str(ground_spec), 'fps': seq.fps, 'frames': seq.length, 'rows': rows,
            'timings': timings, 'world_gt': world_gt, 'max_distance': max_d, 'breakdown': breakdown,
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
    if not (data / 'mot').is_dir():
        print(f'benchmark_mot: no data at {data} (give --data or set MAP_TRACKING_DATA)', file=sys.stderr)
        return 2
    cfg = load_config(args.config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import torch
    torch.set_num_threads(args.threads)
    from ..detection.embedding import make_embedder
    emb_name = args.embedder or cfg.get('embedder', 'cnn')
    embedder = make_embedder(emb_name, str(_resolve(cfg.get('reid_weights', 'models/reid_mot.pt'), repo_root())))
    detector_cfg = None if args.no_detector else cfg.get('detector')
    names = args.sequences or list(cfg['sequences'])
    results = []
    for name in names:
        if name not in cfg['sequences']:
            print(f'benchmark_mot: sequence {name!r} not in {args.config} (have: {", ".join(cfg["sequences"])})',
                  file=sys.stderr)
            return 2
        r = run_sequence(name, cfg['sequences'][name], cfg, data, out, embedder, detector_cfg)
        gt, tracks = r.pop('_plot')
        if name.startswith('PETS'):
            plot_trajectories(gt, tracks, out / 'pets_trajectories.png',
                              f'{name}: ours + SORT FRCNN det (colour = track), ground truth grey')
        print(f'\n## {name} (world: distance <= {r["max_distance"]:g} m, gt rows: {r["world_gt"]}; '
              f'iMOTA/iIDF1/iIDs: 2D IoU >= 0.5)')
        print(text_table(r['rows']))
        print(f'\nwhere the rows lose (world, gt rows; oracle.py: "no det" = no detection within '
              f'{r["max_distance"]:g} m of the person in that frame)')
        print(breakdown_table(r['breakdown']))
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
        md.append(f'## {r["sequence"]}\n\n' + markdown_table(r['rows']) + '\n')
        if r.get('breakdown'):
            md.append('Where the rows lose:\n\n' + breakdown_table(r['breakdown'], markdown=True) + '\n')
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
    from .tune import tune
    data = Path(args.data) if args.data else default_data_root()
    cfg = load_config(args.config)
    emb_name = args.embedder or cfg.get('embedder', 'cnn')   # the embedder the tuned values will run with
    embedder = make_embedder(emb_name, str(_resolve(cfg.get('reid_weights', 'models/reid_mot.pt'), repo_root())))
    from .mot_benchmark import RunConfig
    configured = RunConfig(**cfg['run'], tracker=dict(cfg['tracker']))   # the config file's run/tracker values
    if args.detector:
        from .tune import detector_sweep
        sweep = detector_sweep(data, str(_resolve(cfg['detector']['weights'], repo_root())),
                               [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], configured, embedder, args.cache,
                               int(cfg['detector'].get('input_size', 384)), metric=args.objective)
        best = max(sweep, key=lambda r: r['score'])
        report = {'min_score_ours': best['min_score'], 'sweep_ours': sweep}
    elif args.online:
        from .tune import tune_online
        start = online_run_config(configured, cfg) if args.from_config else None
        report = tune_online(data, embedder, float(cfg['min_score']['sort_frcnn']), start=start,
                             metric=args.objective, synthetic=not args.no_synthetic)
    elif args.score_only:
        from .tune import score_config
        report = {'config': str(args.config), 'rows': score_config(
            data, embedder, configured, float(cfg['min_score']['sort_frcnn']), args.decimate, args.objective,
            synthetic=not args.no_synthetic)}
    else:
        report = tune(data, embedder, start=configured if args.from_config else None, metric=args.objective,
                      synthetic=not args.no_synthetic)
    report['embedder'] = emb_name
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        Path(args.out).write_text(text + '\n')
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
    r.add_argument('--sequences', nargs='+')
    r.add_argument('--embedder', choices=APPEARANCE, help='override the config')
    r.add_argument('--no-detector', action='store_true', help='skip the "ours + our detector" rows')
    r.add_argument('--no-wildtrack', action='store_true')
    r.add_argument('--threads', type=int, default=1, help='torch CPU threads (default 1)')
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
    t.add_argument('--config', default=default_cfg)
    t.add_argument('--from-config', action='store_true',
                   help="also start the coordinate descent at --config's run/tracker values; keep the better")
    t.add_argument('--online', action='store_true',
                   help="the online rows' tracker values and coast_output (no offline step), at the config's "
                        "SORT-detection threshold; with --from-config also from the config's online values")
    t.add_argument('--score-only', action='store_true',
                   help="no search: the train objective of --config's values (with --decimate)")
    t.add_argument('--decimate', type=int, nargs='+', default=[1],
                   help='--score-only: also at 1/K of the frame rate, for each K (default 1)')
    t.add_argument('--embedder', choices=APPEARANCE,
                   help="appearance the parameters are tuned with (default: the config's embedder)")
    t.add_argument('--cache', default='/tmp', help='folder for our detector\'s train detections')
    t.add_argument('--no-synthetic', action='store_true',
                   help='leave out the synthetic elevated-camera train sequences (benchmark.synthetic): the '
                        'objective of the tunes before they existed')
    t.add_argument('--objective', choices=('world', 'iou', 'both'), default='world',
                   help='world: ground-plane MOTA/IDF1 at 1 m against the pseudo world ground truth (default); '
                        'iou: the 2D IoU metrics; both: their mean')
    w = sub.add_parser('wildtrack', help='the Wildtrack table only')
    w.add_argument('--data')
    w.add_argument('--config', default=default_cfg)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ('run', 'fit-homography', 'tune', 'wildtrack', '-h', '--help'):
        argv = ['run'] + argv
    args = build_parser().parse_args(argv)
    try:
        return {'run': cmd_run, 'fit-homography': cmd_fit, 'tune': cmd_tune, 'wildtrack': cmd_wildtrack}[
            args.command](args)
    except (OSError, ValueError, CalibrationError) as e:
        print(f'benchmark_mot: {e}', file=sys.stderr)
        return 2


__all__ = ['main', 'build_parser']
