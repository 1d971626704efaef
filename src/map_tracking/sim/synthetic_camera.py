"""ROS-free core of a small synthetic RGB-D camera: a box moving in front of a wall.

It feeds the camera gate in the foundation demo and tests (adapter: synthetic_camera_node).
"""
from dataclasses import dataclass

import numpy as np

DEPTH_ENCODINGS = ('16UC1', '32FC1')
COLOR_ENCODINGS = ('rgb8', 'bgr8')


@dataclass(frozen=True)
class SyntheticCameraConfig:
    width: int = 320
    height: int = 240
    wall_depth: float = 3.0      # m
    box_depth: float = 1.5       # m
    depth_encoding: str = '16UC1'
    color_encoding: str = 'rgb8'


def render(config: SyntheticCameraConfig, index: int):
    """Frame `index`: (colour HxWx3 uint8, depth HxW uint16 mm or float32 m)."""
    h, w = config.height, config.width
    color = np.full((h, w, 3), 90, np.uint8)
    depth_m = np.full((h, w), config.wall_depth, np.float32)
    size = max(4, min(h, w) // 4)
    x0 = (index * 4) % max(1, w - size)
    y0 = (h - size) // 2
    color[y0:y0 + size, x0:x0 + size] = (220, 40, 40)
    depth_m[y0:y0 + size, x0:x0 + size] = config.box_depth
    if config.color_encoding == 'bgr8':
        color = color[:, :, ::-1].copy()
    if config.depth_encoding == '16UC1':
        return color, np.round(depth_m * 1000.0).astype(np.uint16)
    return color, depth_m


def intrinsics(config: SyntheticCameraConfig):
    """Pinhole K (row-major 9) of a 60 degree horizontal field of view."""
    f = config.width / (2.0 * np.tan(np.radians(30.0)))
    return [f, 0.0, (config.width - 1) / 2.0, 0.0, f, (config.height - 1) / 2.0, 0.0, 0.0, 1.0]
