#include "scenes/materials.hpp"

#include <array>
#include <charconv>
#include <cmath>

#include "scenes/scene_rules.hpp"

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
      {"asphalt", 0.12, false, {"tarmac", "bitumen", "road"}, kAster},
      {"asphalt_patch", 0.07, false, {"asphalt_new", "fresh_asphalt"}, kAster},
      {"concrete", 0.35, false, {"cement", "sidewalk", "curb", "kerb"}, kAster},
      {"concrete_light", 0.45, false, {}, kAster},
      {"stone_paving",
       0.40,
       false,
       {"stone", "paving", "cantera", "granite", "cobble", "rock"},
       kAster},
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

bool is_lower(char c) { return c >= 'a' && c <= 'z'; }
bool is_upper(char c) { return c >= 'A' && c <= 'Z'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

/// The words of a material name, lower-cased: split at non-alphanumerics, at CamelCase
/// boundaries ("GrassMaterial", "HDRSky" -> hdr, sky) and between letters and digits
/// ("Planks33_3K" -> planks, 33, 3, k).
std::vector<std::string> words(std::string_view name) {
  std::vector<std::string> out;
  std::string word;
  const auto flush = [&] {
    if (!word.empty()) out.push_back(std::move(word));
    word.clear();
  };
  for (std::size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (!is_lower(c) && !is_upper(c) && !is_digit(c)) {
      flush();
      continue;
    }
    if (!word.empty()) {
      const char prev = name[i - 1];
      const bool next_lower = i + 1 < name.size() && is_lower(name[i + 1]);
      if ((is_lower(prev) && is_upper(c)) || (is_digit(prev) != is_digit(c)) ||
          (is_upper(prev) && is_upper(c) && next_lower))
        flush();
    }
    word.push_back(is_upper(c) ? static_cast<char>(c - 'A' + 'a') : c);
  }
  flush();
  return out;
}

// A name's word matches a key's word as it is or in the plural ("planks", "bricks", "leaves").
bool same_word(std::string_view name_word, std::string_view key_word) {
  if (name_word == key_word) return true;
  for (std::string_view plural : {"s", "es"})
    if (name_word.size() == key_word.size() + plural.size() && name_word.starts_with(key_word) &&
        name_word.ends_with(plural))
      return true;
  return false;
}

struct TableMatch {
  const MaterialTableEntry* entry = nullptr;
  std::string_view key;  // the table name or alias that matched
  std::size_t at = 0;    // its first word's position in the name
};

// The table key whose words appear, consecutively, in the name's words: the one with the most
// words, then the earliest, then the first in the table.
std::optional<TableMatch> match_table(std::string_view name) {
  const auto name_words = words(name);
  std::optional<TableMatch> best;
  std::size_t best_words = 0;
  for (const auto& entry : table()) {
    auto consider = [&](std::string_view key) {
      const auto key_words = words(key);
      for (std::size_t at = 0; at + key_words.size() <= name_words.size(); ++at) {
        bool all = true;
        for (std::size_t k = 0; k < key_words.size() && all; ++k)
          all = same_word(name_words[at + k], key_words[k]);
        if (!all) continue;
        if (key_words.size() > best_words || (key_words.size() == best_words && at < best->at)) {
          best = TableMatch{&entry, key, at};
          best_words = key_words.size();
        }
        return;
      }
    };
    consider(entry.name);
    for (auto alias : entry.aliases) consider(alias);
  }
  return best;
}

std::optional<Material> from_table(std::string_view name) {
  const auto match = match_table(name);
  if (!match) return std::nullopt;
  return Material{std::string(name), match->entry->reflectivity_905nm,
                  match->entry->retroreflective};
}

/// "0.42" or "0.42+retro" as an explicit reflectivity; nullopt if it is not a number.
std::optional<Material> explicit_value(std::string_view value, std::string_view name) {
  bool retro = false;
  if (value.ends_with("+retro")) {
    retro = true;
    value.remove_suffix(6);
  }
  double reflectivity = 0;
  const auto [end, error] =
      std::from_chars(value.data(), value.data() + value.size(), reflectivity);
  if (error != std::errc() || end != value.data() + value.size()) return std::nullopt;
  if (!std::isfinite(reflectivity) || reflectivity < 0 || reflectivity > 1) return std::nullopt;
  return Material{std::string(name), reflectivity, retro};
}

const MaterialTableEntry* exact_entry(std::string_view key) {
  for (const auto& entry : table()) {
    if (entry.name == key) return &entry;
    for (auto alias : entry.aliases)
      if (alias == key) return &entry;
  }
  return nullptr;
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
  auto material = explicit_value(name.substr(at + 1), name);
  if (!material)
    throw ConfigError("material '" + std::string(name) +
                      "': the suffix after '@' must be a reflectivity in [0, 1], optionally "
                      "followed by '+retro' (e.g. 'sign@0.6+retro')");
  return material;
}

void MaterialRule::validate(const std::string& field) const {
  if (pattern.empty()) throw ConfigError(field + ": an empty name pattern");
  if (!explicit_value(value, "") && !exact_entry(value))
    throw ConfigError(field + "." + pattern + ": '" + value +
                      "' is neither a material of the 905 nm table (docs/materials.md: asphalt, "
                      "concrete, grass, white_paint, ...) nor a reflectivity in [0, 1] (with "
                      "'+retro' for retroreflective)");
}

ResolvedMaterial resolve_material(std::string_view name, const std::vector<MaterialRule>& rules) {
  ResolvedMaterial out;
  const std::string quoted = "'" + std::string(name) + "'";
  for (const auto& rule : rules) {
    if (!glob_match(rule.pattern, name)) continue;
    if (auto value = explicit_value(rule.value, name)) {
      out.material = *value;
    } else {
      const MaterialTableEntry& entry = *exact_entry(rule.value);
      out.material = {std::string(name), entry.reflectivity_905nm, entry.retroreflective};
    }
    out.reason = "the scenario's rule \"" + rule.pattern + "\": " + rule.value;
    return out;
  }
  if (name.rfind('@') != std::string_view::npos) {
    out.material = *material_from_name(name);
    out.reason = "the value after '@' in its name";
  } else if (const auto match = match_table(name)) {
    out.material = {std::string(name), match->entry->reflectivity_905nm,
                    match->entry->retroreflective};
    out.reason = "the table's " + std::string(match->entry->name);
    if (match->key != match->entry->name) out.reason += " (alias " + std::string(match->key) + ")";
    out.reason += " by the word" + std::string(words(match->key).size() > 1 ? "s" : "") + " '" +
                  std::string(match->key) + "' in " + quoted;
  } else {
    out.material = default_material(name);
    out.reason = "the default: no word of " + quoted + " is in the table";
    out.fell_back = true;
  }
  return out;
}

Material table_material(std::string_view name) {
  for (const auto& entry : table()) {
    if (entry.name == name)
      return Material{std::string(name), entry.reflectivity_905nm, entry.retroreflective};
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
