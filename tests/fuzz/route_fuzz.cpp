// libFuzzer target: the route file parser (scenes::parse_route) on any text; only ConfigError
// or InputError may escape.

#include <cstddef>
#include <cstdint>
#include <string>

#include "scenes/route.hpp"
#include "sensor_model/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)zenea::scenes::parse_route(text, "fuzz.route.yaml");
  } catch (const zenea::ConfigError&) {
  } catch (const zenea::InputError&) {
  }
  return 0;
}
