#include "openmaster/console_hardware.hpp"

#include <fmt/core.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "core/realtime.hpp"
#include "openmaster/command_file.hpp"
#include "openmaster/dds_ends.hpp"
#include "openmaster/live_ui.hpp"
#include "session/channels.hpp"
#include "session/safety_envelope.hpp"
#include "session/session_recorder.hpp"

namespace openmaster::app {

namespace {

namespace fs = std::filesystem;

std::atomic<int> g_signals{0};
std::atomic<bool> g_stop{false}, g_immediate{false};
extern "C" void on_hardware_signal(int /*sig*/) {
  if (g_signals.fetch_add(1) >= 1) g_immediate.store(true);  // the second one: no hold
  g_stop.store(true);
}

// What the status view shows of one hand, copied by the cycle (try-lock, never waits).
struct HandView {
  bool engaged = false, arm_ok = false, grasp_ok = false, wrist_ok = false;
  const char* arm_state = "";
  const char* arm_fault = "none";
  std::array<double, 6> tau_nm{}, tau_limit_nm{};
  std::array<double, 2> wrist_a{}, wrist_c{};
  double grasp = 0.0;
};
struct ConsoleView {
  int64_t cycles = 0;
  double t_s = 0.0, gain = 0.0, max_late_ms = 0.0;
  std::array<HandView, 2> hand;
};

// The status view: a table redrawn 4× a second on a terminal; otherwise one line per change of a
// hand's clutch, arm state or fault ("status t_s=… hand=… clutch=… arm=… fault=…").
class StatusView {
 public:
  explicit StatusView(bool terminal) : terminal_(terminal) {
    thread_ = std::thread([this] { loop(); });
  }
  ~StatusView() { stop(); }
  StatusView(const StatusView&) = delete;
  StatusView& operator=(const StatusView&) = delete;
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  // On the cycle: a copy when the view is not reading (never blocks).
  void offer(const ConsoleView& v) noexcept {
    std::unique_lock lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock()) return;
    latest_ = v;
    fresh_ = true;
  }

 private:
  void loop() {
    ConsoleView last{};
    bool have = false;
    int64_t frames = 0;
    while (!stop_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(terminal_ ? 250 : 20));
      ConsoleView v;
      {
        const std::lock_guard lock(mutex_);
        if (!fresh_) continue;
        v = latest_;
        fresh_ = false;
      }
      if (terminal_) {
        draw(v, frames++);
      } else {
        events(v, have ? &last : nullptr);
      }
      last = v;
      have = true;
    }
  }
  static void events(const ConsoleView& v, const ConsoleView* before) {
    for (std::size_t h = 0; h < 2; ++h) {
      const HandView& n = v.hand[h];
      if (before != nullptr) {
        const HandView& o = before->hand[h];
        if (o.engaged == n.engaged && o.arm_ok == n.arm_ok && o.arm_fault == n.arm_fault &&
            o.grasp_ok == n.grasp_ok && o.wrist_ok == n.wrist_ok) {
          continue;
        }
      }
      fmt::print("status t_s={:.3f} hand={} clutch={} arm={} fault={} wrist={} grasp={}\n", v.t_s,
                 h == 0 ? "right" : "left", n.engaged ? "engaged" : "released", n.arm_state,
                 n.arm_fault, n.wrist_ok ? "ok" : "not_ok", n.grasp_ok ? "ok" : "not_ok");
    }
    std::fflush(stdout);
  }
  static void draw(const ConsoleView& v, int64_t frame) {
    std::string s = frame == 0 ? "\x1b[2J" : "";
    s += "\x1b[H";
    s += fmt::format(
        "OpenMaster console — {:.1f} s, {} cycles, output {:3.0f} %, worst lateness {:.2f} ms   "
        "(Ctrl-C: stop, e: e-stop)\x1b[K\n\x1b[K\n",
        v.t_s, v.cycles, v.gain * 100.0, v.max_late_ms);
    for (std::size_t h = 0; h < 2; ++h) {
      const HandView& n = v.hand[h];
      s += fmt::format("{:5s}  clutch {:8s}  arm {:9s} fault {:14s}  grasp {:4.2f}{}\x1b[K\n",
                       h == 0 ? "right" : "left", n.engaged ? "ENGAGED" : "released", n.arm_state,
                       n.arm_fault, n.grasp, n.grasp_ok ? "" : " (not ok)");
      s += "       τ N·m ";
      for (std::size_t j = 0; j < 6; ++j) {
        s += fmt::format(" {:5.2f}/{:<4.1f}", n.tau_nm[j], n.tau_limit_nm[j]);
      }
      s += fmt::format(
          "\x1b[K\n       wrist {:5.2f} A {:4.1f} °C, {:5.2f} A {:4.1f} °C{}\x1b[K\n\x1b[K\n",
          n.wrist_a[0], n.wrist_c[0], n.wrist_a[1], n.wrist_c[1], n.wrist_ok ? "" : " (not ok)");
    }
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
  }

  bool terminal_;
  std::mutex mutex_;
  ConsoleView latest_{};
  bool fresh_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The terminal's keys while the console runs (raw mode, restored on every exit): `e` e-stops.
class Keyboard {
 public:
  Keyboard() {
    if (::isatty(STDIN_FILENO) == 0 || ::tcgetattr(STDIN_FILENO, &saved_) != 0) return;
    termios raw = saved_;
    raw.c_lflag &= static_cast<tcflag_t>(~(ICANON | ECHO));
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    active_ = ::tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
    if (!active_) return;
    thread_ = std::thread([this] {
      while (!stop_.load()) {
        pollfd p{STDIN_FILENO, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        char c = 0;
        if (::read(STDIN_FILENO, &c, 1) == 1 && (c == 'e' || c == 'E')) estop_.store(true);
      }
    });
  }
  ~Keyboard() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    if (active_) (void)::tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  Keyboard(const Keyboard&) = delete;
  Keyboard& operator=(const Keyboard&) = delete;
  [[nodiscard]] bool estop() const noexcept { return estop_.load(std::memory_order_relaxed); }

 private:
  termios saved_{};
  bool active_ = false;
  std::atomic<bool> stop_{false}, estop_{false};
  std::thread thread_;
};

void fill_view(session::HardwareConsole& console, int64_t now, ConsoleView& v) noexcept {
  const session::HardwareConsoleStats& st = console.stats();
  v.cycles = st.cycles;
  v.t_s = static_cast<double>(now - st.run_start_ns) * 1e-9;
  v.max_late_ms = st.max_late_ms;
  for (int h = 0; h < 2; ++h) {
    const leader::ConsoleHand& hand = console.side().hand(h);
    HandView& n = v.hand[static_cast<std::size_t>(h)];
    v.gain = hand.output_gain();
    const leader::MasterSample& s = hand.sample();
    namespace sf = leader::sample_flags;
    n.engaged = s.clutch != 0;
    n.arm_ok = (s.flags & sf::kArmOk) != 0;
    n.wrist_ok = (s.flags & sf::kWristOk) != 0;
    n.grasp_ok = (s.flags & sf::kGraspOk) != 0;
    n.grasp = s.grasp;
    n.arm_state = leader::arm_state_name(hand.arm_status().state);
    n.arm_fault = leader::arm_fault_name(hand.arm_status().last_fault);
    const auto& limits = console.hardware().hand(static_cast<std::size_t>(h)).arm->config();
    for (std::size_t j = 0; j < 6; ++j) {
      n.tau_nm[j] = hand.arm_status().torque_nm[j];
      n.tau_limit_nm[j] = limits.torque_limit_nm[j];
    }
    for (int k = 0; k < 2; ++k) {
      n.wrist_a[static_cast<std::size_t>(k)] = hand.wrist_feedback(k).current_a;
      n.wrist_c[static_cast<std::size_t>(k)] = hand.wrist_feedback(k).temperature_c;
    }
  }
}

void print_run(session::HardwareConsole& console, ConsoleDdsLink* dds) {
  const session::HardwareConsoleStats& st = console.stats();
  fmt::print(
      "console: {} cycles at 200 Hz on the wall clock, {} missed slots, worst lateness {:.2f} ms, "
      "outputs at 100 % after {:.2f} s\n",
      st.cycles, st.overruns, st.max_late_ms, st.ramp_done_s);
  for (std::size_t h = 0; h < 2; ++h) {
    devices::HandHardware& d = console.hardware().hand(h);
    const devices::PiperCounters& pc = d.arm->counters();
    fmt::print(
        "  {:5s}: PiPER frames {} decoded ({} malformed), MF4005 replies {} / {}, grasp samples {} "
        "({} garbage)\n",
        h == 0 ? "right" : "left", pc.frames, pc.malformed, d.wrist[0]->counters().replies,
        d.wrist[1]->counters().replies, d.grasp->stats().parser.samples,
        d.grasp->stats().parser.garbage);
  }
  if (dds != nullptr) {
    for (std::size_t a = 0; a < 2; ++a) {
      fmt::print("dds    {}: follower_state {} received, longest silence {:.1f} ms\n",
                 a == 0 ? "right" : "left", dds->follower_received[a].load(),
                 static_cast<double>(dds->follower_max_gap_ns[a].load()) * 1e-6);
    }
    fmt::print("dds    write failures {}\n", dds->write_failures.load());
  }
}

}  // namespace

int run_hardware_console(const HardwareRunOptions& o) {
  const std::string source_dir = OPENMASTER_SOURCE_DIR;
  std::unique_ptr<live::LiveUi> live;
  if (!open_live_ui(o.ui, source_dir, "openmaster console", live)) return 2;
  std::unique_ptr<CommandFile> commands;
  if (!o.commands.empty()) commands = std::make_unique<CommandFile>(o.commands, "console");
  // The buses' readers feed the cycle: with --rt-priority they run on SCHED_FIFO one above it and
  // above CycloneDDS's threads (at the cycle's priority), so neither holds off the feedback the
  // cycle's watchdogs check. Time-shared, beside two busy processes, they let the PiPER's 25 ms
  // feedback watchdog trip within 4 s.
  if (o.rt_priority > 0) core::set_device_io_priority(std::min(o.rt_priority + 1, 99));
  // Opens every bus and builds the drivers (nothing moves yet).
  session::HardwareConsole console(o.config, source_dir, live != nullptr || commands != nullptr);
  std::signal(SIGINT, on_hardware_signal);
  std::signal(SIGTERM, on_hardware_signal);
  console.set_immediate_stop(&g_immediate);
  for (std::size_t h = 0; h < 2; ++h) {
    devices::HandHardware& d = console.hardware().hand(h);
    fmt::print("  {:5s}: arm {}, wrist {} / {}, grasp {}, pedal {}\n", h == 0 ? "right" : "left",
               d.arm->name(), d.wrist[0]->name(), d.wrist[1]->name(), d.grasp->name(),
               d.pedal->name());
  }
  std::optional<session::SessionRecorder> rec;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    rec.emplace(
        fs::path(o.out) / "session.mcap", source_dir,
        record::StringMap{{"devices", "hardware"},
                          {"command", "console"},
                          {"unsafe_overrides", session::overrides_metadata(o.unsafe_overrides)}},
        /*lossless=*/false);
  }
  if (live) {
    live->accept_only({live::LiveCommandKind::kEngage, live::LiveCommandKind::kRelease,
                       live::LiveCommandKind::kDisable, live::LiveCommandKind::kEstop},
                      "the adapters and their scale are on the follower");
    if (rec) rec->attach_live(live->server());
    live->start();
  }
  std::unique_ptr<ConsoleDdsLink> dds;
  if (o.use_dds) {
    dds = open_console_dds(o.dds, rec ? &*rec : nullptr, o.dds_wait_s);
    if (!dds) {
      fmt::print(stderr, "openmaster console: no follower matched within {} s\n", o.dds_wait_s);
      return 3;
    }
  }
  try {
    for (const std::string& line : console.start()) fmt::print("  preflight: {}\n", line);
  } catch (const std::exception& e) {
    fmt::print(stderr, "console: refused to start: {}\n", e.what());
    return 3;
  }
  fmt::print("console: hands on, outputs ramping in over {:.1f} s\n", o.config.ramp_s);
  std::fflush(stdout);
  if (o.rt_priority > 0) core::set_realtime_priority("openmaster console", o.rt_priority);

  std::array<session::ConsoleHandRecord, 2> record{session::ConsoleHandRecord(0),
                                                   session::ConsoleHandRecord(1)};
  const Keyboard keys;
  StatusView view(::isatty(STDOUT_FILENO) != 0);
  ConsoleView snapshot;
  bool estop = false;
  const auto inject_ns = static_cast<int64_t>(o.inject_exception_after_s * 1e9);
  int64_t first_cycle_ns = -1;
  const auto on_cycle = [&](int64_t now) {
    if (first_cycle_ns < 0) first_cycle_ns = now;
    if (inject_ns > 0 && now - first_cycle_ns >= inject_ns) {
      throw std::runtime_error("injected by --inject-exception-after");
    }
    live::LiveCommand cmd;
    while ((live && live->poll(cmd)) || (commands && commands->poll(cmd))) {
      for (int a = 0; a < 2; ++a) {
        if (live::for_hand(cmd.side, static_cast<std::size_t>(a))) {
          (void)console.page(a)->apply(cmd.kind, now);
        }
      }
      estop = estop || cmd.kind == live::LiveCommandKind::kEstop;
    }
    if (estop || keys.estop()) {
      console.estop();  // the run ends after this cycle
      return;
    }
    for (int h = 0; h < 2; ++h) {
      const link::MasterState ms = console.side().master_state(h);
      if (dds) dds->publish(h, ms);
      if (rec) {
        record[static_cast<std::size_t>(h)].record(*rec, rec->lane(0), console.side().hand(h), ms,
                                                   now);
      }
    }
    fill_view(console, now, snapshot);
    view.offer(snapshot);
  };
  session::StopCause cause = session::StopCause::kNone;
  bool ok = true;
  try {
    cause = console.run(g_stop, o.duration_s, on_cycle);
  } catch (const std::exception& e) {
    cause = session::StopCause::kException;
    fmt::print(stderr, "console: exception in the cycle: {}\n", e.what());
    ok = false;
  }
  view.stop();
  if (dds) dds->operating_state(link::CrtkState::kDisabled);
  const std::string detail = console.stop_detail();
  fmt::print("console: stopped: {}{}\n", session::stop_cause_name(cause),
             detail.empty() ? "" : " (" + detail + ")");
  fmt::print("console: safe stop: {}\n", console.side().stop_report());
  print_run(console, dds.get());
  ok = ok && cause != session::StopCause::kFault && cause != session::StopCause::kRunaway;
  if (dds) ok = ok && dds->write_failures.load() == 0;
  dds.reset();
  if (rec) {
    const record::RecorderStats st = rec->stop();
    fmt::print("record {} messages written, {} dropped: {}\n", st.written, st.dropped(),
               rec->path().string());
    ok = ok && st.dropped() == 0;
  }
  if (live) live->stop();
  std::fflush(stdout);
  return ok ? 0 : 1;
}

}  // namespace openmaster::app
