// DDS transport on loopback, one process: every MasterState delivered bit-exactly, malformed
// samples counted and dropped by reason, FollowerState and the CRTK view field by field.
// Every participant here is confined to lo (DdsConfig defaults) on a per-process domain and
// topic namespace, so concurrent test runs on the machine do not see each other.

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>
#include <sys/uio.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/config.hpp"
#include "crtk_msgs/msg/OperatingState.h"
#include "geometry_msgs/msg/PoseStamped.h"
#include "link/codec.hpp"
#include "link/dds_transport.hpp"
#include "openmaster_msgs/msg/FollowerState.h"
#include "openmaster_msgs/msg/MasterState.h"
#include "sensor_msgs/msg/JointState.h"
#include "sensor_msgs/msg/Joy.h"
#include "support/alloc_guard.hpp"

namespace openmaster::link {
namespace {

constexpr int64_t kSecond = 1'000'000'000;

DdsConfig test_config() {
  DdsConfig c;
  c.domain_id = 1 + static_cast<int>(getpid() % 200);
  c.topic_namespace = "om_test_" + std::to_string(getpid());
  return c;
}

MasterState valid_state(uint32_t seq, Side side) {
  MasterState s;
  s.stamp_ns = 1'000'000'000 + static_cast<int64_t>(seq) * 5'000'000;
  s.seq = seq;
  s.side = side;
  s.clutch = seq % 2;
  s.flags = master_flags::kAll;
  s.position_W_m = {0.1 + 1e-3 * seq, -0.2, 0.3};
  const double a = 0.01 * seq;
  s.orientation_W_xyzw = {0.0, 0.0, std::sin(a / 2), std::cos(a / 2)};
  s.wrist_rad = {0.2, -0.4};
  s.grasp = 0.25;
  return s;
}

// Collects what a handler receives; waits with a timeout.
template <class T>
class Collector {
 public:
  void add(const T& v) {
    std::lock_guard lock(m_);
    items_.push_back(v);
    cv_.notify_all();
  }
  bool wait_for(std::size_t n, int64_t timeout_ns) {
    std::unique_lock lock(m_);
    return cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                        [&] { return items_.size() >= n; });
  }
  std::vector<T> items() {
    std::lock_guard lock(m_);
    return items_;
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<T> items_;
};

// A raw DDS writer/reader on the participant's domain (the test speaks DDS directly to
// inject what a foreign or faulty peer could send).
struct RawEntities {
  dds_entity_t participant;
  explicit RawEntities(int domain) {
    participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  }
  ~RawEntities() { dds_delete(participant); }
  dds_entity_t topic(const dds_topic_descriptor_t* d, const std::string& name) const {
    return dds_create_topic(participant, d, name.c_str(), nullptr, nullptr);
  }
  static dds_qos_t* qos() {
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
    return q;
  }
  dds_entity_t writer(const dds_topic_descriptor_t* d, const std::string& name) const {
    dds_qos_t* q = qos();
    const auto w = dds_create_writer(participant, topic(d, name), q, nullptr);
    dds_delete_qos(q);
    return w;
  }
  dds_entity_t reader(const dds_topic_descriptor_t* d, const std::string& name) const {
    dds_qos_t* q = qos();
    const auto r = dds_create_reader(participant, topic(d, name), q, nullptr);
    dds_delete_qos(q);
    return r;
  }
};

bool wait_writer_matched(dds_entity_t w, int n) {
  for (int i = 0; i < 1000; ++i) {
    dds_publication_matched_status_t st{};
    dds_get_publication_matched_status(w, &st);
    if (static_cast<int>(st.current_count) >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// Takes one serialized sample from `reader`, waiting up to 5 s; returns its bytes.
std::vector<uint8_t> take_cdr(dds_entity_t reader) {
  for (int i = 0; i < 1000; ++i) {
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t si{};
    if (dds_takecdr(reader, &sd, 1, &si, DDS_ANY_STATE) > 0) {
      std::vector<uint8_t> bytes(ddsi_serdata_size(sd));
      ddsi_serdata_to_ser(sd, 0, bytes.size(), bytes.data());
      ddsi_serdata_unref(sd);
      if (si.valid_data) return bytes;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return {};
}

// Takes one loaned sample and calls f(sample) before the loan is returned.
template <class T, class F>
bool with_one(dds_entity_t reader, F&& f) {
  for (int i = 0; i < 1000; ++i) {
    void* samples[1] = {nullptr};
    dds_sample_info_t si{};
    if (dds_take(reader, samples, &si, 1, 1) > 0) {
      const bool valid = si.valid_data;
      if (valid) f(*static_cast<const T*>(samples[0]));
      dds_return_loan(reader, samples, 1);
      if (valid) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(DdsConfigTest, GeneratedXmlConfinesToLoopbackByDefault) {
  const std::string xml = dds_config_xml(DdsConfig{});
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Peer address=\"localhost\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<ParticipantIndex>auto</ParticipantIndex>"), std::string::npos) << xml;
}

TEST(DdsConfigTest, InterfaceAndPeersCanBeOverridden) {
  DdsConfig c;
  c.network_interface = "enp3s0";
  c.peers = {"10.0.0.2", "10.0.0.3"};
  c.allow_multicast = true;
  const std::string xml = dds_config_xml(c);
  EXPECT_NE(xml.find("name=\"enp3s0\""), std::string::npos);
  EXPECT_EQ(xml.find("name=\"lo\""), std::string::npos);
  EXPECT_NE(xml.find("<Peer address=\"10.0.0.2\"/><Peer address=\"10.0.0.3\"/>"),
            std::string::npos);
  EXPECT_EQ(xml.find("localhost"), std::string::npos);
  EXPECT_NE(xml.find("<AllowMulticast>true</AllowMulticast>"), std::string::npos);
  c.peers = {"a\"><Evil/"};
  EXPECT_THROW((void)dds_config_xml(c), std::invalid_argument);
}

TEST(DdsConfigTest, DomainComesFromRosDomainIdUnlessSet) {
  const char* old = std::getenv("ROS_DOMAIN_ID");
  const std::string saved = old != nullptr ? old : "";
  DdsConfig c;
  unsetenv("ROS_DOMAIN_ID");
  EXPECT_EQ(dds_resolve_domain_id(c), 0);
  setenv("ROS_DOMAIN_ID", "42", 1);
  EXPECT_EQ(dds_resolve_domain_id(c), 42);
  c.domain_id = 7;
  EXPECT_EQ(dds_resolve_domain_id(c), 7);
  c.domain_id = -1;
  setenv("ROS_DOMAIN_ID", "4x", 1);
  EXPECT_THROW((void)dds_resolve_domain_id(c), std::invalid_argument);
  setenv("ROS_DOMAIN_ID", "233", 1);
  EXPECT_THROW((void)dds_resolve_domain_id(c), std::invalid_argument);
  c.domain_id = 300;
  EXPECT_THROW((void)dds_resolve_domain_id(c), std::invalid_argument);
  if (old != nullptr) {
    setenv("ROS_DOMAIN_ID", saved.c_str(), 1);
  } else {
    unsetenv("ROS_DOMAIN_ID");
  }
}

TEST(DdsConfigTest, TopicNamesFollowRos2Mangling) {
  DdsConfig c;
  EXPECT_EQ(dds_topic_name(c, Side::kLeft, "master_state"), "rt/openmaster/left/master_state");
  EXPECT_EQ(dds_topic_name(c, Side::kRight, "gripper/measured_js"),
            "rt/openmaster/right/gripper/measured_js");
}

TEST(DdsParticipantTest, SecondParticipantWithOtherConfigOnSameDomainIsRefused) {
  const DdsConfig c = test_config();
  DdsParticipant a(c);
  DdsParticipant b(c);  // same config: shares the domain
  DdsConfig other = c;
  other.peers = {"127.0.0.1"};
  EXPECT_THROW(DdsParticipant bad(other), std::runtime_error);
}

class DdsLoopbackTest : public ::testing::Test {
 protected:
  DdsConfig config_ = test_config();
  DdsParticipant pub_participant_{config_};
  DdsParticipant sub_participant_{config_};
};

// The `dds` section of a command's --config.
struct DdsSection {
  DdsConfig dds;
  template <class V>
  void visit(V& v) {
    v("dds", dds);
  }
};

TEST(DdsConfigTest, ShippedConfigFileLoadsStrictlyAndIsTheLoopbackDefault) {
  DdsSection s;
  s.dds.topic_namespace = "changed";
  core::apply_file(s, std::string(OPENMASTER_SOURCE_DIR) + "/config/dds.yaml");
  EXPECT_EQ(dds_config_xml(s.dds), dds_config_xml(DdsConfig{}));
  EXPECT_EQ(s.dds.topic_namespace, "openmaster");
  EXPECT_EQ(s.dds.network_interface, "lo");
  EXPECT_FALSE(s.dds.allow_multicast);
  EXPECT_FALSE(s.dds.security.enabled);
  EXPECT_EQ(s.dds.partition, "");
}

TEST(DdsConfinementTest, OtherPartitionsAndOtherDomainsSeeNothing) {
  // Security basics: traffic stays within the configured domain and partition.
  DdsConfig base = test_config();
  DdsConfig a = base, b = base, other_domain = base;
  a.partition = "theatre_a";
  b.partition = "theatre_b";
  other_domain.domain_id = base.domain_id + 1;
  DdsParticipant pa(a), pa2(a), pb(b), pd(other_domain), p_default(base);
  MasterStatePublisher pub(pa, Side::kRight);
  Collector<MasterState> same, other_part, other_dom, default_part;
  MasterStateSubscriber s_same(pa2, Side::kRight,
                               [&](const MasterState& s, const ReceiveInfo&) { same.add(s); });
  MasterStateSubscriber s_part(
      pb, Side::kRight, [&](const MasterState& s, const ReceiveInfo&) { other_part.add(s); });
  MasterStateSubscriber s_dom(pd, Side::kRight,
                              [&](const MasterState& s, const ReceiveInfo&) { other_dom.add(s); });
  MasterStateSubscriber s_def(
      p_default, Side::kRight,
      [&](const MasterState& s, const ReceiveInfo&) { default_part.add(s); });
  ASSERT_TRUE(s_same.wait_for_publishers(1, 5 * kSecond));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (uint32_t k = 0; k < 20; ++k) ASSERT_TRUE(pub.publish(valid_state(k, Side::kRight)));
  ASSERT_TRUE(same.wait_for(20, 5 * kSecond));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(pub.matched_subscribers(), 1);
  EXPECT_EQ(s_part.matched_publishers(), 0);
  EXPECT_EQ(s_dom.matched_publishers(), 0);
  EXPECT_EQ(s_def.matched_publishers(), 0);
  EXPECT_EQ(other_part.items().size(), 0U);
  EXPECT_EQ(other_dom.items().size(), 0U);
  EXPECT_EQ(default_part.items().size(), 0U);
}

TEST_F(DdsLoopbackTest, EveryMasterStateIsDeliveredBitExactInOrder) {
  Collector<MasterState> got;
  MasterStateSubscriber sub(sub_participant_, Side::kLeft,
                            [&](const MasterState& s, const ReceiveInfo&) { got.add(s); });
  MasterStatePublisher pub(pub_participant_, Side::kLeft);
  EXPECT_EQ(pub.topic(), "rt/" + config_.topic_namespace + "/left/master_state");
  ASSERT_TRUE(pub.wait_for_subscribers(1, 5 * kSecond));
  ASSERT_TRUE(sub.wait_for_publishers(1, 5 * kSecond));

  // Random but valid states, including extreme finite values.
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<MasterState> sent;
  constexpr int kCount = 300;
  for (int i = 0; i < kCount; ++i) {
    MasterState s;
    s.stamp_ns = static_cast<int64_t>(rng());
    s.seq = static_cast<uint32_t>(i);
    s.side = Side::kLeft;
    s.clutch = static_cast<uint8_t>(rng() % 2);
    s.flags = static_cast<uint8_t>(rng() % 16);
    s.position_W_m = {u(rng) * 1e3, u(rng) * 1e-300, u(rng)};
    double q[4] = {u(rng), u(rng), u(rng), u(rng)};
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    s.orientation_W_xyzw = {q[0] / n, q[1] / n, q[2] / n, q[3] / n};
    s.wrist_rad = {u(rng) * 3, u(rng) * 3};
    s.grasp = (u(rng) + 1.0) / 2.0;
    ASSERT_TRUE(validate(s).ok());
    sent.push_back(s);
    ASSERT_TRUE(pub.publish(s));
  }
  ASSERT_TRUE(got.wait_for(kCount, 10 * kSecond));
  const auto items = got.items();
  ASSERT_EQ(items.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    std::array<uint8_t, kMasterStateWireSize> a{};
    std::array<uint8_t, kMasterStateWireSize> b{};
    encode(sent[i], a);
    encode(items[i], b);
    EXPECT_EQ(a, b) << "sample " << i;
  }
  const auto st = sub.stats();
  EXPECT_EQ(st.received, static_cast<uint64_t>(kCount));
  EXPECT_EQ(st.accepted, static_cast<uint64_t>(kCount));
  EXPECT_EQ(st.dropped, 0U);
}

TEST_F(DdsLoopbackTest, WireBodyIsTheCodecsNinetySixBytes) {
  RawEntities raw(pub_participant_.domain_id());
  const std::string topic = dds_topic_name(config_, Side::kRight, "master_state");
  const auto reader = raw.reader(&openmaster_msgs_msg_dds__MasterState__desc, topic);
  ASSERT_GT(reader, 0);
  MasterStatePublisher pub(pub_participant_, Side::kRight);
  ASSERT_TRUE(pub.wait_for_subscribers(1, 5 * kSecond));
  const MasterState s = valid_state(77, Side::kRight);
  ASSERT_TRUE(pub.publish(s));
  const auto bytes = take_cdr(reader);
  ASSERT_EQ(bytes.size(), 4 + kMasterStateWireSize);
  EXPECT_EQ(bytes[0], 0x00);  // CDR_LE: plain XCDR1, little-endian
  EXPECT_EQ(bytes[1], 0x01);
  std::array<uint8_t, kMasterStateWireSize> expected{};
  encode(s, expected);
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), bytes.begin() + 4));
}

TEST_F(DdsLoopbackTest, MalformedSamplesAreCountedAndDroppedWithReason) {
  Collector<MasterState> got;
  Collector<SampleDrop> drops;
  MasterStateSubscriber sub(
      sub_participant_, Side::kRight, [&](const MasterState& s, const ReceiveInfo&) { got.add(s); },
      [&](const SampleDrop& d) { drops.add(d); });
  RawEntities raw(pub_participant_.domain_id());
  const auto writer = raw.writer(&openmaster_msgs_msg_dds__MasterState__desc, sub.topic());
  ASSERT_GT(writer, 0);
  // A raw reader on the same topic gives us the topic's sertype (to build a wrong-size sample).
  const auto tap = raw.reader(&openmaster_msgs_msg_dds__MasterState__desc, sub.topic());
  ASSERT_TRUE(wait_writer_matched(writer, 2));

  auto raw_of = [](const MasterState& s) {
    openmaster_msgs_msg_dds__MasterState_ m{};
    std::array<uint8_t, kMasterStateWireSize> b{};
    encode(s, b);
    std::memcpy(&m, b.data(), sizeof(m));
    return m;
  };
  struct Case {
    const char* what;
    DropReason reason;
    openmaster_msgs_msg_dds__MasterState_ m;
  };
  std::vector<Case> cases;
  auto add = [&](const char* what, DropReason r, auto mutate) {
    auto m = raw_of(valid_state(static_cast<uint32_t>(cases.size()), Side::kRight));
    mutate(m);
    cases.push_back({what, r, m});
  };
  add("NaN grasp", DropReason::kNonFinite, [](auto& m) { m.grasp = std::nan(""); });
  add("Inf position", DropReason::kNonFinite, [](auto& m) { m.position[1] = INFINITY; });
  add("side 5", DropReason::kBadSide, [](auto& m) { m.side = 5; });
  add("left on right topic", DropReason::kSideMismatch, [](auto& m) { m.side = 1; });
  add("clutch 3", DropReason::kBadClutch, [](auto& m) { m.clutch = 3; });
  add("reserved flag", DropReason::kReservedFlags, [](auto& m) { m.flags = 0x1F; });
  add("version 2", DropReason::kUnknownVersion, [](auto& m) { m.version = 2; });
  add("quaternion 2x", DropReason::kQuaternionNorm, [](auto& m) { m.orientation[3] *= 2.0; });
  add("grasp 1.5", DropReason::kGraspRange, [](auto& m) { m.grasp = 1.5; });
  for (const auto& c : cases) ASSERT_EQ(dds_write(writer, &c.m), DDS_RETCODE_OK) << c.what;

  // Wrong size: a 104-byte body (what a peer with a longer MasterState definition would send
  // under the same type name), built on the topic's own sertype.
  const MasterState first_good = valid_state(100, Side::kRight);
  auto good = raw_of(first_good);
  ASSERT_EQ(dds_write(writer, &good), DDS_RETCODE_OK);
  bool wrong_size_sent = false;
  {
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t si{};
    for (int i = 0; i < 1000 && sd == nullptr; ++i) {
      if (dds_takecdr(tap, &sd, 1, &si, DDS_ANY_STATE) <= 0) {
        sd = nullptr;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    }
    ASSERT_NE(sd, nullptr);
    std::array<uint8_t, 4 + kMasterStateWireSize + 8> longer{};
    longer[1] = 0x01;
    encode(valid_state(101, Side::kRight),
           std::span<uint8_t, kMasterStateWireSize>(longer.data() + 4, kMasterStateWireSize));
    iovec iov{longer.data(), longer.size()};
    ddsi_serdata* bad = ddsi_serdata_from_ser_iov(sd->type, SDK_DATA, 1, &iov, longer.size());
    ddsi_serdata_unref(sd);
    if (bad != nullptr) {
      ASSERT_EQ(dds_writecdr(writer, bad), DDS_RETCODE_OK);  // takes ownership
      wrong_size_sent = true;
    }
  }
  const MasterState last_good = valid_state(102, Side::kRight);
  good = raw_of(last_good);
  ASSERT_EQ(dds_write(writer, &good), DDS_RETCODE_OK);

  const std::size_t expected_drops = cases.size() + (wrong_size_sent ? 1 : 0);
  ASSERT_TRUE(got.wait_for(2, 5 * kSecond));
  ASSERT_TRUE(drops.wait_for(expected_drops, 5 * kSecond));
  const auto items = got.items();
  ASSERT_EQ(items.size(), 2U);  // nothing malformed reached the handler
  EXPECT_EQ(items[0], first_good);
  EXPECT_EQ(items[1], last_good);

  const auto d = drops.items();
  ASSERT_EQ(d.size(), expected_drops);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    EXPECT_EQ(d[i].reason, cases[i].reason)
        << cases[i].what << ": got " << drop_reason_name(d[i].reason) << " (" << d[i].field << ")";
    EXPECT_EQ(d[i].body_bytes, kMasterStateWireSize);
  }
  EXPECT_STREQ(d[0].field, "grasp");
  EXPECT_STREQ(d[1].field, "position.y");
  const auto st = sub.stats();
  EXPECT_EQ(st.accepted, 2U);
  EXPECT_EQ(st.dropped, expected_drops);
  EXPECT_EQ(st.received, expected_drops + 2);
  EXPECT_EQ(st.count(DropReason::kNonFinite), 2U);
  EXPECT_EQ(st.count(DropReason::kSideMismatch), 1U);
  ASSERT_TRUE(wrong_size_sent) << "CycloneDDS refused to build the 104-byte sample";
  EXPECT_EQ(d.back().reason, DropReason::kWrongSize);
  EXPECT_EQ(d.back().body_bytes, kMasterStateWireSize + 8);
  EXPECT_EQ(st.count(DropReason::kWrongSize), 1U);
}

// OpenMaster's publish path allocates nothing itself, but CycloneDDS 0.10.2's dds_write does
// (serialized sample and writer-history node: 3 mallocs per write here). This pins that count so
// a regression in our code (or a DDS upgrade) shows up; see the report in dds_transport.hpp.
TEST_F(DdsLoopbackTest, PublishAllocationsAreBoundedByDdsOwnPerWriteCost) {
  MasterStatePublisher pub(pub_participant_, Side::kRight);
  MasterState s = valid_state(0, Side::kRight);
  for (uint32_t i = 0; i < 50; ++i) {
    s.seq = i;
    ASSERT_TRUE(pub.publish(s));
  }
  constexpr int kWrites = 100;
  openmaster::test::AllocGuard guard;
  for (int i = 0; i < kWrites; ++i) {
    s.seq = static_cast<uint32_t>(50 + i);
    if (!pub.publish(s)) ADD_FAILURE() << "write " << i;
  }
  const int64_t n = guard.allocations();
  EXPECT_LE(n, 4 * kWrites) << n << " allocations for " << kWrites << " writes";
}

TEST_F(DdsLoopbackTest, FollowerStateRoundTripAndBadEnumsDropped) {
  Collector<FollowerState> got;
  Collector<SampleDrop> drops;
  FollowerStateSubscriber sub(
      sub_participant_, Side::kLeft,
      [&](const FollowerState& s, const ReceiveInfo&) { got.add(s); },
      [&](const SampleDrop& d) { drops.add(d); });
  FollowerStatePublisher pub(pub_participant_, Side::kLeft);
  RawEntities raw(pub_participant_.domain_id());
  const auto writer = raw.writer(&openmaster_msgs_msg_dds__FollowerState__desc, sub.topic());
  ASSERT_TRUE(pub.wait_for_subscribers(1, 5 * kSecond));
  ASSERT_TRUE(wait_writer_matched(writer, 1));

  FollowerState fs;
  fs.stamp_ns = 123456789;
  fs.seq = 9;
  fs.side = Side::kLeft;
  fs.state = AdapterState::kEngaged;
  fs.reason = HoldReason::kNone;
  fs.last_master_seq = 8;
  fs.last_master_stamp_ns = 123000000;
  fs.tip_F_m = {0.4, -0.1, 0.25};
  fs.target_F_m = {0.41, -0.11, 0.26};
  fs.roll_rad = -0.7;
  fs.jaw = 0.6;
  fs.rcm_deviation_m = 1.5e-4;
  ASSERT_TRUE(validate(fs).ok);
  ASSERT_TRUE(pub.publish(fs));
  ASSERT_TRUE(got.wait_for(1, 5 * kSecond));
  EXPECT_EQ(got.items()[0], fs);

  openmaster_msgs_msg_dds__FollowerState_ m{};
  m.side = 1;
  m.version = 1;
  m.state = 9;
  ASSERT_EQ(dds_write(writer, &m), DDS_RETCODE_OK);
  m.state = 2;
  m.jaw = 2.0;
  ASSERT_EQ(dds_write(writer, &m), DDS_RETCODE_OK);
  m.jaw = 0.5;
  m.reason = 40;
  ASSERT_EQ(dds_write(writer, &m), DDS_RETCODE_OK);
  ASSERT_TRUE(drops.wait_for(3, 5 * kSecond));
  const auto d = drops.items();
  EXPECT_EQ(d[0].reason, DropReason::kBadEnum);
  EXPECT_STREQ(d[0].field, "state");
  EXPECT_EQ(d[1].reason, DropReason::kRange);
  EXPECT_STREQ(d[1].field, "jaw");
  EXPECT_EQ(d[2].reason, DropReason::kBadEnum);
  EXPECT_STREQ(d[2].field, "reason");
  EXPECT_EQ(got.items().size(), 1U);
  EXPECT_EQ(sub.stats().dropped, 3U);
}

TEST_F(DdsLoopbackTest, CrtkViewCarriesPoseWristGraspClutchAndOperatingState) {
  RawEntities raw(sub_participant_.domain_id());
  const auto cp = raw.reader(&geometry_msgs_msg_dds__PoseStamped__desc,
                             dds_topic_name(config_, Side::kRight, "measured_cp"));
  const auto js = raw.reader(&sensor_msgs_msg_dds__JointState__desc,
                             dds_topic_name(config_, Side::kRight, "measured_js"));
  const auto gj = raw.reader(&sensor_msgs_msg_dds__JointState__desc,
                             dds_topic_name(config_, Side::kRight, "gripper/measured_js"));
  const auto joy =
      raw.reader(&sensor_msgs_msg_dds__Joy__desc, dds_topic_name(config_, Side::kRight, "clutch"));
  const auto os = raw.reader(&crtk_msgs_msg_dds__OperatingState__desc,
                             dds_topic_name(config_, Side::kRight, "operating_state"));
  CrtkViewPublisher view(pub_participant_, Side::kRight);
  ASSERT_TRUE(view.wait_for_subscribers(1, 5 * kSecond));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the other four topics

  MasterState s = valid_state(5, Side::kRight);
  s.clutch = 1;
  const int64_t t = 1'700'000'000'123'456'789;
  ASSERT_TRUE(view.publish(s, t));
  ASSERT_TRUE(view.publish_operating_state(CrtkState::kEnabled, true, false, t));

  EXPECT_TRUE(with_one<geometry_msgs_msg_dds__PoseStamped_>(cp, [&](const auto& m) {
    EXPECT_EQ(m.header.stamp.sec, 1'700'000'000);
    EXPECT_EQ(m.header.stamp.nanosec, 123'456'789U);
    EXPECT_STREQ(m.header.frame_id, "console_world");
    EXPECT_EQ(m.pose.position.x, s.position_W_m[0]);
    EXPECT_EQ(m.pose.position.y, s.position_W_m[1]);
    EXPECT_EQ(m.pose.position.z, s.position_W_m[2]);
    EXPECT_EQ(m.pose.orientation.z, s.orientation_W_xyzw[2]);
    EXPECT_EQ(m.pose.orientation.w, s.orientation_W_xyzw[3]);
  }));
  EXPECT_TRUE(with_one<sensor_msgs_msg_dds__JointState_>(js, [&](const auto& m) {
    ASSERT_EQ(m.name._length, 2U);
    EXPECT_STREQ(m.name._buffer[0], "wrist_q7");
    EXPECT_STREQ(m.name._buffer[1], "wrist_q8");
    ASSERT_EQ(m.position._length, 2U);
    EXPECT_EQ(m.position._buffer[0], s.wrist_rad[0]);
    EXPECT_EQ(m.position._buffer[1], s.wrist_rad[1]);
    EXPECT_EQ(m.velocity._length, 0U);
    EXPECT_EQ(m.effort._length, 0U);
  }));
  EXPECT_TRUE(with_one<sensor_msgs_msg_dds__JointState_>(gj, [&](const auto& m) {
    ASSERT_EQ(m.name._length, 1U);
    EXPECT_STREQ(m.name._buffer[0], "grasp");
    ASSERT_EQ(m.position._length, 1U);
    EXPECT_EQ(m.position._buffer[0], s.grasp);
  }));
  EXPECT_TRUE(with_one<sensor_msgs_msg_dds__Joy_>(joy, [&](const auto& m) {
    ASSERT_EQ(m.buttons._length, 1U);
    EXPECT_EQ(m.buttons._buffer[0], 1);
    EXPECT_EQ(m.axes._length, 0U);
  }));
  EXPECT_TRUE(with_one<crtk_msgs_msg_dds__OperatingState_>(os, [&](const auto& m) {
    EXPECT_STREQ(m.state, "ENABLED");
    EXPECT_TRUE(m.is_homed);
    EXPECT_FALSE(m.is_busy);
  }));

  // Invalid sample: CRTK says stamp 0.
  s.flags = 0;
  ASSERT_TRUE(view.publish(s, t));
  EXPECT_TRUE(with_one<geometry_msgs_msg_dds__PoseStamped_>(cp, [&](const auto& m) {
    EXPECT_EQ(m.header.stamp.sec, 0);
    EXPECT_EQ(m.header.stamp.nanosec, 0U);
  }));
}

}  // namespace
}  // namespace openmaster::link
