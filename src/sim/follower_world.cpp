// Simulated dual-FR3 follower on MuJoCo 2.2.2 (see follower_world.hpp for frames and servo law).
#include "sim/follower_world.hpp"

#include <mujoco/mujoco.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/practice_world.hpp"

namespace openmaster::sim {
namespace {

constexpr int kJ = fr3::kJoints;
using Mat3 = Eigen::Matrix3d;
using RowMat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

const char* prefix(int arm) { return arm == 0 ? "r_" : "l_"; }

int require_id(const mjModel* m, mjtObj type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::runtime_error("follower scene: missing element '" + name + "'");
  return id;
}

Vec3 vec(const mjtNum* p) { return {p[0], p[1], p[2]}; }
Mat3 mat(const mjtNum* r) { return Eigen::Map<const RowMat3>(r); }

// Per-arm indices into the MuJoCo model, resolved once at configure time.
struct ArmIds {
  std::array<int, kJ> qadr{};
  std::array<int, kJ> dadr{};
  std::array<int, kJ> act{};
  int link0 = -1;
  int instrument = -1;
  int site_flange = -1;
  int site_tip = -1;
  int ball_qadr = -1;
  int ball_dadr = -1;
  int slide_qadr = -1;
  int slide_dadr = -1;
  int port_body = -1;
  int weld = -1;
  int shaft_geom = -1;
};

struct ArmState {
  Fr3Vector start_q = Fr3Vector::Zero();
  Fr3Vector q_cmd = Fr3Vector::Zero();
  Fr3Vector qd_cmd = Fr3Vector::Zero();
  bool fault = false;
  Pose X_SF = Pose::Identity();
  Vec3 p_SP = Vec3::Zero();  // trocar pivot in S
  double s0 = 0.0;           // flange → sleeve origin along the shaft, m
};

}  // namespace

struct FollowerWorld::Impl {
  class Robot final : public follower::FollowerRobot {
   public:
    Robot(Impl* world, int arm) : world_(world), arm_(arm) {}
    bool read(follower::FollowerFeedback& out) noexcept override { return world_->read(arm_, out); }
    bool write(const Fr3Vector& q_cmd, const Fr3Vector& qd_cmd) noexcept override {
      return world_->write(arm_, q_cmd, qd_cmd);
    }
    // The practice scene's instrument: jaw 0 open … 1 closed → each jaw's angle from
    // jaw_open_max_rad to 0 (closed: pinching what is between); the wrist as commanded. The
    // bench scene's straight instrument has neither.
    void set_jaw(double jaw) noexcept override {
      if (!world_->practice || !std::isfinite(jaw)) return;
      InstrumentCommand c = world_->practice->command(arm_);
      c.jaw_rad =
          (1.0 - std::clamp(jaw, 0.0, 1.0)) * world_->config.practice.instrument.jaw_open_max_rad;
      world_->practice->set_command(arm_, c);
    }
    void set_instrument_wrist(const std::array<double, 2>& pitch_yaw_rad) noexcept override {
      if (!world_->practice || !std::isfinite(pitch_yaw_rad[0]) ||
          !std::isfinite(pitch_yaw_rad[1])) {
        return;
      }
      InstrumentCommand c = world_->practice->command(arm_);
      c.wrist_pitch_rad = pitch_yaw_rad[0];
      c.wrist_yaw_rad = pitch_yaw_rad[1];
      world_->practice->set_command(arm_, c);
    }

   private:
    Impl* world_;
    int arm_;
  };

  FollowerWorldConfig config;
  std::string xml;
  mjModel* m = nullptr;
  mjData* d = nullptr;
  std::array<ArmIds, kArms> ids;
  std::array<ArmState, kArms> arms;
  std::array<std::unique_ptr<Robot>, kArms> robots;
  std::unique_ptr<PracticeWorld> practice;  // the practice scene's drives and contacts
  int64_t steps = 0;
  int64_t timestep_ns = 0;
  mutable bool kinematics_fresh = false;
  // mj_step1 (position and velocity stages) has run on the current state: substep() runs it at
  // the end of each step, for the next one and for the queries in between (mj_step1 + mj_step2
  // = mj_step, the kinematics computed once per step instead of twice).
  bool stage1_fresh = false;
  // Per arm, of the last step (or reset): the port's force on the instrument (S) and the sum of
  // contact normal forces on the shaft, read before mj_step1 rebuilds the constraint rows.
  std::array<Vec3, kArms> last_port_force_S{};
  std::array<double, kArms> last_contact_force_n{};
  int bad_qacc_warnings = 0;

  ~Impl() {
    if (d != nullptr) mj_deleteData(d);
    if (m != nullptr) mj_deleteModel(m);
  }

  void load() {
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const char* name = "follower_scene.xml";
    if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
      throw std::runtime_error("follower scene: cannot create the in-memory MJCF file");
    }
    const int f = mj_findFileVFS(vfs.get(), name);
    std::memcpy(vfs->filedata[f], xml.data(), xml.size());
    std::array<char, 1024> err{};
    m = mj_loadXML(name, vfs.get(), err.data(), static_cast<int>(err.size()));
    mj_deleteVFS(vfs.get());
    if (m == nullptr) {
      throw std::runtime_error(std::string("follower scene: MuJoCo rejected the generated MJCF: ") +
                               err.data());
    }
    d = mj_makeData(m);
    if (d == nullptr) throw std::runtime_error("follower scene: mj_makeData failed");
    timestep_ns = std::llround(m->opt.timestep * 1e9);
  }

  void resolve() {
    for (int a = 0; a < kArms; ++a) {
      auto& id = ids[static_cast<std::size_t>(a)];
      const std::string p = prefix(a);
      for (int j = 0; j < kJ; ++j) {
        const int jid = require_id(m, mjOBJ_JOINT, p + "joint" + std::to_string(j + 1));
        id.qadr[static_cast<std::size_t>(j)] = m->jnt_qposadr[jid];
        id.dadr[static_cast<std::size_t>(j)] = m->jnt_dofadr[jid];
        id.act[static_cast<std::size_t>(j)] =
            require_id(m, mjOBJ_ACTUATOR, p + "servo" + std::to_string(j + 1));
      }
      id.link0 = require_id(m, mjOBJ_BODY, p + "link0");
      id.instrument = require_id(m, mjOBJ_BODY, p + "instrument");
      id.site_flange = require_id(m, mjOBJ_SITE, p + "flange");
      id.site_tip = require_id(m, mjOBJ_SITE, p + "tip");
      const int ball = require_id(m, mjOBJ_JOINT, p + "port_ball");
      const int slide = require_id(m, mjOBJ_JOINT, p + "port_slide");
      id.ball_qadr = m->jnt_qposadr[ball];
      id.ball_dadr = m->jnt_dofadr[ball];
      id.slide_qadr = m->jnt_qposadr[slide];
      id.slide_dadr = m->jnt_dofadr[slide];
      id.port_body = require_id(m, mjOBJ_BODY, p + "port");
      id.weld = require_id(m, mjOBJ_EQUALITY, p + "trocar_weld");
      id.shaft_geom = require_id(m, mjOBJ_GEOM, p + "shaft");

      auto& st = arms[static_cast<std::size_t>(a)];
      const auto& ac = config.arms[static_cast<std::size_t>(a)];
      st.p_SP = Vec3(ac.trocar_position_m[0], ac.trocar_position_m[1], ac.trocar_position_m[2]);
      st.s0 = config.instrument.shaft_length_m - ac.insertion_depth_m;
    }
    if (config.practice.enabled) {
      practice = std::make_unique<PracticeWorld>(config.practice);
      practice->resolve(m, {ids[0].instrument, ids[1].instrument});
    }
    mj_kinematics(m, d);
    for (int a = 0; a < kArms; ++a) {
      auto& st = arms[static_cast<std::size_t>(a)];
      const int b = ids[static_cast<std::size_t>(a)].link0;
      st.X_SF.linear() = mat(d->xmat + 9 * b);
      st.X_SF.translation() = vec(d->xpos + 3 * b);
    }
  }

  void ensure_kinematics() const {
    if (!kinematics_fresh) {
      mj_kinematics(m, d);
      kinematics_fresh = true;
    }
  }

  void set_arm_q(int a, const Fr3Vector& q) {
    const auto& id = ids[static_cast<std::size_t>(a)];
    for (int j = 0; j < kJ; ++j) {
      d->qpos[id.qadr[static_cast<std::size_t>(j)]] = q[j];
      d->qvel[id.dadr[static_cast<std::size_t>(j)]] = 0.0;
    }
    kinematics_fresh = false;
    stage1_fresh = false;
  }

  // Puts the trocar sleeve where the instrument is: ball = port-frame orientation of the
  // instrument, slide = position of the shaft point s0 past the flange, projected on the axis.
  void reseat_trocar(int a) {
    ensure_kinematics();
    const auto& id = ids[static_cast<std::size_t>(a)];
    const auto& st = arms[static_cast<std::size_t>(a)];
    const Mat3 R_SI = mat(d->xmat + 9 * id.instrument);
    const Vec3 p_SE = vec(d->xpos + 3 * id.instrument);
    const Vec3 u = R_SI.col(2);
    // The port body hangs from the world: its frame at ball = identity is body_quat.
    const Eigen::Quaterniond q_body0(
        m->body_quat[4 * id.port_body], m->body_quat[4 * id.port_body + 1],
        m->body_quat[4 * id.port_body + 2], m->body_quat[4 * id.port_body + 3]);
    Eigen::Quaterniond q_ball(q_body0.toRotationMatrix().transpose() * R_SI);
    q_ball.normalize();
    d->qpos[id.ball_qadr + 0] = q_ball.w();
    d->qpos[id.ball_qadr + 1] = q_ball.x();
    d->qpos[id.ball_qadr + 2] = q_ball.y();
    d->qpos[id.ball_qadr + 3] = q_ball.z();
    d->qpos[id.slide_qadr] = (p_SE + st.s0 * u - st.p_SP).dot(u);
    for (int k = 0; k < 3; ++k) d->qvel[id.ball_dadr + k] = 0.0;
    d->qvel[id.slide_dadr] = 0.0;
    kinematics_fresh = false;
    stage1_fresh = false;
  }

  // Start posture: flange on the port axis, s0 behind the pivot, shaft along the axis. Damped
  // least squares on position (3) + shaft direction (2), null space pulled to the seed.
  void solve_start_posture(int a) {
    const auto& id = ids[static_cast<std::size_t>(a)];
    auto& st = arms[static_cast<std::size_t>(a)];
    const auto& ac = config.arms[static_cast<std::size_t>(a)];
    const Vec3 u = Vec3(ac.port_axis[0], ac.port_axis[1], ac.port_axis[2]).normalized();
    const Vec3 p_target = st.p_SP - st.s0 * u;
    Fr3Vector q;
    Fr3Vector seed;
    for (int j = 0; j < kJ; ++j) seed[j] = ac.q_seed_rad[static_cast<std::size_t>(j)];
    q = seed;
    std::vector<mjtNum> jacp(static_cast<std::size_t>(3 * m->nv));
    std::vector<mjtNum> jacr(static_cast<std::size_t>(3 * m->nv));
    double err_p = 0.0;
    double err_r = 0.0;
    for (int it = 0; it < 2000; ++it) {
      set_arm_q(a, q);
      mj_kinematics(m, d);
      mj_comPos(m, d);
      kinematics_fresh = true;
      const Vec3 p = vec(d->site_xpos + 3 * id.site_flange);
      const Mat3 R = mat(d->site_xmat + 9 * id.site_flange);
      const Vec3 z = R.col(2);
      const Vec3 e_p = p_target - p;
      const Vec3 axis = z.cross(u);
      const double s = axis.norm();
      const double ang = std::atan2(s, z.dot(u));
      const Vec3 e_r = s > 1e-15 ? Vec3(axis * (ang / s)) : Vec3::Zero();
      err_p = e_p.norm();
      err_r = ang;
      if (err_p < 1e-12 && err_r < 1e-12) break;
      mj_jacSite(m, d, jacp.data(), jacr.data(), id.site_flange);
      Eigen::Matrix<double, 5, kJ> J;
      Eigen::Matrix<double, 5, 1> e;
      const Vec3 n1 = R.col(0);
      const Vec3 n2 = R.col(1);
      for (int j = 0; j < kJ; ++j) {
        const int c = id.dadr[static_cast<std::size_t>(j)];
        const Vec3 jp(jacp[static_cast<std::size_t>(c)], jacp[static_cast<std::size_t>(m->nv + c)],
                      jacp[static_cast<std::size_t>(2 * m->nv + c)]);
        const Vec3 jr(jacr[static_cast<std::size_t>(c)], jacr[static_cast<std::size_t>(m->nv + c)],
                      jacr[static_cast<std::size_t>(2 * m->nv + c)]);
        J.block<3, 1>(0, j) = jp;
        J(3, j) = n1.dot(jr);
        J(4, j) = n2.dot(jr);
      }
      e.head<3>() = e_p;
      e(3) = n1.dot(e_r);
      e(4) = n2.dot(e_r);
      const double lambda2 = err_p + err_r > 1e-3 ? 1e-4 : 1e-10;
      const Eigen::Matrix<double, 5, 5> A =
          J * J.transpose() + lambda2 * Eigen::Matrix<double, 5, 5>::Identity();
      const Eigen::Matrix<double, kJ, 5> Jpinv =
          J.transpose() * A.ldlt().solve(Eigen::Matrix<double, 5, 5>::Identity());
      const Eigen::Matrix<double, kJ, kJ> N = Eigen::Matrix<double, kJ, kJ>::Identity() - Jpinv * J;
      Fr3Vector dq = Jpinv * e + N * (0.05 * (seed - q));
      const double max_step = dq.cwiseAbs().maxCoeff();
      if (max_step > 0.2) dq *= 0.2 / max_step;
      q += dq;
      for (int j = 0; j < kJ; ++j) {
        q[j] = std::clamp(q[j], fr3::kQMin[static_cast<std::size_t>(j)] + 0.02,
                          fr3::kQMax[static_cast<std::size_t>(j)] - 0.02);
      }
    }
    if (err_p > 1e-9 || err_r > 1e-9) {
      throw std::runtime_error("follower scene: arms[" + std::to_string(a) +
                               "]: the start pose (flange " + std::to_string(st.s0) +
                               " m behind trocar_position_m along port_axis) is unreachable; "
                               "residual " +
                               std::to_string(err_p) + " m, " + std::to_string(err_r) +
                               " rad (adjust base_position_m, trocar_position_m or q_seed_rad)");
    }
    st.start_q = q;
  }

  void reset() {
    mj_resetData(m, d);
    kinematics_fresh = false;
    for (int a = 0; a < kArms; ++a) {
      auto& st = arms[static_cast<std::size_t>(a)];
      set_arm_q(a, st.start_q);
      st.q_cmd = st.start_q;
      st.qd_cmd.setZero();
      st.fault = false;
    }
    for (int a = 0; a < kArms; ++a) reseat_trocar(a);
    for (int a = 0; a < kArms; ++a) {
      m->eq_active[ids[static_cast<std::size_t>(a)].weld] = config.trocar.enabled ? 1 : 0;
    }
    mj_forward(m, d);
    kinematics_fresh = true;
    stage1_fresh = false;
    if (practice) practice->reset(m, d);
    capture_last_step_forces();
    steps = 0;
    bad_qacc_warnings = d->warning[mjWARN_BADQACC].number;
  }

  void substep() {
    if (!stage1_fresh) mj_step1(m, d);
    for (int a = 0; a < kArms; ++a) {
      const auto& id = ids[static_cast<std::size_t>(a)];
      const auto& st = arms[static_cast<std::size_t>(a)];
      for (int j = 0; j < kJ; ++j) {
        const auto ju = static_cast<std::size_t>(j);
        // kp·ctrl − kp·q − kv·qd = kp·(q_cmd − q) + kv·(qd_cmd − qd)
        d->ctrl[id.act[ju]] =
            st.q_cmd[j] + config.servo.kv[ju] / config.servo.kp[ju] * st.qd_cmd[j];
        d->qfrc_applied[id.dadr[ju]] =
            config.servo.bias_compensation ? d->qfrc_bias[id.dadr[ju]] : 0.0;
      }
    }
    if (practice) practice->apply(d);
    mj_step2(m, d);
    ++steps;
    capture_last_step_forces();
    mj_step1(m, d);
    stage1_fresh = true;
    kinematics_fresh = true;
    if (d->warning[mjWARN_BADQACC].number != bad_qacc_warnings) {
      bad_qacc_warnings = d->warning[mjWARN_BADQACC].number;
      for (auto& st : arms) st.fault = true;
    }
  }

  bool read(int a, follower::FollowerFeedback& out) const noexcept {
    if (a < 0 || a >= kArms) return false;
    const auto& id = ids[static_cast<std::size_t>(a)];
    for (int j = 0; j < kJ; ++j) {
      out.q_rad[j] = d->qpos[id.qadr[static_cast<std::size_t>(j)]];
      out.qd_rad_s[j] = d->qvel[id.dadr[static_cast<std::size_t>(j)]];
    }
    out.stamp_ns = steps * timestep_ns;
    out.fault = arms[static_cast<std::size_t>(a)].fault;
    return true;
  }

  bool write(int a, const Fr3Vector& q, const Fr3Vector& qd) noexcept {
    if (a < 0 || a >= kArms) return false;
    auto& st = arms[static_cast<std::size_t>(a)];
    if (st.fault) return false;
    bool ok = q.allFinite() && qd.allFinite();
    if (ok && config.servo.reject_limit_violations) {
      for (int j = 0; j < kJ; ++j) {
        const auto ju = static_cast<std::size_t>(j);
        if (q[j] < fr3::kQMin[ju] || q[j] > fr3::kQMax[ju] || std::abs(qd[j]) > fr3::kDqMax[ju]) {
          ok = false;
        }
      }
    }
    if (!ok) {
      // Reflex: latch a fault and hold where the arm is.
      st.fault = true;
      hold_measured(a);
      return false;
    }
    st.q_cmd = q;
    st.qd_cmd = qd;
    return true;
  }

  void hold_measured(int a) noexcept {
    auto& st = arms[static_cast<std::size_t>(a)];
    const auto& id = ids[static_cast<std::size_t>(a)];
    for (int j = 0; j < kJ; ++j) st.q_cmd[j] = d->qpos[id.qadr[static_cast<std::size_t>(j)]];
    st.qd_cmd.setZero();
  }

  FollowerTruth truth(int a) const {
    ensure_kinematics();
    const auto& id = ids[static_cast<std::size_t>(a)];
    const auto& st = arms[static_cast<std::size_t>(a)];
    const Mat3 R_FS = st.X_SF.linear().transpose();
    const Vec3& o = st.X_SF.translation();
    FollowerTruth t;
    const Mat3 R_SE = mat(d->site_xmat + 9 * id.site_flange);
    const Vec3 p_SE = vec(d->site_xpos + 3 * id.site_flange);
    t.X_FE.linear() = R_FS * R_SE;
    t.X_FE.translation() = R_FS * (p_SE - o);
    t.p_FI = R_FS * (vec(d->site_xpos + 3 * id.site_tip) - o);
    t.shaft_axis_F = t.X_FE.linear().col(2);
    t.p_FP = R_FS * (st.p_SP - o);
    const Vec3 r = t.p_FP - t.X_FE.translation();
    const Vec3 along = t.shaft_axis_F.dot(r) * t.shaft_axis_F;
    t.rcm_deviation_m = (r - along).norm();
    t.insertion_depth_m = (t.p_FI - t.p_FP).dot(t.shaft_axis_F);
    // Weld rows: residual = body1 (sleeve) − body2 (instrument), so the force on the instrument
    // is the negative of the first three (translational, S-frame) constraint forces.
    const Vec3 f_S =
        m->eq_active[id.weld] != 0 ? last_port_force_S[static_cast<std::size_t>(a)] : Vec3::Zero();
    t.port_force_F = R_FS * f_S;
    t.port_lateral_force_n =
        (t.port_force_F - t.shaft_axis_F.dot(t.port_force_F) * t.shaft_axis_F).norm();
    t.contact_force_n = last_contact_force_n[static_cast<std::size_t>(a)];
    return t;
  }

  void capture_last_step_forces() noexcept {
    for (int a = 0; a < kArms; ++a) {
      const auto& id = ids[static_cast<std::size_t>(a)];
      Vec3 f_S = Vec3::Zero();
      for (int i = 0; i < d->nefc; ++i) {
        if (d->efc_type[i] == mjCNSTR_EQUALITY && d->efc_id[i] == id.weld) {
          for (int k = 0; k < 3; ++k) f_S[k] = -d->efc_force[i + k];
          break;
        }
      }
      last_port_force_S[static_cast<std::size_t>(a)] = f_S;
      double fn = 0.0;
      for (int i = 0; i < d->ncon; ++i) {
        const mjContact& c = d->contact[i];
        if (c.geom1 == id.shaft_geom || c.geom2 == id.shaft_geom) {
          mjtNum f6[6];
          mj_contactForce(m, d, i, f6);
          fn += f6[0];
        }
      }
      last_contact_force_n[static_cast<std::size_t>(a)] = fn;
    }
    if (practice) practice->capture(m, d);
  }
};

FollowerWorld::FollowerWorld(const FollowerWorldConfig& config) : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  impl_->xml = follower_scene_xml(config);
  impl_->load();
  impl_->resolve();
  for (int a = 0; a < kArms; ++a) {
    impl_->solve_start_posture(a);
    impl_->robots[static_cast<std::size_t>(a)] = std::make_unique<Impl::Robot>(impl_.get(), a);
  }
  impl_->reset();
}

FollowerWorld::~FollowerWorld() = default;

void FollowerWorld::reset() { impl_->reset(); }

bool FollowerWorld::step(double dt_s) {
  const double ratio = dt_s / impl_->m->opt.timestep;
  const double n = std::round(ratio);
  if (!(n >= 1.0) || std::abs(ratio - n) > 1e-6) return false;
  for (int64_t k = 0; k < static_cast<int64_t>(n); ++k) impl_->substep();
  return true;
}

int64_t FollowerWorld::time_ns() const { return impl_->steps * impl_->timestep_ns; }
double FollowerWorld::timestep_s() const { return impl_->m->opt.timestep; }
const FollowerWorldConfig& FollowerWorld::config() const { return impl_->config; }

namespace {
std::size_t arm_index(int arm) {
  if (arm < 0 || arm >= FollowerWorld::kArms) {
    throw std::out_of_range("FollowerWorld: arm index " + std::to_string(arm) +
                            " (expected 0 right or 1 left)");
  }
  return static_cast<std::size_t>(arm);
}
}  // namespace

follower::FollowerRobot& FollowerWorld::robot(int arm) { return *impl_->robots[arm_index(arm)]; }

void FollowerWorld::recover(int arm) {
  auto& st = impl_->arms[arm_index(arm)];
  impl_->hold_measured(arm);
  st.fault = false;
}

const Fr3Vector& FollowerWorld::start_q(int arm) const {
  return impl_->arms[arm_index(arm)].start_q;
}
Pose FollowerWorld::X_SF(int arm) const { return impl_->arms[arm_index(arm)].X_SF; }
FollowerTruth FollowerWorld::truth(int arm) const {
  (void)arm_index(arm);
  return impl_->truth(arm);
}
Vec3 FollowerWorld::tip_position_F(int arm) const { return truth(arm).p_FI; }
Vec3 FollowerWorld::shaft_axis_F(int arm) const { return truth(arm).shaft_axis_F; }
double FollowerWorld::rcm_deviation_m(int arm) const { return truth(arm).rcm_deviation_m; }
Vec3 FollowerWorld::port_force_F(int arm) const { return truth(arm).port_force_F; }

Fr3Vector FollowerWorld::joint_torque_nm(int arm) const {
  const auto& id = impl_->ids[arm_index(arm)];
  Fr3Vector tau;
  for (int j = 0; j < kJ; ++j) {
    const auto ju = static_cast<std::size_t>(j);
    tau[j] = impl_->d->actuator_force[id.act[ju]] + impl_->d->qfrc_applied[id.dadr[ju]];
  }
  return tau;
}

void FollowerWorld::set_joint_positions(int arm, const Fr3Vector& q_rad) {
  const auto a = arm_index(arm);
  impl_->set_arm_q(arm, q_rad);
  impl_->reseat_trocar(arm);
  impl_->arms[a].q_cmd = q_rad;
  impl_->arms[a].qd_cmd.setZero();
}

void FollowerWorld::set_trocar_active(int arm, bool active) {
  const auto a = arm_index(arm);
  if (active) impl_->reseat_trocar(arm);
  impl_->m->eq_active[impl_->ids[a].weld] = active ? 1 : 0;
  impl_->stage1_fresh = false;  // the weld's rows come and go in mj_step1
}

bool FollowerWorld::practice() const { return impl_->practice != nullptr; }

namespace {
PracticeWorld& practice_of(const std::unique_ptr<PracticeWorld>& p) {
  if (!p) throw std::logic_error("FollowerWorld: not a practice scene (practice.enabled is false)");
  return *p;
}
}  // namespace

void FollowerWorld::set_instrument_command(int arm, const InstrumentCommand& cmd) {
  practice_of(impl_->practice).set_command(static_cast<int>(arm_index(arm)), cmd);
}

InstrumentTruth FollowerWorld::instrument_truth(int arm) const {
  const auto a = arm_index(arm);
  const PracticeWorld& p = practice_of(impl_->practice);
  impl_->ensure_kinematics();
  return p.instrument(impl_->d, arm, impl_->arms[a].X_SF);
}

int FollowerWorld::piece_count() const { return practice_of(impl_->practice).pieces(); }

PieceTruth FollowerWorld::piece(int k) const {
  const PracticeWorld& p = practice_of(impl_->practice);
  if (k < 0 || k >= p.pieces()) {
    throw std::out_of_range("FollowerWorld: piece " + std::to_string(k) + " (the scene has " +
                            std::to_string(p.pieces()) + ")");
  }
  impl_->ensure_kinematics();
  return p.piece(impl_->d, k);
}

TissueTruth FollowerWorld::tissue() const {
  const PracticeWorld& p = practice_of(impl_->practice);
  impl_->ensure_kinematics();
  return p.tissue(impl_->d);
}

namespace {
int element_index(const PracticeWorld& p, int i) {
  if (i < 0 || i >= p.elements()) {
    throw std::out_of_range("FollowerWorld: tissue element " + std::to_string(i) +
                            " (the sac has " + std::to_string(p.elements()) + ")");
  }
  return i;
}
}  // namespace

Vec3 FollowerWorld::tissue_element_S(int i) const {
  const PracticeWorld& p = practice_of(impl_->practice);
  impl_->ensure_kinematics();
  return p.element(impl_->d, element_index(p, i));
}

int FollowerWorld::position_size() const { return impl_->m->nq; }
void FollowerWorld::copy_positions(double* out) const {
  std::memcpy(out, impl_->d->qpos, sizeof(double) * static_cast<std::size_t>(impl_->m->nq));
}

std::string FollowerWorld::scene_xml(bool with_start_keyframe) const {
  if (!with_start_keyframe) return impl_->xml;
  // Start state: arms at the start posture, sleeves seated (what reset() produces).
  std::vector<mjtNum> qpos(static_cast<std::size_t>(impl_->m->nq));
  {
    mjData* tmp = mj_makeData(impl_->m);
    mjData* saved = impl_->d;
    impl_->d = tmp;
    impl_->kinematics_fresh = false;
    for (int a = 0; a < kArms; ++a)
      impl_->set_arm_q(a, impl_->arms[static_cast<std::size_t>(a)].start_q);
    for (int a = 0; a < kArms; ++a) impl_->reseat_trocar(a);
    std::memcpy(qpos.data(), tmp->qpos, sizeof(mjtNum) * qpos.size());
    impl_->d = saved;
    impl_->kinematics_fresh = false;
    impl_->stage1_fresh = false;
    mj_deleteData(tmp);
  }
  std::string key = "<keyframe>\n<key name=\"start\" qpos=\"";
  for (std::size_t i = 0; i < qpos.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.17g", qpos[i]);
    key += (i == 0 ? "" : " ") + std::string(buf);
  }
  key += "\"/>\n</keyframe>\n";
  std::string out = impl_->xml;
  const auto pos = out.rfind("</mujoco>");
  out.insert(pos, key);
  return out;
}

}  // namespace openmaster::sim
