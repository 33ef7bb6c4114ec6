#pragma once
// Number formatting for the generated MJCF scenes (internal to src/sim).
#include <array>
#include <charconv>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <system_error>

namespace openmaster::sim::mjcf {

// Shortest decimal text that reads back as the same double.
inline std::string num(double x) {
  std::array<char, 32> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  if (res.ec != std::errc()) throw std::runtime_error("MJCF scene: cannot format a number");
  return std::string(buf.data(), res.ptr);
}

template <std::size_t N>
std::string nums(const std::array<double, N>& a) {
  std::string s;
  for (std::size_t i = 0; i < N; ++i) s += (i == 0 ? "" : " ") + num(a[i]);
  return s;
}

}  // namespace openmaster::sim::mjcf
