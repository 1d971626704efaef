"""ROS-free multi-object tracking evaluation: CLEAR MOT, identity (IDF1) and HOTA metrics.

``Evaluator`` takes frames one by one (as a node receives them); ``evaluate_mot_files`` scores
MOTChallenge-format files (the ``evaluate_mot`` command). Definitions follow the MOTChallenge
devkit as TrackEval implements it; ``definitions='motmetrics'`` reproduces py-motmetrics 1.4.0.
"""
from .clear_mot import ClearCounts, ClearMotAccumulator
from .evaluator import ConfigError, Evaluator, EvaluatorConfig, InputError, MotResult, format_table
from .hota import HotaCounts
from .identity import IdentityCounts
from .mot_io import MotFormatError, evaluate_mot_files, read_mot
from .similarity import FrameScores, box_iou, distance_scores, iou_scores, point_distance

__all__ = ['ClearCounts', 'ClearMotAccumulator', 'ConfigError', 'Evaluator', 'EvaluatorConfig', 'FrameScores',
           'HotaCounts', 'IdentityCounts', 'InputError', 'MotFormatError', 'MotResult', 'box_iou',
           'distance_scores', 'evaluate_mot_files', 'format_table', 'iou_scores', 'point_distance', 'read_mot']
