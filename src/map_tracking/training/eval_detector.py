"""Detector evaluation: `rosrun map_tracking eval_detector` (no rospy).

AP@0.5 is the **COCO 101-point interpolated AP** at IoU 0.5 (pycocotools' AP50 definition, one class,
one "area all" range, up to ``max_dets`` per image): detections of all images sorted by score
(stable), each matched greedily to the unmatched ground-truth box of highest IoU >= 0.5; a detection
whose best match is an ignore box is neither TP nor FP; precision is made monotone (envelope from the
right) and sampled at the recall points 0, 0.01, ..., 1 (0 where the recall is never reached). It is
not the VOC all-point AP (reported alongside as ``ap_voc`` for comparison).

Scored sets: the *held-out* MOT sequences PETS09-S2L1 and TUD-Stadtmitte (every box of their gt is a
person), simulator renders from worlds seeded ``sim_seed`` .. (the training renders use seeds from
1000), and, with the same code, the public ``det/det.txt`` of the held-out sequences. The forward time
is measured at the input size used (batch 1, mean over frames, after 2 warm-up passes).
"""
import argparse
import json
import sys
import time
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from map_tracking.training.data import HELDOUT_SEQUENCES, Sample, data_root, load_sequence, read_det, sim_samples

IOU = 0.5
RECALL_POINTS = np.linspace(0.0, 1.0, 101)


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = np.asarray(a, np.float64).reshape(-1, 4)
    b = np.asarray(b, np.float64).reshape(-1, 4)
    ix1 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy1 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix2 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix2 - ix1, 0, None) * np.clip(iy2 - iy1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)


def match_image(dets: np.ndarray, scores: np.ndarray, gt: np.ndarray, ignore: Optional[np.ndarray] = None,
                iou_thr: float = IOU) -> np.ndarray:
    """Per detection (in the given order sorted by score, desc): 1 TP, 0 FP, -1 ignored."""
    order = np.argsort(-np.asarray(scores), kind='mergesort')
    res = np.zeros(len(order), np.int8)
    gt = np.asarray(gt, np.float64).reshape(-1, 4)
    ig = np.zeros((0, 4)) if ignore is None else np.asarray(ignore, np.float64).reshape(-1, 4)
    if len(order) == 0:
        return res
    iou_g = iou_matrix(dets, gt)
    iou_i = iou_matrix(dets, ig)
    used = np.zeros(len(gt), bool)
    for n, d in enumerate(order):
        if len(gt):
            cand = np.where(used, -1.0, iou_g[d])
            j = int(np.argmax(cand))
            if cand[j] >= iou_thr:
                used[j] = True
                res[d] = 1
                continue
        if len(ig) and iou_i[d].max() >= iou_thr:
            res[d] = -1
    return res


def average_precision(per_image: Sequence[Tuple[np.ndarray, np.ndarray, np.ndarray, Optional[np.ndarray]]],
                      iou_thr: float = IOU, max_dets: int = 100) -> Dict[str, float]:
    """per_image: (det boxes [N, 4], scores [N], gt boxes [M, 4], ignore boxes or None) -> AP (COCO 101) etc."""
    all_s, all_m, npos = [], [], 0
    for dets, scores, gt, ign in per_image:
        dets = np.asarray(dets, np.float64).reshape(-1, 4)
        scores = np.asarray(scores, np.float64).reshape(-1)
        if len(scores) > max_dets:
            top = np.argsort(-scores, kind='mergesort')[:max_dets]
            dets, scores = dets[top], scores[top]
        m = match_image(dets, scores, gt, ign, iou_thr)
        all_s.append(scores)
        all_m.append(m)
        npos += len(np.asarray(gt).reshape(-1, 4))
    s = np.concatenate(all_s) if all_s else np.zeros(0)
    m = np.concatenate(all_m) if all_m else np.zeros(0, np.int8)
    keep = m >= 0
    s, m = s[keep], m[keep]
    order = np.argsort(-s, kind='mergesort')
    tp = np.cumsum(m[order] == 1)
    fp = np.cumsum(m[order] == 0)
    if npos == 0:
        return {'ap': float('nan'), 'ap_voc': float('nan'), 'recall': float('nan'), 'num_gt': 0, 'num_det': int(len(s))}
    rec = tp / npos
    prec = tp / np.maximum(tp + fp, np.finfo(np.float64).eps)
    env = prec.copy()
    for i in range(len(env) - 2, -1, -1):
        env[i] = max(env[i], env[i + 1])
    q = np.zeros(len(RECALL_POINTS))
    if len(rec):
        idx = np.searchsorted(rec, RECALL_POINTS, side='left')
        ok = idx < len(rec)
        q[ok] = env[idx[ok]]
    # VOC (2010+) all-point AP, for comparison.
    mrec = np.concatenate([[0.0], rec, [1.0]])
    mpre = np.concatenate([[0.0], env, [0.0]])
    ch = np.nonzero(mrec[1:] != mrec[:-1])[0]
    ap_voc = float(np.sum((mrec[ch + 1] - mrec[ch]) * mpre[ch + 1]))
    return {'ap': float(q.mean()), 'ap_voc': ap_voc, 'recall': float(rec[-1]) if len(rec) else 0.0,
            'num_gt': int(npos), 'num_det': int(len(s))}


def eval_public(seq_dir, samples: List[Sample]) -> Dict[str, float]:
    det = read_det(f'{seq_dir}/det/det.txt')
    e = (np.zeros((0, 4)), np.zeros(0))
    per = []
    for smp in samples:
        f = int(smp.source.rsplit('/', 1)[1])
        b, s = det.get(f, e)
        per.append((b, s, smp.boxes, smp.ignore))
    return average_precision(per)


def eval_model(detector, samples: List[Sample]) -> Tuple[Dict[str, float], float]:
    """(AP dict, mean forward seconds per frame at the detector's input size)."""
    per, fwd = [], []
    for i, smp in enumerate(samples):
        img = smp.load_rgb()
        dets = detector.detect([img])[0]
        if i >= 2:
            fwd.append(detector.last_timing['inference'])
        b = np.array([d.box for d in dets], np.float64).reshape(-1, 4)
        s = np.array([d.score for d in dets], np.float64)
        per.append((b, s, smp.boxes, smp.ignore))
    return average_precision(per), (float(np.mean(fwd)) if fwd else float('nan'))


def forward_time(detector, input_size: int, reps: int = 10) -> float:
    import torch
    x = torch.zeros(1, 3, input_size, input_size)
    for _ in range(2):
        detector.forward(x)
    t0 = time.perf_counter()
    for _ in range(reps):
        detector.forward(x)
    return (time.perf_counter() - t0) / reps


def run(data: str = '', weights: Optional[str] = None, model: str = 'mobilenetv2', input_size: int = 256,
        sequences: Sequence[str] = HELDOUT_SEQUENCES, sim_frames: int = 100, sim_seed: int = 1,
        public: bool = True, step: int = 1, threads: int = 1, score_threshold: float = 0.01,
        runtime: str = 'eager', int8_model: Optional[str] = None, flip_test: bool = False) -> Dict:
    root = data_root(data)
    report: Dict = {'metric': 'AP@0.5, COCO 101-point interpolation (ap_voc: VOC all-point, for comparison)',
                    'sets': {}}
    detector = None
    if weights:
        from map_tracking.detection.centernet import CenterNetConfig, CenterNetDetector
        detector = CenterNetDetector(CenterNetConfig(model=model, weights=weights, input_size=input_size,
                                                     num_classes=1, score_threshold=score_threshold,
                                                     max_detections=100, num_threads=threads, runtime=runtime,
                                                     int8_model=int8_model, flip_test=flip_test))
        if detector.runtime_note:
            print(f'eval_detector: {detector.runtime_note}', file=sys.stderr)
        report.update(weights=weights, model=model, input_size=input_size, runtime=detector.runtime,
                      flip_test=flip_test,
                      forward_s_batch1=forward_time(detector, input_size), threads=threads)
    for seq in sequences:
        seq_dir = root / 'mot' / seq
        samples = load_sequence(seq_dir, step=step)
        entry = {'frames': len(samples)}
        if public:
            entry['public_det'] = eval_public(seq_dir, samples)
        if detector is not None:
            entry['model'], entry['model_forward_s'] = eval_model(detector, samples)
        report['sets'][seq] = entry
    if sim_frames > 0 and detector is not None:
        samples = sim_samples(sim_frames, sim_seed)
        entry = {'frames': len(samples)}
        entry['model'], entry['model_forward_s'] = eval_model(detector, samples)
        report['sets'][f'sim (seeds {sim_seed}..)'] = entry
    return report


def format_table(report: Dict) -> str:
    lines = [report['metric'], f'{"set":24s} {"frames":>6s} {"detections":12s} {"AP@0.5":>7s} {"VOC AP":>7s} '
                               f'{"recall":>6s} {"gt":>6s} {"dets":>6s}']
    for name, e in report['sets'].items():
        for key, lab in (('public_det', 'public det'), ('model', 'ours')):
            if key in e:
                r = e[key]
                lines.append(f'{name:24s} {e["frames"]:6d} {lab:12s} {r["ap"]:7.3f} {r["ap_voc"]:7.3f} '
                             f'{r["recall"]:6.3f} {r["num_gt"]:6d} {r["num_det"]:6d}')
    if 'forward_s_batch1' in report:
        size = report['input_size']
        flip = ', flip test' if report.get('flip_test') else ''
        lines.append(f'forward time ({report["model"]}, {report.get("runtime", "eager")}{flip}, input {size}x{size}, '
                     f'batch 1, {report["threads"]} CPU thread(s)): {1000 * report["forward_s_batch1"]:.1f} ms')
    return '\n'.join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description='AP@0.5 (COCO 101-point) of a CenterNet person detector and of the '
                                            'public detections on the held-out MOT sequences and sim renders')
    p.add_argument('--data', default='', help='shared data folder (default $MAP_TRACKING_DATA or ../shared/data)')
    p.add_argument('--weights', default=None, help='checkpoint (official layout); omit to score public det only')
    p.add_argument('--model', default='mobilenetv2')
    p.add_argument('--input-size', type=int, default=256)
    p.add_argument('--sequences', nargs='*', default=list(HELDOUT_SEQUENCES))
    p.add_argument('--sim-frames', type=int, default=100, help='simulator renders to score (0 = none)')
    p.add_argument('--sim-seed', type=int, default=1, help='first world seed (training uses 1000..)')
    p.add_argument('--step', type=int, default=1, help='use every step-th frame')
    p.add_argument('--threads', type=int, default=1)
    p.add_argument('--no-public', action='store_true')
    p.add_argument('--json', default='', help='also write the report here')
    p.add_argument('--runtime', default='eager', choices=('eager', 'torchscript', 'onnxruntime', 'onnxruntime_int8'),
                   help='forward-pass runtime (onnxruntime_int8: the int8 network beside the weights, or --int8-model)')
    p.add_argument('--int8-model', default=None, help='int8 network of quantize_detector (default: beside the weights)')
    p.add_argument('--flip-test', action='store_true',
                   help='each frame and its mirror image, heatmaps and sizes averaged (the detector\'s ~flip_test)')
    a = p.parse_args(argv)
    rep = run(a.data, a.weights, a.model, a.input_size, a.sequences, a.sim_frames, a.sim_seed,
              not a.no_public, a.step, a.threads, runtime=a.runtime, int8_model=a.int8_model,
              flip_test=a.flip_test)
    print(format_table(rep))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(rep, f, indent=1)
    return 0
