#include "scenes/scene.hpp"

#include <array>

#include "sensor_model/errors.hpp"

namespace zenea::scenes {

namespace {
constexpr std::array<std::string_view, 7> kSemanticNames = {
    "ground", "building", "vegetation", "vehicle", "pedestrian", "street_furniture", "other"};
}

std::string_view to_string(SemanticClass semantic) {
  return kSemanticNames.at(static_cast<std::size_t>(semantic));
}

SemanticClass semantic_class_from_string(std::string_view name) {
  for (std::size_t i = 0; i < kSemanticNames.size(); ++i) {
    if (kSemanticNames[i] == name) return static_cast<SemanticClass>(i);
  }
  throw ConfigError("unknown semantic class '" + std::string(name) +
                    "' (expected ground, building, vegetation, vehicle, pedestrian, "
                    "street_furniture or other)");
}

}  // namespace zenea::scenes
