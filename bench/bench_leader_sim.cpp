// Real-time factor of the simulated bimanual leader rig: MuJoCo world (2 × 8 joints) at 1 kHz,
// operator model (free 3-D motion), simulated devices, and the leader's arm and wrist
// controllers at 200 Hz on the device interfaces — one core, headless.
// Target: rtf ≥ 20 (simulated seconds per wall second).
#include <benchmark/benchmark.h>

#include <array>
#include <chrono>
#include <memory>

#include "core/clock.hpp"
#include "core/units.hpp"
#include "leader/arm_controller.hpp"
#include "leader/config.hpp"
#include "leader/console_model.hpp"
#include "leader/wrist_controller.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

namespace {

using namespace openmaster;

struct Rig {
  core::SimClock clock;
  std::unique_ptr<sim::SimConsole> console;
  std::unique_ptr<sim::LockstepScheduler> scheduler;
  std::unique_ptr<sim::OperatorModel> op;
  std::array<std::unique_ptr<leader::ConsoleModel>, 2> models;
  std::array<std::unique_ptr<leader::ArmController>, 2> arms;
  std::array<std::array<std::unique_ptr<leader::WristAxisController>, 2>, 2> wrists;

  explicit Rig(bool controllers) {
    sim::SimConsoleConfig cfg;
    console = std::make_unique<sim::SimConsole>(cfg, clock, OPENMASTER_SOURCE_DIR);
    scheduler = std::make_unique<sim::LockstepScheduler>(clock, cfg.scheduler);
    sim::OperatorConfig oc;
    oc.script = sim::OperatorScript::kFree;
    oc.duration_s = 1e6;
    op = std::make_unique<sim::OperatorModel>(console->world(), oc);
    op->attach(*scheduler);
    console->attach(*scheduler);
    console->activate_all();
    if (!controllers) return;
    for (std::size_t a = 0; a < 2; ++a) {
      models[a] = std::make_unique<leader::ConsoleModel>(console->world().nominal_chain());
      arms[a] = std::make_unique<leader::ArmController>(leader::ArmControlConfig{}, *models[a]);
      for (int k = 0; k < 2; ++k) {
        wrists[a][static_cast<std::size_t>(k)] =
            std::make_unique<leader::WristAxisController>(leader::WristConfig{}, k);
      }
    }
    scheduler->add_node("leader_control", 5'000'000, [this](int64_t now) {
      const sim::ConsoleDevices dev = console->devices();
      for (std::size_t a = 0; a < 2; ++a) {
        std::array<devices::WristFeedback, 2> wfb{};
        std::array<double, 2> q_w{};
        for (std::size_t k = 0; k < 2; ++k) {
          (void)dev.wrist[a][k]->read(wfb[k]);
          q_w[k] = wrists[a][k]->joint_angle(wfb[k].angle_rad);
        }
        for (std::size_t k = 0; k < 2; ++k) {
          (void)dev.wrist[a][k]->write_current(wrists[a][k]->update(wfb[k], q_w, now));
        }
        devices::ArmFeedback fb;
        devices::MitCommand cmd;
        (void)dev.arm[a]->read(fb);
        arms[a]->update(fb, q_w, now, cmd);
        (void)dev.arm[a]->write(cmd);
      }
    });
  }
};

void run(benchmark::State& state, bool controllers) {
  Rig rig(controllers);
  const int64_t chunk_ns = core::s_to_ns(1.0);  // 1 simulated second per iteration
  double sim_s = 0.0, wall_s = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    rig.scheduler->run_for(chunk_ns);
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sim_s += 1.0;
  }
  state.counters["rtf"] = sim_s / wall_s;
  state.counters["us_per_physics_step"] = 1e6 * wall_s / (sim_s * 1000.0);
}

void BM_LeaderRigBimanual(benchmark::State& state) { run(state, true); }
void BM_LeaderRigPhysicsAndOperatorOnly(benchmark::State& state) { run(state, false); }

BENCHMARK(BM_LeaderRigBimanual)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_LeaderRigPhysicsAndOperatorOnly)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
