// gtest of the ROS-free transform math of map_transformer, against hand-computed values.
#include "map_tracking/transform/rigid_transform.h"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

using map_tracking::transform::isFinite;
using map_tracking::transform::kUnknownVariance;
using map_tracking::transform::RigidTransform;

namespace
{

// Camera optical frame (x right, y down, z forward) in a body frame (x forward, y left, z up):
// the columns of R are the optical axes in body coordinates: x_opt = -y, y_opt = -z, z_opt = x.
// As a quaternion (w, x, y, z) = (0.5, -0.5, 0.5, -0.5) (the REP 103 optical rotation).
const Eigen::Quaterniond kOptical(0.5, -0.5, 0.5, -0.5);

void expectNear(const Eigen::MatrixXd& expected, const Eigen::MatrixXd& actual, double tol = 1e-12)
{
  ASSERT_EQ(expected.rows(), actual.rows());
  ASSERT_EQ(expected.cols(), actual.cols());
  for (int i = 0; i < expected.rows(); ++i)
  {
    for (int j = 0; j < expected.cols(); ++j)
    {
      EXPECT_NEAR(expected(i, j), actual(i, j), tol) << "entry (" << i << ", " << j << ")\nexpected\n"
                                                     << expected << "\nactual\n" << actual;
    }
  }
}

}  // namespace

TEST(RigidTransform, IdentityLeavesEverythingUnchanged)
{
  const RigidTransform t;
  const Eigen::Vector3d p(1.0, -2.0, 3.5);
  expectNear(p, t.point(p));
  Eigen::Matrix3d c;
  c << 1.0, 0.2, 0.0, 0.2, 2.0, 0.1, 0.0, 0.1, 3.0;
  expectNear(c, t.covariance(c));
}

TEST(RigidTransform, OpticalRotationMatrixIsTheHandComputedOne)
{
  const RigidTransform t(kOptical, Eigen::Vector3d::Zero());
  Eigen::Matrix3d expected;
  expected << 0, 0, 1,   //
      -1, 0, 0,          //
      0, -1, 0;
  expectNear(expected, t.rotationMatrix());
}

TEST(RigidTransform, PointInOpticalFrameToBody)
{
  // Camera 0.2 m forward of and 1.1 m above the body origin.
  const RigidTransform t(kOptical, Eigen::Vector3d(0.2, 0.0, 1.1));
  // 1 m right, 0.5 m down, 4 m in front of the camera -> 4.2 m forward, 1 m to the right (y = -1),
  // 0.5 m below the camera (z = 0.6).
  expectNear(Eigen::Vector3d(4.2, -1.0, 0.6), t.point(Eigen::Vector3d(1.0, 0.5, 4.0)));
  // Directions ignore the translation.
  expectNear(Eigen::Vector3d(4.0, -1.0, -0.5), t.vector(Eigen::Vector3d(1.0, 0.5, 4.0)));
}

TEST(RigidTransform, NonNormalisedQuaternionIsNormalised)
{
  const Eigen::Quaterniond scaled(kOptical.w() * 3.0, kOptical.x() * 3.0, kOptical.y() * 3.0, kOptical.z() * 3.0);
  const RigidTransform t(scaled, Eigen::Vector3d::Zero());
  expectNear(Eigen::Vector3d(3.0, -1.0, -2.0), t.point(Eigen::Vector3d(1.0, 2.0, 3.0)));
}

TEST(RigidTransform, DiagonalCovarianceUnderOpticalRotation)
{
  const RigidTransform t(kOptical, Eigen::Vector3d(5.0, 6.0, 7.0));
  // Variances 1 (x right), 4 (y down), 9 (z depth) in the optical frame: depth becomes body x,
  // right becomes body y, down becomes body z. The translation does not matter.
  const Eigen::Matrix3d c = Eigen::Vector3d(1.0, 4.0, 9.0).asDiagonal();
  const Eigen::Matrix3d expected = Eigen::Vector3d(9.0, 1.0, 4.0).asDiagonal();
  expectNear(expected, t.covariance(c));
}

TEST(RigidTransform, CorrelatedCovarianceUnderYaw90)
{
  // 90 deg about z: x' = -y, y' = x. var(x') = var(y) = 2, var(y') = var(x) = 1,
  // cov(x', y') = cov(-y, x) = -0.5, z unchanged.
  const Eigen::Quaterniond yaw90(Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitZ()));
  const RigidTransform t(yaw90, Eigen::Vector3d(1.0, 0.0, 0.0));
  Eigen::Matrix3d c;
  c << 1.0, 0.5, 0.0,  //
      0.5, 2.0, 0.0,   //
      0.0, 0.0, 3.0;
  Eigen::Matrix3d expected;
  expected << 2.0, -0.5, 0.0,  //
      -0.5, 1.0, 0.0,          //
      0.0, 0.0, 3.0;
  expectNear(expected, t.covariance(c));
}

TEST(RigidTransform, UnknownDepthStaysOneUnknownAxisWhenAxisAligned)
{
  // Unknown depth (optical z) maps onto body x exactly: body x unknown, y and z known.
  const RigidTransform t(kOptical, Eigen::Vector3d::Zero());
  const Eigen::Matrix3d c = Eigen::Vector3d(0.04, 0.09, kUnknownVariance).asDiagonal();
  const Eigen::Matrix3d expected = Eigen::Vector3d(kUnknownVariance, 0.04, 0.09).asDiagonal();
  expectNear(expected, t.covariance(c));
}

TEST(RigidTransform, UnknownAxisMixedByRotationMakesEveryTouchedAxisUnknown)
{
  // 45 deg yaw with x unknown: x and y of the target both receive half of the unknown variance,
  // so both are unknown; z keeps its variance.
  const Eigen::Quaterniond yaw45(Eigen::AngleAxisd(M_PI / 4.0, Eigen::Vector3d::UnitZ()));
  const RigidTransform t(yaw45, Eigen::Vector3d::Zero());
  const Eigen::Matrix3d c = Eigen::Vector3d(kUnknownVariance, 0.25, 0.5).asDiagonal();
  const Eigen::Matrix3d expected = Eigen::Vector3d(kUnknownVariance, kUnknownVariance, 0.5).asDiagonal();
  expectNear(expected, t.covariance(c));
}

TEST(RigidTransform, CovarianceStaysSymmetricPositiveWithTracePreserved)
{
  std::mt19937 rng(42);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < 200; ++k)
  {
    const Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
    const RigidTransform t(q, Eigen::Vector3d(n(rng), n(rng), n(rng)));
    Eigen::Matrix3d a;
    for (int i = 0; i < 9; ++i)
    {
      a(i / 3, i % 3) = n(rng);
    }
    const Eigen::Matrix3d c = a * a.transpose() + 1e-3 * Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d out = t.covariance(c);
    expectNear(out, out.transpose(), 1e-12);
    EXPECT_NEAR(c.trace(), out.trace(), 1e-9);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(out);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
    // Transforming back gives the input again.
    expectNear(c, t.inverse().covariance(out), 1e-9);
  }
}

TEST(RigidTransform, OrientationIsRotatedIntoTheTargetFrame)
{
  const RigidTransform t(kOptical, Eigen::Vector3d(1.0, 2.0, 3.0));
  // A person facing the camera's +x (to the right in the image) faces body -y.
  const Eigen::Quaterniond facing = t.orientation(Eigen::Quaterniond::Identity());
  expectNear(Eigen::Vector3d(0.0, -1.0, 0.0), facing * Eigen::Vector3d::UnitX());
  EXPECT_NEAR(1.0, facing.norm(), 1e-12);
  // Facing the camera (optical -z) means facing body -x.
  const Eigen::Quaterniond toward_camera(Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitY()));
  expectNear(Eigen::Vector3d(0.0, 0.0, -1.0), toward_camera * Eigen::Vector3d::UnitX());
  expectNear(Eigen::Vector3d(-1.0, 0.0, 0.0), t.orientation(toward_camera) * Eigen::Vector3d::UnitX());
}

TEST(RigidTransform, InverseAndComposition)
{
  const RigidTransform camera_in_base(kOptical, Eigen::Vector3d(0.2, 0.0, 1.1));
  const RigidTransform base_in_map(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitZ())),
                                   Eigen::Vector3d(2.0, 1.0, 0.0));
  const RigidTransform camera_in_map = base_in_map * camera_in_base;
  const Eigen::Vector3d p(1.0, 0.5, 4.0);
  // camera -> base: (4.2, -1.0, 0.6); base -> map (yaw 90: x' = -y, y' = x, + (2, 1, 0)): (3.0, 5.2, 0.6).
  expectNear(Eigen::Vector3d(3.0, 5.2, 0.6), camera_in_map.point(p), 1e-12);
  expectNear(p, camera_in_map.inverse().point(camera_in_map.point(p)), 1e-12);
}

TEST(RigidTransform, InvalidInputThrows)
{
  EXPECT_THROW(RigidTransform(Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RigidTransform(Eigen::Quaterniond(nan, 0.0, 0.0, 0.0), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(RigidTransform(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, nan, 0.0)),
               std::invalid_argument);
}

TEST(RigidTransform, IsFinite)
{
  EXPECT_TRUE(isFinite(Eigen::Vector3d(1.0, -2.0, 0.0)));
  EXPECT_FALSE(isFinite(Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0)));
  EXPECT_FALSE(isFinite(Eigen::Vector3d(0.0, 0.0, std::numeric_limits<double>::infinity())));
}
