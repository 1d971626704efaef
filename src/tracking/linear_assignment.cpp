#include <map_tracking/tracking/linear_assignment.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace map_tracking
{
namespace tracking
{

double DenseAssignmentSolver::solve(const Eigen::Ref<const Eigen::MatrixXd>& cost,
                                    std::vector<int>& row_to_col)
{
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  row_to_col.assign(rows, -1);
  if (rows == 0 || cols == 0)
    return 0.0;
  // Shortest augmenting path (Hungarian with potentials, O(n^2 m)) for n <= m; transpose else.
  const bool transpose = rows > cols;
  const int n = transpose ? cols : rows;
  const int m = transpose ? rows : cols;
  auto a = [&](int i, int j) { return transpose ? cost(j, i) : cost(i, j); };  // 0-based

  const double inf = std::numeric_limits<double>::infinity();
  u_.assign(n + 1, 0.0);
  v_.assign(m + 1, 0.0);
  p_.assign(m + 1, 0);
  way_.assign(m + 1, 0);
  for (int i = 1; i <= n; ++i)
  {
    p_[0] = i;
    int j0 = 0;
    min_v_.assign(m + 1, inf);
    used_.assign(m + 1, 0);
    do
    {
      used_[j0] = 1;
      const int i0 = p_[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j)
      {
        if (used_[j])
          continue;
        const double cur = a(i0 - 1, j - 1) - u_[i0] - v_[j];
        if (cur < min_v_[j])
        {
          min_v_[j] = cur;
          way_[j] = j0;
        }
        if (min_v_[j] < delta)
        {
          delta = min_v_[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j)
      {
        if (used_[j])
        {
          u_[p_[j]] += delta;
          v_[j] -= delta;
        }
        else
        {
          min_v_[j] -= delta;
        }
      }
      j0 = j1;
    } while (p_[j0] != 0);
    do
    {
      const int j1 = way_[j0];
      p_[j0] = p_[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  double total = 0.0;
  for (int j = 1; j <= m; ++j)
  {
    if (p_[j] == 0)
      continue;
    const int i = p_[j] - 1, jj = j - 1;
    if (transpose)
      row_to_col[jj] = i;
    else
      row_to_col[i] = jj;
    total += a(i, jj);
  }
  return total;
}

namespace
{
int findRoot(std::vector<int>& parent, int x)
{
  while (parent[x] != x)
  {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}
}  // namespace

void LinearAssignment::solve(const Eigen::Ref<const Eigen::MatrixXd>& cost, double max_cost,
                             std::vector<std::pair<int, int>>& matches)
{
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  entries_.clear();
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i)
    {
      const double c = cost(i, j);
      if (std::isfinite(c) && c <= max_cost)
        entries_.push_back({i, j, c});
    }
  std::vector<SparseEntry> entries;
  entries.swap(entries_);
  solveSparse(rows, cols, entries, max_cost, matches);
  entries_.swap(entries);
}

void LinearAssignment::solveSparse(int rows, int cols, const std::vector<SparseEntry>& entries,
                                   double max_cost, std::vector<std::pair<int, int>>& matches)
{
  matches.clear();
  if (rows == 0 || cols == 0 || entries.empty())
    return;
  auto feasible = [&](const SparseEntry& e) { return std::isfinite(e.cost) && e.cost <= max_cost; };
  // Connected components of the bipartite feasibility graph (rows 0..R-1, cols R..R+C-1).
  parent_.resize(rows + cols);
  std::iota(parent_.begin(), parent_.end(), 0);
  for (const SparseEntry& e : entries)
    if (feasible(e))
    {
      const int a = findRoot(parent_, e.row), b = findRoot(parent_, rows + e.col);
      if (a != b)
        parent_[a] = b;
    }
  // Nodes touched by a feasible pair, grouped by root.
  root_.assign(rows + cols, -1);
  order_.clear();
  for (const SparseEntry& e : entries)
    if (feasible(e))
      for (int node : {e.row, rows + e.col})
        if (root_[node] < 0)
        {
          root_[node] = findRoot(parent_, node);
          order_.push_back(node);
        }
  std::sort(order_.begin(), order_.end(),
            [&](int a, int b) { return root_[a] != root_[b] ? root_[a] < root_[b] : a < b; });
  // Entries grouped by the root of their row.
  component_of_entry_.clear();
  for (std::size_t k = 0; k < entries.size(); ++k)
    if (feasible(entries[k]))
      component_of_entry_.push_back(static_cast<int>(k));
  std::sort(component_of_entry_.begin(), component_of_entry_.end(), [&](int a, int b) {
    return root_[entries[a].row] < root_[entries[b].row];
  });
  local_.assign(rows + cols, -1);
  std::size_t start = 0, entry_start = 0;
  while (start < order_.size())
  {
    const int root = root_[order_[start]];
    std::size_t end = start;
    component_rows_.clear();
    component_cols_.clear();
    while (end < order_.size() && root_[order_[end]] == root)
    {
      const int node = order_[end++];
      if (node < rows)
      {
        local_[node] = static_cast<int>(component_rows_.size());
        component_rows_.push_back(node);
      }
      else
      {
        local_[node] = static_cast<int>(component_cols_.size());
        component_cols_.push_back(node - rows);
      }
    }
    start = end;
    std::size_t entry_end = entry_start;
    while (entry_end < component_of_entry_.size() && root_[entries[component_of_entry_[entry_end]].row] == root)
      ++entry_end;
    if (component_rows_.size() == 1 && component_cols_.size() == 1)
    {
      matches.emplace_back(component_rows_[0], component_cols_[0]);  // connected => feasible
      entry_start = entry_end;
      continue;
    }
    // Saving formulation: feasible pairs cost (c - max_cost) <= 0, infeasible ones 0, so a full
    // assignment of the component is an optimal partial matching once infeasible pairs are dropped.
    const int nr = static_cast<int>(component_rows_.size());
    const int nc = static_cast<int>(component_cols_.size());
    sub_.setZero(nr, nc);
    sub_feasible_.assign(static_cast<std::size_t>(nr) * nc, 0);
    for (std::size_t k = entry_start; k < entry_end; ++k)
    {
      const SparseEntry& e = entries[component_of_entry_[k]];
      const int ii = local_[e.row], jj = local_[rows + e.col];
      sub_(ii, jj) = e.cost - max_cost;
      sub_feasible_[static_cast<std::size_t>(ii) * nc + jj] = 1;
    }
    entry_start = entry_end;
    dense_.solve(sub_, row_to_col_);
    for (int ii = 0; ii < nr; ++ii)
    {
      const int jj = row_to_col_[ii];
      if (jj >= 0 && sub_feasible_[static_cast<std::size_t>(ii) * nc + jj])
        matches.emplace_back(component_rows_[ii], component_cols_[jj]);
    }
  }
  std::sort(matches.begin(), matches.end());
}

std::vector<std::pair<int, int>> solveAssignment(const Eigen::MatrixXd& cost, double max_cost)
{
  LinearAssignment solver;
  std::vector<std::pair<int, int>> matches;
  solver.solve(cost, max_cost, matches);
  return matches;
}

}  // namespace tracking
}  // namespace map_tracking
