#pragma once
// Throttling of warnings per kind of problem, not per line of code: ROS_WARN_THROTTLE keeps one timer per
// call site, so when one site reports many reasons (the core's reasons for rejecting a detection) the first
// reason of a period hides every other. Here each kind has its own period, and the warning that is let
// through says how many of its kind were held back. ROS-free (times in seconds): testable without a master.

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

namespace map_tracking
{

/// The kind of a reason text: every run of digits replaced by '#', so that "embedding has length 8, expected
/// 4" and "... length 5, expected 4" are one kind and a kind never depends on the values in a message.
std::string reasonKind(const std::string& reason);

class WarnThrottle
{
public:
  /// Kinds with a throttle of their own at most; all further kinds share one more.
  static constexpr std::size_t kMaxKinds = 64;

  /// period: s between two warnings of one kind (0: every warning is logged).
  explicit WarnThrottle(double period = 5.0) : period_(period) {}

  /// Whether a warning of `kind` may be logged at time `now` (s, monotonic). When it may, `held_back` is
  /// how many of its kind were not logged since the last one that was.
  bool allow(const std::string& kind, double now, uint64_t& held_back);

private:
  struct Slot
  {
    double last = 0.0;
    bool logged = false;
    uint64_t held_back = 0;
  };

  double period_;
  std::map<std::string, Slot> slots_;
};

}  // namespace map_tracking
