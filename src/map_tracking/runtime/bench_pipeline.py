"""``rosrun map_tracking bench_pipeline``: the paper's Table 2 on the real ROS pipeline, with a latency breakdown.

For each detector configuration and camera count N (1..4) it launches the real nodes -- camera_gate (N
cameras -> one detector, connections open at start), the CenterNet ``detector`` (all cameras in one batch),
``map_transformer`` and ``tracker`` -- on a private master, plays simulator renders into them as N RGB-D
cameras at ``--rate`` Hz (this process is the camera driver: colour rgb8 + aligned 16UC1 depth + camera
info, all cameras captured at the same instants, stamped with the wall clock at publication; the frames are
rendered once before the run, so the simulator's cost is not in the figures) and measures, after a warm-up,
over ``--duration`` s:

- Table 2: Hz per camera (Detections messages per camera per second) and images per second;
- per-stage time per frame: the gate's camera callback (check, build, hand over) plus its sender thread (serialise, write) and its stamp ->
  forwarded latency (from its /diagnostics running sums); the detector's decode (message -> arrays),
  pre-processing, inference, post-processing (per batch), 3D lift, crops and embeddings (per frame) and
  publishing (from its /diagnostics running sums); the transformer (arrival of ``/detections`` minus arrival of
  ``<detector>/detections``, transport included) and the tracker (``/tracks`` minus ``/detections``);
  end-to-end from the image stamp to the arrival of ``/tracks``;
- CPU (% of one core) and peak resident memory (VmHWM) of every node, from /proc.

The compute share of the CNN forward pass ("CNN share") is inference / (gate callbacks of the batch's frames +
every detector stage of the batch + transformer + tracker), per batch, as if every stage ran in series; the CNN
time share is the fraction of the run's wall time the detector spent in the forward pass (batches per second x
inference per batch), in which the stages of the other processes overlap the CNN; the latency adds the waits
(transport, the batch window, a frame waiting while the previous batch runs). The gate's callback is also
reported in CPU time (its thread's), apart from the sum.
"""
import argparse
import contextlib
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

CAMERA_NAMES = ('front', 'back', 'left', 'right')
CAMERA_YAWS = {'front': 0.0, 'back': np.pi, 'left': np.pi / 2, 'right': -np.pi / 2}
DETECTOR = 'bbox_detector'
NODES = ('camera_gate', DETECTOR, 'map_transformer', 'tracker')


@dataclass
class DetectorSetup:
    """One detector configuration of the table."""
    name: str
    model: str
    input_size: int
    weights: str                  # path, relative to the package, or 'random'
    embedder: str = 'cnn'                        # config/detector.yaml's
    embedder_weights: str = 'models/reid_mot.pt'
    extra: Dict[str, object] = field(default_factory=dict)


def default_setups() -> Dict[str, DetectorSetup]:
    return {
        'default': DetectorSetup('mobilenetv2 384 (shipped weights, re-ID CNN embeddings)', 'mobilenetv2', 384,
                                 'models/centernet_mobilenetv2_person.pth', extra={'labels': ['person']}),
        'histogram': DetectorSetup('mobilenetv2 384 (shipped weights, histogram embeddings)', 'mobilenetv2', 384,
                                   'models/centernet_mobilenetv2_person.pth', 'histogram', '',
                                   extra={'labels': ['person']}),
        'default_eager': DetectorSetup('mobilenetv2 384 (shipped weights, re-ID CNN), eager, NCHW', 'mobilenetv2', 384,
                                       'models/centernet_mobilenetv2_person.pth',
                                       extra={'labels': ['person'], 'runtime': 'eager', 'channels_last': False}),
        'default_1thread': DetectorSetup('mobilenetv2 384 (shipped weights, re-ID CNN), 1 torch thread', 'mobilenetv2',
                                         384, 'models/centernet_mobilenetv2_person.pth',
                                         extra={'labels': ['person'], 'num_threads': 1}),
        # The runtimes side by side (--configs torchscript onnxruntime onnxruntime_int8), whatever the yaml's default.
        'torchscript': DetectorSetup('mobilenetv2 384 (shipped weights, re-ID CNN), torchscript + channels_last',
                                     'mobilenetv2', 384, 'models/centernet_mobilenetv2_person.pth',
                                     extra={'labels': ['person'], 'runtime': 'torchscript', 'channels_last': True}),
        'onnxruntime': DetectorSetup('mobilenetv2 384 (shipped weights, re-ID CNN), onnxruntime fp32', 'mobilenetv2',
                                     384, 'models/centernet_mobilenetv2_person.pth',
                                     extra={'labels': ['person'], 'runtime': 'onnxruntime'}),
        'onnxruntime_flip': DetectorSetup('mobilenetv2 384 (shipped weights, re-ID CNN), onnxruntime fp32, flip test',
                                          'mobilenetv2', 384, 'models/centernet_mobilenetv2_person.pth',
                                          extra={'labels': ['person'], 'runtime': 'onnxruntime', 'flip_test': True}),
        'onnxruntime_int8': DetectorSetup('mobilenetv2 384 (shipped weights, re-ID CNN), onnxruntime int8',
                                          'mobilenetv2', 384, 'models/centernet_mobilenetv2_person.pth',
                                          extra={'labels': ['person'], 'runtime': 'onnxruntime_int8'}),
        # The re-ID CNN's runtime against the detector's (~embedder_runtime; auto follows ~runtime).
        'onnxruntime_torch_reid': DetectorSetup('mobilenetv2 384 (shipped weights), onnxruntime fp32, re-ID CNN in '
                                                'torch', 'mobilenetv2', 384, 'models/centernet_mobilenetv2_person.pth',
                                                extra={'labels': ['person'], 'runtime': 'onnxruntime',
                                                       'embedder_runtime': 'torch'}),
        'torchscript_ort_reid': DetectorSetup('mobilenetv2 384 (shipped weights), torchscript + channels_last, '
                                              're-ID CNN in onnxruntime', 'mobilenetv2', 384,
                                              'models/centernet_mobilenetv2_person.pth',
                                              extra={'labels': ['person'], 'runtime': 'torchscript',
                                                     'channels_last': True, 'embedder_runtime': 'onnxruntime'}),
        'resdcn18': DetectorSetup('resdcn18 512 (random weights: timing only)', 'resdcn18', 512, 'random', 'histogram',
                                  ''),
        'dla34': DetectorSetup('dla34 512 (random weights: timing only)', 'dla34', 512, 'random', 'histogram', ''),
    }


# -- pure helpers (tested without ROS) -----------------------------------------------------------------------
def runtime_problem(setup: DetectorSetup) -> str:
    """Why the detector would not run the setup's onnxruntime runtime (the detector's or the re-ID CNN's; ''
    when it would): a row must show the runtime it is labelled with, not the torch fallback."""
    runtime = str(setup.extra.get('runtime', ''))
    if not runtime.startswith('onnxruntime') and setup.extra.get('embedder_runtime') != 'onnxruntime':
        return ''
    try:
        import onnxruntime  # noqa: F401
    except ImportError:
        return ('onnxruntime is not importable here (make build installs it into the workspace; source '
                'devel/setup.bash): the detector would fall back to torch')
    if runtime == 'onnxruntime_int8':
        from map_tracking.detection.centernet import int8_model_path
        from map_tracking.detection.pipeline import package_dir, resolve_weights_path
        path = int8_model_path(resolve_weights_path(setup.weights, package_dir()), setup.input_size)
        if not os.path.isfile(path):
            return f'no int8 network {path} (quantize_detector makes it): the detector would run fp32'
    return ''


def header_stamp(raw: bytes) -> float:
    """The header stamp (s) of a serialised message whose first field is std_msgs/Header (seq, secs, nsecs)."""
    if len(raw) < 12:
        raise ValueError(f'{len(raw)} bytes: too short for a std_msgs/Header')
    _seq, secs, nsecs = struct.unpack_from('<III', raw, 0)
    return secs + nsecs * 1e-9


def proc_cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s), from /proc/<pid>/stat."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    ticks = os.sysconf('SC_CLK_TCK')
    return (int(fields[11]) + int(fields[12])) / ticks


def proc_memory_mb(pid: int) -> Tuple[float, float]:
    """(VmRSS, VmHWM) of a process in MB."""
    rss = hwm = float('nan')
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                rss = int(line.split()[1]) / 1024.0
            elif line.startswith('VmHWM:'):
                hwm = int(line.split()[1]) / 1024.0
    return rss, hwm


def diag_deltas(before: Dict[str, float], after: Dict[str, float], prefix: str = 'total_') -> Dict[str, float]:
    """{stage: after - before} of the running sums named prefix<stage>_ms (ms)."""
    out = {}
    for k, v in after.items():
        if k.startswith(prefix) and k.endswith('_ms') and k in before:
            out[k[len(prefix):-3]] = v - before[k]
    return out


def format_table2(rows: Sequence[dict], counts: Sequence[int]) -> str:
    """Markdown: one row per configuration, Hz per camera and images/s per camera count."""
    head = '| configuration | ' + ' | '.join(f'{n} cam Hz (img/s)' for n in counts) + ' |'
    lines = [head, '|---|' + '---:|' * len(counts)]
    by = {}
    for r in rows:
        by.setdefault(r['config'], {})[r['cameras']] = r
    for name, cells in by.items():
        vals = []
        for n in counts:
            r = cells.get(n)
            vals.append('-' if r is None else f"{r['hz_per_camera']:.2f} ({r['images_per_s']:.1f})")
        lines.append(f'| {name} | ' + ' | '.join(vals) + ' |')
    return '\n'.join(lines)


STAGES = ('gate', 'decode', 'preprocess', 'inference', 'postprocess', 'lift', 'crops', 'embed',
          'publish', 'transformer', 'tracker')


def format_breakdown(rows: Sequence[dict]) -> str:
    """Markdown: per configuration and camera count, ms per batch of each stage, CNN share, latencies."""
    lines = ['| configuration | cams | batch | ' + ' | '.join(STAGES)
             + ' | (gate CPU) | CNN share | CNN time share | stamp->tracks ms |',
             '|---|---:|---:|' + '---:|' * (len(STAGES) + 4)]
    for r in rows:
        b = r['batch_ms']
        lines.append(f"| {r['config']} | {r['cameras']} | {r['mean_batch']:.2f} | "
                     + ' | '.join(f'{b.get(s, float("nan")):.2f}' for s in STAGES)
                     + f" | {r['gate_cpu_ms'] * r['mean_batch']:.2f}"
                     + f" | {100 * r['cnn_share']:.1f} % | {100 * r['cnn_time_share']:.1f} %"
                     + f" | {r['latency_tracks_ms']:.0f} |")
    return '\n'.join(lines)


def format_resources(rows: Sequence[dict]) -> str:
    lines = ['| configuration | cams | ' + ' | '.join(f'{n} CPU % / peak MB' for n in NODES) + ' |',
             '|---|---:|' + '---:|' * len(NODES)]
    for r in rows:
        cells = []
        for n in NODES:
            c = r['nodes'].get(n, {})
            cells.append(f"{c.get('cpu_percent', float('nan')):.0f} / {c.get('peak_mb', float('nan')):.0f}")
        lines.append(f"| {r['config']} | {r['cameras']} | " + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def summarise(config: str, cameras: int, window: float, arrivals: Dict[str, Dict], gate: Dict[str, float],
              det: Dict[str, float], det_batches: float, det_frames: float, resources: Dict[str, dict]) -> dict:
    """One table cell from the raw measurements of a window.

    arrivals: topic -> {(camera or '', stamp): wall arrival time}; gate/det: running-sum deltas (ms)."""
    dets = arrivals['detector']
    per_cam = {}
    for cam, _stamp in dets:
        per_cam[cam] = per_cam.get(cam, 0) + 1
    images = sum(per_cam.values())
    hz = images / window / max(1, cameras)
    batches = max(det_batches, 1.0)
    frames = max(det_frames, 1.0)
    batch_ms = {k: det.get(k, 0.0) / batches for k in ('decode', 'preprocess', 'inference', 'postprocess',
                                                       'lift', 'crops', 'embed', 'publish')}
    mean_batch = frames / batches
    gate_frames = max(gate.get('frames', 0.0), 1.0)
    gate_sent = max(gate.get('sent', 0.0), 1.0)
    # The gate's time per frame: its camera callback (check, build, hand over) + its sender thread (serialise,
    # write to the detector's socket).
    gate_ms = {'callback': gate.get('callback', 0.0) / gate_frames, 'send': gate.get('send', 0.0) / gate_sent,
               'callback_cpu': gate.get('callback_cpu', 0.0) / gate_frames,
               'send_cpu': gate.get('send_cpu', 0.0) / gate_sent}
    batch_ms['gate'] = (gate_ms['callback'] + gate_ms['send']) * mean_batch
    # transformer: /detections arrival - detector arrival of the same (camera, stamp); tracker: /tracks - /detections
    # (arrival times in different subscriber threads: a few tenths of a ms of jitter, clamped at 0)
    tr = [max(0.0, arrivals['transformer'][k] - dets[k]) for k in arrivals['transformer'] if k in dets]
    by_stamp = {}
    for (cam, st), t in arrivals['transformer'].items():
        by_stamp[round(st, 6)] = max(by_stamp.get(round(st, 6), 0.0), t)
    tk = [max(0.0, t - by_stamp[round(st, 6)]) for (_c, st), t in arrivals['tracks'].items()
          if round(st, 6) in by_stamp]
    batch_ms['transformer'] = 1000.0 * float(np.median(tr)) * mean_batch if tr else float('nan')
    batch_ms['tracker'] = 1000.0 * float(np.median(tk)) if tk else float('nan')
    total = sum(v for v in batch_ms.values() if np.isfinite(v))
    lat_det = [t - st for (_c, st), t in dets.items()]
    lat_tracks = [t - st for (_c, st), t in arrivals['tracks'].items()]
    return {
        'config': config, 'cameras': cameras, 'window_s': window, 'images': images,
        'hz_per_camera': hz, 'images_per_s': images / window, 'per_camera': per_cam,
        'mean_batch': mean_batch, 'batch_ms': batch_ms,
        'cnn_share': batch_ms['inference'] / total if total > 0 else float('nan'),
        # The pipeline's own view: of each second of the run, the time the detector spent in the forward pass
        # (batches per second x inference per batch) -- the stages in other processes overlap it. Batches per
        # second from the images that arrived in the window (the diagnostics' sums span a slightly longer one).
        'cnn_time_share': images / window / mean_batch * batch_ms['inference'] / 1000.0 if window > 0 else float('nan'),
        'non_cnn_share': 1 - batch_ms['inference'] / total if total > 0 else float('nan'),
        'gate_stamp_to_forward_ms': gate.get('stamp_to_forward', 0.0) / gate_sent,
        'gate_ms': gate_ms['callback'] + gate_ms['send'],
        'gate_cpu_ms': gate_ms['callback_cpu'] + gate_ms['send_cpu'],
        'latency_detections_ms': 1000.0 * float(np.mean(lat_det)) if lat_det else float('nan'),
        'latency_tracks_ms': 1000.0 * float(np.mean(lat_tracks)) if lat_tracks else float('nan'),
        'nodes': resources,
    }


# -- the run (ROS) -------------------------------------------------------------------------------------------
def free_port() -> int:
    s = socket.socket()
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def render_frames(cameras: Sequence[str], frames: int, people: int, seed: int, rate: float):
    """{camera: [(rgb uint8, depth uint16 mm, K 3x3, frame_id)]} and {camera: T_map_optical} (robot parked)."""
    from map_tracking.sim.render import CameraConfig
    from map_tracking.sim.simulator import SimConfig, Simulator
    cfg = SimConfig(seed=seed)
    cfg.cameras = [CameraConfig(name=c, x=0.2 * np.cos(CAMERA_YAWS[c]), y=0.2 * np.sin(CAMERA_YAWS[c]),
                                yaw=CAMERA_YAWS[c], rate=rate) for c in cameras]
    cfg.people.count = people
    sim = Simulator(cfg)
    out, poses = {c: [] for c in cameras}, {}
    for k in range(frames):
        t = 2.0 + k / rate
        for c in cameras:
            fr = sim.render(c, t)
            out[c].append((fr.color, fr.depth, fr.K, fr.frame_id))
            poses[c] = fr.T_map_optical
    return out, poses


class CameraPlayer:
    """Publishes the pre-rendered frames of every camera at `rate` Hz, all cameras at the same instants."""

    def __init__(self, frames, rate: float):
        import rospy
        from sensor_msgs.msg import CameraInfo, Image
        self.rate = rate
        self.msgs = {}
        self.pubs = {}
        for cam, seq in frames.items():
            self.pubs[cam] = (rospy.Publisher(f'{cam}/color/image_raw', Image, queue_size=2),
                              rospy.Publisher(f'{cam}/aligned_depth_to_color/image_raw', Image, queue_size=2),
                              rospy.Publisher(f'{cam}/color/camera_info', CameraInfo, queue_size=2),
                              rospy.Publisher(f'{cam}/aligned_depth_to_color/camera_info', CameraInfo,
                                              queue_size=2))
            msgs = []
            for rgb, depth, K, frame_id in seq:
                c = Image(height=rgb.shape[0], width=rgb.shape[1], encoding='rgb8', step=rgb.shape[1] * 3,
                          data=rgb.tobytes())
                d = Image(height=depth.shape[0], width=depth.shape[1], encoding='16UC1', step=depth.shape[1] * 2,
                          data=depth.astype('<u2').tobytes())
                info = CameraInfo(height=rgb.shape[0], width=rgb.shape[1], distortion_model='plumb_bob',
                                  D=[0.0] * 5, K=list(np.asarray(K, float).ravel()),
                                  R=[1, 0, 0, 0, 1, 0, 0, 0, 1],
                                  P=[K[0][0], 0, K[0][2], 0, 0, K[1][1], K[1][2], 0, 0, 0, 1, 0])
                for m in (c, d, info):
                    m.header.frame_id = frame_id
                msgs.append((c, d, info))
            self.msgs[cam] = msgs
        self.cameras: List[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import rospy
        k = 0
        period = 1.0 / self.rate
        nxt = time.monotonic()
        while not self._stop.is_set() and not rospy.is_shutdown():
            nxt += period
            stamp = rospy.Time.now()
            for cam in list(self.cameras):
                c, d, info = self.msgs[cam][k % len(self.msgs[cam])]
                for m in (c, d, info):
                    m.header.stamp = stamp
                pc, pd, pi, pdi = self.pubs[cam]
                pc.publish(c)
                pd.publish(d)
                pi.publish(info)
                pdi.publish(info)
            k += 1
            delay = nxt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                nxt = time.monotonic()

    def stop(self) -> None:
        self._stop.set()


class Probe:
    """Arrival times (wall) of the pipeline's outputs, keyed by (camera, stamp), and /diagnostics values."""

    def __init__(self):
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        self.lock = threading.Lock()
        self.recording = False
        self.arrivals = {'detector': {}, 'transformer': {}, 'tracks': {}}
        self.diag: Dict[str, Dict[str, float]] = {}
        self.first_tracks = threading.Event()
        rospy.Subscriber(f'{DETECTOR}/detections', rospy.AnyMsg, self._cb, ('detector', True), queue_size=200)
        rospy.Subscriber('detections', rospy.AnyMsg, self._cb, ('transformer', True), queue_size=200)
        rospy.Subscriber('tracks', rospy.AnyMsg, self._cb, ('tracks', False), queue_size=200)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self._diag, queue_size=50)

    @staticmethod
    def _camera(raw: bytes) -> str:
        """The camera string of a serialised map_tracking/Detections (after the header)."""
        (n_frame,) = struct.unpack_from('<I', raw, 12)
        off = 16 + n_frame
        (n_cam,) = struct.unpack_from('<I', raw, off)
        return raw[off + 4:off + 4 + n_cam].decode('utf-8', 'replace')

    def _cb(self, msg, args):
        now = time.time()
        kind, with_camera = args
        raw = msg._buff
        key = (self._camera(raw) if with_camera else '', header_stamp(raw))
        if kind == 'tracks':
            self.first_tracks.set()
        with self.lock:
            if self.recording and key not in self.arrivals[kind]:
                self.arrivals[kind][key] = now

    def _diag(self, msg):
        for st in msg.status:
            vals = {}
            for kv in st.values:
                try:
                    vals[kv.key] = float(kv.value)
                except ValueError:
                    pass
            with self.lock:   # by hardware_id (gate, detector: their names) and by status name
                if st.hardware_id:
                    self.diag[st.hardware_id] = vals
                self.diag[st.name] = vals

    def snapshot(self) -> Dict[str, Dict[str, float]]:
        with self.lock:
            return {k: dict(v) for k, v in self.diag.items()}

    def start(self) -> None:
        with self.lock:
            self.arrivals = {'detector': {}, 'transformer': {}, 'tracks': {}}
            self.recording = True

    def stop(self) -> Dict[str, Dict]:
        with self.lock:
            self.recording = False
            return {k: dict(v) for k, v in self.arrivals.items()}


def node_pids(names: Sequence[str]) -> Dict[str, int]:
    import rosgraph
    import rosnode
    import xmlrpc.client
    out = {}
    master = rosgraph.Master('/bench_pipeline')
    for n in names:
        try:
            uri = rosnode.get_api_uri(master, '/' + n, skip_cache=True)
            if uri:
                code, _msg, pid = xmlrpc.client.ServerProxy(uri).getPid('/bench_pipeline')
                if code == 1:
                    out[n] = int(pid)
        except Exception:   # node not up (yet): no pid
            pass
    return out


def write_launch(path: str, overlay: str, cams: Sequence[str], setup: DetectorSetup, threads: int,
                 batch_timeout: float) -> None:
    import yaml
    with open(overlay, 'w') as f:
        yaml.safe_dump({'cameras': list(cams), 'detectors': [DETECTOR], 'sync': 'exact',
                        'connections': [{'camera': c, 'detector': DETECTOR} for c in cams]}, f)
    params = {'model': setup.model, 'task': 'ctdet', 'weights': setup.weights, 'input_size': setup.input_size,
              'embedder': setup.embedder, 'num_threads': threads, 'batch_timeout': batch_timeout,
              'diagnostics_period': 1.0}
    if setup.embedder_weights:
        params['embedder_weights'] = setup.embedder_weights
    params.update(setup.extra)
    det_yaml = overlay + '.detector.yaml'
    with open(det_yaml, 'w') as f:
        yaml.safe_dump(params, f)
    with open(path, 'w') as f:
        f.write(f'''<launch>
  <include file="$(find map_tracking)/launch/camera_gate.launch"><arg name="overlay" value="{overlay}"/></include>
  <include file="$(find map_tracking)/launch/detector.launch">
    <arg name="name" value="{DETECTOR}"/><arg name="overlay" value="{det_yaml}"/>
  </include>
  <include file="$(find map_tracking)/launch/map_transformer.launch">
    <arg name="detections_in" value="{DETECTOR}/detections"/>
  </include>
  <include file="$(find map_tracking)/launch/tracker.launch"/>
</launch>
''')


def publish_static_tf(poses: Dict[str, np.ndarray]) -> object:
    import tf2_ros
    from geometry_msgs.msg import TransformStamped
    from scipy.spatial.transform import Rotation
    import rospy
    br = tf2_ros.StaticTransformBroadcaster()
    msgs = []
    for cam, T in poses.items():
        m = TransformStamped()
        m.header.stamp = rospy.Time.now()
        m.header.frame_id = 'map'
        m.child_frame_id = f'{cam}_color_optical_frame'
        m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = T[:3, 3]
        q = Rotation.from_matrix(T[:3, :3]).as_quat()
        (m.transform.rotation.x, m.transform.rotation.y, m.transform.rotation.z, m.transform.rotation.w) = q
        msgs.append(m)
    br.sendTransform(msgs)
    return br


def stop_process_group(proc: subprocess.Popen, wait: float = 20.0) -> None:
    """SIGINT to a process group we started (roslaunch, roscore), SIGKILL if it does not end within `wait` s."""
    try:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(wait)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@contextlib.contextmanager
def running_pipeline(name: str, port: int, tmp: str, setup: DetectorSetup, cams: Sequence[str],
                     player: CameraPlayer, probe: Probe, args):
    """Launch the pipeline for `cams`, play their frames and wait for the first tracks; yields whether they came
    within args.startup_timeout (then waits args.warmup more). Stops the cameras and the launch on exit."""
    launch = os.path.join(tmp, f'{name}.launch')
    write_launch(launch, os.path.join(tmp, f'{name}_gate.yaml'), cams, setup, args.threads, args.batch_timeout)
    log = open(os.path.join(tmp, f'{name}.log'), 'w')
    proc = subprocess.Popen(['roslaunch', '-p', str(port), '--wait', launch], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        player.cameras = list(cams)
        probe.first_tracks.clear()
        deadline = time.monotonic() + args.startup_timeout
        up = False
        while proc.poll() is None and time.monotonic() < deadline:
            if probe.first_tracks.wait(0.5):
                up = True
                break
        if up:
            time.sleep(args.warmup)
        else:
            print(f'bench_pipeline: {name}: no tracks within {args.startup_timeout:.0f} s (log: {log.name})',
                  file=sys.stderr)
        yield up
    finally:
        player.cameras = []
        stop_process_group(proc)
        log.close()


def run_cell(port: int, tmp: str, setup_key: str, setup: DetectorSetup, cams: Sequence[str], player: CameraPlayer,
             probe: Probe, args) -> Optional[dict]:
    with running_pipeline(f'{setup_key}_{len(cams)}', port, tmp, setup, cams, player, probe, args) as up:
        if not up:
            return None
        pids = node_pids(NODES)
        time.sleep(1.2)   # a fresh /diagnostics of every node
        d0 = probe.snapshot()
        t0 = time.monotonic()
        c0 = {n: proc_cpu_seconds(p) for n, p in pids.items()}
        probe.start()
        time.sleep(args.duration)
        arrivals = probe.stop()
        window = time.monotonic() - t0
        c1 = {n: proc_cpu_seconds(p) for n, p in pids.items()}
        time.sleep(1.2)
        d1 = probe.snapshot()
        resources = {}
        for n, p in pids.items():
            rss, hwm = proc_memory_mb(p)
            resources[n] = {'pid': p, 'cpu_percent': 100.0 * (c1[n] - c0[n]) / window, 'rss_mb': rss,
                            'peak_mb': hwm}
        g0, g1 = d0.get('camera_gate', {}), d1.get('camera_gate', {})
        gate = {'frames': g1.get('frames_timed', 0) - g0.get('frames_timed', 0),
                'callback': g1.get('total_callback_ms', 0) - g0.get('total_callback_ms', 0),
                'callback_cpu': g1.get('total_callback_cpu_ms', 0) - g0.get('total_callback_cpu_ms', 0),
                'sent': g1.get('frames_sent', 0) - g0.get('frames_sent', 0),
                'send': g1.get('total_send_ms', 0) - g0.get('total_send_ms', 0),
                'send_cpu': g1.get('total_send_cpu_ms', 0) - g0.get('total_send_cpu_ms', 0),
                'stamp_to_forward': g1.get('total_stamp_to_forward_ms', 0) - g0.get('total_stamp_to_forward_ms', 0)}
        e0, e1 = d0.get(DETECTOR, {}), d1.get(DETECTOR, {})
        det = diag_deltas(e0, e1)
        return summarise(setup.name, len(cams), window, arrivals, gate, det,
                         e1.get('batches', 0) - e0.get('batches', 0),
                         e1.get('frames_published', 0) - e0.get('frames_published', 0), resources)
    # (after the launch has ended) a pause, so that the next cell's nodes start on a quiet machine
    time.sleep(1.0)


def soak(port: int, tmp: str, setup_key: str, setup: DetectorSetup, cams: Sequence[str], player: CameraPlayer,
         probe: Probe, args) -> Optional[List[dict]]:
    """Run one configuration for args.soak s; RSS of every node every args.soak_period s."""
    samples = []
    with running_pipeline(f'soak_{setup_key}_{len(cams)}', port, tmp, setup, cams, player, probe, args) as up:
        if not up:
            return None
        pids = node_pids(NODES)
        t0 = time.monotonic()
        while True:
            el = time.monotonic() - t0
            gone = [n for n, p in pids.items() if not os.path.exists(f'/proc/{p}')]
            if gone:
                print(f'bench_pipeline: soak: {", ".join(gone)} ended after {el:.0f} s', file=sys.stderr)
                break
            row = {'t_s': round(el, 1)}
            for n, p in pids.items():
                row[n] = proc_memory_mb(p)[0]
            diag = probe.snapshot().get('/tracker: tracker', {})
            row['tracks_created'] = diag.get('tracks_created', float('nan'))
            samples.append(row)
            print('bench_pipeline: soak ' + ', '.join(f'{k} {v:.1f}' for k, v in row.items()), file=sys.stderr)
            if el >= args.soak:
                break
            time.sleep(min(args.soak_period, max(0.0, args.soak - el)))
    return samples


def format_soak(samples: Sequence[dict]) -> str:
    keys = [k for k in samples[0] if k != 't_s']
    lines = ['| t (s) | ' + ' | '.join(f'{k} RSS MB' if k in NODES else k for k in keys) + ' |',
             '|---:|' + '---:|' * len(keys)]
    for r in samples:
        lines.append(f"| {r['t_s']:.0f} | " + ' | '.join(f'{r[k]:.1f}' for k in keys) + ' |')
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='bench_pipeline', description=__doc__.split('\n\n')[0])
    p.add_argument('--configs', nargs='+', default=['default', 'histogram'], choices=sorted(default_setups()),
                   help='detector configurations (default: %(default)s)')
    p.add_argument('--cameras', nargs='+', type=int, default=[1, 2, 3, 4], help='camera counts (1..4)')
    p.add_argument('--duration', type=float, default=20.0, help='measured seconds per cell (default %(default)s)')
    p.add_argument('--warmup', type=float, default=5.0, help='seconds after the first tracks before measuring')
    p.add_argument('--startup-timeout', type=float, default=90.0)
    p.add_argument('--rate', type=float, default=15.0, help='camera frame rate, Hz (default %(default)s)')
    p.add_argument('--frames', type=int, default=30, help='pre-rendered frames per camera, played in a loop')
    p.add_argument('--people', type=int, default=4)
    p.add_argument('--threads', type=int, default=0, help='detector ~num_threads (0 = all cores)')
    p.add_argument('--batch-timeout', type=float, default=0.05, help='detector ~batch_timeout (s)')
    p.add_argument('--output', default='', help='also write the tables (markdown) and .json here')
    p.add_argument('--soak', type=float, default=0.0,
                   help='instead of the table: run the first --configs entry with max(--cameras) cameras for '
                        'this many s and print the resident memory of every node every --soak-period s')
    p.add_argument('--soak-period', type=float, default=60.0)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if any(n < 1 or n > len(CAMERA_NAMES) for n in args.cameras):
        print(f'bench_pipeline: --cameras must be in 1..{len(CAMERA_NAMES)}', file=sys.stderr)
        return 2
    if shutil.which('roslaunch') is None or shutil.which('roscore') is None:
        print('bench_pipeline: roslaunch/roscore not found: source the workspace (devel/setup.bash)', file=sys.stderr)
        return 2
    port = free_port()
    os.environ['ROS_MASTER_URI'] = f'http://localhost:{port}'
    os.environ.setdefault('ROS_HOSTNAME', 'localhost')
    tmp = tempfile.mkdtemp(prefix='bench_pipeline_')
    core = subprocess.Popen(['roscore', '-p', str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    rows = []
    try:
        import rospy
        import rosgraph
        deadline = time.monotonic() + 30
        while not rosgraph.is_master_online():
            if time.monotonic() > deadline:
                print('bench_pipeline: roscore did not come up', file=sys.stderr)
                return 1
            time.sleep(0.2)
        rospy.init_node('bench_pipeline', disable_signals=True)
        cams_all = CAMERA_NAMES[:max(args.cameras)]
        t0 = time.monotonic()
        frames, poses = render_frames(cams_all, args.frames, args.people, 0, args.rate)
        print(f'bench_pipeline: rendered {args.frames} frames x {len(cams_all)} cameras in '
              f'{time.monotonic() - t0:.1f} s; logs in {tmp}', file=sys.stderr)
        _tf = publish_static_tf(poses)
        player = CameraPlayer(frames, args.rate)
        probe = Probe()
        setups = default_setups()
        for key in args.configs:
            problem = runtime_problem(setups[key])
            if problem:
                print(f'bench_pipeline: {key}: {problem}', file=sys.stderr)
                return 2
        if args.soak > 0:
            key = args.configs[0]
            samples = soak(port, tmp, key, setups[key], cams_all, player, probe, args)
            player.stop()
            if not samples:
                return 1
            text = (f'Soak: {setups[key].name}, {len(cams_all)} cameras at {args.rate:g} Hz, {args.soak:.0f} s '
                    f'(frames loop every {args.frames / args.rate:.1f} s, so people jump back and tracks are '
                    f'deleted and created all the time)\n\n' + format_soak(samples))
            print(text)
            if args.output:
                with open(args.output, 'w') as f:
                    f.write(text + '\n')
            return 0
        # Camera count outer, configuration inner: the configurations of one camera count run one after the
        # other, minutes apart at most, so a drift of the machine's speed does not favour one of them.
        for n in args.cameras:
            for key in args.configs:
                r = run_cell(port, tmp, key, setups[key], cams_all[:n], player, probe, args)
                if r is None:
                    continue
                rows.append(r)
                print(f"bench_pipeline: {setups[key].name}, {n} camera(s): {r['hz_per_camera']:.2f} Hz per camera, "
                      f"{r['images_per_s']:.1f} images/s, inference {r['batch_ms']['inference']:.1f} ms per batch "
                      f"of {r['mean_batch']:.2f}, CNN share {100 * r['cnn_share']:.1f} % (of the time {100 * r['cnn_time_share']:.1f} %), stamp->tracks "
                      f"{r['latency_tracks_ms']:.0f} ms; gate {r['gate_ms']:.2f} ms per frame "
                      f"({r['gate_cpu_ms']:.2f} ms of it on a core)", file=sys.stderr)
        player.stop()
    finally:
        stop_process_group(core)
    if not rows:
        print('bench_pipeline: no cell measured', file=sys.stderr)
        return 1
    import torch
    from map_tracking.detection.bench import cpu_model
    try:
        import onnxruntime
        ort = f', onnxruntime {onnxruntime.__version__}'
    except ImportError:
        ort = ''
    header = (f'bench_pipeline on {cpu_model()} ({os.cpu_count()} cores), torch {torch.__version__}{ort}, '
              f'{args.duration:.0f} s per cell after {args.warmup:.0f} s warm-up, cameras at {args.rate:g} Hz '
              f'(640x480 rgb8 + 16UC1), {args.people} simulated people, detector batch_timeout '
              f'{args.batch_timeout} s, num_threads {args.threads or "all"}; load average at the end '
              f'{os.getloadavg()[0]:.2f}')
    text = '\n\n'.join([header, '### Table 2: Hz per camera (images per second)',
                        format_table2(rows, args.cameras),
                        '### Time per detector batch (ms) by stage; CNN share of the compute; mean latency',
                        format_breakdown(rows),
                        '### CPU (% of one core) and peak resident memory (MB) per node',
                        format_resources(rows)])
    print(text)
    if args.output:
        import json
        with open(args.output, 'w') as f:
            f.write(text + '\n')
        with open(os.path.splitext(args.output)[0] + '.json', 'w') as f:
            json.dump(rows, f, indent=1, default=str)
        print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
