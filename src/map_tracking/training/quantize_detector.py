"""int8 static quantisation of a CenterNet detector for onnxruntime: `rosrun map_tracking quantize_detector`.

The fp32 network is exported from the weights (detection.onnx_backend), calibrated on frames of the *train*
MOT sequences (every ``calib_step``-th frame) and on simulator renders of training worlds (seeds from
``calib_sim_seed``), and quantised with onnxruntime's static quantiser (QDQ, int8 weights per channel,
uint8 activations). The output carries, as ONNX metadata, the digest of the weights it was made from and its
input size: the detector's ``~runtime: onnxruntime_int8`` loads it only for those weights and that size.

``--compare`` then scores torch (torchscript), onnxruntime fp32 and onnxruntime int8 side by side on a
*validation split of the train data*: the train sequences' frames between the calibration frames (offset
``calib_step // 2``) and renders of other worlds (seeds from ``val_sim_seed``). The shipped weights were
trained on all train frames, so that AP measures what quantisation loses, not how well the detector
generalises; the held-out sequences are for eval_detector, once, at the end. Never the held-out sequences
here: the code refuses them.
"""
import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from typing import Dict, List, Optional, Sequence

from map_tracking.training.data import HELDOUT_SEQUENCES, TRAIN_SEQUENCES, Sample, data_root, mot_samples, sim_samples

METHODS = ('minmax', 'entropy', 'percentile')


@dataclass
class QuantConfig:
    weights: str = 'models/centernet_mobilenetv2_person.pth'
    model: str = 'mobilenetv2'
    task: str = 'ctdet'
    input_size: int = 384
    out: str = ''                        # '' = centernet.int8_model_path(weights, input_size)
    data: str = ''                       # shared data folder ('' = $MAP_TRACKING_DATA or ../shared/data)
    sequences: Sequence[str] = TRAIN_SEQUENCES
    calib_step: int = 8                  # every calib_step-th frame of each train sequence calibrates
    calib_sim: int = 40                  # simulator renders in the calibration set
    calib_sim_seed: int = 1000           # the training renders' worlds (train_detector's sim_seed)
    method: str = 'minmax'               # minmax | entropy | percentile (99.999)
    per_channel: bool = True
    reduce_range: bool = True            # 7-bit weights (u8s8 saturation on AVX2 without VNNI; chosen on validation)
    weight_type: str = 'int8'            # int8 (symmetric) | uint8 (asymmetric: the u8u8 kernels, no saturation)
    # Keep the heads' last convolutions (1x1 to the heatmap, size and offset) in fp32: they are a sliver of the
    # compute, and quantising them cost 0.031 AP on the validation split (docs/runtime.md).
    fp32_heads: bool = True
    fp32_depthwise: bool = False         # keep the depthwise (grouped) convolutions in fp32
    # Keep Relu/Clip as nodes. By default the quantiser removes them and lets the next QuantizeLinear's range
    # do the clipping, which a consumer left in fp32 has not got: exclusions force this on.
    keep_activations: bool = False
    threads: int = 0                     # onnxruntime/torch threads; 0 = all cores
    val_sim: int = 40                    # validation renders (--compare)
    val_sim_seed: int = 5000


def _sequence_frames(cfg: QuantConfig, seq: str) -> List[Sample]:
    return mot_samples(data_root(cfg.data), [seq], step=1)


def calibration_samples(cfg: QuantConfig) -> List[Sample]:
    """Every calib_step-th stored frame of each train sequence (by position: the half sequences' frame numbers
    skip) and calib_sim renders of the training worlds."""
    _refuse_heldout(cfg.sequences)
    out: List[Sample] = []
    for seq in cfg.sequences:
        out += _sequence_frames(cfg, seq)[::cfg.calib_step]
    if cfg.calib_sim > 0:
        out += sim_samples(cfg.calib_sim, cfg.calib_sim_seed)
    return out


def validation_samples(cfg: QuantConfig) -> Dict[str, List[Sample]]:
    """{set name: samples}: per train sequence the frames half-way between calibration frames, and renders of
    other worlds."""
    _refuse_heldout(cfg.sequences)
    sets: Dict[str, List[Sample]] = {}
    for seq in cfg.sequences:
        sets[seq] = _sequence_frames(cfg, seq)[cfg.calib_step // 2::cfg.calib_step]
    if cfg.val_sim > 0:
        sets[f'sim (seeds {cfg.val_sim_seed}..)'] = sim_samples(cfg.val_sim, cfg.val_sim_seed)
    return sets


def _refuse_heldout(sequences: Sequence[str]) -> None:
    bad = [s for s in sequences if s in HELDOUT_SEQUENCES]
    if bad:
        raise ValueError(f'sequences {bad} are held-out (data README): never calibrate or choose on them')


class _Reader:
    """onnxruntime CalibrationDataReader over pre-processed frames, one per batch."""

    def __init__(self, samples: Sequence[Sample], input_size: int, input_name: str = 'input'):
        from map_tracking.detection.preprocess import preprocess
        self._it = iter([{input_name: preprocess([s.load_rgb()], input_size)[0]} for s in samples])

    def get_next(self):
        return next(self._it, None)

    def __iter__(self):   # qdq_loss_debug.collect_activations iterates
        return self._it

    def rewind(self):   # the quantiser calls it with some versions; one pass is all it needs
        pass


def _head_output_convs(path: str) -> List[str]:
    import onnx
    m = onnx.load(path)
    outs = {o.name for o in m.graph.output}
    return [n.name for n in m.graph.node if n.op_type == 'Conv' and set(n.output) & outs]


def _depthwise_convs(path: str) -> List[str]:
    import onnx
    m = onnx.load(path)
    return [n.name for n in m.graph.node if n.op_type == 'Conv'
            and any(a.name == 'group' and a.i > 1 for a in n.attribute)]


def quantize(cfg: QuantConfig, calib: Optional[List[Sample]] = None, detector=None) -> Dict:
    """Write the int8 network; returns a summary (paths, calibration, options, times)."""
    try:
        import onnx
        from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
        from onnxruntime.quantization.shape_inference import quant_pre_process
    except ImportError as e:
        raise SystemExit(f'quantize_detector needs onnxruntime and onnx ({e}): make build installs them into the '
                         f'workspace (tools/install_pydeps.sh), then source devel/setup.bash')
    from map_tracking.detection import onnx_backend as ob
    from map_tracking.detection.centernet import CenterNetConfig, CenterNetDetector, int8_model_path
    if cfg.method not in METHODS:
        raise ValueError(f'method {cfg.method!r}: expected one of {METHODS}')
    t0 = time.time()
    if detector is None:
        detector = CenterNetDetector(CenterNetConfig(model=cfg.model, task=cfg.task, weights=cfg.weights,
                                                     input_size=cfg.input_size, num_threads=cfg.threads or None))
    digest = ob.weights_digest(detector.model)
    out = cfg.out or int8_model_path(cfg.weights, cfg.input_size)
    if calib is None:
        calib = calibration_samples(cfg)
    with tempfile.TemporaryDirectory(prefix='quantize_detector_') as tmp:
        fp32 = os.path.join(tmp, 'fp32.onnx')
        ob.export_onnx(detector.model, cfg.input_size, fp32)
        pre = os.path.join(tmp, 'pre.onnx')
        quant_pre_process(fp32, pre, skip_symbolic_shape=True)
        method = {'minmax': CalibrationMethod.MinMax, 'entropy': CalibrationMethod.Entropy,
                  'percentile': CalibrationMethod.Percentile}[cfg.method]
        exclude = (_head_output_convs(pre) if cfg.fp32_heads else []) + \
            (_depthwise_convs(pre) if cfg.fp32_depthwise else [])
        q = os.path.join(tmp, 'int8.onnx')
        extra = {'WeightSymmetric': cfg.weight_type != 'uint8', 'ActivationSymmetric': False,
                 'QDQKeepRemovableActivations': bool(cfg.keep_activations or exclude)}
        if cfg.method != 'minmax':
            # The histogram calibrators otherwise keep every activation of every frame (> 20 GB for 130 frames
            # at 384 px): chunks of 8 frames. Not for minmax: with chunks onnxruntime 1.32's min/max came out
            # different and the validation AP fell by 0.16 instead of 0.05.
            extra['CalibMaxIntermediateOutputs'] = 8
        quantize_static(pre, q, _Reader(calib, cfg.input_size), quant_format=QuantFormat.QDQ,
                        per_channel=cfg.per_channel, reduce_range=cfg.reduce_range,
                        activation_type=QuantType.QUInt8,
                        weight_type=QuantType.QUInt8 if cfg.weight_type == 'uint8' else QuantType.QInt8,
                        calibrate_method=method,
                        nodes_to_exclude=exclude, extra_options=extra)
        model = onnx.load(q)
        sources = sorted({s.source.split('/')[0] for s in calib})
        meta = {'weights_sha256': digest, 'input_size': str(cfg.input_size), 'arch': cfg.model, 'task': cfg.task,
                'weights_file': os.path.basename(cfg.weights or ''),
                'calibration': f'{len(calib)} frames: {", ".join(sources)}',
                'options': json.dumps({k: v for k, v in asdict(cfg).items()
                                       if k in ('method', 'per_channel', 'reduce_range', 'weight_type', 'fp32_heads',
                                                'fp32_depthwise', 'keep_activations', 'calib_step', 'calib_sim',
                                                'calib_sim_seed')},
                                      sort_keys=True),
                'made_with': 'quantize_detector, onnxruntime quantize_static (QDQ, uint8 activations, '
                             f'{cfg.weight_type} weights)'}
        for k, v in meta.items():
            p = model.metadata_props.add()
            p.key, p.value = k, v
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        onnx.save(model, out)
    return {'out': out, 'bytes': os.path.getsize(out), 'calibration_frames': len(calib),
            'seconds': round(time.time() - t0, 1), **{k: v for k, v in meta.items() if k != 'options'},
            'options': json.loads(meta['options'])}


def _ap(detector, samples: Sequence[Sample]) -> Dict[str, float]:
    from map_tracking.training.eval_detector import eval_model
    ap, fwd = eval_model(detector, list(samples))
    return {**ap, 'forward_s': fwd}


def compare(cfg: QuantConfig, int8_path: str, sets: Optional[Dict[str, List[Sample]]] = None,
            repeats: int = 7, cameras: Sequence[int] = (1, 2, 3, 4)) -> Dict:
    """AP of torch, onnxruntime fp32 and onnxruntime int8 on the validation split, and their forward times on
    the same frames (interleaved, median of `repeats`) for each batch size."""
    from map_tracking.detection.centernet import CenterNetConfig, CenterNetDetector
    if sets is None:
        sets = validation_samples(cfg)
    common = dict(model=cfg.model, task=cfg.task, weights=cfg.weights, input_size=cfg.input_size,
                  num_classes=1, score_threshold=0.01, max_detections=100, num_threads=cfg.threads or None)
    dets = {'torchscript': CenterNetDetector(CenterNetConfig(runtime='torchscript', channels_last=True, **common)),
            'onnxruntime': CenterNetDetector(CenterNetConfig(runtime='onnxruntime', **common)),
            'onnxruntime_int8': CenterNetDetector(CenterNetConfig(runtime='onnxruntime_int8', int8_model=int8_path,
                                                                  **common))}
    for name, d in dets.items():
        if d.runtime != name:
            raise SystemExit(f'{name}: {d.runtime_note}')
    report: Dict = {'sets': {}, 'timing_ms': {}}
    everything = [s for smp in sets.values() for s in smp]
    for set_name, smp in list(sets.items()) + [('all', everything)]:
        report['sets'][set_name] = {'frames': len(smp), **{n: _ap(d, smp)['ap'] for n, d in dets.items()}}
    from map_tracking.detection.preprocess import preprocess
    import torch
    frames = [s.load_rgb() for s in everything[:max(cameras)]]
    for n in cameras:
        x = torch.from_numpy(preprocess(frames[:n], cfg.input_size)[0])
        times = {k: [] for k in dets}
        for d in dets.values():
            d.forward(x), d.forward(x)   # warm-up (a torchscript trace per batch shape)
        for _ in range(repeats):
            for k, d in dets.items():   # interleaved: every runtime sees the same machine load
                t = time.perf_counter()
                d.forward(x)
                times[k].append(time.perf_counter() - t)
        report['timing_ms'][n] = {k: 1e3 * statistics.median(v) for k, v in times.items()}
    return report


def format_compare(report: Dict) -> str:
    names = ('torchscript', 'onnxruntime', 'onnxruntime_int8')
    lines = ['AP@0.5 (COCO 101-point) on the validation split of the train data',
             '| set | frames | torch (torchscript) | onnxruntime fp32 | onnxruntime int8 | int8 - fp32 |',
             '|---|---:|---:|---:|---:|---:|']
    for s, r in report['sets'].items():
        lines.append(f"| {s} | {r['frames']} | " + ' | '.join(f'{r[n]:.3f}' for n in names)
                     + f" | {r['onnxruntime_int8'] - r['onnxruntime']:+.3f} |")
    lines += ['', 'forward pass per batch (ms, median, interleaved)',
              '| batch | torchscript | onnxruntime fp32 | onnxruntime int8 | fp32 speed-up | int8 speed-up |',
              '|---:|---:|---:|---:|---:|---:|']
    for n, t in report['timing_ms'].items():
        lines.append(f"| {n} | {t['torchscript']:.1f} | {t['onnxruntime']:.1f} | {t['onnxruntime_int8']:.1f} | "
                     f"{t['torchscript'] / t['onnxruntime']:.2f}x | {t['torchscript'] / t['onnxruntime_int8']:.2f}x |")
    return '\n'.join(lines)


def main(argv=None) -> int:
    d = QuantConfig()
    p = argparse.ArgumentParser(prog='quantize_detector', description=__doc__.split('\n\n')[0],
                                epilog='Calibrates on train data only; the held-out sequences are refused.')
    p.add_argument('--weights', default=d.weights, help='checkpoint (relative: to the package folder)')
    p.add_argument('--model', default=d.model)
    p.add_argument('--task', default=d.task)
    p.add_argument('--input-size', type=int, default=d.input_size)
    p.add_argument('--out', default='', help='int8 network (default: beside the weights, <name>.int8_<size>.onnx)')
    p.add_argument('--data', default='', help='shared data folder (default $MAP_TRACKING_DATA or ../shared/data)')
    p.add_argument('--sequences', nargs='*', default=list(d.sequences), help='train sequences to calibrate on')
    p.add_argument('--calib-step', type=int, default=d.calib_step)
    p.add_argument('--calib-sim', type=int, default=d.calib_sim, help='simulator renders to calibrate on')
    p.add_argument('--method', default=d.method, choices=METHODS, help='activation range calibration')
    p.add_argument('--no-per-channel', action='store_true', help='one weight scale per tensor')
    p.add_argument('--full-range', action='store_true', help='8-bit weights (default: 7-bit, --reduce-range)')
    p.add_argument('--weight-type', default=d.weight_type, choices=('int8', 'uint8'))
    p.add_argument('--int8-heads', action='store_true',
                   help="quantise the heads' last convolutions too (default: they stay fp32)")
    p.add_argument('--fp32-depthwise', action='store_true', help='keep the depthwise convolutions in fp32')
    p.add_argument('--threads', type=int, default=0)
    p.add_argument('--compare', action='store_true',
                   help='then score torch, onnxruntime fp32 and int8 on the validation split of the train data')
    p.add_argument('--val-sim', type=int, default=d.val_sim)
    p.add_argument('--json', default='', help='also write the summary (and comparison) here')
    a = p.parse_args(argv)
    from map_tracking.detection.pipeline import package_dir, resolve_weights_path
    weights = resolve_weights_path(a.weights, package_dir())
    cfg = QuantConfig(weights=weights, model=a.model, task=a.task, input_size=a.input_size, out=a.out, data=a.data,
                      sequences=tuple(a.sequences), calib_step=a.calib_step, calib_sim=a.calib_sim, method=a.method,
                      per_channel=not a.no_per_channel, reduce_range=not a.full_range, fp32_heads=not a.int8_heads,
                      fp32_depthwise=a.fp32_depthwise, weight_type=a.weight_type,
                      threads=a.threads, val_sim=a.val_sim)
    summary = quantize(cfg)
    print(json.dumps(summary, indent=1))
    result = {'quantize': summary}
    if a.compare:
        result['compare'] = compare(cfg, summary['out'])
        print(format_compare(result['compare']))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
