#include "devices/device_check.hpp"

#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include "core/clock.hpp"
#include "devices/can_open.hpp"
#include "devices/can_virtual.hpp"
#include "devices/emulator_grasp.hpp"
#include "devices/emulator_mf4005.hpp"
#include "devices/emulator_pedal.hpp"
#include "devices/emulator_piper.hpp"
#include "devices/emulator_runner.hpp"

namespace openmaster::devices {

namespace {

std::string fmt(const char* f, double a) {
  char b[96];
  std::snprintf(b, sizeof(b), f, a);
  return b;
}
std::string hex(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof(b), "0x%X", v);
  return b;
}
bool stopped(const CheckOptions& o, const std::string& name) {
  return std::find(o.stop.begin(), o.stop.end(), name) != o.stop.end();
}
void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// Everything the emulated backend needs, kept alive for the duration of the check.
struct Emulation {
  core::SteadyClock clock;
  std::string dir;
  std::vector<std::unique_ptr<VirtualCanBus>> buses;
  std::vector<std::unique_ptr<PiperEmulator>> arms;
  std::vector<std::unique_ptr<Mf4005Emulator>> wrists;
  std::vector<std::unique_ptr<GraspEmulator>> grasps;
  std::vector<std::unique_ptr<PedalEmulator>> pedals;
  std::unique_ptr<EmulatorRunner> runner;
  ~Emulation() {
    if (runner) runner->stop();
    for (auto& g : grasps) g->stop();
    grasps.clear();
    if (!dir.empty()) ::rmdir(dir.c_str());
  }
};

CheckRow check_piper(PiperArm& arm, const std::string& address, double window_s) {
  CheckRow row{arm.name(), "piper", address, false, ""};
  try {
    arm.configure();
  } catch (const std::exception& e) {
    row.details = e.what();
    return row;
  }
  const uint64_t f0 = arm.counters().frames;
  const auto t0 = std::chrono::steady_clock::now();
  ArmFeedback fb;
  bool ok = false;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(window_s)) {
    ok = arm.read(fb) || ok;
    sleep_ms(5);
  }
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rate = static_cast<double>(arm.counters().frames - f0) / dt;
  const auto& fw = arm.firmware();
  double tmax = -1e9;
  for (double t : fb.temperature_c) tmax = std::max(tmax, t);
  row.details = "fw S-V" + std::to_string(fw.major) + "." + std::to_string(fw.minor) + "-" +
                std::to_string(fw.build) + " [" + piper::mit_band_name(arm.codec().band) + "], " +
                fmt("%.0f frames/s", rate);
  if (ok) {
    row.details += fmt(", motor temp max %.0f C", tmax);
    row.details += (fb.status_bits & arm_status::kEnabled) ? ", enabled" : ", disabled";
    if (fb.status_bits & ~arm_status::kEnabled)
      row.details += ", status bits " + hex(fb.status_bits);
  }
  row.details += ", malformed " + std::to_string(arm.counters().malformed);
  // all six joints' angle/high-speed frames seen and a plausible rate (≈ 2240–3040 frames/s)
  row.pass = ok && rate > 500.0 &&
             (fb.status_bits &
              (arm_status::kEStop | arm_status::kJointError | arm_status::kCommError)) == 0;
  if (!ok) row.details += " — no complete joint feedback";
  return row;
}

CheckRow check_mf4005(Mf4005Motor& m, const std::string& address, double window_s) {
  CheckRow row{m.name(), "mf4005", address, false, ""};
  try {
    m.configure();
  } catch (const std::exception& e) {
    row.details = e.what();
    return row;
  }
  int asked = 0, answered = 0;
  mf4005::Reply r;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(window_s)) {
    ++asked;
    if (m.request_status(r)) ++answered;
    sleep_ms(10);
  }
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WristFeedback fb;
  (void)m.read(fb);
  row.details = "ID " + std::to_string(m.config().motor_id) + ", reply " + hex(m.reply_id()) +
                ", " + std::to_string(answered) + "/" + std::to_string(asked) +
                " status replies (" + fmt("%.0f/s)", answered / dt) +
                fmt(", %.1f C", r.temperature_c) + fmt(", %.2f V", r.bus_voltage_v) +
                fmt(", angle %.3f rad", fb.angle_rad) + ", errors " + hex(r.error_bits);
  row.pass = answered == asked && r.error_bits == 0;
  return row;
}

CheckRow check_grasp(GraspSerial& g, double window_s) {
  CheckRow row{g.name(), "grasp", "", false, ""};
  try {
    g.configure();
    g.activate();
  } catch (const std::exception& e) {
    row.details = e.what();
    return row;
  }
  sleep_ms(static_cast<int>(std::max(0.6, window_s) * 1000.0));
  GraspSample s;
  const bool ok = g.read(s);
  const GraspSerialStats st = g.stats();
  row.details = fmt("%.0f Hz", st.rate_hz) + ", " + std::to_string(st.parser.samples) +
                " samples, garbage " + std::to_string(st.parser.garbage) +
                (ok ? fmt(", angle %.2f deg", s.angle_deg) : std::string(", no fresh sample"));
  row.pass = ok && st.rate_hz > 50.0;
  g.deactivate();
  return row;
}

CheckRow check_pedal(EvdevPedal& p, const std::string& address, double window_s) {
  CheckRow row{p.name(), "pedal", address, false, ""};
  try {
    p.configure();
    p.activate();
  } catch (const std::exception& e) {
    row.details = e.what();
    return row;
  }
  PedalEvent e;
  int edges = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(window_s)) {
    while (p.poll(e)) ++edges;
    sleep_ms(5);
  }
  row.pass = p.state() != DeviceState::kFault;
  row.details = std::string(p.is_evdev() ? "evdev" : "event stream") + ", " +
                std::to_string(p.counters().key_events) + " key events, " +
                std::to_string(p.counters().records) + " records, " + std::to_string(edges) +
                " edges, " + (p.pressed() ? "pressed" : "released");
  if (!row.pass) row.details += std::string(" — ") + p.fault().what;
  return row;
}

}  // namespace

std::vector<CheckRow> check_devices(const DevicesConfig& config_in, const CheckOptions& options) {
  validate_devices_config(config_in);  // the whole file before anything is opened
  DevicesConfig config = config_in;
  std::vector<CheckRow> rows;
  core::SteadyClock clock;
  const bool emulated = config.backend == DeviceBackend::kEmulated;
  Emulation emu;
  // buses used by the drivers, per hand: [arm, wrist0, wrist1] (SocketCAN or SLCAN endpoints;
  // the opener owns the SLCAN ports and outlives them)
  CanBusOpener opener;
  std::vector<std::array<std::unique_ptr<CanBus>, 3>> buses(config.hands.size());
  std::vector<std::array<std::string, 3>> bus_errors(config.hands.size());
  std::vector<int> pedal_fds(config.hands.size(), -1);
  if (emulated) {
    char tmpl[] = "/tmp/openmaster-check-XXXXXX";
    if (::mkdtemp(tmpl) != nullptr) emu.dir = tmpl;
    for (std::size_t h = 0; h < config.hands.size(); ++h) {
      HandDevicesConfig& hand = config.hands[h];
      auto arm_bus = std::make_unique<VirtualCanBus>(emu.clock, "vcan-arm-" + hand.side);
      auto wrist_bus = std::make_unique<VirtualCanBus>(emu.clock, "vcan-wrist-" + hand.side);
      buses[h][0] = arm_bus->open("host");
      buses[h][1] = wrist_bus->open("host-" + hand.wrist[0].name);
      buses[h][2] = wrist_bus->open("host-" + hand.wrist[1].name);
      if (!stopped(options, hand.arm.name)) {
        emu.arms.push_back(
            std::make_unique<PiperEmulator>(PiperEmulatorConfig{}, *arm_bus, emu.clock.now_ns()));
      }
      for (const Mf4005Config& w : hand.wrist) {
        if (stopped(options, w.name)) continue;
        Mf4005EmulatorConfig ec;
        ec.motor_id = w.motor_id;
        ec.reply_id_base = w.reply_id_base;
        ec.status_layout = w.status_layout;
        emu.wrists.push_back(std::make_unique<Mf4005Emulator>(ec, *wrist_bus, emu.clock.now_ns()));
      }
      hand.grasp.path = emu.dir + "/grasp-" + hand.side;
      if (!stopped(options, hand.grasp.name)) {
        GraspEmulatorConfig gc;
        gc.link_path = hand.grasp.path;
        emu.grasps.push_back(std::make_unique<GraspEmulator>(gc));
        emu.grasps.back()->start();
      }
      emu.buses.push_back(std::move(arm_bus));
      emu.buses.push_back(std::move(wrist_bus));
    }
    for (std::size_t h = 0; h < config.hands.size(); ++h) {
      const EvdevPedalConfig& pc = config.hands[h].pedal;
      emu.pedals.push_back(std::make_unique<PedalEmulator>(static_cast<uint16_t>(pc.key_code)));
      pedal_fds[h] = emu.pedals.back()->take_read_fd();
      if (stopped(options, pc.name)) emu.pedals.back()->unplug();
    }
    emu.runner = std::make_unique<EmulatorRunner>(
        [&emu](int64_t now) {
          for (auto& a : emu.arms) a->step(now);
          for (auto& w : emu.wrists) w->step(now);
        },
        emu.clock, 1'000'000);
    emu.runner->start();
  } else {
    for (std::size_t h = 0; h < config.hands.size(); ++h) {
      const HandDevicesConfig& hand = config.hands[h];
      const SocketCanConfig* cfgs[3] = {&hand.arm_can, &hand.wrist_can, &hand.wrist_can};
      for (int k = 0; k < 3; ++k) {
        try {
          buses[h][static_cast<std::size_t>(k)] =
              opener.open(*cfgs[k], k == 0 ? hand.arm.name : hand.wrist[k - 1].name);
        } catch (const std::exception& e) {
          bus_errors[h][static_cast<std::size_t>(k)] = e.what();
        }
      }
    }
  }
  for (std::size_t h = 0; h < config.hands.size(); ++h) {
    const HandDevicesConfig& hand = config.hands[h];
    const std::string arm_if = emulated ? "vcan-arm-" + hand.side : hand.arm_can.interface;
    const std::string wrist_if = emulated ? "vcan-wrist-" + hand.side : hand.wrist_can.interface;
    if (buses[h][0]) {
      PiperArm arm(hand.arm, *buses[h][0], clock);
      rows.push_back(check_piper(arm, arm_if, options.measure_s));
    } else {
      rows.push_back({hand.arm.name, "piper", arm_if, false, bus_errors[h][0]});
    }
    for (std::size_t k = 0; k < 2; ++k) {
      const Mf4005Config& w = hand.wrist[k];
      const std::string addr = wrist_if + " ID " + std::to_string(w.motor_id);
      if (buses[h][k + 1]) {
        Mf4005Motor m(w, *buses[h][k + 1], clock);
        rows.push_back(check_mf4005(m, addr, std::min(options.measure_s, 0.3)));
      } else {
        rows.push_back({w.name, "mf4005", addr, false, bus_errors[h][k + 1]});
      }
    }
    GraspSerial g(hand.grasp, clock);
    CheckRow gr = check_grasp(g, options.measure_s);
    gr.address = hand.grasp.path;
    rows.push_back(gr);
    if (emulated) {
      EvdevPedal p(hand.pedal, clock, pedal_fds[h]);
      rows.push_back(check_pedal(p, "emulator pipe", options.measure_s));
    } else {
      EvdevPedal p(hand.pedal, clock);
      rows.push_back(check_pedal(p, hand.pedal.path, options.measure_s));
    }
  }
  return rows;
}

std::string format_check_table(const std::vector<CheckRow>& rows) {
  std::size_t wn = 6, wk = 4, wa = 7;
  for (const auto& r : rows) {
    wn = std::max(wn, r.device.size());
    wk = std::max(wk, r.kind.size());
    wa = std::max(wa, r.address.size());
  }
  auto pad = [](const std::string& s, std::size_t w) {
    return s + std::string(w - std::min(w, s.size()), ' ');
  };
  std::string out = pad("DEVICE", wn) + "  " + pad("KIND", wk) + "  " + pad("ADDRESS", wa) +
                    "  RESULT  DETAILS\n";
  int failed = 0;
  for (const auto& r : rows) {
    out += pad(r.device, wn) + "  " + pad(r.kind, wk) + "  " + pad(r.address, wa) + "  " +
           (r.pass ? "pass  " : "FAIL  ") + "  " + r.details + "\n";
    if (!r.pass) ++failed;
  }
  out += std::to_string(rows.size() - static_cast<std::size_t>(failed)) + "/" +
         std::to_string(rows.size()) + " devices pass";
  if (failed > 0) {
    out += "; missing or failing:";
    for (const auto& r : rows) {
      if (!r.pass) out += " " + r.device;
    }
  }
  return out + "\n";
}

}  // namespace openmaster::devices
