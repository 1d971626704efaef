"""The SIMULATED detector core (map_tracking.sim.sim_detector): misses, noise, false positives, seeding."""
import numpy as np
import pytest

from map_tracking.sim.sim_detector import (ConfigError, GroundTruthRecord, SimDetector, SimDetectorConfig,
                                           as_record, config_from_params)


def person(z, visible=1.0, x=0.0, gid=1):
    f = 615.0
    half_w, half_h = 0.25 * f / z, 0.9 * f / z
    u, v = 320 + f * x / z, 240.0
    return GroundTruthRecord(gid, 'person', visible, np.array([u - half_w, v - half_h, u + half_w, v + half_h]),
                             np.array([x, 0.0, z]))


def rate(config, record, n=4000):
    det = SimDetector(config)
    return np.mean([any(d.gt_id == record.id for d in det.detect([record])) for _ in range(n)])


def test_miss_rate_rises_as_visibility_falls_and_nothing_below_the_minimum():
    c = SimDetectorConfig(seed=1, false_positive_rate=0.0)
    full, half, low, hidden = (rate(c, person(3.0, v)) for v in (1.0, 0.35, 0.18, 0.1))
    assert full == pytest.approx(c.detect_prob, abs=0.02)
    assert full > half > low > 0.0
    assert hidden == 0.0          # below min_visible_fraction (0.15)
    # the configured ramp, not just any monotone curve
    det = SimDetector(c)
    assert half == pytest.approx(det.detection_probability(0.35), abs=0.03)


def test_position_noise_grows_with_distance_like_the_lift():
    c = SimDetectorConfig(seed=2, false_positive_rate=0.0, detect_prob=1.0)
    spreads = {}
    for z in (1.0, 3.0, 6.0):
        det = SimDetector(c)
        p = np.array([d.position for _ in range(3000) for d in det.detect([person(z, x=0.5)])])
        err = p - [0.5, 0.0, z]
        spreads[z] = err.std(axis=0)
        assert np.abs(err.mean(axis=0)).max() < 0.05                     # unbiased
        # the reported covariance is the noise actually applied
        cov = det.detect([person(z, x=0.5)])[0].covariance
        np.testing.assert_allclose(np.sqrt(np.diag(cov)), spreads[z], rtol=0.12)
    assert spreads[1.0][2] < spreads[3.0][2] < spreads[6.0][2]            # depth
    assert spreads[1.0][0] < spreads[3.0][0] < spreads[6.0][0]            # lateral
    # sigma_z = a + b z^2
    assert spreads[6.0][2] == pytest.approx(c.noise_a + c.noise_b * 36, rel=0.1)


def test_nothing_beyond_max_range_or_behind_the_camera():
    det = SimDetector(SimDetectorConfig(false_positive_rate=0.0, detect_prob=1.0))
    assert det.detect([person(9.0)]) == []
    assert det.detect([person(0.1)]) == []


def test_false_positive_rate_per_frame():
    c = SimDetectorConfig(seed=3, false_positive_rate=0.4, embedding_dim=16)
    det = SimDetector(c)
    frames = [det.detect([]) for _ in range(5000)]
    counts = np.array([len(f) for f in frames])
    assert counts.mean() == pytest.approx(0.4, abs=0.04)
    fps = [d for f in frames for d in f]
    assert all(d.gt_id is None and d.simulated for d in fps)
    z = np.array([d.position[2] for d in fps])
    assert z.min() >= c.fp_min_depth and z.max() <= c.max_range
    # inside the image, person-shaped (taller than wide)
    boxes = np.array([d.box for d in fps])
    assert (boxes[:, 0] >= 0).all() and (boxes[:, 2] <= c.width).all()
    assert np.median((boxes[:, 3] - boxes[:, 1]) / (boxes[:, 2] - boxes[:, 0])) > 1.5
    assert SimDetector(SimDetectorConfig(false_positive_rate=0.0)).detect([]) == []


def test_seeded_determinism():
    records = [person(2.0, 0.5, gid=1), person(4.0, 0.9, x=1.0, gid=2)]
    c = SimDetectorConfig(seed=7, false_positive_rate=0.3, embedding_dim=8)
    a, b = SimDetector(c), SimDetector(c)
    other = SimDetector(SimDetectorConfig(seed=8, false_positive_rate=0.3, embedding_dim=8))
    run = [[(d.gt_id, d.position.tolist(), d.box.tolist()) for d in a.detect(records)] for _ in range(50)]
    same = [[(d.gt_id, d.position.tolist(), d.box.tolist()) for d in b.detect(records)] for _ in range(50)]
    diff = [[(d.gt_id, d.position.tolist(), d.box.tolist()) for d in other.detect(records)] for _ in range(50)]
    assert run == same
    assert run != diff


def test_embeddings_identify_people_and_can_be_switched_off():
    det = SimDetector(SimDetectorConfig(seed=4, embedding_dim=64, false_positive_rate=0.0, detect_prob=1.0))
    e1 = [det.detect([person(3.0, gid=1)])[0].embedding for _ in range(20)]
    e2 = [det.detect([person(3.0, gid=2)])[0].embedding for _ in range(20)]
    for e in e1 + e2:
        assert e.shape == (64,) and np.linalg.norm(e) == pytest.approx(1.0, abs=1e-5)
    same = np.mean([a @ b for a in e1 for b in e1 if a is not b])
    cross = np.mean([a @ b for a in e1 for b in e2])
    assert same > 0.85 and abs(cross) < 0.3
    plain = SimDetector(SimDetectorConfig(false_positive_rate=0.0, detect_prob=1.0))
    assert plain.detect([person(3.0)])[0].embedding is None


def test_records_from_messages_and_dicts():
    class P:
        x, y, z = 0.1, 0.2, 3.0

    class Msg:
        id, label, visible_fraction, x1, y1, x2, y2, position = 5, 'person', 0.7, 1, 2, 30, 90, P()
    r = as_record(Msg())
    assert r.id == 5 and r.box.tolist() == [1, 2, 30, 90] and r.position.tolist() == [0.1, 0.2, 3.0]
    d = as_record({'id': 2, 'label': 'person', 'visible_fraction': 1.0, 'box': [0, 0, 5, 5],
                   'position': [0, 0, 2]})
    assert d.id == 2
    # other labels are not detected
    det = SimDetector(SimDetectorConfig(false_positive_rate=0.0, detect_prob=1.0))
    chair = GroundTruthRecord(3, 'chair', 1.0, np.array([0, 0, 10, 10.0]), np.array([0, 0, 2.0]))
    assert det.detect([chair]) == []


def test_bad_configuration_names_the_key():
    with pytest.raises(ConfigError, match='detect_prob'):
        SimDetector(SimDetectorConfig(detect_prob=1.5))
    with pytest.raises(ConfigError, match='embedding_dim'):
        config_from_params({'embedding_dim': 2.5})
    with pytest.raises(ConfigError, match='min_visible_fraction'):
        config_from_params({'min_visible_fraction': 'high'})
    assert config_from_params({'seed': 3, 'max_range': 6}).max_range == 6.0


def test_debug_image_draws_each_box_in_its_colour():
    import numpy as np
    from map_tracking.sim.sim_detector import SimDetection, annotate
    color = np.zeros((60, 80, 3), np.uint8)
    person = SimDetection('person', 0, 0.9, np.array([10.0, 10.0, 30.0, 50.0]), np.array([0.0, 0.0, 3.0]),
                          np.eye(3), None, gt_id=1)
    ghost = SimDetection('person', 0, 0.4, np.array([50.0, 20.0, 70.0, 40.0]), np.array([0.0, 0.0, 5.0]),
                         np.eye(3), None, gt_id=None)
    out = annotate(color, [person, ghost])
    assert out.shape == color.shape and not color.any(), 'the input frame must stay untouched'
    assert tuple(out[30, 10]) == (0, 200, 0), 'a detection of a person is boxed in green'
    assert tuple(out[30, 70]) == (220, 0, 0), 'a false positive is boxed in red'
    assert not out[30, 40].any(), 'nothing drawn between the boxes'
