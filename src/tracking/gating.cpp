#include <map_tracking/tracking/gating.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace map_tracking
{
namespace tracking
{

void Gate::build(const std::vector<GateTrack>& tracks, const std::vector<GateDetection>& detections,
                 double threshold)
{
  const int nd = static_cast<int>(detections.size());
  const int nt = static_cast<int>(tracks.size());
  by_x_.resize(nd);
  x_.resize(nd);
  trace_R_.resize(nd);
  for (int j = 0; j < nd; ++j)
  {
    by_x_[j] = j;
    trace_R_[j] = detections[j].covariance.trace();
  }
  std::sort(by_x_.begin(), by_x_.end(),
            [&](int a, int b) { return detections[a].position.x() < detections[b].position.x(); });
  double max_trace_R = 0.0;
  for (int j = 0; j < nd; ++j)
  {
    x_[j] = detections[by_x_[j]].position.x();
    max_trace_R = std::max(max_trace_R, trace_R_[j]);
  }
  begin_.assign(nt + 1, 0);
  detection_.clear();
  d2_.clear();
  reached_.clear();
  for (int i = 0; i < nt; ++i)
  {
    const GateTrack& track = tracks[i];
    begin_[i] = static_cast<int>(detection_.size());
    if (track.label < 0)
      continue;
    const double trace_P = track.covariance.trace();
    const double reach = std::sqrt(threshold * (trace_P + max_trace_R));
    const double lo = std::min(track.position.x() - reach, track.anchor.x() - track.reach);
    const double hi = std::max(track.position.x() + reach, track.anchor.x() + track.reach);
    for (auto p = std::lower_bound(x_.begin(), x_.end(), lo); p != x_.end() && *p <= hi; ++p)
    {
      const int j = by_x_[p - x_.begin()];
      const GateDetection& d = detections[j];
      if (d.label != track.label)
        continue;
      const bool reached = track.reach > 0.0 && (d.position - track.anchor).norm() <= track.reach;
      const Eigen::Vector3d y = d.position - track.position;
      if (!reached && y.squaredNorm() > threshold * (trace_P + trace_R_[j]))
        continue;
      const Eigen::LLT<Eigen::Matrix3d> llt(track.covariance + d.covariance);
      if (llt.info() != Eigen::Success)
        continue;
      const double d2 = y.dot(llt.solve(y));
      if (d2 <= threshold || reached)
      {
        detection_.push_back(j);
        d2_.push_back(d2);
        reached_.push_back(reached ? 1 : 0);
      }
    }
  }
  begin_[nt] = static_cast<int>(detection_.size());
}

double Gate::squaredDistance(int track, int detection) const
{
  for (int c = begin_[track]; c < begin_[track + 1]; ++c)
    if (detection_[c] == detection)
      return d2_[c];
  return std::numeric_limits<double>::infinity();
}

bool Gate::withinReach(int track, int detection) const
{
  for (int c = begin_[track]; c < begin_[track + 1]; ++c)
    if (detection_[c] == detection)
      return reached_[c] != 0;
  return false;
}

void Gate::candidates(int track, std::vector<int>& out) const
{
  out.insert(out.end(), detection_.begin() + begin_[track], detection_.begin() + begin_[track + 1]);
}

}  // namespace tracking
}  // namespace map_tracking
