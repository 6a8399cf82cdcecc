#pragma once
// Writing a Scene as binary glTF 2.0 (.glb) through assimp's "glb2" exporter, so that
// load_scene() reads it back with the same materials, objects and world-frame geometry.

#include <filesystem>

#include "scenes/scene.hpp"

namespace zenea::scenes {

/// One node per Instance, named encode_object_name() of its object, under a root node that turns
/// our z up into glTF's y up ((x, y, z) -> (x, z, -y)); one glTF primitive per (mesh, material);
/// materials named encode_material_name() so the reflectivity survives, with a grey base colour
/// equal to it for viewers. Written atomically. Throws ConfigError if `path` does not end in
/// .glb or the scene is inconsistent (an index out of range), InputError if it cannot be written.
void write_gltf(const Scene& scene, const std::filesystem::path& path);

}  // namespace zenea::scenes
