// MCAP recording throughput: a 200 Hz session over many channels (JointState / PoseStamped /
// MasterState mix), written with the synchronous McapWriter (zstd and uncompressed), pushed
// through a Recorder lane, and read back (on one thread, and with the chunks decompressed on a
// second). Counters: messages/s and payload MB/s.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"
#include "record/recorder.hpp"
#include "record/ros_msgs.hpp"
#include "record/schema_catalogue.hpp"

namespace {

using namespace openmaster::record;

std::filesystem::path bench_path(const char* stem) {
  return std::filesystem::temp_directory_path() /
         (std::string("openmaster_bench_") + stem + "_" + std::to_string(::getpid()) + ".mcap");
}

struct Sample {
  uint16_t channel;
  std::vector<uint8_t> bytes;
};

// One 5 ms tick: `channels` messages, a third each JointState (6 joints), PoseStamped,
// MasterState.
std::vector<Sample> tick(int k, int channels) {
  std::vector<Sample> out;
  const int64_t t = int64_t{k} * 5'000'000;
  for (int c = 0; c < channels; ++c) {
    Sample s{static_cast<uint16_t>(c + 1), {}};
    if (c % 3 == 0) {
      ros::JointState m;
      m.header.stamp = ros::Time::from_ns(t);
      for (int j = 0; j < 6; ++j) {
        m.name.push_back("joint" + std::to_string(j + 1));
        m.position.push_back(std::sin(0.01 * k + j));
        m.velocity.push_back(std::cos(0.01 * k + j));
        m.effort.push_back(0.1 * j);
      }
      s.bytes = ros::encode_message(m);
    } else if (c % 3 == 1) {
      ros::PoseStamped m;
      m.header = {ros::Time::from_ns(t), "W"};
      m.position_m = {std::sin(0.01 * k), std::cos(0.01 * k), 0.2};
      s.bytes = ros::encode_message(m);
    } else {
      openmaster::link::MasterState m;
      m.stamp_ns = t;
      m.seq = static_cast<uint32_t>(k);
      m.position_W_m = {0.01 * k, 0.0, 0.3};
      s.bytes = ros::encode_message(m);
    }
    out.push_back(std::move(s));
  }
  return out;
}

void add_channels(McapWriter& w, int channels, const SchemaCatalogue& cat) {
  for (int c = 0; c < channels; ++c) {
    const char* type = c % 3 == 0   ? "sensor_msgs/JointState"
                       : c % 3 == 1 ? "geometry_msgs/PoseStamped"
                                    : "openmaster_msgs/MasterState";
    w.add_ros2_channel("/ch" + std::to_string(c), type, cat);
  }
}

SchemaCatalogue catalogue() {
  auto cat = SchemaCatalogue::standard();
  cat.add("openmaster_msgs/MasterState",
          "int64 stamp_ns\nuint32 seq\nuint8 side\nuint8 clutch\nuint8 flags\nuint8 version\n"
          "float64[3] position\nfloat64[4] orientation\nfloat64[2] wrist\nfloat64 grasp\n");
  return cat;
}

constexpr int kTicks = 2000;  // 10 s at 200 Hz

// Precomputed payloads for 100 distinct ticks, reused cyclically (encoding is not timed here).
const std::vector<std::vector<Sample>>& payloads(int channels) {
  static std::map<int, std::vector<std::vector<Sample>>> cache;
  auto& v = cache[channels];
  if (v.empty()) {
    for (int k = 0; k < 100; ++k) v.push_back(tick(k, channels));
  }
  return v;
}

void BM_WriteSession(benchmark::State& state) {
  const int channels = static_cast<int>(state.range(0));
  const bool zstd = state.range(1) != 0;
  const auto& ticks = payloads(channels);
  const auto cat = catalogue();
  const auto path = bench_path("write");
  uint64_t messages = 0;
  uint64_t bytes = 0;
  uint64_t file_bytes = 0;
  for (auto _ : state) {
    McapWriterOptions o;
    o.compression = zstd ? ChunkCompression::kZstd : ChunkCompression::kNone;
    McapWriter w(path, o);
    add_channels(w, channels, cat);
    for (int k = 0; k < kTicks; ++k) {
      const uint64_t t = static_cast<uint64_t>(k) * 5'000'000;
      for (const auto& s : ticks[static_cast<std::size_t>(k % 100)]) {
        w.write(McapMessage{s.channel, static_cast<uint32_t>(k), t, t, s.bytes});
        ++messages;
        bytes += s.bytes.size();
      }
    }
    w.close();
    file_bytes = w.bytes_written();
  }
  state.counters["messages_per_s"] =
      benchmark::Counter(static_cast<double>(messages), benchmark::Counter::kIsRate);
  state.counters["payload_MB_per_s"] =
      benchmark::Counter(static_cast<double>(bytes) / 1e6, benchmark::Counter::kIsRate);
  state.counters["file_MB"] = static_cast<double>(file_bytes) / 1e6;
  state.counters["realtime_factor"] = benchmark::Counter(
      kTicks * 0.005 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  std::filesystem::remove(path);
}
BENCHMARK(BM_WriteSession)
    ->ArgsProduct({{12, 48}, {0, 1}})
    ->ArgNames({"channels", "zstd"})
    ->Unit(benchmark::kMillisecond);

// Producer cost of one push (CDR-encode a 6-joint JointState into the slot and queue it) while
// the recorder thread writes.
void BM_RecorderPushJointState(benchmark::State& state) {
  const auto path = bench_path("recorder");
  uint64_t dropped = 0;
  {
    Recorder rec(path, SchemaCatalogue::standard());
    const uint16_t ch = rec.add_ros2_channel("/js", "sensor_msgs/JointState");
    RecordLane& lane = rec.add_lane();
    rec.start();
    ros::JointState js;
    js.name = {"j1", "j2", "j3", "j4", "j5", "j6"};
    js.position.assign(6, 0.1);
    js.velocity.assign(6, 0.2);
    js.effort.assign(6, 0.3);
    int64_t t = 0;
    for (auto _ : state) {
      t += 5'000'000;
      js.header.stamp = ros::Time::from_ns(t);
      benchmark::DoNotOptimize(lane.push_message(ch, 0, t, t, js));
    }
    rec.stop();
    dropped = rec.stats().dropped();
  }
  state.counters["dropped"] = static_cast<double>(dropped);
  std::filesystem::remove(path);
}
BENCHMARK(BM_RecorderPushJointState);

// Producer cost without contention: encode + push one 6-joint JointState, then pop it (so the
// ring never fills and nothing is dropped).
void BM_LanePushPopJointState(benchmark::State& state) {
  auto lane = std::make_unique<RecordLane>();
  RecordSlot slot;
  ros::JointState js;
  js.name = {"j1", "j2", "j3", "j4", "j5", "j6"};
  js.position.assign(6, 0.1);
  js.velocity.assign(6, 0.2);
  js.effort.assign(6, 0.3);
  int64_t t = 0;
  for (auto _ : state) {
    t += 5'000'000;
    js.header.stamp = ros::Time::from_ns(t);
    benchmark::DoNotOptimize(lane->push_message(1, 0, t, t, js));
    benchmark::DoNotOptimize(lane->pop(slot));
  }
  state.counters["dropped"] = static_cast<double>(lane->dropped_full());
}
BENCHMARK(BM_LanePushPopJointState);

// Reading back, with the chunks decompressed and checked on the calling thread (prefetch 0) or on
// a second thread ahead of the walk (prefetch 2, the default); the rate is per wall second.
void BM_ReadSession(benchmark::State& state) {
  const int channels = 48;
  McapReadOptions options;
  options.prefetch_chunks = static_cast<std::size_t>(state.range(0));
  const auto& ticks = payloads(channels);
  const auto path = bench_path("read");
  {
    McapWriter w(path);
    add_channels(w, channels, catalogue());
    for (int k = 0; k < kTicks; ++k) {
      const uint64_t t = static_cast<uint64_t>(k) * 5'000'000;
      for (const auto& s : ticks[static_cast<std::size_t>(k % 100)]) {
        w.write(McapMessage{s.channel, static_cast<uint32_t>(k), t, t, s.bytes});
      }
    }
  }
  uint64_t messages = 0;
  uint64_t bytes = 0;
  for (auto _ : state) {
    McapReader r;
    if (!r.open(path).ok()) state.SkipWithError("open failed");
    const auto report = r.read_messages(
        [&](const McapMessageView& m) {
          ++messages;
          bytes += m.data.size();
        },
        options);
    if (!report.status.ok()) state.SkipWithError(report.status.message.c_str());
  }
  state.counters["messages_per_s"] =
      benchmark::Counter(static_cast<double>(messages), benchmark::Counter::kIsRate);
  state.counters["payload_MB_per_s"] =
      benchmark::Counter(static_cast<double>(bytes) / 1e6, benchmark::Counter::kIsRate);
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReadSession)
    ->Arg(0)
    ->Arg(2)
    ->ArgName("prefetch")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
