#include "map_tracking/ros/map_transformer.h"

#include <diagnostic_msgs/KeyValue.h>
#include <ros/names.h>
#include <visualization_msgs/MarkerArray.h>

#include <chrono>
#include <cmath>
#include <functional>

#include <set>
#include <sstream>
#include <stdexcept>

#include "map_tracking/ros/detections_transform.h"

namespace map_tracking
{
namespace
{

/// The detections of one message as one sphere list, for rviz: namespace "<camera>/<detector>", a colour per
/// namespace, a short lifetime so that only the latest detections of each camera stay on screen.
visualization_msgs::Marker detectionsMarker(const map_tracking::Detections& msg)
{
  visualization_msgs::Marker m;
  m.header = msg.header;
  m.ns = msg.camera + "/" + msg.detector;
  m.id = 0;
  m.type = visualization_msgs::Marker::SPHERE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 0.2;
  const double hue = static_cast<double>(std::hash<std::string>{}(m.ns) % 360) / 60.0;
  const double x = 1.0 - std::abs(std::fmod(hue, 2.0) - 1.0);
  const double rgb[6][3] = {{1, x, 0}, {x, 1, 0}, {0, 1, x}, {0, x, 1}, {x, 0, 1}, {1, 0, x}};
  const auto& c = rgb[static_cast<int>(hue) % 6];
  m.color.r = static_cast<float>(c[0]);
  m.color.g = static_cast<float>(c[1]);
  m.color.b = static_cast<float>(c[2]);
  m.color.a = 0.9f;
  m.lifetime = ros::Duration(0.3);
  for (const auto& d : msg.detections)
  {
    m.points.push_back(d.position);
  }
  return m;
}

}  // namespace

MapTransformerConfig loadMapTransformerConfig(ParamReader& params)
{
  MapTransformerConfig c;
  c.target_frame = params.getFrameId("target_frame", c.target_frame);
  c.input_topics = params.getStringList("input_topics", c.input_topics);
  for (const auto& topic : c.input_topics)
  {
    std::string error;
    if (!ros::names::validate(topic, error))
    {
      throw ParamError(ParamReader::display("input_topics") + " entry '" + topic + "': not a valid topic name (" +
                       error + "); allowed: a list of topic names, e.g. [front/bbox_detector/detections]");
    }
  }
  std::set<std::string> resolved;
  for (const auto& topic : c.input_topics)
  {
    if (!resolved.insert(ros::names::resolve(topic)).second)
    {
      throw ParamError(ParamReader::display("input_topics") + " entry '" + topic + "': listed twice (resolves to " +
                       ros::names::resolve(topic) + "); allowed: distinct topics");
    }
  }
  c.transform_timeout = params.getDouble("transform_timeout", c.transform_timeout, 0.0, 10.0, true);
  c.queue_size = params.getInt("queue_size", c.queue_size, 1, 1000);
  c.tf_cache_time = params.getDouble("tf_cache_time", c.tf_cache_time, 1.0, 3600.0);
  if (c.tf_cache_time <= c.transform_timeout)
  {
    std::ostringstream s;
    s << ParamReader::display("tf_cache_time") << " = " << c.tf_cache_time
      << ": must be larger than ~transform_timeout = " << c.transform_timeout;
    throw ParamError(s.str());
  }
  c.diagnostics_period = params.getDouble("diagnostics_period", c.diagnostics_period, 0.0, 60.0, true);
  c.warn_throttle = params.getDouble("warn_throttle", c.warn_throttle, 0.0, 3600.0);
  return c;
}

MapTransformer::MapTransformer(ros::NodeHandle nh, ros::NodeHandle private_nh, const MapTransformerConfig& config)
  : nh_(nh)
  , private_nh_(private_nh)
  , config_(config)
  , throttle_(config.warn_throttle)
  , buffer_(ros::Duration(config.tf_cache_time))
{
  listener_ = std::make_unique<tf2_ros::TransformListener>(buffer_, nh_);
  publisher_ = nh_.advertise<map_tracking::Detections>("detections", 10);
  detection_markers_publisher_ = nh_.advertise<visualization_msgs::MarkerArray>("detection_markers", 2);
  // /diagnostics is the one absolute name: it is the ROS-wide diagnostics bus.
  diagnostics_publisher_ = nh_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);

  std::vector<std::string> topics = config_.input_topics;
  if (topics.empty())
  {
    topics.push_back("detections_in");
  }
  for (const auto& topic : topics)
  {
    inputs_.push_back(std::make_unique<Input>());
    Input* input = inputs_.back().get();
    input->topic = nh_.resolveName(topic);
    input->filter = std::make_unique<Filter>(buffer_, config_.target_frame, config_.queue_size, nh_);
    input->filter->registerCallback(
        boost::function<void(const DetectionsConstPtr&)>([this](const DetectionsConstPtr& m) { transformable(m); }));
    input->filter->registerFailureCallback(
        [this](const DetectionsConstPtr& m, tf2_ros::FilterFailureReason r) { filterFailure(m, r); });
    input->subscriber = nh_.subscribe<map_tracking::Detections>(
        topic, static_cast<uint32_t>(config_.queue_size),
        boost::function<void(const DetectionsConstPtr&)>([this, input](const DetectionsConstPtr& m) {
          incoming(*input, m);
        }));
  }

  // Wall timers: they keep running when sim time stops or jumps, which is what they watch for.
  housekeeping_timer_ = nh_.createWallTimer(ros::WallDuration(0.05), &MapTransformer::housekeeping, this);
  diagnostics_timer_ =
      nh_.createWallTimer(ros::WallDuration(config_.diagnostics_period), &MapTransformer::publishDiagnostics, this);

  std::string list;
  for (const auto& in : inputs_)
  {
    list += (list.empty() ? "" : ", ") + in->topic;
  }
  ROS_INFO("map_transformer: %s -> %s in frame '%s' (transform timeout %.3f s, queue %d)", list.c_str(),
           publisher_.getTopic().c_str(), config_.target_frame.c_str(), config_.transform_timeout,
           config_.queue_size);
}

void MapTransformer::incoming(Input& input, const DetectionsConstPtr& msg)
{
  ++counters_.messages_received;
  checkTimeJump();
  if (msg->header.stamp.isZero())
  {
    ++counters_.messages_dropped_bad_header;
    ROS_WARN_THROTTLE(config_.warn_throttle,
                      "map_transformer: dropped Detections on %s (camera '%s', frame '%s'): header stamp is 0; "
                      "detectors must stamp with the image capture time (%lu dropped so far)",
                      input.topic.c_str(), msg->camera.c_str(), msg->header.frame_id.c_str(),
                      static_cast<unsigned long>(counters_.messages_dropped_bad_header));
    return;
  }
  Pending p;
  p.received = ros::Time::now();
  p.msg = msg;
  pending_[msg.get()] = p;
  input.filter->add(msg);
}

void MapTransformer::transformable(const DetectionsConstPtr& msg)
{
  auto it = pending_.find(msg.get());
  if (it != pending_.end())
  {
    const bool expired = it->second.expired;
    pending_.erase(it);
    if (expired)
    {
      return;  // already dropped and counted by the timeout
    }
  }
  geometry_msgs::TransformStamped tf;
  try
  {
    tf = buffer_.lookupTransform(config_.target_frame, msg->header.frame_id, msg->header.stamp);
  }
  catch (const tf2::TransformException& e)
  {
    dropNoTransform(*msg, std::string("lookup failed: ") + e.what());
    return;
  }
  transform::RigidTransform t;
  try
  {
    t = toRigidTransform(tf.transform);
  }
  catch (const std::invalid_argument& e)
  {
    dropNoTransform(*msg, std::string("invalid transform: ") + e.what());
    return;
  }
  map_tracking::Detections out;
  const DetectionsTransformResult r = transformDetections(*msg, t, config_.target_frame, out);
  if (r.dropped_non_finite > 0)
  {
    ROS_WARN_THROTTLE(config_.warn_throttle,
                      "map_transformer: dropped %zu detection(s) with a NaN/inf position or covariance from "
                      "camera '%s', detector '%s' (frame '%s'); %lu so far",
                      r.dropped_non_finite, msg->camera.c_str(), msg->detector.c_str(), msg->header.frame_id.c_str(),
                      static_cast<unsigned long>(counters_.detections_dropped_non_finite + r.dropped_non_finite));
  }
  counters_.detections_dropped_non_finite += r.dropped_non_finite;
  counters_.keypoints_invalidated += r.keypoints_invalidated;
  counters_.orientations_invalidated += r.orientations_invalidated;
  counters_.detections_published += out.detections.size();
  ++counters_.messages_published;
  // An empty message is still published: it tells the tracker that this camera saw nothing then.
  publisher_.publish(out);
  // rviz flags a sphere list without points as an error; the last spheres expire by their lifetime.
  if (!out.detections.empty() && detection_markers_publisher_.getNumSubscribers() > 0)
  {
    visualization_msgs::MarkerArray markers;
    markers.markers.push_back(detectionsMarker(out));
    detection_markers_publisher_.publish(markers);
  }
}

void MapTransformer::filterFailure(const DetectionsConstPtr& msg, tf2_ros::FilterFailureReason reason)
{
  auto it = pending_.find(msg.get());
  if (it != pending_.end())
  {
    const bool expired = it->second.expired;
    pending_.erase(it);
    if (expired)
    {
      return;
    }
  }
  switch (reason)
  {
    case tf2_ros::filter_failure_reasons::OutTheBack:
      dropNoTransform(*msg, "its stamp is older than the tf cache (~tf_cache_time)");
      break;
    case tf2_ros::filter_failure_reasons::EmptyFrameID:
      dropNoTransform(*msg, "its header.frame_id is empty");
      break;
    default:
      dropNoTransform(*msg, "the transform did not become available before the filter queue (~queue_size) overflowed");
      break;
  }
}

void MapTransformer::dropNoTransform(const map_tracking::Detections& msg, const std::string& why)
{
  ++counters_.messages_dropped_no_transform;
  // One throttle per reason (its text up to a ':' that starts tf's own words, digits aside): a missing
  // transform must not hide that another camera's messages have no frame id.
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  uint64_t held_back = 0;
  if (!throttle_.allow(reasonKind(why.substr(0, why.find(':'))), wall, held_back))
  {
    return;
  }
  const std::string note =
      held_back > 0 ? "; " + std::to_string(held_back) + " more of this kind since the last such warning" : "";
  ROS_WARN("map_transformer: dropped Detections of camera '%s', detector '%s' in frame '%s' at t=%.3f: no transform "
           "'%s' <- '%s': %s (%lu dropped so far%s)",
           msg.camera.c_str(), msg.detector.c_str(), msg.header.frame_id.c_str(), msg.header.stamp.toSec(),
           config_.target_frame.c_str(), msg.header.frame_id.c_str(), why.c_str(),
           static_cast<unsigned long>(counters_.messages_dropped_no_transform), note.c_str());
}

void MapTransformer::housekeeping(const ros::WallTimerEvent&)
{
  checkTimeJump();
  const ros::Time now = ros::Time::now();
  const ros::Duration timeout(config_.transform_timeout);
  bool all_expired = !pending_.empty();
  for (auto& entry : pending_)
  {
    Pending& p = entry.second;
    if (!p.expired && now - p.received > timeout)
    {
      p.expired = true;
      std::ostringstream why;
      why << "not available within ~transform_timeout = " << config_.transform_timeout << " s";
      dropNoTransform(*p.msg, why.str());
    }
    all_expired = all_expired && p.expired;
  }
  if (all_expired)
  {
    // Nothing worth waiting for is left in the filters: empty them (they would otherwise keep the
    // expired messages until their queues overflow).
    for (auto& in : inputs_)
    {
      in->filter->clear();
    }
    pending_.clear();
  }
}

void MapTransformer::checkTimeJump()
{
  const ros::Time now = ros::Time::now();
  if (!last_now_.isZero() && now < last_now_)
  {
    resetAfterTimeJump(now);
  }
  last_now_ = now;
}

void MapTransformer::resetAfterTimeJump(const ros::Time& now)
{
  ++counters_.time_jumps;
  ROS_WARN("map_transformer: ROS time jumped back by %.3f s (%.3f -> %.3f; looping bag or restarted simulation): "
           "clearing the tf buffer and %zu waiting message(s)",
           (last_now_ - now).toSec(), last_now_.toSec(), now.toSec(), pending_.size());
  for (auto& in : inputs_)
  {
    in->filter->clear();
  }
  pending_.clear();
  // Drops the dynamic transforms only: tf2 keeps static ones across clear() (StaticCache), so the
  // latched /tf_static need not come again (test/rostest/tracker_time_jump.test checks this).
  buffer_.clear();
}

void MapTransformer::publishDiagnostics(const ros::WallTimerEvent&)
{
  diagnostic_msgs::DiagnosticArray array;
  array.header.stamp = ros::Time::now();
  diagnostic_msgs::DiagnosticStatus status;
  status.name = ros::this_node::getName() + ": map_transformer";
  status.hardware_id = config_.target_frame;
  const auto& c = counters_;
  const auto& last = counters_at_last_diagnostics_;
  const uint64_t dropped = (c.messages_dropped_no_transform - last.messages_dropped_no_transform) +
                           (c.messages_dropped_bad_header - last.messages_dropped_bad_header);
  const uint64_t bad_detections = c.detections_dropped_non_finite - last.detections_dropped_non_finite;
  if (dropped > 0 || bad_detections > 0)
  {
    status.level = diagnostic_msgs::DiagnosticStatus::WARN;
    std::ostringstream s;
    s << dropped << " message(s) and " << bad_detections << " non-finite detection(s) dropped in the last "
      << config_.diagnostics_period << " s";
    status.message = s.str();
  }
  else if (c.messages_received == 0)
  {
    status.level = diagnostic_msgs::DiagnosticStatus::OK;
    status.message = "no input yet";
  }
  else
  {
    status.level = diagnostic_msgs::DiagnosticStatus::OK;
    status.message = "ok";
  }
  auto add = [&status](const std::string& key, const std::string& value) {
    diagnostic_msgs::KeyValue kv;
    kv.key = key;
    kv.value = value;
    status.values.push_back(kv);
  };
  add("target_frame", config_.target_frame);
  add("messages_received", std::to_string(c.messages_received));
  add("messages_published", std::to_string(c.messages_published));
  add("messages_dropped_no_transform", std::to_string(c.messages_dropped_no_transform));
  add("messages_dropped_bad_header", std::to_string(c.messages_dropped_bad_header));
  add("messages_waiting", std::to_string(pending_.size()));
  add("detections_published", std::to_string(c.detections_published));
  add("detections_dropped_non_finite", std::to_string(c.detections_dropped_non_finite));
  add("keypoints_invalidated", std::to_string(c.keypoints_invalidated));
  add("orientations_invalidated", std::to_string(c.orientations_invalidated));
  add("time_jumps", std::to_string(c.time_jumps));
  array.status.push_back(status);
  diagnostics_publisher_.publish(array);
  counters_at_last_diagnostics_ = counters_;
}

}  // namespace map_tracking
