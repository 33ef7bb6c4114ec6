#include "devices/grasp_serial_parser.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>

namespace openmaster::devices {

namespace {
std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}
bool parse_number(std::string_view s, double& out) {
  s = trim(s);
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v)) return false;
  out = v;
  return true;
}
char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }
bool contains_ci(std::string_view hay, std::string_view needle) {
  if (needle.empty() || needle.size() > hay.size()) return false;
  for (std::size_t i = 0; i + needle.size() <= hay.size(); ++i) {
    std::size_t k = 0;
    while (k < needle.size() && lower(hay[i + k]) == needle[k]) ++k;
    if (k == needle.size()) return true;
  }
  return false;
}
}  // namespace

GraspLineParser::GraspLineParser(const GraspLineFormat& format)
    : delimiter_(format.delimiter.size() == 1 ? format.delimiter[0] : ','),
      column_(format.angle_column),
      min_deg_(format.min_deg),
      max_deg_(format.max_deg) {
  if (format.delimiter.size() != 1 || format.delimiter[0] == '\n' || format.delimiter[0] == '\r') {
    throw std::invalid_argument("grasp format: delimiter must be one character (not CR/LF), got '" +
                                format.delimiter + "'");
  }
  if (format.angle_column < 0 || format.angle_column > 63) {
    throw std::invalid_argument("grasp format: angle_column must be 0…63, got " +
                                std::to_string(format.angle_column));
  }
  if (!(format.min_deg < format.max_deg)) {
    throw std::invalid_argument("grasp format: min_deg must be < max_deg");
  }
  for (char c : format.header_angle_name) header_name_.push_back(lower(c));
}

GraspLineParser::LineKind GraspLineParser::classify(std::string_view line, double& angle_deg) {
  if (trim(line).empty()) return LineKind::kEmpty;
  // split without allocation: walk the fields
  int col = 0;
  std::size_t start = 0;
  bool any_number = false;
  int header_col = -1;
  std::string_view angle_field;
  bool have_angle_field = false;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    if (i == line.size() || line[i] == delimiter_) {
      const std::string_view field = line.substr(start, i - start);
      if (col == column_) {
        angle_field = field;
        have_angle_field = true;
      }
      double tmp = 0.0;
      if (parse_number(field, tmp)) {
        any_number = true;
      } else if (header_col < 0 && contains_ci(field, header_name_)) {
        header_col = col;
      }
      ++col;
      start = i + 1;
    }
  }
  double v = 0.0;
  if (have_angle_field && parse_number(angle_field, v)) {
    if (v >= min_deg_ && v <= max_deg_) {
      angle_deg = v;
      ++counters_.samples;
      return LineKind::kSample;
    }
    ++counters_.garbage;
    return LineKind::kGarbage;
  }
  if (!any_number && header_col >= 0) {
    column_ = header_col;
    ++counters_.headers;
    return LineKind::kHeader;
  }
  ++counters_.garbage;
  return LineKind::kGarbage;
}

}  // namespace openmaster::devices
