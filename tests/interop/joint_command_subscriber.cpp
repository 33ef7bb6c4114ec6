// A subscriber for the follower's command topics (ros2_joint and crtk) that knows them only as a
// ROS 2 node does: the ROS 2 .msg definitions (tests/interop/ros2_msgs: the IDL
// rosidl_generator_dds_idl makes of them, compiled here by idlc without type information) and the
// documented topics (docs/endpoints.md). No OpenMaster header, no OpenMaster library, not
// OpenMaster's IDL.
//
//   interop_joint_command_subscriber
//       --type joint_state|float64_multi_array|joint_trajectory|crtk|crtk_session
//       --topic /ros/name/with/<side>/in/it [--relay /ros/name/<side>/...] [--min-count N]
//       [--timeout S] [--velocity yes|no] [--jaw-open RAD] [--jaw-closed RAD] [--period-ns NS]
//       [--min-motion RAD]
//
// It reads both arms' command topics (<side> = right, left) until SIGTERM/SIGINT or --timeout,
// and checks every field of every sample:
//   all types   positions: 8 values, the 7 FR3 joints finite and within the FR3 position limits
//               (franka_description, conservative set), then the jaw within [jaw_open_rad,
//               jaw_closed_rad] (either order);
//   JointState  name = fr3_joint1..7, instrument_jaw in that order; velocity 8 finite values
//               within the FR3 velocity limits with --velocity yes, none with no; effort empty;
//               header.stamp within 5 s of this machine's wall clock, nanosec < 1e9, and never
//               more than 5 ms before the previous sample's (commands are stamped when made);
//   Float64MultiArray  data as above; layout empty (no dim, data_offset 0);
//   JointTrajectory    header.stamp 0 ("start now"); joint_names as JointState's name; exactly
//               one point: positions as above, velocities as JointState's, accelerations and
//               effort empty, time_from_start = --period-ns.
// Then per arm: at least --min-count samples, and the commands moved (the largest range of an
// arm joint over the run >= --min-motion: the follower engaged and followed the operator).
// With --relay, every Float64MultiArray / JointTrajectory sample is re-sent as a JointState
// (names, positions, velocities) on the relay topic — what a ros2_control controller would
// execute — so `openmaster robot-sim` (JointState commands only) follows them.
//
// --type crtk --topic /prefix: the CRTK commands of an arm that owns its RCM (the crtk
// endpoint's output) instead — <prefix>/servo_cp (geometry_msgs/PoseStamped),
// <prefix>/jaw/servo_jp (sensor_msgs/JointState), <prefix>/state_command
// (crtk_msgs/StringStamped) — --min-count samples of each, every field checked against the
// pattern crtk_publisher.cpp promises, including stamp 0 where it marks a sample invalid. With
// OPENMASTER_INTEROP_READY set it creates that file once its readers have matched.
//
// --type crtk_session --topic /ns/<side>: the follower's crtk endpoint in a session, both arms,
// until SIGTERM/SIGINT or --timeout: servo_cp with frame_id "<side>_rcm", a stamp never 0, near
// the wall clock and never more than 5 ms before the previous one, a finite tip position inside
// the patient (z > 0 in the RCM frame, within 0.5 m), a unit quaternion whose z axis (the shaft)
// runs through the RCM point to the tip (within 1e-6 rad); jaw/servo_jp with name ["jaw"], one
// position within the jaw range, no velocity or effort; state_command only "enable", "home" or
// "disable", with a "disable" per arm (the follower runs with disable_on_exit). Per arm at least
// --min-count servo_cp and a tenth as many jaw/servo_jp, and a tip range >= --min-motion m.
// Domain: ROS_DOMAIN_ID (0 if unset). Confined to loopback by its own CycloneDDS configuration.
// Exit 0: every check passed.

#include <dds/dds.h>
#include <signal.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "crtk_msgs/msg/StringStamped.h"
#include "geometry_msgs/msg/PoseStamped.h"
#include "sensor_msgs/msg/JointState.h"
#include "std_msgs/msg/Float64MultiArray.h"
#include "trajectory_msgs/msg/JointTrajectory.h"

namespace {

constexpr int kArm = 7;
constexpr int kJoints = 8;  // the arm's 7 + the jaw
const std::array<const char*, kJoints> kNames{"fr3_joint1", "fr3_joint2",    "fr3_joint3",
                                              "fr3_joint4", "fr3_joint5",    "fr3_joint6",
                                              "fr3_joint7", "instrument_jaw"};
// FR3 limits (franka_description, the conservative position set), rad and rad/s.
constexpr std::array<double, kArm> kQMin{-2.7437, -1.7837, -2.9007, -3.0421,
                                         -2.8065, 0.5445,  -3.0159};
constexpr std::array<double, kArm> kQMax{2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159};
constexpr std::array<double, kArm> kDqMax{2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26};

enum class Type { kJointState, kMultiArray, kTrajectory, kCrtk, kCrtkSession };

struct Args {
  Type type = Type::kJointState;
  std::string topic, relay;
  int min_count = 200;
  int timeout_s = 90;
  bool velocity = true;
  double jaw_open = 1.0, jaw_closed = 0.0;
  int64_t period_ns = 1000000;
  double min_motion = 0.005;
};

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

int failures = 0;
void fail(const char* side, int k, const char* what, double got = NAN) {
  ++failures;
  if (failures <= 30) std::fprintf(stderr, "%s sample %d: %s wrong (%.17g)\n", side, k, what, got);
}

int64_t wall_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// One arm: its reader, optional relay writer, and what its samples showed.
struct Arm {
  const char* side = "";
  dds_entity_t reader = 0, relay = 0;
  int count = 0;
  int64_t prev_stamp = 0;
  double max_age_ms = 0, max_back_ms = 0;  // stamp vs wall clock; stamp before the previous one
  std::array<double, kJoints> lo{}, hi{};
  uint32_t velocity_len = 0;
};

void check_names(Arm& a, int k, const dds_sequence_string& names, const char* field) {
  if (names._length != kJoints) return fail(a.side, k, field, names._length);
  for (int j = 0; j < kJoints; ++j) {
    if (names._buffer[j] == nullptr || std::strcmp(names._buffer[j], kNames[j]) != 0) {
      fail(a.side, k, field, j);
    }
  }
}

// Positions (8) and velocities (8 or none, per --velocity; nullptr: the type has none).
void check_joints(const Args& args, Arm& a, int k, const dds_sequence_double& q,
                  const dds_sequence_double* qd) {
  if (q._length != kJoints) return fail(a.side, k, "position count", q._length);
  for (int j = 0; j < kJoints; ++j) {
    const double v = q._buffer[j];
    const bool ok = j < kArm ? (std::isfinite(v) && v >= kQMin[j] && v <= kQMax[j])
                             : (v >= std::min(args.jaw_open, args.jaw_closed) &&
                                v <= std::max(args.jaw_open, args.jaw_closed));
    if (!ok) fail(a.side, k, j < kArm ? "arm joint position (FR3 limits)" : "jaw position", v);
    a.lo[j] = a.count == 0 ? v : std::min(a.lo[j], v);
    a.hi[j] = a.count == 0 ? v : std::max(a.hi[j], v);
  }
  if (qd == nullptr) return;
  a.velocity_len = qd->_length;
  if (qd->_length != (args.velocity ? kJoints : 0U)) {
    return fail(a.side, k, "velocity count (send_velocity)", qd->_length);
  }
  for (uint32_t j = 0; j < qd->_length; ++j) {
    const double v = qd->_buffer[j];
    if (!std::isfinite(v) || (j < kArm && std::fabs(v) > kDqMax[j])) {
      fail(a.side, k, "velocity (finite, FR3 limits)", v);
    }
  }
}

void check_stamp(Arm& a, int k, const builtin_interfaces_msg_dds__Time_& t) {
  if (t.nanosec >= 1000000000U) fail(a.side, k, "header.stamp.nanosec", t.nanosec);
  const int64_t stamp = static_cast<int64_t>(t.sec) * 1000000000 + t.nanosec;
  const double age_ms = static_cast<double>(wall_ns() - stamp) * 1e-6;
  if (!(std::fabs(age_ms) < 5000.0)) fail(a.side, k, "header.stamp (ms from wall clock)", age_ms);
  a.max_age_ms = std::max(a.max_age_ms, std::fabs(age_ms));
  if (k > 0) {
    const double back_ms = static_cast<double>(a.prev_stamp - stamp) * 1e-6;
    a.max_back_ms = std::max(a.max_back_ms, back_ms);
    if (back_ms > 5.0) fail(a.side, k, "header.stamp (ms before the previous one)", back_ms);
  }
  a.prev_stamp = stamp;
}

// Re-sends a command as JointState on the relay topic (robot-sim's command input).
void relay(Arm& a, const dds_sequence_double& q, const dds_sequence_double* qd) {
  if (a.relay == 0) return;
  sensor_msgs_msg_dds__JointState_ js{};
  const int64_t now = wall_ns();
  js.header.stamp.sec = static_cast<int32_t>(now / 1000000000);
  js.header.stamp.nanosec = static_cast<uint32_t>(now % 1000000000);
  char empty[1] = {'\0'};
  js.header.frame_id = empty;
  std::array<char*, kJoints> names{};
  for (int j = 0; j < kJoints; ++j) names[j] = const_cast<char*>(kNames[j]);
  js.name._length = js.name._maximum = kJoints;
  js.name._buffer = names.data();
  js.position = q;
  if (qd != nullptr) js.velocity = *qd;
  js.position._release = js.velocity._release = false;
  if (dds_write(a.relay, &js) != DDS_RETCODE_OK) fail(a.side, a.count, "relay write");
}

void on_joint_state(const Args& args, Arm& a, const sensor_msgs_msg_dds__JointState_& m) {
  const int k = a.count;
  check_stamp(a, k, m.header.stamp);
  if (m.header.frame_id == nullptr) fail(a.side, k, "header.frame_id (null)");
  check_names(a, k, m.name, "name");
  check_joints(args, a, k, m.position, &m.velocity);
  if (m.effort._length != 0) fail(a.side, k, "effort (not empty)", m.effort._length);
}

void on_multi_array(const Args& args, Arm& a, const std_msgs_msg_dds__Float64MultiArray_& m) {
  const int k = a.count;
  if (m.layout.dim._length != 0) fail(a.side, k, "layout.dim (not empty)", m.layout.dim._length);
  if (m.layout.data_offset != 0) fail(a.side, k, "layout.data_offset", m.layout.data_offset);
  check_joints(args, a, k, m.data, nullptr);
  if (m.data._length == kJoints) relay(a, m.data, nullptr);
}

void on_trajectory(const Args& args, Arm& a, const trajectory_msgs_msg_dds__JointTrajectory_& m) {
  const int k = a.count;
  if (m.header.stamp.sec != 0 || m.header.stamp.nanosec != 0) {
    fail(a.side, k, "header.stamp (0: start now)", m.header.stamp.sec);
  }
  if (m.header.frame_id == nullptr) fail(a.side, k, "header.frame_id (null)");
  check_names(a, k, m.joint_names, "joint_names");
  if (m.points._length != 1) return fail(a.side, k, "points (one)", m.points._length);
  const trajectory_msgs_msg_dds__JointTrajectoryPoint_& p = m.points._buffer[0];
  check_joints(args, a, k, p.positions, &p.velocities);
  if (p.accelerations._length != 0) fail(a.side, k, "accelerations (not empty)");
  if (p.effort._length != 0) fail(a.side, k, "point effort (not empty)");
  const int64_t tfs =
      static_cast<int64_t>(p.time_from_start.sec) * 1000000000 + p.time_from_start.nanosec;
  if (tfs != args.period_ns || p.time_from_start.nanosec >= 1000000000U) {
    fail(a.side, k, "time_from_start (ns, one period)", static_cast<double>(tfs));
  }
  if (p.positions._length == kJoints) {
    relay(a, p.positions, p.velocities._length == kJoints ? &p.velocities : nullptr);
  }
}

// Takes every sample waiting in the arm's reader and checks it.
void take_all(const Args& args, Arm& a) {
  void* samples[1] = {nullptr};
  dds_sample_info_t si{};
  while (dds_take(a.reader, samples, &si, 1, 1) > 0) {
    if (si.valid_data) {
      switch (args.type) {
        case Type::kJointState:
          on_joint_state(args, a, *static_cast<sensor_msgs_msg_dds__JointState_*>(samples[0]));
          break;
        case Type::kMultiArray:
          on_multi_array(args, a, *static_cast<std_msgs_msg_dds__Float64MultiArray_*>(samples[0]));
          break;
        case Type::kTrajectory:
          on_trajectory(args, a,
                        *static_cast<trajectory_msgs_msg_dds__JointTrajectory_*>(samples[0]));
          break;
        case Type::kCrtk:
        case Type::kCrtkSession:
          break;
      }
      ++a.count;
    }
    dds_return_loan(a.reader, samples, 1);
    samples[0] = nullptr;
  }
}

std::string for_side(const std::string& ros_topic, const char* side) {
  std::string t = "rt" + ros_topic;
  for (std::size_t at = t.find("<side>"); at != std::string::npos; at = t.find("<side>", at)) {
    t.replace(at, 6, side);
  }
  return t;
}

bool parse(int argc, char** argv, Args& a) {
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const std::string v = argv[i + 1];
    if (k == "--type") {
      if (v == "joint_state") {
        a.type = Type::kJointState;
      } else if (v == "float64_multi_array") {
        a.type = Type::kMultiArray;
      } else if (v == "joint_trajectory") {
        a.type = Type::kTrajectory;
      } else if (v == "crtk") {
        a.type = Type::kCrtk;
      } else if (v == "crtk_session") {
        a.type = Type::kCrtkSession;
      } else {
        return false;
      }
    } else if (k == "--topic") {
      a.topic = v;
    } else if (k == "--relay") {
      a.relay = v;
    } else if (k == "--min-count") {
      a.min_count = std::stoi(v);
    } else if (k == "--timeout") {
      a.timeout_s = std::stoi(v);
    } else if (k == "--velocity") {
      a.velocity = v == "yes";
    } else if (k == "--jaw-open") {
      a.jaw_open = std::stod(v);
    } else if (k == "--jaw-closed") {
      a.jaw_closed = std::stod(v);
    } else if (k == "--period-ns") {
      a.period_ns = std::stoll(v);
    } else if (k == "--min-motion") {
      a.min_motion = std::stod(v);
    } else {
      return false;
    }
  }
  return argc % 2 == 1 && !a.topic.empty();
}

const dds_topic_descriptor_t* descriptor(Type t) {
  switch (t) {
    case Type::kJointState:
      return &sensor_msgs_msg_dds__JointState__desc;
    case Type::kMultiArray:
      return &std_msgs_msg_dds__Float64MultiArray__desc;
    case Type::kTrajectory:
      return &trajectory_msgs_msg_dds__JointTrajectory__desc;
    case Type::kCrtk:
    case Type::kCrtkSession:
      break;
  }
  return nullptr;
}

// The readers (reliable, volatile, keep-all so a loaded machine cannot overwrite a sample here
// before it is checked) and relay writers (reliable, keep-last 10: robot-sim's subscriber QoS).
bool open_arms(dds_entity_t pp, const Args& args, std::array<Arm, 2>& arms) {
  dds_qos_t* rq = dds_create_qos();
  dds_qset_reliability(rq, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(rq, DDS_DURABILITY_VOLATILE);
  dds_qset_history(rq, DDS_HISTORY_KEEP_ALL, 0);
  dds_qos_t* wq = dds_create_qos();
  dds_qset_reliability(wq, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(wq, DDS_DURABILITY_VOLATILE);
  dds_qset_history(wq, DDS_HISTORY_KEEP_LAST, 10);
  bool ok = true;
  for (Arm& a : arms) {
    const std::string name = for_side(args.topic, a.side);
    const dds_entity_t t =
        dds_create_topic(pp, descriptor(args.type), name.c_str(), nullptr, nullptr);
    a.reader = dds_create_reader(pp, t, rq, nullptr);
    ok = ok && t >= 0 && a.reader >= 0;
    std::printf("%s: reading %s (%s)\n", a.side, name.c_str(), descriptor(args.type)->m_typename);
    if (!args.relay.empty()) {
      const std::string rname = for_side(args.relay, a.side);
      const dds_entity_t rt = dds_create_topic(pp, &sensor_msgs_msg_dds__JointState__desc,
                                               rname.c_str(), nullptr, nullptr);
      a.relay = dds_create_writer(pp, rt, wq, nullptr);
      ok = ok && rt >= 0 && a.relay >= 0;
      std::printf("%s: relaying as JointState on %s\n", a.side, rname.c_str());
    }
  }
  dds_delete_qos(rq);
  dds_delete_qos(wq);
  std::fflush(stdout);
  return ok;
}

// Per arm: the count, the motion, what was measured; false if a check fails.
bool report(const Args& args, const Arm& a) {
  double motion = 0;
  for (int j = 0; j < kArm; ++j) motion = std::max(motion, a.hi[j] - a.lo[j]);
  std::printf(
      "%s: %d commands; largest arm-joint range %.4f rad; jaw %.4f..%.4f rad; %u velocities",
      a.side, a.count, motion, a.lo[kArm], a.hi[kArm], a.velocity_len);
  if (args.type == Type::kJointState) {
    std::printf("; largest |stamp - wall clock| %.2f ms, largest stamp step back %.3f ms",
                a.max_age_ms, a.max_back_ms);
  }
  std::printf("\n");
  bool ok = true;
  if (a.count < args.min_count) {
    std::fprintf(stderr, "%s: %d commands, expected >= %d\n", a.side, a.count, args.min_count);
    ok = false;
  }
  if (!(motion >= args.min_motion)) {
    std::fprintf(stderr, "%s: commands moved %.4f rad, expected >= %.4f (not engaged?)\n", a.side,
                 motion, args.min_motion);
    ok = false;
  }
  return ok;
}

// --- CRTK (--type crtk): the pattern of crtk_publisher.cpp on <topic>/servo_cp,
// <topic>/jaw/servo_jp and <topic>/state_command, sample k of each checked exactly.
constexpr std::array<const char*, 6> kCrtkCommands{"enable", "disable", "pause",
                                                   "resume", "home",    "unhome"};

struct Crtk {
  dds_entity_t cp = 0, jaw = 0, state = 0;
  int n_cp = 0, n_jaw = 0, n_state = 0, invalid = 0;
};

void check_near(const char* what, int k, double got, double want) {
  if (!(std::fabs(got - want) <= 1e-12)) fail(what, k, "value (pattern)", got);
}

// Stamp 0 when the pattern marks sample k invalid (k mod 10 = 9), else near the wall clock.
void check_crtk_stamp(const char* what, int k, const builtin_interfaces_msg_dds__Time_& t,
                      bool may_be_invalid, int& invalid) {
  const int64_t stamp = static_cast<int64_t>(t.sec) * 1000000000 + t.nanosec;
  if (may_be_invalid && k % 10 == 9) {
    if (stamp != 0) fail(what, k, "header.stamp (0: invalid)", static_cast<double>(stamp));
    ++invalid;
    return;
  }
  if (t.nanosec >= 1000000000U) fail(what, k, "header.stamp.nanosec", t.nanosec);
  const double age_ms = static_cast<double>(wall_ns() - stamp) * 1e-6;
  if (!(std::fabs(age_ms) < 5000.0)) fail(what, k, "header.stamp (ms from wall clock)", age_ms);
}

void on_servo_cp(Crtk& c, const geometry_msgs_msg_dds__PoseStamped_& m) {
  const int k = c.n_cp;
  check_crtk_stamp("servo_cp", k, m.header.stamp, true, c.invalid);
  if (m.header.frame_id == nullptr || std::strcmp(m.header.frame_id, "rcm") != 0) {
    fail("servo_cp", k, "header.frame_id");
  }
  check_near("servo_cp position.x", k, m.pose.position.x, 0.01 + 0.001 * k);
  check_near("servo_cp position.y", k, m.pose.position.y, -0.02 + 0.0005 * k);
  check_near("servo_cp position.z", k, m.pose.position.z, -0.1 - 0.0002 * k);
  const double s = std::sin(0.005 * k);
  check_near("servo_cp orientation.x", k, m.pose.orientation.x, s / 3.0);
  check_near("servo_cp orientation.y", k, m.pose.orientation.y, 2.0 * s / 3.0);
  check_near("servo_cp orientation.z", k, m.pose.orientation.z, 2.0 * s / 3.0);
  check_near("servo_cp orientation.w", k, m.pose.orientation.w, std::cos(0.005 * k));
}

void on_jaw_servo_jp(Crtk& c, const sensor_msgs_msg_dds__JointState_& m) {
  const int k = c.n_jaw;
  int invalid = 0;
  check_crtk_stamp("jaw/servo_jp", k, m.header.stamp, true, invalid);
  if (m.name._length != 1 || m.name._buffer[0] == nullptr ||
      std::strcmp(m.name._buffer[0], "jaw") != 0) {
    fail("jaw/servo_jp", k, "name ([jaw])");
  }
  if (m.position._length != 1) return fail("jaw/servo_jp", k, "position count", m.position._length);
  check_near("jaw/servo_jp position", k, m.position._buffer[0], 0.3 + 0.002 * k);
  if (m.velocity._length != 0) fail("jaw/servo_jp", k, "velocity (empty)", m.velocity._length);
  if (m.effort._length != 0) fail("jaw/servo_jp", k, "effort (empty)", m.effort._length);
}

void on_state_command(Crtk& c, const crtk_msgs_msg_dds__StringStamped_& m) {
  const int k = c.n_state;
  int invalid = 0;
  check_crtk_stamp("state_command", k, m.header.stamp, false, invalid);
  const char* want = kCrtkCommands[static_cast<std::size_t>(k) % kCrtkCommands.size()];
  if (m.string_ == nullptr || std::strcmp(m.string_, want) != 0) {
    fail("state_command", k, "string");
  }
}

// Takes every waiting sample of one CRTK reader and hands it to `check`.
template <class M, class F>
void take_crtk(dds_entity_t reader, int& n, F check) {
  void* samples[1] = {nullptr};
  dds_sample_info_t si{};
  while (dds_take(reader, samples, &si, 1, 1) > 0) {
    if (si.valid_data) {
      check(*static_cast<const M*>(samples[0]));
      ++n;
    }
    dds_return_loan(reader, samples, 1);
    samples[0] = nullptr;
  }
}

dds_entity_t crtk_reader(dds_entity_t pp, const dds_topic_descriptor_t* desc,
                         const std::string& ros_topic) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  const std::string name = "rt" + ros_topic;
  const dds_entity_t t = dds_create_topic(pp, desc, name.c_str(), nullptr, nullptr);
  const dds_entity_t r = t < 0 ? t : dds_create_reader(pp, t, q, nullptr);
  dds_delete_qos(q);
  std::printf("crtk: reading %s (%s)\n", name.c_str(), desc->m_typename);
  return r;
}

bool matched(dds_entity_t reader) {
  dds_subscription_matched_status_t st{};
  return dds_get_subscription_matched_status(reader, &st) == 0 && st.current_count > 0;
}

// Reads --min-count samples of each CRTK command topic (or until --timeout); 0 if all passed.
int run_crtk(dds_entity_t pp, const Args& args) {
  Crtk c;
  c.cp = crtk_reader(pp, &geometry_msgs_msg_dds__PoseStamped__desc, args.topic + "/servo_cp");
  c.jaw = crtk_reader(pp, &sensor_msgs_msg_dds__JointState__desc, args.topic + "/jaw/servo_jp");
  c.state = crtk_reader(pp, &crtk_msgs_msg_dds__StringStamped__desc, args.topic + "/state_command");
  if (c.cp < 0 || c.jaw < 0 || c.state < 0) return 1;
  const dds_time_t deadline = dds_time() + DDS_SECS(args.timeout_s);
  // Ready once every reader has matched a writer (the publisher waits for this file).
  if (const char* ready = std::getenv("OPENMASTER_INTEROP_READY"); ready != nullptr) {
    while (!(matched(c.cp) && matched(c.jaw) && matched(c.state)) && dds_time() < deadline) {
      dds_sleepfor(DDS_MSECS(5));
    }
    if (FILE* f = std::fopen(ready, "w"); f != nullptr) std::fclose(f);
  }
  const dds_entity_t ws = dds_create_waitset(pp);
  for (dds_entity_t r : {c.cp, c.jaw, c.state}) {
    dds_waitset_attach(ws, dds_create_readcondition(r, DDS_ANY_STATE), 0);
  }
  const int n = args.min_count;
  while ((c.n_cp < n || c.n_jaw < n || c.n_state < n) && g_stop == 0 && dds_time() < deadline) {
    dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(100));
    take_crtk<geometry_msgs_msg_dds__PoseStamped_>(c.cp, c.n_cp,
                                                   [&c](const auto& m) { on_servo_cp(c, m); });
    take_crtk<sensor_msgs_msg_dds__JointState_>(c.jaw, c.n_jaw,
                                                [&c](const auto& m) { on_jaw_servo_jp(c, m); });
    take_crtk<crtk_msgs_msg_dds__StringStamped_>(c.state, c.n_state,
                                                 [&c](const auto& m) { on_state_command(c, m); });
  }
  std::printf(
      "IDL-only CRTK subscriber: servo_cp %d/%d (%d with stamp 0), jaw/servo_jp %d/%d, "
      "state_command %d/%d, field failures %d\n",
      c.n_cp, n, c.invalid, c.n_jaw, n, c.n_state, n, failures);
  return c.n_cp >= n && c.n_jaw >= n && c.n_state >= n && failures == 0 ? 0 : 1;
}

// --- CRTK session (--type crtk_session): the follower's crtk endpoint, per arm <topic>/servo_cp,
// <topic>/jaw/servo_jp, <topic>/state_command with <side> = right, left, until SIGTERM.
struct CrtkArm {
  const char* side = "";
  std::string frame_id;  // expected servo_cp frame: <side>_rcm
  dds_entity_t cp = 0, jaw = 0, state = 0;
  int n_cp = 0, n_jaw = 0, n_state = 0, n_disable = 0;
  int64_t prev_stamp = 0;
  double max_age_ms = 0, max_back_ms = 0, max_axis_rad = 0;
  std::array<double, 3> lo{}, hi{};
  double jaw_lo = 0, jaw_hi = 0;
};

// A command stamp: never 0 (the follower sends nothing invalid), near the wall clock.
void check_command_stamp(const char* what, int k, const builtin_interfaces_msg_dds__Time_& t,
                         double& max_age_ms) {
  const int64_t stamp = static_cast<int64_t>(t.sec) * 1000000000 + t.nanosec;
  if (stamp == 0) fail(what, k, "header.stamp (0: invalid, never sent)");
  if (t.nanosec >= 1000000000U) fail(what, k, "header.stamp.nanosec", t.nanosec);
  const double age_ms = static_cast<double>(wall_ns() - stamp) * 1e-6;
  if (!(std::fabs(age_ms) < 5000.0)) fail(what, k, "header.stamp (ms from wall clock)", age_ms);
  max_age_ms = std::max(max_age_ms, std::fabs(age_ms));
}

// servo_cp: the tool target in the arm's RCM frame (the port frame P, z into the patient): a
// finite tip position inside the patient (z > 0, within 0.5 m of the RCM), a unit quaternion,
// and the shaft axis (the orientation's z) through the RCM point toward the tip.
void on_session_servo_cp(CrtkArm& a, const geometry_msgs_msg_dds__PoseStamped_& m) {
  const int k = a.n_cp;
  check_command_stamp(a.side, k, m.header.stamp, a.max_age_ms);
  const int64_t stamp =
      static_cast<int64_t>(m.header.stamp.sec) * 1000000000 + m.header.stamp.nanosec;
  if (k > 0) {
    const double back_ms = static_cast<double>(a.prev_stamp - stamp) * 1e-6;
    a.max_back_ms = std::max(a.max_back_ms, back_ms);
    if (back_ms > 5.0) fail(a.side, k, "servo_cp header.stamp (ms before the previous)", back_ms);
  }
  a.prev_stamp = stamp;
  if (m.header.frame_id == nullptr || a.frame_id != m.header.frame_id) {
    fail(a.side, k, "servo_cp header.frame_id");
  }
  const std::array<double, 3> p{m.pose.position.x, m.pose.position.y, m.pose.position.z};
  const double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
  if (!std::isfinite(r) || !(p[2] > 0.0) || r > 0.5) fail(a.side, k, "servo_cp position", r);
  for (int i = 0; i < 3; ++i) {
    a.lo[i] = k == 0 ? p[i] : std::min(a.lo[i], p[i]);
    a.hi[i] = k == 0 ? p[i] : std::max(a.hi[i], p[i]);
  }
  const double x = m.pose.orientation.x, y = m.pose.orientation.y, z = m.pose.orientation.z,
               w = m.pose.orientation.w;
  const double n = std::sqrt(x * x + y * y + z * z + w * w);
  if (!(std::fabs(n - 1.0) < 1e-9)) fail(a.side, k, "servo_cp orientation (unit)", n);
  // z axis of the rotation (third column of R) against the direction RCM → tip.
  const std::array<double, 3> zs{2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)};
  if (r > 1e-6) {
    const double c = (zs[0] * p[0] + zs[1] * p[1] + zs[2] * p[2]) / r;
    a.max_axis_rad = std::max(a.max_axis_rad, std::acos(std::clamp(c, -1.0, 1.0)));
  }
}

void on_session_jaw(const Args& args, CrtkArm& a, const sensor_msgs_msg_dds__JointState_& m) {
  const int k = a.n_jaw;
  double unused = 0;
  check_command_stamp(a.side, k, m.header.stamp, unused);
  if (m.name._length != 1 || m.name._buffer[0] == nullptr ||
      std::strcmp(m.name._buffer[0], "jaw") != 0) {
    fail(a.side, k, "jaw/servo_jp name ([jaw])");
  }
  if (m.position._length != 1) return fail(a.side, k, "jaw/servo_jp position count");
  const double v = m.position._buffer[0];
  if (!(v >= std::min(args.jaw_open, args.jaw_closed) &&
        v <= std::max(args.jaw_open, args.jaw_closed))) {
    fail(a.side, k, "jaw/servo_jp position", v);
  }
  a.jaw_lo = k == 0 ? v : std::min(a.jaw_lo, v);
  a.jaw_hi = k == 0 ? v : std::max(a.jaw_hi, v);
  if (m.velocity._length != 0) fail(a.side, k, "jaw/servo_jp velocity (empty)");
  if (m.effort._length != 0) fail(a.side, k, "jaw/servo_jp effort (empty)");
}

void on_session_state(CrtkArm& a, const crtk_msgs_msg_dds__StringStamped_& m) {
  double unused = 0;
  check_command_stamp(a.side, a.n_state, m.header.stamp, unused);
  const char* s = m.string_ != nullptr ? m.string_ : "";
  if (std::strcmp(s, "disable") == 0) ++a.n_disable;
  if (std::strcmp(s, "enable") != 0 && std::strcmp(s, "home") != 0 &&
      std::strcmp(s, "disable") != 0) {
    fail(a.side, a.n_state, "state_command (enable/home/disable)");
  }
  std::printf("%s: state_command '%s'\n", a.side, s);
}

// Per arm: counts and what was measured; false if a count check fails.
bool report_crtk_arm(const Args& args, const CrtkArm& a) {
  double motion = 0;
  for (int i = 0; i < 3; ++i) motion = std::max(motion, a.hi[i] - a.lo[i]);
  std::printf(
      "%s: %d servo_cp, %d jaw/servo_jp, %d state_command (%d disable); tip range %.4f m, shaft "
      "axis off the RCM-to-tip line by at most %.2e rad, jaw %.4f..%.4f rad, largest |stamp - "
      "wall clock| %.2f ms, largest stamp step back %.3f ms\n",
      a.side, a.n_cp, a.n_jaw, a.n_state, a.n_disable, motion, a.max_axis_rad, a.jaw_lo, a.jaw_hi,
      a.max_age_ms, a.max_back_ms);
  // The jaw is sent at least every 10 servo_cp (and when it changes): a tenth of the count.
  const int min_jaw = std::max(1, args.min_count / 10);
  const bool ok = a.n_cp >= args.min_count && a.n_jaw >= min_jaw && a.n_disable >= 1 &&
                  motion >= args.min_motion && a.max_axis_rad < 1e-6;
  if (!ok) {
    std::fprintf(stderr,
                 "%s: expected >= %d servo_cp, >= %d jaw/servo_jp, a 'disable' at exit, a tip "
                 "range >= %.4f m and the shaft axis through the RCM\n",
                 a.side, args.min_count, min_jaw, args.min_motion);
  }
  return ok;
}

int run_crtk_session(dds_entity_t pp, const Args& args) {
  std::array<CrtkArm, 2> arms;
  arms[0].side = "right";
  arms[1].side = "left";
  const dds_entity_t ws = dds_create_waitset(pp);
  for (CrtkArm& a : arms) {
    const std::string ns = for_side(args.topic, a.side).substr(2);  // the ROS name
    a.frame_id = std::string(a.side) + "_rcm";
    a.cp = crtk_reader(pp, &geometry_msgs_msg_dds__PoseStamped__desc, ns + "/servo_cp");
    a.jaw = crtk_reader(pp, &sensor_msgs_msg_dds__JointState__desc, ns + "/jaw/servo_jp");
    a.state = crtk_reader(pp, &crtk_msgs_msg_dds__StringStamped__desc, ns + "/state_command");
    if (a.cp < 0 || a.jaw < 0 || a.state < 0) return 1;
    for (dds_entity_t r : {a.cp, a.jaw, a.state}) {
      dds_waitset_attach(ws, dds_create_readcondition(r, DDS_ANY_STATE), 0);
    }
  }
  std::fflush(stdout);
  const dds_time_t deadline = dds_time() + DDS_SECS(args.timeout_s);
  bool last = false;
  while (!last) {
    last = g_stop != 0 || dds_time() >= deadline;  // one more pass after the stop
    if (!last) dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(100));
    for (CrtkArm& a : arms) {
      take_crtk<geometry_msgs_msg_dds__PoseStamped_>(
          a.cp, a.n_cp, [&a](const auto& m) { on_session_servo_cp(a, m); });
      take_crtk<sensor_msgs_msg_dds__JointState_>(
          a.jaw, a.n_jaw, [&](const auto& m) { on_session_jaw(args, a, m); });
      take_crtk<crtk_msgs_msg_dds__StringStamped_>(a.state, a.n_state,
                                                   [&a](const auto& m) { on_session_state(a, m); });
    }
  }
  bool ok = true;
  for (const CrtkArm& a : arms) ok = report_crtk_arm(args, a) && ok;
  std::printf("IDL-only CRTK command subscriber: field failures %d\n", failures);
  return ok && failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!parse(argc, argv, args)) {
    std::fprintf(
        stderr,
        "usage: %s --type joint_state|float64_multi_array|joint_trajectory|crtk|crtk_session "
        "--topic T "
        "[--relay T] [--min-count N] [--timeout S] [--velocity yes|no] [--jaw-open R] "
        "[--jaw-closed R] [--period-ns NS] [--min-motion R]\n",
        argv[0]);
    return 2;
  }
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  const char* env = std::getenv("ROS_DOMAIN_ID");
  const dds_domainid_t domain = env != nullptr ? static_cast<dds_domainid_t>(std::atoi(env)) : 0;
  // Loopback only: interface lo, no multicast, unicast peer localhost.
  const char* xml =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/>"
      "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
      "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32"
      "</MaxAutoParticipantIndex><Peers><Peer address=\"localhost\"/></Peers></Discovery>"
      "</Domain></CycloneDDS>";
  const dds_entity_t dom = dds_create_domain(domain, xml);
  if (dom < 0) {
    std::fprintf(stderr, "dds_create_domain: %s\n", dds_strretcode(dom));
    return 1;
  }
  const dds_entity_t pp = dds_create_participant(domain, nullptr, nullptr);
  if (args.type == Type::kCrtk || args.type == Type::kCrtkSession) {
    const int rc =
        pp < 0 ? 1 : (args.type == Type::kCrtk ? run_crtk(pp, args) : run_crtk_session(pp, args));
    dds_delete(dom);
    return rc;
  }
  std::array<Arm, 2> arms;
  arms[0].side = "right";
  arms[1].side = "left";
  if (pp < 0 || !open_arms(pp, args, arms)) {
    std::fprintf(stderr, "DDS entity creation failed\n");
    return 1;
  }
  const dds_entity_t ws = dds_create_waitset(pp);
  for (Arm& a : arms) dds_waitset_attach(ws, dds_create_readcondition(a.reader, DDS_ANY_STATE), 0);
  const dds_time_t deadline = dds_time() + DDS_SECS(args.timeout_s);
  while (g_stop == 0 && dds_time() < deadline) {
    dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(100));
    for (Arm& a : arms) take_all(args, a);
  }
  for (Arm& a : arms) take_all(args, a);
  bool ok = true;
  for (const Arm& a : arms) ok = report(args, a) && ok;
  dds_delete(dom);
  std::printf("IDL-only command subscriber: field failures %d\n", failures);
  return ok && failures == 0 ? 0 : 1;
}
