// libFuzzer target: the ROS YAML calibration parser must accept or throw InputError, nothing
// else (any other exception escapes and is reported by libFuzzer as a crash).

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    zenea::sensor::parse_ros_yaml(std::string_view(reinterpret_cast<const char*>(data), size),
                                  "fuzz.yaml");
  } catch (const zenea::InputError&) {
  }
  return 0;
}
