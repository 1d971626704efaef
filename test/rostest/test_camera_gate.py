#!/usr/bin/python3
"""rostest of the real camera_gate node: routing, latency, unsubscription, bad requests and frames."""
import statistics
import threading
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from map_tracking.msg import RGBDFrame

from rostest_helpers import gate_services, wait_for  # this script's folder (rostest runs the script from there)

PERIOD = 1.0 / 15.0  # s, the frame period of a 15 Hz camera
GATE = '/camera_gate'


class FakeCamera:
    """Publishes colour, depth and camera info of one camera with one stamp per frame."""

    def __init__(self, name, with_depth_info, with_depth=True):
        topics = [('color', Image)] + ([('depth', Image)] if with_depth else []) + [('color_info', CameraInfo)]
        if with_depth_info:
            topics.append(('depth_info', CameraInfo))
        self.name = name
        self.topics = [f'/{name}/{t}' for t, _ in topics]
        self.pubs = {t: rospy.Publisher(f'/{name}/{t}', kind, queue_size=10) for t, kind in topics}
        self.seq = 0

    def subscribed(self):
        return all(p.get_num_connections() > 0 for p in self.pubs.values())

    def publish(self, color_encoding='rgb8', depth_encoding='16UC1', depth_size=(8, 6), color_size=(8, 6)):
        self.seq += 1
        header = Header(stamp=rospy.Time.now(), frame_id=f'{self.name}_optical', seq=self.seq)
        cw, ch = color_size
        dw, dh = depth_size
        color = np.zeros((ch, cw, 3), np.uint8)
        depth = np.full((dh, dw), 1500, np.uint16) if depth_encoding == '16UC1' else np.ones((dh, dw), np.float32)
        info = CameraInfo(header=header, width=cw, height=ch, K=[100.0, 0, 4, 0, 100.0, 3, 0, 0, 1])
        messages = {
            'color': Image(header=header, width=cw, height=ch, encoding=color_encoding, step=cw * 3,
                           data=color.tobytes()),
            'depth': Image(header=header, width=dw, height=dh, encoding=depth_encoding,
                           step=depth.strides[0], data=depth.tobytes()),
            'color_info': info,
            'depth_info': CameraInfo(header=header, width=dw, height=dh, K=[50.0, 0, 2, 0, 50.0, 1.5, 0, 0, 1]),
        }
        for topic, pub in self.pubs.items():
            pub.publish(messages[topic])
        return header.stamp, time.monotonic()


class Detector:
    """Records every RGBDFrame that reaches <detector>/rgbd, with its arrival time."""

    def __init__(self, name):
        self.frames = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(f'/{name}/rgbd', RGBDFrame, self._on_frame, queue_size=50)

    def _on_frame(self, frame):
        with self.lock:
            self.frames.append((frame, time.monotonic()))

    def clear(self):
        with self.lock:
            self.frames = []

    def stamps(self, camera):
        with self.lock:
            return [f.header.stamp for f, _ in self.frames if f.camera == camera]

    def arrival(self, camera, stamp):
        with self.lock:
            return next((t for f, t in self.frames if f.camera == camera and f.header.stamp == stamp), None)


class TestCameraGate(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_camera_gate')
        cls.add, cls.remove, cls.list = gate_services(GATE, timeout=30.0)
        cls.cam_a = FakeCamera('cam_a', with_depth_info=False)
        cls.cam_b = FakeCamera('cam_b', with_depth_info=True)
        cls.cam_mono = FakeCamera('cam_mono', with_depth_info=False, with_depth=False)
        cls.det1, cls.det2 = Detector('det1'), Detector('det2')
        assert wait_for(lambda: cls.det1.sub.get_num_connections() and cls.det2.sub.get_num_connections(), 10)

    def tearDown(self):
        for c in self.list().connections:
            self.remove(c.camera, c.detector)
        self.det1.clear()
        self.det2.clear()

    def open(self, camera, detector):
        response = self.add(camera, detector)
        self.assertTrue(response.success, response.message)

    def prime(self, camera, detector):
        """Publish until a frame of `camera` reaches `detector`, then forget what arrived.

        The gate subscribes when asked, but its new TCP connections take a moment, and a publisher
        may still count the connection of an earlier, closed subscription."""
        self.assertTrue(wait_for(camera.subscribed, 5.0), f'the gate never subscribed to {camera.name}')
        deadline = time.monotonic() + 10.0
        while not detector.stamps(camera.name) and time.monotonic() < deadline:
            camera.publish()
            time.sleep(PERIOD)
        self.assertTrue(detector.stamps(camera.name), f'no frame of {camera.name} ever reached the detector')
        time.sleep(0.2)
        self.det1.clear()
        self.det2.clear()

    def stream(self, camera, frames=15, **kwargs):
        """Publish `frames` frames at 15 Hz; return their stamps and publication times."""
        sent = []
        for _ in range(frames):
            sent.append(camera.publish(**kwargs))
            time.sleep(PERIOD)
        time.sleep(0.3)
        return sent

    def gate_subscriptions(self):
        _, subscribers, _ = rosgraph.Master('/test_camera_gate').getSystemState()
        return {topic for topic, nodes in subscribers if GATE in nodes}

    def test_frames_reach_only_connected_detectors_within_one_period(self):
        self.open('cam_a', 'det1')
        self.prime(self.cam_a, self.det1)
        forwarded_before = self.list().connections[0].frames_forwarded
        sent = self.stream(self.cam_a)
        latencies = []
        for stamp, published in sent:
            arrival = self.det1.arrival('cam_a', stamp)
            self.assertIsNotNone(arrival, f'frame {stamp.to_sec()} of cam_a never reached det1')
            latencies.append(arrival - published)
        self.assertLess(statistics.median(latencies), PERIOD,
                        f'median latency {statistics.median(latencies) * 1000:.1f} ms above one frame period')
        self.assertEqual(self.det2.stamps('cam_a'), [], 'det2 is not connected but received frames')
        self.assertEqual(self.det1.stamps('cam_b'), [], 'cam_b is not connected but det1 received its frames')
        frame = self.det1.frames[0][0]
        self.assertEqual(frame.camera, 'cam_a')
        self.assertEqual(frame.header.frame_id, 'cam_a_optical')
        self.assertEqual(frame.color.encoding, 'rgb8')
        self.assertEqual(frame.depth.encoding, '16UC1')
        self.assertEqual(frame.color_info.K[0], 100.0)
        self.assertEqual(frame.depth_info.K, frame.color_info.K, 'registered depth must reuse color_info')
        counters = {(c.camera, c.detector): c for c in self.list().connections}
        self.assertEqual(counters['cam_a', 'det1'].frames_forwarded - forwarded_before, len(sent))

    def test_shared_camera_reaches_both_detectors_with_its_depth_info(self):
        self.open('cam_b', 'det1')
        self.open('cam_b', 'det2')
        self.prime(self.cam_b, self.det1)
        sent = self.stream(self.cam_b, frames=10, depth_encoding='32FC1')
        stamps = [s for s, _ in sent]
        self.assertEqual(self.det1.stamps('cam_b'), stamps)
        self.assertEqual(self.det2.stamps('cam_b'), stamps)
        frame = self.det2.frames[0][0]
        self.assertEqual(frame.depth.encoding, '32FC1')
        self.assertEqual(frame.depth_info.K[0], 50.0, 'depth_info must come from the depth_info topic')

    def test_a_camera_without_depth_is_forwarded_with_an_empty_depth_image(self):
        self.open('cam_mono', 'det1')
        self.prime(self.cam_mono, self.det1)
        self.assertEqual({t for t in self.gate_subscriptions() if t.startswith('/cam_mono/')},
                         {'/cam_mono/color', '/cam_mono/color_info'})
        sent = self.stream(self.cam_mono, frames=5)
        self.assertEqual(self.det1.stamps('cam_mono'), [s for s, _ in sent])
        frame = self.det1.frames[0][0]
        self.assertEqual(frame.color.encoding, 'rgb8')
        self.assertEqual((frame.depth.width, frame.depth.height, frame.depth.encoding, len(frame.depth.data)),
                         (0, 0, '', 0))
        self.assertEqual(frame.depth_info.K, frame.color_info.K)

    def test_last_removal_unregisters_the_cameras_subscriptions(self):
        self.open('cam_a', 'det1')
        self.open('cam_a', 'det2')
        self.assertTrue(wait_for(lambda: set(self.cam_a.topics) <= self.gate_subscriptions(), 5.0),
                        f'gate subscriptions: {self.gate_subscriptions()}')
        self.assertTrue(self.remove('cam_a', 'det1').success)
        time.sleep(0.5)
        self.assertTrue(set(self.cam_a.topics) <= self.gate_subscriptions(),
                        'the camera still has det2: its subscriptions must stay')
        self.prime(self.cam_a, self.det2)
        self.stream(self.cam_a, frames=3)
        self.assertEqual(len(self.det2.stamps('cam_a')), 3)
        response = self.remove('cam_a', 'det2')
        self.assertTrue(response.success, response.message)
        self.assertTrue(wait_for(lambda: not set(self.cam_a.topics) & self.gate_subscriptions(), 5.0),
                        f'the master still lists the gate on {set(self.cam_a.topics) & self.gate_subscriptions()}')
        self.det2.clear()
        for _ in range(3):
            self.cam_a.publish()
            time.sleep(PERIOD)
        time.sleep(0.3)
        self.assertEqual(self.det2.stamps('cam_a'), [])

    def test_every_bad_request_gets_its_reason(self):
        self.open('cam_a', 'det1')
        cases = [
            (self.add, 'no_cam', 'det1', "unknown camera 'no_cam'"),
            (self.add, 'cam_a', 'no_det', "unknown detector 'no_det'"),
            (self.add, 'cam_a', 'det1', 'already open'),
            (self.remove, 'cam_b', 'det1', 'not open'),
            (self.remove, 'no_cam', 'det1', "unknown camera 'no_cam'"),
            (self.remove, 'cam_a', 'no_det', "unknown detector 'no_det'"),
        ]
        for call, camera, detector, reason in cases:
            response = call(camera, detector)
            self.assertFalse(response.success, f'{camera}/{detector} should be refused')
            self.assertIn(reason, response.message)
        listing = self.list()
        self.assertEqual([(c.camera, c.detector) for c in listing.connections], [('cam_a', 'det1')])
        self.assertEqual(list(listing.cameras), ['cam_a', 'cam_b', 'cam_mono'])
        self.assertEqual(list(listing.detectors), ['det1', 'det2'])

    def test_bad_frames_are_dropped_counted_and_the_gate_goes_on(self):
        self.open('cam_a', 'det1')
        self.prime(self.cam_a, self.det1)
        before = self.list().connections[0]
        self.stream(self.cam_a, frames=1, color_encoding='mono8')
        self.stream(self.cam_a, frames=1, depth_size=(4, 3))
        self.stream(self.cam_a, frames=1, color_size=(0, 0), depth_size=(0, 0))
        self.assertEqual(self.det1.stamps('cam_a'), [], 'bad frames must not be forwarded')
        connection = self.list().connections[0]
        self.assertEqual(connection.frames_dropped - before.frames_dropped, 3)
        self.assertEqual(connection.frames_forwarded, before.frames_forwarded)
        self.assertIn('empty colour image', connection.last_drop_reason)
        good = self.stream(self.cam_a, frames=2)
        self.assertEqual(self.det1.stamps('cam_a'), [s for s, _ in good], 'good frames must flow again')


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_camera_gate', TestCameraGate)
