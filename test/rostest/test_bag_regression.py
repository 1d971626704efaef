#!/usr/bin/python3
"""Bag regression: the tracks of a replayed simulator run match its ground truth within a tolerance.

Expected values (measured on the recorded bag when it was made; a change of the tracker or the
transformer that moves them outside the tolerance is a regression to look at, or a reason to
re-record with tools/record_regression_bag.sh and update them).
"""
import threading
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest

from map_tracking.evaluation.online import OnlineEvaluation, OnlineEvalConfig
from map_tracking.msg import Track, Tracks

MIN_MOTA = 0.75            # replayed here: MOTA 0.90, 1 ID switch, 3 confirmed ids for 3 people
MAX_ID_SWITCHES = 3
END_DISTANCE = 0.5         # m: at the end every person seen throughout the last END_WINDOW s ...
END_WINDOW = 1.0           # s   ... has a confirmed track this close


class TestBagRegression(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_bag_regression')
        with rosbag.Bag(rospy.get_param('~bag')) as bag:
            cls.bag_end = bag.get_end_time()
            cls.people = {t.id for _, m, _ in bag.read_messages(['/ground_truth']) for t in m.tracks}
            cls.ground_truth_messages = bag.get_message_count('/ground_truth')
        cls.lock = threading.Lock()
        cls.evaluation = OnlineEvaluation(OnlineEvalConfig(hota=False))
        cls.last_tracks = None
        cls.last_truth = None
        cls.visibility = []    # (stamp, {id: visible})
        cls.confirmed_ids = set()
        rospy.Subscriber('/ground_truth', Tracks, cls.on_truth, queue_size=100)
        rospy.Subscriber('/tracks', Tracks, cls.on_tracks, queue_size=100)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and rospy.get_time() < cls.bag_end - 0.05:
            time.sleep(0.1)
        time.sleep(1.0)
        with cls.lock:
            cls.evaluation.flush()
        rospy.loginfo('bag regression: %s; %d confirmed ids for %d people', cls.evaluation.summary_line(),
                      len(cls.confirmed_ids), len(cls.people))

    @classmethod
    def on_truth(cls, msg):
        with cls.lock:
            cls.last_truth = msg
            cls.visibility.append((msg.header.stamp.to_sec(), {t.id: bool(t.last_camera) for t in msg.tracks}))
            cls.evaluation.add_ground_truth(msg.header.stamp.to_sec(), [t.id for t in msg.tracks],
                                            [(t.position.x, t.position.y, t.position.z) for t in msg.tracks],
                                            [bool(t.last_camera) for t in msg.tracks])

    @classmethod
    def on_tracks(cls, msg):
        with cls.lock:
            cls.last_tracks = msg
            confirmed = [t.state == Track.CONFIRMED for t in msg.tracks]
            cls.confirmed_ids |= {t.id for t, c in zip(msg.tracks, confirmed) if c}
            cls.evaluation.add_tracks(msg.header.stamp.to_sec(), [t.id for t in msg.tracks],
                                      [(t.position.x, t.position.y, t.position.z) for t in msg.tracks], confirmed)

    def test_the_whole_bag_was_replayed(self):
        self.assertGreaterEqual(rospy.get_time(), self.bag_end - 0.1, 'sim time never reached the bag end')
        self.assertIsNotNone(self.last_tracks, 'no tracks at all')

    def test_scores_hold(self):
        result = self.evaluation.result()
        self.assertGreater(self.evaluation.evaluated, 50, 'too few tracks messages scored')
        self.assertGreaterEqual(result.mota, MIN_MOTA, self.evaluation.summary_line())
        self.assertLessEqual(result.clear.idsw, MAX_ID_SWITCHES, self.evaluation.summary_line())

    def test_track_count_is_about_the_people_count(self):
        seen = len(self.people)
        self.assertGreaterEqual(len(self.confirmed_ids), seen - 1, f'{self.confirmed_ids} for {seen} people')
        self.assertLessEqual(len(self.confirmed_ids), seen + MAX_ID_SWITCHES + 2,
                             f'{len(self.confirmed_ids)} confirmed ids for {seen} people')

    def test_every_visible_person_is_tracked_at_the_end(self):
        end = self.visibility[-1][0]
        window = [seen for stamp, seen in self.visibility if stamp >= end - END_WINDOW]
        steady = [t for t in self.last_truth.tracks if all(seen.get(t.id) for seen in window)]
        self.assertTrue(steady, f'nobody visible throughout the last {END_WINDOW} s of the recording')
        tracks = np.array([(t.position.x, t.position.y) for t in self.last_tracks.tracks
                           if t.state == Track.CONFIRMED]).reshape(-1, 2)
        for person in steady:
            nearest = np.hypot(*(tracks - (person.position.x, person.position.y)).T).min() if len(tracks) else np.inf
            self.assertLess(nearest, END_DISTANCE, f'person {person.id} (seen by {person.last_camera}): nearest '
                                                   f'confirmed track {nearest:.2f} m away')

if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_bag_regression', TestBagRegression)
