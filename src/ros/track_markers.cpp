#include "map_tracking/ros/track_markers.h"

#include "map_tracking/ros/eigen_conversions.h"

#include <cmath>

namespace map_tracking
{
namespace
{

visualization_msgs::Marker base(const std::string& ns, int32_t id, int32_t type, const std::string& frame_id,
                                const ros::Time& stamp)
{
  visualization_msgs::Marker m;
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.frame_locked = false;
  return m;  // lifetime 0: until deleted explicitly
}

}  // namespace

TrackMarkers::TrackMarkers(const TrackMarkersConfig& config) : config_(config)
{
}

std_msgs::ColorRGBA TrackMarkers::colorForId(uint64_t id, double alpha)
{
  // Golden-ratio hue steps, HSV(h, 0.85, 0.95) -> RGB.
  const double h = std::fmod(static_cast<double>(id % 100000ULL) * 0.618033988749895, 1.0) * 6.0;
  const double s = 0.85, v = 0.95;
  const int i = static_cast<int>(std::floor(h)) % 6;
  const double f = h - std::floor(h);
  const double p = v * (1.0 - s), q = v * (1.0 - s * f), t = v * (1.0 - s * (1.0 - f));
  double r = v, g = t, b = p;
  switch (i)
  {
    case 0: r = v; g = t; b = p; break;
    case 1: r = q; g = v; b = p; break;
    case 2: r = p; g = v; b = t; break;
    case 3: r = p; g = q; b = v; break;
    case 4: r = t; g = p; b = v; break;
    default: r = v; g = p; b = q; break;
  }
  std_msgs::ColorRGBA c;
  c.r = static_cast<float>(r);
  c.g = static_cast<float>(g);
  c.b = static_cast<float>(b);
  c.a = static_cast<float>(alpha);
  return c;
}

visualization_msgs::MarkerArray TrackMarkers::update(
    const std::vector<tracking::TrackState>& tracks,
    const std::map<uint64_t, std::vector<Eigen::Vector3d>>& predicted_paths, const std::string& frame_id,
    const ros::Time& stamp)
{
  visualization_msgs::MarkerArray array;
  std::set<std::pair<std::string, int32_t>> shown;
  auto add = [&](visualization_msgs::Marker&& m) {
    shown.insert({m.ns, m.id});
    array.markers.push_back(std::move(m));
  };

  for (const auto& t : tracks)
  {
    const int32_t id = markerId(t.id);
    const std_msgs::ColorRGBA color = colorForId(t.id);

    auto body = base(kBodyNs, id, visualization_msgs::Marker::CYLINDER, frame_id, stamp);
    body.pose.position = toPoint(t.position);
    body.scale.x = body.scale.y = 2.0 * config_.body_radius;
    body.scale.z = config_.body_height;
    body.color = colorForId(t.id, config_.body_alpha);
    add(std::move(body));

    auto text = base(kLabelNs, id, visualization_msgs::Marker::TEXT_VIEW_FACING, frame_id, stamp);
    text.pose.position = toPoint(t.position + Eigen::Vector3d(0.0, 0.0, 0.5 * config_.body_height + config_.text_height));
    text.scale.z = config_.text_height;
    text.color = color;
    text.text = "#" + std::to_string(t.id) + " " + t.label;
    add(std::move(text));

    auto arrow = base(kVelocityNs, id, visualization_msgs::Marker::ARROW, frame_id, stamp);
    arrow.points.push_back(toPoint(t.position));
    arrow.points.push_back(toPoint(t.position + t.velocity * config_.velocity_arrow_time));
    arrow.scale.x = config_.line_width;        // shaft diameter
    arrow.scale.y = 2.0 * config_.line_width;  // head diameter
    arrow.scale.z = 3.0 * config_.line_width;  // head length
    arrow.color = color;
    add(std::move(arrow));

    if (t.history.size() >= 2)
    {
      auto strip = base(kTrajectoryNs, id, visualization_msgs::Marker::LINE_STRIP, frame_id, stamp);
      strip.scale.x = config_.line_width;
      strip.color = color;
      strip.points.reserve(t.history.size());
      for (const auto& p : t.history)
      {
        strip.points.push_back(toPoint(p));
      }
      add(std::move(strip));
    }

    const auto path = predicted_paths.find(t.id);
    if (path != predicted_paths.end() && path->second.size() >= 2)
    {
      auto strip = base(kPredictionNs, id, visualization_msgs::Marker::LINE_STRIP, frame_id, stamp);
      strip.scale.x = config_.line_width;
      strip.color = colorForId(t.id, config_.prediction_alpha);
      for (const auto& p : path->second)
      {
        strip.points.push_back(toPoint(p));
      }
      add(std::move(strip));
    }
  }

  for (const auto& old : shown_)
  {
    if (shown.count(old) == 0)
    {
      auto del = base(old.first, old.second, visualization_msgs::Marker::CYLINDER, frame_id, stamp);
      del.action = visualization_msgs::Marker::DELETE;
      array.markers.push_back(std::move(del));
    }
  }
  shown_ = std::move(shown);
  return array;
}

visualization_msgs::MarkerArray TrackMarkers::clear(const std::string& frame_id, const ros::Time& stamp)
{
  visualization_msgs::MarkerArray array;
  auto m = base("", 0, visualization_msgs::Marker::CYLINDER, frame_id, stamp);
  m.action = visualization_msgs::Marker::DELETEALL;
  array.markers.push_back(std::move(m));
  shown_.clear();
  return array;
}

}  // namespace map_tracking
