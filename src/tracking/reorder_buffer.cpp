#include <map_tracking/tracking/reorder_buffer.h>

#include <algorithm>
#include <cmath>

namespace map_tracking
{
namespace tracking
{

ReorderBuffer::ReorderBuffer(double latency, std::size_t max_size)
  : latency_(std::max(0.0, latency)), max_size_(std::max<std::size_t>(1, max_size))
{
}

bool ReorderBuffer::push(DetectionBatch batch)
{
  if (!std::isfinite(batch.stamp) || batch.stamp < last_released_)
    return false;
  newest_ = std::max(newest_, batch.stamp);
  Held held{std::move(batch), sequence_++};
  // Insert after every batch with stamp <= this one (ties keep arrival order).
  auto it = std::upper_bound(held_.begin(), held_.end(), held.batch.stamp,
                             [](double stamp, const Held& h) { return stamp < h.batch.stamp; });
  held_.insert(it, std::move(held));
  return true;
}

void ReorderBuffer::release(std::size_t count, std::vector<DetectionBatch>& out)
{
  for (std::size_t k = 0; k < count; ++k)
  {
    last_released_ = std::max(last_released_, held_[k].batch.stamp);
    out.push_back(std::move(held_[k].batch));
  }
  held_.erase(held_.begin(), held_.begin() + static_cast<long>(count));
}

std::size_t ReorderBuffer::popReady(double now, std::vector<DetectionBatch>& out)
{
  const double limit = now - latency_;
  std::size_t count = 0;
  while (count < held_.size() && held_[count].batch.stamp <= limit)
    ++count;
  if (held_.size() - count > max_size_)
    count = held_.size() - max_size_;
  release(count, out);
  return count;
}

std::size_t ReorderBuffer::popAll(std::vector<DetectionBatch>& out)
{
  const std::size_t count = held_.size();
  release(count, out);
  return count;
}

void ReorderBuffer::clear()
{
  held_.clear();
  last_released_ = -std::numeric_limits<double>::infinity();
  newest_ = -std::numeric_limits<double>::infinity();
}

}  // namespace tracking
}  // namespace map_tracking
