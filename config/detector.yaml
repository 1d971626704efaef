# detector -- private parameters (~). Loaded by launch/detector.launch.
#
# Topics (relative to the node's private namespace):
#   ~rgbd         in   map_tracking/RGBDFrame   from the camera gate, which publishes <detector>/rgbd in its own
#                                              namespace: name the node <detector> (e.g. bbox_detector) in the
#                                              gate's namespace and the wiring needs no remap.
#   ~detections   out  map_tracking/Detections  one message per processed frame; header = the frame's image stamp
#                                              and colour optical frame; camera = the gate camera; detector = the
#                                              node name. Positions/covariances are in that optical frame.
#   ~debug_image  out  sensor_msgs/Image rgb8   annotated colour image, built only while someone subscribes.
#   /diagnostics  out  diagnostic_msgs/DiagnosticArray, every ~diagnostics_period: counters (frames received,
#                      superseded, bad, published; batches; detections dropped/flagged without depth; tf
#                      failures) and the last frame's timings in ms (preprocess, inference, postprocess, lift,
#                      crops, embed).

# --- CenterNet ---------------------------------------------------------------------------------------------
# model: backbone. mobilenetv2 (light CPU backbone; the package's own person detector), resdcn18
#   (BBox-ResNet-18 with deformable upsampling) or dla34 (BBox-/Pose-DLA-34), the official configurations.
#   This file: mobilenetv2 with the shipped weights below; without it the node takes resdcn18 (official).
model: mobilenetv2

# task: ctdet (boxes, 80 COCO classes for the official weights) or multi_pose (people with 17 COCO keypoints;
#   gives torso directions). Default: ctdet.
task: ctdet

# weights: checkpoint file (official layout {'epoch', 'state_dict'} or a plain state_dict); a relative path is
#   relative to the map_tracking package folder. REQUIRED: with no file the node stops at start-up and says which
#   file is missing and where to get it. This file: models/centernet_mobilenetv2_person.pth, the package's own
#   one-class (person) detector (README, "Our own weights": data, training command, AP). Official files come
#   from the CenterNet model zoo (github.com/xingyizhou/CenterNet, readme/MODEL_ZOO.md): ctdet_coco_resdcn18.pth
#   (model resdcn18, task ctdet), ctdet_coco_dla_2x.pth (dla34, ctdet), multi_pose_dla_3x.pth (dla34,
#   multi_pose). The number of classes and their names come from the file (80 COCO classes for the official
#   ctdet files, 'person' for ours).
#   "random": random initialisation (seeded by ~seed) -- for tests and benchmarks ONLY, the detections are
#   meaningless.
weights: models/centernet_mobilenetv2_person.pth

# seed: torch seed of the random initialisation with weights: random. Default: 0.
seed: 0

# input_size: network input side in pixels (square, multiple of 32); frames are affine-resized into it keeping
#   their aspect ratio, as the official code does. The official configurations use 512 (the default without
#   this file). This file: 384 (the shipped mobilenetv2 weights: chosen on the train sequences and simulator
#   renders, README).
input_size: 384

# score_threshold: detections below this score (0..1) are dropped. Default: 0.3 (the official CenterNet
#   demo's). This file: 0.5 (the shipped mobilenetv2 weights: benchmark_mot tune --detector on the train
#   sequences, docs/benchmark.md).
score_threshold: 0.5

# max_detections: top-K detections per frame before the threshold. Default: 100 (official K).
max_detections: 100

# flip_test: true runs each frame and its mirror image in one forward pass and averages their heatmaps (as
#   probabilities) and box sizes (multi_pose: and keypoints, left and right swapped), as the official CenterNet
#   --flip_test does. It doubles the frames the network sees, so about twice the inference time: for a GPU, or
#   a CPU with time to spare. On the train validation split it raised the shipped weights' AP (docs/detector.md).
#   Default: false.
flip_test: false

# labels: class names to keep, e.g. [person, chair] (COCO names for the official ctdet model); [] = all classes.
#   An unknown name stops the node with the list of the model's classes. Default: [].
labels: []

# device: cpu, cuda or cuda:N. Default: cpu.
device: cpu

# num_threads: torch CPU threads (process-wide). 0 = all cores. Default: 0.
num_threads: 0

# runtime: how the forward pass runs:
#   eager            plain PyTorch;
#   torchscript      torch.jit.trace + freeze, one trace per batch shape, made on the first batch of that shape
#                    (about 0.4-1.2 s once); with channels_last it halves mobilenetv2's CPU forward time at 384
#                    against eager (63 -> 31 ms per frame);
#   onnxruntime      the loaded weights exported to ONNX at start-up (a few seconds, once: the file is cached in
#                    $MAP_TRACKING_CACHE/onnx, default ~/.cache/map_tracking/onnx, keyed by the weights, the
#                    input size and the versions) and run by onnxruntime's CPU provider; the same detections as
#                    torch within rounding. The DCN models (resdcn18, dla34) use onnxruntime's DeformConv.
#                    CPU only (device cpu);
#   onnxruntime_int8 the int8 network made by `rosrun map_tracking quantize_detector` from the same weights
#                    (models/<weights name>.int8_<input_size>.onnx beside the weights file; it is checked to
#                    belong to ~weights and ~input_size); an approximation: its AP is in docs/runtime.md.
#   onnxruntime is not a Debian package: `make build` installs it into the workspace (docs/runtime.md; by hand
#   for a ~/catkin_ws). Where it is missing, or cannot run the model, the node says so once at start-up and
#   runs torchscript (onnxruntime_int8 without its int8 file: onnxruntime fp32). Speed of each:
#   bench_detector --runtime torchscript onnxruntime onnxruntime_int8 (docs/runtime.md). Default: torchscript
#   (the node without this file: onnxruntime may be absent). The yaml: onnxruntime, with the re-ID CNN in
#   onnxruntime too (embedder_runtime auto): 1.2-2.0x torchscript's Hz at 1-4 cameras (docs/runtime.md).
runtime: onnxruntime
# channels_last: NHWC memory format for the convolutions (faster with oneDNN on CPUs; torch runtimes only).
#   Default: true.
channels_last: true
# fp16: half-precision forward pass; CUDA only (the node stops with a clear error on cpu). Default: false.
fp16: false

# batch_timeout: seconds (wall clock) to gather frames from several cameras after the first one arrives; all
#   frames gathered run as ONE forward pass (see batch_early_close).
#   While waiting or running, a newer frame of the same camera replaces
#   the older one (counted as superseded), so nothing queues up. 0 = run what is there at once. Default: 0.05.
batch_timeout: 0.05
# batch_early_close: true = the window closes as soon as every streaming camera (one with a frame in the last
#   second) has a frame waiting, so waiting never adds latency beyond the slowest camera (one camera: no wait);
#   false = always wait the full batch_timeout. Default: true.
batch_early_close: true

# --- 3D lift -----------------------------------------------------------------------------------------------
# The 3D position of a box is the back-projection (colour K) of the box centre at the median of the valid depth
# in a square around the centre. Depth: 16UC1 mm with 0 invalid, 32FC1 m with NaN invalid. Unregistered depth
# (depth frame_id != colour frame_id) goes through depth_info K and the colour->depth transform from tf at the
# frame stamp (a frame is dropped when tf has none within ~tf_timeout).

# depth_window: side of the depth square as a fraction of min(box width, box height). Default: 0.2.
depth_window: 0.2
# depth_window_min / depth_window_max: clamp of that side in pixels (made odd). Defaults: 3 / 31.
depth_window_min: 3
depth_window_max: 31
# keypoint_window: side in pixels of the depth square of each keypoint. Default: 5.
keypoint_window: 5
# min_depth / max_depth: valid depth range in metres; other values count as invalid. Defaults: 0.1 / 20.0.
min_depth: 0.1
max_depth: 20.0

# drop_without_depth: true = a detection without valid depth in its square is dropped (and counted);
#   false = it is published flagged: position (0, 0, 0) with the unknown covariance (-1 on the diagonal, 0
#   elsewhere). A position is never made up. Default: true.
drop_without_depth: true

# ---- Monocular ground-plane lift (cameras without depth) ----------------------------------------------------
# lift_mode: depth = the median depth around the box centre (above; a frame without depth is dropped);
#   ground_plane = every detection's foot point (bottom centre of its box) where its viewing ray meets the floor,
#   depth ignored; auto = depth where the frame has a depth image, the ground plane where it has none (the gate
#   sends an empty depth image for a camera configured with depth: ""). The floor is the z = 0 plane of
#   ground_frame, looked up in tf at the image stamp (a failed lookup drops the frame: throttled warning,
#   counted in tf_failures and frames_bad). The position is the body centre ground_body_height above the foot
#   point; its covariance propagates the foot pixel's noise through the ray-plane intersection (it grows with
#   distance) plus ground_height_sigma along the floor normal. A box whose foot ray misses the floor in front
#   of the camera, or meets it beyond ground_max_range, has no position (drop_without_depth decides).
#   Default: depth.
lift_mode: depth
# ground_frame: tf frame whose z = 0 plane is the floor (base_footprint on REP 105 robots). Default: base_footprint.
ground_frame: base_footprint
# ground_body_height: m from the foot point up to the reported position (the torso the depth lift measures), >= 0.
#   Default 0.9.
ground_body_height: 0.9
# ground_height_sigma: std (m) of that height, > 0. Default 0.15.
ground_height_sigma: 0.15
# ground_pixel_sigma / ground_pixel_sigma_rel: the foot pixel's noise, ground_pixel_sigma (px, > 0) +
#   ground_pixel_sigma_rel (>= 0) x box height (px). Defaults 2.0 and 0.02.
ground_pixel_sigma: 2.0
ground_pixel_sigma_rel: 0.02
# ground_max_range: m; foot points farther from the camera have no position (near the horizon a pixel spans
#   metres), > 0. Default 30.
ground_max_range: 30.0

# Depth noise model of position_covariance: sigma_z = depth_noise_a + depth_noise_b * z^2 (m, z in m); the image
#   position (box centre / keypoint) has pixel_sigma pixels of noise, i.e. a lateral noise of
#   pixel_sigma * z / f metres. Both are propagated through the back-projection Jacobian (full 3x3 covariance).
#   Defaults 0.005 m, 0.0025 1/m (about 1 cm at 1.4 m, 2.8 cm at 3 m: RealSense D4xx order), 2 px.
depth_noise_a: 0.005
depth_noise_b: 0.0025
pixel_sigma: 2.0

# --- pose ----------------------------------------------------------------------------------------------------
# keypoint_score_threshold: keypoints at or above this score are lifted and used for the torso direction;
#   the others are published with valid: false. Default: 0.3.
keypoint_score_threshold: 0.3
# up_frame: tf frame whose +z axis is "up" (e.g. base_link or map), looked up at the frame stamp to make the
#   torso direction horizontal. "" = the camera is level: up is -y of the optical frame. When the lookup fails
#   the frame is still processed with -y (throttled warning, counted in tf_failures). Default: "".
up_frame: ""
# tf_timeout: longest wait (s) for a tf lookup (extrinsic, up_frame). Default: 0.05.
tf_timeout: 0.05

# --- crops and embeddings -------------------------------------------------------------------------------------
# crop_size: [width, height] in pixels of the rgb8 crop in each Detection; [0, 0] = no crops. Default: [64, 128].
crop_size: [64, 128]
# embedder: appearance embedding per detection. histogram (weight-free: HSV histograms of the upper and lower
#   crop halves, 256-d), cnn (the DeepSORT-style re-ID CNN, 128-d, needs ~embedder_weights), fused (both side
#   by side, 384-d, the cosine distance is the mean of the two; needs ~embedder_weights) or none (empty
#   embedding: the tracker associates on motion only). Default: histogram (no weights). The yaml: cnn, the
#   embedder config/tracker.yaml's appearance thresholds were tuned with and every figure of the README runs
#   (benchmark, trials, demo). Train objective with tracker.yaml's values: cnn 0.736, fused 0.713, histogram
#   0.683 (0.722 with values tuned for it); docs/benchmark.md.
embedder: cnn
# embedder_weights: weights file of the cnn / fused embedder (relative: to the package), e.g. models/reid_mot.pt; a
#   missing file stops the node. Default: "".
embedder_weights: models/reid_mot.pt
# embedder_runtime: how the re-ID CNN (cnn, fused) runs: torch, onnxruntime (exported and cached like the
#   detector's, the same embeddings within 1e-5; 2.5-3x faster on the CPU: docs/runtime.md) or auto (onnxruntime
#   when ~runtime is onnxruntime or onnxruntime_int8 on the CPU, else torch). Without onnxruntime the node says so
#   once and runs torch. Default: auto.
embedder_runtime: auto

# diagnostics_period: seconds between /diagnostics messages. Default: 1.0.
diagnostics_period: 1.0

# max_image_pixels: most pixels (width x height) of the colour or the depth image of a frame, >= 1. A larger
#   frame is dropped with a warning and counted (frames_bad): decoding, the depth conversion and the crops take
#   time in proportion to the pixels, and only the transport limits a frame's size. camera_gate has the same cap.
#   Default: 16777216 (4096 x 4096, above any RGB-D camera).
max_image_pixels: 16777216
