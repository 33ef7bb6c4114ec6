#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "record/schema_catalogue.hpp"

namespace openmaster::record {
namespace {

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

const std::string kDelim(80, '=');

TEST(SchemaCatalogue, PoseStampedCarriesEachDependencyOnce) {
  const auto cat = SchemaCatalogue::standard();
  const std::string s = cat.ros2msg_schema("geometry_msgs/PoseStamped");
  EXPECT_TRUE(s.starts_with("std_msgs/Header header\nPose pose\n"));
  for (const char* dep : {"std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
                          "geometry_msgs/Point", "geometry_msgs/Quaternion"}) {
    EXPECT_EQ(count(s, "\nMSG: " + std::string(dep) + "\n"), 1U) << dep;
  }
  EXPECT_EQ(count(s, kDelim + "\nMSG: "), 5U);
  // Every delimiter line is exactly 80 '=' on its own line.
  EXPECT_EQ(count(s, "\n" + kDelim + "\n"), 5U);
  EXPECT_NE(
      s.find("MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1"),
      std::string::npos);
}

TEST(SchemaCatalogue, StandardTypesResolveCompletely) {
  const auto cat = SchemaCatalogue::standard();
  for (const auto& name : cat.names()) {
    EXPECT_NO_THROW((void)cat.ros2msg_schema(name)) << name;
  }
  const std::string js = cat.ros2msg_schema("sensor_msgs/msg/JointState");
  EXPECT_EQ(count(js, "MSG: "), 2U);  // Header, Time
  EXPECT_NE(js.find("float64[] effort"), std::string::npos);
  EXPECT_EQ(cat.ros2msg_schema("builtin_interfaces/Time"), "int32 sec\nuint32 nanosec\n");
}

TEST(SchemaCatalogue, NamesAreNormalisedAndBadNamesRejected) {
  EXPECT_EQ(SchemaCatalogue::normalise("std_msgs/Header"), "std_msgs/msg/Header");
  EXPECT_EQ(SchemaCatalogue::normalise("std_msgs/msg/Header"), "std_msgs/msg/Header");
  EXPECT_THROW((void)SchemaCatalogue::normalise("Header"), std::invalid_argument);
  EXPECT_THROW((void)SchemaCatalogue::normalise("a/b/c"), std::invalid_argument);
  EXPECT_THROW((void)SchemaCatalogue::normalise("a//c"), std::invalid_argument);
}

TEST(SchemaCatalogue, FieldTypesSkipPrimitivesConstantsAndComments) {
  const std::string text =
      "# a comment naming geometry_msgs/Pose\n"
      "uint8 MODE_A=1\n"
      "string<=8 LABEL = \"x\"\n"
      "std_msgs/Header header  # trailing comment\n"
      "Vector3[] forces\n"
      "geometry_msgs/msg/Point[4] corners\n"
      "string<=16 label\n"
      "float64[<=3] values\n"
      "Header legacy\n";
  const auto types = msg_field_types(text, "geometry_msgs");
  const std::vector<std::string> expected = {"std_msgs/msg/Header", "geometry_msgs/msg/Vector3",
                                             "geometry_msgs/msg/Point", "std_msgs/msg/Header"};
  EXPECT_EQ(types, expected);
}

TEST(SchemaCatalogue, ProjectTypesLoadFromAFolderAndMissingDependenciesAreNamed) {
  const auto dir = std::filesystem::temp_directory_path() / "openmaster_schema_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "HandState.msg") << "std_msgs/Header header\nWrist wrist\nfloat64 grasp\n";
  std::ofstream(dir / "Wrist.msg") << "float64[2] angle_rad\nfloat64[2] current_a\n";
  std::ofstream(dir / "README.txt") << "not a message";
  auto cat = SchemaCatalogue::standard();
  EXPECT_EQ(cat.load_directory("openmaster_msgs", dir), 2U);
  const std::string s = cat.ros2msg_schema("openmaster_msgs/HandState");
  EXPECT_EQ(count(s, "MSG: openmaster_msgs/Wrist\n"), 1U);
  EXPECT_EQ(count(s, "MSG: builtin_interfaces/Time\n"), 1U);

  cat.add("openmaster_msgs/Broken", "Missing thing\n");
  try {
    (void)cat.ros2msg_schema("openmaster_msgs/Broken");
    FAIL() << "expected a throw";
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("openmaster_msgs/msg/Missing"), std::string::npos);
  }
  EXPECT_THROW(cat.load_directory("x", dir / "nope"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace openmaster::record
