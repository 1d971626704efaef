"""Re-ID evaluation: rank-1 and mAP of an embedder on the identities of held-out sequences (ROS-free).

Protocol (per sequence): each identity's kept crops are sorted by frame; the first ``query_fraction`` of them
are its queries, the last ``gallery_fraction`` its gallery entries (the frames in between are dropped, so a
query never meets the near-copy of the next frame), at most ``max_per_side`` evenly spaced of each. The gallery
holds every identity's gallery entries. Gallery entries from the query's own frame are excluded from its
ranking (same-frame matches). Distance = cosine distance ``1 - dot`` of the unit embeddings, as the tracker's.
rank-1: fraction of queries whose nearest allowed gallery entry has their identity. mAP: mean over queries of
the average precision of the ranked allowed gallery (queries with no allowed positive are not counted).

``--val`` scores the same way a validation set built from *train* data only, to choose a model or a setting
without looking at the held-out sequences, per sequence and pooled, plus simulator identities of unseen worlds
(seeds 9000..). Its real identities are those the weights never saw (read from the weights file's meta):
- leave-one-sequence-out: every identity of a train sequence the training left out
  (``train_reid --sequences`` without it): an unseen scene, camera and lighting, as the held-out sequences are;
- held-back identities (``train_reid --holdback N``, ``reid.data.holdback_split``) of the sequences it trained
  on: unseen people in seen scenes -- an easier test, which over-rates the network against the histogram
  (measured: +4.8 rank-1 points on it where the held-out sequences gave -11).
"""
import time
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from map_tracking.reid.data import CropSet


@dataclass
class SplitConfig:
    query_fraction: float = 0.4
    gallery_fraction: float = 0.4
    max_per_side: int = 10


def query_gallery_split(labels: np.ndarray, frames: np.ndarray, cfg: SplitConfig) -> Tuple[np.ndarray, np.ndarray]:
    """Indices (query, gallery) of a crop set, split per identity by frame order."""
    if not (0 < cfg.query_fraction and 0 < cfg.gallery_fraction and cfg.query_fraction + cfg.gallery_fraction <= 1):
        raise ValueError(f'query_fraction and gallery_fraction must be > 0 with sum <= 1, got '
                         f'{cfg.query_fraction}, {cfg.gallery_fraction}')
    q, g = [], []
    for pid in np.unique(labels):
        ix = np.nonzero(labels == pid)[0]
        ix = ix[np.argsort(frames[ix], kind='stable')]
        n = len(ix)
        nq = max(1, int(np.floor(n * cfg.query_fraction)))
        ng = max(1, int(np.floor(n * cfg.gallery_fraction)))
        if n < 2:
            continue
        qi, gi = ix[:nq], ix[n - ng:]
        if cfg.max_per_side > 0:
            qi = qi[np.unique(np.round(np.linspace(0, len(qi) - 1, min(len(qi), cfg.max_per_side))).astype(int))]
            gi = gi[np.unique(np.round(np.linspace(0, len(gi) - 1, min(len(gi), cfg.max_per_side))).astype(int))]
        q.append(qi)
        g.append(gi)
    if not q:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(q), np.concatenate(g)


def rank1_map(dist: np.ndarray, q_labels: np.ndarray, g_labels: np.ndarray,
              exclude: Optional[np.ndarray] = None) -> Dict[str, float]:
    """rank-1 and mAP from a (Q, G) distance matrix; exclude: (Q, G) bool, True = not ranked for that query."""
    dist = np.asarray(dist, np.float64)
    if dist.shape != (len(q_labels), len(g_labels)):
        raise ValueError(f'distance matrix {dist.shape} does not match {len(q_labels)} queries x '
                         f'{len(g_labels)} gallery entries')
    hits, aps = [], []
    for i in range(len(q_labels)):
        allowed = np.ones(len(g_labels), bool) if exclude is None else ~exclude[i]
        d, gl = dist[i, allowed], g_labels[allowed]
        match = gl[np.argsort(d, kind='stable')] == q_labels[i]
        if not match.any():
            continue
        hits.append(bool(match[0]))
        ranks = np.nonzero(match)[0] + 1
        aps.append(float(np.mean(np.arange(1, len(ranks) + 1) / ranks)))
    return {'rank1': float(np.mean(hits)) if hits else float('nan'),
            'mAP': float(np.mean(aps)) if aps else float('nan'), 'queries': len(hits)}


def evaluate_embedder(embedder, crops: CropSet, cfg: SplitConfig) -> Dict[str, float]:
    """Metrics of one embedder on one crop set (usually one sequence), plus the embedding time per crop."""
    qi, gi = query_gallery_split(crops.labels, crops.frames, cfg)
    t0 = time.perf_counter()
    emb = embedder.embed([crops.crops[i] for i in np.concatenate([qi, gi])])
    dt = time.perf_counter() - t0
    out = _score(emb[:len(qi)], emb[len(qi):], crops, qi, gi)
    out['ms_per_crop'] = 1000.0 * dt / max(1, len(qi) + len(gi))
    return out


def evaluate_features(features: np.ndarray, crops: CropSet, cfg: SplitConfig) -> Dict[str, float]:
    """Metrics of precomputed embeddings, one row per crop of ``crops`` (unit-normalised here)."""
    features = np.asarray(features, np.float64)
    features = features / np.maximum(np.linalg.norm(features, axis=1, keepdims=True), 1e-12)
    qi, gi = query_gallery_split(crops.labels, crops.frames, cfg)
    out = _score(features[qi], features[gi], crops, qi, gi)
    out['ms_per_crop'] = float('nan')
    return out


def _score(eq: np.ndarray, eg: np.ndarray, crops: CropSet, qi: np.ndarray, gi: np.ndarray) -> Dict[str, float]:
    dist = 1.0 - eq @ eg.T
    same_frame = ((crops.frames[qi][:, None] == crops.frames[gi][None, :])
                  & (crops.sequences[qi][:, None] == crops.sequences[gi][None, :]))
    out = rank1_map(dist, crops.labels[qi], crops.labels[gi], same_frame)
    out.update({'identities': int(len(np.unique(crops.labels[qi]))), 'gallery': int(len(gi))})
    return out


def reference_feature_set(seq_dir: str, features_path: str, cfg, min_iou: float = 0.5
                          ) -> Tuple[CropSet, np.ndarray]:
    """The identity crops of a sequence that a detection with a precomputed feature covers, and those features.

    ``features_path``: a .npy of rows = the 10 MOT detection columns (frame, -1, x, y, w, h, score, ...) followed
    by a feature (``deepsort_features/`` of the data: DeepSORT's mars-small128, trained on the 1261 identities
    of MARS). Each frame's gt identity rows (as ``load_crops`` keeps them) are matched one-to-one to its
    detections by IoU (Hungarian, IoU >= ``min_iou``); identities left with < 2 matched rows are dropped. The
    crops are cut from the matched detections' boxes, so every embedder can be scored on exactly the crops the
    precomputed features describe."""
    import os

    from scipy.optimize import linear_sum_assignment

    from map_tracking.evaluation.similarity import box_iou
    from map_tracking.reid.data import cut_rows, identity_rows
    if not os.path.isfile(features_path):
        raise FileNotFoundError(f'feature file not found: {features_path}')
    det = np.load(features_path)
    if det.ndim != 2 or det.shape[1] < 11:
        raise ValueError(f'{features_path}: expected rows of 10 MOT columns + a feature, got shape {det.shape}')
    rows = identity_rows(seq_dir, cfg)
    feat_of_row = np.full(len(rows), -1)
    for frame in np.unique(rows[:, 0]):
        ri = np.nonzero(rows[:, 0] == frame)[0]
        di = np.nonzero(det[:, 0] == frame)[0]
        if not len(di):
            continue
        iou = box_iou(rows[ri, 2:6], det[di, 2:6])
        r, c = linear_sum_assignment(-iou)
        ok = iou[r, c] >= min_iou
        feat_of_row[ri[r[ok]]] = di[c[ok]]
    keep = feat_of_row >= 0
    ids, counts = np.unique(rows[keep, 1], return_counts=True)
    keep &= np.isin(rows[:, 1], ids[counts >= 2])
    rows, feat_of_row = rows[keep], feat_of_row[keep]
    uniq, labels = np.unique(rows[:, 1], return_inverse=True)
    name = os.path.basename(os.path.normpath(seq_dir))
    rows = rows.copy()
    rows[:, 2:6] = det[feat_of_row, 2:6]   # the detection's box: the crop the reference feature was cut from
    crops = CropSet(cut_rows(seq_dir, rows, cfg), labels.astype(np.int64), rows[:, 0].astype(np.int64),
                    np.full(len(rows), name), [f'{name}:{int(u)}' for u in uniq])
    return crops, det[feat_of_row, 10:]


def pooled_rows(rows: List[Tuple[str, str, Dict[str, float]]], label: str = 'all held-out'
                ) -> List[Tuple[str, str, Dict[str, float]]]:
    """Per embedder, the metrics over every query of every sequence (each ranked in its own sequence's
    gallery): means weighted by the sequences' query counts."""
    out = []
    for name in dict.fromkeys(n for _, n, _ in rows):
        ms = [m for _, n, m in rows if n == name]
        q = sum(m['queries'] for m in ms)
        if not q:
            continue
        out.append((label, name, {
            'identities': sum(m['identities'] for m in ms), 'queries': q, 'gallery': sum(m['gallery'] for m in ms),
            'rank1': sum(m['rank1'] * m['queries'] for m in ms) / q,
            'mAP': sum(m['mAP'] * m['queries'] for m in ms) / q,
            'ms_per_crop': sum(m['ms_per_crop'] * m['queries'] for m in ms) / q}))
    return out


def format_table(rows: List[Tuple[str, str, Dict[str, float]]]) -> str:
    lines = [f"{'sequence':<22} {'embedder':<10} {'ids':>4} {'queries':>7} {'gallery':>7} {'rank-1':>7} "
             f"{'mAP':>7} {'ms/crop':>8}"]
    for seq, name, m in rows:
        lines.append(f"{seq:<22} {name:<10} {m['identities']:>4} {m['queries']:>7} {m['gallery']:>7} "
                     f"{m['rank1']:>7.3f} {m['mAP']:>7.3f} {m['ms_per_crop']:>8.2f}")
    return '\n'.join(lines)


def main(argv=None) -> int:
    import argparse
    import os
    import sys

    from map_tracking.detection.embedding import CnnEmbedder, HistogramEmbedder
    from map_tracking.reid.data import (HELDOUT_SEQUENCES, CropConfig, default_data_root, default_weights_path,
                                        load_crops)
    d = SplitConfig()
    p = argparse.ArgumentParser(prog='eval_reid', description=(
        'rank-1 / mAP of the re-ID CNN and of the colour-histogram fallback on the identities of the held-out '
        'MOT sequences (query = first frames of each identity, gallery = last frames).'))
    p.add_argument('--data', default=default_data_root(), help='data root holding mot/ (default %(default)s)')
    p.add_argument('--sequences', nargs='*', default=list(HELDOUT_SEQUENCES), help='held-out sequences (none: sim only)')
    p.add_argument('--weights', default=default_weights_path(),
                   help='CnnEmbedder weights, "" to skip the CNN (default %(default)s)')
    p.add_argument('--query-fraction', type=float, default=d.query_fraction)
    p.add_argument('--gallery-fraction', type=float, default=d.gallery_fraction)
    p.add_argument('--max-per-side', type=int, default=d.max_per_side, help='crops per identity and side')
    p.add_argument('--min-visibility', type=float, default=CropConfig().min_visibility,
                   help='MOT16 visibility a scored crop needs (MOT15 layouts carry none: every box counts; '
                        'default %(default)s)')
    p.add_argument('--threads', type=int, default=1, help='torch CPU threads (default %(default)s)')
    p.add_argument('--sim-worlds', type=int, default=None,
                   help='also score simulator identities of this many worlds (a validation set: training uses '
                        'seeds 5000..; default 0 = none, 12 with --val)')
    p.add_argument('--sim-seed', type=int, default=9000, help='first world seed of --sim-worlds (default %(default)s)')
    p.add_argument('--val', action='store_true',
                   help='score the validation set instead: the train-sequence identities the weights were not '
                        'trained on (train_reid --holdback) and, unless --sim-worlds says otherwise, 12 unseen '
                        'simulator worlds')
    p.add_argument('--holdback', type=int, default=0,
                   help='--val: the --holdback of the training (default: read from the weights file)')
    p.add_argument('--flip', action='store_true',
                   help='score the CNN both with and without flip averaging (rows cnn, cnn+flip; CnnEmbedder '
                        'flip_average); default: only as the weights file says')
    p.add_argument('--reference-features', default='',
                   help='folder of <sequence>.npy precomputed detection features (the data\'s deepsort_features: '
                        'DeepSORT\'s MARS-trained mars-small128): for each scored sequence that has one, also score '
                        'them and every embedder on the identity crops a detection covers (rows "<seq> ∩ det")')
    p.add_argument('--json', help='also write the metrics to this file')
    a = p.parse_args(argv)
    if a.val and a.reference_features:
        p.error('--reference-features scores every identity of a sequence: not a --val set')
    import torch
    torch.set_num_threads(a.threads)
    split = SplitConfig(a.query_fraction, a.gallery_fraction, a.max_per_side)
    embedders = [('histogram', HistogramEmbedder())]
    if a.weights:
        try:
            cnn = CnnEmbedder(a.weights)   # as the weights file asks (what the tracker gets)
            cnns = [cnn] + ([CnnEmbedder(a.weights, flip_average=not cnn.flip_average)] if a.flip else [])
            cnns.sort(key=lambda e: e.flip_average)
            embedders[:0] = [('cnn+flip' if e.flip_average else 'cnn', e) for e in cnns]
        except (FileNotFoundError, ValueError) as e:
            print(f'eval_reid: {e}', file=sys.stderr)
            return 2
    if a.val:
        from map_tracking.reid.data import TRAIN_SEQUENCES, holdback_split
        meta = (torch.load(a.weights, map_location='cpu').get('meta') or {}) if a.weights else {}
        every = a.holdback or int(meta.get('holdback', 0) or 0)
        trained_on = set(meta.get('sequences', TRAIN_SEQUENCES))
        if a.sequences == list(HELDOUT_SEQUENCES):
            a.sequences = list(TRAIN_SEQUENCES)
        bad = sorted(set(a.sequences) & set(HELDOUT_SEQUENCES))
        if bad:
            p.error(f'--val: {", ".join(bad)} are held-out sequences, not validation data')
        if every <= 0:   # only the left-out sequences have unseen identities
            a.sequences = [s for s in a.sequences if s not in trained_on]
        if not a.sequences:
            print('eval_reid: --val needs weights trained without some train sequence (train_reid --sequences) '
                  'or with train_reid --holdback N: these saw every identity of the train sequences',
                  file=sys.stderr)
            return 2
    if a.sim_worlds is None:
        a.sim_worlds = 12 if a.val else 0
    rows = []
    sim_rows = []
    if a.sim_worlds > 0:
        from map_tracking.reid.data import sim_identity_crops
        sim = sim_identity_crops(a.sim_worlds, a.sim_seed, CropConfig())
        for name, emb in embedders:
            sim_rows.append((f'sim {a.sim_seed}+{a.sim_worlds}', name, evaluate_embedder(emb, sim, split)))
    for seq in a.sequences:
        try:
            crops = load_crops(os.path.join(a.data, 'mot'), [seq], CropConfig(min_visibility=a.min_visibility))
            if a.val and seq in trained_on:
                crops = holdback_split(crops, every)[1]
        except (FileNotFoundError, ValueError) as e:
            print(f'eval_reid: {e}', file=sys.stderr)
            return 2
        for name, emb in embedders:
            rows.append((seq, name, evaluate_embedder(emb, crops, split)))
    if len(a.sequences) > 1:
        rows += pooled_rows(rows, 'all validation' if a.val else 'all held-out')
    for seq in a.sequences if a.reference_features else []:
        path = os.path.join(a.reference_features, f'{seq}.npy')
        if not os.path.isfile(path):
            print(f'eval_reid: no reference features for {seq} ({path})', file=sys.stderr)
            continue
        try:
            ref_crops, feats = reference_feature_set(os.path.join(a.data, 'mot', seq), path,
                                                     CropConfig(min_visibility=a.min_visibility))
        except (FileNotFoundError, ValueError) as e:
            print(f'eval_reid: {e}', file=sys.stderr)
            return 2
        rows.append((f'{seq} ∩ det', 'reference', evaluate_features(feats, ref_crops, split)))
        for name, emb in embedders:
            rows.append((f'{seq} ∩ det', name, evaluate_embedder(emb, ref_crops, split)))
    rows += sim_rows
    print(format_table(rows))
    if a.weights:
        import numpy as np
        batch = [np.random.default_rng(0).integers(0, 256, (160, 70, 3), dtype=np.uint8) for _ in range(32)]
        cnn.embed(batch[:4])
        t = []
        for _ in range(5):
            t0 = time.perf_counter()
            cnn.embed(batch)
            t.append(time.perf_counter() - t0)
        print(f'CNN inference: {1000 * np.median(t):.1f} ms per batch of 32 crops (median of 5, '
              f'{a.threads} thread(s), resize included)')
    if a.json:
        import json
        with open(a.json, 'w') as f:
            json.dump([{'sequence': s, 'embedder': n, **m} for s, n, m in rows], f, indent=1)
    return 0
