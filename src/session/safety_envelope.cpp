#include "session/safety_envelope.hpp"

#include <fmt/core.h>

#include <cstdio>
#include <set>

#include "devices/devices_config.hpp"
#include "follower/endpoint.hpp"
#include "follower/follower_config.hpp"
#include "leader/config.hpp"
#include "session/hardware_console.hpp"

namespace openmaster::session {

namespace {

// Shared reasons (the same limit appears in the controller's and the driver's config).
const char* const kPiperJ13 =
    "the PiPER's MIT torque field spans ±8 N·m on J1–J3 (firmware S-V1.8-3 and later); a wider "
    "clamp lets Eq. 1 ask for torque the encoding cannot carry";
const char* const kPiperJ46 =
    "the PiPER's MIT torque field spans ≈ ±6.51 N·m on J4–J6 (c ≈ 0.813); a wider clamp lets "
    "Eq. 1 ask for torque the encoding cannot carry";
const char* const kPiperSrc = "hardware-protocols §1.4";
const char* const kWristLimit =
    "paper: 1.5 A per wrist axis; the MF4005 does not limit its iq command (0xA1), so this host "
    "clamp is the only limit, and the thermal model is fitted for 1.5 A";
const char* const kWristSrc = "paper §III-C; hardware-protocols §3.2";
const char* const kStale200 =
    "feedback older than 10 periods at 200 Hz drives the controller on a posture the joint may "
    "have left; the drives have no command watchdog of their own";

std::vector<core::Bound> piper_torque(const std::string& key) {
  std::vector<core::Bound> b;
  for (int j = 0; j < 6; ++j) {
    b.push_back({key + "[" + std::to_string(j) + "]", 0.0, j < 3 ? 8.0 : 6.51, "N·m",
                 j < 3 ? kPiperJ13 : kPiperJ46, kPiperSrc});
  }
  return b;
}

void add_leader(core::Envelope& e) {
  std::vector<core::Bound> arm = piper_torque("torque_limit_nm");
  arm.insert(
      arm.end(),
      {{"stale_after_s", 0.005, 0.05, "s", kStale200,
        "paper §III (200 Hz); hardware-protocols §1.8"},
       {"gravity_hold_s", 0.0, 0.1, "s",
        "a gravity torque held longer than 20 cycles pushes an arm that is no longer measured",
        "paper Eq. 1 (200 Hz)"},
       {"recover_after_s", 0.02, 1.0, "s",
        "leaving the damped hold on fewer than 4 cycles of valid feedback re-applies torque on a "
        "flickering link",
        "paper §III (200 Hz)"},
       {"max_velocity_rad_s", 0.5, 10.0, "rad/s",
        "the PiPER joints are rated 5 rad/s; a reading above twice that is a sensor fault and must "
        "not feed B·q̇",
        "hardware-protocols §2.1 (URDF velocity 5)"},
       {"require_enabled", 1.0, 1.0, "bool",
        "feedback of a joint whose driver is not enabled must not count as valid",
        "hardware-protocols §1.5.4 (driver enabled bit)"}});
  e.add<leader::ArmControlConfig>("leader::ArmControlConfig", std::move(arm));
  e.add<leader::WristConfig>(
      "leader::WristConfig",
      {{"current_limit_a", 0.01, 1.5, "A", kWristLimit, kWristSrc},
       {"current_on_a", 0.0, 1.5, "A", kWristLimit, kWristSrc},
       {"stale_after_s", 0.005, 0.05, "s", kStale200, "paper §III-C (200 Hz)"},
       {"friction_gain", 0.0, 1.0, "",
        "assistance above the break-away friction current moves a released handle by itself "
        "(friction must still stop it)",
        "paper §III-C (friction exceeded gravity at all 13 postures)"}});
  e.add<leader::ThermalConfig>(
      "leader::ThermalConfig",
      {{"cutoff_c", 30.0, 48.0, "°C",
        "paper: thermal protection at 48 °C (the case reached 52 °C in 2 min with current on)",
        "paper §III-C"},
       {"hysteresis_c", 0.5, 10.0, "°C",
        "below 0.5 °C the protection chatters on the drive's 1 °C temperature steps",
        "hardware-protocols §3.4 (temperature int8, 1 °C)"},
       {"use_reported_temperature", 1.0, 1.0, "bool",
        "the drive's measured temperature must count; the model alone is fitted, not measured",
        "paper §III-C; docs/leader.md"}});
  e.add<leader::MotionGateConfig>(
      "leader::MotionGateConfig",
      {{"ramp_in_s", 0.01, 0.5, "s",
        "faster than 2 cycles steps the wrist current when motion is detected",
        "paper §III-C (motion-gated assistance)"},
       {"ramp_out_s", 0.01, 0.5, "s",
        "assistance fading slower than 0.5 s keeps pushing a handle the operator has let go",
        "paper §III-C (output near zero at rest)"}});
  e.add<leader::GraspConfig>(
      "leader::GraspConfig",
      {{"stale_after_s", 0.006, 0.05, "s",
        "above 8 periods of the 167 Hz stream a frozen grasp angle still drives the jaw",
        "paper §III (167 Hz)"}});
  e.add<leader::ClutchConfig>(
      "leader::ClutchConfig",
      {{"stale_after_s", 0.01, 1.0, "s",
        "a pedal not heard from must release its hand within a second", "paper §III (clutch)"},
       {"debounce_s", 0.0, 0.1, "s",
        "every pedal transition changed engagement within 0.2 s; a longer debounce delays a "
        "release",
        "paper §IV (101 transitions, each within 0.2 s)"}});
}

void add_follower(core::Envelope& e) {
  const char* const scale_why =
      "motion scaling must not amplify: above 1 the instrument tip moves more than the hand";
  e.add<follower::AdapterConfig>(
      "follower::AdapterConfig",
      {{"stale_timeout_s", 0.005, 0.02, "s",
        "the streams have no gap longer than 20 ms; a stream older than that is lost and the "
        "instrument must hold",
        "paper §IV (no gap > 20 ms); DESIGN §5"},
       {"max_lost_samples", 0.0, 3.0, "samples",
        "3 lost samples at 200 Hz is a 20 ms gap; more is a lost stream", "paper §IV; DESIGN §5"},
       {"max_jump_m", 0.001, 0.025, "m",
        "0.025 m in one 5 ms sample is 5 m/s of the handle, beyond surgical hand motion; a larger "
        "step is a corrupt or misordered sample",
        "paper §IV (hand speed)"},
       {"scale", 0.01, 1.0, "", scale_why, "paper §IV (s = 1/3)"},
       {"scale_min", 0.01, 1.0, "", scale_why, "paper §IV (s = 1/3)"},
       {"scale_max", 0.01, 1.0, "", scale_why, "paper §IV (s = 1/3)"}});
  e.add<follower::RcmConfig>(
      "follower::RcmConfig",
      {{"velocity_fraction", 0.05, 1.0, "",
        "above 1 the controller commands FR3 joint speeds beyond the arm's velocity envelope",
        "follower.md §1.2 (FR3 limits)"},
       {"position_margin_rad", 0.005, 0.5, "rad",
        "commanded joints must stay inside the FR3 joint limits, or the arm's own limit reflex "
        "stops it mid-procedure",
        "follower.md §1.2 (FR3 limits)"}});
}

// The external endpoints' holds (issue 21): the same 20 ms as the master-state streams.
void add_endpoints(core::Envelope& e) {
  const char* const stale_why =
      "the endpoint's feedback must hold the arm within 20 ms of its last valid sample, as a "
      "stale master stream does; older feedback closes the loop on a pose the arm may have left";
  const char* const stale_src = "issue 21 (holds within 20 ms); paper §IV (no gap > 20 ms)";
  e.add<follower::Ros2JointConfig>(
      "follower::Ros2JointConfig",
      {{"feedback_timeout_s", 0.002, 0.02, "s", stale_why, stale_src},
       {"divergence_max_rad", 0.001, 0.2, "rad",
        "a joint 0.2 rad (11°) from its command puts the instrument tip centimetres from the "
        "target before the arm holds: the robot is not following",
        "issue 21 (divergence hold)"},
       {"frozen_command_rad", 0.0002, 0.01, "rad",
        "a frozen arm (a driver still publishing its last joints) must be caught while the "
        "command has moved at most 0.01 rad",
        "issue 21 (frozen-arm hold)"}});
  e.add<follower::CrtkConfig>(
      "follower::CrtkConfig",
      {{"feedback_timeout_s", 0.002, 0.02, "s", stale_why, stale_src},
       {"frozen_command_m", 0.0001, 0.002, "m",
        "a frozen arm (measured_cp still published, unchanged) must be caught while the target "
        "has moved at most 2 mm",
        "issue 21 (frozen-arm hold)"}});
}

// Host absence discounted by the drivers' watchdogs (host_absence.hpp).
const char* const kHostGap =
    "a gap between two reads beyond this is the host's own stall, not the device's silence; above "
    "20 ms (4 periods) a host that keeps missing slots hides up to that much silence per read "
    "from the watchdog";
const char* const kHostGapSrc = "issue 20 (stall ride-through; 200 Hz, 5 ms periods)";

void add_devices(core::Envelope& e) {
  std::vector<core::Bound> piper = piper_torque("torque_limit_nm");
  piper.insert(piper.end(),
               {{"feedback_timeout_ms", 5.0, 50.0, "ms",
                 "joint feedback (200 Hz) silent for 10 periods is a lost arm; the PiPER has no "
                 "watchdog on MIT frames",
                 "hardware-protocols §1.5.6, §1.8"},
                {"status_timeout_ms", 5.0, 100.0, "ms",
                 "the 0x2A1 status (200 Hz) carries the e-stop and collision bits",
                 "hardware-protocols §1.5.1, §1.5.6"},
                {"low_speed_timeout_ms", 25.0, 500.0, "ms",
                 "0x261–0x266 (~40 Hz) carries the driver temperatures and enabled bits",
                 "hardware-protocols §1.5.4, §1.5.6"},
                {"host_gap_ms", 5.0, 20.0, "ms", kHostGap, kHostGapSrc}});
  e.add<devices::PiperConfig>("devices::PiperConfig", std::move(piper));
  e.add<devices::Mf4005Config>(
      "devices::Mf4005Config",
      {{"current_limit_a", 0.01, 1.5, "A", kWristLimit, kWristSrc},
       {"watchdog_ms", 5.0, 50.0, "ms",
        "a drive that has not replied for 10 cycles still runs its last iq command; the host "
        "cannot rely on a drive timeout",
        "hardware-protocols §3.2, §3.3"},
       {"host_gap_ms", 5.0, 20.0, "ms", kHostGap, kHostGapSrc}});
  e.add<devices::GraspSerialConfig>(
      "devices::GraspSerialConfig",
      {{"stale_after_ms", 6.0, 50.0, "ms",
        "above 8 periods of the 167 Hz stream a frozen grasp angle still drives the jaw",
        "paper §III (167 Hz); hardware-protocols §4"}});
  e.add<devices::EvdevPedalConfig>(
      "devices::EvdevPedalConfig",
      {{"debounce_ms", 0.0, 100.0, "ms",
        "every pedal transition changed engagement within 0.2 s; a longer debounce delays a "
        "release",
        "paper §IV (101 transitions, each within 0.2 s)"}});
}

core::Envelope build() {
  core::Envelope e;
  add_leader(e);
  add_follower(e);
  add_endpoints(e);
  add_devices(e);
  e.add<HardwareConsoleConfig>(
      "session::HardwareConsoleConfig",
      {{"ramp_s", 0.5, 10.0, "s",
        "under 0.5 s the gravity compensation and wrist assistance step onto an arm nobody may be "
        "holding",
        "issue 20 item 4 (default 1.5 s)"},
       {"runaway_rad_s", 0.1, 3.0, "rad/s",
        "above 3 rad/s a runaway during the ramp is caught too late (joints rated 5 rad/s)",
        "hardware-protocols §2.1 (URDF velocity 5)"},
       {"sag_rad_s", 0.05, 1.0, "rad/s",
        "the ramp's damping must hold the uncompensated gravity below this, well under the "
        "runaway limit; faster lets a joint fall before the compensation is in",
        "issue 20 item 4 (0.5 rad/s; a PiPER joint 5 fell at 1.6 rad/s without it)"},
       {"stop_hold_s", 0.1, 5.0, "s",
        "a damped hold shorter than 0.1 s disables an arm that is still moving",
        "issue 20 item 5 (safe stop)"}});
  return e;
}

}  // namespace

const core::Envelope& safety_envelope() {
  static const core::Envelope envelope = build();
  return envelope;
}

void log_overrides(const std::vector<core::UnsafeOverride>& used, const std::string& who) {
  std::set<std::string> said;
  for (const core::UnsafeOverride& o : used) {
    if (!said.insert(o.key).second) continue;
    fmt::print(stderr, "{}: UNSAFE OVERRIDE {} [{}]\n", who, core::describe_override(o),
               o.bound.source);
  }
}

nlohmann::json overrides_json(const std::vector<core::UnsafeOverride>& used) {
  nlohmann::json out = nlohmann::json::array();
  for (const core::UnsafeOverride& o : used) {
    out.push_back({{"key", o.key},
                   {"value", o.value},
                   {"min", o.bound.min},
                   {"max", o.bound.max},
                   {"unit", o.bound.unit},
                   {"reason", o.bound.reason},
                   {"source", o.bound.source}});
  }
  return out;
}

std::string overrides_metadata(const std::vector<core::UnsafeOverride>& used) {
  if (used.empty()) return "none";
  std::string out;
  for (const core::UnsafeOverride& o : used) {
    out += (out.empty() ? "" : "; ") + fmt::format("{}={} (bound {})", o.key,
                                                   core::describe_value(o.value, o.bound),
                                                   core::describe_bound(o.bound));
  }
  return out;
}

std::string overrides_yaml(const std::vector<std::string>& named) {
  if (named.empty()) return "";
  std::string out = "unsafe_overrides: [";
  for (std::size_t i = 0; i < named.size(); ++i) out += (i ? ", \"" : "\"") + named[i] + "\"";
  return out + "]\n";
}

}  // namespace openmaster::session
