// Gating and camera views: the admissible pairs of one batch, what a camera sees, what hides a track.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <map_tracking/tracking/camera_view.h>
#include <map_tracking/tracking/gating.h>

#include "forward_camera.h"

using namespace map_tracking::tracking;

namespace
{
GateTrack track(double x, double y, double variance, int label = 0)
{
  return {Eigen::Vector3d(x, y, 1.0), Eigen::Matrix3d::Identity() * variance, label};
}
GateDetection detection(double x, double y, double variance, int label = 0)
{
  return {Eigen::Vector3d(x, y, 1.0), Eigen::Matrix3d::Identity() * variance, label};
}
}  // namespace

TEST(Gate, AdmitsPairsWithinTheChiSquareBoundOfTheirJointCovariance)
{
  Gate gate;
  // S = 0.02 + 0.02 = 0.04 m^2 per axis: 0.5 m away is d^2 = 6.25 (inside 7.81), 0.6 m is 9 (outside).
  gate.build({track(0.0, 0.0, 0.02)}, {detection(0.5, 0.0, 0.02), detection(0.0, 0.6, 0.02)}, 7.8147);
  EXPECT_NEAR(gate.squaredDistance(0, 0), 6.25, 1e-9);
  EXPECT_TRUE(std::isinf(gate.squaredDistance(0, 1)));
  EXPECT_EQ(gate.numPairs(), 1u);
}

TEST(Gate, NeverAdmitsAnotherLabelAndListsCandidatesInXOrder)
{
  Gate gate;
  gate.build({track(0.0, 0.0, 1.0, 0), track(0.0, 0.0, 1.0, -1)},
             {detection(0.4, 0.0, 0.1, 0), detection(-0.3, 0.0, 0.1, 0), detection(0.1, 0.0, 0.1, 1)}, 7.8147);
  std::vector<int> out;
  gate.candidates(0, out);
  EXPECT_EQ(out, (std::vector<int>{1, 0})) << "the label-1 detection is not admissible; x order";
  out.clear();
  gate.candidates(1, out);
  EXPECT_TRUE(out.empty()) << "a track whose label no detection has (-1) gets no pair";
  // Negative control: a wider gate admits more, never another label.
  gate.build({track(0.0, 0.0, 1.0, 0)}, {detection(3.0, 0.0, 0.1, 0), detection(0.1, 0.0, 0.1, 1)}, 7.8147);
  EXPECT_EQ(gate.numPairs(), 0u);
  gate.build({track(0.0, 0.0, 1.0, 0)}, {detection(3.0, 0.0, 0.1, 0), detection(0.1, 0.0, 0.1, 1)}, 16.2662);
  EXPECT_EQ(gate.numPairs(), 1u);
}

using map_tracking::tracking::test::forwardCamera;

TEST(CameraView, SeesWhatIsInFrontWithinRangeAndInsideTheImage)
{
  const CameraView v = forwardCamera();
  EXPECT_TRUE(v.sees(Eigen::Vector3d(3.0, 0.0, 1.0)));
  EXPECT_TRUE(v.sees(Eigen::Vector3d(3.0, 2.5, 1.0))) << "40 deg left: inside the 45 deg half angle";
  EXPECT_FALSE(v.sees(Eigen::Vector3d(3.0, 3.5, 1.0))) << "beyond the left edge";
  EXPECT_FALSE(v.sees(Eigen::Vector3d(-3.0, 0.0, 1.0))) << "behind the camera";
  EXPECT_FALSE(v.sees(Eigen::Vector3d(9.0, 0.0, 1.0))) << "beyond max_range";
  EXPECT_FALSE(v.sees(Eigen::Vector3d(3.0, 2.9, 1.0))) << "in the 5 % margin of the left edge";
  EXPECT_TRUE(v.sees(Eigen::Vector3d(3.0, 2.9, 1.0), 0.0));
  CameraView none;
  EXPECT_FALSE(none.sees(Eigen::Vector3d(3.0, 0.0, 1.0))) << "no view sees nothing";
  EXPECT_EQ(none.validate(), "");
  CameraView bad = forwardCamera();
  bad.fx = 0.0;
  EXPECT_NE(bad.validate().find("fx"), std::string::npos);
}

TEST(CameraView, ANearerDetectionOnTheSameBearingHidesATrack)
{
  const CameraView v = forwardCamera();
  const Eigen::Vector3d far(5.0, 0.2, 1.0);
  EXPECT_TRUE(occluded(v, far, {Eigen::Vector3d(2.0, 0.0, 1.0)}));
  EXPECT_FALSE(occluded(v, far, {Eigen::Vector3d(2.0, 1.5, 1.0)})) << "another bearing";
  EXPECT_FALSE(occluded(v, far, {Eigen::Vector3d(4.9, 0.2, 1.0)})) << "not nearer by depth_gap";
  EXPECT_FALSE(occluded(v, far, {Eigen::Vector3d(7.0, 0.2, 1.0)})) << "behind it";
  EXPECT_FALSE(occluded(v, far, {})) << "nothing in front";
}
