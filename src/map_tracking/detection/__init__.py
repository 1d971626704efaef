"""CenterNet detection (ROS-free except ``node.py``): models with the official layer names, checkpoint
loading, pre-processing and decoding (``centernet``), plus the 3D lift, crops and embedders.

Import the submodules directly (``from map_tracking.detection.centernet import CenterNetDetector``);
importing this package loads no torch.
"""
