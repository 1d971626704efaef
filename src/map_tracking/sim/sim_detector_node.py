"""rospy adapter of the SIMULATED detector (parameters: config/sim_detector.yaml; entry: scripts/sim_detector).

A drop-in for the CenterNet detector node in the demo: subscribes ``~rgbd`` (map_tracking/RGBDFrame from
the camera gate, exactly like the real detector) and ``<camera>/ground_truth_view``
(map_tracking/GroundTruthView from rgbd_simulator) for every camera of ``~cameras``, pairs the two by
stamp (the simulator gives a frame's images and its ground truth the same stamp), and publishes
``~detections`` (map_tracking/Detections: the frame's stamp and colour optical frame, camera, detector =
node name), one message per frame, as the real detector does. The images themselves are not looked at:
the detections come from the ground truth (see map_tracking.sim.sim_detector), except for
``~<camera>/debug_image`` (rgb8, the frame with the simulated boxes), built only while someone subscribes
(rviz).
"""
import collections
import sys
import threading

import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Quaternion
from sensor_msgs.msg import Image

from map_tracking.msg import Detection, Detections, GroundTruthView, RGBDFrame
from map_tracking.views import camera_view_msg
from map_tracking.rosnode import run_node

from map_tracking.detection.pipeline import image_from_buffer

from .sim_detector import NODE_KEYS, SIM_DETECTOR_PARAMS, ConfigError, SimDetector, annotate, config_from_params

THROTTLE_S = 5.0


class StampPairer:
    """Pairs two streams per camera by stamp (ROS-free): frames wait up to ``queue_size`` per camera for
    their partner; the oldest is dropped (and counted) when the queue is full."""

    def __init__(self, queue_size: int = 30, tolerance: float = 1e-3):
        self.queue_size, self.tolerance = queue_size, tolerance
        self.frames = collections.defaultdict(collections.OrderedDict)   # camera -> stamp -> frame
        self.views = collections.defaultdict(collections.OrderedDict)    # camera -> stamp -> view
        self.dropped = 0

    def _match(self, store, camera, stamp):
        for s in store[camera]:
            if abs(s - stamp) <= self.tolerance:
                return s
        return None

    def _push(self, store, camera, stamp, item):
        q = store[camera]
        q[stamp] = item
        while len(q) > self.queue_size:
            q.popitem(last=False)
            self.dropped += 1

    def add_frame(self, camera, stamp, frame):
        """Returns (frame, view) when the view of this stamp is there, else None (the frame waits)."""
        s = self._match(self.views, camera, stamp)
        if s is None:
            self._push(self.frames, camera, stamp, frame)
            return None
        return frame, self.views[camera].pop(s)

    def add_view(self, camera, stamp, view):
        s = self._match(self.frames, camera, stamp)
        if s is None:
            self._push(self.views, camera, stamp, view)
            return None
        return self.frames[camera].pop(s), view


class SimDetectorNode:
    def __init__(self):
        self.name = rospy.get_name().split('/')[-1]
        raw = rospy.get_param('~', {})
        self.detector = SimDetector(config_from_params(raw))
        unknown = SIM_DETECTOR_PARAMS.unknown(raw)
        if unknown:
            rospy.logwarn('%s: ignoring unknown parameter(s) %s (see config/sim_detector.yaml)', self.name, unknown)
        node = SIM_DETECTOR_PARAMS.read(raw, ConfigError, only=NODE_KEYS)
        cameras, queue_size = node['cameras'], node['queue_size']
        tolerance, period = node['stamp_tolerance'], node['diagnostics_period']
        self.cameras = cameras
        self.pairer = StampPairer(queue_size, float(tolerance))
        self.lock = threading.Lock()
        self.counters = {k: 0 for k in ('frames_received', 'views_received', 'frames_published',
                                        'detections_published', 'false_positives', 'frames_unknown_camera')}
        rospy.logwarn('%s: SIMULATED detector: detections come from ground truth, not from images', self.name)
        self.pub = rospy.Publisher('~detections', Detections, queue_size=10)
        self.debug_pubs = {c: rospy.Publisher(f'~{c}/debug_image', Image, queue_size=1) for c in cameras}
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=1)
        self.view_subs = [rospy.Subscriber(f'{c}/ground_truth_view', GroundTruthView, self._on_view, queue_size=10)
                          for c in cameras]
        self.sub = rospy.Subscriber('~rgbd', RGBDFrame, self._on_frame, queue_size=10, buff_size=1 << 24)
        self.timer = rospy.Timer(rospy.Duration(period), self._publish_diagnostics, reset=True)
        rospy.loginfo('%s: cameras %s, ground truth on %s, frames on %s', self.name, cameras,
                      [s.resolved_name for s in self.view_subs], self.sub.resolved_name)

    def _on_frame(self, msg: RGBDFrame) -> None:
        with self.lock:
            self.counters['frames_received'] += 1
            if msg.camera not in self.cameras:
                self.counters['frames_unknown_camera'] += 1
                rospy.logwarn_throttle(THROTTLE_S, f'{self.name}: frame of camera {msg.camera!r}, which is not in '
                                                   f'~cameras {self.cameras}: no ground truth, dropped')
                return
            pair = self.pairer.add_frame(msg.camera, msg.header.stamp.to_sec(), msg)
        if pair:
            self._detect(*pair)

    def _on_view(self, msg: GroundTruthView) -> None:
        with self.lock:
            self.counters['views_received'] += 1
            pair = self.pairer.add_view(msg.camera, msg.header.stamp.to_sec(), msg)
        if pair:
            self._detect(*pair)

    def _detect(self, frame: RGBDFrame, view: GroundTruthView) -> None:
        info = frame.color_info
        with self.lock:
            dets = self.detector.detect(view.objects, K=list(info.K),
                                        image_size=(frame.color.width, frame.color.height))
        out = Detections(camera=frame.camera, detector=self.name)
        out.view = camera_view_msg(info.K, frame.color.width, frame.color.height, self.detector.config.min_depth,
                                   self.detector.config.max_range)
        out.header.stamp = frame.header.stamp
        out.header.frame_id = frame.header.frame_id or frame.color.header.frame_id or view.header.frame_id
        for d in dets:
            m = Detection(label=d.label, class_id=int(d.class_id), score=float(d.score))
            m.x1, m.y1, m.x2, m.y2 = (float(v) for v in d.box)
            m.position = Point(*(float(v) for v in d.position))
            m.position_covariance = [float(v) for v in d.covariance.reshape(-1)]
            m.orientation = Quaternion(0.0, 0.0, 0.0, 1.0)
            if d.embedding is not None:
                m.embedding = [float(v) for v in d.embedding]
            out.detections.append(m)
        self.pub.publish(out)
        debug = self.debug_pubs.get(frame.camera)
        if debug is not None and debug.get_num_connections() > 0:
            self._publish_debug(debug, frame, dets)
        with self.lock:
            self.counters['frames_published'] += 1
            self.counters['detections_published'] += len(dets)
            self.counters['false_positives'] += sum(1 for d in dets if d.gt_id is None)

    @staticmethod
    def _publish_debug(pub, frame: RGBDFrame, dets) -> None:
        c = frame.color
        try:
            color = image_from_buffer(c.encoding, c.height, c.width, c.step, c.data, bool(c.is_bigendian))
        except ValueError as e:
            rospy.logwarn_throttle_identical(THROTTLE_S, f'{rospy.get_name()}: no debug image of camera '
                                                         f'{frame.camera!r}: {e}')
            return
        image = annotate(color, dets)
        pub.publish(Image(header=frame.header, height=image.shape[0], width=image.shape[1], encoding='rgb8',
                          is_bigendian=0, step=image.shape[1] * 3, data=image.tobytes()))

    def _publish_diagnostics(self, _event=None) -> None:
        with self.lock:
            counters = dict(self.counters, frames_unpaired_dropped=self.pairer.dropped)
        status = DiagnosticStatus(name=f'{self.name}: SIMULATED detector', hardware_id=self.name,
                                  level=DiagnosticStatus.OK,
                                  message=f"SIMULATED: {counters['frames_published']} frames published")
        status.values = [KeyValue(k, str(v)) for k, v in counters.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = rospy.Time.now()
        self.diag_pub.publish(array)


def main(argv=None) -> int:
    return run_node('sim_detector', SimDetectorNode, (ConfigError, ValueError), argv)


if __name__ == '__main__':
    sys.exit(main())
