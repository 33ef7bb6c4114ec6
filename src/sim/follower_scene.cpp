// MJCF generator of the dual-FR3 laparoscopic follower scene (MuJoCo 2.2.2 dialect:
// explicit limited="true", no position kv, no gravcomp; follower.md §5.2, §5.3, §5.5).
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include "sim/follower_fr3.hpp"
#include "sim/follower_world.hpp"
#include "sim/mjcf_text.hpp"
#include "sim/practice_mjcf.hpp"

namespace openmaster::sim {
namespace {

using mjcf::num;
using mjcf::nums;

void require(bool ok, const std::string& key, const std::string& expected, double got) {
  if (!ok) {
    throw std::runtime_error("follower scene config: " + key + ": expected " + expected + ", got " +
                             num(got));
  }
}

// Minimal rotation taking +z onto unit u, as quaternion (w, x, y, z).
std::array<double, 4> quat_z_to(const Vec3& u) {
  const Vec3 z = Vec3::UnitZ();
  const double c = z.dot(u);
  if (c < -1.0 + 1e-12) return {0.0, 1.0, 0.0, 0.0};  // half turn about x
  const Vec3 axis = z.cross(u);
  Eigen::Quaterniond q(1.0 + c, axis.x(), axis.y(), axis.z());
  q.normalize();
  return {q.w(), q.x(), q.y(), q.z()};
}

const char* prefix(int arm) { return arm == 0 ? "r_" : "l_"; }

void validate(const FollowerWorldConfig& c) {
  require(c.timestep_s > 0.0 && c.timestep_s <= 0.002, "timestep_s", "in (0, 0.002] s",
          c.timestep_s);
  const auto& ph = c.physics;
  if (ph.integrator != "implicit" && ph.integrator != "euler") {
    throw std::runtime_error(
        "follower scene config: physics.integrator: expected implicit or "
        "euler, got '" +
        ph.integrator + "'");
  }
  if (ph.solver != "Newton" && ph.solver != "CG" && ph.solver != "PGS") {
    throw std::runtime_error(
        "follower scene config: physics.solver: expected Newton, CG or PGS, "
        "got '" +
        ph.solver + "'");
  }
  require(ph.iterations >= 1 && ph.iterations <= 1000, "physics.iterations", "in [1, 1000]",
          ph.iterations);
  require(ph.tolerance >= 0.0 && ph.tolerance < 1e-2, "physics.tolerance", "in [0, 0.01)",
          ph.tolerance);
  const auto& ins = c.instrument;
  require(ins.shaft_length_m > 0.05 && ins.shaft_length_m < 1.0, "instrument.shaft_length_m",
          "in (0.05, 1) m", ins.shaft_length_m);
  require(ins.shaft_radius_m > 0.0 && ins.shaft_radius_m < 0.01, "instrument.shaft_radius_m",
          "in (0, 0.01) m", ins.shaft_radius_m);
  require(ins.mass_kg > 0.0, "instrument.mass_kg", "> 0 kg", ins.mass_kg);
  require(ins.com_m >= 0.0 && ins.com_m <= ins.shaft_length_m, "instrument.com_m",
          "in [0, shaft_length_m]", ins.com_m);
  require(c.trocar.timeconst_s >= 2.0 * c.timestep_s, "trocar.timeconst_s", ">= 2 timesteps",
          c.trocar.timeconst_s);
  require(c.trocar.dampratio > 0.0, "trocar.dampratio", "> 0", c.trocar.dampratio);
  require(c.trocar.joint_armature > 0.0, "trocar.joint_armature", "> 0", c.trocar.joint_armature);
  require(c.trocar.joint_damping >= 0.0, "trocar.joint_damping", ">= 0", c.trocar.joint_damping);
  for (int j = 0; j < fr3::kJoints; ++j) {
    const std::string idx = "[" + std::to_string(j) + "]";
    require(c.servo.kp[j] > 0.0, "servo.kp" + idx, "> 0", c.servo.kp[j]);
    require(c.servo.kv[j] >= 0.0, "servo.kv" + idx, ">= 0", c.servo.kv[j]);
    require(c.servo.tau_max_nm[j] > 0.0, "servo.tau_max_nm" + idx, "> 0", c.servo.tau_max_nm[j]);
    require(c.joints.armature[j] >= 0.0, "joints.armature" + idx, ">= 0", c.joints.armature[j]);
    require(c.joints.damping[j] >= 0.0, "joints.damping" + idx, ">= 0", c.joints.damping[j]);
    require(c.joints.frictionloss_nm[j] >= 0.0, "joints.frictionloss_nm" + idx, ">= 0",
            c.joints.frictionloss_nm[j]);
  }
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const auto& arm = c.arms[static_cast<std::size_t>(a)];
    const std::string key = "arms[" + std::to_string(a) + "]";
    const Vec3 axis(arm.port_axis[0], arm.port_axis[1], arm.port_axis[2]);
    require(axis.norm() > 1e-9, key + ".port_axis", "a non-zero vector (norm)", axis.norm());
    require(arm.insertion_depth_m > 0.0 && arm.insertion_depth_m < ins.shaft_length_m - 0.05,
            key + ".insertion_depth_m", "in (0, shaft_length_m − 0.05) m", arm.insertion_depth_m);
  }
  if (c.practice.enabled) {
    practice_mjcf::validate(c.practice, ins.shaft_radius_m,
                            c.scene.table_center_m[2] + c.scene.table_half_size_m[2]);
  }
  for (int k = 0; k < 3; ++k) {
    require(c.scene.phantom_radii_m[k] > 0.0, "scene.phantom_radii_m", "> 0 m",
            c.scene.phantom_radii_m[k]);
    require(c.scene.table_half_size_m[k] > 0.0, "scene.table_half_size_m", "> 0 m",
            c.scene.table_half_size_m[k]);
  }
}

void write_arm(std::ostringstream& x, const FollowerWorldConfig& c, int a) {
  const auto& arm = c.arms[static_cast<std::size_t>(a)];
  const std::string p = prefix(a);
  const double half_yaw = 0.5 * arm.base_yaw_rad;
  const std::array<double, 4> base_quat{std::cos(half_yaw), 0.0, 0.0, std::sin(half_yaw)};
  const auto capsules = [&](std::ostringstream& o, int link, const char* rgba) {
    for (const auto& cap : fr3::kCapsules) {
      if (cap.link != link) continue;
      o << "<geom type=\"capsule\" fromto=\"" << nums(cap.from_m) << " " << nums(cap.to_m)
        << "\" size=\"" << num(cap.radius_m) << "\" rgba=\"" << rgba << "\"/>\n";
    }
  };
  const auto inertial = [&](std::ostringstream& o, int link) {
    const auto& in = fr3::kInertials[static_cast<std::size_t>(link)];
    o << "<inertial pos=\"" << nums(in.com_m) << "\" mass=\"" << num(in.mass_kg)
      << "\" fullinertia=\"" << nums(in.inertia) << "\"/>\n";
  };

  x << "<body name=\"" << p << "link0\" pos=\"" << nums(arm.base_position_m) << "\" quat=\""
    << nums(base_quat) << "\">\n";
  inertial(x, 0);
  capsules(x, 0, "0.9 0.9 0.9 1");
  const double pedestal_h = std::max(0.01, arm.base_position_m[2]);
  x << "<geom name=\"" << p << "pedestal\" type=\"box\" pos=\"0 0 " << num(-0.5 * pedestal_h)
    << "\" size=\"0.12 0.12 " << num(0.5 * pedestal_h) << "\" rgba=\"0.3 0.3 0.35 1\"/>\n";
  for (int j = 0; j < fr3::kJoints; ++j) {
    const auto& o = fr3::kLinkOrigins[static_cast<std::size_t>(j)];
    const int link = j + 1;
    x << "<body name=\"" << p << "link" << link << "\" pos=\"" << nums(o.pos_m) << "\" quat=\""
      << nums(o.quat_wxyz) << "\">\n";
    inertial(x, link);
    x << "<joint name=\"" << p << "joint" << link
      << "\" type=\"hinge\" axis=\"0 0 1\" limited=\"true\" range=\"" << num(fr3::kQMin[j]) << " "
      << num(fr3::kQMax[j]) << "\" damping=\"" << num(c.joints.damping[j]) << "\" armature=\""
      << num(c.joints.armature[j]) << "\" frictionloss=\"" << num(c.joints.frictionloss_nm[j])
      << "\"/>\n";
    capsules(x, link, link % 2 == 0 ? "0.95 0.95 0.95 1" : "0.8 0.8 0.82 1");
  }
  // Instrument: rigid straight shaft coaxial with the flange z axis; body frame = flange E.
  const auto& ins = c.instrument;
  const double L = ins.shaft_length_m;
  const double r = ins.shaft_radius_m;
  // Thin rod about its COM plus a 20 mm adapter about the axis.
  const double i_lat = ins.mass_kg * L * L / 12.0;
  const double i_ax = 0.5 * ins.mass_kg * 0.02 * 0.02;
  x << "<body name=\"" << p << "instrument\" pos=\"0 0 " << num(fr3::kFlangeOffsetM) << "\">\n"
    << "<inertial pos=\"0 0 " << num(ins.com_m) << "\" mass=\"" << num(ins.mass_kg)
    << "\" diaginertia=\"" << num(i_lat) << " " << num(i_lat) << " " << num(i_ax) << "\"/>\n"
    << "<site name=\"" << p << "flange\" pos=\"0 0 0\" size=\"0.005\"/>\n"
    << "<site name=\"" << p << "tip\" pos=\"0 0 " << num(L)
    << "\" size=\"0.003\" rgba=\"1 0 0 1\"/>\n"
    << "<geom name=\"" << p << "adapter\" type=\"cylinder\" fromto=\"0 0 0 0 0 0.04\" size=\"0.02\""
    << " rgba=\"0.2 0.2 0.2 1\"/>\n"
    << "<geom name=\"" << p << "shaft\" type=\"capsule\" fromto=\"0 0 0.04 0 0 " << num(L - r)
    << "\" size=\"" << num(r) << "\" contype=\"1\" conaffinity=\"3\" rgba=\"0.6 0.6 0.65 1\"/>\n";
  if (c.practice.enabled) x << practice_mjcf::distal(c.practice, p, L, r);
  x << "</body>\n";
  for (int j = 0; j < fr3::kJoints; ++j) x << "</body>\n";
  x << "</body>\n";

  // Trocar: world-fixed ball joint at the pivot, sleeve sliding along the port body's z.
  const Vec3 u = Vec3(arm.port_axis[0], arm.port_axis[1], arm.port_axis[2]).normalized();
  x << "<body name=\"" << p << "port\" pos=\"" << nums(arm.trocar_position_m) << "\" quat=\""
    << nums(quat_z_to(u)) << "\">\n"
    << "<joint name=\"" << p << "port_ball\" type=\"ball\" damping=\""
    << num(c.trocar.joint_damping) << "\" armature=\"" << num(c.trocar.joint_armature) << "\"/>\n"
    << "<inertial pos=\"0 0 0\" mass=\"0.001\" diaginertia=\"1e-6 1e-6 1e-6\"/>\n"
    << "<site name=\"" << p << "trocar\" pos=\"0 0 0\" size=\"0.004\" rgba=\"0 1 0 1\"/>\n"
    << "<geom name=\"" << p << "cannula\" type=\"cylinder\" fromto=\"0 0 -0.04 0 0 0.03\""
    << " size=\"0.0042\" rgba=\"0.1 0.4 0.9 0.5\"/>\n"
    << "<body name=\"" << p << "sleeve\">\n"
    << "<joint name=\"" << p << "port_slide\" type=\"slide\" axis=\"0 0 1\" damping=\""
    << num(c.trocar.joint_damping) << "\" armature=\"" << num(c.trocar.joint_armature) << "\"/>\n"
    << "<inertial pos=\"0 0 0\" mass=\"0.001\" diaginertia=\"1e-6 1e-6 1e-6\"/>\n"
    << "</body>\n</body>\n";
}

}  // namespace

std::string follower_scene_xml(const FollowerWorldConfig& c) {
  validate(c);
  std::ostringstream x;
  x << "<!-- OpenMaster simulated follower: two FR3 arms, straight instruments, physical trocars."
       " Generated by openmaster::sim::follower_scene_xml(); units SI. -->\n"
    << "<mujoco model=\"openmaster_follower\">\n"
    << "<compiler angle=\"radian\" autolimits=\"false\"/>\n"
    << "<option timestep=\"" << num(c.timestep_s) << "\" integrator=\""
    << (c.physics.integrator == "euler" ? "Euler" : "implicit")
    << "\" gravity=\"0 0 -9.81\" solver=\"" << c.physics.solver << "\" iterations=\""
    << c.physics.iterations << "\" tolerance=\"" << num(c.physics.tolerance)
    << "\""
    // The pairs that can touch are listed below (<contact>): no broadphase over every body.
    << " collision=\"predefined\""
    // A held piece: soft pyramidal friction lets it creep out of the jaws (mm/s); the elliptic
    // cone with noslip iterations holds it.
    << (c.practice.enabled ? " cone=\"elliptic\" noslip_iterations=\"10\"" : "") << ">\n";
  if (!c.scene.contacts) x << "<flag contact=\"disable\"/>\n";
  x << "</option>\n"
    << (c.practice.enabled ? "<size njmax=\"3000\" nconmax=\"400\"/>\n"
                           : "<size njmax=\"400\" nconmax=\"60\"/>\n")
    << "<default><geom contype=\"0\" conaffinity=\"0\"/></default>\n"
    << "<worldbody>\n"
    << "<light name=\"top\" pos=\"0 0 3\" dir=\"0 0 -1\" directional=\"true\"/>\n"
    << "<geom name=\"floor\" type=\"plane\" size=\"3 3 0.1\" rgba=\"0.5 0.55 0.6 1\"/>\n"
    << "<geom name=\"table\" type=\"box\" pos=\"" << nums(c.scene.table_center_m) << "\" size=\""
    << nums(c.scene.table_half_size_m)
    << "\" contype=\"2\" conaffinity=\"1\" rgba=\"0.35 0.45 0.4 1\"/>\n";
  if (c.practice.enabled) {
    x << practice_mjcf::world(c.practice, c.scene.table_center_m[2] + c.scene.table_half_size_m[2]);
  } else {
    x << "<geom name=\"phantom\" type=\"ellipsoid\" pos=\"" << nums(c.scene.phantom_center_m)
      << "\" size=\"" << nums(c.scene.phantom_radii_m)
      << "\" contype=\"2\" conaffinity=\"1\" rgba=\"0.8 0.45 0.4 1\"/>\n";
  }
  for (int a = 0; a < FollowerWorld::kArms; ++a) write_arm(x, c, a);
  x << "</worldbody>\n<equality>\n";
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const auto& arm = c.arms[static_cast<std::size_t>(a)];
    const std::string p = prefix(a);
    // Sleeve frame = instrument frame shifted s0 along the shaft (the shaft point at the pivot at
    // the start).
    const double s0 = c.instrument.shaft_length_m - arm.insertion_depth_m;
    x << "<weld name=\"" << p << "trocar_weld\" body1=\"" << p << "sleeve\" body2=\"" << p
      << "instrument\" relpose=\"0 0 " << num(-s0) << " 1 0 0 0\" solref=\""
      << num(c.trocar.timeconst_s) << " " << num(c.trocar.dampratio) << "\" active=\""
      << (c.trocar.enabled ? "true" : "false") << "\"/>\n";
  }
  // The contact pairs: each shaft with the table, the phantom and the other shaft — the pairs
  // the geoms' contype/conaffinity admit (shaft 1/3, table and phantom 2/1; every other geom 0/0).
  // Unset pair attributes take the values a dynamic contact of these geoms (all at MuJoCo's
  // defaults) would mix: condim 3, friction 1 1 0.005 0.0001 0.0001, solref 0.02 1, margin 0;
  // geom1 is the one defined first, as in a dynamic contact.
  x << "</equality>\n<contact>\n";
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const std::string p = prefix(a);
    x << "<pair geom1=\"table\" geom2=\"" << p << "shaft\"/>\n";
    if (!c.practice.enabled) x << "<pair geom1=\"phantom\" geom2=\"" << p << "shaft\"/>\n";
  }
  x << "<pair geom1=\"" << prefix(0) << "shaft\" geom2=\"" << prefix(1) << "shaft\"/>\n";
  if (c.practice.enabled) x << practice_mjcf::contacts(c.practice);
  x << "</contact>\n<actuator>\n";
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const std::string p = prefix(a);
    for (int j = 0; j < fr3::kJoints; ++j) {
      const double kp = c.servo.kp[j];
      const double kv = c.servo.kv[j];
      const double tmax = c.servo.tau_max_nm[j];
      x << "<general name=\"" << p << "servo" << j + 1 << "\" joint=\"" << p << "joint" << j + 1
        << "\" gaintype=\"fixed\" gainprm=\"" << num(kp) << "\" biastype=\"affine\" biasprm=\"0 "
        << num(-kp) << " " << num(-kv) << "\" ctrllimited=\"false\" forcelimited=\"true\""
        << " forcerange=\"" << num(-tmax) << " " << num(tmax) << "\"/>\n";
    }
  }
  if (c.practice.enabled) {
    for (int a = 0; a < FollowerWorld::kArms; ++a)
      x << practice_mjcf::actuators(c.practice, prefix(a));
  }
  x << "</actuator>\n</mujoco>\n";
  return x.str();
}

}  // namespace openmaster::sim
