// gtest of the tracker node's message conversions and markers (no master needed).
#include "map_tracking/ros/track_markers.h"
#include "map_tracking/ros/tracker_conversions.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <utility>

using map_tracking::TrackMarkers;
namespace tracking = map_tracking::tracking;

namespace
{

tracking::TrackState state(uint64_t id, double x, double y)
{
  tracking::TrackState s;
  s.id = id;
  s.label = "person";
  s.status = tracking::TrackStatus::Confirmed;
  s.position = Eigen::Vector3d(x, y, 1.0);
  s.velocity = Eigen::Vector3d(0.5, 0.0, 0.0);
  s.history = {Eigen::Vector3d(x - 0.1, y, 1.0), Eigen::Vector3d(x, y, 1.0)};
  return s;
}

std::set<std::pair<std::string, int32_t>> withAction(const visualization_msgs::MarkerArray& a, int32_t action)
{
  std::set<std::pair<std::string, int32_t>> out;
  for (const auto& m : a.markers)
  {
    if (m.action == action)
    {
      out.insert({m.ns, m.id});
    }
  }
  return out;
}

}  // namespace

TEST(TrackerConversions, YawFromQuaternion)
{
  double yaw = 0.0;
  EXPECT_TRUE(map_tracking::yawFromQuaternion(map_tracking::quaternionFromYaw(0.7), yaw));
  EXPECT_NEAR(0.7, yaw, 1e-12);
  EXPECT_TRUE(map_tracking::yawFromQuaternion(map_tracking::quaternionFromYaw(-3.0), yaw));
  EXPECT_NEAR(-3.0, yaw, 1e-12);
  geometry_msgs::Quaternion zero;  // all 0: no rotation
  zero.w = 0.0;
  EXPECT_FALSE(map_tracking::yawFromQuaternion(zero, yaw));
  // Facing straight up (rotation of x onto z: -90 deg about y) has no heading.
  geometry_msgs::Quaternion up;
  up.w = std::cos(-M_PI / 4);
  up.y = std::sin(-M_PI / 4);
  EXPECT_FALSE(map_tracking::yawFromQuaternion(up, yaw));
}

TEST(TrackerConversions, DetectionBatchRelativeToEpochKeepsNanoseconds)
{
  map_tracking::Detections msg;
  msg.header.stamp = ros::Time(1797105590, 955123457);
  msg.header.frame_id = "map";
  msg.camera = "front";
  msg.detector = "bbox_detector";
  map_tracking::Detection d;
  d.label = "person";
  d.score = 0.8f;
  d.position.x = 1.0;
  d.position.y = 2.0;
  d.position.z = 3.0;
  d.position_covariance = {0.01, 0.002, 0, 0.002, 0.04, 0, 0, 0, -1};
  d.has_orientation = true;
  d.orientation = map_tracking::quaternionFromYaw(1.2);
  d.embedding = {0.6f, 0.8f};
  msg.detections = {d, d};
  const ros::Time epoch(1797105590, 0);
  const tracking::DetectionBatch b = map_tracking::toDetectionBatch(msg, epoch);
  EXPECT_NEAR(0.955123457, b.stamp, 1e-12);
  // Round trip to the nanosecond.
  EXPECT_EQ(msg.header.stamp, epoch + ros::Duration(b.stamp));
  EXPECT_EQ("front", b.camera);
  EXPECT_EQ("bbox_detector", b.detector);
  ASSERT_EQ(2u, b.detections.size());
  const tracking::Detection& t = b.detections[1];
  EXPECT_EQ(1, t.index);
  EXPECT_EQ("person", t.label);
  EXPECT_DOUBLE_EQ(2.0, t.position.y());
  EXPECT_DOUBLE_EQ(0.002, t.covariance(0, 1));
  EXPECT_DOUBLE_EQ(-1.0, t.covariance(2, 2));  // unknown convention passed on to the core
  EXPECT_TRUE(t.has_yaw);
  EXPECT_NEAR(1.2, t.yaw, 1e-12);
  ASSERT_EQ(2u, t.embedding.size());
  EXPECT_FLOAT_EQ(0.8f, t.embedding[1]);
}

TEST(TrackerConversions, TrackMessageLayout)
{
  tracking::TrackState s = state(7, 1.0, 2.0);
  s.status = tracking::TrackStatus::Tentative;
  for (int r = 0; r < 6; ++r)
  {
    for (int c = 0; c < 6; ++c)
    {
      s.covariance(r, c) = 10 * r + c;
    }
  }
  s.has_orientation = true;
  s.yaw = 0.5;
  s.hits = 4;
  s.age = 1.5;
  s.time_since_update = 0.25;
  s.last_camera = "back";
  const map_tracking::Tracks msg = map_tracking::toTracksMsg({s}, ros::Time(5, 6), "odom");
  EXPECT_EQ("odom", msg.header.frame_id);
  EXPECT_EQ(ros::Time(5, 6), msg.header.stamp);
  ASSERT_EQ(1u, msg.tracks.size());
  const auto& t = msg.tracks[0];
  EXPECT_EQ(7u, t.id);
  EXPECT_EQ(map_tracking::Track::TENTATIVE, t.state);
  EXPECT_DOUBLE_EQ(2.0, t.position.y);
  EXPECT_DOUBLE_EQ(0.5, t.velocity.x);
  EXPECT_DOUBLE_EQ(23.0, t.covariance[2 * 6 + 3]);  // row-major
  EXPECT_TRUE(t.has_orientation);
  EXPECT_NEAR(std::sin(0.25), t.orientation.z, 1e-12);
  EXPECT_EQ(4u, t.hits);
  EXPECT_DOUBLE_EQ(1.5, t.age);
  EXPECT_DOUBLE_EQ(0.25, t.time_since_update);
  EXPECT_EQ("back", t.last_camera);
}

TEST(TrackMarkers, MarkersPerTrackAndDeleteWhenGone)
{
  TrackMarkers markers;
  std::map<uint64_t, std::vector<Eigen::Vector3d>> paths;
  paths[1] = {Eigen::Vector3d(1, 0, 1), Eigen::Vector3d(2, 0, 1)};
  const auto first = markers.update({state(1, 1.0, 0.0), state(2, 5.0, 0.0)}, paths, "map", ros::Time(1));
  const auto added = withAction(first, visualization_msgs::Marker::ADD);
  for (const char* ns : {TrackMarkers::kBodyNs, TrackMarkers::kLabelNs, TrackMarkers::kVelocityNs,
                         TrackMarkers::kTrajectoryNs})
  {
    EXPECT_EQ(1u, added.count({ns, 1})) << ns;
    EXPECT_EQ(1u, added.count({ns, 2})) << ns;
  }
  EXPECT_EQ(1u, added.count({TrackMarkers::kPredictionNs, 1}));
  EXPECT_EQ(0u, added.count({TrackMarkers::kPredictionNs, 2}));  // no path given
  EXPECT_TRUE(withAction(first, visualization_msgs::Marker::DELETE).empty());
  for (const auto& m : first.markers)
  {
    EXPECT_EQ("map", m.header.frame_id);
    if (m.ns == TrackMarkers::kLabelNs && m.id == 2)
    {
      EXPECT_EQ("#2 person", m.text);
    }
    if (m.ns == TrackMarkers::kBodyNs && m.id == 1)
    {
      EXPECT_EQ(visualization_msgs::Marker::CYLINDER, m.type);
      EXPECT_DOUBLE_EQ(1.0, m.pose.position.x);
    }
  }

  // Track 2 ends and track 1 loses its path: DELETE exactly for those.
  const auto second = markers.update({state(1, 1.5, 0.0)}, {}, "map", ros::Time(2));
  const auto deleted = withAction(second, visualization_msgs::Marker::DELETE);
  const std::set<std::pair<std::string, int32_t>> expected = {
      {TrackMarkers::kBodyNs, 2},       {TrackMarkers::kLabelNs, 2},      {TrackMarkers::kVelocityNs, 2},
      {TrackMarkers::kTrajectoryNs, 2}, {TrackMarkers::kPredictionNs, 1}};
  EXPECT_EQ(expected, deleted);

  // Nothing left: everything of track 1 is deleted; then nothing more to send.
  const auto third = markers.update({}, {}, "map", ros::Time(3));
  EXPECT_EQ(4u, withAction(third, visualization_msgs::Marker::DELETE).size());
  EXPECT_TRUE(markers.update({}, {}, "map", ros::Time(4)).markers.empty());

  const auto cleared = markers.clear("map", ros::Time(5));
  ASSERT_EQ(1u, cleared.markers.size());
  EXPECT_EQ(visualization_msgs::Marker::DELETEALL, cleared.markers[0].action);
}

TEST(TrackMarkers, ColoursDifferForNeighbouringIds)
{
  for (uint64_t id = 1; id < 50; ++id)
  {
    const auto a = TrackMarkers::colorForId(id);
    const auto b = TrackMarkers::colorForId(id + 1);
    const double d = std::fabs(a.r - b.r) + std::fabs(a.g - b.g) + std::fabs(a.b - b.b);
    EXPECT_GT(d, 0.2) << id;
    EXPECT_FLOAT_EQ(1.0f, a.a);
  }
}
