#pragma once
// Fuzz harnesses for OpenMaster's device decoders. Each run_* function takes arbitrary bytes,
// drives one decoder with them and checks its invariants (a violation aborts). They are used by
// the libFuzzer targets in this folder (fuzz/run.sh) and by tests/devices/fuzz_corpus_test.cpp,
// which replays every file of fuzz/corpus/<target>/ under the normal test build.
//
// CAN inputs are a sequence of 11-byte records: id_hi id_lo dlc|flags<<4 d0 … d7
// (id = 11 bits, dlc = low nibble — values above 8 are deliberately possible, flags = bits 4–6).

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "devices/can_bus.hpp"
#include "devices/can_slcan.hpp"
#include "devices/can_socket.hpp"
#include "devices/grasp_serial_parser.hpp"
#include "devices/mf4005_protocol.hpp"
#include "devices/pedal_evdev_decoder.hpp"
#include "devices/piper_protocol.hpp"

namespace openmaster::fuzz {

inline void check(bool ok) {
  if (!ok) std::abort();
}

inline bool next_frame(const uint8_t*& data, std::size_t& n, devices::CanFrame& f) {
  if (n < 3) return false;
  f = devices::CanFrame{};
  f.id = ((static_cast<uint32_t>(data[0]) << 8) | data[1]) & devices::kCanStandardIdMask;
  f.dlc = static_cast<uint8_t>(data[2] & 0x0F);
  f.flags = static_cast<uint8_t>((data[2] >> 4) & 0x07);
  const std::size_t body = n - 3 < 8 ? n - 3 : 8;
  for (std::size_t i = 0; i < body; ++i) f.data[i] = data[3 + i];
  data += 3 + body;
  n -= 3 + body;
  return true;
}

inline int run_piper_feedback(const uint8_t* data, std::size_t n) {
  using namespace devices;
  piper::FeedbackImage img;
  CanFrame f;
  int64_t stamp = 0;
  while (next_frame(data, n, f)) {
    f.stamp_ns = ++stamp;
    int idx = -1;
    const piper::FrameKind k = piper::decode_feedback(f, img, idx);
    check(idx >= 0 && idx < kArmJoints);
    if (k == piper::FrameKind::kJointAngles) check(idx < 3);
    check(img.firmware_len <= img.firmware_text.size());
    for (std::size_t j = 0; j < kArmJoints; ++j) {
      check(std::isfinite(img.angle_rad[j]) && std::abs(img.angle_rad[j]) < 4e4);
      check(std::abs(img.high[j].speed_rad_s) <= 32.768 &&
            std::abs(img.high[j].current_a) <= 32.768);
      check(std::isfinite(img.low[j].bus_voltage_v) && img.low[j].bus_voltage_v >= 0.0);
    }
    const auto v =
        piper::parse_firmware_version(std::string_view(img.firmware_text.data(), img.firmware_len));
    if (v) check(v->major >= 0 && v->minor >= 0 && v->build >= 0);
    for (piper::MitBand band : {piper::MitBand::kDefault, piper::MitBand::kV188}) {
      int joint = -1;
      piper::MitWire w;
      if (piper::decode_mit(f, band, joint, w)) {
        check(joint >= 0 && joint < kArmJoints);
        check(w.p <= 0xFFFF && w.v <= 0xFFF && w.kp <= 0xFFF && w.kd <= 0xFFF && w.t <= 0xFFF);
        check(std::abs(piper::mit_wire_torque(w.t, band)) <= 16.0 + 1e-9 ||
              band != piper::MitBand::kV188);
      }
    }
  }
  return 0;
}

inline int run_mf4005_reply(const uint8_t* data, std::size_t n) {
  using namespace devices;
  CanFrame f;
  while (next_frame(data, n, f)) {
    const auto id = static_cast<uint8_t>((f.id & 0x3F) == 0 ? 1 : (f.id & 0x1F) + 1);
    for (uint32_t base : {0x140U, 0x180U}) {
      for (mf4005::StatusLayout layout :
           {mf4005::StatusLayout::kV236, mf4005::StatusLayout::kV235}) {
        mf4005::Reply r;
        if (!mf4005::decode_reply(f, id, base, layout, r)) continue;
        check(f.id == base + id && f.dlc == 8);
        check(r.command == f.data[0]);
        check(std::abs(r.iq_a) <= 32768 * mf4005::kAmpsPerLsb);
        check(std::abs(r.speed_dps) <= 32768);
        check(r.temperature_c >= -128 && r.temperature_c <= 127);
        check(r.multi_turn_centideg >= -(int64_t{1} << 55) &&
              r.multi_turn_centideg < (int64_t{1} << 55));
        check(std::isfinite(r.bus_voltage_v));
      }
    }
  }
  return 0;
}

// SocketCAN error frames: records of 4 bytes id (little-endian, error class bits), dlc, 8 data
// bytes. Every input decodes to flags and a bus state the state machine knows; bus-off always wins
// and a restart (without bus-off) always returns to error-active.
inline int run_can_error_frame(const uint8_t* data, std::size_t n) {
  using namespace devices;
  CanBusState state = CanBusState::kErrorActive;
  while (n >= 5) {
    CanFrame f;
    f.id = static_cast<uint32_t>(data[0]) | (static_cast<uint32_t>(data[1]) << 8) |
           (static_cast<uint32_t>(data[2]) << 16) | (static_cast<uint32_t>(data[3] & 0x1F) << 24);
    f.dlc = static_cast<uint8_t>(data[4] & 0x0F);
    f.flags = static_cast<uint8_t>((data[4] >> 4) & 0x07);
    const std::size_t body = n - 5 < 8 ? n - 5 : 8;
    for (std::size_t i = 0; i < body; ++i) f.data[i] = data[5 + i];
    data += 5 + body;
    n -= 5 + body;
    const socketcan::ErrorInfo e = socketcan::decode_error_frame(f);
    if (!f.error()) check(!e.bus_off && !e.restarted && !e.warning && !e.passive);
    if (f.dlc < 8) check(e.tx_error_counter == 0 && e.rx_error_counter == 0);
    const CanBusState next = socketcan::next_state(state, e);
    check(static_cast<uint8_t>(next) <= static_cast<uint8_t>(CanBusState::kDown));
    check(can_bus_state_name(next) != nullptr);
    if (e.bus_off) check(next == CanBusState::kBusOff);
    if (!e.bus_off && (e.restarted || e.back_to_active)) check(next == CanBusState::kErrorActive);
    state = next;
  }
  return 0;
}

inline int run_grasp_line(const uint8_t* data, std::size_t n) {
  devices::GraspLineFormat fmt;
  if (n > 0 && (data[0] & 0x80) != 0) fmt.delimiter = ";";  // exercise a second format
  devices::GraspLineParser p(fmt);
  std::size_t at = 0;
  uint64_t samples = 0;
  while (at < n) {
    const std::size_t chunk = 1 + (data[at] % 37);  // split reads at arbitrary points
    const std::size_t len = chunk < n - at ? chunk : n - at;
    p.feed(reinterpret_cast<const char*>(data + at), len, [&](double a) {
      check(std::isfinite(a) && a >= fmt.min_deg && a <= fmt.max_deg);
      ++samples;
    });
    at += len;
  }
  check(p.counters().samples == samples);
  check(p.counters().bytes == n);
  check(p.angle_column() >= 0 && p.angle_column() < 1 + static_cast<int>(n));
  return 0;
}

// SLCAN byte stream from an adapter: split at CR into lines, each parsed. Invariants: a line is
// never longer than the protocol's longest; a frame has DLC ≤ 8 and an id within its kind; a
// frame re-encoded parses back to the same frame (the encoder writes what the parser reads);
// every line is exactly one kind, and a malformed one says why.
inline int run_slcan_line(const uint8_t* data, std::size_t n) {
  using namespace devices;
  slcan::LineSplitter split;
  for (std::size_t i = 0; i < n; ++i) {
    const auto ev = split.feed(static_cast<char>(data[i]));
    if (ev != slcan::LineSplitter::Event::kLine) continue;
    check(split.line().size() <= slcan::kMaxLine);
    const slcan::Line l = slcan::parse_line(split.line());
    if (l.kind == slcan::LineKind::kMalformed) {
      check(l.error != nullptr && l.error[0] != '\0');
      continue;
    }
    if (l.kind != slcan::LineKind::kFrame) continue;
    const CanFrame& f = l.frame;
    check(f.dlc <= 8);
    check(f.id <= (f.extended() ? kCanExtendedIdMask : kCanStandardIdMask));
    std::array<char, slcan::kMaxLine> buf{};
    const std::size_t len = slcan::encode_frame(f, buf);
    check(len > 1 && buf[len - 1] == '\r');
    const slcan::Line back = slcan::parse_line(std::string_view(buf.data(), len - 1));
    check(back.kind == slcan::LineKind::kFrame && back.frame.id == f.id &&
          back.frame.dlc == f.dlc && back.frame.flags == f.flags &&
          (f.rtr() || std::memcmp(back.frame.data.data(), f.data.data(), f.dlc) == 0));
  }
  return 0;
}

// evdev byte stream: the decoder, fed in chunks split at arbitrary points, must report exactly
// what a reference parse of the whole records (struct input_event, <linux/input.h>) says: each
// press/release of the key (EV_KEY, its code, value 1/0) in order, with the record's level and
// timestamp; autorepeat (value 2), other types/codes as ignored; other values of the key as
// malformed; SYN_DROPPED as dropped. A trailing partial record is never reported.
// Run for two keys: the first byte (any code) and the code of the first record (so that a
// stream of real key records is decoded as key events, not ignored).
inline void run_evdev_key(const uint8_t* data, std::size_t n, uint16_t key) {
  constexpr std::size_t kRecord = devices::EvdevDecoder::kRecordSize;
  devices::EvdevDecoder d(key);
  const std::size_t records = n / kRecord;
  auto record = [&](std::size_t r) {
    struct input_event ev;
    std::memcpy(&ev, data + r * kRecord, kRecord);
    return ev;
  };
  auto is_key = [&](const struct input_event& ev) {
    return ev.type == EV_KEY && ev.code == key && (ev.value == 0 || ev.value == 1);
  };
  std::size_t cursor = 0;  // reference: the record the next reported key event must come from
  uint64_t keys = 0, drops = 0;
  std::size_t at = 0;
  while (at < n) {
    const std::size_t chunk = 1 + (data[at] % 53);
    const std::size_t len = chunk < n - at ? chunk : n - at;
    d.feed(
        data + at, len,
        [&](const devices::EvdevKeyEvent& e) {
          while (cursor < records && !is_key(record(cursor))) ++cursor;
          check(cursor < records);  // a key event the whole records do not contain
          const struct input_event ev = record(cursor++);
          check(e.pressed == (ev.value == 1));
          const uint64_t t_ns = static_cast<uint64_t>(ev.input_event_sec) * 1'000'000'000ULL +
                                static_cast<uint64_t>(ev.input_event_usec) * 1000ULL;
          check(e.event_time_ns == static_cast<int64_t>(t_ns));
          ++keys;
        },
        [&] { ++drops; });
    at += len;
  }
  uint64_t want_keys = 0, want_drops = 0, want_malformed = 0, want_ignored = 0;
  for (std::size_t r = 0; r < records; ++r) {
    const struct input_event ev = record(r);
    if (ev.type == EV_SYN && ev.code == SYN_DROPPED) {
      ++want_drops;
    } else if (is_key(ev)) {
      ++want_keys;
    } else if (ev.type == EV_KEY && ev.code == key && ev.value != 2) {
      ++want_malformed;
    } else {
      ++want_ignored;
    }
  }
  const devices::EvdevCounters& c = d.counters();
  check(keys == want_keys && c.key_events == want_keys);
  check(drops == want_drops && c.dropped == want_drops);
  check(c.malformed == want_malformed);
  check(c.ignored == want_ignored);
  check(c.records == records);
}

inline int run_evdev(const uint8_t* data, std::size_t n) {
  run_evdev_key(data, n, n > 0 ? data[0] : 48);
  if (n >= devices::EvdevDecoder::kRecordSize) {
    struct input_event first;
    std::memcpy(&first, data, sizeof(first));
    run_evdev_key(data, n, first.code);
  }
  return 0;
}

}  // namespace openmaster::fuzz
