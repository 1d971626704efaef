// Appearance: a bounded gallery of recent unit embeddings per track and the cosine distance.
#pragma once

#include <cstddef>
#include <vector>

namespace map_tracking
{
namespace tracking
{

/// Normalises `in` to unit L2 norm into `out` (resized). Returns false (out unspecified) when
/// the norm is zero or an entry is not finite.
bool normalizeEmbedding(const std::vector<float>& in, std::vector<float>& out);

/// Cosine distance 1 - a.b of two unit vectors of length dim (0 = same direction, 2 = opposite).
float cosineDistance(const float* a, const float* b, int dim);

/// The most recent `budget` unit embeddings of one track (deep_sort's per-target samples of
/// NearestNeighborDistanceMetric), stored contiguously; the oldest is overwritten when full.
class AppearanceGallery
{
public:
  AppearanceGallery() = default;
  /// Empties the gallery and sets its embedding length and capacity (budget >= 1).
  void configure(int dim, int budget);

  /// Adds one unit-norm embedding of length dim().
  void add(const float* unit_embedding);

  /// Smallest cosine distance from a unit-norm query to the samples; 2 when empty.
  float minCosineDistance(const float* unit_query) const;

  /// Sample s (0 <= s < size()), unit norm, dim() floats.
  const float* sample(int s) const { return samples_.data() + static_cast<long>(s) * dim_; }

  int size() const { return count_; }
  bool empty() const { return count_ == 0; }
  int dim() const { return dim_; }
  int budget() const { return budget_; }
  void clear() { count_ = 0; next_ = 0; samples_.clear(); }

private:
  int dim_ = 0;
  int budget_ = 0;
  int count_ = 0;
  int next_ = 0;                ///< slot overwritten next once full
  std::vector<float> samples_;  ///< count_ columns of dim_ floats
};

}  // namespace tracking
}  // namespace map_tracking
