"""rospy adapter of the people costmap: parameters, the tracks subscriber, tf for the robot, publishers.

Every decision is the core's (map_tracking.navigation.costmap). A timer at ~publish_rate (ROS time, so sim
time works) hands the core the newest tracks message (or None when none came since the last tick) and
publishes `costmap` (nav_msgs/OccupancyGrid) and `people_cloud` (sensor_msgs/PointCloud2, x y z float32).
"""
import threading
import time

import numpy as np
import rospy
import tf2_ros
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from map_tracking.msg import Tracks
from map_tracking.navigation.costmap import (NODE_KEYS, PARAM_KEYS, PEOPLE_COSTMAP_PARAMS, ConfigError, CostmapConfig,
                                             PeopleCostmap, TracksInput, TrackState, benchmark,
                                             costmap_config_from_params)
from map_tracking.warn_throttle import WarnThrottle

_FIELDS = [PointField('x', 0, PointField.FLOAT32, 1), PointField('y', 4, PointField.FLOAT32, 1),
           PointField('z', 8, PointField.FLOAT32, 1)]


def tracks_from_msg(msg) -> TracksInput:
    return TracksInput(msg.header.stamp.to_sec(), msg.header.frame_id, [
        TrackState(t.id, (t.position.x, t.position.y, t.position.z), (t.velocity.x, t.velocity.y, t.velocity.z),
                   t.covariance, t.state, t.time_since_update, t.label) for t in msg.tracks])


def grid_msg(result) -> OccupancyGrid:
    msg = OccupancyGrid()
    msg.header = Header(stamp=rospy.Time.from_sec(result.stamp), frame_id=result.frame)
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = result.resolution
    msg.info.height, msg.info.width = result.grid.shape
    msg.info.origin.position.x, msg.info.origin.position.y = result.origin_x, result.origin_y
    msg.info.origin.orientation.w = 1.0
    msg.data = result.grid.ravel().tolist()
    return msg


def cloud_msg(result) -> PointCloud2:
    points = np.ascontiguousarray(result.points, dtype=np.float32)
    msg = PointCloud2()
    msg.header = Header(stamp=rospy.Time.from_sec(result.stamp), frame_id=result.frame)
    msg.height, msg.width = 1, len(points)
    msg.fields = _FIELDS
    msg.is_bigendian = False
    msg.point_step, msg.row_step = 12, 12 * len(points)
    msg.is_dense = True
    msg.data = points.tobytes()
    return msg


class PeopleCostmapNode:
    def __init__(self):
        params = {key: rospy.get_param('~' + key) for key in PARAM_KEYS if rospy.has_param('~' + key)}
        self.config = costmap_config_from_params(params)     # ConfigError propagates to main()
        node = {key: rospy.get_param('~' + key) for key in NODE_KEYS if rospy.has_param('~' + key)}
        node = PEOPLE_COSTMAP_PARAMS.read(node, ConfigError, only=NODE_KEYS)
        self.publish_rate, self.robot_frame = node['publish_rate'], node['robot_frame']
        self.warn_throttle = node['warn_throttle']
        self._problems = WarnThrottle(self.warn_throttle)   # one throttle per kind of problem
        self._core = PeopleCostmap(self.config)
        self._lock = threading.Lock()
        self._pending = None
        self._robot_xy = None
        self._tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        self._tf_listener = tf2_ros.TransformListener(self._tf_buffer)
        self._costmap_pub = rospy.Publisher('costmap', OccupancyGrid, queue_size=1, latch=True)
        self._cloud_pub = rospy.Publisher('people_cloud', PointCloud2, queue_size=1)
        self._sub = rospy.Subscriber('tracks', Tracks, self._on_tracks, queue_size=5)
        self._timer = rospy.Timer(rospy.Duration(1.0 / self.publish_rate), self._on_timer, reset=True)
        c = self.config
        rospy.loginfo('people_costmap: %s %.1f x %.1f m at %.2f m, horizon %.2f s, frame %s', c.mode, c.width,
                      c.height, c.resolution, c.horizon, c.frame or '(from tracks)')

    def _on_tracks(self, msg):
        with self._lock:
            self._pending = tracks_from_msg(msg)

    def _robot(self, frame):
        if self.config.mode != 'rolling':
            return None
        try:
            t = self._tf_buffer.lookup_transform(frame, self.robot_frame, rospy.Time(0), rospy.Duration(0.05))
            self._robot_xy = (t.transform.translation.x, t.transform.translation.y)
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as error:
            rospy.logwarn_throttle(self.warn_throttle, 'people_costmap: no tf %s -> %s (%s); %s', frame,
                                   self.robot_frame, error, 'keeping the last window' if self._robot_xy
                                   else 'not publishing')
        return self._robot_xy

    def _on_timer(self, _event):
        with self._lock:
            tracks, self._pending = self._pending, None
        frame = self.config.frame or (tracks.frame if tracks else '')
        robot_xy = self._robot(frame) if frame else None
        if self.config.mode == 'rolling' and robot_xy is None:
            return
        try:
            result = self._core.update(tracks, rospy.get_time(), robot_xy)
        except Exception as error:   # never let one bad message stop the node
            rospy.logerr_throttle(self.warn_throttle, 'people_costmap: update failed: %s', error)
            return
        for problem in self._problems.filter(result.problems, time.monotonic()):
            rospy.logwarn('people_costmap: %s', problem)
        try:
            self._costmap_pub.publish(grid_msg(result))
            self._cloud_pub.publish(cloud_msg(result))
        except rospy.ROSException as error:    # a publisher closed by the shutdown under way
            if not rospy.is_shutdown():
                rospy.logerr_throttle(self.warn_throttle, 'people_costmap: publish failed: %s', error)


def run_benchmark(counts=(1, 10, 100), repeats=20):
    """Prints the update time (core + message building) for 1, 10, 100 tracks with the default config."""
    rows = benchmark(counts, repeats, CostmapConfig(), convert=lambda r: (grid_msg(r), cloud_msg(r)))
    c = CostmapConfig()
    print(f'people_costmap update (core + OccupancyGrid + PointCloud2), {c.width:g} x {c.height:g} m at '
          f'{c.resolution:g} m, horizon {c.horizon:g} s / {c.time_step:g} s, {repeats} runs:')
    for n, mean, worst in rows:
        print(f'  {n:4d} tracks   mean {mean:7.2f} ms   max {worst:7.2f} ms')
    return rows


def main(argv=None):
    argv = rospy.myargv() if argv is None else argv
    if '--bench' in argv[1:]:
        run_benchmark()
        return 0
    rospy.init_node('people_costmap')
    try:
        PeopleCostmapNode()
    except ConfigError as error:
        rospy.logfatal('people_costmap: invalid parameter: %s', error)
        return 2
    rospy.spin()
    return 0
