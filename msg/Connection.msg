# One open camera -> detector connection of the camera gate, with its counters.

# Gate camera name (a key of ~cameras).
string camera

# Detector name (an entry of ~detectors); frames go to <detector>/rgbd in the gate's namespace.
string detector

# Synchronised frames forwarded to this detector since the connection was opened.
uint64 frames_forwarded

# Frames of this camera dropped as invalid (bad encoding, size mismatch, empty image) while this
# connection was open. The reason of the last drop is in last_drop_reason.
uint64 frames_dropped
string last_drop_reason
