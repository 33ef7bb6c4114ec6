#pragma once
// Device fault injection: decorators that implement the device interfaces around any
// LeaderArm / WristMotor / GraspSensor / ClutchPedal (simulated, emulated or real) and inject the
// failure modes users meet on the real console (hardware-protocols.md §1.8, §3.4, §5):
//
//   FaultyLeaderArm   silence (feedback frozen: the newest stamp stops advancing — PiPER
//                     feedback silence or a bus-off), extra arm_status bits (joint error,
//                     comm error, over-temperature, e-stop)
//   FaultyWristMotor  silence, drive error bits (MF4005 error state), a reported temperature
//                     override (over-temperature)
//   FaultyGraspSensor unplug (no new samples), garbage (angle replaced by a value: NaN, out of
//                     range, random)
//   FaultyClutchPedal loss (device in Fault, no events), stuck (level frozen, edges swallowed)
//
// Faults are switched on and off at run time by the test or the session (set_*), so recovery
// without restarting can be checked. read()/write() never allocate; not thread-safe (switch
// faults from the thread that runs the control cycle, or between cycles).

#include <cmath>
#include <cstdint>

#include "devices/clutch_pedal.hpp"
#include "devices/grasp_sensor.hpp"
#include "devices/leader_arm.hpp"
#include "devices/wrist_motor.hpp"

namespace openmaster::sim {

// Forwards the lifecycle of a wrapped device.
template <class Base>
class ForwardingDevice : public Base {
 public:
  explicit ForwardingDevice(Base& inner) : inner_(inner) {}
  const char* name() const noexcept override { return inner_.name(); }
  void configure() override { inner_.configure(); }
  void activate() override { inner_.activate(); }
  void deactivate() noexcept override { inner_.deactivate(); }
  [[nodiscard]] devices::DeviceState state() const noexcept override { return inner_.state(); }
  [[nodiscard]] devices::Fault fault() const noexcept override { return inner_.fault(); }
  bool clear_fault() noexcept override { return inner_.clear_fault(); }

 protected:
  Base& inner_;
};

class FaultyLeaderArm final : public ForwardingDevice<devices::LeaderArm> {
 public:
  using ForwardingDevice::ForwardingDevice;
  // Feedback frozen at the last value read (stamp stops advancing).
  void set_silent(bool silent) { silent_ = silent; }
  // arm_status bits OR-ed into every feedback (0 = none).
  void set_status_bits(uint32_t bits) { status_bits_ = bits; }

  [[nodiscard]] bool read(devices::ArmFeedback& out) noexcept override {
    if (silent_) {
      if (!have_) return false;
      out = last_;
      out.status_bits |= status_bits_;
      return true;
    }
    const bool ok = inner_.read(out);
    if (ok) {
      last_ = out;
      have_ = true;
      out.status_bits |= status_bits_;
    }
    return ok;
  }
  [[nodiscard]] bool write(const devices::MitCommand& command) noexcept override {
    last_command_ = command;
    return inner_.write(command);
  }
  [[nodiscard]] const devices::MitCommand& last_command() const { return last_command_; }

 private:
  bool silent_ = false;
  uint32_t status_bits_ = 0;
  bool have_ = false;
  devices::ArmFeedback last_;
  devices::MitCommand last_command_;
};

class FaultyWristMotor final : public ForwardingDevice<devices::WristMotor> {
 public:
  using ForwardingDevice::ForwardingDevice;
  void set_silent(bool silent) { silent_ = silent; }
  void set_error_bits(uint8_t bits) { error_bits_ = bits; }
  // Reported temperature override, °C (NaN = report the real one).
  void set_reported_temperature_c(double t) { temperature_c_ = t; }

  [[nodiscard]] bool read(devices::WristFeedback& out) noexcept override {
    if (silent_) {
      if (!have_) return false;
      out = last_;
    } else {
      if (!inner_.read(out)) return false;
      last_ = out;
      have_ = true;
    }
    if (error_bits_ != 0) out.error_bits = error_bits_;
    if (!std::isnan(temperature_c_)) out.temperature_c = temperature_c_;
    return true;
  }
  [[nodiscard]] bool write_current(double current_a) noexcept override {
    last_current_a_ = current_a;
    return inner_.write_current(current_a);
  }
  // The last commanded current, A (what reached the drive).
  [[nodiscard]] double last_current_a() const { return last_current_a_; }

 private:
  bool silent_ = false;
  uint8_t error_bits_ = 0;
  double temperature_c_ = std::nan("");
  bool have_ = false;
  devices::WristFeedback last_;
  double last_current_a_ = 0.0;
};

class FaultyGraspSensor final : public ForwardingDevice<devices::GraspSensor> {
 public:
  using ForwardingDevice::ForwardingDevice;
  // No new samples (cable pulled): read() keeps returning the last one.
  void set_unplugged(bool unplugged) { unplugged_ = unplugged; }
  // Every sample's angle replaced by `angle_deg` (NaN, out of range, …); clear_garbage() ends it.
  void set_garbage(double angle_deg) {
    garbage_ = true;
    garbage_deg_ = angle_deg;
  }
  void clear_garbage() { garbage_ = false; }

  [[nodiscard]] bool read(devices::GraspSample& out) noexcept override {
    if (unplugged_) {
      if (!have_) return false;
      out = last_;
      return true;
    }
    if (!inner_.read(out)) return false;
    if (garbage_) out.angle_deg = garbage_deg_;
    last_ = out;
    have_ = true;
    return true;
  }

 private:
  bool unplugged_ = false;
  bool garbage_ = false;
  double garbage_deg_ = 0.0;
  bool have_ = false;
  devices::GraspSample last_;
};

class FaultyClutchPedal final : public ForwardingDevice<devices::ClutchPedal> {
 public:
  using ForwardingDevice::ForwardingDevice;
  // Pedal gone (USB unplugged): state() reports Fault and no events arrive.
  void set_lost(bool lost) { lost_ = lost; }
  // Level frozen at `pressed`; edges of the real pedal are swallowed. unstick() ends it.
  void set_stuck(bool pressed) {
    stuck_ = true;
    stuck_level_ = pressed;
  }
  void unstick() { stuck_ = false; }

  [[nodiscard]] devices::DeviceState state() const noexcept override {
    return lost_ ? devices::DeviceState::kFault : inner_.state();
  }
  [[nodiscard]] devices::Fault fault() const noexcept override {
    return lost_ ? devices::Fault{1, "pedal lost (injected)"} : inner_.fault();
  }
  [[nodiscard]] bool poll(devices::PedalEvent& out) noexcept override {
    devices::PedalEvent e;
    while (inner_.poll(e)) {
      if (lost_ || stuck_) continue;  // swallowed
      out = e;
      return true;
    }
    return false;
  }
  [[nodiscard]] bool pressed() const noexcept override {
    if (stuck_) return stuck_level_;
    return inner_.pressed();
  }

 private:
  bool lost_ = false;
  bool stuck_ = false;
  bool stuck_level_ = false;
};

}  // namespace openmaster::sim
