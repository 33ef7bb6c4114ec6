#pragma once
// Units and angle helpers. OpenMaster is SI everywhere (m, rad, s, N·m, A; °C for temperatures);
// a non-SI value carries its unit in its name (`_deg`, `_mm`, `_ns`, `_counts`).

#include <cmath>
#include <cstdint>
#include <numbers>

namespace openmaster::core {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;
inline constexpr double kGravity = 9.80665;  // m/s², standard gravity

inline constexpr int64_t kNsPerS = 1'000'000'000;
inline constexpr int64_t kNsPerMs = 1'000'000;
inline constexpr int64_t kNsPerUs = 1'000;

constexpr double deg_to_rad(double deg) { return deg * (kPi / 180.0); }
constexpr double rad_to_deg(double rad) { return rad * (180.0 / kPi); }
constexpr double ns_to_s(int64_t ns) { return static_cast<double>(ns) * 1e-9; }
constexpr int64_t s_to_ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

// Wraps an angle to (−π, π].
inline double wrap_angle(double a) {
  double r = std::remainder(a, kTwoPi);  // in [−π, π]
  if (r <= -kPi) r += kTwoPi;
  return r;
}

// Turns a stream of wrapped angles (any period) into a continuous, cumulative angle: each new
// sample is placed at the branch nearest to the previous output. Period in the caller's unit.
class AngleUnwrapper {
 public:
  explicit AngleUnwrapper(double period = kTwoPi) : period_(period) {}

  double update(double wrapped) {
    if (!has_value_) {
      has_value_ = true;
      value_ = wrapped;
      return value_;
    }
    const double previous_wrapped = value_ - period_ * std::floor(value_ / period_);
    double delta = wrapped - previous_wrapped;
    delta -= period_ * std::round(delta / period_);
    value_ += delta;
    return value_;
  }
  void reset() { has_value_ = false; }
  [[nodiscard]] bool has_value() const { return has_value_; }
  [[nodiscard]] double value() const { return value_; }

 private:
  double period_;
  bool has_value_ = false;
  double value_ = 0.0;
};

}  // namespace openmaster::core
