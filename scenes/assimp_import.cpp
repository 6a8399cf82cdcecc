#include "scenes/assimp_import.hpp"

#include <assimp/BaseImporter.h>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <set>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "sensor_model/errors.hpp"

namespace zenea::scenes {

namespace {

// The child's reply on the pipe: one of these bytes, then the dump or the error's message.
constexpr char kDumpFollows = 'D';
constexpr char kAssimpErrorFollows = 'A';
constexpr char kInputErrorFollows = 'I';

bool write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t written = ::write(fd, bytes.data(), bytes.size());
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0) return false;
    bytes.remove_prefix(static_cast<std::size_t>(written));
  }
  return true;
}

std::string read_all(int fd) {
  std::string bytes;
  char chunk[1 << 16];
  for (;;) {
    const ssize_t got = ::read(fd, chunk, sizeof chunk);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return bytes;
    bytes.append(chunk, static_cast<std::size_t>(got));
  }
}

// A length-prefixed string on the pipe (the child and the parent are one build: native order).
std::string sized(std::string_view bytes) {
  const std::uint64_t size = bytes.size();
  std::string out(reinterpret_cast<const char*>(&size), sizeof size);
  return out.append(bytes);
}

std::string_view take_sized(std::string_view& bytes) {
  std::uint64_t size = 0;
  if (bytes.size() < sizeof size) throw std::runtime_error("its reply is cut");
  std::memcpy(&size, bytes.data(), sizeof size);
  bytes.remove_prefix(sizeof size);
  if (bytes.size() < size) throw std::runtime_error("its reply is cut");
  const std::string_view out = bytes.substr(0, size);
  bytes.remove_prefix(size);
  return out;
}

// assbin keeps neither the meshes' names nor the embedded textures' file names (by which
// materials refer to them): sent after the dump, and set again on the scene read back.
std::string names_assbin_leaves_out(const aiScene& scene) {
  std::string out;
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) out += sized(scene.mMeshes[m]->mName.C_Str());
  for (unsigned t = 0; t < scene.mNumTextures; ++t) {
    out += sized(scene.mTextures[t]->mFilename.C_Str());
  }
  return out;
}

void restore_names(const aiScene& scene, std::string_view names) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m)
    scene.mMeshes[m]->mName.Set(std::string(take_sized(names)));
  for (unsigned t = 0; t < scene.mNumTextures; ++t) {
    scene.mTextures[t]->mFilename.Set(std::string(take_sized(names)));
  }
}

// Runs in the forked child: only assimp, which starts no threads, so the parent's other threads
// (TBB's, OpenCV's) are not missed. Leaves with _exit: no destructor or buffered output of the
// parent's runs twice.
[[noreturn]] void import_and_reply(int fd, const std::filesystem::path& path,
                                   const PrepareInChild& prepare) {
  std::signal(SIGINT, SIG_DFL);  // the parent's handlers remove its staging directories
  std::signal(SIGTERM, SIG_DFL);
  bool replied = false;
  try {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    Assimp::Importer importer;
    keep_only_importers_for(importer, ext);
    importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_USE_COLLADA_NAMES, true);  // names, not ids
    const aiScene* scene = importer.ReadFile(path.string(), aiProcess_ValidateDataStructure);
    if (scene == nullptr || scene->mRootNode == nullptr) {
      throw std::runtime_error(importer.GetErrorString());
    }
    scene = &prepare(importer, *scene);
    Assimp::Exporter exporter;
    const aiExportDataBlob* dump = exporter.ExportToBlob(scene, "assbin");
    if (dump == nullptr)
      throw std::runtime_error("cannot dump it: " + std::string(exporter.GetErrorString()));
    replied =
        write_all(fd, std::string_view(&kDumpFollows, 1)) &&
        write_all(fd, sized(std::string_view(static_cast<const char*>(dump->data), dump->size))) &&
        write_all(fd, names_assbin_leaves_out(*scene));
  } catch (const InputError& e) {
    replied = write_all(fd, std::string(1, kInputErrorFollows) + e.what());
  } catch (const std::exception& e) {
    replied = write_all(fd, std::string(1, kAssimpErrorFollows) + e.what());
  }
  ::_exit(replied ? 0 : 1);
}

// Why the child ended without a reply, for the error message.
std::string child_failure(int status) {
  if (WIFSIGNALED(status)) {
    return "its importer crashed (" + std::string(strsignal(WTERMSIG(status))) +
           "): the file is malformed";
  }
  return "its importer failed (exit status " +
         std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + "): the file is malformed";
}

}  // namespace

// When the importers for a file's extension refuse it, assimp tries every other importer on
// the content: a .gltf holding PLY text reached the PLY importer, which loops forever on a
// header without end_header. So a file is read by the importers of its extension only.
void keep_only_importers_for(Assimp::Importer& importer, const std::string& dotted_ext) {
  const std::string ext = dotted_ext.substr(1);
  std::vector<Assimp::BaseImporter*> others;
  for (std::size_t i = 0; i < importer.GetImporterCount(); ++i) {
    Assimp::BaseImporter* candidate = importer.GetImporter(i);
    std::set<std::string> extensions;
    candidate->GetExtensionList(extensions);
    if (extensions.count(ext) == 0) others.push_back(candidate);
  }
  for (Assimp::BaseImporter* other : others) {
    importer.UnregisterLoader(other);
    delete other;  // unregistering hands it back: assimp no longer deletes it
  }
}

const aiScene& import_in_child_process(Assimp::Importer& importer,
                                       const std::filesystem::path& path,
                                       const PrepareInChild& prepare) {
  const auto fail = [&](const std::string& what) -> InputError {
    return InputError("scene file " + path.string() + ": assimp cannot read it: " + what);
  };
  int pipe_fds[2];
  if (::pipe2(pipe_fds, O_CLOEXEC) != 0)
    throw fail("no pipe: " + std::string(std::strerror(errno)));
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(pipe_fds[0]);
    import_and_reply(pipe_fds[1], path, prepare);
  }
  ::close(pipe_fds[1]);
  if (child < 0) {
    ::close(pipe_fds[0]);
    throw fail("no process: " + std::string(std::strerror(errno)));
  }
  const std::string reply = read_all(pipe_fds[0]);
  ::close(pipe_fds[0]);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || reply.empty()) {
    throw fail(child_failure(status));
  }
  if (reply.front() == kInputErrorFollows) throw InputError(reply.substr(1));
  if (reply.front() == kAssimpErrorFollows) throw fail(reply.substr(1));
  try {
    std::string_view rest = std::string_view(reply).substr(1);
    const std::string_view dump = take_sized(rest);
    keep_only_importers_for(importer, ".assbin");
    const aiScene* scene = importer.ReadFileFromMemory(dump.data(), dump.size(), 0, "assbin");
    if (scene == nullptr) throw std::runtime_error(importer.GetErrorString());
    restore_names(*scene, rest);
    return *scene;
  } catch (const std::runtime_error& e) {
    throw fail("its import's reply cannot be read back: " + std::string(e.what()));
  }
}

}  // namespace zenea::scenes
