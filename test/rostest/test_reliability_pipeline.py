#!/usr/bin/python3
"""Faults across the whole pipeline (test/rostest/reliability_pipeline.test, issue 10).

Two fake RGB-D cameras (cam_a looks ahead, cam_b looks back) -> camera_gate (both connected to rel_detector from
start-up) -> rel_detector -> map_transformer -> tracker. The detector is started BY THIS TEST as a subprocess
(random-weight MobileNetV2 CenterNet, 128 px, fixed seed: the same image gives the same detections every frame, so
they make stable tracks), so that it can be killed by its PID.

- A camera stops publishing: the other keeps flowing through every node; the tracks of the stopped camera coast,
  then are deleted max_age (stamp time) after its last frame; the other camera's tracks keep their ids.
- The detector is killed (SIGKILL) and restarted: the gate and the tracker carry on (alive, diagnostics, the gate's
  connection still open), and the restarted detector is fed again and tracks come back WITHOUT any service call.
"""
import math
import os
import signal
import subprocess
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from reliability_helpers import DiagnosticsWatch, node_alive, node_pid, publish_rgbd, wait_for
from rostest_helpers import recorder, static_tf

from map_tracking.msg import Detections, Track, Tracks
from map_tracking.srv import ListConnections

MAX_AGE = 1.5   # reliability_pipeline.test
W, H = 160, 120
OPTICAL_Q = (-0.5, 0.5, -0.5, 0.5)
BACK_Q = (0.5, 0.5, -0.5, -0.5)   # yaw 180 deg then the optical rotation
DETECTOR = 'rel_detector'
DETECTOR_ARGS = ['_weights:=random', '_seed:=3', '_model:=mobilenetv2', '_task:=ctdet', '_input_size:=128',
                 '_score_threshold:=0.0', '_max_detections:=3', '_num_threads:=1', '_batch_timeout:=0.05',
                 '_crop_size:=[0, 0]', '_embedder:=none', '_diagnostics_period:=0.3']


class FakeCamera:
    def __init__(self, name):
        self.name = name
        self.pubs = {t: rospy.Publisher(f'/{name}/{t}', Image if t in ('color', 'depth') else CameraInfo,
                                        queue_size=5) for t in ('color', 'depth', 'color_info')}
        self.rgb = np.random.default_rng(2).integers(0, 255, (H, W, 3), dtype=np.uint8).tobytes()
        self.depth = np.full((H, W), 3000, np.uint16).tobytes()
        self.last_stamp = None

    def publish(self):
        stamp = rospy.Time.now()
        header = Header(stamp=stamp, frame_id=f'{self.name}_color_optical_frame')
        publish_rgbd(self.pubs, header, W, H, self.rgb, self.depth)
        self.last_stamp = stamp


class Cameras:
    """Both cameras at 10 Hz in a thread; a camera can be stopped (unplugged) and started again."""

    def __init__(self, cams):
        self.cams = cams
        self.stopped = set()
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while self.running and not rospy.is_shutdown():
            for c in self.cams.values():
                if c.name not in self.stopped:
                    try:
                        c.publish()
                    except rospy.ROSException:
                        return
            time.sleep(0.1)

    def stop(self):
        self.running = False
        self.thread.join(timeout=2.0)


class TestReliabilityPipeline(unittest.TestCase):

    @classmethod
    def start_detector(cls):
        log = open(os.path.join(os.environ.get('ROS_HOME', '/tmp'), f'{DETECTOR}_{len(cls.procs)}.log'), 'w')
        proc = subprocess.Popen(['rosrun', 'map_tracking', 'detector', f'__name:={DETECTOR}'] + DETECTOR_ARGS,
                                stdout=log, stderr=subprocess.STDOUT)
        cls.procs.append(proc)
        return proc

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_reliability_pipeline')
        cls.procs = []
        cls.static = tf2_ros.StaticTransformBroadcaster()
        cls.static.sendTransform([static_tf('map', 'base_link', (0, 0, 0), (0, 0, 0, 1)),
                                  static_tf('base_link', 'cam_a_color_optical_frame', (0.2, 0, 1.0), OPTICAL_Q),
                                  static_tf('base_link', 'cam_b_color_optical_frame', (-0.2, 0, 1.0), BACK_Q)])
        cls.diag = DiagnosticsWatch()
        cls.tracks = recorder('/tracks', Tracks, queue_size=1000)
        cls.transformed = recorder('/detections', Detections, queue_size=1000)
        rospy.wait_for_service('/camera_gate/list_connections', timeout=60)
        cls.list = rospy.ServiceProxy('/camera_gate/list_connections', ListConnections)
        cls.cams = {n: FakeCamera(n) for n in ('cam_a', 'cam_b')}
        assert wait_for(lambda: cls.diag.status(': tracker') and cls.diag.status(': map_transformer'), 60)
        cls.start_detector()
        assert wait_for(lambda: cls.diag.status(f'{DETECTOR}: detector'), 120), 'the detector did not start'
        cls.cameras = Cameras(cls.cams)
        assert wait_for(lambda: cls._by_camera().get('cam_a') and cls._by_camera().get('cam_b'), 60), \
            f'no confirmed tracks of both cameras: {cls._by_camera()}'

    @classmethod
    def tearDownClass(cls):
        cls.cameras.stop()
        for p in cls.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill()

    @classmethod
    def _latest(cls):
        msgs = cls.tracks.messages()
        return msgs[-1] if msgs else Tracks()

    @classmethod
    def _by_camera(cls, msg=None):
        """camera -> {confirmed track id: (x, y)} of the latest tracks message (or msg)."""
        out = {}
        for t in (msg or cls._latest()).tracks:
            if t.state == Track.CONFIRMED:
                out.setdefault(t.last_camera, {})[t.id] = (t.position.x, t.position.y)
        return out

    def forwarded(self, camera):
        return next((c.frames_forwarded for c in self.list().connections if c.camera == camera), -1)

    def assert_alive(self, *nodes):
        for n in nodes:
            self.assertTrue(node_alive(n), f'{n} died')

    def test_1_a_camera_stops_publishing(self):
        kept = set(self._by_camera()['cam_a'])
        self.cameras.stopped.add('cam_b')
        self.addCleanup(self.cameras.stopped.discard, 'cam_b')   # test_2 needs it back even if this test fails
        time.sleep(0.2)
        last_b = self.cams['cam_b'].last_stamp
        fwd_a, fwd_b = self.forwarded('cam_a'), self.forwarded('cam_b')
        # cam_b's tracks coast (still reported, no update) ...
        self.assertTrue(wait_for(lambda: any(t.last_camera == 'cam_b' and t.time_since_update > 0.5
                                             for t in self._latest().tracks), timeout=MAX_AGE + 2),
                        'the stopped camera\'s tracks did not coast')
        # ... and are deleted max_age after the camera's last frame.
        self.assertTrue(wait_for(lambda: 'cam_b' not in self._by_camera() and
                                 not any(t.last_camera == 'cam_b' for t in self._latest().tracks), MAX_AGE + 5),
                        f'tracks of the stopped camera not deleted: {self._by_camera()}')
        first_without = next(m for m in self.tracks.messages() if m.header.stamp > last_b and
                             not any(t.last_camera == 'cam_b' for t in m.tracks))
        gone = (first_without.header.stamp - last_b).to_sec()
        print(f'camera stopped: its tracks deleted {gone:.2f} s (stamp time) after its last frame, '
              f'max_age {MAX_AGE} s', flush=True)
        self.assertGreaterEqual(gone, MAX_AGE - 0.15, 'deleted before max_age')
        # cam_a flowed all along, through every node, and its tracks kept their ids.
        self.assertGreater(self.forwarded('cam_a'), fwd_a + 10)
        self.assertEqual(self.forwarded('cam_b'), fwd_b)
        self.assertTrue(wait_for(lambda: any(m.camera == 'cam_a' and m.header.stamp > last_b + rospy.Duration(MAX_AGE)
                                             for m in self.transformed.messages()), 10),
                        'cam_a stopped flowing with cam_b')
        self.assertEqual(set(self._by_camera().get('cam_a', {})), kept, 'cam_a\'s tracks changed ids')
        # The camera comes back: its people are tracked again.
        self.cameras.stopped.discard('cam_b')
        self.assertTrue(wait_for(lambda: 'cam_b' in self._by_camera(), 20), 'cam_b never tracked again')
        self.assert_alive('/camera_gate', f'/{DETECTOR}', '/map_transformer', '/tracker')

    def test_2_the_detector_is_killed_and_restarted(self):
        before = self._by_camera()
        connections = [(c.camera, c.detector) for c in self.list().connections]
        pid = node_pid(f'/{DETECTOR}')
        self.assertEqual(pid, self.procs[-1].pid, 'the detector under test is not the one started here')
        os.kill(pid, signal.SIGKILL)     # a crash: no clean shutdown, no unregistration
        self.procs[-1].wait(timeout=10)
        killed_at = rospy.Time.now()
        fwd = self.forwarded('cam_a')
        # The gate and the tracker carry on: frames still forwarded, tracks deleted after max_age, diagnostics.
        self.assertTrue(wait_for(lambda: not self._by_camera(), MAX_AGE + 5), 'tracks kept without a detector')
        self.assertGreater(self.forwarded('cam_a'), fwd + 5, 'the gate stopped with its detector')
        reports = self.diag.status(': tracker')[3]
        self.assertTrue(wait_for(lambda: self.diag.status(': tracker')[3] > reports + 2, 10),
                        'the tracker stopped reporting without its detector')
        self.assertGreater((rospy.Time.now() - killed_at).to_sec(), MAX_AGE - 0.15, 'tracks deleted before max_age')
        self.assert_alive('/camera_gate', '/map_transformer', '/tracker')
        # Restart it: no service call anywhere -- the gate's publisher exists, the detector subscribes by itself.
        self.start_detector()
        self.assertTrue(wait_for(lambda: node_pid(f'/{DETECTOR}') == self.procs[-1].pid, 120),
                        'the restarted detector did not register')
        restarted_at = rospy.Time.now()
        self.diag.fresh(': tracker')
        batches = self.diag.counter(': tracker', 'batches_processed')
        # Detections come from the detector only: new ones of both cameras mean it is fed again.
        self.assertTrue(wait_for(lambda: {m.camera for m in self.transformed.messages()
                                          if m.header.stamp > restarted_at} == {'cam_a', 'cam_b'}, 60),
                        'the restarted detector is not fed (no new detections of both cameras)')
        self.assertGreater(self.diag.wait_counter(': tracker', 'batches_processed', batches + 5), batches + 4,
                           'the tracker gets nothing from the restarted detector')
        self.assertTrue(wait_for(lambda: self._by_camera().get('cam_a') and self._by_camera().get('cam_b'), 30),
                        f'no tracks after the restart: {self._by_camera()}; transformed since: '
                        f'{[(m.camera, len(m.detections)) for m in self.transformed.messages()][-6:]}'
                        f'; tracker {self.diag.values(": tracker")}'
                        f'; gate {self.list().connections}')
        self.assertEqual([(c.camera, c.detector) for c in self.list().connections], connections)
        # Same weights, same images: the tracks come back where they were (new ids).
        after = self._by_camera()
        for camera in ('cam_a', 'cam_b'):
            for x, y in after[camera].values():
                d = min(math.hypot(x - bx, y - by) for bx, by in before[camera].values())
                self.assertLess(d, 0.3, f'{camera}: a track after the restart is {d:.2f} m from every old one')
            self.assertGreater(min(after[camera]), max(max(v) for v in before.values()), 'ids must count on')
        self.assert_alive('/camera_gate', f'/{DETECTOR}', '/map_transformer', '/tracker')


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_reliability_pipeline', TestReliabilityPipeline)
