// The ros2_joint endpoint's topics (link/ros2_joint.hpp) on loopback DDS, one process:
//   - each command type (JointState, Float64MultiArray, JointTrajectory) taken by a plain DDS
//     reader as serialized bytes and decoded field by field from the CDR rules alone
//     (ecosystem.md §3.3: XCDR1, alignment from the body start), as a ROS 2 node that only has
//     the IDL would — no OpenMaster type involved on the reading side;
//   - the JointState reader matches names in any order and reports a missing name, NaN, wrong
//     lengths with the joint concerned, never half-filled;
//   - setup errors name what and where.
// Every participant is confined to lo (DdsConfig defaults) on a per-process domain.

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>
#include <sys/uio.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "link/dds_transport.hpp"
#include "link/ros2_joint.hpp"
#include "sensor_msgs/msg/JointState.h"
#include "std_msgs/msg/Float64MultiArray.h"
#include "trajectory_msgs/msg/JointTrajectory.h"

namespace {

using namespace openmaster::link;

DdsConfig test_config() {
  DdsConfig c;
  c.domain_id = 1 + static_cast<int>((getpid() + 77) % 200);
  return c;
}

const std::vector<std::string> kNames{"j1", "j2", "j3", "j4", "j5", "j6", "j7", "jaw"};

// A plain reader on `participant`'s domain that takes serialized samples.
struct RawReader {
  dds_entity_t participant = 0, reader = 0;
  RawReader(const DdsParticipant& p, const dds_topic_descriptor_t* desc, const std::string& name) {
    participant =
        dds_create_participant(static_cast<dds_domainid_t>(p.domain_id()), nullptr, nullptr);
    const dds_entity_t t = dds_create_topic(participant, desc, name.c_str(), nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
    reader = dds_create_reader(participant, t, q, nullptr);
    dds_delete_qos(q);
  }
  ~RawReader() { dds_delete(participant); }
  std::vector<uint8_t> take() const {
    for (int i = 0; i < 1000; ++i) {
      ddsi_serdata* sd = nullptr;
      dds_sample_info_t si{};
      if (dds_takecdr(reader, &sd, 1, &si, DDS_ANY_STATE) > 0) {
        const uint32_t n = ddsi_serdata_size(sd);
        std::vector<uint8_t> out(n);
        ddsi_serdata_to_ser(sd, 0, n, out.data());
        ddsi_serdata_unref(sd);
        if (si.valid_data) return out;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return {};
  }
};

// XCDR1 little-endian reader: alignment relative to the body (after the 4-byte header).
struct Cdr {
  const std::vector<uint8_t>& b;
  std::size_t at = 4;
  bool ok = true;
  explicit Cdr(const std::vector<uint8_t>& bytes) : b(bytes) {
    ok = b.size() >= 4 && b[0] == 0x00 && b[1] == 0x01;  // CDR_LE
  }
  void align(std::size_t n) {
    const std::size_t off = at - 4;
    at += (n - off % n) % n;
  }
  template <class T>
  T get() {
    align(sizeof(T));
    T v{};
    if (at + sizeof(T) > b.size()) {
      ok = false;
      return v;
    }
    std::memcpy(&v, b.data() + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  std::string str() {
    const auto n = get<uint32_t>();
    if (n == 0 || at + n > b.size()) {
      ok = false;
      return {};
    }
    std::string s(reinterpret_cast<const char*>(b.data() + at), n - 1);
    ok = ok && b[at + n - 1] == 0;
    at += n;
    return s;
  }
  std::vector<double> doubles() {
    const auto n = get<uint32_t>();
    std::vector<double> v;
    for (uint32_t i = 0; i < n && ok; ++i) v.push_back(get<double>());
    return v;
  }
  std::vector<std::string> strings() {
    const auto n = get<uint32_t>();
    std::vector<std::string> v;
    for (uint32_t i = 0; i < n && ok; ++i) v.push_back(str());
    return v;
  }
};

std::vector<double> positions() { return {0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7, 0.8}; }
std::vector<double> velocities() { return {1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 0.0}; }

TEST(Ros2Joint, JointStateCommandDecodesFieldByFieldFromItsCdr) {
  DdsParticipant p(test_config());
  JointWriter w(p, "/om_test/right/joint_command", JointMessageType::kJointState, kNames, {});
  EXPECT_EQ(w.topic(), "rt/om_test/right/joint_command");
  RawReader r(p, &sensor_msgs_msg_dds__JointState__desc, w.topic());
  ASSERT_TRUE(w.wait_for_subscribers(1, 5'000'000'000));
  const int64_t stamp = 1'700'000'000'123'456'789;
  ASSERT_TRUE(w.publish(positions(), velocities(), stamp));
  const std::vector<uint8_t> b = r.take();
  ASSERT_FALSE(b.empty());
  Cdr c(b);
  EXPECT_EQ(c.get<int32_t>(), 1'700'000'000);
  EXPECT_EQ(c.get<uint32_t>(), 123'456'789u);
  EXPECT_EQ(c.str(), "");  // frame_id
  EXPECT_EQ(c.strings(), kNames);
  EXPECT_EQ(c.doubles(), positions());  // distinct values per joint (Isaac Sim issue #480)
  EXPECT_EQ(c.doubles(), velocities());
  EXPECT_TRUE(c.doubles().empty());  // effort
  EXPECT_TRUE(c.ok);
}

TEST(Ros2Joint, Float64MultiArrayCommandDecodesFieldByFieldFromItsCdr) {
  DdsParticipant p(test_config());
  JointWriter w(p, "/fr3_position_controller/commands", JointMessageType::kFloat64MultiArray,
                kNames, {});
  RawReader r(p, &std_msgs_msg_dds__Float64MultiArray__desc, w.topic());
  ASSERT_TRUE(w.wait_for_subscribers(1, 5'000'000'000));
  ASSERT_TRUE(w.publish(positions(), velocities(), 5));
  const std::vector<uint8_t> b = r.take();
  ASSERT_FALSE(b.empty());
  Cdr c(b);
  EXPECT_EQ(c.get<uint32_t>(), 0u);  // layout.dim: empty
  EXPECT_EQ(c.get<uint32_t>(), 0u);  // layout.data_offset
  EXPECT_EQ(c.doubles(), positions());
  EXPECT_TRUE(c.ok);
}

TEST(Ros2Joint, JointTrajectoryCommandDecodesFieldByFieldFromItsCdr) {
  DdsParticipant p(test_config());
  JointWriter w(p, "/fr3_arm_controller/joint_trajectory", JointMessageType::kJointTrajectory,
                kNames, {}, 0.002);
  RawReader r(p, &trajectory_msgs_msg_dds__JointTrajectory__desc, w.topic());
  ASSERT_TRUE(w.wait_for_subscribers(1, 5'000'000'000));
  ASSERT_TRUE(w.publish(positions(), velocities(), 5));
  const std::vector<uint8_t> b = r.take();
  ASSERT_FALSE(b.empty());
  Cdr c(b);
  EXPECT_EQ(c.get<int32_t>(), 0);  // header.stamp 0: start now
  EXPECT_EQ(c.get<uint32_t>(), 0u);
  EXPECT_EQ(c.str(), "");
  EXPECT_EQ(c.strings(), kNames);
  EXPECT_EQ(c.get<uint32_t>(), 1u);  // one point
  EXPECT_EQ(c.doubles(), positions());
  EXPECT_EQ(c.doubles(), velocities());
  EXPECT_TRUE(c.doubles().empty());  // accelerations
  EXPECT_TRUE(c.doubles().empty());  // effort
  EXPECT_EQ(c.get<int32_t>(), 0);    // time_from_start: one period, 2 ms
  EXPECT_EQ(c.get<uint32_t>(), 2'000'000u);
  EXPECT_TRUE(c.ok);
}

struct Collected {
  std::mutex m;
  std::vector<JointSample> s;
  JointSampleHandler handler() {
    return [this](const JointSample& x) {
      std::lock_guard l(m);
      s.push_back(x);
    };
  }
  bool wait(std::size_t n) {
    for (int i = 0; i < 1000; ++i) {
      {
        std::lock_guard l(m);
        if (s.size() >= n) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
};

TEST(Ros2Joint, ReaderMatchesNamesAndReportsMalformedFeedbackWithTheJoint) {
  DdsParticipant p(test_config());
  Collected got;
  JointStateReader reader(p, "/om_test/right/joint_states", kNames, 7, {}, got.handler());
  RawJointStateWriter w(p, "/om_test/right/joint_states", {});
  ASSERT_TRUE(reader.wait_for_publishers(1, 5'000'000'000));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // 1. Any order, an extra name, no jaw (optional), no velocities.
  ASSERT_TRUE(w.publish({"j7", "j6", "extra", "j5", "j4", "j3", "j2", "j1"},
                        {7, 6, 99, 5, 4, 3, 2, 1}, {}, 42));
  // 2. j4 missing.
  ASSERT_TRUE(w.publish({"j1", "j2", "j3", "j5", "j6", "j7"}, {1, 2, 3, 5, 6, 7}, {}, 42));
  // 3. NaN in j3.
  ASSERT_TRUE(
      w.publish({"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, {1, 2, nan, 4, 5, 6, 7}, {}, 42));
  // 4. One position short.
  ASSERT_TRUE(w.publish({"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, {1, 2, 3, 4, 5, 6}, {}, 42));
  // 5. Velocity of the wrong length.
  ASSERT_TRUE(
      w.publish({"j1", "j2", "j3", "j4", "j5", "j6", "j7"}, {1, 2, 3, 4, 5, 6, 7}, {1, 2}, 42));
  ASSERT_TRUE(got.wait(5));
  std::lock_guard l(got.m);
  ASSERT_EQ(got.s.size(), 5u);
  const JointSample& ok = got.s[0];
  ASSERT_TRUE(ok.ok());
  for (int j = 0; j < 7; ++j) EXPECT_EQ(ok.position[static_cast<std::size_t>(j)], j + 1.0);
  EXPECT_FALSE(ok.present[7]);  // no jaw
  EXPECT_FALSE(ok.has_velocity);
  EXPECT_EQ(ok.stamp_ros_ns, 42);
  EXPECT_EQ(got.s[1].error, JointSampleError::kMissingName);
  EXPECT_EQ(got.s[1].joint, 3);  // j4
  EXPECT_EQ(got.s[2].error, JointSampleError::kNonFinite);
  EXPECT_EQ(got.s[2].joint, 2);  // j3
  EXPECT_EQ(got.s[3].error, JointSampleError::kLengthMismatch);
  EXPECT_EQ(got.s[4].error, JointSampleError::kLengthMismatch);
  for (std::size_t i = 1; i < 5; ++i) {
    EXPECT_EQ(got.s[i].count, 0) << i;  // never half-filled
    EXPECT_EQ(got.s[i].position[0], 0.0) << i;
  }
  EXPECT_EQ(reader.received(), 5u);
  EXPECT_EQ(reader.malformed(), 4u);
}

TEST(Ros2Joint, SetupErrorsNameWhatAndWhere) {
  DdsParticipant p(test_config());
  try {
    JointWriter w(p, "openmaster/right/joint_command", JointMessageType::kJointState, kNames, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'openmaster/right/joint_command' must be absolute"),
              std::string::npos)
        << e.what();
  }
  try {
    JointWriter w(p, "/a/b", JointMessageType::kJointState, {"j1", "j1"}, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rt/a/b: 'j1' appears twice"), std::string::npos)
        << e.what();
  }
}

}  // namespace
