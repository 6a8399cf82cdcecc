// libFuzzer target: the scenario parser (sim::parse_scenario) on any text. It must return a
// validated scenario or throw ConfigError or InputError naming the file; nothing else.

#include <cstddef>
#include <cstdint>
#include <string>

#include "sensor_model/errors.hpp"
#include "sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)zenea::sim::parse_scenario(text, "fuzz.yaml");
  } catch (const zenea::ConfigError&) {
  } catch (const zenea::InputError&) {
  }
  return 0;
}
