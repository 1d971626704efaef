#!/usr/bin/python3
"""rostest of the detector node: RGBDFrames in, Detections out, positions against hand-computed geometry."""
import os
import subprocess
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import CameraInfo, Image

from map_tracking.msg import Detections, RGBDFrame

W, H = 160, 120
NODE = 'detector'


def camera_info(fx, fy, cx, cy, frame_id):
    info = CameraInfo(width=W, height=H, distortion_model='plumb_bob', D=[0.0] * 5)
    info.header.frame_id = frame_id
    info.K = [fx, 0, cx, 0, fy, cy, 0, 0, 1]
    info.P = [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0]
    return info


def make_frame(camera, stamp, z, encoding='32FC1', K=(120.0, 125.0, 80.0, 60.0), depth_frame=None, **over):
    """A textured colour image and a constant-depth plane at z metres."""
    color_frame = f'{camera}_color_optical_frame'
    rng = np.random.default_rng(int(stamp.to_nsec()) % 1000)
    rgb = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    rgb[H // 4:3 * H // 4, W // 3:2 * W // 3] = (220, 40, 40)
    msg = RGBDFrame(camera=camera)
    msg.header.stamp = stamp
    msg.header.frame_id = color_frame
    msg.color = Image(height=H, width=W, encoding='rgb8', step=W * 3, data=rgb.tobytes())
    msg.color.header = msg.header
    if encoding == '16UC1':
        depth = np.full((H, W), int(round(z * 1000)), np.uint16)
    else:
        depth = np.full((H, W), z, np.float32)
    msg.depth = Image(height=H, width=W, encoding=encoding, step=W * depth.itemsize, data=depth.tobytes())
    msg.depth.header.stamp = stamp
    msg.depth.header.frame_id = depth_frame or color_frame
    msg.color_info = camera_info(*K, color_frame)
    msg.depth_info = camera_info(*K, msg.depth.header.frame_id)
    for key, value in over.items():
        obj = msg
        *path, last = key.split('__')
        for p in path:
            obj = getattr(obj, p)
        setattr(obj, last, value)
    return msg


class Collector:
    def __init__(self):
        self.lock = threading.Lock()
        self.messages = []
        self.diag = {}
        self.debug = []
        rospy.Subscriber('/diagnostics', DiagnosticArray, self._on_diag, queue_size=10)
        self.sub = None

    def subscribe(self):
        self.sub = rospy.Subscriber(f'/{NODE}/detections', Detections, self._on_dets, queue_size=100)

    def _on_dets(self, msg):
        with self.lock:
            self.messages.append(msg)

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name == f'{NODE}: detector':
                with self.lock:
                    self.diag = {kv.key: kv.value for kv in status.values}

    def take(self, n, timeout=30.0):
        """Wait until n messages arrived, then wait a bit longer for extra ones; return all."""
        deadline = time.time() + timeout
        while time.time() < deadline and len(self.messages) < n:
            time.sleep(0.05)
        time.sleep(1.5)   # longer than the batch window: extra (wrong) messages would show up
        with self.lock:
            out, self.messages = self.messages, []
        return out

    def counter(self, key):
        with self.lock:
            return int(self.diag.get(key, -1))

    def wait_diag(self, key, value, timeout=5.0):
        deadline = time.time() + timeout
        while time.time() < deadline and self.counter(key) < value:
            time.sleep(0.05)
        return self.counter(key)


class TestDetectorNode(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_detector_node')
        cls.pub = rospy.Publisher(f'/{NODE}/rgbd', RGBDFrame, queue_size=20)
        cls.collector = Collector()
        # The node imports torch and builds the model: wait for its diagnostics.
        deadline = time.time() + 90
        while time.time() < deadline and not cls.collector.diag:
            time.sleep(0.1)
        assert cls.collector.diag, 'detector node did not come up (no diagnostics)'
        # Lazy: nobody listens to its outputs yet, so it must not subscribe to ~rgbd.
        time.sleep(1.0)
        cls.lazy_connections_before = cls.pub.get_num_connections()
        cls.collector.subscribe()
        deadline = time.time() + 10
        while time.time() < deadline and cls.pub.get_num_connections() == 0:
            time.sleep(0.05)
        assert cls.pub.get_num_connections() > 0, 'detector node did not subscribe to ~rgbd'
        cls.stamp_base = 1000

    def stamp(self):
        type(self).stamp_base += 1
        return rospy.Time(type(self).stamp_base, 250000000)

    def check_positions(self, msg, z, K=(120.0, 125.0, 80.0, 60.0)):
        fx, fy, cx, cy = K
        self.assertGreater(len(msg.detections), 0, 'random weights with threshold 0 must give detections')
        for d in msg.detections:
            u, v = 0.5 * (d.x1 + d.x2), 0.5 * (d.y1 + d.y2)
            expected = [(u - cx) * z / fx, (v - cy) * z / fy, z]
            np.testing.assert_allclose([d.position.x, d.position.y, d.position.z], expected, atol=2e-3)
            cov = np.array(d.position_covariance).reshape(3, 3)
            np.testing.assert_allclose(cov, cov.T, atol=1e-12)
            self.assertTrue(np.all(np.linalg.eigvalsh(cov) > 0), cov)
            self.assertEqual(len(d.embedding), 256)
            self.assertAlmostEqual(float(np.linalg.norm(d.embedding)), 1.0, places=4)
            self.assertEqual((d.crop.width, d.crop.height, d.crop.encoding), (32, 64, 'rgb8'))
            self.assertFalse(d.has_orientation)   # ctdet: no keypoints, no torso

    def test_0_diagnostics_say_what_runs_the_network(self):
        # config/detector.yaml's runtime (onnxruntime; resdcn18's deformable convolutions through its DeformConv),
        # or, on a machine without onnxruntime, the torchscript fallback the node announced
        try:
            import onnx  # noqa: F401  (the DCN export converts the graph with it)
            import onnxruntime  # noqa: F401
            expected = 'onnxruntime'
        except ImportError:
            expected = 'torchscript'
        with self.collector.lock:
            diag = dict(self.collector.diag)
        self.assertEqual(diag.get('runtime'), expected)
        self.assertEqual(diag.get('embedder_runtime'), '', 'the histogram embedder has no network')

    def test_1_two_cameras_in_one_window_one_message_each(self):
        batches0 = self.collector.counter('batches')
        a = make_frame('cam_a', self.stamp(), 3.0, '32FC1')
        b = make_frame('cam_b', self.stamp(), 2.0, '16UC1', K=(100.0, 100.0, 70.0, 65.0))
        self.pub.publish(a)
        self.pub.publish(b)
        msgs = self.collector.take(2)
        self.assertEqual(sorted(m.camera for m in msgs), ['cam_a', 'cam_b'])
        by_cam = {m.camera: m for m in msgs}
        for sent in (a, b):
            got = by_cam[sent.camera]
            self.assertEqual(got.header.stamp, sent.header.stamp)
            self.assertEqual(got.header.frame_id, sent.header.frame_id)
            self.assertEqual(got.detector, NODE)
        self.check_positions(by_cam['cam_a'], 3.0)
        self.check_positions(by_cam['cam_b'], 2.0, K=(100.0, 100.0, 70.0, 65.0))
        # Both frames ran as one batch (one forward pass).
        self.assertEqual(self.collector.wait_diag('batches', batches0 + 1), batches0 + 1)
        self.assertEqual(self.collector.counter('last_batch_size'), 2)

    def test_2_latest_frame_per_camera_wins(self):
        superseded0 = self.collector.counter('frames_superseded')
        frames = [make_frame('cam_a', self.stamp(), 1.5) for _ in range(3)]
        for f in frames:
            self.pub.publish(f)
        msgs = self.collector.take(1)
        self.assertEqual(len(msgs), 1)
        self.assertEqual(msgs[0].header.stamp, frames[-1].header.stamp)
        self.check_positions(msgs[0], 1.5)
        self.assertEqual(self.collector.wait_diag('frames_superseded', superseded0 + 2), superseded0 + 2)

    def test_3_bad_frames_are_dropped_and_counted(self):
        bad0 = self.collector.counter('frames_bad')
        bad = [
            make_frame('bad_encoding', self.stamp(), 2.0, color__encoding='mono8'),
            make_frame('bad_size', self.stamp(), 2.0, depth__height=H // 2, depth__data=b'\0' * (W * 4 * H // 2)),
            make_frame('zero_k', self.stamp(), 2.0, color_info__K=[0.0] * 9),
            make_frame('nan_k', self.stamp(), 2.0, depth_info__K=[float('nan')] * 9),
            make_frame('no_depth', self.stamp(), 0.0, '16UC1'),
            make_frame('short_data', self.stamp(), 2.0, color__data=b'\0' * 10),
        ]
        for f in bad:
            self.pub.publish(f)
        self.assertEqual(self.collector.take(0, timeout=0), [])
        self.assertEqual(self.collector.wait_diag('frames_bad', bad0 + len(bad)), bad0 + len(bad))
        # The node is still alive and well.
        good = make_frame('cam_a', self.stamp(), 2.5)
        self.pub.publish(good)
        msgs = self.collector.take(1)
        self.assertEqual([m.header.stamp for m in msgs], [good.header.stamp])
        self.check_positions(msgs[0], 2.5)

    def test_4_unregistered_depth_through_tf(self):
        broadcaster = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.stamp = rospy.Time(0)
        t.header.frame_id = 'cam_c_depth_optical_frame'
        t.child_frame_id = 'cam_c_color_optical_frame'
        t.transform.translation.x = 0.015            # colour camera 15 mm right of and 10 cm in front of the
        t.transform.translation.z = 0.1              # depth camera
        t.transform.rotation.w = 1.0
        broadcaster.sendTransform(t)
        time.sleep(0.5)
        f = make_frame('cam_c', self.stamp(), 2.0, depth_frame='cam_c_depth_optical_frame')
        self.pub.publish(f)
        msgs = self.collector.take(1)
        self.assertEqual(len(msgs), 1)
        self.assertEqual(msgs[0].header.frame_id, 'cam_c_color_optical_frame')
        # The plane at z = 2 m of the depth camera is at z = 1.9 m in the colour optical frame.
        self.check_positions(msgs[0], 1.9)

    def test_4b_a_frame_without_depth_is_lifted_onto_the_ground(self):
        """~lift_mode auto (this node): an empty depth image -> foot point on the z = 0 plane of ~ground_frame."""
        theta, height = np.radians(60.0), 1.5        # camera 1.5 m up, pitched 60 deg down: every ray hits the floor
        c, s_ = np.cos(theta), np.sin(theta)
        R = np.array([[0.0, -s_, c], [-1.0, 0.0, 0.0], [0.0, -c, -s_]])   # optical axes x, y, z in ground coords
        w = 0.5 * np.sqrt(1.0 + np.trace(R))
        quat = [(R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w), w]
        broadcaster = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.stamp = rospy.Time(0)
        t.header.frame_id = 'ground'
        t.child_frame_id = 'cam_g_color_optical_frame'
        t.transform.translation.z = height
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w) = quat
        broadcaster.sendTransform(t)
        time.sleep(0.5)
        f = make_frame('cam_g', self.stamp(), 2.0)
        f.depth = Image()                              # what the gate sends for a camera without depth
        self.pub.publish(f)
        msgs = self.collector.take(1)
        self.assertEqual(len(msgs), 1)
        self.assertGreater(len(msgs[0].detections), 0)
        fx, fy, cx, cy = 120.0, 125.0, 80.0, 60.0
        centre = np.array([0.0, 0.0, height])
        for d in msgs[0].detections:
            ray = R @ np.array([(0.5 * (d.x1 + d.x2) - cx) / fx, (max(d.y1, d.y2) - cy) / fy, 1.0])
            foot = centre + (height / -ray[2]) * ray                     # on z = 0 of the ground frame
            expected = R.T @ (foot + [0.0, 0.0, 0.9] - centre)          # 0.9 m up, in the optical frame
            np.testing.assert_allclose([d.position.x, d.position.y, d.position.z], expected, atol=1e-3)
            cov = np.array(d.position_covariance).reshape(3, 3)
            self.assertTrue(np.all(np.linalg.eigvalsh(cov) > 0), cov)
        # Without tf for the ground frame the frame is dropped and counted, the node goes on.
        bad0 = self.collector.counter('frames_bad')
        f = make_frame('cam_no_tf', self.stamp(), 2.0)
        f.depth = Image()
        self.pub.publish(f)
        self.assertEqual(self.collector.take(0, timeout=0), [])
        self.assertEqual(self.collector.wait_diag('frames_bad', bad0 + 1), bad0 + 1)

    def test_5_debug_image_while_subscribed(self):
        images = []
        sub = rospy.Subscriber(f'/{NODE}/debug_image', Image, images.append, queue_size=5)
        deadline = time.time() + 5
        while time.time() < deadline and sub.get_num_connections() == 0:
            time.sleep(0.05)
        f = make_frame('cam_a', self.stamp(), 2.0)
        self.pub.publish(f)
        self.collector.take(1)
        sub.unregister()
        self.assertEqual(len(images), 1)
        self.assertEqual((images[0].width, images[0].height, images[0].encoding), (W, H, 'rgb8'))
        self.assertEqual(images[0].header.stamp, f.header.stamp)

    def test_6_missing_weights_fails_at_start_up(self):
        missing = '/nonexistent/ctdet_coco_resdcn18.pth'
        env = dict(os.environ)
        proc = subprocess.run(['rosrun', 'map_tracking', 'detector', '__name:=detector_missing_weights',
                               f'_weights:={missing}', '_input_size:=128'],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=90, text=True)
        self.assertNotEqual(proc.returncode, 0, proc.stdout)
        self.assertIn(missing, proc.stdout)
        self.assertIn('download', proc.stdout)


    def test_7_unsubscribes_when_nobody_listens(self):
        self.assertEqual(self.lazy_connections_before, 0)
        self.collector.sub.unregister()
        deadline = time.time() + 10
        while time.time() < deadline and self.pub.get_num_connections() > 0:
            time.sleep(0.05)
        self.assertEqual(self.pub.get_num_connections(), 0)
        # Frames now go nowhere and nothing is published.
        published0 = self.collector.counter('frames_published')
        self.pub.publish(make_frame('cam_a', self.stamp(), 2.0))
        time.sleep(1.5)
        self.assertEqual(self.collector.counter('frames_published'), published0)


    def test_8_pose_detector_lifts_keypoints(self):
        from map_tracking.detection.labels import COCO_KEYPOINTS
        got = []
        sub = rospy.Subscriber('/pose_detector/detections', Detections, got.append, queue_size=5)
        pub = rospy.Publisher('/pose_detector/rgbd', RGBDFrame, queue_size=5)
        deadline = time.time() + 90   # the node may still be building DLA-34
        while time.time() < deadline and pub.get_num_connections() == 0:
            time.sleep(0.1)
        self.assertGreater(pub.get_num_connections(), 0, 'pose_detector did not subscribe to ~rgbd')
        f = make_frame('cam_p', self.stamp(), 2.5, '16UC1')
        pub.publish(f)
        deadline = time.time() + 30
        while time.time() < deadline and not got:
            time.sleep(0.05)
        sub.unregister()
        self.assertEqual(len(got), 1)
        msg = got[0]
        self.assertEqual((msg.header.stamp, msg.detector), (f.header.stamp, 'pose_detector'))
        self.assertGreater(len(msg.detections), 0)
        fx, fy, cx, cy, z = 120.0, 125.0, 80.0, 60.0, 2.5
        self.assertGreater(sum(k.valid for d in msg.detections for k in d.keypoints), 0)
        for d in msg.detections:
            self.assertEqual([k.name for k in d.keypoints], list(COCO_KEYPOINTS))
            self.assertEqual(len(d.embedding), 0)
            self.assertEqual(d.crop.width, 0)
            for k in d.keypoints:
                inside = 0 <= k.u < W and 0 <= k.v < H
                if k.valid:
                    np.testing.assert_allclose([k.position.x, k.position.y, k.position.z],
                                               [(k.u - cx) * z / fx, (k.v - cy) * z / fy, z], atol=2e-3)
                elif inside:
                    self.fail(f'keypoint {k.name} at ({k.u}, {k.v}) inside the image on valid depth not lifted')
            if d.has_orientation:
                q = d.orientation
                self.assertAlmostEqual(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0, places=6)


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_detector_node', TestDetectorNode)
