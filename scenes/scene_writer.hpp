#pragma once
// Writing a Scene as a mesh file other tools open (binary or text glTF 2.0, Wavefront OBJ,
// COLLADA) through assimp's exporters, so that load_scene() reads it back with the same
// materials, objects and world-frame geometry.

#include <filesystem>

#include "scenes/scene.hpp"

namespace zenea::scenes {

/// The format follows the extension: .glb (binary glTF), .gltf (with its .bin beside it), .obj
/// (with its .mtl) or .dae. One node per Instance, named encode_object_name() of its object;
/// materials named encode_material_name() so the reflectivity survives, with a grey base colour
/// equal to it for viewers. glTF and COLLADA files are written y up, as their readers expect (the
/// loader turns them back), OBJ z up (the loader reads OBJ as z up). Every file appears complete
/// or not at all. Throws ConfigError for another extension or an inconsistent scene (an index
/// out of range), InputError if the files cannot be written.
void write_scene(const Scene& scene, const std::filesystem::path& path);

}  // namespace zenea::scenes
