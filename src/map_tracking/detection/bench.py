"""Forward-time benchmark of the CenterNet configurations (``rosrun map_tracking bench_detector``).

For each configuration and camera count N, runs ``CenterNetDetector.detect`` on N synthetic 640x480
frames as one batch (random weights: timing does not depend on them) and reports the median over
``--repeats`` of the forward time per batch and per frame, the rate each camera is served at (Hz =
1 / batch time, the paper's Table 2 quantity) and images/s; end-to-end adds pre- and post-processing.
The variants of one configuration (``--runtime``, ``--channels-last``, ``--fp16``) run side by side in one
run, taking turns repeat by repeat, with the speed-up and the largest difference of the heads' outputs
against the first. ``--weights`` times a real checkpoint (needed by ``onnxruntime_int8``, whose network is
made from given weights by quantize_detector).
"""
import argparse
import os
import platform
import statistics
import sys
import time
from typing import List, Optional, Sequence, Tuple

import numpy as np
import torch

from .centernet import ORT_RUNTIMES, RUNTIMES, CenterNetConfig, CenterNetDetector, ConfigError, validate_config
from .models.dcn import torchvision_available
from .models.registry import ARCHS, TASKS, arch_spec
from .preprocess import preprocess

DEFAULT_CONFIGS = ('resdcn18:ctdet', 'dla34:ctdet', 'dla34:multi_pose', 'mobilenetv2:ctdet')


def cpu_model() -> str:
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _ort_version() -> str:
    try:
        import onnxruntime
        return f', onnxruntime {onnxruntime.__version__}'
    except ImportError:
        return ', onnxruntime not installed'


def parse_config(text: str) -> Tuple[str, str]:
    model, _, task = text.partition(':')
    task = task or 'ctdet'
    if model not in ARCHS or task not in TASKS:
        raise argparse.ArgumentTypeError(f'configuration {text!r}: expected MODEL[:TASK] with MODEL in '
                                         f'{tuple(ARCHS)} and TASK in {TASKS}')
    return model, task


def measure_side_by_side(model: str, task: str, input_size: int, cameras: Sequence[int], repeats: int, device: str,
                         threads: int, dcn_backend: str, variants: Sequence[Tuple[str, bool, bool]],
                         weights: Optional[str] = None) -> List[dict]:
    """Rows of every variant (runtime, channels_last, fp16) of one configuration, measured in one run: for each
    camera count the variants take turns, repeat by repeat, so that all see the same machine load. The first
    variant is the reference of the speed-up and of the max |difference| of the heads' outputs."""
    dets, names = [], []
    for runtime, channels_last, fp16 in variants:
        torch.manual_seed(0)      # random weights: the same for every variant
        det = CenterNetDetector(CenterNetConfig(model=model, task=task, input_size=input_size, device=device,
                                                num_threads=threads, dcn_backend=dcn_backend, score_threshold=0.3,
                                                runtime=runtime, channels_last=channels_last, fp16=fp16,
                                                weights=weights))
        name = runtime + (' channels_last' if channels_last and det.runtime not in ORT_RUNTIMES else '') + \
            (' fp16' if fp16 else '')
        if det.runtime != runtime:
            name += f' (ran {det.runtime})'
            print(f'bench_detector: {model} {task}: {det.runtime_note}', file=sys.stderr, flush=True)
        dets.append(det)
        names.append(name)
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (480, 640, 3), dtype=np.uint8) for _ in range(max(cameras))]
    for det in dets:
        det.detect(frames[:1])              # warm-up (allocator, oneDNN/cuDNN kernel selection)
    rows = []
    for n in cameras:
        batch = torch.from_numpy(preprocess(frames[:n], input_size)[0])
        outs = [det.forward(batch) for det in dets]
        diffs = [max(float((o[k].float() - outs[0][k].float()).abs().max()) for k in outs[0]) for o in outs]
        for det in dets:
            det.detect(frames[:n])          # warm-up of this batch shape (a torchscript trace per shape)
        fwd: List[List[float]] = [[] for _ in dets]
        total: List[List[float]] = [[] for _ in dets]
        for _ in range(repeats):
            for i, det in enumerate(dets):
                t0 = time.perf_counter()
                det.detect(frames[:n])
                total[i].append(time.perf_counter() - t0)
                fwd[i].append(det.last_timing['inference'])
        ref = statistics.median(fwd[0])
        for i, name in enumerate(names):
            f, t = statistics.median(fwd[i]), statistics.median(total[i])
            rows.append({'config': f'{model} {task}' + ('' if name == 'eager' else f' [{name}]'),
                         'input': input_size, 'cameras': n, 'forward_s': f, 'forward_best_s': min(fwd[i]),
                         'per_frame_s': f / n, 'hz': 1.0 / f, 'images_s': n / f, 'end_to_end_s': t,
                         'end_to_end_hz': 1.0 / t, 'speedup': ref / f, 'max_abs_diff': diffs[i]})
    return rows


def compare_preprocess(input_size: int, frames: int, repeats: int) -> int:
    from .preprocess import preprocess, preprocess_reference
    rng = np.random.default_rng(0)
    images = [rng.integers(0, 255, (480, 640, 3), dtype=np.uint8) for _ in range(frames)]
    diff = float(np.abs(preprocess(images, input_size)[0] - preprocess_reference(images, input_size)[0]).max())
    times = {'preprocess_reference': [], 'preprocess': []}
    for _ in range(repeats):        # interleaved, so both see the same machine load
        for name, fn in (('preprocess_reference', preprocess_reference), ('preprocess', preprocess)):
            t0 = time.perf_counter()
            fn(images, input_size)
            times[name].append((time.perf_counter() - t0) / frames)
    print(f'pre-processing of {frames} 640x480 frames to {input_size}x{input_size}, median of {repeats} '
          f'(max |difference| {diff:.2e}):')
    for name, t in times.items():
        print(f'  {name:<22} {1e3 * statistics.median(t):6.2f} ms per frame')
    return 0


def format_tables(rows: List[dict], cameras: Sequence[int]) -> str:
    lines = ['| configuration | input | ' + ' | '.join(f'{n} cam{"s" if n > 1 else ""}: Hz (img/s)' for n in cameras)
             + ' |', '|---|---|' + '---|' * len(cameras)]
    for cfg in dict.fromkeys(r['config'] for r in rows):
        rs = {r['cameras']: r for r in rows if r['config'] == cfg}
        cells = [f"{rs[n]['hz']:.2f} ({rs[n]['images_s']:.2f})" for n in cameras]
        lines.append(f"| {cfg} | {rs[cameras[0]]['input']} | " + ' | '.join(cells) + ' |')
    lines += ['', '| configuration | input | cameras | forward / batch [ms] | best [ms] | forward / frame [ms] | '
              'Hz | images/s | end-to-end / batch [ms] | end-to-end Hz | speed-up | max abs difference |',
              '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(f"| {r['config']} | {r['input']} | {r['cameras']} | {1e3 * r['forward_s']:.1f} | "
                     f"{1e3 * r['forward_best_s']:.1f} | "
                     f"{1e3 * r['per_frame_s']:.1f} | {r['hz']:.2f} | {r['images_s']:.2f} | "
                     f"{1e3 * r['end_to_end_s']:.1f} | {r['end_to_end_hz']:.2f} | {r.get('speedup', 1.0):.2f}x | "
                     f"{r.get('max_abs_diff', 0.0):.1e} |")
    lines += ['', '(speed-up and max abs difference of the heads\' outputs: against the first variant of the same '
              'configuration, measured in the same run, the variants taking turns)']
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='bench_detector', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--configs', nargs='+', type=parse_config, default=[parse_config(c) for c in DEFAULT_CONFIGS],
                   metavar='MODEL[:TASK]', help=f'configurations (default: {" ".join(DEFAULT_CONFIGS)})')
    p.add_argument('--cameras', nargs='+', type=int, default=[1, 2, 3, 4], help='batch sizes (default 1 2 3 4)')
    p.add_argument('--input-size', type=int, default=None,
                   help='network input for every configuration (default: 512 official, 384 mobilenetv2)')
    p.add_argument('--repeats', type=int, default=2, help='timed runs per camera count, median reported (default 2)')
    p.add_argument('--device', default='cpu', help='cpu | cuda | cuda:N (default cpu)')
    p.add_argument('--threads', type=int, default=None, help='torch CPU threads (default: all cores)')
    p.add_argument('--dcn-backend', default='auto', choices=('auto', 'torchvision', 'torch'),
                   help='DCNv2 implementation (default auto = torchvision.ops when importable)')
    p.add_argument('--runtime', nargs='+', default=['eager'], choices=RUNTIMES,
                   help='forward-pass runtime(s) to compare in one run, side by side (default eager)')
    p.add_argument('--weights', default=None,
                   help='checkpoint for every configuration (default: random weights; onnxruntime_int8 needs '
                        'the weights its int8 network was made from)')
    p.add_argument('--channels-last', nargs='+', default=['off'], choices=('off', 'on'),
                   help='NHWC memory format off/on (both: compared in one run)')
    p.add_argument('--fp16', nargs='+', default=['off'], choices=('off', 'on'), help='half precision (CUDA only)')
    p.add_argument('--preprocess', action='store_true',
                   help='only compare preprocess() with preprocess_reference() (ms per 640x480 frame) and exit')
    args = p.parse_args(argv)
    if args.preprocess:
        return compare_preprocess(args.input_size or 384, max(args.cameras), max(args.repeats, 20))
    if any(n < 1 for n in args.cameras) or args.repeats < 1:
        p.error('--cameras and --repeats must be >= 1')
    if args.input_size is not None and (args.input_size < 32 or args.input_size % 32):
        p.error(f'--input-size {args.input_size}: expected a positive multiple of 32')
    threads = args.threads or os.cpu_count() or 1
    try:
        validate_config(CenterNetConfig(device=args.device, num_threads=threads))
    except ConfigError as e:
        p.error(str(e))
    backend = args.dcn_backend if args.dcn_backend != 'auto' else (
        'torchvision' if torchvision_available() else 'torch')
    dev = args.device
    if dev.startswith('cuda') and torch.cuda.is_available():
        dev = f'{dev} ({torch.cuda.get_device_name(torch.device(dev))})'
    print(f'machine: {cpu_model()}, {os.cpu_count()} logical CPUs; torch {torch.__version__} '
          f'({threads} threads){_ort_version()}, device {dev}, DCN backend {backend}; '
          f'{args.weights or "random weights"}, 640x480 frames, '
          f'median of {args.repeats}; load average before: {os.getloadavg()[0]:.2f}', flush=True)
    start = time.perf_counter()
    rows = []
    for model, task in args.configs:
        size = args.input_size or arch_spec(model).bench_input_size
        t0 = time.perf_counter()
        # channels_last and fp16 are torch's: an onnxruntime runtime is one variant, whatever they say
        variants = list(dict.fromkeys(
            (runtime, False, False) if runtime in ORT_RUNTIMES else (runtime, cl == 'on', half == 'on')
            for runtime in args.runtime for cl in args.channels_last for half in args.fp16))
        rows += measure_side_by_side(model, task, size, args.cameras, args.repeats, args.device, threads,
                                     args.dcn_backend, variants, args.weights)
        print(f'  {model} {task} @ {size}: done in {time.perf_counter() - t0:.0f} s', file=sys.stderr, flush=True)
    print(format_tables(rows, args.cameras))
    print(f'total {time.perf_counter() - start:.0f} s; load average after: {os.getloadavg()[0]:.2f}')
    return 0
