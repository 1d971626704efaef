# All current tracks of one tracker (or the simulator's ground truth).

# stamp: the time the states below refer to; frame_id: the tracking frame (e.g. "map").
Header header

Track[] tracks
