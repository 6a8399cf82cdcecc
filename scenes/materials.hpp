#pragma once
// The 905 nm material table and the material naming convention (docs/materials.md).
//
// A material name resolves to a reflectivity in this order:
//   0. a scenario's rule (`scene.materials: {"Road*": asphalt, "Panel": 0.42}`), first match;
//   1. an explicit suffix: "<base>@<reflectivity>[+retro]", e.g. "sign_panel@0.65+retro";
//   2. the name table: the name's words (split at non-alphanumerics, CamelCase and digits:
//      "WoodPlanksWorn33_3K" -> wood planks worn 33 3 k) holding a table name's or alias's words
//      in a row, singular or plural; the key with the most words wins, then the earliest: so
//      "GrassMaterial" is grass, "Road" asphalt, "RoadMarkingWhite" white paint;
//   3. otherwise the default (the scene loader warns).

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "scenes/scene.hpp"

namespace zenea::scenes {

struct MaterialTableEntry {
  std::string_view name;
  double reflectivity_905nm;
  bool retroreflective;
  std::vector<std::string_view> aliases;
  std::string_view source;  // where the value comes from (approximate, see docs/materials.md)
};

/// The name table, in a fixed order.
std::span<const MaterialTableEntry> material_table();

/// The material used when a name resolves to nothing (reflectivity 0.3, not retroreflective).
Material default_material(std::string_view name);

/// Resolves `name` by the rules above; nullopt if neither a suffix nor the table applies.
/// Throws ConfigError for a malformed "@" suffix (not a number in [0, 1]).
std::optional<Material> material_from_name(std::string_view name);

/// A scenario's material rule: names matching the glob `pattern` get `value`, a table name or
/// alias ("asphalt", "white_paint") or a reflectivity ("0.42", "0.6+retro").
struct MaterialRule {
  std::string pattern;
  std::string value;
  void validate(const std::string& field) const;  // ConfigError "<field>.<pattern>: ..."
};

struct ResolvedMaterial {
  Material material;
  std::string reason;  // what it resolved by, for `zenea scene info`
  bool fell_back = false;
};

/// Resolves `name` by the rules above (0 to 3). Throws ConfigError for a malformed suffix.
ResolvedMaterial resolve_material(std::string_view name,
                                  const std::vector<MaterialRule>& rules = {});

/// The table entry for `name` (exact table name, no aliases); throws ConfigError if unknown.
/// For the generators, which use table names only.
Material table_material(std::string_view name);

/// A name that material_from_name() resolves back to exactly `material`: the name itself when
/// it already does, otherwise the name with an "@<reflectivity>[+retro]" suffix.
std::string encode_material_name(const Material& material);

}  // namespace zenea::scenes
