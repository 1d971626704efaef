// Optimal linear assignment (shortest augmenting path Hungarian / Jonker-Volgenant), with
// infeasible pairs, on rectangular matrices.
#pragma once

#include <utility>
#include <vector>

#include <Eigen/Core>

namespace map_tracking
{
namespace tracking
{

/// Cost of a pair that must not be matched (any entry > max_cost or not finite counts too).
constexpr double kInfeasibleCost = 1e18;

/// Dense rectangular assignment: every row is assigned a distinct column when rows <= cols
/// (every column a row otherwise), minimising the total cost. All entries must be finite.
/// row_to_col receives the column of each row (-1 when unassigned). Returns the total cost.
/// Reuses its buffers between calls (no allocation once they are large enough).
class DenseAssignmentSolver
{
public:
  double solve(const Eigen::Ref<const Eigen::MatrixXd>& cost, std::vector<int>& row_to_col);

private:
  std::vector<double> u_, v_, min_v_, transposed_;
  std::vector<int> p_, way_;
  std::vector<char> used_;
};

/// One candidate pair of a sparse assignment problem.
struct SparseEntry
{
  int row;
  int col;
  double cost;
};

/// Gated assignment. Pairs with cost <= max_cost are feasible. Returns the set of feasible pairs
/// (row, col), each row and column at most once, that minimises sum(cost - max_cost), i.e. the
/// optimal matching where leaving a row or column unmatched costs max_cost (deep_sort's
/// min_cost_matching semantics, exactly). The problem is split into connected components of the
/// feasibility graph, so sparse gated problems with 1000 objects cost little.
class LinearAssignment
{
public:
  /// matches is cleared and receives the pairs sorted by row.
  void solve(const Eigen::Ref<const Eigen::MatrixXd>& cost, double max_cost,
             std::vector<std::pair<int, int>>& matches);

  /// The same problem given by its candidate pairs only (rows x cols; every pair not listed is
  /// infeasible; each (row, col) at most once). Costs only the listed pairs plus the components.
  void solveSparse(int rows, int cols, const std::vector<SparseEntry>& entries, double max_cost,
                   std::vector<std::pair<int, int>>& matches);

private:
  DenseAssignmentSolver dense_;
  std::vector<SparseEntry> entries_;
  std::vector<int> parent_, root_, order_, local_, component_rows_, component_cols_;
  std::vector<int> component_of_entry_, row_to_col_;
  std::vector<char> sub_feasible_;
  Eigen::MatrixXd sub_;
};

/// Convenience wrapper of LinearAssignment::solve().
std::vector<std::pair<int, int>> solveAssignment(const Eigen::MatrixXd& cost, double max_cost);

}  // namespace tracking
}  // namespace map_tracking
