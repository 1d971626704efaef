#include "map_tracking/transform/rigid_transform.h"

#include <cmath>
#include <stdexcept>

namespace map_tracking
{
namespace transform
{

bool isFinite(const Eigen::Vector3d& v)
{
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

RigidTransform::RigidTransform()
  : rotation_(Eigen::Quaterniond::Identity())
  , rotation_matrix_(Eigen::Matrix3d::Identity())
  , translation_(Eigen::Vector3d::Zero())
{
}

RigidTransform::RigidTransform(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
  : rotation_(rotation), translation_(translation)
{
  const double n = rotation.norm();
  if (!std::isfinite(n) || n < 1e-9)
  {
    throw std::invalid_argument("RigidTransform: rotation quaternion is not finite or has zero norm");
  }
  if (!isFinite(translation))
  {
    throw std::invalid_argument("RigidTransform: translation is not finite");
  }
  rotation_.normalize();
  rotation_matrix_ = rotation_.toRotationMatrix();
}

Eigen::Vector3d RigidTransform::point(const Eigen::Vector3d& p) const
{
  return rotation_matrix_ * p + translation_;
}

Eigen::Vector3d RigidTransform::vector(const Eigen::Vector3d& v) const
{
  return rotation_matrix_ * v;
}

Eigen::Matrix3d RigidTransform::covariance(const Eigen::Matrix3d& c, double mix_tolerance) const
{
  const Eigen::Matrix3d& r = rotation_matrix_;
  bool unknown_source[3];
  Eigen::Matrix3d known = c;
  bool any_unknown = false;
  for (int j = 0; j < 3; ++j)
  {
    // -1 marks unknown; any negative variance is meaningless, treat it the same way.
    unknown_source[j] = c(j, j) < 0.0;
    if (unknown_source[j])
    {
      any_unknown = true;
      known.row(j).setZero();
      known.col(j).setZero();
    }
  }
  Eigen::Matrix3d out = r * known * r.transpose();
  if (!any_unknown)
  {
    return out;
  }
  bool unknown_target[3] = {false, false, false};
  for (int i = 0; i < 3; ++i)
  {
    double mix = 0.0;
    for (int j = 0; j < 3; ++j)
    {
      if (unknown_source[j])
      {
        mix += r(i, j) * r(i, j);
      }
    }
    if (mix > mix_tolerance)
    {
      // Row/column i first, diagonal afterwards: a later row must not zero an earlier -1.
      out.row(i).setZero();
      out.col(i).setZero();
      unknown_target[i] = true;
    }
  }
  for (int i = 0; i < 3; ++i)
  {
    if (unknown_target[i])
    {
      out(i, i) = kUnknownVariance;
    }
  }
  return out;
}

Eigen::Quaterniond RigidTransform::orientation(const Eigen::Quaterniond& q) const
{
  return (rotation_ * q).normalized();
}

RigidTransform RigidTransform::inverse() const
{
  const Eigen::Quaterniond inv = rotation_.conjugate();
  return RigidTransform(inv, -(inv * translation_));
}

RigidTransform RigidTransform::operator*(const RigidTransform& other) const
{
  return RigidTransform(rotation_ * other.rotation_, rotation_ * other.translation_ + translation_);
}

}  // namespace transform
}  // namespace map_tracking
