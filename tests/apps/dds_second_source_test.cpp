// One console per follower arm over real DDS (issue 18 item 6): `openmaster console --transport
// dds` drives `openmaster follower`; a second master-state writer — second_master_source, built
// from msg/idl with idlc and the plain CycloneDDS C API, a bare DDS peer on the same domain and
// topic — publishes valid master states on rt/<ns>/right/master_state, released then engaged.
//   1. Higher and lower sequence numbers: the follower never follows it; the right hand holds
//      with second_source while it is present (no other transition), the left hand is untouched;
//      its samples are counted per writer (summary.json); the bound console keeps its binding and
//      drives again after a release.
//   2. Re-binding: with the console gone, another console's writer is still refused (held,
//      never engaged) until the page's disable → enable (here through --commands); then it binds
//      and engages.
//   3. Allow-list: a console whose identity is not listed never drives; a listed one does.
// Each test on its own DDS domain and topic namespace, every participant on loopback.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "app_test_support.hpp"

namespace {

namespace fs = std::filesystem;
namespace at = openmaster::app_test;

// The follower's event lines after `from`: hand, state, reason, source.
struct Ev {
  std::string hand, state, reason, source;
};
// The value of `key=` in an event line ("" if absent).
std::string field(const std::string& line, const std::string& key) {
  const std::size_t at = line.find(" " + key + "=");
  if (at == std::string::npos) return "";
  const std::size_t from = at + key.size() + 2;
  return line.substr(from, line.find(' ', from) - from);
}
std::vector<Ev> events_of(const std::string& log, std::size_t from) {
  std::vector<Ev> out;
  std::size_t pos = std::min(from, log.size());
  while (pos < log.size()) {
    std::size_t end = log.find('\n', pos);
    if (end == std::string::npos) end = log.size();
    const std::string line = log.substr(pos, end - pos);
    pos = end + 1;
    if (line.rfind("event ", 0) == 0) {
      out.push_back({field(line, "hand"), field(line, "state"), field(line, "reason"),
                     field(line, "source")});
    }
  }
  return out;
}
std::string describe(const std::vector<Ev>& ev) {
  std::string s;
  for (const auto& e : ev) s += e.hand + " " + e.state + " " + e.reason + " src=" + e.source + "\n";
  return s;
}

class DdsSecondSource : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ =
        fs::temp_directory_path() / ("openmaster_dds2src_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A domain and namespace of this test alone.
    domain_ = std::to_string(100 + (getpid() + 53 + 7 * static_cast<int>(name.size())) % 120);
    ns_ = "dds2src_" + std::to_string(getpid()) + "_" + std::to_string(name.size());
    commands_ = dir_ / "commands.jsonl";
    std::ofstream(commands_).flush();
  }
  std::vector<std::string> dds_args(int rt) const {
    return {"--domain", domain_, "--namespace", ns_, "--rt-priority", std::to_string(rt)};
  }
  std::vector<std::string> console_args(const std::string& duration,
                                        const std::string& id = "") const {
    std::vector<std::string> a{
        "console", "--devices", "sim",         "--scenario", "clutch",     "--duration", duration,
        "--seed",  "5",         "--transport", "dds",        "--realtime", "--dds-wait", "60"};
    for (const auto& x : dds_args(10)) a.push_back(x);
    if (!id.empty()) {
      a.push_back("--console-id");
      a.push_back(id);
    }
    return a;
  }
  std::vector<std::string> follower_args(const std::vector<std::string>& extra = {}) const {
    std::vector<std::string> a{"follower",        "--out", (dir_ / "follower").string(),
                               "--duration",      "0",     "--commands",
                               commands_.string()};
    for (const auto& x : dds_args(20)) a.push_back(x);
    for (const auto& x : extra) a.push_back(x);
    return a;
  }
  // The IDL-only second writer on the right hand (blocks until it has sent everything).
  at::Result second_source(const std::string& identity, uint32_t first_seq, double released_s,
                           double engaged_s) const {
    return at::run(std::string(OPENMASTER_SECOND_SOURCE) + " " + domain_ + " " + ns_ + " right " +
                   identity + " " + std::to_string(first_seq) + " " + std::to_string(released_s) +
                   " " + std::to_string(engaged_s) + " 30");
  }
  void command(const std::string& json_line) const {
    std::ofstream(commands_, std::ios::app) << json_line << "\n";
  }
  // Stops the follower and returns its summary.json.
  nlohmann::json stop_follower(at::Proc& follower) const {
    follower.signal(SIGTERM);
    EXPECT_EQ(follower.wait_exit(30.0), 0) << follower.log();
    return at::load(dir_ / "follower" / "summary.json");
  }
  static const nlohmann::json* writer_of(const nlohmann::json& hand, const std::string& console) {
    for (const auto& w : hand["writers"]) {
      if (w["console"] == console) return &w;
    }
    return nullptr;
  }

  fs::path dir_, commands_;
  std::string domain_, ns_;
};

TEST_F(DdsSecondSource, ASecondWriterWithHigherOrLowerSequenceNumbersNeverMovesTheFollower) {
  at::Proc follower(follower_args(), dir_ / "follower.log");
  ASSERT_FALSE(follower.wait_line("follower: 1 kHz", 60.0).empty()) << follower.log();
  at::Proc console(console_args("60", "console-a"), dir_ / "console.log");
  ASSERT_TRUE(follower.wait_for({"hand=right state=engaged", "hand=left state=engaged"}, 90.0))
      << follower.log() << console.log();
  std::string bound_source;
  for (const auto& e : events_of(follower.log(), 0)) {
    if (e.hand == "right" && e.state == "engaged") bound_source = e.source;
  }
  ASSERT_FALSE(bound_source.empty());
  ASSERT_NE(bound_source, "0");
  // The console says which follower it listens to.
  EXPECT_FALSE(console.wait_line("console: right listens to follower", 10.0).empty())
      << console.log();

  // Higher sequence numbers (the case that used to take the arm over), then lower ones.
  int sent = 0;
  for (const uint32_t first_seq : {2'000'000'000U, 0U}) {
    const std::size_t mark = follower.log().size();
    // The machine's own stalls over the phase: bare 1 kHz loops one priority above the follower.
    at::MachineStallWatch machine(21);
    const at::Result s = second_source("bare-peer", first_seq, 1.0, 2.0);
    ASSERT_EQ(s.exit_code, 0) << s.output;
    sent += 600;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the last events printed
    machine.stop();
    double stall_ms = 0.0;
    for (const auto& l : machine.late()) {
      stall_ms = std::max(stall_ms, static_cast<double>(l.late_ns) * 1e-6);
    }
    const std::vector<Ev> ev = events_of(follower.log(), mark);
    int holds = 0;
    bool stale = false;
    for (const auto& e : ev) {
      if (e.hand == "left") {
        EXPECT_NE(e.reason, "second_source") << describe(ev);
        continue;
      }
      EXPECT_EQ(e.source, bound_source) << "the binding did not change\n" << describe(ev);
      // The console's simulated operator keeps working its pedal: a release (and a new
      // engagement) of the bound console's own is its transition, not the second writer's.
      if (e.state == "released" || e.state == "engaged") continue;
      EXPECT_EQ(e.state, "fault") << "seq from " << first_seq << ":\n" << describe(ev);
      // While the second writer published, the right hand's only transition is the hold — or,
      // when the machine itself stalled for longer than the stale window allows (18 ms less a
      // 5 ms sample period and 3 ms of slack: the reference loops, which only sleep to 1 ms
      // deadlines above the follower's priority, were late by >= 10 ms), the bound console's
      // stale hold and the re-engagement it then requires. Proven, not assumed (issue 19).
      if (e.reason == "stale_stream" || (stale && e.reason == "re-engage_required")) {
        stale = true;
        EXPECT_GE(stall_ms, 10.0)
            << "the bound console's stream went stale while the machine did not stall (worst "
               "reference-loop lateness "
            << stall_ms << " ms): the console or the follower did\n"
            << describe(ev);
        continue;
      }
      EXPECT_EQ(e.reason, "second_source") << "seq from " << first_seq << ":\n" << describe(ev);
      ++holds;
    }
    if (stale) {
      std::printf("seq from %u: a machine stall of %.1f ms held the bound console's stream\n",
                  first_seq, stall_ms);
    }
    EXPECT_GE(holds, 1) << "no second_source hold with seq from " << first_seq << "\n"
                        << describe(ev);
    std::printf("second writer with seq from %u: %d hold event(s) on the right hand\n", first_seq,
                holds);
    // The intruder has gone: the console's own release and engage drive the arm again.
    const std::size_t after = follower.log().size();
    EXPECT_TRUE(
        follower.wait_for({"hand=right state=released", "hand=right state=engaged"}, 40.0, after))
        << follower.log().substr(after);
    for (const auto& e : events_of(follower.log(), after)) {
      if (e.hand == "right") {
        EXPECT_EQ(e.source, bound_source);
      }
    }
  }
  console.signal(SIGTERM);
  EXPECT_EQ(console.wait_exit(30.0), 0) << console.log();
  const std::string clog = console.log();
  EXPECT_NE(clog.find("dds    right: listening to follower"), std::string::npos) << clog;
  EXPECT_NE(clog.find("0 follower_state from 0 other writers rejected"), std::string::npos) << clog;
  const nlohmann::json sum = stop_follower(follower);
  const nlohmann::json& right = sum["dds"]["right"];
  std::printf("follower summary.json dds.right: %s\n", right.dump().c_str());
  EXPECT_EQ(right["bound"]["console"], "console-a") << right.dump(2);
  EXPECT_EQ(right["binds"], 1) << right.dump(2);
  // Two runs of the second writer (two DDS writers of identity bare-peer), every sample counted.
  int rejected = 0, writers = 0;
  for (const auto& w : right["writers"]) {
    if (w["console"] != "bare-peer") continue;
    ++writers;
    rejected += w["rejected"].get<int>();
    EXPECT_EQ(w["accepted"], 0) << w.dump();
  }
  EXPECT_EQ(writers, 2) << right.dump(2);
  EXPECT_EQ(rejected, sent) << right.dump(2);
  EXPECT_EQ(right["rejected"], sent) << right.dump(2);
  EXPECT_EQ(right["second_source_holds"], 2) << right.dump(2);
  EXPECT_EQ(sum["dds"]["left"]["rejected"], 0) << sum.dump(2);
}

TEST_F(DdsSecondSource, AnotherConsoleIsBoundOnlyAfterDisableThenEnable) {
  at::Proc follower(follower_args(), dir_ / "follower.log");
  ASSERT_FALSE(follower.wait_line("follower: 1 kHz", 60.0).empty()) << follower.log();
  {
    at::Proc console(console_args("8", "console-a"), dir_ / "console.log");
    ASSERT_TRUE(follower.wait_for({"hand=right state=engaged"}, 90.0))
        << follower.log() << console.log();
    ASSERT_EQ(console.wait_exit(60.0), 0) << console.log();
  }
  // The console is gone (the hand holds on the stale stream). Another console publishes.
  const std::size_t mark = follower.log().size();
  at::Result other;
  std::thread pub([&] { other = second_source("console-b", 0, 5.0, 6.0); });
  const bool held = follower.wait_for({"hand=right state=fault reason=second_source"}, 30.0, mark);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::vector<Ev> before = events_of(follower.log(), mark);
  const std::size_t mark_cmd = follower.log().size();
  command(R"({"cmd":"disable","side":"right"})");
  EXPECT_TRUE(follower.wait_for({"hand=right state=disabled"}, 10.0, mark_cmd))
      << follower.log().substr(mark_cmd);
  command(R"({"cmd":"engage","side":"right"})");  // the follower's engage: enable the adapter
  const bool engaged = follower.wait_for({"hand=right state=engaged"}, 30.0, mark_cmd);
  pub.join();
  EXPECT_TRUE(held) << follower.log().substr(mark);
  for (const auto& e : before) {
    if (e.hand == "right") {
      EXPECT_NE(e.state, "engaged") << describe(before);
    }
  }
  EXPECT_EQ(other.exit_code, 0) << other.output;
  EXPECT_TRUE(engaged) << follower.log().substr(mark_cmd);
  const std::vector<Ev> after = events_of(follower.log(), mark_cmd);
  std::string old_source;
  for (const auto& e : before) {
    if (e.hand == "right") old_source = e.source;
  }
  bool disabled = false;
  for (const auto& e : after) {
    if (e.hand != "right") continue;
    if (e.state == "disabled") disabled = true;
    if (e.state == "engaged") {
      EXPECT_TRUE(disabled) << describe(after);
      EXPECT_NE(e.source, old_source) << "engaged on the new writer\n" << describe(after);
    }
  }
  const nlohmann::json sum = stop_follower(follower);
  const nlohmann::json& right = sum["dds"]["right"];
  std::printf("follower summary.json dds.right: %s\n", right.dump().c_str());
  EXPECT_EQ(right["bound"]["console"], "console-b") << right.dump(2);
  EXPECT_EQ(right["binds"], 2) << right.dump(2);
  const nlohmann::json* b = writer_of(right, "console-b");
  ASSERT_NE(b, nullptr) << right.dump(2);
  EXPECT_GT((*b)["rejected"].get<int>(), 100) << "refused before disable → enable";
  EXPECT_GT((*b)["accepted"].get<int>(), 100) << "taken after it";
}

TEST_F(DdsSecondSource, AnAllowListRefusesAConsoleWhoseIdentityIsNotListed) {
  at::Proc follower(follower_args({"--allow-console", "trusted-console"}), dir_ / "follower.log");
  ASSERT_FALSE(follower.wait_line("follower: 1 kHz", 60.0).empty()) << follower.log();
  EXPECT_NE(follower.log().find("accepted only from console 'trusted-console'"), std::string::npos)
      << follower.log();
  {
    at::Proc console(console_args("6", "untrusted-console"), dir_ / "console.log");
    ASSERT_EQ(console.wait_exit(60.0), 0) << console.log();
  }
  const std::vector<Ev> refused = events_of(follower.log(), 0);
  for (const auto& e : refused) EXPECT_NE(e.state, "engaged") << describe(refused);
  const std::size_t mark = follower.log().size();
  const at::Result s = second_source("trusted-console", 0, 1.0, 2.0);
  ASSERT_EQ(s.exit_code, 0) << s.output;
  EXPECT_TRUE(follower.wait_for({"hand=right state=engaged"}, 10.0, mark))
      << follower.log().substr(mark);
  const nlohmann::json sum = stop_follower(follower);
  const nlohmann::json& right = sum["dds"]["right"];
  std::printf("follower summary.json dds.right: %s\n", right.dump().c_str());
  const nlohmann::json* untrusted = writer_of(right, "untrusted-console");
  ASSERT_NE(untrusted, nullptr) << right.dump(2);
  EXPECT_EQ((*untrusted)["allowed"], false);
  EXPECT_EQ((*untrusted)["accepted"], 0) << right.dump(2);
  EXPECT_GT((*untrusted)["rejected"].get<int>(), 800) << right.dump(2);  // ~6 s at 200 Hz
  EXPECT_EQ(right["bound"]["console"], "trusted-console") << right.dump(2);
  const nlohmann::json* left = writer_of(sum["dds"]["left"], "untrusted-console");
  ASSERT_NE(left, nullptr);
  EXPECT_EQ((*left)["accepted"], 0);
}

}  // namespace
