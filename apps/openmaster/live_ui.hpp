#pragma once
// The `--ui [ADDR:PORT]` options of the session commands (sim, console, follower, replay) and the
// opening of their live::LiveUi:
//
//   live::LiveUiOptions ui;                 // filled by add_live_ui_options(sub, ui)
//   std::unique_ptr<live::LiveUi> live;
//   if (!app::open_live_ui(ui, source_dir, "openmaster console", live)) return 2;

#include <filesystem>
#include <memory>
#include <string>

#include "live/live_ui.hpp"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace openmaster::app {

// Adds --ui [ADDR:PORT], --allow-remote, --web, --ui-client-queue, --ui-readonly,
// --ui-token-file, --ui-cert, --ui-key, --ui-origin and --ui-host to a subcommand; returns
// the --ui option. Call finish_live_ui_options() in the callback (sets `enabled`, the default
// address).
CLI::Option* add_live_ui_options(CLI::App& sub, live::LiveUiOptions& options);
void finish_live_ui_options(const CLI::Option* ui, live::LiveUiOptions& options);

// Where `console --ui` / `follower --ui` record when no --out is given: runs/<UTC>-<command>.
std::filesystem::path default_ui_out_dir(const std::string& command);

// The live view of a command: nullptr in `out` when --ui was not given. A bad address (not
// loopback without --allow-remote), --allow-remote without TLS, a bad --web directory or
// --ui-token-file is printed as "NAME: why" on stderr and
// returns false (the command exits 2, before it opens any device or DDS participant).
bool open_live_ui(const live::LiveUiOptions& options, const std::string& source_dir,
                  const std::string& name, std::unique_ptr<live::LiveUi>& out);

}  // namespace openmaster::app
