# sim_detector -- private parameters (~) of the SIMULATED detector (scripts/sim_detector). Loaded by
# launch/demo.launch. It is a stand-in for the CenterNet detector until trained weights exist: detections
# come from the simulator's ground truth, NOT from the images (the node says so at start-up and in its
# diagnostics). Every key is optional; the values below are the defaults. A value of the wrong type or out
# of range stops the node with a FATAL message naming the key, the value and what is allowed.
#
# Topics (relative; the node name is the gate's detector name, e.g. sim_detector):
#   in:  ~rgbd                       (map_tracking/RGBDFrame from the camera gate: <detector>/rgbd)
#        <camera>/ground_truth_view  (map_tracking/GroundTruthView from rgbd_simulator), every ~cameras entry
#   out: ~detections                 (map_tracking/Detections in the camera's colour optical frame, stamp =
#                                     the frame's, camera, detector = node name; exactly like the detector)
#        /diagnostics                (counters: frames received / published, detections, false positives)
# A frame and a ground-truth view are paired by stamp (within stamp_tolerance); a frame that finds no
# partner waits (queue_size per camera, oldest dropped and counted).

# ---- Node --------------------------------------------------------------------------------------------------
# cameras: gate camera names whose <camera>/ground_truth_view is subscribed. Default [front, back].
cameras: [front, back]
# queue_size: frames / views per camera waiting for their partner, >= 1. Default 30 (2 s at 15 Hz).
queue_size: 30
# stamp_tolerance: s, largest stamp difference of a frame and its ground-truth view, >= 0. Default 0.001.
stamp_tolerance: 0.001
# diagnostics_period: s (wall time) between two /diagnostics messages, > 0. Default 1.
diagnostics_period: 1.0

# ---- Model (map_tracking.sim.sim_detector.SimDetectorConfig) ------------------------------------------------
# seed: all random draws (misses, noise, false positives, embeddings). Same seed and input, same output.
seed: 0
# label / class_id: only ground truth with this label is detected ('' = all), reported with this class id
#   (COCO person = 0). Defaults person / 0.
label: person
class_id: 0
# Misses: nothing below min_visible_fraction; from there the detection probability rises linearly from
#   detect_prob_at_min to detect_prob, reached at full_visible_fraction. Defaults 0.15, 0.6, 0.3, 0.95.
min_visible_fraction: 0.15
full_visible_fraction: 0.6
detect_prob_at_min: 0.3
detect_prob: 0.95
# Range (optical z, m): nothing nearer than min_depth or beyond max_range. Defaults 0.3, 8.
min_depth: 0.3
max_range: 8.0
# Position noise, as the real lift models it (detection/lift.py): box-centre pixel_sigma (px) and depth
#   sigma_z = noise_a + noise_b z^2 (m), through the back-projection Jacobian (lateral noise grows with z,
#   depth noise with z^2). The published position_covariance is this model. Defaults 0.03 m, 0.008 1/m, 4 px.
noise_a: 0.03
noise_b: 0.008
pixel_sigma: 4.0
# box_sigma: std of each box edge as a fraction of the box width / height. Default 0.04.
box_sigma: 0.04
# False positives: false_positive_rate, their Poisson mean per frame, at a depth uniform in [fp_min_depth, max_range] and about a
#   person's centre height for a camera camera_height (m) above the floor. Defaults 0.05, 1.0, 0.82.
false_positive_rate: 0.05
fp_min_depth: 1.0
camera_height: 0.82
# embedding_dim: 0 = no appearance embeddings (the tracker associates on motion only); D > 0: a fixed random
#   unit vector per ground-truth id plus embedding_noise Gaussian noise, re-normalised (mimics a re-id
#   network). Defaults 0, 0.3.
embedding_dim: 0
embedding_noise: 0.3
# Intrinsics fx, fy, cx, cy and image width x height used only when a frame's colour camera_info has no K (pixels).
#   Defaults 615, 615, 320, 240, 640x480.
fx: 615.0
fy: 615.0
cx: 320.0
cy: 240.0
width: 640
height: 480
