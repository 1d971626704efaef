// validateDetection() and measurementCovariance().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include <map_tracking/tracking/detection.h>

using namespace map_tracking::tracking;

namespace
{
Detection valid()
{
  Detection d;
  d.label = "person";
  d.position = Eigen::Vector3d(1, 2, 0.9);
  d.covariance = Eigen::Vector3d(0.01, 0.01, 0.09).asDiagonal();
  d.embedding = {0.6f, 0.8f};
  return d;
}
const double kNan = std::numeric_limits<double>::quiet_NaN();
}  // namespace

TEST(Detection, ValidDetectionPasses)
{
  EXPECT_EQ(validateDetection(valid(), 2), "");
  EXPECT_EQ(validateDetection(valid(), 0), "") << "0: any length";
  Detection no_embedding = valid();
  no_embedding.embedding.clear();
  EXPECT_EQ(validateDetection(no_embedding, 128), "") << "motion only is fine";
}

TEST(Detection, BadInputIsRejectedWithAReason)
{
  Detection d = valid();
  d.position.y() = kNan;
  EXPECT_NE(validateDetection(d, 2).find("position"), std::string::npos);

  d = valid();
  d.covariance(1, 1) = std::numeric_limits<double>::infinity();
  EXPECT_NE(validateDetection(d, 2).find("not finite"), std::string::npos);

  d = valid();
  d.covariance(0, 1) = 0.005;  // asymmetric
  EXPECT_NE(validateDetection(d, 2).find("symmetric"), std::string::npos);

  d = valid();
  d.covariance(0, 1) = d.covariance(1, 0) = 0.05;  // |corr| > 1
  EXPECT_NE(validateDetection(d, 2).find("positive semi-definite"), std::string::npos);

  d = valid();
  d.covariance(2, 2) = -0.5;
  EXPECT_NE(validateDetection(d, 2).find("positive semi-definite"), std::string::npos);

  d = valid();
  EXPECT_NE(validateDetection(d, 128).find("length 2, expected 128"), std::string::npos);

  d = valid();
  d.embedding = {0.0f, 0.0f};
  EXPECT_NE(validateDetection(d, 2).find("zero norm"), std::string::npos);

  d = valid();
  d.has_yaw = true;
  d.yaw = kNan;
  EXPECT_NE(validateDetection(d, 2).find("yaw"), std::string::npos);
}

TEST(Detection, UnknownDimensionConvention)
{
  Detection d = valid();
  d.covariance = Eigen::Vector3d(0.01, 0.01, -1.0).asDiagonal();  // depth unknown
  EXPECT_EQ(validateDetection(d, 2), "");
  d.covariance(0, 2) = d.covariance(2, 0) = 0.001;
  EXPECT_NE(validateDetection(d, 2), "") << "-1 needs a zero row and column";
  const Eigen::Matrix3d R =
      measurementCovariance(Eigen::Vector3d(0.01, 0.01, -1.0).asDiagonal(), 0.05, 100.0);
  EXPECT_DOUBLE_EQ(R(2, 2), 100.0);
}

TEST(Detection, MeasurementCovarianceIsFloored)
{
  const Eigen::Matrix3d R = measurementCovariance(Eigen::Vector3d(1e-6, 0.01, 0.0).asDiagonal(), 0.05, 100.0);
  EXPECT_DOUBLE_EQ(R(0, 0), 0.0025);
  EXPECT_DOUBLE_EQ(R(1, 1), 0.01);
  EXPECT_DOUBLE_EQ(R(2, 2), 0.0025);
  // Correlated and nearly singular: every eigenvalue is raised to the floor.
  Eigen::Matrix3d c;
  c << 0.04, 0.04, 0, 0.04, 0.04, 0, 0, 0, 0.04;  // rank 2
  const Eigen::Matrix3d Rc = measurementCovariance(c, 0.05, 100.0);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Rc);
  EXPECT_NEAR(es.eigenvalues().minCoeff(), 0.0025, 1e-12);
  EXPECT_NEAR(es.eigenvalues().maxCoeff(), 0.08, 1e-12);
}
