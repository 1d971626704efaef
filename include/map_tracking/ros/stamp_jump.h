#pragma once
// When a Detections stamp far older than the newest accepted one means "time went back" (reset the tracker)
// and when it is just one bad message (drop it). ROS-free: stamps and wall times come in as seconds, so the
// rule is testable without a master. Used by the `tracker` node (map_tracking/ros/tracker_ros.h).
//
// The rule (config/tracker.yaml, time_jump_threshold and time_jump_evidence):
//  - A stamp not more than `threshold` older than the newest accepted one is of the current epoch: accepted
//    (the core may still find it late). It is also evidence against a jump: any candidate epoch is forgotten.
//  - A stamp more than `threshold` older is "old": dropped. Old stamps that agree with each other (none more
//    than `threshold` older than the newest of them) form a candidate epoch.
//  - The candidate becomes the new epoch (verdict Reset) when, for `evidence_time` seconds of wall time since
//    its first message, every message received was in it (no current-epoch message in between), at least two
//    messages came, and every source (camera / detector) that sent current-epoch messages in the
//    `evidence_time` before the candidate began has sent a message of the candidate too; a source that stays
//    silent for 3 x evidence_time is taken as gone. That is a bag looping without /clock; one stale message,
//    or one camera with a wrong clock beside others with a good one, never is.
// A jump of ROS time itself (sim time restarted) is the node's to see; after any reset, clear().

#include <cstddef>
#include <map>
#include <set>
#include <string>

namespace map_tracking
{

struct StampJumpConfig
{
  double threshold = 1.0;      ///< s: a stamp older than the newest accepted one by more than this is old
  double evidence_time = 1.0;  ///< s (wall time) of old messages only, from every source, before a reset
};

class StampJumpJudge
{
public:
  enum class Verdict
  {
    Accept,  ///< current epoch
    Old,     ///< dropped: too old, and no evidence (yet) that time went back
    Reset,   ///< the evidence is complete: reset, then judge the message again (it starts the new epoch)
  };

  struct Decision
  {
    Verdict verdict = Verdict::Accept;
    double behind = 0.0;  ///< s the stamp lies behind the newest accepted one (Old, Reset)
    double newest = 0.0;  ///< the newest accepted stamp it was compared with (Old, Reset)
    std::string why;      ///< Reset: the evidence, in words
  };

  /// Sources (camera/detector names) remembered at most: names come from messages and are unbounded.
  static constexpr std::size_t kMaxSources = 256;

  explicit StampJumpJudge(const StampJumpConfig& config = StampJumpConfig()) : config_(config) {}

  /// One message: its stamp (s), its source (e.g. camera + '/' + detector), the wall time (s, monotonic).
  Decision judge(double stamp, const std::string& source, double wall);

  /// Forget everything (after a reset of the tracker, whatever its cause).
  void clear();

  bool hasCandidate() const { return candidate_.count > 0; }
  bool hasNewest() const { return have_newest_; }
  double newest() const { return newest_; }

private:
  struct Candidate
  {
    double first_wall = 0.0;
    double newest = 0.0;
    std::size_t count = 0;
    std::set<std::string> sources;
  };

  /// Sources that sent current-epoch messages within evidence_time before `first_wall` and have sent no
  /// candidate message yet, unless silent for 3 x evidence_time (then gone). Empty: none missing.
  std::string missingSource(double wall) const;
  void seen(const std::string& source, double wall);

  StampJumpConfig config_;
  bool have_newest_ = false;
  double newest_ = 0.0;
  std::map<std::string, double> last_current_;  ///< source -> wall time of its last current-epoch message
  Candidate candidate_;
};

}  // namespace map_tracking
