#pragma once
// roscpp adapter `tracker`: the global map-frame tracker (map_tracking/tracking/tracker.h) on ROS.
//
// Topics (relative; wire them with <remap> in launch files):
//   in:  detections (map_tracking/Detections already in ~target_frame, e.g. from map_transformer)
//   out: tracks     (map_tracking/Tracks, frame ~target_frame, stamp = the time the states refer to)
//        markers    (visualization_msgs/MarkerArray, see map_tracking/ros/track_markers.h)
//        /diagnostics (diagnostic_msgs/DiagnosticArray with the core's counters, every ~diagnostics_period)
//
// Flow: each Detections message is checked (header.frame_id must be ~target_frame, stamp non-zero;
// otherwise it is dropped with a throttled warning and counted), converted to a DetectionBatch and
// queued in the core's reorder buffer. The core processes batches in stamp order once they are
// ~reorder_latency old (ROS time): at that moment (a one-shot timer), on a timer at ~process_rate
// (which also deletes tracks after max_age) and, with ~process_on_arrival, right after each message. Whenever batches were processed, `tracks` is published with the states at the
// last processed stamp, and `markers` with the confirmed tracks; when tracks were deleted (max_age)
// without a new batch, with the remaining states predicted to the time of the deletion
// (ROS time - reorder_latency).
// With ~publish_rate > 0, `tracks` and `markers` are also published at that rate with every track
// predicted to the current ROS time (stamps of the two kinds of messages interleave).
// ROS time going back by more than ~time_jump_threshold (a looping bag with /clock, a restarted simulator)
// resets the tracker with a warning: tracks dropped, DELETEALL markers, empty tracks published; ids keep
// counting up. A message stamped more than ~time_jump_threshold before the newest accepted one is, on its
// own, a bad message (a wrong clock, a stale replay): dropped, counted (messages_old_stamp), warned about.
// Stamps alone reset the tracker only on consistent evidence (map_tracking/ros/stamp_jump.h: every message
// for ~time_jump_evidence s, from every source, in the older epoch: a bag looping without /clock).
// A message with more than ~max_detections_per_message detections keeps its highest-scoring ones; the rest
// are dropped and counted (detections_capped). Warnings are throttled per kind of problem
// (map_tracking/ros/warn_throttle.h), every count is in /diagnostics.
// Parameters: config/tracker.yaml, read once here and validated (ParamError names key, value, range).

#include <diagnostic_msgs/DiagnosticArray.h>
#include <map_tracking/Detections.h>
#include <map_tracking/tracking/tracker.h>
#include <ros/ros.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "map_tracking/ros/params.h"
#include "map_tracking/ros/stamp_jump.h"
#include "map_tracking/ros/track_markers.h"
#include "map_tracking/ros/warn_throttle.h"

namespace map_tracking
{

/// Parameters of the tracker node, read once at start-up (documented in config/tracker.yaml).
struct TrackerNodeConfig
{
  std::string target_frame = "map";   ///< tracking frame; input messages must be in it
  tracking::TrackerConfig tracker;    ///< the core's parameters (same key names)
  TrackMarkersConfig markers;         ///< marker geometry and colours
  double process_rate = 30.0;         ///< Hz, timer that processes the reorder buffer (> 0)
  bool process_on_arrival = true;     ///< also process right after each message
  double publish_rate = 0.0;          ///< Hz, fixed-rate publishing of predicted states; 0: off
  bool publish_tentative = true;      ///< `tracks` includes tentative tracks (markers never do)
  bool publish_markers = true;
  double prediction_horizon = 2.0;    ///< s, length of the predicted path marker; 0: none
  double prediction_step = 0.2;       ///< s between points of the predicted path
  double time_jump_threshold = 1.0;   ///< s, backward jump of ROS time that resets; of a stamp: old message
  double time_jump_evidence = 1.0;    ///< s (wall time) of old stamps only, from every source, that reset
  int max_detections_per_message = 500;  ///< detections kept of one message (highest scores)
  double diagnostics_period = 1.0;    ///< s (wall time)
  double warn_throttle = 5.0;         ///< s (wall time) between repeated warnings of one kind
};

/// Reads and validates the private parameters; throws ParamError naming key, value and range.
TrackerNodeConfig loadTrackerNodeConfig(ParamReader& params);

/// Counters of the adapter (the core's are in tracking::TrackerStats).
struct TrackerNodeCounters
{
  uint64_t messages_received = 0;
  uint64_t messages_wrong_frame = 0;
  uint64_t messages_bad_stamp = 0;
  uint64_t messages_future_stamp = 0;  ///< stamp more than time_jump_threshold ahead of ROS time
  uint64_t messages_old_stamp = 0;     ///< stamp more than time_jump_threshold before the newest accepted one
  uint64_t messages_capped = 0;        ///< messages with more than max_detections_per_message detections
  uint64_t detections_capped = 0;      ///< detections those messages lost to the cap
  uint64_t time_jump_resets = 0;       ///< resets: ROS time went back, or stamps did on the evidence
  uint64_t tracks_published = 0;   ///< Tracks messages
  uint64_t markers_published = 0;  ///< MarkerArray messages
};

class TrackerRos
{
public:
  TrackerRos(ros::NodeHandle nh, ros::NodeHandle private_nh, const TrackerNodeConfig& config);

private:
  void detectionsCallback(const map_tracking::Detections::ConstPtr& msg);
  void processTimer(const ros::WallTimerEvent& event);
  void readyTimer(const ros::TimerEvent& event);
  /// Arms the one-shot timer for the earliest moment a queued batch becomes ready (stamp +
  /// reorder_latency, from ready_times_): batches are processed then, not at the next process_rate tick.
  void armReadyTimer();
  void publishTimer(const ros::WallTimerEvent& event);
  void publishDiagnostics(const ros::WallTimerEvent& event);

  /// process(now), report invalid detections, publish when something changed.
  void runProcess(double now);
  /// Publishes `tracks` (all states, or confirmed ones) and `markers` (confirmed) at stamp t.
  void publish(const std::vector<tracking::TrackState>& states, double t);
  /// Returns true when ROS time went back by more than the threshold (and resets).
  bool checkClockJump();
  void reset(const std::string& why);
  /// Whether a warning of `kind` may be logged now (per-kind throttle, ~warn_throttle); `note` then tells
  /// how many of its kind were held back since the last one ("" when none).
  bool allowWarning(const std::string& kind, std::string& note);

  /// The core's time (s, double) is counted from epoch_ (the whole second of the first stamp seen):
  /// an absolute ROS stamp as a double (~1.8e9 s) keeps only ~0.2 us, so the `tracks` stamps would
  /// not equal the input stamps; relative to epoch_ they round-trip to the nanosecond.
  double toCore(const ros::Time& t) const { return (t - epoch_).toSec(); }
  ros::Time fromCore(double t) const { return epoch_ + ros::Duration(t); }

  ros::NodeHandle nh_;
  ros::NodeHandle private_nh_;
  TrackerNodeConfig config_;
  tracking::Tracker tracker_;
  TrackMarkers markers_;
  TrackerNodeCounters counters_;
  TrackerNodeCounters counters_at_last_diagnostics_;
  tracking::TrackerStats stats_at_last_diagnostics_;
  StampJumpJudge stamp_judge_;
  WarnThrottle throttle_;
  ros::Time last_now_;
  ros::Time epoch_;
  bool have_epoch_ = false;  ///< epoch_ is set by the first message (and again after a reset)

  ros::Subscriber subscriber_;
  ros::Publisher tracks_publisher_;
  ros::Publisher markers_publisher_;
  ros::Publisher diagnostics_publisher_;
  ros::WallTimer process_timer_;
  ros::Timer ready_timer_;   ///< one-shot, ROS time (follows sim time)
  bool ready_armed_ = false;
  ros::Time ready_at_;
  std::set<ros::Time> ready_times_;  ///< when the queued batches become ready
  ros::WallTimer publish_timer_;
  ros::WallTimer diagnostics_timer_;
};

}  // namespace map_tracking
