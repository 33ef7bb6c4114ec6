#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <string>
#include <vector>

#include "link/codec.hpp"
#include "record/cdr.hpp"
#include "record/crc32.hpp"
#include "record/ros_msgs.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::record {
namespace {

template <typename T>
T at(const std::vector<uint8_t>& b, std::size_t body_offset) {
  T v{};
  std::memcpy(&v, b.data() + kCdrHeaderSize + body_offset, sizeof(T));
  return v;
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  const std::string s = "123456789";
  const auto bytes = std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()), s.size());
  EXPECT_EQ(crc32(bytes), 0xCBF43926U);
  EXPECT_EQ(crc32({}), 0U);
  // Chaining over any split equals the one-shot CRC.
  for (std::size_t k = 0; k <= s.size(); ++k) {
    EXPECT_EQ(crc32_update(crc32(bytes.first(k)), bytes.subspan(k)), 0xCBF43926U) << k;
  }
}

// The definition, one bit at a time: the oracle for the fast paths (slicing-by-8 tables and, on
// x86-64 with PCLMULQDQ, carry-less folding from 64 bytes up).
uint32_t crc32_bitwise(uint32_t prior, std::span<const uint8_t> bytes) {
  uint32_t c = ~prior;
  for (uint8_t b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? (c >> 1) ^ 0xEDB88320U : c >> 1;
  }
  return ~c;
}

TEST(Crc32, EveryLengthAlignmentAndSplitMatchesTheBitwiseDefinition) {
  std::vector<uint8_t> data(5000);
  uint32_t x = 12345;
  for (auto& b : data) {
    x = x * 1103515245U + 12345U;
    b = static_cast<uint8_t>(x >> 16);
  }
  const std::span<const uint8_t> all(data);
  for (std::size_t offset = 0; offset < 17; offset += 5) {
    for (std::size_t n = 0; n <= 400; ++n) {
      const auto s = all.subspan(offset, n);
      ASSERT_EQ(crc32(s), crc32_bitwise(0, s)) << "offset " << offset << ", length " << n;
      ASSERT_EQ(crc32_update(0xDEADBEEFU, s), crc32_bitwise(0xDEADBEEFU, s)) << n;
    }
  }
  const uint32_t whole = crc32_bitwise(0, all);
  EXPECT_EQ(crc32(all), whole);
  for (std::size_t k : {1U, 63U, 64U, 65U, 1000U, 4095U, 4999U}) {
    EXPECT_EQ(crc32_update(crc32(all.first(k)), all.subspan(k)), whole) << k;
  }
}

TEST(Cdr, PoseStampedLayoutMatchesTheWorkedExample) {
  ros::PoseStamped m;
  m.header.stamp = {12, 345};
  m.header.frame_id = "world";
  m.position_m = {1.0, 2.0, 3.0};
  m.orientation_xyzw = {0.1, 0.2, 0.3, 0.9};
  const auto b = ros::encode_message(m);
  ASSERT_EQ(b.size(), 84U);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[1], 0x01);
  EXPECT_EQ(b[2], 0x00);
  EXPECT_EQ(b[3], 0x00);
  EXPECT_EQ(at<int32_t>(b, 0), 12);
  EXPECT_EQ(at<uint32_t>(b, 4), 345U);
  EXPECT_EQ(at<uint32_t>(b, 8), 6U);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(b.data() + 4 + 12), 6),
            std::string("world\0", 6));
  for (std::size_t i = 18; i < 24; ++i) EXPECT_EQ(b[4 + i], 0) << "padding at body offset " << i;
  EXPECT_EQ(at<double>(b, 24), 1.0);
  EXPECT_EQ(at<double>(b, 40), 3.0);
  EXPECT_EQ(at<double>(b, 48), 0.1);
  EXPECT_EQ(at<double>(b, 72), 0.9);

  m.header.frame_id.clear();
  EXPECT_EQ(ros::encode_message(m).size(), 76U);
}

TEST(Cdr, JointStateLayoutMatchesTheWorkedExample) {
  ros::JointState m;
  m.name = {"grasp"};
  m.position = {0.5};
  const auto b = ros::encode_message(m);
  ASSERT_EQ(b.size(), 60U);
  EXPECT_EQ(at<uint32_t>(b, 8), 1U);   // frame_id "" → length 1
  EXPECT_EQ(b[4 + 12], 0);             // its NUL
  EXPECT_EQ(at<uint32_t>(b, 16), 1U);  // name count
  EXPECT_EQ(at<uint32_t>(b, 20), 6U);  // "grasp" length incl. NUL
  EXPECT_EQ(at<uint32_t>(b, 32), 1U);  // position count
  EXPECT_EQ(at<double>(b, 40), 0.5);   // aligned to 8 (body offset 36 → 40)
  EXPECT_EQ(at<uint32_t>(b, 48), 0U);  // velocity: empty, no padding
  EXPECT_EQ(at<uint32_t>(b, 52), 0U);  // effort: empty
}

TEST(Cdr, MasterStateBodyIsTheWireForm) {
  link::MasterState s;
  s.stamp_ns = -123456789;
  s.seq = 77;
  s.side = link::Side::kLeft;
  s.clutch = 1;
  s.flags = link::master_flags::kAll;
  s.position_W_m = {0.1, -0.2, 0.3};
  s.orientation_W_xyzw = {0, 0, 0.6, 0.8};
  s.wrist_rad = {0.5, -0.25};
  s.grasp = 0.75;
  const auto b = ros::encode_message(s);
  std::array<uint8_t, link::kMasterStateWireSize> wire{};
  link::encode(s, wire);
  ASSERT_EQ(b.size(), kCdrHeaderSize + link::kMasterStateWireSize);
  EXPECT_EQ(0, std::memcmp(b.data() + kCdrHeaderSize, wire.data(), wire.size()));
  link::MasterState back;
  ASSERT_EQ(ros::decode_message(b, back), CdrError::kOk);
  EXPECT_EQ(back, s);
}

TEST(Cdr, RoundTripsEveryStandardType) {
  ros::JointState js;
  js.header = {{-2, 300000000}, "base"};
  js.name = {"j1", "joint_two", "j3"};
  js.position = {0.1, 0.2, 0.3};
  js.velocity = {1, 2, 3};
  js.effort = {-1, -2, -3};
  ros::JointState js2;
  ASSERT_EQ(ros::decode_message(ros::encode_message(js), js2), CdrError::kOk);
  EXPECT_EQ(js, js2);

  ros::Joy joy;
  joy.header.frame_id = "pedal";
  joy.axes = {0.5F, -1.0F};
  joy.buttons = {1, 0, 7};
  ros::Joy joy2;
  ASSERT_EQ(ros::decode_message(ros::encode_message(joy), joy2), CdrError::kOk);
  EXPECT_EQ(joy, joy2);

  ros::PoseStamped p;
  p.header.frame_id = "W";
  p.position_m = {4, 5, 6};
  ros::PoseStamped p2;
  ASSERT_EQ(ros::decode_message(ros::encode_message(p), p2), CdrError::kOk);
  EXPECT_EQ(p, p2);
}

TEST(Cdr, TimeFromNanosecondsKeepsNanosecInRange) {
  EXPECT_EQ(ros::Time::from_ns(-1'700'000'000), (ros::Time{-2, 300'000'000}));
  EXPECT_EQ(ros::Time::from_ns(1'700'000'001), (ros::Time{1, 700'000'001}));
  EXPECT_EQ(ros::Time::from_ns(-1), (ros::Time{-1, 999'999'999}));
  for (int64_t t : {int64_t{0}, int64_t{-1}, int64_t{-999'999'999}, int64_t{123'456'789'012}}) {
    EXPECT_EQ(ros::Time::from_ns(t).to_ns(), t);
  }
}

TEST(Cdr, ReaderDecodesBigEndianStreams) {
  // Header 00 00 = CDR_BE. Body: int32 sec = 1, uint32 nanosec = 2, string "ab".
  const std::vector<uint8_t> be = {0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 'a', 'b', 0, 0};
  CdrReader r(be);
  ros::Header h;
  ASSERT_TRUE(ros::decode(r, h));
  EXPECT_FALSE(r.little_endian());
  EXPECT_EQ(h.stamp, (ros::Time{1, 2}));
  EXPECT_EQ(h.frame_id, "ab");
}

TEST(Cdr, ReaderReportsBadInputWithoutReadingPastTheEnd) {
  ros::JointState js;
  js.name = {"a", "b"};
  js.position = {1, 2};
  const auto good = ros::encode_message(js);
  // Every strict prefix fails (as truncated, or as a length that cannot fit), never crashes.
  for (std::size_t n = 0; n + 4 < good.size(); ++n) {
    ros::JointState out;
    const auto err = ros::decode_message(std::span<const uint8_t>(good.data(), n), out);
    EXPECT_NE(err, CdrError::kOk) << "prefix " << n;
  }
  EXPECT_EQ(ros::decode_message(std::vector<uint8_t>{1, 1, 0, 0, 0}, js), CdrError::kBadHeader);
  // A string without its NUL.
  std::vector<uint8_t> bad = {0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 'a', 'b'};
  ros::Header h;
  EXPECT_EQ(ros::decode_message(bad, h), CdrError::kBadString);
  // A sequence count far beyond the buffer is refused before allocating.
  std::vector<uint8_t> huge = {0, 1, 0, 0, 0xFF, 0xFF, 0xFF, 0x7F};
  CdrReader r(huge);
  std::vector<double> v;
  EXPECT_FALSE(r.read_sequence(v));
  EXPECT_EQ(r.error(), CdrError::kBadLength);
}

TEST(Cdr, FixedBufferWriterOverflowsCleanlyAndAllocatesNothing) {
  ros::JointState js;
  js.header.frame_id = "base_link";
  js.name = {"j1", "j2", "j3", "j4", "j5", "j6"};
  js.position.assign(6, 0.0);
  js.velocity.assign(6, 0.0);
  js.effort.assign(6, 0.0);
  std::array<uint8_t, 512> buf{};
  std::array<uint8_t, 40> small{};
  std::size_t n = 0;
  std::size_t n_small = 1;
  {
    test::AllocGuard guard;
    for (int i = 0; i < 100; ++i) {
      js.header.stamp = ros::Time::from_ns(int64_t{i} * 5'000'000);
      for (std::size_t j = 0; j < 6; ++j) js.position[j] = 0.01 * i + static_cast<double>(j);
      n = ros::encode_message(js, buf);
    }
    n_small = ros::encode_message(js, small);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_GT(n, 0U);
  EXPECT_EQ(n % 4, 0U);
  EXPECT_EQ(n_small, 0U);
  ros::JointState back;
  ASSERT_EQ(ros::decode_message(std::span<const uint8_t>(buf.data(), n), back), CdrError::kOk);
  EXPECT_EQ(back, js);
}

}  // namespace
}  // namespace openmaster::record
