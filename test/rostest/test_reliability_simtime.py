#!/usr/bin/python3
"""Python nodes under a sim-time reset (test/rostest/reliability_simtime.test, issue 10).

A looping bag makes /clock jump back. map_transformer and the tracker reset cleanly (tracker_time_jump.test); this
test checks the Python nodes of the pipeline: the camera gate, the detector, sim_detector and people_costmap. The
test node owns /clock (from 1000 s, advancing with wall time), feeds one camera at 10 Hz (stamped with sim time)
and a tracks message at 10 Hz, then jumps the clock back by ~6 s and goes on. After the jump every node must still
be alive and working: the gate forwards frames and publishes its diagnostics, the detector publishes detections
for the new stamps and its diagnostics, sim_detector its diagnostics, people_costmap its costmaps. (rospy.Timer
without reset=True dies with ROSTimeMovedBackwardsException when sim time jumps back: this test caught it.)
"""
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from reliability_helpers import DiagnosticsWatch, node_alive, publish_rgbd, wait_for
from rostest_helpers import SimClock, recorder

from map_tracking.msg import Detections, Track, Tracks

T0 = 1000.0
W, H = 160, 120


class Feeder:
    """cam_a's four topics and a one-person Tracks message, at 10 Hz, stamped with the sim clock."""

    def __init__(self, clock):
        self.clock = clock
        self.pubs = {t: rospy.Publisher(f'/cam_a/{t}', Image if t in ('color', 'depth') else CameraInfo,
                                        queue_size=5) for t in ('color', 'depth', 'color_info')}
        self.tracks = rospy.Publisher('/tracks', Tracks, queue_size=5)
        rgb = np.random.default_rng(1).integers(0, 255, (H, W, 3), dtype=np.uint8)
        self.rgb = rgb.tobytes()
        self.depth = np.full((H, W), 2500, np.uint16).tobytes()
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)

    def start(self):
        self.thread.start()

    def stop(self):
        self.running = False
        self.thread.join(timeout=2.0)

    def _run(self):
        while self.running and not rospy.is_shutdown():
            stamp = self.clock.now()
            header = Header(stamp=stamp, frame_id='cam_a_color_optical_frame')
            try:
                publish_rgbd(self.pubs, header, W, H, self.rgb, self.depth)
                track = Track(id=1, label='person', state=Track.CONFIRMED, hits=10)
                track.position.x, track.position.y, track.position.z = 1.0, 1.0, 1.0
                track.orientation.w = 1.0
                track.covariance = list(np.diag([0.01] * 6).reshape(-1))
                self.tracks.publish(Tracks(header=Header(stamp=stamp, frame_id='map'), tracks=[track]))
            except rospy.ROSException:
                return
            time.sleep(0.1)


class TestReliabilitySimTime(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_reliability_simtime')
        cls.clock = SimClock(T0)
        cls.diag = DiagnosticsWatch()
        cls.detections = recorder('/detector/detections', Detections)
        cls.costmaps = recorder('/costmap', OccupancyGrid)
        cls.feeder = Feeder(cls.clock)
        assert wait_for(lambda: cls.diag.status('detector: detector') and cls.diag.status(': connections'),
                        timeout=120), 'gate / detector did not come up'
        cls.feeder.start()
        assert wait_for(lambda: len(cls.detections) >= 5 and len(cls.costmaps) >= 3, timeout=60), \
            f'no pipeline output before the jump: {len(cls.detections)} detections, {len(cls.costmaps)} costmaps'
        # Run for 6 s of sim time first: the frames after the jump (stamps from 1000 s on) are then told apart
        # from those before it by their stamps for ~5 s.
        assert wait_for(lambda: cls.clock.now().to_sec() > T0 + 6.0, timeout=30)
        assert wait_for(lambda: cls.diag.status('sim_detector: SIMULATED detector'), timeout=30)
        cls.before = {'sim_detector': cls.diag.status('sim_detector: SIMULATED detector')[3],
                      'detections': len(cls.detections), 'costmaps': len(cls.costmaps),
                      'gate': cls.diag.status(': connections')[3], 'detector': cls.diag.status('detector: detector')[3]}
        cls.jump_from = cls.clock.now()
        cls.clock.jump_to(T0)     # the bag loops
        cls.jumped_at = cls.clock.now()

    @classmethod
    def tearDownClass(cls):
        cls.feeder.stop()
        cls.clock.stop()

    def after_jump(self, recorder):
        return [m for _, m in recorder.snapshot()[self.before[
            'detections' if recorder is self.detections else 'costmaps']:]
            if m.header.stamp < self.jump_from - rospy.Duration(1.0)]

    def test_1_clock_jumped(self):
        self.assertGreater((self.jump_from - self.jumped_at).to_sec(), 5.0)

    def test_2_gate_keeps_forwarding_and_reporting(self):
        self.assertTrue(wait_for(lambda: self.diag.status(': connections')[3] > self.before['gate'] + 2, 15),
                        'the gate stopped publishing /diagnostics after the clock jumped back')
        forwarded = lambda: int(self.diag.values(': connections')['cam_a -> detector forwarded'])
        n = forwarded()
        self.assertTrue(wait_for(lambda: forwarded() > n + 5, 15), 'the gate stopped forwarding')
        self.assertTrue(node_alive('/camera_gate'))

    def test_3_detector_keeps_detecting_and_reporting(self):
        self.assertTrue(wait_for(lambda: len(self.after_jump(self.detections)) >= 5, 20),
                        'no detections for the frames after the jump')
        self.assertTrue(wait_for(lambda: self.diag.status('detector: detector')[3] > self.before['detector'] + 2,
                                 15), 'the detector stopped publishing /diagnostics after the clock jumped back')
        self.assertTrue(node_alive('/detector'))

    def test_4_people_costmap_keeps_publishing(self):
        self.assertTrue(wait_for(lambda: len(self.after_jump(self.costmaps)) >= 3, 20),
                        'people_costmap stopped publishing after the clock jumped back')
        self.assertTrue(node_alive('/people_costmap'))

    def test_5_sim_detector_keeps_reporting(self):
        self.assertTrue(wait_for(lambda: self.diag.status('sim_detector: SIMULATED detector')[3] >
                                 self.before['sim_detector'] + 2, 15),
                        'sim_detector stopped publishing /diagnostics after the clock jumped back')
        self.assertTrue(node_alive('/sim_detector'))


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_reliability_simtime', TestReliabilitySimTime)
