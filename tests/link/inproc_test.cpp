#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "link/codec.hpp"
#include "link/inproc.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::link {
namespace {

TEST(InprocChannel, DeliversWireBytesAfterLatencyInOrderWithoutAllocating) {
  InprocChannel channel(2'000'000);  // 2 ms
  std::array<uint8_t, kMasterStateWireSize> bytes{};
  MasterState s;
  s.flags = master_flags::kAll;
  std::vector<uint32_t> received;
  received.reserve(16);
  test::AllocGuard guard;
  for (uint32_t k = 0; k < 5; ++k) {
    s.seq = k;
    s.stamp_ns = k * 5'000'000LL;
    encode(s, bytes);
    ASSERT_TRUE(channel.publish(bytes, s.stamp_ns));
  }
  auto on_sample = [&](std::span<const uint8_t> b, int64_t publish_ns) {
    MasterState out;
    ASSERT_TRUE(decode(b, out).ok());
    EXPECT_EQ(out.stamp_ns, publish_ns);
    received.push_back(out.seq);
  };
  EXPECT_EQ(channel.deliver(1'999'999, on_sample), 0);  // not due yet
  EXPECT_EQ(channel.deliver(7'000'000, on_sample), 2);  // samples 0 and 1
  EXPECT_EQ(channel.deliver(100'000'000, on_sample), 3);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(received, (std::vector<uint32_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(channel.stats().delivered, 5U);
}

TEST(InprocChannel, CountsDropsWhenFullOrOversize) {
  InprocChannel channel;
  std::array<uint8_t, kInprocMaxBytes + 1> big{};
  EXPECT_FALSE(channel.publish(big, 0));
  EXPECT_EQ(channel.stats().dropped_oversize, 1U);
  std::array<uint8_t, 8> small{};
  int accepted = 0;
  for (int i = 0; i < 1100; ++i) accepted += channel.publish(small, i) ? 1 : 0;
  EXPECT_EQ(accepted, 1024);
  EXPECT_EQ(channel.stats().dropped_full, 76U);
}

}  // namespace
}  // namespace openmaster::link
