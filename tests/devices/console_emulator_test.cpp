// The hardware path end to end in one process: a ConsoleEmulator makes every device of a
// two-hand console (SLCAN adapters on ptys for the PiPERs and the MF4005 axes, the grasp CSV on a
// pty, each hand's pedal as an input-event FIFO), and `check` opens its console_config() with
// the hardware backend — SocketCAN replaced by SLCAN, nothing else different — and every device
// answers. Then a pedal press reaches the right hand's reader only.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "devices/device_check.hpp"
#include "devices/emulator_console.hpp"
#include "devices/pedal_evdev.hpp"

namespace openmaster::devices {
namespace {

namespace fs = std::filesystem;

DevicesConfig shipped_hardware() {
  return core::load_file<DevicesConfig>(std::string(OPENMASTER_SOURCE_DIR) +
                                        "/config/devices_hardware.yaml");
}

ConsoleEmulatorOptions in_dir(const fs::path& dir) {
  ConsoleEmulatorOptions o;
  o.dir = dir.string();
  return o;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("openmaster_consemu_" + std::to_string(::getpid()) + name);
  fs::remove_all(d);
  return d;
}

TEST(ConsoleEmulator, TheHardwareCheckPassesAgainstItOverSlcanPtysAndFifos) {
  const fs::path dir = fresh_dir("check");
  ConsoleEmulator emu(shipped_hardware(), in_dir(dir));
  emu.start();
  const DevicesConfig console = emu.console_config();
  EXPECT_EQ(console.backend, DeviceBackend::kHardware);
  EXPECT_EQ(console.hands[0].arm_can.interface,
            "slcan:" + (dir / "arm-right").string() + "@1000000");
  CheckOptions o;
  o.measure_s = 0.3;
  const auto rows = check_devices(console, o);
  ASSERT_EQ(rows.size(), 10U);
  for (const auto& r : rows)
    EXPECT_TRUE(r.pass) << r.device << " at " << r.address << ": " << r.details;
  const std::string table = format_check_table(rows);
  EXPECT_NE(table.find("10/10 devices pass"), std::string::npos) << table;
  EXPECT_NE(table.find("S-V1.8-8"), std::string::npos) << table;
  std::printf("%s", table.c_str());
  emu.stop();
}

TEST(ConsoleEmulator, EachHandsPedalIsItsOwn) {
  const fs::path dir = fresh_dir("pedal");
  ConsoleEmulator emu(shipped_hardware(), in_dir(dir));
  emu.start();
  const DevicesConfig console = emu.console_config();
  core::SteadyClock clock;
  EvdevPedal right(console.hands[0].pedal, clock), left(console.hands[1].pedal, clock);
  for (EvdevPedal* p : {&right, &left}) {
    p->configure();
    p->activate();
  }
  emu.pedal(0).press();
  PedalEvent e;
  bool got = false;
  for (int i = 0; i < 200 && !got; ++i) {
    got = right.poll(e);
    if (!got) ::usleep(1000);
  }
  ASSERT_TRUE(got);
  EXPECT_TRUE(e.pressed);
  EXPECT_FALSE(left.poll(e));
  // The left pedal unplugged: its hand's reader loses it, the right one is untouched.
  emu.pedal(1).unplug();
  for (int i = 0; i < 200 && left.state() != DeviceState::kFault; ++i) {
    (void)left.poll(e);
    ::usleep(1000);
  }
  EXPECT_EQ(left.state(), DeviceState::kFault);
  EXPECT_EQ(right.state(), DeviceState::kActive);
  emu.stop();
}

}  // namespace
}  // namespace openmaster::devices
