#pragma once
// roscpp adapter `map_transformer`: moves the detectors' Detections (camera optical frames) into the
// tracking frame (~target_frame, default "map") at the image stamp, for the tracker.
//
// Topics (relative; wire them with <remap> in launch files):
//   in:  detections_in (map_tracking/Detections), or every topic of ~input_topics when that list is set
//   out: detections (map_tracking/Detections, header.frame_id = ~target_frame, stamp unchanged)
//        /diagnostics (diagnostic_msgs/DiagnosticArray, every ~diagnostics_period s)
//   tf:  /tf, /tf_static through tf2_ros::TransformListener
//
// Each input goes through a tf2_ros::MessageFilter (queue ~queue_size) that releases a message as
// soon as the transform ~target_frame <- header.frame_id at header.stamp is available. A message
// still waiting after ~transform_timeout seconds (ROS time) is dropped with a throttled warning
// naming its frame and counted; so is a message the filter discards (queue full, older than the tf
// cache, empty frame_id). A jump of ROS time backwards (a looping bag, a restarted simulator)
// clears the tf buffer (dynamic transforms; static ones are kept by tf2), the filters and the
// waiting messages. The geometry is in map_tracking/ros/detections_transform.h (ROS-free math
// in map_tracking/transform/rigid_transform.h). Parameters: config/map_transformer.yaml.

#include <diagnostic_msgs/DiagnosticArray.h>
#include <map_tracking/Detections.h>
#include <ros/ros.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_listener.h>

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "map_tracking/ros/params.h"
#include "map_tracking/ros/warn_throttle.h"

namespace map_tracking
{

/// Parameters of map_transformer, read once at start-up (documented in config/map_transformer.yaml).
struct MapTransformerConfig
{
  std::string target_frame = "map";        ///< tracking frame the output is expressed in
  std::vector<std::string> input_topics;   ///< empty: subscribe "detections_in"
  double transform_timeout = 0.5;          ///< s (ROS time) a message may wait for its transform
  int queue_size = 30;                     ///< messages waiting per input in the tf filter
  double tf_cache_time = 10.0;             ///< s of tf history the buffer keeps
  double diagnostics_period = 1.0;         ///< s between /diagnostics messages (wall time)
  double warn_throttle = 5.0;              ///< s between repeated warnings of one kind
};

/// Reads and validates the private parameters; throws ParamError naming key, value and range.
MapTransformerConfig loadMapTransformerConfig(ParamReader& params);

/// Counters of map_transformer since start (published on /diagnostics).
struct MapTransformerCounters
{
  uint64_t messages_received = 0;
  uint64_t messages_published = 0;
  uint64_t messages_dropped_no_transform = 0;   ///< timeout or filter failure
  uint64_t messages_dropped_bad_header = 0;     ///< zero stamp
  uint64_t detections_published = 0;
  uint64_t detections_dropped_non_finite = 0;   ///< NaN / inf position or covariance
  uint64_t keypoints_invalidated = 0;
  uint64_t orientations_invalidated = 0;
  uint64_t time_jumps = 0;                      ///< resets after ROS time went backwards
};

class MapTransformer
{
public:
  MapTransformer(ros::NodeHandle nh, ros::NodeHandle private_nh, const MapTransformerConfig& config);

  const MapTransformerCounters& counters() const { return counters_; }

private:
  using Filter = tf2_ros::MessageFilter<map_tracking::Detections>;
  using DetectionsConstPtr = map_tracking::Detections::ConstPtr;

  struct Input
  {
    std::string topic;
    ros::Subscriber subscriber;
    std::unique_ptr<Filter> filter;
  };

  /// A message inside a filter, waiting for its transform.
  struct Pending
  {
    ros::Time received;      ///< ROS time of arrival
    bool expired = false;    ///< already dropped by the timeout; ignore when the filter releases it
    DetectionsConstPtr msg;  ///< keeps the address (the key) unique while pending
  };

  void incoming(Input& input, const DetectionsConstPtr& msg);
  void transformable(const DetectionsConstPtr& msg);
  void filterFailure(const DetectionsConstPtr& msg, tf2_ros::FilterFailureReason reason);
  void housekeeping(const ros::WallTimerEvent& event);
  void checkTimeJump();
  void resetAfterTimeJump(const ros::Time& now);
  void dropNoTransform(const map_tracking::Detections& msg, const std::string& why);
  void publishDiagnostics(const ros::WallTimerEvent& event);

  ros::NodeHandle nh_;
  ros::NodeHandle private_nh_;
  MapTransformerConfig config_;
  MapTransformerCounters counters_;
  WarnThrottle throttle_;  ///< per reason for dropping a message without a transform
  MapTransformerCounters counters_at_last_diagnostics_;

  tf2_ros::Buffer buffer_;
  std::unique_ptr<tf2_ros::TransformListener> listener_;
  std::vector<std::unique_ptr<Input>> inputs_;
  std::unordered_map<const map_tracking::Detections*, Pending> pending_;
  ros::Time last_now_;

  ros::Publisher publisher_;
  ros::Publisher detection_markers_publisher_;  ///< built only while someone subscribes (rviz)
  ros::Publisher diagnostics_publisher_;
  ros::WallTimer housekeeping_timer_;
  ros::WallTimer diagnostics_timer_;
};

}  // namespace map_tracking
