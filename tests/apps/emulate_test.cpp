// `openmaster emulate` as a process of its own, and the console's tools against it as another:
// `check` opens the device file emulate wrote (SLCAN over ptys for both PiPERs and all four
// MF4005 axes, the grasp CSV on ptys, each hand's pedal on a FIFO) with the hardware backend and
// every device of both hands passes; a device file emulate did not make is refused before
// anything opens; SIGTERM ends emulate cleanly with its bus counts.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "app_test_support.hpp"

namespace {

using openmaster::app_test::fresh_dir;
using openmaster::app_test::openmaster;
using openmaster::app_test::Proc;
using openmaster::app_test::Result;
namespace fs = std::filesystem;

TEST(EmulateCommand, CheckPassesEveryDeviceOfBothHandsAgainstTheEmulatorProcess) {
  const fs::path dir = fresh_dir("openmaster_emulate", std::to_string(::getpid()));
  // Hardware answers whatever the host is doing: the emulator threads run at SCHED_FIFO 20.
  Proc emu({"emulate", "--dir", (dir / "dev").string(), "--rt-priority", "20"},
           dir.string() + ".log");
  ASSERT_FALSE(emu.wait_line("emulate: ready", 60.0).empty()) << emu.log();
  const fs::path devices = dir / "dev" / "devices.yaml";
  ASSERT_TRUE(fs::exists(devices)) << emu.log();

  const Result check = openmaster("check --config '" + devices.string() + "' --measure-s 0.3");
  EXPECT_EQ(check.exit_code, 0) << check.output;
  EXPECT_NE(check.output.find("10/10 devices pass"), std::string::npos) << check.output;
  EXPECT_NE(check.output.find("hardware backend"), std::string::npos) << check.output;
  for (const char* dev : {"arm-right@1000000", "wrist-left@1000000", "grasp-left", "pedal-right"}) {
    EXPECT_NE(check.output.find(dev), std::string::npos) << dev << "\n" << check.output;
  }

  // A file whose two hands share one PiPER bus: refused, naming the key, before anything opens.
  {
    std::string yaml = openmaster::app_test::slurp(devices);
    const std::string left_arm = "slcan:" + (dir / "dev" / "arm-left").string();
    const std::string right_arm = "slcan:" + (dir / "dev" / "arm-right").string();
    const auto at = yaml.find(left_arm);
    ASSERT_NE(at, std::string::npos) << yaml;
    yaml.replace(at, left_arm.size(), right_arm);
    const fs::path bad = dir / "bad.yaml";
    { std::ofstream(bad) << yaml; }
    const Result refused = openmaster("check --config '" + bad.string() + "'");
    EXPECT_NE(refused.exit_code, 0) << refused.output;
    EXPECT_NE(refused.output.find("hands[1].arm_can.interface"), std::string::npos)
        << refused.output;
  }

  emu.signal(SIGTERM);
  EXPECT_EQ(emu.wait_exit(30.0), 0) << emu.log();
  const std::string log = emu.log();
  EXPECT_NE(log.find("emulate: stopped (Terminated)"), std::string::npos) << log;
  EXPECT_NE(log.find("emulate: hand 0: arm bus"), std::string::npos) << log;
  fs::remove_all(dir);
}

}  // namespace
