#include "map_tracking/ros/tracker_conversions.h"

#include "map_tracking/ros/eigen_conversions.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace map_tracking
{

bool yawFromQuaternion(const geometry_msgs::Quaternion& q, double& yaw)
{
  const Eigen::Quaterniond e(q.w, q.x, q.y, q.z);
  const double n = e.norm();
  if (!std::isfinite(n) || n < 1e-9)
  {
    return false;
  }
  const Eigen::Vector3d facing = e.normalized() * Eigen::Vector3d::UnitX();
  const double horizontal = std::hypot(facing.x(), facing.y());
  if (horizontal < 0.14)  // sin(8 deg): facing (almost) straight up or down
  {
    return false;
  }
  yaw = std::atan2(facing.y(), facing.x());
  return true;
}

geometry_msgs::Quaternion quaternionFromYaw(double yaw)
{
  geometry_msgs::Quaternion q;
  q.w = std::cos(0.5 * yaw);
  q.x = 0.0;
  q.y = 0.0;
  q.z = std::sin(0.5 * yaw);
  return q;
}

std::vector<std::size_t> detectionsToKeep(const map_tracking::Detections& msg, std::size_t max_detections)
{
  std::vector<std::size_t> keep(msg.detections.size());
  for (std::size_t i = 0; i < keep.size(); ++i)
  {
    keep[i] = i;
  }
  if (keep.size() <= max_detections)
  {
    return keep;
  }
  // Highest score first, NaN last, ties by position; then back to message order.
  auto higher = [&msg](std::size_t a, std::size_t b) {
    const float sa = msg.detections[a].score;
    const float sb = msg.detections[b].score;
    const bool na = std::isnan(sa);
    const bool nb = std::isnan(sb);
    if (na != nb)
    {
      return nb;
    }
    if (!na && sa != sb)
    {
      return sa > sb;
    }
    return a < b;
  };
  std::nth_element(keep.begin(), keep.begin() + static_cast<std::ptrdiff_t>(max_detections), keep.end(), higher);
  keep.resize(max_detections);
  std::sort(keep.begin(), keep.end());
  return keep;
}

tracking::CameraView toCameraView(const map_tracking::CameraView& msg)
{
  tracking::CameraView v;
  if (msg.width == 0 || msg.height == 0)
  {
    return v;  // no view given
  }
  const Eigen::Quaterniond q(msg.pose.orientation.w, msg.pose.orientation.x, msg.pose.orientation.y,
                             msg.pose.orientation.z);
  if (!std::isfinite(q.norm()) || q.norm() < 1e-9)
  {
    return v;
  }
  v.valid = true;
  v.camera_to_frame.linear() = q.normalized().toRotationMatrix();
  v.camera_to_frame.translation() = toEigen(msg.pose.position);
  v.fx = msg.fx;
  v.fy = msg.fy;
  v.cx = msg.cx;
  v.cy = msg.cy;
  v.width = static_cast<int>(msg.width);
  v.height = static_cast<int>(msg.height);
  v.min_range = msg.min_range;
  v.max_range = msg.max_range;
  if (!v.validate().empty())
  {
    v.valid = false;  // a broken view says nothing rather than something wrong
  }
  return v;
}

tracking::DetectionBatch toDetectionBatch(const map_tracking::Detections& msg, const ros::Time& epoch)
{
  return toDetectionBatch(msg, epoch, detectionsToKeep(msg, msg.detections.size()));
}

tracking::DetectionBatch toDetectionBatch(const map_tracking::Detections& msg, const ros::Time& epoch,
                                          const std::vector<std::size_t>& keep)
{
  tracking::DetectionBatch batch;
  batch.stamp = (msg.header.stamp - epoch).toSec();
  batch.camera = msg.camera;
  batch.detector = msg.detector;
  batch.view = toCameraView(msg.view);
  batch.detections.resize(keep.size());
  for (std::size_t j = 0; j < keep.size(); ++j)
  {
    const std::size_t i = keep[j];
    const auto& in = msg.detections.at(i);
    tracking::Detection& d = batch.detections[j];
    d.stamp = batch.stamp;
    d.camera = msg.camera;
    d.detector = msg.detector;
    d.label = in.label;
    d.score = in.score;
    d.position = toEigen(in.position);
    for (int k = 0; k < 9; ++k)
    {
      d.covariance(k / 3, k % 3) = in.position_covariance[k];
    }
    double yaw = 0.0;
    d.has_yaw = in.has_orientation && yawFromQuaternion(in.orientation, yaw);
    d.yaw = d.has_yaw ? yaw : 0.0;
    d.yaw_variance = 0.0;  // the message carries none: the core uses yaw_measurement_std
    d.embedding = in.embedding;
    d.index = static_cast<int64_t>(i);
  }
  return batch;
}

map_tracking::Track toTrackMsg(const tracking::TrackState& s)
{
  map_tracking::Track t;
  t.id = s.id;
  t.label = s.label;
  t.state = s.status == tracking::TrackStatus::Confirmed  ? map_tracking::Track::CONFIRMED
            : s.status == tracking::TrackStatus::Coasting ? map_tracking::Track::COASTING
                                                          : map_tracking::Track::TENTATIVE;
  t.position = toPoint(s.position);
  t.velocity.x = s.velocity.x();
  t.velocity.y = s.velocity.y();
  t.velocity.z = s.velocity.z();
  for (int r = 0; r < 6; ++r)
  {
    for (int c = 0; c < 6; ++c)
    {
      t.covariance[r * 6 + c] = s.covariance(r, c);
    }
  }
  t.has_orientation = s.has_orientation;
  t.orientation = s.has_orientation ? quaternionFromYaw(s.yaw) : quaternionFromYaw(0.0);
  t.hits = s.hits;
  t.age = s.age;
  t.time_since_update = s.time_since_update;
  t.last_camera = s.last_camera;
  return t;
}

map_tracking::Tracks toTracksMsg(const std::vector<tracking::TrackState>& states, const ros::Time& stamp,
                                 const std::string& frame_id)
{
  map_tracking::Tracks msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame_id;
  msg.tracks.reserve(states.size());
  for (const auto& s : states)
  {
    msg.tracks.push_back(toTrackMsg(s));
  }
  return msg;
}

}  // namespace map_tracking
