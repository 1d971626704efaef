// gtest (no master): the documented yaml of each roscpp node holds exactly the parameters its loader reads, each
// with the loader's default -- so a default is declared once, in the config structs, and the yaml follows it.
#include "map_tracking/ros/map_transformer.h"
#include "map_tracking/ros/params.h"
#include "map_tracking/ros/tracker_ros.h"

#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <regex>
#include <string>

namespace
{

std::string trim(const std::string& s)
{
  const auto b = s.find_first_not_of(" \t");
  const auto e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

XmlRpc::XmlRpcValue scalar(const std::string& text)
{
  static const std::regex integer("[-+]?[0-9]+");
  static const std::regex real("[-+]?([0-9]+\\.[0-9]*|\\.[0-9]+|[0-9]+)([eE][-+]?[0-9]+)?");
  if (text == "true" || text == "false")
    return XmlRpc::XmlRpcValue(text == "true");
  if (std::regex_match(text, integer))
    return XmlRpc::XmlRpcValue(std::stoi(text));
  if (std::regex_match(text, real))
    return XmlRpc::XmlRpcValue(std::stod(text));
  if (text.size() >= 2 && (text.front() == '"' || text.front() == '\''))
    return XmlRpc::XmlRpcValue(text.substr(1, text.size() - 2));
  return XmlRpc::XmlRpcValue(text);
}

// The top-level `key: value` lines of a node's yaml (scalars and flow lists of scalars: what these files hold).
XmlRpc::XmlRpcValue readFlatYaml(const std::string& path)
{
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  XmlRpc::XmlRpcValue values;
  values.begin();  // make it a struct, also when the file sets nothing
  std::string line;
  while (std::getline(in, line))
  {
    if (line.empty() || line[0] == '#' || std::isspace(static_cast<unsigned char>(line[0])))
      continue;
    const auto colon = line.find(':');
    EXPECT_NE(colon, std::string::npos) << path << ": " << line;
    if (colon == std::string::npos)
      continue;
    std::string value = line.substr(colon + 1);
    const auto hash = value.find(" #");
    if (hash != std::string::npos)
      value = value.substr(0, hash);
    value = trim(value);
    const std::string key = trim(line.substr(0, colon));
    if (!value.empty() && value.front() == '[')
    {
      XmlRpc::XmlRpcValue list;
      list.setSize(0);
      std::string inner = trim(value.substr(1, value.rfind(']') - 1));
      int n = 0;
      while (!inner.empty())
      {
        const auto comma = inner.find(',');
        list[n++] = scalar(trim(inner.substr(0, comma)));
        inner = comma == std::string::npos ? "" : trim(inner.substr(comma + 1));
      }
      values[key] = list;
    }
    else
    {
      values[key] = scalar(value);
    }
  }
  return values;
}

template <typename Load>
void expectYamlHoldsTheDefaults(const std::string& file, Load load)
{
  const std::string path = std::string(MAP_TRACKING_SOURCE_DIR) + "/config/" + file;
  map_tracking::ParamReader from_yaml(readFlatYaml(path));
  map_tracking::ParamReader defaults{ XmlRpc::XmlRpcValue() };
  load(from_yaml);
  load(defaults);
  EXPECT_TRUE(from_yaml.unknownKeys().empty()) << file << " sets a key the node does not read: "
                                               << from_yaml.unknownKeys().front();
  // The loader reads the same keys from either source; the yaml must give each its default.
  for (const auto& kv : defaults.taken())
  {
    ASSERT_TRUE(from_yaml.taken().count(kv.first));
    EXPECT_EQ(from_yaml.taken().at(kv.first), kv.second) << file << ": ~" << kv.first << " differs from the default";
  }
  EXPECT_GT(defaults.taken().size(), 5u);
}

TEST(NodeYaml, TrackerYamlHoldsExactlyTheNodesDefaults)
{
  expectYamlHoldsTheDefaults("tracker.yaml",
                             [](map_tracking::ParamReader& p) { map_tracking::loadTrackerNodeConfig(p); });
}

TEST(NodeYaml, MapTransformerYamlHoldsExactlyTheNodesDefaults)
{
  expectYamlHoldsTheDefaults("map_transformer.yaml",
                             [](map_tracking::ParamReader& p) { map_tracking::loadMapTransformerConfig(p); });
}

TEST(NodeYaml, ADefaultThatDiffersFromTheYamlIsFound)
{
  // Negative control: the same comparison on a value the yaml does not hold.
  XmlRpc::XmlRpcValue changed = readFlatYaml(std::string(MAP_TRACKING_SOURCE_DIR) + "/config/tracker.yaml");
  changed["max_age"] = 4.0;
  map_tracking::ParamReader from_yaml(changed);
  map_tracking::ParamReader defaults{ XmlRpc::XmlRpcValue() };
  map_tracking::loadTrackerNodeConfig(from_yaml);
  map_tracking::loadTrackerNodeConfig(defaults);
  EXPECT_NE(from_yaml.taken().at("max_age"), defaults.taken().at("max_age"));
  // ... and a key nobody reads.
  changed["max_agee"] = 4.0;
  map_tracking::ParamReader typo(changed);
  map_tracking::loadTrackerNodeConfig(typo);
  ASSERT_EQ(typo.unknownKeys().size(), 1u);
  EXPECT_EQ(typo.unknownKeys().front(), "max_agee");
}

TEST(NodeYaml, ABadValueFromAMapIsRefusedLikeOneFromTheServer)
{
  XmlRpc::XmlRpcValue values;
  values["queue_size"] = 0;
  map_tracking::ParamReader p(values);
  EXPECT_THROW(map_tracking::loadMapTransformerConfig(p), map_tracking::ParamError);
}

}  // namespace
