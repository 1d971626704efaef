#!/usr/bin/python3
"""rostest of people_costmap (test/rostest/people_costmap.test).

The test node is the tracker: for 2 s at 10 Hz it publishes Tracks with one confirmed person walking at
p(t) = (1 + 0.5 t, 2, 1) m/s in map, a tentative track at (4, 0) and a confirmed one with a NaN position; then
one empty Tracks message (the tracker deleted the person), then nothing. base_link is at (2, 1) in map, so
the 8 x 6 m rolling window spans x -2 .. 6, y -2 .. 4. Everything the node publishes is recorded once.
"""
import math
import struct
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2

from rostest_helpers import recorder, static_tf

from map_tracking.msg import Track, Tracks

RATE_HZ = 10.0
FRAMES = 20
VELOCITY = (0.5, 0.0)


def person(t):
    return (1.0 + VELOCITY[0] * t, 2.0, 1.0)


def track(tid, position, state=Track.CONFIRMED, velocity=(0.0, 0.0)):
    m = Track()
    m.id, m.label, m.state = tid, 'person', state
    m.position.x, m.position.y, m.position.z = position
    m.velocity.x, m.velocity.y = velocity
    m.covariance = list(np.diag([0.01, 0.01, 0.01, 0.04, 0.04, 0.01]).ravel())
    m.hits, m.age, m.time_since_update = 10, 1.0, 0.0
    return m


def cell(grid, x, y):
    i = int(math.floor((x - grid.info.origin.position.x) / grid.info.resolution))
    j = int(math.floor((y - grid.info.origin.position.y) / grid.info.resolution))
    return grid.data[j * grid.info.width + i]


class TestPeopleCostmap(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_people_costmap')
        cls.broadcaster = tf2_ros.StaticTransformBroadcaster()
        cls.broadcaster.sendTransform([static_tf('map', 'base_link', (2.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))])
        cls.grids = recorder('costmap', OccupancyGrid, queue_size=200)
        cls.clouds = recorder('people_cloud', PointCloud2, queue_size=200)
        pub = rospy.Publisher('tracks', Tracks, queue_size=10)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and not (pub.get_num_connections() and len(cls.grids)):
            time.sleep(0.1)
        if not len(cls.grids):
            raise AssertionError('people_costmap published no costmap within 20 s')
        time.sleep(0.3)
        cls.before_tracks = cls.grids.messages()
        cls.walk_start = rospy.get_time()
        for k in range(FRAMES):
            t = k / RATE_HZ
            m = Tracks()
            m.header.stamp = rospy.Time.from_sec(cls.walk_start + t)
            m.header.frame_id = 'map'
            m.tracks = [track(1, person(t), velocity=VELOCITY), track(2, (4.0, 0.0, 1.0), Track.TENTATIVE),
                        track(3, (float('nan'), 0.0, 1.0))]
            pub.publish(m)
            time.sleep(1.0 / RATE_HZ)
        cls.walk_end = rospy.get_time()
        time.sleep(0.2)
        empty = Tracks()
        empty.header.stamp = rospy.Time.now()
        empty.header.frame_id = 'map'
        pub.publish(empty)
        cls.deleted_at = rospy.get_time()
        time.sleep(2.5)   # > tracks_timeout (1.5 s) after the last message

    def during_walk(self, recorder):
        return [m for t, m in recorder.snapshot() if self.walk_start + 0.5 < t < self.walk_end]

    def test_unknown_before_any_tracks(self):
        self.assertTrue(self.before_tracks)
        self.assertTrue(all(v == -1 for v in self.before_tracks[-1].data))

    def test_grid_geometry_is_a_rolling_window_around_the_robot(self):
        grid = self.during_walk(self.grids)[-1]
        self.assertEqual(grid.header.frame_id, 'map')
        self.assertEqual((grid.info.width, grid.info.height), (80, 60))
        self.assertAlmostEqual(grid.info.resolution, 0.1, places=6)
        self.assertAlmostEqual(grid.info.origin.position.x, -2.0, places=6)
        self.assertAlmostEqual(grid.info.origin.position.y, -2.0, places=6)
        self.assertEqual(len(grid.data), 80 * 60)

    def test_person_is_lethal_and_the_predicted_path_costs_less_ahead(self):
        grids = self.during_walk(self.grids)
        self.assertGreater(len(grids), 10)
        for grid in grids[-5:]:
            t = grid.header.stamp.to_sec() - self.walk_start
            x, y, _ = person(t)
            self.assertEqual(cell(grid, x, y), 100, f'at t={t:.2f}')
            ahead = [cell(grid, x + VELOCITY[0] * tau, y) for tau in (1.0, 2.0)]
            self.assertTrue(100 > ahead[0] > ahead[1] > 0, ahead)
            self.assertEqual(cell(grid, 4.0, 0.0), 0)          # the tentative track is not painted
            self.assertEqual(cell(grid, x, y - 2.0), 0)

    def test_cells_clear_after_deletion_and_grid_is_unknown_after_timeout(self):
        after = [(t, m) for t, m in self.grids.snapshot() if t > self.deleted_at + 0.3]
        cleared = [m for t, m in after if t < self.deleted_at + 1.2]
        self.assertTrue(cleared)
        for grid in cleared:
            self.assertEqual(max(grid.data), 0)
            self.assertEqual(min(grid.data), 0)
        late = [m for t, m in after if t > self.deleted_at + 1.9]
        self.assertTrue(late)
        self.assertTrue(all(v == -1 for v in late[-1].data))

    def test_people_cloud_has_current_and_predicted_positions(self):
        clouds = self.during_walk(self.clouds)
        self.assertTrue(clouds)
        cloud = clouds[-1]
        self.assertEqual(cloud.header.frame_id, 'map')
        self.assertEqual([(f.name, f.offset, f.datatype) for f in cloud.fields],
                         [('x', 0, 7), ('y', 4, 7), ('z', 8, 7)])
        points = np.array(list(struct.iter_unpack('<3f', bytes(cloud.data))))
        self.assertEqual(points.shape, (cloud.width, 3))
        # 5 positions (tau 0 .. 1 s every 0.25 s) x (centre + 8 ring points) of the one painted track.
        self.assertEqual(len(points), 5 * 9)
        centres = points[::9]
        t = cloud.header.stamp.to_sec() - self.walk_start
        self.assertAlmostEqual(centres[0, 0], person(t)[0], delta=0.08)
        np.testing.assert_allclose(np.diff(centres[:, 0]), VELOCITY[0] * 0.25, atol=1e-3)
        np.testing.assert_allclose(points[:, 1], 2.0, atol=0.36)
        np.testing.assert_allclose(points[:, 2], 1.0, atol=1e-6)


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_people_costmap', TestPeopleCostmap)
