// ReorderBuffer: stamp order, latency, late batches, bound.
#include <gtest/gtest.h>

#include <map_tracking/tracking/reorder_buffer.h>

using namespace map_tracking::tracking;

namespace
{
DetectionBatch batch(double stamp, const std::string& camera = "front")
{
  DetectionBatch b;
  b.stamp = stamp;
  b.camera = camera;
  return b;
}
std::vector<double> stamps(const std::vector<DetectionBatch>& v)
{
  std::vector<double> s;
  for (const auto& b : v)
    s.push_back(b.stamp);
  return s;
}
}  // namespace

TEST(ReorderBuffer, ReleasesInStampOrderAfterTheLatency)
{
  ReorderBuffer buffer(0.1);
  EXPECT_TRUE(buffer.push(batch(1.00)));
  EXPECT_TRUE(buffer.push(batch(1.05, "back")));
  EXPECT_TRUE(buffer.push(batch(0.98, "back")));  // arrives late but within the latency
  std::vector<DetectionBatch> out;
  EXPECT_EQ(buffer.popReady(1.05, out), 0u) << "nothing older than 0.95 yet";
  EXPECT_EQ(buffer.popReady(1.10, out), 2u);
  EXPECT_EQ(stamps(out), std::vector<double>({0.98, 1.00}));
  EXPECT_DOUBLE_EQ(buffer.lastReleasedStamp(), 1.00);
  EXPECT_EQ(buffer.size(), 1u);
  EXPECT_DOUBLE_EQ(buffer.newestStamp(), 1.05);
}

TEST(ReorderBuffer, LateBatchesAreRefusedButEqualStampsAccepted)
{
  ReorderBuffer buffer(0.0);
  std::vector<DetectionBatch> out;
  ASSERT_TRUE(buffer.push(batch(2.0)));
  buffer.popReady(2.0, out);
  EXPECT_FALSE(buffer.push(batch(1.9))) << "older than what was released";
  EXPECT_TRUE(buffer.push(batch(2.0, "back"))) << "same stamp, another camera";
  EXPECT_FALSE(buffer.push(batch(std::numeric_limits<double>::quiet_NaN())));
}

TEST(ReorderBuffer, TiesKeepArrivalOrder)
{
  ReorderBuffer buffer(0.0);
  buffer.push(batch(1.0, "a"));
  buffer.push(batch(1.0, "b"));
  buffer.push(batch(0.5, "c"));
  std::vector<DetectionBatch> out;
  buffer.popAll(out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].camera, "c");
  EXPECT_EQ(out[1].camera, "a");
  EXPECT_EQ(out[2].camera, "b");
}

TEST(ReorderBuffer, BoundReleasesTheOldestEarly)
{
  ReorderBuffer buffer(10.0, 3);
  for (int k = 0; k < 5; ++k)
    buffer.push(batch(k));
  std::vector<DetectionBatch> out;
  EXPECT_EQ(buffer.popReady(4.0, out), 2u);
  EXPECT_EQ(stamps(out), std::vector<double>({0, 1}));
  EXPECT_EQ(buffer.size(), 3u);
  buffer.clear();
  EXPECT_EQ(buffer.size(), 0u);
  EXPECT_TRUE(buffer.push(batch(0.0))) << "clear() forgets the last released stamp";
}
