// zenea: simulate HDL-64E captures, map them, evaluate the maps. `zenea --help` lists commands.

#include <iostream>
#include <string_view>

#include "sensor_model/errors.hpp"
#include "tools/command.hpp"
#include "tools/interruption.hpp"

namespace zenea::cli {
std::map<std::string, CommandSetup>& registered_commands() {
  static std::map<std::string, CommandSetup> commands;
  return commands;
}

namespace {

/// CLI11 reports a word that is no subcommand as "A subcommand is required": name it instead.
bool is_unknown_command(std::string_view word) {
  return !word.empty() && word.front() != '-' && !registered_commands().contains(std::string(word));
}

std::string command_names() {
  std::string names;
  for (const auto& [name, setup] : registered_commands())
    names += (names.empty() ? "" : ", ") + name;
  return names;
}

}  // namespace
}  // namespace zenea::cli

int main(int argc, char** argv) {
  CLI::App app{"zenea: Velodyne HDL-64E simulation and map building"};
  app.set_version_flag("--version", "zenea " ZENEA_VERSION);
  app.require_subcommand(1);
  for (const auto& [name, setup] : zenea::cli::registered_commands()) setup(app);
  if (argc > 1 && zenea::cli::is_unknown_command(argv[1])) {
    std::cerr << "zenea: unknown command '" << argv[1]
              << "' (commands: " << zenea::cli::command_names() << "; zenea --help)\n";
    return static_cast<int>(CLI::ExitCodes::ExtrasError);
  }
  zenea::cli::install_interruption_handlers();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const zenea::cli::Interrupted& e) {
    // 128 + SIGINT, as shells report a command ended by Ctrl-C (for SIGTERM too: stopped, and
    // cleaned up, on request).
    std::cerr << "zenea: " << e.what() << ": stopped; no output written, temporaries removed\n";
    return 130;
  } catch (const zenea::InputError& e) {
    std::cerr << "zenea: error: " << e.what() << "\n";
    return 1;
  } catch (const zenea::ConfigError& e) {
    std::cerr << "zenea: configuration error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "zenea: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
