// A subscriber that knows OpenMaster only through msg/idl (compiled here by idlc) and the topic
// names in msg/README.md: no OpenMaster header, no OpenMaster library. It stands for any ROS 2
// node or bare DDS program. It receives `count` samples of rt/<ns>/left/master_state
// (openmaster_msgs::msg::dds_::MasterState_) and rt/<ns>/left/measured_cp
// (geometry_msgs::msg::dds_::PoseStamped_) and checks every field against the test pattern the
// publisher promises (openmaster_publisher.cpp), sample k = 0 .. count-1:
//   stamp_ns = 1e9 + 5e6·k, seq = 100 + k, side = 1 (left), clutch = k mod 2, flags = 15,
//   version = 1, position = (0.1 + 0.001k, −0.2 + 0.002k, 0.3 − 0.001k) m,
//   orientation = (0, 0, sin(0.005k), cos(0.005k)), wrist = (0.01k, −0.02k) rad,
//   grasp = k / (count − 1); PoseStamped: same position and orientation, frame_id
//   "console_world", stamp within 60 s of this machine's wall clock.
// Usage: interop_idl_subscriber <namespace> <count> <timeout_s> [console|console-wallclock].
// Domain: ROS_DOMAIN_ID (0 if unset). Confined to loopback by its own CycloneDDS configuration.
//
// With `console` the publisher is `openmaster console --transport dds` (simulated devices and
// operator), whose values are not known in advance; every field is then checked against what
// the message promises (msg/README.md) instead: both hands' MasterState — side of the topic,
// version 1, no reserved flag, clutch 0/1, seq +1 per sample, stamp_ns +5 ms per sample
// (200 Hz), finite position within 2 m of W's origin, unit quaternion, finite wrist angles,
// grasp in [0, 1] — and the left PoseStamped k carries exactly the position and orientation of
// left MasterState k, frame_id "console_world", stamp within 60 s of the wall clock when the
// sample is valid and 0 when it is not (CRTK: invalid data).
// With `console-wallclock` (a console on its devices, `--devices hardware`: its cycles on the wall
// clock) the same, except that stamp_ns only has to increase, and the mean period over the
// samples is printed ("mean period … ms").

#include <dds/dds.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "geometry_msgs/msg/PoseStamped.h"
#include "openmaster_msgs/msg/MasterState.h"

namespace {

int failures = 0;

void check(bool ok, const char* what, int k) {
  if (!ok) {
    ++failures;
    if (failures < 20) std::fprintf(stderr, "sample %d: %s wrong\n", k, what);
  }
}
void check_near(double got, double want, const char* what, int k) {
  if (!(std::fabs(got - want) <= 1e-12)) {
    ++failures;
    if (failures < 20)
      std::fprintf(stderr, "sample %d: %s = %.17g, expected %.17g\n", k, what, got, want);
  }
}

int64_t wall_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void check_master(const openmaster_msgs_msg_dds__MasterState_& m, int k, int count) {
  check(m.stamp_ns == 1000000000LL + 5000000LL * k, "stamp_ns", k);
  check(m.seq == static_cast<uint32_t>(100 + k), "seq", k);
  check(m.side == 1, "side", k);
  check(m.clutch == k % 2, "clutch", k);
  check(m.flags == 15, "flags", k);
  check(m.version == 1, "version", k);
  check_near(m.position[0], 0.1 + 0.001 * k, "position[0]", k);
  check_near(m.position[1], -0.2 + 0.002 * k, "position[1]", k);
  check_near(m.position[2], 0.3 - 0.001 * k, "position[2]", k);
  check_near(m.orientation[0], 0.0, "orientation[0]", k);
  check_near(m.orientation[1], 0.0, "orientation[1]", k);
  check_near(m.orientation[2], std::sin(0.005 * k), "orientation[2]", k);
  check_near(m.orientation[3], std::cos(0.005 * k), "orientation[3]", k);
  check_near(m.wrist[0], 0.01 * k, "wrist[0]", k);
  check_near(m.wrist[1], -0.02 * k, "wrist[1]", k);
  check_near(m.grasp, static_cast<double>(k) / (count - 1), "grasp", k);
}

void check_pose(const geometry_msgs_msg_dds__PoseStamped_& p, int k) {
  check(p.header.frame_id != nullptr && std::strcmp(p.header.frame_id, "console_world") == 0,
        "header.frame_id", k);
  const int64_t stamp =
      static_cast<int64_t>(p.header.stamp.sec) * 1000000000 + p.header.stamp.nanosec;
  check(p.header.stamp.nanosec < 1000000000U, "header.stamp.nanosec", k);
  check(std::llabs(stamp - wall_ns()) < 60LL * 1000000000, "header.stamp", k);
  check_near(p.pose.position.x, 0.1 + 0.001 * k, "pose.position.x", k);
  check_near(p.pose.position.y, -0.2 + 0.002 * k, "pose.position.y", k);
  check_near(p.pose.position.z, 0.3 - 0.001 * k, "pose.position.z", k);
  check_near(p.pose.orientation.x, 0.0, "pose.orientation.x", k);
  check_near(p.pose.orientation.y, 0.0, "pose.orientation.y", k);
  check_near(p.pose.orientation.z, std::sin(0.005 * k), "pose.orientation.z", k);
  check_near(p.pose.orientation.w, std::cos(0.005 * k), "pose.orientation.w", k);
}

// Console mode: one hand's MasterState k given the previous one.
bool g_wallclock = false;  // console-wallclock: the stamps are the cycles' wall-clock times

void check_console_master(const openmaster_msgs_msg_dds__MasterState_& m,
                          const openmaster_msgs_msg_dds__MasterState_* prev, int side, int k) {
  check(m.side == side, "side", k);
  check(m.version == 1, "version", k);
  check((m.flags & ~15U) == 0, "flags (reserved bits)", k);
  check(m.clutch == 0 || m.clutch == 1, "clutch", k);
  if (prev != nullptr) {
    check(m.seq == prev->seq + 1, "seq (+1)", k);
    if (g_wallclock) {
      check(m.stamp_ns > prev->stamp_ns, "stamp_ns (increasing)", k);
    } else {
      check(m.stamp_ns - prev->stamp_ns == 5000000, "stamp_ns (+5 ms)", k);
    }
  }
  double n2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    check(std::isfinite(m.position[i]) && std::fabs(m.position[i]) < 2.0, "position", k);
  }
  for (int i = 0; i < 4; ++i) n2 += m.orientation[i] * m.orientation[i];
  check(std::fabs(std::sqrt(n2) - 1.0) < 1e-9, "orientation (unit)", k);
  check(std::isfinite(m.wrist[0]) && std::isfinite(m.wrist[1]), "wrist", k);
  check(m.grasp >= 0.0 && m.grasp <= 1.0, "grasp", k);
}

void check_console_pose(const geometry_msgs_msg_dds__PoseStamped_& p,
                        const openmaster_msgs_msg_dds__MasterState_& m, int k) {
  check(p.header.frame_id != nullptr && std::strcmp(p.header.frame_id, "console_world") == 0,
        "header.frame_id", k);
  const int64_t stamp =
      static_cast<int64_t>(p.header.stamp.sec) * 1000000000 + p.header.stamp.nanosec;
  if ((m.flags & 1U) != 0) {
    check(std::llabs(stamp - wall_ns()) < 60LL * 1000000000, "header.stamp (valid)", k);
  } else {
    check(stamp == 0, "header.stamp (invalid sample: 0)", k);
  }
  check(p.pose.position.x == m.position[0], "pose.position.x == master", k);
  check(p.pose.position.y == m.position[1], "pose.position.y == master", k);
  check(p.pose.position.z == m.position[2], "pose.position.z == master", k);
  check(p.pose.orientation.x == m.orientation[0], "pose.orientation.x == master", k);
  check(p.pose.orientation.y == m.orientation[1], "pose.orientation.y == master", k);
  check(p.pose.orientation.z == m.orientation[2], "pose.orientation.z == master", k);
  check(p.pose.orientation.w == m.orientation[3], "pose.orientation.w == master", k);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4 && !(argc == 5 && (std::strcmp(argv[4], "console") == 0 ||
                                   std::strcmp(argv[4], "console-wallclock") == 0))) {
    std::fprintf(stderr, "usage: %s <namespace> <count> <timeout_s> [console|console-wallclock]\n",
                 argv[0]);
    return 2;
  }
  const bool console = argc == 5;
  g_wallclock = console && std::strcmp(argv[4], "console-wallclock") == 0;
  const std::string ns = argv[1];
  const int count = std::atoi(argv[2]);
  const int timeout_s = std::atoi(argv[3]);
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
  // Reliable, volatile (as the ROS 2 default profile), but keep-all instead of keep-last 10 so a
  // test machine under load cannot overwrite samples in this reader before they are checked.
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  const std::string ms_name = "rt/" + ns + "/left/master_state";
  const std::string cp_name = "rt/" + ns + "/left/measured_cp";
  const std::string right_name = "rt/" + ns + "/right/master_state";
  const dds_entity_t ms_topic = dds_create_topic(pp, &openmaster_msgs_msg_dds__MasterState__desc,
                                                 ms_name.c_str(), nullptr, nullptr);
  const dds_entity_t cp_topic = dds_create_topic(pp, &geometry_msgs_msg_dds__PoseStamped__desc,
                                                 cp_name.c_str(), nullptr, nullptr);
  const dds_entity_t ms_reader = dds_create_reader(pp, ms_topic, qos, nullptr);
  const dds_entity_t cp_reader = dds_create_reader(pp, cp_topic, qos, nullptr);
  // Console mode: the right hand's MasterState too (the console waits for both hands' readers).
  dds_entity_t right_reader = 0;
  if (console) {
    const dds_entity_t right_topic = dds_create_topic(
        pp, &openmaster_msgs_msg_dds__MasterState__desc, right_name.c_str(), nullptr, nullptr);
    right_reader = dds_create_reader(pp, right_topic, qos, nullptr);
  }
  dds_delete_qos(qos);
  if (ms_reader < 0 || cp_reader < 0 || right_reader < 0) {
    std::fprintf(stderr, "reader creation failed\n");
    return 1;
  }
  // Ready: every reader has matched a writer (the publisher's writers matching us is the other
  // half of discovery). With OPENMASTER_INTEROP_READY set, say so by creating that file; the
  // test publisher waits for it before its first sample, so none is sent before we can take it.
  if (const char* ready = std::getenv("OPENMASTER_INTEROP_READY"); ready != nullptr) {
    const dds_time_t match_deadline = dds_time() + DDS_SECS(timeout_s);
    const auto matched = [](dds_entity_t reader) {
      dds_subscription_matched_status_t st{};
      return reader == 0 ||
             (dds_get_subscription_matched_status(reader, &st) == 0 && st.current_count > 0);
    };
    while (!(matched(ms_reader) && matched(cp_reader) && matched(right_reader)) &&
           dds_time() < match_deadline) {
      dds_sleepfor(DDS_MSECS(5));
    }
    if (FILE* f = std::fopen(ready, "w"); f != nullptr) std::fclose(f);
  }
  const dds_entity_t ws = dds_create_waitset(pp);
  dds_waitset_attach(ws, dds_create_readcondition(ms_reader, DDS_ANY_STATE), 0);
  dds_waitset_attach(ws, dds_create_readcondition(cp_reader, DDS_ANY_STATE), 1);

  if (console) {
    dds_waitset_attach(ws, dds_create_readcondition(right_reader, DDS_ANY_STATE), 2);
  }
  // Console mode keeps every sample (values are compared across topics after reception).
  std::vector<openmaster_msgs_msg_dds__MasterState_> left, right;
  std::vector<geometry_msgs_msg_dds__PoseStamped_> poses;
  std::vector<std::string> frame_ids;
  int got_ms = 0;
  int got_cp = 0;
  int got_right = 0;
  const int need_right = console ? count : 0;
  const dds_time_t deadline = dds_time() + DDS_SECS(timeout_s);
  while ((got_ms < count || got_cp < count || got_right < need_right) && dds_time() < deadline) {
    dds_waitset_wait_until(ws, nullptr, 0, deadline);
    void* samples[1] = {nullptr};
    dds_sample_info_t si{};
    while (dds_take(ms_reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) {
        const auto& m = *static_cast<const openmaster_msgs_msg_dds__MasterState_*>(samples[0]);
        if (console) {
          if (got_ms < count) left.push_back(m);
        } else if (got_ms < count) {
          check_master(m, got_ms, count);
        }
        ++got_ms;
      }
      dds_return_loan(ms_reader, samples, 1);
      samples[0] = nullptr;
    }
    while (console && dds_take(right_reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) {
        const auto& m = *static_cast<const openmaster_msgs_msg_dds__MasterState_*>(samples[0]);
        if (got_right < count) right.push_back(m);
        ++got_right;
      }
      dds_return_loan(right_reader, samples, 1);
      samples[0] = nullptr;
    }
    while (dds_take(cp_reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) {
        const auto& p = *static_cast<const geometry_msgs_msg_dds__PoseStamped_*>(samples[0]);
        if (console) {
          if (got_cp < count) {
            poses.push_back(p);
            frame_ids.emplace_back(p.header.frame_id != nullptr ? p.header.frame_id : "");
          }
        } else if (got_cp < count) {
          check_pose(p, got_cp);
        }
        ++got_cp;
      }
      dds_return_loan(cp_reader, samples, 1);
      samples[0] = nullptr;
    }
  }
  if (console) {
    for (std::size_t k = 0; k < left.size(); ++k) {
      check_console_master(left[k], k == 0 ? nullptr : &left[k - 1], 1, static_cast<int>(k));
    }
    for (std::size_t k = 0; k < right.size(); ++k) {
      check_console_master(right[k], k == 0 ? nullptr : &right[k - 1], 0, static_cast<int>(k));
    }
    for (std::size_t k = 0; k < poses.size() && k < left.size(); ++k) {
      poses[k].header.frame_id = frame_ids[k].data();
      check_console_pose(poses[k], left[k], static_cast<int>(k));
    }
    int engaged = 0;
    for (const auto& m : left) engaged += m.clutch;
    std::printf("console: left seq %u..%u, %d engaged; right %d samples\n",
                left.empty() ? 0U : left.front().seq, left.empty() ? 0U : left.back().seq, engaged,
                got_right);
    if (left.size() > 1) {
      std::printf("console: left mean period %.4f ms\n",
                  static_cast<double>(left.back().stamp_ns - left.front().stamp_ns) * 1e-6 /
                      static_cast<double>(left.size() - 1));
    }
  }
  dds_delete(dom);
  std::printf("IDL-only subscriber: MasterState %d/%d, PoseStamped %d/%d, field failures %d\n",
              got_ms, count, got_cp, count, failures);
  if (console && got_right < count) ++failures;
  return (got_ms >= count && got_cp >= count && failures == 0) ? 0 : 1;
}
