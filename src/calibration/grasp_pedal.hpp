#pragma once
// Grasp endpoints and the clutch pedal.
//  grasp: the operator holds the levers fully open, then fully closed; the raw 12-bit shaft
//         angle is averaged at each (circular mean), the signed travel found on the shortest
//         way round (so a 0/360 seam crossing is detected and unwrapped), and the per-unit
//         GraspConfig written: sign so that closing increases the angle, open/closed in the
//         signed cumulative angle the normaliser unwraps to.
//  pedal: the operator presses and releases the pedal; the edges seen through ClutchPedal give
//         the polarity (pressed reads as pressed, or inverted), and a raw evdev reader (when the
//         pedal is an input device) gives the key code it sends.

#include <optional>
#include <string>

#include "calibration/session.hpp"
#include "leader/config.hpp"

namespace openmaster::calibration {

struct GraspOptions {
  double measure_s = 0.5;        // averaging window at each endpoint, s
  double min_travel_deg = 5.0;   // less travel → refuse (levers not moved?), deg
  double max_travel_deg = 90.0;  // more → refuse (wrong sensor / slipped magnet), deg
  double max_noise_deg = 0.5;    // endpoint standard deviation above → refuse, deg
};
struct GraspResult {
  double open_raw_deg = 0.0, closed_raw_deg = 0.0;  // circular means of the raw angle
  double open_noise_deg = 0.0, closed_noise_deg = 0.0;
  double travel_deg = 0.0;  // signed raw closed − open (shortest way round)
  bool seam_crossed = false;
  int samples = 0;
  leader::GraspConfig config;  // written
  double resolution_percent_per_count = 0.0;
  void apply(leader::LeaderConfig& c) const;
  [[nodiscard]] std::string summary() const;
  [[nodiscard]] std::string json() const;
};
GraspResult calibrate_grasp(Session& s, const GraspOptions& o);

struct PedalOptions {
  double timeout_s = 20.0;  // wait this long for each edge, s
  std::string evdev_path;   // raw input device to read the key code from (empty: none)
};
struct PedalResult {
  bool inverted = false;         // the pedal reads released while pressed
  std::optional<int> key_code;   // from the raw input device
  double press_to_edge_s = 0.0;  // time from the request to the first edge, s
  [[nodiscard]] std::string summary() const;
  [[nodiscard]] std::string json() const;
};
PedalResult calibrate_pedal(Session& s, const PedalOptions& o);

// Reads raw evdev records from fd (non-blocking) and returns the code of the first EV_KEY press
// (value 1) seen, if any. Keeps partial records across calls in `carry`.
std::optional<int> read_key_press(int fd, std::string& carry);

}  // namespace openmaster::calibration
