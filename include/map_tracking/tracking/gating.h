// Gating (tracker.h step 3): the admissible (track, detection) pairs of one batch.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace map_tracking
{
namespace tracking
{

/// What the gate needs of a track: its predicted position, position covariance and label; and, for a
/// track that may be re-found by appearance, a reach: detections within `reach` metres of `anchor` are
/// admissible too (Gate::withinReach), however far from the prediction.
struct GateTrack
{
  Eigen::Vector3d position;
  Eigen::Matrix3d covariance;
  int label = -1;  ///< index into the batch's labels; -1: no detection of its label in the batch
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
  double reach = 0.0;  ///< m; 0: none
};

/// What the gate needs of a detection: its position, measurement covariance R and label.
struct GateDetection
{
  Eigen::Vector3d position;
  Eigen::Matrix3d covariance;
  int label = -1;
};

/// A pair is admissible when the labels are equal and the squared Mahalanobis distance of the
/// detection from the track under S = P + R is at most the threshold. Detections are swept in x
/// order, so each track visits only those within reach (|y|^2 / lambda_max(S) <= d^2 and
/// lambda_max(S) <= trace(S) give a cheap rejection before the Cholesky solve); the admissible
/// pairs are kept per track. Buffers are reused between batches.
class Gate
{
public:
  void build(const std::vector<GateTrack>& tracks, const std::vector<GateDetection>& detections, double threshold);

  /// Squared Mahalanobis distance of an admissible pair (above the threshold for one admitted by reach
  /// alone); +infinity otherwise.
  double squaredDistance(int track, int detection) const;

  /// Whether an admissible pair lies within the track's reach of its anchor.
  bool withinReach(int track, int detection) const;

  /// Appends the admissible detections of `track`, in x order.
  void candidates(int track, std::vector<int>& out) const;

  std::size_t numPairs() const { return detection_.size(); }

private:
  std::vector<int> by_x_;
  std::vector<double> x_, trace_R_;
  std::vector<int> begin_, detection_;
  std::vector<double> d2_;
  std::vector<char> reached_;
};

}  // namespace tracking
}  // namespace map_tracking
