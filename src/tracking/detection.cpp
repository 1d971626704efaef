#include <map_tracking/tracking/detection.h>

#include <cmath>

#include <Eigen/Eigenvalues>

namespace map_tracking
{
namespace tracking
{

std::string validateDetection(const Detection& detection, int expected_embedding_dim)
{
  if (!detection.position.allFinite())
    return "position is not finite";
  if (detection.position.cwiseAbs().maxCoeff() > kMaxCoordinate)
    return "position is more than 1e7 m from the origin";
  const Eigen::Matrix3d& c = detection.covariance;
  if (!c.allFinite())
    return "covariance is not finite";
  if (c.cwiseAbs().maxCoeff() > kMaxVariance)
    return "covariance has an entry above 1e8 m^2";
  Eigen::Matrix3d known = c;
  for (int i = 0; i < 3; ++i)
  {
    if (c(i, i) == -1.0)
    {
      for (int j = 0; j < 3; ++j)
        if (j != i && (c(i, j) != 0.0 || c(j, i) != 0.0))
          return "covariance marks a dimension unknown (-1) but its row/column is not 0";
      known(i, i) = 0.0;
    }
  }
  const double scale = std::max(1.0, known.cwiseAbs().maxCoeff());
  if ((known - known.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale)
    return "covariance is not symmetric";
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(known, Eigen::EigenvaluesOnly);
  if (solver.eigenvalues().minCoeff() < -1e-9 * scale)
    return "covariance is not positive semi-definite";
  if (detection.has_yaw && !std::isfinite(detection.yaw))
    return "yaw is not finite";
  if (detection.has_yaw && !std::isfinite(detection.yaw_variance))
    return "yaw variance is not finite";
  if (!detection.embedding.empty())
  {
    if (expected_embedding_dim > 0 &&
        static_cast<int>(detection.embedding.size()) != expected_embedding_dim)
      return "embedding has length " + std::to_string(detection.embedding.size()) +
             ", expected " + std::to_string(expected_embedding_dim);
    double norm2 = 0.0;
    for (float x : detection.embedding)
    {
      if (!std::isfinite(x))
        return "embedding is not finite";
      norm2 += static_cast<double>(x) * x;
    }
    if (!(norm2 > 0.0))
      return "embedding has zero norm";
  }
  return std::string();
}

Eigen::Matrix3d measurementCovariance(const Eigen::Matrix3d& covariance, double floor_std,
                                      double unknown_variance)
{
  Eigen::Matrix3d c = covariance;
  for (int i = 0; i < 3; ++i)
    if (c(i, i) == -1.0)
      c(i, i) = unknown_variance;
  c = 0.5 * (c + c.transpose()).eval();
  const double floor_var = floor_std * floor_std;
  // Fast path: diagonal and already above the floor (the common detector output).
  if (c(0, 1) == 0.0 && c(0, 2) == 0.0 && c(1, 2) == 0.0)
  {
    for (int i = 0; i < 3; ++i)
      c(i, i) = std::max(c(i, i), floor_var);
    return c;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(c);
  const Eigen::Vector3d values = solver.eigenvalues().cwiseMax(floor_var);
  return solver.eigenvectors() * values.asDiagonal() * solver.eigenvectors().transpose();
}

}  // namespace tracking
}  // namespace map_tracking
