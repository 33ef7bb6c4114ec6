#include <gtest/gtest.h>

#include <vector>

#include "record/recorder.hpp"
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

TEST(SessionMsgs, PracticeMessagesRoundTripWithTheMsgLayouts) {
  InstrumentStateMsg in;
  in.stamp_ns = 12;
  in.side = 1;
  in.held_piece = 2;
  in.touches_other_instrument = true;
  in.wrist_pitch_rad = 0.3;
  in.jaw_a_rad = 0.4;
  in.jaw_command_rad = 0.5;
  in.shaft_end_m = {0.1, 0.2, 0.9};
  in.shaft_axis = {0.0, 0.6, -0.8};
  in.base_position_m = {0.0, 0.6, 0.75};
  in.base_yaw_rad = -1.57;
  in.grip_position_m = {0.11, 0.21, 0.87};
  in.jaw_orientation_xyzw = {0.0, 1.0, 0.0, 0.0};
  in.pinch_force_n = 5.0;
  in.tissue_force_n = 1.5;
  // int64 uint8 int8 bool | pad to 16 | 5 doubles, 3 × 3 doubles, yaw, 3 doubles, 4, 2 = 208.
  EXPECT_EQ(round_trip(in, 208), in);

  PracticeObjectsMsg o;
  o.stamp_ns = 3;
  o.board_center_m = {0.06, -0.045, 0.8};
  o.target_radius_m = 0.015;
  o.pieces = 2;
  o.piece_position_m[0] = {0.05, -0.06, 0.804};
  o.piece_position_m[1] = {0.05, -0.04, 0.804};
  o.piece_orientation_xyzw[1] = {0, 0, 0.7071, 0.7071};
  o.piece_in_target[1] = true;
  // int64, 3 + 2 + 2 + 1 + 1 doubles (80) | count, pad 88 | 6 doubles | count, pad | 8 doubles |
  // count | 2 bools = 214.
  EXPECT_EQ(round_trip(o, 214), o);

  TissueStateMsg t;
  t.stamp_ns = 4;
  t.bed_radii_m = {0.045, 0.04, 0.025};
  t.force_threshold_n = 3.0;
  t.max_displacement_m = 0.002;
  t.elements = 3;
  for (std::size_t i = 0; i < 9; ++i) t.element_position_m[i] = 0.01F * static_cast<float>(i);
  // int64, 3 + 3 + 4 doubles (88) | count | 9 floats = 128.
  EXPECT_EQ(round_trip(t, 128), t);
}

TEST(SessionMsgs, PracticeMessagesRefuseMoreThanTheyHoldAndFitARecordingSlot) {
  // A sequence longer than the fixed storage is refused, whatever the bytes behind it.
  std::vector<uint8_t> bytes;
  CdrWriter w(bytes);
  w.write(int64_t{1});
  for (int i = 0; i < 10; ++i) w.write(0.0);
  const std::vector<float> too_many(3 * (TissueStateMsg::kMaxElements + 1), 0.5F);
  w.write_sequence(std::span<const float>(too_many));
  w.finish();
  CdrReader r(bytes);
  TissueStateMsg t;
  EXPECT_FALSE(decode(r, t));
  // A truncated message is refused.
  PracticeObjectsMsg o;
  o.pieces = 3;
  std::vector<uint8_t> full;
  CdrWriter wo(full);
  encode(wo, o);
  wo.finish();
  full.resize(full.size() - 8);
  CdrReader ro(full);
  PracticeObjectsMsg back;
  EXPECT_FALSE(decode(ro, back));
  // The largest of each fits one slot of a recording lane.
  TissueStateMsg big_t;
  big_t.elements = TissueStateMsg::kMaxElements;
  PracticeObjectsMsg big_o;
  big_o.pieces = PracticeObjectsMsg::kMaxPieces;
  for (const std::size_t n : {[&] {
                                std::vector<uint8_t> b;
                                CdrWriter x(b);
                                encode(x, big_t);
                                return x.finish();
                              }(),
                              [&] {
                                std::vector<uint8_t> b;
                                CdrWriter x(b);
                                encode(x, big_o);
                                return x.finish();
                              }()}) {
    EXPECT_GT(n, 0U);
    EXPECT_LE(n, kRecordSlotPayload);
  }
}

TEST(SessionMsgs, EncodingIntoASlotDoesNotAllocate) {
  std::array<uint8_t, 256> slot{};
  std::array<uint8_t, kRecordSlotPayload> big{};
  WristStateMsg wr;
  OperatorTruthMsg o;
  o.set_segment("procedure");
  InstrumentStateMsg in;
  PracticeObjectsMsg po;
  po.pieces = 3;
  TissueStateMsg ts;
  ts.elements = 54;
  test::AllocGuard guard;
  for (int i = 0; i < 100; ++i) {
    CdrWriter w{std::span<uint8_t>(slot)};
    encode(w, wr);
    encode(w, o);
    ASSERT_GT(w.finish(), 0U);
    for (int k = 0; k < 3; ++k) {
      CdrWriter p{std::span<uint8_t>(big)};
      if (k == 0) encode(p, in);
      if (k == 1) encode(p, po);
      if (k == 2) encode(p, ts);
      ASSERT_GT(p.finish(), 0U);
    }
  }
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(SessionMsgs, EveryProjectMsgFileBuildsASchema) {
  SchemaCatalogue catalogue = SchemaCatalogue::standard();
  const auto n = catalogue.load_directory("openmaster_msgs", OPENMASTER_SOURCE_DIR "/msg/msg");
  EXPECT_GE(n, 11U);
  for (const char* type :
       {"ToolTarget", "WristState", "GraspState", "ClutchState", "Timing", "OperatorTruth",
        "MasterState", "FollowerState", "InstrumentState", "PracticeObjects", "TissueState"}) {
    const std::string schema = catalogue.ros2msg_schema(std::string("openmaster_msgs/msg/") + type);
    EXPECT_FALSE(schema.empty()) << type;
  }
}

}  // namespace
}  // namespace openmaster::record
