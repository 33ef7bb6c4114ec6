#pragma once
// The practice scene's state inside a FollowerWorld (internal to src/sim): instrument drives,
// and per step the contact accounting (pinch, tissue force, which piece is held). Allocates only
// in resolve(); apply() and capture() run in the 1-kHz step.
#include <mujoco/mujoco.h>

#include <array>
#include <vector>

#include "sim/follower_world.hpp"

namespace openmaster::sim {

class PracticeWorld {
 public:
  static constexpr int kArms = FollowerWorld::kArms;

  explicit PracticeWorld(const PracticeConfig& config) : config_(config) {}

  // Looks up the practice scene's names in m (throws naming a missing one) and takes the sac's
  // centre sphere out of its collisions; call once.
  void resolve(mjModel* m, const std::array<int, kArms>& instrument_bodies);
  void reset(const mjModel* m, const mjData* d);
  [[nodiscard]] const InstrumentCommand& command(int arm) const noexcept {
    return cmd_[static_cast<std::size_t>(arm)];
  }
  void set_command(int arm, const InstrumentCommand& cmd) noexcept {
    cmd_[static_cast<std::size_t>(arm)] = cmd;
  }
  // Writes the drives' ctrl (before mj_step2).
  void apply(mjData* d) const noexcept;
  // Contact accounting of the step just taken (after mj_step2, before the next mj_step1).
  void capture(const mjModel* m, mjData* d) noexcept;

  // Queries on the current state (kinematics fresh).
  [[nodiscard]] InstrumentTruth instrument(const mjData* d, int arm, const Pose& X_SF) const;
  [[nodiscard]] int pieces() const { return static_cast<int>(piece_body_.size()); }
  [[nodiscard]] PieceTruth piece(const mjData* d, int k) const;
  [[nodiscard]] TissueTruth tissue(const mjData* d) const;
  [[nodiscard]] int elements() const { return static_cast<int>(tissue_body_.size()); }
  [[nodiscard]] Vec3 element(const mjData* d, int i) const {
    const mjtNum* p = d->xpos + 3 * tissue_body_[static_cast<std::size_t>(i)];
    return {p[0], p[1], p[2]};
  }

 private:
  struct ArmIds {
    int wrist_pitch_q = -1, wrist_yaw_q = -1, jaw_a_q = -1, jaw_b_q = -1;  // qpos addresses
    int act_pitch = -1, act_yaw = -1, act_jaw_a = -1, act_jaw_b = -1;
    int jaw_a_geom = -1, jaw_b_geom = -1;
    int grip_site = -1;
    int jaw_base_site = -1;
  };
  struct ArmContacts {
    double pinch_n = 0.0;
    double tissue_n = 0.0;
    int held_piece = -1;
    bool other_instrument = false;
  };
  // Per geom: which arm's instrument (−1 none), which jaw (0 none, 1 a, 2 b), which piece.
  std::vector<signed char> geom_arm_, geom_jaw_;
  std::vector<int> geom_piece_;
  std::vector<unsigned char> geom_tissue_;
  std::vector<int> piece_body_;
  std::vector<int> tissue_body_;
  std::vector<Vec3> tissue_rest_S_;
  // Contact counts per piece with jaw a / jaw b of each arm (scratch of capture()).
  std::vector<std::array<unsigned char, 2 * kArms>> piece_jaw_touch_;
  PracticeConfig config_;
  std::array<ArmIds, kArms> ids_{};
  std::array<InstrumentCommand, kArms> cmd_{};
  std::array<ArmContacts, kArms> last_{};
};

}  // namespace openmaster::sim
