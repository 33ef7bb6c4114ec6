#include "sim/leader_world.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "core/units.hpp"
#include "sim/scheduler.hpp"

namespace openmaster::sim {
namespace {

constexpr const char* kArmPrefix[kRigArms] = {"R_", "L_"};

core::Mat3 rpy_to_matrix(const std::array<double, 3>& rpy) {
  return (Eigen::AngleAxisd(rpy[2], core::Vec3::UnitZ()) *
          Eigen::AngleAxisd(rpy[1], core::Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy[0], core::Vec3::UnitX()))
      .toRotationMatrix();
}

Pose make_pose_xyz_rpy(const std::array<double, 3>& xyz, const std::array<double, 3>& rpy) {
  Pose X = Pose::Identity();
  X.linear() = rpy_to_matrix(rpy);
  X.translation() = core::Vec3(xyz[0], xyz[1], xyz[2]);
  return X;
}

void append(std::string& s, const char* fmt, auto... args) {
  char buf[512];
  const int n = std::snprintf(buf, sizeof(buf), fmt, args...);
  if (n > 0) s.append(buf, static_cast<std::size_t>(std::min<int>(n, sizeof(buf) - 1)));
}

void append_pose(std::string& s, const Pose& X) {
  const core::Quat q(X.rotation());
  append(s, " pos=\"%.17g %.17g %.17g\" quat=\"%.17g %.17g %.17g %.17g\"", X.translation().x(),
         X.translation().y(), X.translation().z(), q.w(), q.x(), q.y(), q.z());
}

// Adds a point mass at p (joint frame) to a body's mass, COM and inertia (about the new COM).
void add_point_mass(model::Joint& j, double mass, const core::Vec3& p) {
  if (mass <= 0.0) return;
  const double m0 = j.mass;
  const double m1 = m0 + mass;
  const core::Vec3 c1 = (m0 * j.com + mass * p) / m1;
  auto shift = [](double m, const core::Vec3& r) {
    return core::Mat3(m * (r.squaredNorm() * core::Mat3::Identity() - r * r.transpose()));
  };
  j.inertia = j.inertia + shift(m0, j.com - c1) + shift(mass, p - c1);
  j.mass = m1;
  j.com = c1;
}

}  // namespace

model::Chain perturb_chain(const model::Chain& nominal, const RigTruthConfig& truth, uint64_t seed,
                           double* payload_kg_out) {
  Rng rng(seed);
  std::vector<model::Joint> joints = nominal.joints();
  for (model::Joint& j : joints) {
    j.mass *= 1.0 + rng.uniform(-truth.mass_error_frac, truth.mass_error_frac);
    for (int k = 0; k < 3; ++k) j.com[k] += rng.uniform(-truth.com_error_m, truth.com_error_m);
    j.inertia *= 1.0 + rng.uniform(-truth.inertia_error_frac, truth.inertia_error_frac);
  }
  const double payload = std::max(
      0.0, truth.payload_kg + rng.uniform(-truth.payload_error_kg, truth.payload_error_kg));
  if (!joints.empty()) {
    // T is given in the tip link frame, which is the last joint's frame.
    add_point_mass(joints.back(), payload, nominal.X_tip_tool().translation());
  }
  if (payload_kg_out != nullptr) *payload_kg_out = payload;
  return model::Chain(std::move(joints), nominal.X_tip_tool(), nominal.gravity_B());
}

LeaderWorld::LeaderWorld(const LeaderWorldConfig& config, const std::string& source_dir)
    : config_(config) {
  if (!(config.physics_rate_hz >= 500.0 && config.physics_rate_hz <= 4000.0)) {
    throw std::invalid_argument("leader world: physics_rate_hz must be in [500, 4000] Hz, got " +
                                std::to_string(config.physics_rate_hz));
  }
  dt_s_ = 1.0 / config.physics_rate_hz;
  std::filesystem::path urdf(config.chain.urdf);
  if (urdf.is_relative()) urdf = std::filesystem::path(source_dir) / urdf;
  nominal_ = std::make_unique<model::Chain>(
      model::Chain::from_urdf_file(urdf.string(), config.chain.chain_options()));
  if (nominal_->dof() != kRigArmDof) {
    throw std::runtime_error("leader world: " + urdf.string() + " with tip '" +
                             config.chain.tip_link + "' has " + std::to_string(nominal_->dof()) +
                             " moving joints, expected " + std::to_string(kRigArmDof));
  }
  const auto& t = config.truth;
  if (!(t.drive_scale_range[0] > 0.0 && t.drive_scale_range[1] >= t.drive_scale_range[0])) {
    throw std::invalid_argument("leader world: truth.drive_scale_range must be 0 < lo <= hi");
  }
  Rng rng(t.seed);
  for (int a = 0; a < kRigArms; ++a) {
    const uint64_t arm_seed = rng.next_u64();
    truth_[idx(a)] = std::make_unique<model::Chain>(perturb_chain(*nominal_, t, arm_seed));
    for (double& s : drive_scale_[idx(a)]) {
      s = rng.uniform(t.drive_scale_range[0], t.drive_scale_range[1]);
    }
    X_WB_[idx(a)] =
        make_pose_xyz_rpy(config.arms[idx(a)].base_xyz_m, config.arms[idx(a)].base_rpy_rad);
  }

  // MJCF from the true chains.
  const core::Vec3 g_W = X_WB_[0].linear() * nominal_->gravity_B();
  std::string& s = mjcf_;
  s = "<mujoco model=\"openmaster_leader_rig\">\n";
  s += "  <compiler angle=\"radian\" inertiafromgeom=\"false\" balanceinertia=\"false\"/>\n";
  append(s,
         "  <option timestep=\"%.17g\" gravity=\"%.17g %.17g %.17g\" integrator=\"Euler\">\n"
         "    <flag contact=\"disable\"/>\n  </option>\n",
         dt_s_, g_W.x(), g_W.y(), g_W.z());
  s += "  <worldbody>\n";
  for (int a = 0; a < kRigArms; ++a) {
    const char* pre = kArmPrefix[a];
    append(s, "    <body name=\"%sbase\"", pre);
    append_pose(s, X_WB_[idx(a)]);
    s += ">\n";
    const model::Chain& c = *truth_[idx(a)];
    for (int i = 0; i < c.dof(); ++i) {
      const model::Joint& j = c.joint(i);
      append(s, "%*s<body name=\"%sb%d\"", 6 + 2 * i, "", pre, i + 1);
      append_pose(s, j.X_PJ);
      s += ">\n";
      append(s,
             "%*s<inertial pos=\"%.17g %.17g %.17g\" mass=\"%.17g\" "
             "fullinertia=\"%.17g %.17g %.17g %.17g %.17g %.17g\"/>\n",
             8 + 2 * i, "", j.com.x(), j.com.y(), j.com.z(), j.mass, j.inertia(0, 0),
             j.inertia(1, 1), j.inertia(2, 2), j.inertia(0, 1), j.inertia(0, 2), j.inertia(1, 2));
      double damping = 0, friction = 0, armature = 0;
      if (i < 6) {
        damping = t.joint_damping_nms[static_cast<std::size_t>(i)];
        friction = t.joint_friction_nm[static_cast<std::size_t>(i)];
        armature = t.joint_armature_kgm2[static_cast<std::size_t>(i)];
      } else {
        damping = t.wrist_viscous_nms[static_cast<std::size_t>(i - 6)];
        friction = t.wrist_stiction_nm[static_cast<std::size_t>(i - 6)];
        armature = t.wrist_armature_kgm2[static_cast<std::size_t>(i - 6)];
      }
      append(s,
             "%*s<joint name=\"%sq%d\" type=\"hinge\" axis=\"%.17g %.17g %.17g\" limited=\"true\" "
             "range=\"%.17g %.17g\" damping=\"%.17g\" frictionloss=\"%.17g\" armature=\"%.17g\" "
             "solreffriction=\"0.004 1\" solimpfriction=\"0.998 0.999 0.001 0.5 2\"/>\n",
             8 + 2 * i, "", pre, i + 1, j.axis.x(), j.axis.y(), j.axis.z(), j.lower, j.upper,
             damping, friction, armature);
    }
    append(s, "%*s<site name=\"%stool\"", 6 + 2 * c.dof(), "", pre);
    append_pose(s, c.X_tip_tool());
    s += "/>\n";
    for (int i = c.dof(); i >= 1; --i) append(s, "%*s</body>\n", 4 + 2 * i, "");
    s += "    </body>\n";
  }
  s += "  </worldbody>\n</mujoco>\n";

  char error[1000] = "";
  auto vfs = std::make_unique<mjVFS>();  // large: keep it off the stack
  mj_defaultVFS(vfs.get());
  const char* fname = "leader_rig.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), fname, static_cast<int>(s.size())) != 0) {
    mj_deleteVFS(vfs.get());
    throw std::runtime_error("leader world: cannot create MuJoCo VFS file");
  }
  const int fi = mj_findFileVFS(vfs.get(), fname);
  std::copy(s.begin(), s.end(), static_cast<char*>(vfs->filedata[fi]));
  m_ = mj_loadXML(fname, vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (m_ == nullptr) {
    throw std::runtime_error(std::string("leader world: MuJoCo rejected the generated MJCF from ") +
                             urdf.string() + ": " + error);
  }
  d_ = mj_makeData(m_);
  for (int a = 0; a < kRigArms; ++a) {
    for (int i = 0; i < kRigArmDof; ++i) {
      const std::string jn = std::string(kArmPrefix[a]) + "q" + std::to_string(i + 1);
      const int jid = mj_name2id(m_, mjOBJ_JOINT, jn.c_str());
      if (jid < 0) throw std::runtime_error("leader world: joint " + jn + " missing");
      qadr_[idx(a)][static_cast<std::size_t>(i)] = m_->jnt_qposadr[jid];
      dadr_[idx(a)][static_cast<std::size_t>(i)] = m_->jnt_dofadr[jid];
    }
    const std::string bn = std::string(kArmPrefix[a]) + "b" + std::to_string(kRigArmDof);
    handle_body_[idx(a)] = mj_name2id(m_, mjOBJ_BODY, bn.c_str());
    const std::string sn = std::string(kArmPrefix[a]) + "tool";
    tool_site_[idx(a)] = mj_name2id(m_, mjOBJ_SITE, sn.c_str());
    for (auto& motor : motors_[idx(a)]) motor = WristMotorModel(config.wrist_motor);
  }
  reset();
}

LeaderWorld::~LeaderWorld() {
  if (d_ != nullptr) mj_deleteData(d_);
  if (m_ != nullptr) mj_deleteModel(m_);
}

void LeaderWorld::reset() {
  mj_resetData(m_, d_);
  for (int a = 0; a < kRigArms; ++a) {
    for (int i = 0; i < kRigArmDof; ++i) {
      d_->qpos[qadr_[idx(a)][static_cast<std::size_t>(i)]] =
          config_.arms[idx(a)].q0_rad[static_cast<std::size_t>(i)];
    }
    for (auto& motor : motors_[idx(a)]) motor.reset();
    command_[idx(a)] = devices::MitCommand{};
    drive_out_[idx(a)] = DriveOutput{};
    wrench_[idx(a)] = {};
    hand_tau_[idx(a)] = {};
    enabled_[idx(a)] = true;
  }
  steps_ = 0;
  mj_forward(m_, d_);
  position_stage_fresh_ = false;
}

double LeaderWorld::time_s() const { return d_->time; }

RigVector LeaderWorld::q(int arm) const {
  RigVector out{};
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = d_->qpos[qadr_[idx(arm)][i]];
  return out;
}

RigVector LeaderWorld::qd(int arm) const {
  RigVector out{};
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = d_->qvel[dadr_[idx(arm)][i]];
  return out;
}

void LeaderWorld::set_state(int arm, const RigVector& q, const RigVector& qd) {
  for (std::size_t i = 0; i < q.size(); ++i) {
    d_->qpos[qadr_[idx(arm)][i]] = q[i];
    d_->qvel[dadr_[idx(arm)][i]] = qd[i];
  }
  mj_forward(m_, d_);
  position_stage_fresh_ = false;
}

Pose LeaderWorld::X_WT(int arm) const {
  const int sid = tool_site_[idx(arm)];
  Pose X = Pose::Identity();
  const double* R = d_->site_xmat + 9 * sid;
  X.linear() << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
  X.translation() =
      core::Vec3(d_->site_xpos[3 * sid], d_->site_xpos[3 * sid + 1], d_->site_xpos[3 * sid + 2]);
  return X;
}

core::Vec6 LeaderWorld::V_WT(int arm) const {
  mjtNum res[6];
  mj_objectVelocity(m_, d_, mjOBJ_SITE, tool_site_[idx(arm)], res, 0);
  core::Vec6 V;
  V << res[3], res[4], res[5], res[0], res[1], res[2];
  return V;
}

void LeaderWorld::set_mit_command(int arm, const devices::MitCommand& command) noexcept {
  command_[idx(arm)] = command;
}

void LeaderWorld::set_drives_enabled(int arm, bool enabled) noexcept {
  enabled_[idx(arm)] = enabled;
}

void LeaderWorld::set_handle_wrench(int arm, const core::Vec3& f_W, const core::Vec3& tau_W,
                                    const core::Vec3& p_W) noexcept {
  const int b = handle_body_[idx(arm)];
  const core::Vec3 com(d_->xipos[3 * b], d_->xipos[3 * b + 1], d_->xipos[3 * b + 2]);
  const core::Vec3 tau_com = tau_W + (p_W - com).cross(f_W);
  auto& w = wrench_[idx(arm)];
  for (int k = 0; k < 3; ++k) {
    w[static_cast<std::size_t>(k)] = f_W[k];
    w[static_cast<std::size_t>(k + 3)] = tau_com[k];
  }
}

void LeaderWorld::step() {
  if (!position_stage_fresh_) position_stage();
  const auto& t = config_.truth;
  for (int a = 0; a < kRigArms; ++a) {
    const auto& qa = qadr_[idx(a)];
    const auto& da = dadr_[idx(a)];
    const auto& c = command_[idx(a)];
    auto& out = drive_out_[idx(a)];
    for (std::size_t j = 0; j < 6; ++j) {
      const double q = d_->qpos[qa[j]];
      const double qd = d_->qvel[da[j]];
      double tau =
          c.kp[j] * (c.p_des_rad[j] - q) + c.kd[j] * (c.v_des_rad_s[j] - qd) + c.tau_ff_nm[j];
      if (!std::isfinite(tau) || !enabled_[idx(a)]) tau = 0.0;
      tau = std::clamp(tau, -t.effort_limit_nm[j], t.effort_limit_nm[j]);
      out.tau_cmd_nm[j] = tau;
      out.tau_applied_nm[j] = drive_scale_[idx(a)][j] * tau;
      d_->qfrc_applied[da[j]] = out.tau_applied_nm[j] + hand_tau_[idx(a)][j];
    }
    for (std::size_t w = 0; w < kWristAxes; ++w) {
      WristMotorModel& motor = motors_[idx(a)][w];
      const int dof = da[6 + w];
      d_->qfrc_applied[dof] = t.wrist_motor_sign[w] * motor.torque_nm();
      motor.step(dt_s_);
    }
    const int b = handle_body_[idx(a)];
    for (std::size_t k = 0; k < 6; ++k)
      d_->xfrc_applied[6 * b + static_cast<int>(k)] = wrench_[idx(a)][k];
  }
  mj_step2(m_, d_);
  // The new state's position and velocity stages at once: readers at t + dt see a consistent
  // tool pose and velocity, and the next step starts from them (mj_step1 + mj_step2 = mj_step,
  // with the kinematics computed once per step instead of twice).
  position_stage();
  ++steps_;
}

void LeaderWorld::position_stage() {
  // The wrist's friction for the coming step: stiction below the stick speed, else Coulomb.
  const auto& t = config_.truth;
  for (int a = 0; a < kRigArms; ++a) {
    for (std::size_t w = 0; w < kWristAxes; ++w) {
      const int dof = dadr_[idx(a)][6 + w];
      m_->dof_frictionloss[dof] = std::abs(d_->qvel[dof]) < t.wrist_stick_velocity_rad_s
                                      ? t.wrist_stiction_nm[w]
                                      : t.wrist_coulomb_nm[w];
    }
  }
  mj_step1(m_, d_);
  position_stage_fresh_ = true;
}

RigVector LeaderWorld::true_gravity(int arm) const {
  const model::Chain& c = *truth_[idx(arm)];
  model::Workspace ws(c);
  model::VectorX qv(kRigArmDof), tau(kRigArmDof);
  const RigVector qa = q(arm);
  for (int i = 0; i < kRigArmDof; ++i) qv[i] = qa[static_cast<std::size_t>(i)];
  model::gravity(c, ws, qv, tau);
  RigVector out{};
  for (int i = 0; i < kRigArmDof; ++i) out[static_cast<std::size_t>(i)] = tau[i];
  return out;
}

}  // namespace openmaster::sim
