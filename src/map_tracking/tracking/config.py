"""The tracker's one set of values: ``config/tracker.yaml`` as a ``TrackerConfig`` (ROS-free).

The tracker node loads the same file (launch/tracker.launch), and the C++ defaults of ``TrackerConfig`` equal it
(test_tracker_config.py checks both ways), so the node, the bindings' ``TrackerConfig()``, the real-data
benchmark, the simulated trials and the demo run one configuration.

    from map_tracking.tracking.config import tracker_config
    config = tracker_config(reorder_latency=0.0)     # the yaml's values, one overridden

The yaml's keys are flat (the node's parameter names); in a ``TrackerConfig`` some of them are fields of its nested
configs (``config.kalman.accel_noise_xy``, ``config.track.n_init``): ``config_values`` and ``tracker_config`` map the
one to the other by name.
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


def _fields(obj):
    return [k for k in dir(obj) if not k.startswith('_') and k != 'nested' and not callable(getattr(obj, k))]


def _owners(config) -> Dict[str, object]:
    """Parameter name -> the object that holds it: ``config`` itself or one of its nested configs (the bindings
    return those by reference, so setting a field on one sets it in ``config``)."""
    owners = {k: config for k in _fields(config) if k not in config.nested}
    for name in config.nested:
        nested = getattr(config, name)
        owners.update({k: nested for k in _fields(nested)})
    return owners


def config_keys():
    """The tracker's parameter names: the TrackerConfig fields that the bindings expose, its nested configs'
    included (config/tracker.yaml's keys)."""
    from map_tracking.tracking import TrackerConfig
    return sorted(_owners(TrackerConfig()))


def config_values(config) -> Dict[str, object]:
    """Every parameter of a TrackerConfig by its name (the nested configs' fields flat, as in the yaml)."""
    return {k: getattr(owner, k) for k, owner in _owners(config).items()}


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
    owners = _owners(config)
    for key, value in {**tracker_values(path), **(overrides or {}), **more}.items():
        if key not in owners:
            raise ValueError(f'tracker: unknown key {key!r} (a TrackerConfig field, see config/tracker.yaml)')
        if key == 'second_stage_metric':
            value = _metric(value)
        else:
            kind = type(getattr(owners[key], key))
            if kind is int and not (isinstance(value, int) and not isinstance(value, bool)):
                raise ValueError(f'tracker: {key}: got {value!r}, expected an integer')
            try:
                value = kind(value)
            except (TypeError, ValueError):
                raise ValueError(f'tracker: {key}: got {value!r}, expected a {kind.__name__}') from None
        setattr(owners[key], key, value)
    error = config.validate()
    if error:
        raise ValueError(f'tracker: {error}')
    return config


__all__ = ['TRACKER_YAML', 'config_keys', 'config_values', 'tracker_config', 'tracker_values']
