#pragma once
// Kinematic/dynamic serial chain (DESIGN.md §2 "model"): an immutable Chain plus a preallocated
// Workspace; calls like gravity(chain, ws, q, tau) never allocate (STYLE.md item 1).
// Frames: B = chain base (the URDF base link), L_i = link frame i, T = configured tool point.
// Units: SI. Middleware types (urdfdom) never appear here; they are converted in the loader.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/se3.hpp"

namespace openmaster::model {

using core::Mat3;
using core::Pose;
using core::Vec3;
using VectorX = Eigen::VectorXd;
using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic>;  // rows: linear (3), angular (3)

// Setup error of the model part (bad URDF, unknown link or joint, bad options). The message
// names the source (file) and the offending element.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class JointType { kRevolute, kPrismatic };

// One moving joint and the rigid body it carries (locked/fixed joints are folded into the parent).
struct Joint {
  std::string name;
  JointType type = JointType::kRevolute;
  Pose X_PJ = Pose::Identity();     // joint frame in the previous moving body's frame at q = 0
  Vec3 axis = Vec3::UnitZ();        // unit axis in the joint frame
  double lower = 0.0, upper = 0.0;  // position limits, rad or m
  double velocity_limit = 0.0;      // rad/s or m/s
  double effort_limit = 0.0;        // N·m or N
  double damping = 0.0;             // N·m·s/rad (URDF <dynamics>)
  double friction = 0.0;            // N·m (URDF <dynamics>)
  // Inertia of the body moved by this joint (including every body fixed to it), in the joint frame.
  double mass = 0.0;            // kg
  Vec3 com = Vec3::Zero();      // m, in the joint frame
  Mat3 inertia = Mat3::Zero();  // kg·m², about the COM, joint-frame axes
};

// Joint origin X_PJ from modified (Craig) DH parameters, joint axis = local z:
// X_PJ = RotX(alpha) · TransX(a) · RotZ(theta_offset) · TransZ(d). m, rad.
Pose modified_dh(double a, double d, double alpha, double theta_offset = 0.0);

// A named frame rigidly attached to one body (every URDF link of the chain, after folding).
struct LinkFrame {
  std::string name;
  int body = -1;                 // index of the moving joint whose body carries it; −1 = base
  Pose X_JL = Pose::Identity();  // link frame in that joint frame (or in B for the base)
};

struct ChainOptions {
  std::string base_link;  // empty: the URDF root link
  // Link that carries the tool point; empty: the child link of the last moving joint. Moving
  // joints beyond the tip are an error (lock them). Links fixed to the last body are folded in.
  std::string tip_link;
  // Treated as fixed at their zero position (any joint type), folded into the parent body.
  std::vector<std::string> locked_joints;
  // Inertials of these links are scaled by mass_scale (e.g. the distal module: 207 g measured vs
  // 203 g in the URDF → 1.0197). Mass and inertia scale together; COM unchanged.
  std::vector<std::string> scaled_links;
  double mass_scale = 1.0;
  Pose X_tip_tool = Pose::Identity();      // tool point in the tip link frame
  Vec3 gravity_B = Vec3(0.0, 0.0, -9.81);  // gravity in the base frame, m/s²
};

class Chain {
 public:
  static Chain from_urdf_file(const std::string& path, const ChainOptions& options = {});
  static Chain from_urdf_string(const std::string& xml, const ChainOptions& options = {},
                                const std::string& source = "<string>");
  // Programmatic construction (e.g. the FR3 from modified-DH facts). joints[0].X_PJ is given in
  // the frame X_B_first (the first joint frame is X_B_first · joints[0].X_PJ); X_tip_tool is
  // given in the last joint's frame. Throws ModelError on an empty chain, a zero axis, a
  // negative mass or lower > upper.
  Chain(std::vector<Joint> joints, Pose X_tip_tool, Vec3 gravity_B,
        Pose X_B_first = Pose::Identity());

  [[nodiscard]] int dof() const { return static_cast<int>(joints_.size()); }
  [[nodiscard]] const std::vector<Joint>& joints() const { return joints_; }
  [[nodiscard]] const Joint& joint(int i) const { return joints_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] int joint_index(const std::string& name) const;  // −1 if absent
  [[nodiscard]] const Pose& X_tip_tool() const { return X_tip_tool_; }
  // Tool point in the last joint's frame (X_J_tip · X_tip_tool).
  [[nodiscard]] const Pose& X_last_tool() const { return X_last_tool_; }
  [[nodiscard]] const std::string& tip_link() const { return tip_link_; }
  [[nodiscard]] const Vec3& gravity_B() const { return gravity_B_; }
  // Mass of the base link and everything fixed to it (not moved by any joint), kg.
  [[nodiscard]] double base_mass() const { return base_mass_; }
  // Mass of the moving bodies, kg.
  [[nodiscard]] double moving_mass() const;
  // Every link frame of the chain (URDF links; for a programmatic chain the joint names).
  [[nodiscard]] const std::vector<LinkFrame>& link_frames() const { return frames_; }
  // Index into link_frames(), −1 if absent.
  [[nodiscard]] int frame_index(const std::string& link_name) const;

 private:
  Chain() = default;
  void validate(const std::string& source) const;
  std::vector<Joint> joints_;
  std::vector<LinkFrame> frames_;
  Pose X_tip_tool_ = Pose::Identity();
  Pose X_last_tool_ = Pose::Identity();
  std::string tip_link_;
  Vec3 gravity_B_ = Vec3(0.0, 0.0, -9.81);
  double base_mass_ = 0.0;
};

// Preallocated scratch for one chain; one per thread that calls the algorithms.
struct Workspace {
  explicit Workspace(const Chain& chain);
  std::vector<Pose> X_BJ;  // joint frames in B after forward_kinematics (size dof), at q
  Pose X_BT = Pose::Identity();
  // RNEA scratch, sized dof, all in B: force and moment (about the joint origin) that joint i
  // transmits to its body, and the body's COM.
  std::vector<Vec3> f, n, com_B;
};

// X_BJ for every joint and X_BT for the tool point. No allocation.
void forward_kinematics(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q);
// Tool pose X_BT (runs forward_kinematics).
const Pose& tool_pose(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q);
// Geometric Jacobian of the tool point in B: [v; ω] = J q̇. J must be 6×dof. No allocation.
void tool_jacobian(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q,
                   Jacobian& J);
// Pose in B of a link frame (index from Chain::frame_index) after forward_kinematics.
Pose frame_pose(const Chain& chain, const Workspace& ws, int frame);
// Gravity torque g(q) (RNEA with q̇ = q̈ = 0): the joint torques that hold the chain static.
// tau must have size dof. No allocation.
void gravity(const Chain& chain, Workspace& ws, const Eigen::Ref<const VectorX>& q, VectorX& tau);

}  // namespace openmaster::model
