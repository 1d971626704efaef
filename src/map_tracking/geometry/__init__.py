"""Camera models and the one ground-plane lift (ROS-free): ``cameras`` (Tsai, OpenCV, homographies, the level
and synthetic cameras' homographies; image <-> ground) and ``ground_plane`` (the lift, ``lift_feet``, and the
pinhole-and-floor model of the detector node's monocular mode)."""
