#pragma once
// Eigen <-> geometry_msgs conversions shared by the roscpp adapters.

#include <Eigen/Core>
#include <geometry_msgs/Point.h>

namespace map_tracking
{

inline Eigen::Vector3d toEigen(const geometry_msgs::Point& p)
{
  return Eigen::Vector3d(p.x, p.y, p.z);
}

inline geometry_msgs::Point toPoint(const Eigen::Vector3d& v)
{
  geometry_msgs::Point p;
  p.x = v.x();
  p.y = v.y();
  p.z = v.z();
  return p;
}

}  // namespace map_tracking
