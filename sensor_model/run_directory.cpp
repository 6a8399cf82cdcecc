#include "sensor_model/run_directory.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <xxhash.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

namespace fs = std::filesystem;

// The absolute, normalised form of a directory path ("run/", "./run" and "run" alike).
fs::path normalised(const fs::path& directory) {
  fs::path path = fs::weakly_canonical(fs::absolute(directory)).lexically_normal();
  if (path.filename().empty()) path = path.parent_path();
  return path;
}

// Beside the directory, so that it outlives the directory's replacement: .NAME.lock.
fs::path lock_path_of(const fs::path& directory) {
  return directory.parent_path() /
         std::string(".").append(directory.filename().string()).append(".lock");
}

// Appended piece by piece: GCC 12 warns on `"literal" + std::string` (its bug 105329).
std::string staging_prefix(const fs::path& directory) {
  return std::string(".").append(directory.filename().string()).append(".staging-");
}

std::string errno_message(const std::string& what) {
  return what + " (" + std::strerror(errno) + ")";
}

// The pid a writer stored in the lock file ("" when unreadable).
std::string lock_holder(int fd) {
  std::array<char, 32> text{};
  const ssize_t n = ::pread(fd, text.data(), text.size() - 1, 0);
  return n > 0 ? std::string(text.data(), static_cast<std::size_t>(n)) : std::string();
}

std::uint64_t tree_bytes(const fs::path& root) {
  std::uint64_t bytes = 0;
  std::error_code error;
  for (auto it = fs::recursive_directory_iterator(root, error);
       !error && it != fs::recursive_directory_iterator(); it.increment(error))
    if (it->is_regular_file(error)) bytes += it->file_size(error);
  return bytes;
}

bool is_empty_directory(const fs::path& directory) {
  return fs::is_directory(directory) &&
         fs::directory_iterator(directory) == fs::directory_iterator();
}

std::optional<nlohmann::json> read_manifest(const fs::path& directory) {
  std::ifstream in(directory / kManifestName, std::ios::binary);
  if (!in) return std::nullopt;
  nlohmann::json manifest = nlohmann::json::parse(in, nullptr, false);
  if (manifest.is_discarded() || !manifest.is_object() || !manifest.contains("files") ||
      !manifest["files"].is_array())
    return std::nullopt;
  return manifest;
}

// A directory zenea wrote: it has a manifest, or (written before manifests) a map's
// summary.json or an evaluation's report.json.
bool is_zenea_output(const fs::path& directory) {
  return read_manifest(directory) || fs::is_regular_file(directory / "summary.json") ||
         fs::is_regular_file(directory / "report.json");
}

// A manifest's file name: relative, inside the directory.
fs::path listed_path(const fs::path& directory, const std::string& name) {
  const fs::path relative = fs::path(name).lexically_normal();
  if (name.empty() || relative.is_absolute() || *relative.begin() == "..")
    throw InputError((directory / kManifestName).string() + ": lists '" + name +
                     "', a path outside its directory");
  return directory / relative;
}

void verify_entry(const fs::path& directory, const nlohmann::json& entry) {
  if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string() ||
      !entry.contains("bytes") || !entry["bytes"].is_number_unsigned())
    throw InputError((directory / kManifestName).string() + ": a file entry without name or bytes");
  const fs::path path = listed_path(directory, entry["name"].get<std::string>());
  std::error_code error;
  if (!fs::is_regular_file(path, error))
    throw InputError(path.string() + ": missing, but " + kManifestName +
                     " lists it (the run directory is incomplete)");
  const std::uint64_t bytes = fs::file_size(path, error);
  const auto listed_bytes = entry["bytes"].get<std::uint64_t>();
  if (bytes != listed_bytes)
    throw InputError(path.string() + ": " + std::to_string(bytes) + " bytes, " + kManifestName +
                     " says " + std::to_string(listed_bytes) +
                     " (changed or cut since its run wrote it)");
  if (!entry.contains("xxh3_64")) return;  // manifests from before checksums: sizes only
  const std::string listed =
      entry["xxh3_64"].is_string() ? entry["xxh3_64"].get<std::string>() : "";
  const std::string actual = checksum_hex(file_checksum(path));
  if (actual != listed)
    throw InputError(path.string() + ": checksum " + actual + ", " + kManifestName + " says " +
                     listed + " (changed since its run wrote it)");
}

}  // namespace

std::uint64_t file_checksum(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(errno_message(path.string() + ": cannot open for reading"));
  const std::unique_ptr<XXH3_state_t, decltype(&XXH3_freeState)> state(XXH3_createState(),
                                                                       &XXH3_freeState);
  XXH3_64bits_reset(state.get());
  std::vector<char> buffer(1 << 20);
  for (;;) {
    const ssize_t n = ::read(fd, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string message = errno_message(path.string() + ": read failed");
      ::close(fd);
      throw InputError(message);
    }
    if (n == 0) break;
    XXH3_64bits_update(state.get(), buffer.data(), static_cast<std::size_t>(n));
  }
  ::close(fd);
  return XXH3_64bits_digest(state.get());
}

std::string checksum_hex(std::uint64_t checksum) {
  std::array<char, 17> text{};
  std::snprintf(text.data(), text.size(), "%016llx", static_cast<unsigned long long>(checksum));
  return text.data();
}

namespace detail {

DirectoryLock::DirectoryLock(const fs::path& directory, Mode mode) {
  if (directory == directory.root_path()) return;  // never written (OutputDirectory refuses it)
  const fs::path lock = lock_path_of(directory);
  fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    if (mode == Mode::kShared) return;  // not writable: no zenea process writes there either
    throw InputError(errno_message(lock.string() + ": cannot create the lock"));
  }
  if (::flock(fd_, (mode == Mode::kExclusive ? LOCK_EX : LOCK_SH) | LOCK_NB) != 0) {
    const std::string holder = lock_holder(fd_);
    ::close(fd_);
    fd_ = -1;
    throw InputError(directory.string() + ": another zenea process" +
                     (holder.empty() ? "" : " (pid " + holder + ")") + " is " +
                     (mode == Mode::kExclusive ? "writing or reading" : "writing") +
                     " this directory now (lock " + lock.string() +
                     "); wait for it to end or use another directory");
  }
  if (mode == Mode::kExclusive) {
    // The pid is for other processes' messages only: the lock holds without it.
    const std::string pid = std::to_string(::getpid());
    [[maybe_unused]] const bool stored =
        ::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) > 0;
  }
}

DirectoryLock::~DirectoryLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace detail

namespace {

fs::path checked_output_path(const fs::path& directory) {
  fs::path path = normalised(directory);
  if (path == path.root_path()) throw InputError(path.string() + ": cannot write into the root");
  std::error_code error;
  fs::create_directories(path.parent_path(), error);
  if (error)
    throw InputError(path.string() + ": cannot create its parent directory (" + error.message() +
                     ")");
  return path;
}

}  // namespace

OutputDirectory::OutputDirectory(const fs::path& directory, bool replace)
    : path_(checked_output_path(directory)), lock_(path_, detail::DirectoryLock::Mode::kExclusive) {
  std::error_code error;
  // Holding the lock, every staging directory of this output is an interrupted run's.
  const std::string prefix = staging_prefix(path_);
  for (const auto& entry : fs::directory_iterator(path_.parent_path(), error)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::uint64_t bytes = tree_bytes(entry.path());
    fs::remove_all(entry.path(), error);
    notices_.push_back("removed " + entry.path().string() + " (" + std::to_string(bytes) +
                       " bytes), left by an interrupted run into " + path_.string());
  }

  if (fs::exists(path_) && !fs::is_directory(path_))
    throw InputError(path_.string() + ": exists and is not a directory");
  if (fs::exists(path_) && !is_empty_directory(path_)) {
    if (!replace)
      throw InputError(path_.string() +
                       ": holds the files of an earlier run; pass --force to replace the "
                       "directory as a whole, or write elsewhere");
    if (!is_zenea_output(path_))
      throw InputError(path_.string() + ": not a directory zenea wrote (no " + kManifestName +
                       "), so --force does not replace it; move it away yourself");
  }
  staging_ = path_.parent_path() / (prefix + std::to_string(::getpid()));
  fs::create_directory(staging_, error);
  if (error)
    throw InputError(staging_.string() + ": cannot create the staging directory (" +
                     error.message() + ")");
}

OutputDirectory::~OutputDirectory() {
  std::error_code ignored;
  if (!committed_ && !staging_.empty()) fs::remove_all(staging_, ignored);
}

std::vector<ManifestFile> OutputDirectory::commit(nlohmann::json manifest) {
  if (committed_) throw InputError(path_.string() + ": committed twice");
  std::vector<ManifestFile> files;
  for (const auto& entry : fs::recursive_directory_iterator(staging_)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().lexically_relative(staging_).generic_string();
    if (name == kManifestName) continue;
    files.push_back({name, entry.file_size(), file_checksum(entry.path())});
  }
  std::sort(files.begin(), files.end(),
            [](const ManifestFile& a, const ManifestFile& b) { return a.name < b.name; });
  auto& listed = manifest["files"] = nlohmann::json::array();
  for (const auto& file : files)
    listed.push_back(
        {{"name", file.name}, {"bytes", file.bytes}, {"xxh3_64", checksum_hex(file.xxh3_64)}});
  const std::string text = manifest.dump(2) + "\n";
  write_file_atomically(staging_ / kManifestName, [&](std::ostream& out) { out << text; });

  // Into place in one step: an existing directory is exchanged with the staging one (Linux
  // renameat2), then removed; where the file system cannot exchange, it is moved aside first.
  std::error_code error;
  if (!fs::exists(path_)) {
    fs::rename(staging_, path_, error);
    if (error)
      throw InputError(path_.string() + ": cannot rename the staging directory into place (" +
                       error.message() + ")");
  } else if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, path_.c_str(), RENAME_EXCHANGE) !=
             0) {
    if (errno != EINVAL && errno != ENOSYS)
      throw InputError(errno_message(path_.string() + ": cannot exchange it with its staging "
                                                      "directory"));
    const fs::path aside =
        path_.parent_path() / (staging_prefix(path_) + "old-" + std::to_string(::getpid()));
    fs::rename(path_, aside, error);
    if (!error) fs::rename(staging_, path_, error);
    if (error)
      throw InputError(path_.string() + ": cannot rename the staging directory into place (" +
                       error.message() + ")");
    staging_ = aside;
  }
  committed_ = true;
  fs::remove_all(staging_, error);  // the older run (or an empty directory); a failure is
                                    // cleaned by the next run
  return files;
}

DirectoryReadLock::DirectoryReadLock(const fs::path& directory)
    : lock_(normalised(directory), detail::DirectoryLock::Mode::kShared) {}

nlohmann::json verify_manifest(const fs::path& directory) {
  const fs::path path = directory / kManifestName;
  if (!fs::is_regular_file(path))
    throw InputError(path.string() + ": missing: not a complete zenea run directory");
  std::ifstream in(path, std::ios::binary);
  nlohmann::json manifest = nlohmann::json::parse(in, nullptr, false);
  if (manifest.is_discarded() || !manifest.is_object() || !manifest.contains("files") ||
      !manifest["files"].is_array())
    throw InputError(path.string() + ": not a zenea manifest (JSON with a \"files\" list)");
  for (const auto& entry : manifest["files"]) verify_entry(directory, entry);
  return manifest;
}

std::vector<std::string> remove_listed_files(
    const fs::path& directory, const std::function<bool(const std::string&)>& remove) {
  const fs::path path = normalised(directory);
  const detail::DirectoryLock lock(path, detail::DirectoryLock::Mode::kExclusive);
  nlohmann::json manifest = verify_manifest(path);
  nlohmann::json kept = nlohmann::json::array();
  auto& removed = manifest["removed"];
  if (!removed.is_array()) removed = nlohmann::json::array();
  std::vector<std::string> names;
  for (const auto& entry : manifest["files"]) {
    const auto name = entry["name"].get<std::string>();
    if (!remove(name)) {
      kept.push_back(entry);
      continue;
    }
    removed.push_back(entry);
    names.push_back(name);
  }
  manifest["files"] = std::move(kept);
  // The manifest first: a crash in between leaves files it no longer lists, never the reverse.
  const std::string text = manifest.dump(2) + "\n";
  write_file_atomically(path / kManifestName, [&](std::ostream& out) { out << text; });
  for (const auto& name : names) fs::remove(listed_path(path, name));
  return names;
}

void verify_listed_file(const fs::path& file) {
  const fs::path directory = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  const auto manifest = read_manifest(directory);
  if (!manifest) return;
  const std::string name = file.filename().string();
  for (const auto& entry : (*manifest)["files"])
    if (entry.is_object() && entry.value("name", std::string()) == name)
      verify_entry(directory, entry);
}

void require_outside(const fs::path& output_directory, const fs::path& input,
                     const std::string& what) {
  const fs::path output = normalised(output_directory);
  const fs::path inside = normalised(input);
  if (std::mismatch(output.begin(), output.end(), inside.begin(), inside.end()).first ==
      output.end())
    throw InputError(output.string() + ": the output directory holds " + what + " " +
                     inside.string() + ", which writing it would replace; write elsewhere");
}

}  // namespace zenea::sensor
