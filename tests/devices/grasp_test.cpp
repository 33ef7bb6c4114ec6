#include <stdlib.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "devices/emulator_grasp.hpp"
#include "devices/grasp_serial.hpp"
#include "devices/grasp_serial_parser.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::devices {
namespace {

std::vector<double> feed(GraspLineParser& p, const std::string& s) {
  std::vector<double> out;
  p.feed(s.data(), s.size(), [&](double a) { out.push_back(a); });
  return out;
}

TEST(GraspParser, DefaultFormatWithHeaderExtraColumnsAndLineEnds) {
  GraspLineParser p{GraspLineFormat{}};
  EXPECT_EQ(feed(p, "angle_deg,t_ms\r\n45.25,100\r\n"), (std::vector<double>{45.25}));
  EXPECT_EQ(p.counters().headers, 1U);
  EXPECT_EQ(feed(p, "10.5,1,2,3,foo\n7\r8.5\r\n\r\n"), (std::vector<double>{10.5, 7.0, 8.5}));
  EXPECT_EQ(feed(p, " 12.0 ,x\n+3.5\n-1e1\n"), (std::vector<double>{12.0, 3.5, -10.0}));
  EXPECT_EQ(p.counters().garbage, 0U);
  EXPECT_EQ(p.counters().samples, 7U);
}

TEST(GraspParser, HeaderMovesTheAngleColumn) {
  GraspLineParser p{GraspLineFormat{}};
  EXPECT_TRUE(feed(p, "t_ms,status,Angle(deg)\n").empty());
  EXPECT_EQ(p.angle_column(), 2);
  EXPECT_EQ(feed(p, "100,1,33.3\n"), (std::vector<double>{33.3}));
}

TEST(GraspParser, GarbageIsCountedAndSkipped) {
  GraspLineParser p{GraspLineFormat{}};
  const auto got = feed(p, "hello\n1.2.3\nnan\ninf\n999999\n,5\n\x01\x02\xff\n   \n20.0\n");
  EXPECT_EQ(got, (std::vector<double>{20.0}));
  EXPECT_EQ(p.counters().garbage, 7U);  // hello, 1.2.3, nan, inf, out of range, empty field, binary
  EXPECT_EQ(p.counters().samples, 1U);
}

TEST(GraspParser, PartialLinesAcrossReadsAndOverlongLines) {
  GraspLineParser p{GraspLineFormat{}};
  EXPECT_TRUE(feed(p, "12.").empty());
  EXPECT_EQ(feed(p, "75\n"), (std::vector<double>{12.75}));
  EXPECT_TRUE(feed(p, std::string(1000, '7')).empty());  // no line end for 1000 bytes
  EXPECT_EQ(feed(p, "\n5\n"), (std::vector<double>{5.0}));
  EXPECT_EQ(p.counters().too_long, 1U);
  p.feed("9", 1, [](double) {});
  p.reset_line();  // reconnect: the half line is dropped
  EXPECT_EQ(feed(p, "1\n"), (std::vector<double>{1.0}));
}

TEST(GraspParser, ConfigurableColumnDelimiterAndRange) {
  GraspLineFormat f;
  f.delimiter = ";";
  f.angle_column = 1;
  f.min_deg = 0;
  f.max_deg = 360;
  GraspLineParser p{f};
  EXPECT_EQ(feed(p, "1;200.5;x\n1;-3\n1;361\n"), (std::vector<double>{200.5}));
  EXPECT_EQ(p.counters().garbage, 2U);
  f.delimiter = ";;";
  EXPECT_THROW(GraspLineParser{f}, std::invalid_argument);
  f.delimiter = ",";
  f.angle_column = -1;
  EXPECT_THROW(GraspLineParser{f}, std::invalid_argument);
}

class GraspSerialTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/om-grasp-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    link_ = dir_ + "/xiao";
  }
  void TearDown() override {
    ::unlink(link_.c_str());
    ::rmdir(dir_.c_str());
  }
  template <class P>
  static bool wait_for(P pred, int timeout_ms) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < until) {
      if (pred()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return pred();
  }
  std::string dir_, link_;
};

TEST_F(GraspSerialTest, StreamsAtTheEmulatorRateAndSurvivesUnplug) {
  GraspEmulatorConfig ec;
  ec.link_path = link_;
  GraspEmulator emu(ec);
  core::SteadyClock clock;
  GraspSerialConfig c;
  c.path = link_;
  GraspSerial sensor(c, clock);
  sensor.configure();
  EXPECT_EQ(sensor.state(), DeviceState::kInactive);
  sensor.activate();
  emu.start();
  GraspSample s;
  ASSERT_TRUE(wait_for([&] { return sensor.read(s); }, 1000));
  EXPECT_NEAR(s.angle_deg, 120.0, 1e-9);
  EXPECT_EQ(sensor.state(), DeviceState::kActive);
  emu.set_angle_deg(-20.0);  // wraps into [0, 360)
  ASSERT_TRUE(
      wait_for([&] { return sensor.read(s) && std::abs(s.angle_deg - 340.0) < 1e-9; }, 500));
  // The sensor streams at the emulator's rate: counted on the producer's own sequence, every line
  // the emulator has written is parsed, once (no wall-clock window; the wait is only a hang
  // guard). The rate estimate itself is checked on simulated time (RateIsCountedOnTheSensorClock…).
  ASSERT_TRUE(wait_for([&] { return emu.lines_written() >= 100; }, 5000));
  const uint64_t written = emu.lines_written();
  ASSERT_TRUE(wait_for([&] { return sensor.stats().parser.samples >= written; }, 5000))
      << sensor.stats().parser.samples << " of " << written << " lines parsed";
  const GraspSerialStats st = sensor.stats();
  EXPECT_LE(st.parser.samples, emu.lines_written());  // nothing parsed twice or invented
  EXPECT_EQ(st.parser.headers, 1U);
  EXPECT_EQ(st.parser.garbage, 0U);
  ASSERT_TRUE(emu.write_raw("#boot\r\nGARBAGE;;\r\n"));
  ASSERT_TRUE(wait_for([&] { return sensor.stats().parser.garbage == 2U; }, 500));
  {
    openmaster::test::AllocGuard guard;
    for (int i = 0; i < 100; ++i) (void)sensor.read(s);
    EXPECT_EQ(guard.allocations(), 0);
  }
  // unplug: flagged, read() refuses the stale sample
  emu.unplug();
  ASSERT_TRUE(wait_for([&] { return sensor.fault().code == grasp_fault::kDisconnected; }, 500));
  EXPECT_EQ(sensor.state(), DeviceState::kFault);
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  EXPECT_FALSE(sensor.read(s));
  // replug behind the same path: reconnects and streams again
  emu.set_angle_deg(77.0);
  emu.plug();
  ASSERT_TRUE(
      wait_for([&] { return sensor.read(s) && std::abs(s.angle_deg - 77.0) < 1e-9; }, 2000));
  EXPECT_EQ(sensor.state(), DeviceState::kActive);
  EXPECT_EQ(sensor.stats().connects, 2U);
  EXPECT_GE(sensor.stats().disconnects, 1U);
  emu.stop();
  sensor.deactivate();
  EXPECT_EQ(sensor.state(), DeviceState::kInactive);
}

TEST_F(GraspSerialTest, RateIsCountedOnTheSensorClockFromEveryLine) {
  // Lockstep: the test is the producer (write_sample, no emulator thread) and the sensor's clock
  // is simulated, so the rate estimate (samples per ≥ 0.5-s window of the sensor's clock) has
  // exact inputs: one line per producer period p at t_k = t0 + k·p, each parsed before the
  // clock moves on. Over any whole window it is (samples in it) / (their span) = 1/p exactly;
  // the first window starts at activate(), not on a sample, so only later windows are exact.
  GraspEmulatorConfig ec;
  ec.link_path = link_;
  GraspEmulator emu(ec);
  const int64_t t0_ns = 1'000'000'000;
  core::SimClock clock(t0_ns);
  GraspSerialConfig c;
  c.path = link_;
  GraspSerial sensor(c, clock);
  sensor.configure();
  sensor.activate();
  ASSERT_TRUE(wait_for([&] { return sensor.connected(); }, 5000));
  const auto period_ns = static_cast<int64_t>(1e9 / ec.rate_hz);  // the configured 167 Hz
  constexpr uint64_t kLines = 300;  // 1.8 s: windows close at lines 84, 168 and 252
  for (uint64_t k = 0; k < kLines; ++k) {
    const int64_t t_ns = t0_ns + static_cast<int64_t>(k) * period_ns;
    clock.set_ns(t_ns);
    ASSERT_TRUE(emu.write_sample(30.0 + 0.01 * static_cast<double>(k), (t_ns - t0_ns) / 1'000'000));
    // hang guard only: the count, not the time, is what is checked
    ASSERT_TRUE(wait_for([&] { return sensor.stats().parser.samples == k + 1; }, 5000))
        << "line " << k;
    GraspSample s;
    ASSERT_TRUE(sensor.read(s));
    EXPECT_EQ(s.stamp_ns, t_ns);
    EXPECT_EQ(s.count, k + 1);
  }
  sensor.deactivate();  // joins the reader: its last rate update is visible
  const GraspSerialStats st = sensor.stats();
  EXPECT_EQ(st.parser.samples, emu.lines_written());
  EXPECT_EQ(st.parser.headers, 1U);
  EXPECT_NEAR(st.rate_hz, 1e9 / static_cast<double>(period_ns), 1e-6);
  EXPECT_NEAR(st.rate_hz, ec.rate_hz, 0.01);
}

TEST_F(GraspSerialTest, SilentSensorGoesStale) {
  GraspEmulatorConfig ec;
  ec.link_path = link_;
  GraspEmulator emu(ec);
  core::SteadyClock clock;
  GraspSerialConfig c;
  c.path = link_;
  GraspSerial sensor(c, clock);
  sensor.configure();
  sensor.activate();
  emu.start();
  GraspSample s;
  ASSERT_TRUE(wait_for([&] { return sensor.read(s); }, 1000));
  emu.stop();  // plugged but silent (firmware hung)
  ASSERT_TRUE(wait_for([&] { return sensor.fault().code == grasp_fault::kStale; }, 500));
  EXPECT_FALSE(sensor.read(s));
  EXPECT_TRUE(sensor.connected());
}

TEST_F(GraspSerialTest, MissingDeviceIsASetupErrorNamingThePath) {
  core::SteadyClock clock;
  GraspSerialConfig c;
  c.path = dir_ + "/nothing-here";
  GraspSerial sensor(c, clock);
  try {
    sensor.configure();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nothing-here"), std::string::npos) << e.what();
  }
  EXPECT_THROW(sensor.activate(), std::logic_error);
}

}  // namespace
}  // namespace openmaster::devices
