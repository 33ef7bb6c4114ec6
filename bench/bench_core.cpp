// Core primitives on the control path: codec, swing-twist, SPSC ring.

#include <benchmark/benchmark.h>

#include <array>

#include "core/se3.hpp"
#include "core/spsc_ring.hpp"
#include "link/codec.hpp"

namespace {

using namespace openmaster;

void BM_MasterStateEncodeDecode(benchmark::State& state) {
  link::MasterState s;
  s.flags = link::master_flags::kAll;
  s.grasp = 0.4;
  std::array<uint8_t, link::kMasterStateWireSize> bytes{};
  link::MasterState out;
  for (auto _ : state) {
    link::encode(s, bytes);
    benchmark::DoNotOptimize(link::decode(bytes, out));
    ++s.seq;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MasterStateEncodeDecode);

void BM_SwingTwist(benchmark::State& state) {
  const core::Quat q = core::quat_from_axis_angle(core::Vec3(0.3, -0.5, 0.8), 0.9);
  const core::Vec3 axis = core::Vec3::UnitZ();
  for (auto _ : state) {
    benchmark::DoNotOptimize(core::swing_twist(q, axis));
  }
}
BENCHMARK(BM_SwingTwist);

void BM_SpscRingPushPop(benchmark::State& state) {
  core::SpscRing<std::array<uint8_t, 128>, 1024> ring;
  std::array<uint8_t, 128> slot{};
  for (auto _ : state) {
    ring.try_push(slot);
    ring.try_pop(slot);
  }
}
BENCHMARK(BM_SpscRingPushPop);

}  // namespace

BENCHMARK_MAIN();
