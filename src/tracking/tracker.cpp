#include <map_tracking/tracking/tracker.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <map_tracking/tracking/gating.h>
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
  if (!nonNegativeFinite(kalman.accel_noise_xy))
    return bad("accel_noise_xy", kalman.accel_noise_xy, "finite, >= 0 m/s^2");
  if (!nonNegativeFinite(kalman.accel_noise_z))
    return bad("accel_noise_z", kalman.accel_noise_z, "finite, >= 0 m/s^2");
  if (!positiveFinite(kalman.initial_velocity_std_xy))
    return bad("initial_velocity_std_xy", kalman.initial_velocity_std_xy, "finite, > 0 m/s");
  if (!positiveFinite(kalman.initial_velocity_std_z))
    return bad("initial_velocity_std_z", kalman.initial_velocity_std_z, "finite, > 0 m/s");
  if (!positiveFinite(measurement_noise_floor))
    return bad("measurement_noise_floor", measurement_noise_floor, "finite, > 0 m");
  if (!positiveFinite(unknown_variance)) return bad("unknown_variance", unknown_variance, "finite, > 0 m^2");
  if (!positiveFinite(yaw_measurement_std))
    return bad("yaw_measurement_std", yaw_measurement_std, "finite, > 0 rad");
  if (!nonNegativeFinite(track.yaw_process_noise))
    return bad("yaw_process_noise", track.yaw_process_noise, "finite, >= 0 rad/sqrt(s)");
  if (!positiveFinite(track.max_yaw_std)) return bad("max_yaw_std", track.max_yaw_std, "finite, > 0 rad");
  if (!positiveFinite(gating_threshold))
    return bad("gating_threshold", gating_threshold, "finite, > 0 (chi-square quantile, 3 dof)");
  if (!(max_cosine_distance >= 0.0 && max_cosine_distance <= 2.0))
    return bad("max_cosine_distance", max_cosine_distance, "0 .. 2");
  if (track.nn_budget < 1) return bad("nn_budget", track.nn_budget, ">= 1");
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
  if (track.n_init < 1) return bad("n_init", track.n_init, ">= 1");
  if (!nonNegativeFinite(track.n_init_time))
    return bad("n_init_time", track.n_init_time, "finite, >= 0 s; 0: n_init hits");
  if (!positiveFinite(max_age)) return bad("max_age", max_age, "finite, > 0 s");
  if (!nonNegativeFinite(duplicate_time_window))
    return bad("duplicate_time_window", duplicate_time_window, "finite, >= 0 s; 0 disables");
  if (!nonNegativeFinite(duplicate_distance))
    return bad("duplicate_distance", duplicate_distance, "finite, >= 0 m");
  if (!(same_source_duplicate_max_cosine_distance >= 0.0 && same_source_duplicate_max_cosine_distance <= 2.0))
    return bad("same_source_duplicate_max_cosine_distance", same_source_duplicate_max_cosine_distance, "0 .. 2");
  if (!nonNegativeFinite(same_source_duplicate_distance))
    return bad("same_source_duplicate_distance", same_source_duplicate_distance, "finite, >= 0 m; 0 disables");
  if (!(track.coast_after >= 0.0))
    return bad("coast_after", track.coast_after, ">= 0 s; >= max_age: never coasting");
  if (!(new_track_min_score >= 0.0 && new_track_min_score <= 1.0))
    return bad("new_track_min_score", new_track_min_score, "0 .. 1; 0: every detection may start a track");
  if (!nonNegativeFinite(track.reupdate_min_gap))
    return bad("reupdate_min_gap", track.reupdate_min_gap, "finite, >= 0 s; 0 disables");
  if (!(std::isfinite(in_view_miss_aging) && in_view_miss_aging >= 1.0))
    return bad("in_view_miss_aging", in_view_miss_aging, "finite, >= 1; 1 disables");
  if (!nonNegativeFinite(reid_max_age)) return bad("reid_max_age", reid_max_age, "finite, >= 0 s; 0 disables");
  if (!(reid_max_cosine_distance >= 0.0 && reid_max_cosine_distance <= 2.0))
    return bad("reid_max_cosine_distance", reid_max_cosine_distance, "0 .. 2");
  if (!positiveFinite(reid_max_speed)) return bad("reid_max_speed", reid_max_speed, "finite, > 0 m/s");
  if (!nonNegativeFinite(occluded_coast_after))
    return bad("occluded_coast_after", occluded_coast_after, "finite, >= 0 s; 0 disables");
  if (!nonNegativeFinite(recovery_max_distance))
    return bad("recovery_max_distance", recovery_max_distance, "finite, >= 0 m; 0 disables");
  if (!nonNegativeFinite(reorder_latency)) return bad("reorder_latency", reorder_latency, "finite, >= 0 s");
  if (max_buffered_batches < 1) return bad("max_buffered_batches", max_buffered_batches, ">= 1");
  return std::string();
}

namespace
{
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Mean over the samples of `query` of their smallest cosine distance to `gallery`.
double meanCosineDistance(const AppearanceGallery& query, const AppearanceGallery& gallery)
{
  if (query.empty() || gallery.empty() || query.dim() != gallery.dim())
    return kInf;
  double sum = 0.0;
  for (int s = 0; s < query.size(); ++s)
    sum += gallery.minCosineDistance(query.sample(s));
  return sum / query.size();
}
}  // namespace

// One batch is processed by the steps of tracker.h, one method each, in that order
// (processBatch). Per-batch work buffers are members, kept between batches, so that the steady
// state allocates nothing. Indices: i into `tracks`, j into the batch's valid detections.
class Tracker::Impl
{
public:
  explicit Impl(const TrackerConfig& c)
    : config(c), kf(c.kalman), buffer(c.reorder_latency, c.max_buffered_batches), embedding_dim(c.embedding_dim)
  {
  }

  void processBatch(DetectionBatch& batch, UpdateResult& result);
  void deleteOld(double t, UpdateResult& result);
  std::vector<TrackState> states(double t, bool confirmed_only) const;

  TrackerConfig config;
  KalmanFilter kf;
  ReorderBuffer buffer;
  std::vector<Track> tracks;
  uint64_t next_id = 1;
  TrackerStats stats;
  double last_stamp = -kInf;
  int embedding_dim;
  std::vector<DetectionBatch> ready;

  /// A confirmed track deleted by age, kept for re-identification (step 8b).
  struct LostTrack
  {
    uint64_t id;
    std::string label;
    double first_stamp, last_update;
    uint32_t hits;
    Eigen::Vector3d position;  ///< filtered, right after its last update
    AppearanceGallery gallery;
  };
  std::vector<LostTrack> lost;
  /// Last batch stamp of each source (camera + '\n' + detector): the in-view aging step.
  std::vector<std::pair<std::string, double>> source_stamps;

private:
  /// One valid detection of the batch, prepared (step 1).
  struct Prepared
  {
    int k = 0;                  ///< index into batch.detections
    int label = 0;              ///< index into labels
    Eigen::Matrix3d R;          ///< floored measurement covariance
    std::vector<float> unit;    ///< unit embedding, empty without one
    double yaw_variance = 0.0;
    bool low_score = false;
  };

  void prepareDetections(DetectionBatch& batch, UpdateResult& result);  // 1
  void predictTracks(double t);                                         // 2
  void gateTracks(const DetectionBatch& batch);                         // 3
  void matchByAppearance(double t);                                     // 4
  void matchByMotion(const DetectionBatch& batch, double t);            // 5
  void matchLowScore(const DetectionBatch& batch, double t);            // 5b
  void matchByLastDetection(const DetectionBatch& batch, double t);     // 5c
  void updateMatched(DetectionBatch& batch, UpdateResult& result);      // 6
  void handleMisses(const DetectionBatch& batch);                       // 6
  int duplicateOf(const DetectionBatch& batch, int j) const;            // 7
  void handleUnmatched(DetectionBatch& batch, UpdateResult& result);    // 7, 8
  void reidentify(double t, UpdateResult& result);                      // 8b
  void collectDeleted(UpdateResult& result);

  /// Cost of the metric stages (5, 5b): kInfeasibleCost outside the squared-Mahalanobis bound
  /// `gate_bound` or the metric's own bound; plus the optional appearance terms.
  double metricCost(const DetectionBatch& batch, int i, int j, double gate_bound) const;
  /// Bound handed to the matcher by the metric stages: pairs beyond the metric's bound are
  /// already infeasible; it only has to admit the largest appearance term on top of it.
  double metricMatcherBound() const;
  /// One matching cascade (level by level, tracker.h step 4) of the tracks not matched yet
  /// (confirmed ones only if confirmed_only) against `dets`; the matches are recorded.
  void matchCascade(const CostFunction& cost, double max_cost, bool confirmed_only, double t);
  void record(const MatchResult& stage_result);
  int cascadeLevel(const Track& track, double t) const
  {
    return static_cast<int>(std::floor((t - track.lastUpdateStamp()) / config.cascade_step));
  }
  bool hasAppearance(const Track& track) const
  {
    return !track.gallery().empty() && track.gallery().dim() == embedding_dim;
  }
  /// Smallest cosine distance of detection j to track i's gallery; NaN when either has no appearance (so
  /// that no bound rejects the pair).
  double appearanceDistance(int i, int j) const
  {
    const std::vector<float>& e = prepared[j].unit;
    return e.empty() || !hasAppearance(tracks[i]) ? std::numeric_limits<double>::quiet_NaN()
                                                  : tracks[i].gallery().minCosineDistance(e.data());
  }

  Matcher matcher;
  Gate gate;
  std::vector<Prepared> prepared;        // j -> valid detection
  std::vector<std::string> labels;       // the batch's labels
  std::vector<int> track_label;          // i -> index into labels, -1: none in the batch
  std::vector<GateTrack> gate_tracks;
  std::vector<GateDetection> gate_dets;
  std::vector<int> stage_tracks, stage_levels, stage_dets;
  std::vector<char> track_matched, det_done;
  std::vector<std::pair<int, int>> matches;  // (i, j) of every stage, in stage order
  std::size_t first_recovery = 0;            // matches[first_recovery..] are stage 5c's
  std::vector<Eigen::Vector3d> occluders;
  std::vector<int> newly_confirmed;
  std::vector<uint64_t> retired;             // ids continued by a re-identified track
  MatchResult stage;
  CandidateFunction candidates = [this](int i, std::vector<int>& out) { gate.candidates(i, out); };
};

void Tracker::Impl::processBatch(DetectionBatch& batch, UpdateResult& result)
{
  const double t = batch.stamp;
  last_stamp = std::max(last_stamp, t);
  ++stats.batches_processed;
  ++result.batches_processed;
  prepareDetections(batch, result);
  predictTracks(t);
  gateTracks(batch);
  matches.clear();
  track_matched.assign(tracks.size(), 0);
  det_done.assign(prepared.size(), 0);
  matchByAppearance(t);
  matchByMotion(batch, t);
  matchLowScore(batch, t);
  matchByLastDetection(batch, t);
  updateMatched(batch, result);
  handleMisses(batch);
  handleUnmatched(batch, result);
  reidentify(t, result);
  deleteOld(t, result);
}

// 1. Validation and per-detection preparation.
void Tracker::Impl::prepareDetections(DetectionBatch& batch, UpdateResult& result)
{
  const double t = batch.stamp;
  labels.clear();
  const std::size_t n_in = batch.detections.size();
  result.detections.reserve(result.detections.size() + n_in);
  if (prepared.size() < n_in)
    prepared.resize(n_in);
  const double default_yaw_var = config.yaw_measurement_std * config.yaw_measurement_std;
  std::size_t nd = 0;
  for (std::size_t k = 0; k < n_in; ++k)
  {
    Detection& d = batch.detections[k];
    d.stamp = t;
    d.camera = batch.camera;
    d.detector = batch.detector;
    Prepared& p = prepared[nd];
    std::string reason = validateDetection(d, embedding_dim);
    if (reason.empty() && !d.embedding.empty() && !normalizeEmbedding(d.embedding, p.unit))
      reason = "embedding cannot be normalised";
    if (!reason.empty())
    {
      ++stats.detections_invalid;
      result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::Invalid,
                                   0, std::move(reason)});
      continue;
    }
    if (d.embedding.empty())
      p.unit.clear();
    else if (embedding_dim == 0)
      embedding_dim = static_cast<int>(d.embedding.size());
    p.k = static_cast<int>(k);
    p.R = measurementCovariance(d.covariance, config.measurement_noise_floor, config.unknown_variance);
    p.yaw_variance = d.yaw_variance > 0.0 ? d.yaw_variance : default_yaw_var;
    p.low_score = d.score < config.new_track_min_score;
    auto it = std::find(labels.begin(), labels.end(), d.label);
    p.label = static_cast<int>(it - labels.begin());
    if (it == labels.end())
      labels.push_back(d.label);
    ++nd;
  }
  prepared.resize(nd);
  stats.detections_processed += nd;
}

// 2. Predict every track to t.
void Tracker::Impl::predictTracks(double t)
{
  for (Track& track : tracks)
    track.predict(kf, t);
}

// 3. Gate within the wider (second-stage) quantile; the cascade applies the narrower one to the
//    stored distance.
void Tracker::Impl::gateTracks(const DetectionBatch& batch)
{
  const int nt = static_cast<int>(tracks.size());
  track_label.resize(nt);
  gate_tracks.resize(nt);
  const double t = batch.stamp;
  for (int i = 0; i < nt; ++i)
  {
    const Track& track = tracks[i];
    auto it = std::find(labels.begin(), labels.end(), track.label());
    track_label[i] = it == labels.end() ? -1 : static_cast<int>(it - labels.begin());
    GateTrack& g = gate_tracks[i];
    g = {track.mean().head<3>(), track.covariance().topLeftCorner<3, 3>(), track_label[i], Eigen::Vector3d::Zero(),
         0.0};
    // A coasting track may be re-found by the cascade wherever it could have walked since (its prediction goes
    // on straight; the person may have turned or stopped).
    const double unseen = t - track.lastUpdateStamp();
    if (config.reid_max_age > 0.0 && track.isConfirmed() && hasAppearance(track) && track.isCoastingAt(t) &&
        unseen > 0.0)
    {
      g.anchor = track.lastUpdatePosition();
      g.reach = config.reid_max_speed * unseen;
    }
  }
  gate_dets.resize(prepared.size());
  for (std::size_t j = 0; j < prepared.size(); ++j)
    gate_dets[j] = {batch.detections[prepared[j].k].position, prepared[j].R, prepared[j].label};
  gate.build(gate_tracks, gate_dets, config.second_stage_gating_threshold);
}

void Tracker::Impl::record(const MatchResult& stage_result)
{
  for (const auto& m : stage_result.matches)
  {
    track_matched[m.first] = 1;
    det_done[m.second] = 1;
    matches.push_back(m);
  }
}

void Tracker::Impl::matchCascade(const CostFunction& cost, double max_cost, bool confirmed_only, double t)
{
  stage_tracks.clear();
  stage_levels.clear();
  for (int i = 0; i < static_cast<int>(tracks.size()); ++i)
    if (!track_matched[i] && (!confirmed_only || tracks[i].isConfirmed()))
    {
      stage_tracks.push_back(i);
      stage_levels.push_back(cascadeLevel(tracks[i], t));
    }
  matcher.matchingCascade(cost, max_cost, stage_tracks, stage_levels, stage_dets, stage, &candidates);
  record(stage);
}

// 4. Matching cascade on appearance over confirmed tracks with a gallery.
void Tracker::Impl::matchByAppearance(double t)
{
  stage_tracks.clear();
  stage_levels.clear();
  stage_dets.clear();
  for (int i = 0; i < static_cast<int>(tracks.size()); ++i)
    if (tracks[i].isConfirmed() && hasAppearance(tracks[i]))
    {
      stage_tracks.push_back(i);
      stage_levels.push_back(cascadeLevel(tracks[i], t));
    }
  for (int j = 0; j < static_cast<int>(prepared.size()); ++j)
    if (!prepared[j].unit.empty() && !prepared[j].low_score)
      stage_dets.push_back(j);
  const CostFunction appearance = [&](int i, int j) -> double {
    if (!(gate.squaredDistance(i, j) <= config.gating_threshold) && !gate.withinReach(i, j))
      return kInfeasibleCost;
    return tracks[i].gallery().minCosineDistance(prepared[j].unit.data());
  };
  matcher.matchingCascade(appearance, config.max_cosine_distance, stage_tracks, stage_levels, stage_dets, stage,
                          &candidates);
  record(stage);
}

double Tracker::Impl::metricCost(const DetectionBatch& batch, int i, int j, double gate_bound) const
{
  const double d2 = gate.squaredDistance(i, j);
  if (!(d2 <= gate_bound))
    return kInfeasibleCost;
  const bool euclidean = config.second_stage_metric == SecondStageMetric::Euclidean;
  const double cost =
      euclidean ? (batch.detections[prepared[j].k].position - tracks[i].mean().head<3>()).norm() : d2;
  if (cost > (euclidean ? config.max_euclidean_distance : config.second_stage_gating_threshold))
    return kInfeasibleCost;  // admissibility is the metric's alone, whatever the appearance term
  const double weight = config.second_stage_appearance_weight;
  if (!(weight > 0.0 || config.second_stage_max_cosine_distance < 2.0))
    return cost;
  const double cosine = appearanceDistance(i, j);
  if (std::isnan(cosine))
    return cost;
  if (cosine > config.second_stage_max_cosine_distance)
    return kInfeasibleCost;
  return cost + weight * cosine;
}

double Tracker::Impl::metricMatcherBound() const
{
  const bool euclidean = config.second_stage_metric == SecondStageMetric::Euclidean;
  return (euclidean ? config.max_euclidean_distance : config.second_stage_gating_threshold) +
         config.second_stage_appearance_weight * config.second_stage_max_cosine_distance;
}

// 5. Second stage on metric distance over every track and high-score detection left.
void Tracker::Impl::matchByMotion(const DetectionBatch& batch, double t)
{
  stage_dets.clear();
  for (int j = 0; j < static_cast<int>(prepared.size()); ++j)
    if (!det_done[j] && !prepared[j].low_score)
      stage_dets.push_back(j);
  const CostFunction metric = [&](int i, int j) {
    return metricCost(batch, i, j, config.second_stage_gating_threshold);
  };
  matchCascade(metric, metricMatcherBound(), false, t);
}

// 5b. Low-score detections continue the confirmed tracks left over, within the narrow gate, with the second
//     stage's appearance test (train: 0.730 without it, 0.734 with).
void Tracker::Impl::matchLowScore(const DetectionBatch& batch, double t)
{
  stage_dets.clear();
  for (int j = 0; j < static_cast<int>(prepared.size()); ++j)
    if (prepared[j].low_score)
      stage_dets.push_back(j);
  if (stage_dets.empty())
    return;
  const CostFunction metric = [&](int i, int j) {
    return metricCost(batch, i, j, config.gating_threshold);
  };
  matchCascade(metric, metricMatcherBound(), true, t);
}

// 5c. Observation-centric recovery (OC-SORT): a confirmed track that no stage matched, not updated at this
//     stamp, takes a high-score detection left over near its last detection -- the person turned or stopped
//     and the prediction went on beyond the gate. Otherwise the detection would start a second track beside
//     the first, which coasts on, published, until coast_after. The detection must come from the track's own
//     source (camera and detector), or the track must have been missed since its last update.
void Tracker::Impl::matchByLastDetection(const DetectionBatch& batch, double t)
{
  first_recovery = matches.size();
  if (!(config.recovery_max_distance > 0.0))
    return;
  stage_dets.clear();
  for (int j = 0; j < static_cast<int>(prepared.size()); ++j)
    if (!det_done[j] && !prepared[j].low_score)
      stage_dets.push_back(j);
  if (stage_dets.empty())
    return;
  const CostFunction near_last = [&](int i, int j) -> double {
    const Track& track = tracks[i];
    if (!(track.lastUpdateStamp() < t) || track_label[i] != prepared[j].label)
      return kInfeasibleCost;
    // Another camera's view of a person just seen (extrinsics that disagree) is the duplicate rule's, unless
    // the track's own source has already missed it.
    if (!(track.lastCamera() == batch.camera && track.lastDetector() == batch.detector) && !track.missedSinceUpdate())
      return kInfeasibleCost;
    const double distance = (batch.detections[prepared[j].k].position - track.lastDetection()).norm();
    if (!(distance <= config.recovery_max_distance))
      return kInfeasibleCost;
    if (appearanceDistance(i, j) > config.second_stage_max_cosine_distance)
      return kInfeasibleCost;
    return distance;
  };
  stage_tracks.clear();
  stage_levels.clear();
  for (int i = 0; i < static_cast<int>(tracks.size()); ++i)
    if (!track_matched[i] && tracks[i].isConfirmed())
    {
      stage_tracks.push_back(i);
      stage_levels.push_back(cascadeLevel(tracks[i], t));
    }
  // No candidate list: these pairs lie outside the gate by construction.
  matcher.matchingCascade(near_last, config.recovery_max_distance, stage_tracks, stage_levels, stage_dets, stage);
  record(stage);
}

// 6. Updates of the matched tracks.
void Tracker::Impl::updateMatched(DetectionBatch& batch, UpdateResult& result)
{
  static const std::vector<float> kNoEmbedding;
  const double t = batch.stamp;
  newly_confirmed.clear();
  for (std::size_t n = 0; n < matches.size(); ++n)
  {
    const auto& m = matches[n];
    Track& track = tracks[m.first];
    const Prepared& p = prepared[m.second];
    const Detection& d = batch.detections[p.k];
    const bool was_confirmed = track.isConfirmed();
    // A low-score box is often a partly hidden person: its position continues the track, its
    // crop would blur the gallery.
    if (n >= first_recovery)
    {
      track.recover(kf, d, p.R, p.unit, p.yaw_variance);
      ++stats.tracks_recovered;
    }
    else
      track.update(kf, d, p.R, p.low_score ? kNoEmbedding : p.unit, p.yaw_variance);
    if (!was_confirmed && track.isConfirmed())
    {
      ++stats.tracks_confirmed;
      newly_confirmed.push_back(m.first);
    }
    result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::Matched, track.id(),
                                 std::string()});
  }
  for (const auto& m : matches)
  {
    // Numerical safety net: a filter that went non-finite is dropped, never published.
    Track& track = tracks[m.first];
    if (!track.mean().allFinite() || !track.covariance().allFinite())
      track.markDeleted();
  }
}

// 6. Misses: by the batch's own source, or (with a view) by the camera that saw the track.
void Tracker::Impl::handleMisses(const DetectionBatch& batch)
{
  const double t = batch.stamp;
  const bool view = batch.view.valid && batch.view.validate().empty();
  double dt_source = 0.0;  // since this source's previous batch, at most 1 s
  const std::string key = batch.camera + '\n' + batch.detector;
  auto it = std::find_if(source_stamps.begin(), source_stamps.end(),
                         [&](const std::pair<std::string, double>& s) { return s.first == key; });
  if (it == source_stamps.end())
    source_stamps.emplace_back(key, t);
  else
  {
    dt_source = std::min(1.0, std::max(0.0, t - it->second));
    it->second = t;
  }
  if (view)
  {
    occluders.clear();
    for (const Prepared& p : prepared)
      occluders.push_back(batch.detections[p.k].position);
  }
  for (int i = 0; i < static_cast<int>(tracks.size()); ++i)
  {
    Track& track = tracks[i];
    if (track_matched[i] || track.isDeleted())
      continue;
    const bool own_source = track.lastCamera() == batch.camera && track.lastDetector() == batch.detector;
    bool seen = false, hidden = false;
    if (view)
    {
      const Eigen::Vector3d p = track.mean().head<3>();
      const bool in_view = batch.view.sees(p);
      hidden = (in_view || own_source) && occluded(batch.view, p, occluders);  // only where it is read
      seen = in_view && !hidden;
    }
    if (track.isTentative())
    {
      if (own_source || seen)
        track.markMissed();
      continue;
    }
    // Its own camera could not have detected it behind a nearer detection: not yet a miss.
    const bool excused = own_source && hidden && t - track.lastUpdateStamp() < config.occluded_coast_after;
    if ((own_source || seen) && !excused)
      track.markMissedAt(t);
    if (seen && config.in_view_miss_aging > 1.0)
      track.addMissPenalty((config.in_view_miss_aging - 1.0) * dt_source);
  }
}

// 7. Duplicate rule: the track an unmatched detection j duplicates, or -1.
int Tracker::Impl::duplicateOf(const DetectionBatch& batch, int j) const
{
  if (!(config.duplicate_time_window > 0.0 || config.same_source_duplicate_distance > 0.0))
    return -1;
  const double t = batch.stamp;
  const Prepared& p = prepared[j];
  const Detection& d = batch.detections[p.k];
  int duplicate_of = -1;
  double best = kInf;
  // The tracks of the gate (step 3), not those this batch creates.
  for (int i = 0; i < static_cast<int>(track_label.size()); ++i)
  {
    const Track& track = tracks[i];
    if (track.isDeleted() || track_label[i] != p.label)
      continue;
    const double distance = (d.position - track.mean().head<3>()).norm();
    const bool same_source = track.lastCamera() == batch.camera && track.lastDetector() == batch.detector;
    if (same_source)
    {
      // the same source: only a confirmed track this very batch updated, near the detection
      if (!(config.same_source_duplicate_distance > 0.0 && track.lastUpdateStamp() == t && track.isConfirmed() &&
            distance <= config.same_source_duplicate_distance))
        continue;
    }
    else if (config.duplicate_time_window <= 0.0 ||
             std::abs(t - track.lastUpdateStamp()) > config.duplicate_time_window ||
             !(distance <= config.duplicate_distance || gate.squaredDistance(i, j) <= config.gating_threshold))
      continue;
    if (distance >= best)
      continue;
    // Appearance veto: a detection that does not look like the track is another object. A second box on a
    // person in one frame is often a part of it, whose crop looks less like the whole: a bound of its own.
    const double veto = same_source ? config.same_source_duplicate_max_cosine_distance : config.max_cosine_distance;
    if (!p.unit.empty() && hasAppearance(track) && track.gallery().minCosineDistance(p.unit.data()) > veto)
      continue;
    best = distance;
    duplicate_of = i;
  }
  return duplicate_of;
}

// 7./8. Unmatched detections: low-score ones are dropped, duplicates suppressed, the others start
//       tentative tracks.
void Tracker::Impl::handleUnmatched(DetectionBatch& batch, UpdateResult& result)
{
  const double t = batch.stamp;
  for (int j = 0; j < static_cast<int>(prepared.size()); ++j)
  {
    if (det_done[j])
      continue;
    const Prepared& p = prepared[j];
    const Detection& d = batch.detections[p.k];
    if (p.low_score)
    {
      ++stats.detections_low_score_dropped;
      result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::LowScore, 0,
                                   std::string()});
      continue;
    }
    const int duplicate_of = duplicateOf(batch, j);
    if (duplicate_of >= 0)
    {
      ++stats.detections_duplicate;
      result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::Duplicate,
                                   tracks[duplicate_of].id(), std::string()});
      continue;
    }
    tracks.emplace_back(next_id++, d, p.R, p.unit, p.yaw_variance, kf, config.track);
    ++stats.tracks_created;
    if (tracks.back().isConfirmed())
    {
      ++stats.tracks_confirmed;
      newly_confirmed.push_back(static_cast<int>(tracks.size()) - 1);
    }
    result.created_track_ids.push_back(tracks.back().id());
    result.detections.push_back({t, batch.camera, batch.detector, d.index, AssociationOutcome::NewTrack,
                                 tracks.back().id(), std::string()});
  }
}

// 8b. A track confirmed in this batch that continues a confirmed track (one not updated since the new
//     one's first detection: the two were never seen together) or a lost one takes its id.
void Tracker::Impl::reidentify(double t, UpdateResult& result)
{
  if (!(config.reid_max_age > 0.0) || newly_confirmed.empty())
    return;
  for (int n : newly_confirmed)
  {
    Track& fresh = tracks[n];
    if (fresh.isDeleted() || !hasAppearance(fresh))
      continue;
    // Reachable: last seen strictly before the new track's first detection (two tracks that one batch
    // updated are two objects), not too long ago, and near enough to have walked there.
    auto reachable = [&](const Eigen::Vector3d& last_position, double last_update) {
      const double gap = fresh.firstStamp() - last_update;
      return gap > 0.0 && last_update >= t - config.reid_max_age &&
             (fresh.firstPosition() - last_position).norm() <=
                 config.reid_max_speed * gap + config.max_euclidean_distance;
    };
    double best = config.reid_max_cosine_distance;
    int best_track = -1, best_lost = -1;
    for (int i = 0; i < static_cast<int>(tracks.size()); ++i)
    {
      const Track& old = tracks[i];
      if (i == n || !old.isConfirmed() || old.label() != fresh.label() || !hasAppearance(old) ||
          !reachable(old.lastUpdatePosition(), old.lastUpdateStamp()))
        continue;
      const double d = meanCosineDistance(fresh.gallery(), old.gallery());
      if (d <= best)
      {
        best = d;
        best_track = i;
        best_lost = -1;
      }
    }
    for (int l = 0; l < static_cast<int>(lost.size()); ++l)
    {
      const LostTrack& old = lost[l];
      if (old.label != fresh.label() || old.gallery.dim() != embedding_dim || !reachable(old.position, old.last_update))
        continue;
      const double d = meanCosineDistance(fresh.gallery(), old.gallery);
      if (d <= best)
      {
        best = d;
        best_track = -1;
        best_lost = l;
      }
    }
    if (best_track < 0 && best_lost < 0)
      continue;
    const uint64_t fresh_id = fresh.id();
    uint64_t old_id;
    if (best_track >= 0)
    {
      Track& old = tracks[best_track];
      old_id = old.id();
      fresh.continueIdentityOf(old.id(), old.firstStamp(), old.hits());
      old.markDeleted();
      retired.push_back(old_id);  // continued by `fresh`: not reported as deleted
    }
    else
    {
      const LostTrack& old = lost[best_lost];
      old_id = old.id;
      fresh.continueIdentityOf(old.id, old.first_stamp, old.hits);
      lost.erase(lost.begin() + best_lost);
    }
    ++stats.tracks_reidentified;
    result.reidentified.emplace_back(fresh_id, old_id);
    result.deleted_track_ids.push_back(fresh_id);
    for (DetectionOutcome& o : result.detections)
      if (o.track_id == fresh_id && o.stamp == t)
        o.track_id = old_id;
  }
}

// 9. Age: confirmed tracks older than max_age (with their in-view miss penalty) are deleted.
void Tracker::Impl::deleteOld(double t, UpdateResult& result)
{
  for (Track& track : tracks)
    if (!track.isDeleted() && track.ageWithoutUpdate(t) > config.max_age)
    {
      if (config.reid_max_age > 0.0 && track.isConfirmed() && hasAppearance(track))
        lost.push_back({track.id(), track.label(), track.firstStamp(), track.lastUpdateStamp(), track.hits(),
                        track.lastUpdatePosition(), track.gallery()});
      track.markDeleted();
    }
  lost.erase(std::remove_if(lost.begin(), lost.end(),
                            [&](const LostTrack& l) { return l.last_update < t - config.reid_max_age; }),
             lost.end());
  collectDeleted(result);
}

void Tracker::Impl::collectDeleted(UpdateResult& result)
{
  auto it = std::remove_if(tracks.begin(), tracks.end(), [&](const Track& track) {
    if (!track.isDeleted())
      return false;
    auto r = std::find(retired.begin(), retired.end(), track.id());
    if (r != retired.end())
      retired.erase(r);
    else
    {
      result.deleted_track_ids.push_back(track.id());
      ++stats.tracks_deleted;
    }
    return true;
  });
  tracks.erase(it, tracks.end());
}

std::vector<TrackState> Tracker::Impl::states(double t, bool confirmed_only) const
{
  std::vector<TrackState> out;
  out.reserve(tracks.size());
  for (const Track& track : tracks)
  {
    if (confirmed_only && !track.isConfirmed())
      continue;
    TrackState s = track.stateAt(kf, t);
    if (!confirmed_only || s.status == TrackStatus::Confirmed)
      out.push_back(std::move(s));
  }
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
  m.lost.clear();
  m.source_stamps.clear();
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
