#include "scenes/materials.hpp"

#include <gtest/gtest.h>

#include <set>

#include "sensor_model/errors.hpp"

namespace zenea::scenes {
namespace {

TEST(Materials, TableHoldsTheRequiredMaterialsWithSourcesAndValidValues) {
  std::set<std::string_view> names;
  for (const auto& entry : material_table()) {
    names.insert(entry.name);
    EXPECT_GE(entry.reflectivity_905nm, 0.0) << entry.name;
    EXPECT_LE(entry.reflectivity_905nm, 1.0) << entry.name;
    EXPECT_FALSE(entry.source.empty()) << entry.name;
  }
  EXPECT_EQ(names.size(), material_table().size()) << "duplicate names";
  for (const char* required :
       {"asphalt", "concrete", "grass", "foliage", "bark", "white_paint", "glass", "car_paint",
        "skin", "cloth", "metal", "brick", "stone_paving", "dark_paint", "retroreflective_sign"}) {
    EXPECT_TRUE(names.count(required)) << required;
  }
}

TEST(Materials, NamesResolveByTableAliasAndLongestPrefix) {
  EXPECT_DOUBLE_EQ(material_from_name("Asphalt_01")->reflectivity_905nm, 0.12);
  EXPECT_DOUBLE_EQ(material_from_name("asphalt.002")->reflectivity_905nm, 0.12);
  EXPECT_DOUBLE_EQ(material_from_name("asphalt_patch")->reflectivity_905nm, 0.07);
  EXPECT_DOUBLE_EQ(material_from_name("Car Paint White")->reflectivity_905nm, 0.65);
  EXPECT_DOUBLE_EQ(material_from_name("lawn")->reflectivity_905nm, 0.50);
  EXPECT_TRUE(material_from_name("road_sign")->retroreflective);
  EXPECT_EQ(material_from_name("asphaltic"), std::nullopt);  // a prefix must end at a word
  EXPECT_EQ(material_from_name("unobtainium"), std::nullopt);
  EXPECT_EQ(material_from_name("Asphalt_01")->name, "Asphalt_01");
}

TEST(Materials, SuffixSetsTheReflectivityExplicitly) {
  const auto panel = material_from_name("panel@0.42+retro");
  ASSERT_TRUE(panel);
  EXPECT_DOUBLE_EQ(panel->reflectivity_905nm, 0.42);
  EXPECT_TRUE(panel->retroreflective);
  EXPECT_DOUBLE_EQ(material_from_name("asphalt@0.2")->reflectivity_905nm, 0.2);
  EXPECT_THROW(material_from_name("x@1.2"), ConfigError);
  EXPECT_THROW(material_from_name("x@abc"), ConfigError);
  EXPECT_THROW(material_from_name("x@0.5+shiny"), ConfigError);
}

TEST(Materials, EncodedNamesResolveBackExactly) {
  for (const Material& material :
       {Material{"asphalt", 0.12, false}, Material{"asphalt", 0.1234567890123, false},
        Material{"odd", 0.3, true}, Material{"panel@0.5", 0.25, false}}) {
    const auto back = material_from_name(encode_material_name(material));
    ASSERT_TRUE(back) << material.name;
    EXPECT_EQ(back->reflectivity_905nm, material.reflectivity_905nm) << material.name;
    EXPECT_EQ(back->retroreflective, material.retroreflective) << material.name;
  }
  EXPECT_EQ(encode_material_name(Material{"asphalt", 0.12, false}), "asphalt");
  EXPECT_EQ(encode_material_name(Material{"odd", 0.3, true}), "odd@0.3+retro");
  EXPECT_THROW(table_material("unobtainium"), ConfigError);
  EXPECT_DOUBLE_EQ(default_material("x").reflectivity_905nm, Material{}.reflectivity_905nm);
}

// Names as asset libraries write them: split at CamelCase, digits and separators, matched by
// whole words (plural too), the key with the most words first.
TEST(Materials, NamesMatchTheTableByTheirWords) {
  const auto value = [](const char* name) {
    const auto material = material_from_name(name);
    return material ? material->reflectivity_905nm : -1.0;
  };
  EXPECT_DOUBLE_EQ(value("GrassMaterial"), table_material("grass").reflectivity_905nm);
  EXPECT_DOUBLE_EQ(value("WoodPlanksWorn33_3K"), table_material("wood").reflectivity_905nm);
  EXPECT_DOUBLE_EQ(value("Road"), table_material("asphalt").reflectivity_905nm);
  EXPECT_DOUBLE_EQ(value("RoadMarkingWhite"), table_material("white_paint").reflectivity_905nm);
  EXPECT_DOUBLE_EQ(value("Concrete"), table_material("concrete").reflectivity_905nm);
  EXPECT_DOUBLE_EQ(value("HDRBricks_02"), table_material("brick").reflectivity_905nm);
  EXPECT_DOUBLE_EQ(value("asphalt.002"), table_material("asphalt").reflectivity_905nm);
  EXPECT_EQ(value("Broadway"), -1.0);  // "road" inside a word is not the word road
  const auto resolved = resolve_material("GrassMaterial");
  EXPECT_EQ(resolved.reason, "the table's grass by the word 'grass' in 'GrassMaterial'");
  EXPECT_TRUE(resolve_material("Mystery").fell_back);
}

}  // namespace
}  // namespace zenea::scenes
