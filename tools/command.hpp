#pragma once
// Subcommand registration: each tools/commands/<name>.cpp defines one static
// CommandRegistration whose setup function adds its CLI11 subcommand and callback.

#include <CLI/CLI.hpp>
#include <functional>
#include <map>
#include <string>

namespace zenea::cli {

using CommandSetup = std::function<void(CLI::App& app)>;

/// By subcommand name: `zenea --help` lists them in this order, whatever the link order of the
/// files (and so the order of their static initialisers) is.
std::map<std::string, CommandSetup>& registered_commands();

struct CommandRegistration {
  CommandRegistration(const std::string& name, CommandSetup setup) {
    registered_commands().emplace(name, std::move(setup));
  }
};

}  // namespace zenea::cli
