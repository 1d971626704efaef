// KalmanFilter and YawFilter against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include <map_tracking/tracking/kalman_filter.h>

using namespace map_tracking::tracking;

TEST(KalmanFilter, InitiateTakesPositionFromMeasurementAndZeroVelocity)
{
  KalmanFilter kf;  // initial velocity std 1.0 (xy) and 0.2 (z) m/s
  StateVector x;
  StateCovariance P;
  const Eigen::Matrix3d R = Eigen::Vector3d(0.01, 0.02, 0.03).asDiagonal();
  kf.initiate(Eigen::Vector3d(1, 2, 3), R, x, P);
  EXPECT_EQ(x(StateMemberX), 1.0);
  EXPECT_EQ(x(StateMemberY), 2.0);
  EXPECT_EQ(x(StateMemberZ), 3.0);
  EXPECT_EQ(x.tail<3>().norm(), 0.0);
  EXPECT_TRUE((P.topLeftCorner<3, 3>().isApprox(R)));
  EXPECT_DOUBLE_EQ(P(StateMemberVx, StateMemberVx), 1.0);
  EXPECT_DOUBLE_EQ(P(StateMemberVy, StateMemberVy), 1.0);
  EXPECT_DOUBLE_EQ(P(StateMemberVz, StateMemberVz), 0.04);
  EXPECT_EQ((P.topRightCorner<3, 3>().norm()), 0.0);
}

TEST(KalmanFilter, PredictMatchesHandComputedValues)
{
  KalmanFilterConfig config;
  config.accel_noise_xy = 1.5;
  config.accel_noise_z = 0.3;
  KalmanFilter kf(config);
  StateVector x;
  x << 1, 2, 3, 0.5, -1, 0;
  StateCovariance P = StateCovariance::Zero();
  P.diagonal() << 0.1, 0.1, 0.1, 1, 1, 0.04;
  kf.predict(x, P, 0.5);
  // x' = x + v dt
  EXPECT_DOUBLE_EQ(x(StateMemberX), 1.25);
  EXPECT_DOUBLE_EQ(x(StateMemberY), 1.5);
  EXPECT_DOUBLE_EQ(x(StateMemberZ), 3.0);
  EXPECT_DOUBLE_EQ(x(StateMemberVx), 0.5);
  // Continuous white acceleration, q = s^2:
  // P'pp = Ppp + dt^2 Pvv + q dt^3/3; P'pv = dt Pvv + q dt^2/2; P'vv = Pvv + q dt.
  EXPECT_NEAR(P(StateMemberX, StateMemberX), 0.1 + 0.25 + 2.25 * 0.125 / 3, 1e-12);
  EXPECT_NEAR(P(StateMemberX, StateMemberVx), 0.5 + 2.25 * 0.25 / 2, 1e-12);
  EXPECT_NEAR(P(StateMemberVx, StateMemberX), 0.5 + 2.25 * 0.25 / 2, 1e-12);
  EXPECT_NEAR(P(StateMemberVx, StateMemberVx), 1.0 + 2.25 * 0.5, 1e-12);
  EXPECT_NEAR(P(StateMemberZ, StateMemberZ), 0.1 + 0.25 * 0.04 + 0.09 * 0.125 / 3, 1e-12);
  EXPECT_NEAR(P(StateMemberZ, StateMemberVz), 0.5 * 0.04 + 0.09 * 0.25 / 2, 1e-12);
  EXPECT_NEAR(P(StateMemberVz, StateMemberVz), 0.04 + 0.09 * 0.5, 1e-12);
  EXPECT_EQ(P(StateMemberX, StateMemberY), 0.0) << "axes stay independent";
  EXPECT_TRUE(P.isApprox(P.transpose()));
}

TEST(KalmanFilter, PredictionDoesNotDependOnTheStepSize)
{
  KalmanFilter kf;
  StateVector x1, x2;
  x1 << 1, 2, 3, 0.5, -1, 0.1;
  x2 = x1;
  StateCovariance P1 = StateCovariance::Identity() * 0.3, P2 = P1;
  kf.predict(x1, P1, 1.0);
  for (int k = 0; k < 15; ++k)
    kf.predict(x2, P2, 1.0 / 15.0);
  EXPECT_TRUE(x1.isApprox(x2, 1e-12));
  EXPECT_TRUE(P1.isApprox(P2, 1e-12)) << P1 << "\n\n" << P2;
}

TEST(KalmanFilter, PredictWithNonPositiveDtIsANoOp)
{
  KalmanFilter kf;
  StateVector x;
  x << 1, 2, 3, 1, 1, 1;
  StateCovariance P = StateCovariance::Identity();
  const StateVector x0 = x;
  const StateCovariance P0 = P;
  kf.predict(x, P, 0.0);
  kf.predict(x, P, -1.0);
  EXPECT_EQ(x, x0);
  EXPECT_EQ(P, P0);
}

TEST(KalmanFilter, UpdateMatchesHandComputedValues)
{
  // x axis: Ppp = 2, Ppv = 1, Pvv = 1, R = 2 -> S = 4, K = (0.5, 0.25).
  StateVector x = StateVector::Zero();
  StateCovariance P = StateCovariance::Identity();
  P(StateMemberX, StateMemberX) = 2.0;
  P(StateMemberX, StateMemberVx) = P(StateMemberVx, StateMemberX) = 1.0;
  const Eigen::Matrix3d R = Eigen::Vector3d(2.0, 1.0, 1.0).asDiagonal();
  const double d2 = KalmanFilter::update(x, P, Eigen::Vector3d(4, 0, 0), R);
  EXPECT_NEAR(d2, 16.0 / 4.0, 1e-12);
  EXPECT_NEAR(x(StateMemberX), 2.0, 1e-12);
  EXPECT_NEAR(x(StateMemberVx), 1.0, 1e-12);
  EXPECT_NEAR(P(StateMemberX, StateMemberX), 1.0, 1e-12);
  EXPECT_NEAR(P(StateMemberX, StateMemberVx), 0.5, 1e-12);
  EXPECT_NEAR(P(StateMemberVx, StateMemberVx), 0.75, 1e-12);
  // y axis: Ppp = 1, R = 1 -> K = 0.5, variance halves, no measurement residual.
  EXPECT_NEAR(P(StateMemberY, StateMemberY), 0.5, 1e-12);
  EXPECT_NEAR(x(StateMemberY), 0.0, 1e-12);
  EXPECT_TRUE(P.isApprox(P.transpose()));
}

TEST(KalmanFilter, MahalanobisDistanceUsesInnovationCovariance)
{
  StateVector x = StateVector::Zero();
  StateCovariance P = StateCovariance::Identity() * 0.5;
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 0.5;  // S = I
  EXPECT_NEAR(KalmanFilter::mahalanobisSquared(x, P, Eigen::Vector3d(1, 2, 2), R), 9.0, 1e-12);
  const Eigen::Matrix3d R2 = Eigen::Matrix3d::Identity() * 3.5;  // S = 4 I
  EXPECT_NEAR(KalmanFilter::mahalanobisSquared(x, P, Eigen::Vector3d(1, 2, 2), R2), 9.0 / 4.0, 1e-12);
}

TEST(KalmanFilter, ConvergesOnAConstantVelocityTarget)
{
  KalmanFilterConfig config;
  config.accel_noise_xy = 1.5;  // m/s^2, above the tracker's default: the bounds below were set for it
  KalmanFilter kf(config);
  StateVector x;
  StateCovariance P;
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 0.0025;
  kf.initiate(Eigen::Vector3d(0, 0, 1), R, x, P);
  for (int k = 1; k <= 45; ++k)  // 3 s at 15 Hz, 1.2 m/s along x
  {
    kf.predict(x, P, 1.0 / 15.0);
    KalmanFilter::update(x, P, Eigen::Vector3d(1.2 * k / 15.0, 0, 1), R);
  }
  EXPECT_NEAR(x(StateMemberVx), 1.2, 0.02);
  EXPECT_NEAR(x(StateMemberX), 3.6, 0.01);
  EXPECT_LT(P(StateMemberVx, StateMemberVx), 0.3);
}

TEST(YawFilter, WrapsInnovationAcrossPi)
{
  EXPECT_NEAR(wrapAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrapAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(wrapAngle(0.5 - 4 * M_PI), 0.5, 1e-12);
  YawFilter yaw;
  yaw.update(M_PI - 0.05, 0.1);
  yaw.update(-M_PI + 0.05, 0.1);  // 0.1 rad away, across the cut
  EXPECT_NEAR(std::abs(yaw.yaw), M_PI, 1e-9);
  EXPECT_NEAR(yaw.variance, 0.05, 1e-12);
  yaw.predict(2.0, 0.5);
  EXPECT_NEAR(yaw.variance, 0.05 + 0.25 * 2.0, 1e-12);
}
