#pragma once
// Conversions between the tracker core's plain structs (map_tracking/tracking/*.h) and the
// package's messages, for the `tracker` node. No node handle, no parameters: testable without a master.

#include <map_tracking/Detections.h>
#include <map_tracking/Track.h>
#include <map_tracking/Tracks.h>
#include <map_tracking/tracking/detection.h>
#include <map_tracking/tracking/track.h>

#include <cstddef>
#include <string>
#include <vector>

namespace map_tracking
{

/// Heading (yaw about z, rad) of an orientation given as the rotation of the frame's x axis onto
/// the facing direction: atan2 of the rotated x axis projected on the xy plane. Returns false when
/// the quaternion is not finite / zero, or the facing direction is within ~8 deg of vertical
/// (no meaningful heading).
bool yawFromQuaternion(const geometry_msgs::Quaternion& q, double& yaw);

/// A rotation by `yaw` about z.
geometry_msgs::Quaternion quaternionFromYaw(double yaw);

/// The batch the core expects for one Detections message: stamp (s) = header stamp - epoch (the
/// core's doubles keep ~0.2 us at absolute ROS times; relative to a recent epoch, nanoseconds), camera,
/// detector, and per detection label, score, position, covariance (row-major 3x3, -1 convention
/// kept), heading from the orientation (has_yaw when has_orientation and a heading exists),
/// embedding, and index = position in msg.detections.
/// The core's CameraView of a message's view; invalid (not used) when the message gives none (width or height
/// 0) or one that fails CameraView::validate().
tracking::CameraView toCameraView(const map_tracking::CameraView& msg);

tracking::DetectionBatch toDetectionBatch(const map_tracking::Detections& msg, const ros::Time& epoch = ros::Time());

/// The same for the detections at positions `keep` of msg.detections (index stays the message position).
tracking::DetectionBatch toDetectionBatch(const map_tracking::Detections& msg, const ros::Time& epoch,
                                          const std::vector<std::size_t>& keep);

/// Positions of the detections a message keeps under a cap of max_detections per message, in message order:
/// all of them when there are no more; otherwise the max_detections highest scores (NaN scores last, equal
/// scores by position), since a detector's best detections are the ones a cap must not cost.
std::vector<std::size_t> detectionsToKeep(const map_tracking::Detections& msg, std::size_t max_detections);

/// One Track message from a core state (covariance row-major 6x6, yaw as a quaternion about z).
map_tracking::Track toTrackMsg(const tracking::TrackState& state);

/// Tracks message: header (stamp, frame_id) and every state converted.
map_tracking::Tracks toTracksMsg(const std::vector<tracking::TrackState>& states, const ros::Time& stamp,
                                 const std::string& frame_id);

}  // namespace map_tracking
