// One detection in the tracking frame, and the batch of one detector in one camera frame.
// ROS-free: the tracker adapter fills these from map_tracking/Detections (already transformed
// into the tracking frame by map_transformer).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <map_tracking/tracking/camera_view.h>

namespace map_tracking
{
namespace tracking
{

/// One detected object. Plain data; validated by the tracker (validateDetection()).
struct Detection
{
  /// Capture time of the source image, seconds (any epoch, e.g. ROS time in s). When the
  /// detection is part of a DetectionBatch, the tracker overwrites it with the batch's stamp.
  double stamp = 0.0;
  /// Camera and detector names (the gate's names); overwritten from the batch like `stamp`.
  std::string camera;
  std::string detector;
  /// Class name, e.g. "person". Detections never match tracks of another label.
  std::string label;
  /// Detector confidence 0..1; below TrackerConfig::new_track_min_score the detection only
  /// continues confirmed tracks (ByteTrack's low-score association).
  float score = 1.0f;
  /// Position in the tracking frame (m).
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// Covariance of `position` (m^2), symmetric positive semi-definite. A diagonal entry of
  /// exactly -1 marks an unknown dimension (its row and column must otherwise be 0); the tracker
  /// then uses TrackerConfig::unknown_variance for it. Every direction is floored at
  /// TrackerConfig::measurement_noise_floor (std, m).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 0.01;
  /// Heading (yaw about the tracking frame's z axis, rad), valid when has_yaw is true.
  bool has_yaw = false;
  double yaw = 0.0;
  /// Variance of yaw (rad^2); <= 0 means "use TrackerConfig::yaw_measurement_std".
  double yaw_variance = 0.0;
  /// Appearance embedding (any norm > 0; the tracker normalises it). Empty: motion-only.
  /// All non-empty embeddings must have the same length (TrackerConfig::embedding_dim, or the
  /// first one seen when that is 0); others make the detection invalid.
  std::vector<float> embedding;
  /// Opaque index chosen by the caller (e.g. the position in the Detections message), echoed in
  /// DetectionOutcome so results can be mapped back.
  int64_t index = -1;
};

/// All detections of one detector in one camera frame, sharing a stamp.
struct DetectionBatch
{
  double stamp = 0.0;     ///< capture time (s)
  std::string camera;     ///< camera name
  std::string detector;   ///< detector name
  std::vector<Detection> detections;
  /// What the camera could see (optional: invalid by default; see camera_view.h).
  CameraView view;
};

/// Sanity bounds of validateDetection(): larger values are garbage, not measurements.
constexpr double kMaxCoordinate = 1e7;  ///< m, |x|, |y|, |z|
constexpr double kMaxVariance = 1e8;    ///< m^2, any covariance entry

/// Checks one detection. Returns an empty string when it is valid, else a short reason
/// ("position is not finite", "covariance is not positive semi-definite", "embedding has
/// length 64, expected 128", ...). expected_embedding_dim <= 0: any non-empty length is accepted.
std::string validateDetection(const Detection& detection, int expected_embedding_dim);

/// The measurement covariance the filter uses for a (valid) detection: unknown dimensions
/// (-1 diagonal) replaced by unknown_variance, then every eigenvalue raised to at least
/// floor_std^2.
Eigen::Matrix3d measurementCovariance(const Eigen::Matrix3d& covariance, double floor_std,
                                      double unknown_variance);

}  // namespace tracking
}  // namespace map_tracking
