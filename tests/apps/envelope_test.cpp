// The safety envelope at the commands' door: a config file with a value outside its bound makes
// `sim`, `follower`, `check` and `calibrate` exit 2 naming the key, the value and the bound
// before anything starts; the same file with the key under `unsafe_overrides:` runs, logs the
// override and records it in summary.json and in the MCAP session metadata; the shipped config
// files pass through the commands' load paths.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>

#include "record/mcap_reader.hpp"
#include "support/test_tools.hpp"

namespace {

namespace fs = std::filesystem;
using openmaster::test_tools::shell;
using openmaster::test_tools::ShellResult;

const std::string kExe = OPENMASTER_EXE;
const std::string kSrc = OPENMASTER_SOURCE_DIR;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("openmaster_envelope_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p;
}

const char* const kStale = "follower:\n  adapter:\n    stale_timeout_s: 10\n";

TEST(EnvelopeCommand, SimRefusesAnOutOfBoundValueNamingKeyValueAndBound) {
  const fs::path d = fresh_dir("sim_refused");
  const fs::path cfg = write(d / "bad.yaml", kStale);
  const ShellResult r = shell(kExe + " sim --scenario bench --duration 2 --config '" +
                              cfg.string() + "' --out '" + (d / "run").string() + "'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'follower.adapter.stale_timeout_s' = 10 is outside its safety bound "
                          "0.005 … 0.02 s"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("no gap longer than 20 ms"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "run" / "session.mcap"));  // refused before anything started
}

TEST(EnvelopeCommand, SimRunsWithTheOverrideAndRecordsIt) {
  const fs::path d = fresh_dir("sim_override");
  const fs::path cfg =
      write(d / "bench.yaml",
            std::string(kStale) + "unsafe_overrides: [follower.adapter.stale_timeout_s]\n");
  const fs::path out = d / "run";
  const ShellResult r = shell(kExe + " sim --scenario bench --duration 2 --config '" +
                              cfg.string() + "' --out '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("UNSAFE OVERRIDE follower.adapter.stale_timeout_s = 10 (outside its "
                          "safety bound 0.005 … 0.02 s"),
            std::string::npos)
      << r.output;
  std::ifstream in(out / "summary.json");
  const nlohmann::json s = nlohmann::json::parse(in);
  ASSERT_EQ(s["unsafe_overrides"].size(), 1U) << s["unsafe_overrides"].dump();
  EXPECT_EQ(s["unsafe_overrides"][0]["key"], "follower.adapter.stale_timeout_s");
  EXPECT_EQ(s["unsafe_overrides"][0]["value"], 10.0);
  EXPECT_EQ(s["unsafe_overrides"][0]["max"], 0.02);
  openmaster::record::McapReader mcap;
  ASSERT_TRUE(mcap.open(out / "session.mcap").ok());
  ASSERT_FALSE(mcap.metadata().empty());
  const auto& md = mcap.metadata()[0].metadata;
  ASSERT_TRUE(md.contains("unsafe_overrides"));
  EXPECT_NE(md.at("unsafe_overrides").find("follower.adapter.stale_timeout_s=10 (bound 0.005"),
            std::string::npos)
      << md.at("unsafe_overrides");
}

TEST(EnvelopeCommand, SimWithoutOverridesRecordsNone) {
  const fs::path d = fresh_dir("sim_none");
  const fs::path out = d / "run";
  const ShellResult r =
      shell(kExe + " sim --scenario bench --duration 1 --out '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("UNSAFE OVERRIDE"), std::string::npos) << r.output;
  std::ifstream in(out / "summary.json");
  const nlohmann::json s = nlohmann::json::parse(in);
  ASSERT_TRUE(s.contains("unsafe_overrides"));
  EXPECT_TRUE(s["unsafe_overrides"].empty());
  openmaster::record::McapReader mcap;
  ASSERT_TRUE(mcap.open(out / "session.mcap").ok());
  ASSERT_FALSE(mcap.metadata().empty());
  EXPECT_EQ(mcap.metadata()[0].metadata.at("unsafe_overrides"), "none");
}

TEST(EnvelopeCommand, DumpedConfigKeepsItsOverridesAndLoadsAgain) {
  const fs::path d = fresh_dir("dump");
  const fs::path cfg = write(d / "jump.yaml",
                             "follower: {adapter: {max_jump_m: 2}}\n"
                             "unsafe_overrides: [follower.adapter.max_jump_m]\n");
  // stdout alone into the file (the override's log line goes to stderr).
  const ShellResult r =
      shell("( " + kExe + " sim --dump-config --config '" + cfg.string() + "' > '" +
            (d / "dumped.yaml").string() + "' 2> '" + (d / "stderr.txt").string() + "' )");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const ShellResult again =
      shell(kExe + " sim --dump-config --config '" + (d / "dumped.yaml").string() + "'");
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("unsafe_overrides: [\"follower.adapter.max_jump_m\"]"),
            std::string::npos)
      << again.output;
}

TEST(EnvelopeCommand, FollowerCheckAndCalibrateRefuseToo) {
  const fs::path d = fresh_dir("others");
  const fs::path fol = write(d / "follower.yaml", kStale);
  ShellResult r = shell(kExe + " follower --dump-config --config '" + fol.string() + "'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'follower.adapter.stale_timeout_s' = 10"), std::string::npos)
      << r.output;
  write(d / "follower_ok.yaml",
        std::string(kStale) + "unsafe_overrides: [follower.adapter.stale_timeout_s]\n");
  r = shell(kExe + " follower --dump-config --config '" + (d / "follower_ok.yaml").string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("UNSAFE OVERRIDE follower.adapter.stale_timeout_s"), std::string::npos);

  // The endpoint blocks: a ros2_joint feedback window of 10 s and a crtk frozen-arm bound of 1 m
  // are refused; named under unsafe_overrides they load and are reported.
  for (const auto& [block, key, value] :
       {std::tuple<std::string, std::string, std::string>{"ros2_joint", "feedback_timeout_s", "10"},
        {"crtk", "frozen_command_m", "1"}}) {
    const std::string body = block + ":\n  " + key + ": " + value + "\n";
    const fs::path bad = write(d / ("endpoint_" + block + ".yaml"), body);
    r = shell(kExe + " follower --dump-config --config '" + bad.string() + "'");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("'" + block + "." + key + "' = " + value + " is outside its safety"),
              std::string::npos)
        << r.output;
    const fs::path ok = write(d / ("endpoint_" + block + "_ok.yaml"),
                              body + "unsafe_overrides: [" + block + "." + key + "]\n");
    r = shell(kExe + " follower --dump-config --config '" + ok.string() + "'");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("UNSAFE OVERRIDE " + block + "." + key), std::string::npos) << r.output;
  }

  // A device file whose wrist clamp is 30 A (config/devices_hardware.yaml otherwise).
  std::ifstream in(kSrc + "/config/devices_hardware.yaml");
  std::string dev((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = "motor_id: 2, reply_id_base: 320, sign: 1.0, current_limit_a: 1.5";
  ASSERT_NE(dev.find(from), std::string::npos);
  dev.replace(dev.find(from), from.size(),
              "motor_id: 2, reply_id_base: 320, sign: 1.0, current_limit_a: 30");
  write(d / "devices.yaml", dev);
  r = shell(kExe + " check --config '" + (d / "devices.yaml").string() + "'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'hands[0].wrist[0].current_limit_a' = 30 is outside its safety bound "
                          "0.01 … 1.5 A"),
            std::string::npos)
      << r.output;

  // A leader file with an 80 N·m J1 clamp: calibrate refuses before the rig is built.
  std::ifstream lin(kSrc + "/config/leader_right.yaml");
  std::string lead((std::istreambuf_iterator<char>(lin)), std::istreambuf_iterator<char>());
  const std::string tl = "torque_limit_nm: [8.0, 8.0, 8.0, 6.5, 6.5, 6.5]";
  ASSERT_NE(lead.find(tl), std::string::npos);
  lead.replace(lead.find(tl), tl.size(), "torque_limit_nm: [80, 8.0, 8.0, 6.5, 6.5, 6.5]");
  write(d / "leader.yaml", lead);
  r = shell(kExe + " calibrate wrist-current --devices sim --quiet --config '" +
            (d / "leader.yaml").string() + "' --out '" + (d / "out.yaml").string() + "'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("'arm.torque_limit_nm[0]' = 80 is outside its safety bound 0 … 8 N·m"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(d / "out.yaml"));
}

TEST(EnvelopeCommand, ShippedConfigsPassTheCommandsLoadPaths) {
  // follower: the DDS file is a --config of its own; sim and console: the built-in defaults and
  // (console) config/devices_emulated.yaml.
  for (const std::string& cmd :
       {kExe + " follower --dump-config --config '" + kSrc + "/config/dds.yaml'",
        kExe + " sim --dump-config", kExe + " console --dump-config"}) {
    const ShellResult r = shell(cmd);
    EXPECT_EQ(r.exit_code, 0) << cmd << "\n" << r.output;
    EXPECT_EQ(r.output.find("UNSAFE"), std::string::npos) << cmd;
  }
  // check: the hardware file passes the envelope (then fails to open the absent CAN buses, 1).
  const ShellResult r =
      shell(kExe + " check --measure-s 0.05 --config '" + kSrc + "/config/devices_hardware.yaml'");
  EXPECT_NE(r.exit_code, 2) << r.output;
  EXPECT_EQ(r.output.find("safety envelope"), std::string::npos) << r.output;
}

}  // namespace
