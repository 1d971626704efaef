"""Choosing the benchmark's tracker parameters on TRAIN sequences only (ROS-free).

The held-out sequences (PETS09-S2L1, TUD-Stadtmitte) are never looked at here. The train sequences (TUD-Campus,
KITTI-17, MOT16-09-half; data README) have no camera model, so each gets a level-camera ground homography fitted
from its own ground-truth boxes (``level_camera_homography``: horizon row and camera height from box height vs foot
row, a 1.7 m person, focal = ``focal`` px or the image height), the detections are lifted through it exactly as in
the benchmark (foot point, pixel-noise covariance) and the tracks are scored with the metrics of ``objective``:
``world`` (default) -- CLEAR MOT / IDF1 on the ground plane at 1 m, as the benchmark scores the held-out sequences,
against the ground truth's foot points mapped through the same level-camera model (a pseudo ground truth: the
model's own errors cancel, its amplification of pixel noise far from the camera does not); ``iou`` -- the 2D IoU
metrics (their boxes are the matched detections' boxes); ``both`` -- their mean. The objective is the mean over
sequences of (MOTA + IDF1) / 2. The tracker parameters are chosen on TUD-Campus and KITTI-17 with SORT's Faster
R-CNN detections (at the min_score chosen for them) plus MOT16-09-half with its public DPM detections at score >=
0.3 (DeepSORT's MOTChallenge default, not tuned), plus (``synthetic``, the default) three synthetic elevated-camera
sequences made from the train trajectories (benchmark.synthetic; appearance borrowed from the real train
detections; counted together as one set).
Coordinate descent: each parameter in turn over its candidate values, the others fixed at the best so far,
``passes`` times. Appearance: the given embedder's embeddings of the crops.
"""
import itertools
import time
from dataclasses import replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .mot_benchmark import RunConfig, Sequence as MotSequence, gate_heights, height_cues, prepare_detections, \
    read_mot, run_tracker, score_iou

# name -> (sequence folder under mot/, detection file relative to the data root, focal px or None = image height)
TRAIN_SETS = {
    'sort_frcnn': [('TUD-Campus', 'public_detections/sort_frcnn/TUD-Campus/det/det.txt', None),
                   ('KITTI-17', 'public_detections/sort_frcnn/KITTI-17/det/det.txt', 721.5)],
    'public': [('TUD-Campus', 'mot/TUD-Campus/det/det.txt', None),
               ('KITTI-17', 'mot/KITTI-17/det/det.txt', 721.5)],
}

TRACKER_GRID = {
    'n_init': [1, 2, 3, 4, 5, 6],
    # seconds instead of hits (0: n_init hits); the train sets run at 10-30 fps, PETS09-S2L1 at 7
    'n_init_time': [0.0, 0.1, 0.2, 0.3, 0.5],
    'max_age': [0.5, 1.0, 2.0, 3.0, 5.0],
    'accel_noise_xy': [0.5, 1.0, 1.5, 3.0],
    'max_cosine_distance': [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
    'max_euclidean_distance': [0.75, 1.0, 1.5, 2.0, 2.5, 3.0],
    # appearance in the second stage (tracker.h, step 5; Dec 17): a veto above this cosine distance (2: off),
    # reasoned above the cascade's own thresholds; and a cost of this many metres per unit cosine distance
    'second_stage_max_cosine_distance': [2.0, 0.8, 0.6, 0.4, 0.3],
    'second_stage_appearance_weight': [0.0, 0.5, 1.0, 2.0, 4.0],
    # protocol 13: a second box near a confirmed track this frame updated starts no track (m; 0 = off): about
    # a person's width and its neighbours
    'same_source_duplicate_distance': [0.0, 0.5, 0.75, 1.0, 1.5],
}
RUN_GRID = {
    'interpolate_max_gap': [0.0, 0.5, 1.0, 2.0, 3.0, 4.0],
    'smooth': [False, True],
    # the smoother's own process noise (protocol 15; None: the tracker's accel_noise_xy, m/s^2): from a walker's
    # gentle turns (0.1) to the tracker's grid
    'smooth_accel_noise': [None, 0.1, 0.15, 0.25, 0.5, 1.0],
    'coast_output': [0.0, 0.25, 0.5, 1.0],
    'stitch_max_gap': [0.0, 1.0, 2.0, 4.0, 8.0],
    'stitch_max_distance': [1.0, 1.5, 2.0, 3.0],
    'stitch_max_cosine': [0.2, 0.3, 0.4, 0.6, 2.0],
    # joins of two tracks of one person that coexist briefly (protocol 9): how long they may share (s; 0 = off)
    # and how near they must stay meanwhile (m; the scoring radius and its neighbours)
    'stitch_max_overlap': [0.0, 0.25, 0.5, 1.0, 2.0, 4.0],
    'stitch_overlap_distance': [0.5, 0.75, 1.0, 1.5, 2.0],
    # a lone track inside a stitched track's gap joins it (protocol 10): how near the path across the gap
    # (m, mean; 0 = off) and how far beyond the gap's ends it may reach (s)
    'stitch_absorb_distance': [0.0, 0.5, 1.0, 1.5, 2.0],
    'stitch_absorb_slack': [0.0, 0.25, 0.5, 1.0],
    'backfill_tentative': [False, True],
    # implied person height gate (m; None: off): reasoned ranges around adult heights (about 1.5-1.95 m) with a
    # margin for the box's own error (the train detections' log-height jitter is about 10 %); then what to do
    # with a box too short for a person (its feet hidden: lift it by its head, or drop it)
    'height_range': [None, (1.0, 2.6), (1.2, 2.3), (1.4, 2.1)],
    'short_boxes': ['head', 'drop'],
    # cut a track where its appearance changes (protocol 7): cosine distances around the embedders' own
    # (same person 0.1-0.2, next person 0.3-0.7 on the train crops), and the detections compared on each side
    'cleave_max_cosine': [0.0, 0.2, 0.3, 0.4, 0.5, 0.6],
    'cleave_window': [3, 5, 8],
    # a short track that duplicates a longer one joins it (protocol 12): how near its path (m, mean; 0 = off),
    # how far beyond its life (s), and how alike in appearance (cosine distance: the same person's crops are
    # 0.1-0.2 apart on the train sets, a neighbour's 0.3-0.7)
    'dedup_distance': [0.0, 0.5, 0.75, 1.0, 1.5, 2.0],
    'dedup_slack': [0.0, 0.25, 0.5, 1.0, 2.0],
    'dedup_max_cosine': [0.05, 0.1, 0.15, 0.2, 0.3],
    # an output track fed by fewer detections is dropped (protocol 14; 0 = off): from about confirmation's own
    # count (n_init 4) to a few seconds of a walker at the train sets' 7.5-30 fps
    'min_track_detections': [0, 4, 6, 8, 10, 15, 20],
}

# Protocol 11: pairs of keys where one switches a step off (0 / None) and the other acts only while it is on.
# The descent varies one key at a time, so it cannot turn on a step that pays only with a partner value other
# than the current one (protocol 10's absorption: 1 m alone +0.0027, 1 m with 0.5 s slack +0.005). After each
# pass over the single keys, a joint move tries every pair of the two keys' candidates (same margin).
COUPLED_KEYS = (('stitch_max_gap', 'stitch_max_distance'), ('stitch_max_overlap', 'stitch_overlap_distance'),
                ('stitch_absorb_distance', 'stitch_absorb_slack'), ('cleave_max_cosine', 'cleave_window'),
                ('height_range', 'short_boxes'), ('dedup_distance', 'dedup_slack'),
                ('dedup_distance', 'dedup_max_cosine'))

# The online rows (mot_benchmark.online_config: what a live consumer of the tracker node gets) have no offline
# step; their own tune (``tune_online``) searches the tracker values and coast_output -- the node publishes a
# confirmed track while it coasts, with its time since update, so a consumer chooses how long to keep showing it.
ONLINE_GRID = {**TRACKER_GRID, 'coast_output': [0.0, 0.25, 0.5, 1.0, 2.0]}


EXTRA_TRACKER_SETS = [('MOT16-09-half', 'mot/MOT16-09-half/det/det.txt', None, 0.3)]


def level_camera_homography(gt, focal: float, cx: float, width: int, height: int, person_height: float = 1.7):
    """A ground model for a train sequence without calibration, from its ground-truth boxes: for a level camera
    at height Hc, a person of height H whose feet are at row v has a box height h = (H / Hc) (v - v_horizon).
    A least-squares line h(v) over the boxes that lie inside the image (not truncated) gives v_horizon and
    Hc = H / slope; with the focal length f, the foot pixel (u, v) is on the ground at
    x = (u - cx) Hc / (v - v_h), y = f Hc / (v - v_h) -- a homography (the same kind of model as the
    benchmark's, with foot-point noise through its Jacobian), carrying its projection matrix for implied heights
    (which, by construction, are about ``person_height`` for the ground truth's untruncated boxes)."""
    from .ground_plane import HomographyGround
    b = gt.boxes
    keep = (gt.conf != 0) & (b[:, 1] > 2) & (b[:, 1] + b[:, 3] < height - 2) & (b[:, 0] > 2) \
        & (b[:, 0] + b[:, 2] < width - 2)
    if gt.classes is not None:
        keep &= gt.classes == 1
    v = b[keep, 1] + b[keep, 3]
    h = b[keep, 3]
    for _ in range(3):                           # trimmed least squares (occluded / sitting people)
        slope, icpt = np.polyfit(v, h, 1)
        r = np.abs(h - (slope * v + icpt))
        ok = r <= 2.5 * np.median(r) + 1e-9
        v, h = v[ok], h[ok]
    if slope <= 0:
        raise ValueError('box height does not grow towards the image bottom: not a ground-plane scene')
    v_h = -icpt / slope
    hc = person_height / slope
    # the same camera in 3D (for implied heights): at (0, 0, hc), looking along +y, image rows down = -z
    P = np.array([[focal, 0.0, cx], [0.0, focal, v_h], [0.0, 0.0, 1.0]]) @ np.array(
        [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, hc], [0.0, 1.0, 0.0, 0.0]])
    return HomographyGround(np.array([[hc, 0.0, -cx * hc], [0.0, 0.0, focal * hc], [0.0, 1.0, -v_h]]), P), v_h, hc


def with_ground_truth_world(gt, model):
    """The ground truth with its world columns set to its boxes' foot points through ``model`` (NaN where the
    foot point is not on the ground in front of the camera): the train sequences' pseudo world ground truth."""
    from ..evaluation.mot_io import MotTable
    from .ground_plane import foot_points
    world = model.image_to_ground(foot_points(gt.boxes))
    world[~(world[:, 1] > 0)] = np.nan          # level camera: y is the distance ahead
    return MotTable(gt.frame, gt.ids, gt.boxes, world, gt.conf, gt.classes, gt.layout)


def prepare(data_root, source: str, embedder, min_score: float, extra=(), run: RunConfig = RunConfig(),
            synthetic: bool = False):
    """The train sets of ``source`` (+ ``extra``) as (sequence, ground truth with world columns, prepared
    frames); ``synthetic``: also the synthetic elevated-camera sequences (benchmark.synthetic), with a detection
    noise measured on ``source``'s train detections at ``min_score``."""
    from .mot_benchmark import ground_lift
    sets = []
    pairs = []   # (gt, detections) of source's own sets: what the synthetic detection noise is measured on
    own = [(*s, min_score) for s in TRAIN_SETS[source]]
    for k, (seq_name, det_rel, focal, min_score) in enumerate(own + list(extra)):
        seq = MotSequence.load(f'{data_root}/mot/{seq_name}')
        gt = read_mot(seq.gt_path)
        model, _, _ = level_camera_homography(gt, focal or seq.height, seq.width / 2.0, seq.width, seq.height)
        lift = ground_lift(model, run)
        dets = read_mot(f'{data_root}/{det_rel}')
        if k < len(own):
            pairs.append((gt, dets.select(dets.conf >= min_score), seq.fps))   # fps: the temporal noise fields
        frames = prepare_detections(seq, dets, lift, min_score, embedder, cues=height_cues(model, run))
        sets.append((seq, with_ground_truth_world(gt, model), frames))
    if synthetic:
        from .synthetic import DetectionNoise, appearance_bank, measure_detection_noise, synthetic_train_sets, \
            with_appearance
        noise = DetectionNoise(**measure_detection_noise(pairs))
        bank = appearance_bank(sets) if embedder is not None else None
        for k, (seq, gt, dets, model) in enumerate(synthetic_train_sets(data_root, noise)):
            frames = prepare_detections(seq, dets, ground_lift(model, run), 0.0, None, cues=height_cues(model, run))
            if bank is not None and bank[0]:
                frames = with_appearance(frames, dets, *bank, seed=k)
            sets.append((seq, gt, frames))
    return sets


def noise_report(data_root, min_score: float, extra=EXTRA_TRACKER_SETS, seed: int = 0) -> Dict[str, object]:
    """The synthetic sets' detection noise, reproducible (``benchmark_mot noise``): synthetic.DetectionNoise's
    fields measured on SORT's train detections at ``min_score`` (each sequence and pooled, as tune.prepare
    measures them), the same fields re-measured on the synthetic train sequences made with the pooled noise
    (and with its temporal fields zeroed: the model before protocol 8), and the runs of misses
    (synthetic.miss_runs) of each, with ``extra`` (MOT16-09-half's own detections) as one more real reference."""
    from .synthetic import DetectionNoise, measure_detection_noise, miss_runs, synthetic_train_sets
    fields = ('recall_by_hidden', 'fp_per_frame', 'near_fp_per_person', 'fp_mean_length', 'sigma_x_rel',
              'sigma_foot_rel', 'sigma_log_height', 'miss_persistence', 'error_correlation')

    def summary(m, runs):
        out = {k: m[k] for k in fields}
        out['miss_runs'] = {'count': int(len(runs)), 'mean_s': float(runs.mean()) if len(runs) else 0.0,
                            'over_1s': float((runs > 1.0).mean()) if len(runs) else 0.0}
        return out
    def pair(seq_name, det_rel, threshold):      # (ground truth, detections >= threshold, fps)
        seq = MotSequence.load(f'{data_root}/mot/{seq_name}')
        dets = read_mot(f'{data_root}/{det_rel}')
        return read_mot(seq.gt_path), dets.select(dets.conf >= threshold), seq.fps

    report: Dict[str, object] = {'min_score': min_score, 'real': {}}
    pairs = [pair(seq_name, det_rel, min_score) for seq_name, det_rel, _ in TRAIN_SETS['sort_frcnn']]
    for (seq_name, _, _), p in zip(TRAIN_SETS['sort_frcnn'], pairs):
        report['real'][seq_name] = summary(measure_detection_noise([p]), miss_runs(*p))
    report['real']['pooled'] = summary(measure_detection_noise(pairs),
                                       np.concatenate([miss_runs(*p) for p in pairs]))
    for seq_name, det_rel, _, ms in extra:
        p = pair(seq_name, det_rel, ms)
        report['real'][f'{seq_name} (its own detections >= {ms:g})'] = summary(measure_detection_noise([p]),
                                                                             miss_runs(*p))
    noise = DetectionNoise(**measure_detection_noise(pairs))
    independent = replace(noise, miss_persistence=0.0, error_correlation=(0.0, 0.0, 0.0))   # before protocol 8
    for key, nz in (('synthetic', noise), ('synthetic, independent frames', independent)):
        syn = [(gt, dets, seq.fps) for seq, gt, dets, _ in synthetic_train_sets(data_root, nz, seed=seed)]
        report[key] = summary(measure_detection_noise(syn), np.concatenate([miss_runs(*p) for p in syn])) \
            if syn else None
    return report


OBJECTIVES = ('world', 'iou', 'both')


def score_world_train(gt, hyp, max_distance: float = 1.0):
    """World metrics on a train sequence: devkit ground-truth rows (conf != 0, pedestrians), and -- as the 2D
    devkit does -- hypotheses on a distractor (MOT16 static person, reflection, ...) are dropped first, by IoU
    of the boxes, so that the world and the IoU objective see the same tracks."""
    from ..evaluation.evaluator import Evaluator, EvaluatorConfig
    from ..evaluation.mot_io import PEDESTRIAN, _frames, distractor_matches
    ev = Evaluator(EvaluatorConfig(matching='distance', max_distance=max_distance))
    gf, hf = _frames(gt), _frames(hyp)
    empty = slice(0, 0)
    for frame in sorted(set(gf) | set(hf)):
        g = gt.select(np.arange(len(gt))[gf.get(frame, empty)])
        h = hyp.select(np.arange(len(hyp))[hf.get(frame, empty)])
        if g.classes is not None:
            h = h.select(~distractor_matches(g.boxes, g.classes, h.boxes))
            g = g.select((g.conf != 0) & (g.classes == PEDESTRIAN))
        else:
            g = g.select(g.conf != 0)
        g = g.select(np.isfinite(g.world).all(axis=1))
        h = h.select(np.isfinite(h.world).all(axis=1))
        ev.update(frame, g.ids.tolist(), g.world, h.ids.tolist(), h.world)
    return ev.result()


def objective(sets, config: RunConfig, metric: str = 'world') -> Dict[str, float]:
    """Mean over the sets of MOTA and IDF1 and score = (MOTA + IDF1) / 2 under ``metric`` (OBJECTIVES). The
    synthetic sets, if any, count together as one set (their mean; benchmark.synthetic says why); then
    score_real and score_synthetic are reported too."""
    if metric not in OBJECTIVES:
        raise ValueError(f'objective: got {metric!r}, allowed: {", ".join(OBJECTIVES)}')
    motas, idf1s = [], []
    for seq, gt, frames in sets:
        hyp = run_tracker(gate_heights(frames, config.height_range, config.short_boxes), seq.fps, config).table
        parts = []
        if metric in ('iou', 'both'):
            parts.append(score_iou(gt, hyp).summary())
        if metric in ('world', 'both'):
            parts.append(score_world_train(gt, hyp).summary())
        motas.append(np.mean([p['MOTA'] for p in parts]))
        idf1s.append(np.mean([p['IDF1'] for p in parts]))
    synthetic = np.array([seq.synthetic for seq, _, _ in sets], bool)
    weights = np.where(synthetic, 1.0 / max(int(synthetic.sum()), 1), 1.0)
    mota, idf1 = np.average(motas, weights=weights), np.average(idf1s, weights=weights)
    out = {'MOTA': float(mota), 'IDF1': float(idf1), 'score': float(mota + idf1) / 2}
    if synthetic.any():
        motas, idf1s = np.asarray(motas), np.asarray(idf1s)
        for name, k in (('real', ~synthetic), ('synthetic', synthetic)):
            out[f'score_{name}'] = float(motas[k].mean() + idf1s[k].mean()) / 2 if k.any() else float('nan')
    return out


def min_score_sweep(data_root, source: str, values: Sequence[float], base: RunConfig, embedder,
                    metric: str = 'world') -> List[dict]:
    """The objective for each detection score threshold (detections prepared once at the lowest)."""
    out = []
    low = prepare(data_root, source, embedder, min(values))
    for v in values:
        sets = [(seq, gt, [_above(f, v) for f in frames]) for seq, gt, frames in low]
        out.append({'min_score': v, **objective(sets, base, metric)})
    return out


def detector_sweep(data_root, weights: str, values: Sequence[float], base: RunConfig, embedder, cache_dir,
                   input_size: int = 384, log=print, metric: str = 'world') -> List[dict]:
    """min_score of OUR detector on the train sequences (the detector runs once per sequence, cached in
    cache_dir as MOT det files)."""
    from pathlib import Path
    from .mot_benchmark import detect_sequence, write_det
    sets = []
    for seq_name, _, focal in TRAIN_SETS['sort_frcnn']:
        seq = MotSequence.load(f'{data_root}/mot/{seq_name}')
        path = Path(cache_dir) / f'{seq_name}_ours.txt'
        table, spent = detect_sequence(seq, weights, input_size, min(values))
        write_det(table, path)
        log(f'our detector on {seq_name}: {spent:.1f} s -> {path}')
        from .mot_benchmark import ground_lift
        gt = read_mot(seq.gt_path)
        model, _, _ = level_camera_homography(gt, focal or seq.height, seq.width / 2.0, seq.width, seq.height)
        frames = prepare_detections(seq, table, ground_lift(model, base), min(values), embedder,
                                    cues=height_cues(model, base))
        sets.append((seq, with_ground_truth_world(gt, model), frames))
    out = []
    for v in values:
        out.append({'min_score': v, **objective([(a, b, [_above(f, v) for f in c]) for a, b, c in sets], base,
                                                metric)})
        log(f'ours min_score {v:g}: MOTA {out[-1]["MOTA"]:.3f} IDF1 {out[-1]["IDF1"]:.3f}')
    return out


def decimated(sets, step: int):
    """The prepared train sets at 1/``step`` of their frame rate: every ``step``-th frame and the ground truth
    of the kept frames only (stamps stay frame / fps) -- a detector that runs slower than the camera, as the
    robot's CNN does (a few Hz per camera), or a low-frame-rate sequence such as PETS09-S2L1 (7 fps)."""
    if int(step) != step or step < 1:
        raise ValueError(f'decimated: step must be an integer >= 1, got {step!r}')
    out = []
    for seq, gt, frames in sets:
        kept = frames[::int(step)]
        out.append((seq, gt.select(np.isin(gt.frame, [fd.frame for fd in kept])), kept))
    return out


def train_breakdown(sets, config: RunConfig) -> Dict[str, Dict[str, int]]:
    """oracle.loss_breakdown and oracle.identity_breakdown of one configuration on the train sets (world, 1 m),
    summed over the real and over the synthetic sets: where the train objective loses, for a diagnosis on train
    only. Its ground truth is the objective's (the devkit's rows: conf != 0, pedestrians -- not MOT16's vehicles,
    static people and distractors); unlike score_world_train it keeps hypotheses on distractors, as false
    positives."""
    from .oracle import identity_breakdown, loss_breakdown
    out: Dict[str, Dict[str, int]] = {}
    for seq, gt, frames in sets:
        gated = gate_heights(frames, config.height_range, config.short_boxes)
        res = run_tracker(gated, seq.fps, config, record=True)
        total = out.setdefault('synthetic' if seq.synthetic else 'real', {})
        counts = {**loss_breakdown(gt, gated, res.table, res.record, world_gt='devkit'),
                  **identity_breakdown(gt, gated, res.table, res.record, world_gt='devkit')}
        for k, v in counts.items():
            total[k] = total.get(k, 0) + int(v)
    return out


def score_config(data_root, embedder, config: RunConfig, min_score: float, steps: Sequence[int] = (1,),
                 metric: str = 'world', log=print, synthetic: bool = True,
                 breakdown: bool = False) -> List[Dict[str, object]]:
    """The train objective of one configuration (no search) on the tune's sets at each frame-rate step;
    ``breakdown``: also its train_breakdown at each step."""
    sets = prepare(data_root, 'sort_frcnn', embedder, min_score, EXTRA_TRACKER_SETS, synthetic=synthetic)
    rows = []
    for step in steps:
        d = decimated(sets, step)
        r = {'step': int(step), 'fps': [round(_rate(seq.fps, kept), 2) for seq, _, kept in d],
             **objective(d, config, metric),
             'motion_only': objective(d, replace(config, appearance=False), metric)['score']}
        if breakdown:
            r['breakdown'] = train_breakdown(d, config)
            for part, counts in r['breakdown'].items():
                log(f'  where it loses, {part} sets: ' + ', '.join(f'{k} {v}' for k, v in counts.items()))
        split = f', real {r["score_real"]:.3f}, synthetic {r["score_synthetic"]:.3f}' if 'score_real' in r else ''
        log(f'every {step}. frame ({", ".join(f"{f:g}" for f in r["fps"])} fps): MOTA {r["MOTA"]:.3f} '
            f'IDF1 {r["IDF1"]:.3f} score {r["score"]:.3f}{split} (motion only {r["motion_only"]:.3f})')
        rows.append(r)
    return rows


def _rate(fps: float, frames) -> float:
    """Frames per second of a prepared frame list (a sequence may keep only every n-th frame number)."""
    steps = np.diff([fd.frame for fd in frames])
    return fps / float(np.median(steps)) if len(steps) else fps


def _run_keys(c: RunConfig) -> Dict[str, object]:
    return {k: getattr(c, k) for k in RUN_GRID}


def _above(fd, v):
    return fd.select(fd.scores >= v)


def _with(config: RunConfig, key: str, value) -> RunConfig:
    """``config`` with one searched key set: a key of TRACKER_GRID goes to the tracker, any other to the
    RunConfig."""
    if key in TRACKER_GRID:
        return replace(config, tracker={**config.tracker, key: value})
    return replace(config, **{key: value})


def coordinate_descent(sets, base: RunConfig, passes: int = 2, margin: float = 0.003, log=print,
                       metric: str = 'world', grid: Optional[Dict[str, list]] = None,
                       coupled: Sequence[Tuple[str, str]] = ()) -> RunConfig:
    """A candidate replaces the best so far only when it raises the objective by more than ``margin``: on a few
    short train sequences, smaller gains are noise, and the defaults are kept unless the data says otherwise.
    ``grid``: the keys searched and their candidates (default: TRACKER_GRID and RUN_GRID). ``coupled``: pairs
    of keys (COUPLED_KEYS) that, after each pass over the single keys, also move together over every pair of
    their candidates; a pair with a key outside the grid is skipped."""
    best = base
    best_score = objective(sets, best, metric)['score']
    grid = {**TRACKER_GRID, **RUN_GRID} if grid is None else grid
    moves = [((key,), (v,)) for key, values in grid.items() for v in values]
    moves += [((a, b), (va, vb)) for a, b in coupled if a in grid and b in grid
              for va, vb in itertools.product(grid[a], grid[b])]
    for _ in range(passes):
        for keys, values in moves:
            cand = best
            for key, v in zip(keys, values):
                cand = _with(cand, key, v)
            if cand == best:          # the current values: scoring them again cannot move
                continue
            r = objective(sets, cand, metric)
            if r['score'] > best_score + margin:
                best, best_score = cand, r['score']
                log(f'  {" & ".join(f"{k} = {v}" for k, v in zip(keys, values))}: MOTA {r["MOTA"]:.3f} '
                    f'IDF1 {r["IDF1"]:.3f} -> best')
    return best


def tune(data_root, embedder, log=print, start: Optional[RunConfig] = None, metric: str = 'world',
         synthetic: bool = True, coupled: Sequence[Tuple[str, str]] = COUPLED_KEYS,
         from_defaults: bool = True) -> Dict[str, object]:
    """``start``: a second starting point of the coordinate descent (e.g. a config file's values); the descent
    runs from the defaults and from it, and the better end point on the train objective is kept (coordinate
    descent is path dependent). ``from_defaults`` False: from ``start`` only (half the time; two processes can
    run the two starts side by side). ``synthetic``: the descent also scores the synthetic elevated-camera
    sequences (counted as one set; the score thresholds are swept on the real sets only: synthetic scores mean
    nothing). ``coupled``: the key pairs that also move jointly (COUPLED_KEYS; () = single keys only, the
    descent of protocols 1-10)."""
    if not from_defaults and start is None:
        raise ValueError('tune: from_defaults=False needs a start')
    t0 = time.perf_counter()
    report: Dict[str, object] = {}
    base = RunConfig(appearance=True, backfill_tentative=True)
    for source, values in (('sort_frcnn', [0.0, 0.3, 0.5, 0.7, 0.9]), ('public', [0.0, 10.0, 20.0, 30.0, 50.0])):
        sweep = min_score_sweep(data_root, source, values, base, embedder, metric)
        for r in sweep:
            log(f'{source} min_score {r["min_score"]:g}: MOTA {r["MOTA"]:.3f} IDF1 {r["IDF1"]:.3f}')
        report[f'min_score_{source}'] = max(sweep, key=lambda r: r['score'])['min_score']
        report[f'sweep_{source}'] = sweep
    sets = prepare(data_root, 'sort_frcnn', embedder, float(report['min_score_sort_frcnn']), EXTRA_TRACKER_SETS,
                   synthetic=synthetic)
    report['sets'] = [seq.name for seq, _, _ in sets]
    log(f'coordinate descent on sort_frcnn detections (min_score {report["min_score_sort_frcnn"]}):')
    report['objective'] = metric
    report['coupled'] = [list(pair) for pair in coupled]
    best = None
    if from_defaults:
        best = coordinate_descent(sets, base, log=log, metric=metric, coupled=coupled)
        report['descent_from_defaults'] = {'tracker': dict(best.tracker), **_run_keys(best),
                                           **objective(sets, best, metric)}
    if start is not None:
        start = replace(start, appearance=True)
        log(f'coordinate descent from the given start {start.tracker} {_run_keys(start)}:')
        other = coordinate_descent(sets, start, log=log, metric=metric, coupled=coupled)
        report['descent_from_start'] = {'start': {'tracker': dict(start.tracker), **_run_keys(start)},
                                        'tracker': dict(other.tracker), **_run_keys(other),
                                        **objective(sets, other, metric)}
        if best is None or objective(sets, other, metric)['score'] > objective(sets, best, metric)['score']:
            best = other
    report['tracker'] = dict(best.tracker)
    report.update(_run_keys(best))
    report['train_objective'] = objective(sets, best, metric)
    report['train_objective_motion_only'] = objective(sets, replace(best, appearance=False), metric)
    report['train_objective_other_metrics'] = {m: objective(sets, best, m) for m in OBJECTIVES if m != metric}
    report['seconds'] = time.perf_counter() - t0
    return report


def tune_online(data_root, embedder, min_score: float, start: Optional[RunConfig] = None, log=print,
                metric: str = 'world', synthetic: bool = True) -> Dict[str, object]:
    """The online rows' own tune: the same train sets (SORT's detections at ``min_score``, the config's) and
    objective, every candidate run as ``online_config`` runs it (no backfill, stitching, smoothing or
    interpolation), searching ONLINE_GRID only, from the defaults and from ``start`` (its online part); the
    better end point is kept."""
    from .mot_benchmark import online_config
    t0 = time.perf_counter()
    sets = prepare(data_root, 'sort_frcnn', embedder, float(min_score), EXTRA_TRACKER_SETS, synthetic=synthetic)
    report: Dict[str, object] = {'sets': [seq.name for seq, _, _ in sets], 'objective': metric,
                                 'min_score_sort_frcnn': float(min_score)}
    ends = []
    starts = [('defaults', online_config(RunConfig(appearance=True)))]
    if start is not None:
        starts.append(('start', online_config(replace(start, appearance=True))))
    for name, s in starts:
        log(f'online coordinate descent from the {name} {s.tracker} coast_output {s.coast_output}:')
        end = coordinate_descent(sets, s, log=log, metric=metric, grid=ONLINE_GRID)
        r = objective(sets, end, metric)
        report[f'descent_from_{name}'] = {'start': {'tracker': dict(s.tracker), 'coast_output': s.coast_output},
                                          'tracker': dict(end.tracker), 'coast_output': end.coast_output, **r}
        ends.append((r, end))
    best_r, best = max(ends, key=lambda e: e[0]['score'])       # the first (defaults) on a tie
    report['tracker'] = dict(best.tracker)
    report['coast_output'] = best.coast_output
    report['train_objective'] = best_r
    report['train_objective_motion_only'] = objective(sets, replace(best, appearance=False), metric)
    report['seconds'] = time.perf_counter() - t0
    return report
