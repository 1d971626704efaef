#!/usr/bin/python3
"""rostest of map_transformer + tracker when sim time jumps back (test/rostest/tracker_time_jump.test).

The test node owns /clock (sim time from 1000 s, advancing with wall time). Phase 1: a person walks
for 2 s in front of the camera and gets a confirmed track. Then the clock jumps back to 1000 s, as a
looping bag does, and the person walks again (phase 2). The static tf tree is published once, before
phase 1 (latched), and not again: map_transformer must get it back after clearing its tf buffer.
Same tf tree and walk as test_tracker_nodes.py: optical (1 + 0.5 t, 0.1, 4 - 0.3 t) is
map (3 + 0.5 t, 5.2 - 0.3 t, 1.0).
"""
import math
import subprocess
import time
import unittest

import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from roslib.packages import find_node
from visualization_msgs.msg import Marker, MarkerArray

from rostest_helpers import SimClock, recorder, static_tf

from map_tracking.msg import Detection, Detections, Track, Tracks

CAMERA_FRAME = 'front_color_optical_frame'
T0 = 1000.0
FRAMES = 20  # per phase, 10 Hz


def truth_map(t):
    return (3.0 + 0.5 * t, 5.2 - 0.3 * t, 1.0)


def truth_optical(t):
    x_m, y_m, z_m = truth_map(t)
    return (x_m - 2.0, 1.1 - z_m, y_m - 1.2)


class TestTrackerTimeJump(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_tracker_time_jump')
        cls.clock = SimClock(T0)
        cls.broadcaster = tf2_ros.StaticTransformBroadcaster()
        cls.broadcaster.sendTransform([
            static_tf('map', 'base_link', (2.0, 1.0, 0.0), (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))),
            static_tf('base_link', CAMERA_FRAME, (0.2, 0.0, 1.1), (-0.5, 0.5, -0.5, 0.5)),
        ])
        cls.transformed = recorder('detections', Detections)
        cls.tracks = recorder('tracks', Tracks)
        cls.markers = recorder('markers', MarkerArray)
        cls.diagnostics = recorder('/diagnostics', DiagnosticArray)
        pub = rospy.Publisher('front/bbox_detector/detections', Detections, queue_size=100)

        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not rospy.is_shutdown():
            published = {name for name, _ in rospy.get_published_topics()}
            if pub.get_num_connections() >= 1 and all(
                    rospy.resolve_name(t) in published for t in ('detections', 'tracks', 'markers')):
                break
            time.sleep(0.1)
        else:
            raise AssertionError('map_transformer / tracker did not come up within 30 s')
        time.sleep(1.0)

        def walk():
            stamps = []
            start = None
            for _ in range(FRAMES):
                stamp = cls.clock.now()
                start = start or stamp
                t = (stamp - start).to_sec()
                m = Detections()
                m.header.stamp = stamp
                m.header.frame_id = CAMERA_FRAME
                m.camera = 'front'
                m.detector = 'bbox_detector'
                d = Detection()
                d.label = 'person'
                d.score = 0.9
                d.position.x, d.position.y, d.position.z = truth_optical(t)
                d.position_covariance = [0.01, 0, 0, 0, 0.02, 0, 0, 0, 0.09]
                d.embedding = [1.0, 0.0, 0.0]
                m.detections = [d]
                pub.publish(m)
                stamps.append((stamp, t))
                time.sleep(0.1)
            return stamps

        cls.phase1 = walk()
        time.sleep(0.3)
        cls.split = {'tracks': len(cls.tracks), 'markers': len(cls.markers), 'transformed': len(cls.transformed)}
        cls.jump_from = cls.clock.now()
        cls.clock.jump_to(T0)
        time.sleep(0.5)  # both nodes notice the jump on their wall timers
        cls.phase2 = walk()
        time.sleep(1.0)

    @classmethod
    def tearDownClass(cls):
        cls.clock.stop()

    def _status(self, suffix):
        found = None
        for array in self.diagnostics.messages():
            for s in array.status:
                if s.name.endswith(suffix):
                    found = s
        self.assertIsNotNone(found, f'no /diagnostics status named *{suffix}')
        return {kv.key: kv.value for kv in found.values}

    @staticmethod
    def _confirmed(msgs):
        return {t.id for m in msgs for t in m.tracks if t.state == Track.CONFIRMED}

    def test_clock_really_jumped(self):
        self.assertGreater(self.jump_from.to_sec() - T0, 2.5)
        self.assertLess(self.phase2[0][0], self.phase1[-1][0])

    def test_transformer_recovers_static_tf_after_jump(self):
        by_stamp = {m.header.stamp: m for m in self.transformed.messages()[self.split['transformed']:]
                    if m.header.frame_id == 'map'}
        done = [(s, t) for s, t in self.phase2 if s in by_stamp]
        # Frames arriving while the listener re-subscribes wait in the filter; none should be lost,
        # allow one for the instant of the reset itself.
        self.assertGreaterEqual(len(done), FRAMES - 1, f'{len(done)} of {FRAMES} phase-2 frames transformed')
        for stamp, t in done:
            x, y, z = truth_map(t)
            d = by_stamp[stamp].detections[0]
            self.assertAlmostEqual(x, d.position.x, delta=1e-6)
            self.assertAlmostEqual(y, d.position.y, delta=1e-6)
            self.assertAlmostEqual(z, d.position.z, delta=1e-6)
        v = self._status(': map_transformer')
        self.assertGreaterEqual(int(v['time_jumps']), 1)

    def test_tracker_resets_once_with_deleteall_and_empty_tracks(self):
        before = self.tracks.messages()[:self.split['tracks']]
        after = self.tracks.messages()[self.split['tracks']:]
        self.assertEqual(1, len(self._confirmed(before)), 'phase 1 must confirm one track')
        old_id = next(iter(self._confirmed(before)))
        empty = [i for i, m in enumerate(after) if not m.tracks]
        self.assertTrue(empty, 'no empty tracks message after the jump')
        self.assertEqual(set(), {t.id for m in after[empty[0]:] for t in m.tracks} & {old_id},
                         'the old track is reported after the reset')
        markers_after = self.markers.messages()[self.split['markers']:]
        self.assertTrue(any(m.action == Marker.DELETEALL for a in markers_after for m in a.markers),
                        'no DELETEALL marker after the jump')
        v = self._status(': tracker')
        self.assertEqual('1', v['time_jump_resets'])
        self.assertEqual('1', v['resets'])

    def test_new_track_after_jump_in_the_right_place(self):
        before = self._confirmed(self.tracks.messages()[:self.split['tracks']])
        after_msgs = self.tracks.messages()[self.split['tracks']:]
        # Fixed-rate messages published between the split and the moment the tracker notices the
        # jump still carry the old track: count from the reset (the first empty message) on.
        empty = [i for i, m in enumerate(after_msgs) if not m.tracks]
        self.assertTrue(empty, 'no empty tracks message after the jump')
        after_msgs = after_msgs[empty[0]:]
        after = self._confirmed(after_msgs)
        self.assertEqual(1, len(after), f'confirmed after the jump: {after}')
        self.assertGreater(min(after), max(before), 'ids must keep counting up after a reset')
        last_stamp, last_t = self.phase2[-1]
        last = [m for m in after_msgs if m.header.stamp == last_stamp]
        self.assertEqual(1, len(last))
        self.assertEqual(1, len(last[0].tracks))
        x, y, _ = truth_map(last_t)
        self.assertAlmostEqual(x, last[0].tracks[0].position.x, delta=0.1)
        self.assertAlmostEqual(y, last[0].tracks[0].position.y, delta=0.1)

    def test_fixed_rate_publishing_with_predicted_states(self):
        detection_stamps = {s for s, _ in self.phase1 + self.phase2}
        after = self.tracks.messages()[self.split['tracks']:]
        fixed = [m for m in after if m.header.stamp not in detection_stamps and m.tracks]
        # 2 s of phase 2 at 5 Hz, minus the confirmation time (n_init 3 = 0.2 s) and some slack.
        self.assertGreaterEqual(len(fixed), 6, f'{len(fixed)} fixed-rate tracks messages with tracks')
        for m in fixed:
            self.assertEqual('map', m.header.frame_id)
        # Predicted to their own stamps: the positions follow the walk (phase-2 time from its start).
        start = self.phase2[0][0]
        for m in fixed:
            t = (m.header.stamp - start).to_sec()
            if 0.5 < t < 1.9:
                x, y, _ = truth_map(t)
                self.assertAlmostEqual(x, m.tracks[0].position.x, delta=0.15)
                self.assertAlmostEqual(y, m.tracks[0].position.y, delta=0.15)

    def _run_node(self, node_type, name, *params):
        paths = find_node('map_tracking', node_type)
        self.assertTrue(paths, f'{node_type} executable not found')
        return subprocess.run([paths[0], f'__name:={name}', *params], capture_output=True, text=True, timeout=30)

    def test_invalid_parameters_stop_the_nodes_with_exit_code_1(self):
        r = self._run_node('tracker', 'bad_tracker', '_max_age:=-1')
        self.assertEqual(1, r.returncode, r.stderr + r.stdout)
        out = r.stderr + r.stdout
        for part in ('FATAL', '~max_age', '-1', 'allowed (0, 3600]'):
            self.assertIn(part, out)
        r = self._run_node('tracker', 'bad_tracker2', '_second_stage_metric:=cosine')
        self.assertEqual(1, r.returncode, r.stderr + r.stdout)
        self.assertIn('euclidean, mahalanobis', r.stderr + r.stdout)
        r = self._run_node('tracker', 'bad_tracker3', '_second_stage_max_cosine_distance:=2.5')
        self.assertEqual(1, r.returncode, r.stderr + r.stdout)
        self.assertIn('~second_stage_max_cosine_distance', r.stderr + r.stdout)
        self.assertIn('allowed [0, 2]', r.stderr + r.stdout)
        r = self._run_node('map_transformer', 'bad_transformer', '_transform_timeout:=soon')
        self.assertEqual(1, r.returncode, r.stderr + r.stdout)
        self.assertIn('~transform_timeout', r.stderr + r.stdout)
        self.assertIn('expected a number', r.stderr + r.stdout)
        r = self._run_node('map_transformer', 'bad_transformer2', '_queue_size:=0')
        self.assertEqual(1, r.returncode, r.stderr + r.stdout)
        self.assertIn('allowed [1, 1000]', r.stderr + r.stdout)
        rospy.set_param('/bad_transformer3/input_topics', ['a/detections', '/a/detections'])
        r = self._run_node('map_transformer', 'bad_transformer3')
        self.assertEqual(1, r.returncode, r.stderr + r.stdout)
        self.assertIn('listed twice', r.stderr + r.stdout)


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_tracker_time_jump', TestTrackerTimeJump)
