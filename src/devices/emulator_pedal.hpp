#pragma once
// Simulated USB foot pedal: writes struct input_event records (EV_KEY + SYN_REPORT, like the
// kernel's evdev) into a pipe; the read end goes to EvdevPedal's fd constructor. unplug()
// closes the write end (the reader sees EOF = device lost).

#include <cstddef>
#include <cstdint>
#include <string>

namespace openmaster::devices {

class PedalEmulator {
 public:
  explicit PedalEmulator(uint16_t key_code);
  // A named FIFO at `fifo_path` instead of a pipe, for a reader in another process that opens
  // the path as its pedal device (EvdevPedal with path = fifo_path). The emulator holds the FIFO
  // open for writing until unplug(); the path is removed with the emulator.
  PedalEmulator(uint16_t key_code, std::string fifo_path);
  ~PedalEmulator();
  PedalEmulator(const PedalEmulator&) = delete;
  PedalEmulator& operator=(const PedalEmulator&) = delete;

  // Hands over the read end (once); the caller owns it afterwards.
  int take_read_fd();
  void press() { key(1); }
  void release() { key(0); }
  void key(int value);  // 0 release, 1 press, 2 autorepeat
  void other_key(uint16_t code, int value);
  bool write_raw(const void* data, std::size_t n);
  void unplug();

 private:
  void event(uint16_t type, uint16_t code, int32_t value);
  uint16_t key_code_;
  std::string fifo_path_;
  int read_fd_ = -1;
  int write_fd_ = -1;
};

}  // namespace openmaster::devices
