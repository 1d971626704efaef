#!/usr/bin/python3
"""When the tracker resets and when it does not (test/rostest/tracker_stamp_jump.test, issue 25).

The test node owns /clock (sim time from 10000 s, advancing with wall time) and is two cameras of a robot
("front" sees person A, "side" person B, 10 Hz each) publishing map-frame Detections straight to the tracker,
like a bag: each camera's stamp is the clock plus an offset of its own, and a person's position follows the
stamp. The cases, in order (each starts from the tracks the previous one left):

1. one message stamped an hour in the past among the good ones: dropped, counted, no reset, both ids kept;
2. one camera with a wrong clock (5 s behind) for 3 s beside a good one: dropped, no reset (the control of 4);
3. the clock steps back by 0.5 s, less than ~time_jump_threshold: no reset (the control of 5);
4. a bag that loops without /clock: every camera's stamps go back 5 s while the clock runs on: one reset, only
   after ~time_jump_evidence (1 s) of nothing but such stamps; new tracks where the people are;
5. a bag that loops with /clock: the clock and the stamps go back 20 s: one reset more.
"""
import math
import threading
import time
import unittest

import rospy
import rostest

from reliability_helpers import DiagnosticsWatch, RosoutWatch, node_alive, wait_for
from rostest_helpers import SimClock, recorder

from map_tracking.msg import Detection, Detections, Track, Tracks

T0 = 10000.0
RATE = 10.0
EVIDENCE = 1.0   # ~time_jump_evidence in tracker_stamp_jump.test
TK = ': tracker'


def person_a(t):
    """Map position at bag time t (s): a slow walk (coasting for a few seconds keeps it inside the gate)."""
    return (3.0 + 0.2 * math.sin(0.2 * t), 1.0 + 0.1 * math.cos(0.2 * t), 1.0)


def person_b(t):
    return (-3.0 - 0.2 * math.sin(0.2 * t), -1.0, 1.0)


def detections(stamp, camera, positions, embedding):
    m = Detections(camera=camera, detector='bbox_detector')
    m.header.stamp = stamp
    m.header.frame_id = 'map'
    for p in positions:
        d = Detection(label='person', score=0.9)
        d.position.x, d.position.y, d.position.z = p
        d.position_covariance = [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.04]
        d.embedding = list(embedding)
        m.detections.append(d)
    return m


class Cameras:
    """front (A) and side (B) at RATE, stamp = clock + offset of the camera; settable offsets."""

    def __init__(self, clock):
        self.clock = clock
        self.lock = threading.Lock()
        self.offset = {'front': 0.0, 'side': 0.0}
        self.pub = rospy.Publisher('detections', Detections, queue_size=100)
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)

    def set_offsets(self, front, side):
        with self.lock:
            self.offset = {'front': front, 'side': side}

    def _run(self):
        while self.running and not rospy.is_shutdown():
            with self.lock:
                offset = dict(self.offset)
            now = self.clock.now()
            try:
                for camera, person, emb in (('front', person_a, (1.0, 0.0, 0.0)), ('side', person_b, (0.0, 1.0, 0.0))):
                    stamp = now + rospy.Duration(offset[camera])
                    self.pub.publish(detections(stamp, camera, [person(stamp.to_sec() - T0)], emb))
            except rospy.ROSException:
                return
            time.sleep(1.0 / RATE)


class TestTrackerStampJump(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_tracker_stamp_jump')
        cls.clock = SimClock(T0)
        cls.rosout = RosoutWatch()
        cls.diag = DiagnosticsWatch()
        cls.tracks = recorder('tracks', Tracks, queue_size=1000)
        cls.cameras = Cameras(cls.clock)
        assert wait_for(lambda: cls.cameras.pub.get_num_connections() and cls.diag.status(TK), timeout=60), \
            'the tracker did not come up within 60 s'
        time.sleep(0.5)
        cls.cameras.thread.start()
        assert wait_for(lambda: cls.people() is not None, timeout=30), f'A and B never tracked: {cls.latest()}'

    @classmethod
    def tearDownClass(cls):
        cls.cameras.running = False
        cls.cameras.thread.join(timeout=2.0)
        cls.clock.stop()

    @classmethod
    def latest(cls):
        msgs = [m for m in cls.tracks.messages() if m.tracks]
        return msgs[-1] if msgs else None

    @classmethod
    def people(cls):
        """(id of A, id of B) when the latest non-empty tracks message has them confirmed where they are."""
        m = cls.latest()
        if m is None:
            return None
        t = m.header.stamp.to_sec() - T0
        confirmed = [k for k in m.tracks if k.state == Track.CONFIRMED]
        ids = []
        for person in (person_a, person_b):
            p = person(t)
            near = [k.id for k in confirmed if math.hypot(k.position.x - p[0], k.position.y - p[1]) < 0.4]
            if len(near) != 1:
                return None
            ids.append(near[0])
        return tuple(ids) if len(confirmed) == 2 else None

    def counter(self, key):
        return self.diag.counter(TK, key)

    def assert_kept(self, ids, what, seconds=2.0):
        """The same two ids for `seconds` (and no reset: a reset would give new ones)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            now = self.people()
            if now is not None:
                self.assertEqual(ids, now, f'after {what}: ids changed')
            time.sleep(0.1)
        self.assertTrue(wait_for(lambda: self.people() == ids, 5), f'after {what}: A and B not tracked as {ids}, '
                                                                  f'now {self.people()}')

    def setUp(self):
        self.diag.fresh(TK)

    def test_1_one_message_an_hour_old_is_dropped_and_counted_without_a_reset(self):
        ids = self.people()
        self.assertIsNotNone(ids)
        mark = self.rosout.mark()
        old, resets = self.counter('messages_old_stamp'), self.counter('time_jump_resets')
        stale = self.clock.now() - rospy.Duration(3600.0)
        self.cameras.pub.publish(detections(stale, 'front', [person_a(0.0), person_b(0.0)], (1.0, 0.0, 0.0)))
        self.assertEqual(self.diag.wait_counter(TK, 'messages_old_stamp', old + 1), old + 1)
        logs = self.rosout.wait('/tracker', 'before the newest accepted one', since=mark)
        self.assertTrue(logs, self.rosout.dump('/tracker', mark))
        self.assertIn("camera 'front'", logs[0])
        self.assert_kept(ids, 'a message an hour old')
        self.assertEqual(0, resets)
        self.assertEqual(0, self.counter('time_jump_resets'))
        self.assertTrue(node_alive('/tracker'))

    def test_2_one_camera_with_a_wrong_clock_beside_a_good_one_never_resets(self):
        ids = self.people()
        self.assertIsNotNone(ids)
        old = self.counter('messages_old_stamp')
        self.cameras.set_offsets(0.0, -5.0)      # side's clock 5 s behind, for 3 x the evidence time
        time.sleep(3.0 * EVIDENCE)
        self.cameras.set_offsets(0.0, 0.0)
        self.assertGreaterEqual(self.diag.wait_counter(TK, 'messages_old_stamp', old + 20), old + 20)
        self.assert_kept(ids, 'a camera with a wrong clock')
        self.assertEqual(0, self.counter('time_jump_resets'))

    def test_3_the_clock_stepping_back_less_than_the_threshold_is_no_reset(self):
        ids = self.people()
        self.assertIsNotNone(ids)
        self.clock.jump_to(self.clock.now().to_sec() - 0.5)
        self.assert_kept(ids, 'the clock stepping back by 0.5 s')
        self.assertEqual(0, self.counter('time_jump_resets'))

    def test_4_a_bag_looping_without_clock_resets_once_after_the_evidence(self):
        ids = self.people()
        self.assertIsNotNone(ids)
        mark = self.rosout.mark()
        split = len(self.tracks)
        old = self.counter('messages_old_stamp')
        looped = rospy.get_time()   # sim time runs with wall time in this case
        self.cameras.set_offsets(-5.0, -5.0)
        self.assertEqual(1, self.diag.wait_counter(TK, 'time_jump_resets', 1, timeout=10))
        logs = self.rosout.wait('/tracker', 'resetting the tracker', since=mark)
        self.assertTrue(logs, self.rosout.dump('/tracker', mark))
        self.assertIn('every Detections message for', logs[0])
        # The reset came only after a full evidence time of old stamps (what came before was dropped): its empty
        # tracks message arrives no earlier than EVIDENCE after the loop (less the /clock period of this node).
        empty = [t for t, m in self.tracks.snapshot()[split:] if not m.tracks]
        self.assertTrue(empty, 'no empty tracks message (reset) after the loop')
        self.assertGreaterEqual(empty[0] - looped, EVIDENCE - 0.02, 'reset before the evidence time was up')
        self.assertGreaterEqual(self.counter('messages_old_stamp') - old, 2 * RATE * EVIDENCE - 4)
        # New ids, in the right places (the positions follow the looped stamps), and no second reset.
        self.assertTrue(wait_for(lambda: self.people() is not None and min(self.people()) > max(ids), 10),
                        f'no new tracks of A and B after the loop: {self.people()} (before {ids})')
        new = self.people()
        self.assert_kept(new, 'the loop', seconds=2.0 * EVIDENCE)
        self.assertEqual(1, self.counter('time_jump_resets'))

    def test_5_a_bag_looping_with_clock_resets_once(self):
        self.assertTrue(wait_for(lambda: self.people() is not None, 10))
        ids = self.people()
        mark = self.rosout.mark()
        self.clock.jump_to(self.clock.now().to_sec() - 20.0)
        self.cameras.set_offsets(0.0, 0.0)
        self.assertEqual(2, self.diag.wait_counter(TK, 'time_jump_resets', 2, timeout=10))
        logs = self.rosout.wait('/tracker', 'ROS time jumped back', since=mark)
        self.assertTrue(logs, self.rosout.dump('/tracker', mark))
        self.assertTrue(wait_for(lambda: self.people() is not None and min(self.people()) > max(ids), 10),
                        f'no new tracks after the clock jumped back: {self.people()} (before {ids})')
        time.sleep(2.0 * EVIDENCE)
        self.assertEqual(2, self.counter('time_jump_resets'))
        self.assertTrue(node_alive('/tracker'))


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_tracker_stamp_jump', TestTrackerStampJump)
