#include "map_tracking/ros/stamp_jump.h"

#include <algorithm>
#include <iomanip>
#include <sstream>

namespace map_tracking
{

StampJumpJudge::Decision StampJumpJudge::judge(double stamp, const std::string& source, double wall)
{
  Decision d;
  if (!have_newest_ || stamp >= newest_ - config_.threshold)
  {
    newest_ = have_newest_ ? std::max(newest_, stamp) : stamp;
    have_newest_ = true;
    candidate_ = Candidate();  // a current-epoch message: whatever was old was a stray
    seen(source, wall);
    return d;
  }
  d.behind = newest_ - stamp;
  d.newest = newest_;
  if (candidate_.count == 0 || stamp < candidate_.newest - config_.threshold)
  {
    // The first old message, or one that disagrees with the candidate too: the evidence starts again.
    candidate_ = Candidate();
    candidate_.first_wall = wall;
    candidate_.newest = stamp;
  }
  candidate_.newest = std::max(candidate_.newest, stamp);
  ++candidate_.count;
  if (candidate_.sources.size() < kMaxSources)
  {
    candidate_.sources.insert(source);
  }
  d.verdict = Verdict::Old;
  const double lasted = wall - candidate_.first_wall;
  if (candidate_.count < 2 || lasted < config_.evidence_time)
  {
    return d;
  }
  const std::string missing = missingSource(wall);
  if (!missing.empty())
  {
    return d;
  }
  std::ostringstream why;
  why << std::fixed << std::setprecision(3) << "every Detections message for " << lasted << " s ("
      << candidate_.count << " from " << candidate_.sources.size() << " source(s)) is stamped about " << d.behind
      << " s before the newest accepted one (" << newest_ << ")";
  d.verdict = Verdict::Reset;
  d.why = why.str();
  return d;
}

std::string StampJumpJudge::missingSource(double wall) const
{
  for (const auto& entry : last_current_)
  {
    const bool was_active = entry.second >= candidate_.first_wall - config_.evidence_time;
    const bool gone = wall - entry.second >= 3.0 * config_.evidence_time;
    if (was_active && !gone && candidate_.sources.count(entry.first) == 0)
    {
      return entry.first;
    }
  }
  return std::string();
}

void StampJumpJudge::seen(const std::string& source, double wall)
{
  auto it = last_current_.find(source);
  if (it != last_current_.end())
  {
    it->second = wall;
    return;
  }
  if (last_current_.size() >= kMaxSources)
  {
    // Forget the sources silent for longer than they can matter (3 x evidence_time); when every one is
    // recent, a flood of new names, the new one is not remembered.
    for (auto i = last_current_.begin(); i != last_current_.end();)
    {
      i = wall - i->second >= 3.0 * config_.evidence_time ? last_current_.erase(i) : std::next(i);
    }
    if (last_current_.size() >= kMaxSources)
    {
      return;
    }
  }
  last_current_.emplace(source, wall);
}

void StampJumpJudge::clear()
{
  have_newest_ = false;
  newest_ = 0.0;
  last_current_.clear();
  candidate_ = Candidate();
}

}  // namespace map_tracking
