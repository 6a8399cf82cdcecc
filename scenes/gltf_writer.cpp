#include "scenes/gltf_writer.hpp"

#include <assimp/scene.h>

#include <assimp/Exporter.hpp>
#include <memory>

#include "scenes/materials.hpp"
#include "scenes/scene_loader.hpp"
#include "sensor_model/atomic_file.hpp"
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
      throw ConfigError("write_gltf: mesh " + std::to_string(m) + " '" + mesh.name + "': " + what);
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
      throw ConfigError("write_gltf: an instance refers to a mesh or object out of range");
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

std::unique_ptr<aiScene> to_assimp(const Scene& scene) {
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
  std::vector<std::vector<unsigned>> meshes_of;  // scene mesh -> its aiMesh indices
  for (const Mesh& mesh : scene.meshes) {
    meshes_of.emplace_back();
    for (aiMesh* part : split_by_material(mesh)) {
      meshes_of.back().push_back(static_cast<unsigned>(meshes.size()));
      meshes.push_back(part);
    }
  }
  ai->mNumMeshes = static_cast<unsigned>(meshes.size());
  ai->mMeshes = copy_array(meshes);

  // z up -> glTF y up: (x, y, z) -> (x, z, -y), the inverse of the loader's rotation.
  ai->mRootNode = new aiNode("zenea_z_up_to_gltf_y_up");
  Eigen::Matrix4d T_gltf_world = Eigen::Matrix4d::Identity();
  T_gltf_world.topLeftCorner<3, 3>() << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  ai->mRootNode->mTransformation = to_assimp(T_gltf_world);
  std::vector<aiNode*> children;
  for (const Instance& instance : scene.instances) {
    const auto& parts = meshes_of[instance.mesh];
    if (parts.empty()) continue;
    auto* node = new aiNode(encode_object_name(scene.objects[instance.object]));
    node->mParent = ai->mRootNode;
    node->mTransformation = to_assimp(instance.T_world_mesh.matrix());
    node->mNumMeshes = static_cast<unsigned>(parts.size());
    node->mMeshes = copy_array(parts);
    children.push_back(node);
  }
  ai->mRootNode->mNumChildren = static_cast<unsigned>(children.size());
  ai->mRootNode->mChildren = copy_array(children);
  return ai;
}

}  // namespace

void write_gltf(const Scene& scene, const std::filesystem::path& path) {
  if (path.extension() != ".glb") {
    throw ConfigError("write_gltf: output " + path.string() + " must end in .glb");
  }
  check_indices(scene);
  const std::unique_ptr<aiScene> ai = to_assimp(scene);
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(ai.get(), "glb2");
  if (blob == nullptr) {
    throw InputError("write_gltf: assimp cannot export " + path.string() + ": " +
                     exporter.GetErrorString());
  }
  sensor::write_file_atomically(path, [&](std::ostream& out) {
    out.write(static_cast<const char*>(blob->data), static_cast<std::streamsize>(blob->size));
  });
}

}  // namespace zenea::scenes
