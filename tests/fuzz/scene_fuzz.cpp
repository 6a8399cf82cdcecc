// libFuzzer target: scene loading (assimp, then our checks and naming rules) on small meshes of
// any bytes; the first byte picks the format. Only ConfigError or InputError may escape.

#include <cstddef>
#include <cstdint>

#include "scenes/scene_loader.hpp"
#include "sensor_model/errors.hpp"
#include "tests/fuzz/fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* const kExtensions[] = {".obj", ".ply", ".stl", ".gltf"};
  const auto path = zenea::fuzz::input_file(data + 1, size - 1, kExtensions[data[0] % 4]);
  try {
    (void)zenea::scenes::load_scene(path);
  } catch (const zenea::ConfigError&) {
  } catch (const zenea::InputError&) {
  }
  return 0;
}
