#pragma once
// Catalogue of ROS 2 message definitions (.msg texts) and the `ros2msg` schema data built from
// them (reference/ecosystem.md §4.3): the top-level definition, then for each dependency (each
// once, depth-first in order of first use) a line of 80 '=' and a line `MSG: pkg/Type`
// followed by that definition.
//
// Names are `pkg/msg/Type`; `pkg/Type` is accepted everywhere and normalised. Inside a .msg, a
// type without a package refers to the same package (and bare `Header` to std_msgs/Header).
// The standard types listed in standard() come built in; project types (openmaster_msgs) are
// added with add() or load_directory().

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace openmaster::record {

class SchemaCatalogue {
 public:
  // Catalogue holding builtin_interfaces/{Time,Duration}, std_msgs/Header,
  // geometry_msgs/{Point,Quaternion,Pose,PoseStamped,Vector3,Twist,TwistStamped,Wrench,
  // WrenchStamped}, sensor_msgs/{JointState,Joy}.
  [[nodiscard]] static SchemaCatalogue standard();

  // Adds (or replaces) a definition. Throws std::invalid_argument on a malformed name.
  void add(std::string_view name, std::string_view msg_text);
  // Adds every <Type>.msg in `dir` as `package/msg/<Type>`. Throws if the folder is unreadable.
  // Returns how many definitions were added.
  std::size_t load_directory(std::string_view package, const std::filesystem::path& dir);

  [[nodiscard]] bool contains(std::string_view name) const;
  // The .msg text as stored. Throws std::out_of_range naming the type when it is missing.
  [[nodiscard]] const std::string& definition(std::string_view name) const;
  // Direct dependencies of `name`'s definition (normalised names, in order of appearance).
  [[nodiscard]] std::vector<std::string> dependencies(std::string_view name) const;
  // The `ros2msg` schema data. Throws std::out_of_range naming the type and the missing
  // dependency when one is not in the catalogue.
  [[nodiscard]] std::string ros2msg_schema(std::string_view name) const;
  [[nodiscard]] std::vector<std::string> names() const;

  // "pkg/Type" or "pkg/msg/Type" → "pkg/msg/Type"; throws std::invalid_argument otherwise.
  [[nodiscard]] static std::string normalise(std::string_view name);

 private:
  std::map<std::string, std::string, std::less<>> defs_;
};

// Field types referenced by a .msg text that are not primitives, resolved against `package`
// (e.g. "geometry_msgs"); normalised `pkg/msg/Type`, in order, with duplicates.
std::vector<std::string> msg_field_types(std::string_view msg_text, std::string_view package);

}  // namespace openmaster::record
