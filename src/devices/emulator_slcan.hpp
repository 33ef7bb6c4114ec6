#pragma once
// Simulated SLCAN USB-CAN adapter (the device side of can_slcan.hpp): a pseudo-terminal whose
// slave side the host opens as its serial port (reached through a symlink, like
// /dev/serial/by-id/…), bridged to an endpoint of a VirtualCanBus on which the console's device
// emulators (PiPER, MF4005) listen. So a host process drives the emulated devices over the real
// SLCAN protocol through a real tty, and the emulators can live in a process of their own.
//
//   VirtualCanBus bus(clock, "arm-right");
//   PiperEmulator arm(cfg, bus, clock);
//   SlcanAdapterEmulator adapter({.link_path = "/tmp/om/arm-right"}, bus);
//   adapter.start();       // the host: SlcanPort({.path = "/tmp/om/arm-right"})
//
// It answers as an adapter does: CR for C/O/Sn, BEL for what it refuses (a frame while the
// channel is closed, an unknown command, a malformed frame), z/Z after each t/T it put on the
// bus, Fhh for the status flags, Vhhhh for its version. Frames from the bus are written to the
// host only while the channel is open. Fault injection: stop answering, set the status flags,
// hang up (unplug: the host reads EIO). Lines towards the host wait in a 64 KiB FIFO (as an
// adapter's buffer towards USB) when the pty is full; a full FIFO drops whole lines.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "devices/can_slcan.hpp"
#include "devices/can_virtual.hpp"

namespace openmaster::devices {

struct SlcanAdapterEmulatorConfig {
  std::string link_path;           // symlink to the pty's slave side (required)
  std::string version = "1013";    // "V" reply digits
  bool acknowledge_frames = true;  // z / Z after a transmitted frame (Lawicel); off: CR
};

struct SlcanAdapterEmulatorStats {
  uint64_t host_frames = 0;    // frames from the host put on the bus
  uint64_t bus_frames = 0;     // frames from the bus written to the host
  uint64_t bus_dropped = 0;    // frames from the bus the pty could not take (or channel closed)
  uint64_t commands = 0;       // non-frame commands answered
  uint64_t opens = 0;          // O commands accepted (channel opened)
  uint64_t bells = 0;          // BEL replies
  uint32_t bitrate_code = 99;  // the last Sn (99: never set)
  bool open = false;           // channel open
};

class SlcanAdapterEmulator final : private CanListener {
 public:
  SlcanAdapterEmulator(SlcanAdapterEmulatorConfig config, VirtualCanBus& bus);
  ~SlcanAdapterEmulator() override;
  SlcanAdapterEmulator(const SlcanAdapterEmulator&) = delete;
  SlcanAdapterEmulator& operator=(const SlcanAdapterEmulator&) = delete;

  void start();  // the thread that reads the host's commands
  void stop();
  [[nodiscard]] const std::string& slave_path() const noexcept { return slave_; }
  [[nodiscard]] SlcanAdapterEmulatorStats stats() const;

  // Faults.
  void set_unresponsive(bool on) { unresponsive_.store(on); }  // reads, answers nothing
  void set_status_flags(uint8_t flags) { status_flags_.store(flags); }
  void hang_up();  // closes the pty: the host's reads fail with EIO (unplugged)
  // Every answer to a command (CR-terminated reply or BEL) is written delay_ms after the command
  // was read, in order; the commands after it are read and answered meanwhile (a slow adapter).
  void set_answer_delay_ms(int delay_ms) { answer_delay_ms_.store(delay_ms); }
  // The next CR-terminated answer is written once more, delay_ms after it: an answer more than
  // the host asked for, as one to a previous owner's last command arriving after the device was
  // opened again.
  void repeat_next_answer(int delay_ms) { repeat_delay_ms_.store(delay_ms); }
  // Writes raw bytes to the host now (garbage injection); false when hung up or the pty is full.
  bool write_raw(std::string_view bytes);

 private:
  void on_frame(const CanFrame& frame) noexcept override;  // bus → host (sender's thread)
  void run();
  void command(std::string_view line);
  void reply(std::string_view text) noexcept;  // appends CR
  void bell() noexcept;
  void answer(const char* data, std::size_t n, bool repeatable) noexcept;
  void write_due_answers() noexcept;                         // run thread
  bool write_all(const char* data, std::size_t n) noexcept;  // write_mutex_ held
  void flush_locked() noexcept;                              // write_mutex_ held
  bool out_len_pending() {
    std::lock_guard lk(write_mutex_);
    return out_len_ > 0;
  }

  SlcanAdapterEmulatorConfig config_;
  std::unique_ptr<VirtualCanEndpoint> endpoint_;
  int master_ = -1;
  int slave_keep_ = -1;  // the emulator holds the slave open: no EIO between host opens
  std::string slave_;
  std::mutex write_mutex_;  // the command thread and bus senders both write to the pty
  // The adapter's FIFO towards the host: 64 KiB, about 2 900 frames (1.3 s of a PiPER's feedback).
  std::vector<char> out_ = std::vector<char>(64 * 1024);
  std::size_t out_len_ = 0;
  std::atomic<bool> open_{false}, unresponsive_{false}, stop_{false}, hung_up_{false};
  std::atomic<uint8_t> status_flags_{0};
  std::atomic<int> answer_delay_ms_{0};
  std::atomic<int> repeat_delay_ms_{-1};  // -1: no answer to repeat
  struct DueAnswer {
    int64_t due_ns = 0;
    std::array<char, 41> text{};
    std::size_t len = 0;
  };
  std::vector<DueAnswer> due_;  // answers not yet written, by due time (write_mutex_)
  std::atomic<uint32_t> bitrate_code_{99};
  std::atomic<uint64_t> host_frames_{0}, bus_frames_{0}, bus_dropped_{0}, commands_{0}, bells_{0},
      opens_{0};
  std::thread thread_;
};

}  // namespace openmaster::devices
