"""bench_pipeline: its measurement helpers, and one short real run (1 camera, a few seconds) when ROS is there."""
import os
import shutil
import struct
import subprocess
import sys

import numpy as np
import pytest

from map_tracking.runtime import bench_pipeline as bp


def _detections_bytes(stamp_s: int, stamp_ns: int, frame_id: str, camera: str) -> bytes:
    fid, cam = frame_id.encode(), camera.encode()
    return (struct.pack('<III', 7, stamp_s, stamp_ns) + struct.pack('<I', len(fid)) + fid
            + struct.pack('<I', len(cam)) + cam + struct.pack('<I', 0))


def test_header_stamp_and_camera_are_read_from_the_serialised_message():
    raw = _detections_bytes(12, 500_000_000, 'front_color_optical_frame', 'front')
    assert bp.header_stamp(raw) == pytest.approx(12.5)
    assert bp.Probe._camera(raw) == 'front'
    with pytest.raises(ValueError):
        bp.header_stamp(b'\x00' * 8)


def test_proc_readers_on_this_process():
    cpu = bp.proc_cpu_seconds(os.getpid())
    sum(i * i for i in range(200000))
    assert bp.proc_cpu_seconds(os.getpid()) >= cpu > 0
    rss, hwm = bp.proc_memory_mb(os.getpid())
    assert 0 < rss <= hwm


def test_summarise_splits_the_batch_time_and_counts_images():
    arrivals = {'detector': {}, 'transformer': {}, 'tracks': {}}
    for k in range(10):                       # 2 cameras, 10 frames each over a 2 s window
        st = 100.0 + k * 0.2
        for cam in ('front', 'back'):
            arrivals['detector'][(cam, st)] = st + 0.150
            arrivals['transformer'][(cam, st)] = st + 0.151
        arrivals['tracks'][('', st)] = st + 0.153
    det = {'decode': 10.0, 'preprocess': 50.0, 'inference': 900.0, 'postprocess': 20.0, 'lift': 5.0,
           'crops': 5.0, 'embed': 5.0, 'publish': 5.0}     # ms over 10 batches
    gate = {'frames': 20, 'callback': 10.0, 'callback_cpu': 4.0, 'sent': 20, 'send': 30.0, 'send_cpu': 6.0,
            'stamp_to_forward': 60.0}
    r = bp.summarise('cfg', 2, 2.0, arrivals, gate, det, 10, 20, {})
    assert r['images'] == 20 and r['hz_per_camera'] == pytest.approx(5.0) and r['images_per_s'] == 10.0
    assert r['mean_batch'] == 2.0 and r['batch_ms']['inference'] == pytest.approx(90.0)
    assert r['batch_ms']['gate'] == pytest.approx(4.0)        # (0.5 callback + 1.5 send) ms per frame x 2 frames
    assert r['batch_ms']['transformer'] == pytest.approx(2.0, abs=1e-6)   # 1 ms per message x 2
    assert r['batch_ms']['tracker'] == pytest.approx(2.0, abs=1e-6)
    total = 1 + 5 + 90 + 2 + 0.5 * 4 + 4 + 2 + 2
    assert r['cnn_share'] == pytest.approx(90.0 / total)
    assert r['gate_ms'] == pytest.approx(2.0) and r['gate_cpu_ms'] == pytest.approx(0.5)
    assert r['cnn_time_share'] == pytest.approx(10 / 2.0 * 0.090)   # 5 batches/s x 90 ms
    assert r['latency_tracks_ms'] == pytest.approx(153.0)
    table = bp.format_table2([r], [1, 2])
    assert '| cfg | - | 5.00 (10.0) |' in table
    assert 'cfg' in bp.format_breakdown([r]) and 'cfg' in bp.format_resources([r])


def test_diag_deltas():
    assert bp.diag_deltas({'total_a_ms': 1.0, 'x': 3}, {'total_a_ms': 4.0, 'x': 5, 'total_b_ms': 1}) == {'a': 3.0}


def test_short_real_run_prints_table_2(tmp_path):
    """The whole benchmark, 1 camera for 3 s: real master, real nodes, shipped weights."""
    if shutil.which('roscore') is None or shutil.which('roslaunch') is None:
        pytest.skip('roscore/roslaunch not on PATH: source the workspace (devel/setup.bash) to run this test')
    try:
        import rospkg
        rospkg.RosPack().get_path('map_tracking')
    except Exception as e:
        pytest.skip(f'map_tracking is not on ROS_PACKAGE_PATH ({e}): source the workspace to run this test')
    out = tmp_path / 'bench.md'
    env = dict(os.environ, ROS_HOME=str(tmp_path / 'ros_home'), ROS_HOSTNAME='localhost')
    proc = subprocess.run([sys.executable, '-m', 'map_tracking.runtime.bench_pipeline', '--configs', 'default',
                           '--cameras', '1', '--duration', '3', '--warmup', '1', '--frames', '6',
                           '--output', str(out)], env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    text = out.read_text()
    assert 'Table 2' in text and 'mobilenetv2 384' in text
    import json
    rows = json.loads((tmp_path / 'bench.json').read_text())
    assert rows[0]['images'] > 0 and np.isfinite(rows[0]['latency_tracks_ms'])
    assert rows[0]['nodes']['bbox_detector']['peak_mb'] > 0
