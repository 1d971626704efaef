"""Torso direction of a person from lifted COCO keypoints (ROS-free).

The torso direction is the **horizontal** unit vector orthogonal to the shoulder-to-shoulder vector, on the side
the face keypoints show:

1. s = left_shoulder - right_shoulder (3D, both must be valid), made horizontal by removing its component along
   ``up``; the two candidates are +-n with n = s_h x up normalised. (For a person facing +x with up +z, the left
   shoulder is at +y and s_h x up = +x: n is the anatomical forward direction when the L/R labels are right.)
2. The sign comes from the face:
   a. 3D: the valid lifted face keypoints (nose, eyes, ears) lie in front of the shoulder line; if their mean
      offset from the shoulder midpoint along n exceeds ``face_offset_min`` (m), its sign decides ('face_3d');
   b. else, if face keypoints are seen in the image (score >= threshold) the face is turned towards the camera:
      the direction pointing to the camera centre (the origin of the optical frame) is taken ('face_visible');
   c. else no face keypoint is seen: the person faces away from the camera ('face_hidden').
   (b and c only decide when n has a clear component along the viewing ray; otherwise the anatomical sign of
   step 1 is kept ('shoulders').)

"Horizontal" needs an up vector in the frame of the keypoints. In a camera optical frame (x right, y down, z
forward) up is -y when the camera is level; the adapter passes the true up direction (gravity from tf, e.g. the
z axis of a map/base frame expressed in the optical frame) when it knows it, otherwise -y is used.

The orientation is returned as a quaternion (x, y, z, w) of the rotation that takes the frame's x axis onto the
torso direction and keeps the frame's up direction as close to ``up`` as possible (for the level optical frame
and up = -y this is a pure rotation about the up axis).
"""
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

# COCO keypoint indices (labels.COCO_KEYPOINTS order).
NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR, LEFT_SHOULDER, RIGHT_SHOULDER = range(7)
FACE = (NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR)

OPTICAL_UP = np.array([0.0, -1.0, 0.0])


@dataclass
class TorsoConfig:
    keypoint_score_threshold: float = 0.3   # a keypoint is "seen" at or above this score
    min_shoulder_width: float = 0.05        # m, shorter horizontal shoulder vectors give no direction
    face_offset_min: float = 0.03           # m, face-in-front-of-shoulders offset that decides the sign
    view_component_min: float = 0.3         # |n . view ray| needed for the visible/hidden face rules


@dataclass
class TorsoDirection:
    direction: np.ndarray      # (3,) unit, horizontal, in the keypoints' frame
    quaternion: np.ndarray     # (4,) x, y, z, w
    source: str                # 'face_3d' | 'face_visible' | 'face_hidden' | 'shoulders'


def _unit(v: np.ndarray) -> Optional[np.ndarray]:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else None


def torso_direction(points: np.ndarray, valid: np.ndarray, scores: Optional[Sequence[float]] = None,
                    up: Optional[np.ndarray] = None,
                    config: TorsoConfig = TorsoConfig()) -> Optional[TorsoDirection]:
    """points: (17, 3) lifted COCO keypoints; valid: (17,) bool (lifted from valid depth); scores: (17,) image
    scores (None: treat valid ones as seen); up: unit up vector in the same frame (None: optical -y).
    Returns None when the shoulders do not give a direction."""
    points = np.asarray(points, dtype=np.float64)
    valid = np.asarray(valid, bool)
    if points.shape[0] <= RIGHT_SHOULDER or not (valid[LEFT_SHOULDER] and valid[RIGHT_SHOULDER]):
        return None
    up = OPTICAL_UP if up is None else _unit(np.asarray(up, dtype=np.float64))
    if up is None:
        return None
    s = points[LEFT_SHOULDER] - points[RIGHT_SHOULDER]
    s_h = s - np.dot(s, up) * up
    if np.linalg.norm(s_h) < config.min_shoulder_width:
        return None
    n = _unit(np.cross(s_h, up))
    mid = 0.5 * (points[LEFT_SHOULDER] + points[RIGHT_SHOULDER])

    sign, source = 1.0, 'shoulders'
    face_valid = [k for k in FACE if valid[k]]
    offset = float(np.dot(points[face_valid].mean(axis=0) - mid, n)) if face_valid else 0.0
    if abs(offset) >= config.face_offset_min:
        sign, source = np.sign(offset), 'face_3d'
    else:
        seen = ([k for k in FACE if scores[k] >= config.keypoint_score_threshold] if scores is not None
                else face_valid)
        to_camera = _unit(-(mid - np.dot(mid, up) * up))   # horizontal direction to the camera centre
        along = float(np.dot(n, to_camera)) if to_camera is not None else 0.0
        if abs(along) >= config.view_component_min:
            if seen:
                sign, source = np.sign(along), 'face_visible'
            else:
                sign, source = -np.sign(along), 'face_hidden'
    direction = sign * n
    return TorsoDirection(direction, quaternion_x_to(direction, up), source)


def rotation_x_to(direction: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Rotation matrix R with R @ e_x = direction that maps the frame's up (up made orthogonal to e_x) onto up
    (made orthogonal to direction)."""
    d = _unit(np.asarray(direction, dtype=np.float64))
    u = np.asarray(up, dtype=np.float64)
    ex = np.array([1.0, 0.0, 0.0])
    a3 = _unit(u - np.dot(u, ex) * ex)
    b3 = _unit(u - np.dot(u, d) * d)
    if a3 is None or b3 is None:   # up along x or along the direction: shortest-arc rotation instead
        return _shortest_arc(ex, d)
    A = np.column_stack([ex, np.cross(a3, ex), a3])
    B = np.column_stack([d, np.cross(b3, d), b3])
    return B @ A.T


def _shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = _unit(np.cross(a, [0.0, 0.0, 1.0])) if abs(a[2]) < 0.9 else _unit(np.cross(a, [0.0, 1.0, 0.0]))
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of a proper rotation matrix, w >= 0."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quaternion_x_to(direction: np.ndarray, up: np.ndarray) -> np.ndarray:
    return quaternion_from_matrix(rotation_x_to(direction, up))


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector v by quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=np.float64)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)
