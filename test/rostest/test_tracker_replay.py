#!/usr/bin/python3
"""The tracker node publishes what the benchmark's online row holds (issue 24): one sequence's detections, replayed
message by message on sim time through the real node, give in every /tracks message exactly the CONFIRMED tracks,
ids and positions, that mot_benchmark.run_tracker writes for that frame."""
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import Point, Quaternion
from rosgraph_msgs.msg import Clock

from map_tracking.benchmark import mot_benchmark as mb
from map_tracking.msg import CameraView as CameraViewMsg, Detection, Detections, Track, Tracks
from map_tracking.tracking import CameraView

FPS = 10.0
EPOCH = 100.0          # s of sim time of frame 0
FRAMES = 120
DIM = 16


def camera():
    """A camera 3 m up at (0, -6), looking along +y and 30 deg down: (pose of the optical frame in map, K)."""
    pitch = np.radians(30.0)
    forward = np.array([0.0, np.cos(pitch), -np.sin(pitch)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([right, down, forward])
    T[:3, 3] = [0.0, -6.0, 3.0]
    return T, (500.0, 500.0, 320.0, 240.0, 640, 480)


def sequence(seed=4):
    """FrameDetections of four people (two of them crossing, one turning back, one hidden for 3 s) with 0.1 m
    noise, 10 % misses, false positives and per-person embeddings, as the benchmark's prepare_detections makes
    them."""
    rng = np.random.default_rng(seed)
    bases = rng.normal(size=(6, DIM))
    bases /= np.linalg.norm(bases, axis=1, keepdims=True)
    frames = []
    for f in range(FRAMES):
        t = f / FPS
        people = [(-3.0 + 0.9 * t, 0.5), (3.0 - 0.8 * t, 1.0), (-1.0, -2.0 + 1.0 * min(t, 6.0) - 1.0 * max(0.0, t - 6.0)),
                  (2.5, 3.0 + 0.2 * np.sin(t))]
        xy, emb = [], []
        for k, p in enumerate(people):
            if rng.uniform() < 0.1 or (k == 3 and 40 <= f < 70):
                continue
            xy.append(np.array(p) + rng.normal(0.0, 0.1, 2))
            e = bases[k] + 0.25 * rng.normal(size=DIM) / np.sqrt(DIM)
            emb.append(e / np.linalg.norm(e))
        if rng.uniform() < 0.3:                      # a false positive anywhere in front of the camera
            xy.append(rng.uniform([-4.0, -3.0], [4.0, 5.0]))
            e = rng.normal(size=DIM)
            emb.append(e / np.linalg.norm(e))
        n = len(xy)
        pos = np.column_stack([np.array(xy).reshape(n, 2), np.zeros(n)])
        cov = np.tile(np.diag([0.01, 0.01, 0.01]), (n, 1, 1))
        boxes = np.tile([0.0, 0.0, 20.0, 50.0], (n, 1))
        scores = rng.uniform(0.5, 1.0, n)
        frames.append(mb.FrameDetections(f, boxes, scores, pos, cov, np.array(emb).reshape(n, DIM)))
    return frames


def view_msg(T, intrinsics):
    fx, fy, cx, cy, w, h = intrinsics
    from scipy.spatial.transform import Rotation
    q = Rotation.from_matrix(T[:3, :3]).as_quat()
    v = CameraViewMsg(width=w, height=h, fx=fx, fy=fy, cx=cx, cy=cy, min_range=0.1, max_range=1000.0)
    v.pose.position = Point(*T[:3, 3])
    v.pose.orientation = Quaternion(*q)
    return v


class TrackerReplay(unittest.TestCase):
    def test_tracks_equal_the_benchmark_online_row(self):
        T, intrinsics = camera()
        frames = sequence()
        expected = mb.run_tracker(frames, FPS, mb.RunConfig(), view=CameraView(T, *intrinsics[:4], intrinsics[4],
                                                                              intrinsics[5], 0.1, 1000.0)).table
        by_frame = {}
        for i in range(len(expected)):
            by_frame.setdefault(int(expected.frame[i]), []).append((int(expected.ids[i]), expected.world[i]))
        self.assertGreater(len(np.unique(expected.ids)), 3, 'the row holds the people')

        clock = rospy.Publisher('/clock', Clock, queue_size=10, latch=True)
        pub = rospy.Publisher('detections', Detections, queue_size=200)
        got, cond = {}, threading.Condition()

        def on_tracks(msg):
            with cond:
                got[round(msg.header.stamp.to_sec(), 6)] = msg
                cond.notify_all()
        rospy.Subscriber('tracks', Tracks, on_tracks, queue_size=200)
        clock.publish(Clock(clock=rospy.Time.from_sec(EPOCH - 1.0)))
        waited = 0.0
        while pub.get_num_connections() == 0 and waited < 20.0:     # wall time: sim time stands still here
            time.sleep(0.05)
            waited += 0.05
        self.assertGreater(pub.get_num_connections(), 0, 'the tracker never subscribed')
        time.sleep(0.5)
        view = view_msg(T, intrinsics)
        for fd in frames:
            stamp = rospy.Time.from_sec(EPOCH + fd.frame / FPS)
            clock.publish(Clock(clock=stamp))
            msg = Detections(camera='camera', detector='det', view=view)
            msg.header.stamp = stamp
            msg.header.frame_id = 'map'
            for i in range(len(fd.positions)):
                d = Detection(label='person', score=float(fd.scores[i]), position=Point(*fd.positions[i]))
                d.position_covariance = fd.covariances[i].reshape(-1).tolist()
                d.orientation.w = 1.0
                d.embedding = fd.embeddings[i].tolist()
                d.x1, d.y1, d.x2, d.y2 = 0.0, 0.0, 20.0, 50.0
                msg.detections.append(d)
            key = round(stamp.to_sec(), 6)
            pub.publish(msg)
            with cond:
                self.assertTrue(cond.wait_for(lambda: key in got, timeout=10.0), f'no /tracks for frame {fd.frame}')
        for fd in frames:
            msg = got[round(EPOCH + fd.frame / FPS, 6)]
            published = sorted((t.id, (t.position.x, t.position.y)) for t in msg.tracks if t.state == Track.CONFIRMED)
            rows = sorted((i, tuple(xy)) for i, xy in by_frame.get(fd.frame, []))
            self.assertEqual([i for i, _ in published], [i for i, _ in rows], f'frame {fd.frame}: ids')
            for (_, p), (_, q) in zip(published, rows):
                np.testing.assert_allclose(p, q, atol=1e-6, err_msg=f'frame {fd.frame}')
            states = {t.state for t in msg.tracks}
            self.assertTrue(states <= {Track.TENTATIVE, Track.CONFIRMED, Track.COASTING}, states)
        coasting = sum(t.state == Track.COASTING for m in got.values() for t in m.tracks)
        self.assertGreater(coasting, 0, 'missed people coast (negative control of the output rule)')


if __name__ == '__main__':
    rospy.init_node('test_tracker_replay')
    rostest.rosrun('map_tracking', 'test_tracker_replay', TrackerReplay)
