// The practice scenario's scripted operator (session/practice_operator.hpp) and the practice
// scene's recording (PracticeRecord): bad configuration named, refused outside the practice scene,
// and the 200-Hz and 1-kHz work of both allocates nothing.
#include "session/practice_operator.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "session/channels.hpp"
#include "session/session_recorder.hpp"
#include "sim/follower_platform.hpp"
#include "sim/follower_world.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::session {
namespace {

sim::FollowerWorldConfig practice_world() {
  sim::FollowerWorldConfig c;
  c.practice.enabled = true;
  return c;
}

std::string error_of(const sim::FollowerWorld& w, const PracticeOperatorConfig& c) {
  try {
    const follower::FollowerConfig f = sim::follower_config_for({}, w);
    PracticeOperator op(w, f, c);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(PracticeOperator, ABadSettingIsRefusedNamingItsKey) {
  const sim::FollowerWorld w(practice_world());
  EXPECT_EQ(error_of(w, {}), "");
  PracticeOperatorConfig c;
  c.gain_per_s = 9.0;
  EXPECT_NE(error_of(w, c).find("practice_operator.gain_per_s"), std::string::npos)
      << error_of(w, c);
  c = {};
  c.recentre_to_m = 0.2;  // not below reach_m
  EXPECT_NE(error_of(w, c).find("practice_operator.recentre_to_m"), std::string::npos);
  c = {};
  c.pieces = 4;  // the scene has 3
  EXPECT_NE(error_of(w, c).find("the scene has 3 pieces"), std::string::npos) << error_of(w, c);
  // Only in the practice scene.
  const sim::FollowerWorld bench{sim::FollowerWorldConfig{}};
  EXPECT_NE(error_of(bench, {}).find("not the practice scene"), std::string::npos);
}

TEST(PracticeOperator, ItsTickAndThePracticeRecordingAllocateNothing) {
  sim::FollowerWorld w(practice_world());
  const follower::FollowerConfig f = sim::follower_config_for({}, w);
  PracticeOperator op(w, f, {});
  const auto dir = std::filesystem::temp_directory_path() / "openmaster_practice_operator_test";
  std::filesystem::create_directories(dir);
  SessionRecorder rec(dir / "session.mcap", OPENMASTER_SOURCE_DIR, {}, /*lossless=*/false,
                      /*practice=*/true);
  ASSERT_NE(rec.channels(0).instrument, 0);
  ASSERT_NE(rec.scene_objects(), 0);
  PracticeRecord record(w);
  std::array<sim::HandsOnInput, 2> in{};
  const std::array<std::array<double, 2>, 2> wrist{};
  // Warm-up: the first tick leaves the wait phase.
  op.update(0.0, 0.005, {true, true}, wrist, in);
  test::AllocGuard guard;
  for (int k = 1; k <= 1000; ++k) {
    const int64_t now = static_cast<int64_t>(k) * 1'000'000;
    if (k % 5 == 0) op.update(k * 1e-3, 0.005, {true, true}, wrist, in);
    record.record_cycle(rec, rec.lane(1), w, k, now);
    ASSERT_TRUE(w.step(0.001));
  }
  EXPECT_EQ(guard.allocations(), 0);
  // The operator moved its hands (the tasks began) and pressed its pedals.
  EXPECT_GT(in[0].offset_W_m.norm(), 1e-3);
  EXPECT_EQ(in[0].pedal, 1);
  EXPECT_STRNE(op.truth(0).phase, "wait");
  const record::RecorderStats stats = rec.stop();
  EXPECT_EQ(stats.dropped(), 0U);
  EXPECT_EQ(stats.written, 1000U / 10 * 2 + 1000U / 20 * 2);  // 2 × 100 Hz + 2 × 50 Hz
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace openmaster::session
