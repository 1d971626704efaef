"""People-aware navigation outputs: a costmap of where tracked people are and will be (ROS-free core in
``costmap``; the rospy adapter in ``node``)."""
from .costmap import (CONFIRMED, ConfigError, CostmapConfig, CostmapResult, PeopleCostmap, TracksInput, TrackState,
                      benchmark, costmap_config_from_params, scripted_tracks)

__all__ = ['CONFIRMED', 'ConfigError', 'CostmapConfig', 'CostmapResult', 'PeopleCostmap', 'TracksInput',
           'TrackState', 'benchmark', 'costmap_config_from_params', 'scripted_tracks']
