# benchmark_mot -- configuration of the real-data benchmark (rosrun map_tracking benchmark_mot; docs/benchmark.md).
# Not a node: read once by the command (--config). Relative paths: calibration paths are relative to the data
# folder (--data, $MAP_TRACKING_DATA or ../shared/data), weights relative to the package root.
#
# The tracker's values are NOT here: every row runs config/tracker.yaml, the tracker node's own file (a
# `tracker:` or `online:` section is refused). What is here describes the detections and the cameras of the
# data sets, and how the rows are scored. Values marked "train" were chosen on the train sequences only
# (`benchmark_mot tune`); PETS09-S2L1 and TUD-Stadtmitte are held out and never looked at to choose anything.

# ---- Held-out sequences (folders under DATA/mot) --------------------------------------------------------------
# ground: the camera model (a Tsai .xml, a homography or OpenCV camera .yaml/.json, or fit_gt: a homography
#   fitted to the ground truth's world columns, RANSAC threshold ransac_threshold m).
# tracking_area: optional [x_min, x_max, y_min, y_max] (m): the rows are also scored with ground truth and tracks
#   cut to it (the cut the PETS 2009 3D evaluations make).
sequences:
  PETS09-S2L1:
    ground: calibration/pets2009/View_001.xml
    tracking_area: [-14.0696, 4.9813, -14.274, 1.7335]
  TUD-Stadtmitte:
    ground: fit_gt
    ransac_threshold: 0.5

# ---- Scoring ------------------------------------------------------------------------------------------------
# max_distance: a track matches a ground-truth person within this distance on the ground (m), > 0. Default 1
#   (the 3D MOT 2015 benchmark).
max_distance: 1.0
# world_gt: ground-truth rows of the world metrics: all (every row of gt.txt) or devkit (conf = 0 rows dropped).
#   The 2D IoU metrics always use the devkit filtering. Default all.
world_gt: all

# ---- Detections ---------------------------------------------------------------------------------------------
# min_score per detection source: detections below it are dropped before the tracker (the source's floor, in its
#   own score units). public: the sequences' det/det.txt (MOT15 ACF, scores about 0..120); sort_frcnn: SORT's
#   Faster R-CNN detections (0.5..1); ours: our CenterNet detector (0..1). Train: public 10, sort_frcnn 0.7,
#   ours 0.5 (benchmark_mot tune --detector for ours; rerun it when the weights change; config/detector.yaml's
#   score_threshold is the same, so that these rows are what the robot runs).
min_score:
  public: 10.0
  sort_frcnn: 0.7
  ours: 0.5
# score_scale per detection source: the tracker sees min(1, score * score_scale), so that its
#   new_track_min_score (0..1, config/tracker.yaml) means one confidence for every source. > 0; default 1.
#   public: 0.01 (ACF scores reach about 100 for a clear person).
score_scale:
  public: 0.01
  sort_frcnn: 1.0
  ours: 1.0

# ---- Appearance ---------------------------------------------------------------------------------------------
# embedder: cnn (models/reid_mot.pt, the re-ID CNN trained on the train sequences; what config/detector.yaml
#   runs), histogram or fused (both; cosine distance = the mean of the two). Train: cnn (docs/benchmark.md).
embedder: cnn
reid_weights: models/reid_mot.pt

# ---- Our detector (the "ours online + our detector" rows; --no-detector skips them) -------------------------
detector:
  model: mobilenetv2
  weights: models/centernet_mobilenetv2_person.pth
  input_size: 384          # config/detector.yaml's value for these weights
  score_threshold: 0.05    # decode threshold; min_score.ours filters afterwards
  flip_test: false         # config/detector.yaml's ~flip_test

# ---- Ground-plane positions (benchmark.mot_benchmark.RunConfig) ----------------------------------------------
run:
  # Foot-point pixel noise: pixel_sigma + pixel_sigma_rel * box height (px), propagated through the camera
  # model's Jacobian: a box's bottom edge is off by a few pixels, more for big (near) boxes. Train: 2 and 0.02.
  pixel_sigma: 2.0
  pixel_sigma_rel: 0.02
  # std of the fixed height z = 0 (m) > 0: a 3D tracker needs a finite z variance. Default 0.1.
  sigma_z: 0.1
  # views: each batch carries the camera's view (tracking.CameraView from the camera model) where the model has
  #   one, for the tracker's visibility rules (tracker.h step 6), as the detector node's batches do. Default true.
  views: true
  # Implied-height gate (mot_benchmark.gate_heights): a box whose implied person height is above max m is dropped;
  # one below min is lifted by its head at person_height (short_boxes: head) or dropped (drop). null = off
  # (train: off).
  height_range: null
  short_boxes: head
  person_height: 1.7          # m, the head lift's height prior
  person_height_sigma: 0.1    # m

# ---- Wildtrack (benchmark.wildtrack.WildtrackConfig) --------------------------------------------------------
# No train split of Wildtrack exists: config/tracker.yaml's values with reasoned pixel noise.
wildtrack:
  pixel_sigma: 3.0          # px, HD (1920 x 1080) annotated boxes
  pixel_sigma_rel: 0.02
  sigma_z: 0.1
  max_range: 60.0           # m from the grid origin; farther foot points (near a horizon) are dropped
  merge_distance: 1.0       # m, per-camera tracks merged afterwards: mean distance over common frames
  merge_min_overlap: 2      # frames the two tracks must coexist
  tracker: {}               # TrackerConfig values replacing config/tracker.yaml's (none)
