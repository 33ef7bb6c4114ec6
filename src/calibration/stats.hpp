#pragma once
// Running mean / standard deviation (Welford) used by the calibration fits.

#include <cmath>
#include <cstdint>

namespace openmaster::calibration {

class Accumulator {
 public:
  void add(double x) {
    ++n_;
    const double d = x - mean_;
    mean_ += d / static_cast<double>(n_);
    m2_ += d * (x - mean_);
  }
  [[nodiscard]] int64_t count() const { return n_; }
  [[nodiscard]] double mean() const { return mean_; }
  // Sample standard deviation (0 for fewer than 2 samples).
  [[nodiscard]] double stddev() const {
    return n_ > 1 ? std::sqrt(m2_ / static_cast<double>(n_ - 1)) : 0.0;
  }

 private:
  int64_t n_ = 0;
  double mean_ = 0.0, m2_ = 0.0;
};

}  // namespace openmaster::calibration
