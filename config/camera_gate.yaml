# camera_gate -- private parameters (~). Loaded by launch/camera_gate.launch.
#
# cameras: map camera name -> input topics. Each key is optional and defaults to the realsense2_camera
#   names (with align_depth:=true) under the camera's namespace:
#     color:      <name>/color/image_raw                        (sensor_msgs/Image, rgb8 or bgr8)
#     depth:      <name>/aligned_depth_to_color/image_raw       (sensor_msgs/Image, 16UC1 mm or 32FC1 m)
#     color_info: <name>/color/camera_info                      (sensor_msgs/CameraInfo)
#     depth_info: <name>/aligned_depth_to_color/camera_info     (sensor_msgs/CameraInfo); "" when depth is
#                 registered to colour and has no info topic: color_info is then forwarded as depth_info.
#   depth: "" is a camera without depth (a plain colour camera): the gate subscribes to color and color_info
#   only and forwards an empty depth image (width = height = 0, no encoding) with color_info as depth_info; a
#   detector with ~lift_mode ground_plane or auto lifts its detections onto the floor.
#   Relative names resolve in the gate's namespace. A list of names, e.g. [front, back], takes all the
#   defaults (an empty map, front: {}, cannot be stored on the parameter server).
#   Subscriptions exist only while a camera has at least one connection.
cameras:
  front:
    color: front/color/image_raw
    depth: front/aligned_depth_to_color/image_raw
    color_info: front/color/camera_info
    depth_info: front/aligned_depth_to_color/camera_info
  back:
    color: back/color/image_raw
    depth: back/aligned_depth_to_color/image_raw
    color_info: back/color/camera_info
    depth_info: back/aligned_depth_to_color/camera_info

# detectors: names of the detectors the gate may feed. Frames of a connection are published as
#   map_tracking/RGBDFrame on <detector>/rgbd, relative to the gate's namespace (/bbox_detector/rgbd
#   when the gate runs in the root namespace).
detectors: [bbox_detector, pose_detector]

# connections: opened at start-up, so a robot launch needs no service call. Each entry is
#   {camera: NAME, detector: NAME}; an entry naming an unknown camera or detector stops the node.
#   Default: none.
connections: []

# sync: how colour, depth and camera info are paired: "exact" (identical stamps, as the RealSense
#   aligned-depth stream gives) or "approximate" (message_filters.ApproximateTimeSynchronizer).
#   Default: approximate.
sync: approximate

# slop: largest stamp difference (s) within one approximate-sync set. Default: 0.03 (half a 15 Hz period
#   is 0.033). Ignored for exact sync.
slop: 0.03

# queue_size: messages kept per input topic while waiting for a match. Default: 5.
queue_size: 5

# max_image_pixels: most pixels (width x height) of a colour or depth image, >= 1. A frame with a larger image is
#   dropped with a warning and counted on its connections, like any bad frame: every frame is serialised once per
#   detector and costs the detector time in proportion to its pixels, and only the transport limits its size.
#   Default: 16777216 (4096 x 4096, above any RGB-D camera).
max_image_pixels: 16777216
