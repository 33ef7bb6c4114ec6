#include "devices/emulator_console.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace openmaster::devices {

ConsoleEmulator::ConsoleEmulator(const DevicesConfig& config, ConsoleEmulatorOptions options)
    : config_(config), options_(std::move(options)) {
  if (options_.dir.empty()) throw std::invalid_argument("console emulator: no directory given");
  std::error_code ec;
  std::filesystem::create_directories(options_.dir, ec);
  if (ec) {
    throw std::runtime_error("console emulator: cannot create " + options_.dir + ": " +
                             ec.message());
  }
  const int64_t t0 = clock_.now_ns();
  for (const HandDevicesConfig& hc : config_.hands) {
    Hand h;
    h.side = hc.side;
    h.arm_bus = std::make_unique<VirtualCanBus>(clock_, "arm-" + hc.side);
    h.wrist_bus = std::make_unique<VirtualCanBus>(clock_, "wrist-" + hc.side);
    PiperEmulatorConfig pc = options_.piper;
    pc.variant = hc.arm.variant;
    h.piper = std::make_unique<PiperEmulator>(pc, *h.arm_bus, t0);
    for (std::size_t k = 0; k < 2; ++k) {
      Mf4005EmulatorConfig wc;
      wc.motor_id = hc.wrist[k].motor_id;
      wc.reply_id_base = hc.wrist[k].reply_id_base;
      wc.encoder_bits = hc.wrist[k].encoder_bits;
      h.wrist[k] = std::make_unique<Mf4005Emulator>(wc, *h.wrist_bus, t0);
    }
    h.arm_adapter = std::make_unique<SlcanAdapterEmulator>(
        SlcanAdapterEmulatorConfig{.link_path = link("arm", hc.side)}, *h.arm_bus);
    h.wrist_adapter = std::make_unique<SlcanAdapterEmulator>(
        SlcanAdapterEmulatorConfig{.link_path = link("wrist", hc.side)}, *h.wrist_bus);
    GraspEmulatorConfig gc;
    gc.link_path = link("grasp", hc.side);
    gc.rate_hz = options_.grasp_rate_hz;
    gc.angle_deg = options_.grasp_angle_deg;
    h.grasp = std::make_unique<GraspEmulator>(gc);
    h.pedal = std::make_unique<PedalEmulator>(static_cast<uint16_t>(hc.pedal.key_code),
                                              link("pedal", hc.side));
    hands_.push_back(std::move(h));
  }
  runner_ = std::make_unique<EmulatorRunner>(
      [this](int64_t now) {
        if (options_.on_tick) options_.on_tick(now);
        for (Hand& h : hands_) {
          h.piper->step(now);
          for (auto& w : h.wrist) w->step(now);
        }
      },
      clock_, 1'000'000);
}

ConsoleEmulator::~ConsoleEmulator() { stop(); }

std::string ConsoleEmulator::link(const std::string& device, const std::string& side) const {
  return (std::filesystem::path(options_.dir) / (device + "-" + side)).string();
}

void ConsoleEmulator::set_plants(std::size_t hand, PiperPlant* arm, Mf4005Plant* wrist_q7,
                                 Mf4005Plant* wrist_q8) {
  Hand& h = hands_.at(hand);
  h.piper->set_plant(arm);
  h.wrist[0]->set_plant(wrist_q7);
  h.wrist[1]->set_plant(wrist_q8);
}

void ConsoleEmulator::start() {
  for (Hand& h : hands_) {
    h.arm_adapter->start();
    h.wrist_adapter->start();
    h.grasp->start();
  }
  runner_->start();
}

void ConsoleEmulator::stop() {
  if (runner_) runner_->stop();
  for (Hand& h : hands_) {
    h.grasp->stop();
    h.arm_adapter->stop();
    h.wrist_adapter->stop();
  }
}

DevicesConfig ConsoleEmulator::console_config() const {
  DevicesConfig c = config_;
  c.backend = DeviceBackend::kHardware;
  for (HandDevicesConfig& hc : c.hands) {
    hc.arm_can.interface = "slcan:" + link("arm", hc.side) + "@1000000";
    hc.wrist_can.interface = "slcan:" + link("wrist", hc.side) + "@1000000";
    hc.grasp.path = link("grasp", hc.side);
    hc.pedal.path = link("pedal", hc.side);
    hc.pedal.grab = false;  // a FIFO cannot be grabbed
  }
  return c;
}

std::vector<std::string> ConsoleEmulator::device_lines() const {
  std::vector<std::string> out;
  const DevicesConfig c = console_config();
  for (const HandDevicesConfig& hc : c.hands) {
    out.push_back(hc.side + " arm    " + hc.arm_can.interface + "  (PiPER " +
                  options_.piper.firmware + ")");
    out.push_back(hc.side + " wrist  " + hc.wrist_can.interface + "  (MF4005 IDs " +
                  std::to_string(hc.wrist[0].motor_id) + ", " +
                  std::to_string(hc.wrist[1].motor_id) + ")");
    out.push_back(hc.side + " grasp  " + hc.grasp.path + "  (CSV at " +
                  std::to_string(static_cast<int>(options_.grasp_rate_hz)) + " Hz)");
    out.push_back(hc.side + " pedal  " + hc.pedal.path + "  (input events, key " +
                  std::to_string(hc.pedal.key_code) + ")");
  }
  return out;
}

}  // namespace openmaster::devices
