// `openmaster console`: the console process — both hands' operator-side cycle (leader::ConsoleHand:
// arm Eq. 1, wrist law, grasp, clutch, master-state estimate) at 200 Hz on the chosen devices.
//   openmaster console --devices sim        # simulated devices on the MuJoCo leader rig
//   openmaster console --devices emulated   # the real drivers against the protocol emulators
//                                           # (virtual CAN, pty, pipe) backed by the same rig
// With sim/emulated devices the hands are moved by the seeded operator model (--scenario
// procedure|bench|clutch, --seed: the same segments and seeds as `openmaster sim`). Prints
// master-state figures at the end; --out DIR records the session (MCAP) through SessionRecorder.
// Master samples leave through a MasterSink callback (one call per hand per cycle). With
// --transport dds that sink publishes each hand's MasterState and its CRTK view (link::
// MasterStatePublisher, link::CrtkViewPublisher) and the console subscribes to the follower's
// FollowerState (counted, recorded, its longest silence reported); it then always runs paced to
// the wall clock (as --realtime). `openmaster follower` is the
// other process. DDS settings: section `dds` of --config (link::DdsConfig: loopback by default).
// --ui [ADDR:PORT] serves the live view of this side (app::LiveUi): the channels it records
// (same ids, schemas and CDR bytes), and the page's pedal commands per hand, applied at the
// start of each 200 Hz cycle through PagePedal (below): engage = the page holds the pedal down,
// release = the page lets go (the console's own pedal decides again), disable = the pedal reads
// up whatever is pressed until the next engage, estop = disabled and latched (engage refused)
// until disable. Scale and hands-on input are refused: the adapters live on the follower.

#include <fmt/core.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/units.hpp"
#include "leader/config.hpp"
#include "leader/console_hand.hpp"
#include "link/dds_transport.hpp"
#include "link/messages.hpp"
#include "openmaster/command.hpp"
#include "openmaster/follower_side.hpp"
#include "openmaster/live_ui.hpp"
#include "openmaster/session_recorder.hpp"
#include "openmaster/sim_session.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_msgs.hpp"
#include "sim/emulated_rig.hpp"
#include "sim/leader_oracle.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_console {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

constexpr int64_t kCyclePeriodNs = 5'000'000;  // 200 Hz

std::atomic<bool> g_stop{false};
extern "C" void on_console_signal(int /*sig*/) { g_stop.store(true); }

// A hand's clutch pedal as the live page sees it: the device's own transitions pass through
// until the page takes the pedal (held or up); a change of who decides is one edge, stamped at
// the command. Runs on the console cycle's thread (the ConsoleHand polls it); never allocates.
class PagePedal final : public devices::ClutchPedal {
 public:
  enum class Mode : uint8_t { kDevice, kHeld, kUp };
  explicit PagePedal(devices::ClutchPedal& device) : device_(device) {}
  const char* name() const noexcept override { return device_.name(); }
  void configure() override { device_.configure(); }
  void activate() override {
    device_.activate();
    device_level_ = device_.pressed();
  }
  void deactivate() noexcept override { device_.deactivate(); }
  [[nodiscard]] devices::DeviceState state() const noexcept override { return device_.state(); }
  [[nodiscard]] devices::Fault fault() const noexcept override { return device_.fault(); }
  bool clear_fault() noexcept override { return device_.clear_fault(); }
  [[nodiscard]] bool pressed() const noexcept override { return level_; }
  [[nodiscard]] bool poll(devices::PedalEvent& out) noexcept override {
    devices::PedalEvent e;
    while (device_.poll(e)) {
      device_level_ = e.pressed;
      if (mode_ == Mode::kDevice && e.pressed != level_) {
        level_ = e.pressed;
        out = e;
        return true;
      }
    }
    const bool want = mode_ == Mode::kHeld ? true : mode_ == Mode::kUp ? false : device_level_;
    if (want == level_) return false;
    level_ = want;
    out = devices::PedalEvent{mode_ns_, want};
    return true;
  }
  void set_mode(Mode mode, int64_t now_ns) noexcept {
    mode_ = mode;
    mode_ns_ = now_ns;
  }
  [[nodiscard]] Mode mode() const noexcept { return mode_; }

 private:
  devices::ClutchPedal& device_;
  Mode mode_ = Mode::kDevice;
  int64_t mode_ns_ = 0;
  bool device_level_ = false;  // the device's level, from its own transitions
  bool level_ = false;         // the level reported to the hand
};

// Page commands applied on the console, per hand.
struct PageHandStats {
  uint64_t engage = 0, release = 0, disable = 0, estop = 0;
  uint64_t refused_estopped = 0;  // engage while the e-stop is latched
  bool estopped = false;
};

enum class ConsoleDevicesKind { kSim, kEmulated };
enum class ArmCalibrationSource { kOracle, kConfig };

// Everything `--config FILE` may set (every section optional).
struct ConsoleRunConfig {
  sim::SimConsoleConfig console;   // rig, scheduler, grasp sensor model
  devices::DevicesConfig devices;  // drivers (emulated: config/devices_emulated.yaml by default)
  leader::LeaderConfig right = leader::default_leader_config(leader::Side::kRight);
  leader::LeaderConfig left = leader::default_leader_config(leader::Side::kLeft);
  sim::OperatorConfig operator_model;
  ArmCalibrationSource calibration = ArmCalibrationSource::kOracle;  // Eq. 1 S_g, τ_b
  std::string piper_firmware = "S-V1.8-8";                           // emulated PiPERs
  double bench_segment_s = 40.0;  // bench scenario: length of each motion when no --duration
  link::DdsConfig dds;            // --transport dds
  template <class V>
  void visit(V& v) {
    v("console", console);
    v("devices", devices);
    v("right", right);
    v("left", left);
    v("operator", operator_model);
    v.choice(
        "calibration", calibration,
        {{"oracle", ArmCalibrationSource::kOracle}, {"config", ArmCalibrationSource::kConfig}});
    v("piper_firmware", piper_firmware);
    v("bench_segment_s", bench_segment_s);
    v("dds", dds);
  }
};

// Called once per hand per cycle with the new sample (the cycle's thread; must not block).
using MasterSink =
    std::function<void(int hand, const leader::MasterSample& sample, int64_t now_ns)>;

struct HandFigures {
  int64_t samples = 0;
  int64_t valid = 0, wrist_ok = 0, grasp_ok = 0, arm_ok = 0, engaged = 0;
  double path_m = 0.0;
  double est_err_sq = 0.0;  // |p_est − p_true|², m² (simulated rig only)
  double est_err_max = 0.0;
  double grasp_min = 1e9, grasp_max = -1e9;
  uint32_t transitions = 0;
  std::array<double, 3> last{};
  bool have_last = false;
};

enum class ConsoleScenario { kProcedure, kBench, kClutch };

struct ConsoleRunOptions {
  ConsoleDevicesKind devices = ConsoleDevicesKind::kEmulated;
  ConsoleScenario scenario = ConsoleScenario::kProcedure;
  uint64_t seed = 0;  // 0: the config's seeds as they are
  double duration_s = 30.0;
  bool realtime = false;
  std::string out;
  bool dds = false;         // --transport dds
  double dds_wait_s = 0.0;  // wait this long for a follower to match before starting
  int rt_priority = 0;      // SCHED_FIFO priority of the cycle and the DDS threads (0: off)
  app::LiveUiOptions ui;    // --ui
  ConsoleRunConfig config;
};

// The console's end of the DDS link: per hand a MasterState publisher, its CRTK view and a
// FollowerState subscriber (received on CycloneDDS's thread, recorded on lane 1).
struct ConsoleDdsLink {
  std::unique_ptr<link::DdsParticipant> participant;
  std::array<std::unique_ptr<link::MasterStatePublisher>, 2> master;
  std::array<std::unique_ptr<link::CrtkViewPublisher>, 2> view;
  std::array<std::unique_ptr<link::FollowerStateSubscriber>, 2> follower;
  std::array<std::atomic<int64_t>, 2> follower_last_rx_ns{};
  std::array<std::atomic<int64_t>, 2> follower_max_gap_ns{};
  std::array<std::atomic<uint64_t>, 2> follower_received{};
  std::array<std::atomic<uint8_t>, 2> follower_state{};
  std::atomic<uint64_t> write_failures{0};
  std::mutex record_mutex;  // both hands' callbacks may run on different DDS threads: one lane
};

std::array<leader::LeaderConfig, 2> leader_configs(const ConsoleRunConfig& cfg,
                                                   const sim::LeaderWorld& world) {
  std::array<leader::LeaderConfig, 2> out{cfg.right, cfg.left};
  for (int a = 0; a < 2; ++a) {
    auto& lc = out[static_cast<std::size_t>(a)];
    const auto& placement = world.config().arms[static_cast<std::size_t>(a)];
    lc.placement.base_xyz_m = placement.base_xyz_m;
    lc.placement.base_rpy_rad = placement.base_rpy_rad;
    lc.model = world.config().chain;  // the controller's model is the rig's nominal model
    if (cfg.calibration == ArmCalibrationSource::kOracle) {
      const sim::ArmCalibration cal = sim::oracle_arm_calibration(world, a, placement.q0_rad);
      lc.arm.gravity_scale = cal.gravity_scale;
      lc.arm.bias_torque_nm = cal.bias_torque_nm;
      // Grasp: the rig's AS5600 reads zero_deg at lever open and turns sign·gear per lever degree.
      const sim::SimGraspConfig& g = cfg.console.grasp;
      lc.grasp.sign = g.sign;
      lc.grasp.open_deg = g.sign * g.zero_deg[static_cast<std::size_t>(a)];
      lc.grasp.closed_deg = lc.grasp.open_deg + g.gear_ratio * cfg.operator_model.lever_travel_deg;
    }
  }
  return out;
}

record::ros::JointState joint_state(const char* frame) {
  record::ros::JointState js;
  for (int i = 0; i < 8; ++i) js.name.push_back(fmt::format("q{}", i + 1));
  js.position.assign(8, 0.0);
  js.velocity.assign(8, 0.0);
  js.effort.assign(8, 0.0);
  js.header.frame_id = frame;
  return js;
}

int run_console(const ConsoleRunOptions& o, const MasterSink& sink) {
  ConsoleRunConfig cfg = o.config;
  if (o.realtime) cfg.console.scheduler.pacing = sim::Pacing::kWallClock;
  const std::string source_dir = OPENMASTER_SOURCE_DIR;
  std::unique_ptr<app::LiveUi> live;
  if (!app::open_live_ui(o.ui, source_dir, "openmaster console", live)) return 2;
  core::SimClock clock;
  std::unique_ptr<sim::SimConsole> sim_console;
  std::unique_ptr<sim::EmulatedConsole> emu_console;
  sim::LeaderWorld* world = nullptr;
  sim::ConsoleDevices dev;
  if (o.devices == ConsoleDevicesKind::kSim) {
    cfg.console.devices = sim::DeviceBackend::kSim;
    sim_console = std::make_unique<sim::SimConsole>(cfg.console, clock, source_dir);
    world = &sim_console->world();
    dev = sim_console->devices();
  } else {
    sim::EmulatedConsoleConfig ec;
    ec.console = cfg.console;
    ec.devices = cfg.devices;
    ec.devices.backend = devices::DeviceBackend::kEmulated;
    ec.piper_firmware = cfg.piper_firmware;
    emu_console = std::make_unique<sim::EmulatedConsole>(ec, clock, source_dir);
    world = &emu_console->world();
    dev = emu_console->devices();
  }
  sim::LockstepScheduler scheduler(clock, cfg.console.scheduler);
  // Operator segments: bench and clutch are `openmaster sim`'s plan (scripts, seeds, lengths);
  // procedure runs the configured script for the whole session. --seed 0 keeps the config's seed.
  std::vector<app::OperatorSegment> plan;
  if (o.scenario == ConsoleScenario::kProcedure) {
    app::OperatorSegment p{"procedure", cfg.operator_model};
    p.config.duration_s = std::max(cfg.operator_model.duration_s, o.duration_s);
    if (o.seed != 0) p.config.seed = o.seed * 1000;
    plan.push_back(p);
  } else {
    plan = app::plan_operator_segments(
        o.scenario == ConsoleScenario::kBench ? app::Scenario::kBench : app::Scenario::kClutch,
        o.duration_s, o.seed, cfg.operator_model, o.duration_s / 4.0);
    if (o.seed == 0) {
      for (auto& p : plan) p.config.seed = cfg.operator_model.seed;
    }
  }
  std::vector<std::unique_ptr<sim::OperatorModel>> ops;
  std::vector<int64_t> segment_start_ns;
  int64_t planned_ns = 0;
  for (const auto& p : plan) {
    ops.push_back(std::make_unique<sim::OperatorModel>(*world, p.config));
    segment_start_ns.push_back(planned_ns);
    planned_ns += core::s_to_ns(p.config.duration_s);
  }
  std::size_t current = 0;
  const int64_t session_start_ns = clock.now_ns();
  // Operator first: it sets this tick's rig inputs.
  scheduler.add_node("operator", 0, [&](int64_t now) {
    while (current + 1 < ops.size() && now - session_start_ns >= segment_start_ns[current + 1]) {
      ++current;
      ops[current]->start(now);
    }
    ops[current]->update(now);
  });
  if (sim_console) sim_console->attach(scheduler);
  if (emu_console) emu_console->attach(scheduler);

  const auto lc = leader_configs(cfg, *world);
  std::vector<std::unique_ptr<leader::ConsoleHand>> hands;
  std::array<std::unique_ptr<PagePedal>, 2> page_pedal;
  for (std::size_t a = 0; a < 2; ++a) {
    devices::ClutchPedal* pedal = dev.pedal[a];
    if (o.ui.enabled) {
      page_pedal[a] = std::make_unique<PagePedal>(*dev.pedal[a]);
      pedal = page_pedal[a].get();
    }
    hands.push_back(std::make_unique<leader::ConsoleHand>(
        lc[a], source_dir,
        leader::ConsoleHandDevices{
            dev.arm[a], {dev.wrist[a][0], dev.wrist[a][1]}, dev.grasp[a], pedal}));
  }
  for (auto& h : hands) h->activate();
  for (std::size_t a = 0; a < 2; ++a) {
    fmt::print("  {:5s}: arm {}, wrist {} / {}, grasp {}, pedal {}\n", a == 0 ? "right" : "left",
               dev.arm[a]->name(), dev.wrist[a][0]->name(), dev.wrist[a][1]->name(),
               dev.grasp[a]->name(), dev.pedal[a]->name());
  }
  if (emu_console) {
    for (int a = 0; a < 2; ++a) {
      const auto& fw = emu_console->arm(a).firmware();
      fmt::print("  {:5s}: PiPER firmware S-V{}.{}-{} read over 0x4AF\n", a == 0 ? "right" : "left",
                 fw.major, fw.minor, fw.build);
    }
  }

  std::optional<app::SessionRecorder> rec;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    rec.emplace(
        fs::path(o.out) / "session.mcap", source_dir,
        record::StringMap{{"devices", o.devices == ConsoleDevicesKind::kSim ? "sim" : "emulated"},
                          {"command", "console"}},
        /*lossless=*/!o.realtime);
  }
  if (live) {
    live->accept_only({record::LiveCommandKind::kEngage, record::LiveCommandKind::kRelease,
                       record::LiveCommandKind::kDisable, record::LiveCommandKind::kEstop},
                      "the adapters and their scale are on the follower; hands-on input is "
                      "`openmaster sim --scenario hands-on`");
    rec->attach_live(live->server());  // before any producer (the cycle, DDS callbacks) runs
    live->start();
    std::signal(SIGINT, on_console_signal);
    std::signal(SIGTERM, on_console_signal);
  }
  std::array<PageHandStats, 2> page{};
  // Page commands, at the start of a cycle (before the hands read their pedals).
  auto apply_live = [&](int64_t now) {
    record::LiveCommand cmd;
    while (live && live->poll(cmd)) {
      for (std::size_t a = 0; a < 2; ++a) {
        if (!record::for_hand(cmd.side, a)) continue;
        PagePedal& pedal = *page_pedal[a];
        PageHandStats& st = page[a];
        switch (cmd.kind) {
          case record::LiveCommandKind::kEngage:
            if (st.estopped) {
              ++st.refused_estopped;
              break;
            }
            ++st.engage;
            pedal.set_mode(PagePedal::Mode::kHeld, now);
            break;
          case record::LiveCommandKind::kRelease:
            ++st.release;
            if (pedal.mode() == PagePedal::Mode::kHeld) {
              pedal.set_mode(PagePedal::Mode::kDevice, now);
            }
            break;
          case record::LiveCommandKind::kDisable:
            ++st.disable;
            st.estopped = false;
            pedal.set_mode(PagePedal::Mode::kUp, now);
            break;
          case record::LiveCommandKind::kEstop:
            ++st.estop;
            st.estopped = true;
            pedal.set_mode(PagePedal::Mode::kUp, now);
            break;
          case record::LiveCommandKind::kScale:
          case record::LiveCommandKind::kHand:
            break;  // refused by LiveUi::accept_only before they reach the ring
        }
      }
    }
  };
  std::array<record::ros::JointState, 2> js{joint_state("right_base"), joint_state("left_base")};

  std::unique_ptr<ConsoleDdsLink> dds;
  if (o.dds) {
    dds = std::make_unique<ConsoleDdsLink>();
    dds->participant = std::make_unique<link::DdsParticipant>(cfg.dds);
    for (std::size_t a = 0; a < 2; ++a) {
      const link::Side side = a == 0 ? link::Side::kRight : link::Side::kLeft;
      dds->master[a] = std::make_unique<link::MasterStatePublisher>(*dds->participant, side);
      dds->view[a] = std::make_unique<link::CrtkViewPublisher>(*dds->participant, side);
      ConsoleDdsLink* d = dds.get();
      app::SessionRecorder* r = rec ? &*rec : nullptr;
      dds->follower[a] = std::make_unique<link::FollowerStateSubscriber>(
          *dds->participant, side,
          [d, r, a](const link::FollowerState& fs, const link::ReceiveInfo& info) {
            const int64_t last = d->follower_last_rx_ns[a].exchange(info.receive_ns);
            if (last > 0 && info.receive_ns - last > d->follower_max_gap_ns[a].load()) {
              d->follower_max_gap_ns[a].store(info.receive_ns - last);
            }
            d->follower_received[a].fetch_add(1);
            d->follower_state[a].store(static_cast<uint8_t>(fs.state));
            if (r != nullptr) {
              const std::lock_guard lock(d->record_mutex);
              r->push(r->lane(1), r->channels(static_cast<int>(a)).follower_state, fs.seq,
                      info.receive_ns, info.receive_ns, fs);
            }
          },
          [side](const link::SampleDrop& drop) {
            fmt::print(stderr, "console: {} follower_state dropped: {} ({})\n",
                       link::side_name(side), link::drop_reason_name(drop.reason), drop.field);
          });
    }
    fmt::print("  dds: domain {}, {} and {} (+ CRTK view), interface {}\n",
               dds->participant->domain_id(), dds->master[0]->topic(), dds->master[1]->topic(),
               cfg.dds.network_interface.empty() ? "(any)" : cfg.dds.network_interface);
    if (o.dds_wait_s > 0.0) {
      const auto timeout = static_cast<int64_t>(o.dds_wait_s * 1e9);
      if (!dds->master[0]->wait_for_subscribers(1, timeout) ||
          !dds->master[1]->wait_for_subscribers(1, timeout)) {
        fmt::print(stderr, "openmaster console: no follower matched within {} s\n", o.dds_wait_s);
        return 3;
      }
      // Matching our writers does not yet mean the readers know them: let discovery settle.
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      fmt::print("  dds: follower matched on both hands\n");
    }
    for (auto& v : dds->view) {
      (void)v->publish_operating_state(link::CrtkState::kEnabled, true, false,
                                       link::ros_time_now_ns());
    }
    std::fflush(stdout);
  }
  auto publish_dds = [&](std::size_t a, const leader::MasterSample& s) {
    link::MasterState ms;
    leader::to_master_state(s, ms);
    const bool ok =
        dds->master[a]->publish(ms) && dds->view[a]->publish(ms, link::ros_time_now_ns());
    if (!ok) dds->write_failures.fetch_add(1, std::memory_order_relaxed);
  };

  std::array<HandFigures, 2> fig{};
  int64_t missed_deadlines = 0;
  int64_t last_cycle = -1;
  const int64_t t0 = clock.now_ns();
  ops[0]->start(t0);
  scheduler.add_node("console", kCyclePeriodNs, [&](int64_t now) {
    if (last_cycle >= 0 && now - last_cycle != kCyclePeriodNs) ++missed_deadlines;
    last_cycle = now;
    apply_live(now);
    for (std::size_t a = 0; a < 2; ++a) {
      leader::ConsoleHand& hand = *hands[a];
      const leader::MasterSample& s = hand.cycle(now);
      if (sink) sink(static_cast<int>(a), s, now);
      if (dds) publish_dds(a, s);
      HandFigures& f = fig[a];
      ++f.samples;
      namespace sf = leader::sample_flags;
      f.valid += (s.flags & sf::kValid) != 0;
      f.wrist_ok += (s.flags & sf::kWristOk) != 0;
      f.grasp_ok += (s.flags & sf::kGraspOk) != 0;
      f.arm_ok += (s.flags & sf::kArmOk) != 0;
      f.engaged += s.clutch != 0;
      if (f.have_last) {
        double d2 = 0.0;
        for (std::size_t i = 0; i < 3; ++i) {
          const double d = s.position_W_m[i] - f.last[i];
          d2 += d * d;
        }
        f.path_m += std::sqrt(d2);
      }
      f.last = s.position_W_m;
      f.have_last = true;
      const core::Vec3 truth = world->X_WT(static_cast<int>(a)).translation();
      const double err = (hand.X_WT().translation() - truth).norm();
      f.est_err_sq += err * err;
      f.est_err_max = std::max(f.est_err_max, err);
      f.grasp_min = std::min(f.grasp_min, s.grasp);
      f.grasp_max = std::max(f.grasp_max, s.grasp);
      f.transitions = hand.clutch_status().transitions;
      if (rec) {
        link::MasterState ms;
        leader::to_master_state(s, ms);
        const app::HandChannels& ch = rec->channels(static_cast<int>(a));
        record::RecordLane& lane = rec->lane(0);
        rec->push(lane, ch.master, ms.seq, now, now, ms);
        auto& j = js[a];
        j.header.stamp = record::ros::Time::from_ns(now);
        const auto& fb = hand.arm_feedback();
        for (std::size_t i = 0; i < 6; ++i) {
          j.position[i] = fb.q_rad[i];
          j.velocity[i] = fb.qd_rad_s[i];
          j.effort[i] = hand.arm_command().tau_ff_nm[i];
        }
        for (std::size_t k = 0; k < 2; ++k) {
          j.position[6 + k] = hand.wrist_joint_rad()[k];
          j.velocity[6 + k] = hand.wrist_feedback(static_cast<int>(k)).velocity_rad_s;
          j.effort[6 + k] = hand.wrist_status(static_cast<int>(k)).torque_nm;
        }
        rec->push(lane, ch.leader_js, ms.seq, now, now, j);
        record::GraspStateMsg g;
        g.stamp_ns = hand.grasp_sample().stamp_ns;
        g.side = static_cast<uint8_t>(a);
        g.ok = hand.grasp_status().ok;
        g.raw_deg = hand.grasp_sample().angle_deg;
        g.unwrapped_deg = hand.grasp_status().angle_deg;
        g.grasp = hand.grasp_status().grasp;
        rec->push(lane, ch.grasp, ms.seq, now, now, g);
        record::ClutchStateMsg c;
        c.stamp_ns = now;
        c.side = static_cast<uint8_t>(a);
        c.pedal_pressed = hand.clutch_status().raw_pressed;
        c.engaged = hand.clutch_status().engaged;
        rec->push(lane, ch.clutch, ms.seq, now, now, c);
      }
    }
    if (emu_console) emu_console->account_cycle();
  });

  if (o.rt_priority > 0) app::set_realtime_priority("openmaster console", o.rt_priority);
  core::SteadyClock wall;
  const int64_t wall0 = wall.now_ns();
  if (live) {
    // In 100 ms pieces, so SIGINT/SIGTERM end a --ui session cleanly (recording closed).
    const int64_t total = core::s_to_ns(o.duration_s);
    for (int64_t done = 0; done < total && !g_stop.load(); done += 100'000'000) {
      scheduler.run_for(std::min<int64_t>(100'000'000, total - done));
    }
  } else {
    scheduler.run_for(core::s_to_ns(o.duration_s));
  }
  const double wall_s = static_cast<double>(wall.now_ns() - wall0) * 1e-9;
  for (auto& h : hands) h->deactivate();
  const double sim_s = core::ns_to_s(clock.now_ns() - t0);
  if (dds) {
    for (auto& v : dds->view) {
      (void)v->publish_operating_state(link::CrtkState::kDisabled, true, false,
                                       link::ros_time_now_ns());
    }
  }

  fmt::print(
      "\nconsole: {:.1f} s simulated in {:.1f} s wall ({:.1f}x real time), {} devices, "
      "missed deadlines {}\n",
      sim_s, wall_s, wall_s > 0 ? sim_s / wall_s : 0.0,
      o.devices == ConsoleDevicesKind::kSim ? "sim" : "emulated", missed_deadlines);
  fmt::print(
      "{:5s}  {:>7s}  {:>6s}  {:>6s}  {:>6s}  {:>6s}  {:>7s}  {:>7s}  {:>9s}  {:>9s}  {:>11s}\n",
      "hand", "samples", "valid", "arm", "wrist", "grasp", "engaged", "clutch", "path m",
      "est RMS mm", "grasp range");
  for (std::size_t a = 0; a < 2; ++a) {
    const HandFigures& f = fig[a];
    const double n = static_cast<double>(std::max<int64_t>(1, f.samples));
    fmt::print(
        "{:5s}  {:7d}  {:5.1f}%  {:5.1f}%  {:5.1f}%  {:5.1f}%  {:6.1f}%  {:7d}  {:9.3f}  "
        "{:10.3f}  {:.2f}…{:.2f}\n",
        a == 0 ? "right" : "left", f.samples, 100.0 * f.valid / n, 100.0 * f.arm_ok / n,
        100.0 * f.wrist_ok / n, 100.0 * f.grasp_ok / n, 100.0 * f.engaged / n, f.transitions,
        f.path_m, std::sqrt(f.est_err_sq / n) * 1e3, f.grasp_min, f.grasp_max);
  }
  bool ok = missed_deadlines == 0;
  if (emu_console) {
    const sim::EmulatedLinkStats& s = emu_console->link_stats();
    fmt::print(
        "link   PiPER frames {} sent / {} decoded, MF4005 replies {} / {}, grasp lines {} / "
        "{} parsed ({} garbage), pedal edges {}, short cycles {}, missed {}\n",
        s.arm_frames_sent, s.arm_frames_decoded, s.wrist_replies_sent, s.wrist_replies_decoded,
        s.grasp_lines, s.grasp_samples, s.grasp_garbage, s.pedal_edges,
        s.arm_short_cycles + s.wrist_short_cycles, s.missed());
    ok = ok && s.missed() == 0;
  }
  if (dds) {
    for (std::size_t a = 0; a < 2; ++a) {
      const auto st = dds->follower[a]->stats();
      fmt::print(
          "dds    {}: {} master states published, follower_state {} received ({} dropped), "
          "longest silence {:.1f} ms, last state {}\n",
          a == 0 ? "right" : "left", fig[a].samples, dds->follower_received[a].load(), st.dropped,
          static_cast<double>(dds->follower_max_gap_ns[a].load()) * 1e-6,
          link::adapter_state_name(static_cast<link::AdapterState>(dds->follower_state[a].load())));
    }
    fmt::print("dds    write failures {}\n", dds->write_failures.load());
    ok = ok && dds->write_failures.load() == 0;
    for (auto& f : dds->follower) f.reset();  // no callback after this
  }
  if (live) {
    fmt::print("{}\n", live->summary_line());
    for (std::size_t a = 0; a < 2; ++a) {
      const PageHandStats& p = page[a];
      fmt::print(
          "page   {}: engage {}, release {}, disable {}, estop {}, engage refused (e-stopped) {}, "
          "pedal {}\n",
          a == 0 ? "right" : "left", p.engage, p.release, p.disable, p.estop, p.refused_estopped,
          p.estopped                                        ? "e-stopped"
          : page_pedal[a]->mode() == PagePedal::Mode::kHeld ? "held by the page"
          : page_pedal[a]->mode() == PagePedal::Mode::kUp   ? "disabled by the page"
                                                            : "the console's");
    }
  }
  if (rec) {
    const record::RecorderStats st = rec->stop();
    fmt::print("record {} messages written, {} dropped: {}\n", st.written, st.dropped(),
               rec->path().string());
    ok = ok && st.dropped() == 0;
  }
  if (live) live->stop();
  return ok ? 0 : 1;
}

void setup(CLI::App& app) {
  struct Args {
    std::string devices = "emulated";
    std::string config;
    double duration_s = 30.0;
    std::string out;
    bool realtime = false;
    bool dump_config = false;
    std::string scenario = "procedure";
    uint64_t seed = 0;
    std::string transport = "none";
    double dds_wait_s = 0.0;
    int domain = -2;
    std::string ns;
    int rt_priority = 0;
    app::LiveUiOptions ui;
  };
  auto args = std::make_shared<Args>();
  app.add_option("--devices", args->devices,
                 "sim: simulated devices; emulated: real drivers against the protocol emulators")
      ->check(CLI::IsMember({"sim", "emulated"}))
      ->capture_default_str();
  app.add_option("--config", args->config, "YAML overrides (see --dump-config)");
  app.add_option("--duration", args->duration_s, "simulated seconds")->capture_default_str();
  app.add_option("--out", args->out, "record the session to DIR/session.mcap");
  app.add_flag("--realtime", args->realtime, "pace to wall clock (default: as fast as possible)");
  app.add_flag("--dump-config", args->dump_config, "print the effective configuration and exit");
  app.add_option("--scenario", args->scenario,
                 "operator script: procedure, or the `openmaster sim` bench/clutch segments")
      ->check(CLI::IsMember({"procedure", "bench", "clutch"}))
      ->capture_default_str();
  app.add_option("--seed", args->seed,
                 "seed of the simulated rig and operator (as `openmaster sim`; 0: config's)")
      ->capture_default_str();
  app.add_option("--transport", args->transport,
                 "none, or dds: publish MasterState + CRTK view, receive FollowerState")
      ->check(CLI::IsMember({"none", "dds"}))
      ->capture_default_str();
  app.add_option("--dds-wait", args->dds_wait_s,
                 "with dds: wait up to S s for a follower to match before starting (0: don't)");
  app.add_option("--domain", args->domain, "DDS domain (default: dds.domain_id / ROS_DOMAIN_ID)");
  app.add_option("--namespace", args->ns, "DDS topic namespace (default: dds.topic_namespace)");
  app.add_option("--rt-priority", args->rt_priority,
                 "SCHED_FIFO priority of the 200 Hz cycle and CycloneDDS's threads (0: off)")
      ->check(CLI::Range(0, 99));
  CLI::Option* ui = app::add_live_ui_options(app, args->ui);
  app.callback([args, ui] {
    app::finish_live_ui_options(ui, args->ui);
    ConsoleRunOptions o;
    o.devices = args->devices == "sim" ? ConsoleDevicesKind::kSim : ConsoleDevicesKind::kEmulated;
    o.duration_s = args->duration_s;
    o.out = args->out;
    o.realtime = args->realtime;
    core::apply_file(o.config.devices,
                     std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_emulated.yaml");
    o.config.operator_model.script = sim::OperatorScript::kProcedure;
    if (!args->config.empty()) core::apply_file(o.config, args->config);
    o.scenario = args->scenario == "bench"    ? ConsoleScenario::kBench
                 : args->scenario == "clutch" ? ConsoleScenario::kClutch
                                              : ConsoleScenario::kProcedure;
    o.seed = args->seed;
    if (o.seed != 0) o.config.console.world.truth.seed = o.seed;
    o.dds = args->transport == "dds";
    // The other end (the follower) runs in real time: over DDS the console is always paced.
    if (o.dds) o.realtime = true;
    o.dds_wait_s = args->dds_wait_s;
    if (args->domain != -2) o.config.dds.domain_id = args->domain;
    if (!args->ns.empty()) o.config.dds.topic_namespace = args->ns;
    o.rt_priority = args->rt_priority;
    if (o.rt_priority > 0) o.config.dds.realtime_priority = o.rt_priority;
    o.ui = args->ui;
    if (o.ui.enabled) {
      o.realtime = true;  // a person watches: paced to the wall clock
      if (o.out.empty()) o.out = app::default_ui_out_dir("console").string();
    }
    if (args->dump_config) {
      fmt::print("{}", core::to_yaml(o.config));
      return;
    }
    if (!(o.duration_s > 0.0)) {
      fmt::print(stderr, "openmaster console: --duration must be > 0 s, got {}\n", o.duration_s);
      throw cli::ExitCode{2};
    }
    fmt::print("OpenMaster console: {} devices, {:.1f} s simulated, seeded operator model\n",
               args->devices, o.duration_s);
    const int code = run_console(o, MasterSink{});
    if (code != 0) throw cli::ExitCode{code};
  });
}

const openmaster::cli::Registration reg{
    "console", "run both hands' 200 Hz console cycle on simulated or emulated devices", &setup};

}  // namespace
}  // namespace openmaster::cmd_console
