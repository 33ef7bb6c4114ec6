#include "calibration/grasp_pedal.hpp"

#include <fcntl.h>
#include <fmt/core.h>
#include <linux/input.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <numbers>

namespace openmaster::calibration {

namespace {

struct CircularMean {
  double s = 0, c = 0, last = -1;
  int n = 0;
  std::vector<double> v;
  void add(double deg) {
    const double r = deg * std::numbers::pi / 180.0;
    s += std::sin(r);
    c += std::cos(r);
    v.push_back(deg);
    ++n;
  }
  [[nodiscard]] double mean() const {
    double m = std::atan2(s, c) * 180.0 / std::numbers::pi;
    return m < 0 ? m + 360.0 : m;
  }
  [[nodiscard]] double stddev() const {
    const double m = mean();
    double ss = 0;
    for (double x : v) {
      double d = std::remainder(x - m, 360.0);
      ss += d * d;
    }
    return n > 1 ? std::sqrt(ss / (n - 1)) : 0.0;
  }
};

CircularMean record(Session& s, double measure_s) {
  CircularMean m;
  uint64_t last = 0;
  bool have = false;
  const auto n = static_cast<int>(std::ceil(measure_s / s.rig().period_s));
  for (int i = 0; i < n; ++i) {
    s.step();
    devices::GraspSample g;
    if (s.rig().grasp->read(g) && (!have || g.count != last)) {
      m.add(g.angle_deg);
      last = g.count;
      have = true;
    }
  }
  return m;
}

}  // namespace

GraspResult calibrate_grasp(Session& s, const GraspOptions& o) {
  if (s.rig().grasp == nullptr) throw std::invalid_argument("grasp: no grasp sensor");
  if (!(o.measure_s > 0.0)) throw std::invalid_argument("grasp: measure_s must be > 0");
  GraspResult r;
  s.ask({Action::kGraspOpen, -1, 0.0,
         "Hold the grasp levers fully OPEN (keep them there), then press Enter"});
  const CircularMean open = record(s, o.measure_s);
  s.ask({Action::kGraspClosed, -1, 0.0,
         "Squeeze the grasp levers fully CLOSED (keep them there), then press Enter"});
  const CircularMean closed = record(s, o.measure_s);
  if (open.n < 3 || closed.n < 3) {
    throw Aborted(
        fmt::format("grasp: too few sensor samples ({} open, {} closed) — is the "
                    "sensor streaming?",
                    open.n, closed.n));
  }
  r.samples = open.n + closed.n;
  r.open_raw_deg = open.mean();
  r.closed_raw_deg = closed.mean();
  r.open_noise_deg = open.stddev();
  r.closed_noise_deg = closed.stddev();
  if (r.open_noise_deg > o.max_noise_deg || r.closed_noise_deg > o.max_noise_deg) {
    throw Aborted(
        fmt::format("grasp: levers not held still (noise {:.2f}° / {:.2f}°, limit "
                    "{:.2f}°); nothing written",
                    r.open_noise_deg, r.closed_noise_deg, o.max_noise_deg));
  }
  r.travel_deg = std::remainder(r.closed_raw_deg - r.open_raw_deg, 360.0);
  if (std::abs(r.travel_deg) < o.min_travel_deg || std::abs(r.travel_deg) > o.max_travel_deg) {
    throw Aborted(
        fmt::format("grasp: lever travel {:.2f}° outside [{:.0f}, {:.0f}]°; nothing "
                    "written",
                    r.travel_deg, o.min_travel_deg, o.max_travel_deg));
  }
  r.seam_crossed =
      (r.open_raw_deg + r.travel_deg < 0.0) || (r.open_raw_deg + r.travel_deg >= 360.0);
  r.config = s.config().grasp;
  r.config.sign = r.travel_deg > 0 ? 1.0 : -1.0;
  r.config.open_deg = r.config.sign * r.open_raw_deg;
  r.config.closed_deg = r.config.open_deg + std::abs(r.travel_deg);
  r.resolution_percent_per_count =
      100.0 * (360.0 / r.config.counts_per_rev) / (r.config.closed_deg - r.config.open_deg);
  s.ask({Action::kGraspOpen, -1, 0.0, "Let the levers open again, then press Enter"});
  return r;
}

void GraspResult::apply(leader::LeaderConfig& c) const { c.grasp = config; }

std::string GraspResult::summary() const {
  return fmt::format(
      "Open at {:.2f}° raw, closed at {:.2f}° raw: travel {:.2f}° ({}; {} the 0/360 seam).\n"
      "Written: sign {:+.0f}, open {:.2f}°, closed {:.2f}°. One sensor count = {:.3f} % of the "
      "opening (paper, right hand: 0.45 %). Endpoint noise {:.3f}° / {:.3f}°.\n",
      open_raw_deg, closed_raw_deg, std::abs(travel_deg),
      travel_deg > 0 ? "closing increases the angle" : "closing decreases the angle",
      seam_crossed ? "crosses" : "does not cross", config.sign, config.open_deg, config.closed_deg,
      resolution_percent_per_count, open_noise_deg, closed_noise_deg);
}

std::string GraspResult::json() const {
  return fmt::format(
      R"({{"step":"grasp","open_raw_deg":{:.6g},"closed_raw_deg":{:.6g},"travel_deg":{:.6g},"seam_crossed":{},"sign":{:.0f},"open_deg":{:.6g},"closed_deg":{:.6g},"resolution_percent_per_count":{:.6g},"open_noise_deg":{:.6g},"closed_noise_deg":{:.6g}}})",
      open_raw_deg, closed_raw_deg, travel_deg, seam_crossed ? "true" : "false", config.sign,
      config.open_deg, config.closed_deg, resolution_percent_per_count, open_noise_deg,
      closed_noise_deg);
}

std::optional<int> read_key_press(int fd, std::string& carry) {
  char buf[sizeof(struct input_event) * 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    carry.append(buf, static_cast<std::size_t>(n));
  }
  std::optional<int> code;
  std::size_t off = 0;
  while (carry.size() - off >= sizeof(struct input_event)) {
    struct input_event ev;
    std::memcpy(&ev, carry.data() + off, sizeof ev);
    off += sizeof ev;
    if (!code && ev.type == EV_KEY && ev.value == 1) code = ev.code;
  }
  carry.erase(0, off);
  return code;
}

PedalResult calibrate_pedal(Session& s, const PedalOptions& o) {
  if (s.rig().pedal == nullptr) throw std::invalid_argument("pedal: no pedal device");
  PedalResult r;
  int fd = -1;
  std::string carry;
  if (!o.evdev_path.empty()) {
    fd = ::open(o.evdev_path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      throw std::runtime_error(
          fmt::format("pedal: cannot open '{}': {}", o.evdev_path, std::strerror(errno)));
    }
    (void)read_key_press(fd, carry);  // discard what was queued before
  }
  devices::PedalEvent e;
  while (s.rig().pedal->poll(e)) {
  }
  const bool rest_level = s.rig().pedal->pressed();
  auto wait_edge = [&](const char* what) -> devices::PedalEvent {
    const auto n = static_cast<int>(std::ceil(o.timeout_s / s.rig().period_s));
    for (int i = 0; i < n; ++i) {
      s.step();
      if (fd >= 0 && !r.key_code) r.key_code = read_key_press(fd, carry);
      devices::PedalEvent ev;
      if (s.rig().pedal->poll(ev)) return ev;
    }
    if (fd >= 0) ::close(fd);
    throw Aborted(fmt::format("pedal: no {} edge within {:.0f} s (wrong device or key code?)", what,
                              o.timeout_s));
  };
  const double t0 = s.time_s();
  s.ask(
      {Action::kPressPedal, -1, 0.0, "Press the clutch pedal and keep it down, then press Enter"});
  const devices::PedalEvent press = wait_edge("press");
  r.press_to_edge_s = s.time_s() - t0;
  r.inverted = !press.pressed || rest_level;
  s.ask({Action::kReleasePedal, -1, 0.0, "Release the pedal, then press Enter"});
  (void)wait_edge("release");
  if (fd >= 0) {
    if (!r.key_code) r.key_code = read_key_press(fd, carry);
    ::close(fd);
  }
  return r;
}

std::string PedalResult::summary() const {
  std::string s = fmt::format("Pedal edges seen; polarity {}.\n",
                              inverted ? "INVERTED (reads released while pressed)" : "normal");
  if (key_code) {
    s += fmt::format(
        "The pedal sends key code {} — set `pedal: key_code: {}` in the devices "
        "config.\n",
        *key_code, *key_code);
  } else {
    s += "Key code not read (no raw input device given).\n";
  }
  return s;
}

std::string PedalResult::json() const {
  return fmt::format(R"({{"step":"pedal","inverted":{},"key_code":{}}})",
                     inverted ? "true" : "false", key_code ? std::to_string(*key_code) : "null");
}

}  // namespace openmaster::calibration
