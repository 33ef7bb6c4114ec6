#include "devices/hardware_devices.hpp"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <thread>

namespace openmaster::devices {

HardwareDevices::HardwareDevices(const DevicesConfig& config, const core::Clock& clock)
    : config_(config) {
  validate_devices_config(config_);
  for (const HandDevicesConfig& hc : config_.hands) {
    HandHardware h;
    h.side = hc.side;
    h.arm_bus = opener_.open(hc.arm_can, hc.arm.name);
    h.arm = std::make_unique<PiperArm>(hc.arm, *h.arm_bus, clock);
    for (std::size_t k = 0; k < 2; ++k) {
      h.wrist_bus[k] = opener_.open(hc.wrist_can, hc.wrist[k].name);
      h.wrist[k] = std::make_unique<Mf4005Motor>(hc.wrist[k], *h.wrist_bus[k], clock);
    }
    h.grasp = std::make_unique<GraspSerial>(hc.grasp, clock);
    h.pedal = std::make_unique<EvdevPedal>(hc.pedal, clock);
    hands_.push_back(std::move(h));
  }
}

HardwareDevices::~HardwareDevices() {
  // The drivers go before their buses (members of HandHardware are destroyed in reverse order:
  // pedal, grasp, wrist, arm, then the buses), and the buses before the opener's ports.
  hands_.clear();
}

std::vector<std::string> HardwareDevices::preflight(const PreflightOptions& o) {
  std::vector<std::string> lines;
  std::optional<piper::FirmwareVersion> expected;
  if (!o.expect_firmware.empty()) {
    expected = piper::parse_firmware_version(o.expect_firmware);
    if (!expected) {
      throw std::invalid_argument("expected PiPER firmware '" + o.expect_firmware +
                                  "' is not S-V<major>.<minor>-<build>");
    }
  }
  for (HandHardware& h : hands_) {
    Device* all[] = {h.arm.get(), h.wrist[0].get(), h.wrist[1].get(), h.grasp.get(), h.pedal.get()};
    for (Device* d : all) {
      try {
        if (d->state() == DeviceState::kUnconfigured) d->configure();
      } catch (const std::exception& e) {
        throw std::runtime_error(std::string(d->name()) + ": " + e.what());
      }
    }
    const piper::FirmwareVersion fw = h.arm->firmware();
    const std::string fw_text = fmt::format("S-V{}.{}-{}", fw.major, fw.minor, fw.build);
    if (expected && piper::mit_band(fw) != piper::mit_band(*expected) &&
        !o.allow_firmware_mismatch) {
      throw std::runtime_error(
          std::string(h.arm->name()) + ": firmware " + fw_text + " is in another MIT band than " +
          o.expect_firmware +
          " (the torque encoding differs: hardware-protocols §1.4); refusing before any torque "
          "frame (--allow-firmware-mismatch to accept it)");
    }
    // Joint positions from the arm's own feedback (it streams while powered).
    ArmFeedback fb;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(o.feedback_wait_s);
    bool have = false;
    while (!(have = h.arm->read(fb)) && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (!have) {
      throw std::runtime_error(std::string(h.arm->name()) + ": no joint feedback within " +
                               fmt::format("{:.1f}", o.feedback_wait_s) + " s");
    }
    for (std::size_t j = 0; j < kArmJoints; ++j) {
      const double lo = kPiperJointMin[j] + o.joint_limit_margin_rad;
      const double hi = kPiperJointMax[j] - o.joint_limit_margin_rad;
      if (!(fb.q_rad[j] >= lo && fb.q_rad[j] <= hi)) {
        throw std::runtime_error(
            fmt::format("{}: joint {} at {:.3f} rad is outside its limits [{:.3f}, {:.3f}] rad "
                        "(hardware-protocols §1.7); move it inside by hand before starting",
                        h.arm->name(), j + 1, fb.q_rad[j], lo, hi));
      }
    }
    lines.push_back(fmt::format(
        "{}: {} firmware {} ({}), joints inside their limits", h.side, h.arm->name(), fw_text,
        piper::mit_band(fw) == piper::MitBand::kV188 ? "12-bit MIT" : "8-bit MIT"));
  }
  return lines;
}

}  // namespace openmaster::devices
