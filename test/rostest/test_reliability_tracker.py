#!/usr/bin/python3
"""Reliability of map_transformer + tracker (test/rostest/reliability_tracker.test, issue 10).

The test node is the robot: a tf tree with a DYNAMIC map -> odom (20 Hz, as a localiser publishes it; it can be
paused or stepped) above static odom -> base_link -> two cameras (front looks ahead, side looks back), and two
people seen at 10 Hz: A by the front camera, B by the side camera, whose frames are stamped 50 ms earlier and
published after the front ones (a slower camera: frames out of order across cameras). Each test injects one fault
and checks what the user sees: the nodes are alive, a clear (throttled) message on /rosout, a counter in
/diagnostics, and the tracks kept where they should be.

Geometry: odom = base_link; front optical frame at (0, 0, 1) with the REP 103 rotation, side optical frame the same
turned by 180 deg about z. map = odom + offset (the map -> odom translation).
"""
import math
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import TransformStamped

from reliability_helpers import LOAD, LOAD_REASON, DiagnosticsWatch, RosoutWatch, node_alive, node_pid, rss_kb, wait_for
from rostest_helpers import quat_mul, recorder, rotation, static_tf

from map_tracking.msg import Detection, Detections, Track, Tracks

FRONT, SIDE = 'front_color_optical_frame', 'side_color_optical_frame'
OPTICAL_Q = (-0.5, 0.5, -0.5, 0.5)
YAW_180 = (0.0, 0.0, 1.0, 0.0)
MAX_AGE = 1.5       # reliability_tracker.test
RATE = 10.0         # Hz, both cameras
SIDE_LAG = 0.05     # s: the side camera's frames are this much older than the front ones published just before
TR, TK = ': map_transformer', ': tracker'


CAMERAS = {FRONT: ((0.0, 0.0, 1.0), OPTICAL_Q), SIDE: ((0.0, 0.0, 1.0), quat_mul(YAW_180, OPTICAL_Q))}


def to_optical(frame, p_odom):
    t, q = CAMERAS[frame]
    return tuple(rotation(q).T @ (np.asarray(p_odom, float) - t))


def person_a(t):
    return np.array([3.0, 0.5 + 0.2 * math.sin(0.4 * t), 1.0])


def person_b(t):
    return np.array([-3.0, -0.5 - 0.2 * math.sin(0.4 * t), 1.0])


def detection(position, embedding=(1.0, 0.0, 0.0, 0.0), covariance=(0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.04)):
    d = Detection(label='person', score=0.9)
    d.x1, d.y1, d.x2, d.y2 = 100.0, 50.0, 160.0, 230.0
    d.position.x, d.position.y, d.position.z = position
    d.position_covariance = list(covariance)
    d.embedding = list(embedding)
    return d


def message(frame_id, stamp, detections, camera):
    m = Detections(camera=camera, detector='bbox_detector', detections=detections)
    m.header.stamp = stamp
    m.header.frame_id = frame_id
    return m


class Robot:
    """The tf publisher (map -> odom, pausable, steppable) and the two cameras' detectors, in threads."""

    def __init__(self):
        self.lock = threading.Lock()
        self.offset = np.zeros(3)
        self.tf_paused = False
        self.running = True
        self.t0 = time.monotonic()
        self.tf = tf2_ros.TransformBroadcaster()
        self.front = rospy.Publisher('front/bbox_detector/detections', Detections, queue_size=100)
        self.side = rospy.Publisher('side/bbox_detector/detections', Detections, queue_size=100)
        self.threads = [threading.Thread(target=self._tf_loop, daemon=True),
                        threading.Thread(target=self._camera_loop, daemon=True)]

    def start(self):
        for t in self.threads:
            t.start()

    def stop(self):
        self.running = False
        for t in self.threads:
            t.join(timeout=2.0)

    def t(self):
        return time.monotonic() - self.t0

    def map_position(self, person):
        with self.lock:
            return person(self.t()) + self.offset

    def _tf_loop(self):
        while self.running and not rospy.is_shutdown():
            with self.lock:
                paused, offset = self.tf_paused, self.offset.copy()
            if not paused:
                m = TransformStamped()
                m.header.stamp = rospy.Time.now()
                m.header.frame_id, m.child_frame_id = 'map', 'odom'
                m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = offset
                m.transform.rotation.w = 1.0
                try:
                    self.tf.sendTransform(m)
                except rospy.ROSException:
                    return
            time.sleep(0.05)

    def _camera_loop(self):
        while self.running and not rospy.is_shutdown():
            now = rospy.Time.now()
            t = self.t()
            try:
                self.front.publish(message(FRONT, now, [detection(to_optical(FRONT, person_a(t)))], 'front'))
                time.sleep(0.01)
                lag = now - rospy.Duration(SIDE_LAG)
                self.side.publish(message(SIDE, lag, [detection(to_optical(SIDE, person_b(t - SIDE_LAG)),
                                                                embedding=(0.0, 1.0, 0.0, 0.0))], 'side'))
            except rospy.ROSException:
                return
            time.sleep(1.0 / RATE - 0.01)


class TestReliabilityTracker(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_reliability_tracker')
        cls.static = tf2_ros.StaticTransformBroadcaster()
        cls.static.sendTransform([static_tf('odom', 'base_link', (0, 0, 0), (0, 0, 0, 1))] +
                                 [static_tf('base_link', f, t, q) for f, (t, q) in CAMERAS.items()])
        cls.rosout = RosoutWatch()
        cls.diag = DiagnosticsWatch()
        cls.tracks = recorder('tracks', Tracks, queue_size=1000)
        cls.transformed = recorder('detections', Detections, queue_size=1000)
        cls.tracker_in = rospy.Publisher('detections', Detections, queue_size=10)
        cls.robot = Robot()
        assert wait_for(lambda: cls.robot.front.get_num_connections() and cls.robot.side.get_num_connections()
                        and cls.tracker_in.get_num_connections() and cls.diag.status(TK) and cls.diag.status(TR),
                        timeout=60), 'map_transformer / tracker did not come up within 60 s'
        time.sleep(1.0)
        cls.robot.start()
        assert wait_for(lambda: cls._people_tracked() is not None, timeout=30), \
            f'people A and B never tracked; last tracks: {cls._latest()}'

    @classmethod
    def tearDownClass(cls):
        cls.robot.stop()

    # --- what the user sees ---------------------------------------------------------------------------------

    @classmethod
    def _latest(cls):
        msgs = cls.tracks.messages()
        return msgs[-1] if msgs else None

    @classmethod
    def _confirmed(cls):
        m = cls._latest()
        return [t for t in m.tracks if t.state == Track.CONFIRMED] if m else []

    @classmethod
    def _near(cls, tracks, p, tol=0.4):
        return [t for t in tracks if math.hypot(t.position.x - p[0], t.position.y - p[1]) < tol]

    @classmethod
    def _people_tracked(cls):
        """(id of A, id of B) when the latest tracks message has exactly these two confirmed, in place."""
        confirmed = cls._confirmed()
        a = cls._near(confirmed, cls.robot.map_position(person_a))
        b = cls._near(confirmed, cls.robot.map_position(person_b))
        if len(confirmed) == 2 and len(a) == 1 and len(b) == 1:
            return a[0].id, b[0].id
        return None

    def assert_alive(self):
        for node in ('/map_transformer', '/tracker'):
            self.assertTrue(node_alive(node), f'{node} died')

    def assert_people_kept(self, ids, what):
        kept = wait_for(lambda: self._people_tracked() == ids, timeout=5)
        confirmed = [(t.id, round(t.position.x, 2), round(t.position.y, 2)) for t in self._confirmed()]
        self.assertTrue(kept, f'after {what}: tracks of A and B not kept as {ids}; now {self._people_tracked()}, '
                              f'confirmed {confirmed}')

    def counter(self, suffix, key):
        return self.diag.counter(suffix, key)

    def setUp(self):
        # Baselines of the counters must not come from a diagnostics message older than the last test.
        self.diag.fresh(TK)
        self.diag.fresh(TR)

    # --- bad input -------------------------------------------------------------------------------------------

    def test_01_embedding_of_the_wrong_length_is_rejected_and_counted(self):
        ids = self._people_tracked()
        mark = self.rosout.mark()
        invalid, created = self.counter(TK, 'detections_invalid'), self.counter(TK, 'tracks_created')
        p = to_optical(FRONT, person_a(self.robot.t()) + np.array([0.0, 2.0, 0.0]))
        bad = [detection(p, embedding=[1.0] + [0.0] * 7), detection(p, embedding=[1.0, 0.0])]  # the tracker uses 4
        self.robot.front.publish(message(FRONT, rospy.Time.now(), bad, 'front'))
        self.assertGreaterEqual(self.diag.wait_counter(TK, 'detections_invalid', invalid + 2), invalid + 2)
        logs = self.rosout.wait('/tracker', 'embedding has length 8', since=mark)
        self.assertTrue(logs, f'no warning about the embedding length: {self.rosout.dump("/tracker", mark)}')
        self.assertIn('rejected detection', logs[0])
        self.assert_people_kept(ids, 'embeddings of the wrong length')
        self.assertEqual(self.counter(TK, 'tracks_created'), created, 'a rejected detection started a track')
        self.assert_alive()

    def test_02_nan_positions_are_dropped_and_counted(self):
        ids = self._people_tracked()
        mark = self.rosout.mark()
        nan, inf = float('nan'), float('inf')
        dropped = self.counter(TR, 'detections_dropped_non_finite')
        invalid = self.counter(TK, 'detections_invalid')
        # Through map_transformer: NaN / inf positions, a NaN covariance.
        bad = [detection((nan, 0.0, 3.0)), detection((0.0, inf, 3.0)),
               detection((0.5, 0.0, 3.0), covariance=(nan, 0, 0, 0, 0.01, 0, 0, 0, 0.04))]
        self.robot.front.publish(message(FRONT, rospy.Time.now(), bad, 'front'))
        self.assertGreaterEqual(self.diag.wait_counter(TR, 'detections_dropped_non_finite', dropped + 3), dropped + 3)
        self.assertTrue(self.rosout.wait('/map_transformer', 'NaN/inf position', since=mark),
                        self.rosout.dump('/map_transformer', mark))
        # Straight to the tracker (a node publishing in the map frame itself): rejected by the core. Its warning
        # is throttled (~warn_throttle 1 s, one per kind): let test_01's pass, then 5 bad messages give 1 warning.
        time.sleep(1.2)
        mark = self.rosout.mark()
        for _ in range(5):
            self.tracker_in.publish(message('map', rospy.Time.now(), [detection((nan, 1.0, 1.0)),
                                                                      detection((1.0, 1.0, inf))], 'probe'))
            time.sleep(0.02)
        self.assertGreaterEqual(self.diag.wait_counter(TK, 'detections_invalid', invalid + 10), invalid + 10)
        logs = self.rosout.wait('/tracker', 'position is not finite', since=mark)
        self.assertTrue(logs, self.rosout.dump('/tracker', mark))
        self.assertLessEqual(len(self.rosout.find('/tracker', 'rejected detection', since=mark)), 2,
                             f'10 rejections within 0.1 s must be throttled: {self.rosout.dump("/tracker", mark)}')
        self.assert_people_kept(ids, 'NaN positions')
        self.assert_alive()

    def test_02b_each_reason_is_warned_about_within_one_throttle_period(self):
        ids = self.people_tracked_now()
        # ~warn_throttle is 1 s: let the warnings of the tests before pass.
        time.sleep(1.2)
        mark = self.rosout.mark()
        invalid = self.counter(TK, 'detections_invalid')
        p = self.robot.map_position(person_a) + np.array([0.0, 3.0, 0.0])
        kinds = {'covariance is not symmetric': detection(p, covariance=(0.01, 0.005, 0, 0, 0.01, 0, 0, 0, 0.04)),
                 'covariance is not positive semi-definite': detection(p, covariance=(-0.01, 0, 0, 0, 0.01, 0, 0,
                                                                                      0, 0.04)),
                 'embedding has zero norm': detection(p, embedding=(0.0, 0.0, 0.0, 0.0))}
        # Three reasons in one message, twice within 0.1 s: each reason once (not only the first one).
        for _ in range(2):
            self.tracker_in.publish(message('map', rospy.Time.now(), list(kinds.values()), 'probe'))
            time.sleep(0.05)
        self.assertGreaterEqual(self.diag.wait_counter(TK, 'detections_invalid', invalid + 6), invalid + 6)
        for reason in kinds:
            self.assertTrue(self.rosout.wait('/tracker', reason, since=mark), f'no warning "{reason}": '
                                                                              f'{self.rosout.dump("/tracker", mark)}')
        for reason in kinds:
            self.assertEqual(1, len(self.rosout.find('/tracker', reason, since=mark)),
                             f'"{reason}" must be throttled: {self.rosout.dump("/tracker", mark)}')
        self.assert_people_kept(ids, 'three kinds of bad detections')
        self.assert_alive()

    def people_tracked_now(self):
        ids = self._people_tracked()
        self.assertIsNotNone(ids, f'A and B not tracked: {self._confirmed()}')
        return ids

    def test_03_stamps_from_the_future_or_the_far_past_are_dropped(self):
        ids = self._people_tracked()
        mark = self.rosout.mark()
        dropped = self.counter(TR, 'messages_dropped_no_transform')
        resets = self.counter(TK, 'time_jump_resets')
        now = rospy.Time.now()
        p = to_optical(FRONT, person_a(self.robot.t()))
        # A detector with a wrong clock: 100 s ahead, 100 s behind. No tf exists at either stamp (tf of a moving
        # robot): map_transformer drops both, the tracker never sees them and does not reset.
        self.robot.front.publish(message(FRONT, now + rospy.Duration(100.0), [detection(p)], 'front'))
        self.robot.side.publish(message(FRONT, now - rospy.Duration(100.0), [detection(p)], 'side'))
        self.assertGreaterEqual(self.diag.wait_counter(TR, 'messages_dropped_no_transform', dropped + 2),
                                dropped + 2)
        self.assertTrue(self.rosout.wait('/map_transformer', 'dropped Detections of camera', since=mark),
                        self.rosout.dump('/map_transformer', mark))
        # Another reason within the same throttle period (~warn_throttle 1 s) is not hidden by the first one.
        self.robot.front.publish(message('', now, [detection(p)], 'front'))
        self.assertTrue(self.rosout.wait('/map_transformer', 'header.frame_id is empty', since=mark),
                        self.rosout.dump('/map_transformer', mark))
        future = self.counter(TK, 'messages_future_stamp')
        # Straight to the tracker, 100 s ahead: dropped and counted (not held for 100 s in the reorder buffer).
        self.tracker_in.publish(message('map', now + rospy.Duration(100.0),
                                        [detection(self.robot.map_position(person_a))], 'probe'))
        self.assertGreaterEqual(self.diag.wait_counter(TK, 'messages_future_stamp', future + 1), future + 1)
        self.assertTrue(self.rosout.wait('/tracker', 'in the future', since=mark), self.rosout.dump('/tracker', mark))
        # Straight to the tracker, one hour in the past (a node with a bad clock, a stale message replayed by a
        # bridge): one bad message, dropped and counted, not a looping bag: no reset, the people keep their ids.
        old = self.counter(TK, 'messages_old_stamp')
        self.tracker_in.publish(message('map', now - rospy.Duration(3600.0),
                                        [detection(self.robot.map_position(person_a))], 'probe'))
        self.assertGreaterEqual(self.diag.wait_counter(TK, 'messages_old_stamp', old + 1), old + 1)
        self.assertTrue(self.rosout.wait('/tracker', 'before the newest accepted one', since=mark),
                        self.rosout.dump('/tracker', mark))
        self.assert_people_kept(ids, 'stamps from the future and the far past')
        time.sleep(1.5)   # longer than ~time_jump_evidence: still no reset
        self.assert_people_kept(ids, 'a message stamped an hour in the past')
        self.assertEqual(self.counter(TK, 'time_jump_resets'), resets, 'the tracker reset')
        self.assertFalse(self.rosout.find('/tracker', 'resetting the tracker', since=mark),
                         self.rosout.dump('/tracker', mark))
        self.assert_alive()

    def test_04_frames_out_of_order_across_cameras(self):
        ids = self._people_tracked()
        # The side camera's frames (50 ms older, arriving after the front ones) all along: processed in stamp
        # order by the reorder buffer (a frame delayed by more than ~reorder_latency on a loaded machine would be
        # late: allow a few).
        late, processed = self.counter(TK, 'batches_late'), self.counter(TK, 'batches_processed')
        self.assertGreater(processed, 20)
        self.assertLessEqual(late, 0.05 * processed, f'{late} of {processed} batches late')
        # One side frame 0.5 s old (beyond ~reorder_latency 0.1 s): late, dropped, counted, said.
        mark = self.rosout.mark()
        old = rospy.Time.now() - rospy.Duration(0.5)
        self.robot.side.publish(message(SIDE, old, [detection(to_optical(SIDE, person_b(self.robot.t() - 0.5)))],
                                        'side'))
        self.assertGreaterEqual(self.diag.wait_counter(TK, 'batches_late', late + 1), late + 1)
        self.assertTrue(self.rosout.wait('/tracker', 'late Detections batch', since=mark),
                        self.rosout.dump('/tracker', mark))
        self.assert_people_kept(ids, 'a late frame')
        self.assert_alive()

    def test_05_burst_of_200_detections_in_one_frame(self):
        ids = self._people_tracked()
        created = self.counter(TK, 'tracks_created')
        published = self.counter(TR, 'detections_published')
        # 200 people on a 20 x 10 grid 6..15 m ahead, 10 m wide (none within 3 m of A).
        burst = [detection((-5.0 + 10.0 * (i % 20) / 19, 0.0, 6.0 + 9.0 * (i // 20) / 9),
                           embedding=(0.0, 0.0, 1.0, 0.0)) for i in range(200)]
        stamp = rospy.Time.now()
        sent = time.monotonic()
        self.robot.front.publish(message(FRONT, stamp, burst, 'front'))
        self.assertTrue(wait_for(lambda: any(m.header.stamp == stamp and len(m.detections) == 200
                                             for m in self.transformed.messages()), timeout=10),
                        'map_transformer did not pass the 200 detections on')
        # The 200 become tentative tracks (one tracks message may cover the burst and the next front frame when
        # the reorder buffer releases both at once, so count them rather than look for a message).
        self.assertEqual(self.diag.wait_counter(TK, 'tracks_created', created + 200), created + 200)
        largest = max(len(m.tracks) for m in self.tracks.messages() if m.header.stamp >= stamp)
        print(f'burst of 200: tracks_created +200 after {1e3 * (time.monotonic() - sent):.0f} ms (upper bound); '
              f'largest tracks message after it: {largest} tracks', flush=True)
        self.assertGreaterEqual(self.diag.wait_counter(TR, 'detections_published', published + 200), published + 200)
        # The next front frame without them deletes the 200 tentative tracks; A and B keep their ids.
        self.assertTrue(wait_for(lambda: len(self._latest().tracks) == 2, timeout=5),
                        f'{len(self._latest().tracks)} tracks left after the burst')
        self.assert_people_kept(ids, 'a burst of 200 detections')
        self.assert_alive()

    def test_05b_5000_detections_in_one_message_are_capped(self):
        ids = self._people_tracked()
        mark = self.rosout.mark()
        created = self.counter(TK, 'tracks_created')
        capped = self.counter(TK, 'detections_capped')
        # 5000 objects on a 100 x 50 grid 10..60 m beside A (0.5 m apart), straight to the tracker; the 1000 with
        # the highest scores (~max_detections_per_message in reliability_tracker.test) are the rows at x >= 50 m.
        n, cap = 5000, 1000
        origin = self.robot.map_position(person_a)
        burst = []
        for i in range(n):
            d = detection((origin[0] + 10.0 + 0.5 * (i // 100), origin[1] - 25.0 + 0.5 * (i % 100), 1.0),
                          embedding=(0.0, 0.0, 1.0, 0.0))
            d.score = 0.1 + 0.8 * i / n
            burst.append(d)
        stamp = rospy.Time.now()
        self.tracker_in.publish(message('map', stamp, burst, 'crowd'))
        self.assertEqual(self.diag.wait_counter(TK, 'detections_capped', capped + n - cap, timeout=15),
                         capped + n - cap)
        self.assertEqual(self.diag.wait_counter(TK, 'tracks_created', created + cap, timeout=15), created + cap)
        logs = self.rosout.wait('/tracker', 'max_detections_per_message', since=mark)
        self.assertTrue(logs, self.rosout.dump('/tracker', mark))
        self.assertIn("camera 'crowd'", logs[0])
        self.assertIn('5000 detections', logs[0])
        # The tracks it started are those of the highest scores. The tracks message that holds them is large and
        # may arrive after the diagnostics that counted them: wait for it.
        def started_tracks():
            return {t.id: t for m in self.tracks.messages() if m.header.stamp >= stamp for t in m.tracks
                    if t.position.x > origin[0] + 5.0}
        wait_for(lambda: len(started_tracks()) >= cap, timeout=10)
        started = started_tracks()
        self.assertEqual(cap, len(started))
        self.assertGreater(min(t.position.x for t in started.values()), origin[0] + 10.0 + 0.5 * (n - cap) / 100 - 0.1)
        # They are deleted at their first miss; A and B keep their ids.
        self.assertTrue(wait_for(lambda: len(self._latest().tracks) == 2, timeout=10),
                        f'{len(self._latest().tracks)} tracks left after the capped burst')
        self.assert_people_kept(ids, '5000 detections in one message')
        self.assert_alive()

    # --- faults ----------------------------------------------------------------------------------------------

    def test_06_tf_missing_for_5_s_then_back(self):
        old_ids = self._people_tracked()
        self.assertIsNotNone(old_ids)
        mark = self.rosout.mark()
        dropped = self.counter(TR, 'messages_dropped_no_transform')
        with self.robot.lock:
            self.robot.tf_paused = True
        self.addCleanup(self._resume_tf)
        paused_at = time.monotonic()
        # Without map -> odom the detections are dropped, the tracks coast and are deleted after max_age.
        self.assertTrue(wait_for(lambda: not self._confirmed(), timeout=MAX_AGE + 3.0),
                        'the tracks were not deleted while tf was missing')
        gone_after = time.monotonic() - paused_at
        time.sleep(max(0.0, 5.0 - (time.monotonic() - paused_at)))
        # 5 s of 2 cameras at 10 Hz = 100 messages; the first ~0.3 s may still interpolate once tf is back.
        self.assertGreaterEqual(self.diag.wait_counter(TR, 'messages_dropped_no_transform', dropped + 40),
                                dropped + 40)
        self.assertTrue(self.rosout.find('/map_transformer', 'not available within ~transform_timeout', since=mark),
                        self.rosout.dump('/map_transformer', mark))
        self.assertEqual(self.diag.status(TR)[0], 1, 'map_transformer diagnostics must be WARN while dropping')
        self._resume_tf()
        # tf is back: tracking recovers in the right places; the tracks deleted during the gap were lost less than
        # reid_max_age ago, so the people, who look as before, take their ids back (re-identification).
        self.assertTrue(wait_for(lambda: self._people_tracked() is not None, timeout=10),
                        f'tracking did not recover after tf came back: {self._confirmed()}')
        new_ids = self._people_tracked()
        self.assertEqual(sorted(new_ids), sorted(old_ids), 'the people were re-identified after the gap')
        print(f'tf missing 5 s: tracks deleted {gone_after:.2f} s after tf stopped (max_age {MAX_AGE} s), '
              f'{self.counter(TR, "messages_dropped_no_transform") - dropped} messages dropped', flush=True)
        self.assert_alive()

    def _resume_tf(self):
        with self.robot.lock:
            self.robot.tf_paused = False

    def test_07_localization_jump(self):
        self.assertIsNotNone(self._people_tracked())
        created = self.counter(TK, 'tracks_created')
        old_a, old_b = self.robot.map_position(person_a), self.robot.map_position(person_b)
        with self.robot.lock:
            self.robot.offset = self.robot.offset + np.array([1.0, -0.6, 0.0])   # the localiser corrects by 1.2 m
        # The tracks follow the people to their new map positions (same or new ids), nothing stays behind.
        self.assertTrue(wait_for(lambda: self._people_tracked() is not None, timeout=MAX_AGE + 5.0),
                        f'no tracks at the new positions after the jump: {self._confirmed()}')
        self.assertTrue(wait_for(lambda: not (self._near(self._latest().tracks, old_a) or
                                              self._near(self._latest().tracks, old_b)), timeout=MAX_AGE + 3.0),
                        'stale tracks stayed at the positions before the jump')
        self.assertIsNotNone(self._people_tracked())
        print(f'localization jump of 1.17 m: {self.counter(TK, "tracks_created") - created} new tracks '
              f'(ids now {self._people_tracked()})', flush=True)
        self.assert_alive()

    # --- load ------------------------------------------------------------------------------------------------

    @unittest.skipUnless(LOAD, LOAD_REASON)
    def test_08_load_1000_objects_at_10_hz(self):
        """1000 static objects on a 50 x 20 grid (1 m by 2 m) ahead of the front camera, 10 Hz for 20 s."""
        n, duration = 1000, 20.0
        grid = [(-25.0 + (i % 50), 0.0, 6.0 + 2.0 * (i // 50)) for i in range(n)]
        crowd = [detection(p, embedding=(0.0, 0.0, 0.0, 1.0)) for p in grid]
        pids = {node: node_pid(node) for node in ('/map_transformer', '/tracker')}
        rss0 = {node: rss_kb(pid) for node, pid in pids.items()}
        sent = []
        start = time.monotonic()
        while time.monotonic() - start < duration:
            stamp = rospy.Time.now()
            self.robot.front.publish(message(FRONT, stamp, crowd, 'crowd'))   # its own source
            sent.append((stamp, time.monotonic()))
            time.sleep(0.1)
        self.assertTrue(wait_for(lambda: sum(1 for t in self._confirmed() if t.position.x > 5.5) >= n, 10),
                        f'{sum(1 for t in self._confirmed() if t.position.x > 5.5)} of {n} objects confirmed; '
                        f'latest tracks message: {len(self._latest().tracks)} tracks; tracker {self.diag.values(TK)}; '
                        f'map_transformer {self.diag.values(TR)}')
        rss1 = {node: rss_kb(pid) for node, pid in pids.items()}
        arrivals = {m.header.stamp: t for t, m in self.tracks.snapshot()}
        delays = sorted(arrivals[s] - s.to_sec() for s, _ in sent if s in arrivals)
        buffered = self.counter(TK, 'buffered_batches')
        print(f'LOAD tracker node, {n} objects at 10 Hz for {duration:.0f} s: {len(delays)} of {len(sent)} crowd '
              f'frames got a tracks message; latency stamp -> tracks median {1e3 * delays[len(delays) // 2]:.0f} ms, '
              f'max {1e3 * delays[-1]:.0f} ms; buffered_batches at the end {buffered}; RSS '
              + ', '.join(f'{k} {rss0[k] / 1024:.1f} -> {rss1[k] / 1024:.1f} MB' for k in pids), flush=True)
        self.assertGreaterEqual(len(delays), 0.9 * len(sent), 'crowd frames lost')
        self.assert_alive()


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_reliability_tracker', TestReliabilityTracker)
