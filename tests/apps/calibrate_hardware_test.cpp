// `openmaster calibrate <step> --devices hardware` end to end (issue 20, item 6): `openmaster
// emulate --rig --operator-commands FILE` runs the console's devices as a process of its own with
// the MuJoCo leader rig behind them and a simulated person who acts only on request; the step runs
// as a second process with its stdin/stdout on a pty, like a terminal. The test reads each prompt,
// has the emulated person do what it asks (a JSON line appended to FILE, acknowledged in the
// emulator's log), and answers with Enter. The written leader config must recover the rig's truth
// (DIR/wrist_truth.yaml and DIR/leader_right.yaml, written by emulate) within the tolerances of
// tests/calibration; each step starts from a deliberately wrong value of what it calibrates. An
// interrupted step (Ctrl-C or end of input at a prompt) writes nothing, and every step leaves
// the emulated arm disabled.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "app_test_support.hpp"

namespace {

namespace fs = std::filesystem;
namespace at = openmaster::app_test;
using Clock = std::chrono::steady_clock;

// The step (and its SLCAN reader threads, which inherit its priority) runs above any other
// test's real-time processes (SCHED_FIFO 10-21; robot-sim's 1 kHz MuJoCo loop can keep a CPU
// busy under the sanitizers), as the console's loop would on its own host, and the emulated
// devices above the step, as hardware is not preempted. At 20 beside such a session, the step's
// reader waited > 50 ms for a CPU with no CPU stalled (an MF4005 watchdog trip).
constexpr int kEmulateRt = 40;
constexpr int kCalibrateRt = 35;
constexpr int kWatchRt = 45;  // MachineStallWatch: above both, to see the CPUs themselves stall

// `openmaster ARGS` with stdin, stdout and stderr on a pty (its controlling terminal).
class PtyProc {
 public:
  explicit PtyProc(const std::vector<std::string>& args) {
    std::vector<std::string> argv_s = {OPENMASTER_EXE};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    pid_ = forkpty(&master_, nullptr, nullptr, nullptr);
    if (pid_ == 0) {
      std::vector<char*> argv;
      for (auto& a : argv_s) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    if (master_ >= 0) fcntl(master_, F_SETFL, O_NONBLOCK);
  }
  ~PtyProc() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      (void)wait_exit(5.0);
    }
    if (master_ >= 0) close(master_);
  }
  PtyProc(const PtyProc&) = delete;
  PtyProc& operator=(const PtyProc&) = delete;

  [[nodiscard]] bool started() const { return pid_ > 0 && master_ >= 0; }
  // Reads what the terminal shows, waiting up to timeout_s for something.
  void pump(double timeout_s) {
    pollfd p{master_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(timeout_s * 1e3)) <= 0) return;
    char buf[4096];
    for (;;) {
      const ssize_t n = read(master_, buf, sizeof buf);
      if (n <= 0) break;
      out_.append(buf, static_cast<std::size_t>(n));
    }
  }
  void type(const std::string& s) const { (void)!write(master_, s.data(), s.size()); }
  // Exit code (-1: killed by a signal or still running at the timeout).
  int wait_exit(double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (!exited_) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        break;
      }
      if (Clock::now() > deadline) return -1;
      pump(0.02);
    }
    pump(0.0);
    return code_;
  }
  [[nodiscard]] bool running() {
    if (exited_) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
    return !exited_;
  }
  [[nodiscard]] const std::string& out() const { return out_; }

 private:
  pid_t pid_ = -1;
  int master_ = -1;
  std::string out_;
  bool exited_ = false;
  int code_ = -1;
};

std::size_t count_of(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) {
    ++n;
  }
  return n;
}

// The emulated person's action at the `side` hand for a prompt of the step (empty: nothing to
// do but confirm).
std::string action_for(const std::string& prompt, const std::string& side) {
  auto has = [&](const char* s) { return prompt.find(s) != std::string::npos; };
  auto op = [&](const std::string& name, const std::string& rest = "") {
    return "{\"op\":\"" + name + "\",\"side\":\"" + side + "\"" + rest + "}";
  };
  if (has("Hold the handle firmly")) return op("hold");
  if (has("Let go of the handle") || has("Let go of it")) return op("release");
  if (has("take the arm by its links and hold it where it is")) return op("guide");
  if (has("bring the arm to J1..J6 = ")) {
    std::array<double, 6> q{};
    const std::size_t p = prompt.find("J1..J6 = ");
    if (std::sscanf(prompt.c_str() + p, "J1..J6 = %lf %lf %lf %lf %lf %lf", &q[0], &q[1], &q[2],
                    &q[3], &q[4], &q[5]) != 6) {
      return "";
    }
    std::string list;
    for (double x : q) list += (list.empty() ? "" : ",") + std::to_string(x);
    return op("guide", ",\"q\":[" + list + "]");
  }
  if (has("Hang the")) {
    double g = 0, mm = 0;
    int axis = 0;
    const std::size_t p = prompt.find("Hang the");
    if (std::sscanf(prompt.c_str() + p, "Hang the %lf g load at %lf mm from the q%d", &g, &mm,
                    &axis) != 3) {
      return "";
    }
    return op("load", ",\"axis\":" + std::to_string(axis) + ",\"load_g\":" + std::to_string(g) +
                          ",\"lever_mm\":" + std::to_string(mm));
  }
  if (has("Remove the load")) return op("unload");
  if (has("fully OPEN") || has("Let the levers open")) return op("grasp", ",\"closed\":false");
  if (has("fully CLOSED")) return op("grasp", ",\"closed\":true");
  if (has("Press the clutch pedal")) return op("pedal", ",\"pressed\":true");
  if (has("Release the pedal")) return op("pedal", ",\"pressed\":false");
  return "";
}

YAML::Node written(const fs::path& p) { return YAML::LoadFile(p.string()); }

// The grasp endpoints written by the step against the rig's truth: the same sign, the open end
// within 0.2° (modulo the seam), the travel within 0.2°.
void expect_grasp_recovered(const YAML::Node& got, const YAML::Node& want, const char* what) {
  const double open = got["open_deg"].as<double>(), closed = got["closed_deg"].as<double>();
  const double t_open = want["open_deg"].as<double>(), t_closed = want["closed_deg"].as<double>();
  std::printf("%s: sign %+.0f open %.2f closed %.2f deg (truth %+.0f, %.2f, %.2f)\n", what,
              got["sign"].as<double>(), open, closed, want["sign"].as<double>(), t_open, t_closed);
  EXPECT_EQ(got["sign"].as<double>(), want["sign"].as<double>());
  EXPECT_NEAR(std::remainder(open - t_open, 360.0), 0.0, 0.2);
  EXPECT_NEAR(closed - open, t_closed - t_open, 0.2);
}

struct StepRun {
  int exit_code = -1;
  std::vector<std::string> prompts;
  std::string out;
};

class CalibrateHardware : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ =
        fs::temp_directory_path() / ("openmaster_calhw_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    dev_ = dir_ / "devices";
    commands_ = dir_ / "operator.jsonl";
    emu_ = std::make_unique<at::Proc>(
        std::vector<std::string>{"emulate", "--rig", "--dir", dev_.string(), "--operator-commands",
                                 commands_.string(), "--rt-priority", std::to_string(kEmulateRt)},
        dir_ / "emulate.log");
    ASSERT_FALSE(emu_->wait_line("emulate: ready", 60.0).empty()) << emu_->log();
    relax_drive_watchdogs(dev_ / "devices.yaml");
    truth_ = YAML::LoadFile((dev_ / "wrist_truth.yaml").string())["right"];
    leader_truth_ = YAML::LoadFile((dev_ / "leader_right.yaml").string());
  }
  void TearDown() override {
    if (emu_) {
      emu_->signal(SIGTERM);
      (void)emu_->wait_exit(20.0);
      const std::string elog = emu_->log();
      const std::size_t g = elog.find("emulate: rig ");
      if (g != std::string::npos)
        std::printf("%s\n", elog.substr(g, elog.find('\n', g) - g).c_str());
    }
    fs::remove_all(dir_);
  }

  // The device file emulate wrote, with the drives' watchdogs at their envelope's 50 ms
  // (docs/safety.md) instead of the shipped 25 ms (PiPER feedback) and 20 ms (MF4005 reply):
  // under load this VM holds one vCPU at a time up for 10–30 ms (MachineStallWatch sees it), and
  // an emulator thread on that CPU then answers late while the step's loop runs on; a real drive
  // does not. What is tested here is the calibration; the watchdogs are tested in test_devices
  // and ConsoleHardware.*.
  static void relax_drive_watchdogs(const fs::path& file) {
    YAML::Node n = YAML::LoadFile(file.string());
    for (YAML::Node hand : n["hands"]) {
      hand["arm"]["feedback_timeout_ms"] = 50;
      for (YAML::Node w : hand["wrist"]) w["watchdog_ms"] = 50;
    }
    std::ofstream(file) << YAML::Dump(n) << "\n";
  }

  // The rig's leader config of the side_ hand with `change` applied: the step's starting point.
  fs::path start_config(const std::function<void(YAML::Node&)>& change) {
    YAML::Node n = YAML::LoadFile((dev_ / ("leader_" + side_ + ".yaml")).string());
    change(n);
    const fs::path p = dir_ / "start.yaml";
    std::ofstream(p) << YAML::Dump(n) << "\n";
    return p;
  }

  // The person acts; returns once the emulator's log shows the action applied.
  void act(const std::string& json) {
    std::ofstream(commands_, std::ios::app) << json << "\n";
    ++acts_;
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (count_of(emu_->log(), "emulate: operator: ") < acts_ && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_GE(count_of(emu_->log(), "emulate: operator: "), acts_) << emu_->log();
  }

  // Runs the step (run_step_once) while MachineStallWatch's per-CPU loops watch the machine. A
  // step that stopped on a device's silence (a drive watchdog: "did not accept a command", "no
  // reply", "timeout") while one of this machine's CPUs was itself held up for 10 ms or more
  // (this VM's vCPUs stall one at a time: the emulator's threads on that CPU stop answering
  // while the step's loop runs on) is reported and run once more; that run must pass.
  StepRun run_step(const std::string& step, const fs::path& config, const fs::path& out,
                   const std::vector<std::string>& extra, int interrupt_at = -1,
                   const std::string& interrupt = "") {
    for (int attempt = 0;; ++attempt) {
      at::MachineStallWatch watch(kWatchRt);
      StepRun r = run_step_once(step, config, out, extra, interrupt_at, interrupt);
      watch.stop();
      const bool silent_device =
          r.exit_code != 0 && (r.out.find("did not accept a command") != std::string::npos ||
                               r.out.find("timeout") != std::string::npos ||
                               r.out.find("no reply") != std::string::npos);
      at::MachineStallWatch::Late worst;
      for (const auto& l : watch.late()) {
        if (l.late_ns > worst.late_ns) worst = l;
      }
      if (worst.cpu < 0) {
        std::printf("  step exit %d; no CPU stall over 2 ms\n", r.exit_code);
      } else {
        std::printf("  step exit %d; longest CPU stall %.1f ms (CPU %d)\n", r.exit_code,
                    worst.late_ns * 1e-6, worst.cpu);
      }
      if (!silent_device || worst.late_ns < 10'000'000 || attempt >= 1) return r;
      std::printf("  the step stopped on a silent device while CPU %d stalled %.1f ms: once more\n",
                  worst.cpu, worst.late_ns * 1e-6);
    }
  }

  // Runs `calibrate STEP --devices hardware` on a pty and answers its prompts. interrupt_at:
  // at that prompt (0-based) send `interrupt` (Ctrl-C or Ctrl-D) instead of Enter.
  StepRun run_step_once(const std::string& step, const fs::path& config, const fs::path& out,
                        const std::vector<std::string>& extra, int interrupt_at,
                        const std::string& interrupt) {
    std::vector<std::string> args = {"calibrate",
                                     step,
                                     "--devices",
                                     "hardware",
                                     "--devices-config",
                                     (dev_ / "devices.yaml").string(),
                                     "--side",
                                     side_,
                                     "--config",
                                     config.string(),
                                     "--json",
                                     "--rt-priority",
                                     std::to_string(kCalibrateRt)};
    if (!out.empty()) {
      args.push_back("--out");
      args.push_back(out.string());
    }
    args.insert(args.end(), extra.begin(), extra.end());
    PtyProc cal(args);
    StepRun r;
    if (!cal.started()) return r;
    std::size_t pos = 0;
    const auto deadline = Clock::now() + std::chrono::seconds(400);
    while (cal.running() && Clock::now() < deadline) {
      cal.pump(0.05);
      const std::size_t e = cal.out().find("[Enter:", pos);
      const std::size_t p = e == std::string::npos ? e : cal.out().rfind(">> ", e);
      if (p == std::string::npos || p < pos) continue;
      const std::string prompt = cal.out().substr(p + 3, e - p - 3);
      pos = e + 1;
      const int index = static_cast<int>(r.prompts.size());
      r.prompts.push_back(prompt);
      std::printf("  prompt %d: %s", index + 1, prompt.c_str());
      if (index == interrupt_at) {
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        cal.type(interrupt);
        continue;
      }
      const std::string action = action_for(prompt, side_);
      if (action.empty() && prompt.find("Press Enter to start") == std::string::npos) {
        ADD_FAILURE() << "no emulated action for the prompt: " << prompt;
      }
      if (!action.empty()) act(action);
      // The person settles. A guided move takes up to ~3 s (sim::ArmGuide's pace) and its
      // correction ~1 s more: after Enter the step waits up to 5 s for the arm to be on the
      // target and still, so Enter may come while the person is still on the way.
      const bool moves = action.find("\"q\":") != std::string::npos;
      std::this_thread::sleep_for(std::chrono::milliseconds(moves ? 1000 : 300));
      cal.type("\n");
    }
    r.exit_code = cal.wait_exit(30.0);
    r.out = cal.out();
    return r;
  }

  // The arm-gravity step's written S_g and tau_b of the side_ hand against emulate's oracle
  // (DIR/arm_truth.yaml, for 8 postures), within the calibration issue's tolerances; returns how
  // many joints had their scale identified (-1: the result was not found).
  int expect_arm_gravity_recovered(const StepRun& r, const fs::path& out) {
    const std::size_t j0 = r.out.find("{\"step\":\"arm-gravity\"");
    if (j0 == std::string::npos) {
      ADD_FAILURE() << "no arm-gravity result in the output:\n" << r.out;
      return -1;
    }
    const nlohmann::json res = nlohmann::json::parse(r.out.substr(j0, r.out.find('\n', j0) - j0));
    std::printf("%s arm-gravity: %d samples, %d skipped after late cycles\n", side_.c_str(),
                res["samples"].get<int>(), res["late_skipped"].get<int>());
    const auto S = written(out)["arm"]["gravity_scale"].as<std::vector<double>>();
    const auto b = written(out)["arm"]["bias_torque_nm"].as<std::vector<double>>();
    const YAML::Node arm_truth = YAML::LoadFile((dev_ / "arm_truth.yaml").string())[side_];
    EXPECT_EQ(arm_truth["postures"].as<int>(), 8);
    const auto S_t = arm_truth["gravity_scale"].as<std::vector<double>>();
    const auto b_t = arm_truth["bias_torque_nm"].as<std::vector<double>>();
    int identified = 0;
    for (std::size_t j = 0; j < 6; ++j) {
      const bool with_scale = res["S_g_sigma"][j].get<double>() > 0.0;
      identified += with_scale ? 1 : 0;
      std::printf("  %s J%zu: S_g %.3f (truth %.3f)%s  tau_b %+.4f (truth %+.4f) N·m\n",
                  side_.c_str(), j + 1, S[j], S_t[j], with_scale ? "" : " kept", b[j], b_t[j]);
      if (with_scale) {
        EXPECT_NEAR(S[j], S_t[j], 0.05 * std::abs(S_t[j])) << "J" << j + 1;
      }
      EXPECT_NEAR(b[j], b_t[j], 0.03) << "J" << j + 1;
    }
    return identified;
  }

  // The emulated side_ arm at the end (after emulate stops): "drives enabled k/6".
  std::string arm_at_end() {
    emu_->signal(SIGTERM);
    EXPECT_EQ(emu_->wait_exit(20.0), 0) << emu_->log();
    const std::string elog = emu_->log();
    emu_.reset();
    const std::size_t g = elog.find("emulate: rig ");
    if (g != std::string::npos) std::printf("%s\n", elog.substr(g, elog.find('\n', g) - g).c_str());
    const std::size_t p =
        elog.find("emulate: hand " + std::string(side_ == "right" ? "0" : "1") + " at the end: ");
    return p == std::string::npos ? elog : elog.substr(p, elog.find('\n', p) - p);
  }

  fs::path dir_, dev_, commands_;
  std::unique_ptr<at::Proc> emu_;
  YAML::Node truth_, leader_truth_;
  std::size_t acts_ = 0;
  std::string side_ = "right";  // the hand the steps calibrate
};

// The rig's true gravity current (q7, q8) at a wrist posture: bilinear on emulate's grid.
std::array<double, 2> gravity_current_at(const YAML::Node& grid, double q7, double q8) {
  const double lo = grid["min_rad"].as<double>(), step = grid["step_rad"].as<double>();
  const int n = grid["n"].as<int>();
  const YAML::Node rows = grid["rows"];
  auto cell = [&](double q, int& i, double& f) {
    const double x = std::clamp((q - lo) / step, 0.0, n - 1.000001);
    i = static_cast<int>(x);
    f = x - i;
  };
  int i7 = 0, i8 = 0;
  double f7 = 0, f8 = 0;
  cell(q7, i7, f7);
  cell(q8, i8, f8);
  auto at_ = [&](int a, int b, std::size_t k) {
    return rows[static_cast<std::size_t>(a * n + b)][2 + k].as<double>();
  };
  std::array<double, 2> out{};
  for (std::size_t k = 0; k < 2; ++k) {
    out[k] = (1 - f7) * ((1 - f8) * at_(i7, i8, k) + f8 * at_(i7, i8 + 1, k)) +
             f7 * ((1 - f8) * at_(i7 + 1, i8, k) + f8 * at_(i7 + 1, i8 + 1, k));
  }
  return out;
}

TEST_F(CalibrateHardware, WristCurrentRecoversTheDriveRatio) {
  const fs::path start = start_config([](YAML::Node& n) { n["wrist"]["current_ratio"] = 0.5; });
  const fs::path out = dir_ / "out.yaml";
  const StepRun r = run_step("wrist-current", start, out, {});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  ASSERT_EQ(r.prompts.size(), 2u) << r.out;
  const double truth = truth_["current_ratio"].as<double>();
  const double got = written(out)["wrist"]["current_ratio"].as<double>();
  std::printf("wrist-current on hardware: ratio %.4f (truth %.4f, start 0.5)\n", got, truth);
  EXPECT_NEAR(got, truth, 0.02 * truth);
  EXPECT_NE(arm_at_end().find("drives enabled 0/6"), std::string::npos);
}

TEST_F(CalibrateHardware, WristKtRecoversTheTorqueConstantFromAKnownLoad) {
  const fs::path start = start_config([](YAML::Node& n) { n["wrist"]["kt_nm_per_a"] = 0.08; });
  const fs::path out = dir_ / "out.yaml";
  const StepRun r = run_step("wrist-kt", start, out, {"--ramp", "0.4", "--repeats", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  ASSERT_EQ(r.prompts.size(), 3u) << r.out;
  const double truth = truth_["kt_nm_per_a"].as<double>();
  const double got = written(out)["wrist"]["kt_nm_per_a"].as<double>();
  std::printf("wrist-kt on hardware: K_t %.5f N·m/A (truth %.5f, start 0.08)\n", got, truth);
  EXPECT_NEAR(got, truth, 0.05 * truth);
  EXPECT_NE(arm_at_end().find("drives enabled 0/6"), std::string::npos);
}

TEST_F(CalibrateHardware, WristBreakawayRecoversGravityAndFrictionPerPosture) {
  // Start from a table that is wrong everywhere: every current 0.05 A.
  const fs::path start = start_config([](YAML::Node& n) {
    for (YAML::Node row : n["wrist"]["breakaway"]) {
      row["i_plus_a"] = std::vector<double>{0.05, 0.05};
      row["i_minus_a"] = std::vector<double>{-0.05, -0.05};
    }
  });
  const fs::path out = dir_ / "out.yaml";
  const StepRun r = run_step("wrist-breakaway", start, out, {"--postures", "3", "--ramp", "0.6"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const YAML::Node rows = written(out)["wrist"]["breakaway"];
  ASSERT_EQ(rows.size(), 3u) << r.out;
  const auto tf = truth_["friction_current_a"].as<std::vector<double>>();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto q = rows[i]["q_rad"].as<std::vector<double>>();
    const auto tg = gravity_current_at(truth_["gravity_current_grid"], q[0], q[1]);
    const auto ip = rows[i]["i_plus_a"].as<std::vector<double>>();
    const auto im = rows[i]["i_minus_a"].as<std::vector<double>>();
    for (std::size_t k = 0; k < 2; ++k) {
      const double ig = 0.5 * (ip[k] + im[k]), i_f = 0.5 * (ip[k] - im[k]);
      std::printf("  q=(%+.2f,%+.2f) q%zu: i_g %+.4f (truth %+.4f)  i_f %.4f (truth %.4f)\n", q[0],
                  q[1], k + 7, ig, tg[k], i_f, tf[k]);
      EXPECT_NEAR(i_f, tf[k], 0.10 * tf[k]) << "row " << i << " q" << k + 7;
      EXPECT_NEAR(ig, tg[k], 0.10 * std::max(std::abs(tg[k]), tf[k]))
          << "row " << i << " q" << k + 7;
    }
  }
  EXPECT_NE(arm_at_end().find("drives enabled 0/6"), std::string::npos);
}

// Commanded postures: the console's PD drives the arm through them (MIT frames) while the person
// keeps clear. Starts from the shipped S_g = 1, tau_b = 0; compared with the rig's oracle over the
// postures the step visits (DIR/arm_truth.yaml: least squares of true gravity / drive scale on
// the model gravity), as tests/calibration does.
TEST_F(CalibrateHardware, ArmGravityRecoversScaleAndBiasOnCommandedPostures) {
  const fs::path start = start_config([](YAML::Node& n) {
    n["arm"]["gravity_scale"] = std::vector<double>(6, 1.0);
    n["arm"]["bias_torque_nm"] = std::vector<double>(6, 0.0);
  });
  const fs::path out = dir_ / "out.yaml";
  const StepRun r = run_step("arm-gravity", start, out, {"--postures", "8"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  ASSERT_EQ(r.prompts.size(), 1u) << r.out;
  const int identified = expect_arm_gravity_recovered(r, out);
  EXPECT_GE(identified, 2);  // J2 and J3 carry the arm's weight
  EXPECT_NE(arm_at_end().find("drives enabled 0/6"), std::string::npos);
}

// The left hand, through the same code on its own devices (arm, wrist, grasp and pedal of the
// device file's second hand), and arm-gravity on operator-guided postures: for each posture the
// emulated person takes the arm where it is, brings it to the shown target, holds it still, and
// lets go once the step holds it; the step sweeps around where the person left it. 8 postures, as
// the commanded test (the oracle of DIR/arm_truth.yaml is for those targets; the person reaches
// them within ~0.01 rad). With fewer, this rig's left J3 scale and bias trade off (S_g σ 0.035
// with 4 postures, 0.005 with 5, 0.002 with 8): 5 postures put τ_b 0.09 N·m off, S_g 1.6 %.
TEST_F(CalibrateHardware, LeftHandOnOperatorGuidedPosturesThenGraspAndPedal) {
  side_ = "left";
  const fs::path start = start_config([](YAML::Node& n) {
    n["arm"]["gravity_scale"] = std::vector<double>(6, 1.0);
    n["arm"]["bias_torque_nm"] = std::vector<double>(6, 0.0);
    n["grasp"]["open_deg"] = 10.0;
    n["grasp"]["closed_deg"] = 70.0;
  });
  const fs::path out = dir_ / "out.yaml";
  const StepRun r = run_step("arm-gravity", start, out, {"--postures", "8", "--guided"});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // Per posture: take the arm, bring it to the target, let go; then take it back to the start.
  ASSERT_EQ(r.prompts.size(), 3u * 8u + 2u) << r.out;
  EXPECT_EQ(r.out.find("not yet:"), std::string::npos) << "a target asked for twice";
  const int identified = expect_arm_gravity_recovered(r, out);
  EXPECT_GE(identified, 2);

  // The grasp of the left hand from the calibrated file (arm-gravity kept the grasp as it was).
  const fs::path out2 = dir_ / "out2.yaml";
  const StepRun g = run_step("grasp", out, out2, {});
  ASSERT_EQ(g.exit_code, 0) << g.out;
  expect_grasp_recovered(written(out2)["grasp"],
                         YAML::LoadFile((dev_ / "leader_left.yaml").string())["grasp"],
                         "left grasp");
  EXPECT_EQ(written(out2)["arm"]["gravity_scale"].as<std::vector<double>>(),
            written(out)["arm"]["gravity_scale"].as<std::vector<double>>());

  const StepRun pd = run_step("pedal", out2, "", {});
  ASSERT_EQ(pd.exit_code, 0) << pd.out;
  EXPECT_NE(pd.out.find(R"("step":"pedal","inverted":false)"), std::string::npos) << pd.out;
  EXPECT_NE(arm_at_end().find("drives enabled 0/6"), std::string::npos);
}

TEST_F(CalibrateHardware, GraspRecoversTheLeverEndpoints) {
  const fs::path start = start_config([](YAML::Node& n) {
    n["grasp"]["open_deg"] = 10.0;
    n["grasp"]["closed_deg"] = 70.0;
  });
  const fs::path out = dir_ / "out.yaml";
  const StepRun r = run_step("grasp", start, out, {});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  ASSERT_EQ(r.prompts.size(), 3u) << r.out;
  expect_grasp_recovered(written(out)["grasp"], leader_truth_["grasp"], "grasp on hardware");
}

TEST_F(CalibrateHardware, PedalEdgesGiveThePolarityAndNothingIsWritten) {
  const fs::path start = start_config([](YAML::Node&) {});
  const std::string before = at::slurp(start);
  const fs::path out = dir_ / "out.yaml";
  const StepRun r = run_step("pedal", start, out, {});
  ASSERT_EQ(r.exit_code, 0) << r.out;
  ASSERT_EQ(r.prompts.size(), 2u) << r.out;
  EXPECT_NE(r.out.find(R"("step":"pedal","inverted":false)"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(at::slurp(start), before);
}

// Ctrl-C after the currents were applied (at the second prompt of wrist-current) and the end of
// input at the first prompt of wrist-kt: exit 1, the config untouched, the arm disabled.
TEST_F(CalibrateHardware, AnInterruptedStepWritesNothingAndLeavesTheArmDisabled) {
  const fs::path start = start_config([](YAML::Node& n) { n["wrist"]["current_ratio"] = 0.5; });
  const std::string before = at::slurp(start);
  const StepRun sigint = run_step("wrist-current", start, "", {}, 1, "\x03");
  EXPECT_EQ(sigint.exit_code, 1) << sigint.out;
  EXPECT_NE(sigint.out.find("interrupted"), std::string::npos) << sigint.out;
  EXPECT_NE(sigint.out.find("The configuration was not changed."), std::string::npos);
  EXPECT_EQ(at::slurp(start), before);
  const StepRun eof = run_step("wrist-kt", start, "", {}, 0, "\x04");
  EXPECT_EQ(eof.exit_code, 1) << eof.out;
  EXPECT_NE(eof.out.find("end of input"), std::string::npos) << eof.out;
  EXPECT_EQ(at::slurp(start), before);
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
  const std::string end = arm_at_end();
  std::printf("after the interrupted steps: %s\n", end.c_str());
  EXPECT_NE(end.find("drives enabled 0/6"), std::string::npos) << end;
}

}  // namespace
