# tracker -- private parameters (~). Loaded by launch/tracker.launch.
# The tracker's one set of values: the node loads this file, the C++ defaults of TrackerConfig equal it
# (test/python/test_tracker_config.py checks), and the benchmark, the simulated trials and the demo run it
# (map_tracking.tracking.config). `rosrun map_tracking benchmark_mot tune` proposes its tracker values from the
# TRAIN sequences and simulated trials (--write puts them here); keys marked (train) are chosen so.
# Every key is optional; the values below are the defaults. All of them are read once at start-up; a
# value of the wrong type or out of range stops the node with a FATAL message naming the key, the value
# and what is allowed. Unknown keys under the node's namespace are reported as warnings (typos).
#
# Topics (relative, resolved in the node's namespace; wire them with <remap>):
#   in:  detections   (map_tracking/Detections in target_frame, e.g. from map_transformer)
#   out: tracks       (map_tracking/Tracks: stamp = time the states refer to, frame = target_frame; a track
#                      in state CONFIRMED is "an object here now": see coast_after and msg/Track.msg)
#        markers      (visualization_msgs/MarkerArray: body, label, velocity arrow, trajectory and
#                      predicted path per confirmed track; DELETE markers for tracks that ended)
#        /diagnostics (diagnostic_msgs/DiagnosticArray: the tracker core's counters)

# ---- Frame -------------------------------------------------------------------------------------------
# target_frame: the tracking frame. Detections in any other frame are dropped with a throttled warning
#   and counted (messages_wrong_frame). "map" (default; identities survive robot motion) or "odom".
target_frame: map

# ---- Motion model: constant velocity in 3D, continuous white acceleration noise ------------------------
# accel_noise_xy: sigma_a of the random acceleration in x and y (m/s^2), >= 0: per axis
#   Q = sigma_a^2 * 1 s * [dt^3/3 dt^2/2; dt^2/2 dt], so the prediction does not depend on how often the
#   filter is stepped (many cameras, many steps). (train)
accel_noise_xy: 0.5
# accel_noise_z: std of the random acceleration in z (m/s^2), >= 0. Default 0.3.
accel_noise_z: 0.3
# initial_velocity_std_xy / _z: std of the velocity of a new track (m/s), > 0. Defaults 1.0 / 0.2.
initial_velocity_std_xy: 1.0
initial_velocity_std_z: 0.2

# ---- Measurement model ---------------------------------------------------------------------------------
# measurement_noise_floor: smallest measurement std in any direction (m), > 0: a detection's
#   position_covariance is raised to at least this. Default 0.05.
measurement_noise_floor: 0.05
# unknown_variance: variance (m^2) used for a dimension the detector marks unknown (-1), > 0. Default 100.
unknown_variance: 100.0
# yaw_measurement_std: std of a detection's heading (rad), > 0 (messages carry no heading variance).
#   Default 0.3.
yaw_measurement_std: 0.3
# yaw_process_noise: random walk of the heading (rad/sqrt(s)), >= 0. Default 0.5.
yaw_process_noise: 0.5
# max_yaw_std: a track reports a heading (has_orientation) only while its std is below this (rad), > 0.
#   Default 0.8.
max_yaw_std: 0.8

# ---- Association (DeepSORT in metric space) --------------------------------------------------------------
# gating_threshold: largest squared Mahalanobis distance of a detection from a track's predicted position
#   (3 dof) for the pair to be admissible, > 0. Default 7.8147 = chi-square 0.95 quantile: a true match
#   falls outside the gate 5 % of the time.
gating_threshold: 7.8147
# max_cosine_distance: largest appearance cost (smallest cosine distance to the track's gallery) of a
#   cascade match, 0 .. 2 (for the re-ID CNN of config/detector.yaml: the same person's crops are 0.1-0.2
#   apart, a neighbour's 0.3-0.7). (train)
max_cosine_distance: 0.1
# nn_budget: embeddings kept per track (the gallery), >= 1. Default 100.
nn_budget: 100
# embedding_dim: expected embedding length; 0 (default) takes the length of the first embedding seen.
#   Detections with another length are rejected and counted.
embedding_dim: 0
# cascade_step: width (s) of one level of the matching cascade (time since update), > 0. Default 0.1.
cascade_step: 0.1
# second_stage_metric: cost of the second stage for what the cascade left (it replaces DeepSORT's IoU
#   stage): "euclidean" (distance in m, up to max_euclidean_distance; default) or "mahalanobis" (squared
#   Mahalanobis distance). Either way the pair must lie within second_stage_gating_threshold.
second_stage_metric: euclidean
# max_euclidean_distance: largest distance (m) of a second-stage match, > 0. (train)
max_euclidean_distance: 2.0
# second_stage_gating_threshold: squared Mahalanobis gate (3 dof) of the second stage, > 0. Default
#   16.2662 = chi-square 0.999 quantile: with the 0.95 gate alone 1 true detection in 20 would start a
#   spurious track.
second_stage_gating_threshold: 16.2662
# second_stage_max_cosine_distance: in the second stage, a pair whose detection and track both have
#   appearance is not admissible when the detection's smallest cosine distance to the track's gallery
#   exceeds this, 0 .. 2 (2: no veto, the second stage motion only as DeepSORT's IoU stage). (train)
second_stage_max_cosine_distance: 0.4
# second_stage_appearance_weight: in the second stage, cost added per unit of cosine distance for pairs
#   with appearance on both sides, >= 0 (m for euclidean, squared-Mahalanobis units for mahalanobis), so that
#   of two people side by side each keeps the detection that looks like it when the distances are close.
#   Admissibility stays the metric's bound. 0: motion only. (train)
second_stage_appearance_weight: 0.0

# ---- Life cycle ----------------------------------------------------------------------------------------
# n_init: hits (associated detections) that confirm a tentative track, >= 1. A tentative track is deleted
#   at its first miss. (train)
n_init: 3
# n_init_time: seconds, >= 0. > 0: a tentative track is confirmed only once its n_init (and at least 2) hits
#   also span n_init_time seconds, first to latest (still deleted at its first miss): 3 hits of two cameras at
#   30 Hz are 0.03 s, and a few frames of clutter must not become a person however many cameras see it.
#   0: n_init hits alone. (train: a span costs more true people than the clutter it stops, see docs/tracker.md)
n_init_time: 0.0
# max_age: seconds (stamp time, not frames: cameras run at different rates) a confirmed track survives
#   without an update, > 0. 5 s: a person walking past the robot through the blind spot between its cameras,
#   seen again by a detector running at a few Hz (the simulated demo, CNN on rendered frames: MOTA 0.756 at
#   3 s, 0.805 at 5 s; train objective 0.7381 and 0.7370).
max_age: 5.0
# in_view_miss_aging: >= 1. A confirmed track that a camera saw and missed -- its position inside that camera's
#   view (the Detections message's `view`) and no nearer detection hiding it -- ages this many times faster
#   towards max_age; a track out of every camera's view (a blind spot, behind the robot) ages at the normal
#   rate. With a view a tentative track is also deleted when any camera sees and misses it. 1: off. (train)
in_view_miss_aging: 1.0
# occluded_coast_after: s, >= 0. A confirmed track that its own camera missed while a nearer detection of that
#   batch hid it (a person behind another, in the camera's `view`) is not counted missed for the output rule
#   until this long after its last update: it stays Confirmed for up to occluded_coast_after + coast_after.
#   0: off. Train objective 0.7359 off, 0.7390 / 0.7395 / 0.7372 at 0.3 / 0.5 / 1.0 (real sets +0.004, synthetic
#   +0.007; motion only 0.6574 -> 0.6549; the simulated and CNN trials unchanged), see docs/tracker.md.
occluded_coast_after: 0.5
# reupdate_min_gap: s, >= 0. A track re-found after at least this long without an update is first re-filtered
#   along the straight path from its last detection to the new one (OC-SORT's observation-centric re-update):
#   its velocity then follows what was seen, not the coasted prediction. 0: off. (train)
reupdate_min_gap: 0.0
# new_track_min_score: 0..1. A detection scoring below this never starts a track: it only continues a confirmed
#   track the other stages left unmatched, within the narrow gate and the second stage's appearance test
#   (ByteTrack's second association), and adds nothing to its appearance gallery. The shipped detector's
#   score_threshold (0.5) is above 0.2 (on train, feeding the stage with its weaker detections scored lower:
#   docs/benchmark.md). 0: off. (train)
new_track_min_score: 0.2
# reid_max_age: s, >= 0. Re-identification: a track confirmed now takes the id of a confirmed track that lost
#   its detections -- one not updated since the new track's first detection (the two were never seen at once),
#   still held or deleted at most reid_max_age seconds after its last update -- when it looks like it and could
#   have reached it walking at reid_max_speed (m/s, > 0, plus max_euclidean_distance of slack); its own id is
#   retired (reported deleted). Appearance: the mean over the new track's embeddings of their smallest cosine
#   distance to the old track's gallery, at most reid_max_cosine_distance (0..2). 0: off. 10 s: long enough for
#   a walk through the blind spot between the robot's cameras at a detector's few Hz (the simulated demo: IDF1
#   0.60 at 2 or 5 s, 0.86 at 10 s; train objective 0.7360 at 2 s, 0.7381 at 5 and at 10 s).
reid_max_age: 10.0
reid_max_cosine_distance: 0.2
reid_max_speed: 2.0
# recovery_max_distance: m, >= 0. Observation-centric recovery (OC-SORT): a confirmed track that no stage matched
#   takes a detection left over within this distance of its last detection (the observation, not the
#   prediction) -- a person who turned or stopped, whose prediction went on past the gate -- instead of the
#   detection starting a second track beside it; the track's filter restarts at the detection. Where both have
#   appearance, also within second_stage_max_cosine_distance. The detection must come from the camera and detector
#   that last updated the track, or the track must have been missed since (another camera's view of a person
#   just seen is the duplicate rule's). 0: off. 0.5: with appearance the train objective
#   is the same on or off (re-identification joins such tracks too); motion only it rises 0.6435 -> 0.6574 (1.0 m
#   takes other people's detections: 0.7314 with appearance), see docs/tracker.md.
recovery_max_distance: 0.5

# ---- Output rule -------------------------------------------------------------------------------------------
# coast_after: s, >= 0. A confirmed track missed for this long or longer is published with state COASTING (held
#   and predicted, not seen now) instead of CONFIRMED; consumers that want "a person here now" (the costmap, the
#   evaluator, the benchmark, rviz) take CONFIRMED only. The clock starts at the first batch that should have
#   contained the track (of the source that last updated it, or of a camera whose view saw its place), so a slow
#   detector's next frame is waited for; with no batch at all it coasts coast_after + 1 s after its last
#   update. 0: only tracks updated now are CONFIRMED. (train)
coast_after: 0.3

# ---- Multiple cameras ------------------------------------------------------------------------------------
# duplicate_time_window: an unmatched detection does not start a new track when a track of its label was
#   updated by another camera / detector within this many seconds and lies within duplicate_distance
#   (s, >= 0; 0 disables the rule). 0.1: one frame at 15 Hz, so that two cameras that are not synchronised
#   still see each other's view of a person (the train sets have no overlapping cameras to choose it on).
duplicate_time_window: 0.1
# duplicate_distance: see duplicate_time_window (m, >= 0). Default 0.75.
duplicate_distance: 0.75
# same_source_duplicate_distance: the same rule within one camera and detector: an unmatched detection does
#   not start a new track when a confirmed track that this very batch updated lies within this distance and
#   (both with appearance) within same_source_duplicate_max_cosine_distance of its gallery -- a second box on a
#   person already tracked (m, >= 0; 0 disables). (train)
same_source_duplicate_distance: 0.5
# same_source_duplicate_max_cosine_distance: 0 .. 2. Where the second box and the track both have appearance,
#   the box is a duplicate only within this cosine distance of the track's gallery (a part of a person looks
#   less like the whole than max_cosine_distance asks). 0.2: the simulated trials with our CNN on rendered
#   images, where it puts two or three boxes on one person, keep one track per person (moving/1p/crossing MOTA
#   0.74 / 0.87 at 0.1, 0.98 / 0.96 at 0.2); train objective 0.7370 at 0.1, 0.7363 at 0.2, 0.7326 at 0.4.
same_source_duplicate_max_cosine_distance: 0.2

# ---- Input order -----------------------------------------------------------------------------------------
# reorder_latency: a batch waits until ROS time is this many seconds past its stamp, so batches from other
#   cameras with older stamps can still be processed before it (s, >= 0). A pipeline latency (capture to
#   arrival) larger than this adds no wait. Batches arriving after a newer one was processed are dropped
#   and counted (batches_late). Default 0.1.
reorder_latency: 0.1
# max_buffered_batches: bound of the reorder buffer; beyond it the oldest are processed early (>= 1).
#   Default 1000.
max_buffered_batches: 1000

# ---- Output ------------------------------------------------------------------------------------------------
# history_length: filtered positions kept per track for the trajectory marker (>= 0). Default 50.
history_length: 50
# publish_tentative: include tentative tracks in `tracks` (state TENTATIVE); markers always show confirmed
#   tracks only. Default true.
publish_tentative: true
# publish_rate: when > 0, `tracks` and `markers` are also published at this rate (Hz) with every track
#   predicted to the current ROS time (in addition to the publication after each update; the stamps of
#   the two interleave). 0 (default): only after each update.
publish_rate: 0.0
# publish_markers: advertise and publish `markers`. Default true.
publish_markers: true
# prediction_horizon: length (s) of the predicted-path marker, from the core's prediction queries; 0: none.
#   Allowed [0, 60]. Default 2.0.
prediction_horizon: 2.0
# prediction_step: time (s) between two points of the predicted path, [0.01, 10]. Default 0.2.
prediction_step: 0.2

# ---- Processing and robustness -----------------------------------------------------------------------
# process_rate: rate (Hz, wall time) of the timer that processes the reorder buffer and deletes tracks
#   older than max_age even when no detections arrive, (0, 1000]. Default 30.
process_rate: 30.0
# process_on_arrival: also process right after each Detections message (lower latency when
#   reorder_latency is 0 or smaller than the pipeline latency). Default true.
process_on_arrival: true
# time_jump_threshold: s, > 0. Default 1.0. When time goes back by more than this, the tracker resets with a
#   warning (tracks dropped, DELETEALL markers, empty tracks published; ids keep counting, time_jump_resets):
#   - ROS time going back (sim time restarted, `rosbag play --loop --clock`): reset at once.
#   - A Detections stamp more than this before the newest accepted stamp is, on its own, a bad message (a
#     node with a wrong clock, a stale message replayed by a bridge): dropped with a warning and counted
#     (messages_old_stamp); the tracks stay. Stamps alone reset the tracker only on consistent evidence of a
#     new epoch (a bag looping without /clock): for time_jump_evidence s every message received is that old,
#     their stamps agree with each other (none more than this before the newest of them), at least two came,
#     and every source (camera/detector) that sent messages in the time_jump_evidence s before has sent one
#     of them too (a source silent for 3 x time_jump_evidence is taken as gone). One message of the current
#     epoch in between is evidence against a jump and starts the count again.
#   Smaller backward steps are late batches (dropped, counted in batches_late). A Detections stamp more than
#   this AHEAD of ROS time (a detector with a wrong clock) is dropped with a warning and counted
#   (messages_future_stamp).
time_jump_threshold: 1.0
# time_jump_evidence: s (wall time), (0, 60]: how long every message must be older than time_jump_threshold
#   before stamps alone reset the tracker (see time_jump_threshold). The messages of that time are dropped.
#   Default 1.0.
time_jump_evidence: 1.0
# max_detections_per_message: most detections the tracker takes from one Detections message, [1, 1000000].
#   Beyond it the highest scores are kept and the rest dropped with a warning naming camera and detector,
#   counted (detections_capped, messages_capped). Each detection may start a track and enters the
#   association, so one message of thousands (a buggy detector) would otherwise cost thousands of tentative
#   tracks. Keep it above every detector's own top-K (max_detections in config/detector.yaml, default 100).
#   Default 500.
max_detections_per_message: 500
# diagnostics_period: seconds (wall time) between two /diagnostics messages, (0, 60]. Default 1.
diagnostics_period: 1.0
# warn_throttle: seconds (wall time) between repeated warnings of one kind, [0, 3600]. Default 5.
warn_throttle: 5.0

# ---- Markers (rviz) --------------------------------------------------------------------------------------
# marker_body_radius / marker_body_height: cylinder of a track, centred at its position (m). Defaults 0.25 / 1.7.
marker_body_radius: 0.25
marker_body_height: 1.7
# marker_text_height: height of the "#id label" text above the body (m). Default 0.3.
marker_text_height: 0.3
# marker_velocity_arrow_time: the velocity arrow shows the distance covered in this time (s), [0, 60].
#   Default 1.0.
marker_velocity_arrow_time: 1.0
# marker_line_width: width of the trajectory and predicted-path strips and the arrow shaft (m). Default 0.05.
marker_line_width: 0.05
# marker_body_alpha / marker_prediction_alpha: opacity 0..1 of the body and of the (fainter) predicted path.
#   Defaults 0.6 / 0.35.
marker_body_alpha: 0.6
marker_prediction_alpha: 0.35
