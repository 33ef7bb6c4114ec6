// Adapter + RCM controller together in a kinematic closed loop (commanded joints fed back as the
// measured ones): a clutch trial as on the bench (master repositioned while released).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "follower/endpoint_adapter.hpp"
#include "follower/rcm_controller.hpp"

namespace openmaster::follower {
namespace {

using core::Vec3;

TEST(TeleopLoop, ClutchTrialMovesTheToolOnlyWhileEngaged) {
  const FollowerConfig cfg;
  RcmController rcm(cfg.rcm, cfg.right, cfg.instrument);
  EndpointAdapter adapter(link::Side::kRight, cfg.adapter, cfg.right);
  FollowerFeedback fb;
  fb.q_rad = rcm.output().q_cmd_rad;
  adapter.set_measured(rcm.output().tip_measured_F_m, rcm.output().roll_measured_rad);
  adapter.enable(0);

  Vec3 p_m(0.0, 0.0, 0.0);
  uint32_t seq = 0;
  double rcm_max = 0.0;
  // Phases: 0–1 s released; 1–5 s engaged, hand moves +6 cm in x; 5–9 s released, hand returns
  // −10 cm (repositioning); 9–12 s engaged again, hand still.
  Vec3 tip_at_release = Vec3::Zero(), tip_before_reengage = Vec3::Zero();
  Vec3 target_before_reengage = Vec3::Zero();
  double max_target_jump = 0.0;
  Vec3 last_target = rcm.output().tip_measured_F_m;
  for (int k = 0; k < 12000; ++k) {
    const double t = k * 1e-3;
    const int64_t now = static_cast<int64_t>(k) * 1'000'000;
    const bool engaged = (t >= 1.0 && t < 5.0) || t >= 9.0;
    if (t >= 1.0 && t < 5.0) p_m.x() = 0.06 * std::min(1.0, (t - 1.0) / 3.0);
    if (t >= 5.0 && t < 9.0) p_m.x() = 0.06 - 0.10 * std::min(1.0, (t - 5.0) / 3.0);
    if (k % 5 == 0) {
      link::MasterState s;
      s.stamp_ns = now;
      s.seq = ++seq;
      s.clutch = engaged ? 1 : 0;
      s.flags = link::master_flags::kAll;
      s.position_W_m = {p_m.x(), p_m.y(), p_m.z()};
      adapter.set_measured(rcm.output().tip_measured_F_m, rcm.output().roll_measured_rad);
      if (k == 5000) tip_at_release = rcm.output().tip_measured_F_m;
      if (k == 9000) {
        tip_before_reengage = rcm.output().tip_measured_F_m;
        target_before_reengage = Vec3(adapter.target().tip_F_m[0], adapter.target().tip_F_m[1],
                                      adapter.target().tip_F_m[2]);
      }
      adapter.on_master_state(s, now);
      const Vec3 tgt(adapter.target().tip_F_m[0], adapter.target().tip_F_m[1],
                     adapter.target().tip_F_m[2]);
      if (k == 9000) max_target_jump = (tgt - target_before_reengage).norm();
      last_target = tgt;
      rcm.set_target(adapter.target());
    }
    adapter.tick(now);
    fb.q_rad = rcm.step(fb).q_cmd_rad;
    rcm_max = std::max(rcm_max, rcm.output().rcm_deviation_m);
    ASSERT_NE(adapter.state(), link::AdapterState::kFault) << "t = " << t;
  }
  EXPECT_EQ(adapter.state(), link::AdapterState::kEngaged);
  // While engaged the tool moved 6 cm / 3 = 2 cm (minus what it had not yet followed at release).
  EXPECT_GT((tip_at_release - Vec3(0.5545, 0.0, 0.2245)).x(), 0.015);
  // During the release the tool stopped: after the released hold it stays within 0.05 mm while
  // the hand moved 10 cm.
  EXPECT_LT((rcm.output().tip_measured_F_m - tip_before_reengage).norm(), 0.05e-3);
  EXPECT_LT(max_target_jump, 1e-6);
  EXPECT_LT(rcm_max, 0.1e-3);
  std::printf("clutch trial: re-engage target jump %.3g m, rcm max %.2f um\n", max_target_jump,
              rcm_max * 1e6);
}

}  // namespace
}  // namespace openmaster::follower
