#pragma once
// Subcommand registry of the `openmaster` CLI. Each cmd_*.cpp defines one
//   static const openmaster::cli::Registration reg{"name", "one-line help", &setup};
// where setup(CLI::App& sub) declares options and sets sub.callback(...). main.cpp adds every
// registered command, sorted by name, and maps exceptions to exit codes.

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace openmaster::cli {

struct Command {
  std::string name;
  std::string help;
  std::function<void(CLI::App&)> setup;
};

std::vector<Command>& registry();

struct Registration {
  Registration(std::string name, std::string help, std::function<void(CLI::App&)> setup) {
    registry().push_back(Command{std::move(name), std::move(help), std::move(setup)});
  }
};

// Thrown by a subcommand to end with a given exit code after printing its own message.
struct ExitCode {
  int code;
};

}  // namespace openmaster::cli
