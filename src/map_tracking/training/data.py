"""Training / evaluation samples: MOTChallenge sequences and simulator renders (no rospy).

A ``Sample`` is one image with its person boxes (x1, y1, x2, y2 in image pixels, float32 [N, 4]) and
optional ``ignore`` boxes (people too occluded to require, used only by the evaluation).

MOT ground-truth filtering (``read_gt``):
- MOT16 lines ``frame,id,x,y,w,h,conf,class,visibility``: a box is a person to detect when conf == 1
  (the "considered" flag), class == 1 (pedestrian) and visibility >= ``min_visibility``; pedestrians
  below that visibility and classes 2 (person on vehicle), 7 (static person) become ignore boxes;
  other classes (vehicles, distractors, reflections, occluders) are dropped.
- MOT15 lines ``frame,id,x,y,w,h,conf,wx,wy,wz``: every box with conf != 0 is a person (no class or
  visibility columns exist).

The split (data README): train on ``TRAIN_SEQUENCES``, report on ``HELDOUT_SEQUENCES`` only.
"""
import configparser
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

TRAIN_SEQUENCES = ('MOT16-09-half', 'MOT16-11-half', 'KITTI-17', 'TUD-Campus')
HELDOUT_SEQUENCES = ('PETS09-S2L1', 'TUD-Stadtmitte')
MOT16_PEDESTRIAN = 1
MOT16_IGNORE_CLASSES = (2, 7)   # person on vehicle, static person: neither required nor a false positive


@dataclass
class Sample:
    boxes: np.ndarray                       # [N, 4] float32 x1, y1, x2, y2, pixels
    image_path: Optional[str] = None        # read with cv2 (BGR on disk) -> RGB
    image: Optional[np.ndarray] = None      # or in memory, RGB uint8 H x W x 3
    ignore: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float32))
    source: str = ''                        # e.g. 'TUD-Campus/000001' or 'sim/seed1000/front/1.50'

    def load_rgb(self) -> np.ndarray:
        if self.image is not None:
            return self.image
        import cv2
        img = cv2.imread(self.image_path, cv2.IMREAD_COLOR)
        if img is None:
            raise IOError(f'cannot read image {self.image_path!r}')
        return np.ascontiguousarray(img[:, :, ::-1])


def repo_root() -> Path:
    return Path(__file__).resolve().parents[3]


def data_root(path: Optional[str] = None) -> Path:
    """The shared data folder: `path`, else $MAP_TRACKING_DATA, else ../shared/data from the repo root."""
    if path:
        return Path(path)
    env = os.environ.get('MAP_TRACKING_DATA')
    if env:
        return Path(env)
    return repo_root().parent / 'shared' / 'data'


def read_seqinfo(seq_dir) -> Dict[str, str]:
    p = Path(seq_dir) / 'seqinfo.ini'
    if not p.is_file():
        raise FileNotFoundError(f'{p} not found: not a MOTChallenge sequence folder')
    cp = configparser.ConfigParser()
    cp.read(p)
    return {k: v.strip() for k, v in cp['Sequence'].items()}


def _rows(path) -> np.ndarray:
    rows = np.loadtxt(path, delimiter=',', ndmin=2, dtype=np.float64)
    if rows.size == 0:
        return np.zeros((0, 10))
    if rows.shape[1] < 7:
        raise ValueError(f'{path}: expected >= 7 comma-separated columns (frame,id,x,y,w,h,conf,...), '
                         f'got {rows.shape[1]}')
    return rows


def _xywh_to_xyxy(r: np.ndarray) -> np.ndarray:
    return np.stack([r[:, 2], r[:, 3], r[:, 2] + r[:, 4], r[:, 3] + r[:, 5]], 1).astype(np.float32)


def read_gt(path, min_visibility: float = 0.25) -> Dict[int, Tuple[np.ndarray, np.ndarray]]:
    """gt.txt -> {frame: (person boxes [N, 4], ignore boxes [M, 4])} (see the module doc for the rules)."""
    rows = _rows(path)
    mot16 = rows.shape[1] == 9
    out: Dict[int, Tuple[List, List]] = {}
    for r in rows:
        f = int(r[0])
        keep = ign = False
        if mot16:
            cls, vis = int(r[7]), float(r[8])
            if int(r[6]) == 1 and cls == MOT16_PEDESTRIAN:
                keep, ign = vis >= min_visibility, vis < min_visibility
            elif cls in MOT16_IGNORE_CLASSES or cls == MOT16_PEDESTRIAN:
                ign = True
        else:
            keep = r[6] != 0
        if keep or ign:
            out.setdefault(f, ([], []))[0 if keep else 1].append(r)
    res = {}
    for f, (k, i) in out.items():
        res[f] = (_xywh_to_xyxy(np.array(k).reshape(-1, rows.shape[1])),
                  _xywh_to_xyxy(np.array(i).reshape(-1, rows.shape[1])))
    return res


def read_det(path) -> Dict[int, Tuple[np.ndarray, np.ndarray]]:
    """det.txt (public detections) -> {frame: (boxes [N, 4], scores [N])}."""
    rows = _rows(path)
    out: Dict[int, Tuple[np.ndarray, np.ndarray]] = {}
    for f in np.unique(rows[:, 0]).astype(int):
        r = rows[rows[:, 0] == f]
        out[int(f)] = (_xywh_to_xyxy(r), r[:, 6].astype(np.float32))
    return out


def sequence_frames(seq_dir) -> List[Tuple[int, str]]:
    """(frame number, image path) of every image present, sorted (half sequences keep frame numbers)."""
    info = read_seqinfo(seq_dir)
    img_dir = Path(seq_dir) / info.get('imdir', 'img1')
    ext = info.get('imext', '.jpg')
    if not img_dir.is_dir():
        raise FileNotFoundError(f'{img_dir} not found')
    frames = []
    for p in img_dir.iterdir():
        if p.suffix == ext and p.stem.isdigit():
            frames.append((int(p.stem), str(p)))
    return sorted(frames)


def load_sequence(seq_dir, min_visibility: float = 0.25, step: int = 1) -> List[Sample]:
    """Every `step`-th image of a sequence with its gt boxes (frames without gt give empty boxes)."""
    seq_dir = Path(seq_dir)
    gt_path = seq_dir / 'gt' / 'gt.txt'
    if not gt_path.is_file():
        raise FileNotFoundError(f'{gt_path} not found: sequence without ground truth')
    gt = read_gt(gt_path, min_visibility)
    empty = np.zeros((0, 4), np.float32)
    out = []
    for f, path in sequence_frames(seq_dir)[::max(1, int(step))]:
        boxes, ign = gt.get(f, (empty, empty))
        out.append(Sample(boxes=boxes, ignore=ign, image_path=path, source=f'{seq_dir.name}/{f:06d}'))
    return out


def mot_samples(root, sequences: Sequence[str] = TRAIN_SEQUENCES, min_visibility: float = 0.25,
                step: int = 1) -> List[Sample]:
    """Samples of several sequences under root/mot (root: the shared data folder)."""
    mot = Path(root) / 'mot'
    out = []
    for s in sequences:
        if not (mot / s).is_dir():
            raise FileNotFoundError(f'sequence {s!r} not found under {mot}')
        out += load_sequence(mot / s, min_visibility, step)
    return out


@dataclass(frozen=True)
class SimViews:
    """Where the training renders' cameras are and how many people they see, drawn per world (seeded by the
    world's seed): the real sequences have cameras high up and pitched down, small far people and crowds,
    which the robot's level 0.82 m cameras in a hallway never show."""
    height: Tuple[float, float] = (0.82, 0.82)     # m, camera height above the floor, uniform
    pitch_deg: Tuple[float, float] = (0.0, 0.0)    # degrees down, uniform
    people: Tuple[int, int] = (6, 6)               # people in the world, uniform integer
    max_range: float = 6.0                          # m: people farther are not ground truth (nor ignore boxes)
    world_length: float = 14.0                      # m, hallway size: room for far people
    world_width: float = 5.0


# level: the robot's cameras (the renders of the shipped weights); varied: high, pitched cameras, crowds, far
SIM_VIEWS = {'level': SimViews(),
             'varied': SimViews(height=(0.8, 4.5), pitch_deg=(0.0, 35.0), people=(4, 30), max_range=20.0,
                                world_length=30.0, world_width=12.0)}


def sim_samples(count: int, seed: int, min_visible: float = 0.3, people: int = 6,
                cameras: Sequence[str] = ('front', 'back'), dt: float = 0.7,
                views: Optional[SimViews] = None, surfaces: bool = False) -> List[Sample]:
    """`count` simulator renders (RGB in memory) with person boxes from the per-camera ground truth.

    Objects with visible_fraction >= min_visible are people to detect; less visible ones (but > 0) are
    ignore boxes. Renders come from worlds seeded seed, seed+1, ... (10 frames each, `dt` s apart, both
    cameras), so disjoint seed ranges give disjoint train/eval renders. `views` (SimViews) draws each world's
    camera height, pitch and people count and sets its size and range; None: level cameras, `people` people.
    `surfaces`: each world's wall, floor and ceiling colours and textures drawn too (sim.world.vary_surfaces).
    """
    from map_tracking.sim.simulator import SimConfig, Simulator
    from map_tracking.sim.world import vary_surfaces
    out: List[Sample] = []
    world = 0
    while len(out) < count:
        cfg = SimConfig(seed=seed + world)
        cfg.people.count = people
        if views is not None:
            rng = np.random.default_rng([seed + world, 7])
            height = float(rng.uniform(*views.height))
            pitch = math.radians(float(rng.uniform(*views.pitch_deg)))
            cfg.people.count = int(rng.integers(views.people[0], views.people[1] + 1))
            cfg.world.length, cfg.world.width = views.world_length, views.world_width
            cfg.world.wall_height = max(cfg.world.wall_height, height + 0.5)   # the camera below the ceiling
            for c in cfg.cameras:
                c.z, c.pitch, c.max_range = height, pitch, views.max_range
        if surfaces:
            cfg.world = vary_surfaces(cfg.world, np.random.default_rng([seed + world, 11]))
        sim = Simulator(cfg)
        for k in range(10):
            t = 1.0 + k * dt
            for cam in cameras:
                if len(out) >= count:
                    break
                fr = sim.render(cam, t)
                keep, ign = [], []
                for o in fr.objects:
                    if o.label != 'person' or o.x2 - o.x1 < 2 or o.y2 - o.y1 < 2:
                        continue
                    if o.visible_fraction >= min_visible:
                        keep.append((o.x1, o.y1, o.x2, o.y2))
                    elif o.visible_fraction > 0:
                        ign.append((o.x1, o.y1, o.x2, o.y2))
                out.append(Sample(boxes=np.array(keep, np.float32).reshape(-1, 4),
                                  ignore=np.array(ign, np.float32).reshape(-1, 4), image=fr.color,
                                  source=f'sim/seed{seed + world}/{cam}/{t:.2f}'))
        world += 1
    return out


def by_sequence(samples: Sequence[Sample]) -> Dict[str, List[Sample]]:
    """{sequence: its samples, in the given order}; the sequence is the first part of each sample's `source`."""
    groups: Dict[str, List[Sample]] = {}
    for smp in samples:
        groups.setdefault(smp.source.split('/')[0], []).append(smp)
    return groups


def mosaic_samples(samples: Sequence[Sample], grid: int = 2) -> List[Sample]:
    """Validation images of small, far real people: per sequence (the first part of `source`), one grid x grid
    mosaic (augment.mosaic) of frames i, i + n/grid², i + 2n/grid², ... for i < n/grid²: each frame (but the
    last n mod grid²) in one mosaic, with frames a quarter of the sequence apart rather than near-copies."""
    from map_tracking.training.augment import mosaic
    out = []
    cells = grid * grid
    for name, group in by_sequence(samples).items():
        n = len(group)
        if n < cells:
            continue
        step = n // cells
        for i in range(step):
            parts = [group[i + j * step] for j in range(cells)]
            img, boxes, ign = mosaic([(p.load_rgb(), p.boxes, p.ignore) for p in parts], grid)
            out.append(Sample(boxes=boxes, ignore=ign, image=img, source=f'{name}-mosaic{grid}/{i:06d}'))
    return out
