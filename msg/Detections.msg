# All detections of one detector in one camera frame.

# stamp: capture time of the source image (not the processing time); frame_id: the frame of every
# position, covariance, keypoint and orientation below (camera optical frame from a detector, the
# tracking frame after map_transformer).
Header header

# Camera the frame came from (the gate's camera name).
string camera

# Name of the detector that produced these detections (the gate's detector name).
string detector

Detection[] detections

# What the camera could see (width 0: not given). Detectors fill it from the frame's camera info.
CameraView view
