// The sides as the commands run them (session/): `sim`, `console` and `follower` write the same
// channels with the same meaning; every exit path of `console` after the hands are activated —
// its end, SIGINT/SIGTERM, a failure to open the recording, the live view or DDS — stops every
// hand once and says so; `follower` ends cleanly on signals and errors with its outputs closed.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app_test_support.hpp"

namespace {

namespace fs = std::filesystem;
using openmaster::app_test::fresh_dir;
using openmaster::app_test::load;
using openmaster::app_test::openmaster;
using openmaster::app_test::Proc;
using openmaster::app_test::Result;

struct Channel {
  std::string schema;
  long messages = 0;
  std::string digest;
};

// The recording's channels by topic, from `openmaster inspect` (schema, count, payload digest);
// `complete` tells whether the file has its summary (closed, not truncated).
std::map<std::string, Channel> channels(const fs::path& mcap, bool* complete = nullptr) {
  const Result r = openmaster("inspect '" + mcap.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::map<std::string, Channel> out;
  std::istringstream in(r.output);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string id, topic;
    Channel c;
    if (line.rfind("messages ", 0) == 0 && complete != nullptr) {
      *complete = line.find("complete yes") != std::string::npos;
    }
    if (!(ls >> id >> topic >> c.schema >> c.messages >> c.digest)) continue;
    if (topic.rfind("/openmaster/", 0) == 0) out[topic] = c;
  }
  return out;
}

// The console's safe-stop line names both hands deactivated once and no device left active.
void expect_safe_stop(const std::string& log, const std::string& what) {
  const auto at = log.find("console: safe stop: ");
  ASSERT_NE(at, std::string::npos) << what << ": no safe-stop line\n" << log;
  const std::string line = log.substr(at, log.find('\n', at) - at);
  EXPECT_NE(line.find("right deactivated 1x"), std::string::npos) << what << ": " << line;
  EXPECT_NE(line.find("left deactivated 1x"), std::string::npos) << what << ": " << line;
  EXPECT_EQ(line.find(" active"), std::string::npos) << what << ": " << line;
  EXPECT_EQ(log.find("console: safe stop: ", at + 1), std::string::npos)
      << what << ": stopped twice\n"
      << log;
}

class Sides : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fresh_dir("openmaster_sides_" + std::to_string(getpid()), name);
    fs::create_directories(dir_);
    // A domain and namespace of this run alone (outside dds_session_test's and sides_ui's).
    domain_ = std::to_string(201 + getpid() % 15);
    ns_ = "sides_" + std::to_string(getpid()) + "_" + name;
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  std::vector<std::string> dds_args() const { return {"--domain", domain_, "--namespace", ns_}; }
  fs::path dir_;
  std::string domain_, ns_;
};

TEST_F(Sides, SimConsoleAndFollowerRecordTheSameChannelsWithTheSameMeaning) {
  // Console side: `sim` and `console --devices sim` run the same console code on the same seed,
  // so every console channel carries the same payloads, field for field.
  const fs::path sim_dir = dir_ / "sim", con_dir = dir_ / "console";
  const Result s =
      openmaster("sim --scenario bench --duration 4 --seed 5 --out '" + sim_dir.string() + "'");
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const Result c =
      openmaster("console --devices sim --scenario bench --duration 4 --seed 5 --out '" +
                 con_dir.string() + "'");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  expect_safe_stop(c.output, "normal end");
  const auto sim = channels(sim_dir / "session.mcap");
  const auto con = channels(con_dir / "session.mcap");
  ASSERT_EQ(sim.size(), 22U);
  ASSERT_EQ(con.size(), sim.size());
  for (const char* side : {"right", "left"}) {
    for (const char* ch : {"master_state", "leader/measured_js", "leader/servo_jf", "wrist/state",
                           "grasp", "clutch", "operator/truth"}) {
      const std::string topic = std::string("/openmaster/") + side + "/" + ch;
      ASSERT_TRUE(sim.count(topic) && con.count(topic)) << topic;
      EXPECT_EQ(con.at(topic).schema, sim.at(topic).schema) << topic;
      EXPECT_EQ(con.at(topic).messages, 800) << topic << ": 4 s at 200 Hz";
      EXPECT_EQ(con.at(topic).messages, sim.at(topic).messages) << topic;
      EXPECT_EQ(con.at(topic).digest, sim.at(topic).digest) << topic << ": payloads differ";
    }
  }
  // A console recording analyses with its wrist figures.
  const Result a = openmaster("analyze '" + (con_dir / "session.mcap").string() + "' --out '" +
                              (dir_ / "console_analysis").string() + "'");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const auto summary = load(dir_ / "console_analysis" / "summary.json");
  for (const char* side : {"right", "left"}) {
    ASSERT_TRUE(summary.contains(side)) << summary.dump(1);
    EXPECT_TRUE(summary[side]["has_wrist"].get<bool>()) << summary[side].dump(1);
    ASSERT_TRUE(summary[side].contains("wrist")) << summary[side].dump(1);
  }
  // The same figures as the in-process session's (the same payloads, read the same way).
  const auto sim_summary = load(sim_dir / "summary.json");
  for (const char* side : {"right", "left"}) {
    EXPECT_EQ(summary[side]["wrist"], sim_summary[side]["wrist"]) << side;
    EXPECT_EQ(summary[side]["operator"], sim_summary[side]["operator"]) << side;
  }

  // Follower side over DDS: the follower writes its channels through the same mapping.
  const fs::path fol_dir = dir_ / "follower";
  std::vector<std::string> fargs{"follower", "--out", fol_dir.string()};
  for (const auto& a2 : dds_args()) fargs.push_back(a2);
  Proc follower(fargs, dir_ / "follower.log");
  std::vector<std::string> cargs{"console",    "--devices",  "sim",    "--scenario", "bench",
                                 "--duration", "4",          "--seed", "5",          "--transport",
                                 "dds",        "--dds-wait", "60"};
  for (const auto& a2 : dds_args()) cargs.push_back(a2);
  Proc console(cargs, dir_ / "console.log");
  ASSERT_EQ(console.wait_exit(180.0), 0) << console.log();
  follower.signal(SIGINT);
  ASSERT_EQ(follower.wait_exit(60.0), 0) << follower.log();
  bool complete = false;
  const auto fol = channels(fol_dir / "session.mcap", &complete);
  EXPECT_TRUE(complete) << "the follower's recording is closed on SIGINT";
  ASSERT_EQ(fol.size(), sim.size());
  for (const auto& [topic, ch] : sim) {
    EXPECT_EQ(fol.at(topic).schema, ch.schema) << topic;
    const bool follower_channel = topic.ends_with("/master_state") || topic.ends_with("/timing") ||
                                  topic.ends_with("/tool_target") ||
                                  topic.ends_with("/follower_state") ||
                                  topic.ends_with("/follower/measured_js");
    if (follower_channel) {
      EXPECT_GT(fol.at(topic).messages, 0) << topic;
    } else {
      EXPECT_EQ(fol.at(topic).messages, 0) << topic << ": a console channel";
    }
  }
  // Both follower recordings analyse the same way: tracking for both hands. The DDS follower runs
  // on the wall clock without real-time priority here: beside the suite's fuzzers its stream went
  // stale once in a CI run, and a hand held from then on leaves a target that is the measured tip
  // (fitted delay 5 ms). The follower's event log says so (reason=stale_stream); then that
  // recording's delay is not a tracking figure. The stale hold itself is DdsSession's subject
  // (with the machine-stall proof); everything else is checked here either way.
  const std::string follower_log = follower.log();
  const bool stale_hold = follower_log.find("reason=stale_stream") != std::string::npos;
  if (stale_hold) {
    std::printf("the DDS follower held a hand on a stale stream (its log):\n%s\n",
                follower_log.c_str());
  }
  for (const fs::path& rec : {sim_dir / "session.mcap", fol_dir / "session.mcap"}) {
    const fs::path out = dir_ / ("analysis_" + rec.parent_path().filename().string());
    const Result r = openmaster("analyze '" + rec.string() + "' --out '" + out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto j = load(out / "summary.json");
    const bool tracked = rec.parent_path() != fol_dir || !stale_hold;
    for (const char* side : {"right", "left"}) {
      EXPECT_TRUE(j[side]["has_master"].get<bool>()) << rec << " " << side;
      EXPECT_TRUE(j[side]["has_follower"].get<bool>()) << rec << " " << side;
      if (tracked) {
        EXPECT_GT(j[side]["delay_ms"].get<double>(), 100.0) << rec << " " << side;
      }
      EXPECT_LT(j[side]["rcm_deviation_mm"]["max"].get<double>(), 1.0) << rec << " " << side;
    }
  }
}

// A TCP port on loopback that is taken for as long as the object lives.
class TakenPort {
 public:
  TakenPort() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    EXPECT_EQ(::listen(fd_, 1), 0);
    socklen_t n = sizeof(a);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &n);
    port_ = ntohs(a.sin_port);
  }
  ~TakenPort() { ::close(fd_); }
  TakenPort(const TakenPort&) = delete;
  TakenPort& operator=(const TakenPort&) = delete;
  [[nodiscard]] int port() const { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
};

TEST_F(Sides, EveryStageAfterActivationThatFailsStopsTheHandsOnce) {
  struct Stage {
    const char* what;
    std::string args;
    int exit_code;
    std::string message;
  };
  const TakenPort port;
  const fs::path bad_dds = dir_ / "bad_dds.yaml";
  std::ofstream(bad_dds) << "dds:\n  network_interface: om_no_such_if0\n";
  const std::string ok_out = " --out '" + (dir_ / "out").string() + "'";
  const std::string dds = " --domain " + domain_ + " --namespace " + ns_;
  const std::vector<Stage> stages{
      {"recorder open", " --out /proc/openmaster_cannot_record", 1, "openmaster: error:"},
      {"recorder open (emulated devices)", " --devices emulated --out /proc/openmaster_cannot", 1,
       "openmaster: error:"},
      {"live server bind", " --ui 127.0.0.1:" + std::to_string(port.port()) + ok_out, 1,
       std::to_string(port.port())},
      {"DDS set-up", " --transport dds --config '" + bad_dds.string() + "'" + dds + ok_out, 1,
       "openmaster: error:"},
      {"no follower", " --transport dds --dds-wait 0.5" + dds + ok_out, 3,
       "no follower matched within 0.5 s"},
  };
  for (const Stage& st : stages) {
    std::string args = "console --duration 1 --seed 2" + st.args;
    if (st.args.find("--devices") == std::string::npos) args += " --devices sim";
    const Result r = openmaster(args);
    EXPECT_EQ(r.exit_code, st.exit_code) << st.what << ":\n" << r.output;
    EXPECT_NE(r.output.find(st.message), std::string::npos) << st.what << ":\n" << r.output;
    expect_safe_stop(r.output, st.what);
  }
}

TEST_F(Sides, SignalsEndConsoleAndFollowerWithOutputsClosed) {
  for (const bool ui : {false, true}) {
    const int sig = ui ? SIGTERM : SIGINT;
    const std::string tag = ui ? "SIGTERM with --ui" : "SIGINT";
    const fs::path cdir = dir_ / (ui ? "console_ui" : "console");
    std::vector<std::string> cargs{"console", "--devices",  "sim",   "--duration",
                                   "600",     "--realtime", "--out", cdir.string()};
    if (ui) {
      cargs.push_back("--ui");
      cargs.push_back("127.0.0.1:0");
    }
    Proc console(cargs, dir_ / (ui ? "console_ui.log" : "console.log"));
    ASSERT_TRUE(console.wait_for({"  left : arm"}, 60.0)) << tag << "\n" << console.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    console.signal(sig);
    ASSERT_EQ(console.wait_exit(60.0), 0) << tag << "\n" << console.log();
    const std::string clog = console.log();
    EXPECT_NE(clog.find("stopped by signal"), std::string::npos) << tag << "\n" << clog;
    expect_safe_stop(clog, "console, " + tag);
    bool complete = false;
    const auto cch = channels(cdir / "session.mcap", &complete);
    EXPECT_TRUE(complete) << tag << ": the console's recording is closed";
    EXPECT_GT(cch.at("/openmaster/right/master_state").messages, 100) << tag;

    const fs::path fdir = dir_ / (ui ? "follower_ui" : "follower");
    std::vector<std::string> fargs{"follower", "--out", fdir.string()};
    for (const auto& a : dds_args()) fargs.push_back(a);
    if (ui) {
      fargs.push_back("--ui");
      fargs.push_back("127.0.0.1:0");
    }
    Proc follower(fargs, dir_ / (ui ? "follower_ui.log" : "follower.log"));
    ASSERT_TRUE(follower.wait_for({"follower: 1 kHz"}, 60.0)) << tag << "\n" << follower.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    follower.signal(sig);
    ASSERT_EQ(follower.wait_exit(60.0), 0) << tag << "\n" << follower.log();
    EXPECT_NE(follower.log().find("record "), std::string::npos) << tag << "\n" << follower.log();
    complete = false;
    const auto fch = channels(fdir / "session.mcap", &complete);
    EXPECT_TRUE(complete) << tag << ": the follower's recording is closed";
    EXPECT_GT(fch.at("/openmaster/left/follower_state").messages, 100) << tag;
  }
  // An error after the follower's side is built ends it with a message, not std::terminate.
  const Result r = openmaster("follower --duration 1 --out /proc/openmaster_cannot_record");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("openmaster: error:"), std::string::npos) << r.output;
}

}  // namespace
