// The page's control state machines: PagePedal (who decides the pedal level), PageClutch (the
// console's command table with the e-stop latch), the adapter commands and the hands-on driver.
#include <gtest/gtest.h>

#include <vector>

#include "follower/follower_config.hpp"
#include "session/page_control.hpp"

namespace openmaster::session {
namespace {

using live::LiveCommandKind;
using Mode = PagePedal::Mode;

// A pedal whose transitions the test scripts.
class ScriptedPedal final : public devices::ClutchPedal {
 public:
  const char* name() const noexcept override { return "scripted_pedal"; }
  void configure() override {}
  void activate() override { state_ = devices::DeviceState::kActive; }
  void deactivate() noexcept override { state_ = devices::DeviceState::kInactive; }
  [[nodiscard]] devices::DeviceState state() const noexcept override { return state_; }
  [[nodiscard]] devices::Fault fault() const noexcept override { return {}; }
  bool clear_fault() noexcept override { return true; }
  [[nodiscard]] bool pressed() const noexcept override { return level_; }
  [[nodiscard]] bool poll(devices::PedalEvent& out) noexcept override {
    if (next_ >= events_.size()) return false;
    out = events_[next_++];
    level_ = out.pressed;
    return true;
  }
  void press(int64_t t, bool down) { events_.push_back({t, down}); }

 private:
  std::vector<devices::PedalEvent> events_;
  std::size_t next_ = 0;
  bool level_ = false;
  devices::DeviceState state_ = devices::DeviceState::kInactive;
};

// The level the hand sees after polling everything pending.
bool level_after_poll(PagePedal& p) {
  devices::PedalEvent e;
  while (p.poll(e)) {
  }
  return p.pressed();
}

TEST(PagePedal, DeviceTransitionsPassUntilThePageTakesThePedal) {
  ScriptedPedal dev;
  PagePedal page(dev);
  page.activate();
  dev.press(10, true);
  devices::PedalEvent e;
  ASSERT_TRUE(page.poll(e));
  EXPECT_TRUE(e.pressed);
  EXPECT_EQ(e.stamp_ns, 10);  // the device's own stamp
  EXPECT_FALSE(page.poll(e));
  page.set_mode(Mode::kUp, 50);  // the page forces the pedal up: one edge, stamped at the command
  ASSERT_TRUE(page.poll(e));
  EXPECT_FALSE(e.pressed);
  EXPECT_EQ(e.stamp_ns, 50);
  dev.press(60, false);  // device transitions while the page decides: no edge
  dev.press(70, true);
  EXPECT_FALSE(page.poll(e));
  EXPECT_FALSE(page.pressed());
  page.set_mode(Mode::kDevice, 80);  // back to the device, which is down now: one edge
  ASSERT_TRUE(page.poll(e));
  EXPECT_TRUE(e.pressed);
  EXPECT_EQ(e.stamp_ns, 80);
}

// The whole table of page_control.hpp: every command from every state.
TEST(PageClutch, TransitionTable) {
  enum class St { kDevice, kHeld, kUp, kEstopped };
  auto enter = [](PageClutch& c, St s) {
    switch (s) {
      case St::kDevice:
        break;
      case St::kHeld:
        (void)c.apply(LiveCommandKind::kEngage, 1);
        break;
      case St::kUp:
        (void)c.apply(LiveCommandKind::kDisable, 1);
        break;
      case St::kEstopped:
        (void)c.apply(LiveCommandKind::kEstop, 1);
        break;
    }
  };
  struct Row {
    St from;
    LiveCommandKind cmd;
    bool accepted;
    Mode mode;
    bool estopped;
  };
  const Row rows[] = {
      {St::kDevice, LiveCommandKind::kEngage, true, Mode::kHeld, false},
      {St::kDevice, LiveCommandKind::kRelease, true, Mode::kDevice, false},
      {St::kDevice, LiveCommandKind::kDisable, true, Mode::kUp, false},
      {St::kDevice, LiveCommandKind::kEstop, true, Mode::kUp, true},
      {St::kHeld, LiveCommandKind::kEngage, true, Mode::kHeld, false},
      {St::kHeld, LiveCommandKind::kRelease, true, Mode::kDevice, false},
      {St::kHeld, LiveCommandKind::kDisable, true, Mode::kUp, false},
      {St::kHeld, LiveCommandKind::kEstop, true, Mode::kUp, true},
      {St::kUp, LiveCommandKind::kEngage, true, Mode::kHeld, false},
      {St::kUp, LiveCommandKind::kRelease, true, Mode::kUp, false},
      {St::kUp, LiveCommandKind::kDisable, true, Mode::kUp, false},
      {St::kUp, LiveCommandKind::kEstop, true, Mode::kUp, true},
      {St::kEstopped, LiveCommandKind::kEngage, false, Mode::kUp, true},
      {St::kEstopped, LiveCommandKind::kRelease, true, Mode::kUp, true},
      {St::kEstopped, LiveCommandKind::kDisable, true, Mode::kUp, false},
      {St::kEstopped, LiveCommandKind::kEstop, true, Mode::kUp, true},
      // Not the console's: ignored in every state.
      {St::kHeld, LiveCommandKind::kScale, false, Mode::kHeld, false},
      {St::kDevice, LiveCommandKind::kHand, false, Mode::kDevice, false},
  };
  for (const Row& r : rows) {
    ScriptedPedal dev;
    PagePedal pedal(dev);
    pedal.activate();
    PageClutch c(pedal);
    enter(c, r.from);
    const PageHandStats before = c.stats();
    const bool accepted = c.apply(r.cmd, 100);
    const std::string where = "from state " + std::to_string(static_cast<int>(r.from)) +
                              ", command " + live::live_command_name(r.cmd);
    EXPECT_EQ(accepted, r.accepted) << where;
    EXPECT_EQ(c.mode(), r.mode) << where;
    EXPECT_EQ(c.estopped(), r.estopped) << where;
    // The level the hand reads follows the mode (the device stays up here).
    EXPECT_EQ(level_after_poll(pedal), r.mode == Mode::kHeld) << where;
    const PageHandStats& after = c.stats();
    if (r.cmd == LiveCommandKind::kEngage) {
      EXPECT_EQ(after.engage - before.engage, r.accepted ? 1U : 0U) << where;
      EXPECT_EQ(after.refused_estopped - before.refused_estopped, r.accepted ? 0U : 1U) << where;
    }
    const auto counted = [&](LiveCommandKind k) { return r.cmd == k ? 1U : 0U; };
    EXPECT_EQ(after.estop - before.estop, counted(LiveCommandKind::kEstop)) << where;
    EXPECT_EQ(after.release - before.release, counted(LiveCommandKind::kRelease)) << where;
    EXPECT_EQ(after.disable - before.disable, counted(LiveCommandKind::kDisable)) << where;
  }
}

TEST(PageClutch, DescribesWhoDecides) {
  ScriptedPedal dev;
  PagePedal pedal(dev);
  PageClutch c(pedal);
  EXPECT_STREQ(c.describe(), "the console's");
  (void)c.apply(LiveCommandKind::kEngage, 1);
  EXPECT_STREQ(c.describe(), "held by the page");
  (void)c.apply(LiveCommandKind::kEstop, 2);
  EXPECT_STREQ(c.describe(), "e-stopped");
  (void)c.apply(LiveCommandKind::kDisable, 3);
  EXPECT_STREQ(c.describe(), "disabled by the page");
}

TEST(AdapterCommands, EngageEnablesScaleOnlyWhileReleasedEstopLatches) {
  follower::FollowerConfig cfg;
  follower::EndpointAdapter adapter(link::Side::kRight, cfg.adapter, cfg.right);
  LiveHandStats st;
  live::LiveCommand cmd;
  cmd.kind = LiveCommandKind::kEstop;
  apply_adapter_command(cmd, adapter, 0, st);
  EXPECT_EQ(adapter.state(), link::AdapterState::kFault);
  cmd.kind = LiveCommandKind::kEngage;
  apply_adapter_command(cmd, adapter, 1, st);
  EXPECT_EQ(adapter.state(), link::AdapterState::kFault) << "an e-stop is not undone by engage";
  cmd.kind = LiveCommandKind::kDisable;
  apply_adapter_command(cmd, adapter, 2, st);
  EXPECT_EQ(adapter.state(), link::AdapterState::kDisabled);
  cmd.kind = LiveCommandKind::kEngage;
  apply_adapter_command(cmd, adapter, 3, st);
  EXPECT_EQ(adapter.state(), link::AdapterState::kReleased);
  cmd.kind = LiveCommandKind::kScale;
  cmd.value = 0.25;
  apply_adapter_command(cmd, adapter, 4, st);
  EXPECT_DOUBLE_EQ(adapter.scale(), 0.25);
  EXPECT_EQ(st.engage, 2U);
  EXPECT_EQ(st.disable, 1U);
  EXPECT_EQ(st.estop, 1U);
  EXPECT_EQ(st.scale, 1U);
  EXPECT_EQ(st.scale_refused, 0U);
}

TEST(HandsOnDriver, DragIsRateLimitedAndBoundedTwistTimesOut) {
  HandsOnLimits lim;
  HandsOnDriver d(lim);
  follower::FollowerConfig cfg;
  follower::EndpointAdapter adapter(link::Side::kLeft, cfg.adapter, cfg.left);
  adapter.disable();
  LiveHandStats st;
  live::LiveCommand cmd;
  cmd.kind = LiveCommandKind::kHand;
  cmd.side = live::LiveSide::kLeft;
  cmd.dx_m = 0.04;
  cmd.twist = 1.0;
  cmd.yaw = -0.5;
  cmd.grasp = 0.5;
  cmd.clutch = true;
  d.apply(cmd, adapter, 0, st);
  EXPECT_EQ(adapter.state(), link::AdapterState::kReleased) << "a held pedal enables the adapter";
  EXPECT_EQ(d.input().pedal, 1);
  EXPECT_DOUBLE_EQ(d.input().lever_deg, 0.5 * lim.lever_travel_deg);
  const double dt = 0.005;
  (void)d.advance(5'000'000, dt);
  EXPECT_NEAR(d.input().offset_W_m.x(), lim.speed_m_s * dt, 1e-12) << "one step at the limit";
  for (int k = 2; k < 200; ++k) (void)d.advance(k * 5'000'000, dt);
  EXPECT_NEAR(d.input().offset_W_m.x(), 0.04, 1e-12) << "arrives, no overshoot";
  // ~1 s of cycles at 1 rad/s, but the twist stops once 0.5 s have passed without a message:
  // the cycles at 5, 10, …, 500 ms turned it (100 × 5 ms).
  EXPECT_NEAR(d.input().roll_rad, lim.twist_rate_rad_s * 100 * dt, 1e-9);
  EXPECT_NEAR(d.input().yaw_rad, -0.5 * lim.twist_rate_rad_s * 100 * dt, 1e-9);  // q8 alike
  // Reach: displacement bounded at reach_m however far the page drags.
  for (int k = 0; k < 10; ++k) d.apply(cmd, adapter, 1'000'000'000 + k, st);
  EXPECT_NEAR(d.commanded_W_m().norm(), lim.reach_m, 1e-12);
  EXPECT_EQ(st.hand, 11U);
}

}  // namespace
}  // namespace openmaster::session
