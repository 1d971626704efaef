"""Choosing the tracker's values (config/tracker.yaml) on TRAIN sequences only (ROS-free).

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
Every candidate runs as the tracker node runs (mot_benchmark.run_tracker: the output rule, nothing after the
fact). Coordinate descent from config/tracker.yaml's values: each parameter in turn over its candidate values, the
others fixed at the best so far, ``passes`` times; ``tune --write`` puts the result into config/tracker.yaml.
Appearance: the given embedder's embeddings of the crops.
"""
import itertools
import time
from dataclasses import replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..geometry.cameras import camera_view
from .mot_benchmark import RunConfig, Sequence as MotSequence, benchmark_tracker_config, gate_heights, height_cues, prepare_detections, \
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
    # appearance in the second stage (tracker.h, step 5): a veto above this cosine distance (2: off), reasoned
    # above the cascade's own thresholds; and a cost of this many metres per unit cosine distance
    'second_stage_max_cosine_distance': [2.0, 0.8, 0.6, 0.4, 0.3],
    'second_stage_appearance_weight': [0.0, 0.5, 1.0, 2.0, 4.0],
    # a second box near a confirmed track this frame updated starts no track (m; 0 = off): about a person's
    # width and its neighbours
    'same_source_duplicate_distance': [0.0, 0.5, 0.75, 1.0, 1.5],
    # ... and how alike the second box must look (cosine; a part of a person looks less like the whole)
    'same_source_duplicate_max_cosine_distance': [0.1, 0.2, 0.3, 0.4],
    # the output rule: how long a confirmed track that is not seen is still published as here (s): from
    # nothing to a few frames at 7-30 fps
    'coast_after': [0.0, 0.1, 0.2, 0.3, 0.5, 1.0],
    # ByteTrack: below this score (0..1) a detection only continues confirmed tracks
    'new_track_min_score': [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7],
    # OC-SORT: re-filter along the gap after at least this long without an update (s; 0 = off)
    'reupdate_min_gap': [0.0, 0.2, 0.5, 1.0],
    # a track a camera saw and missed ages this many times faster (1 = off)
    'in_view_miss_aging': [1.0, 1.5, 2.0, 3.0],
    # a confirmed track its own camera missed behind a nearer detection is not counted missed for this long
    # after its last update (s; 0 = off)
    'occluded_coast_after': [0.0, 0.3, 0.5, 1.0],
    # re-identification of coasting and lost tracks: for how long after their last update (s; 0 = off), how
    # alike (cosine; the same person's crops are 0.1-0.2 apart on the train sets, a neighbour's 0.3-0.7), and
    # how fast they may have walked meanwhile (m/s)
    'reid_max_age': [0.0, 2.0, 5.0, 10.0, 20.0],
    'reid_max_cosine_distance': [0.1, 0.15, 0.2, 0.25, 0.3],
    'reid_max_speed': [1.0, 1.5, 2.0, 3.0],
    # OC-SORT's observation-centric recovery: a detection this near a lost track's last detection continues it (m;
    # 0 = off)
    'recovery_max_distance': [0.0, 0.3, 0.5, 0.75, 1.0],
}

# Pairs of keys where one switches a step off and the other acts only while it is on: the descent varies one key
# at a time, so it cannot turn on a step that pays only with a partner value other than the current one. After
# each pass over the single keys, a joint move tries every pair of the two keys' candidates (same margin).
COUPLED_KEYS = (('reid_max_age', 'reid_max_cosine_distance'),)


EXTRA_TRACKER_SETS = [('MOT16-09-half', 'mot/MOT16-09-half/det/det.txt', None, 0.3)]


def level_camera_homography(gt, focal: float, cx: float, width: int, height: int, person_height: float = 1.7):
    """A ground model for a train sequence without calibration, from its ground-truth boxes: for a level camera
    at height Hc, a person of height H whose feet are at row v has a box height h = (H / Hc) (v - v_horizon).
    A least-squares line h(v) over the boxes that lie inside the image (not truncated) gives v_horizon and
    Hc = H / slope; with the focal length f, the foot pixel (u, v) is on the ground at
    x = (u - cx) Hc / (v - v_h), y = f Hc / (v - v_h) -- a homography (the same kind of model as the
    benchmark's, with foot-point noise through its Jacobian), carrying its projection matrix for implied heights
    (which, by construction, are about ``person_height`` for the ground truth's untruncated boxes)."""
    from ..geometry.cameras import HomographyGround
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
    from ..geometry.cameras import foot_points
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
    own = [(*s, min_score) for s in TRAIN_SETS[source]]
    for seq_name, det_rel, focal, floor in own + list(extra):
        seq = MotSequence.load(f'{data_root}/mot/{seq_name}')
        gt = read_mot(seq.gt_path)
        model, _, _ = level_camera_homography(gt, focal or seq.height, seq.width / 2.0, seq.width, seq.height)
        lift = ground_lift(model, run)
        dets = read_mot(f'{data_root}/{det_rel}')
        frames = prepare_detections(seq, dets, lift, floor, embedder, cues=height_cues(model, run))
        seq.view = camera_view(model, seq.width, seq.height)
        sets.append((seq, with_ground_truth_world(gt, model), frames))
    if synthetic:
        from .synthetic import appearance_bank, with_appearance
        bank = appearance_bank(sets) if embedder is not None else None
        for k, (seq, gt, dets, model) in enumerate(synthetic_sets(data_root, source, min_score)):
            frames = prepare_detections(seq, dets, ground_lift(model, run), 0.0, None, cues=height_cues(model, run))
            seq.view = camera_view(model, seq.width, seq.height)
            if bank is not None and bank[0]:
                frames = with_appearance(frames, dets, *bank, seed=k)
            sets.append((seq, gt, frames))
    return sets


def synthetic_sets(data_root, source: str, min_score: float):
    """The synthetic elevated-camera train sequences as the tune makes them (benchmark.synthetic): (sequence,
    ground truth with world x, y, detections, the camera's ground model), with a detection noise measured on
    ``source``'s own train sets (TRAIN_SETS) at ``min_score``."""
    from .synthetic import DetectionNoise, measure_detection_noise, synthetic_train_sets
    pairs = []   # (gt, detections, fps): what the noise is measured on (fps: its temporal fields)
    for seq_name, det_rel, _ in TRAIN_SETS[source]:
        seq = MotSequence.load(f'{data_root}/mot/{seq_name}')
        dets = read_mot(f'{data_root}/{det_rel}')
        pairs.append((read_mot(seq.gt_path), dets.select(dets.conf >= min_score), seq.fps))
    return synthetic_train_sets(data_root, DetectionNoise(**measure_detection_noise(pairs)))


def _scaled(frames, scale: float):
    """The frames with their scores mapped onto the tracker's 0..1 (min(1, score * scale))."""
    return [replace(fd, scores=np.minimum(1.0, np.asarray(fd.scores, float) * scale)) for fd in frames]


def train_sets(data_root, embedder, min_scores: Dict[str, float], score_scales: Dict[str, float],
               synthetic: bool = True):
    """The tune's train sets: TUD-Campus and KITTI-17 with SORT's Faster R-CNN detections, MOT16-09-half with its
    DPM detections, the synthetic sets (``synthetic``), and TUD-Campus and KITTI-17 once more with their public
    ACF detections -- each source at its floor (``min_scores``, the benchmark's min_score) with its scores mapped
    onto 0..1 (``score_scales``, the benchmark's score_scale), as the benchmark runs them: one tracker
    configuration for every detection source."""
    sets = prepare(data_root, 'sort_frcnn', embedder, float(min_scores['sort_frcnn']), EXTRA_TRACKER_SETS,
                   synthetic=synthetic)
    frcnn = {name for name, _, _ in TRAIN_SETS['sort_frcnn']}
    scale = float(score_scales.get('sort_frcnn', 1.0))
    sets = [(seq, gt, _scaled(frames, scale) if seq.name in frcnn else frames) for seq, gt, frames in sets]
    scale = float(score_scales.get('public', 1.0))
    for seq, gt, frames in prepare(data_root, 'public', embedder, float(min_scores['public'])):
        seq.name = f'{seq.name} (public det)'
        sets.append((seq, gt, _scaled(frames, scale)))
    return sets


def noise_report(data_root, min_score: float, extra=EXTRA_TRACKER_SETS, seed: int = 0) -> Dict[str, object]:
    """The synthetic sets' detection noise, reproducible (``benchmark_mot noise``): synthetic.DetectionNoise's
    fields measured on SORT's train detections at ``min_score`` (each sequence and pooled, as tune.prepare
    measures them), the same fields re-measured on the synthetic train sequences made with the pooled noise
    (and with its temporal fields zeroed: independent frames), and the runs of misses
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
    independent = replace(noise, miss_persistence=0.0, error_correlation=(0.0, 0.0, 0.0))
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


# The simulated trials of run_trials (evaluation.trials: the robot's two cameras, blind spots, people crossing
# and occluding each other, the simulated detector with embeddings) are train data too: seeds of their own,
# apart from the 0..39 that run_trials reports.
TRIAL_SEEDS = 1000
TRIAL_COUNT = 16
TRIAL_FRAMES = 150


def train_trials(count: int = TRIAL_COUNT, frames: int = TRIAL_FRAMES, seed: int = TRIAL_SEEDS):
    """The frames of ``count`` simulated trials (every trial type in turn) with the simulated detector and
    embeddings, and as many with clutter (evaluation.trials.DETECTOR_CONFIGS), seeds ``seed``.. (not run_trials'
    own 0..39)."""
    from ..evaluation.trials import DETECTOR_CONFIGS, make_specs, trial_frames
    specs = make_specs(count, frames, seed)
    return [trial_frames(spec, DETECTOR_CONFIGS[name]) for name in ('sim + embeddings (128-d)',
                                                                   'sim + embeddings, clutter') for spec in specs]


def objective(sets, config: RunConfig, metric: str = 'world', trials=()) -> Dict[str, float]:
    """Mean over the sets of MOTA and IDF1 and score = (MOTA + IDF1) / 2 under ``metric`` (OBJECTIVES). The
    synthetic sets, if any, count together as one set (their mean; benchmark.synthetic says why), and so do the
    simulated ``trials`` (train_trials; scored as run_trials scores them, pooled); score_real, score_synthetic and
    score_trials are reported too."""
    if metric not in OBJECTIVES:
        raise ValueError(f'objective: got {metric!r}, allowed: {", ".join(OBJECTIVES)}')
    motas, idf1s, kinds = [], [], []
    for seq, gt, frames in sets:
        hyp = run_tracker(gate_heights(frames, config.height_range, config.short_boxes), seq.fps, config,
                          view=seq.view).table
        parts = []
        if metric in ('iou', 'both'):
            parts.append(score_iou(gt, hyp).summary())
        if metric in ('world', 'both'):
            parts.append(score_world_train(gt, hyp).summary())
        motas.append(np.mean([p['MOTA'] for p in parts]))
        idf1s.append(np.mean([p['IDF1'] for p in parts]))
        kinds.append('synthetic' if seq.synthetic else 'real')
    if trials:
        from ..evaluation.trials import score_trial
        tracker = benchmark_tracker_config(config)
        tracker.reorder_latency = 0.1   # the trials run the node's multi-camera path
        from ..tracking.config import tracker_values
        tracker.duplicate_time_window = float({**tracker_values(), **config.tracker}['duplicate_time_window'])
        result = None
        for frames in trials:
            r = score_trial(frames, tracker, appearance=config.appearance)
            result = r if result is None else result + r
        motas.append(result.mota)
        idf1s.append(result.idf1)
        kinds.append('trials')
    kinds = np.array(kinds)
    weights = np.array([1.0 if k == 'real' else 1.0 / int((kinds == k).sum()) for k in kinds])
    mota, idf1 = np.average(motas, weights=weights), np.average(idf1s, weights=weights)
    out = {'MOTA': float(mota), 'IDF1': float(idf1), 'score': float(mota + idf1) / 2}
    if len(set(kinds)) > 1:
        motas, idf1s = np.asarray(motas), np.asarray(idf1s)
        for name in ('real', 'synthetic', 'trials'):
            k = kinds == name
            if k.any():
                out[f'score_{name}'] = float(motas[k].mean() + idf1s[k].mean()) / 2
    return out


def detector_sweep(data_root, weights: str, values: Sequence[float], base: RunConfig, embedder, cache_dir,
                   input_size: int = 384, log=print, metric: str = 'world',
                   new_track_min_scores: Sequence[float] = (), flip_test: bool = False) -> List[dict]:
    """min_score of OUR detector on the train sequences (the detector runs once per sequence, cached in
    cache_dir as MOT det files); with ``new_track_min_scores``, each min_score with each of these tracker
    new_track_min_score values above it as well (a floor below the tracker's threshold feeds its low-score
    stage)."""
    from pathlib import Path
    from .mot_benchmark import detect_sequence, write_det
    sets = []
    for seq_name, _, focal in TRAIN_SETS['sort_frcnn']:
        seq = MotSequence.load(f'{data_root}/mot/{seq_name}')
        path = Path(cache_dir) / f'{seq_name}_ours.txt'
        table, spent = detect_sequence(seq, weights, input_size, min(values), flip_test=flip_test)
        write_det(table, path)
        log(f'our detector on {seq_name}: {spent:.1f} s -> {path}')
        from .mot_benchmark import ground_lift
        gt = read_mot(seq.gt_path)
        model, _, _ = level_camera_homography(gt, focal or seq.height, seq.width / 2.0, seq.width, seq.height)
        frames = prepare_detections(seq, table, ground_lift(model, base), min(values), embedder,
                                    cues=height_cues(model, base))
        seq.view = camera_view(model, seq.width, seq.height)
        sets.append((seq, with_ground_truth_world(gt, model), frames))
    out = []
    for v in values:
        kept = [(a, b, [_above(f, v) for f in c]) for a, b, c in sets]
        out.append({'min_score': v, **objective(kept, base, metric)})
        log(f'ours min_score {v:g}: MOTA {out[-1]["MOTA"]:.3f} IDF1 {out[-1]["IDF1"]:.3f}')
        for t in (t for t in new_track_min_scores if t > v):
            config = replace(base, tracker={**base.tracker, 'new_track_min_score': t})
            out.append({'min_score': v, 'new_track_min_score': t, **objective(kept, config, metric)})
            log(f'ours min_score {v:g}, new_track_min_score {t:g}: MOTA {out[-1]["MOTA"]:.3f} '
                f'IDF1 {out[-1]["IDF1"]:.3f}')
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
        res = run_tracker(gated, seq.fps, config, record=True, view=seq.view)
        total = out.setdefault('synthetic' if seq.synthetic else 'real', {})
        counts = {**loss_breakdown(gt, gated, res.table, res.record, world_gt='devkit'),
                  **identity_breakdown(gt, gated, res.table, res.record, world_gt='devkit')}
        for k, v in counts.items():
            total[k] = total.get(k, 0) + int(v)
    return out


def score_config(data_root, embedder, config: RunConfig, min_scores: Dict[str, float], score_scales: Dict[str, float],
                 steps: Sequence[int] = (1,), metric: str = 'world', log=print, synthetic: bool = True,
                 breakdown: bool = False, trials: bool = True) -> List[Dict[str, object]]:
    """The train objective of one configuration (no search) on the tune's sets (train_sets) at each frame-rate
    step (the simulated trials at their own 15 Hz); ``breakdown``: also its train_breakdown at each step."""
    sets = train_sets(data_root, embedder, min_scores, score_scales, synthetic)
    sim = train_trials() if trials else []
    rows = []
    for step in steps:
        d = decimated(sets, step)
        r = {'step': int(step), 'fps': [round(_rate(seq.fps, kept), 2) for seq, _, kept in d],
             **objective(d, config, metric, sim),
             'motion_only': objective(d, replace(config, appearance=False), metric, sim)['score']}
        if breakdown:
            r['breakdown'] = train_breakdown(d, config)
            for part, counts in r['breakdown'].items():
                log(f'  where it loses, {part} sets: ' + ', '.join(f'{k} {v}' for k, v in counts.items()))
        split = ''.join(f', {k} {r["score_" + k]:.3f}' for k in ('real', 'synthetic', 'trials') if 'score_' + k in r)
        log(f'every {step}. frame ({", ".join(f"{f:g}" for f in r["fps"])} fps): MOTA {r["MOTA"]:.3f} '
            f'IDF1 {r["IDF1"]:.3f} score {r["score"]:.3f}{split} (motion only {r["motion_only"]:.3f})')
        rows.append(r)
    return rows


# What each tracker feature of issue 24 buys on train: the yaml's values with the feature switched the other way
# (off where the yaml has it on; on, at a reasoned value, where the tune left it off). Each entry: a name and the
# tracker values that replace the yaml's.
FEATURES = (
    ('output rule: coast_after -> max_age (every held track published as here)', lambda v: {'coast_after': v['max_age']}),
    ('low-score stage (ByteTrack) off', lambda v: {'new_track_min_score': 0.0}),
    ('re-identification off', lambda v: {'reid_max_age': 0.0}),
    ('re-update after a gap (OC-SORT) on, 0.5 s', lambda v: {'reupdate_min_gap': 0.5}),
    ('observation-centric recovery (OC-SORT) off', lambda v: {'recovery_max_distance': 0.0}),
    ('in-view miss aging on, 2x', lambda v: {'in_view_miss_aging': 2.0}),
    ('occlusion-aware output rule off', lambda v: {'occluded_coast_after': 0.0}),
    ('confirmation span n_init_time 0.2 s', lambda v: {'n_init_time': 0.2}),
    ('same-source duplicate rule off', lambda v: {'same_source_duplicate_distance': 0.0}),
)


def ablation(data_root, embedder, min_scores: Dict[str, float], score_scales: Dict[str, float], log=print,
             metric: str = 'world', synthetic: bool = True, trials: bool = True) -> List[Dict[str, object]]:
    """The train objective of config/tracker.yaml's values, of the same without the camera views, and with each
    entry of FEATURES switched (the negative control of every feature: what it buys, or would cost, on train)."""
    from ..tracking.config import tracker_values
    sets = train_sets(data_root, embedder, min_scores, score_scales, synthetic)
    sim = train_trials() if trials else []
    values = tracker_values()
    rows = [{'name': 'config/tracker.yaml', 'tracker': {}, **objective(sets, RunConfig(), metric, sim)}]
    rows.append({'name': 'without camera views (batches say nothing of what the camera saw)', 'tracker': {},
                 **objective(sets, RunConfig(views=False), metric, sim)})
    for name, change in FEATURES:
        over = change(values)
        rows.append({'name': name, 'tracker': over, **objective(sets, RunConfig(tracker=over), metric, sim)})
    base = rows[0]['score']
    for r in rows:
        parts = ''.join(f' {k} {r["score_" + k]:.4f}' for k in ('real', 'synthetic', 'trials') if 'score_' + k in r)
        log(f'{r["name"]:<78} {r["score"]:.4f} ({r["score"] - base:+.4f}); MOTA {r["MOTA"]:.3f} IDF1 '
            f'{r["IDF1"]:.3f};{parts}')
    return rows


def _rate(fps: float, frames) -> float:
    """Frames per second of a prepared frame list (a sequence may keep only every n-th frame number)."""
    steps = np.diff([fd.frame for fd in frames])
    return fps / float(np.median(steps)) if len(steps) else fps


def _above(fd, v):
    return fd.select(fd.scores >= v)


def _with(config: RunConfig, key: str, value) -> RunConfig:
    """``config`` with one searched tracker key set."""
    return replace(config, tracker={**config.tracker, key: value})


def coordinate_descent(sets, base: RunConfig, passes: int = 2, margin: float = 0.003, log=print,
                       metric: str = 'world', grid: Optional[Dict[str, list]] = None,
                       coupled: Sequence[Tuple[str, str]] = (), trials=()) -> RunConfig:
    """A candidate replaces the best so far only when it raises the objective by more than ``margin``: on a few
    short train sequences, smaller gains are noise, and the current values are kept unless the data says
    otherwise. ``grid``: the tracker keys searched and their candidates (default TRACKER_GRID). ``coupled``: pairs
    of keys (COUPLED_KEYS) that, after each pass over the single keys, also move together over every pair of
    their candidates; a pair with a key outside the grid is skipped."""
    best = base
    best_score = objective(sets, best, metric, trials)['score']
    grid = TRACKER_GRID if grid is None else grid
    moves = [((key,), (v,)) for key, values in grid.items() for v in values]
    moves += [((a, b), (va, vb)) for a, b in coupled if a in grid and b in grid
              for va, vb in itertools.product(grid[a], grid[b])]
    for _ in range(passes):
        for keys, values in moves:
            cand = best
            for key, v in zip(keys, values):
                cand = _with(cand, key, v)
            if _values(cand) == _values(best):   # the current values: scoring them again cannot move
                continue
            r = objective(sets, cand, metric, trials)
            if r['score'] > best_score + margin:
                best, best_score = cand, r['score']
                log(f'  {" & ".join(f"{k} = {v}" for k, v in zip(keys, values))}: MOTA {r["MOTA"]:.3f} '
                    f'IDF1 {r["IDF1"]:.3f} score {r["score"]:.4f} -> best')
    return best


def _values(config: RunConfig) -> Dict[str, object]:
    """The tracker values a candidate runs with: the yaml's, with its own on top."""
    from ..tracking.config import tracker_values
    return {**tracker_values(), **config.tracker}


def tune(data_root, embedder, min_scores: Dict[str, float], score_scales: Dict[str, float], log=print,
         metric: str = 'world', synthetic: bool = True,
         coupled: Sequence[Tuple[str, str]] = COUPLED_KEYS, grid: Optional[Dict[str, list]] = None,
         start: Optional[Dict[str, object]] = None, trials: bool = True) -> Dict[str, object]:
    """Coordinate descent of the tracker's values on the train sets (train_sets, with the benchmark's detection
    floors and score scales) and the simulated trials (train_trials), from config/tracker.yaml's values (with
    ``start`` on top, e.g. to try another starting point).
    Returns the report: the proposed values (``tracker``: every searched key; ``changed``: those that differ from
    the yaml), the train objective before and after, the motion-only objective and the seconds."""
    from ..tracking.config import tracker_values
    t0 = time.perf_counter()
    sets = train_sets(data_root, embedder, min_scores, score_scales, synthetic)
    sim = train_trials() if trials else []
    report: Dict[str, object] = {'sets': [seq.name for seq, _, _ in sets] + [f'{len(sim)} simulated trials'] * bool(sim),
                                 'objective': metric, 'min_scores': dict(min_scores),
                                 'score_scales': dict(score_scales), 'coupled': [list(p) for p in coupled]}
    yaml_values = tracker_values()
    base = RunConfig(appearance=True, tracker=dict(start or {}))
    report['start'] = {**yaml_values, **base.tracker}
    report['train_objective_start'] = objective(sets, base, metric, sim)
    log(f'coordinate descent from config/tracker.yaml{" with " + str(start) if start else ""}: '
        f'score {report["train_objective_start"]["score"]:.4f}')
    best = coordinate_descent(sets, base, log=log, metric=metric, coupled=coupled, grid=grid, trials=sim)
    values = _values(best)
    report['tracker'] = {k: values[k] for k in (grid or TRACKER_GRID)}
    report['changed'] = {k: v for k, v in values.items() if yaml_values.get(k) != v}
    report['train_objective'] = objective(sets, best, metric, sim)
    report['train_objective_motion_only'] = objective(sets, replace(best, appearance=False), metric, sim)
    report['seconds'] = time.perf_counter() - t0
    return report


def write_tracker_yaml(values: Dict[str, object], path=None) -> List[str]:
    """Writes ``values`` into config/tracker.yaml (or ``path``) in place: each key's value on its own line,
    comments and order untouched. Returns the keys written; a key the file does not have raises ValueError."""
    import re
    from pathlib import Path
    from ..tracking.config import TRACKER_YAML
    path = Path(path) if path is not None else TRACKER_YAML
    text = path.read_text().split('\n')
    written = []
    for key, value in values.items():
        pattern = re.compile(rf'^{re.escape(key)}:\s')
        hits = [i for i, line in enumerate(text) if pattern.match(line)]
        if len(hits) != 1:
            raise ValueError(f'{path}: expected one line "{key}: ...", found {len(hits)}')
        shown = str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(value, str) else value
        text[hits[0]] = f'{key}: {shown}'
        written.append(key)
    path.write_text('\n'.join(text))
    return written
