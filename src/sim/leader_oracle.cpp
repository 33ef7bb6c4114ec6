#include "sim/leader_oracle.hpp"

#include <cmath>

#include "model/chain.hpp"
#include "sim/scheduler.hpp"

namespace openmaster::sim {

ArmCalibration oracle_arm_calibration(const LeaderWorld& world, int arm, const RigVector& q_centre,
                                      double spread_rad, int samples) {
  const model::Chain& nominal = world.nominal_chain();
  const model::Chain& truth = world.true_chain(arm);
  model::Workspace ws_n(nominal), ws_t(truth);
  model::VectorX q(kRigArmDof), g_n(kRigArmDof), g_t(kRigArmDof);
  Rng rng(1234);
  std::array<double, 6> sxx{}, sx{}, sxy{}, sy{};
  const double n = samples;
  for (int k = 0; k < samples; ++k) {
    for (int i = 0; i < kRigArmDof; ++i) {
      q[i] = q_centre[static_cast<std::size_t>(i)] + rng.uniform(-spread_rad, spread_rad);
    }
    model::gravity(nominal, ws_n, q, g_n);
    model::gravity(truth, ws_t, q, g_t);
    for (std::size_t j = 0; j < 6; ++j) {
      const double x = g_n[static_cast<int>(j)];
      const double y = g_t[static_cast<int>(j)] / world.drive_scale(arm)[j];
      sxx[j] += x * x;
      sx[j] += x;
      sxy[j] += x * y;
      sy[j] += y;
    }
  }
  ArmCalibration c;
  for (std::size_t j = 0; j < 6; ++j) {
    const double det = n * sxx[j] - sx[j] * sx[j];
    if (std::abs(det) < 1e-9 * n * n) {  // no gravity on this joint (vertical axis)
      c.gravity_scale[j] = 1.0;
      c.bias_torque_nm[j] = sy[j] / n;
    } else {
      c.gravity_scale[j] = (n * sxy[j] - sx[j] * sy[j]) / det;
      c.bias_torque_nm[j] = (sy[j] - c.gravity_scale[j] * sx[j]) / n;
    }
  }
  return c;
}

}  // namespace openmaster::sim
