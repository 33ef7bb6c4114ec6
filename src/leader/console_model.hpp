#pragma once
// The console-arm model (q1..q8, grasp gear joints locked) behind the two leader interfaces:
// ArmGravity (g(q) of joints 1–6 by RNEA) and ToolKinematics (X_BT by FK to the tool point).
// Owns its model::Chain and a preallocated model::Workspace; calls never allocate.

#include <string>

#include "leader/arm_controller.hpp"
#include "leader/config.hpp"
#include "leader/master_state.hpp"
#include "model/chain.hpp"

namespace openmaster::leader {

class ConsoleModel final : public ArmGravity, public ToolKinematics {
 public:
  // Loads config.urdf (relative paths against base_dir when not empty). Throws with context if
  // the file cannot be loaded or the chain does not have 8 moving joints.
  explicit ConsoleModel(const model::ArmModelConfig& config, const std::string& base_dir = "");
  // From an existing chain (must have 8 moving joints).
  explicit ConsoleModel(model::Chain chain);

  [[nodiscard]] bool gravity(const ConsoleVector& q, ArmVector& g_nm) noexcept override;
  [[nodiscard]] bool tool_pose(const ConsoleVector& q, core::Pose& X_BT) noexcept override;

  [[nodiscard]] const model::Chain& chain() const { return chain_; }

 private:
  model::Chain chain_;
  model::Workspace ws_;
  model::VectorX q_, tau_;
};

}  // namespace openmaster::leader
