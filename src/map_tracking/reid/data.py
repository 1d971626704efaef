"""Identity crops cut from the ground truth of MOTChallenge-layout sequences (ROS-free).

A sequence folder holds ``img1/%06d.jpg``, ``gt/gt.txt`` and optionally ``seqinfo.ini``. gt lines are
``frame,id,x,y,w,h,conf,...`` with either the MOT15 tail ``wx,wy,wz`` or the MOT16 tail ``class,visibility``.
Kept boxes: conf == 1 (MOT16/KITTI mark ignored boxes with 0), for MOT16 class 1 (pedestrian) and visibility
>= ``min_visibility``, height >= ``min_height`` pixels. Only identities with >= 2 kept crops are returned.

Crops are cut with ``context`` extra margin on every side (for the training's crop jitter; edge pixels are
replicated outside the image), resized to ``size`` (height, width) and kept as RGB uint8.
"""
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np

TRAIN_SEQUENCES = ('MOT16-09-half', 'MOT16-11-half', 'KITTI-17', 'TUD-Campus')
HELDOUT_SEQUENCES = ('PETS09-S2L1', 'TUD-Stadtmitte')


def default_data_root() -> str:
    """$MAP_TRACKING_DATA, else ../shared/data relative to the repository root."""
    env = os.environ.get('MAP_TRACKING_DATA')
    if env:
        return env
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__)))))
    return os.path.normpath(os.path.join(repo, '..', 'shared', 'data'))


def default_weights_path() -> str:
    """models/reid_mot.pt of the package source tree (the committed weights)."""
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__)))))
    return os.path.join(repo, 'models', 'reid_mot.pt')


@dataclass
class CropConfig:
    size: Tuple[int, int] = (128, 64)      # (height, width) of a stored crop, context included
    context: float = 0.0                    # extra margin per side, fraction of the box size
    min_height: float = 32.0                # pixels in the source image
    min_visibility: float = 0.5             # MOT16 visibility column
    max_per_identity: int = 0               # 0: all; else evenly spaced over the identity's frames
    frame_step: int = 1                     # use every n-th annotated frame of the sequence


@dataclass
class CropSet:
    """N crops with their identity labels (unique over sequences), sequence name and frame number."""
    crops: np.ndarray                       # (N, H, W, 3) uint8 RGB
    labels: np.ndarray                      # (N,) int64, 0..num_ids-1
    frames: np.ndarray                      # (N,) int64
    sequences: np.ndarray                   # (N,) str
    names: List[str] = field(default_factory=list)   # label -> '<sequence>:<gt id>'

    def __len__(self) -> int:
        return int(self.labels.size)

    @property
    def num_ids(self) -> int:
        return len(self.names)


def read_gt(path: str, cfg: CropConfig) -> np.ndarray:
    """Filtered gt rows as (M, 6) float: frame, id, x, y, w, h (x, y 1-based as in the file)."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f'ground truth file not found: {path}')
    gt = np.loadtxt(path, delimiter=',', ndmin=2)
    if gt.size == 0:
        return np.zeros((0, 6))
    if gt.shape[1] < 7:
        raise ValueError(f'{path}: expected >= 7 comma-separated columns (frame,id,x,y,w,h,conf,...), '
                         f'got {gt.shape[1]}')
    keep = gt[:, 6] == 1
    # MOT16 layout: column 7 is an integer class, column 8 a visibility in [0, 1] (MOT15: world coordinates)
    if gt.shape[1] == 9:
        keep &= (gt[:, 7] == 1) & (gt[:, 8] >= cfg.min_visibility)
    keep &= (gt[:, 5] >= cfg.min_height) & (gt[:, 4] >= 2)
    return gt[keep, :6]


def cut_crop(image: np.ndarray, box: Sequence[float], size: Tuple[int, int], context: float = 0.0) -> np.ndarray:
    """Crop box (x, y, w, h; 0-based pixels) plus a margin, replicated edges outside the image, resized."""
    x, y, w, h = (float(v) for v in box)
    x0, y0 = x - context * w, y - context * h
    x1, y1 = x + w * (1 + context), y + h * (1 + context)
    ih, iw = image.shape[:2]
    ix0, iy0 = int(np.floor(x0)), int(np.floor(y0))
    ix1, iy1 = max(int(np.ceil(x1)), ix0 + 1), max(int(np.ceil(y1)), iy0 + 1)
    pad = (max(0, -iy0), max(0, iy1 - ih), max(0, -ix0), max(0, ix1 - iw))
    cx0, cy0 = min(max(ix0, 0), iw - 1), min(max(iy0, 0), ih - 1)
    part = image[cy0:max(min(iy1, ih), cy0 + 1), cx0:max(min(ix1, iw), cx0 + 1)]
    if any(pad):
        part = cv2.copyMakeBorder(part, pad[0], pad[1], pad[2], pad[3], cv2.BORDER_REPLICATE)
    return cv2.resize(part, (size[1], size[0]), interpolation=cv2.INTER_AREA)


def _evenly(n: int, k: int) -> np.ndarray:
    return np.arange(n) if k <= 0 or n <= k else np.round(np.linspace(0, n - 1, k)).astype(int)


def identity_rows(seq_dir: str, cfg: CropConfig) -> np.ndarray:
    """The filtered gt rows (frame, id, x, y, w, h) of one sequence that ``load_sequence`` cuts: identities
    with >= 2 rows, at most ``max_per_identity`` each, sorted by frame then id."""
    gt = read_gt(os.path.join(seq_dir, 'gt', 'gt.txt'), cfg)
    if cfg.frame_step > 1:
        frames_all = np.unique(gt[:, 0])
        gt = gt[np.isin(gt[:, 0], frames_all[::cfg.frame_step])]
    rows = []
    for pid in np.unique(gt[:, 1]):
        r = gt[gt[:, 1] == pid]
        if len(r) < 2:
            continue
        r = r[np.argsort(r[:, 0])]
        rows.append(r[_evenly(len(r), cfg.max_per_identity)])
    if not rows:
        return np.zeros((0, 6))
    rows = np.concatenate(rows)
    return rows[np.lexsort((rows[:, 1], rows[:, 0]))]


def cut_rows(seq_dir: str, rows: np.ndarray, cfg: CropConfig) -> np.ndarray:
    """The crops (N, H, W, 3) uint8 RGB of gt rows (frame, id, x, y, w, h; x, y 1-based) from img1/."""
    h, w = cfg.size
    crops = np.zeros((len(rows), h, w, 3), np.uint8)
    img_dir = os.path.join(seq_dir, 'img1')
    for frame in np.unique(rows[:, 0]):
        path = os.path.join(img_dir, '%06d.jpg' % int(frame))
        bgr = cv2.imread(path, cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f'image not found or unreadable: {path}')
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        for i in np.nonzero(rows[:, 0] == frame)[0]:
            x, y, bw, bh = rows[i, 2:6]
            crops[i] = cut_crop(rgb, (x - 1, y - 1, bw, bh), cfg.size, cfg.context)
    return crops


def load_sequence(seq_dir: str, cfg: CropConfig) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(crops, gt ids, frames) of one sequence, identities with >= 2 crops only."""
    rows = identity_rows(seq_dir, cfg)
    return cut_rows(seq_dir, rows, cfg), rows[:, 1].astype(np.int64), rows[:, 0].astype(np.int64)


def load_crops(mot_root: str, sequences: Sequence[str], cfg: Optional[CropConfig] = None) -> CropSet:
    """Crops of several sequences; labels are renumbered 0..K-1 over (sequence, gt id)."""
    cfg = cfg or CropConfig()
    parts, names = [], []
    for seq in sequences:
        seq_dir = os.path.join(mot_root, seq)
        if not os.path.isdir(seq_dir):
            raise FileNotFoundError(f'sequence folder not found: {seq_dir}')
        crops, ids, frames = load_sequence(seq_dir, cfg)
        uniq, inv = np.unique(ids, return_inverse=True)
        parts.append((crops, inv + len(names), frames, np.full(len(ids), seq)))
        names += [f'{seq}:{int(u)}' for u in uniq]
    h, w = cfg.size
    if not parts:
        return CropSet(np.zeros((0, h, w, 3), np.uint8), np.zeros(0, np.int64), np.zeros(0, np.int64),
                       np.zeros(0, str), [])
    return CropSet(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]).astype(np.int64),
                   np.concatenate([p[2] for p in parts]), np.concatenate([p[3] for p in parts]), names)


def sim_identity_crops(worlds: int, seed: int, cfg: Optional[CropConfig] = None, people: int = 6,
                       frames_per_world: int = 12, dt: float = 0.6, min_visible: float = 0.6,
                       cameras: Sequence[str] = ('front', 'back')) -> CropSet:
    """Identity crops of simulator people: worlds seeded seed, seed+1, ...; one identity per (world, person).

    Each world renders `frames_per_world` instants `dt` s apart on every camera; a person is cut where at
    least `min_visible` of its body is seen and its box is at least cfg.min_height pixels tall. The same
    person seen by the front and by the back camera is one identity (the cross-camera case the tracker needs).
    """
    from map_tracking.sim.simulator import SimConfig, Simulator
    cfg = cfg or CropConfig()
    crops, labels, frames, seqs, names = [], [], [], [], []
    index: Dict[Tuple[int, int], int] = {}
    for w in range(worlds):
        sc = SimConfig(seed=seed + w)
        sc.people.count = people
        sim = Simulator(sc)
        for k in range(frames_per_world):
            t = 1.0 + k * dt
            for cam in cameras:
                fr = sim.render(cam, t)
                for o in fr.objects:
                    if o.label != 'person' or o.visible_fraction < min_visible or o.y2 - o.y1 < cfg.min_height:
                        continue
                    key = (seed + w, int(o.id))
                    if key not in index:
                        index[key] = len(names)
                        names.append(f'sim{key[0]}:{key[1]}')
                    crops.append(cut_crop(fr.color, (o.x1, o.y1, o.x2 - o.x1, o.y2 - o.y1), cfg.size, cfg.context))
                    labels.append(index[key])
                    frames.append(k)
                    seqs.append(f'sim{seed + w}')
    h, wd = cfg.size
    out = CropSet(np.stack(crops) if crops else np.zeros((0, h, wd, 3), np.uint8), np.asarray(labels, np.int64),
                  np.asarray(frames, np.int64), np.asarray(seqs, str), names)
    return drop_single_crop_identities(out)


def drop_single_crop_identities(cs: CropSet) -> CropSet:
    """The identities with >= 2 crops, relabelled 0..K-1 in their order."""
    counts = np.bincount(cs.labels, minlength=cs.num_ids) if len(cs) else np.zeros(cs.num_ids, int)
    keep_ids = np.nonzero(counts >= 2)[0]
    remap = np.full(cs.num_ids, -1, np.int64)
    remap[keep_ids] = np.arange(len(keep_ids))
    keep = remap[cs.labels] >= 0 if len(cs) else np.zeros(0, bool)
    return CropSet(cs.crops[keep], remap[cs.labels[keep]], cs.frames[keep], cs.sequences[keep],
                   [cs.names[i] for i in keep_ids])


def concat_crop_sets(*sets: CropSet) -> CropSet:
    """One crop set of several (labels offset so that identities stay distinct)."""
    sets = [s for s in sets if len(s)]
    if not sets:
        return CropSet(np.zeros((0, 1, 1, 3), np.uint8), np.zeros(0, np.int64), np.zeros(0, np.int64),
                       np.zeros(0, str), [])
    offsets = np.cumsum([0] + [s.num_ids for s in sets[:-1]])
    return CropSet(np.concatenate([s.crops for s in sets]),
                   np.concatenate([s.labels + o for s, o in zip(sets, offsets)]).astype(np.int64),
                   np.concatenate([s.frames for s in sets]), np.concatenate([s.sequences for s in sets]),
                   [n for s in sets for n in s.names])


def holdback_split(cs: CropSet, every: int) -> Tuple[CropSet, CropSet]:
    """(train, validation) of a crop set of *train* sequences: the identities whose gt id is a multiple of
    `every` are held back for validation. The split depends on the gt id alone (not on a seed, on the crop
    filter or on crop counts), so that every model trained with the same `every` is scored on the same
    identities and never saw them. every <= 0: (cs, empty set)."""
    if every <= 0:
        return cs, CropSet(cs.crops[:0], cs.labels[:0], cs.frames[:0], cs.sequences[:0], [])
    val_ids = [c for c, n in enumerate(cs.names) if int(float(n.rsplit(':', 1)[1])) % every == 0]
    is_val = np.isin(cs.labels, val_ids)

    def subset(mask: np.ndarray) -> CropSet:
        ids = np.unique(cs.labels[mask])
        remap = np.full(cs.num_ids, -1, np.int64)
        remap[ids] = np.arange(len(ids))
        return CropSet(cs.crops[mask], remap[cs.labels[mask]], cs.frames[mask], cs.sequences[mask],
                       [cs.names[i] for i in ids])
    return subset(~is_val), subset(is_val)
