"""docs/parameters.md from the nodes' parameter declarations (map_tracking.params).

    python3 -m map_tracking.param_docs            # print it
    python3 -m map_tracking.param_docs --write    # write docs/parameters.md of the source tree

test/python/test_node_params.py checks that the file is up to date and that each node's yaml agrees.
"""
import argparse
import os
import sys
from typing import List

from .params import ParamTable

DOC = os.path.join('docs', 'parameters.md')


def node_tables() -> List[ParamTable]:
    """The declared parameter table of every Python node (ROS-free imports only)."""
    from .detection.pipeline import DETECTOR_PARAMS
    from .evaluation.online import MOT_EVALUATOR_PARAMS
    from .gate.core import CAMERA_GATE_PARAMS
    from .navigation.costmap import PEOPLE_COSTMAP_PARAMS
    from .sim.sim_detector import SIM_DETECTOR_PARAMS
    return [CAMERA_GATE_PARAMS, DETECTOR_PARAMS, PEOPLE_COSTMAP_PARAMS, MOT_EVALUATOR_PARAMS, SIM_DETECTOR_PARAMS]


def render() -> str:
    parts = ['# Node parameters', '',
             'Generated from the declarations in code (`map_tracking.params`; regenerate with `python3 -m '
             'map_tracking.param_docs --write`). Every parameter is private (`~name`); each node\'s yaml in '
             '`config/` holds every key with this default and documents it in full. A value outside "allowed" '
             'stops the node at start-up naming the key, the value and what is allowed. The C++ nodes (tracker, '
             'map_transformer) declare theirs once, in their config structs and loaders (`src/ros/`), and document '
             'them in `config/tracker.yaml` and `config/map_transformer.yaml`; the gtest `test_node_yaml` checks '
             'that each yaml holds exactly the keys its loader reads, with the loader\'s defaults. '
             'rgbd_simulator (nested keys) declares its defaults in its config dataclasses (`sim/simulator.py`) and '
             'documents them in `config/rgbd_simulator.yaml`, which test_sim_node_params.py checks equal to them.', '']
    for table in node_tables():
        parts += [f'## {table.node} — `{table.yaml}`', '', table.markdown(), '']
    return '\n'.join(parts)


def package_dir() -> str:
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--write', action='store_true', help=f'write {DOC} of the source tree')
    args = parser.parse_args(argv)
    text = render()
    if args.write:
        path = os.path.join(package_dir(), DOC)
        with open(path, 'w') as f:
            f.write(text)
        print(f'wrote {path}')
    else:
        sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
