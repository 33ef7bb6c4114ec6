#include "follower/fr3_chain.hpp"

#if defined(OPENMASTER_HAVE_MODEL)
#include <string>
#include <utility>
#include <vector>

#include "follower/fr3.hpp"

namespace openmaster::follower {

model::Chain make_fr3_chain(const InstrumentConfig& instrument, double instrument_mass_kg,
                            const core::Vec3& gravity_F) {
  std::vector<model::Joint> joints;
  joints.reserve(kFr3Joints);
  for (int i = 0; i < kFr3Joints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const DhRow& row = kFr3Dh[k];
    model::Joint j;
    j.name = "fr3_joint" + std::to_string(i + 1);
    j.type = model::JointType::kRevolute;
    j.X_PJ = Pose::Identity();
    j.X_PJ.rotate(Eigen::AngleAxisd(row.alpha_rad, Vec3::UnitX()));
    j.X_PJ.translate(Vec3(row.a_m, 0.0, 0.0));
    j.X_PJ.translate(Vec3(0.0, 0.0, row.d_m));
    j.axis = Vec3::UnitZ();
    j.lower = kFr3QMin[k];
    j.upper = kFr3QMax[k];
    j.velocity_limit = kFr3DqMax[k];
    j.effort_limit = kFr3TauMax[k];
    const Fr3LinkInertial& li = kFr3LinkInertials[k + 1];
    j.mass = li.mass_kg;
    j.com = Vec3(li.com_m[0], li.com_m[1], li.com_m[2]);
    j.inertia << li.inertia[0], li.inertia[3], li.inertia[4], li.inertia[3], li.inertia[1],
        li.inertia[5], li.inertia[4], li.inertia[5], li.inertia[2];
    joints.push_back(std::move(j));
  }
  if (instrument_mass_kg > 0.0) {
    // Payload: a point mass at the middle of the shaft, in the joint-7 frame.
    model::Joint& j7 = joints.back();
    const Vec3 c_payload(0.0, 0.0, kFr3FlangeD_m + 0.5 * instrument.shaft_length_m);
    const double m = j7.mass + instrument_mass_kg;
    const Vec3 c = (j7.mass * j7.com + instrument_mass_kg * c_payload) / m;
    const Vec3 d1 = j7.com - c, d2 = c_payload - c;
    j7.inertia += j7.mass * (d1.squaredNorm() * Mat3::Identity() - d1 * d1.transpose()) +
                  instrument_mass_kg * (d2.squaredNorm() * Mat3::Identity() - d2 * d2.transpose());
    j7.mass = m;
    j7.com = c;
  }
  Pose X_tip_tool = Pose::Identity();
  X_tip_tool.translate(Vec3(0.0, 0.0, kFr3FlangeD_m + instrument.shaft_length_m));
  X_tip_tool.rotate(Eigen::AngleAxisd(instrument.mount_roll_rad, Vec3::UnitZ()));
  return model::Chain(std::move(joints), X_tip_tool, gravity_F);
}

}  // namespace openmaster::follower
#endif
