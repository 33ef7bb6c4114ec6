// Cost of the simulated dual-FR3 follower (MuJoCo 2.2.2, 1 ms step, physical trocars, contacts).
// Reports the real-time factor (simulated seconds per CPU second, and per wall-clock second) of
// the whole scene with both arms following a moving joint command.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

#include "sim/follower_world.hpp"

namespace {

// The physics options compared (follower.md §5.4): 0 = the scene's defaults (Euler, tolerance
// 1e-6); 1 = the implicit integrator with tolerance 1e-10 (the defaults until the performance
// work of docs/performance.md), then Euler at 1e-10, 1e-8 and 1e-6.
openmaster::sim::PhysicsConfig physics_variant(int64_t v) {
  openmaster::sim::PhysicsConfig p;
  if (v == 1) {
    p.integrator = "implicit";
    p.tolerance = 1e-10;
  } else if (v == 2) {
    p.integrator = "euler";
    p.tolerance = 1e-10;
  } else if (v == 3) {
    p.integrator = "euler";
    p.tolerance = 1e-8;
  } else if (v == 4) {
    p.integrator = "euler";
    p.tolerance = 1e-6;
  } else if (v == 5) {
    p.solver = "CG";
  } else if (v == 6) {
    p.solver = "PGS";
  }
  return p;
}

void BM_FollowerWorldStep(benchmark::State& state) {
  openmaster::sim::FollowerWorldConfig cfg;
  cfg.trocar.enabled = state.range(0) != 0;
  cfg.physics = physics_variant(state.range(1));
  openmaster::sim::FollowerWorld world(cfg);
  int64_t k = 0;
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) {
    for (int a = 0; a < openmaster::sim::FollowerWorld::kArms; ++a) {
      openmaster::sim::Fr3Vector q = world.start_q(a);
      q[6] +=
          0.2 * std::sin(1e-3 * static_cast<double>(k));  // roll about the shaft: RCM-consistent
      benchmark::DoNotOptimize(world.robot(a).write(q, openmaster::sim::Fr3Vector::Zero()));
    }
    benchmark::DoNotOptimize(world.step(0.001));
    ++k;
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // Simulated seconds per CPU second (the real-time factor on an otherwise idle core) and per
  // wall-clock second (what this run saw, including any load on the machine).
  state.counters["real_time_factor"] =
      benchmark::Counter(static_cast<double>(k) * 1e-3, benchmark::Counter::kIsRate);
  state.counters["real_time_factor_wall"] =
      wall > 0.0 ? (static_cast<double>(k) * 1e-3) / wall : 0.0;
  state.counters["sim_steps"] = static_cast<double>(k);
}
BENCHMARK(BM_FollowerWorldStep)
    ->ArgsProduct({{1}, {0, 1, 2, 3, 4, 5, 6}})
    ->Args({0, 0})
    ->ArgNames({"trocar", "physics"})
    ->Unit(benchmark::kMicrosecond);

// The practice scene (articulated instruments with jaws, pieces on a board, the soft sac) under
// the same motion, the jaws opening and closing at 0.5 Hz; tissue 0 leaves the sac out, so the
// two rows and the bench scene's row above (trocar:1/physics:0) say what each part costs.
void BM_PracticeSceneStep(benchmark::State& state) {
  openmaster::sim::FollowerWorldConfig cfg;
  cfg.practice.enabled = true;
  cfg.practice.tissue.enabled = state.range(0) != 0;
  openmaster::sim::FollowerWorld world(cfg);
  int64_t k = 0;
  for (auto _ : state) {
    for (int a = 0; a < openmaster::sim::FollowerWorld::kArms; ++a) {
      openmaster::sim::Fr3Vector q = world.start_q(a);
      q[6] += 0.2 * std::sin(1e-3 * static_cast<double>(k));
      benchmark::DoNotOptimize(world.robot(a).write(q, openmaster::sim::Fr3Vector::Zero()));
      if (k % 1000 == 0) {
        openmaster::sim::InstrumentCommand c;
        c.jaw_rad = (k / 1000) % 2 == 0 ? 0.5 : 0.0;
        world.set_instrument_command(a, c);
      }
    }
    benchmark::DoNotOptimize(world.step(0.001));
    ++k;
  }
  state.counters["real_time_factor"] =
      benchmark::Counter(static_cast<double>(k) * 1e-3, benchmark::Counter::kIsRate);
  state.counters["tissue_elements"] = world.tissue().elements;
}
BENCHMARK(BM_PracticeSceneStep)
    ->Arg(1)
    ->Arg(0)
    ->ArgNames({"tissue"})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
