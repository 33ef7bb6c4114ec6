// link::SourceGate (one writer per stream) and the writer identity the DDS transport carries: a
// MasterState writer announces its identity in USER_DATA, the subscriber tells two writers on
// one topic apart (publication handle, GUID, identity) and hands both to the handler.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <set>
#include <string>

#include "link/dds_transport.hpp"
#include "link/source_gate.hpp"

namespace openmaster::link {
namespace {

constexpr int64_t kMs = 1'000'000;

TEST(SourceGateTest, BindsTheFirstAllowedWriterAfterOpenAndRejectsEveryOther) {
  SourceGate g({.presence_window_ns = 100 * kMs, .rebind_silence_ns = 200 * kMs});
  const SampleSource a{1, identity_hash("a"), true}, b{2, identity_hash("b"), true};
  EXPECT_EQ(g.admit(a, 0), SourceVerdict::kClosed);  // closed: passes, binds nothing
  EXPECT_FALSE(g.bound());
  g.open();
  EXPECT_EQ(g.admit(a, 1 * kMs, /*bindable=*/false), SourceVerdict::kAccept);  // malformed
  EXPECT_FALSE(g.bound());
  EXPECT_EQ(g.admit(a, 2 * kMs), SourceVerdict::kBound);
  EXPECT_EQ(g.admit(a, 3 * kMs), SourceVerdict::kAccept);
  EXPECT_FALSE(g.second_source(3 * kMs));
  EXPECT_EQ(g.admit(b, 4 * kMs), SourceVerdict::kOtherWriter);
  EXPECT_TRUE(g.second_source(4 * kMs));
  EXPECT_TRUE(g.second_source(103 * kMs));
  EXPECT_FALSE(g.second_source(104 * kMs));  // the presence window has passed
  // b keeps being rejected however long a is silent: it is not a's identity.
  EXPECT_EQ(g.admit(b, 10'000 * kMs), SourceVerdict::kOtherWriter);
  ASSERT_EQ(g.writers().size(), 2U);
  EXPECT_EQ(g.writers()[0].accepted, 4U);  // closed, malformed, bound, accepted
  EXPECT_EQ(g.writers()[1].rejected, 2U);
  EXPECT_EQ(g.rejected_total(), 2U);
  // close → open: the next writer binds.
  g.close();
  g.open();
  EXPECT_EQ(g.admit(b, 10'001 * kMs), SourceVerdict::kBound);
  EXPECT_EQ(g.admit(a, 10'002 * kMs), SourceVerdict::kOtherWriter);
  EXPECT_EQ(g.binds(), 2U);
}

TEST(SourceGateTest, SameIdentityRebindsOnlyAfterSilenceAndNeverWhenNotAllowed) {
  SourceGate g({.presence_window_ns = 100 * kMs, .rebind_silence_ns = 200 * kMs});
  g.open();
  const uint64_t id = identity_hash("console");
  EXPECT_EQ(g.admit({1, id, true}, 0), SourceVerdict::kBound);
  EXPECT_EQ(g.admit({2, id, true}, 100 * kMs), SourceVerdict::kOtherWriter);  // not silent yet
  EXPECT_EQ(g.admit({2, id, false}, 300 * kMs), SourceVerdict::kNotAllowed);
  EXPECT_EQ(g.admit({2, id, true}, 300 * kMs, /*bindable=*/false), SourceVerdict::kOtherWriter);
  EXPECT_EQ(g.admit({2, id, true}, 300 * kMs), SourceVerdict::kRebound);
  EXPECT_EQ(g.bound_source().writer, 2U);
  EXPECT_EQ(g.admit({1, id, true}, 301 * kMs), SourceVerdict::kOtherWriter);  // the old one
  EXPECT_EQ(g.rebinds(), 1U);
  // No identity: never rebound.
  SourceGate h({.presence_window_ns = 100 * kMs, .rebind_silence_ns = 200 * kMs});
  h.open();
  EXPECT_EQ(h.admit({1, 0, true}, 0), SourceVerdict::kBound);
  EXPECT_EQ(h.admit({2, 0, true}, 10'000 * kMs), SourceVerdict::kOtherWriter);
}

TEST(SourceGateTest, NotAllowedNeverBindsAndManyWritersOverflowTheTable) {
  SourceGate g;
  g.open();
  EXPECT_EQ(g.admit({9, identity_hash("x"), false}, 0), SourceVerdict::kNotAllowed);
  EXPECT_FALSE(g.bound());
  EXPECT_FALSE(g.second_source(0));  // nothing bound: nothing to hold for
  EXPECT_EQ(g.admit({1, identity_hash("y"), true}, kMs), SourceVerdict::kBound);
  for (uint64_t w = 10; w < 20; ++w) (void)g.admit({w, 0, true}, 2 * kMs);
  EXPECT_EQ(g.writers().size(), SourceGate::kMaxWriters);
  EXPECT_EQ(g.writers_overflow(), 12U - SourceGate::kMaxWriters);
  EXPECT_EQ(g.rejected_total(), 11U);
}

TEST(SourceGateTest, IdentityHashIsZeroOnlyForNoName) {
  EXPECT_EQ(identity_hash(""), 0U);
  EXPECT_NE(identity_hash("a"), 0U);
  EXPECT_NE(identity_hash("a"), identity_hash("b"));
}

DdsConfig gate_config(const std::string& identity) {
  DdsConfig c;
  c.domain_id = 1 + static_cast<int>((getpid() + 7) % 200);
  c.topic_namespace = "om_gate_" + std::to_string(getpid());
  c.identity = identity;
  return c;
}

TEST(DdsWriterIdentityTest, TwoWritersOnOneTopicAreToldApartWithTheirIdentities) {
  DdsParticipant pa(gate_config("console-a")), pb(gate_config("console-b"));
  DdsParticipant ps(gate_config("follower"));
  std::mutex m;
  std::set<std::pair<uint64_t, uint64_t>> seen;  // (writer, identity)
  std::atomic<int> n{0};
  MasterStateSubscriber sub(ps, Side::kRight, [&](const MasterState&, const ReceiveInfo& info) {
    const std::lock_guard lock(m);
    seen.insert({info.writer, info.identity});
    ++n;
  });
  MasterStatePublisher a(pa, Side::kRight), b(pb, Side::kRight);
  ASSERT_TRUE(a.wait_for_subscribers(1, 10'000 * kMs));
  ASSERT_TRUE(b.wait_for_subscribers(1, 10'000 * kMs));
  ASSERT_TRUE(sub.wait_for_publishers(2, 10'000 * kMs));
  MasterState s;
  s.side = Side::kRight;
  s.flags = master_flags::kAll;
  for (uint32_t k = 0; k < 20 && n.load() < 10; ++k) {
    s.seq = k;
    ASSERT_TRUE(a.publish(s));
    ASSERT_TRUE(b.publish(s));
    usleep(20'000);
  }
  {
    const std::lock_guard lock(m);
    ASSERT_EQ(seen.size(), 2U);
    std::set<uint64_t> ids;
    for (const auto& [w, id] : seen) {
      EXPECT_NE(w, 0U);
      ids.insert(id);
    }
    EXPECT_EQ(ids, (std::set<uint64_t>{identity_hash("console-a"), identity_hash("console-b")}));
  }
  const std::vector<WriterInfo> ws = sub.writers();
  ASSERT_EQ(ws.size(), 2U);
  std::set<std::string> names;
  for (const auto& w : ws) {
    EXPECT_TRUE(w.resolved);
    EXPECT_EQ(w.guid.size(), 32U);
    EXPECT_NE(w.user_data.find("openmaster.console=" + w.identity + ";"), std::string::npos)
        << w.user_data;
    EXPECT_NE(w.user_data.find("pid="), std::string::npos) << w.user_data;
    EXPECT_EQ(sub.writer(w.handle).guid, w.guid);
    names.insert(w.identity);
  }
  EXPECT_EQ(names, (std::set<std::string>{"console-a", "console-b"}));
  EXPECT_NE(ws[0].guid, ws[1].guid);
}

TEST(DdsWriterIdentityTest, IdentityDefaultsToTheHostNameAndRejectsSeparators) {
  DdsConfig c;
  EXPECT_FALSE(dds_identity(c).empty());
  c.identity = "bad;name";
  EXPECT_THROW((void)dds_identity(c), std::invalid_argument);
  c.identity = "a=b";
  EXPECT_THROW((void)dds_identity(c), std::invalid_argument);
  c.identity = "console-1";
  EXPECT_EQ(dds_identity(c), "console-1");
}

}  // namespace
}  // namespace openmaster::link
