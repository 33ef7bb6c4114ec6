#include "follower/follower_config.hpp"

#include <cmath>
#include <string>

namespace openmaster::follower {
namespace {

void require(bool ok, const char* source, const std::string& key, const std::string& expected,
             double got) {
  if (!ok) {
    throw core::ConfigError(std::string(source) + ": " + key + ": expected " + expected + ", got " +
                            std::to_string(got));
  }
}

void validate_arm(const ArmConfig& a, const InstrumentConfig& inst, const char* source,
                  const std::string& side) {
  require(a.depth_min_m > 0.0, source, side + ".depth_min_m", "> 0", a.depth_min_m);
  require(a.depth_max_m > a.depth_min_m && a.depth_max_m < inst.shaft_length_m, source,
          side + ".depth_max_m", "in (depth_min_m, instrument.shaft_length_m)", a.depth_max_m);
  require(a.cone_max_rad > 0.0 && a.cone_max_rad < 1.4, source, side + ".cone_max_rad",
          "in (0, 1.4) rad", a.cone_max_rad);
  const auto& q = a.port_F_xyzw;
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  require(std::abs(n - 1.0) < 1e-6, source, side + ".port_F_xyzw", "a unit quaternion (norm)", n);
  for (int i = 0; i < 3; ++i) {
    require(a.workspace_min_F_m[static_cast<std::size_t>(i)] <
                a.workspace_max_F_m[static_cast<std::size_t>(i)],
            source, side + ".workspace_min_F_m[" + std::to_string(i) + "]", "< workspace_max_F_m",
            a.workspace_min_F_m[static_cast<std::size_t>(i)]);
  }
  // A must be a rotation: AᵀA = I, det +1.
  double err = 0.0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) {
        dot += a.alignment_F_W[static_cast<std::size_t>(3 * k + r)] *
               a.alignment_F_W[static_cast<std::size_t>(3 * k + c)];
      }
      err = std::max(err, std::abs(dot - (r == c ? 1.0 : 0.0)));
    }
  }
  require(err < 1e-6, source, side + ".alignment_F_W", "a rotation matrix (|AᵀA − I| max)", err);
}

}  // namespace

void validate(const FollowerConfig& c, const char* source) {
  const AdapterConfig& a = c.adapter;
  require(a.scale_min > 0.0 && a.scale_min <= a.scale_max, source, "adapter.scale_min",
          "in (0, scale_max]", a.scale_min);
  require(a.scale >= a.scale_min && a.scale <= a.scale_max, source, "adapter.scale",
          "in [scale_min, scale_max]", a.scale);
  const double axis_n =
      std::sqrt(a.tool_axis_T[0] * a.tool_axis_T[0] + a.tool_axis_T[1] * a.tool_axis_T[1] +
                a.tool_axis_T[2] * a.tool_axis_T[2]);
  require(axis_n > 1e-6, source, "adapter.tool_axis_T", "a non-zero vector (norm)", axis_n);
  require(a.roll_sign == 1.0 || a.roll_sign == -1.0, source, "adapter.roll_sign", "+1 or -1",
          a.roll_sign);
  require(a.stale_timeout_s > 0.0, source, "adapter.stale_timeout_s", "> 0 s", a.stale_timeout_s);
  require(a.max_lost_samples >= 0, source, "adapter.max_lost_samples", ">= 0", a.max_lost_samples);
  require(a.max_jump_m > 0.0, source, "adapter.max_jump_m", "> 0 m", a.max_jump_m);
  require(a.jaw_rate_per_s > 0.0, source, "adapter.jaw_rate_per_s", "> 0", a.jaw_rate_per_s);
  require(a.jaw_rate_engage_per_s > 0.0 && a.jaw_rate_engage_per_s <= a.jaw_rate_per_s, source,
          "adapter.jaw_rate_engage_per_s", "in (0, jaw_rate_per_s]", a.jaw_rate_engage_per_s);
  const InstrumentWristMap& w = a.instrument_wrist;
  require(w.pitch_from == 0 || w.pitch_from == 1, source, "adapter.instrument_wrist.pitch_from",
          "0 or 1", w.pitch_from);
  require(std::abs(w.pitch_sign) == 1.0, source, "adapter.instrument_wrist.pitch_sign", "+1 or -1",
          w.pitch_sign);
  require(std::abs(w.yaw_sign) == 1.0, source, "adapter.instrument_wrist.yaw_sign", "+1 or -1",
          w.yaw_sign);
  require(w.pitch_max_rad > 0.0 && w.pitch_max_rad <= 1.6, source,
          "adapter.instrument_wrist.pitch_max_rad", "in (0, 1.6]", w.pitch_max_rad);
  require(w.yaw_max_rad > 0.0 && w.yaw_max_rad <= 1.6, source,
          "adapter.instrument_wrist.yaw_max_rad", "in (0, 1.6]", w.yaw_max_rad);
  require(std::abs(w.pitch_offset_rad) <= w.pitch_max_rad, source,
          "adapter.instrument_wrist.pitch_offset_rad", "within ±pitch_max_rad", w.pitch_offset_rad);
  require(std::abs(w.yaw_offset_rad) <= w.yaw_max_rad, source,
          "adapter.instrument_wrist.yaw_offset_rad", "within ±yaw_max_rad", w.yaw_offset_rad);
  require(w.rate_rad_s > 0.0, source, "adapter.instrument_wrist.rate_rad_s", "> 0", w.rate_rad_s);
  const RcmConfig& r = c.rcm;
  require(r.dt_s > 0.0 && r.dt_s <= 0.01, source, "rcm.dt_s", "in (0, 0.01] s", r.dt_s);
  require(r.dead_time_s >= 0.0 && r.dead_time_s <= 0.5, source, "rcm.dead_time_s", "in [0, 0.5] s",
          r.dead_time_s);
  require(r.tau_s >= 0.0, source, "rcm.tau_s", ">= 0 s", r.tau_s);
  require(r.clik_gain_per_s > 0.0 && r.clik_gain_per_s * r.dt_s < 1.0, source,
          "rcm.clik_gain_per_s", "> 0 with clik_gain_per_s·dt_s < 1", r.clik_gain_per_s);
  require(r.dls_lambda > 0.0, source, "rcm.dls_lambda", "> 0", r.dls_lambda);
  require(r.nullspace_gain >= 0.0, source, "rcm.nullspace_gain", ">= 0", r.nullspace_gain);
  require(r.velocity_fraction > 0.0 && r.velocity_fraction <= 1.0, source, "rcm.velocity_fraction",
          "in (0, 1]", r.velocity_fraction);
  require(r.position_margin_rad >= 0.0 && r.position_margin_rad < 0.2, source,
          "rcm.position_margin_rad", "in [0, 0.2) rad", r.position_margin_rad);
  require(r.roll_min_rad < r.roll_max_rad, source, "rcm.roll_min_rad", "< roll_max_rad",
          r.roll_min_rad);
  require(c.instrument.shaft_length_m > 0.05 && c.instrument.shaft_length_m < 1.0, source,
          "instrument.shaft_length_m", "in (0.05, 1) m", c.instrument.shaft_length_m);
  validate_arm(c.right, c.instrument, source, "right");
  validate_arm(c.left, c.instrument, source, "left");
}

}  // namespace openmaster::follower
