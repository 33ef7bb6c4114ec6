// Chain construction checks and the per-cycle algorithms (FK, Jacobian, gravity by RNEA).
// Every algorithm works on the preallocated Workspace and allocates nothing.

#include "model/chain.hpp"

#include <cassert>
#include <cmath>
#include <utility>

namespace openmaster::model {

namespace {

// Motion of a joint at position q, in its own frame.
Pose joint_motion(const Joint& j, double q) {
  Pose X = Pose::Identity();
  if (j.type == JointType::kRevolute) {
    X.linear() = Eigen::AngleAxisd(q, j.axis).toRotationMatrix();
  } else {
    X.translation() = j.axis * q;
  }
  return X;
}

}  // namespace

Pose modified_dh(double a, double d, double alpha, double theta_offset) {
  Pose X = Pose::Identity();
  X.rotate(Eigen::AngleAxisd(alpha, Vec3::UnitX()));
  X.translate(Vec3(a, 0.0, 0.0));
  X.rotate(Eigen::AngleAxisd(theta_offset, Vec3::UnitZ()));
  X.translate(Vec3(0.0, 0.0, d));
  return X;
}

Chain::Chain(std::vector<Joint> joints, Pose X_tip_tool, Vec3 gravity_B, Pose X_B_first)
    : joints_(std::move(joints)),
      X_tip_tool_(X_tip_tool),
      X_last_tool_(X_tip_tool),
      gravity_B_(gravity_B) {
  if (joints_.empty()) throw ModelError("model: a chain needs at least one moving joint");
  joints_.front().X_PJ = X_B_first * joints_.front().X_PJ;
  for (auto& j : joints_) {
    const double norm = j.axis.norm();
    if (!(norm > 0.0)) throw ModelError("model: joint '" + j.name + "' has a zero axis");
    j.axis /= norm;
  }
  frames_.reserve(joints_.size());
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    frames_.push_back(LinkFrame{joints_[i].name, static_cast<int>(i), Pose::Identity()});
  }
  tip_link_ = joints_.back().name;
  validate("model");
}

void Chain::validate(const std::string& source) const {
  for (const auto& j : joints_) {
    if (!(j.mass >= 0.0) || !std::isfinite(j.mass)) {
      throw ModelError(source + ": joint '" + j.name + "' carries a negative or non-finite mass");
    }
    if (j.lower > j.upper) {
      throw ModelError(source + ": joint '" + j.name + "' has lower limit > upper limit");
    }
    if (!j.X_PJ.matrix().allFinite() || !j.com.allFinite() || !j.inertia.allFinite()) {
      throw ModelError(source + ": joint '" + j.name + "' has a non-finite origin or inertial");
    }
  }
  if (!gravity_B_.allFinite()) throw ModelError(source + ": gravity is not finite");
}

int Chain::joint_index(const std::string& name) const {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    if (joints_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int Chain::frame_index(const std::string& link_name) const {
  for (std::size_t i = 0; i < frames_.size(); ++i) {
    if (frames_[i].name == link_name) return static_cast<int>(i);
  }
  return -1;
}

double Chain::moving_mass() const {
  double m = 0.0;
  for (const auto& j : joints_) m += j.mass;
  return m;
}

Workspace::Workspace(const Chain& chain)
    : X_BJ(static_cast<std::size_t>(chain.dof()), Pose::Identity()),
      f(static_cast<std::size_t>(chain.dof()), Vec3::Zero()),
      n(static_cast<std::size_t>(chain.dof()), Vec3::Zero()),
      com_B(static_cast<std::size_t>(chain.dof()), Vec3::Zero()) {}

void forward_kinematics(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q) {
  assert(q.size() == chain.dof());
  assert(static_cast<int>(ws.X_BJ.size()) == chain.dof());
  const auto& joints = chain.joints();
  Pose X_BP = Pose::Identity();
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const Joint& j = joints[i];
    ws.X_BJ[i] = X_BP * j.X_PJ * joint_motion(j, q[static_cast<Eigen::Index>(i)]);
    X_BP = ws.X_BJ[i];
  }
  ws.X_BT = X_BP * chain.X_last_tool();
}

const Pose& tool_pose(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q) {
  forward_kinematics(chain, ws, q);
  return ws.X_BT;
}

Pose frame_pose(const Chain& chain, const Workspace& ws, int frame) {
  const LinkFrame& lf = chain.link_frames()[static_cast<std::size_t>(frame)];
  if (lf.body < 0) return lf.X_JL;
  return ws.X_BJ[static_cast<std::size_t>(lf.body)] * lf.X_JL;
}

void tool_jacobian(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q,
                   Jacobian& J) {
  assert(J.cols() == chain.dof());
  forward_kinematics(chain, ws, q);
  const Vec3 p_T = ws.X_BT.translation();
  const auto& joints = chain.joints();
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const Pose& X = ws.X_BJ[i];
    const Vec3 z = X.linear() * joints[i].axis;
    const auto c = static_cast<Eigen::Index>(i);
    if (joints[i].type == JointType::kRevolute) {
      J.block<3, 1>(0, c) = z.cross(p_T - X.translation());
      J.block<3, 1>(3, c) = z;
    } else {
      J.block<3, 1>(0, c) = z;
      J.block<3, 1>(3, c).setZero();
    }
  }
}

// Recursive Newton–Euler with q̇ = q̈ = 0. Forward pass: the only acceleration is the base's
// fictitious −g, so every body has linear acceleration −g and no angular velocity or
// acceleration; the body force is m·(−g) at its COM. Backward pass: joint i transmits
// f_i = m_i(−g) + f_{i+1} and, about its origin p_i,
// n_i = (c_i − p_i) × m_i(−g) + n_{i+1} + (p_{i+1} − p_i) × f_{i+1}; τ_i = z_i·n_i (revolute)
// or z_i·f_i (prismatic). Everything in B.
void gravity(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q, VectorX& tau) {
  assert(tau.size() == chain.dof());
  forward_kinematics(chain, ws, q);
  const auto& joints = chain.joints();
  const Vec3 a = -chain.gravity_B();
  for (std::size_t k = joints.size(); k-- > 0;) {
    const Joint& j = joints[k];
    const Pose& X = ws.X_BJ[k];
    const Vec3 p = X.translation();
    ws.com_B[k] = X * j.com;
    const Vec3 f_body = j.mass * a;
    ws.f[k] = f_body;
    ws.n[k] = (ws.com_B[k] - p).cross(f_body);
    if (k + 1 < joints.size()) {
      ws.f[k] += ws.f[k + 1];
      ws.n[k] += ws.n[k + 1] + (ws.X_BJ[k + 1].translation() - p).cross(ws.f[k + 1]);
    }
    const Vec3 z = X.linear() * j.axis;
    tau[static_cast<Eigen::Index>(k)] =
        j.type == JointType::kRevolute ? z.dot(ws.n[k]) : z.dot(ws.f[k]);
  }
}

}  // namespace openmaster::model
