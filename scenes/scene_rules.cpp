#include "scenes/scene_rules.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>

namespace zenea::scenes {
namespace {

char lower(char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); }

/// Moves the triangles of `mesh` whose material is in `materials` into a new mesh (appended to
/// the scene); returns its index.
std::uint32_t split_mesh(Scene& scene, std::uint32_t mesh_index,
                         const std::set<std::uint32_t>& materials) {
  Mesh part;
  Mesh& mesh = scene.meshes[mesh_index];
  part.name = mesh.name + "/part";
  Mesh rest;
  rest.name = mesh.name;
  rest.vertices_m = mesh.vertices_m;
  std::map<int, int> part_vertex;
  for (std::size_t k = 0; k < mesh.triangles.size(); ++k) {
    const std::uint32_t material = mesh.material_of_triangle[k];
    if (!materials.count(material)) {
      rest.triangles.push_back(mesh.triangles[k]);
      rest.material_of_triangle.push_back(material);
      continue;
    }
    Eigen::Vector3i t;
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles[k][c];
      auto [it, inserted] = part_vertex.emplace(v, static_cast<int>(part.vertices_m.size()));
      if (inserted) part.vertices_m.push_back(mesh.vertices_m[static_cast<std::size_t>(v)]);
      t[c] = it->second;
    }
    part.triangles.push_back(t);
    part.material_of_triangle.push_back(material);
  }
  mesh = std::move(rest);
  scene.meshes.push_back(std::move(part));
  return static_cast<std::uint32_t>(scene.meshes.size() - 1);
}

}  // namespace

bool glob_match(std::string_view pattern, std::string_view text) {
  // Iterative matching with one backtrack point, the last '*'.
  std::size_t p = 0, t = 0, star = std::string_view::npos, resume = 0;
  while (t < text.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || lower(pattern[p]) == lower(text[t]))) {
      ++p;
      ++t;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      resume = t;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      t = ++resume;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

std::vector<ClassRuleMatches> apply_class_rules(Scene& scene, const std::vector<ClassRule>& rules) {
  std::vector<ClassRuleMatches> matches(rules.size());
  for (std::size_t r = 0; r < rules.size(); ++r) {
    const ClassRule& rule = rules[r];
    for (auto& object : scene.objects) {
      if (!glob_match(rule.pattern, object.name)) continue;
      object.semantic = rule.semantic;
      ++matches[r].objects;
    }
    std::set<std::uint32_t> materials;
    for (std::uint32_t m = 0; m < scene.materials.size(); ++m)
      if (glob_match(rule.pattern, scene.materials[m].name)) materials.insert(m);
    if (materials.empty()) continue;
    const std::size_t mesh_count = scene.meshes.size(), instance_count = scene.instances.size();
    for (std::uint32_t m = 0; m < mesh_count; ++m) {
      const Mesh& mesh = scene.meshes[m];
      const auto matched = static_cast<std::size_t>(
          std::count_if(mesh.material_of_triangle.begin(), mesh.material_of_triangle.end(),
                        [&](std::uint32_t k) { return materials.count(k) > 0; }));
      if (matched == 0) continue;
      bool all_of_class = true;
      for (std::size_t i = 0; i < instance_count; ++i)
        if (scene.instances[i].mesh == m)
          all_of_class &= scene.objects[scene.instances[i].object].semantic == rule.semantic;
      if (all_of_class) continue;
      std::size_t placed = 0;
      for (std::size_t i = 0; i < instance_count; ++i)
        placed += scene.instances[i].mesh == m ? 1 : 0;
      matches[r].triangles += matched * placed;
      if (matched == mesh.triangles.size()) {  // the whole mesh: its objects change class
        for (std::size_t i = 0; i < instance_count; ++i)
          if (scene.instances[i].mesh == m)
            scene.objects[scene.instances[i].object].semantic = rule.semantic;
        continue;
      }
      std::set<std::uint32_t> here;
      for (auto k : mesh.material_of_triangle)
        if (materials.count(k)) here.insert(k);
      const std::string part_name =
          here.size() == 1 ? scene.materials[*here.begin()].name : rule.pattern;
      const std::uint32_t part = split_mesh(scene, m, materials);
      for (std::size_t i = 0; i < instance_count; ++i) {
        if (scene.instances[i].mesh != m) continue;
        const SceneObject& owner = scene.objects[scene.instances[i].object];
        scene.objects.push_back({owner.name + "/" + part_name, rule.semantic, owner.drivable});
        Instance instance = scene.instances[i];
        instance.mesh = part;
        instance.object = static_cast<std::uint32_t>(scene.objects.size() - 1);
        scene.instances.push_back(instance);
      }
    }
  }
  return matches;
}

void apply_material_rules(Scene& scene, const std::vector<MaterialRule>& rules) {
  if (rules.empty()) return;
  for (auto& material : scene.materials) {
    const bool matched = std::any_of(rules.begin(), rules.end(), [&](const MaterialRule& rule) {
      return glob_match(rule.pattern, material.name);
    });
    if (matched) material = resolve_material(material.name, rules).material;
  }
}

}  // namespace zenea::scenes
