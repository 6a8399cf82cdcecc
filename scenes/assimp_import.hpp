#pragma once
// Reading a mesh file with assimp in a child process. Debian's assimp (5.2.5) has importers with
// memory errors on malformed files, found by fuzzers and fixed upstream only later (for example
// heap overflows in the OBJ importer, assimp pull requests 4646, 4838 and 5112): a file that
// triggers one ends the child, and the caller gets an error naming the file, instead of a
// simulator whose memory is corrupted or a crash.

#include <filesystem>
#include <functional>
#include <string>

namespace Assimp {
class Importer;
}
struct aiScene;

namespace zenea::scenes {

/// Keeps in `importer` only the importers that claim `dotted_ext` (".obj"): when those refuse a
/// file, assimp would otherwise try every other importer on its content.
void keep_only_importers_for(Assimp::Importer& importer, const std::string& dotted_ext);

/// What the caller does with assimp's scene in the child before it is sent back: the checks that
/// must precede post-processing (throwing InputError), and the post-processing, so that all of
/// assimp's work on the file's data runs in the child. Returns the scene to send.
using PrepareInChild = std::function<const aiScene&(Assimp::Importer&, const aiScene&)>;

/// The file as assimp reads it (with aiProcess_ValidateDataStructure) and `prepare` leaves it,
/// imported in a child process and handed back through assimp's own binary dump (assbin), held
/// by `importer`. Throws InputError naming the file when assimp refuses it or its process fails
/// ("scene file <path>: assimp cannot read it: ..."), and `prepare`'s own InputErrors as they are.
const aiScene& import_in_child_process(Assimp::Importer& importer,
                                       const std::filesystem::path& path,
                                       const PrepareInChild& prepare);

}  // namespace zenea::scenes
