#include "map_tracking/ros/warn_throttle.h"

#include <cctype>

namespace map_tracking
{

std::string reasonKind(const std::string& reason)
{
  std::string kind;
  kind.reserve(reason.size());
  for (const char c : reason)
  {
    const bool digit = std::isdigit(static_cast<unsigned char>(c)) != 0;
    if (!digit)
    {
      kind.push_back(c);
    }
    else if (kind.empty() || kind.back() != '#')
    {
      kind.push_back('#');
    }
  }
  return kind;
}

bool WarnThrottle::allow(const std::string& kind, double now, uint64_t& held_back)
{
  auto it = slots_.find(kind);
  if (it == slots_.end())
  {
    it = slots_.size() < kMaxKinds ? slots_.emplace(kind, Slot()).first
                                   : slots_.emplace("(other kinds)", Slot()).first;
  }
  Slot& s = it->second;
  if (s.logged && now - s.last < period_)
  {
    ++s.held_back;
    return false;
  }
  held_back = s.held_back;
  s.held_back = 0;
  s.last = now;
  s.logged = true;
  return true;
}

}  // namespace map_tracking
