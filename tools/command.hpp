#pragma once
// Subcommand registration: each tools/commands/<name>.cpp defines one static
// CommandRegistration whose setup function adds its CLI11 subcommand and callback.

#include <CLI/CLI.hpp>
#include <functional>
#include <vector>

namespace zenea::cli {

using CommandSetup = std::function<void(CLI::App& app)>;

std::vector<CommandSetup>& registered_commands();

struct CommandRegistration {
  explicit CommandRegistration(CommandSetup setup) {
    registered_commands().push_back(std::move(setup));
  }
};

}  // namespace zenea::cli
