#!/usr/bin/python3
"""make demo's ending (test/rostest/demo_launcher.test, issue 25).

Each case runs tools/run_demo.sh as `make demo` does (it picks a private master on a free port and execs
tools/demo_launch.py), on this workspace, with a short demo (3 s of sim time, the SIMULATED detector, no
costmap) and its output captured:
- a good run ends with the results and where they were written as its last lines, exit status 0, and none of
  roslaunch's red "REQUIRED process ... has died" block;
- an evaluator that fails (an invalid ~duration) makes the exit status 1 and shows its error;
- another node that dies (sim_detector with an invalid ~embedding_dim) makes it 1 too, results or not.
"""
import os
import subprocess
import tempfile
import unittest

import rospkg
import rostest

RUN_DEMO = os.path.join(rospkg.RosPack().get_path('map_tracking'), 'tools', 'run_demo.sh')
SHORT = ['duration:=3', 'detector:=sim', 'people_costmap:=false']


def workspace():
    """The catkin workspace this test runs in: the parent of the devel space on CMAKE_PREFIX_PATH."""
    devel = next(p for p in os.environ['CMAKE_PREFIX_PATH'].split(':') if os.path.basename(p) == 'devel')
    return os.path.dirname(devel)


def run_launcher(output_dir, *args):
    env = dict(os.environ, DEMO_OUTPUT=output_dir, ROS_HOSTNAME='localhost')
    return subprocess.run([RUN_DEMO, workspace(), *args], capture_output=True, text=True, env=env, timeout=240)


class TestDemoLauncher(unittest.TestCase):

    def test_1_a_good_run_ends_with_the_results_and_exit_status_0(self):
        with tempfile.TemporaryDirectory() as out:
            r = run_launcher(out, *SHORT)
            everything = r.stdout + r.stderr
            self.assertEqual(0, r.returncode, everything[-3000:])
            self.assertNotIn('REQUIRED process', everything)
            self.assertNotIn('has died', everything)
            lines = r.stdout.rstrip('\n').splitlines()
            self.assertEqual(f'run_demo: results in {out} (metrics.txt, metrics.json, trajectories.png)', lines[-1])
            with open(os.path.join(out, 'metrics.txt')) as f:
                metrics = f.read().rstrip('\n').splitlines()
            self.assertTrue(metrics and metrics[0].startswith('MOT evaluation'), metrics)
            self.assertEqual(metrics, lines[-1 - len(metrics):-1], 'the results are not the last lines')
            self.assertTrue(os.path.isfile(os.path.join(out, 'metrics.json')))

    def test_2_a_failing_evaluator_gives_exit_status_1_and_its_error(self):
        with tempfile.TemporaryDirectory() as out:
            r = run_launcher(out, 'duration:=-1', *SHORT[1:])
            self.assertEqual(1, r.returncode, (r.stdout + r.stderr)[-3000:])
            self.assertIn('mot_evaluator failed (exit code 1)', r.stderr)
            self.assertIn('~duration: got -1', r.stderr)
            self.assertNotIn('run_demo: results in', r.stdout)

    def test_3_another_node_that_dies_gives_exit_status_1(self):
        with tempfile.TemporaryDirectory() as out:
            r = run_launcher(out, *SHORT, 'embedding_dim:=-5')
            self.assertEqual(1, r.returncode, (r.stdout + r.stderr)[-3000:])
            self.assertRegex(r.stderr, r'run_demo: node sim_detector-\d+ died during the demo \(exit code 1\)')


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_demo_launcher', TestDemoLauncher)
