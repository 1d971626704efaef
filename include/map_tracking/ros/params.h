#pragma once
// Start-up parameter reading for the roscpp nodes (tracker, map_transformer): private parameters
// with documented defaults, read once and validated. A wrong value (bad type, out of range, not
// one of the allowed strings) throws ParamError whose message names the key, the value and what is
// allowed; the entry points print it with ROS_FATAL and exit non-zero.

#include <ros/node_handle.h>

#include <map>
#include <optional>

#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace map_tracking
{

/// A private parameter has a value the node cannot use. what(): "~key = value: reason; allowed: ...".
class ParamError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/// Reads private parameters of one node (a NodeHandle "~"). Every get*() records the key, so that
/// unknownKeys() can report parameters set under the node's namespace that nobody reads (typos
/// in a yaml file).
class ParamReader
{
public:
  explicit ParamReader(const ros::NodeHandle& private_nh);
  /// The same reading and validation from a map of key -> value (an XmlRpc struct; anything else: no
  /// keys set) instead of the parameter server: a node's loader runs without a master (its gtest checks
  /// that the node's documented yaml holds exactly the defaults it reads).
  explicit ParamReader(XmlRpc::XmlRpcValue values);

  /// A number (int or double in the parameter server) in [lo, hi]; lo_open / hi_open make that
  /// end exclusive. Absent: `def` (not range-checked: defaults are the caller's responsibility).
  double getDouble(const std::string& key, double def, double lo, double hi, bool lo_open = false,
                   bool hi_open = false);
  /// An integer in [lo, hi].
  int getInt(const std::string& key, int def, int lo, int hi);
  bool getBool(const std::string& key, bool def);
  /// A string; empty strings are rejected unless allow_empty.
  std::string getString(const std::string& key, const std::string& def, bool allow_empty = false);
  /// A tf2 frame id: a non-empty string without a leading '/'.
  std::string getFrameId(const std::string& key, const std::string& def);
  /// A string that must be one of `allowed`.
  std::string getChoice(const std::string& key, const std::string& def, const std::vector<std::string>& allowed);
  /// A list of non-empty strings (a single string is accepted as a list of one).
  std::vector<std::string> getStringList(const std::string& key, const std::vector<std::string>& def);

  /// Parameters below the node's private namespace that no get*() asked for (full names).
  std::vector<std::string> unknownKeys() const;

  /// Every key read so far with the value taken (the default where the key was absent), as text.
  const std::map<std::string, std::string>& taken() const { return taken_; }

  /// "~key" as it appears in messages.
  static std::string display(const std::string& key) { return "~" + key; }

private:
  bool fetch(const std::string& key, XmlRpc::XmlRpcValue& value);

  template <typename T>
  T take(const std::string& key, const T& value);

  std::optional<ros::NodeHandle> nh_;  ///< empty: read from values_
  XmlRpc::XmlRpcValue values_;
  std::set<std::string> read_keys_;
  std::map<std::string, std::string> taken_;
};

}  // namespace map_tracking
