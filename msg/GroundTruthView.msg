# What one simulated camera frame shows, exactly (simulator only; published on
# <camera>/ground_truth_view with the stamp of that frame's images).

# stamp: the image stamp; frame_id: the camera's colour optical frame.
Header header

# Camera name (as in the gate's ~cameras).
string camera

# Every object within the camera's field of view and range, visible or not (see visible_fraction).
GroundTruthObject[] objects
