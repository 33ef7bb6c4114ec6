// One 1 kHz RCM controller step (target shaping, port decomposition, DLS IK with null space,
// velocity envelope) and one endpoint-adapter sample. Target: RCM step < 50 µs.

#include <benchmark/benchmark.h>

#include <cmath>

#include "follower/endpoint_adapter.hpp"
#include "follower/rcm_controller.hpp"

namespace {

using namespace openmaster;

void BM_RcmStep(benchmark::State& state) {
  const follower::FollowerConfig cfg;
  follower::RcmController rcm(cfg.rcm, cfg.right, cfg.instrument);
  follower::FollowerFeedback fb;
  fb.q_rad = rcm.output().q_cmd_rad;
  link::ToolTarget target;
  target.hold = false;
  const core::Vec3 p0 = rcm.output().tip_measured_F_m;
  int k = 0;
  for (auto _ : state) {
    if (k % 5 == 0) {
      const double t = k * 1e-3, w = 2.0 * 3.141592653589793 * 0.2;
      target.tip_F_m = {p0.x() + 0.015 * std::sin(w * t), p0.y() + 0.015 * (1 - std::cos(w * t)),
                        p0.z()};
      target.roll_rad = 0.3 * std::sin(w * t);
      rcm.set_target(target);
    }
    fb.q_rad = rcm.step(fb).q_cmd_rad;
    benchmark::DoNotOptimize(fb.q_rad.data());
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RcmStep);

void BM_AdapterSample(benchmark::State& state) {
  const follower::FollowerConfig cfg;
  follower::EndpointAdapter adapter(link::Side::kRight, cfg.adapter, cfg.right);
  adapter.set_measured(core::Vec3(0.5545, 0.0, 0.2245), 0.0);
  adapter.enable(0);
  link::MasterState s;
  s.flags = link::master_flags::kAll;
  s.clutch = 0;
  int64_t now = 0;
  uint32_t seq = 0;
  for (int i = 0; i < 2; ++i) {
    now += 5'000'000;
    s.seq = ++seq;
    benchmark::DoNotOptimize(adapter.on_master_state(s, now));
    s.clutch = 1;
  }
  for (auto _ : state) {
    now += 5'000'000;
    s.seq = ++seq;
    s.position_W_m[0] = 1e-4 * std::sin(1e-3 * static_cast<double>(seq));
    benchmark::DoNotOptimize(adapter.on_master_state(s, now));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AdapterSample);

}  // namespace

BENCHMARK_MAIN();
