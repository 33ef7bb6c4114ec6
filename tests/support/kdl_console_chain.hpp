#pragma once
// The orocos-KDL oracle of the console arm model: a KDL::Chain built from a urdfdom parse of
// models/console_arm.urdf, independently of model::Chain's loader (KDL's own frame and inertia
// transforms). Shared by the model oracle test (tests/model/oracle_test.cpp) and the benchmark
// against KDL (bench/bench_model_kdl.cpp), so both compare against the same chain.

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <fstream>
#include <kdl/chain.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace openmaster::test {

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline KDL::Frame to_kdl(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  return KDL::Frame(KDL::Rotation::Quaternion(x, y, z, w),
                    KDL::Vector(p.position.x, p.position.y, p.position.z));
}

// Inertia of a URDF link in its own frame, KDL's way.
inline KDL::RigidBodyInertia to_kdl(const urdf::InertialSharedPtr& in) {
  if (!in) return KDL::RigidBodyInertia::Zero();
  const KDL::Frame X = to_kdl(in->origin);
  // Rotational inertia about the COM in the inertial frame, re-expressed in the link frame by
  // transforming the body inertia (KDL applies the rotation).
  const KDL::RigidBodyInertia at_com(
      in->mass, KDL::Vector::Zero(),
      KDL::RotationalInertia(in->ixx, in->iyy, in->izz, in->ixy, in->ixz, in->iyz));
  return X * at_com;
}

inline KDL::Joint kdl_joint(const urdf::Joint& j, const KDL::Frame& F_parent_joint, bool locked) {
  if (locked || j.type == urdf::Joint::FIXED) return KDL::Joint(j.name, KDL::Joint::Fixed);
  const KDL::Vector axis = F_parent_joint.M * KDL::Vector(j.axis.x, j.axis.y, j.axis.z);
  return KDL::Joint(j.name, F_parent_joint.p, axis,
                    j.type == urdf::Joint::PRISMATIC ? KDL::Joint::TransAxis : KDL::Joint::RotAxis);
}

// Root → link_2dof → link_gear_1 (gear_1 locked); link_gear_2 (locked, off the path) is added to
// link_2dof's inertia with KDL's own frame transform. links: the child link of each segment, in
// order (segment k + 1 of JntToCart ends at links[k]); link_2dof is segment 10, the tool link.
inline KDL::Chain kdl_console_chain(const urdf::ModelInterface& model,
                                    std::vector<std::string>& links) {
  std::vector<urdf::JointConstSharedPtr> path;
  for (auto link = model.getLink("link_gear_1"); link->parent_joint; link = link->getParent()) {
    path.push_back(link->parent_joint);
  }
  std::reverse(path.begin(), path.end());
  KDL::Chain chain;
  for (const auto& j : path) {
    const auto child = model.getLink(j->child_link_name);
    const KDL::Frame F = to_kdl(j->parent_to_joint_origin_transform);
    KDL::RigidBodyInertia I = to_kdl(child->inertial);
    if (child->name == "link_2dof") {
      const auto gear2 = model.getJoint("gear_2_joint");
      I = I + to_kdl(gear2->parent_to_joint_origin_transform) *
                  to_kdl(model.getLink("link_gear_2")->inertial);
    }
    const bool locked = j->name == "gear_1_joint";
    chain.addSegment(KDL::Segment(child->name, kdl_joint(*j, F, locked), F, I));
    links.push_back(child->name);
  }
  return chain;
}

}  // namespace openmaster::test
