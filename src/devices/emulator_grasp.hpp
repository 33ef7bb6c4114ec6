#pragma once
// Simulated XIAO nRF52840 grasp sensor: a pseudo-terminal (posix_openpt) whose slave side is
// reached through a stable symlink (like /dev/serial/by-id/…), written by a thread with CSV
// lines at 167 Hz: a header "angle_deg,t_ms" after every (re)plug, then
// "<angle_deg with 2 decimals>,<ms since plug>\r\n". unplug() closes the master (the reader sees
// a hang-up / EIO, the symlink disappears); plug() makes a new pty behind the same link.
// Lockstep use (simulated time): do not start() the thread; call write_sample() per sample.

#include <atomic>
#include <mutex>
#include <string>
#include <thread>

namespace openmaster::devices {

struct GraspEmulatorConfig {
  std::string link_path;  // symlink to create (required), e.g. /tmp/om-xxx/grasp0
  double rate_hz = 167.0;
  bool header = true;
  double angle_deg = 120.0;  // initial angle, deg
};

class GraspEmulator {
 public:
  explicit GraspEmulator(GraspEmulatorConfig config);  // creates the pty + link (plugged)
  ~GraspEmulator();
  GraspEmulator(const GraspEmulator&) = delete;
  GraspEmulator& operator=(const GraspEmulator&) = delete;

  void start();  // writer thread
  void stop();
  void unplug();
  void plug();
  void set_angle_deg(double a) { angle_deg_.store(a); }
  // Writes raw bytes now (garbage injection); false when unplugged or the pty is full.
  bool write_raw(const std::string& bytes);
  // Writes one sample line now ("<angle_deg>,<t_ms>\r\n", after the header when one is due).
  // False when unplugged or the pty is full. Does not allocate.
  bool write_sample(double angle_deg, long long t_ms);

  [[nodiscard]] const std::string& link_path() const { return config_.link_path; }
  [[nodiscard]] std::string slave_path() const;
  [[nodiscard]] uint64_t lines_written() const { return lines_.load(); }
  [[nodiscard]] bool plugged() const;

 private:
  void open_pty();  // with mutex_ held
  void run();

  GraspEmulatorConfig config_;
  mutable std::mutex mutex_;
  int master_ = -1;
  std::string slave_;
  int64_t plugged_at_ns_ = 0;
  bool header_due_ = false;
  std::atomic<double> angle_deg_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> lines_{0};
  std::thread thread_;
};

}  // namespace openmaster::devices
