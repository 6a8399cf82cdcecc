// libFuzzer target: the PCD reader on any bytes. Only zenea::InputError may escape; a header
// whose counts the file cannot hold must be refused before memory is allocated for them
// (-rss_limit_mb and -malloc_limit_mb catch a reader that does not).

#include <cstddef>
#include <cstdint>

#include "sensor_model/errors.hpp"
#include "sensor_model/point_cloud_io.hpp"
#include "tests/fuzz/fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)zenea::sensor::read_pcd(zenea::fuzz::input_file(data, size, ".pcd"));
  } catch (const zenea::InputError&) {
  }
  return 0;
}
