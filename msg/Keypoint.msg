# One body keypoint of a detected person (COCO order and names for the 17-keypoint pose model).

# Keypoint name, e.g. "nose", "left_shoulder" (COCO names).
string name

# Image position in colour pixels of the source frame (origin top-left, u right, v down).
float32 u
float32 v

# 3D position in metres, in the frame of the enclosing Detections header. Meaningful only when
# valid is true.
geometry_msgs/Point position

# Detector confidence for this keypoint, 0..1.
float32 score

# True when the keypoint was detected above threshold AND lifted to 3D from valid depth.
# When false, position is (0, 0, 0) and must not be used.
bool valid
