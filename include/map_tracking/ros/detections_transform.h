#pragma once
// Message-level transform of map_tracking/Detections into another frame, on top of the ROS-free
// geometry in map_tracking/transform/rigid_transform.h. No node, no tf buffer: map_transformer
// looks the transform up and calls this; tests call it directly.

#include <geometry_msgs/Transform.h>
#include <map_tracking/Detections.h>

#include "map_tracking/transform/rigid_transform.h"

#include <cstddef>
#include <string>

namespace map_tracking
{

/// What transformDetections() had to drop or invalidate.
struct DetectionsTransformResult
{
  /// Detections removed because their position or covariance was not finite.
  std::size_t dropped_non_finite = 0;
  /// Valid keypoints whose position was not finite: marked invalid (position 0).
  std::size_t keypoints_invalidated = 0;
  /// Orientations that were not finite or had zero norm: has_orientation set false.
  std::size_t orientations_invalidated = 0;
};

/// tf2's geometry_msgs::Transform (pose of the source frame in the target frame) as a
/// RigidTransform. Throws std::invalid_argument for a non-finite or zero quaternion.
transform::RigidTransform toRigidTransform(const geometry_msgs::Transform& t);

/// Copies `in` into `out` with every geometric field expressed in `target_frame` through
/// `source_to_target` (p_target = R p_source + t):
///  - position: R p + t; position_covariance: R C R^T (unknown -1 dimensions kept conservatively,
///    see RigidTransform::covariance);
///  - orientation (when has_orientation): R q;
///  - keypoints: valid keypoint positions R p + t (invalid ones keep (0, 0, 0));
///  - header.frame_id = target_frame, header.stamp, camera, detector, labels, boxes, scores, crops
///    and embeddings unchanged.
/// Detections whose position or covariance is not finite are dropped (counted in the result).
DetectionsTransformResult transformDetections(const map_tracking::Detections& in,
                                              const transform::RigidTransform& source_to_target,
                                              const std::string& target_frame, map_tracking::Detections& out);

}  // namespace map_tracking
