// The safety envelope (session/safety_envelope.hpp, core/envelope.hpp): every bounded key of
// every config a command loads, through that command's loader — an out-of-bound value in the YAML
// file is refused naming the key, the value, the bound and why; the same file with the key under
// `unsafe_overrides:` loads and reports the override. The shipped config files and the defaults
// pass; the docs list every bound.

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "core/envelope.hpp"
#include "devices/devices_config.hpp"
#include "follower/endpoint.hpp"
#include "follower/follower_config.hpp"
#include "leader/config.hpp"
#include "session/console_session.hpp"
#include "session/hardware_console.hpp"
#include "session/safety_envelope.hpp"
#include "session/sim_session.hpp"

namespace {

namespace fs = std::filesystem;
using namespace openmaster;

const std::string kSrc = OPENMASTER_SOURCE_DIR;

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// The endpoint blocks of the follower's file (apps/openmaster/cmd_follower.cpp loads them with
// the rest of the file and checks the envelope on the whole).
struct EndpointBlocks {
  follower::Ros2JointConfig ros2_joint;
  follower::CrtkConfig crtk;
  template <class V>
  void visit(V& v) {
    v("ros2_joint", ros2_joint);
    v("crtk", crtk);
  }
};

// One way a command loads its config: the base YAML (its effective defaults) and the loader.
struct Loader {
  std::string name;
  std::function<std::string()> base_yaml;
  // Loads the file as the command does and checks the envelope; returns the overrides used.
  std::function<std::vector<core::UnsafeOverride>(const std::string& path)> load;
  std::function<std::vector<core::EnvelopeValue>()> values;  // of the base config
};

template <typename T>
Loader file_loader(std::string name, std::function<T()> base) {
  Loader l;
  l.name = std::move(name);
  l.base_yaml = [base] { return core::to_yaml(base()); };
  l.load = [base](const std::string& path) {
    T c = base();
    std::vector<std::string> named;
    core::apply_file(c, path, &named);
    return core::enforce_envelope(c, session::safety_envelope(), named, path);
  };
  l.values = [base] { return core::envelope_values(base(), session::safety_envelope()); };
  return l;
}

const std::vector<Loader>& loaders() {
  static const std::vector<Loader> all = [] {
    std::vector<Loader> v;
    // `openmaster sim --config`
    v.push_back(
        file_loader<session::SimSessionConfig>("sim", [] { return session::SimSessionConfig{}; }));
    // `openmaster console --config` (after the emulated device file)
    v.push_back(file_loader<session::ConsoleSessionConfig>("console", [] {
      session::ConsoleSessionConfig c;
      core::apply_file(c.devices, kSrc + "/config/devices_emulated.yaml");
      return c;
    }));
    // `openmaster check --config` and the hardware console's device file
    v.push_back(file_loader<devices::DevicesConfig>("devices", [] {
      return core::load_file<devices::DevicesConfig>(kSrc + "/config/devices_hardware.yaml");
    }));
    v.push_back(file_loader<session::HardwareConsoleConfig>(
        "hardware_console", [] { return session::HardwareConsoleConfig{}; }));
    // `openmaster follower --config`: its endpoint blocks (ros2_joint:, crtk:), as the
    // follower's file carries them
    v.push_back(file_loader<EndpointBlocks>("follower_endpoints", [] { return EndpointBlocks{}; }));
    // `openmaster calibrate --config` (leader::load_leader_config: side, validate)
    for (const leader::Side side : {leader::Side::kRight, leader::Side::kLeft}) {
      Loader l;
      l.name = std::string("leader_") + leader::side_name(side);
      l.base_yaml = [side] { return core::to_yaml(leader::default_leader_config(side)); };
      l.load = [](const std::string& path) {
        std::vector<std::string> named;
        const leader::LeaderConfig c = leader::load_leader_config(path, &named);
        return core::enforce_envelope(c, session::safety_envelope(), named, path);
      };
      l.values = [side] {
        return core::envelope_values(leader::default_leader_config(side),
                                     session::safety_envelope());
      };
      v.push_back(l);
    }
    return v;
  }();
  return all;
}

// Sets the value at a path ("right.arm.torque_limit_nm[0]", "hands[1].wrist[0].watchdog_ms").
void set_at(YAML::Node root, const std::string& path, const std::string& value) {
  YAML::Node cur = root;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '.') {
      ++i;
    } else if (path[i] == '[') {
      const std::size_t end = path.find(']', i);
      const auto idx = static_cast<std::size_t>(std::stoul(path.substr(i + 1, end - i - 1)));
      YAML::Node next = cur[idx];
      cur.reset(next);
      i = end + 1;
    } else {
      const std::size_t end = path.find_first_of(".[", i);
      const std::string key = path.substr(i, end == std::string::npos ? end : end - i);
      YAML::Node next = cur[key];
      ASSERT_TRUE(next.IsDefined()) << path << ": no key " << key;
      cur.reset(next);
      i = end == std::string::npos ? path.size() : end;
    }
  }
  cur = value;
}

struct Case {
  std::size_t loader = 0;
  core::EnvelopeValue v;
};

std::vector<Case> all_cases() {
  std::vector<Case> out;
  for (std::size_t l = 0; l < loaders().size(); ++l) {
    for (const core::EnvelopeValue& v : loaders()[l].values()) out.push_back({l, v});
  }
  return out;
}

std::string case_name(const ::testing::TestParamInfo<Case>& info) {
  std::string n = loaders()[info.param.loader].name + "_" + info.param.v.element;
  for (char& c : n) {
    if (std::isalnum(static_cast<unsigned char>(c)) == 0) c = '_';
  }
  return n + "_" + std::to_string(info.index);
}

class EnvelopeKey : public ::testing::TestWithParam<Case> {
 protected:
  // The base file with the key set to `value`, and (optionally) `unsafe_overrides: [name]`.
  static fs::path write(const std::string& value, const std::string& override_name) {
    const Case& c = GetParam();
    YAML::Node root = YAML::Load(loaders()[c.loader].base_yaml());
    set_at(root, c.v.element, value);
    if (!override_name.empty()) root["unsafe_overrides"].push_back(override_name);
    YAML::Emitter out;
    out << root;
    const fs::path p =
        fs::temp_directory_path() / ("openmaster_envelope_" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(p) << out.c_str() << "\n";
    return p;
  }
  static bool is_bool(const core::Bound& b) { return b.unit == "bool"; }
  // Outside the bound, and an integer where the bound's limits are integers (ms, samples).
  static double bad_value(const core::Bound& b) { return is_bool(b) ? 0.0 : 2.0 * b.max; }
  static std::string text(const core::Bound& b) {
    return is_bool(b) ? "false" : number(bad_value(b));
  }
};

TEST_P(EnvelopeKey, OutOfBoundIsRefusedNamingKeyValueBoundAndWhy) {
  const Case& c = GetParam();
  const core::Bound& b = *c.v.bound;
  ASSERT_TRUE(c.v.inside()) << "default " << c.v.element << " = " << c.v.value;
  const fs::path p = write(text(b), "");
  try {
    (void)loaders()[c.loader].load(p.string());
    ADD_FAILURE() << c.v.element << " = " << text(b) << " was accepted";
  } catch (const core::EnvelopeError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'" + c.v.element + "' = " + text(b) + " is outside its safety bound"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find(core::describe_bound(b)), std::string::npos) << m;
    EXPECT_NE(m.find(b.reason), std::string::npos) << m;
    EXPECT_NE(m.find("unsafe_overrides"), std::string::npos) << m;
  }
  fs::remove(p);
}

TEST_P(EnvelopeKey, AcceptedOnlyWhenNamedInUnsafeOverridesAndReported) {
  const Case& c = GetParam();
  const core::Bound& b = *c.v.bound;
  for (const std::string& name : {c.v.field, c.v.element}) {
    const fs::path p = write(text(b), name);
    std::vector<core::UnsafeOverride> used;
    ASSERT_NO_THROW(used = loaders()[c.loader].load(p.string())) << name;
    ASSERT_EQ(used.size(), 1U) << name;
    EXPECT_EQ(used[0].key, c.v.element);
    EXPECT_EQ(used[0].value, bad_value(b));
    EXPECT_EQ(used[0].bound.key, b.key);
    const nlohmann::json j = session::overrides_json(used);
    EXPECT_EQ(j[0]["key"], c.v.element);
    EXPECT_NE(session::overrides_metadata(used).find(c.v.element + "="), std::string::npos);
    fs::remove(p);
  }
}

INSTANTIATE_TEST_SUITE_P(EveryBoundedKey, EnvelopeKey, ::testing::ValuesIn(all_cases()), case_name);

TEST(SafetyEnvelope, EveryCommandConfigHasItsBoundedKeys) {
  // Guards the walk: a config whose bounded structs went missing would pass vacuously.
  std::map<std::string, std::size_t> expected{
      {"sim", 2 * 23 + 8},          {"console", 2 * 23 + 2 * 18},
      {"devices", 2 * 18},          {"hardware_console", 2 * 23 + 18 + 4},
      {"leader_right", 23},         {"leader_left", 23},
      {"follower_endpoints", 3 + 2}};
  for (const Loader& l : loaders()) EXPECT_EQ(l.values().size(), expected.at(l.name)) << l.name;
  EXPECT_EQ(all_cases().size(), 54U + 82U + 36U + 68U + 46U + 5U);
}

TEST(SafetyEnvelope, ShippedConfigFilesAndDefaultsPass) {
  for (const char* f : {"leader_right.yaml", "leader_left.yaml"}) {
    std::vector<std::string> named;
    const leader::LeaderConfig c = leader::load_leader_config(kSrc + "/config/" + f, &named);
    EXPECT_TRUE(named.empty());
    EXPECT_NO_THROW(core::enforce_envelope(c, session::safety_envelope(), named, f)) << f;
  }
  for (const char* f : {"devices_hardware.yaml", "devices_emulated.yaml"}) {
    const auto c = core::load_file<devices::DevicesConfig>(kSrc + "/config/" + f);
    EXPECT_NO_THROW(core::enforce_envelope(c, session::safety_envelope(), {}, f)) << f;
  }
  const auto fc = core::load_file<follower::FollowerConfig>(kSrc + "/config/follower.yaml");
  EXPECT_NO_THROW(core::enforce_envelope(fc, session::safety_envelope(), {}, "follower.yaml"));
  EXPECT_NO_THROW(
      core::enforce_envelope(session::HardwareConsoleConfig{}, session::safety_envelope(), {}, ""));
  for (const Loader& l : loaders()) {
    for (const core::EnvelopeValue& v : l.values()) {
      EXPECT_TRUE(v.inside()) << l.name << ": default " << v.element << " = " << v.value;
    }
  }
}

TEST(SafetyEnvelope, OverrideOfAnUnboundedOrUnknownKeyIsRefused) {
  session::SimSessionConfig c;
  for (const std::string key : {"follower.adapter.stale_timeout", "follower.rcm.tau_s", "x"}) {
    try {
      (void)core::enforce_envelope(c, session::safety_envelope(), {key}, "f.yaml");
      ADD_FAILURE() << key;
    } catch (const core::EnvelopeError& e) {
      EXPECT_NE(std::string(e.what()).find("unsafe_overrides names '" + key + "'"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(SafetyEnvelope, UnsafeOverridesMustBeAListOfKeyPaths) {
  session::SimSessionConfig c;
  std::vector<std::string> named;
  EXPECT_THROW(core::apply_yaml(c, "unsafe_overrides: follower.adapter.max_jump_m\n", "f", &named),
               core::ConfigError);
  EXPECT_THROW(core::apply_yaml(c, "unsafe_overrides: [[a]]\n", "f", &named), core::ConfigError);
  // Without the list argument (a config that does not take overrides) it is an unknown key.
  EXPECT_THROW(core::apply_yaml(c, "unsafe_overrides: [a]\n", "f"), core::ConfigError);
  ASSERT_NO_THROW(core::apply_yaml(
      c, "follower: {adapter: {max_jump_m: 2}}\nunsafe_overrides: [follower.adapter.max_jump_m]\n",
      "f", &named));
  ASSERT_EQ(named, std::vector<std::string>{"follower.adapter.max_jump_m"});
  const auto used = core::enforce_envelope(c, session::safety_envelope(), named, "f");
  ASSERT_EQ(used.size(), 1U);
  EXPECT_EQ(used[0].value, 2.0);
  EXPECT_EQ(session::overrides_yaml(named),
            "unsafe_overrides: [\"follower.adapter.max_jump_m\"]\n");
}

TEST(SafetyEnvelope, SeveralViolationsAreAllNamed) {
  session::SimSessionConfig c;
  c.follower.adapter.stale_timeout_s = 10.0;
  c.right.arm.torque_limit_nm[0] = 80.0;
  c.right.wrist.current_limit_a = 30.0;
  try {
    (void)core::enforce_envelope(c, session::safety_envelope(), {"right.wrist.current_limit_a"},
                                 "f.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const core::EnvelopeError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'follower.adapter.stale_timeout_s' = 10"), std::string::npos) << m;
    EXPECT_NE(m.find("'right.arm.torque_limit_nm[0]' = 80"), std::string::npos) << m;
    EXPECT_EQ(m.find("current_limit_a"), std::string::npos) << m;  // overridden
  }
}

TEST(SafetyEnvelope, DocsListEveryBound) {
  std::ifstream in(kSrc + "/docs/safety.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const auto section = doc.find("## Safety envelope");
  ASSERT_NE(section, std::string::npos);
  for (const auto& e : session::safety_envelope().entries()) {
    for (const core::Bound& b : e.bounds) {
      const std::string row =
          "| `" + e.type_name + "` | `" + b.key + "` | " + core::describe_bound(b) + " | ";
      EXPECT_NE(doc.find(row, section), std::string::npos)
          << "docs/safety.md lacks the row:\n"
          << row << b.reason << " | " << b.source << " |";
    }
  }
}

}  // namespace
