# One detected object in one camera frame.

# Class name, e.g. "person" (COCO names for the official models).
string label

# Class index of the detector's model (COCO category index for the official models, 0-based).
int32 class_id

# Detection confidence, 0..1.
float32 score

# Axis-aligned bounding box in colour pixels of the source frame (origin top-left; x1 < x2, y1 < y2).
float32 x1
float32 y1
float32 x2
float32 y2

# 3D position of the object in metres, in the frame of the enclosing Detections header
# (the camera's optical frame as published by a detector; the tracking frame after map_transformer).
geometry_msgs/Point position

# Row-major 3x3 covariance of position in m^2, in the same frame. A variance of -1 on the diagonal
# marks an unknown dimension (spencer_tracking_msgs convention); all other entries are then 0.
float64[9] position_covariance

# Torso direction (people with pose) or object heading: a rotation of the frame's x axis onto the
# facing direction, in the same frame. Meaningful only when has_orientation is true.
bool has_orientation
geometry_msgs/Quaternion orientation

# Body keypoints (empty for box-only detectors).
Keypoint[] keypoints

# Colour crop of the box, resized to the detector's crop size (rgb8). May be empty (width 0) when
# the detector is configured not to send crops.
sensor_msgs/Image crop

# Appearance embedding, unit L2 norm (cosine distance = 1 - dot). Empty when no embedder runs;
# the tracker then associates on motion only.
float32[] embedding
