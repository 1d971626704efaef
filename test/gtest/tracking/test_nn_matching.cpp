// AppearanceGallery and the cosine distance.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <map_tracking/tracking/nn_matching.h>

using namespace map_tracking::tracking;

TEST(NnMatching, NormalizeRejectsZeroAndNonFinite)
{
  std::vector<float> out;
  ASSERT_TRUE(normalizeEmbedding({3.0f, 4.0f}, out));
  EXPECT_FLOAT_EQ(out[0], 0.6f);
  EXPECT_FLOAT_EQ(out[1], 0.8f);
  EXPECT_FALSE(normalizeEmbedding({0.0f, 0.0f}, out));
  EXPECT_FALSE(normalizeEmbedding({1.0f, std::numeric_limits<float>::quiet_NaN()}, out));
  EXPECT_FALSE(normalizeEmbedding({1.0f, std::numeric_limits<float>::infinity()}, out));
}

TEST(NnMatching, CosineDistance)
{
  const float a[] = {1, 0}, b[] = {0, 1}, c[] = {-1, 0};
  EXPECT_FLOAT_EQ(cosineDistance(a, a, 2), 0.0f);
  EXPECT_FLOAT_EQ(cosineDistance(a, b, 2), 1.0f);
  EXPECT_FLOAT_EQ(cosineDistance(a, c, 2), 2.0f);
}

TEST(NnMatching, GalleryReturnsSmallestDistanceAndForgetsOldestBeyondBudget)
{
  AppearanceGallery gallery;
  gallery.configure(2, 2);
  EXPECT_FLOAT_EQ(gallery.minCosineDistance(std::vector<float>{1, 0}.data()), 2.0f) << "empty";
  const float e0[] = {1, 0}, e1[] = {0, 1}, e2[] = {-1, 0};
  const float q[] = {static_cast<float>(M_SQRT1_2), static_cast<float>(M_SQRT1_2)};
  gallery.add(e0);
  gallery.add(e1);
  EXPECT_EQ(gallery.size(), 2);
  EXPECT_NEAR(gallery.minCosineDistance(e0), 0.0f, 1e-6);
  EXPECT_NEAR(gallery.minCosineDistance(q), 1.0f - M_SQRT1_2, 1e-6);
  gallery.add(e2);  // budget 2: e0 is forgotten
  EXPECT_EQ(gallery.size(), 2);
  EXPECT_NEAR(gallery.minCosineDistance(e0), 1.0f, 1e-6) << "closest left is e1";
  EXPECT_NEAR(gallery.minCosineDistance(e2), 0.0f, 1e-6);
  gallery.add(e0);  // replaces e1 (the oldest now)
  EXPECT_NEAR(gallery.minCosineDistance(e1), 1.0f, 1e-6);
}
