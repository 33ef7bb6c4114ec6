#include "leader/console_model.hpp"

#include <stdexcept>

#include "core/config.hpp"

namespace openmaster::leader {

namespace {
model::Chain load(const model::ArmModelConfig& config, const std::string& base_dir) {
  std::string path = config.urdf;
  if (!base_dir.empty() && !path.empty() && path.front() != '/') path = base_dir + "/" + path;
  return model::Chain::from_urdf_file(path, config.chain_options());
}
model::Chain checked(model::Chain chain) {
  if (chain.dof() != kConsoleJoints) {
    throw core::ConfigError("ConsoleModel: expected a chain with " +
                            std::to_string(kConsoleJoints) + " moving joints (q1..q8), got " +
                            std::to_string(chain.dof()));
  }
  return chain;
}
}  // namespace

ConsoleModel::ConsoleModel(const model::ArmModelConfig& config, const std::string& base_dir)
    : ConsoleModel(load(config, base_dir)) {}

ConsoleModel::ConsoleModel(model::Chain chain)
    : chain_(checked(std::move(chain))),
      ws_(chain_),
      q_(model::VectorX::Zero(kConsoleJoints)),
      tau_(model::VectorX::Zero(kConsoleJoints)) {}

bool ConsoleModel::gravity(const ConsoleVector& q, ArmVector& g_nm) noexcept {
  if (!q.allFinite()) return false;
  q_ = q;
  model::gravity(chain_, ws_, q_, tau_);
  for (int j = 0; j < devices::kArmJoints; ++j) g_nm[static_cast<std::size_t>(j)] = tau_[j];
  return tau_.allFinite();
}

bool ConsoleModel::tool_pose(const ConsoleVector& q, core::Pose& X_BT) noexcept {
  if (!q.allFinite()) return false;
  q_ = q;
  X_BT = model::tool_pose(chain_, ws_, q_);
  return X_BT.matrix().allFinite();
}

}  // namespace openmaster::leader
