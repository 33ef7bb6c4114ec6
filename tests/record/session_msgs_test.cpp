#include <gtest/gtest.h>

#include <vector>

#include "record/schema_catalogue.hpp"
#include "record/session_msgs.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::record {
namespace {

template <typename Msg>
Msg round_trip(const Msg& in, std::size_t expected_body_size) {
  std::vector<uint8_t> bytes;
  CdrWriter w(bytes);
  encode(w, in);
  w.finish();
  // finish() pads the body to a multiple of 4 (the encapsulation options say by how much).
  EXPECT_EQ(bytes.size(), (kCdrHeaderSize + expected_body_size + 3) / 4 * 4);
  CdrReader r(bytes);
  Msg out;
  EXPECT_TRUE(decode(r, out));
  return out;
}

TEST(SessionMsgs, RoundTripWithTheMsgLayouts) {
  link::ToolTarget t;
  t.stamp_ns = 11;
  t.source_stamp_ns = 7;
  t.source_seq = 3;
  t.side = link::Side::kLeft;
  t.hold = false;
  t.tip_F_m = {0.1, -0.2, 0.3};
  t.roll_rad = 0.4;
  t.jaw = 0.5;
  // int64 int64 uint32 uint8 bool | pad to 24 | 3 doubles, roll, jaw = 24 + 40.
  EXPECT_EQ(round_trip(t, 64), t);

  link::FollowerState f;
  f.stamp_ns = 5;
  f.seq = 9;
  f.side = link::Side::kLeft;
  f.state = link::AdapterState::kEngaged;
  f.reason = link::HoldReason::kNone;
  f.tip_F_m = {1, 2, 3};
  f.target_F_m = {4, 5, 6};
  f.rcm_deviation_m = 1e-4;
  EXPECT_EQ(round_trip(f, 104), f);  // the 104-byte FollowerState of msg/msg/FollowerState.msg

  WristStateMsg wr;
  wr.stamp_ns = 1;
  wr.protection = 2;
  wr.duty = {0.1, 0.2};
  wr.temperature_model_c = {40.0, 41.0};
  EXPECT_EQ(round_trip(wr, 16 + 8 * 16), wr);

  GraspStateMsg g{3, 1, true, 359.9, 361.2, 0.7};
  EXPECT_EQ(round_trip(g, 16 + 24), g);

  ClutchStateMsg c{4, 0, true, false};
  EXPECT_EQ(round_trip(c, 11), c);

  TimingMsg tm{42, 1, 100, 200, 300, 400};
  EXPECT_EQ(round_trip(tm, 8 + 32), tm);

  OperatorTruthMsg o;
  o.stamp_ns = 8;
  o.holding = true;
  o.set_segment("circle");
  o.hand_position_m = {0.3, 0.1, 0.2};
  std::vector<uint8_t> bytes;
  CdrWriter w(bytes);
  encode(w, o);
  w.finish();
  CdrReader r(bytes);
  OperatorTruthMsg back;
  ASSERT_TRUE(decode(r, back));
  EXPECT_EQ(back, o);
  EXPECT_EQ(back.segment_view(), "circle");
}

TEST(SessionMsgs, EncodingIntoASlotDoesNotAllocate) {
  std::array<uint8_t, 256> slot{};
  WristStateMsg wr;
  OperatorTruthMsg o;
  o.set_segment("procedure");
  test::AllocGuard guard;
  for (int i = 0; i < 100; ++i) {
    CdrWriter w{std::span<uint8_t>(slot)};
    encode(w, wr);
    encode(w, o);
    ASSERT_GT(w.finish(), 0U);
  }
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(SessionMsgs, EveryProjectMsgFileBuildsASchema) {
  SchemaCatalogue catalogue = SchemaCatalogue::standard();
  const auto n = catalogue.load_directory("openmaster_msgs", OPENMASTER_SOURCE_DIR "/msg/msg");
  EXPECT_GE(n, 8U);
  for (const char* type : {"ToolTarget", "WristState", "GraspState", "ClutchState", "Timing",
                           "OperatorTruth", "MasterState", "FollowerState"}) {
    const std::string schema = catalogue.ros2msg_schema(std::string("openmaster_msgs/msg/") + type);
    EXPECT_FALSE(schema.empty()) << type;
  }
}

}  // namespace
}  // namespace openmaster::record
