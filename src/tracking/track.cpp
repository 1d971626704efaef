#include <map_tracking/tracking/track.h>

#include <algorithm>
#include <cmath>

namespace map_tracking
{
namespace tracking
{

Track::Track(uint64_t id, const Detection& detection, const Eigen::Matrix3d& R,
             const std::vector<float>& unit_embedding, double yaw_variance, const KalmanFilter& kf,
             const TrackConfig& config)
  : id_(id), label_(detection.label), config_(config), stamp_(detection.stamp),
    first_stamp_(detection.stamp), last_update_(detection.stamp), last_camera_(detection.camera),
    last_detector_(detection.detector)
{
  first_position_ = detection.position;
  kf.initiate(detection.position, R, mean_, covariance_);
  rememberUpdate(detection.position);
  if (config_.n_init <= 1 && !(config_.n_init_time > 0.0))
    status_ = TrackStatus::Confirmed;
  if (!unit_embedding.empty())
  {
    gallery_.configure(static_cast<int>(unit_embedding.size()), config_.nn_budget);
    gallery_.add(unit_embedding.data());
  }
  if (detection.has_yaw)
    yaw_.update(detection.yaw, yaw_variance);
  addToHistory();
}

void Track::predict(const KalmanFilter& kf, double t)
{
  const double dt = t - stamp_;
  if (!(dt > 0.0))
    return;
  kf.predict(mean_, covariance_, dt);
  yaw_.predict(dt, config_.yaw_process_noise);
  stamp_ = t;
}

void Track::update(const KalmanFilter& kf, const Detection& detection, const Eigen::Matrix3d& R,
                   const std::vector<float>& unit_embedding, double yaw_variance)
{
  if (config_.reupdate_min_gap > 0.0 && detection.stamp - last_update_ >= config_.reupdate_min_gap - 1e-9)
    reupdateAlongGap(kf, detection.position, R);
  KalmanFilter::update(mean_, covariance_, detection.position, R);
  registerHit(detection, unit_embedding, yaw_variance);
}

void Track::recover(const KalmanFilter& kf, const Detection& detection, const Eigen::Matrix3d& R,
                    const std::vector<float>& unit_embedding, double yaw_variance)
{
  // The prediction that the gate rejected was wrong (the person turned or stopped): restart the filter at
  // the detection with a new track's uncertainty, keeping the velocity's mean as its best guess.
  const Eigen::Vector3d velocity = mean_.tail<3>();
  kf.initiate(detection.position, R, mean_, covariance_);
  mean_.tail<3>() = velocity;
  registerHit(detection, unit_embedding, yaw_variance);
}

void Track::registerHit(const Detection& detection, const std::vector<float>& unit_embedding, double yaw_variance)
{
  rememberUpdate(detection.position);
  miss_penalty_ = 0.0;
  ++hits_;
  last_update_ = std::max(last_update_, detection.stamp);
  last_camera_ = detection.camera;
  last_detector_ = detection.detector;
  if (status_ == TrackStatus::Tentative)
  {
    // Both: n_init hits (no confirmation from a few frames of clutter however many cameras run) and, in
    // seconds, the same evidence at any frame rate (1e-6 s: stamps such as frame / fps round).
    const bool enough = static_cast<int>(hits_) >= config_.n_init &&
                        (!(config_.n_init_time > 0.0) ||
                         (hits_ >= 2 && last_update_ - first_stamp_ >= config_.n_init_time - 1e-6));
    if (enough)
      status_ = TrackStatus::Confirmed;
  }
  if (!unit_embedding.empty())
  {
    if (gallery_.dim() != static_cast<int>(unit_embedding.size()))
      gallery_.configure(static_cast<int>(unit_embedding.size()), config_.nn_budget);
    gallery_.add(unit_embedding.data());
  }
  if (detection.has_yaw)
    yaw_.update(detection.yaw, yaw_variance);
  addToHistory();
}

void Track::rememberUpdate(const Eigen::Vector3d& detection)
{
  update_mean_ = mean_;
  update_covariance_ = covariance_;
  last_detection_ = detection;
  last_update_position_ = mean_.head<3>();
}

void Track::reupdateAlongGap(const KalmanFilter& kf, const Eigen::Vector3d& z, const Eigen::Matrix3d& R)
{
  // Virtual detections every kStep seconds on the straight line from the last detection to z,
  // filtered from the state after the last update: the coasted prediction (a velocity that went
  // on while the object turned or stopped) is replaced by one that follows what was observed.
  constexpr double kStep = 0.1;
  constexpr int kMaxSteps = 100;
  const double t0 = last_update_;
  const double t1 = stamp_;
  const double gap = t1 - t0;
  if (!(gap > 0.0))
    return;
  const int n = std::min(kMaxSteps, std::max(1, static_cast<int>(std::ceil(gap / kStep - 1e-9))));
  mean_ = update_mean_;
  covariance_ = update_covariance_;
  for (int k = 1; k < n; ++k)
  {
    const double w = static_cast<double>(k) / n;
    kf.predict(mean_, covariance_, gap / n);
    KalmanFilter::update(mean_, covariance_, last_detection_ + w * (z - last_detection_), R);
  }
  kf.predict(mean_, covariance_, t1 - (t0 + gap * (n - 1) / n));
}

bool Track::isCoastingAt(double t) const
{
  if (!(t - last_update_ > config_.coast_after))
    return false;
  const bool missed = missedSinceUpdate() && t - first_miss_ >= config_.coast_after;
  return missed || t - last_update_ > config_.coast_after + kSilentSource;
}

void Track::continueIdentityOf(uint64_t id, double first_stamp, uint32_t hits)
{
  id_ = id;
  first_stamp_ = std::min(first_stamp_, first_stamp);
  hits_ += hits;
}

void Track::markMissed()
{
  if (status_ == TrackStatus::Tentative)
    status_ = TrackStatus::Deleted;
}

void Track::addToHistory()
{
  if (config_.history_length == 0)
    return;
  if (!history_.empty() && history_.back().first == stamp_)
    history_.back().second = mean_.head<3>();  // a second camera at the same stamp: refine
  else
    history_.emplace_back(stamp_, mean_.head<3>());
  while (history_.size() > config_.history_length)
    history_.pop_front();
}

TrackState Track::stateAt(const KalmanFilter& kf, double t) const
{
  TrackState s;
  s.id = id_;
  s.label = label_;
  s.status = status_;
  StateVector mean = mean_;
  StateCovariance covariance = covariance_;
  YawFilter yaw = yaw_;
  double stamp = stamp_;
  if (t > stamp_)
  {
    kf.predict(mean, covariance, t - stamp_);
    yaw.predict(t - stamp_, config_.yaw_process_noise);
    stamp = t;
  }
  s.stamp = stamp;
  s.position = mean.head<3>();
  s.velocity = mean.tail<3>();
  s.covariance = covariance;
  s.has_orientation = yaw.initialized && yaw.variance < config_.max_yaw_std * config_.max_yaw_std;
  s.yaw = yaw.yaw;
  s.yaw_variance = yaw.variance;
  s.hits = hits_;
  s.age = stamp - first_stamp_;
  s.time_since_update = stamp - last_update_;
  if (status_ == TrackStatus::Confirmed && isCoastingAt(stamp))
    s.status = TrackStatus::Coasting;
  s.last_camera = last_camera_;
  s.last_detector = last_detector_;
  s.history.reserve(history_.size());
  s.history_stamps.reserve(history_.size());
  for (const auto& h : history_)
  {
    s.history_stamps.push_back(h.first);
    s.history.push_back(h.second);
  }
  return s;
}

}  // namespace tracking
}  // namespace map_tracking
