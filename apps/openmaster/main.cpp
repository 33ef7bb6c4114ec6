// `openmaster`: the command-line entry point. Thin: every subcommand lives in its own cmd_*.cpp.

#include <fmt/core.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <exception>

#include "openmaster/command.hpp"

namespace openmaster::cli {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}
}  // namespace openmaster::cli

int main(int argc, char** argv) {
  using openmaster::cli::registry;
  CLI::App app{
      "OpenMaster: software of a surgical master console built from two PiPER arms with a 2-DoF "
      "direct-drive wrist, grasp and clutch, driving an RCM-constrained follower or a simulator.",
      "openmaster"};
  app.set_version_flag("--version", std::string("openmaster ") + OPENMASTER_VERSION);
  app.require_subcommand(0, 1);

  auto& commands = registry();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  for (auto& command : commands) {
    CLI::App* sub = app.add_subcommand(command.name, command.help);
    command.setup(*sub);
  }

  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty()) {
      fmt::print("{}", app.help());
    }
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const openmaster::cli::ExitCode& e) {
    return e.code;
  } catch (const std::exception& e) {
    fmt::print(stderr, "openmaster: error: {}\n", e.what());
    return 1;
  }
  return 0;
}
