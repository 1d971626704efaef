// A camera view shared by the gtests of the core: at 1 m above the origin, looking along +x of the tracking
// frame, 640 x 480, 90 deg horizontal field of view.
#pragma once

#include <map_tracking/tracking/camera_view.h>

namespace map_tracking
{
namespace tracking
{
namespace test
{
inline CameraView forwardCamera(double max_range = 8.0)
{
  CameraView v;
  v.valid = true;
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);  // optical x (right) = -y
  R.col(1) = Eigen::Vector3d(0, 0, -1);  // optical y (down) = -z
  R.col(2) = Eigen::Vector3d(1, 0, 0);   // optical z (forward) = +x
  v.camera_to_frame.linear() = R;
  v.camera_to_frame.translation() = Eigen::Vector3d(0, 0, 1.0);
  v.fx = v.fy = 320.0;
  v.cx = 320.0;
  v.cy = 240.0;
  v.width = 640;
  v.height = 480;
  v.max_range = max_range;
  return v;
}
}  // namespace test
}  // namespace tracking
}  // namespace map_tracking
