// `openmaster robot-sim`: an external robot to test the patient-side endpoints against — the
// simulated dual FR3 (sim::FollowerWorld, the same MuJoCo scene as the built-in endpoint) as a
// process of its own that speaks only ROS 2 topics, paced in real time at 1 kHz.
//
//   openmaster robot-sim --endpoint ros2_joint|crtk [--config FILE] [--duration S] [--domain N]
//                        [--rt-priority P] [--faults FILE] [--dump-config]
//
// --endpoint ros2_joint: an Isaac-Sim-like articulation per arm. It takes joint targets from
// sensor_msgs/JointState on ros2_joint.command_topic (matched by name: the 7 arm joints required,
// the jaw optional; a malformed command is counted and ignored: the arm keeps its last one),
// servos its joints to them, and publishes its joint state (7 joints + the jaw) on
// ros2_joint.feedback_topic every feedback period. Its config has the follower's keys
// `ros2_joint`, `follower_world` and `dds` (give both ends the same values: topics, names, the
// scene) and `feedback_rate_hz`.
//
// --endpoint crtk: a CRTK arm with its own RCM per arm (topics from the follower's key `crtk`).
// It starts DISABLED and not homed and answers state_command: "enable" → ENABLED and homed (the
// simulated arm needs no homing), "home" → homed, "disable" → DISABLED; other strings are
// counted. While ENABLED and homed it runs OpenMaster's RCM controller (config `follower`: rcm,
// instrument; the geometry from the scene) on each valid servo_cp (header stamp 0 = invalid:
// counted and ignored; servo_cp while not enabled or frozen: counted, refused) and follows
// jaw/servo_jp; otherwise it holds where it is. It publishes measured_cp (the tool pose of its
// measured joints in its RCM frame: the port frame P) every feedback period, and jaw/measured_js
// and operating_state every 10 feedback periods and on every state change.
//
// --faults FILE: fault injection, one line per fault, read as FILE grows (a FIFO or a file the
// test appends to): "<fault> <right|left|both>" with fault one of
//   silence    no feedback published (commands still executed)
//   freeze     the arm stops where it is and reports those joints (commands ignored)
//   nan        feedback with NaN in joint 3
//   missing    feedback without joint 4's name
//   length     feedback with one position fewer than names
//   fault      (crtk) operating_state FAULT: the arm holds and refuses servo_cp
//   invalid    (crtk) measured_cp with header stamp 0 (CRTK invalid data)
//   resume     back to normal (a FAULT becomes ENABLED again)
// nan, silence and freeze apply to crtk too (NaN in measured_cp's x; no measured_cp, jaw or
// operating_state; the arm stops and reports that pose). Each applied fault is printed as "inject
// <fault> <side> at_ns=<CLOCK_MONOTONIC ns>".
//
// Threads: CycloneDDS's receive thread hands commands to the 1 kHz loop through lock-free rings;
// the loop steps the world and hands the joint states (crtk: poses, jaw, state) to a publisher
// thread (the loop never calls
// DDS, never prints, never allocates); the fault reader is a thread of its own.

#include <fmt/core.h>
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <semaphore>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/rate_loop.hpp"
#include "core/realtime.hpp"
#include "core/spsc_ring.hpp"
#include "core/units.hpp"
#include "follower/endpoint.hpp"
#include "follower/follower_config.hpp"
#include "follower/rcm_controller.hpp"
#include "link/crtk_topics.hpp"
#include "link/dds_transport.hpp"
#include "link/ros2_joint.hpp"
#include "openmaster/command.hpp"
#include "sim/follower_platform.hpp"
#include "sim/follower_world.hpp"

namespace openmaster::cmd_robot_sim {
namespace {

using namespace openmaster;

struct RobotSimConfig {
  follower::EndpointKind endpoint = follower::EndpointKind::kRos2Joint;
  follower::Ros2JointConfig ros2_joint;
  follower::CrtkConfig crtk;
  follower::FollowerConfig follower;  // crtk: the arms' own RCM controllers (rcm, instrument)
  sim::FollowerWorldConfig follower_world;
  link::DdsConfig dds;
  double feedback_rate_hz = 1000.0;  // joint-state / measured_cp publication rate, Hz
  template <class V>
  void visit(V& v) {
    v.choice("endpoint", endpoint,
             {{"sim", follower::EndpointKind::kSim},
              {"ros2_joint", follower::EndpointKind::kRos2Joint},
              {"crtk", follower::EndpointKind::kCrtk}});
    v("ros2_joint", ros2_joint);
    v("crtk", crtk);
    v("follower", follower);
    v("follower_world", follower_world);
    v("dds", dds);
    v("feedback_rate_hz", feedback_rate_hz);
  }
};

enum class Fault : int { kNone = 0, kSilence, kFreeze, kNan, kMissing, kLength, kFault, kInvalid };

const char* fault_name(Fault f) {
  switch (f) {
    case Fault::kNone:
      return "resume";
    case Fault::kSilence:
      return "silence";
    case Fault::kFreeze:
      return "freeze";
    case Fault::kNan:
      return "nan";
    case Fault::kMissing:
      return "missing";
    case Fault::kLength:
      return "length";
    case Fault::kFault:
      return "fault";
    case Fault::kInvalid:
      return "invalid";
  }
  return "?";
}

std::atomic<bool> g_stop{false};
void on_stop_signal(int /*sig*/) { g_stop.store(true); }

struct Feedback {
  std::array<double, 8> q{};
  std::array<double, 8> qd{};
  int64_t stamp_ns = 0;
  Fault fault = Fault::kNone;
};

// One arm's ROS side: command reader, feedback writer (+ a raw one for malformed samples).
struct ArmLink {
  std::unique_ptr<link::JointStateReader> commands;
  std::unique_ptr<link::JointWriter> feedback;
  std::unique_ptr<link::RawJointStateWriter> raw;
  core::SpscRing<link::JointSample, 64> incoming;
  core::SpscRing<Feedback, 64> outgoing;
  std::atomic<uint64_t> incoming_overflow{0};
  std::atomic<int> fault{0};
  std::atomic<uint64_t> published{0}, publish_failures{0};
  uint64_t commands_applied = 0, commands_malformed = 0, commands_rejected = 0;
  // Largest distance of an applied joint target from where the arm was when it arrived, rad:
  // a command made from stale or bad feedback (a jump) shows here.
  double max_command_step_rad = 0.0;
};

// Publisher thread: the newest queued feedback of one arm as JointState, or malformed on purpose
// for the nan / missing / length faults.
void publish_newest(ArmLink& al, const std::vector<std::string>& names) {
  const std::size_t n = names.size();
  Feedback f;
  bool any = false;
  Feedback newest;
  while (al.outgoing.try_pop(f)) {
    newest = f;
    any = true;
  }
  if (!any) return;
  const int64_t stamp = link::ros_time_from_steady_ns(newest.stamp_ns);
  bool ok = true;
  if (newest.fault == Fault::kNan || newest.fault == Fault::kMissing ||
      newest.fault == Fault::kLength) {
    std::vector<std::string> nm = names;
    std::vector<double> q(newest.q.begin(), newest.q.begin() + static_cast<long>(n));
    std::vector<double> qd(newest.qd.begin(), newest.qd.begin() + static_cast<long>(n));
    if (newest.fault == Fault::kNan) q[2] = std::numeric_limits<double>::quiet_NaN();
    if (newest.fault == Fault::kMissing) nm[3] = "not_" + nm[3];
    if (newest.fault == Fault::kLength) q.pop_back();
    ok = al.raw->publish(nm, q, qd, stamp);
  } else {
    ok = al.feedback->publish(std::span<const double>(newest.q.data(), n),
                              std::span<const double>(newest.qd.data(), n), stamp);
  }
  (ok ? al.published : al.publish_failures).fetch_add(1);
}

// One fault line, "<fault> <side>"; false when the fault or the side is unknown.
bool parse_fault_line(const std::string& text, Fault& fault, std::string& side) {
  std::istringstream ls(text);
  std::string what;
  ls >> what >> side;
  fault = Fault::kNone;
  bool known = true;
  if (what == "silence")
    fault = Fault::kSilence;
  else if (what == "freeze")
    fault = Fault::kFreeze;
  else if (what == "nan")
    fault = Fault::kNan;
  else if (what == "missing")
    fault = Fault::kMissing;
  else if (what == "length")
    fault = Fault::kLength;
  else if (what == "fault")
    fault = Fault::kFault;
  else if (what == "invalid")
    fault = Fault::kInvalid;
  else if (what == "resume")
    fault = Fault::kNone;
  else
    known = false;
  return known && (side == "right" || side == "left" || side == "both");
}

// 1 kHz loop, one arm: the newest well-formed command received since the last cycle becomes the
// servo target (a frozen arm keeps its posture instead); no allocation, no blocking.
void apply_commands(ArmLink& al, follower::FollowerRobot& robot, Fault fault,
                    const follower::Fr3Vector& frozen_q, bool has_jaw, double& jaw_rad) {
  link::JointSample s;
  bool have = false;
  link::JointSample newest;
  while (al.incoming.try_pop(s)) {
    if (!s.ok()) {
      ++al.commands_malformed;
      continue;
    }
    newest = s;
    have = true;
  }
  if (fault == Fault::kFreeze) {
    (void)robot.write(frozen_q, follower::Fr3Vector::Zero());
  } else if (have) {
    follower::Fr3Vector q, qd;
    for (int j = 0; j < 7; ++j) {
      q[j] = newest.position[static_cast<std::size_t>(j)];
      qd[j] = newest.velocity[static_cast<std::size_t>(j)];
    }
    follower::FollowerFeedback at;
    (void)robot.read(at);
    al.max_command_step_rad =
        std::max(al.max_command_step_rad, (q - at.q_rad).cwiseAbs().maxCoeff());
    if (robot.write(q, qd)) {
      ++al.commands_applied;
    } else {
      ++al.commands_rejected;
    }
    if (has_jaw && newest.present[7]) jaw_rad = newest.position[7];
  }
}

// Fault-injection thread: applies each new line of the file (re-read every 2 ms) to its arms.
void read_fault_lines(const std::string& faults_path, std::array<std::atomic<int>*, 2> arms,
                      const std::atomic<bool>& stop_threads) {
  std::size_t consumed = 0;
  while (!stop_threads.load()) {
    std::ifstream f(faults_path);
    std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    while (true) {
      const std::size_t nl = all.find('\n', consumed);
      if (nl == std::string::npos) break;
      const std::string text = all.substr(consumed, nl - consumed);
      consumed = nl + 1;
      Fault fault = Fault::kNone;
      std::string side;
      if (!parse_fault_line(text, fault, side)) {
        fmt::print(stderr,
                   "openmaster robot-sim: {}: unknown fault line '{}' (expected "
                   "<silence|freeze|nan|missing|length|fault|invalid|resume> "
                   "<right|left|both>)\n",
                   faults_path, text);
        continue;
      }
      const int64_t at = core::SteadyClock{}.now_ns();
      for (std::size_t a = 0; a < 2; ++a) {
        if (side == "both" || (side == "right") == (a == 0))
          arms[a]->store(static_cast<int>(fault));
      }
      fmt::print("inject {} {} at_ns={}\n", fault_name(fault), side, at);
      std::fflush(stdout);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

// The end figures: loop timing, then per arm the commands and joint states.
void print_report(const std::array<ArmLink, 2>& arms, const core::RateLoopStats& ls, double wall_s,
                  int64_t cycles) {
  fmt::print("\nrobot-sim: {:.1f} s, {} cycles at 1 kHz, {} overruns, jitter max {:.1f} us\n",
             wall_s, cycles, ls.overruns, ls.jitter_ns.max() * 1e-3);
  for (std::size_t a = 0; a < 2; ++a) {
    const ArmLink& al = arms[a];
    fmt::print(
        "  {:5s}: commands {} applied, {} malformed, {} rejected by the servo, {} ring overflow, "
        "largest command-to-arm distance {:.5f} rad; joint states {} published, {} failed\n",
        a == 0 ? "right" : "left", al.commands_applied, al.commands_malformed, al.commands_rejected,
        al.incoming_overflow.load(), al.max_command_step_rad, al.published.load(),
        al.publish_failures.load());
  }
}

// --- crtk: a CRTK arm with its own RCM per arm --------------------------------------------------

// What the 1 kHz loop hands the publisher for one arm.
struct CrtkOut {
  link::CrtkPose pose;     // measured_cp (stamp 0: invalid on purpose)
  double jaw_rad = 0.0;    // jaw/measured_js
  link::CrtkOperating op;  // operating_state
  bool send_op = false;    // publish operating_state and jaw/measured_js with this sample
  bool send_pose = true;   // false: silence
  Fault fault = Fault::kNone;
};

// One CRTK arm: its topics, rings, state machine and RCM controller.
struct CrtkArm {
  std::unique_ptr<link::PoseReader> servo;
  std::unique_ptr<link::JointStateReader> jaw_cmd;
  std::unique_ptr<link::StringStampedReader> state_cmd;
  std::unique_ptr<link::PoseWriter> measured;
  std::unique_ptr<link::JointWriter> jaw_js;
  std::unique_ptr<link::OperatingStateWriter> op;
  core::SpscRing<link::CrtkPose, 64> servo_in;
  core::SpscRing<link::JointSample, 64> jaw_in;
  core::SpscRing<link::CrtkString, 16> state_in;
  core::SpscRing<CrtkOut, 64> outgoing;
  std::atomic<uint64_t> in_overflow{0};
  std::atomic<int> fault{0};
  std::atomic<uint64_t> published{0}, publish_failures{0};
  std::unique_ptr<follower::RcmController> rcm;
  follower::Fr3Frames frames;  // scratch for the measured pose
  // 1 kHz loop state.
  link::CrtkState state = link::CrtkState::kDisabled;
  bool homed = false;
  bool state_changed = true;
  Fault last_fault = Fault::kNone;
  follower::Fr3Vector frozen_q = follower::Fr3Vector::Zero();
  double jaw_rad = 0.0;
  bool following = false;  // the previous cycle followed servo_cp
  core::Vec3 last_servo_F = core::Vec3::Zero();
  uint64_t servo_applied = 0, servo_invalid = 0, servo_refused = 0;
  uint64_t state_commands = 0, state_unknown = 0;
  // Largest step of the applied servo_cp tip: between consecutive commands, and from the
  // measured tip for the first command after a hold (a jump in the commands shows here), m.
  double max_servo_step_m = 0.0;
};

// The 1 kHz loop's answer to the state commands received since the last cycle.
void crtk_state_commands(CrtkArm& arm) {
  link::CrtkString c;
  while (arm.state_in.try_pop(c)) {
    ++arm.state_commands;
    const char* t = c.text.data();
    const link::CrtkState before = arm.state;
    const bool homed_before = arm.homed;
    if (std::strcmp(t, "enable") == 0) {
      if (arm.state != link::CrtkState::kFault) {
        arm.state = link::CrtkState::kEnabled;
        arm.homed = true;  // the simulated arm needs no homing
      }
    } else if (std::strcmp(t, "disable") == 0) {
      if (arm.state != link::CrtkState::kFault) arm.state = link::CrtkState::kDisabled;
    } else if (std::strcmp(t, "home") == 0) {
      if (arm.state == link::CrtkState::kEnabled) arm.homed = true;
    } else {
      ++arm.state_unknown;
    }
    arm.state_changed = arm.state_changed || before != arm.state || homed_before != arm.homed;
  }
}

// Measured tool pose of joints q in the arm's RCM (port) frame.
link::CrtkPose crtk_pose_of(CrtkArm& arm, const follower::Fr3Vector& q) {
  const follower::RcmController& rc = *arm.rcm;
  rc.model().forward(q, arm.frames);
  const core::Mat3 R_FS = arm.frames.X_FE.linear() * rc.model().R_ES();
  const follower::Port& port = rc.port();
  const core::Vec3 p = port.R_FP().transpose() * (arm.frames.p_FI - port.p_FP());
  const core::Quat R(port.R_FP().transpose() * R_FS);
  link::CrtkPose out;
  out.position_m = {p.x(), p.y(), p.z()};
  out.orientation_xyzw = {R.x(), R.y(), R.z(), R.w()};
  out.valid = true;
  return out;
}

// 1 kHz loop, one arm: state commands and injected faults, then the newest valid servo_cp (and
// jaw) becomes the RCM controller's target while ENABLED and homed, else the arm holds; the
// controller's joint command goes to the simulated FR3. No allocation, no blocking.
void crtk_arm_cycle(CrtkArm& arm, follower::FollowerRobot& robot) {
  const auto fault = static_cast<Fault>(arm.fault.load(std::memory_order_relaxed));
  follower::FollowerFeedback fb;
  (void)robot.read(fb);
  if (fault == Fault::kFreeze && arm.last_fault != Fault::kFreeze) arm.frozen_q = fb.q_rad;
  if (fault != Fault::kFreeze && arm.last_fault == Fault::kFreeze) arm.rcm->reset(fb.q_rad);
  if (fault == Fault::kFault && arm.last_fault != Fault::kFault) {
    arm.state = link::CrtkState::kFault;
    arm.state_changed = true;
  }
  if (fault != Fault::kFault && arm.last_fault == Fault::kFault) {
    arm.state = link::CrtkState::kEnabled;  // the fault was cleared at the robot
    arm.state_changed = true;
  }
  arm.last_fault = fault;
  crtk_state_commands(arm);
  const bool ready = arm.state == link::CrtkState::kEnabled && arm.homed;
  const bool follows = ready && fault != Fault::kFreeze;
  link::JointSample j;
  while (arm.jaw_in.try_pop(j)) {
    if (follows && j.ok() && j.stamp_ros_ns != 0) arm.jaw_rad = j.position[0];
  }
  link::CrtkPose s, newest;
  bool have = false;
  while (arm.servo_in.try_pop(s)) {
    if (!s.valid) {
      ++arm.servo_invalid;  // CRTK invalid: never executed
    } else if (!follows) {
      ++arm.servo_refused;
    } else {
      newest = s;
      have = true;
    }
  }
  follower::RcmController& rc = *arm.rcm;
  if (have) {
    const follower::Port& port = rc.port();
    const core::Vec3 p(newest.position_m[0], newest.position_m[1], newest.position_m[2]);
    const core::Quat R(newest.orientation_xyzw[3], newest.orientation_xyzw[0],
                       newest.orientation_xyzw[1], newest.orientation_xyzw[2]);
    link::ToolTarget t;
    t.hold = false;
    const core::Vec3 tip = port.p_FP() + port.R_FP() * p;
    const core::Mat3 R_FS = port.R_FP() * R.normalized().toRotationMatrix();
    t.tip_F_m = {tip.x(), tip.y(), tip.z()};
    t.roll_rad = port.coordinates(R_FS, tip).roll_rad;
    const core::Vec3 from = arm.following ? arm.last_servo_F : rc.output().tip_measured_F_m;
    arm.max_servo_step_m = std::max(arm.max_servo_step_m, (tip - from).norm());
    arm.last_servo_F = tip;
    arm.following = true;
    rc.set_target(t);
    ++arm.servo_applied;
  }
  if (!follows) {
    link::ToolTarget hold;
    hold.hold = true;
    rc.set_target(hold);
    arm.following = false;
  }
  const follower::RcmOutput& out = rc.step(fb);
  if (fault == Fault::kFreeze) {
    (void)robot.write(arm.frozen_q, follower::Fr3Vector::Zero());
  } else {
    (void)robot.write(out.q_cmd_rad, out.qd_cmd_rad_s);
  }
}

// The feedback of one arm for the publisher (nothing for silence).
void crtk_feedback(CrtkArm& arm, follower::FollowerRobot& robot, int64_t now, bool op_due,
                   bool& pushed) {
  const Fault fault = arm.last_fault;
  if (fault == Fault::kSilence) return;
  follower::FollowerFeedback fb;
  (void)robot.read(fb);
  CrtkOut o;
  o.pose = crtk_pose_of(arm, fault == Fault::kFreeze ? arm.frozen_q : fb.q_rad);
  o.pose.stamp_ros_ns = fault == Fault::kInvalid ? 0 : link::ros_time_from_steady_ns(now);
  if (fault == Fault::kNan) o.pose.position_m[0] = std::numeric_limits<double>::quiet_NaN();
  o.jaw_rad = arm.jaw_rad;
  o.op.stamp_ros_ns = link::ros_time_from_steady_ns(now);
  o.op.state = arm.state;
  o.op.is_homed = arm.homed;
  o.send_op = op_due || arm.state_changed;
  arm.state_changed = false;
  o.fault = fault;
  pushed = arm.outgoing.try_push(o) || pushed;
}

// Publisher thread body: the newest queued feedback of one arm (operating_state when any queued
// sample asked for it).
void crtk_publish_newest(CrtkArm& arm) {
  CrtkOut o, newest;
  bool any = false, op = false;
  while (arm.outgoing.try_pop(o)) {
    newest = o;
    op = op || o.send_op;
    any = true;
  }
  if (!any) return;
  bool ok = arm.measured->publish(newest.pose);
  if (op) {
    ok = arm.jaw_js->publish(std::span<const double>(&newest.jaw_rad, 1), {},
                             newest.op.stamp_ros_ns) &&
         ok;
    ok = arm.op->publish(newest.op) && ok;
  }
  (ok ? arm.published : arm.publish_failures).fetch_add(1);
}

// Creates one arm's topics (writers first, readers last: their handlers use the rings).
void open_crtk_arm(CrtkArm& arm, link::DdsParticipant& participant, const follower::CrtkConfig& c,
                   bool right) {
  const link::Ros2Qos qos{.reliable = c.reliable, .depth = c.history_depth};
  arm.measured =
      std::make_unique<link::PoseWriter>(participant, follower::crtk_topic(c, right, c.measured_cp),
                                         follower::topic_for_side(c.frame_id, right), qos);
  arm.jaw_js = std::make_unique<link::JointWriter>(
      participant, follower::crtk_topic(c, right, c.jaw_measured_js),
      link::JointMessageType::kJointState, std::vector<std::string>{c.jaw_joint}, qos);
  arm.op = std::make_unique<link::OperatingStateWriter>(
      participant, follower::crtk_topic(c, right, c.operating_state), qos);
  arm.servo =
      std::make_unique<link::PoseReader>(participant, follower::crtk_topic(c, right, c.servo_cp),
                                         qos, [&arm](const link::CrtkPose& p) {
                                           if (!arm.servo_in.try_push(p))
                                             arm.in_overflow.fetch_add(1);
                                         });
  arm.jaw_cmd = std::make_unique<link::JointStateReader>(
      participant, follower::crtk_topic(c, right, c.jaw_servo_jp),
      std::vector<std::string>{c.jaw_joint}, 1, qos, [&arm](const link::JointSample& s) {
        if (!arm.jaw_in.try_push(s)) arm.in_overflow.fetch_add(1);
      });
  arm.state_cmd = std::make_unique<link::StringStampedReader>(
      participant, follower::crtk_topic(c, right, c.state_command), qos,
      [&arm](const link::CrtkString& s) {
        if (!arm.state_in.try_push(s)) arm.in_overflow.fetch_add(1);
      });
}

void print_crtk_report(const std::array<CrtkArm, 2>& arms, const core::RateLoopStats& ls,
                       double wall_s, int64_t cycles) {
  fmt::print("\nrobot-sim: {:.1f} s, {} cycles at 1 kHz, {} overruns, jitter max {:.1f} us\n",
             wall_s, cycles, ls.overruns, ls.jitter_ns.max() * 1e-3);
  for (std::size_t a = 0; a < 2; ++a) {
    const CrtkArm& arm = arms[a];
    fmt::print(
        "  {:5s}: servo_cp {} applied, {} invalid (stamp 0), {} refused (not following), {} ring "
        "overflow, largest servo_cp step {:.6f} m; state commands {} ({} unknown), final {}{}; "
        "measured_cp {} published, {} failed\n",
        a == 0 ? "right" : "left", arm.servo_applied, arm.servo_invalid, arm.servo_refused,
        arm.in_overflow.load(), arm.max_servo_step_m, arm.state_commands, arm.state_unknown,
        link::crtk_state_name(arm.state), arm.homed ? " homed" : "", arm.published.load(),
        arm.publish_failures.load());
  }
}

int run_robot_sim_crtk(const RobotSimConfig& cfg, double duration_s, int rt_priority,
                       const std::string& faults_path) {
  follower::validate(cfg.crtk, "robot-sim config");
  sim::FollowerWorld world(cfg.follower_world);
  const follower::FollowerConfig fc = sim::follower_config_for(cfg.follower, world);
  follower::validate(fc, "robot-sim config (derived from the simulated platform)");
  const int step_every = std::max(1, static_cast<int>(std::lround(1e-3 / world.timestep_s())));
  const int feedback_every =
      std::max(1, static_cast<int>(std::lround(1000.0 / cfg.feedback_rate_hz)));
  // Before any thread starts: the publisher thread inherits the loop's priority.
  if (rt_priority > 0) core::set_realtime_priority("openmaster robot-sim", rt_priority);
  link::DdsParticipant participant(cfg.dds);
  std::array<CrtkArm, 2> arms;
  std::counting_semaphore<1024> pending(0);
  std::atomic<bool> stop_threads{false};
  for (std::size_t a = 0; a < 2; ++a) {
    CrtkArm& arm = arms[a];
    arm.rcm = std::make_unique<follower::RcmController>(fc.rcm, a == 0 ? fc.right : fc.left,
                                                        fc.instrument);
    follower::FollowerFeedback fb;
    (void)world.robot(static_cast<int>(a)).read(fb);
    arm.rcm->reset(fb.q_rad);
    arm.jaw_rad = cfg.crtk.jaw_open_rad;
  }
  std::thread publisher([&] {
    while (!stop_threads.load()) {
      if (!pending.try_acquire_for(std::chrono::milliseconds(50))) continue;
      for (CrtkArm& arm : arms) crtk_publish_newest(arm);
    }
  });
  for (std::size_t a = 0; a < 2; ++a) open_crtk_arm(arms[a], participant, cfg.crtk, a == 0);
  std::thread injector;
  if (!faults_path.empty()) {
    injector = std::thread([&] {
      read_fault_lines(faults_path, {&arms[0].fault, &arms[1].fault}, stop_threads);
    });
  }
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  core::SteadyClock clock;
  core::RateLoop loop(clock, 1'000'000);
  const int64_t t0 = clock.now_ns();
  const int64_t end_ns = duration_s > 0 ? t0 + core::s_to_ns(duration_s) : INT64_MAX;
  fmt::print(
      "  robot-sim: endpoint crtk, 1 kHz, real time; servo_cp on {} / {}, measured_cp on {} / "
      "{}\n",
      arms[0].servo->topic(), arms[1].servo->topic(), arms[0].measured->topic(),
      arms[1].measured->topic());
  std::fflush(stdout);
  int64_t last_slot = -1;
  int64_t cycles = 0;
  loop.start();
  while (!g_stop.load(std::memory_order_relaxed)) {
    const int64_t now = loop.wait_next();
    if (now >= end_ns) break;
    const int64_t slots = last_slot < 0 ? 1 : std::max<int64_t>(1, (now - last_slot) / 1'000'000);
    last_slot = now;
    for (std::size_t a = 0; a < 2; ++a) crtk_arm_cycle(arms[a], world.robot(static_cast<int>(a)));
    (void)world.step(world.timestep_s() * static_cast<double>(step_every * slots));
    if (cycles++ % feedback_every != 0) continue;
    bool pushed = false;
    const bool op_due = cycles % 10 == 1;
    for (std::size_t a = 0; a < 2; ++a) {
      crtk_feedback(arms[a], world.robot(static_cast<int>(a)), now, op_due, pushed);
    }
    if (pushed) pending.release();
  }
  stop_threads.store(true);
  pending.release();
  for (CrtkArm& arm : arms) {
    arm.servo.reset();
    arm.jaw_cmd.reset();
    arm.state_cmd.reset();
  }
  publisher.join();
  if (injector.joinable()) injector.join();
  print_crtk_report(arms, loop.stats(), core::ns_to_s(clock.now_ns() - t0), cycles);
  return 0;
}

int run_robot_sim(const RobotSimConfig& cfg, double duration_s, int rt_priority,
                  const std::string& faults_path) {
  if (!(cfg.feedback_rate_hz >= 1.0 && cfg.feedback_rate_hz <= 1000.0)) {
    fmt::print(stderr, "openmaster robot-sim: feedback_rate_hz: expected [1, 1000] Hz, got {}\n",
               cfg.feedback_rate_hz);
    return 2;
  }
  if (cfg.endpoint == follower::EndpointKind::kCrtk) {
    return run_robot_sim_crtk(cfg, duration_s, rt_priority, faults_path);
  }
  if (cfg.endpoint != follower::EndpointKind::kRos2Joint) {
    fmt::print(stderr, "openmaster robot-sim: endpoint '{}' is not an external robot\n",
               follower::endpoint_kind_name(cfg.endpoint));
    return 2;
  }
  follower::validate(cfg.ros2_joint, "robot-sim config");
  sim::FollowerWorld world(cfg.follower_world);
  const int step_every = std::max(1, static_cast<int>(std::lround(1e-3 / world.timestep_s())));
  const int feedback_every =
      std::max(1, static_cast<int>(std::lround(1000.0 / cfg.feedback_rate_hz)));
  const follower::Ros2JointConfig& rj = cfg.ros2_joint;
  std::vector<std::string> names = rj.joint_names;
  const bool has_jaw = !rj.jaw_joint.empty();
  if (has_jaw) names.push_back(rj.jaw_joint);
  const link::Ros2Qos qos{.reliable = rj.reliable, .depth = rj.history_depth};

  // Before any thread starts: the publisher thread inherits the loop's priority.
  if (rt_priority > 0) core::set_realtime_priority("openmaster robot-sim", rt_priority);
  link::DdsParticipant participant(cfg.dds);
  std::array<ArmLink, 2> arms;
  std::counting_semaphore<1024> pending(0);
  std::atomic<bool> stop_threads{false};
  for (std::size_t a = 0; a < 2; ++a) {
    const bool right = a == 0;
    arms[a].feedback = std::make_unique<link::JointWriter>(
        participant, follower::topic_for_side(rj.feedback_topic, right),
        link::JointMessageType::kJointState, names, qos);
    arms[a].raw = std::make_unique<link::RawJointStateWriter>(
        participant, follower::topic_for_side(rj.feedback_topic, right), qos);
  }
  // The publisher: newest feedback of each arm, as JointState (or malformed on purpose).
  std::thread publisher([&] {
    while (!stop_threads.load()) {
      if (!pending.try_acquire_for(std::chrono::milliseconds(50))) continue;
      for (ArmLink& al : arms) publish_newest(al, names);
    }
  });
  for (std::size_t a = 0; a < 2; ++a) {
    ArmLink& al = arms[a];
    al.commands = std::make_unique<link::JointStateReader>(
        participant, follower::topic_for_side(rj.command_topic, a == 0), names,
        rj.joint_names.size(), qos, [&al](const link::JointSample& s) {
          if (!al.incoming.try_push(s)) al.incoming_overflow.fetch_add(1);
        });
  }
  // Fault injection lines.
  std::thread injector;
  if (!faults_path.empty()) {
    injector = std::thread([&] {
      read_fault_lines(faults_path, {&arms[0].fault, &arms[1].fault}, stop_threads);
    });
  }

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  core::SteadyClock clock;
  core::RateLoop loop(clock, 1'000'000);
  const int64_t t0 = clock.now_ns();
  const int64_t end_ns = duration_s > 0 ? t0 + core::s_to_ns(duration_s) : INT64_MAX;
  std::array<double, 2> jaw_rad{rj.jaw_open_rad, rj.jaw_open_rad};
  std::array<follower::Fr3Vector, 2> frozen_q{};
  std::array<Fault, 2> last_fault{Fault::kNone, Fault::kNone};
  fmt::print(
      "  robot-sim: endpoint ros2_joint, 1 kHz, real time; commands on {} / {}, joint "
      "states on {} / {}\n",
      arms[0].commands->topic(), arms[1].commands->topic(), arms[0].feedback->topic(),
      arms[1].feedback->topic());
  std::fflush(stdout);
  int64_t last_slot = -1;
  int64_t cycles = 0;
  loop.start();
  while (!g_stop.load(std::memory_order_relaxed)) {
    const int64_t now = loop.wait_next();
    if (now >= end_ns) break;
    const int64_t slots = last_slot < 0 ? 1 : std::max<int64_t>(1, (now - last_slot) / 1'000'000);
    last_slot = now;
    for (std::size_t a = 0; a < 2; ++a) {
      ArmLink& al = arms[a];
      const auto fault = static_cast<Fault>(al.fault.load(std::memory_order_relaxed));
      follower::FollowerRobot& robot = world.robot(static_cast<int>(a));
      if (fault == Fault::kFreeze && last_fault[a] != Fault::kFreeze) {
        follower::FollowerFeedback fb;
        (void)robot.read(fb);
        frozen_q[a] = fb.q_rad;
      }
      last_fault[a] = fault;
      apply_commands(al, robot, fault, frozen_q[a], has_jaw, jaw_rad[a]);
    }
    (void)world.step(world.timestep_s() * static_cast<double>(step_every * slots));
    if (cycles++ % feedback_every != 0) continue;
    bool pushed = false;
    for (std::size_t a = 0; a < 2; ++a) {
      ArmLink& al = arms[a];
      const Fault fault = last_fault[a];
      if (fault == Fault::kSilence) continue;
      follower::FollowerFeedback fb;
      (void)world.robot(static_cast<int>(a)).read(fb);
      Feedback out;
      for (int j = 0; j < 7; ++j) {
        out.q[static_cast<std::size_t>(j)] = fault == Fault::kFreeze ? frozen_q[a][j] : fb.q_rad[j];
        out.qd[static_cast<std::size_t>(j)] = fault == Fault::kFreeze ? 0.0 : fb.qd_rad_s[j];
      }
      out.q[7] = jaw_rad[a];
      out.stamp_ns = now;
      out.fault = fault;
      pushed = al.outgoing.try_push(out) || pushed;
    }
    if (pushed) pending.release();
  }
  stop_threads.store(true);
  pending.release();
  for (ArmLink& al : arms) al.commands.reset();
  publisher.join();
  if (injector.joinable()) injector.join();
  print_report(arms, loop.stats(), core::ns_to_s(clock.now_ns() - t0), cycles);
  return 0;
}

void setup(CLI::App& app) {
  struct Args {
    std::string endpoint = "ros2_joint";
    std::string config;
    double duration_s = 0.0;
    int domain = -2;
    int rt_priority = 0;
    std::string faults;
    bool dump_config = false;
  };
  auto args = std::make_shared<Args>();
  app.add_option("--endpoint", args->endpoint, "the ROS 2 interface to speak: ros2_joint, crtk")
      ->check(CLI::IsMember({"ros2_joint", "crtk"}))
      ->capture_default_str();
  app.add_option("--config", args->config,
                 "YAML overrides: ros2_joint, crtk, follower, follower_world, dds (as the "
                 "follower's), feedback_rate_hz");
  app.add_option("--duration", args->duration_s, "wall seconds to run (0: until SIGINT/SIGTERM)")
      ->capture_default_str();
  app.add_option("--domain", args->domain, "DDS domain (default: dds.domain_id / ROS_DOMAIN_ID)");
  app.add_option("--rt-priority", args->rt_priority,
                 "SCHED_FIFO priority of the 1 kHz loop and CycloneDDS's threads (0: off)")
      ->check(CLI::Range(0, 99));
  app.add_option("--faults", args->faults,
                 "fault injection lines '<silence|freeze|nan|missing|length|fault|invalid|"
                 "resume> <right|left|both>' read from FILE as it grows");
  app.add_flag("--dump-config", args->dump_config, "print the effective configuration and exit");
  app.callback([args] {
    RobotSimConfig cfg;
    if (!args->config.empty()) core::apply_file(cfg, args->config);
    cfg.endpoint = args->endpoint == "crtk" ? follower::EndpointKind::kCrtk
                                            : follower::EndpointKind::kRos2Joint;
    if (args->domain != -2) cfg.dds.domain_id = args->domain;
    if (args->rt_priority > 0) cfg.dds.realtime_priority = args->rt_priority;
    if (args->dump_config) {
      fmt::print("{}", core::to_yaml(cfg));
      return;
    }
    if (args->duration_s < 0.0) {
      fmt::print(stderr, "openmaster robot-sim: --duration must be >= 0 s, got {}\n",
                 args->duration_s);
      throw cli::ExitCode{2};
    }
    fmt::print("OpenMaster robot-sim: simulated dual FR3 as an external robot over ROS 2 ({})\n",
               args->endpoint);
    const int code = run_robot_sim(cfg, args->duration_s, args->rt_priority, args->faults);
    if (code != 0) throw cli::ExitCode{code};
  });
}

const openmaster::cli::Registration reg{
    "robot-sim",
    "an external robot for the endpoints: the simulated dual FR3 over ROS 2 topics (ros2_joint, "
    "crtk)",
    &setup};

}  // namespace
}  // namespace openmaster::cmd_robot_sim
