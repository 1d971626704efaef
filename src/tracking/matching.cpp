#include <map_tracking/tracking/matching.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace map_tracking
{
namespace tracking
{

void Matcher::minCostMatching(const CostFunction& cost, double max_cost,
                              const std::vector<int>& tracks, const std::vector<int>& detections,
                              MatchResult& out, const CandidateFunction* candidates)
{
  if (tracks.empty() || detections.empty())
  {
    out.unmatched_tracks.insert(out.unmatched_tracks.end(), tracks.begin(), tracks.end());
    out.unmatched_detections.insert(out.unmatched_detections.end(), detections.begin(),
                                    detections.end());
    return;
  }
  const int nt = static_cast<int>(tracks.size());
  const int nd = static_cast<int>(detections.size());
  if (candidates)
  {
    // Column of each detection index in this problem (-1: not part of it).
    const int max_index = *std::max_element(detections.begin(), detections.end());
    if (static_cast<int>(column_of_.size()) <= max_index)
      column_of_.resize(max_index + 1, -1);
    for (int j = 0; j < nd; ++j)
      column_of_[detections[j]] = j;
    entries_.clear();
    for (int i = 0; i < nt; ++i)
    {
      candidates_.clear();
      (*candidates)(tracks[i], candidates_);
      for (int d : candidates_)
      {
        if (d < 0 || d > max_index || column_of_[d] < 0)
          continue;
        const double c = cost(tracks[i], d);
        if (std::isfinite(c) && c <= max_cost)
          entries_.push_back({i, column_of_[d], c});
      }
    }
    for (int j = 0; j < nd; ++j)
      column_of_[detections[j]] = -1;
    assignment_.solveSparse(nt, nd, entries_, max_cost, local_matches_);
  }
  else
  {
    if (cost_.rows() < nt || cost_.cols() < nd)
      cost_.resize(std::max<Eigen::Index>(cost_.rows(), nt), std::max<Eigen::Index>(cost_.cols(), nd));
    auto block = cost_.topLeftCorner(nt, nd);
    for (int j = 0; j < nd; ++j)
      for (int i = 0; i < nt; ++i)
        block(i, j) = cost(tracks[i], detections[j]);
    assignment_.solve(block, max_cost, local_matches_);
  }
  track_taken_.assign(nt, 0);
  detection_taken_.assign(nd, 0);
  for (const auto& m : local_matches_)
  {
    track_taken_[m.first] = 1;
    detection_taken_[m.second] = 1;
    out.matches.emplace_back(tracks[m.first], detections[m.second]);
  }
  for (int i = 0; i < nt; ++i)
    if (!track_taken_[i])
      out.unmatched_tracks.push_back(tracks[i]);
  for (int j = 0; j < nd; ++j)
    if (!detection_taken_[j])
      out.unmatched_detections.push_back(detections[j]);
}

void Matcher::matchingCascade(const CostFunction& cost, double max_cost,
                              const std::vector<int>& tracks, const std::vector<int>& levels,
                              const std::vector<int>& detections, MatchResult& out,
                              const CandidateFunction* candidates)
{
  out.clear();
  order_.resize(tracks.size());
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(),
                   [&](int a, int b) { return levels[a] < levels[b]; });
  remaining_ = detections;
  MatchResult& level_result = level_result_;
  std::size_t k = 0;
  while (k < order_.size())
  {
    const int level = levels[order_[k]];
    level_tracks_.clear();
    while (k < order_.size() && levels[order_[k]] == level)
      level_tracks_.push_back(tracks[order_[k++]]);
    if (remaining_.empty())
    {
      out.unmatched_tracks.insert(out.unmatched_tracks.end(), level_tracks_.begin(),
                                  level_tracks_.end());
      continue;
    }
    level_result.clear();
    minCostMatching(cost, max_cost, level_tracks_, remaining_, level_result, candidates);
    out.matches.insert(out.matches.end(), level_result.matches.begin(), level_result.matches.end());
    out.unmatched_tracks.insert(out.unmatched_tracks.end(), level_result.unmatched_tracks.begin(),
                                level_result.unmatched_tracks.end());
    remaining_.swap(level_result.unmatched_detections);
  }
  out.unmatched_detections = remaining_;
}

}  // namespace tracking
}  // namespace map_tracking
