#include <map_tracking/tracking/tracker.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Cholesky>

#include <map_tracking/tracking/matching.h>
#include <map_tracking/tracking/reorder_buffer.h>

namespace map_tracking
{
namespace tracking
{

namespace
{
template <typename T>
std::string bad(const char* key, T value, const char* allowed)
{
  std::ostringstream s;
  s << key << ": " << value << " is not allowed (" << allowed << ")";
  return s.str();
}
bool positiveFinite(double x) { return std::isfinite(x) && x > 0.0; }
bool nonNegativeFinite(double x) { return std::isfinite(x) && x >= 0.0; }
}  // namespace

std::string TrackerConfig::validate() const
{
  if (!nonNegativeFinite(accel_noise_xy)) return bad("accel_noise_xy", accel_noise_xy, "finite, >= 0 m/s^2");
  if (!nonNegativeFinite(accel_noise_z)) return bad("accel_noise_z", accel_noise_z, "finite, >= 0 m/s^2");
  if (!positiveFinite(initial_velocity_std_xy))
    return bad("initial_velocity_std_xy", initial_velocity_std_xy, "finite, > 0 m/s");
  if (!positiveFinite(initial_velocity_std_z))
    return bad("initial_velocity_std_z", initial_velocity_std_z, "finite, > 0 m/s");
  if (!positiveFinite(measurement_noise_floor))
    return bad("measurement_noise_floor", measurement_noise_floor, "finite, > 0 m");
  if (!positiveFinite(unknown_variance)) return bad("unknown_variance", unknown_variance, "finite, > 0 m^2");
  if (!positiveFinite(yaw_measurement_std))
    return bad("yaw_measurement_std", yaw_measurement_std, "finite, > 0 rad");
  if (!nonNegativeFinite(yaw_process_noise))
    return bad("yaw_process_noise", yaw_process_noise, "finite, >= 0 rad/sqrt(s)");
  if (!positiveFinite(max_yaw_std)) return bad("max_yaw_std", max_yaw_std, "finite, > 0 rad");
  if (!positiveFinite(gating_threshold))
    return bad("gating_threshold", gating_threshold, "finite, > 0 (chi-square quantile, 3 dof)");
  if (!(max_cosine_distance >= 0.0 && max_cosine_distance <= 2.0))
    return bad("max_cosine_distance", max_cosine_distance, "0 .. 2");
  if (nn_budget < 1) return bad("nn_budget", nn_budget, ">= 1");
  if (embedding_dim < 0) return bad("embedding_dim", embedding_dim, ">= 0; 0 = first seen");
  if (!positiveFinite(cascade_step)) return bad("cascade_step", cascade_step, "finite, > 0 s");
  if (second_stage_metric != SecondStageMetric::Euclidean &&
      second_stage_metric != SecondStageMetric::Mahalanobis)
    return bad("second_stage_metric", static_cast<int>(second_stage_metric), "euclidean or mahalanobis");
  if (!std::isfinite(second_stage_gating_threshold) || second_stage_gating_threshold < gating_threshold)
    return bad("second_stage_gating_threshold", second_stage_gating_threshold,
               "finite, >= gating_threshold (chi-square 0.999, 3 dof: 16.2662)");
  if (!(second_stage_max_cosine_distance >= 0.0 && second_stage_max_cosine_distance <= 2.0))
    return bad("second_stage_max_cosine_distance", second_stage_max_cosine_distance, "0 .. 2; 2: no veto");
  if (!nonNegativeFinite(second_stage_appearance_weight))
    return bad("second_stage_appearance_weight", second_stage_appearance_weight, "finite, >= 0; 0: motion only");
  if (!positiveFinite(max_euclidean_distance))
    return bad("max_euclidean_distance", max_euclidean_distance, "finite, > 0 m");
  if (n_init < 1) return bad("n_init", n_init, ">= 1");
  if (!nonNegativeFinite(n_init_time)) return bad("n_init_time", n_init_time, "finite, >= 0 s; 0: n_init hits");
  if (!positiveFinite(max_age)) return bad("max_age", max_age, "finite, > 0 s");
  if (!nonNegativeFinite(duplicate_time_window))
    return bad("duplicate_time_window", duplicate_time_window, "finite, >= 0 s; 0 disables");
  if (!nonNegativeFinite(duplicate_distance))
    return bad("duplicate_distance", duplicate_distance, "finite, >= 0 m");
  if (!nonNegativeFinite(same_source_duplicate_distance))
    return bad("same_source_duplicate_distance", same_source_duplicate_distance, "finite, >= 0 m; 0 disables");
  if (!nonNegativeFinite(reorder_latency)) return bad("reorder_latency", reorder_latency, "finite, >= 0 s");
  if (max_buffered_batches < 1) return bad("max_buffered_batches", max_buffered_batches, ">= 1");
  return std::string();
}

class Tracker::Impl
{
public:
  explicit Impl(const TrackerConfig& c)
    : config(c), kf(kalmanConfig(c)), buffer(c.reorder_latency, c.max_buffered_batches),
      embedding_dim(c.embedding_dim)
  {
    params.n_init = c.n_init;
    params.n_init_time = c.n_init_time;
    params.nn_budget = c.nn_budget;
    params.history_length = c.history_length;
    params.yaw_process_noise = c.yaw_process_noise;
    params.max_yaw_std = c.max_yaw_std;
  }

  static KalmanFilterConfig kalmanConfig(const TrackerConfig& c)
  {
    KalmanFilterConfig k;
    k.accel_noise_xy = c.accel_noise_xy;
    k.accel_noise_z = c.accel_noise_z;
    k.initial_velocity_std_xy = c.initial_velocity_std_xy;
    k.initial_velocity_std_z = c.initial_velocity_std_z;
    return k;
  }

  void processBatch(DetectionBatch& batch, UpdateResult& result);
  void deleteOld(double t, UpdateResult& result);
  void collectDeleted(UpdateResult& result);
  std::vector<TrackState> states(double t, bool confirmed_only) const;

  TrackerConfig config;
  KalmanFilter kf;
  TrackParams params;
  ReorderBuffer buffer;
  std::vector<Track> tracks;
  uint64_t next_id = 1;
  TrackerStats stats;
  double last_stamp = -std::numeric_limits<double>::infinity();
  int embedding_dim;
  Matcher matcher;

  // Per-batch work buffers, kept between batches (no allocation in steady state).
  std::vector<DetectionBatch> ready;
  std::vector<int> valid;  // indices into batch.detections
  std::vector<Eigen::Matrix3d> R;
  std::vector<double> trace_R;
  std::vector<std::vector<float>> unit;
  std::vector<double> yaw_variance;
  std::vector<int> det_label, track_label;
  std::vector<std::string> labels;
  std::vector<int> det_by_x, cand_begin, cand_det;  // admissible pairs per track (CSR)
  std::vector<double> det_x, cand_d2;
  std::vector<int> stage_tracks, stage_levels, stage_dets;
  std::vector<char> track_matched, det_done;
  std::vector<std::pair<int, int>> matches;
  MatchResult first, second;
};

void Tracker::Impl::processBatch(DetectionBatch& batch, UpdateResult& result)
{
  const double t = batch.stamp;
  last_stamp = std::max(last_stamp, t);
  ++stats.batches_processed;
  ++result.batches_processed;

  // 1. Validation and per-detection preparation.
  labels.clear();
  valid.clear();
  const std::size_t n_in = batch.detections.size();
  result.detections.reserve(result.detections.size() + n_in);
  if (unit.size() < n_in) unit.resize(n_in);
  if (R.size() < n_in) R.resize(n_in);
  trace_R.resize(n_in);
  yaw_variance.resize(n_in);
  det_label.resize(n_in);
  const double default_yaw_var = config.yaw_measurement_std * config.yaw_measurement_std;
  for (std::size_t k = 0; k < n_in; ++k)
  {
    Detection& d = batch.detections[k];
    d.stamp = t;
    d.camera = batch.camera;
    d.detector = batch.detector;
    std::string reason = validateDetection(d, embedding_dim);
    if (reason.empty() && !d.embedding.empty() && !normalizeEmbedding(d.embedding, unit[k]))
      reason = "embedding cannot be normalised";
    if (!reason.empty())
    {
      ++stats.detections_invalid;
      result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::Invalid,
                                   0, std::move(reason)});
      continue;
    }
    if (d.embedding.empty())
      unit[k].clear();
    else if (embedding_dim == 0)
      embedding_dim = static_cast<int>(d.embedding.size());
    R[k] = measurementCovariance(d.covariance, config.measurement_noise_floor, config.unknown_variance);
    trace_R[k] = R[k].trace();
    yaw_variance[k] = d.yaw_variance > 0.0 ? d.yaw_variance : default_yaw_var;
    auto it = std::find(labels.begin(), labels.end(), d.label);
    det_label[k] = static_cast<int>(it - labels.begin());
    if (it == labels.end())
      labels.push_back(d.label);
    valid.push_back(static_cast<int>(k));
  }
  const int nd = static_cast<int>(valid.size());
  stats.detections_processed += nd;

  // 2. Predict every track to t.
  for (Track& track : tracks)
    track.predict(kf, t);
  const int nt = static_cast<int>(tracks.size());

  // 3. Gate: labels equal and squared Mahalanobis distance within the wider (second-stage)
  //    chi-square quantile; the cascade applies the narrower one on the stored value.
  //    |y|^2 / lambda_max(S) <= d^2 and lambda_max(S) <= trace(S) give a cheap rejection first.
  //    Detections are swept in x order, so each track only visits those within reach.
  //    The admissible pairs are kept per track (compressed rows): cand_det / cand_d2.
  const double wide_gate = config.second_stage_gating_threshold;
  const double inf = std::numeric_limits<double>::infinity();
  det_by_x.resize(nd);
  det_x.resize(nd);
  for (int j = 0; j < nd; ++j)
    det_by_x[j] = j;
  std::sort(det_by_x.begin(), det_by_x.end(), [&](int a, int b) {
    return batch.detections[valid[a]].position.x() < batch.detections[valid[b]].position.x();
  });
  double max_trace_R = 0.0;
  for (int j = 0; j < nd; ++j)
  {
    det_x[j] = batch.detections[valid[det_by_x[j]]].position.x();
    max_trace_R = std::max(max_trace_R, trace_R[valid[j]]);
  }
  track_label.resize(nt);
  cand_begin.assign(nt + 1, 0);
  cand_det.clear();
  cand_d2.clear();
  for (int i = 0; i < nt; ++i)
  {
    const Track& track = tracks[i];
    cand_begin[i] = static_cast<int>(cand_det.size());
    auto it = std::find(labels.begin(), labels.end(), track.label());
    track_label[i] = it == labels.end() ? -1 : static_cast<int>(it - labels.begin());
    if (track_label[i] < 0)
      continue;
    const Eigen::Matrix3d P = track.covariance().topLeftCorner<3, 3>();
    const Eigen::Vector3d x = track.mean().head<3>();
    const double trace_P = P.trace();
    const double reach = std::sqrt(wide_gate * (trace_P + max_trace_R));
    for (auto p = std::lower_bound(det_x.begin(), det_x.end(), x.x() - reach);
         p != det_x.end() && *p <= x.x() + reach; ++p)
    {
      const int j = det_by_x[p - det_x.begin()];
      const int k = valid[j];
      if (det_label[k] != track_label[i])
        continue;
      const Eigen::Vector3d y = batch.detections[k].position - x;
      if (y.squaredNorm() > wide_gate * (trace_P + trace_R[k]))
        continue;
      const Eigen::LLT<Eigen::Matrix3d> llt(P + R[k]);
      if (llt.info() != Eigen::Success)
        continue;
      const double d2 = y.dot(llt.solve(y));
      if (d2 <= wide_gate)
      {
        cand_det.push_back(j);
        cand_d2.push_back(d2);
      }
    }
  }
  cand_begin[nt] = static_cast<int>(cand_det.size());
  auto gated = [&](int i, int j) {
    for (int c = cand_begin[i]; c < cand_begin[i + 1]; ++c)
      if (cand_det[c] == j)
        return cand_d2[c];
    return inf;
  };
  const CandidateFunction candidates = [&](int i, std::vector<int>& out) {
    out.insert(out.end(), cand_det.begin() + cand_begin[i], cand_det.begin() + cand_begin[i + 1]);
  };

  // 4. Matching cascade on appearance over confirmed tracks with a gallery (indices: i into
  //    tracks, j into valid).
  stage_tracks.clear();
  stage_levels.clear();
  stage_dets.clear();
  for (int i = 0; i < nt; ++i)
  {
    const Track& track = tracks[i];
    if (track.isConfirmed() && !track.gallery().empty() && track.gallery().dim() == embedding_dim)
    {
      stage_tracks.push_back(i);
      stage_levels.push_back(static_cast<int>(std::floor((t - track.lastUpdateStamp()) / config.cascade_step)));
    }
  }
  for (int j = 0; j < nd; ++j)
    if (!unit[valid[j]].empty())
      stage_dets.push_back(j);
  const CostFunction appearance = [&](int i, int j) -> double {
    if (!(gated(i, j) <= config.gating_threshold))
      return kInfeasibleCost;
    return tracks[i].gallery().minCosineDistance(unit[valid[j]].data());
  };
  matcher.matchingCascade(appearance, config.max_cosine_distance, stage_tracks, stage_levels, stage_dets,
                          first, &candidates);

  // 5. Second stage on metric distance over everything left.
  track_matched.assign(nt, 0);
  matches.swap(first.matches);
  stage_tracks.clear();
  stage_dets.clear();
  det_done.assign(nd, 0);
  for (const auto& m : matches)
  {
    track_matched[m.first] = 1;
    det_done[m.second] = 1;
  }
  stage_levels.clear();
  for (int i = 0; i < nt; ++i)
    if (!track_matched[i])
    {
      stage_tracks.push_back(i);
      stage_levels.push_back(
          static_cast<int>(std::floor((t - tracks[i].lastUpdateStamp()) / config.cascade_step)));
    }
  for (int j = 0; j < nd; ++j)
    if (!det_done[j])
      stage_dets.push_back(j);
  const bool euclidean = config.second_stage_metric == SecondStageMetric::Euclidean;
  const double metric_bound = euclidean ? config.max_euclidean_distance : config.second_stage_gating_threshold;
  const double weight = config.second_stage_appearance_weight;
  const bool use_appearance = weight > 0.0 || config.second_stage_max_cosine_distance < 2.0;
  const CostFunction metric = [&](int i, int j) -> double {
    const double d2 = gated(i, j);
    if (!std::isfinite(d2))
      return kInfeasibleCost;
    const double cost =
        euclidean ? (batch.detections[valid[j]].position - tracks[i].mean().head<3>()).norm() : d2;
    if (cost > metric_bound)
      return kInfeasibleCost;  // admissibility is the metric's alone, whatever the appearance term
    if (!use_appearance)
      return cost;
    const Track& track = tracks[i];
    const std::vector<float>& e = unit[valid[j]];
    if (e.empty() || track.gallery().empty() || track.gallery().dim() != embedding_dim)
      return cost;
    const double cosine = track.gallery().minCosineDistance(e.data());
    if (cosine > config.second_stage_max_cosine_distance)
      return kInfeasibleCost;
    return cost + weight * cosine;
  };
  // Pairs beyond the metric bound are already infeasible above; the bound handed to the matcher
  // only has to admit the largest appearance term on top of it.
  matcher.matchingCascade(metric, metric_bound + weight * config.second_stage_max_cosine_distance, stage_tracks,
                          stage_levels, stage_dets, second, &candidates);
  matches.insert(matches.end(), second.matches.begin(), second.matches.end());
  matches.swap(first.matches);  // keep the buffer for the next batch

  // 6. Updates and misses.
  for (const auto& m : first.matches)
  {
    Track& track = tracks[m.first];
    const int k = valid[m.second];
    const bool was_confirmed = track.isConfirmed();
    track.update(batch.detections[k], R[k], unit[k], yaw_variance[k]);
    if (!was_confirmed && track.isConfirmed())
      ++stats.tracks_confirmed;
    result.detections.push_back({t, batch.camera, batch.detector, batch.detections[k].index,
                                 AssociationOutcome::Matched, track.id(), std::string()});
  }
  for (const auto& m : first.matches)
  {
    // Numerical safety net: a filter that went non-finite is dropped, never published.
    Track& track = tracks[m.first];
    if (!track.mean().allFinite() || !track.covariance().allFinite())
      track.markDeleted();
  }
  for (int i : second.unmatched_tracks)
  {
    Track& track = tracks[i];
    if (track.lastCamera() == batch.camera && track.lastDetector() == batch.detector)
      track.markMissed();
  }

  // 7./8. Unmatched detections: duplicates of another camera's simultaneous view, or new tracks.
  for (int j : second.unmatched_detections)
  {
    const int k = valid[j];
    const Detection& d = batch.detections[k];
    int duplicate_of = -1;
    double best = inf;
    if (config.duplicate_time_window > 0.0 || config.same_source_duplicate_distance > 0.0)
    {
      for (int i = 0; i < nt; ++i)
      {
        const Track& track = tracks[i];
        if (track.isDeleted() || track_label[i] != det_label[k])
          continue;
        const double distance = (d.position - track.mean().head<3>()).norm();
        if (track.lastCamera() == batch.camera && track.lastDetector() == batch.detector)
        {
          // the same source: only a confirmed track this very batch updated, near the detection
          if (!(config.same_source_duplicate_distance > 0.0 && track.lastUpdateStamp() == t && track.isConfirmed() &&
                distance <= config.same_source_duplicate_distance))
            continue;
        }
        else if (config.duplicate_time_window <= 0.0 ||
                 std::abs(t - track.lastUpdateStamp()) > config.duplicate_time_window ||
                 !(distance <= config.duplicate_distance || gated(i, j) <= config.gating_threshold))
          continue;
        if (distance >= best)
          continue;
        // Appearance veto: a detection that does not look like the track is another object.
        if (!unit[k].empty() && !track.gallery().empty() && track.gallery().dim() == embedding_dim &&
            track.gallery().minCosineDistance(unit[k].data()) > config.max_cosine_distance)
          continue;
        best = distance;
        duplicate_of = i;
      }
    }
    if (duplicate_of >= 0)
    {
      ++stats.detections_duplicate;
      result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::Duplicate,
                                   tracks[duplicate_of].id(), std::string()});
      continue;
    }
    tracks.emplace_back(next_id++, d, R[k], unit[k], yaw_variance[k], kf, params);
    ++stats.tracks_created;
    if (tracks.back().isConfirmed())
      ++stats.tracks_confirmed;
    result.created_track_ids.push_back(tracks.back().id());
    result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::NewTrack,
                                 tracks.back().id(), std::string()});
  }

  // 9. Age.
  deleteOld(t, result);
}

void Tracker::Impl::deleteOld(double t, UpdateResult& result)
{
  for (Track& track : tracks)
    if (t - track.lastUpdateStamp() > config.max_age)
      track.markDeleted();
  collectDeleted(result);
}

void Tracker::Impl::collectDeleted(UpdateResult& result)
{
  auto it = std::remove_if(tracks.begin(), tracks.end(), [&](const Track& track) {
    if (!track.isDeleted())
      return false;
    result.deleted_track_ids.push_back(track.id());
    ++stats.tracks_deleted;
    return true;
  });
  tracks.erase(it, tracks.end());
}

std::vector<TrackState> Tracker::Impl::states(double t, bool confirmed_only) const
{
  std::vector<TrackState> out;
  out.reserve(tracks.size());
  for (const Track& track : tracks)
    if (!confirmed_only || track.isConfirmed())
      out.push_back(track.stateAt(kf, t));
  return out;
}

Tracker::Tracker(const TrackerConfig& config)
{
  const std::string error = config.validate();
  if (!error.empty())
    throw std::invalid_argument("TrackerConfig: " + error);
  impl_ = std::make_unique<Impl>(config);
}

Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;

bool Tracker::addBatch(DetectionBatch batch)
{
  Impl& m = *impl_;
  ++m.stats.batches_received;
  if (!std::isfinite(batch.stamp))
  {
    ++m.stats.batches_invalid;
    return false;
  }
  if (batch.stamp < m.last_stamp || !m.buffer.push(std::move(batch)))
  {
    ++m.stats.batches_late;
    return false;
  }
  return true;
}

UpdateResult Tracker::process(double now)
{
  Impl& m = *impl_;
  UpdateResult result;
  m.ready.clear();
  m.buffer.popReady(now, m.ready);
  for (DetectionBatch& batch : m.ready)
    m.processBatch(batch, result);
  const double aged_until = now - m.config.reorder_latency;
  if (std::isfinite(aged_until) && aged_until > m.last_stamp && std::isfinite(m.last_stamp))
    m.deleteOld(aged_until, result);
  return result;
}

UpdateResult Tracker::update(DetectionBatch batch)
{
  addBatch(std::move(batch));
  return process(impl_->buffer.newestStamp());
}

UpdateResult Tracker::flush()
{
  Impl& m = *impl_;
  UpdateResult result;
  m.ready.clear();
  m.buffer.popAll(m.ready);
  for (DetectionBatch& batch : m.ready)
    m.processBatch(batch, result);
  return result;
}

std::vector<TrackState> Tracker::tracks(bool confirmed_only) const
{
  return impl_->states(impl_->last_stamp, confirmed_only);
}

std::vector<TrackState> Tracker::predict(double t, bool confirmed_only) const
{
  return impl_->states(t, confirmed_only);
}

void Tracker::reset()
{
  Impl& m = *impl_;
  m.tracks.clear();
  m.buffer.clear();
  m.last_stamp = -std::numeric_limits<double>::infinity();
  m.embedding_dim = m.config.embedding_dim;
  ++m.stats.resets;
}

const TrackerStats& Tracker::stats() const { return impl_->stats; }
const TrackerConfig& Tracker::config() const { return impl_->config; }
double Tracker::lastStamp() const { return impl_->last_stamp; }
std::size_t Tracker::bufferedBatches() const { return impl_->buffer.size(); }
std::size_t Tracker::numTracks() const { return impl_->tracks.size(); }
int Tracker::embeddingDim() const { return impl_->embedding_dim; }

}  // namespace tracking
}  // namespace map_tracking
