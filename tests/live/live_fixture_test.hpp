#pragma once
// Shared by the live-server tests: a small two-hand session recording with known values, a
// runner for shell commands, and the npm tools folder (tests/live/live_js).

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "record/mcap_writer.hpp"
#include "record/ros_msgs.hpp"
#include "record/schema_catalogue.hpp"
#include "record/session_layout.hpp"
#include "record/session_msgs.hpp"
#include "support/test_tools.hpp"

namespace openmaster::live::live_test {
using namespace ::openmaster::record;  // the recording side of the live view

inline const std::filesystem::path kLiveJsDir = test_tools::js_dir("tests/live/live_js");

inline SchemaCatalogue project_catalogue() {
  SchemaCatalogue c = SchemaCatalogue::standard();
  c.load_directory("openmaster_msgs", std::filesystem::path(OPENMASTER_SOURCE_DIR) / "msg/msg");
  return c;
}

// A shell command's exit code and output (support/test_tools.hpp).
using CommandResult = test_tools::ShellResult;
inline CommandResult run_command(const std::string& command) { return test_tools::shell(command); }

// "" when node and the npm tools of tests/live/live_js are ready (installing them on first use),
// else the failure message naming what is missing (support/test_tools.hpp).
inline std::string prepare_live_js() {
  if (std::string why = test_tools::need_node(); !why.empty()) return why;
  return test_tools::need_npm_packages(
      kLiveJsDir, {"@foxglove/ws-protocol", "playwright-core", "ws", "@foxglove/rosmsg",
                   "@foxglove/rosmsg2-serialization"});
}

template <class Msg>
std::vector<uint8_t> cdr_bytes(const Msg& m) {
  std::vector<uint8_t> out;
  CdrWriter w(out);
  using record::encode;
  using ros::encode;
  encode(w, m);
  w.finish();
  return out;
}

// Values the recording holds, as functions of the sample index k (200 Hz) and the hand.
inline constexpr int kSamples = 300;
inline constexpr int64_t kPeriodNs = 5'000'000;
inline constexpr int64_t kStartNs = 1'700'000'000'000'000'000;
inline double leader_q(int k, int joint, int side) {
  return 0.4 * std::sin(2.0 * M_PI * 0.5 * k * 1e-3 * 5 + joint + 0.7 * side);
}
inline double follower_q(int k, int joint, int side) {
  return 0.3 * std::cos(2.0 * M_PI * 0.4 * k * 1e-3 * 5 + 0.5 * joint + side);
}
inline std::array<double, 3> tip(int k, int side) {
  const double t = k * 1e-3 * 5;
  return {0.45 + 0.02 * std::sin(t), (side == 0 ? -0.1 : 0.1) + 0.01 * t, 0.3};
}

// Writes kSamples messages per channel for both hands: leader and follower joints,
// follower_state, wrist/state, grasp. Returns the number of channels.
inline int write_session(const std::filesystem::path& path) {
  const SchemaCatalogue cat = project_catalogue();
  McapWriter w(path);
  struct Ids {
    uint16_t leader, follower, state, wrist, grasp;
  };
  std::array<Ids, 2> ids{};
  for (int s = 0; s < 2; ++s) {
    const std::string side = s == 0 ? "right" : "left";
    ids[s].leader = w.add_ros2_channel(session::topic(side, session::kLeaderJoints),
                                       session::kLeaderJoints.type, cat);
    ids[s].follower = w.add_ros2_channel(session::topic(side, session::kFollowerJoints),
                                         session::kFollowerJoints.type, cat);
    ids[s].state = w.add_ros2_channel(session::topic(side, session::kFollowerState),
                                      session::kFollowerState.type, cat);
    ids[s].wrist =
        w.add_ros2_channel(session::topic(side, session::kWrist), session::kWrist.type, cat);
    ids[s].grasp =
        w.add_ros2_channel(session::topic(side, session::kGrasp), session::kGrasp.type, cat);
  }
  for (int k = 0; k < kSamples; ++k) {
    const int64_t t = kStartNs + k * kPeriodNs;
    for (int s = 0; s < 2; ++s) {
      auto put = [&](uint16_t ch, const std::vector<uint8_t>& bytes) {
        w.write(McapMessage{ch, static_cast<uint32_t>(k), static_cast<uint64_t>(t),
                            static_cast<uint64_t>(t), bytes});
      };
      ros::JointState js;
      js.header.stamp = ros::Time::from_ns(t);
      for (int j = 0; j < 8; ++j) {
        js.name.push_back("joint" + std::to_string(j + 1));
        js.position.push_back(leader_q(k, j, s));
        js.velocity.push_back(0.0);
        js.effort.push_back(0.0);
      }
      put(ids[s].leader, cdr_bytes(js));
      ros::JointState fj;
      fj.header.stamp = ros::Time::from_ns(t);
      for (int j = 0; j < 7; ++j) {
        fj.name.push_back("fr3_joint" + std::to_string(j + 1));
        fj.position.push_back(follower_q(k, j, s));
        fj.velocity.push_back(0.0);
      }
      put(ids[s].follower, cdr_bytes(fj));
      link::FollowerState fs;
      fs.stamp_ns = t;
      fs.seq = static_cast<uint32_t>(k);
      fs.side = s == 0 ? link::Side::kRight : link::Side::kLeft;
      fs.state = k < kSamples / 2 ? link::AdapterState::kReleased : link::AdapterState::kEngaged;
      fs.reason = k < kSamples / 2 ? link::HoldReason::kReleased : link::HoldReason::kNone;
      fs.tip_F_m = tip(k, s);
      fs.target_F_m = fs.tip_F_m;
      fs.target_F_m[2] += 0.001;
      fs.jaw = 0.5;
      put(ids[s].state, cdr_bytes(fs));
      WristStateMsg ws;
      ws.stamp_ns = t;
      ws.side = static_cast<uint8_t>(s);
      ws.current_command_a = {0.1 * s + 0.2, 0.3};
      ws.current_reported_a = ws.current_command_a;
      ws.temperature_model_c = {30.0 + 0.01 * k, 31.0};
      ws.temperature_reported_c = ws.temperature_model_c;
      put(ids[s].wrist, cdr_bytes(ws));
      GraspStateMsg g;
      g.stamp_ns = t;
      g.side = static_cast<uint8_t>(s);
      g.ok = true;
      g.grasp = static_cast<double>(k) / kSamples;
      put(ids[s].grasp, cdr_bytes(g));
    }
  }
  w.close();
  return 10;
}

}  // namespace openmaster::live::live_test
