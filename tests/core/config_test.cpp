#include <gtest/gtest.h>

#include <array>
#include <string>
#include <vector>

#include "core/config.hpp"

namespace openmaster::core {
namespace {

enum class Mode { kMotionGated, kCurrentOn };

struct Inner {
  double kt_nm_per_a = 0.0613;
  std::array<double, 2> sign{1.0, -1.0};
  template <class V>
  void visit(V& v) {
    v("kt_nm_per_a", kt_nm_per_a);
    v("sign", sign);
  }
};

struct Posture {
  double roll_rad = 0.0;
  double i_g_a = 0.0;
  template <class V>
  void visit(V& v) {
    v("roll_rad", roll_rad);
    v("i_g_a", i_g_a);
  }
};

struct Outer {
  int rate_hz = 200;
  bool enabled = true;
  std::string name = "right";
  Mode mode = Mode::kMotionGated;
  Inner wrist;
  std::vector<Posture> table;
  template <class V>
  void visit(V& v) {
    v("rate_hz", rate_hz);
    v("enabled", enabled);
    v("name", name);
    v.choice("mode", mode,
             {{"motion_gated", Mode::kMotionGated}, {"current_on", Mode::kCurrentOn}});
    v("wrist", wrist);
    v("table", table);
  }
};

std::string error_of(const std::string& yaml) {
  Outer c;
  try {
    apply_yaml(c, yaml, "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DefaultsAndOverrides) {
  Outer c;
  apply_yaml(c, "rate_hz: 100\nwrist:\n  sign: [-1, 1]\nmode: current_on\n", "test.yaml");
  EXPECT_EQ(c.rate_hz, 100);
  EXPECT_TRUE(c.enabled);                         // default kept
  EXPECT_DOUBLE_EQ(c.wrist.kt_nm_per_a, 0.0613);  // default kept in a nested map
  EXPECT_EQ(c.wrist.sign[0], -1.0);
  EXPECT_EQ(c.mode, Mode::kCurrentOn);
  apply_yaml(c, "table:\n  - {roll_rad: 0.1, i_g_a: 0.02}\n  - {roll_rad: 0.2}\n", "t2.yaml");
  ASSERT_EQ(c.table.size(), 2U);
  EXPECT_DOUBLE_EQ(c.table[1].roll_rad, 0.2);
  EXPECT_DOUBLE_EQ(c.table[1].i_g_a, 0.0);
  Outer empty;
  apply_yaml(empty, "", "empty.yaml");  // an empty file keeps every default
  EXPECT_EQ(empty.rate_hz, 200);
}

TEST(Config, UnknownKeyNamesFileLineAndPath) {
  const std::string e = error_of("rate_hz: 100\nwrist:\n  kt: 0.05\n");
  EXPECT_NE(e.find("test.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'wrist.kt'"), std::string::npos) << e;
  EXPECT_NE(e.find("kt_nm_per_a"), std::string::npos) << e;  // lists the known keys
}

TEST(Config, WrongTypesNameKeyPathAndExpectation) {
  {
    const std::string e = error_of("rate_hz: fast\n");
    EXPECT_NE(e.find("key 'rate_hz': expected an integer"), std::string::npos) << e;
    EXPECT_NE(e.find("got 'fast'"), std::string::npos) << e;
    EXPECT_NE(e.find("test.yaml:1:"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("wrist:\n  sign: [1, 2, 3]\n");
    EXPECT_NE(e.find("key 'wrist.sign': expected a sequence of 2 values"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("wrist:\n  sign: [1, x]\n");
    EXPECT_NE(e.find("key 'wrist.sign[1]': expected a number"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("wrist: 3\n");
    EXPECT_NE(e.find("key 'wrist': expected a map"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("enabled: maybe\n");
    EXPECT_NE(e.find("key 'enabled': expected true or false"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("mode: sometimes\n");
    EXPECT_NE(e.find("one of {motion_gated, current_on}"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("table:\n  - {roll_rad: 0.1, bogus: 1}\n");
    EXPECT_NE(e.find("unknown key 'table[0].bogus'"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("rate_hz: [1\n");
    EXPECT_NE(e.find("YAML syntax error"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("rate_hz: 99999999999999\n");
    EXPECT_NE(e.find("expected an integer in range"), std::string::npos) << e;
  }
}

struct Ints {
  int offset = 0;
  uint8_t level = 0;
  int64_t big = 0;
  template <class V>
  void visit(V& v) {
    v("offset", offset);
    v("level", level);
    v("big", big);
  }
};

TEST(Config, IntegerRangesBySignedness) {
  Ints c;
  apply_yaml(c, "offset: -1\nlevel: 255\nbig: -9000000000\n", "ints.yaml");
  EXPECT_EQ(c.offset, -1);
  EXPECT_EQ(c.level, 255);
  EXPECT_EQ(c.big, -9000000000LL);
  for (const char* bad : {"level: 256\n", "level: -1\n", "offset: 3000000000\n"}) {
    Ints d;
    EXPECT_THROW(apply_yaml(d, bad, "ints.yaml"), ConfigError) << bad;
  }
}

TEST(Config, MissingFileIsNamed) {
  try {
    (void)load_file<Outer>("/nonexistent/openmaster.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/openmaster.yaml"), std::string::npos);
  }
}

TEST(Config, WriteThenReadRoundTrips) {
  Outer c;
  c.rate_hz = 333;
  c.mode = Mode::kCurrentOn;
  c.wrist.kt_nm_per_a = 0.061234567890123;
  c.table = {{0.1, 0.02}, {-0.3, 0.05}};
  const std::string text = to_yaml(c);
  Outer back;
  apply_yaml(back, text, "roundtrip.yaml");
  EXPECT_EQ(back.rate_hz, 333);
  EXPECT_EQ(back.mode, Mode::kCurrentOn);
  EXPECT_DOUBLE_EQ(back.wrist.kt_nm_per_a, 0.061234567890123);
  ASSERT_EQ(back.table.size(), 2U);
  EXPECT_DOUBLE_EQ(back.table[1].roll_rad, -0.3);
}

}  // namespace
}  // namespace openmaster::core
