// Task metrics of a practice recording (analysis/task.hpp) on a synthetic session whose events are
// laid out by hand: two grasps (one carried into the zone, one dropped in the air), a closure away
// from every piece, a retraction within the force threshold, a later jab above it, and two
// instrument contacts.
#include "analysis/task.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace openmaster::analysis {
namespace {

constexpr double kRest = 0.80 + 0.004;  // board top + half-size: a resting piece's centre
const Eigen::Vector3d kPiece0{0.05, -0.06, kRest};
const Eigen::Vector3d kPiece1{0.05, -0.04, kRest};
const Eigen::Vector2d kTarget{0.085, -0.03};

double ramp(double t, double t0, double t1) { return std::clamp((t - t0) / (t1 - t0), 0.0, 1.0); }

// The synthetic session, 20 s: instruments at 100 Hz, objects and tissue at 50 Hz.
PracticeData synthetic() {
  PracticeData p;
  p.arms = {"right", "left"};
  p.instrument.resize(2);
  p.board_top_m = 0.80;
  p.piece_half_size_m = 0.004;
  p.target_radius_m = 0.015;
  p.target_center_m = kTarget;
  p.force_threshold_n = 3.0;
  p.retraction_target_m = 0.0025;
  const Eigen::Vector3d lift(0, 0, 0.030);
  const Eigen::Vector3d in_zone(kTarget.x(), kTarget.y(), kRest);
  for (int i = 0; i <= 2000; ++i) {
    const double t = i * 0.01;
    const auto t_ns = static_cast<int64_t>(std::llround(t * 1e9));
    // Right arm: piece 0 grasped at 2 s, lifted by 4 s, carried by 6 s, set down by 7 s, released
    // at 7.5 s; piece 1 grasped at 9 s, lifted 15 mm by 10 s, dropped at 11 s (jaws still closed);
    // a closure in free space at 14 s; jaws open otherwise.
    Eigen::Vector3d p0 = kPiece0, p1 = kPiece1;
    int held = -1;
    double cmd = 0.52;
    if (t >= 2.0 && t < 7.5) {
      cmd = 0.0;
      if (t >= 2.3) {
        held = 0;
        p0 = kPiece0 + ramp(t, 2.3, 4.0) * lift + ramp(t, 4.0, 6.0) * (in_zone - kPiece0) -
             ramp(t, 6.0, 7.0) * lift;
      }
    } else if (t >= 7.5) {
      p0 = in_zone;
    }
    if (t >= 9.0 && t < 12.0) {
      cmd = 0.0;
      if (t >= 9.3 && t < 11.0) {
        held = 1;
        p1 = kPiece1 + ramp(t, 9.3, 10.0) * Eigen::Vector3d(0, 0, 0.015);
      } else if (t >= 11.0) {
        p1 = kPiece1 + Eigen::Vector3d(0.0, 0.002, 0.0);  // fell back onto the board
      }
    }
    if (t >= 14.0 && t < 15.0) cmd = 0.0;
    const Eigen::Vector3d grip_r = held == 0   ? p0 + Eigen::Vector3d(0, 0, 0.006)
                                   : held == 1 ? p1 + Eigen::Vector3d(0, 0, 0.006)
                                   : t < 9.0   ? kPiece0 + Eigen::Vector3d(0, 0, 0.006)
                                   : t < 13.0  ? kPiece1 + Eigen::Vector3d(0, 0, 0.006)
                                               : Eigen::Vector3d(0.02, -0.10, 0.9);
    // Left arm: jaws closed all along; presses the sac from 3 s (force 0 → 2.5 N by 5 s), holds to
    // 6 s, off by 6.5 s; a jab of 3.5 N over [12, 12.3).
    double force = 0.0;
    if (t >= 3.0 && t < 6.0) force = 2.5 * ramp(t, 3.0, 5.0);
    if (t >= 6.0 && t < 6.5) force = 2.5 * (1.0 - ramp(t, 6.0, 6.5));
    if (t >= 12.0 - 1e-9 && t < 12.3 - 1e-9) force = 3.5;
    const bool touch = (t >= 15.0 && t < 15.2) || (t >= 16.0 && t < 16.1);
    for (std::size_t a = 0; a < 2; ++a) {
      InstrumentSeries& s = p.instrument[a];
      s.t_ns.push_back(t_ns);
      s.jaw_command_rad.push_back(a == 0 ? cmd : 0.0);
      s.jaw_rad.push_back(a == 0 ? cmd : 0.0);
      s.grip_S_m.push_back(a == 0 ? grip_r : Eigen::Vector3d(0.07, 0.06, 0.82));
      s.pinch_force_n.push_back(a == 0 && held >= 0 ? 5.0 : 0.0);
      s.tissue_force_n.push_back(a == 1 ? force : 0.0);
      s.held_piece.push_back(static_cast<int8_t>(a == 0 ? held : -1));
      s.touches_other.push_back(touch ? 1 : 0);
    }
    if (i % 2 == 0) {
      p.objects_t_ns.push_back(t_ns);
      p.piece_S_m.push_back({p0, p1});
      const auto inside = [&](const Eigen::Vector3d& c) {
        return (c.head<2>() - kTarget).norm() <= 0.015 && c.z() < 0.80 + 1.8 * 0.004 ? 1 : 0;
      };
      p.piece_in_target.push_back(
          {static_cast<uint8_t>(inside(p0)), static_cast<uint8_t>(inside(p1))});
      p.tissue_t_ns.push_back(t_ns);
      p.tissue_max_displacement_m.push_back(0.003 * force / 2.5);
    }
  }
  return p;
}

const TaskRecord* find(const TaskMetrics& m, const std::string& name, int piece = -1) {
  for (const auto& r : m.tasks) {
    if (r.name == name && r.piece == piece) return &r;
  }
  return nullptr;
}

TEST(TaskMetrics, CountsGraspsDropsClosuresAndCollisionsAsLaidOut) {
  const TaskMetrics m = analyze_task(synthetic());
  EXPECT_EQ(m.grasp_attempts, 2);
  EXPECT_EQ(m.grasp_successes, 2);  // both lifted at least 10 mm in the jaws
  EXPECT_EQ(m.objects_dropped, 1);  // piece 1, 15 mm up, out of closed jaws
  ASSERT_EQ(m.arms.size(), 2U);
  EXPECT_EQ(m.jaw_closures[0], 3);  // two grasps and one in free space
  EXPECT_EQ(m.jaw_closures[1], 0);  // closed from the start: never closed again
  EXPECT_EQ(m.instrument_collisions, 2);
  EXPECT_NEAR(m.tissue_force_peak_n, 3.5, 1e-9);
  EXPECT_NEAR(m.time_over_threshold_s, 0.30, 0.011);
}

TEST(TaskMetrics, PickAndPlaceCompletesOnlyForThePieceCarriedIntoTheZone) {
  const TaskMetrics m = analyze_task(synthetic());
  const TaskRecord* p0 = find(m, "pick_and_place", 0);
  const TaskRecord* p1 = find(m, "pick_and_place", 1);
  ASSERT_NE(p0, nullptr);
  ASSERT_NE(p1, nullptr);
  EXPECT_TRUE(p0->completed);
  EXPECT_EQ(p0->arm, "right");
  EXPECT_EQ(p0->attempts, 1);
  EXPECT_NEAR(p0->started_s, 2.0, 1e-9);
  EXPECT_NEAR(p0->completed_s, 7.5, 0.021);  // the first objects sample out of the jaws
  EXPECT_NEAR(p0->max_lift_m, 0.030, 1e-6);
  EXPECT_FALSE(p1->completed);  // lifted 15 mm only, and dropped
  EXPECT_NEAR(p1->max_lift_m, 0.015, 1e-6);
  EXPECT_LT(p1->time_s(), 0.0);
}

TEST(TaskMetrics, RetractionCompletesWithinTheThresholdAndALaterJabDoesNotCountAgainstIt) {
  const TaskMetrics m = analyze_task(synthetic());
  const TaskRecord* r = find(m, "retraction");
  ASSERT_NE(r, nullptr);
  EXPECT_TRUE(r->completed);
  EXPECT_EQ(r->arm, "left");
  EXPECT_NEAR(r->started_s, 3.045, 0.006);  // force first above 0.05 N (3.04 or 3.05 s)
  EXPECT_NEAR(r->completed_s, 4.68, 1e-6);  // displacement first at 2.5 mm (50 Hz samples)
  EXPECT_NEAR(r->peak_force_n, 2.5, 1e-9);  // its own contact, not the 3.5-N jab at 12 s
  EXPECT_TRUE(r->force_ok);
  EXPECT_NEAR(r->max_displacement_m, 0.0042, 1e-9);  // the jab's 4.2 mm is the session's largest
  EXPECT_EQ(m.completed, 2);
}

TEST(TaskMetrics, ARetractionPushedOverTheThresholdIsNotForceOk) {
  PracticeData p = synthetic();
  // The press overshoots to 3.2 N just after the displacement is reached, in the same contact.
  for (std::size_t i = 0; i < p.instrument[1].size(); ++i) {
    const double t = static_cast<double>(p.instrument[1].t_ns[i]) * 1e-9;
    if (t >= 4.8 && t < 5.0) p.instrument[1].tissue_force_n[i] = 3.2;
  }
  const TaskMetrics m = analyze_task(p);
  const TaskRecord* r = find(m, "retraction");
  ASSERT_NE(r, nullptr);
  EXPECT_TRUE(r->completed);
  EXPECT_FALSE(r->force_ok);
  EXPECT_NEAR(r->peak_force_n, 3.2, 1e-9);
}

TEST(TaskMetrics, NoPracticeDataGivesNoTasks) {
  const TaskMetrics m = analyze_task(PracticeData{});
  EXPECT_TRUE(m.tasks.empty());
  EXPECT_EQ(m.completed, 0);
  EXPECT_EQ(m.grasp_attempts, 0);
}

}  // namespace
}  // namespace openmaster::analysis
