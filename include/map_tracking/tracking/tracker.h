// The global multi-camera tracker: DeepSORT in metric space (map frame), ROS-free.
//
// Costs: the gate visits only detections within reach of each track (x-sorted sweep) and keeps
// the admissible pairs, so matching is sparse; 100 objects with 128-d embeddings update in well
// under 1 ms (scripts/bench_tracker). Not thread-safe: call one Tracker from one thread (or lock).
//
// Usage (the roscpp adapter does exactly this):
//   TrackerConfig config;                 // fill from parameters; config.validate() names bad keys
//   Tracker tracker(config);              // throws std::invalid_argument on an invalid config
//   tracker.addBatch(batch);              // per Detections message (false: dropped as late)
//   UpdateResult r = tracker.process(now);  // now: stamp time (s), e.g. ros::Time::now().toSec()
//   for (const TrackState& t : tracker.tracks()) ...   // states at the last processed stamp
//   tracker.predict(t)                    // states at any time t (fixed-rate publishing, paths)
// Or, without a reorder latency, tracker.update(batch) == addBatch + process(newest stamp seen).
//
// One update (one batch at stamp t from camera c, detector k):
//  1. invalid detections are rejected and counted (validateDetection()); a valid one scoring below
//     new_track_min_score is a low-score detection (ByteTrack): it only takes part in stage 5b;
//  2. every track is predicted to t;
//  3. gate (gating.h): a pair (track, detection) is admissible when the labels are equal and the
//     squared Mahalanobis distance of the detection under S = HPH' + R is <= gating_threshold
//     (chi-square 0.95 quantile, 3 dof: a true match falls outside 5% of the time);
//  4. matching cascade over confirmed tracks, level = floor(time_since_update / cascade_step),
//     on appearance cost (smallest cosine distance to the track's gallery) <= max_cosine_distance,
//     for detections with embeddings and tracks with a non-empty gallery; each level is an
//     optimal assignment (linear_assignment.h) against the detections still unmatched. With
//     re-identification on (reid_max_age > 0) a coasting track also admits detections within
//     reid_max_speed x the time unseen of its last position, outside the gate: a
//     person who turned or stopped while hidden is re-found by appearance at once;
//  5. second stage over every track left (tentative ones included) and the detections left, on
//     metric distance (Euclidean distance in m <= max_euclidean_distance, or the squared
//     Mahalanobis distance), also level by level (a recently seen track first), gated by a wider
//     quantile, second_stage_gating_threshold (chi-square 0.999): with the 0.95 gate alone, 1 in
//     20 true detections would start a spurious track. Where the detection and the track both
//     have appearance, two optional terms use it here too (both off by default): a pair whose
//     cosine distance exceeds second_stage_max_cosine_distance is not admissible, and
//     second_stage_appearance_weight x cosine distance is added to the cost -- so that of two
//     people walking side by side, each keeps the detection that looks like it when the motion
//     alone cannot tell them apart (the cascade's tight appearance gate leaves such pairs here);
//  5b. low-score stage (ByteTrack's second association): the confirmed tracks still unmatched and
//     the low-score detections, on the second stage's cost within the narrow gate (a low score is
//     weaker evidence); one that matches nothing is dropped
//     (AssociationOutcome::LowScore): it never starts a track;
//  5c. observation-centric recovery (recovery_max_distance > 0; OC-SORT): a confirmed track still
//     unmatched and not updated at this stamp takes a high-score detection left over that lies within
//     recovery_max_distance of its last detection (the observation, not the prediction), nearest first
//     (and, both with appearance, within second_stage_max_cosine_distance), from the source that last
//     updated it or after a miss (another camera's view of a person just seen is rule 7's): the
//     person turned or stopped and the coasted prediction went on past the gate. Its filter restarts at the detection
//     with a new track's covariance (the velocity's mean kept): the track, not a second one beside it;
//  6. matched tracks are updated (a track re-found after at least reupdate_min_gap seconds is
//     first re-filtered along a straight path from its last detection to this one: OC-SORT's
//     observation-centric re-update, so its velocity follows the observations, not the coasted
//     prediction). Misses: a tentative track is deleted when the source that last updated it
//     (camera c and detector k) produced this batch without it, or, when the batch carries a
//     valid CameraView, when the camera saw its position (CameraView::sees) and no nearer
//     detection hides it: another camera not seeing it says nothing. A confirmed track the camera
//     saw and missed that way ages in_view_miss_aging times faster towards max_age; one out of
//     every view (a blind spot) ages at the normal rate. A confirmed track its own source missed
//     while a nearer detection of the batch hid it is not counted missed (the output rule's clock
//     does not start) until occluded_coast_after seconds after its last update;
//  7. multi-camera duplicate rule: an unmatched detection does NOT start a new track when a
//     track of the same label was updated within duplicate_time_window seconds of t by another
//     source (other camera or other detector) and lies within duplicate_distance metres of it
//     (or within the gate), unless both have appearance and it is more than max_cosine_distance
//     from the track's gallery: it is the same object seen by two cameras whose extrinsics or
//     depth disagree, and is reported as DetectionOutcome::Duplicate of that track; with
//     same_source_duplicate_distance > 0 also when a confirmed track was updated by this very batch
//     and lies within that distance (a second box on one person in one camera);
//  8. every other unmatched detection starts a tentative track;
//  8b. re-identification (reid_max_age > 0): a track confirmed in this batch whose appearance is
//     within reid_max_cosine_distance of another confirmed track -- one not updated since the new
//     track's first detection (the two were never seen at once: the old one lost its detections,
//     e.g. when the object turned out of its gate), or one deleted at most reid_max_age seconds
//     after its last update -- and which it could have reached walking at reid_max_speed, takes
//     that track's id (BoT-SORT / StrongSORT); its own id is retired;
//  9. confirmed tracks whose age without an update (plus the in-view miss penalty of step 6)
//     exceeds max_age seconds (stamp time) are deleted; process(now) also ages them to
//     now - reorder_latency when no batch comes.
//
// What a consumer should take for "this object is here now" (the published output rule): a
// track reported Confirmed, i.e. confirmed and not missed for more than coast_after seconds: the
// first batch that should have contained it and did not (its source's, or one of a camera that saw
// its place) starts the clock, so a slow detector's next frame is waited for. A confirmed track
// missed for longer (or not updated for coast_after + 1 s: its sources went silent) is reported
// Coasting until it is re-found or deleted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <map_tracking/tracking/camera_view.h>
#include <map_tracking/tracking/detection.h>
#include <map_tracking/tracking/kalman_filter.h>
#include <map_tracking/tracking/track.h>

namespace map_tracking
{
namespace tracking
{

enum class SecondStageMetric : uint8_t
{
  Euclidean = 0,    ///< cost = distance in m, admissible up to max_euclidean_distance
  Mahalanobis = 1,  ///< cost = squared Mahalanobis distance, up to second_stage_gating_threshold
};

/// All parameters, physical units. The defaults are config/tracker.yaml's values (a test checks).
/// Every field name, the nested structs' included, is a parameter name (config/tracker.yaml's key,
/// the node's private parameter); validate() names a bad one by it.
struct TrackerConfig
{
  /// Motion model: accel_noise_xy, accel_noise_z, initial_velocity_std_xy, initial_velocity_std_z
  /// (documented, with their defaults, in kalman_filter.h).
  KalmanFilterConfig kalman;
  /// Each track's life cycle (n_init, n_init_time, coast_after, reupdate_min_gap), appearance
  /// gallery (nn_budget), heading (yaw_process_noise, max_yaw_std) and history (history_length),
  /// documented with their defaults in track.h. max_age, the deletion, is the tracker's (below).
  TrackConfig track;
  // Measurement model.
  double measurement_noise_floor = 0.05;  ///< m, the smallest measurement std in any direction
  double unknown_variance = 100.0;        ///< m^2, variance used for a dimension marked -1
  double yaw_measurement_std = 0.3;       ///< rad, when a detection gives no yaw variance
  // Association.
  double gating_threshold = 7.8147;     ///< chi-square 0.95, 3 dof (squared Mahalanobis)
  double max_cosine_distance = 0.1;     ///< appearance cost above which no match (0..2)
  int embedding_dim = 0;                ///< expected embedding length; 0: the first one seen
  double cascade_step = 0.1;            ///< s, time-since-update bin of one cascade level
  SecondStageMetric second_stage_metric = SecondStageMetric::Euclidean;
  double max_euclidean_distance = 2.0;  ///< m, second stage (Euclidean)
  /// Squared Mahalanobis gate of the second stage (and its cost bound when Mahalanobis):
  /// chi-square 0.999, 3 dof. Must be >= gating_threshold.
  double second_stage_gating_threshold = 16.2662;
  /// Second stage, pairs with appearance on both sides: largest cosine distance to the track's
  /// gallery (0..2; 2 vetoes nothing).
  double second_stage_max_cosine_distance = 0.4;
  /// Second stage, pairs with appearance on both sides: cost added per unit of cosine distance
  /// (>= 0; in m for the Euclidean metric, squared-Mahalanobis units otherwise; 0 = motion only,
  /// the default). Admissibility is still decided by the metric bound (and the veto above).
  double second_stage_appearance_weight = 0.0;
  // Life cycle (the rest is track's).
  double max_age = 5.0;   ///< s without an update before a confirmed track is deleted
  /// 0..1 (0 = off, every detection may start a track): detections scoring below this only
  /// continue confirmed tracks, in stage 5b (ByteTrack), and never start one.
  double new_track_min_score = 0.2;
  /// >= 1 (1 = off): a confirmed track that a camera saw and missed (batches with a valid
  /// CameraView) ages this many times faster towards max_age (step 6).
  double in_view_miss_aging = 1.0;
  /// s (>= 0; 0 = off): a confirmed track that its own source missed while a nearer detection of
  /// that batch hid it (occluded(), batches with a valid CameraView) is not counted missed for the
  /// output rule until this long after its last update: a person behind another stays published,
  /// Confirmed, for up to occluded_coast_after + coast_after (step 6).
  double occluded_coast_after = 0.5;
  // Re-identification (step 8b).
  double reid_max_age = 10.0;              ///< s after a track's last update (>= 0; 0 = off)
  double reid_max_cosine_distance = 0.2;   ///< 0..2, mean over the new track's gallery
  double reid_max_speed = 2.0;             ///< m/s (> 0), plus max_euclidean_distance of slack
  /// m (>= 0; 0 = off): observation-centric recovery (step 5c), the largest distance of a
  /// detection from a confirmed track's last detection.
  double recovery_max_distance = 0.5;
  // Multiple cameras (rule 7 above).
  double duplicate_time_window = 0.1;   ///< s; 0 disables the rule
  double duplicate_distance = 0.75;     ///< m
  /// m (>= 0; 0 = off): rule 7 for one source too -- an unmatched detection does not
  /// start a new track when a confirmed track was updated by the same batch within this distance of
  /// it (and, where both have appearance, within max_cosine_distance of its gallery): a second box on
  /// a person already tracked (a part of the person, a missed non-maximum suppression) that would
  /// otherwise become a second track beside the first.
  double same_source_duplicate_distance = 0.5;
  /// 0..2: where both have appearance, the second box must also lie within this cosine distance of the
  /// track's gallery (a part of a person looks less like the whole than the cascade asks).
  double same_source_duplicate_max_cosine_distance = 0.2;
  // Input order.
  double reorder_latency = 0.1;             ///< s (stamp time) a batch waits for older ones
  std::size_t max_buffered_batches = 1000;  ///< bound of the reorder buffer

  /// Empty when valid, else "key: value ... (allowed ...)" for the first bad parameter.
  std::string validate() const;
};

/// What happened to one input detection.
enum class AssociationOutcome : uint8_t
{
  Matched = 0,    ///< updated an existing track
  NewTrack = 1,   ///< started a new (tentative) track
  Duplicate = 2,  ///< suppressed as a second view of a track (multi-camera rule)
  Invalid = 3,    ///< rejected (see reason); tracks untouched
  LowScore = 4,   ///< below new_track_min_score and matched to no confirmed track: dropped
};

struct DetectionOutcome
{
  double stamp = 0.0;
  std::string camera;
  std::string detector;
  int64_t index = -1;       ///< Detection::index of the input
  AssociationOutcome outcome = AssociationOutcome::Invalid;
  uint64_t track_id = 0;    ///< track updated / created / duplicated; 0 when invalid
  std::string reason;       ///< why it was invalid (empty otherwise)
};

/// Result of process() / update() / flush().
struct UpdateResult
{
  std::size_t batches_processed = 0;
  std::vector<DetectionOutcome> detections;  ///< in processing order
  std::vector<uint64_t> deleted_track_ids;   ///< tracks deleted during this call
  std::vector<uint64_t> created_track_ids;   ///< tracks created during this call
  /// (retired id, id taken back) of every re-identification during this call (step 8b); the
  /// retired id is also in deleted_track_ids.
  std::vector<std::pair<uint64_t, uint64_t>> reidentified;
};

/// Counters since construction (reset() does not clear them).
struct TrackerStats
{
  uint64_t batches_received = 0;
  uint64_t batches_processed = 0;
  uint64_t batches_late = 0;        ///< dropped: stamp older than the last processed one
  uint64_t batches_invalid = 0;     ///< dropped: stamp not finite
  uint64_t detections_processed = 0;  ///< valid detections associated or turned into tracks
  uint64_t detections_invalid = 0;
  uint64_t detections_duplicate = 0;
  uint64_t tracks_created = 0;
  uint64_t tracks_confirmed = 0;
  uint64_t tracks_deleted = 0;
  uint64_t tracks_reidentified = 0;
  uint64_t tracks_recovered = 0;    ///< step 5c matches
  uint64_t detections_low_score_dropped = 0;
  uint64_t resets = 0;
};

class Tracker
{
public:
  /// Throws std::invalid_argument with TrackerConfig::validate()'s message on a bad config.
  explicit Tracker(const TrackerConfig& config = TrackerConfig());
  ~Tracker();
  Tracker(Tracker&&) noexcept;
  Tracker& operator=(Tracker&&) noexcept;

  /// Queues a batch in the reorder buffer. Returns false when it is dropped: late (older than
  /// the last processed stamp) or with a non-finite stamp; both are counted. Never throws.
  bool addBatch(DetectionBatch batch);

  /// Processes, in stamp order, every queued batch with stamp <= now - reorder_latency, then
  /// deletes confirmed tracks older than max_age at now - reorder_latency. Never throws.
  UpdateResult process(double now);

  /// addBatch(batch), then process(newest stamp seen so far).
  UpdateResult update(DetectionBatch batch);

  /// Processes everything queued, whatever its stamp.
  UpdateResult flush();

  /// Live tracks at the last processed stamp. confirmed_only: only those reported Confirmed
  /// (the output rule: not tentative, not coasting).
  std::vector<TrackState> tracks(bool confirmed_only = false) const;

  /// Live tracks predicted to time t, without changing any filter (their status, Confirmed or
  /// Coasting, is the one at t). t earlier than a track's state is not rolled back: that track
  /// is reported at its own stamp.
  std::vector<TrackState> predict(double t, bool confirmed_only = false) const;

  /// Drops every track and queued batch and forgets the last stamp (a sim-time jump back,
  /// e.g. a looping bag). Ids keep counting up: they are never reused within one instance.
  void reset();

  const TrackerStats& stats() const;
  const TrackerConfig& config() const;
  /// Last processed stamp (s); -infinity before the first batch.
  double lastStamp() const;
  std::size_t bufferedBatches() const;
  std::size_t numTracks() const;
  /// Embedding length in use (configured or first seen; 0 before any).
  int embeddingDim() const;

private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tracking
}  // namespace map_tracking
