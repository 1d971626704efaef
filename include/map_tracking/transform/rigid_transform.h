#pragma once
// ROS-free geometry of the map-frame transformer: a rigid transform (rotation + translation) that
// maps points, 3x3 position covariances and orientations from a source frame (a camera optical
// frame) into a target frame (the tracking frame, e.g. "map"). Links only Eigen; the ROS adapter
// (map_tracking/ros/map_transformer.h) fills it from a tf2 lookup at the image stamp.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace map_tracking
{
namespace transform
{

/// Variance value that marks an unknown dimension of a position covariance (spencer_tracking_msgs
/// convention, see msg/Detection.msg): -1 on the diagonal, every other entry of that row/column 0.
constexpr double kUnknownVariance = -1.0;

/// True when all three components are finite (no NaN, no infinity).
bool isFinite(const Eigen::Vector3d& v);

/// A rigid transform T = (R, t) with p_target = R * p_source + t, e.g. the pose of the source frame
/// in the target frame as tf2 returns it from lookupTransform(target, source, stamp).
class RigidTransform
{
public:
  /// Identity.
  RigidTransform();

  /// `rotation` is normalised here; throws std::invalid_argument when it is not finite or its norm
  /// is below 1e-9 (no rotation), or when `translation` is not finite.
  RigidTransform(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);

  /// p_target = R p + t (metres).
  Eigen::Vector3d point(const Eigen::Vector3d& p) const;

  /// v_target = R v: a direction or velocity (no translation).
  Eigen::Vector3d vector(const Eigen::Vector3d& v) const;

  /// C_target = R C R^T for a covariance C of a point in the source frame (m^2). A translation
  /// does not change a covariance.
  ///
  /// Unknown dimensions (kUnknownVariance on the diagonal) are handled conservatively: the known
  /// part is rotated as above, and every target axis that receives any contribution from an
  /// unknown source axis (|R(i, j)|^2 > `mix_tolerance` for an unknown j) becomes unknown itself
  /// (its row and column 0, its diagonal kUnknownVariance). A rotation that maps the unknown axis
  /// onto one target axis therefore keeps exactly one unknown dimension.
  Eigen::Matrix3d covariance(const Eigen::Matrix3d& c, double mix_tolerance = 1e-6) const;

  /// q_target = R q: an orientation given as a rotation of the source frame's axes, expressed in
  /// the target frame. The result is normalised.
  Eigen::Quaterniond orientation(const Eigen::Quaterniond& q) const;

  /// The inverse transform (target -> source).
  RigidTransform inverse() const;

  /// Composition: (*this * other)(p) = this->point(other.point(p)).
  RigidTransform operator*(const RigidTransform& other) const;

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  const Eigen::Matrix3d& rotationMatrix() const { return rotation_matrix_; }
  const Eigen::Vector3d& translation() const { return translation_; }

private:
  Eigen::Quaterniond rotation_;
  Eigen::Matrix3d rotation_matrix_;
  Eigen::Vector3d translation_;
};

}  // namespace transform
}  // namespace map_tracking
