"""rospy adapter of the detector (parameters in config/detector.yaml; entry point scripts/detector).

Subscribes ``~rgbd`` (map_tracking/RGBDFrame, from the camera gate) while someone subscribes to ``~detections``
or ``~debug_image`` (the detector costs nothing while nobody listens). Frames are kept per camera -- the latest
frame of a camera replaces an older waiting one, which is counted as superseded -- and gathered for up to
``~batch_timeout`` seconds (wall clock, from the first waiting frame); then all waiting frames run through the
pipeline as ONE forward pass in a worker thread, so the subscriber callback never blocks and nothing queues up.
Publishes ``~detections`` (map_tracking/Detections, one message per frame, header = the frame's stamp and colour
optical frame) and, only while someone subscribes, ``~debug_image`` (rgb8). Counters and timings go to
``/diagnostics`` (the ROS-wide diagnostics topic).
"""
import os
import sys
import threading
import time
from typing import Dict, List, Optional

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Quaternion
from sensor_msgs.msg import Image

from map_tracking.msg import Detection, Detections, Keypoint, RGBDFrame
from map_tracking.rosnode import run_node
from map_tracking.views import camera_view_msg

from ..geometry.ground_plane import GroundPlaneError, plane_from_transform
from .lift import DEPTH_ENCODINGS
from .pipeline import (COLOR_ENCODINGS, PARAM_KEYS, ConfigError, DetectionPipeline, FrameInput, FrameResult,
                       annotate, batch_window_closed, detector_params, image_from_buffer, lifts_on_ground)

THROTTLE_S = 5.0
TIMED_STAGES = ('decode', 'preprocess', 'inference', 'postprocess', 'lift', 'crops', 'embed', 'publish')


def _matrix_from_transform(t) -> np.ndarray:
    """4x4 matrix of a geometry_msgs/Transform."""
    x, y, z, w = t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0 else 0.0
    T = np.eye(4)
    T[:3, :3] = [[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
                 [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
                 [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)]]
    T[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
    return T


def _image_msg(array: np.ndarray, header) -> Image:
    msg = Image(header=header, height=array.shape[0], width=array.shape[1], encoding='rgb8', is_bigendian=0,
                step=array.shape[1] * 3)
    msg.data = np.ascontiguousarray(array, dtype=np.uint8).tobytes()
    return msg


def _package_path() -> Optional[str]:
    """Where relative ~weights / ~embedder_weights point: the map_tracking package (rospack), else the source."""
    try:
        import rospkg
        return rospkg.RosPack().get_path('map_tracking')
    except Exception:   # rospkg missing or the package not on ROS_PACKAGE_PATH: detector_params' default
        return None


class _Listeners(rospy.SubscribeListener):
    def __init__(self, callback):
        super().__init__()
        self.callback = callback

    def peer_subscribe(self, topic_name, topic_publish, peer_publish):
        self.callback()

    def peer_unsubscribe(self, topic_name, num_peers):
        self.callback({topic_name: num_peers})


class DetectorNode:
    def __init__(self):
        self.name = rospy.get_name().split('/')[-1]
        raw = rospy.get_param('~', {})
        self.params = detector_params(raw, _package_path())
        unknown = sorted(set(raw) - set(PARAM_KEYS))
        if unknown:
            rospy.logwarn('%s: ignoring unknown parameter(s) %s (see config/detector.yaml)', self.name, unknown)
        # Heavy imports only once the parameters are known to be good.
        import torch
        from .centernet import CenterNetConfig, CenterNetDetector, missing_weights_message
        from .embedding import make_embedder
        from .labels import COCO_KEYPOINTS
        self.keypoint_names = COCO_KEYPOINTS
        p = self.params
        if p.random_weights:
            rospy.logwarn('~weights: random -- randomly initialised CenterNet (seed %d): for tests and benchmarks '
                          'only, the detections mean nothing', p.seed)
            torch.manual_seed(p.seed)
        config = CenterNetConfig(**p.centernet)
        if not p.random_weights and not os.path.isfile(config.weights):
            raise FileNotFoundError(missing_weights_message(config))   # before building the model
        self.detector = CenterNetDetector(config)
        if self.detector.runtime_note:   # ~runtime onnxruntime* fell back (not installed, no int8 file, ...)
            rospy.logwarn('%s: %s', self.name, self.detector.runtime_note)
        threads = p.centernet['num_threads'] or os.cpu_count() or 1   # as the detector's onnxruntime session
        embedder = make_embedder(p.embedder, p.embedder_weights, p.centernet['device'], p.embedder_runtime, threads)
        cnn = getattr(embedder, 'cnn', embedder)   # a fused embedder's CNN
        if getattr(cnn, 'runtime_note', ''):   # ~embedder_runtime onnxruntime fell back to torch
            rospy.logwarn('%s: %s', self.name, cnn.runtime_note)
        self.embedder_runtime = getattr(cnn, 'runtime', '')   # what runs the re-ID CNN; '' without one
        self.pipeline = DetectionPipeline(self.detector, p.pipeline, embedder)

        self._tf_buffer = None
        self._cond = threading.Condition()
        self._pending: Dict[str, RGBDFrame] = {}
        self._last_seen: Dict[str, float] = {}   # camera -> monotonic time of its last frame
        self._window_start: Optional[float] = None
        self.counters = {k: 0 for k in ('frames_received', 'frames_superseded', 'frames_bad', 'frames_published',
                                        'batches', 'detections_published', 'detections_dropped_no_depth',
                                        'detections_flagged_no_depth', 'tf_failures', 'pipeline_errors')}
        self.last_batch_size = 0
        self.last_timing: Dict[str, float] = {}
        # Running sums (s) of the stages over every batch, for benchmarks (bench_pipeline takes differences):
        # per batch decode (message -> arrays), preprocess, inference, postprocess, publish; per frame lift,
        # crops, embed (summed over the batch's frames).
        self.total_timing: Dict[str, float] = {k: 0.0 for k in TIMED_STAGES}
        self.last_problem = ''

        # Lazy: ~rgbd is subscribed only while someone listens to ~detections or ~debug_image.
        self._sub_lock = threading.Lock()
        self.sub: Optional[rospy.Subscriber] = None
        listener = _Listeners(self._update_subscription)
        self.pub = rospy.Publisher('~detections', Detections, queue_size=10, subscriber_listener=listener)
        self.debug_pub = rospy.Publisher('~debug_image', Image, queue_size=1, subscriber_listener=listener)
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=1)
        self.worker = threading.Thread(target=self._run, name='detector_worker', daemon=True)
        self.worker.start()
        # Let a running forward pass end before the interpreter exits: a daemon thread killed inside torch
        # aborts the process ("terminate called without an active exception") instead of a clean exit.
        rospy.on_shutdown(self._join_worker)
        self._update_subscription()
        self.diag_timer = rospy.Timer(rospy.Duration(p.diagnostics_period), self._publish_diagnostics, reset=True)
        rospy.loginfo('%s: %s/%s on %s (%s%s), input %d, batch window %.3f s, embedder %s%s, listening on %s',
                      self.name, p.centernet['model'], p.centernet['task'], p.centernet['device'],
                      self.detector.runtime, ', flip test' if p.centernet['flip_test'] else '',
                      p.centernet['input_size'], p.batch_timeout, p.embedder,
                      f' ({self.embedder_runtime})' if self.embedder_runtime else '',
                      rospy.resolve_name('~rgbd'))

    def _update_subscription(self, peers: Optional[Dict[str, int]] = None) -> None:
        """(Un)subscribe ~rgbd after a subscriber of our outputs came or went; peers: topic -> count left."""
        peers = peers or {}
        with self._sub_lock:
            if not hasattr(self, 'debug_pub'):
                return
            listeners = sum(peers.get(pub.resolved_name, pub.get_num_connections())
                            for pub in (self.pub, self.debug_pub))
            if listeners and self.sub is None:
                self.sub = rospy.Subscriber('~rgbd', RGBDFrame, self._on_frame, queue_size=10, buff_size=1 << 26)
            elif not listeners and self.sub is not None:
                self.sub.unregister()
                self.sub = None
                with self._cond:   # frames of nobody's interest
                    self._pending.clear()
                    self._window_start = None

    # -- subscriber thread: never blocks ------------------------------------------------------------------
    def _on_frame(self, msg: RGBDFrame) -> None:
        with self._cond:
            self.counters['frames_received'] += 1
            if msg.camera in self._pending:
                self.counters['frames_superseded'] += 1
            self._pending[msg.camera] = msg
            self._last_seen[msg.camera] = time.monotonic()
            if self._window_start is None:
                self._window_start = time.monotonic()
            self._cond.notify()

    # -- worker thread ---------------------------------------------------------------------------------------
    def _take_batch(self) -> List[RGBDFrame]:
        with self._cond:
            while not self._pending:
                if rospy.is_shutdown():
                    return []
                self._cond.wait(0.2)
            deadline = self._window_start + self.params.batch_timeout
            while not rospy.is_shutdown():
                now = time.monotonic()
                if batch_window_closed(now, deadline, self._last_seen, self._pending.keys(),
                                       self.params.batch_early_close):
                    break
                self._cond.wait(deadline - now)
            # Oldest first: the results are published in this order, and the tracker drops a batch older than
            # one it has already processed (beyond its ~reorder_latency).
            batch = sorted(self._pending.values(), key=lambda m: (m.header.stamp.secs, m.header.stamp.nsecs))
            self._pending.clear()
            self._window_start = None
            return batch

    def _join_worker(self) -> None:
        with self._cond:
            self._cond.notify_all()
        if self.worker.is_alive() and threading.current_thread() is not self.worker:
            self.worker.join(timeout=5.0)

    def _run(self) -> None:
        while not rospy.is_shutdown():
            batch = self._take_batch()
            if batch:
                try:
                    self._process(batch)
                except Exception as e:   # a bug must not stop the worker: log, count, go on
                    self.counters['pipeline_errors'] += 1
                    rospy.logerr_throttle(THROTTLE_S, f'{self.name}: batch of {len(batch)} failed: {e!r}')

    def _bad(self, camera: str, reason: str) -> None:
        self.counters['frames_bad'] += 1
        self.last_problem = f'{camera}: {reason}'
        # Throttled per camera and reason (not per code line), so that one bad stream does not hide
        # another; the running count is in the diagnostics.
        rospy.logwarn_throttle_identical(THROTTLE_S, f'{self.name}: dropping frames of camera {camera!r}: {reason}')

    def _lookup(self, target: str, source: str, stamp) -> Optional[np.ndarray]:
        import tf2_ros
        if self._tf_buffer is None:   # tf costs nothing until a frame needs it
            self._tf_buffer = tf2_ros.Buffer()
            self._tf_listener = tf2_ros.TransformListener(self._tf_buffer)
        try:
            t = self._tf_buffer.lookup_transform(target, source, stamp, rospy.Duration(self.params.tf_timeout))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as e:
            self.counters['tf_failures'] += 1
            rospy.logwarn_throttle(THROTTLE_S, f'{self.name}: no tf {source} -> {target} at '
                                               f'{stamp.to_sec():.3f}: {e}')
            return None
        return _matrix_from_transform(t.transform)

    def _frame_input(self, msg: RGBDFrame) -> Optional[FrameInput]:
        c, d = msg.color, msg.depth
        # A camera without depth (the gate's ~cameras/<name>/depth: "") sends an empty depth image.
        mode = self.params.pipeline.lift_mode
        # ground_plane ignores the depth image, if any: it is not even decoded.
        no_depth = mode == 'ground_plane' or (d.width == 0 and d.height == 0 and not d.encoding and not d.data)
        try:
            if c.encoding not in COLOR_ENCODINGS:
                raise ValueError(f"unsupported colour encoding '{c.encoding}' (expected rgb8 or bgr8)")
            for kind, image in (('colour', c), ('depth', d)):
                if image.width * image.height > self.params.max_image_pixels:
                    raise ValueError(f'{kind} image {image.width}x{image.height} has more than ~max_image_pixels = '
                                     f'{self.params.max_image_pixels} pixels')
            if no_depth and mode == 'depth':
                raise ValueError('no depth image (a camera without depth): ~lift_mode ground_plane or auto lifts '
                                 'its detections onto the ground plane')
            if not no_depth and d.encoding not in DEPTH_ENCODINGS:
                raise ValueError(f"unsupported depth encoding '{d.encoding}' (expected 16UC1 or 32FC1)")
            color = image_from_buffer(c.encoding, c.height, c.width, c.step, c.data, bool(c.is_bigendian))
            depth = None if no_depth else image_from_buffer(d.encoding, d.height, d.width, d.step, d.data,
                                                            bool(d.is_bigendian))
        except ValueError as e:
            self._bad(msg.camera, str(e))
            return None
        color_frame = msg.header.frame_id or c.header.frame_id
        depth_frame = color_frame if no_depth else (d.header.frame_id or color_frame)
        stamp = msg.header.stamp
        frame = FrameInput(camera=msg.camera, stamp=stamp, color=color, depth=depth,
                           depth_encoding='' if no_depth else d.encoding,
                           color_K=np.array(msg.color_info.K, dtype=np.float64),
                           depth_K=np.array(msg.depth_info.K, dtype=np.float64),
                           color_frame_id=color_frame, depth_frame_id=depth_frame)
        if lifts_on_ground(frame, mode):
            T = self._lookup(color_frame, self.params.ground_frame, stamp)
            if T is None:
                self._bad(msg.camera, f'no tf {self.params.ground_frame} -> {color_frame} for the ground-plane lift')
                return None
            try:
                frame.ground_plane = plane_from_transform(T[:3, :3], T[:3, 3])
            except GroundPlaneError as e:
                self._bad(msg.camera, f'ground plane from tf {self.params.ground_frame}: {e}')
                return None
        elif not frame.registered:
            frame.color_to_depth = self._lookup(depth_frame, color_frame, stamp)
            if frame.color_to_depth is None:
                self._bad(msg.camera, f'no colour->depth extrinsic {color_frame} -> {depth_frame} from tf')
                return None
        if self.params.up_frame:
            T = self._lookup(color_frame, self.params.up_frame, stamp)
            # z of the up frame (e.g. base_link or map) in the optical frame; level camera (-y) without tf.
            frame.up = None if T is None else T[:3, 2].copy()
        return frame

    def _process(self, batch: List[RGBDFrame]) -> None:
        t0 = time.perf_counter()
        frames = [f for f in (self._frame_input(m) for m in batch) if f is not None]
        if not frames:
            return
        t1 = time.perf_counter()
        results = self.pipeline.process(frames)
        t2 = time.perf_counter()
        ran = [r for r in results if not r.problem]
        if ran:   # the detector ran once on these frames
            self.counters['batches'] += 1
            self.last_batch_size = len(ran)
            tot = self.total_timing
            tot['decode'] += t1 - t0
            for k in ('preprocess', 'inference', 'postprocess'):   # batch stages: the same in every result
                tot[k] += ran[0].timings.get(k, 0.0)
            for k in ('lift', 'crops', 'embed'):
                tot[k] += sum(r.timings.get(k, 0.0) for r in ran)
        want_debug = self.debug_pub.get_num_connections() > 0
        for frame, result in zip(frames, results):
            if result.problem:
                self._bad(result.camera, result.problem)
                continue
            self.counters['detections_dropped_no_depth'] += result.dropped_without_depth
            self.counters['detections_flagged_no_depth'] += result.flagged_without_depth
            msg = self._detections_msg(result)
            msg.view = self._view(frame)
            self.pub.publish(msg)
            self.counters['frames_published'] += 1
            self.counters['detections_published'] += len(msg.detections)
            self.last_timing = result.timings
            if want_debug:
                self.debug_pub.publish(_image_msg(annotate(frame.color, result), msg.header))
        self.total_timing['publish'] += time.perf_counter() - t2

    def _view(self, frame: FrameInput):
        """What the camera could see (msg/CameraView): its colour intrinsics and image, the range of the lift."""
        p = self.params.pipeline
        if lifts_on_ground(frame, p.lift_mode):
            near, far = 0.0, p.ground.max_range
        else:
            near, far = p.lift.min_depth, p.lift.max_depth
        h, w = frame.color.shape[:2]
        return camera_view_msg(np.asarray(frame.color_K, float).reshape(-1), w, h, near, far)

    def _detections_msg(self, result: FrameResult) -> Detections:
        out = Detections(camera=result.camera, detector=self.name)
        out.header.stamp = result.stamp
        out.header.frame_id = result.frame_id
        for o in result.objects:
            d = o.detection
            m = Detection(label=d.label, class_id=int(d.class_id), score=float(d.score))
            m.x1, m.y1, m.x2, m.y2 = (float(v) for v in d.box)
            if o.position is not None:
                m.position = Point(*(float(v) for v in o.position))
                m.position_covariance = [float(v) for v in o.covariance.reshape(-1)]
            else:   # flagged: position unknown (message convention: -1 variances)
                m.position_covariance = [-1.0, 0, 0, 0, -1.0, 0, 0, 0, -1.0]
            if o.orientation is not None:
                m.has_orientation = True
                m.orientation = Quaternion(*(float(v) for v in o.orientation))
            else:
                m.orientation = Quaternion(0.0, 0.0, 0.0, 1.0)
            if d.keypoints is not None:
                for k, (u, v, s) in enumerate(np.asarray(d.keypoints)):
                    ok = bool(o.keypoints_valid[k])
                    pos = Point(*(float(x) for x in o.keypoints_3d[k])) if ok else Point()
                    name = self.keypoint_names[k] if k < len(self.keypoint_names) else f'keypoint_{k}'
                    m.keypoints.append(Keypoint(name=name, u=float(u), v=float(v), position=pos, score=float(s),
                                                valid=ok))
            if o.crop is not None:
                m.crop = _image_msg(o.crop, out.header)
            if o.embedding is not None:
                m.embedding = [float(v) for v in o.embedding]
            out.detections.append(m)
        return out

    # -- diagnostics -----------------------------------------------------------------------------------------
    def _publish_diagnostics(self, _event=None) -> None:
        counters = dict(self.counters)
        with self._cond:
            waiting = len(self._pending)
        status = DiagnosticStatus(name=f'{self.name}: detector', hardware_id=self.name)
        problems = counters['frames_bad'] + counters['pipeline_errors']
        status.level = DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
        status.message = (f"{counters['frames_published']} frames published, {counters['frames_bad']} bad, "
                          f"{counters['frames_superseded']} superseded")
        values = [(k, str(v)) for k, v in counters.items()]
        values += [('frames_waiting', str(waiting)), ('last_batch_size', str(self.last_batch_size)),
                   ('last_problem', self.last_problem), ('runtime', self.detector.runtime),
                   ('embedder_runtime', self.embedder_runtime),
                   ('flip_test', str(bool(self.detector.config.flip_test)).lower())]
        values += [(f'last_{k}_ms', f'{1000.0 * v:.2f}') for k, v in sorted(self.last_timing.items())]
        values += [(f'total_{k}_ms', f'{1000.0 * v:.3f}') for k, v in self.total_timing.items()]
        status.values = [KeyValue(k, v) for k, v in values]
        array = DiagnosticArray(status=[status])
        array.header.stamp = rospy.Time.now()
        self.diag_pub.publish(array)


def main(argv=None) -> int:
    return run_node('detector', DetectorNode, (ConfigError, ValueError, FileNotFoundError, ImportError), argv)


if __name__ == '__main__':
    sys.exit(main())
