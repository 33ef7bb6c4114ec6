// `openmaster info`: the master-state contract and a codec self-check.

#include <fmt/core.h>

#include <array>
#include <cmath>

#include "link/codec.hpp"
#include "link/messages.hpp"
#include "openmaster/command.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_info {
namespace {

using openmaster::link::MasterState;

int run_info() {
  fmt::print("OpenMaster {}\n\n", OPENMASTER_VERSION);
  fmt::print("MasterState (one per hand, 200 Hz, {} bytes, little-endian, version {}):\n",
             openmaster::link::kMasterStateWireSize, openmaster::link::kMasterStateVersion);
  struct Row {
    int offset;
    const char* field;
    const char* type;
    const char* meaning;
  };
  static constexpr std::array<Row, 10> rows{{
      {0, "stamp_ns", "int64", "sender clock at sampling, ns"},
      {8, "seq", "uint32", "+1 per sample, per hand"},
      {12, "side", "uint8", "0 right, 1 left"},
      {13, "clutch", "uint8", "1 engaged (following), 0 released"},
      {14, "flags", "uint8", "bit0 valid, bit1 wrist ok, bit2 grasp ok, bit3 arm ok"},
      {15, "version", "uint8", "layout version"},
      {16, "position", "float64[3]", "tool point in W, m"},
      {40, "orientation", "float64[4]", "X_WT rotation, quaternion x y z w"},
      {72, "wrist", "float64[2]", "q7, q8, rad"},
      {88, "grasp", "float64", "0 open ... 1 closed"},
  }};
  fmt::print("  {:>6}  {:<12} {:<11} {}\n", "offset", "field", "type", "meaning");
  for (const auto& r : rows) {
    fmt::print("  {:>6}  {:<12} {:<11} {}\n", r.offset, r.field, r.type, r.meaning);
  }

  // Self-check: a representative state survives the wire bit-exactly, a corrupted one is refused.
  MasterState s;
  s.stamp_ns = 1'234'567'890;
  s.seq = 42;
  s.side = openmaster::link::Side::kLeft;
  s.clutch = 1;
  s.flags = openmaster::link::master_flags::kAll;
  s.position_W_m = {0.31, -0.12, 0.45};
  const double h = std::sqrt(0.5);
  s.orientation_W_xyzw = {0.0, h, 0.0, h};
  s.wrist_rad = {0.2, -0.4};
  s.grasp = 0.35;
  std::array<uint8_t, openmaster::link::kMasterStateWireSize> bytes{};
  openmaster::link::encode(s, bytes);
  MasterState back;
  const auto ok = openmaster::link::decode(bytes, back);
  bytes[88 + 7] = 0x7f;  // grasp's exponent → NaN
  bytes[88 + 6] = 0xf8;
  MasterState rejected;
  const auto bad = openmaster::link::decode(bytes, rejected);
  const bool pass = ok.ok() && back == s && !bad.ok();
  fmt::print("\nself-check: round trip {}, corrupted grasp refused ({}: {}) -> {}\n",
             ok.ok() && back == s ? "bit-exact" : "FAILED", bad.field,
             openmaster::link::decode_error_name(bad.error), pass ? "pass" : "FAIL");
  return pass ? 0 : 1;
}

const openmaster::cli::Registration kRegistration{
    "info", "Print the master-state contract and run a codec self-check", [](CLI::App& sub) {
      sub.callback([] {
        const int code = run_info();
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_info
