#!/usr/bin/python3
"""rostest of the real rgbd_simulator node on sim time: topics, encodings, frames, stamps, tf, ground truth,
/clock."""
import collections
import subprocess
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image

from map_tracking.msg import GroundTruthView, Track, Tracks

CAMERAS = ('front', 'back')
TOPICS = {'color/image_raw': Image, 'aligned_depth_to_color/image_raw': Image, 'color/camera_info': CameraInfo,
          'aligned_depth_to_color/camera_info': CameraInfo, 'ground_truth_view': GroundTruthView}
PEOPLE = 3


class TestRgbdSimulator(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_rgbd_simulator')
        cls.lock = threading.Lock()
        cls.msgs = collections.defaultdict(list)
        cls.subs = []
        for cam in CAMERAS:
            for topic, kind in TOPICS.items():
                name = f'/{cam}/{topic}'
                cls.subs.append(rospy.Subscriber(name, kind, cls._keep(name), queue_size=50))
        cls.subs.append(rospy.Subscriber('/ground_truth', Tracks, cls._keep('/ground_truth'), queue_size=50))
        cls.subs.append(rospy.Subscriber('/clock', Clock, cls._keep('/clock'), queue_size=200))
        cls.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(30.0))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        # wall-clock wait (not rospy time): until every topic has a few messages
        deadline = time.time() + 45.0
        while time.time() < deadline:
            with cls.lock:
                if all(len(cls.msgs[f'/{c}/{t}']) >= 10 for c in CAMERAS for t in TOPICS) and \
                        len(cls.msgs['/ground_truth']) >= 10:
                    break
            time.sleep(0.2)

    @classmethod
    def _keep(cls, name):
        def callback(msg):
            with cls.lock:
                cls.msgs[name].append(msg)
        return callback

    def got(self, name):
        with self.lock:
            return list(self.msgs[name])

    def test_images_and_infos(self):
        for cam in CAMERAS:
            frame = f'{cam}_color_optical_frame'
            color = self.got(f'/{cam}/color/image_raw')
            depth = self.got(f'/{cam}/aligned_depth_to_color/image_raw')
            self.assertGreaterEqual(len(color), 10, f'{cam}: too few colour images')
            self.assertGreaterEqual(len(depth), 10, f'{cam}: too few depth images')
            for m in color:
                self.assertEqual((m.encoding, m.width, m.height, m.step, len(m.data)), ('rgb8', 160, 120, 480, 57600))
                self.assertEqual(m.header.frame_id, frame)
            for m in depth:
                self.assertEqual((m.encoding, m.width, m.height, m.step, len(m.data)), ('16UC1', 160, 120, 320, 38400))
                self.assertEqual(m.header.frame_id, frame)
            for topic in ('color/camera_info', 'aligned_depth_to_color/camera_info'):
                for m in self.got(f'/{cam}/{topic}'):
                    self.assertEqual((m.header.frame_id, m.width, m.height), (frame, 160, 120))
                    self.assertGreater(m.K[0], 0.0)
                    self.assertEqual(m.K[8], 1.0)
            for m in self.got(f'/{cam}/ground_truth_view'):
                self.assertEqual((m.header.frame_id, m.camera), (frame, cam))

    def test_stamps_equal_across_the_topics_of_a_camera(self):
        for cam in CAMERAS:
            stamps = {t: {m.header.stamp for m in self.got(f'/{cam}/{t}')} for t in TOPICS}
            color = sorted(stamps['color/image_raw'])[:-2]     # the newest may still be in flight
            self.assertGreaterEqual(len(color), 5)
            # A loaded machine may drop messages of any topic at the subscriber (the 900 kB colour images
            # first), so a stamp missing from one topic proves nothing; but every stamp of every topic must be
            # a frame time of the camera (on its 15 Hz grid of sim time), and most frames arrive on all four.
            period = 1.0 / 15.0
            for t in TOPICS:
                off = [((s - color[0]).to_sec() / period) for s in stamps[t]]
                foreign = [round(o, 4) for o in off if abs(o - round(o)) * period > 1e-3]
                self.assertFalse(foreign, f'{cam}/{t}: stamps off the camera frame times (in periods)')
            common = [s for s in color if all(s in stamps[t] for t in TOPICS)]
            self.assertGreaterEqual(len(common), 0.5 * len(color), f'{cam}: too few frames on all four topics')
            # 15 Hz frames of sim time
            d = [(b - a).to_sec() for a, b in zip(color, color[1:])]
            self.assertAlmostEqual(min(d), 1.0 / 15.0, delta=2e-3)

    def test_tf_chain_resolves_at_the_image_stamp(self):
        for cam in CAMERAS:
            stamp = self.got(f'/{cam}/color/image_raw')[-3].header.stamp
            t = self.tf_buffer.lookup_transform('map', f'{cam}_color_optical_frame', stamp, rospy.Duration(5.0))
            # level camera 0.82 m above the floor (localization noise is in x, y, yaw only)
            self.assertAlmostEqual(t.transform.translation.z, 0.82, places=6)
            self.tf_buffer.lookup_transform('odom', 'base_link', stamp, rospy.Duration(1.0))

    def test_ground_truth_covers_every_person(self):
        msgs = self.got('/ground_truth')
        self.assertGreaterEqual(len(msgs), 10)
        seen = set()
        for m in msgs:
            self.assertEqual(m.header.frame_id, 'map')
            self.assertEqual(sorted(t.id for t in m.tracks), list(range(1, PEOPLE + 1)))
            for t in m.tracks:
                self.assertEqual((t.state, t.hits, t.label), (Track.CONFIRMED, 0, 'person'))
                self.assertTrue(set(filter(None, t.last_camera.split(','))) <= set(CAMERAS), t.last_camera)
                self.assertTrue(abs(t.position.x) < 7.0 and abs(t.position.y) < 2.5)
                seen |= set(filter(None, t.last_camera.split(',')))
        self.assertTrue(seen, 'nobody was ever seen by any camera')
        # stamps of ground truth are frame stamps
        image_stamps = {m.header.stamp for m in self.got('/front/color/image_raw')}
        self.assertTrue(any(m.header.stamp in image_stamps for m in msgs))

    def test_bad_parameter_stops_with_a_clear_error(self):
        out = subprocess.run(['rosrun', 'map_tracking', 'rgbd_simulator', '__name:=bad_simulator',
                              '_robot/mode:=fly'], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=30)
        self.assertEqual(out.returncode, 2, out.stdout)
        self.assertIn(b'robot/mode', out.stdout)

    def test_clock_advances(self):
        clocks = [m.clock for m in self.got('/clock')]
        self.assertGreaterEqual(len(clocks), 20)
        self.assertTrue(all(b >= a for a, b in zip(clocks, clocks[1:])))
        self.assertGreater((clocks[-1] - clocks[0]).to_sec(), 0.5)
        self.assertGreater(rospy.get_time(), 1.0)       # this node runs on the simulator's clock


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_rgbd_simulator', TestRgbdSimulator)
