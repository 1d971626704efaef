"""Helpers shared by the rostest nodes in this folder (imported from the test script's directory)."""
import threading
import time

import numpy as np
import rospy
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Clock

from map_tracking.srv import AddConnection, ListConnections, RemoveConnection


def quat_mul(a, b):
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def rotation(q):
    """3x3 rotation matrix of an (x, y, z, w) unit quaternion."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def static_tf(parent, child, translation, quaternion):
    """A TransformStamped for tf2_ros.StaticTransformBroadcaster (quaternion x, y, z, w)."""
    t = TransformStamped()
    t.header.stamp = rospy.Time(0)
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = translation
    (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
     t.transform.rotation.w) = quaternion
    return t


def wait_for(predicate, timeout=10.0, period=0.05):
    """Poll `predicate` until it holds or `timeout` (wall s) has passed; its last value (the CI machine has 2 slow
    cores: wait generously instead of asserting on times)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        if predicate():
            return True
        time.sleep(period)
    return bool(predicate())


def gate_services(gate, timeout):
    """(add_connection, remove_connection, list_connections) of the camera gate `gate` (its node name), once all
    three are up (rospy.ROSException after `timeout` s)."""
    services = (('add_connection', AddConnection), ('remove_connection', RemoveConnection),
                ('list_connections', ListConnections))
    for name, _ in services:
        rospy.wait_for_service(f'{gate}/{name}', timeout=timeout)
    return tuple(rospy.ServiceProxy(f'{gate}/{name}', kind) for name, kind in services)


def recorder(topic, msg_type, queue_size=100):
    """A Recorder subscribed to `topic` (the subscriber kept as its .sub)."""
    r = Recorder()
    r.sub = rospy.Subscriber(topic, msg_type, r, queue_size=queue_size)
    return r


class Recorder:
    """A subscriber callback keeping every message with its ROS receipt time, thread-safe (recorder() subscribes
    one)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.items = []

    def __call__(self, msg):
        with self.lock:
            self.items.append((rospy.get_time(), msg))

    def snapshot(self):
        """[(receipt time, message), ...] so far."""
        with self.lock:
            return list(self.items)

    def messages(self):
        with self.lock:
            return [msg for _, msg in self.items]

    def __len__(self):
        with self.lock:
            return len(self.items)


class SimClock:
    """The test node owns /clock: published at 100 Hz (wall), sim time = offset + wall monotonic time;
    jump_to(t) moves it (a looping bag, a restarted simulator)."""

    def __init__(self, start):
        self._lock = threading.Lock()
        self._offset = start - time.monotonic()
        self._pub = rospy.Publisher('/clock', Clock, queue_size=10)
        self._running = True
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def now(self):
        with self._lock:
            return rospy.Time.from_sec(self._offset + time.monotonic())

    def jump_to(self, t):
        with self._lock:
            self._offset = t - time.monotonic()

    def stop(self):
        self._running = False
        self._thread.join(timeout=1.0)

    def _run(self):
        while self._running and not rospy.is_shutdown():
            try:
                self._pub.publish(Clock(clock=self.now()))
            except rospy.ROSException:  # shutting down
                return
            time.sleep(0.01)
