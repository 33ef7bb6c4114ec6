#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "link/codec.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::link {
namespace {

using Bytes = std::array<uint8_t, kMasterStateWireSize>;

MasterState random_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  MasterState s;
  s.stamp_ns = static_cast<int64_t>(rng() >> 1);
  s.seq = static_cast<uint32_t>(rng());
  s.side = (rng() & 1U) != 0 ? Side::kLeft : Side::kRight;
  s.clutch = static_cast<uint8_t>(rng() & 1U);
  s.flags = static_cast<uint8_t>(rng() & master_flags::kAll);
  for (auto& p : s.position_W_m) p = u(rng);
  double norm = 0;
  for (auto& q : s.orientation_W_xyzw) {
    q = n(rng);
    norm += q * q;
  }
  for (auto& q : s.orientation_W_xyzw) q /= std::sqrt(norm);
  for (auto& w : s.wrist_rad) w = 1.5 * u(rng);
  s.grasp = 0.5 * (u(rng) + 1.0);
  return s;
}

Bytes encoded(const MasterState& s) {
  Bytes b{};
  encode(s, b);
  return b;
}

TEST(MasterStateCodec, LayoutMatchesDesign) {
  MasterState s;
  s.stamp_ns = 0x0102030405060708;
  s.seq = 0xA1B2C3D4;
  s.side = Side::kLeft;
  s.clutch = 1;
  s.flags = 0x0F;
  s.position_W_m = {1.5, -2.0, 0.25};
  s.orientation_W_xyzw = {0, 0, 0, 1};
  s.wrist_rad = {0.5, -0.5};
  s.grasp = 0.75;
  const Bytes b = encoded(s);
  EXPECT_EQ(b[0], 0x08);  // little-endian stamp
  EXPECT_EQ(b[7], 0x01);
  EXPECT_EQ(b[8], 0xD4);
  EXPECT_EQ(b[11], 0xA1);
  EXPECT_EQ(b[12], 1);
  EXPECT_EQ(b[13], 1);
  EXPECT_EQ(b[14], 0x0F);
  EXPECT_EQ(b[15], kMasterStateVersion);
  double v = 0;
  std::memcpy(&v, &b[16], 8);
  EXPECT_EQ(v, 1.5);
  std::memcpy(&v, &b[32], 8);
  EXPECT_EQ(v, 0.25);
  std::memcpy(&v, &b[64], 8);
  EXPECT_EQ(v, 1.0);  // w last
  std::memcpy(&v, &b[80], 8);
  EXPECT_EQ(v, -0.5);
  std::memcpy(&v, &b[88], 8);
  EXPECT_EQ(v, 0.75);
}

TEST(MasterStateCodec, RandomValidStatesRoundTripBitExactly) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 20000; ++i) {
    const MasterState s = random_state(rng);
    const Bytes b = encoded(s);
    MasterState back;
    const DecodeStatus st = decode(b, back);
    ASSERT_TRUE(st.ok()) << st.field << " " << decode_error_name(st.error);
    ASSERT_EQ(std::memcmp(&back.position_W_m, &s.position_W_m, sizeof(s.position_W_m)), 0);
    ASSERT_EQ(back, s);
    ASSERT_EQ(encoded(back), b);
  }
}

TEST(MasterStateCodec, DecodeDoesNotAllocate) {
  std::mt19937_64 rng(12);
  const Bytes b = encoded(random_state(rng));
  MasterState out;
  test::AllocGuard guard;
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(decode(b, out).ok());
  EXPECT_EQ(guard.allocations(), 0);
}

void put_double(Bytes& b, std::size_t off, double v) { std::memcpy(&b[off], &v, 8); }

struct BadCase {
  const char* name;
  void (*corrupt)(Bytes&);
  DecodeError error;
  const char* field;
};

TEST(MasterStateCodec, RejectsEachKindOfBadFieldWithTheRightError) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  (void)nan;
  (void)inf;
  const std::vector<BadCase> cases = {
      {"version", [](Bytes& b) { b[15] = 2; }, DecodeError::kUnknownVersion, "version"},
      {"side", [](Bytes& b) { b[12] = 2; }, DecodeError::kBadSide, "side"},
      {"clutch", [](Bytes& b) { b[13] = 7; }, DecodeError::kBadClutch, "clutch"},
      {"reserved", [](Bytes& b) { b[14] = 0x1F; }, DecodeError::kReservedFlags, "flags"},
      {"nan position",
       [](Bytes& b) { put_double(b, 24, std::numeric_limits<double>::quiet_NaN()); },
       DecodeError::kNonFinite, "position.y"},
      {"inf orientation",
       [](Bytes& b) { put_double(b, 56, std::numeric_limits<double>::infinity()); },
       DecodeError::kNonFinite, "orientation.z"},
      {"nan wrist", [](Bytes& b) { put_double(b, 80, std::numeric_limits<double>::quiet_NaN()); },
       DecodeError::kNonFinite, "wrist.q8"},
      {"nan grasp", [](Bytes& b) { put_double(b, 88, std::numeric_limits<double>::quiet_NaN()); },
       DecodeError::kNonFinite, "grasp"},
      {"quat norm", [](Bytes& b) { put_double(b, 64, 1.00001); }, DecodeError::kQuaternionNorm,
       "orientation"},
      {"grasp high", [](Bytes& b) { put_double(b, 88, 1.0000001); }, DecodeError::kGraspRange,
       "grasp"},
      {"grasp low", [](Bytes& b) { put_double(b, 88, -1e-9); }, DecodeError::kGraspRange, "grasp"},
  };
  MasterState good;
  good.flags = master_flags::kAll;
  good.grasp = 0.5;
  for (const auto& c : cases) {
    Bytes b = encoded(good);
    c.corrupt(b);
    MasterState out;
    out.seq = 777;  // sentinel: must stay untouched on error
    const DecodeStatus st = decode(b, out);
    EXPECT_EQ(st.error, c.error) << c.name;
    EXPECT_STREQ(st.field, c.field) << c.name;
    EXPECT_EQ(out.seq, 777U) << c.name << ": output modified on error";
  }
  // Quaternion norm within tolerance is accepted.
  Bytes b = encoded(good);
  put_double(b, 64, 1.0 + 5e-7);
  MasterState out;
  EXPECT_TRUE(decode(b, out).ok());
}

TEST(MasterStateCodec, RejectsWrongSizes) {
  const Bytes b = encoded(MasterState{});
  MasterState out;
  for (std::size_t n : {0UL, 1UL, 95UL}) {
    EXPECT_EQ(decode(std::span<const uint8_t>(b.data(), n), out).error, DecodeError::kWrongSize);
  }
  std::vector<uint8_t> longer(b.begin(), b.end());
  longer.push_back(0);
  EXPECT_EQ(decode(longer, out).error, DecodeError::kWrongSize);
}

}  // namespace
}  // namespace openmaster::link
