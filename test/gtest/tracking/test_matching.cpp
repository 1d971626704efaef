// Matcher: min-cost matching on index sets and the matching cascade.
#include <gtest/gtest.h>

#include <algorithm>

#include <map_tracking/tracking/matching.h>

using namespace map_tracking::tracking;

namespace
{
CostFunction fromMatrix(const Eigen::MatrixXd& m)
{
  return [m](int t, int d) { return m(t, d); };
}
}  // namespace

TEST(Matching, MinCostMatchingWorksOnIndexSubsets)
{
  Eigen::MatrixXd cost(3, 3);
  cost << 0.1, 0.9, 0.9,
          0.9, 0.2, 0.9,
          0.9, 0.9, 0.3;
  Matcher matcher;
  MatchResult r;
  matcher.minCostMatching(fromMatrix(cost), 0.5, {0, 2}, {1, 2}, r);
  ASSERT_EQ(r.matches.size(), 1u);
  EXPECT_EQ(r.matches[0], std::make_pair(2, 2));
  EXPECT_EQ(r.unmatched_tracks, std::vector<int>({0}));
  EXPECT_EQ(r.unmatched_detections, std::vector<int>({1}));
}

TEST(Matching, CascadeGivesContestedDetectionToTheMostRecentTrack)
{
  // Track 0 was seen last frame (level 0) but is a worse fit than track 1 (level 5).
  Eigen::MatrixXd cost(2, 1);
  cost << 0.30, 0.10;
  Matcher matcher;
  MatchResult r;
  matcher.matchingCascade(fromMatrix(cost), 0.5, {0, 1}, {0, 5}, {0}, r);
  ASSERT_EQ(r.matches.size(), 1u);
  EXPECT_EQ(r.matches[0], std::make_pair(0, 0)) << "the recent track wins in the cascade";
  EXPECT_EQ(r.unmatched_tracks, std::vector<int>({1}));
  EXPECT_TRUE(r.unmatched_detections.empty());

  // A plain global matching would prefer the lower cost instead.
  MatchResult g;
  matcher.minCostMatching(fromMatrix(cost), 0.5, {0, 1}, {0}, g);
  ASSERT_EQ(g.matches.size(), 1u);
  EXPECT_EQ(g.matches[0], std::make_pair(1, 0));
}

TEST(Matching, CascadeLetsOlderTracksTakeWhatIsLeft)
{
  // Level 0: track 2 takes detection 0. Level 3: tracks 0 and 1 share detections 1, 2.
  Eigen::MatrixXd cost(3, 3);
  cost << 0.9, 0.1, 0.2,
          0.9, 0.2, 0.4,
          0.1, 0.3, 0.9;
  Matcher matcher;
  MatchResult r;
  matcher.matchingCascade(fromMatrix(cost), 0.5, {0, 1, 2}, {3, 3, 0}, {0, 1, 2}, r);
  std::sort(r.matches.begin(), r.matches.end());
  ASSERT_EQ(r.matches.size(), 3u);
  EXPECT_EQ(r.matches[0], std::make_pair(0, 2));
  EXPECT_EQ(r.matches[1], std::make_pair(1, 1));
  EXPECT_EQ(r.matches[2], std::make_pair(2, 0));
  EXPECT_TRUE(r.unmatched_tracks.empty());
  EXPECT_TRUE(r.unmatched_detections.empty());
}

TEST(Matching, CascadeWithNoDetectionsLeavesEveryTrackUnmatched)
{
  Matcher matcher;
  MatchResult r;
  matcher.matchingCascade([](int, int) { return 0.0; }, 0.5, {4, 7}, {1, 0}, {}, r);
  EXPECT_TRUE(r.matches.empty());
  std::sort(r.unmatched_tracks.begin(), r.unmatched_tracks.end());
  EXPECT_EQ(r.unmatched_tracks, std::vector<int>({4, 7}));
}

TEST(Matching, CandidatesGiveTheSameCascadeAsTheFullMatrix)
{
  // 6 tracks x 8 detections, about half the pairs infeasible; candidates list the feasible
  // pairs plus a few infeasible ones, in no order.
  Eigen::MatrixXd cost(6, 8);
  cost << 0.1, 9, 0.3, 9, 9, 0.2, 9, 9,
          9, 0.2, 9, 0.4, 9, 9, 9, 0.1,
          0.2, 9, 9, 9, 0.3, 9, 9, 9,
          9, 9, 0.1, 9, 9, 9, 0.2, 9,
          9, 0.3, 9, 9, 9, 0.1, 9, 9,
          9, 9, 9, 0.2, 0.4, 9, 9, 0.3;
  const CandidateFunction candidates = [&](int t, std::vector<int>& out) {
    for (int d = 7; d >= 0; --d)
      if (cost(t, d) < 1.0 || d == t)
        out.push_back(d);
  };
  const std::vector<int> tracks{0, 1, 2, 3, 4, 5}, levels{1, 0, 2, 0, 1, 3};
  const std::vector<int> dets{0, 1, 2, 3, 4, 5, 6, 7};
  Matcher matcher;
  MatchResult full, sparse;
  matcher.matchingCascade(fromMatrix(cost), 0.5, tracks, levels, dets, full);
  matcher.matchingCascade(fromMatrix(cost), 0.5, tracks, levels, dets, sparse, &candidates);
  std::sort(full.matches.begin(), full.matches.end());
  std::sort(sparse.matches.begin(), sparse.matches.end());
  EXPECT_EQ(full.matches, sparse.matches);
  EXPECT_EQ(full.matches.size(), 6u);
  std::sort(full.unmatched_detections.begin(), full.unmatched_detections.end());
  std::sort(sparse.unmatched_detections.begin(), sparse.unmatched_detections.end());
  EXPECT_EQ(full.unmatched_detections, sparse.unmatched_detections);
}
