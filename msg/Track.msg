# One tracked object, as estimated by the global tracker.

# Track states. Deleted tracks are not published. What a consumer should take for "an object here now" is
# state == CONFIRMED (the costmap, the evaluator and the rviz markers do); COASTING tracks are held, at their
# predicted position, while the tracker waits to see them again.
uint8 TENTATIVE = 0   # not (yet) confirmed: fewer than n_init associated detections, or spanning < n_init_time
uint8 CONFIRMED = 1   # confirmed, and not missed for coast_after seconds (a miss behind a nearer person counts
                      # only from occluded_coast_after seconds after the last update: config/tracker.yaml)
uint8 COASTING = 2    # confirmed, but missed for coast_after seconds or more (until max_age deletes it)

# Track id, unique within one tracker instance (counted from 1, never reused). A track confirmed as a track
# that was lost takes its id back (re-identification): its own tentative id is then retired.
uint64 id

# Class name of the detections associated with this track, e.g. "person".
string label

# TENTATIVE, CONFIRMED or COASTING.
uint8 state

# Estimated position (m) and velocity (m/s) in the frame of the enclosing Tracks header, at that
# header's stamp.
geometry_msgs/Point position
geometry_msgs/Vector3 velocity

# Row-major 6x6 covariance of (x, y, z, vx, vy, vz); units m^2, m^2/s, (m/s)^2.
float64[36] covariance

# Heading of the object (torso direction for people) as a rotation of the frame's x axis, in the
# same frame. Meaningful only when has_orientation is true.
bool has_orientation
geometry_msgs/Quaternion orientation

# Number of detections associated with this track.
uint32 hits

# Time since the track was created (s), at the header stamp.
float64 age

# Time since the last associated detection (s), at the header stamp.
float64 time_since_update

# Camera of the last associated detection (gate camera name).
string last_camera
