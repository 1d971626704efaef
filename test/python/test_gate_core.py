"""The camera gate's ROS-free core: configuration, connection table, frame checks, counters."""
import pytest

from map_tracking.gate.core import (CameraTopics, ConfigError, GateCore, ImageFacts, frame_problem,
                                    gate_config_from_params)


def facts(encoding, width=4, height=3, step=None, data_size=None):
    bpp = {'rgb8': 3, 'bgr8': 3, '16UC1': 2, '32FC1': 4}.get(encoding, 1)
    step = width * bpp if step is None else step
    return ImageFacts(encoding, width, height, step, step * height if data_size is None else data_size)


# --- configuration ------------------------------------------------------------------------------
def test_camera_defaults_follow_the_realsense_driver():
    config = gate_config_from_params({'cameras': ['front'], 'detectors': ['d']})
    assert config.cameras['front'] == CameraTopics(
        'front/color/image_raw', 'front/aligned_depth_to_color/image_raw',
        'front/color/camera_info', 'front/aligned_depth_to_color/camera_info')


def test_partial_camera_map_keeps_the_other_defaults():
    config = gate_config_from_params({'cameras': {'cam': {'color': '/usb/image', 'depth_info': ''}},
                                      'detectors': ['d']})
    assert config.cameras['cam'].color == '/usb/image'
    assert config.cameras['cam'].depth == 'cam/aligned_depth_to_color/image_raw'
    assert config.cameras['cam'].depth_info == ''


def test_a_camera_without_depth_subscribes_colour_and_info_only():
    config = gate_config_from_params({'cameras': {'mono': {'color': 'mono/image', 'depth': '',
                                                           'color_info': 'mono/info'}}, 'detectors': ['d']})
    topics = config.cameras['mono']
    assert not topics.has_depth and topics.depth_info == ''     # the RealSense depth_info default is dropped
    assert gate_config_from_params({'cameras': ['x'], 'detectors': ['d']}).cameras['x'].has_depth
    with pytest.raises(ConfigError, match='depth_info .* without a depth topic'):
        gate_config_from_params({'cameras': {'m': {'depth': '', 'depth_info': 'm/depth_info'}}, 'detectors': ['d']})


def test_frames_of_a_camera_without_depth_check_the_colour_only():
    assert frame_problem(facts('rgb8'), None) is None
    assert 'unsupported colour encoding' in frame_problem(facts('mono8'), None)
    assert 'empty colour image' in frame_problem(facts('rgb8', width=0), None)


def test_a_frame_larger_than_max_image_pixels_is_dropped_with_the_reason():
    # Facts only: no 100-megapixel buffer is allocated (the check reads the header's sizes).
    huge = facts('rgb8', width=10000, height=10000)
    assert frame_problem(huge, None) == 'colour image 10000x10000 has more than ~max_image_pixels = 16777216 pixels'
    assert frame_problem(facts('rgb8', 4096, 4096), facts('16UC1', 4096, 4096)) is None   # the largest allowed
    assert 'depth image 640x480 has more than ~max_image_pixels = 300000' in frame_problem(
        facts('rgb8', 400, 300), facts('16UC1', 640, 480), 300000)
    assert gate_config_from_params({'cameras': ['a'], 'detectors': ['d']}).max_image_pixels == 4096 * 4096
    assert gate_config_from_params({'cameras': ['a'], 'detectors': ['d'],
                                    'max_image_pixels': 1000}).max_image_pixels == 1000


def test_full_config_is_read():
    config = gate_config_from_params({
        'cameras': ['a', 'b'], 'detectors': ['d1', 'd2'],
        'connections': [{'camera': 'a', 'detector': 'd2'}], 'sync': 'exact', 'slop': 0.05, 'queue_size': 3})
    assert config.detectors == ('d1', 'd2')
    assert config.connections == (('a', 'd2'),)
    assert (config.sync, config.slop, config.queue_size) == ('exact', 0.05, 3)


@pytest.mark.parametrize('params, key', [
    ({'detectors': ['d']}, '~cameras'),
    ({'cameras': {}, 'detectors': ['d']}, '~cameras'),
    ({'cameras': ['a/b'], 'detectors': ['d']}, '~cameras'),
    ({'cameras': {'a': {'colour': 'x'}}, 'detectors': ['d']}, '~cameras/a'),
    ({'cameras': {'a': {'color': ''}}, 'detectors': ['d']}, '~cameras/a/color'),
    ({'cameras': ['a']}, '~detectors'),
    ({'cameras': ['a'], 'detectors': ['d', 'd']}, '~detectors'),
    ({'cameras': ['a'], 'detectors': ['d'], 'connections': [['a', 'd']]}, '~connections'),
    ({'cameras': ['a'], 'detectors': ['d'], 'sync': 'fuzzy'}, '~sync'),
    ({'cameras': ['a'], 'detectors': ['d'], 'slop': 0}, '~slop'),
    ({'cameras': ['a'], 'detectors': ['d'], 'queue_size': 0}, '~queue_size'),
    ({'cameras': ['a'], 'detectors': ['d'], 'max_image_pixels': 0}, '~max_image_pixels'),
    ({'cameras': ['a'], 'detectors': ['d'], 'max_image_pixels': 1.5}, '~max_image_pixels'),
])
def test_bad_parameters_name_the_key(params, key):
    with pytest.raises(ConfigError) as error:
        gate_config_from_params(params)
    assert str(error.value).startswith(key)


# --- connection table ---------------------------------------------------------------------------
@pytest.fixture
def core():
    return GateCore(['front', 'back'], ['bbox', 'pose'])


def test_first_detector_subscribes_later_ones_do_not(core):
    first = core.add('front', 'bbox')
    assert first.success and first.subscribe
    second = core.add('front', 'pose')
    assert second.success and not second.subscribe
    assert core.detectors_of('front') == ('bbox', 'pose')
    assert core.detectors_of('back') == ()


def test_last_removal_unsubscribes(core):
    core.add('front', 'bbox')
    core.add('front', 'pose')
    assert not core.remove('front', 'bbox').unsubscribe
    last = core.remove('front', 'pose')
    assert last.success and last.unsubscribe
    assert core.detectors_of('front') == ()
    assert core.add('front', 'bbox').subscribe, 're-adding after the last removal subscribes again'


@pytest.mark.parametrize('call, camera, detector, reason', [
    ('add', 'side', 'bbox', "unknown camera 'side'"),
    ('add', 'front', 'segmenter', "unknown detector 'segmenter'"),
    ('remove', 'side', 'bbox', "unknown camera 'side'"),
    ('remove', 'front', 'segmenter', "unknown detector 'segmenter'"),
    ('remove', 'front', 'bbox', 'not open'),
])
def test_bad_requests_say_why_and_change_nothing(core, call, camera, detector, reason):
    core.add('back', 'pose')
    before = core.connections()
    decision = getattr(core, call)(camera, detector)
    assert not decision.success
    assert reason in decision.message
    assert not decision.subscribe and not decision.unsubscribe
    assert core.connections() == before


def test_duplicate_add_is_refused(core):
    core.add('front', 'bbox')
    decision = core.add('front', 'bbox')
    assert not decision.success and 'already open' in decision.message
    assert core.detectors_of('front') == ('bbox',)


def test_counters_are_per_connection_and_reset_on_reopen(core):
    core.add('front', 'bbox')
    core.add('front', 'pose')
    core.add('back', 'bbox')
    for _ in range(3):
        core.count_forwarded('front', 'bbox')
    core.count_forwarded('front', 'pose')
    core.count_dropped('front', 'empty colour image')
    listed = {(c.camera, c.detector): c.counters for c in core.connections()}
    assert [key for key in listed] == [('back', 'bbox'), ('front', 'bbox'), ('front', 'pose')]
    assert (listed['front', 'bbox'].forwarded, listed['front', 'bbox'].dropped) == (3, 1)
    assert (listed['front', 'pose'].forwarded, listed['front', 'pose'].dropped) == (1, 1)
    assert listed['front', 'pose'].last_drop_reason == 'empty colour image'
    assert (listed['back', 'bbox'].forwarded, listed['back', 'bbox'].dropped) == (0, 0)
    core.remove('front', 'bbox')
    core.add('front', 'bbox')
    reopened = {(c.camera, c.detector): c.counters for c in core.connections()}['front', 'bbox']
    assert (reopened.forwarded, reopened.dropped) == (0, 0)


def test_connections_returns_a_snapshot(core):
    core.add('front', 'bbox')
    snapshot = core.connections()
    core.count_forwarded('front', 'bbox')
    assert snapshot[0].counters.forwarded == 0


def test_counting_on_closed_connections_is_harmless(core):
    core.count_forwarded('front', 'bbox')
    core.count_dropped('back', 'x')
    core.count_dropped('no_such_camera', 'x')
    assert core.connections() == []


def test_a_drop_can_be_counted_on_one_connection_only(core):
    core.add('front', 'bbox')
    core.add('front', 'pose')
    core.count_dropped('front', 'superseded', 'pose')
    core.count_dropped('front', 'bad frame')
    counters = {s.detector: s.counters for s in core.connections()}
    assert (counters['bbox'].dropped, counters['bbox'].last_drop_reason) == (1, 'bad frame')
    assert (counters['pose'].dropped, counters['pose'].last_drop_reason) == (2, 'bad frame')
    core.count_dropped('front', 'superseded', 'pose')
    counters = {s.detector: s.counters for s in core.connections()}
    assert counters['bbox'].dropped == 1 and counters['pose'].last_drop_reason == 'superseded'


# --- frame checks -------------------------------------------------------------------------------
@pytest.mark.parametrize('color, depth', [
    (facts('rgb8'), facts('16UC1')),
    (facts('bgr8'), facts('32FC1')),
    (facts('rgb8', step=16), facts('16UC1', step=10)),   # padded rows are fine
])
def test_good_frames_pass(color, depth):
    assert frame_problem(color, depth) is None


@pytest.mark.parametrize('color, depth, reason', [
    (facts('mono8'), facts('16UC1'), "unsupported colour encoding 'mono8'"),
    (facts('rgb8'), facts('mono16'), "unsupported depth encoding 'mono16'"),
    (facts('rgb8'), facts('8UC3'), "unsupported depth encoding '8UC3'"),
    (facts('rgb8', width=0, height=0, data_size=0), facts('16UC1'), 'empty colour image'),
    (facts('rgb8'), facts('16UC1', data_size=0), 'empty depth image'),
    (facts('rgb8'), facts('16UC1', width=8, height=6), 'colour 4x3 and depth 8x6 differ in size'),
    (facts('rgb8', data_size=20), facts('16UC1'), 'colour image data too short'),
    (facts('rgb8'), facts('32FC1', step=8), 'depth image data too short'),
])
def test_bad_frames_are_named(color, depth, reason):
    problem = frame_problem(color, depth)
    assert problem is not None and reason in problem
