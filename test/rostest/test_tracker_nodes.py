#!/usr/bin/python3
"""rostest of map_transformer + tracker (test/rostest/tracker.test).

The test node is the robot: it publishes a static tf tree and, for 3 s, the Detections of one
person walking in front of the camera, in the camera's optical frame, as a detector would. A second
camera ("side", yawed by 20 deg) sees the same person for the middle 2 s, with the same stamps
(synchronised capture) and 0.1 m of extrinsic disagreement: still one track. It then stops and
waits for the track to end. Everything the nodes publish is recorded once (setUpClass);
each test checks one aspect.

tf tree (static):
  map -> base_link:                 translation (2, 1, 0), yaw +90 deg
  base_link -> front_color_optical_frame: translation (0.2, 0, 1.1), REP 103 optical rotation
                                    (x, y, z, w) = (-0.5, 0.5, -0.5, 0.5)
Composed by hand (also in test/gtest/transform/test_detections_transform.cpp):
  camera -> base: x_b = z_o + 0.2, y_b = -x_o, z_b = -y_o + 1.1
  base -> map:    x_m = -y_b + 2,  y_m = x_b + 1, z_m = z_b
  => x_m = x_o + 2, y_m = z_o + 1.2, z_m = -y_o + 1.1
The person walks in map at p(t) = (3 + 0.5 t, 5.2 - 0.3 t, 1.0), i.e. in the optical frame at
(1 + 0.5 t, 0.1, 4 - 0.3 t); velocity (0.5, -0.3, 0) m/s in map.
"""
import math
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from visualization_msgs.msg import Marker, MarkerArray

from rostest_helpers import quat_mul, recorder, rotation, static_tf

from map_tracking.msg import Detection, Detections, Tracks, Track

CAMERA_FRAME = 'front_color_optical_frame'
SIDE_FRAME = 'side_color_optical_frame'
SIDE_FRAMES = range(5, 25)            # frames the side camera sees the person in
SIDE_ERROR = np.array([0.08, -0.06, 0.0])  # m, in map: the side camera's extrinsic disagreement
RATE_HZ = 10.0
FRAMES = 30               # 3 s of walking
NAN_FRAME = 10            # this frame also carries a detection with a NaN position
MAX_AGE = 1.0             # tracker.test
VELOCITY = (0.5, -0.3, 0.0)
# Optical-frame covariance diag(x right, y down, z depth) = (0.01, 0.02, 0.09) m^2; in map
# (x_m <- x_o, y_m <- z_o, z_m <- y_o): diag(0.01, 0.09, 0.02).
COV_OPTICAL = (0.01, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.09)
COV_MAP = (0.01, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.02)


def truth_map(t):
    return (3.0 + VELOCITY[0] * t, 5.2 + VELOCITY[1] * t, 1.0)


def truth_optical(t):
    x_m, y_m, z_m = truth_map(t)
    return (x_m - 2.0, 1.1 - z_m, y_m - 1.2)


OPTICAL_Q = (-0.5, 0.5, -0.5, 0.5)
BASE_IN_MAP = ((2.0, 1.0, 0.0), (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)))
SIDE_IN_BASE = ((0.1, 0.3, 1.4), quat_mul((0.0, 0.0, math.sin(math.radians(10)), math.cos(math.radians(10))),
                                          OPTICAL_Q))


def side_optical(p_map):
    """A map point in the side camera's optical frame (numerically, through the two transforms)."""
    p_base = rotation(BASE_IN_MAP[1]).T @ (np.asarray(p_map) - BASE_IN_MAP[0])
    return tuple(rotation(SIDE_IN_BASE[1]).T @ (p_base - SIDE_IN_BASE[0]))


def detection(position, embedding=(1.0, 0.0, 0.0, 0.0)):
    d = Detection()
    d.label = 'person'
    d.class_id = 0
    d.score = 0.9
    d.x1, d.y1, d.x2, d.y2 = 100.0, 50.0, 160.0, 230.0
    d.position.x, d.position.y, d.position.z = position
    d.position_covariance = list(COV_OPTICAL)
    d.embedding = list(embedding)
    return d


class TestTrackerNodes(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_tracker_nodes')
        cls.broadcaster = tf2_ros.StaticTransformBroadcaster()
        cls.broadcaster.sendTransform([
            static_tf('map', 'base_link', *BASE_IN_MAP),
            static_tf('base_link', CAMERA_FRAME, (0.2, 0.0, 1.1), OPTICAL_Q),
            static_tf('base_link', SIDE_FRAME, *SIDE_IN_BASE),
        ])
        cls.detection_markers = recorder('detection_markers', MarkerArray)
        cls.transformed = recorder('detections', Detections)
        cls.tracks = recorder('tracks', Tracks)
        cls.markers = recorder('markers', MarkerArray)
        cls.diagnostics = recorder('/diagnostics', DiagnosticArray)
        camera_pub = rospy.Publisher('front/bbox_detector/detections', Detections, queue_size=100)
        side_pub = rospy.Publisher('side/bbox_detector/detections', Detections, queue_size=100)
        tracker_pub = rospy.Publisher('detections', Detections, queue_size=10)

        deadline = time.monotonic() + 30.0
        topics = ('detections', 'tracks', 'markers')
        while time.monotonic() < deadline and not rospy.is_shutdown():
            published = {name for name, _ in rospy.get_published_topics()}
            if (camera_pub.get_num_connections() >= 1 and side_pub.get_num_connections() >= 1
                    and tracker_pub.get_num_connections() >= 1
                    and all(rospy.resolve_name(t) in published for t in topics)):
                break
            time.sleep(0.1)
        else:
            raise AssertionError('map_transformer / tracker did not come up within 30 s')
        time.sleep(1.0)  # subscriber connections of our own recorders, tf_static latched

        def message(frame_id, stamp, detections, camera='front'):
            m = Detections()
            m.header.stamp = stamp
            m.header.frame_id = frame_id
            m.camera = camera
            m.detector = 'bbox_detector'
            m.detections = detections
            return m

        # A camera whose transform never arrives: map_transformer drops it after transform_timeout.
        cls.unknown_stamp = rospy.Time.now()
        camera_pub.publish(message('nowhere_optical_frame', cls.unknown_stamp, [detection((0.0, 0.0, 2.0))]))
        # Detections straight to the tracker, still in the camera frame: the tracker drops them.
        tracker_pub.publish(message(CAMERA_FRAME, rospy.Time.now(), [detection((0.0, 0.0, 2.0))]))
        time.sleep(0.5)

        cls.walk = []  # (stamp, t since start)
        start = None
        for k in range(FRAMES):
            stamp = rospy.Time.now()
            start = start or stamp
            t = (stamp - start).to_sec()
            dets = [detection(truth_optical(t))]
            if k == NAN_FRAME:
                dets.append(detection((float('nan'), 0.0, 3.0), embedding=(0.0, 1.0, 0.0, 0.0)))
            camera_pub.publish(message(CAMERA_FRAME, stamp, dets))
            if k in SIDE_FRAMES:
                seen = np.asarray(truth_map(t)) + SIDE_ERROR
                side_pub.publish(message(SIDE_FRAME, stamp, [detection(side_optical(seen))], camera='side'))
            cls.walk.append((stamp, t))
            time.sleep(1.0 / RATE_HZ)
        cls.last_stamp = cls.walk[-1][0]

        # Wait for the track to end (max_age after the last detection), then a little more.
        deadline = time.monotonic() + MAX_AGE + 5.0
        while time.monotonic() < deadline and cls._ended() is None:
            time.sleep(0.05)
        time.sleep(0.3)
        # One message stamped 5 s before the last processed one (a detector replaying old data): a bad
        # message, dropped and counted, not a reset (that needs every message for ~time_jump_evidence to be
        # that old: tracker_stamp_jump.test).
        cls.markers_before_reset = len(cls.markers.snapshot())
        tracker_pub.publish(message('map', cls.last_stamp - rospy.Duration(5.0), []))
        time.sleep(0.6)  # diagnostics (period 0.2 s) after the end

    @classmethod
    def tearDownClass(cls):
        # Measured, not asserted: delay from a frame's stamp (= its publication time here) to the
        # tracks message for it, through map_transformer and the tracker's reorder buffer.
        for what, recorder in (('detections (map_transformer)', cls.transformed), ('tracks (tracker)', cls.tracks)):
            arrivals = {m.header.stamp: received for received, m in recorder.snapshot()
                        if m.header.frame_id == 'map' and getattr(m, 'camera', 'front') == 'front'}
            delays = sorted(arrivals[s] - s.to_sec() for s, _ in cls.walk if s in arrivals)
            if delays:
                print(f'latency stamp -> {what} over {len(delays)} frames: median {1e3 * delays[len(delays) // 2]:.1f} '
                      f'ms, max {1e3 * delays[-1]:.1f} ms (tracker: reorder_latency 50 ms)', flush=True)

    @classmethod
    def _ended(cls):
        """The first tracks message after the walk that has no track (receipt time, msg)."""
        for received, msg in cls.tracks.snapshot():
            if msg.header.stamp >= cls.last_stamp and received > cls.last_stamp.to_sec() and not msg.tracks:
                return received, msg
        return None

    def _confirmed_ids(self):
        return {t.id for _, m in self.tracks.snapshot() for t in m.tracks if t.state == Track.CONFIRMED}

    def _status(self, name_suffix):
        found = None
        for _, array in self.diagnostics.snapshot():
            for s in array.status:
                if s.name.endswith(name_suffix):
                    found = s
        self.assertIsNotNone(found, f'no /diagnostics status named *{name_suffix}')
        return {kv.key: kv.value for kv in found.values}

    # --- map_transformer ----------------------------------------------------------------------

    def test_transformer_output_in_map_at_hand_computed_position(self):
        by_stamp = {m.header.stamp: m for _, m in self.transformed.snapshot()
                    if m.header.frame_id == 'map' and m.camera == 'front'}
        first_stamp, _ = self.walk[0]
        self.assertIn(first_stamp, by_stamp, 'first walking frame not transformed')
        m = by_stamp[first_stamp]
        self.assertEqual('front', m.camera)
        self.assertEqual('bbox_detector', m.detector)
        self.assertEqual(1, len(m.detections))
        d = m.detections[0]
        # First frame (t = 0): optical (1.0, 0.1, 4.0) -> map (3.0, 5.2, 1.0), by the formulas above.
        self.assertAlmostEqual(3.0, d.position.x, delta=1e-6)
        self.assertAlmostEqual(5.2, d.position.y, delta=1e-6)
        self.assertAlmostEqual(1.0, d.position.z, delta=1e-6)
        for expected, actual in zip(COV_MAP, d.position_covariance):
            self.assertAlmostEqual(expected, actual, delta=1e-9)
        self.assertEqual('person', d.label)
        self.assertEqual([1.0, 0.0, 0.0, 0.0], list(d.embedding))

    def test_transformer_shows_detections_in_rviz_while_subscribed(self):
        first_stamp, _ = self.walk[0]
        spheres = [m for _, a in self.detection_markers.snapshot() for m in a.markers
                   if m.header.stamp == first_stamp and m.ns == 'front/bbox_detector']
        self.assertEqual(1, len(spheres), 'one sphere list per transformed message')
        self.assertEqual(Marker.SPHERE_LIST, spheres[0].type)
        self.assertEqual('map', spheres[0].header.frame_id)
        self.assertEqual(1, len(spheres[0].points))
        p = spheres[0].points[0]
        self.assertAlmostEqual(3.0, p.x, delta=1e-6)
        self.assertAlmostEqual(5.2, p.y, delta=1e-6)
        self.assertAlmostEqual(1.0, p.z, delta=1e-6)

    def test_transformer_transforms_every_frame_and_drops_nan(self):
        by_stamp = {m.header.stamp: m for _, m in self.transformed.snapshot()
                    if m.header.frame_id == 'map' and m.camera == 'front'}
        for k, (stamp, t) in enumerate(self.walk):
            self.assertIn(stamp, by_stamp, f'walking frame {k} not transformed')
            d = by_stamp[stamp].detections
            self.assertEqual(1, len(d), f'frame {k}: expected exactly the valid detection')
            x, y, z = truth_map(t)
            self.assertAlmostEqual(x, d[0].position.x, delta=1e-6)
            self.assertAlmostEqual(y, d[0].position.y, delta=1e-6)
            self.assertAlmostEqual(z, d[0].position.z, delta=1e-6)
        self.assertNotIn(self.unknown_stamp, by_stamp, 'a message without transform was published')

    def test_transformer_second_camera_through_input_topics(self):
        side = {m.header.stamp: m for _, m in self.transformed.snapshot()
                if m.header.frame_id == 'map' and m.camera == 'side'}
        for k in SIDE_FRAMES:
            stamp, t = self.walk[k]
            self.assertIn(stamp, side, f'side frame {k} not transformed')
            expected = np.asarray(truth_map(t)) + SIDE_ERROR
            p = side[stamp].detections[0].position
            np.testing.assert_allclose(expected, [p.x, p.y, p.z], atol=1e-6)
        self.assertEqual(len(SIDE_FRAMES), len(side))

    def test_transformer_diagnostics_count_drops(self):
        v = self._status(': map_transformer')
        self.assertEqual('map', v['target_frame'])
        self.assertGreaterEqual(int(v['messages_dropped_no_transform']), 1)
        self.assertGreaterEqual(int(v['detections_dropped_non_finite']), 1)
        self.assertGreaterEqual(int(v['messages_published']), FRAMES + len(SIDE_FRAMES))

    # --- tracker ---------------------------------------------------------------------------------

    def test_tracker_confirms_exactly_one_track_with_right_state(self):
        tracks = self.tracks.snapshot()
        self.assertTrue(tracks, 'no tracks published')
        for _, m in tracks:
            self.assertEqual('map', m.header.frame_id)
        self.assertEqual(1, len(self._confirmed_ids()), f'confirmed ids: {self._confirmed_ids()}')
        all_ids = {t.id for _, m in tracks for t in m.tracks}
        self.assertEqual(self._confirmed_ids(), all_ids, 'spurious tentative tracks')
        # The update for the last walking frame: its stamp is the frame's stamp.
        last = [m for _, m in tracks if m.header.stamp == self.last_stamp]
        self.assertEqual(1, len(last), 'expected one tracks message for the last walking frame')
        self.assertEqual(1, len(last[0].tracks))
        track = last[0].tracks[0]
        # The side camera's views went to this track (matched) or were suppressed as duplicates of it;
        # either way there is no second track (checked above).
        cameras = {t.last_camera for _, m in tracks for t in m.tracks}
        self.assertIn('front', cameras)
        self.assertLessEqual(cameras, {'front', 'side'})
        self.assertEqual(Track.CONFIRMED, track.state)
        self.assertEqual('person', track.label)
        self.assertEqual('front', track.last_camera)
        self.assertGreaterEqual(track.hits, FRAMES - 1)  # the side views may count as duplicates
        x, y, z = truth_map(self.walk[-1][1])
        self.assertAlmostEqual(x, track.position.x, delta=0.1)
        self.assertAlmostEqual(y, track.position.y, delta=0.1)
        self.assertAlmostEqual(z, track.position.z, delta=0.1)
        self.assertAlmostEqual(VELOCITY[0], track.velocity.x, delta=0.15)
        self.assertAlmostEqual(VELOCITY[1], track.velocity.y, delta=0.15)
        self.assertAlmostEqual(VELOCITY[2], track.velocity.z, delta=0.15)

    def test_markers_show_body_label_trajectory_of_the_track(self):
        ids = self._confirmed_ids()
        self.assertEqual(1, len(ids))
        tid = next(iter(ids))
        added = {}
        for _, array in self.markers.snapshot():
            for m in array.markers:
                if m.action == Marker.ADD and m.id == tid:
                    added[m.ns] = m  # the latest of each namespace
        for ns, marker_type in (('track_body', Marker.CYLINDER), ('track_label', Marker.TEXT_VIEW_FACING),
                                ('track_velocity', Marker.ARROW), ('track_trajectory', Marker.LINE_STRIP),
                                ('track_prediction', Marker.LINE_STRIP)):
            self.assertIn(ns, added, f'no {ns} marker for track {tid}')
            self.assertEqual(marker_type, added[ns].type, ns)
            self.assertEqual('map', added[ns].header.frame_id, ns)
        self.assertIn(f'#{tid}', added['track_label'].text)
        self.assertIn('person', added['track_label'].text)
        self.assertGreaterEqual(len(added['track_trajectory'].points), 10)
        self.assertGreaterEqual(len(added['track_prediction'].points), 2)
        self.assertLess(added['track_prediction'].color.a, added['track_trajectory'].color.a)
        # Same colour for every marker of the id.
        self.assertEqual((added['track_body'].color.r, added['track_body'].color.g),
                         (added['track_trajectory'].color.r, added['track_trajectory'].color.g))
        x, y, _ = truth_map(self.walk[-1][1])
        body = added['track_body'].pose.position
        self.assertAlmostEqual(x, body.x, delta=0.15)
        self.assertAlmostEqual(y, body.y, delta=0.15)

    def test_track_deleted_after_max_age_with_delete_markers(self):
        ended = self._ended()
        self.assertIsNotNone(ended, 'the track was not deleted after the detections stopped')
        received, _ = ended
        waited = received - self.last_stamp.to_sec()
        self.assertGreaterEqual(waited, MAX_AGE, f'track deleted {waited:.3f} s after the last detection')
        self.assertLess(waited, MAX_AGE + 1.0, f'track deleted {waited:.3f} s after the last detection')
        tid = next(iter(self._confirmed_ids()))
        deleted = {m.ns for _, a in self.markers.snapshot() for m in a.markers
                   if m.action == Marker.DELETE and m.id == tid}
        for ns in ('track_body', 'track_label', 'track_velocity', 'track_trajectory', 'track_prediction'):
            self.assertIn(ns, deleted, f'no DELETE marker {ns} for track {tid}')

    def test_one_stamp_far_back_is_dropped_not_a_reset(self):
        after = self.markers.snapshot()[self.markers_before_reset:]
        self.assertFalse(any(m.action == Marker.DELETEALL for _, a in after for m in a.markers),
                         'DELETEALL marker (a reset) after one message 5 s back')
        v = self._status(': tracker')
        self.assertEqual('0', v['time_jump_resets'])
        self.assertEqual('1', v['messages_old_stamp'])

    def test_tracker_diagnostics_count_wrong_frame_and_updates(self):
        v = self._status(': tracker')
        self.assertGreaterEqual(int(v['messages_wrong_frame']), 1)
        self.assertGreaterEqual(int(v['batches_processed']), FRAMES + len(SIDE_FRAMES))
        self.assertEqual('1', v['tracks_confirmed_total'])
        self.assertGreaterEqual(int(v['tracks_deleted']), 1)
        self.assertEqual('0', v['tracks'])


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_tracker_nodes', TestTrackerNodes)
