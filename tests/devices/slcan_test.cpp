// The SLCAN backend: the Lawicel line format against lines written out by hand from the protocol
// (not from the encoder), the stream splitter, the interface names; then a host SlcanPort over a
// real pty against the adapter emulator — set-up, frames both ways, acceptance filters per
// endpoint, status flags → bus state, a refusing, a silent and an unplugged adapter — and the
// PiPER driver over SLCAN against a PiPER emulator running in a separate process.

#include <dirent.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "core/clock.hpp"
#include "core/realtime.hpp"
#include "devices/can_open.hpp"
#include "devices/can_slcan.hpp"
#include "devices/can_virtual.hpp"
#include "devices/emulator_piper.hpp"
#include "devices/emulator_runner.hpp"
#include "devices/emulator_slcan.hpp"
#include "devices/piper_arm.hpp"

namespace openmaster::devices {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

std::string encode(const CanFrame& f) {
  std::array<char, slcan::kMaxLine> b{};
  return {b.data(), slcan::encode_frame(f, b)};
}

CanFrame frame(uint32_t id, std::initializer_list<uint8_t> data, uint8_t flags = 0) {
  CanFrame f;
  f.id = id;
  f.flags = flags;
  f.dlc = static_cast<uint8_t>(data.size());
  std::size_t i = 0;
  for (uint8_t b : data) f.data[i++] = b;
  return f;
}

TEST(Slcan, FramesEncodeAsTheProtocolWritesThem) {
  // Lawicel: t + 3 hex id + DLC + 2 hex per byte + CR; T + 8 hex id; r/R remote (no data).
  EXPECT_EQ(encode(frame(0x123, {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88})),
            "t12381122334455667788\r");
  EXPECT_EQ(encode(frame(0x15A, {0xAB, 0x0F})), "t15A2AB0F\r");
  EXPECT_EQ(encode(frame(0x000, {})), "t0000\r");
  EXPECT_EQ(encode(frame(0x1ABCDEF0, {0x01}, can_flags::kExtended)), "T1ABCDEF0101\r");
  CanFrame r = frame(0x4AF, {}, can_flags::kRtr);
  r.dlc = 8;
  EXPECT_EQ(encode(r), "r4AF8\r");
  CanFrame rx = frame(0x00000001, {}, can_flags::kExtended | can_flags::kRtr);
  rx.dlc = 0;
  EXPECT_EQ(encode(rx), "R000000010\r");
  // Not sendable: an error frame, DLC 9, an id wider than its kind.
  EXPECT_EQ(encode(frame(0x1, {}, can_flags::kError)), "");
  CanFrame big = frame(0x1, {});
  big.dlc = 9;
  EXPECT_EQ(encode(big), "");
  EXPECT_EQ(encode(frame(0x800, {})), "");
}

TEST(Slcan, LinesFromTheAdapterParse) {
  using slcan::LineKind;
  auto l = slcan::parse_line("t2A180011223344556677");
  ASSERT_EQ(l.kind, LineKind::kFrame) << l.error;
  EXPECT_EQ(l.frame.id, 0x2A1U);
  EXPECT_EQ(l.frame.dlc, 8);
  EXPECT_EQ(l.frame.flags, 0);
  EXPECT_EQ(l.frame.data[0], 0x00);
  EXPECT_EQ(l.frame.data[7], 0x77);
  // With the adapter's 4-digit millisecond timestamp appended.
  l = slcan::parse_line("t2511FF1A2B");
  ASSERT_EQ(l.kind, LineKind::kFrame) << l.error;
  EXPECT_EQ(l.frame.dlc, 1);
  EXPECT_EQ(l.frame.data[0], 0xFF);
  l = slcan::parse_line("T1FFFFFFF2beef");  // lower-case hex accepted
  ASSERT_EQ(l.kind, LineKind::kFrame) << l.error;
  EXPECT_TRUE(l.frame.extended());
  EXPECT_EQ(l.frame.id, 0x1FFFFFFFU);
  EXPECT_EQ(l.frame.data[1], 0xEF);
  l = slcan::parse_line("r1238");
  ASSERT_EQ(l.kind, LineKind::kFrame) << l.error;
  EXPECT_TRUE(l.frame.rtr());
  EXPECT_EQ(l.frame.dlc, 8);

  EXPECT_EQ(slcan::parse_line("").kind, LineKind::kOk);
  EXPECT_EQ(slcan::parse_line("z").kind, LineKind::kQueued);
  EXPECT_EQ(slcan::parse_line("Z").kind, LineKind::kQueued);
  l = slcan::parse_line("F24");
  ASSERT_EQ(l.kind, LineKind::kStatus);
  EXPECT_EQ(l.status, 0x24);
  EXPECT_EQ(slcan::state_from_status(0x24), CanBusState::kErrorPassive);
  EXPECT_EQ(slcan::state_from_status(0x04), CanBusState::kErrorWarning);
  EXPECT_EQ(slcan::state_from_status(0x00), CanBusState::kErrorActive);
  l = slcan::parse_line("V1013");
  ASSERT_EQ(l.kind, LineKind::kVersion);
  EXPECT_EQ(l.text, "1013");

  // Malformed: each named.
  for (const char* bad : {"t12", "t12G8", "t1239", "t123811", "t1238001122334455667", "x",
                          "T2000000010", "t1231GG", "F2", "t1231AAxyz1"}) {
    l = slcan::parse_line(bad);
    EXPECT_EQ(l.kind, LineKind::kMalformed) << bad;
    EXPECT_STRNE(l.error, "") << bad;
  }
}

TEST(Slcan, TheSplitterCutsAtCarriageReturnAndBoundsItsLine) {
  slcan::LineSplitter s;
  std::vector<std::string> lines;
  int bells = 0, overlong = 0;
  const std::string stream = "t1230\r\n\a" + std::string(40, '1') + "\rz\r";
  for (char c : stream) {
    switch (s.feed(c)) {
      case slcan::LineSplitter::Event::kLine:
        lines.emplace_back(s.line());
        break;
      case slcan::LineSplitter::Event::kBell:
        ++bells;
        break;
      case slcan::LineSplitter::Event::kOverlong:
        ++overlong;
        break;
      case slcan::LineSplitter::Event::kNone:
        break;
    }
  }
  ASSERT_EQ(lines.size(), 2U);
  EXPECT_EQ(lines[0], "t1230");
  EXPECT_EQ(lines[1], "z");
  EXPECT_EQ(bells, 1);
  EXPECT_EQ(overlong, 1);
}

TEST(Slcan, InterfaceNamesParseOrSayWhy) {
  EXPECT_TRUE(is_slcan_interface("slcan:/dev/ttyACM0"));
  EXPECT_FALSE(is_slcan_interface("can0"));
  SlcanConfig c = SlcanConfig::parse("slcan:/dev/ttyACM0@500000");
  EXPECT_EQ(c.path, "/dev/ttyACM0");
  EXPECT_EQ(c.bitrate, 500'000U);
  EXPECT_EQ(SlcanConfig::parse("slcan:/dev/ttyACM1").bitrate, 1'000'000U);
  try {
    (void)SlcanConfig::parse("slcan:/dev/ttyACM0@1234");
    ADD_FAILURE() << "bitrate 1234 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1234"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)SlcanConfig::parse("slcan:"), std::invalid_argument);
  EXPECT_EQ(slcan::bitrate_code(1'000'000), 8);
  EXPECT_EQ(slcan::bitrate_code(10'000), 0);
  EXPECT_FALSE(slcan::bitrate_code(1'000'001));
}

fs::path temp_link(const std::string& name) {
  return fs::temp_directory_path() /
         ("openmaster_slcan_" + std::to_string(::getpid()) + "_" + name);
}

template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout = 2000ms) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return pred();
}

// Host and adapter over one pty in this process: the protocol both ways.
struct PtyRig {
  core::SteadyClock clock;
  VirtualCanBus bus{clock, "bus"};
  std::unique_ptr<VirtualCanEndpoint> device = bus.open("device");
  std::string link;  // the stable name the host opens (as /dev/serial/by-id/…)
  SlcanAdapterEmulator adapter;
  explicit PtyRig(const std::string& name)
      : link(temp_link(name).string()), adapter({.link_path = link}, bus) {
    adapter.start();
  }
  SlcanConfig config() const {
    SlcanConfig c;
    c.path = link;
    c.reply_timeout_ms = 300;
    c.status_period_ms = 20;
    c.stale_status_ms = 200;
    return c;
  }
};

TEST(SlcanPort, OpensTheChannelAndCarriesFramesBothWaysThroughEachEndpointsFilters) {
  PtyRig rig("frames");
  SlcanPort port(rig.config());
  EXPECT_EQ(port.version(), "1013");
  EXPECT_EQ(rig.adapter.stats().bitrate_code, 8U);  // S8: 1 Mbit/s
  EXPECT_TRUE(rig.adapter.stats().open);
  EXPECT_EQ(port.state(), CanBusState::kErrorActive);

  auto a = port.open_endpoint("a");
  auto b = port.open_endpoint("b");
  const CanFilter fa{0x141, 0x7FF, false};
  a->set_filters({&fa, 1});  // a: only 0x141; b: everything
  // host → bus
  ASSERT_TRUE(a->send(frame(0x141, {1, 2, 3, 4, 5, 6, 7, 8})));
  ASSERT_TRUE(b->send(frame(0x1ABCDEF0, {9}, can_flags::kExtended)));
  CanFrame got;
  ASSERT_TRUE(rig.device->wait_receive(got, 1'000'000'000));
  EXPECT_EQ(got.id, 0x141U);
  EXPECT_EQ(got.data[7], 8);
  ASSERT_TRUE(rig.device->wait_receive(got, 1'000'000'000));
  EXPECT_TRUE(got.extended());
  EXPECT_EQ(got.id, 0x1ABCDEF0U);
  // bus → host: both endpoints see 0x141, only b sees 0x2A1
  ASSERT_TRUE(rig.device->send(frame(0x2A1, {0xAA})));
  ASSERT_TRUE(rig.device->send(frame(0x141, {0xBB, 0xCC})));
  ASSERT_TRUE(b->wait_receive(got, 1'000'000'000));
  EXPECT_EQ(got.id, 0x2A1U);
  EXPECT_GT(got.stamp_ns, 0);
  ASSERT_TRUE(b->wait_receive(got, 1'000'000'000));
  EXPECT_EQ(got.id, 0x141U);
  ASSERT_TRUE(a->wait_receive(got, 1'000'000'000));
  EXPECT_EQ(got.id, 0x141U);
  EXPECT_EQ(got.dlc, 2);
  EXPECT_EQ(got.data[1], 0xCC);
  EXPECT_FALSE(a->receive(got));
  EXPECT_TRUE(eventually([&] { return port.stats().queued_acks == 2; }));
  EXPECT_EQ(port.stats().bells, 0U);
  EXPECT_EQ(port.stats().malformed, 0U);
  EXPECT_EQ(a->stats().tx_frames, 1U);
  EXPECT_EQ(a->stats().rx_frames, 1U);
  EXPECT_EQ(b->stats().rx_frames, 2U);
}

// Threads of this process on SCHED_FIFO at `priority`.
int fifo_threads_at(int priority) {
  int n = 0;
  DIR* d = ::opendir("/proc/self/task");
  if (d == nullptr) return -1;
  while (const dirent* e = ::readdir(d)) {
    const int tid = std::atoi(e->d_name);
    if (tid <= 0) continue;
    sched_param sp{};
    if (::sched_getscheduler(tid) == SCHED_FIFO && ::sched_getparam(tid, &sp) == 0 &&
        sp.sched_priority == priority) {
      ++n;
    }
  }
  ::closedir(d);
  return n;
}

// `console --devices hardware --rt-priority N` puts the buses' readers on SCHED_FIFO: a reader
// left time-shared starved beside busy processes and the PiPER's feedback watchdog tripped.
TEST(SlcanPort, TheReaderTakesTheDeviceIoPriority) {
  sched_param probe{};
  probe.sched_priority = 7;
  std::thread t([&] {
    probe.sched_priority = pthread_setschedparam(pthread_self(), SCHED_FIFO, &probe) == 0 ? 7 : 0;
  });
  t.join();
  if (probe.sched_priority == 0) GTEST_SKIP() << "SCHED_FIFO not permitted here";
  PtyRig rig("prio");
  {
    SlcanPort plain(rig.config());  // default: time-shared
    EXPECT_EQ(fifo_threads_at(7), 0);
  }
  core::set_device_io_priority(7);
  {
    SlcanPort port(rig.config());
    EXPECT_EQ(fifo_threads_at(7), 1);  // its reader, and nothing else of this process
  }
  core::set_device_io_priority(0);
  EXPECT_EQ(fifo_threads_at(7), 0);
}

// Set-up pairs each answer with the command sent before it. An answer more than asked for
// (the previous owner's last 'C', answered after the device was opened again: seen in CI as
// "the adapter refused 'S8' (BEL)") must not put the commands after it one off.
TEST(SlcanPort, AnAnswerMoreThanAskedForDoesNotPutTheSetUpOneOff) {
  PtyRig rig("extra");
  {
    SlcanPort first(rig.config());
    EXPECT_TRUE(rig.adapter.stats().open);
  }
  EXPECT_FALSE(rig.adapter.stats().open);  // the destructor's 'C' was answered before it returned
  // A slow adapter (each answer 5 ms after its command) and the empty command's CR once more
  // 7 ms after it, while 'S8' waits for its answer: taken as that, every later answer would be
  // one off (the version taken from the answer to 'O').
  rig.adapter.set_answer_delay_ms(5);
  rig.adapter.repeat_next_answer(7);
  SlcanPort port(rig.config());
  EXPECT_EQ(port.version(), "1013");
  EXPECT_EQ(rig.adapter.stats().bitrate_code, 8U);
  EXPECT_TRUE(rig.adapter.stats().open);
  EXPECT_EQ(port.state(), CanBusState::kErrorActive);
}

TEST(SlcanPort, StatusFlagsBecomeTheBusStateAndASilentAdapterIsDown) {
  PtyRig rig("status");
  SlcanPort port(rig.config());
  ASSERT_EQ(port.state(), CanBusState::kErrorActive);
  rig.adapter.set_status_flags(slcan::status::kErrorWarning);
  EXPECT_TRUE(eventually([&] { return port.state() == CanBusState::kErrorWarning; }));
  rig.adapter.set_status_flags(slcan::status::kErrorPassive | slcan::status::kErrorWarning);
  EXPECT_TRUE(eventually([&] { return port.state() == CanBusState::kErrorPassive; }));
  rig.adapter.set_status_flags(0);
  EXPECT_TRUE(eventually([&] { return port.state() == CanBusState::kErrorActive; }));
  // The adapter stops answering (hung firmware, the node stays): down after stale_status_ms.
  rig.adapter.set_unresponsive(true);
  EXPECT_TRUE(eventually([&] { return port.state() == CanBusState::kDown; }));
  auto e = port.open_endpoint("e");
  EXPECT_FALSE(e->send(frame(0x100, {1})));
  EXPECT_EQ(e->stats().tx_dropped, 1U);
}

TEST(SlcanPort, AnUnpluggedAdapterIsDownAndSendsFail) {
  PtyRig rig("unplug");
  SlcanPort port(rig.config());
  auto e = port.open_endpoint("e");
  ASSERT_TRUE(e->send(frame(0x100, {1})));
  rig.adapter.hang_up();
  EXPECT_TRUE(eventually([&] { return e->bus_state() == CanBusState::kDown; }));
  EXPECT_FALSE(e->send(frame(0x100, {2})));
}

TEST(SlcanPort, SetUpRefusesWhatIsNotAnAdapterNamingThePathAndTheCommand) {
  // Not a device at all.
  try {
    SlcanConfig c;
    c.path = temp_link("absent").string();
    SlcanPort port(c);
    ADD_FAILURE() << "opened a missing device";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
  // A pty that never answers (a serial device that is not an SLCAN adapter).
  PtyRig rig("silent");
  rig.adapter.set_unresponsive(true);
  try {
    SlcanPort port(rig.config());
    ADD_FAILURE() << "opened a silent device";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(rig.link), std::string::npos) << what;
    EXPECT_NE(what.find("no reply to 'S8'"), std::string::npos) << what;
  }
  // A bitrate the protocol has no code for.
  SlcanConfig c = rig.config();
  c.bitrate = 333'333;
  EXPECT_THROW(SlcanPort{c}, std::invalid_argument);
}

TEST(SlcanPort, GarbageFromTheAdapterIsCountedAndFramesAroundItArrive) {
  PtyRig rig("garbage");
  SlcanPort port(rig.config());
  auto e = port.open_endpoint("e");
  const SlcanPortStats before = port.stats();
  // A frame, a malformed line, an overlong line, a stray BEL, a frame with a bad DLC, a frame.
  ASSERT_TRUE(rig.adapter.write_raw("t2511AA\rt12\r" + std::string(60, '7') + "\r\at1239\r"));
  ASSERT_TRUE(rig.device->send(frame(0x252, {0xBB})));
  CanFrame got;
  ASSERT_TRUE(e->wait_receive(got, 1'000'000'000));
  EXPECT_EQ(got.id, 0x251U);
  EXPECT_EQ(got.data[0], 0xAA);
  ASSERT_TRUE(e->wait_receive(got, 1'000'000'000));
  EXPECT_EQ(got.id, 0x252U);
  const SlcanPortStats after = port.stats();
  EXPECT_EQ(after.malformed - before.malformed, 3U);  // "t12", the overlong line, "t1239"
  EXPECT_EQ(after.bells - before.bells, 1U);
  EXPECT_EQ(after.frames - before.frames, 2U);
}

TEST(CanBusOpener, OneSlcanPortPerPathSharedByTheDriversOnThatBus) {
  PtyRig rig("opener");
  CanBusOpener opener;
  SocketCanConfig c;
  c.interface = "slcan:" + rig.link + "@1000000";
  auto w0 = opener.open(c, "wrist-0");
  auto w1 = opener.open(c, "wrist-1");
  ASSERT_NE(opener.slcan_port(rig.link), nullptr);
  EXPECT_STREQ(w0->name(), "wrist-0");
  // Both endpoints see a reply from the bus, as two sockets on one interface do.
  ASSERT_TRUE(rig.device->send(frame(0x141, {0x9C})));
  CanFrame f;
  EXPECT_TRUE(w0->wait_receive(f, 1'000'000'000));
  EXPECT_TRUE(w1->wait_receive(f, 1'000'000'000));
  EXPECT_EQ(rig.adapter.stats().opens, 1U);  // one port: the channel was opened once
  c.interface = "slcan:" + rig.link + "@500000";
  try {
    (void)opener.open(c, "other");
    ADD_FAILURE() << "a second bitrate on one bus accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("one bitrate per bus"), std::string::npos) << e.what();
  }
  // A SocketCAN name still opens SocketCAN (this kernel has none: its error names the interface).
  c.interface = "can-openmaster-absent";
  try {
    (void)opener.open(c, "arm");
    ADD_FAILURE() << "opened a missing SocketCAN interface";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("can-openmaster-absent"), std::string::npos) << e.what();
  }
}

// The PiPER driver over SLCAN against a PiPER emulator in another process: the child runs the
// emulator, its 1 kHz plant and the SLCAN adapter on a pty; the parent drives the arm through
// SlcanPort exactly as on hardware and reads back, through a pipe, what the emulated drives
// decoded.
TEST(SlcanPort, ThePiperDriverRunsOverSlcanAgainstAnEmulatorInAnotherProcess) {
  const fs::path link = temp_link("piper");
  int ready[2], result[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(result), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(ready[0]);
    ::close(result[0]);
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    ::pthread_sigmask(SIG_BLOCK, &set, nullptr);  // threads inherit: only sigwait takes it
    int code = 0;
    try {
      core::SteadyClock clock;
      VirtualCanBus bus(clock, "can-arm");
      PiperEmulator emu(PiperEmulatorConfig{}, bus, clock.now_ns());
      SlcanAdapterEmulator adapter({.link_path = link.string()}, bus);
      adapter.start();
      EmulatorRunner runner([&emu](int64_t now) { emu.step(now); }, clock, 1'000'000);
      runner.start();
      (void)!::write(ready[1], "r", 1);
      int sig = 0;
      ::sigwait(&set, &sig);
      runner.stop();
      const ArmVector tau = emu.commanded_tau_ff_nm();
      const auto k = emu.counters();
      char buf[512];
      const int n = std::snprintf(buf, sizeof(buf), "%.6f %.6f %.6f %.6f %.6f %.6f %llu %llu %llu",
                                  tau[0], tau[1], tau[2], tau[3], tau[4], tau[5],
                                  static_cast<unsigned long long>(k.mit_frames),
                                  static_cast<unsigned long long>(k.crc_errors),
                                  static_cast<unsigned long long>(k.mit_ignored));
      (void)!::write(result[1], buf, static_cast<std::size_t>(n));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "emulator process: %s\n", e.what());
      code = 1;
    }
    ::_exit(code);
  }
  ::close(ready[1]);
  ::close(result[1]);
  char r = 0;
  ASSERT_EQ(::read(ready[0], &r, 1), 1) << "the emulator process did not start";

  // Whatever fails below, the emulator process does not outlive the test.
  struct ChildGuard {
    pid_t pid;
    ~ChildGuard() {
      if (pid <= 0) return;
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  } guard{child};
  const ArmVector tau{0.5, -0.6, 0.4, 0.1, -0.1, 0.05};
  ArmFeedback fb;
  ArmVector lsb{};
  uint64_t malformed = 0, bells = 0;
  std::array<char, 512> buf{};
  {
    SlcanConfig sc;
    sc.path = link.string();
    SlcanPort port(sc);
    auto can = port.open_endpoint("arm");
    core::SteadyClock clock;
    PiperConfig pc;
    PiperArm arm(pc, *can, clock);
    arm.configure();
    arm.activate();
    ASSERT_EQ(arm.state(), DeviceState::kActive);
    MitCommand cmd;
    cmd.tau_ff_nm = tau;
    // 0.5 s of 200 Hz cycles on the wall clock.
    auto next = std::chrono::steady_clock::now();
    int ok_reads = 0;
    for (int i = 0; i < 100; ++i) {
      if (arm.read(fb)) ++ok_reads;
      ASSERT_TRUE(arm.write(cmd)) << "cycle " << i;
      next += 5ms;
      std::this_thread::sleep_until(next);
    }
    EXPECT_GE(ok_reads, 95);
    ASSERT_TRUE(arm.read(fb));
    for (std::size_t j = 0; j < kArmJoints; ++j) {
      EXPECT_GT(fb.qd_rad_s[j] * tau[j], 0.0) << "J" << j + 1 << ": moves with its torque";
      const auto& codec = arm.codec();
      lsb[j] = 2.0 * codec.wire_torque_limit() / ((1 << codec.torque_bits()) - 1) *
               codec.torque_divisor[j];
    }
    malformed = port.stats().malformed;
    bells = port.stats().bells;
    // What the drives decoded, while the arm is still commanded: the emulator reports and ends.
    ::kill(child, SIGTERM);
    const ssize_t n = ::read(result[0], buf.data(), buf.size() - 1);
    ASSERT_GT(n, 0) << "no report from the emulator process";
    arm.deactivate();
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  guard.pid = 0;
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  double got[6];
  unsigned long long mit = 0, crc = 0, ignored = 0;
  ASSERT_EQ(std::sscanf(buf.data(), "%lf %lf %lf %lf %lf %lf %llu %llu %llu", &got[0], &got[1],
                        &got[2], &got[3], &got[4], &got[5], &mit, &crc, &ignored),
            9)
      << buf.data();
  // The emulated drives decoded the commanded torque (its own MIT tables), within half a
  // torque LSB of each joint's band.
  for (std::size_t j = 0; j < kArmJoints; ++j) {
    EXPECT_NEAR(got[j], tau[j], 0.5 * lsb[j] + 1e-9) << "J" << j + 1;
  }
  EXPECT_GE(mit, 6U * 95U);
  EXPECT_EQ(crc, 0U);
  EXPECT_EQ(ignored, 0U);
  EXPECT_EQ(malformed, 0U);
  EXPECT_EQ(bells, 0U);
  std::printf("over SLCAN in another process: %llu MIT frames decoded, 0 CRC errors\n", mit);
}

}  // namespace
}  // namespace openmaster::devices
