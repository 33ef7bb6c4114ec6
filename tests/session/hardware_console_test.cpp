// The hardware console's safe start and stop against a console's emulated devices over their real
// transports (SLCAN on ptys, grasp CSV on ptys, pedal FIFOs: ConsoleEmulator), driven by faults
// injected through the emulators:
//   - a clean start ramps the outputs in over ramp_s, runs, and a stop request ends in the damped
//     hold, then every device off, exactly once (the arms' commanded torque back to zero, the
//     wrist motors off);
//   - a PiPER in another MIT band, or a joint outside its limit, is refused before any torque
//     frame reaches the arm (its MIT frame count stays 0), naming the device and what was read;
//   - a runaway during the ramp (a push on the arm) aborts to the damped hold;
//   - an exception after activation and an e-stop each leave the arms without torque, the e-stop
//     with the PiPER's e-stop frame seen by the emulated arm and the wrist motors off.

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/config.hpp"
#include "devices/emulator_console.hpp"
#include "session/hardware_console.hpp"

namespace openmaster::session {
namespace {

namespace fs = std::filesystem;

devices::DevicesConfig shipped_hardware() {
  return core::load_file<devices::DevicesConfig>(std::string(OPENMASTER_SOURCE_DIR) +
                                                 "/config/devices_hardware.yaml");
}

// The test thread at SCHED_FIFO while a rig lives: the emulators' threads, started from it,
// inherit the policy, and the console's loop runs on it — as the devices and `console
// --rt-priority` do outside a test. Time-shared on a loaded 2-core machine, the emulators' 1 kHz
// thread was preempted past the PiPER's 25 ms feedback watchdog (the arm faulted, not the code).
struct RealtimeScope {
  explicit RealtimeScope(int priority) {
    (void)pthread_getschedparam(pthread_self(), &policy, &saved);
    sched_param p{};
    p.sched_priority = priority;
    ok = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
  }
  ~RealtimeScope() {
    if (ok) (void)pthread_setschedparam(pthread_self(), policy, &saved);
  }
  RealtimeScope(const RealtimeScope&) = delete;
  RealtimeScope& operator=(const RealtimeScope&) = delete;
  int policy = SCHED_OTHER;
  sched_param saved{};
  bool ok = false;
};

struct Rig {
  explicit Rig(const std::string& name, devices::ConsoleEmulatorOptions o = {})
      : rt(20),
        dir(fs::temp_directory_path() /
            ("openmaster_hwconsole_" + std::to_string(::getpid()) + "_" + name)),
        emu(shipped_hardware(), with_dir(o, dir)) {
    emu.start();
    config.devices = emu.console_config();
    config.ramp_s = 0.5;
    config.stop_hold_s = 0.1;
    // The emulated PiPERs' plants here are per-joint inertia and damping without gravity (the
    // MuJoCo rig is the plant of `--devices emulated`): with the arms' gravity compensation on,
    // its feed-forward would accelerate them (and the ramp rightly calls that a runaway). What
    // these tests check is the start and stop around the controllers, so Eq. 1's S_g and τ_b are
    // zero and the arms rest unless pushed.
    for (leader::LeaderConfig* lc : {&config.right, &config.left}) {
      lc->arm.gravity_scale.fill(0.0);
      lc->arm.bias_torque_nm.fill(0.0);
    }
  }
  static devices::ConsoleEmulatorOptions with_dir(devices::ConsoleEmulatorOptions o,
                                                  const fs::path& d) {
    fs::remove_all(d);
    o.dir = d.string();
    return o;
  }
  ~Rig() {
    emu.stop();
    fs::remove_all(dir);
  }
  RealtimeScope rt;
  fs::path dir;
  devices::ConsoleEmulator emu;
  HardwareConsoleConfig config;
};

double max_abs(const devices::ArmVector& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

// "No torque" as the arm decodes it: zero is not a code of the 12-bit MIT torque field (4095
// steps over ±16 N·m on the wire, ×4 on J1–J3), so the drives decode the zero command as half a
// step: 0.0039 N·m. The bound is that half step on J1–J3 (0.0156 N·m) plus rounding.
constexpr double kZeroTorqueNm = 0.5 * 32.0 / 4095.0 * 4.0 + 1e-9;

// The wrist stopped: no current commanded (0x81 motor stop keeps the drive's state; the e-stop
// switches it off).
bool wrist_stopped(devices::Mf4005Emulator& w) { return std::abs(w.commanded_current_a()) < 1e-9; }

TEST(HardwareConsole, StartsRampsRunsAndStopsOnceThroughTheDampedHold) {
  Rig rig("clean");
  HardwareConsole console(rig.config, OPENMASTER_SOURCE_DIR);
  const auto lines = console.start();
  ASSERT_EQ(lines.size(), 2U);
  EXPECT_NE(lines[0].find("S-V1.8-8"), std::string::npos) << lines[0];
  std::atomic<bool> stop{false};
  double t_first = -1.0, gain_first = -1.0;  // the first cycle at or after 0.1 s
  const StopCause cause = console.run(stop, 0.0, [&](int64_t now) {
    const double t = static_cast<double>(now - console.stats().run_start_ns) * 1e-9;
    if (t_first < 0.0 && t >= 0.1) {
      t_first = t;
      gain_first = console.side().hand(0).output_gain();
    }
    if (t >= 1.0) stop.store(true);
  });
  EXPECT_EQ(cause, StopCause::kSignal);
  // The ramp: the gain is the elapsed fraction of ramp_s at every cycle (read at the first cycle
  // past 0.1 s, whenever the machine woke the loop), 1 from 0.5 s on.
  ASSERT_GT(t_first, 0.0);
  EXPECT_NEAR(gain_first, std::min(1.0, t_first / 0.5), 1e-9);
  EXPECT_GE(console.stats().ramp_done_s, 0.5);
  // 200 cycles in the second, less what a loaded machine made the loop skip (counted).
  EXPECT_GE(console.stats().cycles + console.stats().overruns, 150);
  // After the stop: once, the arms without torque, the wrist motors without current.
  EXPECT_TRUE(console.stopped());
  EXPECT_EQ(console.side().deactivations(0), 1);
  EXPECT_EQ(console.side().deactivations(1), 1);
  for (std::size_t h = 0; h < 2; ++h) {
    EXPECT_LE(max_abs(rig.emu.piper(h).commanded_tau_ff_nm()), kZeroTorqueNm) << h;
    EXPECT_TRUE(wrist_stopped(rig.emu.wrist(h, 0))) << h;
    EXPECT_TRUE(wrist_stopped(rig.emu.wrist(h, 1))) << h;
    EXPECT_GT(rig.emu.piper(h).counters().mit_frames, 6U * 100U) << h;
  }
  console.stop(StopCause::kEnd);  // a second stop does nothing
  EXPECT_EQ(console.side().deactivations(0), 1);
  EXPECT_EQ(console.cause(), StopCause::kSignal);
}

TEST(HardwareConsole, AnotherFirmwareBandIsRefusedBeforeAnyTorqueFrame) {
  devices::ConsoleEmulatorOptions o;
  o.piper.firmware = "S-V1.6-3";
  Rig rig("firmware", o);
  HardwareConsole console(rig.config, OPENMASTER_SOURCE_DIR);
  try {
    (void)console.start();
    FAIL() << "started";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("piper_right: firmware S-V1.6-3 is in another MIT band than S-V1.8-8"),
              std::string::npos)
        << what;
  }
  for (std::size_t h = 0; h < 2; ++h) EXPECT_EQ(rig.emu.piper(h).counters().mit_frames, 0U);
}

TEST(HardwareConsole, AJointOutsideItsLimitIsRefusedNamingIt) {
  devices::ConsoleEmulatorOptions o;
  o.piper.q0_rad = {0.0, -0.2, -0.9, 0.0, 0.3, 0.0};  // J2 below 0 (limit 0 … 3.14 rad)
  Rig rig("limit", o);
  HardwareConsole console(rig.config, OPENMASTER_SOURCE_DIR);
  try {
    (void)console.start();
    FAIL() << "started";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("piper_right: joint 2 at -0.200 rad is outside its limits"),
              std::string::npos)
        << what;
  }
  EXPECT_EQ(rig.emu.piper(0).counters().mit_frames, 0U);
}

TEST(HardwareConsole, ARunawayDuringTheRampAbortsToTheDampedHold) {
  Rig rig("runaway");
  rig.config.ramp_s = 2.0;
  HardwareConsole console(rig.config, OPENMASTER_SOURCE_DIR);
  (void)console.start();
  std::atomic<bool> stop{false};
  int cycles = 0;
  const StopCause cause = console.run(stop, 5.0, [&](int64_t) {
    // A hard push on the right arm's first joint 0.2 s in.
    if (++cycles == 40) rig.emu.piper(0).set_external_torque({4.0, 0, 0, 0, 0, 0});
  });
  EXPECT_EQ(cause, StopCause::kRunaway);
  EXPECT_NE(console.stop_detail().find("right joint 1"), std::string::npos)
      << console.stop_detail();
  EXPECT_LT(console.stats().ramp_done_s, 0.0);  // it never finished the ramp
  EXPECT_EQ(console.side().deactivations(0), 1);
  EXPECT_LE(max_abs(rig.emu.piper(0).commanded_tau_ff_nm()), kZeroTorqueNm);
}

TEST(HardwareConsole, AnExceptionAfterActivationAndAnEStopEachStopTheArms) {
  {
    Rig rig("exception");
    {
      HardwareConsole console(rig.config, OPENMASTER_SOURCE_DIR);
      (void)console.start();
      std::atomic<bool> stop{false};
      int cycles = 0;
      EXPECT_THROW(console.run(stop, 0.0,
                               [&](int64_t) {
                                 if (++cycles == 150) throw std::runtime_error("recorder died");
                               }),
                   std::runtime_error);
      EXPECT_EQ(console.cause(), StopCause::kException);
      EXPECT_EQ(console.side().deactivations(0), 1);
    }
    for (std::size_t h = 0; h < 2; ++h) {
      EXPECT_LE(max_abs(rig.emu.piper(h).commanded_tau_ff_nm()), kZeroTorqueNm) << h;
      EXPECT_TRUE(wrist_stopped(rig.emu.wrist(h, 0))) << h;
    }
  }
  {
    Rig rig("estop");
    HardwareConsole console(rig.config, OPENMASTER_SOURCE_DIR);
    (void)console.start();
    std::atomic<bool> stop{false};
    int cycles = 0;
    (void)console.run(stop, 0.0, [&](int64_t) {
      if (++cycles == 150) console.estop();
      if (cycles == 151) stop.store(true);
    });
    EXPECT_EQ(console.cause(), StopCause::kEStop);
    for (std::size_t h = 0; h < 2; ++h) {
      EXPECT_TRUE(rig.emu.piper(h).estopped()) << h;  // 0x150 seen by the arm
      EXPECT_FALSE(rig.emu.wrist(h, 0).motor_on()) << h;
      EXPECT_FALSE(rig.emu.wrist(h, 1).motor_on()) << h;
    }
  }
}

// One pedal per hand, each on its own input-event node: pressing one engages only its hand, and a
// pedal unplugged mid-session (its node closes: EOF at the reader) releases its hand at once —
// the driver faults the device as lost and reads it as released; at the latest the clutch's stale
// window would — while the other hand stays engaged on its own pedal.
TEST(HardwareConsole, TwoPedalsDriveTheirHandsAndAnUnpluggedOneReleasesItsHand) {
  Rig rig("pedals");
  HardwareConsole console(rig.config, OPENMASTER_SOURCE_DIR);
  (void)console.start();
  std::atomic<bool> stop{false};
  struct Seen {
    bool right = false, left = false;
  };
  Seen after_right, after_both, end;  // clutch states at 0.85 s, 1.15 s and 2.3 s
  bool left_released_by_unplug = false;
  leader::ClutchFault left_fault = leader::ClutchFault::kNone;
  double left_released_at_s = -1.0;
  int step = 0;
  const auto engaged = [&](int h) { return console.side().hand(h).clutch_status().engaged; };
  const StopCause cause = console.run(stop, 0.0, [&](int64_t now) {
    const double t = static_cast<double>(now - console.stats().run_start_ns) * 1e-9;
    if (step == 0 && t >= 0.6) {
      rig.emu.pedal(0).press();  // right only
      ++step;
    } else if (step == 1 && t >= 0.85) {
      after_right = {engaged(0), engaged(1)};
      rig.emu.pedal(1).press();
      ++step;
    } else if (step == 2 && t >= 1.15) {
      after_both = {engaged(0), engaged(1)};
      rig.emu.pedal(1).unplug();  // the left pedal's cable, while pressed
      ++step;
    } else if (step == 3 && !engaged(1)) {
      left_released_by_unplug = true;
      left_released_at_s = t - 1.15;
      left_fault = console.side().hand(1).clutch_status().fault;
      ++step;
    } else if (t >= 2.3) {
      end = {engaged(0), engaged(1)};
      stop.store(true);
    }
  });
  EXPECT_EQ(cause, StopCause::kSignal);
  EXPECT_TRUE(after_right.right);
  EXPECT_FALSE(after_right.left) << "the right pedal engaged the left hand";
  EXPECT_TRUE(after_both.right);
  EXPECT_TRUE(after_both.left);
  ASSERT_TRUE(left_released_by_unplug) << "the unplugged pedal's hand stayed engaged";
  std::printf("left pedal unplugged: its hand released after %.3f s (%s), pedal %s: %s\n",
              left_released_at_s, leader::clutch_fault_name(left_fault),
              devices::device_state_name(console.hardware().hand(1).pedal->state()),
              console.hardware().hand(1).pedal->fault().what);
  // The reason: the pedal device itself is faulted as lost (EOF on its node), not merely quiet.
  const devices::EvdevPedal& pedal = *console.hardware().hand(1).pedal;
  EXPECT_EQ(pedal.state(), devices::DeviceState::kFault);
  EXPECT_NE(std::string(pedal.fault().what).find("lost"), std::string::npos) << pedal.fault().what;
  // Within the clutch's stale window (0.5 s) and a cycle or two.
  EXPECT_LE(left_released_at_s, console.side().hand(1).config().clutch.stale_after_s + 0.05);
  EXPECT_TRUE(end.right) << "the right hand lost its engagement with the left pedal";
  EXPECT_FALSE(end.left);
}

}  // namespace
}  // namespace openmaster::session
