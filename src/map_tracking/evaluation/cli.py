"""``evaluate_mot``: score tracker output files against ground truth and print the metrics table.

    evaluate_mot --gt gt.txt --hyp test.txt                  # image boxes, IoU >= 0.5
    evaluate_mot --gt gt.txt --hyp test.txt --world          # MOT15 ground-plane x, y, within 1 m
    evaluate_mot --gt a/gt.txt --hyp a.txt --gt b/gt.txt --hyp b.txt   # per sequence + OVERALL
"""
import argparse
import sys
from pathlib import Path
from typing import List, Optional

from .evaluator import ConfigError, EvaluatorConfig, format_table
from .mot_io import MotFormatError, evaluate_mot_files, read_mot


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog='evaluate_mot',
        description='CLEAR MOT (MOTA, MOTP, FP, FN, IDs, FM, MT/PT/ML), IDF1 and HOTA of tracker files '
                    'in MOTChallenge format (frame,id,x,y,w,h,conf,...) or point CSV (frame,id,x,y[,z]).')
    p.add_argument('--gt', action='append', required=True, metavar='FILE',
                   help='ground-truth file; repeat together with --hyp for several sequences')
    p.add_argument('--hyp', action='append', required=True, metavar='FILE', help='tracker output file')
    p.add_argument('--name', action='append', metavar='NAME',
                   help='row name per sequence (default: the ground truth\'s sequence folder or file name)')
    match = p.add_mutually_exclusive_group()
    match.add_argument('--iou', type=float, metavar='T', help='match image boxes with IoU >= T (default 0.5)')
    match.add_argument('--distance', type=float, metavar='M',
                       help='match positions within M metres (default 1.0; implied by --world and point files)')
    p.add_argument('--world', action='store_true',
                   help='use the world columns (MOT15 wx, wy in metres) instead of the image boxes')
    p.add_argument('--definitions', choices=('devkit', 'motmetrics'), default='devkit',
                   help='metric definitions: the MOTChallenge devkit / TrackEval (default) or py-motmetrics 1.4.0')
    p.add_argument('--no-preprocess', action='store_true',
                   help='keep conf=0 and non-pedestrian ground-truth rows (the devkit drops them)')
    p.add_argument('--no-hota', action='store_true', help='skip HOTA')
    p.add_argument('--fractions', action='store_true', help='print ratios as fractions, not percent')
    return p


def _default_name(gt: str) -> str:
    path = Path(gt)
    if path.parent.name == 'gt' and path.parent.parent.name:
        return path.parent.parent.name          # <seq>/gt/gt.txt
    if path.stem == 'gt' and path.parent.name:
        return path.parent.name                 # <seq>/gt.txt
    return path.stem


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if len(args.gt) != len(args.hyp):
        parser.error(f'got {len(args.gt)} --gt and {len(args.hyp)} --hyp files; give them in pairs')
    names = args.name or [_default_name(g) for g in args.gt]
    if len(names) != len(args.gt):
        parser.error('give one --name per sequence, or none')
    for i, name in enumerate(names):            # one row per sequence, even with equal names
        if name in names[:i]:
            names[i] = f'{name}#{names[:i].count(name) + 1}'
    try:
        world = args.world or read_mot(args.gt[0]).layout == 'points'
        if world and args.iou is not None:
            parser.error('--iou needs image boxes; world coordinates and point files match by --distance')
        if world or args.distance is not None:
            config = EvaluatorConfig(matching='distance', max_distance=args.distance or 1.0,
                                     definitions=args.definitions, hota=not args.no_hota)
        else:
            config = EvaluatorConfig(matching='iou', min_iou=0.5 if args.iou is None else args.iou,
                                     definitions=args.definitions, hota=not args.no_hota)
        results = {}
        for name, gt, hyp in zip(names, args.gt, args.hyp):
            results[name] = evaluate_mot_files(gt, hyp, config, world=world, preprocess=not args.no_preprocess)
    except (OSError, MotFormatError, ConfigError, ValueError) as e:
        print(f'evaluate_mot: {e}', file=sys.stderr)
        return 2
    if len(results) > 1:
        total = None
        for r in results.values():
            total = r if total is None else total + r
        results['OVERALL'] = total
    unit = (f'IoU >= {config.min_iou:g}' if config.matching == 'iou'
            else f'distance <= {config.max_distance:g} m')
    motp = ('MOTP = mean IoU' if config.matching == 'iou' else 'MOTP = 1 - mean distance / threshold')
    if config.definitions == 'motmetrics':
        motp = 'MOTP = mean 1 - IoU' if config.matching == 'iou' else 'MOTP = mean distance (m)'
    print(f'# matching: {unit}; definitions: {config.definitions}; {motp}')
    print(format_table(results, percent=not args.fractions))
    return 0
