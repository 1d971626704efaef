#!/usr/bin/python3
"""Reliability of the camera gate (test/rostest/reliability_gate.test, issue 10).

Four fake cameras (cam0..cam3) and two detectors (det_a, det_b) recorded by the test node. Cases: bad frames the
gate checks that camera_gate.test does not (depth encoding, data too short, step too small, empty depth, depth
larger than colour); a camera that stops publishing while the others flow; a detector that goes away and comes
back (fed again without a service call); a detector that stops reading (only its connection is affected,
its frames counted as dropped after 1 s); add/remove requests interleaved with frames on all four cameras
(100 always, 1000 with MAP_TRACKING_LOAD_TESTS=1), the gate's table checked against a model after each; and the
load case, 4 cameras at 30 Hz for 5 s (60 s and larger images with MAP_TRACKING_LOAD_TESTS=1), with the gate's
RSS before and after and the latency from stamp to detector printed.
"""
import random
import threading
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from reliability_helpers import LOAD, DiagnosticsWatch, RosoutWatch, node_alive, node_pid, rss_kb, wait_for
from rostest_helpers import gate_services

from map_tracking.msg import RGBDFrame

GATE = '/camera_gate'
CAMERAS = ['cam0', 'cam1', 'cam2', 'cam3']
DETECTORS = ['det_a', 'det_b']


class FakeCamera:
    """Colour, depth and both camera infos of one camera, one stamp per frame; frames may be made bad."""

    def __init__(self, name, size=(8, 6)):
        self.name = name
        self.topics = {t: f'/{name}/{t}' for t in ('color', 'depth', 'color_info', 'depth_info')}
        self.pubs = {t: rospy.Publisher(topic, Image if 'info' not in t else CameraInfo, queue_size=5)
                     for t, topic in self.topics.items()}
        self.size = size
        self._cache = {}

    def subscribed(self):
        return all(p.get_num_connections() > 0 for p in self.pubs.values())

    def publish(self, color_encoding='rgb8', depth_encoding='16UC1', color_size=None, depth_size=None,
                color_data=None, depth_data=None, color_step=None):
        header = Header(stamp=rospy.Time.now(), frame_id=f'{self.name}_optical')
        cw, ch = color_size or self.size
        dw, dh = depth_size or (cw, ch)
        key = (cw, ch, dw, dh, depth_encoding)
        if key not in self._cache:   # the pixel buffers of large images are made once
            depth = (np.full((dh, dw), 1500, np.uint16) if depth_encoding != '32FC1'
                     else np.ones((dh, dw), np.float32))
            self._cache[key] = (bytes(cw * ch * 3), depth.tobytes(), depth.strides[0] if dh else 0)
        color_bytes, depth_bytes, depth_step = self._cache[key]
        info = CameraInfo(header=header, width=cw, height=ch, K=[100.0, 0, cw / 2, 0, 100.0, ch / 2, 0, 0, 1])
        messages = {
            'color': Image(header=header, width=cw, height=ch, encoding=color_encoding,
                           step=cw * 3 if color_step is None else color_step,
                           data=color_bytes if color_data is None else color_data),
            'depth': Image(header=header, width=dw, height=dh, encoding=depth_encoding, step=depth_step,
                           data=depth_bytes if depth_data is None else depth_data),
            'color_info': info,
            'depth_info': info,
        }
        for topic, pub in self.pubs.items():
            pub.publish(messages[topic])
        return header.stamp


class Detector:
    """Records (camera, stamp, arrival wall time) of every RGBDFrame on <detector>/rgbd."""

    def __init__(self, name):
        self.name = name
        self.lock = threading.Lock()
        self.frames = []
        self.sub = None
        self.connect()

    def connect(self):
        self.sub = rospy.Subscriber(f'/{self.name}/rgbd', RGBDFrame, self._on_frame, queue_size=200,
                                    buff_size=1 << 24)

    def disconnect(self):
        self.sub.unregister()
        self.sub = None

    def _on_frame(self, frame):
        now = rospy.get_time()
        with self.lock:
            self.frames.append((frame.camera, frame.header.stamp, now))

    def clear(self):
        with self.lock:
            self.frames = []

    def stamps(self, camera):
        with self.lock:
            return [s for c, s, _ in self.frames if c == camera]

    def cameras(self):
        with self.lock:
            return {c for c, _, _ in self.frames}

    def snapshot(self):
        with self.lock:
            return list(self.frames)


class Streamer:
    """Publishes frames of the given cameras at a rate in a thread (the cameras keep running)."""

    def __init__(self, cameras, rate):
        self.cameras, self.rate = list(cameras), rate
        self.running = True
        self.sent = {c.name: 0 for c in self.cameras}
        self.stopped = set()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        period = 1.0 / self.rate
        next_t = time.monotonic()
        while self.running and not rospy.is_shutdown():
            for c in self.cameras:
                if c.name not in self.stopped:
                    try:
                        c.publish()
                    except rospy.ROSException:
                        return
                    self.sent[c.name] += 1
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

    def stop(self):
        self.running = False
        self.thread.join(timeout=5.0)


class TestReliabilityGate(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rospy.init_node('test_reliability_gate')
        cls.add, cls.remove, cls.list = gate_services(GATE, timeout=60.0)
        cls.cams = {name: FakeCamera(name) for name in CAMERAS}
        cls.dets = {name: Detector(name) for name in DETECTORS}
        cls.rosout = RosoutWatch()
        cls.diag = DiagnosticsWatch()
        assert wait_for(lambda: all(d.sub.get_num_connections() for d in cls.dets.values()), 30)

    def tearDown(self):
        for c in self.list().connections:
            self.remove(c.camera, c.detector)
        for d in self.dets.values():
            if d.sub is None:
                d.connect()
            d.clear()
        self.assertTrue(node_alive(GATE), 'the gate died')

    def open(self, camera, detector):
        r = self.add(camera, detector)
        self.assertTrue(r.success, r.message)

    def prime(self, camera, detector):
        """Publish until a frame of `camera` reaches `detector` (new subscriptions take a moment), then forget."""
        cam, det = self.cams[camera], self.dets[detector]
        self.assertTrue(wait_for(cam.subscribed, 10), f'the gate never subscribed to {camera}')
        deadline = time.monotonic() + 15
        while not det.stamps(camera) and time.monotonic() < deadline:
            cam.publish()
            time.sleep(0.07)
        self.assertTrue(det.stamps(camera), f'no frame of {camera} ever reached {detector}')
        time.sleep(0.3)
        for d in self.dets.values():
            d.clear()

    def connection(self, camera, detector):
        return next(c for c in self.list().connections if (c.camera, c.detector) == (camera, detector))

    def gate_subscriptions(self):
        _, subscribers, _ = rosgraph.Master('/test_reliability_gate').getSystemState()
        return {topic for topic, nodes in subscribers if GATE in nodes}

    # --- bad input -------------------------------------------------------------------------------------------

    def test_1_bad_frames_dropped_counted_said_and_the_gate_goes_on(self):
        self.open('cam0', 'det_a')
        self.prime('cam0', 'det_a')
        cam = self.cams['cam0']
        cases = [
            (dict(depth_encoding='mono16'), "unsupported depth encoding 'mono16'"),
            (dict(color_encoding='rgba8'), "unsupported colour encoding 'rgba8'"),
            (dict(color_data=bytes(10)), 'colour image data too short'),
            (dict(color_step=4), 'colour image data too short'),            # step smaller than a row
            (dict(depth_size=(0, 0)), 'empty depth image'),
            (dict(depth_size=(16, 12)), 'colour 8x6 and depth 16x12 differ in size'),
            (dict(depth_encoding='32FC1', depth_size=(4, 3)), 'colour 8x6 and depth 4x3 differ in size'),
        ]
        for kwargs, reason in cases:
            before = self.connection('cam0', 'det_a')
            mark = self.rosout.mark()
            cam.publish(**kwargs)
            self.assertTrue(wait_for(lambda: self.connection('cam0', 'det_a').frames_dropped > before.frames_dropped,
                                     10), f'{kwargs}: not counted as dropped')
            after = self.connection('cam0', 'det_a')
            self.assertEqual(after.frames_dropped, before.frames_dropped + 1, kwargs)
            self.assertIn(reason, after.last_drop_reason)
            self.assertEqual(after.frames_forwarded, before.frames_forwarded, f'{kwargs}: forwarded')
            logs = self.rosout.wait(GATE, "dropping frames of camera 'cam0'", since=mark, timeout=5)
            self.assertTrue(any(reason in m for m in logs) or self.rosout.find(GATE, reason),
                            f'{kwargs}: no warning naming {reason!r}: {self.rosout.dump(GATE, mark)}')
        self.assertEqual(self.dets['det_a'].stamps('cam0'), [], 'a bad frame was forwarded')
        # /diagnostics: WARN, with the counters and the last reason.
        dropped = lambda: int(self.diag.values(': connections').get('cam0 -> det_a dropped', -1))
        self.assertTrue(wait_for(lambda: dropped() == len(cases), 10), f'diagnostics: {dropped()} dropped')
        self.assertEqual(self.diag.status(': connections')[0], 1, 'diagnostics must be WARN after drops')
        values = self.diag.values(': connections')
        self.assertIn('differ in size', values['cam0 -> det_a last drop'])
        # Good frames flow again.
        sent = []
        for _ in range(3):
            time.sleep(0.07)
            sent.append(cam.publish())
        self.assertTrue(wait_for(lambda: self.dets['det_a'].stamps('cam0') == sent, 10),
                        f'good frames after bad ones: {self.dets["det_a"].stamps("cam0")} != {sent}')

    # --- faults ----------------------------------------------------------------------------------------------

    def test_2_a_camera_stops_the_others_keep_flowing(self):
        for name in CAMERAS:
            self.open(name, 'det_a')
        for name in CAMERAS:
            self.prime(name, 'det_a')
        streamer = Streamer(self.cams.values(), rate=15.0)
        try:
            time.sleep(1.5)
            streamer.stopped.add('cam2')     # cam2 is unplugged
            time.sleep(0.5)
            before = {c.camera: c.frames_forwarded for c in self.list().connections}
            self.dets['det_a'].clear()
            time.sleep(2.0)
            after = {c.camera: c.frames_forwarded for c in self.list().connections}
        finally:
            streamer.stop()
        self.assertEqual(after['cam2'], before['cam2'], 'a stopped camera cannot be forwarded')
        for name in ('cam0', 'cam1', 'cam3'):
            self.assertGreaterEqual(after[name] - before[name], 15, f'{name} stopped flowing with cam2: {after}')
            self.assertGreaterEqual(len(self.dets['det_a'].stamps(name)), 15, name)
        self.assertEqual(self.dets['det_a'].stamps('cam2'), [])
        self.assertEqual(sum(c.frames_dropped for c in self.list().connections), 0)

    def test_3_a_detector_that_goes_and_comes_back_is_fed_without_a_service_call(self):
        self.open('cam1', 'det_b')
        self.prime('cam1', 'det_b')
        det = self.dets['det_b']
        det.disconnect()          # the detector process dies: its subscription goes away
        time.sleep(0.5)
        for _ in range(3):
            self.cams['cam1'].publish()
            time.sleep(0.07)
        self.assertEqual([c.detector for c in self.list().connections], ['det_b'], 'the connection stays open')
        det.clear()
        det.connect()             # the restarted detector subscribes <detector>/rgbd again
        self.assertTrue(wait_for(lambda: det.sub.get_num_connections() > 0, 10))
        deadline = time.monotonic() + 10
        while not det.stamps('cam1') and time.monotonic() < deadline:
            self.cams['cam1'].publish()
            time.sleep(0.07)
        self.assertTrue(det.stamps('cam1'), 'the restarted detector is not fed')

    def test_3b_a_detector_that_stops_reading_is_dropped_alone_and_counted(self):
        """A hung detector (its receive thread blocked): its own sender blocks, its frames are superseded and,
        after a second without a finished send, counted as dropped with the reason; the other detector is fed."""
        self.open('cam3', 'det_b')
        self.open('cam0', 'det_a')
        self.prime('cam3', 'det_b')
        self.prime('cam0', 'det_a')
        release = threading.Event()
        # One process, one connection per topic: this callback blocks the thread reading /det_b/rgbd.
        hang = rospy.Subscriber('/det_b/rgbd', RGBDFrame, lambda _frame: release.wait(30.0), queue_size=1)
        big = FakeCamera('cam3', size=(1280, 720))   # 4.6 MB frames fill the socket buffers within a few frames
        try:
            deadline = time.monotonic() + 20
            sent_a = []
            while time.monotonic() < deadline:
                big.publish()
                sent_a.append(self.cams['cam0'].publish())
                time.sleep(1.0 / 15)
                state = self.connection('cam3', 'det_b')
                if state.frames_dropped > 0 and len(sent_a) > 45:
                    break
            state = self.connection('cam3', 'det_b')
            self.assertGreater(state.frames_dropped, 0, 'a detector that stopped reading was never counted')
            self.assertIn("detector 'det_b' is not reading", state.last_drop_reason)
            self.assertEqual(self.connection('cam0', 'det_a').frames_dropped, 0)
            # det_a got every frame of cam0 while det_b hung.
            self.assertTrue(wait_for(lambda: self.dets['det_a'].stamps('cam0') == sent_a, 10),
                            f"det_a: {len(self.dets['det_a'].stamps('cam0'))} of {len(sent_a)} frames")
        finally:
            release.set()
            hang.unregister()
        # Reading again: det_b is fed again (prime asserts that a frame of cam3 reaches it).
        self.prime('cam3', 'det_b')

    # --- load ------------------------------------------------------------------------------------------------

    def test_4_add_remove_interleaved_with_frames_stays_consistent(self):
        calls = 1000 if LOAD else 100
        rng = random.Random(10)
        model = {c: set() for c in CAMERAS}
        pid = node_pid(GATE)
        rss0 = rss_kb(pid)
        streamer = Streamer(self.cams.values(), rate=15.0)
        start = time.monotonic()
        try:
            for k in range(calls):
                camera = rng.choice(CAMERAS if rng.random() > 0.05 else CAMERAS + ['nope'])
                detector = rng.choice(DETECTORS)
                add = rng.random() < 0.55
                r = (self.add if add else self.remove)(camera, detector)
                expected = camera in model and ((detector not in model[camera]) if add else
                                                (detector in model[camera]))
                self.assertEqual(r.success, expected, f'call {k}: {"add" if add else "remove"} {camera} -> '
                                                      f'{detector}: {r.message}; model {model}')
                if expected:
                    (model[camera].add if add else model[camera].discard)(detector)
                listed = {(c.camera, c.detector) for c in self.list().connections}
                self.assertEqual(listed, {(c, d) for c in CAMERAS for d in model[c]}, f'after call {k}')
        finally:
            elapsed = time.monotonic() - start
            sent = dict(streamer.sent)
            streamer.stop()
        rss1 = rss_kb(pid)
        print(f'{calls} add/remove calls (+ {calls} list_connections) with 4 cameras at 15 Hz: {elapsed:.1f} s, '
              f'{calls / elapsed:.0f} calls/s; gate RSS {rss0 / 1024:.1f} -> {rss1 / 1024:.1f} MB; frames sent '
              f'{sent}', flush=True)
        # The subscriptions the master shows are those of the cameras with a detector.
        wanted = {self.cams[c].topics[t] for c in CAMERAS if model[c] for t in ('color', 'depth', 'color_info',
                                                                                'depth_info')}
        every = {topic for c in self.cams.values() for topic in c.topics.values()}
        self.assertTrue(wait_for(lambda: self.gate_subscriptions() & every == wanted, 10),
                        f'master: {sorted(self.gate_subscriptions() & every)}, expected {sorted(wanted)}')
        # Frames now reach exactly the open connections.
        for c in CAMERAS:
            for d in model[c]:
                self.prime(c, d)
        streamer = Streamer(self.cams.values(), rate=15.0)
        time.sleep(2.0)
        streamer.stop()
        time.sleep(0.5)
        for d in DETECTORS:
            self.assertEqual(self.dets[d].cameras(), {c for c in CAMERAS if d in model[c]}, d)

    def test_5_load_4_cameras_at_30_hz(self):
        duration, size = (60.0, (320, 240)) if LOAD else (5.0, (64, 48))
        for c in self.cams.values():
            c.size = size
        try:
            for name in CAMERAS:
                self.open(name, 'det_a')
            for name in CAMERAS:
                self.prime(name, 'det_a')
            pid = node_pid(GATE)
            streamer = Streamer(self.cams.values(), rate=30.0)
            time.sleep(2.0)       # warm-up: buffers allocated
            rss0 = rss_kb(pid)
            t0 = rospy.get_time()
            time.sleep(duration / 2)
            rss_mid = rss_kb(pid)
            time.sleep(duration / 2)
            rss1 = rss_kb(pid)
            sent = dict(streamer.sent)
            streamer.stop()
            time.sleep(1.0)
        finally:
            for c in self.cams.values():
                c.size = (8, 6)
        frames = self.dets['det_a'].snapshot()
        forwarded = {c.camera: c.frames_forwarded for c in self.list().connections}
        window = [(c, s, a) for c, s, a in frames if s.to_sec() >= t0]
        latency = np.array([a - s.to_sec() for _, s, a in window])
        quarter = len(latency) // 4
        first, last = np.median(latency[:quarter]), np.median(latency[-quarter:])
        rates = {c: sum(1 for cc, _, _ in window if cc == c) / duration for c in CAMERAS}
        print(f'LOAD' if LOAD else 'short load', f'4 cameras {size[0]}x{size[1]} at 30 Hz for {duration:.0f} s: '
              f'gate RSS {rss0 / 1024:.1f} -> {rss_mid / 1024:.1f} (half-way) -> {rss1 / 1024:.1f} MB '
              f'({(rss1 - rss0) / 1024:+.1f}); received at the '
              f'detector {", ".join(f"{c} {r:.1f} Hz" for c, r in rates.items())}; latency stamp -> detector median '
              f'{1e3 * first:.1f} ms (first quarter) / {1e3 * last:.1f} ms (last quarter), max '
              f'{1e3 * latency.max():.0f} ms; frames sent {sent}, forwarded {forwarded}', flush=True)
        for c in CAMERAS:
            self.assertGreater(rates[c], 0.0, f'{c} not forwarded under load')
        # Bounded queues: every queue on the way holds a few frames (queue_size 5 and 2), so the latency of the
        # last frames cannot grow with the duration. Memory: the gate keeps no history.
        self.assertLess(last, 5.0, 'latency of the last frames above 5 s: a queue grows')
        self.assertLess(rss1 - rss0, 50 * 1024, 'the gate grew by more than 50 MB')
        self.assertTrue(node_alive(GATE))


if __name__ == '__main__':
    rostest.rosrun('map_tracking', 'test_reliability_gate', TestReliabilityGate)
