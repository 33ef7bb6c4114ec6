#include "follower/fr3_chain.hpp"

#if defined(OPENMASTER_HAVE_MODEL)
#include <string>
#include <utility>
#include <vector>

#include "follower/fr3.hpp"

namespace openmaster::follower {
namespace {

struct LinkInertial {
  double mass_kg;
  std::array<double, 3> com_m;
  std::array<double, 6> I;  // Ixx Iyy Izz Ixy Ixz Iyz, kg·m²
};

// FR3 link 1..7 inertials in the link (= modified-DH joint) frames (follower.md §2.1).
constexpr std::array<LinkInertial, kFr3Joints> kFr3Inertials{{
    {2.92747,
     {4.1e-7, -0.018125, -0.038604},
     {0.023927, 0.022482, 0.006350, 1.332e-5, -1.140e-4, -1.995e-3}},
    {2.93554,
     {0.003183, -0.074322, 0.008815},
     {0.041939, 0.025145, 0.061702, 2.026e-4, 4.078e-3, -4.225e-3}},
    {2.24490,
     {0.040702, -0.004820, -0.028973},
     {0.024101, 0.019741, 0.019044, 2.405e-3, -2.856e-3, -2.104e-3}},
    {2.61560,
     {-0.045910, 0.063049, -0.008519},
     {0.034530, 0.028882, 0.041255, 1.3226e-2, 1.0151e-2, -9.763e-4}},
    {2.32712,
     {-0.001604, 0.029254, -0.097297},
     {0.051610, 0.047877, 0.016424, -5.715e-3, -3.567e-3, 1.0674e-2}},
    {1.81704,
     {0.059713, -0.041029, -0.010169},
     {0.005412, 0.014058, 0.016081, 6.193e-3, 1.422e-3, -1.314e-3}},
    {0.62714,
     {0.004523, 0.008626, -0.016163},
     {2.109e-4, 1.772e-4, 5.993e-5, -2.433e-5, 4.564e-5, 8.744e-5}},
}};

}  // namespace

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
    const LinkInertial& li = kFr3Inertials[k];
    j.mass = li.mass_kg;
    j.com = Vec3(li.com_m[0], li.com_m[1], li.com_m[2]);
    j.inertia << li.I[0], li.I[3], li.I[4], li.I[3], li.I[1], li.I[5], li.I[4], li.I[5], li.I[2];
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
