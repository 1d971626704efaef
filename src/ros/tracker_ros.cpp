#include "map_tracking/ros/tracker_ros.h"

#include <diagnostic_msgs/KeyValue.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "map_tracking/ros/tracker_conversions.h"

namespace map_tracking
{
namespace
{
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string stripSlash(const std::string& frame)
{
  return (!frame.empty() && frame[0] == '/') ? frame.substr(1) : frame;
}

}  // namespace

TrackerNodeConfig loadTrackerNodeConfig(ParamReader& p)
{
  TrackerNodeConfig c;
  c.target_frame = p.getFrameId("target_frame", c.target_frame);

  // The parameter names are those of the fields (tracker.h), the nested structs' included.
  tracking::TrackerConfig& t = c.tracker;
  tracking::KalmanFilterConfig& k = t.kalman;
  tracking::TrackConfig& tr = t.track;
  // Motion model.
  k.accel_noise_xy = p.getDouble("accel_noise_xy", k.accel_noise_xy, 0.0, 100.0);
  k.accel_noise_z = p.getDouble("accel_noise_z", k.accel_noise_z, 0.0, 100.0);
  k.initial_velocity_std_xy = p.getDouble("initial_velocity_std_xy", k.initial_velocity_std_xy, 0.0, 100.0, true);
  k.initial_velocity_std_z = p.getDouble("initial_velocity_std_z", k.initial_velocity_std_z, 0.0, 100.0, true);
  // Measurement model.
  t.measurement_noise_floor = p.getDouble("measurement_noise_floor", t.measurement_noise_floor, 0.0, 10.0, true);
  t.unknown_variance = p.getDouble("unknown_variance", t.unknown_variance, 0.0, 1e6, true);
  t.yaw_measurement_std = p.getDouble("yaw_measurement_std", t.yaw_measurement_std, 0.0, 10.0, true);
  tr.yaw_process_noise = p.getDouble("yaw_process_noise", tr.yaw_process_noise, 0.0, 100.0);
  tr.max_yaw_std = p.getDouble("max_yaw_std", tr.max_yaw_std, 0.0, 10.0, true);
  // Association.
  t.gating_threshold = p.getDouble("gating_threshold", t.gating_threshold, 0.0, 1e4, true);
  t.max_cosine_distance = p.getDouble("max_cosine_distance", t.max_cosine_distance, 0.0, 2.0);
  tr.nn_budget = p.getInt("nn_budget", tr.nn_budget, 1, 100000);
  t.embedding_dim = p.getInt("embedding_dim", t.embedding_dim, 0, 65536);
  t.cascade_step = p.getDouble("cascade_step", t.cascade_step, 0.0, 100.0, true);
  const std::string metric = p.getChoice("second_stage_metric", "euclidean", {"euclidean", "mahalanobis"});
  t.second_stage_metric =
      metric == "mahalanobis" ? tracking::SecondStageMetric::Mahalanobis : tracking::SecondStageMetric::Euclidean;
  t.max_euclidean_distance = p.getDouble("max_euclidean_distance", t.max_euclidean_distance, 0.0, 100.0, true);
  t.second_stage_gating_threshold =
      p.getDouble("second_stage_gating_threshold", t.second_stage_gating_threshold, 0.0, 1e4, true);
  t.second_stage_max_cosine_distance =
      p.getDouble("second_stage_max_cosine_distance", t.second_stage_max_cosine_distance, 0.0, 2.0);
  t.second_stage_appearance_weight =
      p.getDouble("second_stage_appearance_weight", t.second_stage_appearance_weight, 0.0, 1e4);
  // Life cycle.
  tr.n_init = p.getInt("n_init", tr.n_init, 1, 1000);
  tr.n_init_time = p.getDouble("n_init_time", tr.n_init_time, 0.0, 3600.0);
  t.max_age = p.getDouble("max_age", t.max_age, 0.0, 3600.0, true);
  t.in_view_miss_aging = p.getDouble("in_view_miss_aging", t.in_view_miss_aging, 1.0, 1000.0);
  tr.reupdate_min_gap = p.getDouble("reupdate_min_gap", tr.reupdate_min_gap, 0.0, 3600.0);
  t.new_track_min_score = p.getDouble("new_track_min_score", t.new_track_min_score, 0.0, 1.0);
  t.reid_max_age = p.getDouble("reid_max_age", t.reid_max_age, 0.0, 86400.0);
  t.reid_max_cosine_distance = p.getDouble("reid_max_cosine_distance", t.reid_max_cosine_distance, 0.0, 2.0);
  t.reid_max_speed = p.getDouble("reid_max_speed", t.reid_max_speed, 0.0, 100.0, true);
  t.recovery_max_distance = p.getDouble("recovery_max_distance", t.recovery_max_distance, 0.0, 100.0);
  t.occluded_coast_after = p.getDouble("occluded_coast_after", t.occluded_coast_after, 0.0, 100.0);
  // Output rule.
  tr.coast_after = p.getDouble("coast_after", tr.coast_after, 0.0, 3600.0);
  // Multiple cameras.
  t.duplicate_time_window = p.getDouble("duplicate_time_window", t.duplicate_time_window, 0.0, 10.0);
  t.duplicate_distance = p.getDouble("duplicate_distance", t.duplicate_distance, 0.0, 100.0);
  t.same_source_duplicate_distance =
      p.getDouble("same_source_duplicate_distance", t.same_source_duplicate_distance, 0.0, 100.0);
  t.same_source_duplicate_max_cosine_distance = p.getDouble(
      "same_source_duplicate_max_cosine_distance", t.same_source_duplicate_max_cosine_distance, 0.0, 2.0);
  // Input order.
  t.reorder_latency = p.getDouble("reorder_latency", t.reorder_latency, 0.0, 10.0);
  t.max_buffered_batches =
      static_cast<std::size_t>(p.getInt("max_buffered_batches", static_cast<int>(t.max_buffered_batches), 1, 1000000));
  // Output.
  tr.history_length =
      static_cast<std::size_t>(p.getInt("history_length", static_cast<int>(tr.history_length), 0, 100000));

  // Node.
  c.process_rate = p.getDouble("process_rate", c.process_rate, 0.0, 1000.0, true);
  c.process_on_arrival = p.getBool("process_on_arrival", c.process_on_arrival);
  c.publish_rate = p.getDouble("publish_rate", c.publish_rate, 0.0, 1000.0);
  c.publish_tentative = p.getBool("publish_tentative", c.publish_tentative);
  c.publish_markers = p.getBool("publish_markers", c.publish_markers);
  c.prediction_horizon = p.getDouble("prediction_horizon", c.prediction_horizon, 0.0, 60.0);
  c.prediction_step = p.getDouble("prediction_step", c.prediction_step, 0.01, 10.0);
  c.time_jump_threshold = p.getDouble("time_jump_threshold", c.time_jump_threshold, 0.0, 3600.0, true);
  c.time_jump_evidence = p.getDouble("time_jump_evidence", c.time_jump_evidence, 0.0, 60.0, true);
  c.max_detections_per_message = p.getInt("max_detections_per_message", c.max_detections_per_message, 1, 1000000);
  c.diagnostics_period = p.getDouble("diagnostics_period", c.diagnostics_period, 0.0, 60.0, true);
  c.warn_throttle = p.getDouble("warn_throttle", c.warn_throttle, 0.0, 3600.0);

  // Markers.
  TrackMarkersConfig& m = c.markers;
  m.body_radius = p.getDouble("marker_body_radius", m.body_radius, 0.0, 10.0, true);
  m.body_height = p.getDouble("marker_body_height", m.body_height, 0.0, 10.0, true);
  m.text_height = p.getDouble("marker_text_height", m.text_height, 0.0, 10.0, true);
  m.velocity_arrow_time = p.getDouble("marker_velocity_arrow_time", m.velocity_arrow_time, 0.0, 60.0);
  m.line_width = p.getDouble("marker_line_width", m.line_width, 0.0, 1.0, true);
  m.body_alpha = p.getDouble("marker_body_alpha", m.body_alpha, 0.0, 1.0);
  m.prediction_alpha = p.getDouble("marker_prediction_alpha", m.prediction_alpha, 0.0, 1.0);

  // The core checks its own combination rules too (same key names).
  const std::string why = t.validate();
  if (!why.empty())
  {
    throw ParamError("~" + why);
  }
  return c;
}

TrackerRos::TrackerRos(ros::NodeHandle nh, ros::NodeHandle private_nh, const TrackerNodeConfig& config)
  : nh_(nh)
  , private_nh_(private_nh)
  , config_(config)
  , tracker_(config.tracker)
  , markers_(config.markers)
  , stamp_judge_(StampJumpConfig{config.time_jump_threshold, config.time_jump_evidence})
  , throttle_(config.warn_throttle)
{
  tracks_publisher_ = nh_.advertise<map_tracking::Tracks>("tracks", 10);
  if (config_.publish_markers)
  {
    markers_publisher_ = nh_.advertise<visualization_msgs::MarkerArray>("markers", 10);
  }
  // /diagnostics is the one absolute name: it is the ROS-wide diagnostics bus.
  diagnostics_publisher_ = nh_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
  subscriber_ = nh_.subscribe("detections", 100, &TrackerRos::detectionsCallback, this);

  // Wall timers: they keep running when sim time stops or jumps back, which checkClockJump() watches.
  process_timer_ = nh_.createWallTimer(ros::WallDuration(1.0 / config_.process_rate), &TrackerRos::processTimer, this);
  if (config_.publish_rate > 0.0)
  {
    publish_timer_ =
        nh_.createWallTimer(ros::WallDuration(1.0 / config_.publish_rate), &TrackerRos::publishTimer, this);
  }
  diagnostics_timer_ =
      nh_.createWallTimer(ros::WallDuration(config_.diagnostics_period), &TrackerRos::publishDiagnostics, this);

  ROS_INFO("tracker: %s -> %s, %s in frame '%s' (n_init %d, max_age %.2f s, reorder latency %.3f s)",
           subscriber_.getTopic().c_str(), tracks_publisher_.getTopic().c_str(),
           config_.publish_markers ? markers_publisher_.getTopic().c_str() : "(no markers)",
           config_.target_frame.c_str(), config_.tracker.track.n_init, config_.tracker.max_age,
           config_.tracker.reorder_latency);
}

void TrackerRos::detectionsCallback(const map_tracking::Detections::ConstPtr& msg)
{
  ++counters_.messages_received;
  checkClockJump();
  std::string note;
  const std::string frame = stripSlash(msg->header.frame_id);
  if (frame != config_.target_frame)
  {
    ++counters_.messages_wrong_frame;
    if (allowWarning("wrong frame", note))
    {
      ROS_WARN("tracker: dropped Detections of camera '%s', detector '%s': frame '%s' is not the tracking frame '%s' "
               "(run map_transformer in front of the tracker); %lu dropped so far%s",
               msg->camera.c_str(), msg->detector.c_str(), msg->header.frame_id.c_str(), config_.target_frame.c_str(),
               static_cast<unsigned long>(counters_.messages_wrong_frame), note.c_str());
    }
    return;
  }
  if (msg->header.stamp.isZero())
  {
    ++counters_.messages_bad_stamp;
    if (allowWarning("zero stamp", note))
    {
      ROS_WARN("tracker: dropped Detections of camera '%s', detector '%s': header stamp is 0 (detectors must stamp "
               "with the image capture time); %lu dropped so far%s",
               msg->camera.c_str(), msg->detector.c_str(), static_cast<unsigned long>(counters_.messages_bad_stamp),
               note.c_str());
    }
    return;
  }
  const ros::Time now = ros::Time::now();
  // A stamp far ahead of ROS time (a detector with a wrong clock) would wait in the reorder buffer
  // until ROS time reaches it, silently: drop it and say so. (ROS time 0: sim time before /clock.)
  if (!now.isZero() && (msg->header.stamp - now).toSec() > config_.time_jump_threshold)
  {
    ++counters_.messages_future_stamp;
    if (allowWarning("future stamp", note))
    {
      ROS_WARN("tracker: dropped Detections of camera '%s', detector '%s': stamp %.3f is %.3f s in the future of ROS "
               "time %.3f (more than ~time_jump_threshold; a wrong clock?); %lu dropped so far%s",
               msg->camera.c_str(), msg->detector.c_str(), msg->header.stamp.toSec(),
               (msg->header.stamp - now).toSec(), now.toSec(),
               static_cast<unsigned long>(counters_.messages_future_stamp), note.c_str());
    }
    return;
  }
  // Far older than the newest accepted stamp: one bad message, unless the evidence says time went back.
  const std::string source = msg->camera + "/" + msg->detector;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  StampJumpJudge::Decision judged = stamp_judge_.judge(msg->header.stamp.toSec(), source, wall);
  if (judged.verdict == StampJumpJudge::Verdict::Reset)
  {
    reset(judged.why);
    judged = stamp_judge_.judge(msg->header.stamp.toSec(), source, wall);
  }
  if (judged.verdict == StampJumpJudge::Verdict::Old)
  {
    ++counters_.messages_old_stamp;
    if (allowWarning("old stamp", note))
    {
      ROS_WARN("tracker: dropped Detections of camera '%s', detector '%s': stamp %.3f is %.3f s before the newest "
               "accepted one %.3f (more than ~time_jump_threshold; a wrong clock or a stale replay?). Only when "
               "every message for ~time_jump_evidence = %.2f s is that old does the tracker reset (a looping bag); "
               "%lu dropped so far%s",
               msg->camera.c_str(), msg->detector.c_str(), msg->header.stamp.toSec(), judged.behind, judged.newest,
               config_.time_jump_evidence, static_cast<unsigned long>(counters_.messages_old_stamp), note.c_str());
    }
    return;
  }
  if (!have_epoch_)
  {
    epoch_ = ros::Time(msg->header.stamp.sec, 0);
    have_epoch_ = true;
  }
  const double delay = (now - msg->header.stamp).toSec();
  if (delay > config_.tracker.max_age && allowWarning("delay beyond max_age", note))
  {
    ROS_WARN("tracker: Detections of camera '%s' arrive %.2f s after their stamp (more than max_age = %.2f s): their "
             "tracks expire at once. Replaying a bag without use_sim_time?%s",
             msg->camera.c_str(), delay, config_.tracker.max_age, note.c_str());
  }
  const std::size_t cap = static_cast<std::size_t>(config_.max_detections_per_message);
  const std::vector<std::size_t> keep = detectionsToKeep(*msg, cap);
  if (keep.size() < msg->detections.size())
  {
    ++counters_.messages_capped;
    counters_.detections_capped += msg->detections.size() - keep.size();
    if (allowWarning("too many detections", note))
    {
      ROS_WARN("tracker: Detections of camera '%s', detector '%s' at %.3f has %zu detections, more than "
               "~max_detections_per_message = %zu: kept the %zu highest scores, dropped %zu; %lu dropped so far%s",
               msg->camera.c_str(), msg->detector.c_str(), msg->header.stamp.toSec(), msg->detections.size(), cap,
               keep.size(), msg->detections.size() - keep.size(),
               static_cast<unsigned long>(counters_.detections_capped), note.c_str());
    }
  }
  if (!tracker_.addBatch(toDetectionBatch(*msg, epoch_, keep)) && allowWarning("late batch", note))
  {
    ROS_WARN("tracker: dropped a late Detections batch of camera '%s', detector '%s' (stamp %.3f, last processed "
             "%.3f; raise ~reorder_latency if this is frequent); %lu late so far%s",
             msg->camera.c_str(), msg->detector.c_str(), msg->header.stamp.toSec(),
             fromCore(tracker_.lastStamp()).toSec(), static_cast<unsigned long>(tracker_.stats().batches_late),
             note.c_str());
  }
  if (config_.process_on_arrival)
  {
    runProcess(toCore(now));
  }
  if (tracker_.bufferedBatches() > 0)
  {
    ready_times_.insert(msg->header.stamp + ros::Duration(config_.tracker.reorder_latency));
    armReadyTimer();
  }
}

bool TrackerRos::allowWarning(const std::string& kind, std::string& note)
{
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  uint64_t held_back = 0;
  if (!throttle_.allow(kind, wall, held_back))
  {
    return false;
  }
  note = held_back > 0 ? " (" + std::to_string(held_back) + " more of this kind since the last such warning)" : "";
  return true;
}

void TrackerRos::armReadyTimer()
{
  const ros::Time now = ros::Time::now();
  // Times already due are taken by the process call that is running or by the next tick.
  ready_times_.erase(ready_times_.begin(), ready_times_.upper_bound(now));
  if (ready_times_.empty() || (ready_armed_ && ready_at_ <= *ready_times_.begin()))
  {
    return;
  }
  ready_at_ = *ready_times_.begin();
  ready_armed_ = true;
  // A hair late rather than early: the core releases a batch once stamp <= now - reorder_latency.
  ready_timer_ = nh_.createTimer(ready_at_ - now + ros::Duration(1e-4), &TrackerRos::readyTimer, this, true);
}

void TrackerRos::readyTimer(const ros::TimerEvent&)
{
  ready_armed_ = false;
  if (checkClockJump() || !have_epoch_)
  {
    return;
  }
  runProcess(toCore(ros::Time::now()));
  armReadyTimer();
}

void TrackerRos::processTimer(const ros::WallTimerEvent&)
{
  if (checkClockJump() || !have_epoch_)
  {
    return;
  }
  runProcess(toCore(ros::Time::now()));
}

void TrackerRos::runProcess(double now)
{
  const tracking::UpdateResult r = tracker_.process(now);
  for (const auto& d : r.detections)
  {
    std::string note;
    if (d.outcome == tracking::AssociationOutcome::Invalid && allowWarning("rejected: " + reasonKind(d.reason), note))
    {
      ROS_WARN("tracker: rejected detection %ld of camera '%s', detector '%s' at %.3f: %s; %lu rejected so far%s",
               static_cast<long>(d.index), d.camera.c_str(), d.detector.c_str(), fromCore(d.stamp).toSec(),
               d.reason.c_str(), static_cast<unsigned long>(tracker_.stats().detections_invalid), note.c_str());
    }
  }
  const double last = tracker_.lastStamp();
  if (r.batches_processed > 0)
  {
    publish(tracker_.tracks(), last);
  }
  else if (!r.deleted_track_ids.empty())
  {
    // Deleted by max_age without a new batch: the core decided at now - reorder_latency; report
    // the remaining tracks predicted to that time, so the stamp says when they were deleted.
    const double t = std::isfinite(last) ? std::max(last, now - config_.tracker.reorder_latency) : now;
    publish(tracker_.predict(t), t);
  }
}

void TrackerRos::publishTimer(const ros::WallTimerEvent&)
{
  if (checkClockJump() || !have_epoch_)
  {
    return;  // nothing received yet (or just reset)
  }
  const double now = toCore(ros::Time::now());
  publish(tracker_.predict(now), now);
}

void TrackerRos::publish(const std::vector<tracking::TrackState>& states, double t)
{
  const ros::Time stamp = fromCore(t);
  // The output rule (msg/Track.msg): CONFIRMED is "here now" and gets markers; COASTING tracks are published
  // with their state, tentative ones on request.
  std::vector<tracking::TrackState> confirmed;
  std::vector<tracking::TrackState> published;
  for (const auto& s : states)
  {
    if (s.status == tracking::TrackStatus::Confirmed)
    {
      confirmed.push_back(s);
    }
    if (config_.publish_tentative || s.status != tracking::TrackStatus::Tentative)
    {
      published.push_back(s);
    }
  }
  tracks_publisher_.publish(toTracksMsg(published, stamp, config_.target_frame));
  ++counters_.tracks_published;
  if (!config_.publish_markers)
  {
    return;
  }
  std::map<uint64_t, std::vector<Eigen::Vector3d>> paths;
  if (config_.prediction_horizon > 0.0 && !confirmed.empty())
  {
    for (const auto& s : confirmed)
    {
      paths[s.id].push_back(s.position);
    }
    const int steps = static_cast<int>(std::ceil(config_.prediction_horizon / config_.prediction_step - 1e-9));
    for (int k = 1; k <= steps; ++k)
    {
      const double dt = std::min(k * config_.prediction_step, config_.prediction_horizon);
      for (const auto& s : tracker_.predict(t + dt))
      {
        auto it = paths.find(s.id);
        if (it != paths.end())
        {
          it->second.push_back(s.position);
        }
      }
    }
  }
  const visualization_msgs::MarkerArray array = markers_.update(confirmed, paths, config_.target_frame, stamp);
  if (!array.markers.empty())
  {
    markers_publisher_.publish(array);
    ++counters_.markers_published;
  }
}

bool TrackerRos::checkClockJump()
{
  const ros::Time now = ros::Time::now();
  const bool jumped = !last_now_.isZero() && (last_now_ - now).toSec() > config_.time_jump_threshold;
  if (jumped)
  {
    std::ostringstream why;
    why << std::fixed << std::setprecision(3);
    why << "ROS time jumped back by " << (last_now_ - now).toSec() << " s (" << last_now_.toSec() << " -> "
        << now.toSec() << ")";
    last_now_ = now;
    reset(why.str());
  }
  last_now_ = now;
  return jumped;
}

void TrackerRos::reset(const std::string& why)
{
  ++counters_.time_jump_resets;
  ROS_WARN("tracker: %s (looping bag or restarted simulation): resetting the tracker, %zu track(s) dropped",
           why.c_str(), tracker_.numTracks());
  tracker_.reset();
  stamp_judge_.clear();
  ready_timer_.stop();
  ready_armed_ = false;
  ready_times_.clear();
  have_epoch_ = false;  // the next message sets it again (stamps may now be from another epoch)
  const ros::Time now = ros::Time::now();
  tracks_publisher_.publish(toTracksMsg({}, now, config_.target_frame));
  ++counters_.tracks_published;
  if (config_.publish_markers)
  {
    markers_publisher_.publish(markers_.clear(config_.target_frame, now));
    ++counters_.markers_published;
  }
}

void TrackerRos::publishDiagnostics(const ros::WallTimerEvent&)
{
  const tracking::TrackerStats& s = tracker_.stats();
  const tracking::TrackerStats& ls = stats_at_last_diagnostics_;
  const TrackerNodeCounters& c = counters_;
  const TrackerNodeCounters& lc = counters_at_last_diagnostics_;

  diagnostic_msgs::DiagnosticArray array;
  array.header.stamp = ros::Time::now();
  diagnostic_msgs::DiagnosticStatus status;
  status.name = ros::this_node::getName() + ": tracker";
  status.hardware_id = config_.target_frame;
  const uint64_t dropped = (c.messages_wrong_frame - lc.messages_wrong_frame) +
                           (c.messages_bad_stamp - lc.messages_bad_stamp) +
                           (c.messages_future_stamp - lc.messages_future_stamp) +
                           (c.messages_old_stamp - lc.messages_old_stamp) + (s.batches_late - ls.batches_late) +
                           (s.batches_invalid - ls.batches_invalid);
  const uint64_t invalid =
      (s.detections_invalid - ls.detections_invalid) + (c.detections_capped - lc.detections_capped);
  const uint64_t resets = c.time_jump_resets - lc.time_jump_resets;
  std::size_t confirmed = 0;
  std::size_t coasting = 0;
  const std::vector<tracking::TrackState> states = tracker_.tracks();
  for (const auto& t : states)
  {
    confirmed += t.status == tracking::TrackStatus::Confirmed ? 1 : 0;
    coasting += t.status == tracking::TrackStatus::Coasting ? 1 : 0;
  }
  std::ostringstream msg;
  if (dropped > 0 || invalid > 0 || resets > 0)
  {
    status.level = diagnostic_msgs::DiagnosticStatus::WARN;
    msg << dropped << " message(s) dropped, " << invalid << " detection(s) rejected or capped, " << resets
        << " reset(s) in the last " << config_.diagnostics_period << " s";
  }
  else
  {
    status.level = diagnostic_msgs::DiagnosticStatus::OK;
    msg << confirmed << " confirmed track(s), " << states.size() << " in total";
  }
  status.message = msg.str();
  auto add = [&status](const std::string& key, const std::string& value) {
    diagnostic_msgs::KeyValue kv;
    kv.key = key;
    kv.value = value;
    status.values.push_back(kv);
  };
  auto n = [](uint64_t v) { return std::to_string(v); };
  add("target_frame", config_.target_frame);
  add("tracks", n(states.size()));
  add("tracks_confirmed", n(confirmed));
  add("tracks_coasting", n(coasting));
  add("last_stamp", std::isfinite(tracker_.lastStamp()) ? std::to_string(fromCore(tracker_.lastStamp()).toSec()) : "none");
  add("buffered_batches", n(tracker_.bufferedBatches()));
  add("messages_received", n(c.messages_received));
  add("messages_wrong_frame", n(c.messages_wrong_frame));
  add("messages_bad_stamp", n(c.messages_bad_stamp));
  add("messages_future_stamp", n(c.messages_future_stamp));
  add("messages_old_stamp", n(c.messages_old_stamp));
  add("messages_capped", n(c.messages_capped));
  add("detections_capped", n(c.detections_capped));
  add("time_jump_resets", n(c.time_jump_resets));
  add("batches_received", n(s.batches_received));
  add("batches_processed", n(s.batches_processed));
  add("batches_late", n(s.batches_late));
  add("batches_invalid", n(s.batches_invalid));
  add("detections_processed", n(s.detections_processed));
  add("detections_invalid", n(s.detections_invalid));
  add("detections_duplicate", n(s.detections_duplicate));
  add("tracks_created", n(s.tracks_created));
  add("tracks_confirmed_total", n(s.tracks_confirmed));
  add("tracks_deleted", n(s.tracks_deleted));
  add("tracks_reidentified", n(s.tracks_reidentified));
  add("tracks_recovered", n(s.tracks_recovered));
  add("detections_low_score_dropped", n(s.detections_low_score_dropped));
  add("resets", n(s.resets));
  add("tracks_messages_published", n(c.tracks_published));
  add("marker_messages_published", n(c.markers_published));
  array.status.push_back(status);
  diagnostics_publisher_.publish(array);
  stats_at_last_diagnostics_ = s;
  counters_at_last_diagnostics_ = counters_;
}

}  // namespace map_tracking
