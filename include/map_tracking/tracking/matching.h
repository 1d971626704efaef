// DeepSORT association on index sets: min-cost matching and the matching cascade.
#pragma once

#include <functional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include <map_tracking/tracking/linear_assignment.h>

namespace map_tracking
{
namespace tracking
{

/// Cost of associating track `t` with detection `d` (indices into the caller's arrays).
/// Return kInfeasibleCost (or anything > max_cost) for pairs outside the gate.
using CostFunction = std::function<double(int t, int d)>;

/// Optional sparsity: appends to `detections` every detection index that may be feasible for
/// track `t` (a superset is fine; pairs not listed are infeasible). With it, a matching costs
/// the candidate pairs only instead of tracks x detections.
using CandidateFunction = std::function<void(int t, std::vector<int>& detections)>;

struct MatchResult
{
  std::vector<std::pair<int, int>> matches;  ///< (track index, detection index)
  std::vector<int> unmatched_tracks;
  std::vector<int> unmatched_detections;
  void clear()
  {
    matches.clear();
    unmatched_tracks.clear();
    unmatched_detections.clear();
  }
};

/// Reusable association engine (keeps its buffers between frames).
class Matcher
{
public:
  /// Optimal gated matching of the given tracks and detections (LinearAssignment semantics).
  /// Appends to `out` (call out.clear() first for a fresh result).
  void minCostMatching(const CostFunction& cost, double max_cost,
                       const std::vector<int>& tracks, const std::vector<int>& detections,
                       MatchResult& out, const CandidateFunction* candidates = nullptr);

  /// DeepSORT's matching cascade: tracks are matched level by level in increasing `levels`
  /// (levels[i] belongs to tracks[i]; the tracker uses the time since update in steps of
  /// TrackerConfig::cascade_step), each level against the detections still unmatched, so a
  /// recently seen track wins a detection over one whose prediction is older and wider.
  /// `out` is cleared and receives the matches and what is left of both sets.
  void matchingCascade(const CostFunction& cost, double max_cost, const std::vector<int>& tracks,
                       const std::vector<int>& levels, const std::vector<int>& detections,
                       MatchResult& out, const CandidateFunction* candidates = nullptr);

private:
  LinearAssignment assignment_;
  Eigen::MatrixXd cost_;
  std::vector<std::pair<int, int>> local_matches_;
  std::vector<int> order_, level_tracks_, remaining_, next_remaining_, candidates_, column_of_;
  std::vector<SparseEntry> entries_;
  MatchResult level_result_;
  std::vector<char> detection_taken_, track_taken_;
};

}  // namespace tracking
}  // namespace map_tracking
