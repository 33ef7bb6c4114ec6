// OpenMaster side of the CRTK command interop test: publishes a known pattern on an arm's CRTK
// command topics through link/crtk_topics.hpp (what the crtk endpoint sends), for the IDL-only
// subscriber (joint_command_subscriber.cpp, --type crtk) to check field by field. Sample
// k = 0 .. count-1, 200 Hz, on <prefix>/servo_cp, <prefix>/jaw/servo_jp, <prefix>/state_command:
//   servo_cp        PoseStamped, frame_id "rcm", position (0.01 + 0.001k, −0.02 + 0.0005k,
//                   −0.1 − 0.0002k) m, orientation a rotation of 0.01k rad about (1, 2, 2)/3;
//   jaw/servo_jp    JointState, name ["jaw"], position [0.3 + 0.002k] rad, no velocity/effort;
//   state_command   StringStamped, "enable", "disable", "pause", "resume", "home", "unhome"
//                   in turn;
// header.stamp the wall clock, except 0 (CRTK: invalid) on servo_cp and jaw/servo_jp when
// k mod 10 = 9. It starts once every writer has matched a reader and the subscriber says its
// readers have matched (the file OPENMASTER_INTEROP_READY names).
// Usage: interop_crtk_publisher <ros prefix, e.g. /itest/PSM1> <count>. Domain: ROS_DOMAIN_ID.

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <thread>

#include "link/crtk_topics.hpp"

namespace {

constexpr std::array<const char*, 6> kCommands{"enable", "disable", "pause",
                                               "resume", "home",    "unhome"};

bool wait_ready(openmaster::link::PoseWriter& cp, openmaster::link::JointWriter& jaw,
                openmaster::link::StringStampedWriter& state) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (cp.matched_subscribers() < 1 || jaw.matched_subscribers() < 1 ||
         state.matched_subscribers() < 1) {
    if (std::chrono::steady_clock::now() > until) {
      std::fprintf(stderr, "crtk publisher: no subscriber matched within 20 s\n");
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const char* ready = std::getenv("OPENMASTER_INTEROP_READY");
  if (ready == nullptr) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    return true;
  }
  while (!std::filesystem::exists(ready)) {
    if (std::chrono::steady_clock::now() > until) {
      std::fprintf(stderr, "crtk publisher: the subscriber's readers did not match in 20 s\n");
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace openmaster::link;
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s <ros prefix> <count>\n", argv[0]);
    return 2;
  }
  try {
    const std::string prefix = argv[1];
    const int count = std::atoi(argv[2]);
    DdsParticipant participant(DdsConfig{});
    const Ros2Qos qos{.reliable = true, .depth = 10};
    PoseWriter cp(participant, prefix + "/servo_cp", "rcm", qos);
    JointWriter jaw(participant, prefix + "/jaw/servo_jp", JointMessageType::kJointState, {"jaw"},
                    qos);
    StringStampedWriter state(participant, prefix + "/state_command", qos);
    if (!wait_ready(cp, jaw, state)) return 1;
    auto next = std::chrono::steady_clock::now();
    for (int k = 0; k < count; ++k) {
      const int64_t now = ros_time_now_ns();
      const int64_t stamp = k % 10 == 9 ? 0 : now;
      CrtkPose p;
      p.stamp_ros_ns = stamp;
      p.position_m = {0.01 + 0.001 * k, -0.02 + 0.0005 * k, -0.1 - 0.0002 * k};
      const double s = std::sin(0.005 * k);
      p.orientation_xyzw = {s / 3.0, 2.0 * s / 3.0, 2.0 * s / 3.0, std::cos(0.005 * k)};
      const std::array<double, 1> q{0.3 + 0.002 * k};
      if (!cp.publish(p) || !jaw.publish(q, {}, stamp) ||
          !state.publish(kCommands[static_cast<std::size_t>(k) % kCommands.size()], now)) {
        std::fprintf(stderr, "crtk publisher: write %d failed\n", k);
        return 1;
      }
      next += std::chrono::milliseconds(5);
      std::this_thread::sleep_until(next);
    }
    // Let reliable delivery finish before the writers go away.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::printf(
        "OpenMaster CRTK publisher: %d samples on %s/{servo_cp,jaw/servo_jp,state_command}\n",
        count, prefix.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "crtk publisher: %s\n", e.what());
    return 1;
  }
}
