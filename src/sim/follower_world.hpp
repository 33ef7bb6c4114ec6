#pragma once
// Simulated patient side: two FR3 arms (built from primitives, follower.md §5.2), each holding a
// straight laparoscopic instrument coaxial with its flange, passing through a physical trocar
// (ball + slide joint soft-welded to the shaft, follower.md §5.3), over a table and a phantom.
//
// Frames (DESIGN.md §3): S = scene world of the simulator (z up, origin on the floor under the
// table centre), F = follower base of one arm (= FR3 link0 frame), E = flange of that arm, I =
// instrument tip, P = trocar port. Every ground-truth query below answers in F of the named arm.
// Arm index 0 = right, 1 = left (same numbering as link::Side).
//
// Servo: each joint has a PD position servo (MuJoCo affine actuator; PhysicsConfig says how it is
// integrated),
//   tau = clamp(kp·(q_cmd − q) + kv·(qd_cmd − qd), ±tau_max) + c(q, qd),
// where c = gravity + Coriolis/centrifugal of the arm and instrument (MuJoCo qfrc_bias), added
// outside the clamp. Commands are held (zero-order) between write() calls.
//
// Stepping is single-threaded and deterministic: the same config and the same sequence of
// commands give bit-identical states. step() and the queries allocate nothing.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "follower/follower_robot.hpp"
#include "sim/follower_fr3.hpp"
#include "sim/practice_scene.hpp"

namespace openmaster::sim {

using Vec3 = Eigen::Vector3d;
using Pose = Eigen::Isometry3d;
using follower::Fr3Vector;

// One arm's placement and start posture.
struct FollowerArmConfig {
  std::array<double, 3> base_position_m{0.0, -0.6, 0.75};   // origin of F in S, m
  double base_yaw_rad = 1.5707963267948966;                 // F rotated about S z, rad
  std::array<double, 3> trocar_position_m{0.0, -0.1, 1.0};  // trocar pivot p_T in S, m
  // Port axis at the start (into the patient) in S; normalised at configure. The instrument
  // starts along this axis, inserted insertion_depth_m past the trocar.
  std::array<double, 3> port_axis{0.1, 0.1, -0.18};
  double insertion_depth_m = 0.12;  // trocar → tip at the start, m
  // Posture the start-pose IK starts from and is pulled towards (null space), rad.
  std::array<double, 7> q_seed_rad = fr3::kReadyQ;
  template <class V>
  void visit(V& v) {
    v("base_position_m", base_position_m);
    v("base_yaw_rad", base_yaw_rad);
    v("trocar_position_m", trocar_position_m);
    v("port_axis", port_axis);
    v("insertion_depth_m", insertion_depth_m);
    v("q_seed_rad", q_seed_rad);
  }
};

struct InstrumentConfig {
  double shaft_length_m = 0.35;    // flange → tip along the flange z axis, m
  double shaft_radius_m = 0.0025;  // 5 mm shaft, m
  double mass_kg = 0.3;            // instrument + adapter, kg
  double com_m = 0.10;             // COM distance from the flange along the shaft, m
  template <class V>
  void visit(V& v) {
    v("shaft_length_m", shaft_length_m);
    v("shaft_radius_m", shaft_radius_m);
    v("mass_kg", mass_kg);
    v("com_m", com_m);
  }
};

struct TrocarConfig {
  bool enabled = true;           // weld active at start (false: instrument moves freely)
  double timeconst_s = 0.005;    // weld solref time constant, s (≥ 2 timesteps)
  double dampratio = 1.0;        // weld solref damping ratio, 1
  double joint_damping = 1e-3;   // passive ball/slide damping, N·m·s/rad and N·s/m
  double joint_armature = 1e-4;  // passive ball/slide armature, kg·m² and kg
  template <class V>
  void visit(V& v) {
    v("enabled", enabled);
    v("timeconst_s", timeconst_s);
    v("dampratio", dampratio);
    v("joint_damping", joint_damping);
    v("joint_armature", joint_armature);
  }
};

struct ServoConfig {
  std::array<double, 7> kp = fr3::kServoKp;         // N·m/rad
  std::array<double, 7> kv = fr3::kServoKv;         // N·m·s/rad
  std::array<double, 7> tau_max_nm = fr3::kTauMax;  // servo torque limit, N·m
  bool bias_compensation = true;  // add gravity + Coriolis (qfrc_bias) to the servo torque
  // Reject (and latch a fault on) commands outside the FR3 position/velocity limits, like the
  // robot's reflex; false accepts and clamps nothing (the MuJoCo joint limits still hold).
  bool reject_limit_violations = true;
  template <class V>
  void visit(V& v) {
    v("kp", kp);
    v("kv", kv);
    v("tau_max_nm", tau_max_nm);
    v("bias_compensation", bias_compensation);
    v("reject_limit_violations", reject_limit_violations);
  }
};

struct JointDynamicsConfig {
  std::array<double, 7> damping = fr3::kDamping;               // N·m·s/rad
  std::array<double, 7> armature = fr3::kArmature;             // kg·m²
  std::array<double, 7> frictionloss_nm = fr3::kFrictionLoss;  // Coulomb friction, N·m
  template <class V>
  void visit(V& v) {
    v("damping", damping);
    v("armature", armature);
    v("frictionloss_nm", frictionloss_nm);
  }
};

struct SceneConfig {
  std::array<double, 3> table_center_m{0.0, 0.0, 0.73};     // S, m
  std::array<double, 3> table_half_size_m{0.9, 0.3, 0.02};  // m (top at 0.75 m)
  std::array<double, 3> phantom_center_m{0.1, 0.0, 0.80};   // ellipsoid centre in S, m
  std::array<double, 3> phantom_radii_m{0.10, 0.07, 0.04};  // ellipsoid semi-axes, m
  bool contacts = true;  // instrument shafts collide with the phantom, the table and each other
  template <class V>
  void visit(V& v) {
    v("table_center_m", table_center_m);
    v("table_half_size_m", table_half_size_m);
    v("phantom_center_m", phantom_center_m);
    v("phantom_radii_m", phantom_radii_m);
    v("contacts", contacts);
  }
};

// MuJoCo's integrator and constraint solver for the follower scene (follower.md §5.4;
// docs/performance.md "follower physics"). Euler integrates joint damping implicitly and the
// servo's kv explicitly (stable: kv·dt / (armature + link inertia) < 1.1 at 1 ms); implicit also
// takes the servo's and Coriolis' velocity derivatives, at 2.4× the cost of a step in 2.2.2
// (which lacks implicitfast). Tracking and RCM figures of the bench session agree within 1 %.
struct PhysicsConfig {
  std::string integrator = "euler";  // euler | implicit
  std::string solver = "Newton";     // Newton | CG | PGS
  int iterations = 50;               // solver iteration limit
  double tolerance = 1e-6;           // solver early exit (relative cost improvement); 1e-10 gave
                                     // the same figures to 5 digits at 1.5× the cost
  template <class V>
  void visit(V& v) {
    v("integrator", integrator);
    v("solver", solver);
    v("iterations", iterations);
    v("tolerance", tolerance);
  }
};

struct FollowerWorldConfig {
  double timestep_s = 0.001;  // physics step, s (1 ms or 0.5 ms)
  PhysicsConfig physics;
  std::array<FollowerArmConfig, 2> arms = default_arms();
  InstrumentConfig instrument;
  TrocarConfig trocar;
  ServoConfig servo;
  JointDynamicsConfig joints;
  SceneConfig scene;
  PracticeConfig practice;  // off: the bench scene (straight instruments, rigid phantom)
  template <class V>
  void visit(V& v) {
    v("timestep_s", timestep_s);
    v("physics", physics);
    v("arms", arms);
    v("instrument", instrument);
    v("trocar", trocar);
    v("servo", servo);
    v("joints", joints);
    v("scene", scene);
    v("practice", practice);
  }
  // Right arm at y = −0.6 m facing +y, left arm mirrored; trocars 0.2 m apart, 0.25 m above the
  // table top; both instruments aim at the phantom.
  static std::array<FollowerArmConfig, 2> default_arms() {
    FollowerArmConfig right;
    FollowerArmConfig left;
    left.base_position_m = {0.0, 0.6, 0.75};
    left.base_yaw_rad = -1.5707963267948966;
    left.trocar_position_m = {0.0, 0.1, 1.0};
    left.port_axis = {0.1, -0.1, -0.18};
    return {right, left};
  }
};

// Ground truth of one arm, all in that arm's F.
struct FollowerTruth {
  Pose X_FE = Pose::Identity();       // flange pose
  Vec3 p_FI = Vec3::Zero();           // instrument tip, m
  Vec3 shaft_axis_F = Vec3::UnitZ();  // unit shaft direction (flange → tip)
  Vec3 p_FP = Vec3::Zero();           // trocar pivot, m
  double rcm_deviation_m = 0.0;       // distance from the trocar pivot to the shaft line, m
  double insertion_depth_m = 0.0;     // trocar → tip along the shaft, m
  Vec3 port_force_F = Vec3::Zero();   // force of the port on the instrument, N (last step)
  double port_lateral_force_n = 0.0;  // its component ⟂ to the shaft, N
  double contact_force_n = 0.0;       // sum of contact normal forces on the shaft, N (last step)
};

// The practice scene's instrument of one arm (config().practice.enabled), of the last step.
struct InstrumentTruth {
  double wrist_pitch_rad = 0.0;
  double wrist_yaw_rad = 0.0;
  double jaw_a_rad = 0.0;  // jaw openings (both positive when open), rad
  double jaw_b_rad = 0.0;
  double jaw_command_rad = 0.0;     // the jaws' commanded opening, rad
  Vec3 grip_F = Vec3::Zero();       // the point between the jaws, 60 % along them, F, m
  Vec3 jaw_axis_F = Vec3::UnitZ();  // along the closed jaws (yaw axis → jaw tips), F
  Vec3 jaw_open_F = Vec3::UnitX();  // the direction jaw a opens to, F
  double pinch_force_n = 0.0;       // normal forces of the jaws on pieces and tissue, N
  double tissue_force_n = 0.0;      // normal forces of any of this instrument's geoms on tissue
  int held_piece = -1;              // a piece both jaws touch (−1: none)
  bool touches_other_instrument = false;
};

// A piece of the practice scene, in S.
struct PieceTruth {
  Vec3 p_S = Vec3::Zero();  // centre, m
  Eigen::Quaterniond q_S = Eigen::Quaterniond::Identity();
  bool in_target = false;  // centre over the target zone and resting on the board
};

// The practice scene's soft sac, in S.
struct TissueTruth {
  int elements = 0;
  double max_displacement_m = 0.0;              // largest element displacement from rest, m
  Vec3 centroid_displacement_S = Vec3::Zero();  // mean element displacement, m
};

class FollowerWorld {
 public:
  static constexpr int kArms = 2;

  // Builds the scene, solves each arm's start posture (IK onto the trocar) and resets.
  // Throws std::runtime_error with context on a bad config or an unreachable start pose.
  explicit FollowerWorld(const FollowerWorldConfig& config = {});
  ~FollowerWorld();
  FollowerWorld(const FollowerWorld&) = delete;
  FollowerWorld& operator=(const FollowerWorld&) = delete;

  // Back to t = 0, every arm at its start posture, at rest, commands = start posture.
  void reset();

  // Advances by dt_s (a whole multiple of the timestep; commands held). Returns false (and does
  // nothing) if dt_s is not a positive multiple of the timestep.
  [[nodiscard]] bool step(double dt_s);

  [[nodiscard]] int64_t time_ns() const;
  [[nodiscard]] double timestep_s() const;
  [[nodiscard]] const FollowerWorldConfig& config() const;

  // The FR3 of one arm as the RCM controller sees it (read: measured joints; write: command).
  [[nodiscard]] follower::FollowerRobot& robot(int arm);
  // Clears a latched command-limit fault; the arm holds where it was until the next write().
  void recover(int arm);

  [[nodiscard]] const Fr3Vector& start_q(int arm) const;  // start posture from the IK, rad
  [[nodiscard]] Pose X_SF(int arm) const;                 // pose of F in S
  [[nodiscard]] FollowerTruth truth(int arm) const;
  [[nodiscard]] Vec3 tip_position_F(int arm) const;
  [[nodiscard]] Vec3 shaft_axis_F(int arm) const;
  [[nodiscard]] double rcm_deviation_m(int arm) const;
  [[nodiscard]] Vec3 port_force_F(int arm) const;
  [[nodiscard]] Fr3Vector joint_torque_nm(int arm) const;  // servo + bias torque of last step

  // Teleports one arm to q (velocity 0), re-seating the trocar sleeve on the shaft.
  void set_joint_positions(int arm, const Fr3Vector& q_rad);
  // Engages or releases the trocar weld of one arm. On engaging, the sleeve is aligned with the
  // current shaft; the pivot stays where it is, so a shaft that misses it is pulled in.
  void set_trocar_active(int arm, bool active);

  // The practice scene (config().practice.enabled); each throws std::logic_error otherwise.
  // Instrument commands are held between calls, like the arm's (reset: wrist 0, jaws at 0).
  [[nodiscard]] bool practice() const;
  void set_instrument_command(int arm, const InstrumentCommand& cmd);
  [[nodiscard]] InstrumentTruth instrument_truth(int arm) const;
  [[nodiscard]] int piece_count() const;
  [[nodiscard]] PieceTruth piece(int k) const;
  [[nodiscard]] TissueTruth tissue() const;
  // Tissue element i (0 … tissue().elements − 1) in S, m: the element's body, on the sac's outer
  // surface (its sphere is inset by its radius).
  [[nodiscard]] Vec3 tissue_element_S(int i) const;

  // Full simulator position state (MuJoCo qpos), e.g. for determinism checks.
  [[nodiscard]] int position_size() const;
  void copy_positions(double* out) const;  // position_size() values

  // The generated MJCF of this scene; with_start_keyframe adds a "start" keyframe holding the
  // start posture (so a viewer opens at the consistent pose).
  [[nodiscard]] std::string scene_xml(bool with_start_keyframe = false) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The MJCF text of a follower scene for a config (no keyframe). Throws on invalid values.
std::string follower_scene_xml(const FollowerWorldConfig& config);

}  // namespace openmaster::sim
