#include "scenes/scene_writer.hpp"

#include <assimp/scene.h>

#include <unistd.h>

#include <algorithm>
#include <assimp/Exporter.hpp>
#include <map>
#include <memory>

#include "scenes/materials.hpp"
#include "scenes/scene_loader.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::scenes {

namespace {

template <typename T>
T* copy_array(const std::vector<T>& values) {
  T* out = new T[values.size()];
  std::copy(values.begin(), values.end(), out);
  return out;
}

void check_indices(const Scene& scene) {
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    const Mesh& mesh = scene.meshes[m];
    const auto fail = [&](const std::string& what) {
      throw ConfigError("write_scene: mesh " + std::to_string(m) + " '" + mesh.name + "': " + what);
    };
    if (mesh.material_of_triangle.size() != mesh.triangles.size()) {
      fail("material_of_triangle has not one entry per triangle");
    }
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      if (mesh.material_of_triangle[t] >= scene.materials.size()) fail("material out of range");
      for (int corner = 0; corner < 3; ++corner) {
        const int v = mesh.triangles[t][corner];
        if (v < 0 || static_cast<std::size_t>(v) >= mesh.vertices_m.size()) {
          fail("vertex index out of range");
        }
      }
    }
  }
  for (const auto& instance : scene.instances) {
    if (instance.mesh >= scene.meshes.size() || instance.object >= scene.objects.size()) {
      throw ConfigError("write_scene: an instance refers to a mesh or object out of range");
    }
  }
}

// One aiMesh per material used by `mesh`, in ascending material order, with its own vertices.
std::vector<aiMesh*> split_by_material(const Mesh& mesh) {
  std::vector<std::uint32_t> used(mesh.material_of_triangle);
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  std::vector<aiMesh*> out;
  for (std::uint32_t material : used) {
    std::vector<int> remap(mesh.vertices_m.size(), -1);
    std::vector<aiVector3D> vertices;
    std::vector<aiFace> faces;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      if (mesh.material_of_triangle[t] != material) continue;
      aiFace face;
      face.mNumIndices = 3;
      face.mIndices = new unsigned[3];
      for (int corner = 0; corner < 3; ++corner) {
        int& index = remap[mesh.triangles[t][corner]];
        if (index < 0) {
          const Eigen::Vector3f& p = mesh.vertices_m[mesh.triangles[t][corner]];
          index = static_cast<int>(vertices.size());
          vertices.emplace_back(p.x(), p.y(), p.z());
        }
        face.mIndices[corner] = static_cast<unsigned>(index);
      }
      faces.push_back(face);  // aiFace copies deep; `face` frees its own indices
    }
    auto* ai_mesh = new aiMesh;
    ai_mesh->mName = mesh.name;
    ai_mesh->mMaterialIndex = material;
    ai_mesh->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    ai_mesh->mNumVertices = static_cast<unsigned>(vertices.size());
    ai_mesh->mVertices = copy_array(vertices);
    ai_mesh->mNumFaces = static_cast<unsigned>(faces.size());
    ai_mesh->mFaces = new aiFace[faces.size()];
    for (std::size_t f = 0; f < faces.size(); ++f) {
      ai_mesh->mFaces[f].mNumIndices = 3;
      ai_mesh->mFaces[f].mIndices = faces[f].mIndices;
      faces[f].mIndices = nullptr;
      faces[f].mNumIndices = 0;
    }
    out.push_back(ai_mesh);
  }
  return out;
}

aiMatrix4x4 to_assimp(const Eigen::Matrix4d& m) {
  return aiMatrix4x4(
      static_cast<float>(m(0, 0)), static_cast<float>(m(0, 1)), static_cast<float>(m(0, 2)),
      static_cast<float>(m(0, 3)), static_cast<float>(m(1, 0)), static_cast<float>(m(1, 1)),
      static_cast<float>(m(1, 2)), static_cast<float>(m(1, 3)), static_cast<float>(m(2, 0)),
      static_cast<float>(m(2, 1)), static_cast<float>(m(2, 2)), static_cast<float>(m(2, 3)),
      static_cast<float>(m(3, 0)), static_cast<float>(m(3, 1)), static_cast<float>(m(3, 2)),
      static_cast<float>(m(3, 3)));
}

// assimp's exporter id of an extension, whether the format is y up, and whether the exporter
// names its groups after the meshes rather than the nodes (OBJ's `g` lines).
struct Format {
  const char* assimp_id;
  bool y_up;
  bool groups_named_by_mesh;
};

std::unique_ptr<aiScene> to_assimp(const Scene& scene, const Format& format) {
  auto ai = std::make_unique<aiScene>();
  ai->mNumMaterials = static_cast<unsigned>(scene.materials.size());
  ai->mMaterials = new aiMaterial*[std::max<std::size_t>(scene.materials.size(), 1)];
  for (std::size_t i = 0; i < scene.materials.size(); ++i) {
    auto* material = new aiMaterial;
    const aiString name(encode_material_name(scene.materials[i]));
    material->AddProperty(&name, AI_MATKEY_NAME);
    const auto grey = static_cast<float>(scene.materials[i].reflectivity_905nm);
    const aiColor4D colour(grey, grey, grey, 1.0f);
    material->AddProperty(&colour, 1, AI_MATKEY_BASE_COLOR);
    ai->mMaterials[i] = material;
  }

  std::vector<aiMesh*> meshes;
  const auto add_parts = [&](const Mesh& mesh, const std::string* name) {
    std::vector<unsigned> parts;
    for (aiMesh* part : split_by_material(mesh)) {
      if (name != nullptr) part->mName = *name;
      parts.push_back(static_cast<unsigned>(meshes.size()));
      meshes.push_back(part);
    }
    return parts;
  };
  // Each scene mesh once, shared by its instances; where groups are named by mesh, a copy per
  // instance named after its object instead (OBJ bakes every instance anyway).
  std::vector<std::vector<unsigned>> parts_of_mesh(scene.meshes.size());
  if (!format.groups_named_by_mesh) {
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
      parts_of_mesh[m] = add_parts(scene.meshes[m], nullptr);
    }
  }

  // z up -> y up: (x, y, z) -> (x, z, -y), the inverse of the loader's rotation.
  ai->mRootNode = new aiNode(format.y_up ? "zenea_z_up_to_gltf_y_up" : "zenea_z_up");
  Eigen::Matrix4d T_file_world = Eigen::Matrix4d::Identity();
  if (format.y_up) T_file_world.topLeftCorner<3, 3>() << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  ai->mRootNode->mTransformation = to_assimp(T_file_world);
  std::vector<aiNode*> children;
  for (const Instance& instance : scene.instances) {
    const std::string name = encode_object_name(scene.objects[instance.object]);
    const std::vector<unsigned> parts = format.groups_named_by_mesh
                                            ? add_parts(scene.meshes[instance.mesh], &name)
                                            : parts_of_mesh[instance.mesh];
    if (parts.empty()) continue;
    auto* node = new aiNode(name);
    node->mParent = ai->mRootNode;
    node->mTransformation = to_assimp(instance.T_world_mesh.matrix());
    node->mNumMeshes = static_cast<unsigned>(parts.size());
    node->mMeshes = copy_array(parts);
    children.push_back(node);
  }
  ai->mRootNode->mNumChildren = static_cast<unsigned>(children.size());
  ai->mRootNode->mChildren = copy_array(children);
  ai->mNumMeshes = static_cast<unsigned>(meshes.size());
  ai->mMeshes = copy_array(meshes);
  return ai;
}

const std::map<std::string, Format>& formats() {
  static const std::map<std::string, Format> by_extension = {{".glb", {"glb2", true, false}},
                                                             {".gltf", {"gltf2", true, false}},
                                                             {".obj", {"obj", false, true}},
                                                             {".dae", {"collada", true, false}}};
  return by_extension;
}

// A directory beside the output that the exporter writes the file and its companions (.bin,
// .mtl) into under their final names, so the references between them hold once moved; removed
// with whatever is left in it.
class StagingDirectory {
 public:
  explicit StagingDirectory(const std::filesystem::path& output)
      : path_(output.parent_path() /
              ("." + output.filename().string() + ".tmp-" + std::to_string(::getpid()))) {
    std::error_code error;
    std::filesystem::create_directories(path_, error);
    if (error) {
      throw InputError(output.string() + ": cannot create " + path_.string() + ": " +
                       error.message());
    }
  }
  ~StagingDirectory() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  StagingDirectory(const StagingDirectory&) = delete;
  StagingDirectory& operator=(const StagingDirectory&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace

void write_scene(const Scene& scene, const std::filesystem::path& path) {
  const auto format = formats().find(path.extension().string());
  if (format == formats().end()) {
    throw ConfigError("write_scene: output " + path.string() +
                      " must end in .glb, .gltf, .obj or .dae");
  }
  check_indices(scene);
  const std::unique_ptr<aiScene> ai = to_assimp(scene, format->second);
  const std::filesystem::path directory =
      path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  const StagingDirectory staging(directory / path.filename());
  Assimp::Exporter exporter;
  if (exporter.Export(ai.get(), format->second.assimp_id,
                      (staging.path() / path.filename()).string()) != AI_SUCCESS) {
    throw InputError("write_scene: assimp cannot export " + path.string() + ": " +
                     exporter.GetErrorString());
  }
  // The companions first, the file that names them last.
  std::vector<std::filesystem::path> written;
  for (const auto& entry : std::filesystem::directory_iterator(staging.path())) {
    if (entry.path().filename() != path.filename()) written.push_back(entry.path());
  }
  std::sort(written.begin(), written.end());
  written.push_back(staging.path() / path.filename());
  for (const auto& file : written) {
    std::error_code error;
    std::filesystem::rename(file, directory / file.filename(), error);
    if (error) {
      throw InputError("write_scene: cannot move " + file.string() + " to " +
                       (directory / file.filename()).string() + ": " + error.message());
    }
  }
}

}  // namespace zenea::scenes
