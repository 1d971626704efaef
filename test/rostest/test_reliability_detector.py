#!/usr/bin/python3
"""Reliability of the detector node (test/rostest/reliability_detector.test, issue 10).

Bad RGBDFrames that detector.test does not send: wrong depth / colour encodings, colour and depth of different
sizes (depth larger than colour), all-NaN / all-inf / all-zero float depth, empty colour or depth images,
negative / infinite / NaN / zero intrinsics of colour or depth; a bad frame sharing a batch with a good one; two
cameras of different resolutions in one batch; frames with more than ~max_image_pixels. Each bad frame is dropped and counted (frames_bad, last_problem in
/diagnostics) with a warning on /rosout naming the camera and the reason, the node stays alive, and good frames
give detections after it.
"""
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image

from reliability_helpers import DiagnosticsWatch, RosoutWatch, node_alive, wait_for

from map_tracking.msg import Detections, RGBDFrame

NODE = 'detector'
DIAG = f'{NODE}: detector'
K0 = (120.0, 125.0, 80.0, 60.0)


def camera_info(K, frame_id, w, h):
    fx, fy, cx, cy = K
    info = CameraInfo(width=w, height=h, distortion_model='plumb_bob', D=[0.0] * 5)
    info.header.frame_id = frame_id
    info.K = [fx, 0, cx, 0, fy, cy, 0, 0, 1]
    return info


def make_frame(camera, stamp, z=2.0, encoding='32FC1', size=(160, 120), depth_size=None, color_K=K0,
               depth_K=None, depth_value=None, color_encoding='rgb8'):
    """A textured colour image and a depth plane at z metres (or filled with depth_value)."""
    w, h = size
    dw, dh = depth_size or size
    frame_id = f'{camera}_color_optical_frame'
    rng = np.random.default_rng(5)
    rgb = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
    msg = RGBDFrame(camera=camera)
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.color = Image(height=h, width=w, encoding=color_encoding, step=w * 3, data=rgb.tobytes())
    msg.color.header = msg.header
    value = z if depth_value is None else depth_value
    if encoding == '16UC1':
        depth = np.full((dh, dw), int(round(value * 1000)), np.uint16)
    elif encoding in ('32FC1',):
        depth = np.full((dh, dw), value, np.float32)
    else:   # a foreign encoding with 2-byte pixels
        depth = np.full((dh, dw), 2000, np.uint16)
    msg.depth = Image(height=dh, width=dw, encoding=encoding, step=dw * depth.itemsize, data=depth.tobytes())
    msg.depth.header = msg.header
    msg.color_info = camera_info(color_K, frame_id, w, h)
    msg.depth_info = camera_info(depth_K or color_K, frame_id, dw, dh)
    return msg


class TestReliabilityDetector(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_reliability_detector')
        cls.rosout = RosoutWatch()
        cls.diag = DiagnosticsWatch()
        cls.lock = threading.Lock()
        cls.messages = []
        cls.pub = rospy.Publisher(f'/{NODE}/rgbd', RGBDFrame, queue_size=50)
        # The node imports torch and builds the model: wait for its diagnostics, then listen (it subscribes
        # ~rgbd only while someone listens to its detections).
        assert wait_for(lambda: cls.diag.status(DIAG), timeout=120), 'detector did not come up'
        rospy.Subscriber(f'/{NODE}/detections', Detections, cls._on_dets, queue_size=100)
        assert wait_for(lambda: cls.pub.get_num_connections() > 0, timeout=20), 'detector never subscribed ~rgbd'
        time.sleep(0.5)
        cls.stamp_base = 2000

    @classmethod
    def _on_dets(cls, msg):
        with cls.lock:
            cls.messages.append(msg)

    def stamp(self):
        type(self).stamp_base += 1
        return rospy.Time(type(self).stamp_base, 0)

    def received(self, stamp):
        with self.lock:
            return [m for m in self.messages if m.header.stamp == stamp]

    def assert_good_frame_detected(self, camera='good', **kwargs):
        f = make_frame(camera, self.stamp(), **kwargs)
        self.pub.publish(f)
        self.assertTrue(wait_for(lambda: self.received(f.header.stamp), timeout=30),
                        f'a good frame of {camera} gave no detections message')
        msg = self.received(f.header.stamp)[0]
        self.assertGreater(len(msg.detections), 0)
        return msg

    def send_bad(self, cases):
        """Publish every (camera, frame, reason); check counted, said, not published; return nothing."""
        self.diag.fresh(DIAG)
        bad0 = self.diag.counter(DIAG, 'frames_bad')
        mark = self.rosout.mark()
        for _, frame, _ in cases:
            self.pub.publish(frame)
            time.sleep(0.02)
        self.assertEqual(self.diag.wait_counter(DIAG, 'frames_bad', bad0 + len(cases), timeout=30),
                         bad0 + len(cases), 'not every bad frame was counted')
        for camera, frame, reason in cases:
            logs = self.rosout.wait(f'/{NODE}', f"dropping frames of camera '{camera}'", since=mark, timeout=10)
            self.assertTrue(any(reason in m for m in logs),
                            f'{camera}: no warning naming {reason!r}; got {logs}')
            self.assertEqual(self.received(frame.header.stamp), [], f'{camera}: a bad frame was published')
        self.assertEqual(self.diag.status(DIAG)[0], 1, 'diagnostics must be WARN after bad frames')
        self.assertTrue(node_alive(f'/{NODE}'), 'the detector died')

    def test_1_wrong_encodings(self):
        s = self.stamp
        self.send_bad([
            ('enc_mono16', make_frame('enc_mono16', s(), encoding='mono16'), "unsupported depth encoding 'mono16'"),
            ('enc_8uc1', make_frame('enc_8uc1', s(), encoding='8UC1'), "unsupported depth encoding '8UC1'"),
            ('enc_rgba8', make_frame('enc_rgba8', s(), color_encoding='rgba8'),
             "unsupported colour encoding 'rgba8'"),
        ])
        self.assert_good_frame_detected()

    def test_2_colour_and_depth_of_different_sizes(self):
        s = self.stamp
        self.send_bad([
            ('size_wide', make_frame('size_wide', s(), depth_size=(320, 120)), 'differ in size'),
            ('size_big', make_frame('size_big', s(), depth_size=(320, 240), encoding='16UC1'), 'differ in size'),
        ])
        self.assert_good_frame_detected()

    def test_3_all_nan_all_inf_all_zero_depth(self):
        s = self.stamp
        self.send_bad([
            ('depth_nan', make_frame('depth_nan', s(), depth_value=float('nan')), 'depth image has no valid pixel'),
            ('depth_inf', make_frame('depth_inf', s(), depth_value=float('inf')), 'depth image has no valid pixel'),
            ('depth_zero32', make_frame('depth_zero32', s(), depth_value=0.0), 'depth image has no valid pixel'),
            ('depth_neg', make_frame('depth_neg', s(), depth_value=-1.0), 'depth image has no valid pixel'),
        ])
        self.assert_good_frame_detected()

    def test_4_empty_images(self):
        s = self.stamp
        empty_color = make_frame('empty_color', s())
        empty_color.color = Image(height=0, width=0, encoding='rgb8', step=0, data=b'')
        empty_depth = make_frame('empty_depth', s())
        empty_depth.depth = Image(height=0, width=0, encoding='32FC1', step=0, data=b'')
        self.send_bad([('empty_color', empty_color, 'empty rgb8 image'),
                       ('empty_depth', empty_depth, 'empty 32FC1 image')])
        self.assert_good_frame_detected()

    def test_5_zero_negative_non_finite_intrinsics(self):
        s, nan, inf = self.stamp, float('nan'), float('inf')
        self.send_bad([
            ('k_neg_fx', make_frame('k_neg_fx', s(), color_K=(-120.0, 125.0, 80.0, 60.0)),
             'colour intrinsics focal length not positive'),
            ('k_zero_fy', make_frame('k_zero_fy', s(), color_K=(120.0, 0.0, 80.0, 60.0)),
             'colour intrinsics focal length not positive'),
            ('k_inf_cx', make_frame('k_inf_cx', s(), color_K=(120.0, 125.0, inf, 60.0)),
             'colour intrinsics not finite'),
            ('k_nan_fx', make_frame('k_nan_fx', s(), color_K=(nan, 125.0, 80.0, 60.0)),
             'colour intrinsics not finite'),
            ('k_depth_neg', make_frame('k_depth_neg', s(), depth_K=(120.0, -125.0, 80.0, 60.0)),
             'depth intrinsics focal length not positive'),
            ('k_depth_zero', make_frame('k_depth_zero', s(), depth_K=(0.0, 0.0, 0.0, 0.0)),
             'depth intrinsics focal length not positive'),
        ])
        self.assert_good_frame_detected()

    def test_6_bad_frame_in_a_batch_with_good_ones_of_other_sizes(self):
        """One window: a bad frame, a 160x120 and a 320x240 camera; the good two come out, the bad one is counted."""
        self.diag.fresh(DIAG)
        bad0 = self.diag.counter(DIAG, 'frames_bad')
        batches0 = self.diag.counter(DIAG, 'batches')
        bad = make_frame('mixed_bad', self.stamp(), depth_value=float('nan'))
        small = make_frame('mixed_small', self.stamp(), z=3.0)
        large = make_frame('mixed_large', self.stamp(), z=2.0, size=(320, 240), encoding='16UC1',
                           color_K=(240.0, 250.0, 160.0, 120.0))
        for f in (bad, small, large):
            self.pub.publish(f)
        for f, z, K in ((small, 3.0, K0), (large, 2.0, (240.0, 250.0, 160.0, 120.0))):
            self.assertTrue(wait_for(lambda: self.received(f.header.stamp), timeout=30), f.camera)
            fx, fy, cx, cy = K
            for d in self.received(f.header.stamp)[0].detections:
                u, v = 0.5 * (d.x1 + d.x2), 0.5 * (d.y1 + d.y2)
                np.testing.assert_allclose([d.position.x, d.position.y, d.position.z],
                                           [(u - cx) * z / fx, (v - cy) * z / fy, z], atol=2e-3)
        self.assertEqual(self.diag.wait_counter(DIAG, 'frames_bad', bad0 + 1), bad0 + 1)
        self.assertEqual(self.received(bad.header.stamp), [])
        self.assertGreater(self.diag.wait_counter(DIAG, 'batches', batches0 + 1), batches0)
        self.assertEqual(self.diag.counter(DIAG, 'pipeline_errors'), 0)
        self.assertTrue(node_alive(f'/{NODE}'))

    def test_7_frames_above_max_image_pixels(self):
        """~max_image_pixels is 100000 in reliability_detector.test (the default, 4096 x 4096, would need frames
        of 50 MB): 400 x 300 colour, or 400 x 300 depth beside 160 x 120 colour, are dropped with the reason."""
        s = self.stamp
        self.send_bad([
            ('px_colour', make_frame('px_colour', s(), size=(400, 300)), 'colour image 400x300 has more than '
                                                                        '~max_image_pixels = 100000 pixels'),
            ('px_depth', make_frame('px_depth', s(), depth_size=(400, 300)), 'depth image 400x300 has more than'),
        ])
        self.assert_good_frame_detected(size=(320, 240), color_K=(240.0, 250.0, 160.0, 120.0))


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_reliability_detector', TestReliabilityDetector)
