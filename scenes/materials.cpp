#include "scenes/materials.hpp"

#include <array>
#include <charconv>
#include <cmath>

#include "sensor_model/errors.hpp"

namespace zenea::scenes {

namespace {

// Sources, quoted per entry (all values approximate, read near 0.9 um; docs/materials.md).
constexpr std::string_view kAster =
    "approximate, from the ASTER spectral library 2.0 (Baldridge et al. 2009)";
constexpr std::string_view kEcostress =
    "approximate, from the ECOSTRESS spectral library 1.0 (Meerdink et al. 2019)";
constexpr std::string_view kUsgs =
    "approximate, from the USGS spectral library splib07 (Kokaly et al. 2017)";
constexpr std::string_view kLidar =
    "approximate, from LIDAR intensity studies (Kashani et al. 2015 review)";
constexpr std::string_view kSkin =
    "approximate, from the NIST skin reflectance data (Cooksey et al. 2017)";
constexpr std::string_view kRetro =
    "approximate diffuse part of white retroreflective sheeting (ASTM D4956); retro flag";

const std::vector<MaterialTableEntry>& table() {
  static const std::vector<MaterialTableEntry> entries = {
      {"asphalt", 0.12, false, {"tarmac", "bitumen"}, kAster},
      {"asphalt_patch", 0.07, false, {"asphalt_new", "fresh_asphalt"}, kAster},
      {"concrete", 0.35, false, {"cement"}, kAster},
      {"concrete_light", 0.45, false, {}, kAster},
      {"stone_paving", 0.40, false, {"stone", "paving", "cantera", "granite", "cobble"}, kAster},
      {"tile", 0.50, false, {"ceramic"}, kAster},
      {"brick", 0.45, false, {"red_brick"}, kAster},
      {"plaster", 0.60, false, {"stucco", "render", "facade"}, kAster},
      {"roof_tile", 0.45, false, {"terracotta"}, kAster},
      {"grass", 0.50, false, {"lawn", "turf"}, kUsgs},
      {"foliage", 0.45, false, {"leaves", "leaf", "canopy"}, kEcostress},
      {"bark", 0.30, false, {"trunk"}, kEcostress},
      {"wood", 0.45, false, {"timber", "plank"}, kUsgs},
      {"soil", 0.30, false, {"dirt", "earth"}, kUsgs},
      {"gravel", 0.30, false, {}, kUsgs},
      {"water", 0.02, false, {}, kUsgs},
      {"white_paint", 0.70, false, {"paint_white", "road_marking", "marking"}, kLidar},
      {"yellow_paint", 0.60, false, {"paint_yellow"}, kLidar},
      {"dark_paint", 0.06, false, {"black_paint", "paint_black", "car_paint_black"}, kAster},
      {"car_paint", 0.30, false, {"carpaint"}, kLidar},
      {"car_paint_white", 0.65, false, {}, kLidar},
      {"glass", 0.05, false, {"window", "windshield"}, kAster},
      {"metal", 0.45, false, {"steel", "aluminium", "aluminum", "iron"}, kAster},
      {"cast_iron", 0.12, false, {"manhole"}, kAster},
      {"rubber", 0.03, false, {"tyre", "tire"}, kAster},
      {"skin", 0.50, false, {}, kSkin},
      {"cloth", 0.50, false, {"fabric", "textile", "cotton"}, kUsgs},
      {"retroreflective_sign", 0.60, true, {"road_sign", "sign"}, kRetro},
      {"licence_plate", 0.60, true, {"license_plate", "number_plate"}, kRetro},
  };
  return entries;
}

std::string normalise(std::string_view name) {
  std::string out;
  out.reserve(name.size());
  for (char c : name) {
    const bool alnum = (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9');
    const bool upper = c >= 'A' && c <= 'Z';
    out.push_back(alnum ? c : upper ? static_cast<char>(c - 'A' + 'a') : '_');
  }
  return out;
}

// `key` matches `name` exactly or as a prefix ending at a '_' boundary ("asphalt_01").
bool matches(std::string_view name, std::string_view key) {
  return name.starts_with(key) && (name.size() == key.size() || name[key.size()] == '_');
}

std::optional<Material> from_table(std::string_view name) {
  const std::string normalised = normalise(name);
  const MaterialTableEntry* best = nullptr;
  std::size_t best_length = 0;
  for (const auto& entry : table()) {
    auto consider = [&](std::string_view key) {
      if (key.size() > best_length && matches(normalised, key)) {
        best = &entry;
        best_length = key.size();
      }
    };
    consider(entry.name);
    for (auto alias : entry.aliases) consider(alias);
  }
  if (best == nullptr) return std::nullopt;
  return Material{std::string(name), best->reflectivity_905nm, best->retroreflective};
}

}  // namespace

std::span<const MaterialTableEntry> material_table() { return table(); }

Material default_material(std::string_view name) {
  Material material;
  material.name = std::string(name);
  return material;
}

std::optional<Material> material_from_name(std::string_view name) {
  const auto at = name.rfind('@');
  if (at == std::string_view::npos) return from_table(name);
  std::string_view value = name.substr(at + 1);
  bool retro = false;
  if (value.ends_with("+retro")) {
    retro = true;
    value.remove_suffix(6);
  }
  double reflectivity = 0;
  const auto [end, error] =
      std::from_chars(value.data(), value.data() + value.size(), reflectivity);
  if (error != std::errc() || end != value.data() + value.size() || !std::isfinite(reflectivity) ||
      reflectivity < 0 || reflectivity > 1) {
    throw ConfigError("material '" + std::string(name) +
                      "': the suffix after '@' must be a reflectivity in [0, 1], optionally "
                      "followed by '+retro' (e.g. 'sign@0.6+retro')");
  }
  return Material{std::string(name), reflectivity, retro};
}

Material table_material(std::string_view name) {
  for (const auto& entry : table()) {
    if (entry.name == name) {
      return Material{std::string(name), entry.reflectivity_905nm, entry.retroreflective};
    }
  }
  throw ConfigError("material '" + std::string(name) + "' is not in the 905 nm name table");
}

std::string encode_material_name(const Material& material) {
  const auto resolved = material_from_name(material.name);
  if (resolved && resolved->reflectivity_905nm == material.reflectivity_905nm &&
      resolved->retroreflective == material.retroreflective) {
    return material.name;
  }
  std::string base = material.name.substr(0, material.name.rfind('@'));
  std::array<char, 32> digits{};
  const auto result =
      std::to_chars(digits.data(), digits.data() + digits.size(), material.reflectivity_905nm);
  base += '@';
  base.append(digits.data(), result.ptr);
  if (material.retroreflective) base += "+retro";
  return base;
}

}  // namespace zenea::scenes
