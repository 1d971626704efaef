"""pytest: each Python node's parameters are declared once (map_tracking.params) and the rest follows.

For every node table: its yaml in config/ holds exactly the declared keys, in order, each with the declared default
(a required key: a valid value) and a comment naming it; every default passes its own validation; a bad value is
refused naming the key, the value and what is allowed; docs/parameters.md is the generated text. No master needed.
"""
import os
import re

import pytest
import yaml

from map_tracking.param_docs import DOC, node_tables, render
from map_tracking.params import REQUIRED, Param, ParamTable, plain

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TABLES = node_tables()


def _load(table):
    with open(os.path.join(REPO, table.yaml)) as f:
        text = f.read()
    return text, yaml.safe_load(text)


@pytest.mark.parametrize('table', TABLES, ids=lambda t: t.node)
def test_yaml_holds_every_declared_key_with_its_default(table):
    _, values = _load(table)
    assert list(values) == list(table.names), f'{table.yaml}: keys differ from the declaration (or their order)'
    for p in table:
        p.validate(values[p.name])          # the shipped value is valid
        if not p.required or p.shipped is not None:
            assert plain(values[p.name]) == plain(p.yaml_value), f'{table.yaml}: {p.name} is not the declared value'


@pytest.mark.parametrize('table', TABLES, ids=lambda t: t.node)
def test_every_yaml_key_is_documented_by_a_comment_above_it(table):
    text, values = _load(table)
    lines = text.splitlines()
    for name in values:
        i = next(k for k, line in enumerate(lines) if line.startswith(name + ':'))
        while i > 0 and lines[i - 1].strip() and not lines[i - 1].startswith('#'):
            i -= 1                          # keys documented together ("# width, height: ...")
        comment = []
        while i > 0 and lines[i - 1].startswith('#'):
            i -= 1
            comment.append(lines[i])
        assert re.search(rf'\b{name}\b', '\n'.join(comment)), f'{table.yaml}: {name} has no comment naming it'


@pytest.mark.parametrize('table', TABLES, ids=lambda t: t.node)
def test_every_declaration_is_complete_and_its_default_valid(table):
    for p in table:
        assert p.doc, f'{table.node}: {p.name} has no meaning'
        for value in (p.default, p.shipped):
            if value is not None and value is not REQUIRED:
                assert plain(p.validate(value)) == plain(value)


def test_docs_table_is_generated_from_the_declarations():
    with open(os.path.join(REPO, DOC)) as f:
        assert f.read() == render(), f'{DOC} is out of date: python3 -m map_tracking.param_docs --write'


def test_readme_links_the_parameter_tables():
    with open(os.path.join(REPO, 'README.md')) as f:
        assert DOC in f.read()


def test_validation_names_key_value_and_range():
    class Bad(ValueError):
        pass
    p = Param('slop', 'float', 0.03, 'x', 's', low=0.0, low_open=True)
    with pytest.raises(Bad, match=r'^~slop: got 0, expected a number > 0 \(s\)$'):
        p.validate(0, Bad)
    assert Param('n', 'int', 1, 'x', low=1, high=5).validate(3.0) == 3
    for bad in (True, 1.5, 'x', float('nan')):
        with pytest.raises(ValueError, match='~n: got'):
            Param('n', 'int', 1, 'x', low=1, high=5).validate(bad)
    with pytest.raises(ValueError, match='one of: a, b'):
        Param('m', 'str', 'a', 'x', choices=('a', 'b')).validate('c')
    table = ParamTable('t', 'config/t.yaml', [Param('r', 'str', doc='x'), Param('d', 'bool', True, 'x')])
    assert table.read({'r': 'v'}) == {'r': 'v', 'd': True}
    with pytest.raises(ValueError, match='~r: not set'):
        table.read({})
    assert table['r'].default is REQUIRED and table.unknown({'r': 1, 'zz': 2}) == ['zz']


def test_the_detector_without_its_yaml_differs_only_in_the_declared_shipped_keys():
    from map_tracking.detection.pipeline import DETECTOR_PARAMS, detector_params
    _, values = _load(DETECTOR_PARAMS)
    shipped = {p.name: p.shipped for p in DETECTOR_PARAMS if p.shipped is not None}
    assert sorted(shipped) == ['embedder', 'embedder_weights', 'input_size', 'model', 'runtime', 'score_threshold',
                              'weights']
    assert repr(detector_params(shipped, '/pkg')) == repr(detector_params(values, '/pkg'))


def test_the_costmap_core_defaults_are_its_config_dataclass():
    from map_tracking.navigation.costmap import CostmapConfig, costmap_config_from_params
    assert costmap_config_from_params({}) == CostmapConfig()


def _launch_params(launch, *args):
    """The parameters `roslaunch --dump-params map_tracking <launch> <args>` would set (no master needed)."""
    import shutil
    import subprocess
    if shutil.which('roslaunch') is None:
        pytest.skip('roslaunch not on PATH: source devel/setup.bash (make test does)')
    out = subprocess.run(['roslaunch', '--dump-params', 'map_tracking', launch, *args], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return yaml.safe_load(out.stdout)


@pytest.mark.parametrize('args, runtime', [((), 'onnxruntime'), (('device:=cuda',), 'torchscript'),
                                           (('device:=cuda:1', 'runtime:=eager'), 'eager'),
                                           (('runtime:=onnxruntime_int8',), 'onnxruntime_int8')])
def test_robot_launch_gives_the_detector_a_runtime_its_device_can_run(args, runtime):
    # the yaml's onnxruntime is the CPU build: device:=cuda alone must not make a configuration the node refuses
    from map_tracking.detection.pipeline import detector_params
    dumped = _launch_params('robot.launch', *args)
    params = {k.split('/')[-1]: v for k, v in dumped.items() if k.startswith('/bbox_detector/')}
    assert params['runtime'] == runtime
    p = detector_params(params, str(REPO))
    assert p.centernet['runtime'] == runtime and p.centernet['device'] == params['device']
    assert p.embedder_runtime == ('onnxruntime' if runtime.startswith('onnxruntime') else 'torch')
    if params['device'] != 'cpu':   # negative control: the yaml's runtime on that device is refused, saying why
        from map_tracking.detection.pipeline import ConfigError
        with pytest.raises(ConfigError, match='runs on the CPU here'):
            detector_params({**params, 'runtime': 'onnxruntime'}, str(REPO))
    detector = _launch_params('detector.launch', *args)
    assert detector['/bbox_detector/runtime'] == runtime


@pytest.mark.parametrize('args, flip', [((), False), (('flip_test:=true',), True), (('flip_test:=false',), False)])
def test_launch_files_pass_the_flip_test_through(args, flip):
    from map_tracking.detection.pipeline import detector_params
    for launch in ('robot.launch', 'detector.launch'):
        dumped = _launch_params(launch, *args)
        params = {k.split('/')[-1]: v for k, v in dumped.items() if k.startswith('/bbox_detector/')}
        assert params['flip_test'] is flip, launch
        assert detector_params(params, str(REPO)).centernet['flip_test'] is flip
