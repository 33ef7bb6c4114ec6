#pragma once
// ConsoleSession: the console process's session on the simulated rig — SimulatedConsoleRig (sim
// or emulated devices) + OperatorTimeline + ConsoleSide, with page pedals when a live view is
// attached, the console channel mapping (channels.hpp) and a sink for the master states.
//
//   session::ConsoleSession s(backend, scenario, seed, duration_s, config, source_dir, page);
//   s.activate();                    // hands on; from here the ConsoleSide stops them on exit
//   s.record_to(&recorder); s.publish_to(&dds_end); s.attach_page(&live_ui);
//   s.run(stop_flag);                // 200 Hz cycles until the duration or the flag
//
// `console` keeps only option parsing, the DDS end (the sink) and printing.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "devices/devices_config.hpp"
#include "leader/config.hpp"
#include "link/messages.hpp"
#include "live/live_ui.hpp"
#include "session/channels.hpp"
#include "session/console_rig.hpp"
#include "session/console_side.hpp"
#include "session/operator_timeline.hpp"
#include "session/page_control.hpp"
#include "session/session_recorder.hpp"
#include "session/sim_session.hpp"

namespace openmaster::session {

// Everything a console session can be told in YAML (every section optional).
struct ConsoleSessionConfig {
  sim::SimConsoleConfig console;   // rig, scheduler, grasp sensor model
  devices::DevicesConfig devices;  // drivers (emulated backend)
  leader::LeaderConfig right = leader::default_leader_config(leader::Side::kRight);
  leader::LeaderConfig left = leader::default_leader_config(leader::Side::kLeft);
  sim::OperatorConfig operator_model = procedure_operator();
  ArmCalibration calibration = ArmCalibration::kOracle;  // Eq. 1 S_g, τ_b and grasp calibration
  std::string piper_firmware = "S-V1.8-8";               // what the emulated PiPERs report
  template <class V>
  void visit(V& v) {
    v("console", console);
    v("devices", devices);
    v("right", right);
    v("left", left);
    v("operator", operator_model);
    v.choice("calibration", calibration,
             {{"oracle", ArmCalibration::kOracle}, {"config", ArmCalibration::kConfig}});
    v("piper_firmware", piper_firmware);
  }
};

// Where each cycle's master states go (the DDS end): called on the cycle's thread, must not block.
class MasterStateSink {
 public:
  virtual ~MasterStateSink() = default;
  virtual void publish(int hand, const link::MasterState& state) noexcept = 0;
};

struct ConsoleSessionOptions {
  devices::DeviceBackend devices = devices::DeviceBackend::kEmulated;
  Scenario scenario = Scenario::kProcedure;
  uint64_t seed = 0;  // 0: the config's seeds as they are
  double duration_s = 30.0;
  bool realtime = false;     // pace to the wall clock
  bool page_pedals = false;  // put a PagePedal around each hand's pedal (a live view will drive)
};

class ConsoleSession {
 public:
  ConsoleSession(const ConsoleSessionOptions& options, const ConsoleSessionConfig& config,
                 const std::string& source_dir);
  ConsoleSession(const ConsoleSession&) = delete;
  ConsoleSession& operator=(const ConsoleSession&) = delete;

  void activate() { side_->activate(); }
  void record_to(SessionRecorder* recorder) noexcept { recorder_ = recorder; }
  void publish_to(MasterStateSink* sink) noexcept { sink_ = sink; }
  // The page's pedal commands (engage/release/disable/estop), applied at the start of each cycle
  // (needs page_pedals).
  void attach_page(live::LiveUi* live);
  // Runs the 200 Hz cycles until the duration has passed or `stop` is set (checked every 100 ms).
  void run(const std::atomic<bool>& stop);
  void stop() noexcept { side_->stop(); }

  [[nodiscard]] ConsoleSide& side() noexcept { return *side_; }
  [[nodiscard]] SimulatedConsoleRig& rig() noexcept { return rig_; }
  [[nodiscard]] const std::array<HandFigures, 2>& figures() const noexcept { return fig_; }
  [[nodiscard]] const PageClutch* page(int h) const {
    return page_[static_cast<std::size_t>(h)] ? &*page_[static_cast<std::size_t>(h)] : nullptr;
  }
  [[nodiscard]] int64_t missed_deadlines() const noexcept { return missed_; }
  [[nodiscard]] double simulated_s() const noexcept { return simulated_s_; }
  [[nodiscard]] double wall_s() const noexcept { return wall_s_; }
  [[nodiscard]] const ConsoleSessionOptions& options() const noexcept { return options_; }

 private:
  void cycle(int64_t now_ns) noexcept;

  ConsoleSessionOptions options_;
  SimulatedConsoleRig rig_;
  OperatorTimeline timeline_;
  std::array<std::unique_ptr<PagePedal>, 2> page_pedal_;
  std::array<std::optional<PageClutch>, 2> page_;
  std::unique_ptr<ConsoleSide> side_;
  std::array<ConsoleHandRecord, 2> record_{ConsoleHandRecord(0), ConsoleHandRecord(1)};
  std::array<HandFigures, 2> fig_{};
  SessionRecorder* recorder_ = nullptr;
  MasterStateSink* sink_ = nullptr;
  live::LiveUi* live_ = nullptr;
  int64_t last_cycle_ns_ = -1;
  int64_t missed_ = 0;
  double simulated_s_ = 0.0, wall_s_ = 0.0;
};

}  // namespace openmaster::session
