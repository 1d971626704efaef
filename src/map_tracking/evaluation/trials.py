"""``run_trials``: the paper's experiment design, offline (no ROS master) and seeded.

    run_trials --output trials.md                     # 40 trials, ~6000 frames, Table 1 per detector config
    run_trials --trials 8 --frames 60 --output /tmp/t.csv

Design (Juel et al. 2020, section 4): the robot stationary or moving; one or two people; walking in one
camera's view, or crossing from the front camera's view to the back camera's through the blind spot at
the robot's side. The 8 combinations are repeated with different seeds (trial k has type k mod 8 and seed
``--seed`` + k). Each trial, at the camera rate:

  scripted people (map) + robot pose -> per-camera ground truth (box, visible fraction with occlusion by
  nearer people, position in the optical frame) -> SIMULATED detector core (sim_detector.py) ->
  map frame through the camera pose -> tracker bindings -> OnlineEvaluation (the mot_evaluator node's
  pairing and counting rules, 1 m in the ground plane).

The detector is the SIMULATED one (detections from ground truth with noise, misses, false positives),
with and without appearance embeddings, where no images are rendered; or, with ``--detector cnn``, the
package's own CenterNet on images the simulator's ray caster renders of the scripted scene (trials_cnn.py:
both cameras in one batch, median-depth lift, re-ID CNN or histogram embeddings). The camera rig (front and back cameras
0.82 m above the floor on base_link, 640x480, 65 deg horizontal field of view, 15 Hz, 6 m range) is the
simulator's (``SimConfig().cameras``, see rig_from_sim_config); the people's motion is scripted here, because the paper's trial types need paths
the simulator's pedestrian model does not walk.
"""
import argparse
import math
import sys
import time
from dataclasses import dataclass, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from map_tracking.sim.sim_detector import GroundTruthRecord, SimDetector, SimDetectorConfig

from .evaluator import MotResult
from .online import OnlineEvalConfig, OnlineEvaluation

VISIBLE_MIN = 0.1    # a person counts as seen by a camera (must be tracked) above this visible fraction,
#                     as rgbd_simulator's visibility_threshold (ground_truth Track.last_camera)


@dataclass
class CameraMount:
    name: str
    x: float          # m, in base_link
    y: float
    z: float
    yaw: float        # rad, optical axis direction in base_link


@dataclass
class RigConfig:
    """The robot's cameras. Defaults: the simulator's (rig_from_sim_config(SimConfig())); the literal values
    below only when the simulator core cannot be imported."""
    cameras: Tuple[CameraMount, ...] = (CameraMount('front', 0.20, 0.0, 0.82, 0.0),
                                        CameraMount('back', -0.20, 0.0, 0.82, math.pi))
    width: int = 640
    height: int = 480
    fx: float = 502.3     # px: 65 deg horizontal field of view
    fy: float = 502.3
    cx: float = 319.5
    cy: float = 239.5
    rate: float = 15.0    # Hz
    max_range: float = 6.0
    person_radius: float = 0.25


def rig_from_sim_config(config=None) -> RigConfig:
    """The camera rig of a simulator SimConfig (default SimConfig()): mounts, intrinsics of the first camera
    (all cameras must share them here), rate, range, body radius."""
    from map_tracking.sim.simulator import SimConfig
    config = config or SimConfig()
    cams = config.cameras
    fx, fy, cx, cy = cams[0].intrinsics()
    return RigConfig(cameras=tuple(CameraMount(c.name, c.x, c.y, c.z, c.yaw) for c in cams),
                     width=cams[0].width, height=cams[0].height, fx=fx, fy=fy, cx=cx, cy=cy, rate=cams[0].rate,
                     max_range=cams[0].max_range, person_radius=config.people.radius)


def default_rig() -> RigConfig:
    try:
        return rig_from_sim_config()
    except ImportError:
        return RigConfig()


TRIAL_TYPES = [(robot, people, path) for robot in ('stationary', 'moving') for people in (1, 2)
               for path in ('in_view', 'crossing')]


def trial_name(robot: str, people: int, path: str) -> str:
    return f'{robot}/{people}p/{path}'


# ----------------------------------------------------------------------------------------------------------------
# Scripted motion (map frame; the robot starts at the origin facing +x)
# ----------------------------------------------------------------------------------------------------------------
ROBOT_SPEED = 0.3   # m/s, moving trials drive straight ahead


def robot_pose(kind: str, t: float) -> Tuple[float, float, float]:
    return (ROBOT_SPEED * t, 0.0, 0.0) if kind == 'moving' else (0.0, 0.0, 0.0)


def _pingpong(a: np.ndarray, b: np.ndarray, speed: float, t: float) -> np.ndarray:
    length = float(np.linalg.norm(b - a))
    s = (speed * t) % (2 * length)
    f = s / length if s <= length else 2 - s / length
    return a + f * (b - a)


def people_paths(robot: str, n: int, path: str, duration: float, rng: np.random.Generator):
    """Functions t -> (x, y) in map, and heights, for the trial's people."""
    drift = ROBOT_SPEED if robot == 'moving' else 0.0   # keep the scene around a moving robot
    out, heights = [], rng.uniform(1.6, 1.9, n)
    for i in range(n):
        speed = rng.uniform(0.9, 1.3)
        if path == 'in_view':
            # Across the front camera's view and back, at 3-5 m (two people at different depths cross,
            # and the nearer one occludes the farther).
            depth = (3.0 if i == 0 else 4.6) + rng.uniform(-0.3, 0.3)
            a = np.array([depth, -1.6 if i == 0 else 1.6])
            b = np.array([depth, 1.6 if i == 0 else -1.6])
            phase = rng.uniform(0, 0.5)
            out.append(lambda t, a=a, b=b, s=speed, p=phase: _pingpong(a, b, s, t + p) + [drift * t, 0.0])
        else:
            # Past the robot's side, from the front view through the blind spot into the back view
            # (the second person on the other side, the other way).
            side = (0.8 if i == 0 else -0.85) + rng.uniform(-0.1, 0.1)
            sign = 1.0 if i == 0 else -1.0
            span = speed * duration          # walks the whole trial, passing the robot half-way
            a = np.array([sign * span / 2, side])
            b = np.array([-sign * span / 2, side])
            out.append(lambda t, a=a, b=b, d=duration: a + (b - a) * min(1.0, t / d) + [drift * t, 0.0])
    return out, heights


# ----------------------------------------------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------------------------------------------
def camera_pose(rig_cam: CameraMount, base: Tuple[float, float, float]) -> np.ndarray:
    """4x4 T_map_optical (optical: x right, y down, z forward)."""
    bx, by, byaw = base
    yaw = byaw + rig_cam.yaw
    c, s = math.cos(byaw), math.sin(byaw)
    p = np.array([bx + c * rig_cam.x - s * rig_cam.y, by + s * rig_cam.x + c * rig_cam.y, rig_cam.z])
    fwd = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([right, down, fwd])
    T[:3, 3] = p
    return T


def ground_truth_views(rig: RigConfig, base, people_xy: np.ndarray, heights: np.ndarray):
    """{camera: [GroundTruthRecord]} of every person in front of the camera within range, and T_map_optical."""
    views, poses = {}, {}
    r = rig.person_radius
    cx, cy = rig.cx, rig.cy
    for cam in rig.cameras:
        T = camera_pose(cam, base)
        poses[cam.name] = T
        Rt, p0 = T[:3, :3].T, T[:3, 3]
        entries = []
        for k, ((x, y), h) in enumerate(zip(people_xy, heights)):
            centre = Rt @ (np.array([x, y, h / 2]) - p0)
            z = centre[2]
            if z < 0.3 or z > rig.max_range:
                continue
            top = Rt @ (np.array([x, y, h]) - p0)
            foot = Rt @ (np.array([x, y, 0.0]) - p0)
            u = cx + rig.fx * centre[0] / z
            hw = rig.fx * r / z
            full = np.array([u - hw, cy + rig.fy * top[1] / z, u + hw, cy + rig.fy * foot[1] / z])
            clipped = np.array([np.clip(full[0], 0, rig.width), np.clip(full[1], 0, rig.height),
                                np.clip(full[2], 0, rig.width), np.clip(full[3], 0, rig.height)])
            area = (full[2] - full[0]) * (full[3] - full[1])
            inside = max(0.0, clipped[2] - clipped[0]) * max(0.0, clipped[3] - clipped[1])
            entries.append((k, z, full, clipped, area, inside, centre))
        records = []
        for k, z, full, clipped, area, inside, centre in entries:
            occluded = 0.0
            for k2, z2, _, c2, _, _, _ in entries:   # nearer people hide part of the visible box
                if k2 != k and z2 < z:
                    ox = max(0.0, min(clipped[2], c2[2]) - max(clipped[0], c2[0]))
                    oy = max(0.0, min(clipped[3], c2[3]) - max(clipped[1], c2[1]))
                    occluded += ox * oy
            visible = max(0.0, inside - occluded) / area if area > 0 else 0.0
            if inside <= 0:
                continue
            box = np.array([clipped[0], clipped[1], min(clipped[2], rig.width - 1), min(clipped[3], rig.height - 1)])
            records.append(GroundTruthRecord(id=k + 1, label='person', visible_fraction=float(min(1.0, visible)),
                                             box=box, position=centre))
        views[cam.name] = records
    return views, poses


# ----------------------------------------------------------------------------------------------------------------
# One trial
# ----------------------------------------------------------------------------------------------------------------
@dataclass
class TrialSpec:
    index: int
    robot: str
    people: int
    path: str
    seed: int
    frames: int

    @property
    def name(self) -> str:
        return trial_name(self.robot, self.people, self.path)


def make_specs(trials: int, frames: int, seed: int) -> List[TrialSpec]:
    return [TrialSpec(k, *TRIAL_TYPES[k % len(TRIAL_TYPES)], seed=seed + k, frames=frames) for k in range(trials)]


@dataclass
class TrialFrame:
    """One frame of a trial: every camera's batch (map frame, with the camera's view) and the ground truth."""
    stamp: float
    batches: list              # tracking.DetectionBatch per camera
    gt_ids: List[int]
    gt_xyz: np.ndarray         # (N, 3) map
    visible: np.ndarray        # (N,) bool: seen by some camera


def camera_view(rig: RigConfig, T_map_optical: np.ndarray):
    """The tracker's view of one rig camera at its pose (tracking.CameraView)."""
    from map_tracking.tracking import CameraView
    return CameraView(T_map_optical, rig.fx, rig.fy, rig.cx, rig.cy, rig.width, rig.height, 0.3, rig.max_range)


def trial_frames(spec: TrialSpec, detector_config, rig: Optional[RigConfig] = None) -> List[TrialFrame]:
    """The detections and ground truth of one trial (they do not depend on the tracker). detector_config: a
    SimDetectorConfig (the SIMULATED detector) or a trials_cnn.DetectionPipeline (the CNN on rendered images)."""
    from map_tracking.tracking import Detection, DetectionBatch
    rig = rig or default_rig()
    cnn = None
    if isinstance(detector_config, SimDetectorConfig):
        detector = SimDetector(replace(detector_config, seed=detector_config.seed * 100003 + spec.seed,
                                       width=rig.width, height=rig.height, fx=rig.fx, fy=rig.fy,
                                       cx=rig.cx, cy=rig.cy, max_range=min(8.0, rig.max_range),
                                       camera_height=rig.cameras[0].z))
    else:
        from .trials_cnn import CnnFrameDetector
        cnn = CnnFrameDetector(detector_config, spec.people, spec.seed)
    K = [rig.fx, 0, rig.cx, 0, rig.fy, rig.cy, 0, 0, 1]
    rng = np.random.default_rng([spec.seed, 17])
    duration = spec.frames / rig.rate
    paths, heights = people_paths(spec.robot, spec.people, spec.path, duration, rng)
    out = []
    for f in range(spec.frames):
        t = f / rig.rate
        base = robot_pose(spec.robot, t)
        xy = np.array([p(t) for p in paths])
        views, poses = ground_truth_views(rig, base, xy, heights)
        cnn_dets = cnn.detect(t, base, xy, heights, [c.name for c in rig.cameras]) if cnn is not None else None
        visible = np.zeros(len(xy), bool)
        batches = []
        for cam in rig.cameras:
            T = poses[cam.name]
            R = T[:3, :3]
            for g in views[cam.name]:
                if g.visible_fraction >= VISIBLE_MIN:
                    visible[g.id - 1] = True
            dets = []
            if cnn_dets is not None:
                for i, (position, covariance, emb, score) in enumerate(cnn_dets.get(cam.name, [])):
                    dets.append(Detection(position, covariance, 'person', [] if emb is None else emb.tolist(),
                                          index=i, score=score))
            else:
                for i, d in enumerate(detector.detect(views[cam.name], K=K, image_size=(rig.width, rig.height))):
                    position = R @ d.position + T[:3, 3]
                    covariance = R @ d.covariance @ R.T
                    emb = [] if d.embedding is None else d.embedding.tolist()
                    dets.append(Detection(position, covariance, 'person', emb, index=i, score=d.score))
            batches.append(DetectionBatch(t, cam.name, 'bbox_detector' if cnn else 'sim_detector', dets,
                                          camera_view(rig, T)))
        out.append(TrialFrame(t, batches, list(range(1, len(xy) + 1)), np.column_stack([xy, heights / 2]), visible))
    return out


def score_trial(frames: Sequence[TrialFrame], tracker_config=None, views: bool = True,
                appearance: bool = True) -> MotResult:
    """The tracker (config/tracker.yaml's values unless ``tracker_config``) on a trial's frames, scored as the
    mot_evaluator node scores it: the tracks reported Confirmed (the output rule) against the visible people, 1 m.
    ``views``: the batches carry their camera's view (as the detector node's do); ``appearance`` False: their
    embeddings are left out (motion only)."""
    evaluation = OnlineEvaluation(OnlineEvalConfig(hota=False))
    _track_trial(frames, evaluation, tracker_config, views, appearance)
    return evaluation.result()


def _track_trial(frames: Sequence[TrialFrame], evaluation: OnlineEvaluation, tracker_config=None, views: bool = True,
                 appearance: bool = True, observe=None) -> None:
    """score_trial's run: the tracker on the frames, its Confirmed tracks into ``evaluation`` (flushed at the end);
    ``observe(frame, tracker)`` after each frame's update."""
    from map_tracking.tracking import Detection, DetectionBatch, Tracker
    from map_tracking.tracking.config import tracker_config as yaml_config
    tracker = Tracker(tracker_config or yaml_config())
    latency = tracker.config.reorder_latency
    for fr in frames:
        for b in fr.batches:
            if views and appearance:
                tracker.add_batch(b)
                continue
            dets = b.detections
            if not appearance:
                dets = [Detection(d.position, d.covariance, d.label, [], index=d.index, score=d.score) for d in dets]
            tracker.add_batch(DetectionBatch(b.stamp, b.camera, b.detector, dets, b.view if views else None))
        tracker.process(fr.stamp + latency)
        if observe is not None:
            observe(fr, tracker)
        evaluation.add_ground_truth(fr.stamp, fr.gt_ids, fr.gt_xyz, fr.visible)
        states = tracker.tracks(confirmed_only=True)
        evaluation.add_tracks(fr.stamp, [s.id for s in states], np.array([s.position for s in states]).reshape(-1, 3),
                              [True] * len(states))
    evaluation.flush()


# The causes of a visible fragmentation (visible_fragmentation_causes), in the order they are tested.
FRAG_CAUSES = ('detected, not published', 'missed by the detector, track held', 'missed by the detector, no track')


def visible_fragmentation_causes(frames: Sequence[TrialFrame], tracker_config=None,
                                 max_distance: float = 1.0) -> Dict[str, int]:
    """Why a trial's visible fragmentations (the Frag vis. column) happened, from the same run and matches as
    score_trial. Each is a run of frames in which a visible person went unmatched after having been matched, ended
    by a match (frames in which the person is not visible are skipped, as the column skips them). Its cause is what
    lay within ``max_distance`` of the person in those frames: a detection in any of them -> 'detected, not
    published' (the tracker had the measurement and published no track there); else a track the tracker held
    there (coasting, or tentative) -> 'missed by the detector, track held'; else 'missed by the detector, no
    track'. Returns {cause: count} over FRAG_CAUSES; the counts sum to the trial's Frag vis."""
    near: Dict[float, Dict[int, Tuple[bool, bool]]] = {}     # stamp -> gt id -> (a detection, a held track)

    def close(points: np.ndarray, p: np.ndarray) -> bool:
        return bool(len(points)) and bool((np.linalg.norm(points - p, axis=1) <= max_distance).any())

    def observe(fr: TrialFrame, tracker) -> None:
        dets = np.array([d.position for b in fr.batches for d in b.detections]).reshape(-1, 3)[:, :2]
        held = np.array([s.position for s in tracker.tracks() if not s.confirmed]).reshape(-1, 3)[:, :2]
        near[fr.stamp] = {g: (close(dets, p[:2]), close(held, p[:2])) for g, p in zip(fr.gt_ids, fr.gt_xyz)}

    evaluation = OnlineEvaluation(OnlineEvalConfig(hota=False, max_distance=max_distance), record_matches=True)
    _track_trial(frames, evaluation, tracker_config, observe=observe)
    causes = dict.fromkeys(FRAG_CAUSES, 0)
    gap: Dict[int, List[Tuple[bool, bool]]] = {}   # gt id matched before -> its unmatched visible frames since
    for stamp, visible, matched in evaluation.matches:
        for g in visible:
            if g in matched:
                if gap.get(g):
                    detected = any(d for d, _ in gap[g])
                    held = any(h for _, h in gap[g])
                    causes[FRAG_CAUSES[0] if detected else FRAG_CAUSES[1] if held else FRAG_CAUSES[2]] += 1
                gap[g] = []
            elif g in gap:
                gap[g].append(near[stamp][g])
    return causes


def run_trial(spec: TrialSpec, detector_config, tracker_config=None,
              rig: Optional[RigConfig] = None) -> MotResult:
    """Run one trial; returns its MotResult (trial_frames, then score_trial)."""
    return score_trial(trial_frames(spec, detector_config, rig), tracker_config)


# ----------------------------------------------------------------------------------------------------------------
# Detector configurations and the table
# ----------------------------------------------------------------------------------------------------------------
DETECTOR_CONFIGS: Dict[str, SimDetectorConfig] = {
    'sim (no embeddings)': SimDetectorConfig(embedding_dim=0),
    'sim + embeddings (128-d)': SimDetectorConfig(embedding_dim=128),
    # clutter: one false positive per camera frame on average (20 times the default), anywhere in view
    'sim + embeddings, clutter': SimDetectorConfig(embedding_dim=128, false_positive_rate=1.0),
}


def perfect_detector_config(embedding_dim: int = 0) -> SimDetectorConfig:
    """Every person at or above VISIBLE_MIN detected, exactly where it is, no false positives."""
    return SimDetectorConfig(min_visible_fraction=VISIBLE_MIN, full_visible_fraction=VISIBLE_MIN, detect_prob=1.0,
                             detect_prob_at_min=1.0, noise_a=1e-4, noise_b=0.0, pixel_sigma=1e-3, box_sigma=0.0,
                             false_positive_rate=0.0, max_range=20.0, embedding_dim=embedding_dim)


# The reference row: what the tracker scores when the detector is perfect. Its Frag is the devkit's floor for these
# trials (ground truth that drops a person hidden from every camera), its Frag vis. what the tracker itself loses.
PERFECT_CONFIG = 'perfect detector, embeddings (reference)'
DETECTOR_CONFIGS[PERFECT_CONFIG] = perfect_detector_config(embedding_dim=128)


def run_all(specs: Sequence[TrialSpec], configs: Dict[str, object], tracker_config=None):
    """{config name: {trial type name: summed MotResult}}, and {config name: overall MotResult}."""
    per_type, overall = {}, {}
    for cname, dconf in configs.items():
        per_type[cname] = {}
        for spec in specs:
            r = run_trial(spec, dconf, tracker_config)
            per_type[cname][spec.name] = per_type[cname][spec.name] + r if spec.name in per_type[cname] else r
            overall[cname] = overall[cname] + r if cname in overall else r
    return per_type, overall


def table_rows(per_type, overall):
    rows = []
    for cname in overall:
        r = overall[cname]
        rows.append((cname, 'all', r))
        for tname, rt in per_type[cname].items():
            rows.append((cname, tname, rt))
    return rows


def format_markdown(rows, header: str) -> str:
    lines = [header, '', '| detector | trials | frames | MOTA | ID Sw | Frag | Frag vis. | MOTP | IDF1 | FP | FN |',
             '|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|']
    for cname, tname, r in rows:
        c = r.clear
        lines.append(f'| {cname} | {tname} | {c.frames} | {r.mota:.3f} | {c.idsw} | {c.frag} | {c.frag_present} | '
                     f'{r.motp:.3f} | {r.idf1:.3f} | {c.fp} | {c.fn} |')
    return '\n'.join(lines + ['', FRAG_NOTE])


FRAG_NOTE = ('Frag counts every interruption of a person\'s match, the devkit\'s way: a frame in which the person '
             'is hidden from every camera (less than 10 % visible, so not in the ground truth) interrupts it too, '
             'which no tracker can bridge. Frag vis. counts the interruptions while the person is visible only. The '
             'perfect detector\'s row is the reference: its Frag is that floor, its Frag vis. what the tracker itself '
             'loses; the other rows\' Frag vis. above it are frames in which the detector missed a visible person.')


def _summed_causes(specs: Sequence[TrialSpec], detector_config, tracker_config=None) -> Dict[str, int]:
    total = dict.fromkeys(FRAG_CAUSES, 0)
    for spec in specs:
        for cause, n in visible_fragmentation_causes(trial_frames(spec, detector_config), tracker_config).items():
            total[cause] += n
    return total


def format_frag_causes(causes: Dict[str, Dict[str, int]]) -> str:
    """{config: {cause: count}} as a Markdown table (visible_fragmentation_causes)."""
    lines = ['Causes of the visible fragmentations (Frag vis.; visible_fragmentation_causes: what lay within 1 m of '
             'the person while they were visible and unmatched):', '',
             '| detector | Frag vis. | ' + ' | '.join(FRAG_CAUSES) + ' |', '|---|---:|' + '---:|' * len(FRAG_CAUSES)]
    for cname, c in causes.items():
        lines.append(f'| {cname} | {sum(c.values())} | ' + ' | '.join(str(c[k]) for k in FRAG_CAUSES) + ' |')
    return '\n'.join(lines)


def format_csv(rows) -> str:
    lines = ['detector,trials,frames,mota,idsw,frag,frag_visible,motp,idf1,fp,fn']
    for cname, tname, r in rows:
        c = r.clear
        lines.append(f'{cname},{tname},{c.frames},{r.mota:.4f},{c.idsw},{c.frag},{c.frag_present},{r.motp:.4f},'
                     f'{r.idf1:.4f},{c.fp},{c.fn}')
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='run_trials', description=__doc__.split('\n\n')[0] +
                                ' Prints Table 1 (MOTA, ID Sw, Frag) per SIMULATED detector configuration.')
    p.add_argument('--trials', type=int, default=40, help='number of trials (default 40: 8 types x 5 seeds)')
    p.add_argument('--frames', type=int, default=150, help='frames per trial at 15 Hz (default 150: 6000 in all)')
    p.add_argument('--seed', type=int, default=0, help='seed of trial 0 (trial k uses seed + k)')
    p.add_argument('--output', help='results file: .csv for CSV, anything else Markdown')
    p.add_argument('--config', action='append', choices=sorted(DETECTOR_CONFIGS),
                   help='simulated detector configuration(s) to run (default: all)')
    p.add_argument('--detector', choices=('sim', 'cnn', 'both'), default='sim',
                   help='sim: the SIMULATED detector configurations; cnn: the CenterNet on rendered images '
                        '(models/, with --embedder); both (default %(default)s)')
    p.add_argument('--weights', default='', help='cnn: CenterNet checkpoint (default: the shipped one)')
    p.add_argument('--input-size', type=int, default=384, help='cnn: network input (default %(default)s)')
    p.add_argument('--score-threshold', type=float, default=None,
                   help="cnn: the detector's score threshold (default: the detector node's, config/detector.yaml)")
    p.add_argument('--embedder', action='append', choices=('cnn', 'histogram', 'none'),
                   help='cnn: appearance embedder(s) (default: cnn, the shipped re-ID network)')
    p.add_argument('--threads', type=int, default=0, help='cnn: torch CPU threads (default: all cores)')
    p.add_argument('--frag-causes', action='store_true',
                   help='also the causes of the visible fragmentations per detector configuration (runs every '
                        'trial a second time)')
    p.add_argument('--tracker-param', action='append', default=[], metavar='KEY=VALUE',
                   help="a TrackerConfig value instead of config/tracker.yaml's (repeatable), e.g. "
                        'second_stage_max_cosine_distance=0.4')
    return p


def tracker_config_from(params: Sequence[str]):
    """config/tracker.yaml's TrackerConfig with KEY=VALUE overrides; ValueError naming the problem for a malformed
    item, an unknown key or a value the tracker refuses."""
    import yaml
    from map_tracking.tracking.config import tracker_config
    overrides = {}
    for item in params:
        key, sep, text = item.partition('=')
        key = key.strip()
        if not sep or not key:
            raise ValueError(f'--tracker-param {item!r}: expected KEY=VALUE')
        overrides[key] = yaml.safe_load(text)
    try:
        return tracker_config(overrides)
    except ValueError as e:
        raise ValueError(f'--tracker-param: {e}') from None


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    if args.trials < 1 or args.frames < 2:
        print('run_trials: --trials must be >= 1 and --frames >= 2', file=sys.stderr)
        return 2
    try:
        tracker_config = tracker_config_from(args.tracker_param)
    except ValueError as e:
        print(f'run_trials: {e}', file=sys.stderr)
        return 2
    configs = {}
    if args.detector in ('sim', 'both'):
        configs.update({k: DETECTOR_CONFIGS[k] for k in (args.config or DETECTOR_CONFIGS)})
    if args.detector in ('cnn', 'both'):
        from .trials_cnn import CnnTrialConfig, build_pipeline
        threshold = {} if args.score_threshold is None else {'score_threshold': args.score_threshold}
        for emb in args.embedder or ['cnn']:
            try:
                configs[f'CNN {args.input_size} px + {"re-ID CNN" if emb == "cnn" else emb}'] = build_pipeline(
                    CnnTrialConfig(weights=args.weights, input_size=args.input_size, embedder=emb,
                                   threads=args.threads, **threshold))
            except (FileNotFoundError, ValueError) as e:
                print(f'run_trials: {e}', file=sys.stderr)
                return 2
    specs = make_specs(args.trials, args.frames, args.seed)
    start = time.monotonic()
    per_type, overall = run_all(specs, configs, tracker_config)
    elapsed = time.monotonic() - start
    rows = table_rows(per_type, overall)
    sim_text = ('the SIMULATED detector (map_tracking.sim.sim_detector: detections from ground truth with noise, '
                'misses and false positives, no images)')
    cnn_text = ("the package's CenterNet (models/centernet_mobilenetv2_person.pth) on images rendered by the "
                "simulator's ray caster, both cameras in one batch, median-depth 3D lift")
    tracker_text = f' with {", ".join(args.tracker_param)}' if args.tracker_param else ''
    which = {'sim': sim_text, 'cnn': cnn_text, 'both': f'{cnn_text}; and {sim_text}'}[args.detector]
    header = (f'Table 1 (reproduced offline): {args.trials} trials, {sum(s.frames for s in specs)} frames per '
              f'detector configuration, seeds {args.seed}..{args.seed + args.trials - 1}. Detector: {which}. '
              f'Tracker: config/tracker.yaml{tracker_text}. Matching: 1 m in the map ground plane.')
    text = format_markdown(rows, header)
    if args.frag_causes:
        text += '\n\n' + format_frag_causes({c: _summed_causes(specs, d, tracker_config) for c, d in configs.items()})
    print(text)
    print(f'\n({elapsed:.1f} s)')
    if args.output:
        with open(args.output, 'w') as f:
            f.write((format_csv(rows) if args.output.endswith('.csv') else text) + '\n')
        print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
