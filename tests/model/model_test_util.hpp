#pragma once
// Shared helpers of the model tests: the console arm file, its loader options, random
// configurations within the joint limits.

#include <random>
#include <string>

#include "model/chain.hpp"
#include "model/model_config.hpp"

namespace openmaster::model::test {

inline std::string console_arm_path() {
  return std::string(OPENMASTER_SOURCE_DIR) + "/models/console_arm.urdf";
}

inline ChainOptions console_arm_options() { return ArmModelConfig{}.chain_options(); }

// Uniform in [lower, upper] per joint (continuous joints: [−π, π]).
inline VectorX random_q(const Chain& chain, std::mt19937_64& rng) {
  VectorX q(chain.dof());
  for (int i = 0; i < chain.dof(); ++i) {
    const Joint& j = chain.joint(i);
    const double lo = std::isfinite(j.lower) ? j.lower : -3.14159;
    const double hi = std::isfinite(j.upper) ? j.upper : 3.14159;
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

}  // namespace openmaster::model::test
