"""rospy adapter of the camera gate: parameters, services, subscriptions and publishers.

All decisions are the core's (map_tracking.gate.core); this module only turns them into ROS
subscriptions, publications, service responses and diagnostics. Service callbacks and subscriber
callbacks run in different rospy threads, so every access to the core holds one lock.
"""
import threading
import time
import warnings

import message_filters
import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from map_tracking.gate.core import (PARAM_KEYS, ConfigError, GateCore, ImageFacts, frame_problem,
                                    gate_config_from_params)
from map_tracking.msg import Connection, RGBDFrame
from map_tracking.srv import (AddConnection, AddConnectionResponse, ListConnections,
                              ListConnectionsResponse, RemoveConnection, RemoveConnectionResponse)

_WARN_PERIOD = 5.0  # s between repeated warnings about the same bad stream
# s without a finished send after which a detector counts as not reading: its superseded frames are then
# dropped frames (counted on the connection, warned about). Below it, a newer frame replacing one that waits
# is ordinary back-pressure (the detector keeps only the newest frame per camera too).
_STALL_S = 1.0


class _CameraInput:
    """The synchronised subscribers of one camera; exists only while the camera has a detector."""

    def __init__(self, camera, topics, config, callback):
        """callback(camera, color, depth, color_info, depth_info); depth None for a camera without depth."""
        has_depth, own_depth_info = topics.has_depth, bool(topics.depth_info)
        sources = [(topics.color, Image)] + ([(topics.depth, Image)] if has_depth else [])
        sources += [(topics.color_info, CameraInfo)] + ([(topics.depth_info, CameraInfo)] if own_depth_info else [])
        self.subscribers = [message_filters.Subscriber(topic, data_class, queue_size=config.queue_size)
                            for topic, data_class in sources]

        def unpack(*messages):
            messages = list(messages)
            color = messages.pop(0)
            depth = messages.pop(0) if has_depth else None
            color_info = messages.pop(0)
            callback(camera, color, depth, color_info, messages.pop(0) if own_depth_info else color_info)

        if config.sync == 'exact':
            self.sync = message_filters.TimeSynchronizer(self.subscribers, config.queue_size)
        else:
            self.sync = message_filters.ApproximateTimeSynchronizer(
                self.subscribers, config.queue_size, config.slop)
        self.sync.registerCallback(unpack)

    def close(self):
        for subscriber in self.subscribers:
            subscriber.unregister()
        self.subscribers = []


class _DetectorOutput:
    """Sends the RGBDFrames of one detector from a thread of its own.

    The camera callbacks only hand a frame over (the newest frame per camera waits while a send is in progress;
    an older one still waiting is superseded). The send is rospy's synchronous publish (queue_size None): it
    serialises and writes to the socket in this thread. rospy's queued publisher instead ends every publish()
    with time.sleep(0), so the camera callback that published waited for the GIL behind the threads receiving
    the next images -- about 2 of the 3 ms it took per 640x480 frame (bench_pipeline). A detector that stops
    reading blocks only its own sender; its frames are superseded, the other detectors are fed."""

    def __init__(self, detector, on_sent, on_superseded):
        self.detector = detector
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', SyntaxWarning)   # queue_size None on purpose: see above
            self.publisher = rospy.Publisher(detector + '/rgbd', RGBDFrame, queue_size=None)
        self._on_sent, self._on_superseded = on_sent, on_superseded
        self._cond = threading.Condition()
        self._waiting = {}           # camera -> RGBDFrame; insertion order = arrival order
        # End of the last finished send, and when frames began to wait: a detector is stalled when the older of
        # the two lies more than _STALL_S back (after an idle spell the first frames do not count as a stall).
        self._last_sent = self._waiting_since = time.monotonic()
        self._thread = threading.Thread(target=self._run, name=f'camera_gate -> {detector}', daemon=True)
        self._thread.start()

    def put(self, camera, frame):
        now = time.monotonic()
        with self._cond:
            if not self._waiting:
                self._waiting_since = now
            superseded = self._waiting.pop(camera, None) is not None
            self._waiting[camera] = frame
            self._cond.notify()
        if superseded:
            self._on_superseded(camera, self.detector, now - max(self._last_sent, self._waiting_since))

    def _run(self):
        while not rospy.is_shutdown():
            with self._cond:
                if not self._waiting:
                    self._cond.wait(0.5)
                    continue
                camera = next(iter(self._waiting))
                frame = self._waiting.pop(camera)
            start, start_cpu = time.perf_counter(), time.thread_time()
            try:
                self.publisher.publish(frame)
            except (rospy.ROSException, OSError, ValueError) as error:   # shutdown, closed topic or socket
                if rospy.is_shutdown():
                    return
                rospy.logwarn_throttle(_WARN_PERIOD, f'camera_gate: sending to {self.detector} failed: {error}')
                continue
            self._last_sent = time.monotonic()
            self._on_sent(camera, self.detector, frame.header.stamp, time.perf_counter() - start,
                          time.thread_time() - start_cpu)


class CameraGateNode:
    def __init__(self):
        params = {key: rospy.get_param('~' + key) for key in PARAM_KEYS if rospy.has_param('~' + key)}
        self.config = gate_config_from_params(params)  # ConfigError propagates to main()
        self._lock = threading.Lock()
        self._timing = {'frames': 0, 'callback_s': 0.0, 'callback_cpu_s': 0.0,
                        'sent': 0, 'send_s': 0.0, 'send_cpu_s': 0.0, 'stamp_to_forward_s': 0.0, 'superseded': 0}
        self._core = GateCore(self.config.cameras, self.config.detectors)
        self._inputs = {}
        # One publisher (and sender thread) per detector, created up front: a detector that starts (or
        # restarts) later connects to it by itself, without any service call.
        self._outputs = {d: _DetectorOutput(d, self._on_sent, self._on_superseded) for d in self.config.detectors}
        for camera, detector in self.config.connections:
            result = self._add(camera, detector)
            if not result.success:
                raise ConfigError(f'~connections: cannot open {camera} -> {detector}: {result.message}')
            rospy.loginfo('camera_gate: %s', result.message)
        self._services = [
            rospy.Service('~add_connection', AddConnection, self._on_add),
            rospy.Service('~remove_connection', RemoveConnection, self._on_remove),
            rospy.Service('~list_connections', ListConnections, self._on_list),
        ]
        self._diagnostics = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=1)
        # reset=True: a timer without it dies when sim time jumps back (a looping bag).
        self._diagnostics_timer = rospy.Timer(rospy.Duration(1.0), self._publish_diagnostics, reset=True)
        rospy.loginfo('camera_gate: cameras %s, detectors %s, %s sync',
                      ', '.join(self._core.cameras), ', '.join(self._core.detectors), self.config.sync)

    # --- services -------------------------------------------------------------------------------
    def _add(self, camera, detector):
        with self._lock:
            decision = self._core.add(camera, detector)
            if decision.subscribe:
                self._inputs[camera] = _CameraInput(camera, self.config.cameras[camera], self.config,
                                                    self._on_frame)
        return decision

    def _on_add(self, request):
        decision = self._add(request.camera, request.detector)
        log = rospy.loginfo if decision.success else rospy.logwarn
        log('camera_gate: add_connection: %s', decision.message)
        return AddConnectionResponse(success=decision.success, message=decision.message)

    def _on_remove(self, request):
        with self._lock:
            decision = self._core.remove(request.camera, request.detector)
            if decision.unsubscribe:
                self._inputs.pop(request.camera).close()
        log = rospy.loginfo if decision.success else rospy.logwarn
        log('camera_gate: remove_connection: %s', decision.message)
        return RemoveConnectionResponse(success=decision.success, message=decision.message)

    def _on_list(self, _request):
        with self._lock:
            states = self._core.connections()
        return ListConnectionsResponse(
            connections=[Connection(camera=s.camera, detector=s.detector,
                                    frames_forwarded=s.counters.forwarded,
                                    frames_dropped=s.counters.dropped,
                                    last_drop_reason=s.counters.last_drop_reason) for s in states],
            cameras=list(self._core.cameras), detectors=list(self._core.detectors))

    # --- frames ---------------------------------------------------------------------------------
    def _on_frame(self, camera, color, depth, color_info, depth_info):
        start, start_cpu = time.perf_counter(), time.thread_time()
        problem = frame_problem(ImageFacts.of(color), None if depth is None else ImageFacts.of(depth),
                                self.config.max_image_pixels)
        with self._lock:
            # A callback already queued when the last detector left finds no targets: nothing to do.
            targets = self._core.detectors_of(camera)
            if targets and problem:
                self._core.count_dropped(camera, problem)
        if not targets:
            return
        if problem:
            rospy.logwarn_throttle_identical(
                _WARN_PERIOD, f"camera_gate: dropping frames of camera '{camera}': {problem}")
            return
        if depth is None:   # a camera without depth: an empty image (width = height = 0, no encoding)
            depth = Image(header=color.header)
        frame = RGBDFrame(header=color.header, camera=camera, color=color, depth=depth,
                          color_info=color_info, depth_info=depth_info)
        for detector in targets:
            self._outputs[detector].put(camera, frame)
        with self._lock:
            # Running sums for benchmarks (wall and this thread's CPU): the callback checks, builds and hands
            # over; _on_sent adds the send (serialise + write) and image stamp -> sent.
            self._timing['frames'] += 1
            self._timing['callback_s'] += time.perf_counter() - start
            self._timing['callback_cpu_s'] += time.thread_time() - start_cpu

    def _on_sent(self, camera, detector, stamp, wall, cpu):
        latency = (rospy.Time.now() - stamp).to_sec()
        with self._lock:
            self._core.count_forwarded(camera, detector)
            self._timing['sent'] += 1
            self._timing['send_s'] += wall
            self._timing['send_cpu_s'] += cpu
            self._timing['stamp_to_forward_s'] += latency

    def _on_superseded(self, camera, detector, since_last_send):
        with self._lock:
            self._timing['superseded'] += 1
        if since_last_send < _STALL_S:
            return
        reason = (f"detector '{detector}' is not reading: no frame sent for {since_last_send:.1f} s, "
                  f"waiting frames are superseded")
        with self._lock:
            self._core.count_dropped(camera, reason, detector)
        rospy.logwarn_throttle(_WARN_PERIOD, f"camera_gate: {camera} -> {detector}: {reason}")

    # --- diagnostics ----------------------------------------------------------------------------
    def _publish_diagnostics(self, _event):
        with self._lock:
            states = self._core.connections()
        status = DiagnosticStatus(name=f'{rospy.get_name()}: connections', hardware_id='camera_gate',
                                  level=DiagnosticStatus.OK,
                                  message=f'{len(states)} connection(s) open')
        with self._lock:
            timing = dict(self._timing)
        status.values.append(KeyValue('frames_timed', str(timing['frames'])))
        status.values.append(KeyValue('total_callback_ms', f"{1000.0 * timing['callback_s']:.3f}"))
        status.values.append(KeyValue('total_callback_cpu_ms', f"{1000.0 * timing['callback_cpu_s']:.3f}"))
        status.values.append(KeyValue('frames_sent', str(timing['sent'])))
        status.values.append(KeyValue('frames_superseded', str(timing['superseded'])))
        status.values.append(KeyValue('total_send_ms', f"{1000.0 * timing['send_s']:.3f}"))
        status.values.append(KeyValue('total_send_cpu_ms', f"{1000.0 * timing['send_cpu_s']:.3f}"))
        status.values.append(KeyValue('total_stamp_to_forward_ms', f"{1000.0 * timing['stamp_to_forward_s']:.3f}"))
        for s in states:
            key = f'{s.camera} -> {s.detector}'
            status.values.append(KeyValue(key + ' forwarded', str(s.counters.forwarded)))
            status.values.append(KeyValue(key + ' dropped', str(s.counters.dropped)))
            if s.counters.dropped:
                status.level = DiagnosticStatus.WARN
                status.message = f'{len(states)} connection(s) open; frames dropped (see values)'
                status.values.append(KeyValue(key + ' last drop', s.counters.last_drop_reason))
        self._diagnostics.publish(DiagnosticArray(header=Header(stamp=rospy.Time.now()),
                                                  status=[status]))


def main():
    rospy.init_node('camera_gate')
    try:
        CameraGateNode()
    except ConfigError as error:
        rospy.logfatal('camera_gate: invalid parameter: %s', error)
        raise SystemExit(2)
    rospy.spin()
