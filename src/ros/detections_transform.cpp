#include "map_tracking/ros/detections_transform.h"

#include "map_tracking/ros/eigen_conversions.h"

#include <cmath>

namespace map_tracking
{
namespace
{

bool finiteCovariance(const Detection::_position_covariance_type& c)
{
  for (double x : c)
  {
    if (!std::isfinite(x))
    {
      return false;
    }
  }
  return true;
}

}  // namespace

transform::RigidTransform toRigidTransform(const geometry_msgs::Transform& t)
{
  return transform::RigidTransform(Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z),
                                   Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z));
}

DetectionsTransformResult transformDetections(const map_tracking::Detections& in,
                                              const transform::RigidTransform& source_to_target,
                                              const std::string& target_frame, map_tracking::Detections& out)
{
  DetectionsTransformResult result;
  out.header = in.header;
  out.header.frame_id = target_frame;
  out.camera = in.camera;
  out.detector = in.detector;
  out.detections.clear();
  out.detections.reserve(in.detections.size());
  for (const auto& d : in.detections)
  {
    const Eigen::Vector3d p = toEigen(d.position);
    if (!transform::isFinite(p) || !finiteCovariance(d.position_covariance))
    {
      ++result.dropped_non_finite;
      continue;
    }
    out.detections.push_back(d);
    Detection& o = out.detections.back();
    o.position = toPoint(source_to_target.point(p));

    Eigen::Matrix3d c;
    for (int i = 0; i < 9; ++i)
    {
      c(i / 3, i % 3) = d.position_covariance[i];
    }
    const Eigen::Matrix3d ct = source_to_target.covariance(c);
    for (int i = 0; i < 9; ++i)
    {
      o.position_covariance[i] = ct(i / 3, i % 3);
    }

    if (d.has_orientation)
    {
      const Eigen::Quaterniond q(d.orientation.w, d.orientation.x, d.orientation.y, d.orientation.z);
      const double n = q.norm();
      if (!std::isfinite(n) || n < 1e-9)
      {
        o.has_orientation = false;
        o.orientation = geometry_msgs::Quaternion();
        o.orientation.w = 1.0;
        ++result.orientations_invalidated;
      }
      else
      {
        const Eigen::Quaterniond qt = source_to_target.orientation(q);
        o.orientation.w = qt.w();
        o.orientation.x = qt.x();
        o.orientation.y = qt.y();
        o.orientation.z = qt.z();
      }
    }

    for (auto& k : o.keypoints)
    {
      if (!k.valid)
      {
        continue;
      }
      const Eigen::Vector3d kp = toEigen(k.position);
      if (!transform::isFinite(kp))
      {
        k.valid = false;
        k.position = geometry_msgs::Point();
        ++result.keypoints_invalidated;
        continue;
      }
      k.position = toPoint(source_to_target.point(kp));
    }
  }
  return result;
}

}  // namespace map_tracking
