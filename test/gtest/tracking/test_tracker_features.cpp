// The tracker's features of issue 24, each with its negative control: the published output rule (Coasting),
// ByteTrack's low-score stage, re-identification, OC-SORT's re-update after a gap and its observation-centric
// recovery, the camera-view miss rules and confirmation that a few frames of clutter cannot reach.
#include <gtest/gtest.h>

#include <cmath>

#include <map_tracking/tracking/tracker.h>

#include "forward_camera.h"

using namespace map_tracking::tracking;
using map_tracking::tracking::test::forwardCamera;

namespace
{
Detection at(double x, double y, int appearance = -1, float score = 1.0f)
{
  Detection d;
  d.label = "person";
  d.position = Eigen::Vector3d(x, y, 1.0);
  d.covariance = Eigen::Matrix3d::Identity() * 0.0025;
  d.score = score;
  if (appearance >= 0)
  {
    d.embedding.assign(8, 0.0f);
    d.embedding[appearance % 8] = 1.0f;
  }
  return d;
}

DetectionBatch batch(double stamp, std::vector<Detection> detections, const std::string& camera = "front",
                     const CameraView& view = CameraView())
{
  DetectionBatch b;
  b.stamp = stamp;
  b.camera = camera;
  b.detector = "bbox";
  b.detections = std::move(detections);
  for (std::size_t i = 0; i < b.detections.size(); ++i)
    b.detections[i].index = static_cast<int64_t>(i);
  b.view = view;
  return b;
}

// Every feature off, so that each test turns on only its own.
TrackerConfig plain()
{
  TrackerConfig c;
  c.reorder_latency = 0.0;
  c.track.n_init = 3;
  c.track.n_init_time = 0.0;
  c.max_age = 2.0;
  c.track.coast_after = 10.0;
  c.new_track_min_score = 0.0;
  c.reid_max_age = 0.0;
  c.track.reupdate_min_gap = 0.0;
  c.in_view_miss_aging = 1.0;
  c.same_source_duplicate_distance = 0.0;
  c.recovery_max_distance = 0.0;
  c.occluded_coast_after = 0.0;
  return c;
}

std::vector<uint64_t> confirmedIds(const Tracker& tracker)
{
  std::vector<uint64_t> ids;
  for (const TrackState& s : tracker.tracks(true))
    ids.push_back(s.id);
  return ids;
}

// Three frames dt apart from t = 0, each with detection d: confirms one track at plain()'s n_init.
void confirm(Tracker& tracker, double dt, const Detection& d)
{
  for (int k = 0; k < 3; ++k)
    tracker.update(batch(dt * k, {d}));
}
}  // namespace

TEST(OutputRule, AConfirmedTrackMissedForCoastAfterIsReportedCoastingUntilSeenAgain)
{
  TrackerConfig c = plain();
  c.track.coast_after = 0.3;
  Tracker tracker(c);
  confirm(tracker, 0.1, at(3.0, 0.0));
  EXPECT_EQ(confirmedIds(tracker), std::vector<uint64_t>{1});
  tracker.update(batch(0.3, {}));  // the first frame that misses it starts the clock
  tracker.update(batch(0.5, {}));  // missed 0.2 s: still here
  EXPECT_EQ(confirmedIds(tracker), std::vector<uint64_t>{1});
  tracker.update(batch(0.7, {}));  // missed 0.4 s: coasting, held but not reported as here
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].status, TrackStatus::Coasting);
  EXPECT_TRUE(confirmedIds(tracker).empty());
  EXPECT_EQ(tracker.predict(0.7, true).size(), 0u);
  tracker.update(batch(0.8, {at(3.0, 0.0)}));
  EXPECT_EQ(confirmedIds(tracker), std::vector<uint64_t>{1}) << "seen again: confirmed, the same id";
  // Negative control: coast_after >= max_age never reports Coasting.
  c.track.coast_after = 2.0;
  Tracker never(c);
  confirm(never, 0.1, at(3.0, 0.0));
  never.update(batch(1.9, {}));
  EXPECT_EQ(confirmedIds(never), std::vector<uint64_t>{1});
}

TEST(OutputRule, ASlowDetectorsNextFrameIsWaitedForAndASilentOneIsNot)
{
  TrackerConfig c = plain();
  c.track.coast_after = 0.3;
  // 2.5 Hz: the frame at 1.2 s misses the person (0.4 s after its last update): still here in that frame's
  // tracks; the next frame misses it too (0.4 s after the first miss): coasting.
  Tracker slow(c);
  confirm(slow, 0.4, at(3.0, 0.0));
  slow.update(batch(1.2, {}));
  EXPECT_EQ(confirmedIds(slow), std::vector<uint64_t>{1});
  slow.update(batch(1.6, {}));
  EXPECT_TRUE(confirmedIds(slow).empty());
  // No batch at all: coasting coast_after + 1 s after the last update (the detector stopped).
  Tracker silent(c);
  confirm(silent, 0.1, at(3.0, 0.0));
  EXPECT_EQ(silent.predict(1.4, true).size(), 1u);
  EXPECT_EQ(silent.predict(1.6, true).size(), 0u);
  // Another camera that does not see its place is no miss.
  Tracker other(c);
  confirm(other, 0.1, at(3.0, 0.0));
  for (int k = 3; k < 9; ++k)
    other.update(batch(0.1 * k, {}, "back"));
  EXPECT_EQ(confirmedIds(other), std::vector<uint64_t>{1});
}

TEST(LowScoreStage, ALowScoreDetectionContinuesAConfirmedTrackButStartsNone)
{
  TrackerConfig c = plain();
  c.new_track_min_score = 0.5;
  Tracker tracker(c);
  confirm(tracker, 0.1, at(3.0, 0.0, 0, 0.9f));
  // The person, partly hidden, scores 0.3; clutter far away scores 0.3 too.
  UpdateResult r = tracker.update(batch(0.3, {at(3.05, 0.0, 0, 0.3f), at(6.0, 2.0, 2, 0.3f)}));
  ASSERT_EQ(r.detections.size(), 2u);
  EXPECT_EQ(r.detections[0].outcome, AssociationOutcome::Matched);
  EXPECT_EQ(r.detections[0].track_id, 1u);
  EXPECT_EQ(r.detections[1].outcome, AssociationOutcome::LowScore);
  EXPECT_EQ(tracker.numTracks(), 1u);
  EXPECT_EQ(tracker.stats().detections_low_score_dropped, 1u);
  EXPECT_DOUBLE_EQ(tracker.tracks()[0].time_since_update, 0.0);
  // Negative control: without the threshold the clutter starts a track.
  Tracker any(plain());
  confirm(any, 0.1, at(3.0, 0.0, 0, 0.9f));
  r = any.update(batch(0.3, {at(3.05, 0.0, 0, 0.3f), at(6.0, 2.0, 2, 0.3f)}));
  EXPECT_EQ(r.detections[0].outcome, AssociationOutcome::Matched);
  EXPECT_EQ(r.detections[1].outcome, AssociationOutcome::NewTrack);
  EXPECT_EQ(any.numTracks(), 2u);
}

TEST(LowScoreStage, ALowScoreDetectionNeverContinuesATentativeTrack)
{
  TrackerConfig c = plain();
  c.new_track_min_score = 0.5;
  Tracker tracker(c);
  tracker.update(batch(0.0, {at(3.0, 0.0, -1, 0.9f)}));
  const UpdateResult r = tracker.update(batch(0.1, {at(3.0, 0.0, -1, 0.3f)}));
  EXPECT_EQ(r.detections[0].outcome, AssociationOutcome::LowScore);
  EXPECT_EQ(tracker.numTracks(), 0u) << "missed by its own source: the tentative track is gone";
}

namespace
{
// A person (appearance 0) seen for 0.5 s at 10 Hz walking +x at 1 m/s, then not for `gap` seconds (the camera's
// batches come, empty), then again `jump` metres further than its walk would take it, with appearance `look`.
// Returns the confirmed ids after.
std::vector<uint64_t> reappearing(const TrackerConfig& c, double gap, double jump, int look,
                                  std::vector<std::pair<uint64_t, uint64_t>>* reidentified = nullptr)
{
  Tracker tracker(c);
  double t = 0.0;
  for (int k = 0; k < 5; ++k, t += 0.1)
    tracker.update(batch(t, {at(t, 0.0, 0)}));
  for (const double end = t + gap - 1e-9; t < end; t += 0.1)
    tracker.update(batch(t, {}));
  for (int k = 0; k < 4; ++k, t += 0.1)
  {
    const UpdateResult r = tracker.update(batch(t, {at(t + jump, 0.0, look)}));
    if (reidentified)
      reidentified->insert(reidentified->end(), r.reidentified.begin(), r.reidentified.end());
  }
  return confirmedIds(tracker);
}
}  // namespace

TEST(Reidentification, ALostPersonSeenAgainTakesItsIdBack)
{
  TrackerConfig c = plain();
  c.max_age = 1.0;
  c.reid_max_age = 5.0;
  // 3 s unseen: deleted after 1 s, seen again 2 m beyond where its walk would have taken it.
  std::vector<std::pair<uint64_t, uint64_t>> reid;
  EXPECT_EQ(reappearing(c, 3.0, 2.0, 0, &reid), std::vector<uint64_t>{1});
  ASSERT_EQ(reid.size(), 1u);
  EXPECT_EQ(reid[0], (std::pair<uint64_t, uint64_t>(2, 1)));
  // Negative controls: off; another appearance; too far to have walked there; lost too long ago.
  c.reid_max_age = 0.0;
  EXPECT_EQ(reappearing(c, 3.0, 2.0, 0), std::vector<uint64_t>{2});
  c.reid_max_age = 5.0;
  EXPECT_EQ(reappearing(c, 3.0, 2.0, 3), std::vector<uint64_t>{2});
  EXPECT_EQ(reappearing(c, 3.0, 12.0, 0), std::vector<uint64_t>{2}) << "3.1 s at 2 m/s + 2 m is 8.2 m";
  EXPECT_EQ(reappearing(c, 6.0, 2.0, 0), std::vector<uint64_t>{2});
}

TEST(Reidentification, ATrackThatLostItsPersonOutsideItsGateIsContinuedByTheNewTrack)
{
  // Not yet deleted (max_age 2 s): 0.5 s unseen, the person is 1 m off its track's prediction, outside the
  // 0.5 m second stage; a new track starts and, once confirmed, continues the old one, which is retired.
  TrackerConfig c = plain();
  c.reid_max_age = 5.0;
  c.max_euclidean_distance = 0.5;
  std::vector<std::pair<uint64_t, uint64_t>> reid;
  EXPECT_EQ(reappearing(c, 0.5, 1.0, 0, &reid), std::vector<uint64_t>{1});
  ASSERT_EQ(reid.size(), 1u);
  EXPECT_EQ(reid[0], (std::pair<uint64_t, uint64_t>(2, 1)));
  c.reid_max_age = 0.0;
  EXPECT_EQ(reappearing(c, 0.5, 1.0, 0), (std::vector<uint64_t>{1, 2})) << "negative control: two tracks";
}

TEST(Reupdate, AfterAGapTheVelocityFollowsWhatWasSeen)
{
  // Walking +x at 1 m/s for 1 s, unseen for 1 s while it turns to +y, then seen at (1, 1).
  auto velocity_after = [](double min_gap) {
    TrackerConfig c = plain();
    c.track.reupdate_min_gap = min_gap;
    c.max_euclidean_distance = 3.0;
    c.kalman.accel_noise_xy = 1.5;
    Tracker tracker(c);
    for (int k = 0; k <= 10; ++k)
      tracker.update(batch(0.1 * k, {at(0.1 * k, 0.0)}));
    tracker.update(batch(2.0, {at(1.0, 1.0)}));
    const TrackState s = tracker.tracks()[0];
    EXPECT_EQ(s.id, 1u);
    return Eigen::Vector2d(s.velocity.x(), s.velocity.y());
  };
  const Eigen::Vector2d observed(0.0, 1.0);  // the straight path from (1, 0) at 1 s to (1, 1) at 2 s
  const Eigen::Vector2d coasted = velocity_after(0.0);
  const Eigen::Vector2d reupdated = velocity_after(0.5);
  EXPECT_LT((reupdated - observed).norm(), 0.5 * (coasted - observed).norm())
      << "coasted " << coasted.transpose() << ", re-updated " << reupdated.transpose();
}

namespace
{
// A person walking +x at 1.5 m/s, seen at 15 Hz, who turns back at once after 1 s (a turn the constant-velocity
// prediction cannot follow: 0.2 m off after one frame, 0.4 m after two, far outside the narrow gate), plus
// `other` from the turn on. Returns the ids of the tracks ever created.
std::vector<uint64_t> turningBack(const TrackerConfig& c, std::vector<Detection> other = {},
                                  TrackerStats* stats = nullptr, int appearance = -1)
{
  Tracker tracker(c);
  std::vector<uint64_t> created;
  const double dt = 1.0 / 15.0;
  for (int k = 0; k <= 30; ++k)
  {
    const double x = k <= 15 ? 1.5 * dt * k : 1.5 * dt * (30 - k);
    std::vector<Detection> dets{at(x, 0.0, appearance)};
    if (k > 15)
      dets.insert(dets.end(), other.begin(), other.end());
    for (uint64_t id : tracker.update(batch(dt * k, dets)).created_track_ids)
      created.push_back(id);
  }
  if (stats)
    *stats = tracker.stats();
  return created;
}
}  // namespace

TEST(Recovery, APersonWhoTurnsBackKeepsTheTrackInsteadOfStartingASecond)
{
  TrackerConfig c = plain();
  c.recovery_max_distance = 0.5;
  TrackerStats stats;
  EXPECT_EQ(turningBack(c, {}, &stats), std::vector<uint64_t>{1});
  EXPECT_GE(stats.tracks_recovered, 1u);
  c.recovery_max_distance = 0.0;
  EXPECT_EQ(turningBack(c), (std::vector<uint64_t>{1, 2})) << "negative control: a second track at the turn";
}

TEST(Recovery, OnlyDetectionsNearTheLastDetectionAndLookingLikeTheTrackAreTaken)
{
  TrackerConfig c = plain();
  c.recovery_max_distance = 0.5;
  // Someone else standing 1 m beside the turning point starts a track of their own and takes nothing.
  std::vector<uint64_t> created = turningBack(c, {at(1.5, 1.0)});
  EXPECT_EQ(created.size(), 2u);
  EXPECT_EQ(created[0], 1u);
  // With appearance: the turning person's detections look like the track, recovered; detections near the
  // last one that look like someone else are not.
  c.second_stage_max_cosine_distance = 0.4;
  EXPECT_EQ(turningBack(c, {}, nullptr, 0), std::vector<uint64_t>{1});
  auto another_look = [](const TrackerConfig& config) {
    Tracker tracker(config);
    const double dt = 1.0 / 15.0;
    for (int k = 0; k <= 15; ++k)
      tracker.update(batch(dt * k, {at(1.5 * dt * k, 0.0, 0)}));
    tracker.update(batch(dt * 17, {at(1.5 * dt * 13, 0.0, 3)}));
    return tracker.stats();
  };
  EXPECT_EQ(another_look(c).tracks_created, 2u) << "another look: a track of its own";
  EXPECT_EQ(another_look(c).tracks_recovered, 0u);
  c.second_stage_max_cosine_distance = 2.0;
  EXPECT_EQ(another_look(c).tracks_recovered, 1u) << "negative control: without the veto it is taken";
}

TEST(Recovery, AnotherCamerasViewOfAPersonJustSeenIsLeftToTheDuplicateRule)
{
  // A person standing still, seen by the front camera; 0.01 s later a camera whose extrinsics disagree by
  // 0.45 m sees them too: far outside the gate, within recovery_max_distance of the last detection.
  auto outcome = [](const std::string& camera, TrackerStats* stats) {
    TrackerConfig c = plain();
    c.recovery_max_distance = 0.5;
    Tracker tracker(c);
    for (int k = 0; k < 10; ++k)
      tracker.update(batch(0.1 * k, {at(3.0, 0.0)}));
    const UpdateResult r = tracker.update(batch(0.91, {at(3.0, 0.45)}, camera));
    *stats = tracker.stats();
    return r.detections.at(0).outcome;
  };
  TrackerStats stats;
  EXPECT_EQ(outcome("back", &stats), AssociationOutcome::Duplicate);
  EXPECT_EQ(stats.tracks_recovered, 0u);
  EXPECT_EQ(outcome("front", &stats), AssociationOutcome::Matched) << "negative control: its own camera";
  EXPECT_EQ(stats.tracks_recovered, 1u);
}

TEST(Visibility, ATentativeTrackIsDeletedByAnyCameraThatSeesAndMissesIt)
{
  // Started by the back camera, then a batch of the front camera (another source) that sees its place empty.
  Tracker seen(plain());
  seen.update(batch(0.0, {at(3.0, 0.0)}, "back"));
  seen.update(batch(0.03, {}, "front", forwardCamera()));
  EXPECT_EQ(seen.numTracks(), 0u);
  // Negative controls: the front camera without a view, or with the track out of its view, says nothing.
  Tracker blind(plain());
  blind.update(batch(0.0, {at(3.0, 0.0)}, "back"));
  blind.update(batch(0.03, {}, "front"));
  EXPECT_EQ(blind.numTracks(), 1u);
  Tracker behind(plain());
  behind.update(batch(0.0, {at(-3.0, 0.0)}, "back"));
  behind.update(batch(0.03, {}, "front", forwardCamera()));
  EXPECT_EQ(behind.numTracks(), 1u);
}

TEST(Visibility, AConfirmedTrackMissedInViewAgesFasterThanOneOutOfViewOrHidden)
{
  TrackerConfig c = plain();
  c.max_age = 1.0;
  c.in_view_miss_aging = 3.0;
  // Returns how long (s) after its last detection the track at (x, y) lived, with `hider` detections.
  auto lifetime = [&](double x, double y, std::vector<Detection> hider) {
    Tracker tracker(c);
    const CameraView v = forwardCamera();
    for (int k = 0; k < 3; ++k)
    {
      std::vector<Detection> ds = hider;
      ds.push_back(at(x, y, 0));
      tracker.update(batch(0.1 * k, ds, "front", v));
    }
    const uint64_t id = tracker.tracks(true).back().id;
    for (int k = 3; k < 40; ++k)
    {
      tracker.update(batch(0.1 * k, hider, "front", v));
      bool alive = false;
      for (const TrackState& s : tracker.tracks())
        alive = alive || s.id == id;
      if (!alive)
        return 0.1 * (k - 2);
    }
    return 10.0;
  };
  EXPECT_NEAR(lifetime(5.0, 0.0, {}), 0.4, 0.06) << "in view, missed: 3 times faster than 1 s";
  EXPECT_NEAR(lifetime(-5.0, 0.0, {}), 1.05, 0.06) << "behind the camera: max_age";
  EXPECT_NEAR(lifetime(5.0, 0.0, {at(2.0, 0.0, 1)}), 1.05, 0.06) << "hidden behind a nearer person: max_age";
  c.in_view_miss_aging = 1.0;
  EXPECT_NEAR(lifetime(5.0, 0.0, {}), 1.05, 0.06) << "negative control: off";
}

TEST(Visibility, APersonHiddenBehindAnotherStaysPublishedForOccludedCoastAfter)
{
  TrackerConfig c = plain();
  c.track.coast_after = 0.25;          // both off the 0.1 s frame grid: no ties
  c.occluded_coast_after = 0.95;
  // How long (s) after its last detection the person at (5, 0) is still reported Confirmed, with `hider`
  // detections in every frame of the front camera.
  auto published = [&](const TrackerConfig& config, std::vector<Detection> hider) {
    Tracker tracker(config);
    const CameraView v = forwardCamera();
    for (int k = 0; k < 3; ++k)
    {
      std::vector<Detection> ds = hider;
      ds.push_back(at(5.0, 0.0, 0));
      tracker.update(batch(0.1 * k, ds, "front", v));
    }
    const uint64_t id = tracker.tracks(true).back().id;
    for (int k = 3; k < 40; ++k)
    {
      tracker.update(batch(0.1 * k, hider, "front", v));
      bool here = false;
      for (const TrackState& s : tracker.tracks(true))
        here = here || s.id == id;
      if (!here)
        return 0.1 * (k - 3);
    }
    return 10.0;
  };
  EXPECT_NEAR(published(c, {at(2.0, 0.0, 1)}), 1.2, 0.06) << "hidden: occluded_coast_after, then coast_after";
  EXPECT_NEAR(published(c, {}), 0.3, 0.06) << "in plain view and missed: coast_after only";
  EXPECT_NEAR(published(c, {at(2.0, 2.0, 1)}), 0.3, 0.06) << "a nearer person off its line of sight hides nothing";
  EXPECT_NEAR(published(c, {at(7.0, 0.0, 1)}), 0.3, 0.06) << "a person behind it hides nothing";
  TrackerConfig off = c;
  off.occluded_coast_after = 0.0;
  EXPECT_NEAR(published(off, {at(2.0, 0.0, 1)}), 0.3, 0.06) << "negative control: off";
  // Without a view the batch says nothing about what hides what: the plain rule.
  Tracker blind(c);
  for (int k = 0; k < 3; ++k)
    blind.update(batch(0.1 * k, {at(2.0, 0.0, 1), at(5.0, 0.0, 0)}));
  for (int k = 3; k < 9; ++k)
    blind.update(batch(0.1 * k, {at(2.0, 0.0, 1)}));
  EXPECT_EQ(blind.tracks(true).size(), 1u) << "the hidden person coasts after coast_after without a view";
}

TEST(Confirmation, AFewFramesOfClutterSeenByTwoCamerasAreNoPerson)
{
  // Clutter at one place in two 30 Hz cameras for 0.07 s: 5 hits.
  auto confirmed_after_clutter = [](double n_init_time) {
    TrackerConfig c = plain();
    c.track.n_init_time = n_init_time;
    c.duplicate_time_window = 0.0;  // both cameras' boxes feed the one track
    Tracker tracker(c);
    for (int k = 0; k < 3; ++k)
    {
      tracker.update(batch(k / 30.0, {at(3.0, 1.0)}, "front"));
      if (k < 2)
        tracker.update(batch(k / 30.0 + 0.01, {at(3.02, 1.0)}, "side"));
    }
    return tracker.stats().tracks_confirmed;
  };
  EXPECT_EQ(confirmed_after_clutter(0.2), 0u);
  EXPECT_EQ(confirmed_after_clutter(0.0), 1u) << "negative control: n_init hits alone";
}

TEST(SameSourceDuplicates, ASecondBoxThatLooksPartlyLikeThePersonIsHeldToItsOwnBound)
{
  // A confirmed track of appearance 0 and, in each later frame, a second box 0.3 m off whose embedding is
  // 0.15 (cosine) from it: a part of the person under a looser bound than the cascade's 0.1.
  auto tracks_after = [](double bound) {
    TrackerConfig c = plain();
    c.track.n_init = 1;
    c.same_source_duplicate_distance = 0.5;
    c.same_source_duplicate_max_cosine_distance = bound;
    Tracker tracker(c);
    tracker.update(batch(0.0, {at(3.0, 0.0, 0)}));
    for (int k = 1; k < 5; ++k)
    {
      Detection part = at(3.0, 0.3, 0);
      part.embedding[0] = 0.85f;
      part.embedding[1] = std::sqrt(1.0f - 0.85f * 0.85f);  // cosine 0.85 with the person: distance 0.15
      tracker.update(batch(0.1 * k, {at(3.0, 0.0, 0), part}));
    }
    return tracker.numTracks();
  };
  EXPECT_EQ(tracks_after(0.2), 1u);
  EXPECT_EQ(tracks_after(0.1), 2u) << "negative control: the cascade's bound calls it another person";
}
