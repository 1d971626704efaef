# people_costmap -- private parameters (~). Loaded by launch/people_costmap.launch.
# Every key is optional; the values below are the defaults. Read once at start-up; a wrong type or an
# out-of-range value stops the node with a FATAL message naming the key, the value and what is allowed.
#
# Topics (relative, resolved in the node's namespace; wire them with <remap>):
#   in:  tracks        (map_tracking/Tracks, e.g. from the tracker)
#        tf            frame -> robot_frame (rolling mode only: where the window is centred)
#   out: costmap       (nav_msgs/OccupancyGrid in `frame`, latched; costmap conventions below)
#        people_cloud  (sensor_msgs/PointCloud2, fields x y z float32, in `frame`: the current and predicted
#                       positions of the painted people, each with a ring of points on the body circle;
#                       a marking/clearing observation source for costmap_2d's obstacle layer)
#
# Cell values (nav_msgs/OccupancyGrid, int8): 0 = free (no person near: every cell inside the window is
# known), 1..inscribed_cost = graded people cost, lethal_cost = the current body of a recently seen person,
# -1 = unknown, used for the whole grid only while there is no information at all (no tracks message yet,
# or none for tracks_timeout s).

# ---- Timing --------------------------------------------------------------------------------------------
# publish_rate: grids per second (Hz, ROS time: sim time works), 0 < rate <= 100. Default 10.
publish_rate: 10.0
# hold_time: a tracks message is used (predicted forward) for this long (s) when no newer one arrives, so
#   one late or lost tracks message makes no flicker. Tracks missing from a *received* message were deleted
#   by the tracker and clear at once (no ghosts). >= 0. Default 0.5.
hold_time: 0.5
# tracks_timeout: no tracks message for this long (s) -> the whole grid is -1 (unknown). >= hold_time.
#   Default 5.0.
tracks_timeout: 5.0

# ---- Grid ----------------------------------------------------------------------------------------------
# frame: the tracking frame the tracks must be in (the grid and the cloud are in it too). Tracks in another
#   frame are dropped with a throttled warning. "" = take the frame of the tracks. Default "map".
frame: map
# mode: "rolling" (a width x height window centred on robot_frame, origin snapped to the resolution) or
#   "fixed" (a map with lower-left corner origin_x, origin_y). A move_base global costmap needs "fixed"
#   (a static layer resizes its master when the origin changes). Default rolling.
mode: rolling
# robot_frame: the robot's frame, looked up in `frame` through tf (latest) for the rolling window; without
#   it the node keeps the last window, or publishes nothing before the first lookup. Default base_link.
robot_frame: base_link
# width, height: size of the window / map (m), resolution .. 4000 cells each. Defaults 10 x 10.
width: 10.0
height: 10.0
# resolution: cell size (m), > 0. Default 0.1.
resolution: 0.1
# origin_x, origin_y: fixed mode only, lower-left corner of the map in `frame` (m). Defaults 0, 0.
origin_x: 0.0
origin_y: 0.0

# ---- Which tracks --------------------------------------------------------------------------------------
# confirmed_only: paint only CONFIRMED tracks (tentative ones are often false positives). Default true.
confirmed_only: true
# labels: the track labels painted, e.g. [person]; [] = every label. Default [].
labels: []
# max_tracks: most tracks painted per grid, 1 .. 100000 (painting costs about 2 ms per track on every grid, at
#   publish_rate, while a tracks message is held). With more usable tracks in one message, the max_tracks nearest
#   to the window centre are painted and a warning says how many there were. Default 100 (a crowd of one person
#   per square metre in the default 10 x 10 m window).
max_tracks: 100
# max_time_since_update: tracks not updated for longer (s, including the age of the tracks message) are not
#   painted (the tracker deletes them at its max_age anyway). >= 0. Default 2.5.
max_time_since_update: 2.5

# ---- Prediction ----------------------------------------------------------------------------------------
# horizon: last prediction time (s), 0 .. 10 (0 = current positions only); constant velocity
#   p + v * tau from the track's state. Default 2.0.
horizon: 2.0
# time_step: time between painted predictions (s), > 0; keep time_step * walking speed below about
#   body_radius so the predicted path is continuous. Default 0.25.
time_step: 0.25

# ---- Shape of one person -------------------------------------------------------------------------------
# body_radius: disk painted at full strength around every predicted position (m), >= 0. Default 0.35.
body_radius: 0.35
# covariance_scale: the Gaussian fall-off outside the body uses the xy position covariance propagated with
#   the velocity covariance, Sigma(t) = P_pp + t (P_pv + P_vp) + t^2 P_vv, scaled by covariance_scale^2
#   (covariance spreading; > 1 = more cautious). > 0. Default 1.0.
covariance_scale: 1.0
# min_std, max_std: the eigenvalues of Sigma(t) are clipped to [min_std^2, max_std^2] (m); this also makes
#   a non-PSD covariance usable; a non-finite one is replaced by min_std (with a warning). max_std caps the
#   spread of uncertain predictions (a new track's velocity std of 1 m/s is 2 m at tau = 2 s): a planner
#   wants the likely path, not a hallway full of low cost. Defaults 0.05, 0.5.
min_std: 0.05
max_std: 0.5
# cutoff_sigmas: the fall-off is evaluated up to this Mahalanobis distance outside the body (0 beyond).
#   > 0. Default 2.5.
cutoff_sigmas: 2.5

# ---- Decay ---------------------------------------------------------------------------------------------
# prediction_decay_time: strength of a prediction tau s ahead is exp(-tau / T) (s); 0 = no decay.
#   Default 2.0 (at 2 s: 0.37).
prediction_decay_time: 2.0
# staleness_decay_time: strength is also exp(-(time_since_update + age of the message) / T) (s), so a coasting
#   track (missed detections) fades smoothly instead of switching off; 0 = no decay. Default 1.0.
staleness_decay_time: 1.0

# ---- Cost values ---------------------------------------------------------------------------------------
# lethal_cost: value of the current body disk of a person seen within lethal_max_staleness s, 1 .. 100.
#   Default 100.
lethal_cost: 100
# inscribed_cost: value of strength 1 elsewhere; cell value = round(inscribed_cost * strength),
#   1 .. lethal_cost. Default 99.
inscribed_cost: 99
# lethal_max_staleness: see lethal_cost (s); < 0 = never lethal. Default 0.5.
lethal_max_staleness: 0.5
# mark_threshold, clear_threshold: hysteresis against flicker at the edges of a blob: a cell turns on when
#   its value reaches mark_threshold and stays on while it is >= clear_threshold; cells that are off are 0.
#   They also cut the long low tails of uncertain predictions (a velocity std of 1 m/s spreads a prediction
#   2 s ahead over max_std). 0 <= clear_threshold <= mark_threshold <= inscribed_cost. Defaults 10, 5.
mark_threshold: 10
clear_threshold: 5

# ---- people_cloud --------------------------------------------------------------------------------------
# cloud_horizon: predictions up to this time (s) go into the cloud (0 = current positions only). Default 1.0.
cloud_horizon: 1.0
# cloud_ring_points: points on the body circle around every cloud position (0 = the centre only), 0 .. 64.
#   Default 8.
cloud_ring_points: 8
# cloud_z: height of the cloud points (m); < 0 = the track's z. Keep it inside the obstacle layer's
#   min/max_obstacle_height. Default -1.
cloud_z: -1.0

# ---- Logging -------------------------------------------------------------------------------------------
# warn_throttle: seconds between repeated warnings of one kind (each kind of bad track, missing tf), so one kind
#   never hides another; a warning says how many of its kind were held back. Default 5.
warn_throttle: 5.0
