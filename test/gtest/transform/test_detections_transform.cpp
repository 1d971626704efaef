// gtest of the message-level Detections transform used by map_transformer (no master needed).
#include "map_tracking/ros/detections_transform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace
{

// base_link in map: 2 m along x, 1 m along y, yawed by +90 deg; camera optical frame in base_link:
// 0.2 m forward, 1.1 m up, REP 103 optical rotation. Composed by hand below.
geometry_msgs::Transform opticalInMap()
{
  // camera -> base: x_b = z_o + 0.2, y_b = -x_o, z_b = -y_o + 1.1
  // base -> map (yaw 90): x_m = -y_b + 2, y_m = x_b + 1, z_m = z_b
  // => x_m = x_o + 2, y_m = z_o + 1.2, z_m = -y_o + 1.1:
  // R = [[1, 0, 0], [0, 0, 1], [0, -1, 0]] = Rx(-90 deg), t = (2, 1.2, 1.1).
  geometry_msgs::Transform t;
  t.translation.x = 2.0;
  t.translation.y = 1.2;
  t.translation.z = 1.1;
  // Rx(-90 deg) = (w, x, y, z) = (cos 45, -sin 45, 0, 0).
  const double h = std::sqrt(0.5);
  t.rotation.w = h;
  t.rotation.x = -h;
  t.rotation.y = 0.0;
  t.rotation.z = 0.0;
  return t;
}

map_tracking::Detection personAt(double x, double y, double z)
{
  map_tracking::Detection d;
  d.label = "person";
  d.class_id = 0;
  d.score = 0.9f;
  d.x1 = 10;
  d.y1 = 20;
  d.x2 = 50;
  d.y2 = 120;
  d.position.x = x;
  d.position.y = y;
  d.position.z = z;
  // variances 0.01 (x right), 0.04 (y down), 0.25 (depth)
  d.position_covariance = {0.01, 0, 0, 0, 0.04, 0, 0, 0, 0.25};
  d.embedding = {0.6f, 0.8f};
  return d;
}

}  // namespace

TEST(DetectionsTransform, PositionsCovariancesKeypointsOrientationInTargetFrame)
{
  map_tracking::Detections in;
  in.header.stamp = ros::Time(123, 456);
  in.header.frame_id = "front_color_optical_frame";
  in.camera = "front";
  in.detector = "centernet_pose";
  in.detections.push_back(personAt(1.0, 0.5, 4.0));
  map_tracking::Keypoint valid;
  valid.name = "nose";
  valid.valid = true;
  valid.position.x = 1.0;
  valid.position.y = -0.6;
  valid.position.z = 4.0;
  map_tracking::Keypoint invalid;
  invalid.name = "left_ear";
  invalid.valid = false;
  in.detections[0].keypoints = {valid, invalid};
  in.detections[0].has_orientation = true;  // identity: facing the optical x axis
  in.detections[0].orientation.w = 1.0;

  map_tracking::Detections out;
  const auto r = map_tracking::transformDetections(in, map_tracking::toRigidTransform(opticalInMap()), "map", out);
  EXPECT_EQ(0u, r.dropped_non_finite);
  EXPECT_EQ("map", out.header.frame_id);
  EXPECT_EQ(in.header.stamp, out.header.stamp);
  EXPECT_EQ("front", out.camera);
  EXPECT_EQ("centernet_pose", out.detector);
  ASSERT_EQ(1u, out.detections.size());
  const auto& d = out.detections[0];
  // x_m = x_o + 2 = 3, y_m = z_o + 1.2 = 5.2, z_m = -y_o + 1.1 = 0.6
  EXPECT_NEAR(3.0, d.position.x, 1e-12);
  EXPECT_NEAR(5.2, d.position.y, 1e-12);
  EXPECT_NEAR(0.6, d.position.z, 1e-12);
  // Depth variance (optical z) becomes map y, down (optical y) becomes map z.
  const double expected_cov[9] = {0.01, 0, 0, 0, 0.25, 0, 0, 0, 0.04};
  for (int i = 0; i < 9; ++i)
  {
    EXPECT_NEAR(expected_cov[i], d.position_covariance[i], 1e-12) << i;
  }
  ASSERT_EQ(2u, d.keypoints.size());
  EXPECT_TRUE(d.keypoints[0].valid);
  EXPECT_NEAR(3.0, d.keypoints[0].position.x, 1e-12);
  EXPECT_NEAR(5.2, d.keypoints[0].position.y, 1e-12);
  EXPECT_NEAR(1.7, d.keypoints[0].position.z, 1e-12);
  EXPECT_FALSE(d.keypoints[1].valid);
  EXPECT_EQ(0.0, d.keypoints[1].position.x);
  // Facing optical x = facing map x: the orientation is the rotation itself.
  ASSERT_TRUE(d.has_orientation);
  const Eigen::Quaterniond q(d.orientation.w, d.orientation.x, d.orientation.y, d.orientation.z);
  const Eigen::Vector3d facing = q * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(1.0, facing.x(), 1e-12);
  EXPECT_NEAR(0.0, facing.y(), 1e-12);
  // Everything else unchanged.
  EXPECT_EQ("person", d.label);
  EXPECT_FLOAT_EQ(0.9f, d.score);
  EXPECT_FLOAT_EQ(50.0f, d.x2);
  ASSERT_EQ(2u, d.embedding.size());
  EXPECT_FLOAT_EQ(0.8f, d.embedding[1]);
}

TEST(DetectionsTransform, NonFiniteDetectionsAreDroppedAndCounted)
{
  map_tracking::Detections in;
  in.header.frame_id = "cam";
  const double nan = std::numeric_limits<double>::quiet_NaN();
  in.detections.push_back(personAt(nan, 0.0, 2.0));
  in.detections.push_back(personAt(0.0, 0.0, 2.0));
  in.detections.push_back(personAt(0.0, std::numeric_limits<double>::infinity(), 2.0));
  auto bad_cov = personAt(0.5, 0.0, 3.0);
  bad_cov.position_covariance[8] = nan;
  in.detections.push_back(bad_cov);
  auto bad_kp = personAt(0.0, 0.0, 5.0);
  map_tracking::Keypoint k;
  k.valid = true;
  k.position.x = nan;
  bad_kp.keypoints.push_back(k);
  bad_kp.has_orientation = true;
  bad_kp.orientation.w = 0.0;  // zero quaternion
  in.detections.push_back(bad_kp);

  map_tracking::Detections out;
  const auto r = map_tracking::transformDetections(in, map_tracking::transform::RigidTransform(), "map", out);
  EXPECT_EQ(3u, r.dropped_non_finite);
  EXPECT_EQ(1u, r.keypoints_invalidated);
  EXPECT_EQ(1u, r.orientations_invalidated);
  ASSERT_EQ(2u, out.detections.size());
  EXPECT_NEAR(2.0, out.detections[0].position.z, 1e-12);
  EXPECT_NEAR(5.0, out.detections[1].position.z, 1e-12);
  EXPECT_FALSE(out.detections[1].keypoints[0].valid);
  EXPECT_FALSE(out.detections[1].has_orientation);
}

TEST(DetectionsTransform, UnknownDepthVarianceKeepsTheConvention)
{
  map_tracking::Detections in;
  in.header.frame_id = "cam";
  auto d = personAt(0.0, 0.0, 2.0);
  d.position_covariance = {0.01, 0, 0, 0, 0.01, 0, 0, 0, -1};
  in.detections.push_back(d);
  map_tracking::Detections out;
  map_tracking::transformDetections(in, map_tracking::toRigidTransform(opticalInMap()), "map", out);
  ASSERT_EQ(1u, out.detections.size());
  const auto& c = out.detections[0].position_covariance;
  EXPECT_NEAR(0.01, c[0], 1e-12);
  EXPECT_EQ(-1.0, c[4]);  // depth -> map y: unknown
  EXPECT_NEAR(0.01, c[8], 1e-12);
  EXPECT_EQ(0.0, c[1]);
  EXPECT_EQ(0.0, c[5]);
}

TEST(DetectionsTransform, ZeroQuaternionInTransformThrows)
{
  geometry_msgs::Transform t;  // all zero
  EXPECT_THROW(map_tracking::toRigidTransform(t), std::invalid_argument);
}

TEST(DetectionsTransform, TheCameraViewMovesWithTheDetections)
{
  map_tracking::Detections in;
  in.header.frame_id = "cam";
  in.view.width = 640;
  in.view.height = 480;
  in.view.fx = in.view.fy = 500.0;
  in.view.pose.orientation.w = 1.0;  // the detector's view: the optical frame itself
  const geometry_msgs::Transform t = opticalInMap();
  map_tracking::Detections out;
  map_tracking::transformDetections(in, map_tracking::toRigidTransform(t), "map", out);
  EXPECT_EQ(640u, out.view.width);
  EXPECT_DOUBLE_EQ(500.0, out.view.fx);
  EXPECT_NEAR(2.0, out.view.pose.position.x, 1e-12);  // the camera's origin in map
  EXPECT_NEAR(1.2, out.view.pose.position.y, 1e-12);
  EXPECT_NEAR(1.1, out.view.pose.position.z, 1e-12);
  EXPECT_NEAR(t.rotation.w, out.view.pose.orientation.w, 1e-12);  // its orientation: the transform's
  EXPECT_NEAR(t.rotation.x, out.view.pose.orientation.x, 1e-12);

  // No view stays no view; a view with a broken pose becomes none rather than a wrong one.
  in.view.width = 0;
  map_tracking::transformDetections(in, map_tracking::toRigidTransform(t), "map", out);
  EXPECT_EQ(0u, out.view.width);
  in.view.width = 640;
  in.view.pose.orientation.w = 0.0;
  map_tracking::transformDetections(in, map_tracking::toRigidTransform(t), "map", out);
  EXPECT_EQ(0u, out.view.width);
  EXPECT_EQ(0u, out.view.height);
}
