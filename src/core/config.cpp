#include "core/config.hpp"

#include <fstream>
#include <sstream>

namespace openmaster::core {

namespace config_detail {
std::string describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a sequence of " + std::to_string(node.size());
    case YAML::NodeType::Map:
      return "a map";
    case YAML::NodeType::Undefined:
      break;
  }
  return "an undefined node";
}
}  // namespace config_detail

ConfigReader::ConfigReader(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

void ConfigReader::fail(const YAML::Node& node, const std::string& path,
                        const std::string& expected) const {
  const auto mark = node.Mark();
  std::string where = file_;
  if (mark.line >= 0) {
    where += ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
  }
  throw ConfigError(where + ": key '" + path + "': expected " + expected + ", got " +
                    config_detail::describe(node));
}

void ConfigReader::check_unknown_keys() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.Scalar();
    if (seen_.count(key) == 0) {
      std::string known;
      for (const auto& k : seen_) known += std::string(known.empty() ? "" : ", ") + k;
      const auto mark = kv.first.Mark();
      throw ConfigError(file_ + ":" + std::to_string(mark.line + 1) + ":" +
                        std::to_string(mark.column + 1) + ": unknown key '" +
                        (path_.empty() ? key : path_ + "." + key) + "' (known keys here: " + known +
                        ")");
    }
  }
}

void take_unsafe_overrides(YAML::Node& root, const std::string& source,
                           std::vector<std::string>& out) {
  const YAML::Node list = root["unsafe_overrides"];
  if (!list.IsDefined()) return;
  const auto mark = list.Mark();
  const std::string where =
      source + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
  if (!list.IsSequence() && !list.IsNull()) {
    throw ConfigError(where + ": key 'unsafe_overrides': expected a sequence of key paths, got " +
                      config_detail::describe(list));
  }
  for (std::size_t i = 0; list.IsSequence() && i < list.size(); ++i) {
    if (!list[i].IsScalar() || list[i].Scalar().empty()) {
      throw ConfigError(where + ": key 'unsafe_overrides[" + std::to_string(i) +
                        "]': expected a key path, got " + config_detail::describe(list[i]));
    }
    out.push_back(list[i].Scalar());
  }
  root.remove("unsafe_overrides");
}

std::string read_config_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace openmaster::core
