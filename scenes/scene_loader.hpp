#pragma once
// Loading any mesh format assimp reads (glTF 2.0, OBJ+MTL, PLY, STL, COLLADA, ...) into a Scene,
// and the object naming convention that carries semantic classes through those formats.
//
// Frames: our world is z up (metres). glTF is y up by its specification and assimp turns COLLADA
// files into y up as well, so for those the loader rotates y up -> z up with
// (x, y, z) -> (x, -z, y), the same mapping Blender's glTF importer uses. OBJ, PLY and STL carry no
// up axis; they are taken as z up unless SceneLoadConfig::up_axis says otherwise.
//
// Object naming (docs/scenes.md): a node's name is "<class>[.<word>...]", the class one of
// ground, building, vegetation, vehicle, pedestrian, street_furniture, other, and the word
// "drivable" anywhere marks a drivable surface: "ground.road.drivable.north", "vegetation.tree.3".
// glTF node extras {"zenea_class": "...", "zenea_drivable": true} override the name.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "scenes/materials.hpp"
#include "scenes/scene.hpp"

namespace zenea::scenes {

enum class UpAxis : std::uint8_t {
  kAuto,  // y for glTF and COLLADA, z for the rest
  kY,
  kZ,
};

struct SceneLoadConfig {
  UpAxis up_axis = UpAxis::kAuto;
  double scale_to_m = 1.0;              // file units -> metres, applied after the up-axis rotation
  std::vector<MaterialRule> materials;  // name patterns -> table materials or values, first wins
  // Textured triangles are split until no edge is longer than this, so that the texture's
  // variation reaches the reflectivity (docs/materials.md) ...
  double texture_cell_m = 0.25;
  std::size_t texture_max_triangles = 2'000'000;  // ... adding at most this many triangles
  void validate() const;                          // throws ConfigError naming the field
};

/// One SceneObject per assimp node that holds meshes; the node's meshes become one Mesh with
/// per-triangle materials, shared by every node that references the same meshes (one Instance
/// each, T_world_mesh from the node transforms). Non-rigid node transforms (scale, mirror) are
/// baked into a copy of the mesh. Throws InputError naming the file and what is wrong (missing,
/// not a file, unsupported format, unreadable, no triangles, non-finite vertices, bad names).
Scene load_scene(const std::filesystem::path& path, const SceneLoadConfig& config = {});

UpAxis up_axis_from_string(std::string_view name);  // "auto", "y", "z"; ConfigError otherwise

struct ObjectLabel {
  SemanticClass semantic = SemanticClass::kOther;
  bool drivable = false;
  bool has_class = false;  // the name started with a class word
};

/// Reads the naming convention above (case-insensitive).
ObjectLabel parse_object_name(std::string_view name);

/// A name that parse_object_name() reads back as `object`'s class and drivable flag: the name
/// itself when it already does, otherwise the name prefixed with its class (and ".drivable").
std::string encode_object_name(const SceneObject& object);

}  // namespace zenea::scenes
