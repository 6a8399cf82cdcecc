// libFuzzer target: both KITTI .bin readers (sensor::read_kitti_bin, mapping::read_kitti_scan)
// on any bytes. Only zenea::InputError may escape.

#include <cstddef>
#include <cstdint>

#include "mapping/kitti_scan.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/point_cloud_io.hpp"
#include "tests/fuzz/fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = zenea::fuzz::input_file(data, size, ".bin");
  try {
    (void)zenea::sensor::read_kitti_bin(path);
  } catch (const zenea::InputError&) {
  }
  try {
    (void)zenea::mapping::read_kitti_scan(path);
  } catch (const zenea::InputError&) {
  }
  return 0;
}
