// Short reorder buffer: batches from several cameras and detectors arrive out of order; they are
// released in stamp order once they are older than the latency.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include <map_tracking/tracking/detection.h>

namespace map_tracking
{
namespace tracking
{

class ReorderBuffer
{
public:
  /// latency: how long (stamp time, s) a batch is held for older ones to arrive (>= 0).
  /// max_size: at most this many batches are held; beyond it the oldest are released early.
  explicit ReorderBuffer(double latency = 0.1, std::size_t max_size = 1000);

  /// Holds a batch. Returns false (batch not taken) when it is late: its stamp is older than the
  /// last released stamp, so processing it would go back in time. Equal stamps are accepted.
  bool push(DetectionBatch batch);

  /// Appends to `out`, in stamp order (ties in arrival order), every batch with
  /// stamp <= now - latency, plus the oldest ones beyond max_size. Returns how many.
  std::size_t popReady(double now, std::vector<DetectionBatch>& out);

  /// Releases everything held, in stamp order.
  std::size_t popAll(std::vector<DetectionBatch>& out);

  std::size_t size() const { return held_.size(); }
  double latency() const { return latency_; }
  /// Stamp of the last released batch; -infinity before the first.
  double lastReleasedStamp() const { return last_released_; }
  /// Newest stamp pushed so far (-infinity before the first): the buffer's notion of "now".
  double newestStamp() const { return newest_; }
  void clear();

private:
  struct Held
  {
    DetectionBatch batch;
    unsigned long long sequence;
  };
  void release(std::size_t count, std::vector<DetectionBatch>& out);

  double latency_;
  std::size_t max_size_;
  std::vector<Held> held_;  ///< kept sorted by (stamp, sequence)
  unsigned long long sequence_ = 0;
  double last_released_ = -std::numeric_limits<double>::infinity();
  double newest_ = -std::numeric_limits<double>::infinity();
};

}  // namespace tracking
}  // namespace map_tracking
