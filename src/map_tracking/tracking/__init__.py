"""The global tracker (C++/Eigen DeepSORT in the map frame) through its pybind11 bindings.

    from map_tracking.tracking import Tracker, TrackerConfig, Detection, DetectionBatch
    tracker = Tracker(TrackerConfig(n_init=3, max_age=2.5))   # parameter names; config.track.n_init == 3
    tracker.update(DetectionBatch(stamp, 'front', 'bbox', [Detection([x, y, z], embedding=e)]))
    tracker.tracks()

The compiled module is ``map_tracking._tracking_core`` (built by catkin into the devel space).
"""
from map_tracking._tracking_core import (  # noqa: F401
    AssociationOutcome,
    CameraView,
    Detection,
    DetectionBatch,
    DetectionOutcome,
    KalmanFilterConfig,
    SecondStageMetric,
    TrackConfig,
    Tracker,
    TrackerConfig,
    TrackerStats,
    TrackState,
    TrackStatus,
    UpdateResult,
    solve_assignment,
)

__all__ = ['AssociationOutcome', 'CameraView', 'Detection', 'DetectionBatch', 'DetectionOutcome',
           'KalmanFilterConfig', 'SecondStageMetric', 'TrackConfig', 'Tracker', 'TrackerConfig', 'TrackerStats', 'TrackState', 'TrackStatus', 'UpdateResult',
           'solve_assignment']
