# Ground truth of one simulated object as one camera sees it (simulator only).

# Object id, the same as in the simulator's ground_truth Tracks (counted from 1).
uint64 id

# Class name, e.g. "person".
string label

# Fraction (0..1) of the object's projected area that is visible in this image: inside the image
# and not occluded. 0 when it is entirely hidden or outside the view.
float32 visible_fraction

# Box of the object's full (unoccluded) projection, clipped to the image, in colour pixels.
float32 x1
float32 y1
float32 x2
float32 y2

# Position of the object's reference point (centre of its body at half height) in metres, in the
# camera optical frame of the enclosing header.
geometry_msgs/Point position
