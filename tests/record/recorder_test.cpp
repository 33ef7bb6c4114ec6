#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "mcap_fixture.hpp"
#include "record/mcap_reader.hpp"
#include "record/recorder.hpp"
#include "record/ros_msgs.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::record {
namespace {

using test::temp_path;

struct Counts {
  std::map<uint16_t, uint64_t> per_channel;
  std::map<uint16_t, uint32_t> next_seq;
  bool in_order = true;
  bool decodes = true;
};

Counts read_counts(const std::filesystem::path& path, McapScanReport* report = nullptr) {
  Counts c;
  McapReader r;
  EXPECT_TRUE(r.open(path).ok());
  EXPECT_TRUE(r.has_summary()) << r.summary_status().message;
  const auto rep = r.read_messages([&](const McapMessageView& m) {
    ++c.per_channel[m.channel_id];
    c.in_order = c.in_order && m.sequence == c.next_seq[m.channel_id];
    c.next_seq[m.channel_id] = m.sequence + 1;
    ros::JointState js;
    c.decodes = c.decodes && ros::decode_message(m.data, js) == CdrError::kOk &&
                js.header.stamp.to_ns() == static_cast<int64_t>(m.log_time_ns) &&
                js.position.size() == 6 && js.position[0] == static_cast<double>(m.sequence);
  });
  EXPECT_TRUE(rep.status.ok()) << rep.status.message;
  if (report != nullptr) *report = rep;
  return c;
}

// A 200 Hz-like producer: every 5 ms of simulated time, one JointState per channel, pushed in a
// burst without pausing between channels. With `room_waits`, the producer pushes a burst only
// when the ring has room for all of it (waiting otherwise, and counting the waits), so the ring
// keeps up by construction, whatever the writer's speed on this machine.
void produce(RecordLane& lane, const std::vector<uint16_t>& channels, int steps,
             std::chrono::microseconds pause, std::atomic<int64_t>* allocations,
             int64_t* room_waits = nullptr) {
  ros::JointState js;
  js.header.frame_id = "base";
  js.name = {"j1", "j2", "j3", "j4", "j5", "j6"};
  js.position.assign(6, 0.0);
  js.velocity.assign(6, 0.0);
  js.effort.assign(6, 0.0);
  int64_t allocs = 0;
  for (int k = 0; k < steps; ++k) {
    const int64_t t = int64_t{k} * 5'000'000;
    if (room_waits != nullptr) {
      // Single producer: queued() can only shrink behind our back, so the room seen here stays.
      while (lane.queued() + channels.size() > RecordLane::Ring::capacity()) {
        ++*room_waits;
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    {
      openmaster::test::AllocGuard guard;
      js.header.stamp = ros::Time::from_ns(t);
      js.position[0] = static_cast<double>(k);
      for (uint16_t ch : channels) lane.push_message(ch, static_cast<uint32_t>(k), t, t, js);
      allocs += guard.allocations();
    }
    if (pause.count() > 0) std::this_thread::sleep_for(pause);
  }
  if (allocations != nullptr) *allocations = allocs;
}

TEST(Recorder, NothingIsLostWhenTheRingKeepsUp) {
  const auto path = temp_path("recorder_ok");
  RecorderOptions o;
  o.writer.chunk_size_bytes = 32 * 1024;
  Recorder rec(path, SchemaCatalogue::standard(), o);
  std::vector<uint16_t> right, left;
  for (int i = 0; i < 6; ++i) {
    right.push_back(
        rec.add_ros2_channel("/right/js" + std::to_string(i), "sensor_msgs/JointState"));
    left.push_back(rec.add_ros2_channel("/left/js" + std::to_string(i), "sensor_msgs/JointState"));
  }
  RecordLane& lane_r = rec.add_lane();
  RecordLane& lane_l = rec.add_lane();
  rec.start();
  // 10 s of 200 Hz (12 channels, 24 000 messages), pushed 5× faster than real time (~12 k
  // messages/s). "The ring keeps up" is made structural rather than assumed of the machine: each
  // producer pushes a burst of 6 only when its ring (RecordLane::Ring::capacity() = 4096 slots)
  // has room for it, so the margin is the configured capacity, not the writer's observed speed
  // (under ASan on a loaded 2-core machine the writer may fall behind 12 k/s; then the producer
  // waits instead of the test failing). What is checked: every message pushed is written, once,
  // in order, and decodes.
  constexpr int kSteps = 2000;
  std::atomic<int64_t> allocs_r{-1}, allocs_l{-1};
  int64_t waits_r = 0, waits_l = 0;
  std::thread pr([&] {
    produce(lane_r, right, kSteps, std::chrono::microseconds(1000), &allocs_r, &waits_r);
  });
  std::thread pl(
      [&] { produce(lane_l, left, kSteps, std::chrono::microseconds(1000), &allocs_l, &waits_l); });
  pr.join();
  pl.join();
  rec.stop();
  std::printf("producers waited for ring room %lld / %lld times\n", static_cast<long long>(waits_r),
              static_cast<long long>(waits_l));
  const auto st = rec.stats();
  EXPECT_EQ(allocs_r.load(), 0);  // push allocates nothing
  EXPECT_EQ(allocs_l.load(), 0);
  EXPECT_EQ(st.pushed, 12U * kSteps);
  EXPECT_EQ(st.dropped(), 0U);
  EXPECT_EQ(st.written, 12U * kSteps);

  const auto c = read_counts(path);
  ASSERT_EQ(c.per_channel.size(), 12U);
  for (const auto& [ch, n] : c.per_channel) EXPECT_EQ(n, static_cast<uint64_t>(kSteps)) << ch;
  EXPECT_TRUE(c.in_order);
  EXPECT_TRUE(c.decodes);
  std::filesystem::remove(path);
}

TEST(Recorder, DropsAreCountedWhenTheRingIsFull) {
  const auto path = temp_path("recorder_full");
  Recorder rec(path, SchemaCatalogue::standard());
  const uint16_t ch = rec.add_ros2_channel("/js", "sensor_msgs/JointState");
  RecordLane& lane = rec.add_lane();
  // The writer thread is not started: the ring fills and every further push is a counted drop,
  // returned immediately.
  constexpr int kSteps = static_cast<int>(RecordLane::Ring::capacity()) + 500;
  const auto t0 = std::chrono::steady_clock::now();
  produce(lane, {ch}, kSteps, std::chrono::microseconds(0), nullptr);
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_LT(took, std::chrono::seconds(5));  // never waits
  EXPECT_EQ(lane.dropped_full(), 500U);
  EXPECT_EQ(lane.queued(), RecordLane::Ring::capacity());
  // Oversized payloads are refused and counted separately.
  std::vector<uint8_t> big(kRecordSlotPayload + 1, 0);
  EXPECT_FALSE(lane.push(ch, 0, 0, 0, big));
  EXPECT_EQ(lane.dropped_oversize(), 1U);

  rec.start();
  rec.stop();
  const auto st = rec.stats();
  EXPECT_EQ(st.pushed, static_cast<uint64_t>(kSteps) + 1);
  EXPECT_EQ(st.dropped_full, 500U);
  EXPECT_EQ(st.dropped_oversize, 1U);
  EXPECT_EQ(st.written, RecordLane::Ring::capacity());
  const auto c = read_counts(path);
  EXPECT_EQ(c.per_channel.at(ch), RecordLane::Ring::capacity());
  EXPECT_TRUE(c.in_order);  // the first `capacity` messages, in order
  std::filesystem::remove(path);
}

TEST(Recorder, PeriodicFlushMakesRecentDataDurableBeforeStop) {
  const auto path = temp_path("recorder_flush");
  RecorderOptions o;
  o.flush_interval_ns = 20'000'000;  // 20 ms
  Recorder rec(path, SchemaCatalogue::standard(), o);
  const uint16_t ch = rec.add_ros2_channel("/js", "sensor_msgs/JointState");
  RecordLane& lane = rec.add_lane();
  rec.start();
  produce(lane, {ch}, 100, std::chrono::microseconds(0), nullptr);
  // While still recording, a reader of the open file (no footer yet) finds the messages.
  uint64_t seen = 0;
  for (int i = 0; i < 200 && seen < 100; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    McapReader r;
    ASSERT_TRUE(r.open(path).ok());
    EXPECT_FALSE(r.has_summary());
    seen = r.statistics().message_count;
  }
  EXPECT_EQ(seen, 100U);
  rec.stop();
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace openmaster::record

namespace openmaster::record {
namespace {

// With one lane and no wall-clock flushes, the same messages give a byte-identical file.
TEST(Recorder, SameMessagesGiveAByteIdenticalFile) {
  std::vector<std::vector<char>> files;
  for (int run = 0; run < 2; ++run) {
    const auto path = temp_path("recorder_det");
    RecorderOptions o;
    o.flush_interval_ns = 0;
    o.writer.chunk_size_bytes = 8 * 1024;
    {
      Recorder rec(path, SchemaCatalogue::standard(), o);
      const uint16_t a = rec.add_ros2_channel("/a", "sensor_msgs/JointState");
      const uint16_t b = rec.add_ros2_channel("/b", "sensor_msgs/JointState");
      RecordLane& lane = rec.add_lane();
      rec.start();
      produce(lane, {a, b}, 1000, std::chrono::microseconds(run == 0 ? 0 : 50), nullptr);
      rec.stop();
      EXPECT_EQ(rec.stats().dropped(), 0U);
    }
    std::ifstream in(path, std::ios::binary);
    files.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    std::filesystem::remove(path);
  }
  ASSERT_GT(files[0].size(), 10000U);
  EXPECT_TRUE(files[0] == files[1]);
}

}  // namespace
}  // namespace openmaster::record

#include "core/config.hpp"

namespace openmaster::record {
namespace {

TEST(RecorderOptions, LoadStrictlyFromYaml) {
  RecorderOptions o;
  core::apply_yaml(o,
                   "flush_interval_ns: 0\nwriter:\n  chunk_size_bytes: 4096\n  compression: none\n",
                   "test.yaml");
  EXPECT_EQ(o.flush_interval_ns, 0);
  EXPECT_EQ(o.writer.chunk_size_bytes, 4096U);
  EXPECT_EQ(o.writer.compression, ChunkCompression::kNone);
  EXPECT_EQ(o.writer.profile, "ros2");
  EXPECT_THROW(core::apply_yaml(o, "writer:\n  compression: lz5\n", "test.yaml"),
               core::ConfigError);
  EXPECT_THROW(core::apply_yaml(o, "chunk_size: 1\n", "test.yaml"), core::ConfigError);
  EXPECT_NE(core::to_yaml(o).find("zstd_level"), std::string::npos);
}

}  // namespace
}  // namespace openmaster::record
