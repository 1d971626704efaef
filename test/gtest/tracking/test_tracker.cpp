// Tracker: life cycle in seconds, duplicate suppression across cameras, input order, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <map_tracking/tracking/tracker.h>

using namespace map_tracking::tracking;

namespace
{
Detection person(double x, double y, int appearance = -1, const std::string& label = "person")
{
  Detection d;
  d.label = label;
  d.position = Eigen::Vector3d(x, y, 1.0);
  d.covariance = Eigen::Matrix3d::Identity() * 0.0025;
  if (appearance >= 0)
  {
    d.embedding.assign(8, 0.0f);
    d.embedding[appearance % 8] = 1.0f;
  }
  return d;
}

// A detection with std 0.2 m in every direction (appearance < 0: none).
Detection noisyPerson(double x, int appearance)
{
  Detection d = person(x, 0, appearance);
  d.covariance = Eigen::Matrix3d::Identity() * 0.04;
  return d;
}

DetectionBatch batch(double stamp, const std::string& camera, std::vector<Detection> detections,
                     const std::string& detector = "bbox")
{
  DetectionBatch b;
  b.stamp = stamp;
  b.camera = camera;
  b.detector = detector;
  b.detections = std::move(detections);
  for (std::size_t i = 0; i < b.detections.size(); ++i)
    b.detections[i].index = static_cast<int64_t>(i);
  return b;
}

TrackerConfig immediate()
{
  TrackerConfig c;
  c.reorder_latency = 0.0;
  return c;
}
}  // namespace

TEST(Tracker, InvalidConfigThrowsWithTheKey)
{
  TrackerConfig c;
  c.track.n_init = 0;
  try
  {
    Tracker tracker(c);
    FAIL() << "expected std::invalid_argument";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("n_init"), std::string::npos) << e.what();
  }
  c = TrackerConfig();
  c.max_cosine_distance = 3.0;
  EXPECT_NE(c.validate().find("max_cosine_distance"), std::string::npos);
  c = TrackerConfig();
  c.track.n_init_time = -0.1;
  EXPECT_NE(c.validate().find("n_init_time"), std::string::npos);
  c = TrackerConfig();
  c.second_stage_max_cosine_distance = 2.5;
  EXPECT_NE(c.validate().find("second_stage_max_cosine_distance"), std::string::npos);
  c = TrackerConfig();
  c.second_stage_appearance_weight = -1.0;
  EXPECT_NE(c.validate().find("second_stage_appearance_weight"), std::string::npos);
  // A nested struct's field is named by its parameter name, as the node and the yaml spell it.
  c = TrackerConfig();
  c.kalman.initial_velocity_std_z = 0.0;
  EXPECT_EQ(c.validate().rfind("initial_velocity_std_z: 0 ", 0), 0u) << c.validate();
  c = TrackerConfig();
  c.track.coast_after = -1.0;
  EXPECT_EQ(c.validate().rfind("coast_after: -1 ", 0), 0u) << c.validate();
  EXPECT_EQ(TrackerConfig().validate(), "");
}

TEST(Tracker, ConfirmsAfterNInitAndIdsCountFromOnePerInstance)
{
  Tracker tracker(immediate());
  for (int k = 0; k < 3; ++k)
  {
    const UpdateResult r = tracker.update(batch(k * 0.1, "front", {person(k * 0.1, 0)}));
    ASSERT_EQ(r.detections.size(), 1u);
    EXPECT_EQ(r.detections[0].outcome, k == 0 ? AssociationOutcome::NewTrack : AssociationOutcome::Matched);
    EXPECT_EQ(r.detections[0].track_id, 1u);
  }
  auto tracks = tracker.tracks();
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].status, TrackStatus::Confirmed);
  EXPECT_EQ(tracks[0].hits, 3u);
  EXPECT_EQ(tracks[0].last_camera, "front");
  EXPECT_EQ(tracker.stats().tracks_confirmed, 1u);
  Tracker other(immediate());
  other.update(batch(0.0, "front", {person(5, 5)}));
  EXPECT_EQ(other.tracks()[0].id, 1u) << "ids are per instance";
}

TEST(Tracker, TentativeTrackDiesAtItsSourcesFirstMissOnly)
{
  Tracker tracker(immediate());
  tracker.update(batch(0.0, "front", {person(0, 0)}));
  tracker.update(batch(0.05, "back", {}));  // another camera does not see it: no miss
  EXPECT_EQ(tracker.numTracks(), 1u);
  tracker.update(batch(0.066, "front", {}, "pose"));  // another detector on that camera: no miss
  EXPECT_EQ(tracker.numTracks(), 1u);
  const UpdateResult r = tracker.update(batch(0.1, "front", {}));  // its own source: a miss
  EXPECT_EQ(tracker.numTracks(), 0u);
  ASSERT_EQ(r.deleted_track_ids.size(), 1u);
  EXPECT_EQ(r.deleted_track_ids[0], 1u);
}

TEST(Tracker, ConfirmedTrackIsDeletedAfterMaxAgeSecondsNotFrames)
{
  TrackerConfig c = immediate();
  c.max_age = 2.0;
  Tracker tracker(c);
  for (int k = 0; k < 5; ++k)
    tracker.update(batch(k * 0.1, "front", {person(0, 0)}));
  // 1.9 s later (19 empty frames of a 10 Hz camera, or one frame): still there.
  tracker.update(batch(2.3, "front", {}));
  EXPECT_EQ(tracker.numTracks(), 1u);
  // A fast camera's many empty frames do not age it faster.
  for (int k = 1; k <= 10; ++k)
    tracker.update(batch(2.3 + k * 0.005, "back", {}));
  EXPECT_EQ(tracker.numTracks(), 1u);
  tracker.update(batch(2.41, "front", {}));
  EXPECT_EQ(tracker.numTracks(), 0u);
  EXPECT_EQ(tracker.stats().tracks_deleted, 1u);
}

TEST(Tracker, ProcessAgesTracksEvenWithoutBatches)
{
  TrackerConfig c = immediate();
  c.max_age = 1.0;
  Tracker tracker(c);
  for (int k = 0; k < 3; ++k)
    tracker.update(batch(k * 0.1, "front", {person(0, 0)}));
  tracker.process(1.0);
  EXPECT_EQ(tracker.numTracks(), 1u);
  const UpdateResult r = tracker.process(1.5);
  EXPECT_EQ(tracker.numTracks(), 0u);
  EXPECT_EQ(r.deleted_track_ids.size(), 1u);
}

TEST(Tracker, TwoCamerasSeeingOnePersonCreateOneTrack)
{
  // Same person, same instant, the back camera's extrinsics off by 0.3 m: outside the
  // Mahalanobis gate of the fresh track (std 0.05 m each), inside duplicate_distance.
  Tracker tracker(immediate());
  for (int k = 0; k < 5; ++k)
  {
    const double t = k / 15.0;
    tracker.update(batch(t, "front", {person(2.0, 0.0)}));
    const UpdateResult r = tracker.update(batch(t + 0.01, "back", {person(2.3, 0.0)}));
    ASSERT_EQ(r.detections.size(), 1u);
    EXPECT_NE(r.detections[0].outcome, AssociationOutcome::NewTrack) << "frame " << k;
    EXPECT_EQ(r.detections[0].track_id, 1u);
  }
  EXPECT_EQ(tracker.numTracks(), 1u);
  EXPECT_EQ(tracker.stats().tracks_created, 1u);
  EXPECT_GT(tracker.stats().detections_duplicate, 0u);
}

TEST(Tracker, DuplicateRuleIsWhatPreventsTheSecondTrack)
{
  TrackerConfig c = immediate();
  c.duplicate_time_window = 0.0;  // rule off: the same scene makes two tracks
  Tracker tracker(c);
  tracker.update(batch(0.0, "front", {person(2.0, 0.0)}));
  tracker.update(batch(0.01, "back", {person(2.3, 0.0)}));
  EXPECT_EQ(tracker.numTracks(), 2u);
}

TEST(Tracker, DuplicateRuleRespectsAppearance)
{
  // Two people 0.5 m apart, each seen by one camera only, at (nearly) the same stamps.
  Tracker tracker(immediate());
  for (int k = 0; k < 5; ++k)
  {
    const double t = k / 15.0;
    tracker.update(batch(t, "front", {person(2.0, 0.0, 0)}));
    tracker.update(batch(t + 0.01, "back", {person(2.0, 0.5, 1)}));
  }
  EXPECT_EQ(tracker.numTracks(), 2u) << "different appearance: not a duplicate";
  EXPECT_EQ(tracker.stats().detections_duplicate, 0u);

  Tracker same(immediate());  // the same appearance 0.5 m off: a duplicate view
  same.update(batch(0.0, "front", {person(2.0, 0.0, 0)}));
  same.update(batch(0.01, "back", {person(2.0, 0.5, 0)}));
  EXPECT_EQ(same.numTracks(), 1u);
  EXPECT_EQ(same.stats().detections_duplicate, 1u);
}

TEST(Tracker, TwoPeopleSeenByTwoCamerasStayTwoTracks)
{
  Tracker tracker(immediate());
  tracker.update(batch(0.0, "front", {person(2.0, 0.0)}));
  tracker.update(batch(0.01, "back", {person(2.0, 1.5)}));  // 1.5 m apart: a second person
  EXPECT_EQ(tracker.numTracks(), 2u);
  EXPECT_EQ(tracker.stats().detections_duplicate, 0u);
}

TEST(Tracker, SameCameraNeverSuppressesItsOwnDetections)
{
  Tracker tracker(immediate());
  // Two people 0.5 m apart in one frame: both become tracks.
  tracker.update(batch(0.0, "front", {person(2.0, 0.0), person(2.0, 0.5)}));
  EXPECT_EQ(tracker.numTracks(), 2u);
}

TEST(Tracker, SameSourceDuplicateRuleSuppressesASecondBoxOnATrackedPerson)
{
  // One camera: a confirmed track, and in each later frame its detection plus a second box 0.4 m off
  // (a part of the person). Off (the default): the second box becomes a track of its own.
  auto run = [](double distance, int second_appearance) {
    TrackerConfig c = immediate();
    c.track.n_init = 1;
    c.same_source_duplicate_distance = distance;
    Tracker tracker(c);
    tracker.update(batch(0.0, "front", {person(2.0, 0.0, 0)}));
    for (int k = 1; k < 5; ++k)
      tracker.update(batch(k / 15.0, "front", {person(2.0, 0.0, 0), person(2.0, 0.4, second_appearance)}));
    return std::make_pair(tracker.numTracks(), tracker.stats().detections_duplicate);
  };
  EXPECT_EQ(run(0.0, 0), std::make_pair(std::size_t(2), uint64_t(0)));
  EXPECT_EQ(run(0.75, 0), std::make_pair(std::size_t(1), uint64_t(4)));
  EXPECT_EQ(run(0.3, 0).first, 2u) << "farther than the rule's distance: another person";
  EXPECT_EQ(run(0.75, 1).first, 2u) << "looks different: another person";

  // A tentative track is no host: two people who appear together both get tracks.
  TrackerConfig c = immediate();
  c.same_source_duplicate_distance = 0.75;
  Tracker fresh(c);
  fresh.update(batch(0.0, "front", {person(2.0, 0.0, 0)}));
  fresh.update(batch(1 / 15.0, "front", {person(2.0, 0.0, 0), person(2.0, 0.4, 0)}));
  EXPECT_EQ(fresh.numTracks(), 2u);

  TrackerConfig bad = immediate();
  bad.same_source_duplicate_distance = -1.0;
  EXPECT_NE(bad.validate().find("same_source_duplicate_distance"), std::string::npos);
}

TEST(Tracker, DetectionsNeverMatchTracksOfAnotherLabel)
{
  Tracker tracker(immediate());
  for (int k = 0; k < 3; ++k)
    tracker.update(batch(k * 0.1, "front", {person(1, 1)}));
  const UpdateResult r = tracker.update(batch(0.3, "front", {person(1, 1, -1, "chair")}));
  ASSERT_EQ(r.detections.size(), 1u);
  EXPECT_EQ(r.detections[0].outcome, AssociationOutcome::NewTrack);
  EXPECT_EQ(tracker.numTracks(), 2u);
}

TEST(Tracker, AppearanceKeepsIdentitiesWhenPositionsSwapInsideTheGate)
{
  TrackerConfig c = immediate();
  c.track.n_init = 1;
  Tracker tracker(c);
  // Noisy detections (std 0.2 m): a 0.3 m swap is inside both gates, so motion alone would keep
  // each track on the detection at its own place.
  const auto noisy = noisyPerson;
  tracker.update(batch(0.0, "front", {noisy(0, 0), noisy(0.3, 1)}));
  tracker.update(batch(0.1, "front", {noisy(0, 0), noisy(0.3, 1)}));
  const UpdateResult r = tracker.update(batch(0.2, "front", {noisy(0.3, 0), noisy(0.0, 1)}));
  ASSERT_EQ(r.detections.size(), 2u);
  for (const auto& o : r.detections)
  {
    ASSERT_EQ(o.outcome, AssociationOutcome::Matched);
    EXPECT_EQ(o.track_id, o.index == 0 ? 1u : 2u);
  }
}

namespace
{
// Two people 0.6 m apart, seen with std 0.2 m, whose detections come out crossed by 0.4 m in the
// third frame: the motion-optimal assignment swaps them. The tracks stay tentative (n_init 100), so
// the appearance cascade never runs and everything is decided by the second stage. Returns the track
// id given to detection 0 (person A, appearance 0) of the third frame.
uint64_t trackOfCrossedPersonA(const TrackerConfig& base, bool with_embeddings = true)
{
  TrackerConfig c = base;
  c.reorder_latency = 0.0;
  c.track.n_init = 100;
  Tracker tracker(c);
  auto noisy = [&](double x, int appearance) { return noisyPerson(x, with_embeddings ? appearance : -1); };
  tracker.update(batch(0.0, "front", {noisy(0.0, 0), noisy(0.6, 1)}));
  tracker.update(batch(0.1, "front", {noisy(0.0, 0), noisy(0.6, 1)}));
  const UpdateResult r = tracker.update(batch(0.2, "front", {noisy(0.4, 0), noisy(0.2, 1)}));
  EXPECT_EQ(r.detections.size(), 2u);
  for (const auto& o : r.detections)
    if (o.index == 0)
    {
      EXPECT_EQ(o.outcome, AssociationOutcome::Matched);
      return o.track_id;
    }
  return 0;
}
}  // namespace

namespace
{
TrackerConfig motionOnlySecondStage()
{
  TrackerConfig c;
  c.second_stage_max_cosine_distance = 2.0;
  c.second_stage_appearance_weight = 0.0;
  return c;
}
}  // namespace

TEST(Tracker, SecondStageWithoutAppearanceTermsIsMotionOnly)
{
  // The negative control: by distance alone person A's detection goes to B's track (id 2).
  EXPECT_EQ(trackOfCrossedPersonA(motionOnlySecondStage()), 2u);
}

TEST(Tracker, SecondStageAppearanceWeightKeepsSideBySideIdentities)
{
  TrackerConfig c = motionOnlySecondStage();
  c.second_stage_appearance_weight = 1.0;  // m per unit cosine distance: the swap costs 0.4 + 2 m
  EXPECT_EQ(trackOfCrossedPersonA(c), 1u);
  c.second_stage_appearance_weight = 0.1;  // too light to outweigh the 0.4 m the swap saves
  EXPECT_EQ(trackOfCrossedPersonA(c), 2u);
  // Without embeddings the term has nothing to say: motion decides.
  c.second_stage_appearance_weight = 1.0;
  EXPECT_EQ(trackOfCrossedPersonA(c, false), 2u);
}

TEST(Tracker, SecondStageCosineVetoForbidsPairsThatLookDifferent)
{
  TrackerConfig c = motionOnlySecondStage();
  c.second_stage_max_cosine_distance = 0.5;
  EXPECT_EQ(trackOfCrossedPersonA(c), 1u);

  // Alone, a detection that looks unlike the only track nearby starts its own track.
  c.reorder_latency = 0.0;
  c.track.n_init = 100;
  Tracker tracker(c);
  tracker.update(batch(0.0, "front", {person(0.0, 0, 0)}));
  UpdateResult r = tracker.update(batch(0.1, "front", {person(0.05, 0, 1)}));
  ASSERT_EQ(r.detections.size(), 1u);
  EXPECT_EQ(r.detections[0].outcome, AssociationOutcome::NewTrack);
  // ... and one that looks like it is matched as before.
  tracker = Tracker(c);
  tracker.update(batch(0.0, "front", {person(0.0, 0, 0)}));
  r = tracker.update(batch(0.1, "front", {person(0.05, 0, 0)}));
  ASSERT_EQ(r.detections.size(), 1u);
  EXPECT_EQ(r.detections[0].outcome, AssociationOutcome::Matched);
}

TEST(Tracker, OutOfOrderBatchesAreReorderedAndLateOnesDropped)
{
  TrackerConfig c;
  c.reorder_latency = 0.2;
  Tracker tracker(c);
  EXPECT_TRUE(tracker.addBatch(batch(0.2, "front", {person(0.2, 0)})));
  EXPECT_TRUE(tracker.addBatch(batch(0.0, "back", {person(0.0, 0)})));
  EXPECT_TRUE(tracker.addBatch(batch(0.1, "front", {person(0.1, 0)})));
  EXPECT_EQ(tracker.process(0.25).batches_processed, 1u);
  EXPECT_DOUBLE_EQ(tracker.lastStamp(), 0.0);
  EXPECT_EQ(tracker.process(0.45).batches_processed, 2u);
  auto tracks = tracker.tracks();
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].hits, 3u);
  EXPECT_EQ(tracks[0].status, TrackStatus::Confirmed);
  EXPECT_GT(tracks[0].velocity.x(), 0.3) << "processed in stamp order, it moves forward";
  EXPECT_FALSE(tracker.addBatch(batch(0.15, "back", {person(0.1, 0)})));
  EXPECT_EQ(tracker.stats().batches_late, 1u);
  EXPECT_FALSE(tracker.addBatch(batch(std::numeric_limits<double>::quiet_NaN(), "back", {})));
  EXPECT_EQ(tracker.stats().batches_invalid, 1u);
  EXPECT_EQ(tracker.stats().batches_received, 5u);
}

TEST(Tracker, BadDetectionsAreRejectedAndCountedWithoutTouchingTracks)
{
  Tracker tracker(immediate());
  for (int k = 0; k < 3; ++k)
    tracker.update(batch(k * 0.1, "front", {person(1, 1, 2)}));
  const TrackState before = tracker.predict(0.3)[0];

  Detection nan_position = person(1, 1, 2);
  nan_position.position.x() = std::numeric_limits<double>::quiet_NaN();
  Detection bad_covariance = person(1, 1, 2);
  bad_covariance.covariance(0, 1) = bad_covariance.covariance(1, 0) = 1.0;
  Detection short_embedding = person(1, 1);
  short_embedding.embedding = {1.0f, 0.0f};
  const UpdateResult r = tracker.update(batch(0.3, "front", {nan_position, bad_covariance, short_embedding}));
  ASSERT_EQ(r.detections.size(), 3u);
  for (const auto& o : r.detections)
  {
    EXPECT_EQ(o.outcome, AssociationOutcome::Invalid);
    EXPECT_FALSE(o.reason.empty());
  }
  EXPECT_NE(r.detections[2].reason.find("expected 8"), std::string::npos) << r.detections[2].reason;
  EXPECT_EQ(tracker.stats().detections_invalid, 3u);
  const auto after = tracker.tracks();
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(after[0].hits, before.hits);
  EXPECT_TRUE(after[0].position.isApprox(before.position));
  EXPECT_TRUE(after[0].covariance.isApprox(before.covariance));
}

TEST(Tracker, PredictDoesNotChangeTheFilter)
{
  Tracker tracker(immediate());
  for (int k = 0; k <= 15; ++k)
    tracker.update(batch(k / 15.0, "front", {person(k / 15.0, 0)}));  // 1 m/s along x
  const auto now = tracker.tracks();
  const auto later = tracker.predict(2.0);
  const auto again = tracker.tracks();
  ASSERT_EQ(later.size(), 1u);
  EXPECT_NEAR(later[0].position.x(), now[0].position.x() + now[0].velocity.x(), 1e-9);
  EXPECT_DOUBLE_EQ(later[0].stamp, 2.0);
  EXPECT_TRUE(again[0].position.isApprox(now[0].position));
  EXPECT_TRUE(again[0].covariance.isApprox(now[0].covariance));
}

TEST(Tracker, MotionOnlyDetectionsTrackAMovingObject)
{
  Tracker tracker(immediate());
  for (int k = 0; k < 60; ++k)  // 4 s at 15 Hz, 1.4 m/s diagonal, no embeddings
    tracker.update(batch(k / 15.0, "front", {person(k / 15.0, k / 15.0)}));
  const auto tracks = tracker.tracks();
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].hits, 60u);
  EXPECT_NEAR(tracks[0].velocity.x(), 1.0, 0.05);
}

TEST(Tracker, ResetDropsEverythingButIdsKeepCounting)
{
  Tracker tracker(immediate());
  tracker.update(batch(10.0, "front", {person(0, 0)}));
  tracker.reset();
  EXPECT_EQ(tracker.numTracks(), 0u);
  EXPECT_EQ(tracker.stats().resets, 1u);
  const UpdateResult r = tracker.update(batch(1.0, "front", {person(0, 0)}));  // time went back
  ASSERT_EQ(r.detections.size(), 1u);
  EXPECT_EQ(r.detections[0].outcome, AssociationOutcome::NewTrack);
  EXPECT_EQ(r.detections[0].track_id, 2u);
  EXPECT_EQ(tracker.stats().batches_late, 0u);
}

TEST(Tracker, RandomGarbageNeverThrowsNorCorruptsTracks)
{
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const double specials[] = {nan, inf, -inf, 1e300, -1e300, 0.0, -1.0, 1e-300};
  TrackerConfig c;
  c.reorder_latency = 0.05;
  Tracker tracker(c);
  uint64_t invalid_expected = 0;
  for (int k = 0; k < 400; ++k)
  {
    // Stamps jitter backwards now and then (some batches are late); three cameras.
    const double stamp = k * 0.02 + (u(rng) < 0.1 ? -0.2 * u(rng) : 0.0);
    DetectionBatch b = batch(stamp, "cam" + std::to_string(k % 3), {});
    for (int n = 0; n < 4; ++n)
    {
      Detection d = person(3 * u(rng), 3 * u(rng), static_cast<int>(8 * u(rng)));
      if (u(rng) < 0.3)
      {
        const int what = static_cast<int>(4 * u(rng));
        const double v = specials[static_cast<int>(8 * u(rng)) % 8];
        if (what == 0)
          d.position(static_cast<int>(3 * u(rng)) % 3) = v;
        else if (what == 1)
          d.covariance(static_cast<int>(3 * u(rng)) % 3, static_cast<int>(3 * u(rng)) % 3) = v;
        else if (what == 2)
          d.embedding.resize(static_cast<std::size_t>(16 * u(rng)), static_cast<float>(v));
        else
        {
          d.has_yaw = true;
          d.yaw = v;
        }
      }
      b.detections.push_back(d);
    }
    ASSERT_NO_THROW(tracker.addBatch(b));
    UpdateResult r;
    ASSERT_NO_THROW(r = tracker.process(k * 0.02));
    for (const auto& o : r.detections)
      invalid_expected += o.outcome == AssociationOutcome::Invalid ? 1 : 0;
    for (const TrackState& s : tracker.predict(k * 0.02 + 0.5))
    {
      ASSERT_TRUE(s.position.allFinite()) << "track " << s.id;
      ASSERT_TRUE(s.velocity.allFinite()) << "track " << s.id;
      ASSERT_TRUE(s.covariance.allFinite()) << "track " << s.id;
      ASSERT_TRUE(std::isfinite(s.yaw));
    }
  }
  EXPECT_GT(tracker.stats().detections_invalid, 100u);
  EXPECT_EQ(tracker.stats().detections_invalid, invalid_expected);
  EXPECT_GT(tracker.stats().batches_late, 0u);
  EXPECT_GT(tracker.stats().detections_processed, 500u);
}
