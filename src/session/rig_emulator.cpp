#include "session/rig_emulator.hpp"

#include <fcntl.h>
#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "calibration/arm_gravity.hpp"
#include "core/config.hpp"
#include "leader/config.hpp"
#include "model/chain.hpp"
#include "sim/calibration_rig.hpp"
#include "sim/emulated_rig.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::session {

namespace {

constexpr std::size_t kHands = 2;

int arm_of(const std::string& side) {
  if (side == "right") return 0;
  if (side == "left") return 1;
  throw core::ConfigError("emulate --rig: devices.hands side '" + side +
                          "' (the rig has a right and a left arm)");
}

}  // namespace

// The mailboxes between the adapters' threads and the emulator thread: the drives' commands in,
// the last stepped state out. Every member is guarded by RigEmulator::mutex_.
struct RigEmulator::Plants {
  struct Arm final : devices::PiperPlant {
    std::mutex* mutex = nullptr;
    devices::MitCommand command;
    bool enabled = false;
    devices::ArmVector q{}, qd{}, tau{};
    void apply(const std::array<devices::piper::MitJointCommand, devices::kArmJoints>& c,
               const std::array<bool, devices::kArmJoints>& on, bool estop) noexcept override {
      const std::lock_guard lock(*mutex);
      command = sim::rig_mit_command(c, on, estop, enabled);
    }
    void state(devices::ArmVector& q_out, devices::ArmVector& qd_out,
               devices::ArmVector& tau_out) const noexcept override {
      const std::lock_guard lock(*mutex);
      q_out = q;
      qd_out = qd;
      tau_out = tau;
    }
  };
  struct Wrist final : devices::Mf4005Plant {
    std::mutex* mutex = nullptr;
    double sign = 1.0;  // the driver's direction on the rig's motor
    double iq_a = 0.0;
    devices::Mf4005PlantState last;
    void command(double iq) noexcept override {
      const std::lock_guard lock(*mutex);
      iq_a = iq;
    }
    [[nodiscard]] devices::Mf4005PlantState state() const noexcept override {
      const std::lock_guard lock(*mutex);
      return last;
    }
  };
  std::array<Arm, kHands> arm;
  std::array<std::array<Wrist, 2>, kHands> wrist;
  std::array<std::size_t, kHands> emu_hand{};  // the ConsoleEmulator's index of rig arm a
};

RigEmulator::RigEmulator(const ConsoleSessionConfig& config, RigEmulatorOptions options,
                         const std::string& source_dir)
    : config_(config), options_(std::move(options)), plants_(std::make_unique<Plants>()) {
  devices::validate_devices_config(config_.devices);
  if (config_.devices.hands.size() != kHands) {
    throw core::ConfigError("emulate --rig: the device file must list both hands");
  }
  if (!(config_.console.world.physics_rate_hz > 0.0)) {
    throw core::ConfigError("emulate --rig: console.world.physics_rate_hz must be > 0");
  }
  period_ns_ = static_cast<int64_t>(std::llround(1e9 / config_.console.world.physics_rate_hz));
  world_ = std::make_unique<sim::LeaderWorld>(config_.console.world, source_dir);
  timeline_ = std::make_unique<OperatorTimeline>(
      *world_, plan_operator_segments(options_.scenario, options_.duration_s, options_.seed,
                                      config_.operator_model, options_.duration_s / 4.0));
  leader_ = leader_configs_for_rig({config_.right, config_.left}, *world_, ArmCalibration::kOracle,
                                   config_.console.grasp, config_.operator_model.lever_travel_deg);
  for (std::size_t i = 0; i < kHands; ++i) {
    const devices::HandDevicesConfig& hc = config_.devices.hands[i];
    const auto a = static_cast<std::size_t>(arm_of(hc.side));
    plants_->emu_hand[a] = i;
    plants_->arm[a].mutex = &mutex_;
    for (std::size_t k = 0; k < 2; ++k) {
      plants_->wrist[a][k].mutex = &mutex_;
      plants_->wrist[a][k].sign = hc.wrist[k].sign;
    }
  }
  if (plants_->emu_hand[0] == plants_->emu_hand[1]) {
    throw core::ConfigError("emulate --rig: the device file lists one side twice");
  }
  tick(-1);  // the resting state, for the first feedback frames
  devices::ConsoleEmulatorOptions eo;
  eo.dir = options_.dir;
  eo.piper.firmware = config_.piper_firmware;
  eo.grasp_rate_hz = config_.console.grasp.rate_hz;
  eo.on_tick = [this](int64_t now) { tick(now); };
  emu_ = std::make_unique<devices::ConsoleEmulator>(config_.devices, eo);
  for (std::size_t a = 0; a < kHands; ++a) {
    emu_->set_plants(plants_->emu_hand[a], &plants_->arm[a], &plants_->wrist[a][0],
                     &plants_->wrist[a][1]);
  }
  if (!options_.truth_path.empty()) {
    truth_ = std::fopen(options_.truth_path.c_str(), "w");
    if (truth_ == nullptr) {
      throw std::runtime_error("emulate --rig: cannot write the truth file " + options_.truth_path);
    }
    std::fprintf(truth_, "%s\n", kRigTruthHeader);
  }
  if (!options_.operator_commands.empty()) {
    commands_fd_ = ::open(options_.operator_commands.c_str(),
                          O_RDONLY | O_CREAT | O_NONBLOCK | O_CLOEXEC, 0644);
    if (commands_fd_ < 0) {
      throw std::runtime_error("emulate --rig: cannot open the operator commands " +
                               options_.operator_commands + ": " + std::strerror(errno));
    }
    for (std::size_t a = 0; a < kHands; ++a) {
      world_->set_grasp_lever_deg(static_cast<int>(a), 0.0);
      world_->set_pedal(static_cast<int>(a), false);
      const auto q = world_->q(static_cast<int>(a));
      for (std::size_t j = 0; j < 6; ++j) {
        rest_[a].p_des_rad[j] = q[j];
        rest_[a].kp[j] = 60.0;
        rest_[a].kd[j] = 2.0;
      }
    }
  }
}

RigEmulator::~RigEmulator() {
  stop();
  if (truth_ != nullptr) std::fclose(truth_);
  if (commands_fd_ >= 0) ::close(commands_fd_);
}

std::string RigEmulator::wrist_truth_yaml() const {
  const std::lock_guard lock(mutex_);
  const auto& m = world_->config().wrist_motor;
  const auto& t = world_->config().truth;
  const double nm_per_commanded_a = m.kt_nm_per_a * m.delivered_ratio;
  std::string out;
  for (int a = 0; a < static_cast<int>(kHands); ++a) {
    out += fmt::format(
        "{}:\n  current_ratio: {:.6g}\n  kt_nm_per_a: {:.6g}\n  stiction_nm: [{:.6g}, {:.6g}]\n"
        "  friction_current_a: [{:.6g}, {:.6g}]\n",
        a == 0 ? "right" : "left", m.delivered_ratio, m.kt_nm_per_a, t.wrist_stiction_nm[0],
        t.wrist_stiction_nm[1], t.wrist_stiction_nm[0] / nm_per_commanded_a,
        t.wrist_stiction_nm[1] / nm_per_commanded_a);
    // The Eq. 2 gravity current on a grid over the wrist's range (the arm at its start posture):
    // rows [q7, q8, i_g7, i_g8], q7-major, for interpolation at the postures a step reached.
    constexpr int kGrid = 33;
    constexpr double kStepRad = 0.1, kMinRad = -1.6;
    out += fmt::format(
        "  gravity_current_grid:\n    min_rad: {}\n    step_rad: {}\n    n: {}\n"
        "    rows:\n",
        kMinRad, kStepRad, kGrid);
    const model::Chain& chain = world_->true_chain(a);
    model::Workspace ws(chain);
    model::VectorX q(sim::kRigArmDof), g(sim::kRigArmDof);
    const auto qa = world_->q(a);
    for (int i = 0; i < sim::kRigArmDof; ++i) q[i] = qa[static_cast<std::size_t>(i)];
    for (int i7 = 0; i7 < kGrid; ++i7) {
      for (int i8 = 0; i8 < kGrid; ++i8) {
        q[6] = kMinRad + kStepRad * i7;
        q[7] = kMinRad + kStepRad * i8;
        model::gravity(chain, ws, q, g);
        out += fmt::format("      - [{:.3f}, {:.3f}, {:.6g}, {:.6g}]\n", q[6], q[7],
                           t.wrist_motor_sign[0] * g[6] / nm_per_commanded_a,
                           t.wrist_motor_sign[1] * g[7] / nm_per_commanded_a);
      }
    }
  }
  return out;
}

std::string RigEmulator::arm_truth_yaml(int postures) const {
  const std::lock_guard lock(mutex_);
  calibration::ArmGravityOptions o;
  o.postures = postures;
  std::string out;
  for (int a = 0; a < static_cast<int>(kHands); ++a) {
    const model::Chain& nominal = world_->nominal_chain();
    const model::Chain& truth = world_->true_chain(a);
    model::Workspace ws_n(nominal), ws_t(truth);
    model::VectorX q(sim::kRigArmDof), g_n(sim::kRigArmDof), g_t(sim::kRigArmDof);
    const auto q0 = world_->q(a);
    for (int i = 0; i < sim::kRigArmDof; ++i) q[i] = q0[static_cast<std::size_t>(i)];
    devices::ArmVector centre{};
    for (std::size_t j = 0; j < 6; ++j) centre[j] = q0[j];
    std::array<double, 6> sxx{}, sx{}, sxy{}, sy{};
    int n = 0;
    for (const devices::ArmVector& p : calibration::arm_gravity_postures(centre, o)) {
      for (int k = -4; k <= 4; ++k) {  // through each posture's sweep
        for (int j = 0; j < 6; ++j) q[j] = p[static_cast<std::size_t>(j)] + o.sweep_rad * k / 4.0;
        model::gravity(nominal, ws_n, q, g_n);
        model::gravity(truth, ws_t, q, g_t);
        ++n;
        for (std::size_t j = 0; j < 6; ++j) {
          const double x = g_n[static_cast<int>(j)];
          const double y = g_t[static_cast<int>(j)] / world_->drive_scale(a)[j];
          sxx[j] += x * x;
          sx[j] += x;
          sxy[j] += x * y;
          sy[j] += y;
        }
      }
    }
    std::array<double, 6> S{}, b{};
    for (std::size_t j = 0; j < 6; ++j) {
      const double det = n * sxx[j] - sx[j] * sx[j];
      S[j] = std::abs(det) < 1e-9 * n * n ? 1.0 : (n * sxy[j] - sx[j] * sy[j]) / det;
      b[j] = (sy[j] - S[j] * sx[j]) / n;
    }
    out += fmt::format(
        "{}:\n  postures: {}\n  gravity_scale: [{:.6g}, {:.6g}, {:.6g}, {:.6g}, {:.6g}, {:.6g}]\n"
        "  bias_torque_nm: [{:.6g}, {:.6g}, {:.6g}, {:.6g}, {:.6g}, {:.6g}]\n",
        a == 0 ? "right" : "left", postures, S[0], S[1], S[2], S[3], S[4], S[5], b[0], b[1], b[2],
        b[3], b[4], b[5]);
  }
  return out;
}

// Reads the operator commands appended since the last poll and applies every complete line.
void RigEmulator::poll_operator_commands() noexcept {
  char buf[1024];
  for (;;) {
    const ssize_t n = ::read(commands_fd_, buf, sizeof buf);
    if (n <= 0) break;
    commands_carry_.append(buf, static_cast<std::size_t>(n));
  }
  std::size_t nl = 0;
  while ((nl = commands_carry_.find('\n')) != std::string::npos) {
    const std::string line = commands_carry_.substr(0, nl);
    commands_carry_.erase(0, nl + 1);
    ++commands_line_;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      apply_operator_command(line);
    } catch (const std::exception& e) {
      fmt::print(stderr, "emulate: {} line {}: {} (ignored)\n", options_.operator_commands,
                 commands_line_, e.what());
    }
  }
}

void RigEmulator::apply_operator_command(const std::string& line) {
  const nlohmann::json j = nlohmann::json::parse(line);
  const std::string op = j.at("op").get<std::string>();
  const std::string side = j.value("side", std::string("right"));
  std::vector<int> arms;
  if (side == "right" || side == "both") arms.push_back(0);
  if (side == "left" || side == "both") arms.push_back(1);
  if (arms.empty()) throw std::invalid_argument("side '" + side + "' (right, left or both)");
  bool regrip = false;
  for (int a : arms) {
    Person& pe = person_[static_cast<std::size_t>(a)];
    if (op == "hold") {
      pe.grip = true;
      regrip = true;
    } else if (op == "release") {
      pe.grip = false;
      pe.guide.reset();
      pe.load_nm = 0.0;
      regrip = true;
    } else if (op == "guide") {
      const sim::RigVector now = world_->q(a);
      std::vector<double> q(now.begin(), now.begin() + 6);  // no "q": hold it where it is
      if (j.contains("q")) q = j.at("q").get<std::vector<double>>();
      if (q.size() != 6) throw std::invalid_argument("guide q needs the 6 arm joints, rad");
      sim::PiperVector from{}, to{};
      for (std::size_t k = 0; k < 6; ++k) {
        if (!std::isfinite(q[k])) throw std::invalid_argument("guide q must be finite");
        from[k] = now[k];
        to[k] = q[k];
      }
      pe.guide.emplace(from, to, steps_ * period_ns_);
    } else if (op == "load") {
      const int axis = j.at("axis").get<int>();
      if (axis != 7 && axis != 8) throw std::invalid_argument("load axis must be 7 or 8");
      pe.load_axis = axis - 7;
      pe.load_nm =
          1e-3 * j.at("load_g").get<double>() * 9.80665 * 1e-3 * j.at("lever_mm").get<double>();
    } else if (op == "unload") {
      pe.load_nm = 0.0;
    } else if (op == "grasp") {
      pe.lever_deg = j.at("closed").get<bool>() ? config_.operator_model.lever_travel_deg : 0.0;
      world_->set_grasp_lever_deg(a, pe.lever_deg);
    } else if (op == "pedal") {
      pe.pedal = j.at("pressed").get<bool>();
      world_->set_pedal(a, pe.pedal);
    } else {
      throw std::invalid_argument("unknown op '" + op +
                                  "' (hold, release, load, unload, grasp, pedal, guide)");
    }
  }
  if (regrip) {
    grip_.reset();
    sim::OperatorConfig oc;
    oc.script = sim::OperatorScript::kHold;
    oc.duration_s = 1e6;
    oc.hand.k_rot_nm_per_rad = 20.0;  // a firm grip on the handle (as sim::CalibrationRig)
    oc.hand.d_rot_nm_s_per_rad = 0.2;
    oc.hands = {person_[0].grip, person_[1].grip};
    if (oc.hands[0] || oc.hands[1]) {
      grip_ = std::make_unique<sim::OperatorModel>(*world_, oc);
      grip_->start(steps_ * period_ns_);
    }
  }
  fmt::print("emulate: operator: {}\n", line);
  std::fflush(stdout);
}

// The person's hands on the rig for one physics step: the gripping hands through the operator
// model's impedance (lever and pedal as commanded), the others hands off or carrying a load.
void RigEmulator::act_person(int64_t sim_ns) noexcept {
  if (grip_) {
    for (std::size_t a = 0; a < kHands; ++a) {
      if (!person_[a].grip) continue;
      sim::HandsOnInput in;
      in.pedal = person_[a].pedal ? 1 : 0;
      in.lever_deg = person_[a].lever_deg;
      grip_->set_hands_on(static_cast<int>(a), in);
    }
    grip_->update(sim_ns);
  }
  for (std::size_t a = 0; a < kHands; ++a) {
    const int arm = static_cast<int>(a);
    Person& pe = person_[a];
    if (pe.guide) {
      pe.guide->act(*world_, arm, sim_ns);
    } else {
      world_->set_arm_hand_torque(arm, sim::PiperVector{});
    }
    if (person_[a].grip) continue;
    const core::Vec3 tau =
        person_[a].load_nm != 0.0
            ? core::Vec3(person_[a].load_nm * sim::wrist_axis_W(*world_, arm, person_[a].load_axis))
            : core::Vec3::Zero();
    world_->set_handle_wrench(arm, core::Vec3::Zero(), tau, world_->X_WT(arm).translation());
  }
}

void RigEmulator::start() { emu_->start(); }

void RigEmulator::stop() {
  if (emu_) emu_->stop();
  if (truth_ != nullptr) std::fflush(truth_);
}

int64_t RigEmulator::steps() const {
  const std::lock_guard lock(mutex_);
  return steps_;
}

int64_t RigEmulator::worst_cycle_gap_ns() const {
  const std::lock_guard lock(mutex_);
  return worst_gap_ns_;
}

bool RigEmulator::moving() const {
  const std::lock_guard lock(mutex_);
  return moving_;
}

// One physics step of the rig (wall_ns < 0: only the snapshot, before the emulators exist).
void RigEmulator::tick(int64_t wall_ns) noexcept {
  const std::lock_guard lock(mutex_);
  Plants& p = *plants_;
  if (wall_ns >= 0) {
    if (last_wall_ns_ >= 0) worst_gap_ns_ = std::max(worst_gap_ns_, wall_ns - last_wall_ns_);
    last_wall_ns_ = wall_ns;
    for (std::size_t a = 0; a < kHands; ++a) {
      const int arm = static_cast<int>(a);
      if (commands_fd_ >= 0 && !p.arm[a].enabled) {
        // The arm not switched on lies on its rest (a calibration drives the other one).
        world_->set_mit_command(arm, rest_[a]);
        world_->set_drives_enabled(arm, true);
      } else {
        world_->set_mit_command(arm, p.arm[a].command);
        world_->set_drives_enabled(arm, p.arm[a].enabled);
      }
      for (std::size_t k = 0; k < 2; ++k) {
        world_->wrist_motor(arm, static_cast<int>(k))
            .command(p.wrist[a][k].sign * p.wrist[a][k].iq_a);
      }
    }
    const bool on_request = commands_fd_ >= 0;
    if (on_request) {
      if (commands_polls_++ % 10 == 0) poll_operator_commands();  // every 10 ms
      // One hand is calibrated: the rig moves while either arm is on, and rests (as before the
      // first enable) once both are off again — the person supports a switched-off arm.
      moving_ = p.arm[0].enabled || p.arm[1].enabled;
    } else if (!moving_ && p.arm[0].enabled && p.arm[1].enabled) {
      moving_ = true;  // the console switched both arms on: the person starts
      timeline_->start(0);
    }
    if (moving_) {
      if (on_request) {
        act_person(steps_ * period_ns_);
      } else {
        timeline_->update(steps_ * period_ns_);
      }
      world_->step();
      ++steps_;
    }
  }
  for (std::size_t a = 0; a < kHands; ++a) {
    const int arm = static_cast<int>(a);
    sim::rig_arm_state(*world_, arm, p.arm[a].q, p.arm[a].qd, p.arm[a].tau);
    for (std::size_t k = 0; k < 2; ++k) {
      p.wrist[a][k].last =
          sim::rig_wrist_state(*world_, arm, static_cast<int>(k), p.wrist[a][k].sign);
    }
  }
  if (wall_ns < 0) return;
  for (std::size_t a = 0; a < kHands; ++a) {
    const int arm = static_cast<int>(a);
    const std::size_t h = p.emu_hand[a];
    emu_->grasp(h).set_angle_deg(
        sim::as5600_reading_deg(config_.console.grasp, arm, world_->grasp_lever_deg(arm)));
    const bool level = world_->pedal(arm);
    if (level != pedal_[a]) {
      pedal_[a] = level;
      if (level) {
        emu_->pedal(h).press();
      } else {
        emu_->pedal(h).release();
      }
    }
  }
  if (truth_ != nullptr && moving_) {
    const core::Vec3 r = world_->X_WT(0).translation();
    const core::Vec3 l = world_->X_WT(1).translation();
    std::fprintf(truth_, "%lld,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%d,%d\n",
                 static_cast<long long>(wall_ns), r.x(), r.y(), r.z(), l.x(), l.y(), l.z(),
                 pedal_[0] ? 1 : 0, pedal_[1] ? 1 : 0);
  }
}

}  // namespace openmaster::session
