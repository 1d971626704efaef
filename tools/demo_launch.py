#!/usr/bin/python3
"""make demo's launcher (tools/run_demo.sh): launch/demo.launch through the roslaunch API, ended cleanly.

roslaunch ends a launch when a node marked required exits, but it announces that as "REQUIRED process
[mot_evaluator-N] has died!" in red even when the node finished as planned, and exits 0 whatever happened.
Here the evaluator is not required: a process listener sees it exit, the launch is shut down, and the results
(its metrics.txt) are printed last, followed by where the files are. The exit status says what happened:
  0  the evaluator reported and wrote fresh results (or Ctrl-C, with no node failed before it);
  1  the evaluator failed (its exit code and the end of its output are shown), its results are missing, or
     another node died during the demo (roslaunch shows that node's exit in red when it happens).
Usage: demo_launch.py OUTPUT_DIR [roslaunch args..., e.g. duration:=60 people:=2 rviz:=true]
"""
import glob
import os
import sys
import threading
import time

import roslaunch
import roslaunch.parent
import roslaunch.pmon
import roslaunch.rlutil
import rospkg

EVALUATOR = 'mot_evaluator'


class _Deaths(roslaunch.pmon.ProcessListener):
    """Nodes that exited while the launch ran (not those stopped by its shutdown): process name -> exit code."""

    def __init__(self):
        self.lock = threading.Lock()
        self.exits = {}

    def process_died(self, process_name, exit_code):
        with self.lock:
            self.exits[process_name] = exit_code

    def snapshot(self):
        with self.lock:
            return dict(self.exits)


def _evaluator(exits):
    """(process name, exit code) of the evaluator once it exited, else None."""
    return next(((name, code) for name, code in exits.items() if name.rsplit('-', 1)[0] == EVALUATOR), None)


def _tail(run_id, name, lines=12):
    """The last lines of a node's log files (its ROS log and, with output="log", its stdout), for a failed
    evaluator."""
    out = []
    for path in sorted(glob.glob(os.path.join(rospkg.get_log_dir(), run_id, f'{name}*.log'))):
        with open(path, errors='replace') as f:
            tail = f.read().splitlines()[-lines:]
        if tail:
            out += [f'  {path}:'] + [f'    {line}' for line in tail]
    return '\n'.join(out)


def main(argv):
    if len(argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    output_dir, user_args = os.path.abspath(argv[1]), argv[2:]
    run_id = roslaunch.rlutil.get_or_generate_uuid(None, False)
    roslaunch.configure_logging(run_id)
    path = roslaunch.rlutil.resolve_launch_arguments(['map_tracking', 'demo.launch'])[0]
    # The evaluator's own report would end up above roslaunch's shutdown lines: it writes to its log, and its
    # metrics.txt is printed at the very end instead.
    args = [f'output_dir:={output_dir}', 'evaluator_required:=false', 'evaluator_output:=log'] + user_args
    metrics = os.path.join(output_dir, 'metrics.txt')
    started = time.time()
    deaths = _Deaths()
    parent = roslaunch.parent.ROSLaunchParent(run_id, [(path, args)], process_listeners=[deaths])
    try:
        parent.start()
    except roslaunch.RLException as error:   # an unknown arg, no master possible, ...
        print(f'run_demo: {error}', file=sys.stderr)
        return 1
    try:
        while not parent.runner.pm.is_shutdown and _evaluator(deaths.snapshot()) is None:
            parent.spin_once()
            time.sleep(0.1)
    finally:
        parent.shutdown()

    exits = deaths.snapshot()
    evaluator = _evaluator(exits)
    status = 0
    fresh = os.path.isfile(metrics) and os.path.getmtime(metrics) >= started
    if fresh:
        with open(metrics) as f:
            print(f.read().rstrip('\n'))
    if evaluator is not None and evaluator[1] != 0:
        print(f'run_demo: {EVALUATOR} failed (exit code {evaluator[1]}); the end of its output:\n'
              f'{_tail(run_id, evaluator[0])}', file=sys.stderr)
        status = 1
    elif evaluator is not None and not fresh:
        print(f'run_demo: {EVALUATOR} ended without writing {metrics}', file=sys.stderr)
        status = 1
    for name, code in sorted(exits.items()):
        if name != (evaluator or ('',))[0]:
            print(f'run_demo: node {name} died during the demo (exit code {code})', file=sys.stderr)
            status = 1
    if fresh:
        print(f'run_demo: results in {output_dir} (metrics.txt, metrics.json, trajectories.png)')
    return status


if __name__ == '__main__':
    sys.exit(main(sys.argv))
