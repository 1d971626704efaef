#pragma once
// rviz markers of the tracker's tracks (visualization_msgs/MarkerArray on `markers`). Per track id,
// in the tracking frame, all in the id's colour (golden-ratio hue, so neighbouring ids differ):
//   ns "track_body"        CYLINDER centred at the track position (body_radius, body_height)
//   ns "track_label"       TEXT_VIEW_FACING "#<id> <label>" above the body
//   ns "track_velocity"    ARROW from the position to position + velocity * velocity_arrow_time
//   ns "track_trajectory"  LINE_STRIP through the track's history (filtered positions), >= 2 points
//   ns "track_prediction"  LINE_STRIP of the predicted path, fainter (prediction_alpha)
// Marker id = track id (mod 2^31). Markers have no lifetime: whatever was shown and is no longer
// (deleted track, trajectory too short) gets an explicit DELETE in the next array; clear() sends
// DELETEALL (tracker reset).

#include <std_msgs/ColorRGBA.h>
#include <visualization_msgs/MarkerArray.h>
#include <map_tracking/tracking/track.h>

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace map_tracking
{

struct TrackMarkersConfig
{
  double body_radius = 0.25;         ///< m
  double body_height = 1.7;          ///< m
  double text_height = 0.3;          ///< m (height of a capital letter)
  double velocity_arrow_time = 1.0;  ///< s: the arrow shows the distance covered in this time
  double line_width = 0.05;          ///< m, trajectory / prediction strips and arrow shaft
  double body_alpha = 0.6;           ///< 0..1
  double prediction_alpha = 0.35;    ///< 0..1, the fainter predicted path
};

class TrackMarkers
{
public:
  static constexpr const char* kBodyNs = "track_body";
  static constexpr const char* kLabelNs = "track_label";
  static constexpr const char* kVelocityNs = "track_velocity";
  static constexpr const char* kTrajectoryNs = "track_trajectory";
  static constexpr const char* kPredictionNs = "track_prediction";

  explicit TrackMarkers(const TrackMarkersConfig& config = TrackMarkersConfig());

  /// Markers for `tracks` (the node passes the confirmed ones), with predicted paths by track id
  /// (a path with < 2 points draws nothing), plus DELETE markers for everything shown by the previous
  /// call that is not shown now.
  visualization_msgs::MarkerArray update(const std::vector<tracking::TrackState>& tracks,
                                         const std::map<uint64_t, std::vector<Eigen::Vector3d>>& predicted_paths,
                                         const std::string& frame_id, const ros::Time& stamp);

  /// One DELETEALL marker; forgets what was shown.
  visualization_msgs::MarkerArray clear(const std::string& frame_id, const ros::Time& stamp);

  /// The colour of a track id (distinct for neighbouring ids).
  static std_msgs::ColorRGBA colorForId(uint64_t id, double alpha = 1.0);

  /// The marker id of a track id.
  static int32_t markerId(uint64_t track_id) { return static_cast<int32_t>(track_id % 2147483647ULL); }

private:
  TrackMarkersConfig config_;
  std::set<std::pair<std::string, int32_t>> shown_;  ///< (ns, id) published by the last update()
};

}  // namespace map_tracking
