// Constant-velocity Kalman filter in 3D (position + velocity) and a scalar heading filter.
// Stateless with respect to tracks, as in nwojke/deep_sort: every function takes the mean and
// covariance it works on, so a track's state can be predicted to any time without changing it.
#pragma once

#include <Eigen/Core>

namespace map_tracking
{
namespace tracking
{

/// Layout of the state vector (robot_localization style).
enum StateMembers
{
  StateMemberX = 0,   ///< position x (m)
  StateMemberY,       ///< position y (m)
  StateMemberZ,       ///< position z (m)
  StateMemberVx,      ///< velocity x (m/s)
  StateMemberVy,      ///< velocity y (m/s)
  StateMemberVz,      ///< velocity z (m/s)
};
constexpr int STATE_SIZE = 6;
constexpr int POSITION_SIZE = 3;

using StateVector = Eigen::Matrix<double, STATE_SIZE, 1>;
using StateCovariance = Eigen::Matrix<double, STATE_SIZE, STATE_SIZE>;

/// Noise parameters of the motion model, physical units: TrackerConfig::kalman. The field names are
/// the tracker's parameter names and the defaults config/tracker.yaml's values (a test checks).
struct KalmanFilterConfig
{
  /// Acceleration noise sigma_a in x and y (m/s^2, >= 0): continuous white acceleration with spectral
  /// density q = sigma_a^2 * 1 s, i.e. the velocity gains sigma_a^2 (m/s)^2 of variance per second.
  double accel_noise_xy = 0.5;
  /// The same in z (m/s^2, >= 0); people and objects hardly move vertically.
  double accel_noise_z = 0.3;
  /// Std of the velocity of a new track in x and y (m/s, > 0) and in z.
  double initial_velocity_std_xy = 1.0;
  double initial_velocity_std_z = 0.2;
};

/// Constant-velocity model: x' = x + v dt, v' = v. Process noise from continuous white
/// acceleration (per axis Q = q [dt^3/3 dt^2/2; dt^2/2 dt], q = sigma_a^2 * 1 s), so predicting
/// once over 1 s or 15 times over 1/15 s gives the same covariance: the result does not depend
/// on how many cameras step the filter. The measurement is the position (H = [I 0]).
class KalmanFilter
{
public:
  explicit KalmanFilter(const KalmanFilterConfig& config = KalmanFilterConfig());

  /// New state from one position measurement z with covariance R (already floored): position
  /// and its covariance from the measurement, velocity 0 with the configured initial std.
  void initiate(const Eigen::Vector3d& z, const Eigen::Matrix3d& R, StateVector& mean,
                StateCovariance& covariance) const;

  /// Propagates mean and covariance by dt seconds. dt <= 0 leaves them unchanged (the tracker
  /// never predicts backwards).
  void predict(StateVector& mean, StateCovariance& covariance, double dt) const;

  /// The process noise Q(dt) added by predict().
  StateCovariance processNoise(double dt) const;

  /// Measurement-space projection: predicted position and innovation covariance S = HPH' + R.
  static void project(const StateVector& mean, const StateCovariance& covariance,
                      const Eigen::Matrix3d& R, Eigen::Vector3d& projected_mean,
                      Eigen::Matrix3d& innovation_covariance);

  /// Kalman update with position measurement z (covariance R). Joseph form, so the covariance
  /// stays symmetric positive definite. Returns the squared Mahalanobis distance of z before the
  /// update.
  static double update(StateVector& mean, StateCovariance& covariance, const Eigen::Vector3d& z,
                       const Eigen::Matrix3d& R);

  /// Squared Mahalanobis distance of z from the predicted position under S = HPH' + R. Compare
  /// with the chi-square quantile for 3 degrees of freedom (0.95: 7.8147) to gate.
  static double mahalanobisSquared(const StateVector& mean, const StateCovariance& covariance,
                                   const Eigen::Vector3d& z, const Eigen::Matrix3d& R);

  const KalmanFilterConfig& config() const { return config_; }

private:
  KalmanFilterConfig config_;
};

/// Heading (yaw about z) as a random walk, kept apart from the position filter so the 6x6
/// covariance matches the Track message and tracks without heading pay nothing. Angles are
/// wrapped to (-pi, pi]; innovations are wrapped, so 179 deg and -179 deg are 2 deg apart.
struct YawFilter
{
  bool initialized = false;
  double yaw = 0.0;        ///< rad, in (-pi, pi]
  double variance = 0.0;   ///< rad^2

  /// Grows the variance by noise^2 * dt (noise in rad/sqrt(s)); no-op when not initialised.
  void predict(double dt, double noise);
  /// Fuses a measured yaw with variance measurement_variance (> 0). Initialises when needed.
  void update(double measured_yaw, double measurement_variance);
};

/// Wraps an angle to (-pi, pi].
double wrapAngle(double angle);

}  // namespace tracking
}  // namespace map_tracking
