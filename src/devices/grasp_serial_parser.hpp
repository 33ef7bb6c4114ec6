#pragma once
// Tolerant line parser for the grasp sensor's CSV stream (XIAO nRF52840 + AS5600). The firmware
// format is not public (reference §4): only "CSV lines, angle in degrees, ~167 Hz" is known, so
// the column and delimiter are configuration.
//
// Default format (what OpenMaster's own firmware notes and the emulator use):
//   optional header line, e.g. "angle_deg,t_ms"
//   one sample per line: "<angle_deg>[,<more columns>…]" — the angle is column 0, degrees,
//   '.' decimal point; lines end in LF, CR or CR LF.
// Rules: a line whose angle field parses as a finite number inside [min_deg, max_deg] is a
// sample (extra columns ignored). A line with no numeric angle that names a column containing
// `header_angle_name` (case-insensitive) is a header and moves the angle column there. Any other
// non-empty line is garbage: counted and skipped. Lines longer than max_line_bytes are counted
// as too long and skipped up to the next line end. Empty lines are ignored.
// No allocation: fixed line buffer.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace openmaster::devices {

struct GraspLineFormat {
  std::string delimiter = ",";              // one character
  int angle_column = 0;                     // 0-based column of the angle, deg
  std::string header_angle_name = "angle";  // header column to take the angle from
  double min_deg = -360.0;                  // accepted angle range, deg
  double max_deg = 720.0;
  template <class V>
  void visit(V& v) {
    v("delimiter", delimiter);
    v("angle_column", angle_column);
    v("header_angle_name", header_angle_name);
    v("min_deg", min_deg);
    v("max_deg", max_deg);
  }
};

struct GraspParserCounters {
  uint64_t samples = 0;
  uint64_t headers = 0;
  uint64_t garbage = 0;   // non-empty lines that are neither sample nor header
  uint64_t too_long = 0;  // lines over the buffer length
  uint64_t bytes = 0;
};

class GraspLineParser {
 public:
  static constexpr std::size_t kMaxLineBytes = 256;
  enum class LineKind : uint8_t { kEmpty, kSample, kHeader, kGarbage };

  // Throws std::invalid_argument on a bad format (delimiter not one char, column < 0, range).
  explicit GraspLineParser(const GraspLineFormat& format);

  // Feeds raw bytes; calls on_sample(angle_deg) for every sample line completed by them.
  template <class F>
  void feed(const char* data, std::size_t n, F&& on_sample) {
    counters_.bytes += n;
    for (std::size_t i = 0; i < n; ++i) {
      const char c = data[i];
      if (c == '\n' || c == '\r') {
        if (overflow_) {
          overflow_ = false;
        } else {
          double angle = 0.0;
          if (classify(std::string_view(line_.data(), len_), angle) == LineKind::kSample) {
            on_sample(angle);
          }
        }
        len_ = 0;
        continue;
      }
      if (overflow_) continue;
      if (len_ == line_.size()) {
        overflow_ = true;
        ++counters_.too_long;
        len_ = 0;
        continue;
      }
      line_[len_++] = c;
    }
  }

  // Classifies one complete line (no terminator) and updates the counters; angle_deg is set
  // for kSample.
  LineKind classify(std::string_view line, double& angle_deg);
  // Drops a partial line (after a reconnect).
  void reset_line() {
    len_ = 0;
    overflow_ = false;
  }

  [[nodiscard]] const GraspParserCounters& counters() const { return counters_; }
  [[nodiscard]] int angle_column() const { return column_; }

 private:
  char delimiter_;
  int column_;
  std::string header_name_;  // lower case
  double min_deg_;
  double max_deg_;
  std::array<char, kMaxLineBytes> line_{};
  std::size_t len_ = 0;
  bool overflow_ = false;
  GraspParserCounters counters_{};
};

}  // namespace openmaster::devices
