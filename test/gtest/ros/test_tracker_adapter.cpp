// gtest of the tracker node's ROS-free parts (no master needed): message conversions and the cap per message,
// markers, the rule that tells a jump back in time from one bad stamp, and the per-kind warning throttle.
#include "map_tracking/ros/stamp_jump.h"
#include "map_tracking/ros/track_markers.h"
#include "map_tracking/ros/tracker_conversions.h"
#include "map_tracking/ros/warn_throttle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <utility>

using map_tracking::StampJumpConfig;
using map_tracking::StampJumpJudge;
using map_tracking::TrackMarkers;
using Verdict = map_tracking::StampJumpJudge::Verdict;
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
  // The output rule's three states.
  s.status = tracking::TrackStatus::Confirmed;
  EXPECT_EQ(map_tracking::Track::CONFIRMED, map_tracking::toTrackMsg(s).state);
  s.status = tracking::TrackStatus::Coasting;
  EXPECT_EQ(map_tracking::Track::COASTING, map_tracking::toTrackMsg(s).state);
}

TEST(TrackerConversions, TheMessagesViewBecomesTheBatchsCameraView)
{
  map_tracking::Detections msg;
  EXPECT_FALSE(map_tracking::toDetectionBatch(msg).view.valid) << "width 0: no view";
  msg.view.width = 640;
  msg.view.height = 480;
  msg.view.fx = msg.view.fy = 500.0;
  msg.view.cx = 320.0;
  msg.view.cy = 240.0;
  msg.view.min_range = 0.3f;
  msg.view.max_range = 6.0f;
  msg.view.pose.position.x = 1.0;
  msg.view.pose.orientation.z = 1.0;  // 180 deg about z
  const tracking::CameraView v = map_tracking::toDetectionBatch(msg).view;
  ASSERT_TRUE(v.valid);
  EXPECT_EQ(640, v.width);
  EXPECT_DOUBLE_EQ(6.0, v.max_range);
  EXPECT_NEAR(-1.0, v.camera_to_frame.linear()(0, 0), 1e-12);
  EXPECT_DOUBLE_EQ(1.0, v.camera_to_frame.translation().x());
  msg.view.fx = -1.0;  // broken intrinsics say nothing
  EXPECT_FALSE(map_tracking::toDetectionBatch(msg).view.valid);
  msg.view.fx = 500.0;
  msg.view.pose.orientation.z = 0.0;  // zero quaternion
  EXPECT_FALSE(map_tracking::toDetectionBatch(msg).view.valid);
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

TEST(TrackerConversions, CapKeepsTheHighestScoresInMessageOrder)
{
  map_tracking::Detections msg;
  msg.header.frame_id = "map";
  const float scores[] = {0.2f, 0.9f, std::nanf(""), 0.5f, 0.9f, 0.1f, 0.7f};
  for (const float score : scores)
  {
    map_tracking::Detection d;
    d.score = score;
    d.position.x = score;
    d.position_covariance = {0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01};
    msg.detections.push_back(d);
  }
  // Under (or at) the cap: everything, in order.
  EXPECT_EQ((std::vector<std::size_t>{0, 1, 2, 3, 4, 5, 6}), map_tracking::detectionsToKeep(msg, 7));
  EXPECT_EQ(7u, map_tracking::detectionsToKeep(msg, 100).size());
  // Over it: the highest scores (equal ones by position, NaN last), back in message order.
  EXPECT_EQ((std::vector<std::size_t>{1, 4}), map_tracking::detectionsToKeep(msg, 2));
  EXPECT_EQ((std::vector<std::size_t>{1, 3, 4, 6}), map_tracking::detectionsToKeep(msg, 4));
  EXPECT_EQ((std::vector<std::size_t>{0, 1, 3, 4, 5, 6}), map_tracking::detectionsToKeep(msg, 6));
  const tracking::DetectionBatch b = map_tracking::toDetectionBatch(msg, ros::Time(), {1, 3});
  ASSERT_EQ(2u, b.detections.size());
  EXPECT_EQ(1, b.detections[0].index);  // the position in the message, for the warnings
  EXPECT_EQ(3, b.detections[1].index);
  EXPECT_FLOAT_EQ(0.5f, b.detections[1].score);
}

TEST(WarnThrottle, EachKindHasItsOwnPeriodAndCountsWhatItHeldBack)
{
  map_tracking::WarnThrottle throttle(5.0);
  uint64_t held = 99;
  EXPECT_TRUE(throttle.allow("a", 0.0, held));
  EXPECT_EQ(0u, held);
  // A second kind within the period of the first is not lost (ROS_WARN_THROTTLE at one call site loses it).
  EXPECT_TRUE(throttle.allow("b", 0.1, held));
  EXPECT_FALSE(throttle.allow("a", 1.0, held));
  EXPECT_FALSE(throttle.allow("a", 4.9, held));
  EXPECT_FALSE(throttle.allow("b", 5.0, held));
  EXPECT_TRUE(throttle.allow("a", 5.0, held));
  EXPECT_EQ(2u, held);
  EXPECT_TRUE(throttle.allow("b", 5.1, held));
  EXPECT_EQ(1u, held);
  map_tracking::WarnThrottle every(0.0);
  EXPECT_TRUE(every.allow("a", 0.0, held));
  EXPECT_TRUE(every.allow("a", 0.0, held));
  EXPECT_EQ(0u, held);
}

TEST(WarnThrottle, KindsAreBoundedAndValuesDoNotMakeNewKinds)
{
  EXPECT_EQ("embedding has length #, expected #", map_tracking::reasonKind("embedding has length 8, expected 4"));
  EXPECT_EQ(map_tracking::reasonKind("embedding has length 100000, expected 128"),
            map_tracking::reasonKind("embedding has length 3, expected 128"));
  EXPECT_EQ("covariance has an entry above #e# m^#", map_tracking::reasonKind("covariance has an entry above 1e8 m^2"));
  map_tracking::WarnThrottle throttle(5.0);
  uint64_t held = 0;
  for (std::size_t i = 0; i < map_tracking::WarnThrottle::kMaxKinds; ++i)
  {
    EXPECT_TRUE(throttle.allow("kind " + std::string(i + 1, 'x'), 0.0, held));
  }
  // Past the bound, new kinds share one throttle: a flood of names cannot grow memory or the log.
  EXPECT_TRUE(throttle.allow("new kind 1", 0.0, held));
  EXPECT_FALSE(throttle.allow("new kind 2", 0.0, held));
  EXPECT_FALSE(throttle.allow("new kind 3", 1.0, held));
  EXPECT_TRUE(throttle.allow("new kind 4", 5.0, held));
  EXPECT_EQ(2u, held);
}

namespace
{

/// Two cameras at 10 Hz (wall time t, stamps t + offset of each camera), fed to a judge; counts the verdicts.
struct Feed
{
  StampJumpJudge judge{StampJumpConfig{1.0, 1.0}};
  int accepted = 0;
  int old = 0;
  std::vector<double> resets;  ///< wall times of the Reset verdicts

  Verdict one(double stamp, const std::string& source, double wall)
  {
    StampJumpJudge::Decision d = judge.judge(stamp, source, wall);
    if (d.verdict == Verdict::Reset)
    {
      resets.push_back(wall);
      EXPECT_FALSE(d.why.empty());
      judge.clear();  // as the node does: reset (which clears the judge), then the message starts the new epoch
      d = judge.judge(stamp, source, wall);
      EXPECT_EQ(Verdict::Accept, d.verdict);
    }
    (d.verdict == Verdict::Accept ? accepted : old) += 1;
    return d.verdict;
  }

  /// Both cameras from wall t0 to t1 (10 Hz each, "side" 20 ms after "front"), stamp = wall + offset(camera).
  void run(double t0, double t1, double front_offset, double side_offset, double base = 1000.0)
  {
    const int n = static_cast<int>(std::lround((t1 - t0) / 0.1));
    for (int k = 0; k < n; ++k)
    {
      const double t = t0 + 0.1 * k;
      one(base + t + front_offset, "front/det", t);
      one(base + t + 0.02 + side_offset, "side/det", t + 0.02);
    }
  }
};

}  // namespace

TEST(StampJumpJudge, OneOldMessageAmongGoodOnesIsDroppedAndNeverResets)
{
  Feed f;
  f.run(0.0, 5.0, 0.0, 0.0);
  EXPECT_EQ(Verdict::Old, f.one(1000.0 + 5.0 - 3600.0, "front/det", 4.99));  // one hour in the past
  const StampJumpJudge::Decision d = f.judge.judge(1000.0 + 5.0 - 3600.0, "front/det", 4.995);
  EXPECT_EQ(Verdict::Old, d.verdict);
  EXPECT_NEAR(3600.0, d.behind, 0.1);
  f.run(5.0, 7.0, 0.0, 0.0);
  // The same stale message again, 2 s later (longer than the evidence time): still no reset.
  EXPECT_EQ(Verdict::Old, f.one(1000.0 + 5.0 - 3600.0, "front/det", 7.05));
  f.run(7.1, 20.0, 0.0, 0.0);
  EXPECT_TRUE(f.resets.empty());
  EXPECT_EQ(2, f.old);
  EXPECT_EQ(2 * (50 + 20 + 129), f.accepted);
}

TEST(StampJumpJudge, BagLoopWithoutClockResetsOnceAfterTheEvidenceTime)
{
  Feed f;
  f.run(0.0, 5.0, 0.0, 0.0);
  // At wall 5 s the bag loops: both cameras' stamps go back by 30 s, and stay in the new epoch.
  f.run(5.0, 15.0, -30.0, -30.0);
  ASSERT_EQ(1u, f.resets.size());
  EXPECT_DOUBLE_EQ(5.0 + 1.0, f.resets[0]);  // at the first message a full evidence time after the loop
  EXPECT_EQ(20, f.old);                      // the messages of that second are dropped
}

TEST(StampJumpJudge, OneCameraWithAWrongClockBesideAGoodOneNeverResets)
{
  Feed f;
  f.run(0.0, 5.0, 0.0, 0.0);
  f.run(5.0, 30.0, 0.0, -30.0);  // "side" 30 s behind for 25 s, "front" good all along
  EXPECT_TRUE(f.resets.empty());
  EXPECT_EQ(250, f.old);
}

TEST(StampJumpJudge, OldStampsShorterThanTheEvidenceTimeThenGoodOnesNeverReset)
{
  Feed f;
  f.run(0.0, 5.0, 0.0, 0.0);
  f.run(5.0, 5.8, -30.0, -30.0);  // 0.8 s of old stamps from both
  f.run(5.8, 10.0, 0.0, 0.0);
  EXPECT_TRUE(f.resets.empty());
  EXPECT_EQ(16, f.old);
}

TEST(StampJumpJudge, OldStampsThatDisagreeWithEachOtherNeverReset)
{
  Feed f;
  f.run(0.0, 5.0, 0.0, 0.0);
  // Only garbage for 10 s: each old stamp far from the previous old one (a broken clock, not a loop).
  const double stamps[] = {-3600.0, -100.0, -2000.0, -50.0, -900.0};
  for (int k = 0; k < 100; ++k)
  {
    f.one(1000.0 + 5.0 + stamps[k % 5], "front/det", 5.0 + 0.1 * k);
  }
  EXPECT_TRUE(f.resets.empty());
  // The same garbage ends as a consistent epoch (every stamp 100 s back): then it is a loop.
  for (int k = 0; k < 20; ++k)
  {
    f.one(1000.0 + 15.0 + 0.1 * k - 100.0, "front/det", 15.0 + 0.1 * k);
  }
  EXPECT_EQ(1u, f.resets.size());
}

TEST(StampJumpJudge, ASourceThatWasActiveIsWaitedForUntilItIsGone)
{
  Feed f;
  f.run(0.0, 5.0, 0.0, 0.0);
  // The loop: only "front" goes on (in the new epoch); "side" has gone silent at wall 5.
  for (int k = 0; k < 50; ++k)
  {
    f.one(1000.0 + 5.0 + 0.1 * k - 30.0, "front/det", 5.0 + 0.1 * k);
  }
  // Not after 1 s (side may still come with a current stamp), but once side was silent for 3 x 1 s.
  ASSERT_EQ(1u, f.resets.size());
  EXPECT_GE(f.resets[0], 4.92 + 3.0);
  EXPECT_LE(f.resets[0], 4.92 + 3.1);

  // Negative control: side comes back in the old epoch before 3 s: evidence against a jump, no reset.
  Feed g;
  g.run(0.0, 5.0, 0.0, 0.0);
  for (int k = 0; k < 20; ++k)
  {
    g.one(1000.0 + 5.0 + 0.1 * k - 30.0, "front/det", 5.0 + 0.1 * k);
  }
  g.one(1000.0 + 7.0, "side/det", 7.0);
  g.run(7.0, 9.0, 0.0, 0.0);
  EXPECT_TRUE(g.resets.empty());
}

TEST(StampJumpJudge, ClearStartsAfreshAndAFloodOfSourceNamesIsBounded)
{
  StampJumpJudge judge(StampJumpConfig{1.0, 1.0});
  EXPECT_EQ(Verdict::Accept, judge.judge(1000.0, "a", 0.0).verdict);
  EXPECT_EQ(Verdict::Old, judge.judge(900.0, "a", 0.1).verdict);
  EXPECT_TRUE(judge.hasCandidate());
  judge.clear();
  EXPECT_FALSE(judge.hasNewest());
  EXPECT_EQ(Verdict::Accept, judge.judge(900.0, "a", 0.2).verdict);  // after a reset: the new epoch
  EXPECT_DOUBLE_EQ(900.0, judge.newest());
  // 10000 different source names in current stamps: memory stays bounded, the rule still works.
  for (int i = 0; i < 10000; ++i)
  {
    EXPECT_EQ(Verdict::Accept, judge.judge(900.0 + 1e-4 * i, "source " + std::to_string(i), 0.3 + 1e-5 * i).verdict);
  }
  EXPECT_EQ(Verdict::Old, judge.judge(800.0, "x", 1.0).verdict);
  EXPECT_EQ(Verdict::Accept, judge.judge(901.0, "x", 1.1).verdict);
  EXPECT_FALSE(judge.hasCandidate());
}
