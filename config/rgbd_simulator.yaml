# rgbd_simulator -- private parameters (~). Loaded by launch/rgbd_simulator.launch.
# Every key is optional; a missing key keeps the default written here. An unknown key, or a value of the
# wrong type or range, stops the node with a message naming the key, the value and what is allowed.
# Frames: map (hallway centre, x along the hallway, y across, z up) -> odom -> base_link (x forward,
# z up) -> <camera>_link -> <camera>_color_optical_frame (x right, y down, z forward).

# --- time (node only) ------------------------------------------------------------------------------
# use_sim_time: true = the node drives time: it publishes /clock itself and steps the world at every
#   event, stamps are clock_start + sim time. Other nodes must then run with the global /use_sim_time
#   true: `roslaunch map_tracking rgbd_simulator.launch use_sim_time:=true` sets both. false = wall time:
#   stamps are wall time (the start time + sim time) and a camera that cannot keep up skips frames.
#   (/use_sim_time true with this false is refused: nobody would publish /clock.) Default: false.
use_sim_time: false
# rate_factor: sim time seconds per wall second, sim time only (1.0 = real time, 0.5 = half speed). Sim
#   time never skips frames: when rendering is slower than this allows, sim time simply runs slower (the
#   node logs the achieved factor every 10 s). Default: 1.0.
rate_factor: 1.0
# tf_rate: Hz of sim time, map -> odom -> base_link is also published at every camera frame. Default: 30.
tf_rate: 30.0
# clock_rate: Hz of sim time at which /clock advances between frames (sim time only). Default: 100.
clock_rate: 100.0
# clock_start: s, the /clock value at sim time 0 (ROS treats time 0 as "unset"). Default: 1.0.
clock_start: 1.0
# duration: s of sim time after which the node exits; 0 = run until shut down. Default: 0.
duration: 0.0
# visibility_threshold: a person counts as seen by a camera (in ground_truth's Track.last_camera, a
#   ','-joined list of camera names) when that camera's latest visible_fraction exceeds this. Default: 0.1.
visibility_threshold: 0.1

# --- simulator core (map_tracking.sim.simulator.SimConfig) -----------------------------------------
# seed: every random choice (people, appearances, noise, drift direction). Same seed = same images and
#   ground truth. Default: 0.
seed: 0

world:
  length: 14.0        # m, hallway along map x, centred on the map origin. Default: 14.0
  width: 5.0          # m, hallway across (map y), centred. Default: 5.0
  wall_height: 2.8    # m, walls and ceiling. Default: 2.8
  # Surfaces. Colours: [r, g, b], 0..255. The wall panels' shade alternates between 0.95 and
  #   0.95 - panel_contrast (0..0.95), the floor tiles' (a checker) between 1 and 1 - tile_contrast (0..1).
  wall_color: [196, 190, 172]     # Default: [196, 190, 172]
  floor_color: [120, 104, 86]     # Default: [120, 104, 86]
  ceiling_color: [225, 225, 228]  # Default: [225, 225, 228]
  panel_width: 1.2    # m, > 0. Default: 1.2
  panel_contrast: 0.1 # Default: 0.1
  tile_size: 0.6      # m, > 0. Default: 0.6
  tile_contrast: 0.2  # Default: 0.2

robot:
  # mode: parked (stays at start) or waypoints (drives start -> waypoints... -> start, in a loop, at
  #   speed, heading along each segment). Default: parked.
  mode: parked
  start: [0.0, 0.0, 0.0]    # x (m), y (m), yaw (rad) of base_link in map at t = 0. Default: [0, 0, 0]
  waypoints: []             # [[x, y], ...] in map (m), inside the hallway; waypoints mode only. Default: []
  speed: 0.4                # m/s along the path. Default: 0.4
  radius: 0.35              # m, people keep clear of this disc around base_link (model people). Default: 0.35

# cameras: a list (an overlay's list replaces this one); each entry is a map with a unique name and any
#   of these keys. A camera named front or back starts from the default front (shown) or back (the same
#   with x -0.2 and yaw pi) mount; any other name from x = y = 0, yaw 0. Topics are <name>/... (RealSense
#   names), frames <name>_link and <name>_color_optical_frame.
cameras:
  - name: front
    x: 0.2              # m, mount position of <name>_link on base_link. Default: 0.2 (back: -0.2)
    y: 0.0              # m. Default: 0
    z: 0.82             # m above the floor (the paper's 82 cm). Default: 0.82
    yaw: 0.0            # rad about base_link z (no roll). Default: 0 (back: pi)
    pitch: 0.0          # rad, > 0 looks down (e.g. a camera high on a wall); |pitch| + half the vertical
                        #   field of view < 80 deg. Rendered level on a larger virtual sensor and resampled
                        #   (render.py). Default: 0
    width: 640          # pixels. Default: 640
    height: 480         # pixels. Default: 480
    fx: 0.0             # pixels; 0 = from hfov_deg (fx = width / (2 tan(hfov / 2))). Default: 0
    fy: 0.0             # pixels; 0 = fx. Default: 0
    cx: 0.0             # pixels; 0 = (width - 1) / 2. Default: 0
    cy: 0.0             # pixels; 0 = (height - 1) / 2. Default: 0
    hfov_deg: 65.0      # degrees, horizontal field of view, used when fx is 0. Default: 65
    rate: 15.0          # Hz of sim time. Default: 15
    min_range: 0.3      # m, nearer depth reads 0. Default: 0.3
    max_range: 6.0      # m, farther depth reads 0; ground_truth_view lists people up to this depth. Default: 6
    depth_noise_a: 0.001    # m; depth noise sigma = a + b z^2 (z in m). Default: 0.001
    depth_noise_b: 0.0025   # 1/m. Default: 0.0025 (sigma 1 cm at 2 m, 4 cm at 4 m)
    hole_probability: 0.005       # per pixel, random zero readings. Default: 0.005
    edge_hole_probability: 0.3    # per pixel beside a depth jump > 0.25 m. Default: 0.3
    render_scale: 1.0   # 0 < s <= 1: ray-cast at s x resolution and upsample (nearest) to width x height;
                        #   noise, holes, K and boxes stay full resolution. 0.5 about halves the cost.
                        #   Default: 1.0
  - name: back
    x: -0.2
    yaw: 3.141592653589793
    width: 640
    height: 480
    rate: 15.0
    render_scale: 1.0

people:
  count: 4            # people in the hallway. Default: 4
  # source: auto = real trajectories when all train_sets are found under data_dir, else the built-in
  #   model; data = real trajectories or stop; model = the built-in social-force model (people walk to
  #   random goals at their own speed, keep clear of each other, the robot and the walls). Real tracks are
  #   rotated to run along the hallway, squeezed between the walls and played back and forth; they are not
  #   made to avoid each other. Default: auto.
  source: auto
  # data_dir: the trajectories folder; "" = $MAP_TRACKING_DATA/trajectories, else
  #   ../shared/data/trajectories relative to the repository. Default: "".
  data_dir: ""
  # train_sets: sub-folders of data_dir with an ETH/UCY obsmat.txt (2.5 Hz). Only train sets here: the
  #   held-out sets (eth/seq_hotel, ucy/students03, thor, trajnet) are for evaluation. Default below.
  train_sets: [eth/seq_eth, ucy/zara01, ucy/zara02]
  min_track_duration: 8.0   # s, shorter real tracks are not used. Default: 8
  speed_mean: 1.2           # m/s, model people's desired speed (per person, normal). Default: 1.2
  speed_std: 0.15           # m/s. Default: 0.15
  radius: 0.25              # m, body radius for avoidance and wall clearance. Default: 0.25
  height_range: [1.55, 1.95]    # m, each person's height is uniform in this range. Default: [1.55, 1.95]

# localization: odometry drifts from the true pose (drift_xy m/s in a seeded direction, drift_yaw rad/s);
#   the published map -> odom corrects it up to a localization error (white noise with standard deviations
#   noise_xy m and noise_yaw rad, redrawn every noise_period s). So tf map -> base_link = error * truth.
#   All zero: the tf tree gives the true pose. Ground truth (ground_truth, ground_truth_view) is always true.
localization:
  drift_xy: 0.01        # m/s. Default: 0.01
  drift_yaw: 0.001      # rad/s. Default: 0.001
  noise_xy: 0.02        # m. Default: 0.02
  noise_yaw: 0.005      # rad. Default: 0.005
  noise_period: 0.2     # s. Default: 0.2
