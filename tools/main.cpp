// zenea: simulate HDL-64E captures, map them, evaluate the maps. `zenea --help` lists commands.

#include <iostream>

#include "sensor_model/errors.hpp"
#include "tools/command.hpp"

namespace zenea::cli {
std::map<std::string, CommandSetup>& registered_commands() {
  static std::map<std::string, CommandSetup> commands;
  return commands;
}
}  // namespace zenea::cli

int main(int argc, char** argv) {
  CLI::App app{"zenea: Velodyne HDL-64E simulation and map building"};
  app.require_subcommand(1);
  for (const auto& [name, setup] : zenea::cli::registered_commands()) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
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
