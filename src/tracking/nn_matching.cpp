#include <map_tracking/tracking/nn_matching.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

namespace map_tracking
{
namespace tracking
{

bool normalizeEmbedding(const std::vector<float>& in, std::vector<float>& out)
{
  double norm2 = 0.0;
  for (float x : in)
  {
    if (!std::isfinite(x))
      return false;
    norm2 += static_cast<double>(x) * x;
  }
  if (!(norm2 > 0.0))
    return false;
  const float inv = static_cast<float>(1.0 / std::sqrt(norm2));
  out.resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i)
    out[i] = in[i] * inv;
  return true;
}

float cosineDistance(const float* a, const float* b, int dim)
{
  return 1.0f - Eigen::Map<const Eigen::VectorXf>(a, dim).dot(Eigen::Map<const Eigen::VectorXf>(b, dim));
}

void AppearanceGallery::configure(int dim, int budget)
{
  dim_ = dim;
  budget_ = std::max(1, budget);
  count_ = 0;
  next_ = 0;
  samples_.clear();
}

void AppearanceGallery::add(const float* unit_embedding)
{
  if (dim_ <= 0)
    return;
  if (count_ < budget_)
  {
    samples_.insert(samples_.end(), unit_embedding, unit_embedding + dim_);
    ++count_;
    return;
  }
  std::copy(unit_embedding, unit_embedding + dim_, samples_.begin() + static_cast<long>(next_) * dim_);
  next_ = (next_ + 1) % budget_;
}

float AppearanceGallery::minCosineDistance(const float* unit_query) const
{
  if (count_ == 0)
    return 2.0f;
  const Eigen::Map<const Eigen::MatrixXf> samples(samples_.data(), dim_, count_);
  const Eigen::Map<const Eigen::VectorXf> query(unit_query, dim_);
  // One matrix-vector product (Eigen's GEMV kernel) into a scratch buffer kept per thread.
  thread_local Eigen::VectorXf scores;
  if (scores.size() < count_)
    scores.resize(std::max<Eigen::Index>(count_, 128));
  scores.head(count_).noalias() = samples.transpose() * query;
  return 1.0f - scores.head(count_).maxCoeff();
}

}  // namespace tracking
}  // namespace map_tracking
