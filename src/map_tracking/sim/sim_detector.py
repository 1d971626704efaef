"""SIMULATED detector core: detections made from the simulator's ground truth, not from images.

A stand-in for the CenterNet detector until trained weights exist (issue 5). It is labelled as
simulated everywhere (node name ``sim_detector``, its start-up log line, ``SimDetection.simulated``)
and must not be used for anything but the demo, the trials and tests.

    det = SimDetector(SimDetectorConfig(seed=1))
    for frame in frames:                          # objects: GroundTruthObject-like records
        out = det.detect(frame.objects, K=frame.K, image_size=(640, 480))

Input: per camera frame, every ground-truth object in view (``id``, ``label``, ``visible_fraction``,
box ``x1 y1 x2 y2`` or ``box``, ``position`` in the camera optical frame: x right, y down, z forward).
Accepted forms: :class:`GroundTruthRecord`, a map_tracking/GroundTruthObject message, or any object /
dict with those fields (see :func:`as_record`).

Model (all draws from one seeded ``numpy.random.Generator``: the same seed and the same calls give the
same detections):

* Misses: nothing below ``min_visible_fraction``; above it the detection probability rises linearly
  from ``detect_prob_at_min`` to ``detect_prob`` at ``full_visible_fraction`` and stays there. Objects
  beyond ``max_range`` (m, optical z) or behind the camera are never detected.
* Position noise like the real lift (detection/lift.py): the box centre has ``pixel_sigma`` px of
  noise, the depth ``sigma_z = noise_a + noise_b * z^2``; both go through the back-projection Jacobian,
  so lateral noise grows with z and depth noise with z^2. The reported covariance is the same model.
* Box noise: each edge moves by ``box_sigma`` times the box width / height (Gaussian).
* False positives: Poisson with mean ``false_positive_rate`` per frame, at a random bearing inside the
  image, a depth uniform in [``fp_min_depth``, ``max_range``] and about a person's centre height, with a
  person-sized box; their score is lower than the true ones'.
* Embeddings (``embedding_dim`` > 0): a fixed random unit vector per ground-truth id (drawn from
  ``(seed, id)``, so independent of the order people appear) plus ``embedding_noise`` Gaussian noise,
  re-normalised -- it mimics a re-id network; false positives get random unit vectors. 0: none.
"""
from dataclasses import dataclass, field
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np

from ..params import Param, ParamTable

PERSON_HEIGHT = 1.75   # m, for the box of a false positive


class ConfigError(ValueError):
    """A configuration value the simulated detector cannot use (key, value, what is allowed)."""


@dataclass
class SimDetectorConfig:
    seed: int = 0
    label: str = 'person'               # only ground truth with this label is detected ('' = every label)
    class_id: int = 0                   # COCO person
    min_visible_fraction: float = 0.15  # nothing is detected below this visible fraction
    full_visible_fraction: float = 0.6  # from here on the detection probability is detect_prob
    detect_prob: float = 0.95           # detection probability of a well visible object
    detect_prob_at_min: float = 0.3     # ... of an object at min_visible_fraction
    max_range: float = 8.0              # m (optical z): nothing is detected beyond
    min_depth: float = 0.3              # m: nothing closer (RealSense minimum range)
    noise_a: float = 0.03               # m: sigma_z = noise_a + noise_b * z^2 (box-median depth of a body)
    noise_b: float = 0.008              # 1/m
    pixel_sigma: float = 4.0            # px, noise of the box centre
    box_sigma: float = 0.04             # fraction of the box size, noise of each box edge
    false_positive_rate: float = 0.05   # mean false positives per frame (Poisson)
    fp_min_depth: float = 1.0           # m
    camera_height: float = 0.82         # m above the floor: false positives at a person's centre height
    embedding_dim: int = 0              # 0: no embeddings
    embedding_noise: float = 0.3        # norm of the per-detection noise relative to the unit base vector
    # Intrinsics used when detect() is not given K / image_size (RealSense D435 colour, 640x480).
    fx: float = 615.0
    fy: float = 615.0
    cx: float = 320.0
    cy: float = 240.0
    width: int = 640
    height: int = 480

    def validate(self) -> None:
        """Each key against its declared range (SIM_DETECTOR_PARAMS), then the ranges that involve two keys."""
        for key in vars(self):
            SIM_DETECTOR_PARAMS[key].validate(getattr(self, key), ConfigError)
        checks = [
            ('full_visible_fraction', self.min_visible_fraction <= self.full_visible_fraction,
             'in [min_visible_fraction, 1]'),
            ('detect_prob_at_min', self.detect_prob_at_min <= self.detect_prob, 'in [0, detect_prob]'),
            ('max_range', self.max_range > self.min_depth, '> min_depth'),
            ('noise_a + noise_b', self.noise_a + self.noise_b > 0.0, '> 0 (the covariance must not be singular)'),
            ('fp_min_depth', self.min_depth <= self.fp_min_depth < self.max_range, 'in [min_depth, max_range)'),
        ]
        for key, ok, allowed in checks:
            if not ok:
                raise ConfigError(f'~{key}: got {getattr(self, key, "?")!r}, allowed: {allowed}')


@dataclass
class GroundTruthRecord:
    id: int
    label: str
    visible_fraction: float
    box: np.ndarray        # (4,) x1 y1 x2 y2, pixels
    position: np.ndarray   # (3,) m, camera optical frame


@dataclass
class SimDetection:
    label: str
    class_id: int
    score: float
    box: np.ndarray                  # (4,) x1 y1 x2 y2, pixels
    position: np.ndarray             # (3,) m, camera optical frame
    covariance: np.ndarray           # (3, 3) m^2
    embedding: Optional[np.ndarray]  # (D,) unit norm, or None
    gt_id: Optional[int]             # the ground-truth object, None for a false positive
    simulated: bool = field(default=True)


def _xyz(p) -> np.ndarray:
    if hasattr(p, 'x'):
        return np.array([p.x, p.y, p.z], dtype=np.float64)
    return np.asarray(p, dtype=np.float64).reshape(3)


def as_record(obj) -> GroundTruthRecord:
    """A GroundTruthRecord from a GroundTruthObject message, a dict, or any object with the fields."""
    if isinstance(obj, GroundTruthRecord):
        return obj
    get = obj.get if isinstance(obj, dict) else (lambda k, d=None: getattr(obj, k, d))
    box = get('box')
    if box is None:
        box = [get('x1'), get('y1'), get('x2'), get('y2')]
    return GroundTruthRecord(id=int(get('id')), label=str(get('label', 'person')),
                             visible_fraction=float(get('visible_fraction')),
                             box=np.asarray(box, dtype=np.float64).reshape(4), position=_xyz(get('position')))


class SimDetector:
    """The SIMULATED detector (see the module docstring for the model)."""

    def __init__(self, config: Optional[SimDetectorConfig] = None):
        self.config = config or SimDetectorConfig()
        self.config.validate()
        self.rng = np.random.default_rng(self.config.seed)
        self._bases = {}

    # -- model pieces (public for tests) -----------------------------------------------------------------
    def detection_probability(self, visible_fraction: float) -> float:
        c = self.config
        if visible_fraction < c.min_visible_fraction or visible_fraction <= 0.0:
            return 0.0
        span = c.full_visible_fraction - c.min_visible_fraction
        a = 1.0 if span <= 0 else min(1.0, (visible_fraction - c.min_visible_fraction) / span)
        return c.detect_prob_at_min + a * (c.detect_prob - c.detect_prob_at_min)

    def covariance(self, position: np.ndarray, fx: float, fy: float) -> np.ndarray:
        """Lift-like covariance of a point in the optical frame: J diag(px^2, px^2, sz^2) J^T."""
        J, D = self._jacobian(position, fx, fy)
        return J @ D @ J.T

    def _jacobian(self, position, fx, fy):
        c = self.config
        x, y, z = position
        J = np.array([[z / fx, 0.0, x / z], [0.0, z / fy, y / z], [0.0, 0.0, 1.0]])
        D = np.diag([c.pixel_sigma ** 2, c.pixel_sigma ** 2, (c.noise_a + c.noise_b * z * z) ** 2])
        return J, D

    def base_embedding(self, gt_id: int) -> np.ndarray:
        if gt_id not in self._bases:
            rng = np.random.default_rng([int(self.config.seed) & 0xFFFFFFFF, int(gt_id) & 0xFFFFFFFF, 7])
            v = rng.normal(size=self.config.embedding_dim)
            self._bases[gt_id] = v / np.linalg.norm(v)
        return self._bases[gt_id]

    def _embedding(self, gt_id: Optional[int]) -> Optional[np.ndarray]:
        c = self.config
        if c.embedding_dim <= 0:
            return None
        if gt_id is None:
            v = self.rng.normal(size=c.embedding_dim)
        else:
            v = self.base_embedding(gt_id) + c.embedding_noise * self.rng.normal(size=c.embedding_dim) \
                / np.sqrt(c.embedding_dim)
        return (v / np.linalg.norm(v)).astype(np.float32)

    # -- one frame ---------------------------------------------------------------------------------------
    def detect(self, objects: Iterable, K: Optional[Sequence[float]] = None,
               image_size: Optional[Tuple[int, int]] = None) -> List[SimDetection]:
        """Detections of one camera frame. K: 3x3 intrinsics (9 values, row-major) of the colour image;
        image_size: (width, height). Both default to the config's."""
        c = self.config
        if K is not None and len(K) == 9 and float(K[0]) > 0 and float(K[4]) > 0:
            fx, fy, cx, cy = float(K[0]), float(K[4]), float(K[2]), float(K[5])
        else:
            fx, fy, cx, cy = c.fx, c.fy, c.cx, c.cy
        width, height = image_size if image_size and image_size[0] > 0 and image_size[1] > 0 \
            else (c.width, c.height)
        out: List[SimDetection] = []
        for obj in objects:
            r = as_record(obj)
            if c.label and r.label != c.label:
                continue
            z = r.position[2]
            if not np.all(np.isfinite(r.position)) or z < c.min_depth or z > c.max_range:
                continue
            # Draw the detection decision first, so the noise draws do not depend on the outcome.
            if self.rng.random() >= self.detection_probability(r.visible_fraction):
                continue
            J, D = self._jacobian(r.position, fx, fy)
            position = r.position + J @ (self.rng.normal(size=3) * np.sqrt(np.diag(D)))
            position[2] = max(position[2], c.min_depth)
            w, h = r.box[2] - r.box[0], r.box[3] - r.box[1]
            box = r.box + self.rng.normal(size=4) * c.box_sigma * np.array([w, h, w, h])
            box = self._clip_box(box, width, height)
            score = float(np.clip(0.55 + 0.4 * r.visible_fraction + 0.05 * self.rng.normal(), 0.05, 1.0))
            out.append(SimDetection(c.label or r.label, c.class_id, score, box, position, J @ D @ J.T,
                                    self._embedding(r.id), r.id))
        for _ in range(int(self.rng.poisson(c.false_positive_rate)) if c.false_positive_rate > 0 else 0):
            out.append(self._false_positive(fx, fy, cx, cy, width, height))
        return out

    def _false_positive(self, fx, fy, cx, cy, width, height) -> SimDetection:
        c = self.config
        z = self.rng.uniform(c.fp_min_depth, c.max_range)
        u = self.rng.uniform(0, width)
        x = (u - cx) * z / fx
        y = c.camera_height - PERSON_HEIGHT / 2 + self.rng.normal(0.0, 0.1)   # optical y points down
        h = PERSON_HEIGHT * fy / z
        w = 0.45 * fx / z
        v = cy + y * fy / z
        box = self._clip_box(np.array([u - w / 2, v - h / 2, u + w / 2, v + h / 2]), width, height)
        position = np.array([x, y, z])
        score = float(self.rng.uniform(0.3, 0.6))
        return SimDetection(c.label or 'person', c.class_id, score, box, position,
                            self.covariance(position, fx, fy), self._embedding(None), None)

    @staticmethod
    def _clip_box(box, width, height) -> np.ndarray:
        x1, y1, x2, y2 = box
        x1, x2 = sorted((float(np.clip(x1, 0, width - 1)), float(np.clip(x2, 0, width - 1))))
        y1, y2 = sorted((float(np.clip(y1, 0, height - 1)), float(np.clip(y2, 0, height - 1))))
        return np.array([x1, y1, max(x2, x1 + 1.0), max(y2, y1 + 1.0)])


_S = SimDetectorConfig
# The sim_detector node's private parameters, in the order of config/sim_detector.yaml (which documents each in
# full; a test checks that the two agree). The model's defaults are SimDetectorConfig's; cameras, queue_size,
# stamp_tolerance and diagnostics_period are the adapter's (sim/sim_detector_node.py).
SIM_DETECTOR_PARAMS = ParamTable('sim_detector', 'config/sim_detector.yaml', [
    Param('cameras', 'str_list', ['front', 'back'], 'gate cameras whose <camera>/ground_truth_view is subscribed',
          nonempty=True, check=all, expect='a non-empty list of camera names'),
    Param('queue_size', 'int', 30, 'frames / views per camera waiting for their partner', low=1),
    Param('stamp_tolerance', 'float', 0.001, 'largest stamp difference of a frame and its ground-truth view', 's',
          low=0.0),
    Param('diagnostics_period', 'float', 1.0, 'wall time between two /diagnostics messages', 's', low=0.0,
          low_open=True),
    Param('seed', 'int', _S.seed, 'all random draws; same seed and input, same output'),
    Param('label', 'str', _S.label, "only ground truth with this label is detected ('' = all)"),
    Param('class_id', 'int', _S.class_id, 'class id of the detections (COCO person = 0)'),
    Param('min_visible_fraction', 'float', _S.min_visible_fraction, 'nothing is detected below this visible '
          'fraction', low=0.0, high=1.0),
    Param('full_visible_fraction', 'float', _S.full_visible_fraction, 'from here on the detection probability is '
          'detect_prob; >= min_visible_fraction', high=1.0),
    Param('detect_prob_at_min', 'float', _S.detect_prob_at_min, 'detection probability at min_visible_fraction; '
          '<= detect_prob', low=0.0),
    Param('detect_prob', 'float', _S.detect_prob, 'detection probability of a well visible person', low=0.0,
          high=1.0),
    Param('min_depth', 'float', _S.min_depth, 'nothing nearer is detected (optical z)', 'm', low=0.0),
    Param('max_range', 'float', _S.max_range, 'nothing beyond is detected (optical z); > min_depth', 'm'),
    Param('noise_a', 'float', _S.noise_a, 'depth noise sigma_z = noise_a + noise_b z^2', 'm', low=0.0),
    Param('noise_b', 'float', _S.noise_b, 'see noise_a', '1/m', low=0.0),
    Param('pixel_sigma', 'float', _S.pixel_sigma, 'noise of the box centre', 'px', low=0.0, low_open=True),
    Param('box_sigma', 'float', _S.box_sigma, 'std of each box edge, a fraction of the box size', low=0.0),
    Param('false_positive_rate', 'float', _S.false_positive_rate, 'mean false positives per frame (Poisson)',
          low=0.0),
    Param('fp_min_depth', 'float', _S.fp_min_depth, 'false positives lie in [fp_min_depth, max_range)', 'm'),
    Param('camera_height', 'float', _S.camera_height, 'camera above the floor: false positives at a person\'s '
          'centre height', 'm'),
    Param('embedding_dim', 'int', _S.embedding_dim, 'appearance embedding size; 0 = none', low=0),
    Param('embedding_noise', 'float', _S.embedding_noise, 'norm of the per-detection embedding noise', low=0.0),
    Param('fx', 'float', _S.fx, 'focal length x, when a frame has no K', 'px', low=0.0, low_open=True),
    Param('fy', 'float', _S.fy, 'focal length y, when a frame has no K', 'px', low=0.0, low_open=True),
    Param('cx', 'float', _S.cx, 'principal point x, when a frame has no K', 'px'),
    Param('cy', 'float', _S.cy, 'principal point y, when a frame has no K', 'px'),
    Param('width', 'int', _S.width, 'image width, when a frame has no K', 'px', low=1),
    Param('height', 'int', _S.height, 'image height, when a frame has no K', 'px', low=1),
])
MODEL_KEYS = tuple(vars(SimDetectorConfig()))
NODE_KEYS = tuple(k for k in SIM_DETECTOR_PARAMS.names if k not in MODEL_KEYS)


def config_from_params(params: dict) -> SimDetectorConfig:
    """A SimDetectorConfig from a parameter dict (the node's private parameters); the node's own and unknown
    keys are ignored here (the node warns about unknown ones). Raises ConfigError naming the key on a bad type
    or value."""
    config = SimDetectorConfig(**SIM_DETECTOR_PARAMS.read(params, ConfigError, only=MODEL_KEYS))
    config.validate()
    return config


def annotate(color: np.ndarray, detections: List[SimDetection]) -> np.ndarray:
    """RGB debug image of a frame: a box per simulated detection (green: a person, red: a false positive)."""
    import cv2  # only for the debug image, which is built while someone watches
    out = np.ascontiguousarray(color).copy()
    for d in detections:
        x1, y1, x2, y2 = (int(round(float(v))) for v in d.box)
        colour = (0, 200, 0) if d.gt_id is not None else (220, 0, 0)
        cv2.rectangle(out, (x1, y1), (x2, y2), colour, 2)
        cv2.putText(out, f'SIM {d.label} {d.score:.2f} {float(d.position[2]):.1f}m', (x1, max(y1 - 4, 10)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    return out
