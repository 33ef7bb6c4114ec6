// URDF → Chain. urdfdom parses the file; the loader walks from the base link along the single
// path of moving joints, folding fixed and locked joints (and the links they carry) into the
// moving body before them: transforms are composed and inertias combined about the common COM
// (parallel-axis theorem). urdfdom types stay in this file.

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>

#include "model/chain.hpp"

namespace openmaster::model {

namespace {

Pose to_pose(const urdf::Pose& p) {
  double x = 0.0, y = 0.0, z = 0.0, w = 1.0;
  p.rotation.getQuaternion(x, y, z, w);
  Pose X = Pose::Identity();
  X.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  X.translation() = Vec3(p.position.x, p.position.y, p.position.z);
  return X;
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// Accumulates rigid-body inertials expressed in one body frame.
struct InertiaSum {
  struct Part {
    double mass;
    Vec3 com;
    Mat3 inertia;  // about com, body axes
  };
  std::vector<Part> parts;

  void add(const urdf::Inertial& in, const Pose& X_body_link, double scale) {
    const Pose X_bI = X_body_link * to_pose(in.origin);
    Mat3 I_I;
    I_I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    const Mat3 R = X_bI.linear();
    parts.push_back(Part{in.mass * scale, X_bI.translation(), scale * (R * I_I * R.transpose())});
  }

  void result(double& mass, Vec3& com, Mat3& inertia) const {
    mass = 0.0;
    Vec3 first = Vec3::Zero();
    for (const auto& p : parts) {
      mass += p.mass;
      first += p.mass * p.com;
    }
    com = mass > 0.0 ? Vec3(first / mass) : Vec3::Zero();
    inertia.setZero();
    for (const auto& p : parts) {
      const Vec3 d = p.com - com;
      inertia += p.inertia + p.mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
    }
  }
};

const char* type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

}  // namespace

Chain Chain::from_urdf_file(const std::string& path, const ChainOptions& options) {
  std::ifstream in(path);
  if (!in) throw ModelError(path + ": cannot open URDF file");
  std::stringstream text;
  text << in.rdbuf();
  return from_urdf_string(text.str(), options, path);
}

Chain Chain::from_urdf_string(const std::string& xml, const ChainOptions& options,
                              const std::string& source) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  if (!model) throw ModelError(source + ": not a valid URDF (urdfdom could not parse it)");

  if (!(options.mass_scale > 0.0) || !std::isfinite(options.mass_scale)) {
    throw ModelError(source + ": mass_scale must be a positive number, got " +
                     std::to_string(options.mass_scale));
  }
  for (const auto& name : options.locked_joints) {
    if (!model->getJoint(name)) throw ModelError(source + ": unknown locked joint '" + name + "'");
  }
  for (const auto& name : options.scaled_links) {
    if (!model->getLink(name)) throw ModelError(source + ": unknown scaled link '" + name + "'");
  }
  urdf::LinkConstSharedPtr base =
      options.base_link.empty() ? model->getRoot() : model->getLink(options.base_link);
  if (!base) throw ModelError(source + ": unknown base link '" + options.base_link + "'");
  if (!options.tip_link.empty() && !model->getLink(options.tip_link)) {
    throw ModelError(source + ": unknown tip link '" + options.tip_link + "'");
  }

  Chain chain;
  chain.gravity_B_ = options.gravity_B;
  chain.X_tip_tool_ = options.X_tip_tool;

  // Walk rigid groups: a group is the set of links joined by fixed/locked joints to the first
  // link of a moving body (or to the base). body = −1 for the base group.
  urdf::LinkConstSharedPtr group_root = base;
  int body = -1;
  bool tip_found = false;
  Pose X_J_tip = Pose::Identity();
  std::string tip_name;
  while (true) {
    std::vector<std::pair<urdf::LinkConstSharedPtr, Pose>> stack{{group_root, Pose::Identity()}};
    std::vector<std::pair<urdf::JointConstSharedPtr, Pose>> moving;  // joint, X_body_jointframe
    InertiaSum inertia;
    bool tip_here = false;
    while (!stack.empty()) {
      auto [link, X_bL] = stack.back();
      stack.pop_back();
      chain.frames_.push_back(LinkFrame{link->name, body, X_bL});
      const bool scaled = contains(options.scaled_links, link->name);
      if (link->inertial) inertia.add(*link->inertial, X_bL, scaled ? options.mass_scale : 1.0);
      if (options.tip_link == link->name) {
        tip_here = true;
        X_J_tip = X_bL;
        tip_name = link->name;
      }
      for (const auto& joint : link->child_joints) {
        const Pose X_bJ = X_bL * to_pose(joint->parent_to_joint_origin_transform);
        const urdf::LinkConstSharedPtr child = model->getLink(joint->child_link_name);
        if (joint->type == urdf::Joint::FIXED || contains(options.locked_joints, joint->name)) {
          stack.emplace_back(child, X_bJ);
        } else if (joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::CONTINUOUS ||
                   joint->type == urdf::Joint::PRISMATIC) {
          moving.emplace_back(joint, X_bJ);
        } else {
          throw ModelError(source + ": joint '" + joint->name + "' is " + type_name(joint->type) +
                           "; a moving joint must be revolute, continuous or prismatic "
                           "(or list it in locked_joints)");
        }
      }
    }
    double mass = 0.0;
    Vec3 com = Vec3::Zero();
    Mat3 I = Mat3::Zero();
    inertia.result(mass, com, I);
    if (body < 0) {
      chain.base_mass_ = mass;
    } else {
      Joint& j = chain.joints_.back();
      j.mass = mass;
      j.com = com;
      j.inertia = I;
    }
    if (tip_here) {
      tip_found = true;
      if (!moving.empty()) {
        throw ModelError(source + ": moving joint '" + moving.front().first->name +
                         "' lies beyond tip link '" + options.tip_link +
                         "' (lock it or choose a more distal tip)");
      }
      break;
    }
    if (moving.empty()) break;
    if (moving.size() > 1) {
      throw ModelError(source + ": the chain branches at the body of link '" + group_root->name +
                       "' into moving joints '" + moving[0].first->name + "' and '" +
                       moving[1].first->name + "' (a chain is a single path: lock one of them)");
    }
    const auto& [uj, X_bJ] = moving.front();
    Joint j;
    j.name = uj->name;
    j.type = uj->type == urdf::Joint::PRISMATIC ? JointType::kPrismatic : JointType::kRevolute;
    j.X_PJ = X_bJ;
    j.axis = Vec3(uj->axis.x, uj->axis.y, uj->axis.z);
    if (!(j.axis.norm() > 0.0)) {
      throw ModelError(source + ": joint '" + j.name + "' has a zero axis");
    }
    j.axis.normalize();
    if (uj->type == urdf::Joint::CONTINUOUS) {
      j.lower = -std::numeric_limits<double>::infinity();
      j.upper = std::numeric_limits<double>::infinity();
    }
    if (uj->limits) {
      if (uj->type != urdf::Joint::CONTINUOUS) {
        j.lower = uj->limits->lower;
        j.upper = uj->limits->upper;
      }
      j.velocity_limit = uj->limits->velocity;
      j.effort_limit = uj->limits->effort;
    }
    if (uj->dynamics) {
      j.damping = uj->dynamics->damping;
      j.friction = uj->dynamics->friction;
    }
    chain.joints_.push_back(std::move(j));
    body = static_cast<int>(chain.joints_.size()) - 1;
    group_root = model->getLink(uj->child_link_name);
  }

  if (chain.joints_.empty()) {
    throw ModelError(source + ": no moving joint below base link '" + base->name + "'");
  }
  if (!options.tip_link.empty() && !tip_found) {
    throw ModelError(source + ": tip link '" + options.tip_link +
                     "' is not on the chain below base link '" + base->name + "'");
  }
  if (options.tip_link.empty()) {
    const std::string& last = chain.joints_.back().name;
    tip_name = model->getJoint(last)->child_link_name;
    X_J_tip = Pose::Identity();
  }
  chain.tip_link_ = tip_name;
  chain.X_last_tool_ = X_J_tip * options.X_tip_tool;
  chain.validate(source);
  return chain;
}

}  // namespace openmaster::model
