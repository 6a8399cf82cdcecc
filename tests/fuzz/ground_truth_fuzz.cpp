// libFuzzer target: the ground-truth reader (full and compact formats) on any bytes: open, then
// read the first and last packets. Only InputError may escape.

#include <cstddef>
#include <cstdint>

#include "sensor_model/errors.hpp"
#include "sim/ground_truth.hpp"
#include "tests/fuzz/fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const zenea::sim::GroundTruthReader reader(zenea::fuzz::input_file(data, size, ".bin"));
    if (reader.packet_count() > 0) {
      (void)reader.packet(0);
      (void)reader.packet(reader.packet_count() - 1);
    }
  } catch (const zenea::InputError&) {
  }
  return 0;
}
