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
  out.view = in.view;
  if (in.view.width > 0 && in.view.height > 0)
  {
    const geometry_msgs::Pose& p = in.view.pose;
    const Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
    const Eigen::Vector3d position = toEigen(p.position);
    if (!transform::isFinite(position) || !std::isfinite(q.norm()) || q.norm() < 1e-9)
    {
      out.view.width = out.view.height = 0;  // a pose that cannot be used: no view rather than a wrong one
    }
    else
    {
      out.view.pose.position = toPoint(source_to_target.point(position));
      const Eigen::Quaterniond qt = source_to_target.orientation(q.normalized());
      out.view.pose.orientation.w = qt.w();
      out.view.pose.orientation.x = qt.x();
      out.view.pose.orientation.y = qt.y();
      out.view.pose.orientation.z = qt.z();
    }
  }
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
