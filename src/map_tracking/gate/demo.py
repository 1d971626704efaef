"""The foundation demo's monitor: what flowed where through the camera gate.

Listens on <detector>/rgbd for every configured detector, reconfigures the gate through its
services half-way (so the effect of add/remove is visible), then prints a table of frames per
camera -> detector and phase, the mean latency from image stamp to arrival, and the gate's own
counters, and exits (roslaunch ends the demo with it: required="true").
"""
import collections
import threading

import rospy

from map_tracking.msg import RGBDFrame
from map_tracking.srv import AddConnection, ListConnections, RemoveConnection


class GateDemoMonitor:
    def __init__(self):
        self._gate = rospy.get_param('~gate', 'camera_gate')
        self._duration = float(rospy.get_param('~duration', 10.0))
        self._detectors = rospy.get_param(f'{self._gate}/detectors')
        # Half-way reconfiguration: lists of {camera, detector}.
        self._add = rospy.get_param('~add_at_half', [])
        self._remove = rospy.get_param('~remove_at_half', [])
        self._lock = threading.Lock()
        self._phase = 'first half'
        self._counts = collections.Counter()    # (phase, camera, detector) -> frames
        self._latency = collections.defaultdict(float)
        # The gate publishes <detector>/rgbd in its own namespace, which is ours too.
        self._subscribers = [rospy.Subscriber(f'{d}/rgbd', RGBDFrame, self._on_frame, d, queue_size=10)
                             for d in self._detectors]

    def _on_frame(self, frame, detector):
        latency = (rospy.Time.now() - frame.header.stamp).to_sec()
        with self._lock:
            key = (self._phase, frame.camera, detector)
            self._counts[key] += 1
            self._latency[key] += latency

    def _call(self, name, kind, camera, detector):
        service = f'{self._gate}/{name}'
        rospy.wait_for_service(service, timeout=10.0)
        response = rospy.ServiceProxy(service, kind)(camera, detector)
        print(f'  {name}({camera}, {detector}) -> success={response.success}: {response.message}')

    def run(self):
        rospy.wait_for_service(f'{self._gate}/list_connections', timeout=30.0)
        start = rospy.Time.now()
        rospy.sleep(self._duration / 2.0)
        print('\n== half-way: reconfiguring the gate through its services')
        for entry in self._add:
            self._call('add_connection', AddConnection, entry['camera'], entry['detector'])
        for entry in self._remove:
            self._call('remove_connection', RemoveConnection, entry['camera'], entry['detector'])
        # A bad request, to show that the gate says why it refuses.
        self._call('add_connection', AddConnection, 'no_such_camera', self._detectors[0])
        with self._lock:
            self._phase = 'second half'
        rospy.sleep(self._duration / 2.0)
        elapsed = (rospy.Time.now() - start).to_sec()
        with self._lock:
            counts, latency = dict(self._counts), dict(self._latency)
        listing = rospy.ServiceProxy(f'{self._gate}/list_connections', ListConnections)()
        print(format_summary(counts, latency, listing, elapsed))


def format_summary(counts, latency, listing, elapsed):
    lines = [f'\n== camera gate demo: {elapsed:.1f} s, what flowed where',
             f'{"phase":<12} {"camera":<10} {"detector":<16} {"frames":>7} {"Hz":>6} {"latency ms":>11}']
    for (phase, camera, detector), n in sorted(counts.items()):
        lines.append(f'{phase:<12} {camera:<10} {detector:<16} {n:>7} {n / (elapsed / 2):>6.1f} '
                     f'{1000.0 * latency[(phase, camera, detector)] / n:>11.1f}')
    lines.append('gate counters (list_connections) at the end:')
    for c in listing.connections:
        reason = f' (last drop: {c.last_drop_reason})' if c.frames_dropped else ''
        lines.append(f'  {c.camera} -> {c.detector}: forwarded {c.frames_forwarded}, '
                     f'dropped {c.frames_dropped}{reason}')
    lines.append(f'configured cameras: {", ".join(listing.cameras)}; detectors: {", ".join(listing.detectors)}')
    return '\n'.join(lines)


def main():
    rospy.init_node('gate_demo_monitor')
    try:
        GateDemoMonitor().run()
    except (KeyError, rospy.ROSException) as error:
        rospy.logfatal('gate_demo_monitor: the camera gate is not there: %s', error)
        raise SystemExit(1)
