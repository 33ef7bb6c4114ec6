// OpenMaster side of the interop test: publishes the test pattern described in
// idl_subscriber.cpp through link::MasterStatePublisher and link::CrtkViewPublisher (left hand,
// 200 Hz), after both endpoints have matched a reader and discovery has settled (0.5 s).
// Usage: interop_openmaster_publisher <namespace> <count>. Domain: ROS_DOMAIN_ID.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <thread>

#include "link/dds_transport.hpp"

int main(int argc, char** argv) {
  using namespace openmaster::link;
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s <namespace> <count>\n", argv[0]);
    return 2;
  }
  try {
    DdsConfig config;
    config.topic_namespace = argv[1];
    const int count = std::atoi(argv[2]);
    DdsParticipant participant(config);
    MasterStatePublisher master(participant, Side::kLeft);
    CrtkViewPublisher view(participant, Side::kLeft);
    constexpr int64_t kTimeout = 20'000'000'000;
    if (!master.wait_for_subscribers(1, kTimeout) || !view.wait_for_subscribers(1, kTimeout)) {
      std::fprintf(stderr, "publisher: no subscriber matched within 20 s\n");
      return 1;
    }
    // Our writers matching the readers does not yet mean the readers know our writers (discovery
    // runs in both directions); a volatile reader drops data from writers it has not matched.
    // The subscriber says when its readers have matched ours (OPENMASTER_INTEROP_READY names the
    // file it creates then); without it, allow discovery half a second.
    if (const char* ready = std::getenv("OPENMASTER_INTEROP_READY"); ready != nullptr) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (!std::filesystem::exists(ready)) {
        if (std::chrono::steady_clock::now() > until) {
          std::fprintf(stderr, "publisher: the subscriber's readers did not match within 20 s\n");
          return 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      // Both sides matched did not yet guarantee sample 0 to this volatile reader: one CI run on
      // a loaded machine received 49 of 50, the first missing. Give the reliable handshake
      // (heartbeat, acknack) 300 ms to settle first.
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    auto next = std::chrono::steady_clock::now();
    for (int k = 0; k < count; ++k) {
      MasterState s;
      s.stamp_ns = 1'000'000'000LL + 5'000'000LL * k;
      s.seq = static_cast<uint32_t>(100 + k);
      s.side = Side::kLeft;
      s.clutch = static_cast<uint8_t>(k % 2);
      s.flags = master_flags::kAll;
      s.position_W_m = {0.1 + 0.001 * k, -0.2 + 0.002 * k, 0.3 - 0.001 * k};
      s.orientation_W_xyzw = {0.0, 0.0, std::sin(0.005 * k), std::cos(0.005 * k)};
      s.wrist_rad = {0.01 * k, -0.02 * k};
      s.grasp = static_cast<double>(k) / (count - 1);
      if (!master.publish(s) || !view.publish(s, ros_time_now_ns())) {
        std::fprintf(stderr, "publisher: write %d failed\n", k);
        return 1;
      }
      next += std::chrono::milliseconds(5);
      std::this_thread::sleep_until(next);
    }
    // Let reliable delivery finish before the writers go away.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::printf("OpenMaster publisher: %d samples on %s\n", count, master.topic().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "publisher: %s\n", e.what());
    return 1;
  }
}
