"""The trials of ``run_trials`` with the real CNN detector on rendered images (ROS-free).

For every frame of a trial the scripted people are rendered by the simulator's ray caster (its hallway,
its people's clothing and heights from the trial, colour + 16UC1 depth with the sensor's noise, holes and
range) for every camera of the rig; both cameras' frames run through ``DetectionPipeline`` as ONE batch (the
CenterNet forward pass, the median-depth 3D lift, crops and appearance embeddings, as the detector node does),
and the detections go to the map frame through the camera's true pose. The rest of the trial (tracker,
evaluation at 1 m) is ``trials.run_trial``'s.
"""
import math
from dataclasses import dataclass, replace
from typing import Dict, List, Optional, Sequence

import numpy as np

from map_tracking.detection.pipeline import DETECTOR_PARAMS, DetectionPipeline, FrameInput, PipelineConfig


@dataclass
class CnnTrialConfig:
    weights: str = ''                 # CenterNet checkpoint ('' = the package's models/centernet_mobilenetv2_person.pth)
    model: str = 'mobilenetv2'
    input_size: int = 384
    score_threshold: float = DETECTOR_PARAMS['score_threshold'].yaml_value   # the detector node's (its yaml)
    embedder: str = 'cnn'             # cnn (embedder_weights) | histogram | none
    embedder_weights: str = ''        # '' = the package's models/reid_mot.pt
    threads: int = 0                  # torch CPU threads; 0 = all cores


def build_pipeline(cfg: CnnTrialConfig) -> DetectionPipeline:
    from map_tracking.detection.centernet import CenterNetConfig, CenterNetDetector
    from map_tracking.detection.embedding import make_embedder
    from map_tracking.detection.pipeline import package_dir
    import os
    weights = cfg.weights or os.path.join(package_dir(), 'models', 'centernet_mobilenetv2_person.pth')
    emb_weights = cfg.embedder_weights or os.path.join(package_dir(), 'models', 'reid_mot.pt')
    det = CenterNetDetector(CenterNetConfig(model=cfg.model, weights=weights, input_size=cfg.input_size,
                                            score_threshold=cfg.score_threshold, num_threads=cfg.threads or None))
    return DetectionPipeline(det, PipelineConfig(crop_size=(0, 0)),
                             make_embedder(cfg.embedder, emb_weights if cfg.embedder == 'cnn' else None))


class CnnFrameDetector:
    """Renders a trial's frame for every camera and detects people in it; one instance per trial."""

    def __init__(self, pipeline: DetectionPipeline, people: int, seed: int, sim_config=None):
        from map_tracking.sim.simulator import SimConfig, Simulator
        sc = replace(sim_config or SimConfig(), seed=seed)
        sc.people = replace(sc.people, count=max(1, people), source='model')
        self.sim = Simulator(sc)            # its renderers, hallway and clothing; its own walkers are unused
        self.pipeline = pipeline
        self.seed = seed
        self._last_xy: Optional[np.ndarray] = None
        self._last_t: Optional[float] = None

    def _people(self, t: float, xy: np.ndarray, heights: np.ndarray):
        from map_tracking.sim.world import PersonState
        if self._last_xy is not None and len(self._last_xy) == len(xy) and t > self._last_t:
            vel = (xy - self._last_xy) / (t - self._last_t)
        else:
            vel = np.zeros_like(xy)
        self._last_xy, self._last_t = xy.copy(), t
        out = []
        for k, ((x, y), h, (vx, vy)) in enumerate(zip(xy, heights, vel)):
            yaw = math.atan2(vy, vx) if math.hypot(vx, vy) > 0.05 else 0.0
            out.append((PersonState(id=k + 1, position=(float(x), float(y), float(h) / 2), velocity=(vx, vy),
                                    yaw=yaw, height=float(h), radius=self.sim.config.people.radius), k))
        return out

    def detect(self, t: float, base, xy: np.ndarray, heights: np.ndarray, cameras: Sequence[str]):
        """{camera: [(position_map (3,), covariance_map (3, 3), embedding or None, score)]}."""
        people = self._people(t, xy, heights)
        frames, poses = [], {}
        for i, cam in enumerate(cameras):
            rng = np.random.default_rng([self.seed, 13, i, int(round(t * 1e6))])
            fr = self.sim._renderers[cam].render(base, people, rng)
            poses[cam] = fr.T_map_optical
            frames.append(FrameInput(camera=cam, stamp=t, color=fr.color, depth=fr.depth, depth_encoding='16UC1',
                                     color_K=fr.K, depth_K=fr.K, color_frame_id=fr.frame_id,
                                     depth_frame_id=fr.frame_id))
        out: Dict[str, List] = {}
        for res in self.pipeline.process(frames):
            T = poses[res.camera]
            R = T[:3, :3]
            out[res.camera] = [(R @ o.position + T[:3, 3], R @ o.covariance @ R.T, o.embedding,
                                float(o.detection.score)) for o in res.objects if o.position is not None]
        return out
