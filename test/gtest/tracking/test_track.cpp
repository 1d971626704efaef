// Track: life cycle, history, prediction without side effects.
#include <gtest/gtest.h>

#include <map_tracking/tracking/track.h>

using namespace map_tracking::tracking;

namespace
{
Detection at(double stamp, double x, const std::string& camera = "front")
{
  Detection d;
  d.stamp = stamp;
  d.camera = camera;
  d.detector = "bbox";
  d.label = "person";
  d.position = Eigen::Vector3d(x, 0, 1);
  return d;
}
const Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 0.0025;
}  // namespace

TEST(Track, TentativeUntilNInitHitsThenConfirmed)
{
  KalmanFilter kf;
  TrackConfig params;
  params.n_init = 3;
  Track track(7, at(0.0, 0.0), R, {}, 0.0, kf, params);
  EXPECT_EQ(track.id(), 7u);
  EXPECT_TRUE(track.isTentative());
  EXPECT_EQ(track.hits(), 1u);
  track.predict(kf, 0.1);
  track.update(kf, at(0.1, 0.1), R, {}, 0.0);
  EXPECT_TRUE(track.isTentative());
  track.predict(kf, 0.2);
  track.update(kf, at(0.2, 0.2), R, {}, 0.0);
  EXPECT_TRUE(track.isConfirmed());
  EXPECT_EQ(track.hits(), 3u);
  track.markMissed();
  EXPECT_TRUE(track.isConfirmed()) << "a miss does not delete a confirmed track";
}

TEST(Track, TentativeTrackIsDeletedAtItsFirstMiss)
{
  KalmanFilter kf;
  Track track(1, at(0.0, 0.0), R, {}, 0.0, kf, TrackConfig());
  track.markMissed();
  EXPECT_TRUE(track.isDeleted());
}

TEST(Track, NInitOfOneConfirmsImmediately)
{
  KalmanFilter kf;
  TrackConfig params;
  params.n_init = 1;
  Track track(1, at(0.0, 0.0), R, {}, 0.0, kf, params);
  EXPECT_TRUE(track.isConfirmed());
}

TEST(Track, NInitTimeConfirmsByTheSpanOfItsHitsAsWellAsTheirCount)
{
  KalmanFilter kf;
  TrackConfig params;
  params.n_init = 3;         // reached long before the span at 30 Hz
  params.n_init_time = 0.3;  // s
  // Hits of a person walking at 0.7 m/s, seen at `rate` Hz, until the track is confirmed: how many it took.
  auto hits_to_confirm = [&](uint64_t id, double rate) {
    Track track(id, at(0.0, 0.0), R, {}, 0.0, kf, params);
    for (int k = 1; track.isTentative() && k < 1000; ++k)
    {
      track.predict(kf, k / rate);
      track.update(kf, at(k / rate, 0.7 * k / rate), R, {}, 0.0);
    }
    EXPECT_TRUE(track.isConfirmed());
    return track.hits();
  };
  // 7 Hz (PETS 2009): the hits at 0, 1/7, 2/7 span 0.286 s < 0.3; the 4th (3/7 = 0.429 s) confirms.
  EXPECT_EQ(hits_to_confirm(1, 7.0), 4u);
  // 30 Hz: 0.3 s are 9 frame intervals; the 10th hit (t = 0.3 s) confirms, not the 3rd.
  EXPECT_EQ(hits_to_confirm(2, 30.0), 10u);
  // Both conditions: 6 hits needed at 30 Hz even though 0.1 s are spanned after 4.
  params.n_init = 6;
  params.n_init_time = 0.1;
  EXPECT_EQ(hits_to_confirm(5, 30.0), 6u);
  // Exactly on the span (stamps frame / fps round): confirmed.
  params.n_init = 1;
  params.n_init_time = 0.2;
  Track exact(3, at(0.0, 0.0), R, {}, 0.0, kf, params);
  exact.predict(kf, 0.1);
  exact.update(kf, at(0.1, 0.1), R, {}, 0.0);
  EXPECT_TRUE(exact.isTentative());
  exact.predict(kf, 0.1 + 0.1);
  exact.update(kf, at(0.1 + 0.1, 0.2), R, {}, 0.0);
  EXPECT_TRUE(exact.isConfirmed());
  // Still deleted at its first miss while tentative.
  Track missed(4, at(0.0, 0.0), R, {}, 0.0, kf, params);
  missed.markMissed();
  EXPECT_TRUE(missed.isDeleted());
}

TEST(Track, NInitTimeNeedsTwoHitsEvenWithNInitOne)
{
  KalmanFilter kf;
  TrackConfig params;
  params.n_init = 1;
  params.n_init_time = 0.05;
  Track track(1, at(0.0, 0.0), R, {}, 0.0, kf, params);
  EXPECT_TRUE(track.isTentative()) << "one detection spans 0 s";
  track.predict(kf, 0.1);
  track.update(kf, at(0.1, 0.1), R, {}, 0.0);
  EXPECT_TRUE(track.isConfirmed());
}

TEST(Track, StateAtPredictsWithoutChangingTheTrack)
{
  KalmanFilter kf;
  Track track(1, at(0.0, 0.0), R, {}, 0.0, kf, TrackConfig());
  for (int k = 1; k <= 30; ++k)
  {
    track.predict(kf, k * 0.1);
    track.update(kf, at(k * 0.1, k * 0.1), R, {}, 0.0);  // 1 m/s along x
  }
  const StateVector mean = track.mean();
  const TrackState later = track.stateAt(kf, 4.0);
  EXPECT_EQ(track.mean(), mean);
  EXPECT_DOUBLE_EQ(track.stamp(), 3.0);
  EXPECT_NEAR(later.position.x(), 4.0, 0.05);
  EXPECT_NEAR(later.velocity.x(), 1.0, 0.05);
  EXPECT_NEAR(later.time_since_update, 1.0, 1e-12);
  EXPECT_NEAR(later.age, 4.0, 1e-12);
  EXPECT_GT(later.covariance(0, 0), track.covariance()(0, 0)) << "uncertainty grows";
  const TrackState earlier = track.stateAt(kf, 1.0);
  EXPECT_DOUBLE_EQ(earlier.stamp, 3.0) << "no rollback: the current state is reported";
}

TEST(Track, HistoryIsBoundedAndOrdered)
{
  KalmanFilter kf;
  TrackConfig params;
  params.history_length = 5;
  Track track(1, at(0.0, 0.0), R, {}, 0.0, kf, params);
  for (int k = 1; k <= 9; ++k)
  {
    track.predict(kf, k * 0.1);
    track.update(kf, at(k * 0.1, k * 0.1), R, {}, 0.0);
  }
  const TrackState s = track.stateAt(kf, track.stamp());
  ASSERT_EQ(s.history.size(), 5u);
  ASSERT_EQ(s.history_stamps.size(), 5u);
  EXPECT_NEAR(s.history_stamps.front(), 0.5, 1e-12);
  EXPECT_NEAR(s.history_stamps.back(), 0.9, 1e-12);
  EXPECT_LT(s.history.front().x(), s.history.back().x());
}

TEST(Track, HeadingIsReportedOnlyWhileKnown)
{
  KalmanFilter kf;
  TrackConfig params;
  params.max_yaw_std = 0.8;
  params.yaw_process_noise = 0.5;
  Detection d = at(0.0, 0.0);
  d.has_yaw = true;
  d.yaw = 1.0;
  Track track(1, d, R, {}, 0.09, kf, params);
  EXPECT_TRUE(track.stateAt(kf, 0.0).has_orientation);
  EXPECT_NEAR(track.stateAt(kf, 0.0).yaw, 1.0, 1e-12);
  // Variance 0.09 + 0.25 t exceeds 0.64 after 2.2 s without a yaw measurement.
  EXPECT_FALSE(track.stateAt(kf, 3.0).has_orientation);
  Track no_yaw(2, at(0.0, 0.0), R, {}, 0.09, kf, params);
  EXPECT_FALSE(no_yaw.stateAt(kf, 0.0).has_orientation);
}
