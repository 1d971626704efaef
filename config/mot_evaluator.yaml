# mot_evaluator -- private parameters (~) of the online MOT evaluator (scripts/mot_evaluator). Loaded by
# launch/demo.launch. Every key is optional; the values below are the defaults. A bad value stops the node
# with a FATAL message naming the key, the value and what is allowed.
#
# Topics (relative):
#   in:  ground_truth  (map_tracking/Tracks in map from rgbd_simulator: every person; Track.last_camera =
#                       the cameras seeing it, ',' joined, empty when nobody sees it)
#        tracks        (map_tracking/Tracks in map from the tracker)
#        every topic of ~rate_topics (any type, not deserialised: only counted for the achieved rates)
#   out: ~summary      (std_msgs/String, latched: frames, MOTA, MOTP, IDSW, Frag, IDF1, FP, FN)
#
# Pairing: each tracks message is scored at its stamp against the ground truth interpolated linearly
# between the two ground_truth messages around that stamp. Counted: ground-truth people seen by some camera
# (last_camera non-empty) must be tracked; CONFIRMED tracks only; a track whose nearest person is an
# unseen one within max_distance is ignored (not a false positive). Matching: Euclidean distance in the
# map's ground plane (x, y). See map_tracking/evaluation/online.py.

# duration: s of ROS (sim) time, counted from the first non-zero clock, after which the results are printed
#   and written and the node shuts down (with required="true" this ends the launch). 0 = run until shutdown
#   (the results are then written on shutdown). Default 0.
duration: 0.0
# output_dir: folder for metrics.txt (the printed summary), metrics.json and trajectories.png (top-down:
#   ground truth grey, tracks coloured by id). Created if missing. Default /tmp/map_tracking_eval.
output_dir: /tmp/map_tracking_eval
# summary_period: s (ROS time) between two ~summary messages and log lines, > 0. Default 5.
summary_period: 5.0
# max_distance: m, a track matches a person within this distance (3D MOT 2015 benchmark: 1 m), > 0.
max_distance: 1.0
# max_gap: s, largest spacing of the two ground-truth messages used to interpolate, > 0. Default 0.5.
max_gap: 0.5
# confirmed_only: score CONFIRMED tracks only (TENTATIVE and COASTING ones are ignored: the tracker's output
#   rule, msg/Track.msg). Default true.
confirmed_only: true
# ignore_invisible: ignore tracks on people no camera sees (coasting through a blind spot). Default true.
ignore_invisible: true
# rate_topics: topics whose achieved rate (messages per second of sim and of wall time) is reported.
#   Default: the demo pipeline's outputs, camera -> gate -> detector -> map_transformer -> tracker.
rate_topics: [front/color/image_raw, back/color/image_raw, sim_detector/rgbd, sim_detector/detections,
              detections, tracks]
