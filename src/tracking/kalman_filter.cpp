#include <map_tracking/tracking/kalman_filter.h>

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace map_tracking
{
namespace tracking
{

KalmanFilter::KalmanFilter(const KalmanFilterConfig& config) : config_(config) {}

void KalmanFilter::initiate(const Eigen::Vector3d& z, const Eigen::Matrix3d& R, StateVector& mean,
                            StateCovariance& covariance) const
{
  mean.setZero();
  mean.head<3>() = z;
  covariance.setZero();
  covariance.topLeftCorner<3, 3>() = R;
  const double vxy = config_.initial_velocity_std_xy * config_.initial_velocity_std_xy;
  const double vz = config_.initial_velocity_std_z * config_.initial_velocity_std_z;
  covariance(StateMemberVx, StateMemberVx) = vxy;
  covariance(StateMemberVy, StateMemberVy) = vxy;
  covariance(StateMemberVz, StateMemberVz) = vz;
}

StateCovariance KalmanFilter::processNoise(double dt) const
{
  StateCovariance q = StateCovariance::Zero();
  const double dt2 = dt * dt;
  const double a = dt2 * dt / 3.0, b = dt2 / 2.0, c = dt;
  for (int i = 0; i < 3; ++i)
  {
    const double s = i < 2 ? config_.accel_noise_xy : config_.accel_noise_z;
    const double s2 = s * s;
    q(i, i) = a * s2;
    q(i, i + 3) = b * s2;
    q(i + 3, i) = b * s2;
    q(i + 3, i + 3) = c * s2;
  }
  return q;
}

void KalmanFilter::predict(StateVector& mean, StateCovariance& covariance, double dt) const
{
  if (!(dt > 0.0))
    return;
  mean.head<3>() += dt * mean.tail<3>();
  // P' = F P F' with F = [I dt*I; 0 I], written out blockwise.
  const Eigen::Matrix3d pp = covariance.topLeftCorner<3, 3>();
  const Eigen::Matrix3d pv = covariance.topRightCorner<3, 3>();
  const Eigen::Matrix3d vv = covariance.bottomRightCorner<3, 3>();
  const Eigen::Matrix3d new_pv = pv + dt * vv;
  covariance.topLeftCorner<3, 3>() = pp + dt * (pv + pv.transpose()) + dt * dt * vv;
  covariance.topRightCorner<3, 3>() = new_pv;
  covariance.bottomLeftCorner<3, 3>() = new_pv.transpose();
  covariance += processNoise(dt);
}

void KalmanFilter::project(const StateVector& mean, const StateCovariance& covariance,
                           const Eigen::Matrix3d& R, Eigen::Vector3d& projected_mean,
                           Eigen::Matrix3d& innovation_covariance)
{
  projected_mean = mean.head<3>();
  innovation_covariance = covariance.topLeftCorner<3, 3>() + R;
}

double KalmanFilter::mahalanobisSquared(const StateVector& mean, const StateCovariance& covariance,
                                        const Eigen::Vector3d& z, const Eigen::Matrix3d& R)
{
  const Eigen::Matrix3d S = covariance.topLeftCorner<3, 3>() + R;
  const Eigen::Vector3d y = z - mean.head<3>();
  Eigen::LLT<Eigen::Matrix3d> llt(S);
  if (llt.info() != Eigen::Success)
    return std::numeric_limits<double>::infinity();
  return y.dot(llt.solve(y));
}

double KalmanFilter::update(StateVector& mean, StateCovariance& covariance, const Eigen::Vector3d& z,
                            const Eigen::Matrix3d& R)
{
  const Eigen::Matrix3d S = covariance.topLeftCorner<3, 3>() + R;
  Eigen::LLT<Eigen::Matrix3d> llt(S);
  const Eigen::Vector3d y = z - mean.head<3>();
  // K = P H' S^-1  (6x3); P H' is the left 6x3 block of P.
  const Eigen::Matrix<double, STATE_SIZE, 3> pht = covariance.leftCols<3>();
  const Eigen::Matrix<double, STATE_SIZE, 3> K = llt.solve(pht.transpose()).transpose();
  mean += K * y;
  // Joseph form: P = (I - K H) P (I - K H)' + K R K'.
  StateCovariance ikh = StateCovariance::Identity();
  ikh.leftCols<3>() -= K;
  covariance = (ikh * covariance * ikh.transpose() + K * R * K.transpose()).eval();
  covariance = 0.5 * (covariance + covariance.transpose()).eval();
  return y.dot(llt.solve(y));
}

double wrapAngle(double angle)
{
  double a = std::remainder(angle, 2.0 * M_PI);  // [-pi, pi]
  if (a <= -M_PI)
    a += 2.0 * M_PI;
  return a;
}

void YawFilter::predict(double dt, double noise)
{
  if (initialized && dt > 0.0)
    variance += noise * noise * dt;
}

void YawFilter::update(double measured_yaw, double measurement_variance)
{
  if (!initialized)
  {
    initialized = true;
    yaw = wrapAngle(measured_yaw);
    variance = measurement_variance;
    return;
  }
  const double innovation = wrapAngle(measured_yaw - yaw);
  const double gain = variance / (variance + measurement_variance);
  yaw = wrapAngle(yaw + gain * innovation);
  variance = (1.0 - gain) * variance;
}

}  // namespace tracking
}  // namespace map_tracking
