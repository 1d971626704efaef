"""Helpers of the reliability rostests (issue 10): what the user would see of a node.

- RosoutWatch: the log messages of every node (/rosout), to check that a fault gave a clear message;
- DiagnosticsWatch: the latest KeyValues of each /diagnostics status, by status name suffix;
- node_pid / node_alive / rss_kb: the process behind a node name (its XML-RPC getPid), whether it still answers,
  and its resident memory (/proc/<pid>/status);
- wait_for (rostest_helpers'): poll a condition with a generous timeout (the CI machine has 2 slow cores: no timed
  assertions);
- publish_rgbd: one registered RGB-D frame of a fake camera.
"""
import os
import threading
import xmlrpc.client

import rosgraph
import rosnode
import rospy
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import CameraInfo, Image

from rostest_helpers import wait_for  # noqa: F401 (the reliability tests import it from here)

LOAD = os.environ.get('MAP_TRACKING_LOAD_TESTS') == '1'
LOAD_REASON = ('load test: set MAP_TRACKING_LOAD_TESTS=1 to run it (e.g. MAP_TRACKING_LOAD_TESTS=1 rostest '
               'map_tracking reliability_gate.test)')


def publish_rgbd(pubs, header, width, height, rgb, depth_mm, K=(120.0, 0, 80, 0, 125.0, 60, 0, 0, 1)):
    """rgb8 colour, 16UC1 depth (mm, registered) and the colour camera info, all stamped `header`, on
    pubs['color'], pubs['depth'], pubs['color_info']; rgb and depth_mm are the images' bytes."""
    pubs['color'].publish(Image(header=header, height=height, width=width, encoding='rgb8', step=width * 3,
                                data=rgb))
    pubs['depth'].publish(Image(header=header, height=height, width=width, encoding='16UC1', step=width * 2,
                                data=depth_mm))
    pubs['color_info'].publish(CameraInfo(header=header, width=width, height=height, K=list(K)))


class RosoutWatch:
    """Every rosgraph_msgs/Log that the nodes publish on /rosout."""

    def __init__(self):
        self.lock = threading.Lock()
        self.logs = []
        self.sub = rospy.Subscriber('/rosout', Log, self._on_log, queue_size=1000)

    def _on_log(self, msg):
        with self.lock:
            self.logs.append(msg)

    def mark(self):
        with self.lock:
            return len(self.logs)

    def find(self, node, text, level=Log.WARN, since=0):
        """Messages of `node` (name, e.g. '/tracker') at `level` or above containing `text`, after mark `since`."""
        with self.lock:
            return [m.msg for m in self.logs[since:]
                    if m.name == node and m.level >= level and text in m.msg]

    def wait(self, node, text, level=Log.WARN, since=0, timeout=10.0):
        wait_for(lambda: self.find(node, text, level, since), timeout)
        return self.find(node, text, level, since)

    def dump(self, node, since=0):
        with self.lock:
            return [f'[{m.level}] {m.msg}' for m in self.logs[since:] if m.name == node]


class DiagnosticsWatch:
    """The latest values of each /diagnostics status, by status name."""

    def __init__(self):
        self.lock = threading.Lock()
        self.latest = {}   # status name -> (level, message, {key: value}, receipt count)
        self.count = 0
        self.updates = {}  # status name -> messages received
        self.sub = rospy.Subscriber('/diagnostics', DiagnosticArray, self._on_diag, queue_size=100)

    def _on_diag(self, array):
        with self.lock:
            self.count += 1
            for s in array.status:
                self.latest[s.name] = (s.level, s.message, {kv.key: kv.value for kv in s.values}, self.count)
                self.updates[s.name] = self.updates.get(s.name, 0) + 1

    def _updates(self, suffix):
        with self.lock:
            return next((n for name, n in self.updates.items() if name.endswith(suffix)), 0)

    def fresh(self, suffix, timeout=10.0):
        """Wait for two more messages of status `*suffix`: the latest was then made after this call."""
        n = self._updates(suffix)
        return wait_for(lambda: self._updates(suffix) >= n + 2, timeout)

    def status(self, suffix):
        with self.lock:
            for name, value in self.latest.items():
                if name.endswith(suffix):
                    return value
        return None

    def values(self, suffix):
        s = self.status(suffix)
        return s[2] if s else {}

    def counter(self, suffix, key, default=-1):
        v = self.values(suffix).get(key)
        return default if v is None else int(v)

    def wait_counter(self, suffix, key, at_least, timeout=10.0):
        """Wait until counter `key` of status `*suffix` is >= at_least; return its value."""
        wait_for(lambda: self.counter(suffix, key) >= at_least, timeout)
        return self.counter(suffix, key)


def node_pid(name):
    """PID of the process of node `name` (through its XML-RPC getPid), or None."""
    try:
        uri = rosnode.get_api_uri(rosgraph.Master('/reliability_helpers'), name, skip_cache=True)
        if not uri:
            return None
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid('/reliability_helpers')
        return pid if code == 1 else None
    except (OSError, rosgraph.MasterException, xmlrpc.client.Error):
        return None


def node_alive(name):
    """The node is registered, answers its XML-RPC API and its process exists."""
    pid = node_pid(name)
    return pid is not None and os.path.exists(f'/proc/{pid}')


def rss_kb(pid):
    """Resident set size of a process (kB), from /proc."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    raise RuntimeError(f'no VmRSS for pid {pid}')
