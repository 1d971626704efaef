#include <map_tracking/tracking/track.h>

#include <cmath>

namespace map_tracking
{
namespace tracking
{

Track::Track(uint64_t id, const Detection& detection, const Eigen::Matrix3d& R,
             const std::vector<float>& unit_embedding, double yaw_variance, const KalmanFilter& kf,
             const TrackParams& params)
  : id_(id), label_(detection.label), params_(params), stamp_(detection.stamp),
    first_stamp_(detection.stamp), last_update_(detection.stamp), last_camera_(detection.camera),
    last_detector_(detection.detector)
{
  kf.initiate(detection.position, R, mean_, covariance_);
  if (params_.n_init <= 1 && !(params_.n_init_time > 0.0))
    status_ = TrackStatus::Confirmed;
  if (!unit_embedding.empty())
  {
    gallery_.configure(static_cast<int>(unit_embedding.size()), params_.nn_budget);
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
  yaw_.predict(dt, params_.yaw_process_noise);
  stamp_ = t;
}

void Track::update(const Detection& detection, const Eigen::Matrix3d& R,
                   const std::vector<float>& unit_embedding, double yaw_variance)
{
  KalmanFilter::update(mean_, covariance_, detection.position, R);
  ++hits_;
  last_update_ = std::max(last_update_, detection.stamp);
  last_camera_ = detection.camera;
  last_detector_ = detection.detector;
  if (status_ == TrackStatus::Tentative)
  {
    // In seconds: the same evidence at any frame rate (1e-6 s: stamps such as frame / fps round).
    const bool enough = params_.n_init_time > 0.0
                            ? hits_ >= 2 && last_update_ - first_stamp_ >= params_.n_init_time - 1e-6
                            : static_cast<int>(hits_) >= params_.n_init;
    if (enough)
      status_ = TrackStatus::Confirmed;
  }
  if (!unit_embedding.empty())
  {
    if (gallery_.dim() != static_cast<int>(unit_embedding.size()))
      gallery_.configure(static_cast<int>(unit_embedding.size()), params_.nn_budget);
    gallery_.add(unit_embedding.data());
  }
  if (detection.has_yaw)
    yaw_.update(detection.yaw, yaw_variance);
  addToHistory();
}

void Track::markMissed()
{
  if (status_ == TrackStatus::Tentative)
    status_ = TrackStatus::Deleted;
}

void Track::addToHistory()
{
  if (params_.history_length == 0)
    return;
  if (!history_.empty() && history_.back().first == stamp_)
    history_.back().second = mean_.head<3>();  // a second camera at the same stamp: refine
  else
    history_.emplace_back(stamp_, mean_.head<3>());
  while (history_.size() > params_.history_length)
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
    yaw.predict(t - stamp_, params_.yaw_process_noise);
    stamp = t;
  }
  s.stamp = stamp;
  s.position = mean.head<3>();
  s.velocity = mean.tail<3>();
  s.covariance = covariance;
  s.has_orientation = yaw.initialized && yaw.variance < params_.max_yaw_std * params_.max_yaw_std;
  s.yaw = yaw.yaw;
  s.yaw_variance = yaw.variance;
  s.hits = hits_;
  s.age = stamp - first_stamp_;
  s.time_since_update = stamp - last_update_;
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
