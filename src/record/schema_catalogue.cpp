#include "record/schema_catalogue.hpp"

#include <algorithm>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <stdexcept>

namespace openmaster::record {
namespace {

// Definition texts: fields of the standard ROS 2 interfaces (reference/ecosystem.md §3.4).
constexpr std::pair<std::string_view, std::string_view> kStandard[] = {
    {"builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"},
    {"builtin_interfaces/msg/Duration", "int32 sec\nuint32 nanosec\n"},
    {"std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
    {"geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
    {"geometry_msgs/msg/Pose", "Point position\nQuaternion orientation\n"},
    {"geometry_msgs/msg/PoseStamped", "std_msgs/Header header\nPose pose\n"},
    {"geometry_msgs/msg/Twist", "Vector3 linear\nVector3 angular\n"},
    {"geometry_msgs/msg/TwistStamped", "std_msgs/Header header\nTwist twist\n"},
    {"geometry_msgs/msg/Wrench", "Vector3 force\nVector3 torque\n"},
    {"geometry_msgs/msg/WrenchStamped", "std_msgs/Header header\nWrench wrench\n"},
    {"sensor_msgs/msg/JointState",
     "std_msgs/Header header\n\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
     "float64[] effort\n"},
    {"sensor_msgs/msg/Joy", "std_msgs/Header header\nfloat32[] axes\nint32[] buttons\n"},
};

const std::set<std::string_view> kPrimitives = {"bool",   "byte",  "char",   "float32", "float64",
                                                "int8",   "uint8", "int16",  "uint16",  "int32",
                                                "uint32", "int64", "uint64", "string",  "wstring"};

std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::string_view package_of(std::string_view normalised) {
  return normalised.substr(0, normalised.find('/'));
}

// "pkg/msg/Type" → "pkg/Type" (the form used after `MSG: `).
std::string short_name(std::string_view normalised) {
  const auto first = normalised.find('/');
  const auto last = normalised.rfind('/');
  return std::string(normalised.substr(0, first)) + std::string(normalised.substr(last));
}

}  // namespace

std::string SchemaCatalogue::normalise(std::string_view name) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const auto slash = name.find('/', start);
    parts.push_back(name.substr(start, slash - start));
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  const bool valid_parts = std::all_of(parts.begin(), parts.end(), [](std::string_view p) {
    return !p.empty() && p.find_first_of(" \t\n=[]<>#") == std::string_view::npos;
  });
  if (valid_parts && parts.size() == 2) {
    return std::string(parts[0]) + "/msg/" + std::string(parts[1]);
  }
  if (valid_parts && parts.size() == 3 && parts[1] == "msg") return std::string(name);
  throw std::invalid_argument("schema catalogue: bad message type name '" + std::string(name) +
                              "' (expected pkg/Type or pkg/msg/Type)");
}

std::vector<std::string> msg_field_types(std::string_view msg_text, std::string_view package) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= msg_text.size()) {
    auto eol = msg_text.find('\n', pos);
    if (eol == std::string_view::npos) eol = msg_text.size();
    std::string_view line = msg_text.substr(pos, eol - pos);
    pos = eol + 1;
    if (const auto hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    line = trim(line);
    if (line.empty()) continue;
    const auto sp = line.find_first_of(" \t");
    if (sp == std::string_view::npos) continue;  // not a field
    std::string_view type = line.substr(0, sp);
    const std::string_view rest = trim(line.substr(sp));
    const auto name_end = rest.find_first_of(" \t=");
    if (name_end != std::string_view::npos && trim(rest.substr(name_end)).starts_with("=")) {
      continue;  // constant: always a primitive
    }
    if (const auto br = type.find('['); br != std::string_view::npos) type = type.substr(0, br);
    if (const auto le = type.find("<="); le != std::string_view::npos) type = type.substr(0, le);
    if (kPrimitives.contains(type)) continue;
    if (type.find('/') != std::string_view::npos) {
      out.push_back(SchemaCatalogue::normalise(type));
    } else if (type == "Header") {
      out.emplace_back("std_msgs/msg/Header");
    } else {
      out.push_back(std::string(package) + "/msg/" + std::string(type));
    }
  }
  return out;
}

SchemaCatalogue SchemaCatalogue::standard() {
  SchemaCatalogue c;
  for (const auto& [name, text] : kStandard) c.add(name, text);
  return c;
}

void SchemaCatalogue::add(std::string_view name, std::string_view msg_text) {
  defs_[normalise(name)] = std::string(msg_text);
}

std::size_t SchemaCatalogue::load_directory(std::string_view package,
                                            const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::directory_iterator it(dir, ec);
  if (ec) {
    throw std::runtime_error("schema catalogue: cannot read folder " + dir.string() + ": " +
                             ec.message());
  }
  std::size_t added = 0;
  for (const auto& entry : it) {
    if (!entry.is_regular_file() || entry.path().extension() != ".msg") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    if (!in) throw std::runtime_error("schema catalogue: cannot open " + entry.path().string());
    std::ostringstream text;
    text << in.rdbuf();
    add(std::string(package) + "/msg/" + entry.path().stem().string(), text.str());
    ++added;
  }
  return added;
}

bool SchemaCatalogue::contains(std::string_view name) const {
  return defs_.find(normalise(name)) != defs_.end();
}

const std::string& SchemaCatalogue::definition(std::string_view name) const {
  const auto it = defs_.find(normalise(name));
  if (it == defs_.end()) {
    throw std::out_of_range("schema catalogue: no definition for '" + std::string(name) + "'");
  }
  return it->second;
}

std::vector<std::string> SchemaCatalogue::dependencies(std::string_view name) const {
  const std::string n = normalise(name);
  return msg_field_types(definition(n), package_of(n));
}

std::string SchemaCatalogue::ros2msg_schema(std::string_view name) const {
  const std::string top = normalise(name);
  std::string out = definition(top);
  std::set<std::string> seen = {top};
  std::function<void(const std::string&)> visit = [&](const std::string& type) {
    for (const auto& dep : dependencies(type)) {
      if (!seen.insert(dep).second) continue;
      if (!contains(dep)) {
        throw std::out_of_range("schema catalogue: " + type + " uses " + dep +
                                ", which is not in the catalogue");
      }
      if (!out.empty() && out.back() != '\n') out += '\n';
      out += std::string(80, '=');
      out += "\nMSG: " + short_name(dep) + "\n";
      out += definition(dep);
      visit(dep);
    }
  };
  visit(top);
  return out;
}

std::vector<std::string> SchemaCatalogue::names() const {
  std::vector<std::string> out;
  out.reserve(defs_.size());
  for (const auto& [k, v] : defs_) out.push_back(k);
  return out;
}

}  // namespace openmaster::record
