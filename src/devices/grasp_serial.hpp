#pragma once
// Grasp sensor on a USB CDC serial port (implements GraspSensor): the XIAO nRF52840 streams CSV
// lines (~167 Hz) with the AS5600 shaft angle in degrees; parsing rules in grasp_serial_parser.hpp.
//
// A background thread opens the port (termios raw, VMIN = VTIME = 0, non-blocking), reads and
// parses lines and publishes the newest sample through a seqlock. read() on the control path
// only copies that sample: no syscall, no lock, no allocation.
//
// Unplug: a read error / hang-up closes the port, the sensor reports Fault(kDisconnected) and the
// thread retries the same path every reconnect_period_ms — use the stable udev path
// (/dev/serial/by-id/…), which survives re-enumeration. When samples flow again the state returns
// to Active by itself (a sensor has nothing to make safe). No sample for stale_after_ms →
// Fault(kStale) and read() returns false until fresh samples arrive.

#include <atomic>
#include <string>
#include <thread>

#include "core/clock.hpp"
#include "devices/grasp_sensor.hpp"
#include "devices/grasp_serial_parser.hpp"

namespace openmaster::devices {

struct GraspSerialConfig {
  std::string name = "grasp";
  std::string path = "/dev/serial/by-id/usb-Seeed_XIAO_nRF52840_Sense-if00";
  int baud = 115200;  // ignored by USB CDC, set for USB-serial bridges
  GraspLineFormat format;
  int stale_after_ms = 50;        // ≈ 8 periods at 167 Hz, ms
  int reconnect_period_ms = 200;  // retry period after unplug, ms
  template <class V>
  void visit(V& v) {
    v("name", name);
    v("path", path);
    v("baud", baud);
    v("format", format);
    v("stale_after_ms", stale_after_ms);
    v("reconnect_period_ms", reconnect_period_ms);
  }
};

namespace grasp_fault {
inline constexpr uint32_t kDisconnected = 1;
inline constexpr uint32_t kStale = 2;
}  // namespace grasp_fault

struct GraspSerialStats {
  GraspParserCounters parser;
  uint64_t connects = 0;     // successful opens (1 + reconnects)
  uint64_t disconnects = 0;  // port lost
  bool connected = false;
  double rate_hz = 0.0;  // measured sample rate over the last ≥ 0.5 s window
};

class GraspSerial final : public GraspSensor {
 public:
  GraspSerial(GraspSerialConfig config, const core::Clock& clock);
  ~GraspSerial() override;
  GraspSerial(const GraspSerial&) = delete;
  GraspSerial& operator=(const GraspSerial&) = delete;

  const char* name() const noexcept override { return config_.name.c_str(); }
  // Validates the format and opens the port once (throws with path and errno when absent).
  void configure() override;
  // Starts the reader thread.
  void activate() override;
  void deactivate() noexcept override;
  [[nodiscard]] DeviceState state() const noexcept override;
  [[nodiscard]] Fault fault() const noexcept override;
  bool clear_fault() noexcept override { return state() != DeviceState::kFault; }
  // RT-safe. False if no sample since activate() or the newest one is stale.
  [[nodiscard]] bool read(GraspSample& out) noexcept override;

  [[nodiscard]] bool connected() const { return connected_.load(); }
  [[nodiscard]] GraspSerialStats stats() const;

 private:
  void run();
  int open_port() const;  // −1 on failure
  void publish(int64_t stamp_ns, double angle_deg);
  [[nodiscard]] bool latest(GraspSample& out) const noexcept;

  GraspSerialConfig config_;
  const core::Clock& clock_;
  bool configured_ = false;
  std::atomic<bool> active_{false};
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::atomic<bool> connected_{false};
  // seqlock-published newest sample
  std::atomic<uint32_t> seq_{0};
  std::atomic<int64_t> stamp_ns_{-1};
  std::atomic<double> angle_deg_{0.0};
  std::atomic<uint64_t> count_{0};
  // statistics written by the thread
  std::atomic<uint64_t> samples_{0}, headers_{0}, garbage_{0}, too_long_{0}, bytes_{0};
  std::atomic<uint64_t> connects_{0}, disconnects_{0};
  std::atomic<double> rate_hz_{0.0};
};

}  // namespace openmaster::devices
