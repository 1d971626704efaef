"""Torso direction on synthetic keypoints."""
import numpy as np
import pytest

from map_tracking.detection.pose import (LEFT_SHOULDER, NOSE, RIGHT_SHOULDER, LEFT_EYE, RIGHT_EYE, LEFT_EAR,
                                         RIGHT_EAR, TorsoConfig, quaternion_from_matrix, rotate,
                                         rotation_x_to, torso_direction)

UP_OPTICAL = np.array([0.0, -1.0, 0.0])


def person(centre, facing, up=UP_OPTICAL, shoulder_half=0.2, face_ahead=0.1):
    """Keypoints (17, 3) of a person standing at `centre` facing the horizontal unit vector `facing`."""
    up = np.asarray(up, float)
    f = np.asarray(facing, float)
    left = np.cross(up, f)                          # person's left = up x forward
    pts = np.zeros((17, 3))
    neck = np.asarray(centre, float) + 0.5 * up
    pts[LEFT_SHOULDER] = neck + shoulder_half * left
    pts[RIGHT_SHOULDER] = neck - shoulder_half * left
    head = neck + 0.25 * up
    pts[NOSE] = head + face_ahead * f
    pts[LEFT_EYE] = head + 0.7 * face_ahead * f + 0.03 * left
    pts[RIGHT_EYE] = head + 0.7 * face_ahead * f - 0.03 * left
    pts[LEFT_EAR] = head + 0.07 * left
    pts[RIGHT_EAR] = head - 0.07 * left
    return pts


def heading(deg):
    """Horizontal direction in the optical frame (up = -y): 0 deg = +x (right), 90 deg = +z (away)."""
    a = np.deg2rad(deg)
    return np.array([np.cos(a), 0.0, np.sin(a)])


ALL = np.ones(17, bool)


@pytest.mark.parametrize('deg', [0, 30, 90, 135, 180, 225, 270, 315])
def test_face_in_3d_gives_the_facing_direction(deg):
    f = heading(deg)
    t = torso_direction(person([0.3, 0.0, 4.0], f), ALL)
    assert t.source == 'face_3d'
    np.testing.assert_allclose(t.direction, f, atol=1e-9)
    np.testing.assert_allclose(rotate(t.quaternion, [1, 0, 0]), f, atol=1e-9)
    # Pure rotation about up: up stays up.
    np.testing.assert_allclose(rotate(t.quaternion, UP_OPTICAL), UP_OPTICAL, atol=1e-9)


def test_wrong_left_right_labels_are_overridden_by_the_face():
    f = heading(200)
    pts = person([0, 0, 3.0], f)
    pts[[LEFT_SHOULDER, RIGHT_SHOULDER]] = pts[[RIGHT_SHOULDER, LEFT_SHOULDER]]
    t = torso_direction(pts, ALL)
    np.testing.assert_allclose(t.direction, f, atol=1e-9)


def test_direction_is_horizontal_with_tilted_shoulders():
    f = heading(60)
    pts = person([0, 0, 3.0], f)
    pts[LEFT_SHOULDER] += 0.08 * UP_OPTICAL          # shrugged left shoulder
    t = torso_direction(pts, ALL)
    assert abs(np.dot(t.direction, UP_OPTICAL)) < 1e-12
    s = pts[LEFT_SHOULDER] - pts[RIGHT_SHOULDER]
    assert abs(np.dot(t.direction, s)) < 1e-12
    assert np.dot(t.direction, f) > 0.99


def test_flat_face_seen_in_image_means_facing_the_camera():
    # Depth of the face equal to the shoulders (noisy depth): the 3D face offset is below face_offset_min.
    pts = person([0.2, 0.0, 3.0], heading(-90), face_ahead=0.0)     # facing the camera (-z)
    valid = ALL.copy()
    scores = np.full(17, 0.9)
    t = torso_direction(pts, valid, scores)
    assert t.source == 'face_visible'
    assert np.dot(t.direction, [0, 0, -1]) > 0.99
    # Same geometry, L/R labels swapped (so the anatomical sign is wrong): the visible face still decides.
    pts[[LEFT_SHOULDER, RIGHT_SHOULDER]] = pts[[RIGHT_SHOULDER, LEFT_SHOULDER]]
    assert np.dot(torso_direction(pts, valid, scores).direction, [0, 0, -1]) > 0.99


def test_no_face_keypoints_means_facing_away():
    pts = person([0.0, 0.0, 3.0], heading(90))     # facing away (+z)
    valid = ALL.copy()
    valid[[NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR]] = False
    scores = np.full(17, 0.9)
    scores[[NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR]] = 0.05
    # Swap the labels too: without a face only the "face hidden" rule can get it right.
    pts[[LEFT_SHOULDER, RIGHT_SHOULDER]] = pts[[RIGHT_SHOULDER, LEFT_SHOULDER]]
    t = torso_direction(pts, valid, scores)
    assert t.source == 'face_hidden'
    assert np.dot(t.direction, [0, 0, 1]) > 0.99


def test_profile_view_without_face_uses_shoulder_labels():
    # Person seen side-on and no face depth: the view rules are ambiguous, the anatomical sign stays.
    f = heading(0)                                   # facing +x, camera looks along +z
    pts = person([0.0, 0.0, 3.0], f)
    valid = ALL.copy()
    valid[[NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR]] = False
    t = torso_direction(pts, valid, np.full(17, 0.9))
    assert t.source == 'shoulders'
    np.testing.assert_allclose(t.direction, f, atol=1e-9)


def test_missing_or_degenerate_shoulders_give_none():
    pts = person([0, 0, 3.0], heading(-90))
    valid = ALL.copy()
    valid[LEFT_SHOULDER] = False
    assert torso_direction(pts, valid) is None
    pts2 = pts.copy()
    pts2[LEFT_SHOULDER] = pts2[RIGHT_SHOULDER] + 0.3 * UP_OPTICAL   # shoulder vector vertical
    assert torso_direction(pts2, ALL) is None
    assert torso_direction(pts, ALL, config=TorsoConfig(min_shoulder_width=0.5)) is None


def test_gravity_up_from_tf_is_used():
    # Camera pitched down 20 deg: up in the optical frame is -y rotated about x.
    a = np.deg2rad(20.0)
    up = np.array([0.0, -np.cos(a), -np.sin(a)])
    fwd = np.array([0.0, -np.sin(a), np.cos(a)])   # horizontal, away from the camera
    f = -fwd                                         # facing the camera
    pts = person([0.0, 0.5, 3.0], f, up=up)
    t = torso_direction(pts, ALL, up=up)
    np.testing.assert_allclose(t.direction, f, atol=1e-9)
    assert abs(np.dot(t.direction, up)) < 1e-12
    np.testing.assert_allclose(rotate(t.quaternion, [1, 0, 0]), f, atol=1e-9)
    # With the level-camera assumption the result is not horizontal in the true frame.
    t0 = torso_direction(pts, ALL)
    assert abs(np.dot(t0.direction, up)) > 0.1


def test_quaternion_conversion_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(50):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        up = rng.normal(size=3)
        R = rotation_x_to(d, up)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0)
        q = quaternion_from_matrix(R)
        assert np.linalg.norm(q) == pytest.approx(1.0) and q[3] >= 0
        for v in np.eye(3):
            np.testing.assert_allclose(rotate(q, v), R @ v, atol=1e-9)
        np.testing.assert_allclose(R @ [1, 0, 0], d, atol=1e-9)
    # Direction opposite x (180 deg).
    q = quaternion_from_matrix(rotation_x_to(np.array([-1.0, 0, 0]), UP_OPTICAL))
    np.testing.assert_allclose(rotate(q, [1, 0, 0]), [-1, 0, 0], atol=1e-9)
