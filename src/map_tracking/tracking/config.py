"""The tracker's one set of values: ``config/tracker.yaml`` as a ``TrackerConfig`` (ROS-free).

The tracker node loads the same file (launch/tracker.launch), and the C++ defaults of ``TrackerConfig`` equal it
(test_tracker_config.py checks both ways), so the node, the bindings' ``TrackerConfig()``, the real-data
benchmark, the simulated trials and the demo run one configuration.

    from map_tracking.tracking.config import tracker_config
    config = tracker_config(reorder_latency=0.0)     # the yaml's values, one overridden
"""
from pathlib import Path
from typing import Dict, Optional

TRACKER_YAML = Path(__file__).resolve().parents[3] / 'config' / 'tracker.yaml'


def _metric(value):
    from map_tracking.tracking import SecondStageMetric
    if isinstance(value, SecondStageMetric):
        return value
    metric = {'euclidean': SecondStageMetric.EUCLIDEAN, 'mahalanobis': SecondStageMetric.MAHALANOBIS}.get(
        str(value).lower())
    if metric is None:
        raise ValueError(f'second_stage_metric: got {value!r}, allowed: euclidean, mahalanobis')
    return metric


def config_keys():
    """The TrackerConfig field names (those the bindings expose)."""
    from map_tracking.tracking import TrackerConfig
    c = TrackerConfig()
    return sorted(k for k in dir(c) if not k.startswith('_') and not callable(getattr(c, k)))


def tracker_values(path: Optional[Path] = None) -> Dict[str, object]:
    """The TrackerConfig keys of the yaml (default config/tracker.yaml) with their values; the node's own keys
    (frame, output, markers, processing) are left out."""
    import yaml
    path = Path(path) if path is not None else TRACKER_YAML
    with open(path) as f:
        values = yaml.safe_load(f) or {}
    keys = set(config_keys())
    return {k: v for k, v in values.items() if k in keys}


def tracker_config(overrides: Optional[Dict[str, object]] = None, path: Optional[Path] = None, **more):
    """A TrackerConfig with the yaml's values (``tracker_values``), then ``overrides`` and keyword overrides.
    Raises ValueError naming the key for an unknown key, a value of the wrong type or one the tracker refuses."""
    from map_tracking.tracking import TrackerConfig
    config = TrackerConfig()
    keys = set(config_keys())
    for key, value in {**tracker_values(path), **(overrides or {}), **more}.items():
        if key not in keys:
            raise ValueError(f'tracker: unknown key {key!r} (a TrackerConfig field, see config/tracker.yaml)')
        if key == 'second_stage_metric':
            value = _metric(value)
        else:
            kind = type(getattr(config, key))
            if kind is int and not (isinstance(value, int) and not isinstance(value, bool)):
                raise ValueError(f'tracker: {key}: got {value!r}, expected an integer')
            try:
                value = kind(value)
            except (TypeError, ValueError):
                raise ValueError(f'tracker: {key}: got {value!r}, expected a {kind.__name__}') from None
        setattr(config, key, value)
    error = config.validate()
    if error:
        raise ValueError(f'tracker: {error}')
    return config


__all__ = ['TRACKER_YAML', 'config_keys', 'tracker_config', 'tracker_values']
