#pragma once
// `openmaster console --devices hardware`: the console on its real devices with a person at the
// handles (session::HardwareConsole: preflight, ramped start, damped safe stop), the 200 Hz cycle
// on the wall clock until SIGINT/SIGTERM or --duration. Around it, as for the simulated console:
// the DDS end (--transport dds), the recording (--out), the live view (--ui), and here also page
// commands from a file (--commands) and the status view — a table redrawn a few times a second
// on a terminal, one line per event otherwise.
//
// Stops: SIGINT/SIGTERM → damped hold (stop_hold_s), then every device disabled; a second signal
// cuts the hold short. A page or --commands e-stop (or `e` on the terminal) sends the PiPERs'
// e-stop frame and turns the wrist motors off. Whatever ends the run — end, signal, exception, a
// device fault, a runaway during the ramp — the console stops once and says why:
//   "console: stopped: <end|signal|exception|fault|runaway|e-stop> (<detail>)".
// Exit: 0 end, signal or e-stop; 1 fault, runaway, exception or a loss (recording, DDS); 2 bad
// configuration; 3 refused to start (preflight) or no follower matched.

#include <string>
#include <vector>

#include "core/envelope.hpp"
#include "link/dds_transport.hpp"
#include "live/live_ui.hpp"
#include "session/hardware_console.hpp"

namespace openmaster::app {

struct HardwareRunOptions {
  session::HardwareConsoleConfig config;  // devices, right/left leader configs, start/stop
  link::DdsConfig dds;
  double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
  std::string out;          // record to DIR/session.mcap ("" none)
  bool use_dds = false;     // --transport dds
  double dds_wait_s = 0.0;  // wait for a follower before the start
  int rt_priority = 0;      // SCHED_FIFO of the cycle and the DDS threads (0: off)
  live::LiveUiOptions ui;   // --ui
  std::string commands;     // --commands FILE
  // Fault injection (--inject-exception-after): the cycle throws this long after hands on, to
  // rehearse the exception exit path on the bench (0: off), s.
  double inject_exception_after_s = 0.0;
  std::vector<core::UnsafeOverride> unsafe_overrides;  // let through by the files' lists
};

int run_hardware_console(const HardwareRunOptions& options);

}  // namespace openmaster::app
