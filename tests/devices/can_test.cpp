#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "devices/can_socket.hpp"
#include "devices/can_virtual.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::devices {
namespace {

CanFrame frame(uint32_t id, uint8_t first) { return make_frame(id, {first, 1, 2, 3, 4, 5, 6, 7}); }

TEST(VirtualCan, DeliversToOtherEndpointsInOrderNotToSender) {
  core::SimClock clock(1000);
  VirtualCanBus bus(clock);
  auto a = bus.open("a");
  auto b = bus.open("b");
  auto c = bus.open("c");
  ASSERT_TRUE(a->send(frame(0x100, 1)));
  clock.advance_ns(10);
  ASSERT_TRUE(a->send(frame(0x101, 2)));
  CanFrame f;
  EXPECT_FALSE(a->receive(f));  // no own-message reception
  for (auto* ep : {b.get(), c.get()}) {
    ASSERT_TRUE(ep->receive(f));
    EXPECT_EQ(f.id, 0x100U);
    EXPECT_EQ(f.stamp_ns, 1000);
    ASSERT_TRUE(ep->receive(f));
    EXPECT_EQ(f.id, 0x101U);
    EXPECT_EQ(f.data[0], 2);
    EXPECT_EQ(f.stamp_ns, 1010);
    EXPECT_FALSE(ep->receive(f));
  }
}

TEST(VirtualCan, FiltersByIdAndMaskAndKind) {
  core::SimClock clock;
  VirtualCanBus bus(clock);
  auto tx = bus.open("tx");
  auto rx = bus.open("rx");
  const std::array<CanFilter, 2> filters{{{0x250, 0x7F0, false}, {0x4AF, 0x7FF, false}}};
  rx->set_filters(filters);
  for (uint32_t id : {0x24FU, 0x250U, 0x256U, 0x25FU, 0x260U, 0x4AFU, 0x4AEU}) {
    ASSERT_TRUE(tx->send(frame(id, 0)));
  }
  CanFrame ext = frame(0x250, 0);
  ext.flags = can_flags::kExtended;
  ASSERT_TRUE(tx->send(ext));  // extended 0x250 does not match a standard filter
  CanFrame err;
  err.flags = can_flags::kError;
  err.id = CAN_ERR_BUSOFF;
  err.dlc = 8;
  ASSERT_TRUE(tx->send(err));  // error frames always pass
  std::vector<uint32_t> got;
  CanFrame f;
  while (rx->receive(f)) got.push_back(f.error() ? 0xFFFF : f.id);
  EXPECT_EQ(got, (std::vector<uint32_t>{0x250, 0x256, 0x25F, 0x4AF, 0xFFFF}));
}

TEST(VirtualCan, OverflowIsCountedAndDownBusRefusesFrames) {
  core::SimClock clock;
  VirtualCanBus bus(clock);
  auto tx = bus.open("tx");
  auto rx = bus.open("rx", 4);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(tx->send(frame(0x10, static_cast<uint8_t>(i))));
  EXPECT_EQ(rx->pending(), 4U);
  EXPECT_EQ(rx->stats().rx_overruns, 6U);
  CanFrame f;
  ASSERT_TRUE(rx->receive(f));
  EXPECT_EQ(f.data[0], 0);  // the oldest frames are kept, the newest dropped (like a socket)
  bus.set_down(true);
  EXPECT_FALSE(tx->send(frame(0x10, 0)));
  EXPECT_EQ(tx->stats().tx_dropped, 1U);
  EXPECT_EQ(tx->bus_state(), CanBusState::kDown);
  CanFrame bad = frame(0x10, 0);
  bad.dlc = 9;
  bus.set_down(false);
  EXPECT_FALSE(tx->send(bad));
}

struct Echo : CanListener {
  VirtualCanEndpoint* ep = nullptr;
  int seen = 0;
  void on_frame(const CanFrame& f) noexcept override {
    ++seen;
    CanFrame r = f;
    r.id = f.id + 1;
    (void)ep->send(r);
  }
};

TEST(VirtualCan, ListenerRepliesSynchronouslyInsideSend) {
  core::SimClock clock;
  VirtualCanBus bus(clock);
  auto host = bus.open("host");
  auto dev = bus.open("dev");
  Echo echo;
  echo.ep = dev.get();
  const std::array<CanFilter, 1> only{{{0x200, 0x7FF, false}}};
  dev->set_filters(only);
  dev->set_listener(&echo);
  ASSERT_TRUE(host->send(frame(0x200, 9)));
  CanFrame f;
  ASSERT_TRUE(host->receive(f));  // the reply is already there when send() returns
  EXPECT_EQ(f.id, 0x201U);
  EXPECT_EQ(echo.seen, 1);
  dev->set_listener(nullptr);
}

TEST(VirtualCan, SendAndReceiveAllocateNothing) {
  core::SimClock clock;
  VirtualCanBus bus(clock);
  auto tx = bus.open("tx");
  auto rx = bus.open("rx");
  const CanFrame f0 = frame(0x123, 1);
  CanFrame f;
  openmaster::test::AllocGuard guard;
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(tx->send(f0));
    ASSERT_TRUE(rx->receive(f));
  }
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(VirtualCan, ConcurrentSendersLoseNothing) {
  core::SteadyClock clock;
  VirtualCanBus bus(clock);
  auto a = bus.open("a");
  auto b = bus.open("b");
  auto rx = bus.open("rx", 20000);
  constexpr int kN = 5000;
  std::thread ta([&] {
    for (int i = 0; i < kN; ++i) ASSERT_TRUE(a->send(frame(0x1, 0)));
  });
  std::thread tb([&] {
    for (int i = 0; i < kN; ++i) ASSERT_TRUE(b->send(frame(0x2, 0)));
  });
  ta.join();
  tb.join();
  int n1 = 0, n2 = 0;
  CanFrame f;
  while (rx->receive(f)) (f.id == 1 ? n1 : n2)++;
  EXPECT_EQ(n1, kN);
  EXPECT_EQ(n2, kN);
}

TEST(VirtualCan, WaitReceiveTimesOut) {
  core::SteadyClock clock;
  VirtualCanBus bus(clock);
  auto rx = bus.open("rx");
  CanFrame f;
  EXPECT_FALSE(rx->wait_receive(f, 2'000'000));
}

// ---- SocketCAN frame handling (no socket: the kernel here has no CAN support) --------------

TEST(SocketCan, KernelFrameConversionKeepsIdFlagsAndData) {
  struct can_frame k;
  std::memset(&k, 0, sizeof(k));
  k.can_id = 0x12345678U | CAN_EFF_FLAG;
  k.can_dlc = 3;
  k.data[0] = 0xAA;
  k.data[2] = 0xCC;
  k.data[5] = 0x55;  // beyond DLC: not copied
  const CanFrame f = socketcan::from_kernel(k, 42);
  EXPECT_TRUE(f.extended());
  EXPECT_FALSE(f.rtr());
  EXPECT_EQ(f.id, 0x12345678U & CAN_EFF_MASK);
  EXPECT_EQ(f.dlc, 3);
  EXPECT_EQ(f.data[0], 0xAA);
  EXPECT_EQ(f.data[2], 0xCC);
  EXPECT_EQ(f.data[5], 0);
  EXPECT_EQ(f.stamp_ns, 42);
  const struct can_frame back = socketcan::to_kernel(f);
  EXPECT_EQ(back.can_id, k.can_id);
  EXPECT_EQ(back.can_dlc, 3);

  k.can_id = 0x7FF | CAN_RTR_FLAG;
  const CanFrame r = socketcan::from_kernel(k, 0);
  EXPECT_TRUE(r.rtr());
  EXPECT_FALSE(r.extended());
  EXPECT_EQ(r.id, 0x7FFU);
  EXPECT_EQ(socketcan::to_kernel(r).can_id, 0x7FFU | CAN_RTR_FLAG);

  k.can_dlc = 15;  // CAN FD length on a classic socket: clamped
  EXPECT_EQ(socketcan::from_kernel(k, 0).dlc, 8);
}

TEST(SocketCan, ErrorFramesDriveTheBusStateThroughBusOffAndRestart) {
  struct can_frame k;
  std::memset(&k, 0, sizeof(k));
  k.can_dlc = CAN_ERR_DLC;
  k.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  k.data[1] = CAN_ERR_CRTL_TX_WARNING;
  k.data[6] = 97;
  auto f = socketcan::from_kernel(k, 0);
  ASSERT_TRUE(f.error());
  auto e = socketcan::decode_error_frame(f);
  EXPECT_TRUE(e.controller_problem);
  EXPECT_TRUE(e.warning);
  EXPECT_EQ(e.tx_error_counter, 97);
  CanBusState s = socketcan::next_state(CanBusState::kErrorActive, e);
  EXPECT_EQ(s, CanBusState::kErrorWarning);

  k.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  s = socketcan::next_state(s, socketcan::decode_error_frame(socketcan::from_kernel(k, 0)));
  EXPECT_EQ(s, CanBusState::kErrorPassive);

  k.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  k.data[1] = 0;
  e = socketcan::decode_error_frame(socketcan::from_kernel(k, 0));
  EXPECT_TRUE(e.bus_off);
  s = socketcan::next_state(s, e);
  EXPECT_EQ(s, CanBusState::kBusOff);

  k.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;  // warnings while off do not "un-bus-off"
  k.data[1] = CAN_ERR_CRTL_RX_WARNING;
  s = socketcan::next_state(s, socketcan::decode_error_frame(socketcan::from_kernel(k, 0)));
  EXPECT_EQ(s, CanBusState::kBusOff);

  k.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
  k.data[1] = 0;
  e = socketcan::decode_error_frame(socketcan::from_kernel(k, 0));
  EXPECT_TRUE(e.restarted);
  EXPECT_EQ(socketcan::next_state(s, e), CanBusState::kErrorActive);

  k.can_id = CAN_ERR_FLAG | CAN_ERR_ACK | CAN_ERR_PROT | CAN_ERR_LOSTARB;
  e = socketcan::decode_error_frame(socketcan::from_kernel(k, 0));
  EXPECT_TRUE(e.no_ack);
  EXPECT_TRUE(e.protocol_violation);
  EXPECT_TRUE(e.lost_arbitration);
  EXPECT_FALSE(e.bus_off);
}

TEST(SocketCan, TimestampIsReadFromTheControlMessage) {
  alignas(struct cmsghdr) char control[CMSG_SPACE(sizeof(struct timespec))];
  std::memset(control, 0, sizeof(control));
  struct msghdr msg;
  std::memset(&msg, 0, sizeof(msg));
  msg.msg_control = control;
  msg.msg_controllen = sizeof(control);
  EXPECT_EQ(socketcan::realtime_stamp_from_cmsg(msg), -1);  // zeroed header: cmsg_len 0
  struct cmsghdr* c = CMSG_FIRSTHDR(&msg);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SCM_TIMESTAMPNS;
  c->cmsg_len = CMSG_LEN(sizeof(struct timespec));
  const struct timespec ts { 1700000000, 123456789 };
  std::memcpy(CMSG_DATA(c), &ts, sizeof(ts));
  EXPECT_EQ(socketcan::realtime_stamp_from_cmsg(msg), 1700000000123456789LL);
  msg.msg_controllen = 0;
  EXPECT_EQ(socketcan::realtime_stamp_from_cmsg(msg), -1);
}

TEST(SocketCan, MissingInterfaceThrowsNamingIt) {
  SocketCanConfig c;
  c.interface = "can_om_missing";
  try {
    SocketCanBus bus(c);
    FAIL() << "opened a CAN interface that does not exist";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("can_om_missing"), std::string::npos) << e.what();
  }
  c.interface = "this_name_is_far_too_long_for_linux";
  EXPECT_THROW(SocketCanBus{c}, std::runtime_error);
}

}  // namespace
}  // namespace openmaster::devices
