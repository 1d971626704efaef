#!/usr/bin/python3
"""rostest: the demo pipeline end to end (see demo_pipeline.test)."""
import json
import os
import time
import unittest

import numpy as np
import rospy
import rostest

from map_tracking.msg import Tracks

from rostest_helpers import recorder, wait_for  # this script's folder (rostest runs the script from there)


class DemoPipelineTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_demo_pipeline')
        cls.started = time.time()
        cls.output_dir = rospy.get_param('~output_dir')
        cls.mota_floor = rospy.get_param('~mota_floor', 0.5)
        cls.frames_floor = rospy.get_param('~frames_floor', 50)
        cls.gt = recorder('ground_truth', Tracks)
        cls.tracks = recorder('tracks', Tracks)

    def test_1_confirmed_tracks_near_ground_truth_people(self):
        def matched():
            gts = self.gt.messages()
            if not gts:
                return 0
            stamps = np.array([g.header.stamp.to_sec() for g in gts])
            n = 0
            for msg in self.tracks.messages():
                g = gts[int(np.argmin(np.abs(stamps - msg.header.stamp.to_sec())))]
                people = [(p.position.x, p.position.y) for p in g.tracks if p.last_camera]
                for t in msg.tracks:
                    if t.state == t.CONFIRMED and people and \
                            min(np.hypot(t.position.x - x, t.position.y - y) for x, y in people) < 0.7:
                        n += 1
            return n
        self.assertTrue(wait_for(lambda: matched() >= 30, 60.0),
                        f'only {matched()} confirmed track states within 0.7 m of a visible person '
                        f'({len(self.gt)} ground_truth, {len(self.tracks)} tracks messages)')
        self.assertEqual(self.gt.messages()[-1].header.frame_id, 'map')

    def test_2_evaluator_writes_its_files_and_mota_is_sane(self):
        path = os.path.join(self.output_dir, 'metrics.json')
        fresh = (lambda: os.path.isfile(path) and os.path.getmtime(path) >= self.started - 1
                 and os.path.isfile(os.path.join(self.output_dir, 'trajectories.png')))
        self.assertTrue(wait_for(fresh, 75.0), f'no fresh {path}')
        time.sleep(0.5)   # the PNG is written right after the json
        with open(path) as f:
            metrics = json.load(f)
        self.assertGreater(metrics['Frames'], self.frames_floor, metrics)
        self.assertGreater(metrics['MOTA'], self.mota_floor, metrics)
        self.assertGreater(metrics['IDF1'], 0.3, metrics)
        # The rates are reported, not asserted against a speed: how fast the CNN runs depends on the machine
        # (speed is the benchmarks' job). A positive /tracks rate shows the evaluator measured the pipeline.
        rates = metrics['rates_hz_sim']
        tracks_rate = [v for k, v in rates.items() if k.endswith('/tracks')]
        self.assertTrue(tracks_rate and tracks_rate[0] > 0.0, rates)
        with open(os.path.join(self.output_dir, 'trajectories.png'), 'rb') as f:
            self.assertEqual(f.read(8), b'\x89PNG\r\n\x1a\n')
        with open(os.path.join(self.output_dir, 'metrics.txt')) as f:
            text = f.read()
        for word in ('MOTA', 'MOTP', 'ID switches', 'fragmentations', 'IDF1', 'Achieved rates'):
            self.assertIn(word, text)


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_demo_pipeline', DemoPipelineTest)
