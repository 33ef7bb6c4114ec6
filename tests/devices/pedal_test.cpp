#include <linux/input.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "core/clock.hpp"
#include "devices/emulator_pedal.hpp"
#include "devices/pedal_evdev.hpp"
#include "devices/pedal_evdev_decoder.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::devices {
namespace {

constexpr int64_t kMs = 1'000'000;

std::vector<uint8_t> record(uint16_t type, uint16_t code, int32_t value, long sec = 5,
                            long usec = 250) {
  struct input_event ev;
  std::memset(&ev, 0, sizeof(ev));
  ev.input_event_sec = sec;
  ev.input_event_usec = usec;
  ev.type = type;
  ev.code = code;
  ev.value = value;
  std::vector<uint8_t> b(sizeof(ev));
  std::memcpy(b.data(), &ev, sizeof(ev));
  return b;
}

TEST(EvdevDecoder, DecodesHandBuiltRecordsEvenByteByByte) {
  std::vector<uint8_t> s;
  for (const auto& r :
       {record(EV_MSC, MSC_SCAN, 0x70005), record(EV_KEY, 48, 1, 5, 250),
        record(EV_SYN, SYN_REPORT, 0), record(EV_KEY, 30, 1), record(EV_KEY, 48, 2),
        record(EV_KEY, 48, 7), record(EV_SYN, SYN_DROPPED, 0), record(EV_KEY, 48, 0, 6, 0)}) {
    s.insert(s.end(), r.begin(), r.end());
  }
  EvdevDecoder d(48);
  std::vector<EvdevKeyEvent> keys;
  int dropped = 0;
  for (uint8_t byte : s) {
    d.feed(
        &byte, 1, [&](const EvdevKeyEvent& k) { keys.push_back(k); }, [&] { ++dropped; });
  }
  ASSERT_EQ(keys.size(), 2U);
  EXPECT_TRUE(keys[0].pressed);
  EXPECT_EQ(keys[0].event_time_ns, 5'000'250'000);
  EXPECT_FALSE(keys[1].pressed);
  EXPECT_EQ(keys[1].event_time_ns, 6'000'000'000);
  EXPECT_EQ(dropped, 1);
  EXPECT_EQ(d.counters().records, 8U);
  EXPECT_EQ(d.counters().ignored, 4U);  // MSC, SYN_REPORT, other key, autorepeat
  EXPECT_EQ(d.counters().malformed, 1U);
  // a trailing partial record waits for its remaining bytes
  const auto r = record(EV_KEY, 48, 1);
  d.feed(
      r.data(), 10, [&](const EvdevKeyEvent& k) { keys.push_back(k); }, [] {});
  EXPECT_EQ(keys.size(), 2U);
  d.feed(
      r.data() + 10, r.size() - 10, [&](const EvdevKeyEvent& k) { keys.push_back(k); }, [] {});
  EXPECT_EQ(keys.size(), 3U);
}

TEST(EvdevPedal, RawEdgesThroughAPipe) {
  core::SimClock clock(100 * kMs);
  PedalEmulator emu(48);
  EvdevPedalConfig c;
  EvdevPedal pedal(c, clock, emu.take_read_fd());
  pedal.configure();
  pedal.activate();
  PedalEvent e;
  EXPECT_FALSE(pedal.poll(e));
  emu.press();
  ASSERT_TRUE(pedal.poll(e));
  EXPECT_TRUE(e.pressed);
  EXPECT_EQ(e.stamp_ns, 100 * kMs);  // host clock on a non-evdev fd
  EXPECT_TRUE(pedal.pressed());
  EXPECT_FALSE(pedal.poll(e));
  emu.other_key(30, 1);  // another key does nothing
  emu.key(2);            // autorepeat does nothing
  EXPECT_FALSE(pedal.poll(e));
  clock.advance_ns(50 * kMs);
  emu.release();
  emu.press();
  ASSERT_TRUE(pedal.poll(e));
  EXPECT_FALSE(e.pressed);
  ASSERT_TRUE(pedal.poll(e));
  EXPECT_TRUE(e.pressed);
  {
    openmaster::test::AllocGuard guard;
    for (int i = 0; i < 100; ++i) (void)pedal.poll(e);
    EXPECT_EQ(guard.allocations(), 0);
  }
}

TEST(EvdevPedal, DebounceSuppressesBounces) {
  core::SimClock clock(0);
  PedalEmulator emu(48);
  EvdevPedalConfig c;
  c.debounce_ms = 20;
  EvdevPedal pedal(c, clock, emu.take_read_fd());
  pedal.configure();
  pedal.activate();
  PedalEvent e;
  emu.press();
  emu.release();
  emu.press();  // contact bounce
  EXPECT_FALSE(pedal.poll(e));
  clock.advance_ns(10 * kMs);
  EXPECT_FALSE(pedal.poll(e));
  clock.advance_ns(15 * kMs);
  ASSERT_TRUE(pedal.poll(e));
  EXPECT_TRUE(e.pressed);
  EXPECT_EQ(e.stamp_ns, 0);  // stamped at the edge, not when it was confirmed
  EXPECT_FALSE(pedal.poll(e));
  emu.release();  // a release shorter than the debounce time is no edge
  clock.advance_ns(5 * kMs);
  EXPECT_FALSE(pedal.poll(e));
  emu.press();
  clock.advance_ns(30 * kMs);
  EXPECT_FALSE(pedal.poll(e));
  EXPECT_TRUE(pedal.pressed());
}

TEST(EvdevPedal, DeviceLossReadsAsReleasedAndFaults) {
  core::SimClock clock(0);
  PedalEmulator emu(48);
  EvdevPedalConfig c;
  EvdevPedal pedal(c, clock, emu.take_read_fd());
  pedal.configure();
  pedal.activate();
  PedalEvent e;
  emu.press();
  ASSERT_TRUE(pedal.poll(e));
  ASSERT_TRUE(pedal.pressed());
  emu.unplug();
  ASSERT_TRUE(pedal.poll(e));
  EXPECT_FALSE(e.pressed);  // synthetic release: the clutch lets go
  EXPECT_FALSE(pedal.pressed());
  EXPECT_EQ(pedal.state(), DeviceState::kFault);
  EXPECT_EQ(pedal.fault().code, pedal_fault::kLost);
  EXPECT_FALSE(pedal.poll(e));
  EXPECT_FALSE(pedal.clear_fault());  // an fd cannot be reopened
}

TEST(EvdevPedal, BadConfigAndMissingPathThrow) {
  core::SimClock clock;
  EvdevPedalConfig c;
  c.path = "/nonexistent/om-pedal";
  EvdevPedal missing(c, clock);
  try {
    missing.configure();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("om-pedal"), std::string::npos);
  }
  PedalEmulator emu(48);
  c.key_code = 100000;
  EvdevPedal bad(c, clock, emu.take_read_fd());
  EXPECT_THROW(bad.configure(), std::invalid_argument);
}

}  // namespace
}  // namespace openmaster::devices
