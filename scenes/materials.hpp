#pragma once
// The 905 nm material table and the material naming convention (docs/materials.md).
//
// A material name resolves to a reflectivity in this order:
//   1. an explicit suffix: "<base>@<reflectivity>[+retro]", e.g. "sign_panel@0.65+retro";
//   2. the name table: the lower-cased name with non-alphanumerics as '_', matched exactly or by
//      its longest table name (or alias) prefix, so "Asphalt_01" and "asphalt.002" are asphalt;
//   3. otherwise the caller falls back to the default (scene loader: with a warning).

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

/// The table entry for `name` (exact table name, no aliases); throws ConfigError if unknown.
/// For the generators, which use table names only.
Material table_material(std::string_view name);

/// A name that material_from_name() resolves back to exactly `material`: the name itself when
/// it already does, otherwise the name with an "@<reflectivity>[+retro]" suffix.
std::string encode_material_name(const Material& material);

}  // namespace zenea::scenes
