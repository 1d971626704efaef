// One track: filter state, life cycle (DeepSORT), appearance gallery and a short history.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <map_tracking/tracking/detection.h>
#include <map_tracking/tracking/kalman_filter.h>
#include <map_tracking/tracking/nn_matching.h>

namespace map_tracking
{
namespace tracking
{

/// DeepSORT life cycle. Tentative, Confirmed and Coasting equal map_tracking/Track's constants.
enum class TrackStatus : uint8_t
{
  Tentative = 0,  ///< fewer than n_init hits, or hits spanning < n_init_time s; deleted at its first miss
  Confirmed = 1,  ///< at least n_init hits; deleted after max_age seconds without an update
  /// Reported only (TrackState): a confirmed track missed for more than coast_after seconds (isCoastingAt).
  Coasting = 2,
  Deleted = 3,    ///< removed at the end of the update (never reported by the tracker)
};

/// What the tracker reports about one track, at one time (all that map_tracking/Track needs).
struct TrackState
{
  uint64_t id = 0;               ///< unique within one tracker instance, counted from 1, never reused
  std::string label;             ///< class name of its detections
  TrackStatus status = TrackStatus::Tentative;
  double stamp = 0.0;            ///< time (s) the state below refers to
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< m, tracking frame
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< m/s
  /// Covariance of (x, y, z, vx, vy, vz) (StateMembers order); m^2, m^2/s, (m/s)^2.
  StateCovariance covariance = StateCovariance::Identity();
  bool has_orientation = false;  ///< yaw valid (measured, and its std below max_yaw_std)
  double yaw = 0.0;              ///< rad about the frame's z axis
  double yaw_variance = 0.0;     ///< rad^2
  uint32_t hits = 0;             ///< associated detections so far
  double age = 0.0;              ///< s since the first detection, at `stamp`
  double time_since_update = 0.0;  ///< s since the last associated detection, at `stamp`
  std::string last_camera;       ///< camera of the last associated detection
  std::string last_detector;     ///< detector of the last associated detection
  /// Filtered positions after each update, oldest first, at most history_length of them, and
  /// their stamps (s).
  std::vector<Eigen::Vector3d> history;
  std::vector<double> history_stamps;
};

/// Everything a Track needs from the configuration: TrackerConfig::track. The field names are the
/// tracker's parameter names and the defaults config/tracker.yaml's values (a test checks).
struct TrackConfig
{
  int n_init = 3;  ///< hits to confirm a track (>= 1)
  /// s (>= 0); > 0: a tentative track is confirmed only once its n_init (and at least 2) hits also
  /// span n_init_time seconds (first to latest hit): three hits of two cameras at 30 Hz are 0.03 s,
  /// and a few frames of clutter seen by both must not become a person. It is still deleted at its
  /// first miss. 0: n_init hits alone.
  double n_init_time = 0.0;
  int nn_budget = 100;              ///< embeddings kept in the track's gallery (>= 1)
  std::size_t history_length = 50;  ///< positions kept for trajectories (>= 0)
  double yaw_process_noise = 0.5;   ///< rad/sqrt(s) (>= 0), random walk of the heading
  double max_yaw_std = 0.8;         ///< rad (> 0), heading reported while its std is below
  /// s (>= 0; a value >= the tracker's max_age never coasts): a confirmed track missed for longer
  /// than this is reported TrackStatus::Coasting -- held and predicted, not seen now (isCoastingAt;
  /// the output rule of tracker.h).
  double coast_after = 0.3;
  /// s (>= 0; 0 = off): an update after at least this long without one re-filters along the
  /// straight path from the last detection to the new one (OC-SORT's observation-centric re-update).
  double reupdate_min_gap = 0.0;
};

class Track
{
public:
  /// A new tentative track from its first (valid) detection. R is the floored measurement
  /// covariance; unit_embedding (may be empty) the normalised embedding.
  Track(uint64_t id, const Detection& detection, const Eigen::Matrix3d& R,
        const std::vector<float>& unit_embedding, double yaw_variance, const KalmanFilter& kf,
        const TrackConfig& config);

  /// Advances the state to time t (no-op when t <= stamp()).
  void predict(const KalmanFilter& kf, double t);

  /// Fuses a detection at the current stamp (predict() to its stamp first): Kalman update (after a
  /// gap of at least reupdate_min_gap, re-filtered from the last update along virtual detections
  /// on the straight path to this one), hit count, Tentative -> Confirmed after n_init hits that
  /// (with n_init_time > 0) span n_init_time seconds, gallery (when
  /// unit_embedding is not empty), heading and history.
  void update(const KalmanFilter& kf, const Detection& detection, const Eigen::Matrix3d& R,
              const std::vector<float>& unit_embedding, double yaw_variance);

  /// Fuses a detection that the gate rejected but that lies near the track's last detection
  /// (the tracker's observation-centric recovery): the filter restarts at the detection with a new
  /// track's covariance, the velocity's mean kept; the rest as update().
  void recover(const KalmanFilter& kf, const Detection& detection, const Eigen::Matrix3d& R,
               const std::vector<float>& unit_embedding, double yaw_variance);

  /// A batch from the source (camera and detector) that last updated this track did not
  /// contain it: a tentative track is deleted.
  void markMissed();

  /// Marks the track deleted.
  void markDeleted() { status_ = TrackStatus::Deleted; }

  /// A camera saw the track and missed it: it ages `seconds` more towards max_age.
  void addMissPenalty(double seconds) { miss_penalty_ += seconds; }
  /// A batch that should have contained the track did not (its source, or a camera that saw its
  /// place): the first such stamp since the last update starts the coasting clock.
  void markMissedAt(double t)
  {
    if (!missedSinceUpdate())
      first_miss_ = t;
  }
  /// Confirmed but not "here now" at time t: missed (markMissedAt) coast_after seconds ago or more,
  /// or not updated for coast_after plus kSilentSource seconds (no batch says anything: a camera
  /// or detector that stopped). A slow detector's next frame is waited for: at 2.5 Hz a person is
  /// not dropped between two of its frames.
  bool isCoastingAt(double t) const;
  /// Some batch has missed the track (markMissedAt) since its last update.
  bool missedSinceUpdate() const { return first_miss_ >= last_update_; }
  static constexpr double kSilentSource = 1.0;  ///< s
  /// Seconds of evidence against the track at time t: time since its last update plus the
  /// in-view miss penalty collected since then.
  double ageWithoutUpdate(double t) const { return t - last_update_ + miss_penalty_; }

  /// Re-identification: this track continues `other` (same object, seen again): it takes its
  /// id, its first stamp and its hits.
  void continueIdentityOf(uint64_t id, double first_stamp, uint32_t hits);

  /// The state at time t, predicted without changing the track (t may also be earlier than
  /// stamp(): the current state is then returned as is, with its own stamp).
  TrackState stateAt(const KalmanFilter& kf, double t) const;

  uint64_t id() const { return id_; }
  const std::string& label() const { return label_; }
  TrackStatus status() const { return status_; }
  bool isTentative() const { return status_ == TrackStatus::Tentative; }
  bool isConfirmed() const { return status_ == TrackStatus::Confirmed; }
  bool isDeleted() const { return status_ == TrackStatus::Deleted; }
  const StateVector& mean() const { return mean_; }
  const StateCovariance& covariance() const { return covariance_; }
  double stamp() const { return stamp_; }              ///< time of mean()/covariance()
  double lastUpdateStamp() const { return last_update_; }
  double firstStamp() const { return first_stamp_; }
  /// Filtered position right after the last update, and the first detection's position.
  const Eigen::Vector3d& lastUpdatePosition() const { return last_update_position_; }
  const Eigen::Vector3d& firstPosition() const { return first_position_; }
  /// Position of the last detection fused (the observation itself, not the filtered state).
  const Eigen::Vector3d& lastDetection() const { return last_detection_; }
  uint32_t hits() const { return hits_; }
  const std::string& lastCamera() const { return last_camera_; }
  const std::string& lastDetector() const { return last_detector_; }
  const AppearanceGallery& gallery() const { return gallery_; }
  const YawFilter& yawFilter() const { return yaw_; }

private:
  void addToHistory();
  void rememberUpdate(const Eigen::Vector3d& detection);
  /// What every fused detection does besides the filter: hits, confirmation, gallery, heading, history.
  void registerHit(const Detection& detection, const std::vector<float>& unit_embedding, double yaw_variance);
  void reupdateAlongGap(const KalmanFilter& kf, const Eigen::Vector3d& z, const Eigen::Matrix3d& R);

  uint64_t id_;
  std::string label_;
  TrackStatus status_ = TrackStatus::Tentative;
  TrackConfig config_;
  StateVector mean_;
  StateCovariance covariance_;
  YawFilter yaw_;
  double stamp_;
  double first_stamp_;
  double last_update_;
  double first_miss_ = -std::numeric_limits<double>::infinity();
  double miss_penalty_ = 0.0;
  // At the last update: the filter state (for the re-update after a gap) and the detection.
  StateVector update_mean_;
  StateCovariance update_covariance_;
  Eigen::Vector3d last_detection_;
  Eigen::Vector3d last_update_position_;
  Eigen::Vector3d first_position_;
  uint32_t hits_ = 1;
  std::string last_camera_;
  std::string last_detector_;
  AppearanceGallery gallery_;
  std::deque<std::pair<double, Eigen::Vector3d>> history_;
};

}  // namespace tracking
}  // namespace map_tracking
