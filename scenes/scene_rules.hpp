#pragma once
// Rules a scenario applies to a loaded scene by name, so that meshes from anywhere work without
// editing (docs/scenes.md): glob patterns on object and material names that give semantic
// classes (`scene.classes:`), drivable ground (`scene.drivable:`, scenes/drivable_ground.hpp)
// and 905 nm materials (`scene.materials:`, scenes/materials.hpp).

#include <string>
#include <string_view>
#include <vector>

#include "scenes/materials.hpp"
#include "scenes/scene.hpp"

namespace zenea::scenes {

/// Whether `pattern` (`*` any run, `?` one character) matches all of `text`, ignoring case.
bool glob_match(std::string_view pattern, std::string_view text);

/// Objects whose name, or triangles whose material's name, matches `pattern` get `semantic`.
struct ClassRule {
  std::string pattern;
  SemanticClass semantic = SemanticClass::kOther;
};

/// Applies `rules` in order (a later rule wins). An object matched by name takes the class
/// whole; the triangles of a matched material inside an object of another class move into an
/// object of their own, named "<object>/<material>" (same instance placement, a new mesh), so
/// that a single-group OBJ splits into ground, buildings and trees by its materials. Returns how
/// many objects and triangles each rule matched, for `scene info`.
struct ClassRuleMatches {
  std::size_t objects = 0;
  std::size_t triangles = 0;
};
std::vector<ClassRuleMatches> apply_class_rules(Scene& scene, const std::vector<ClassRule>& rules);

/// Re-resolves the materials whose names match a rule (scenes/materials.hpp; the loader applies
/// the rules itself, before textures scale them: this is for generated scenes).
void apply_material_rules(Scene& scene, const std::vector<MaterialRule>& rules);

}  // namespace zenea::scenes
