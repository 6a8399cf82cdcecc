#include "scenes/scene_loader.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>

#include "scenes/assimp_import.hpp"
#include "scenes/materials.hpp"
#include "scenes/ply_limits.hpp"
#include "scenes/texture_reflectivity.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::scenes {

namespace {

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::vector<std::string> split_dots(std::string_view text) {
  std::vector<std::string> tokens;
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto dot = std::min(text.find('.', start), text.size());
    tokens.emplace_back(text.substr(start, dot - start));
    start = dot + 1;
  }
  return tokens;
}

std::optional<SemanticClass> try_semantic(std::string_view word) {
  try {
    return semantic_class_from_string(word);
  } catch (const ConfigError&) {
    return std::nullopt;
  }
}

Eigen::Matrix4d to_eigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d out;
  out << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3,
      m.d4;
  return out;
}

std::string mesh_label(const aiMesh& mesh, unsigned index) {
  if (mesh.mName.length == 0) return "mesh " + std::to_string(index);
  return "mesh '" + std::string(mesh.mName.C_Str()) + "'";
}

bool is_y_up(const std::filesystem::path& path, UpAxis axis) {
  if (axis != UpAxis::kAuto) return axis == UpAxis::kY;
  const std::string ext = lower(path.extension().string());
  return ext == ".gltf" || ext == ".glb" || ext == ".dae";
}

class Loader {
 public:
  Loader(std::filesystem::path path, const SceneLoadConfig& config)
      : path_(std::move(path)), config_(config) {}

  Scene load() {
    check_file();
    Assimp::Importer importer;
    ai_ = &import_in_child_process(
        importer, path_, [this](Assimp::Importer& child, const aiScene& read) -> const aiScene& {
          check_geometry(read);  // before post-processing, which trusts it
          const aiScene* processed =
              child.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
          if (processed == nullptr) {
            fail("assimp cannot process it: " + std::string(child.GetErrorString()));
          }
          return *processed;
        });
    Eigen::Matrix4d T_world_file = Eigen::Matrix4d::Identity();
    if (is_y_up(path_, config_.up_axis)) {
      // y up -> z up: (x, y, z) -> (x, -z, y).
      T_world_file.topLeftCorner<3, 3>() << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    }
    T_world_file.topLeftCorner<3, 3>() *= config_.scale_to_m;
    visit(*ai_->mRootNode, T_world_file);

    std::size_t triangles = 0;
    for (const auto& instance : scene_.instances) {
      triangles += scene_.meshes[instance.mesh].triangles.size();
    }
    if (triangles == 0) fail("the file holds no triangles");
    if (unlabelled_objects_ > 0) {
      scene_.warnings.push_back(path_.string() + ": " + std::to_string(unlabelled_objects_) +
                                " object(s) have no class prefix in their name (e.g. '" +
                                first_unlabelled_ + "'): semantic class 'other'");
    }
    return std::move(scene_);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError("scene file " + path_.string() + ": " + what);
  }

  void check_file() const {
    std::error_code error;
    if (!std::filesystem::exists(path_, error)) fail("does not exist");
    if (!std::filesystem::is_regular_file(path_, error)) fail("is not a regular file");
    const std::string ext = lower(path_.extension().string());
    Assimp::Importer importer;
    if (ext.empty() || !importer.IsExtensionSupported(ext)) {
      fail("unsupported format '" + ext + "' (assimp reads e.g. .gltf .glb .obj .ply .stl .dae)");
    }
    // Assimp trusts a PLY header's counts (it loops and allocates by them): checked first.
    if (ext == ".ply") check_ply_limits(path_);
  }

  // Vertices finite (joining vertices compares them) and faces not empty: assimp's PLY
  // importer turns a face whose index count does not parse into a face of no indices, on
  // which its triangulation aborts the process (an ai_assert, found by scene_fuzz).
  void check_geometry(const aiScene& ai) const {
    for (unsigned m = 0; m < ai.mNumMeshes; ++m) {
      const aiMesh& mesh = *ai.mMeshes[m];
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        if (mesh.mFaces[f].mNumIndices == 0) {
          fail(mesh_label(mesh, m) + " face " + std::to_string(f) +
               " has no vertex indices (corrupt)");
        }
      }
      for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        const aiVector3D& p = mesh.mVertices[v];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
          fail(mesh_label(mesh, m) + " vertex " + std::to_string(v) + " is not finite (" +
               std::to_string(p.x) + ", " + std::to_string(p.y) + ", " + std::to_string(p.z) + ")");
        }
      }
    }
  }

  void visit(const aiNode& node, const Eigen::Matrix4d& T_world_parent) {
    const Eigen::Matrix4d T_world_node = T_world_parent * to_eigen(node.mTransformation);
    if (node.mNumMeshes > 0) add_node(node, T_world_node);
    for (unsigned i = 0; i < node.mNumChildren; ++i) visit(*node.mChildren[i], T_world_node);
  }

  void add_node(const aiNode& node, const Eigen::Matrix4d& T_world_node) {
    const std::vector<unsigned> ai_meshes(node.mMeshes, node.mMeshes + node.mNumMeshes);
    const Eigen::Matrix3d linear = T_world_node.topLeftCorner<3, 3>();
    const bool rigid = (linear.transpose() * linear - Eigen::Matrix3d::Identity()).norm() < 1e-6 &&
                       linear.determinant() > 0;
    // Rigid placements share one Mesh; others get a copy with the linear part baked in.
    MeshKey key{ai_meshes, {}};
    if (!rigid) key.baked.assign(linear.data(), linear.data() + 9);
    auto found = meshes_.find(key);
    if (found == meshes_.end()) {
      const auto index = build_mesh(ai_meshes, rigid ? Eigen::Matrix3d::Identity() : linear);
      found = meshes_.emplace(std::move(key), index).first;
    }
    if (!found->second) return;  // lines or points only

    Instance instance;
    instance.mesh = *found->second;
    instance.object = static_cast<std::uint32_t>(scene_.objects.size());
    instance.T_world_mesh.translation() = T_world_node.topRightCorner<3, 1>();
    if (rigid) instance.T_world_mesh.linear() = linear;
    scene_.objects.push_back(make_object(node));
    scene_.instances.push_back(instance);
  }

  SceneObject make_object(const aiNode& node) {
    SceneObject object;
    object.name = node.mName.length > 0 ? std::string(node.mName.C_Str())
                                        : "node_" + std::to_string(scene_.objects.size());
    const ObjectLabel label = parse_object_name(object.name);
    object.semantic = label.semantic;
    object.drivable = label.drivable;
    bool labelled = label.has_class;
    if (node.mMetaData != nullptr) {
      aiString semantic;
      if (node.mMetaData->Get("zenea_class", semantic)) {
        try {
          object.semantic = semantic_class_from_string(lower(semantic.C_Str()));
        } catch (const ConfigError& e) {
          fail("node '" + object.name + "' extras zenea_class: " + e.what());
        }
        labelled = true;
      }
      bool drivable = false;
      if (node.mMetaData->Get("zenea_drivable", drivable)) object.drivable = drivable;
    }
    if (!labelled && unlabelled_objects_++ == 0) first_unlabelled_ = object.name;
    return object;
  }

  std::optional<std::uint32_t> build_mesh(const std::vector<unsigned>& ai_meshes,
                                          const Eigen::Matrix3d& baked) {
    Mesh mesh;
    const bool mirrored = baked.determinant() < 0;  // keep the winding outward
    for (unsigned index : ai_meshes) {
      const aiMesh& ai_mesh = *ai_->mMeshes[index];
      if (mesh.name.empty()) mesh.name = ai_mesh.mName.C_Str();
      const SourceMaterial& source = source_material(ai_mesh.mMaterialIndex);
      TexturedMesh part;
      for (unsigned v = 0; v < ai_mesh.mNumVertices; ++v) {
        const aiVector3D& p = ai_mesh.mVertices[v];
        part.vertices_m.push_back((baked * Eigen::Vector3d(p.x, p.y, p.z)).cast<float>());
        const aiVector3D uv =
            ai_mesh.HasTextureCoords(0) ? ai_mesh.mTextureCoords[0][v] : aiVector3D(0, 0, 0);
        part.uv.emplace_back(uv.x, uv.y);
      }
      for (unsigned f = 0; f < ai_mesh.mNumFaces; ++f) {
        const aiFace& face = ai_mesh.mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines have no surface
        const auto a = static_cast<int>(face.mIndices[0]), b = static_cast<int>(face.mIndices[1]),
                   c = static_cast<int>(face.mIndices[2]);
        part.triangles.emplace_back(a, mirrored ? c : b, mirrored ? b : c);
      }
      const bool textured = source.texture && ai_mesh.HasTextureCoords(0);
      const bool coloured = !textured && ai_mesh.HasVertexColors(0);
      if (textured) refine_for_texture(part, source);
      const std::vector<double> luminance = textured   ? texture_factors(part, *source.texture)
                                            : coloured ? colour_factors(ai_mesh, part)
                                                       : std::vector<double>{};
      const auto first = static_cast<int>(mesh.vertices_m.size());
      mesh.vertices_m.insert(mesh.vertices_m.end(), part.vertices_m.begin(), part.vertices_m.end());
      for (std::size_t t = 0; t < part.triangles.size(); ++t) {
        mesh.triangles.push_back(part.triangles[t] + Eigen::Vector3i::Constant(first));
        mesh.material_of_triangle.push_back(
            luminance.empty() ? plain_index(ai_mesh.mMaterialIndex)
                              : variant_index(ai_mesh.mMaterialIndex, luminance[t],
                                              textured ? source.texture_name : "vertex colours"));
      }
    }
    if (mesh.triangles.empty()) return std::nullopt;
    if (mesh.name.empty()) mesh.name = "mesh_" + std::to_string(scene_.meshes.size());
    scene_.meshes.push_back(std::move(mesh));
    return static_cast<std::uint32_t>(scene_.meshes.size() - 1);
  }

  /// A material as the file names it: its resolution, and its texture when it has one that loads.
  struct SourceMaterial {
    ResolvedMaterial resolved;
    std::optional<std::uint32_t> plain;  // index in scene_.materials, once a triangle uses it
    std::optional<LuminanceTexture> texture;
    std::string texture_name;
  };

  SourceMaterial& source_material(unsigned ai_index) {
    if (auto found = sources_.find(ai_index); found != sources_.end()) return found->second;
    const aiMaterial& ai_material = *ai_->mMaterials[ai_index];
    aiString ai_name;
    ai_material.Get(AI_MATKEY_NAME, ai_name);
    const std::string name = ai_name.length > 0 ? std::string(ai_name.C_Str())
                                                : "unnamed_material_" + std::to_string(ai_index);
    SourceMaterial source;
    try {
      source.resolved = resolve_material(name, config_.materials);
    } catch (const ConfigError& e) {
      fail(e.what());
    }
    if (source.resolved.fell_back) {
      std::ostringstream warning;
      warning << path_.string() << ": material '" << name
              << "' is not in the 905 nm name table and has no '@<reflectivity>' suffix: using "
                 "the default reflectivity "
              << source.resolved.material.reflectivity_905nm;
      scene_.warnings.push_back(warning.str());
    }
    load_texture(ai_material, name, source);
    return sources_.emplace(ai_index, std::move(source)).first->second;
  }

  /// The material's base-colour (glTF) or diffuse texture, from the file's folder or embedded; a
  /// texture that does not load is a warning and the name's value stands.
  void load_texture(const aiMaterial& material, const std::string& name, SourceMaterial& source) {
    aiString ai_path;
    if (material.GetTexture(aiTextureType_BASE_COLOR, 0, &ai_path) != aiReturn_SUCCESS &&
        material.GetTexture(aiTextureType_DIFFUSE, 0, &ai_path) != aiReturn_SUCCESS)
      return;
    const std::string texture_path = ai_path.C_Str();
    if (const aiTexture* embedded = ai_->GetEmbeddedTexture(ai_path.C_Str())) {
      source.texture =
          embedded->mHeight == 0
              ? LuminanceTexture::from_encoded(std::span<const std::uint8_t>(
                    reinterpret_cast<const std::uint8_t*>(embedded->pcData), embedded->mWidth))
              : LuminanceTexture::from_bgra(
                    static_cast<int>(embedded->mWidth), static_cast<int>(embedded->mHeight),
                    reinterpret_cast<const std::uint8_t*>(embedded->pcData));
      source.texture_name = "embedded texture " + texture_path;
    } else {
      std::filesystem::path file = texture_path;
      if (file.is_relative()) file = path_.parent_path() / file;
      source.texture = LuminanceTexture::from_file(file.lexically_normal());
      source.texture_name = "texture " + file.filename().string();
    }
    if (source.texture && source.texture->mean() <= 0) source.texture.reset();  // all black
    if (!source.texture)
      scene_.warnings.push_back(path_.string() + ": material '" + name + "': its texture '" +
                                texture_path + "' cannot be read: using the name's value " +
                                std::to_string(source.resolved.material.reflectivity_905nm));
  }

  /// Splits the textured triangles to SceneLoadConfig::texture_cell_m, within the budget.
  void refine_for_texture(TexturedMesh& part, const SourceMaterial& source) {
    const std::size_t budget =
        config_.texture_max_triangles > refined_triangles_
            ? config_.texture_max_triangles - refined_triangles_ + part.triangles.size()
            : part.triangles.size();
    const std::size_t before = part.triangles.size();
    if (!refine_longest_edges(part, config_.texture_cell_m, budget) && !budget_warned_) {
      budget_warned_ = true;
      scene_.warnings.push_back(
          path_.string() + ": the textures' triangles were split to at most " +
          std::to_string(config_.texture_max_triangles) +
          " more triangles (texture_max_triangles), coarser than texture_cell_m from " +
          source.texture_name + " on");
    }
    refined_triangles_ += part.triangles.size() - before;
  }

  /// Per triangle, the texture's mean luminance over it relative to the whole texture's.
  static std::vector<double> texture_factors(const TexturedMesh& part,
                                             const LuminanceTexture& texture) {
    std::vector<double> factors;
    for (const auto& t : part.triangles) {
      const std::array<Eigen::Vector2d, 3> uv = {part.uv[static_cast<std::size_t>(t[0])],
                                                 part.uv[static_cast<std::size_t>(t[1])],
                                                 part.uv[static_cast<std::size_t>(t[2])]};
      factors.push_back(texture.mean_over(uv) / texture.mean());
    }
    return factors;
  }

  /// Per triangle, its vertices' mean luminance relative to the area-weighted mean of the part.
  static std::vector<double> colour_factors(const aiMesh& ai_mesh, const TexturedMesh& part) {
    std::vector<double> luminance, area;
    double sum = 0, total_area = 0;
    for (const auto& t : part.triangles) {
      double l = 0;
      for (int k = 0; k < 3; ++k) {
        const aiColor4D& c = ai_mesh.mColors[0][t[k]];
        l += srgb_luminance(c.r, c.g, c.b) / 3;
      }
      const auto& v = part.vertices_m;
      const double a =
          0.5 * (v[static_cast<std::size_t>(t[1])] - v[static_cast<std::size_t>(t[0])])
                    .cross(v[static_cast<std::size_t>(t[2])] - v[static_cast<std::size_t>(t[0])])
                    .norm();
      luminance.push_back(l);
      area.push_back(a);
      sum += l * a;
      total_area += a;
    }
    const double mean = total_area > 0 ? sum / total_area : 0;
    if (mean <= 0) return {};  // all black: no contrast to read
    for (auto& l : luminance) l /= mean;
    return luminance;
  }

  std::uint32_t add_material(Material material, std::string origin) {
    scene_.materials.push_back(std::move(material));
    scene_.material_origins.push_back(std::move(origin));
    return static_cast<std::uint32_t>(scene_.materials.size() - 1);
  }

  std::uint32_t plain_index(unsigned ai_index) {
    SourceMaterial& source = source_material(ai_index);
    if (!source.plain)
      source.plain = add_material(source.resolved.material, source.resolved.reason);
    return *source.plain;
  }

  /// The material scaled by `factor`, its reflectivity rounded to 0.01: "<name>@0.42".
  std::uint32_t variant_index(unsigned ai_index, double factor, const std::string& modulation) {
    const SourceMaterial& source = source_material(ai_index);
    const Material& base = source.resolved.material;
    const long hundredths =
        std::clamp(std::lround(base.reflectivity_905nm * factor * 100), 0L, 100L);
    const auto key = std::make_pair(ai_index, hundredths);
    if (auto found = variants_.find(key); found != variants_.end()) return found->second;
    Material variant = base;
    variant.reflectivity_905nm = static_cast<double>(hundredths) / 100;
    char value[8];
    std::snprintf(value, sizeof value, "@%.2f", variant.reflectivity_905nm);
    variant.name = base.name.substr(0, base.name.rfind('@')) + value;  // read back as it is
    return variants_
        .emplace(key, add_material(std::move(variant),
                                   source.resolved.reason + ", scaled by its " + modulation))
        .first->second;
  }

  struct MeshKey {
    std::vector<unsigned> ai_meshes;
    std::vector<double> baked;
    auto operator<=>(const MeshKey&) const = default;
  };

  std::filesystem::path path_;
  SceneLoadConfig config_;
  const aiScene* ai_ = nullptr;
  Scene scene_;
  std::map<MeshKey, std::optional<std::uint32_t>> meshes_;
  std::map<unsigned, SourceMaterial> sources_;
  std::map<std::pair<unsigned, long>, std::uint32_t> variants_;
  std::size_t refined_triangles_ = 0;
  bool budget_warned_ = false;
  std::size_t unlabelled_objects_ = 0;
  std::string first_unlabelled_;
};

}  // namespace

void SceneLoadConfig::validate() const {
  if (!std::isfinite(scale_to_m) || scale_to_m <= 0) {
    throw ConfigError("scene load scale_to_m must be a finite number > 0");
  }
  require_config(texture_cell_m >= 0.01 && texture_cell_m <= 100, "scene.texture_cell_m",
                 "in [0.01, 100] m");
  require_config(texture_max_triangles <= 50'000'000, "scene.texture_max_triangles",
                 "at most 50 000 000");
  for (const auto& rule : materials) rule.validate("scene.materials");
}

Scene load_scene(const std::filesystem::path& path, const SceneLoadConfig& config) {
  config.validate();
  return Loader(path, config).load();
}

UpAxis up_axis_from_string(std::string_view name) {
  if (name == "auto") return UpAxis::kAuto;
  if (name == "y") return UpAxis::kY;
  if (name == "z") return UpAxis::kZ;
  throw ConfigError("up axis '" + std::string(name) + "' (expected auto, y or z)");
}

ObjectLabel parse_object_name(std::string_view name) {
  const auto tokens = split_dots(lower(name));
  ObjectLabel label;
  if (auto semantic = try_semantic(tokens.front())) {
    label.semantic = *semantic;
    label.has_class = true;
  }
  label.drivable = std::find(tokens.begin(), tokens.end(), "drivable") != tokens.end();
  return label;
}

std::string encode_object_name(const SceneObject& object) {
  const ObjectLabel label = parse_object_name(object.name);
  if (label.has_class && label.semantic == object.semantic && label.drivable == object.drivable) {
    return object.name;
  }
  std::string name(to_string(object.semantic));
  for (const auto& token : split_dots(object.name)) {
    if (lower(token) == "drivable" || token.empty()) continue;
    name += '.' + token;
  }
  if (object.drivable) name += ".drivable";
  return name;
}

}  // namespace zenea::scenes
