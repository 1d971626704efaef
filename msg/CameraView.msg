# What one camera could see when a detector processed its frame: the pose of its optical frame and a pinhole
# model of its image. The tracker uses it to tell a track the camera missed (in view, not hidden behind a nearer
# detection) from one it could not have seen (a blind spot, behind the robot): config/tracker.yaml,
# in_view_miss_aging. width = 0 or height = 0: no view (the tracker then applies its source-only miss rule).

# Pose of the camera's optical frame (z forward, x right, y down) in the frame of the enclosing Detections header:
# the identity from a detector (its detections are in the optical frame); map_transformer transforms it.
geometry_msgs/Pose pose

# Image size (px) and pinhole intrinsics (px) of the image the detector ran on (the colour camera's K).
uint32 width
uint32 height
float64 fx
float64 fy
float64 cx
float64 cy

# Depth range (m, along the optical axis) in which the detector reports objects.
float32 min_range
float32 max_range
