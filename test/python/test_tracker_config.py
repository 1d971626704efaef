"""config/tracker.yaml is the tracker's one set of values: the C++ defaults equal it, every TrackerConfig key is
documented there, and map_tracking.tracking.config loads it (with clear errors for bad overrides)."""
import math

import pytest

from map_tracking.tracking import SecondStageMetric, TrackerConfig
from map_tracking.tracking.config import TRACKER_YAML, config_keys, config_values, tracker_config, tracker_values


def _same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=1e-12)
    return a == b


def test_every_tracker_key_is_in_the_yaml_and_the_cpp_defaults_equal_it():
    values = tracker_values()
    defaults = config_values(TrackerConfig())
    assert sorted(defaults) == config_keys()
    assert {'accel_noise_xy', 'initial_velocity_std_z', 'n_init', 'coast_after', 'history_length', 'max_age'} <= set(
        defaults), 'the nested configs (kalman, track) count too'
    missing = [k for k in config_keys() if k not in values]
    assert not missing, f'{TRACKER_YAML} lacks {missing}: every TrackerConfig key is documented there'
    differ = {}
    for key, value in values.items():
        cpp = defaults[key]
        if key == 'second_stage_metric':
            value = {'euclidean': SecondStageMetric.EUCLIDEAN, 'mahalanobis': SecondStageMetric.MAHALANOBIS}[value]
        if not _same(cpp, value):
            differ[key] = (cpp, value)
    assert not differ, f'C++ TrackerConfig defaults differ from {TRACKER_YAML} (C++, yaml): {differ}'


def test_tracker_config_applies_overrides_and_names_bad_ones(tmp_path):
    c = tracker_config({'n_init': 5}, max_age=1.5)
    assert (c.track.n_init, c.max_age) == (5, 1.5)
    assert c.track.coast_after == tracker_values()['coast_after']
    assert config_values(tracker_config(accel_noise_xy=0.7))['accel_noise_xy'] == 0.7
    with pytest.raises(ValueError, match='unknown key'):
        tracker_config({'n_iint': 5})
    with pytest.raises(ValueError, match='n_init'):
        tracker_config({'n_init': 2.5})
    with pytest.raises(ValueError, match='max_age'):
        tracker_config({'max_age': -1.0})
    with pytest.raises(ValueError, match='second_stage_metric'):
        tracker_config({'second_stage_metric': 'manhattan'})
    other = tmp_path / 'tracker.yaml'
    other.write_text('n_init: 7\nsecond_stage_metric: mahalanobis\ntarget_frame: odom\n')
    c = tracker_config(path=other)
    assert c.track.n_init == 7 and c.second_stage_metric == SecondStageMetric.MAHALANOBIS


def test_tune_writes_values_into_the_yaml_in_place(tmp_path):
    from map_tracking.benchmark.tune import write_tracker_yaml
    path = tmp_path / 'tracker.yaml'
    path.write_text(TRACKER_YAML.read_text())
    assert write_tracker_yaml({'n_init': 4, 'coast_after': 0.25}, path) == ['n_init', 'coast_after']
    text = path.read_text()
    assert '\nn_init: 4\n' in text and '\ncoast_after: 0.25\n' in text
    assert text.count('\n#') == TRACKER_YAML.read_text().count('\n#'), 'comments kept'
    assert tracker_config(path=path).track.n_init == 4
    with pytest.raises(ValueError, match='no_such_key'):
        write_tracker_yaml({'no_such_key': 1}, path)
