// What one camera could see when it produced a batch: its pose in the tracking frame and a
// pinhole model of its image. The tracker uses it to tell a track the camera missed (it was in
// view and not hidden) from one it could not have seen (a blind spot, behind the robot).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace map_tracking
{
namespace tracking
{

struct CameraView
{
  /// False: the batch says nothing about what its camera saw (the tracker then uses the
  /// source-only miss rule of tracker.h step 6).
  bool valid = false;
  /// Pose of the camera's optical frame (z forward, x right, y down) in the tracking frame.
  Eigen::Isometry3d camera_to_frame = Eigen::Isometry3d::Identity();
  /// Pinhole intrinsics (px) and image size (px) of the detector's image.
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  int width = 0, height = 0;
  /// Depth range (m, along the optical axis) in which the detector finds objects.
  double min_range = 0.1;
  double max_range = std::numeric_limits<double>::infinity();

  /// Empty when usable (or not valid), else the first problem ("fx: ...").
  std::string validate() const;

  /// The point in the optical frame.
  Eigen::Vector3d toCamera(const Eigen::Vector3d& p) const { return camera_to_frame.inverse() * p; }

  /// True when p (tracking frame) lies within the depth range and projects into the image, at
  /// least margin_fraction of the width from its left and right edges (an object cut by the
  /// edge is often missed by a detector: that is not evidence of its absence).
  bool sees(const Eigen::Vector3d& p, double margin_fraction = 0.05) const;
};

/// True when p (tracking frame) is hidden from the camera by one of `occluders` (tracking
/// frame): an occluder at least depth_gap nearer along the optical axis whose horizontal bearing
/// from the camera is within the angle that half_width metres subtend at its depth.
bool occluded(const CameraView& view, const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& occluders,
              double half_width = 0.3, double depth_gap = 0.3);

}  // namespace tracking
}  // namespace map_tracking
