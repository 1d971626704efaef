# One synchronised colour + depth pair from one RGB-D camera, as the camera gate forwards it
# to a detector (topic <detector>/rgbd).
#
# Depth is registered to colour (same pixel grid, same intrinsics) when depth.header.frame_id equals
# color.header.frame_id; otherwise the detector maps colour pixels into depth through depth_info and
# the colour->depth extrinsic from tf.

# stamp: capture time of the colour image; frame_id: the colour camera's optical frame
# (x right, y down, z forward).
Header header

# Camera name as configured in the gate's ~cameras parameter (e.g. "front").
string camera

# Colour image: encoding rgb8 or bgr8.
sensor_msgs/Image color

# Depth image: encoding 16UC1 (millimetres, 0 = invalid) or 32FC1 (metres, NaN = invalid), as
# image_geometry / depth_image_proc define them. Empty (width = height = 0, encoding "", no data) for a camera
# without depth (gate ~cameras/<name>/depth: ""); a detector with ~lift_mode ground_plane or auto lifts such
# frames onto the floor.
sensor_msgs/Image depth

# Intrinsics of the colour image (K, D, P in colour pixels).
sensor_msgs/CameraInfo color_info

# Intrinsics of the depth image. Equal to color_info when depth is registered to colour.
sensor_msgs/CameraInfo depth_info
