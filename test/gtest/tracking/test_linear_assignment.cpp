// LinearAssignment / DenseAssignmentSolver against brute force on random matrices.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include <map_tracking/tracking/linear_assignment.h>

using namespace map_tracking::tracking;

namespace
{
bool feasible(double c, double max_cost) { return std::isfinite(c) && c <= max_cost; }

// Best objective sum(cost - max_cost) over every partial matching of feasible pairs.
double bruteForceGated(const Eigen::MatrixXd& cost, double max_cost)
{
  std::vector<char> used(cost.cols(), 0);
  std::function<double(int)> best = [&](int row) -> double {
    if (row == cost.rows())
      return 0.0;
    double b = best(row + 1);  // row left unmatched
    for (int j = 0; j < cost.cols(); ++j)
      if (!used[j] && feasible(cost(row, j), max_cost))
      {
        used[j] = 1;
        b = std::min(b, cost(row, j) - max_cost + best(row + 1));
        used[j] = 0;
      }
    return b;
  };
  return best(0);
}

// Best total cost of a full assignment of min(rows, cols) pairs.
double bruteForceDense(const Eigen::MatrixXd& cost)
{
  const bool t = cost.rows() > cost.cols();
  const Eigen::MatrixXd c = t ? Eigen::MatrixXd(cost.transpose()) : cost;
  std::vector<int> cols(c.cols());
  for (int j = 0; j < c.cols(); ++j)
    cols[j] = j;
  double best = std::numeric_limits<double>::infinity();
  do
  {
    double s = 0;
    for (int i = 0; i < c.rows(); ++i)
      s += c(i, cols[i]);
    best = std::min(best, s);
  } while (std::next_permutation(cols.begin(), cols.end()));
  return best;
}

void expectValidMatching(const Eigen::MatrixXd& cost, double max_cost,
                         const std::vector<std::pair<int, int>>& matches)
{
  std::vector<char> rows(cost.rows(), 0), cols(cost.cols(), 0);
  for (const auto& m : matches)
  {
    ASSERT_GE(m.first, 0);
    ASSERT_LT(m.first, cost.rows());
    ASSERT_GE(m.second, 0);
    ASSERT_LT(m.second, cost.cols());
    EXPECT_FALSE(rows[m.first]) << "row matched twice";
    EXPECT_FALSE(cols[m.second]) << "column matched twice";
    rows[m.first] = cols[m.second] = 1;
    EXPECT_TRUE(feasible(cost(m.first, m.second), max_cost)) << "infeasible pair matched";
  }
}
}  // namespace

TEST(DenseAssignment, MatchesBruteForceOnRandomRectangularMatrices)
{
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  DenseAssignmentSolver solver;  // reused: buffers carry over between sizes
  for (int trial = 0; trial < 300; ++trial)
  {
    const int rows = 1 + trial % 6, cols = 1 + (trial / 6) % 6;
    Eigen::MatrixXd cost(rows, cols);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j)
        cost(i, j) = trial % 3 == 0 ? std::round(u(rng)) : u(rng);  // ties too
    std::vector<int> row_to_col;
    const double total = solver.solve(cost, row_to_col);
    EXPECT_NEAR(total, bruteForceDense(cost), 1e-9) << "trial " << trial << "\n" << cost;
    int assigned = 0;
    std::vector<char> used(cols, 0);
    for (int i = 0; i < rows; ++i)
      if (row_to_col[i] >= 0)
      {
        ++assigned;
        EXPECT_FALSE(used[row_to_col[i]]);
        used[row_to_col[i]] = 1;
      }
    EXPECT_EQ(assigned, std::min(rows, cols));
  }
}

TEST(LinearAssignment, MatchesBruteForceWithInfeasibleEntries)
{
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LinearAssignment solver;
  const double max_cost = 0.7;
  for (int trial = 0; trial < 600; ++trial)
  {
    const int rows = 1 + trial % 7, cols = 1 + (trial / 7) % 7;
    Eigen::MatrixXd cost(rows, cols);
    const double p_infeasible = (trial % 4) * 0.25;
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j)
      {
        const double r = u(rng);
        if (r < p_infeasible)
          cost(i, j) = (trial % 2) ? kInfeasibleCost : std::numeric_limits<double>::infinity();
        else
          cost(i, j) = u(rng);  // values above max_cost are infeasible as well
      }
    std::vector<std::pair<int, int>> matches;
    solver.solve(cost, max_cost, matches);
    expectValidMatching(cost, max_cost, matches);
    double objective = 0;
    for (const auto& m : matches)
      objective += cost(m.first, m.second) - max_cost;
    EXPECT_NEAR(objective, bruteForceGated(cost, max_cost), 1e-9) << "trial " << trial << "\n" << cost;
  }
}

TEST(LinearAssignment, PrefersGlobalOptimumOverGreedy)
{
  // Greedy takes (0,0)=0.1 and leaves row 1 to (1,1)=0.9 (infeasible at 0.5): one match.
  // The optimum matches both rows: (0,1)=0.2 and (1,0)=0.3.
  Eigen::MatrixXd cost(2, 2);
  cost << 0.1, 0.2, 0.3, 0.9;
  const auto matches = solveAssignment(cost, 0.5);
  ASSERT_EQ(matches.size(), 2u);
  EXPECT_EQ(matches[0], std::make_pair(0, 1));
  EXPECT_EQ(matches[1], std::make_pair(1, 0));
}

TEST(LinearAssignment, EmptyAndFullyInfeasibleMatricesGiveNoMatches)
{
  EXPECT_TRUE(solveAssignment(Eigen::MatrixXd(0, 3), 1.0).empty());
  EXPECT_TRUE(solveAssignment(Eigen::MatrixXd(3, 0), 1.0).empty());
  EXPECT_TRUE(solveAssignment(Eigen::MatrixXd::Constant(3, 4, 2.0), 1.0).empty());
  Eigen::MatrixXd nan = Eigen::MatrixXd::Constant(2, 2, std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(solveAssignment(nan, 1.0).empty());
}

TEST(LinearAssignment, LargeSparseProblemSplitsIntoComponents)
{
  // 500 objects on a line, 2 m apart, each detection 0.1 m off: the identity is optimal.
  const int n = 500;
  Eigen::MatrixXd cost(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
    {
      const double d = std::abs(2.0 * i - (2.0 * j + 0.1));
      cost(i, j) = d < 1.0 ? d : kInfeasibleCost;
    }
  const auto matches = solveAssignment(cost, 1.0);
  ASSERT_EQ(matches.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    EXPECT_EQ(matches[i], std::make_pair(i, i));
}

TEST(LinearAssignment, SparseFormMatchesDenseForm)
{
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LinearAssignment dense, sparse;
  for (int trial = 0; trial < 300; ++trial)
  {
    const int rows = 1 + trial % 9, cols = 1 + (trial / 9) % 9;
    Eigen::MatrixXd cost(rows, cols);
    std::vector<SparseEntry> entries;
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j)
      {
        cost(i, j) = u(rng) < 0.5 ? kInfeasibleCost : u(rng);
        if (cost(i, j) < kInfeasibleCost || u(rng) < 0.3)  // some infeasible ones listed too
          entries.push_back({i, j, cost(i, j)});
      }
    std::shuffle(entries.begin(), entries.end(), rng);
    std::vector<std::pair<int, int>> a, b;
    dense.solve(cost, 0.8, a);
    sparse.solveSparse(rows, cols, entries, 0.8, b);
    expectValidMatching(cost, 0.8, b);
    double oa = 0, ob = 0;
    for (const auto& m : a)
      oa += cost(m.first, m.second) - 0.8;
    for (const auto& m : b)
      ob += cost(m.first, m.second) - 0.8;
    EXPECT_NEAR(oa, ob, 1e-9) << "trial " << trial;
  }
}
