// The CRTK topics (link/crtk_topics.hpp) on loopback DDS, one process: servo_cp and
// state_command decoded field by field from their CDR bytes by a plain DDS reader (the worked
// PoseStamped layout of ecosystem.md §3.3: frame "world" → 84 bytes), measured_cp with CRTK's
// invalid stamp 0 and with a bad pose, operating_state with an unknown state.

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "crtk_msgs/msg/StringStamped.h"
#include "geometry_msgs/msg/PoseStamped.h"
#include "link/crtk_topics.hpp"

namespace {

using namespace openmaster::link;

DdsConfig test_config() {
  DdsConfig c;
  c.domain_id = 1 + static_cast<int>((getpid() + 113) % 200);
  return c;
}

std::vector<uint8_t> take_cdr(const DdsParticipant& p, const dds_topic_descriptor_t* desc,
                              const std::string& topic, const std::function<bool()>& publish) {
  const dds_entity_t pp =
      dds_create_participant(static_cast<dds_domainid_t>(p.domain_id()), nullptr, nullptr);
  const dds_entity_t t = dds_create_topic(pp, desc, topic.c_str(), nullptr, nullptr);
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  const dds_entity_t r = dds_create_reader(pp, t, q, nullptr);
  dds_delete_qos(q);
  std::vector<uint8_t> out;
  for (int i = 0; i < 1000 && out.empty(); ++i) {
    if (i % 20 == 0) (void)publish();
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t si{};
    if (dds_takecdr(r, &sd, 1, &si, DDS_ANY_STATE) > 0) {
      const uint32_t n = ddsi_serdata_size(sd);
      out.resize(n);
      ddsi_serdata_to_ser(sd, 0, n, out.data());
      ddsi_serdata_unref(sd);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  dds_delete(pp);
  return out;
}

template <class T>
T at(const std::vector<uint8_t>& b, std::size_t body_offset) {
  T v{};
  std::memcpy(&v, b.data() + 4 + body_offset, sizeof(T));
  return v;
}

TEST(CrtkTopics, ServoCpDecodesFieldByFieldAsTheWorkedLayout) {
  DdsParticipant p(test_config());
  PoseWriter w(p, "/PSM1/servo_cp", "world", {});
  CrtkPose pose;
  pose.stamp_ros_ns = 12'000'000'345;
  pose.position_m = {0.01, -0.02, 0.03};
  pose.orientation_xyzw = {0.0, 0.0, std::sin(0.1), std::cos(0.1)};
  const std::vector<uint8_t> b = take_cdr(p, &geometry_msgs_msg_dds__PoseStamped__desc,
                                          "rt/PSM1/servo_cp", [&] { return w.publish(pose); });
  ASSERT_EQ(b.size(), 84u);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[1], 0x01);  // CDR_LE
  EXPECT_EQ(at<int32_t>(b, 0), 12);
  EXPECT_EQ(at<uint32_t>(b, 4), 345u);
  EXPECT_EQ(at<uint32_t>(b, 8), 6u);  // "world" + NUL
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(b.data() + 4 + 12)), "world");
  EXPECT_EQ(at<double>(b, 24), 0.01);
  EXPECT_EQ(at<double>(b, 32), -0.02);
  EXPECT_EQ(at<double>(b, 40), 0.03);
  EXPECT_EQ(at<double>(b, 64), std::sin(0.1));
  EXPECT_EQ(at<double>(b, 72), std::cos(0.1));
}

TEST(CrtkTopics, StateCommandDecodesFieldByField) {
  DdsParticipant p(test_config());
  StringStampedWriter w(p, "/PSM1/state_command", {});
  const std::vector<uint8_t> b =
      take_cdr(p, &crtk_msgs_msg_dds__StringStamped__desc, "rt/PSM1/state_command",
               [&] { return w.publish("enable", 7'000'000'001); });
  ASSERT_GE(b.size(), 4u + 12u + 4u + 7u);
  EXPECT_EQ(at<int32_t>(b, 0), 7);
  EXPECT_EQ(at<uint32_t>(b, 4), 1u);
  EXPECT_EQ(at<uint32_t>(b, 8), 1u);   // frame_id ""
  EXPECT_EQ(at<uint32_t>(b, 16), 7u);  // "enable" + NUL, aligned to 4 after the 1-byte frame_id
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(b.data() + 4 + 20)), "enable");
}

TEST(CrtkTopics, ReadersHonourInvalidStampsAndDropBadSamples) {
  DdsParticipant p(test_config());
  std::mutex m;
  std::vector<CrtkPose> poses;
  std::vector<CrtkOperating> states;
  PoseReader pr(p, "/PSM1/local/measured_cp", {}, [&](const CrtkPose& x) {
    std::lock_guard l(m);
    poses.push_back(x);
  });
  OperatingStateReader sr(p, "/PSM1/operating_state", {}, [&](const CrtkOperating& x) {
    std::lock_guard l(m);
    states.push_back(x);
  });
  PoseWriter pw(p, "/PSM1/local/measured_cp", "PSM1_rcm", {});
  OperatingStateWriter sw(p, "/PSM1/operating_state", {});
  for (int i = 0; i < 1000 && (pw.matched_subscribers() < 1 || sw.matched_subscribers() < 1); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  CrtkPose good;
  good.stamp_ros_ns = 5;
  good.position_m = {0.1, 0.2, 0.3};
  CrtkPose invalid = good;
  invalid.stamp_ros_ns = 0;  // CRTK: invalid data
  CrtkPose bad = good;
  bad.position_m[1] = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(pw.publish(good));
  ASSERT_TRUE(pw.publish(invalid));
  ASSERT_TRUE(pw.publish(bad));
  ASSERT_TRUE(sw.publish({.stamp_ros_ns = 5, .state = CrtkState::kEnabled, .is_homed = true}));
  ASSERT_TRUE(sw.publish({.stamp_ros_ns = 6, .state = CrtkState::kFault, .is_homed = true}));
  for (int i = 0; i < 1000; ++i) {
    {
      std::lock_guard l(m);
      if (poses.size() >= 2 && states.size() >= 2 && pr.malformed() >= 1) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::lock_guard l(m);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_TRUE(poses[0].valid);
  EXPECT_EQ(poses[0].position_m[2], 0.3);
  EXPECT_FALSE(poses[1].valid);            // stamp 0
  EXPECT_EQ(poses[1].position_m[2], 0.0);  // its content is not used
  EXPECT_EQ(pr.malformed(), 1u);
  ASSERT_EQ(states.size(), 2u);
  EXPECT_TRUE(states[0].ready());
  EXPECT_EQ(states[1].state, CrtkState::kFault);
  EXPECT_FALSE(states[1].ready());
}

}  // namespace
