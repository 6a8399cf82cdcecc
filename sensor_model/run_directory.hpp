#pragma once
// An output directory written as one transaction (docs/run-directories.md). Every file of a run
// is written into a staging directory beside the output; commit() lists them all, with their
// sizes and XXH3-64 checksums, in manifest.json (written last), then renames the staging
// directory into place, replacing an older run's directory as a whole. Until then the output
// path holds the older run untouched, or nothing. A lock file beside the directory keeps a
// second zenea process out while one writes (or reads) it; whatever a killed run left beside it
// is removed, and said, by the next run into the same directory.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace zenea::sensor {

inline constexpr const char* kManifestName = "manifest.json";

/// One file of a manifest: its path relative to the directory ('/'-separated), size, checksum.
struct ManifestFile {
  std::string name;
  std::uint64_t bytes = 0;
  std::uint64_t xxh3_64 = 0;
};

/// The XXH3-64 checksum of a file's bytes (xxHash); throws InputError naming it if unreadable.
std::uint64_t file_checksum(const std::filesystem::path& path);
/// 16 lower-case hex digits, as manifests write checksums.
std::string checksum_hex(std::uint64_t checksum);

namespace detail {
/// flock(2) on `directory`'s lock file, released when destroyed. Exclusive: throws InputError
/// if any other hold exists. Shared: throws if an exclusive one exists; holds nothing where the
/// lock file cannot be created.
class DirectoryLock {
 public:
  enum class Mode { kExclusive, kShared };
  DirectoryLock(const std::filesystem::path& directory, Mode mode);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};
}  // namespace detail

class OutputDirectory {
 public:
  /// Takes the directory's lock (InputError if another zenea process holds it), removes the
  /// staging directories of interrupted runs (notices() says which), and refuses an existing,
  /// non-empty `directory` unless `replace` (--force) is set; even then only one that holds a
  /// zenea manifest. Creates the parent directories and the staging directory.
  OutputDirectory(const std::filesystem::path& directory, bool replace);
  /// Without commit(): the staging directory and everything in it are removed.
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  /// The final directory (absolute).
  const std::filesystem::path& path() const { return path_; }
  /// Where the run writes its files until commit().
  const std::filesystem::path& staging() const { return staging_; }
  /// What was cleaned up on opening (one line each, for the user).
  const std::vector<std::string>& notices() const { return notices_; }

  /// Lists every file under staging() in `manifest["files"]`, writes `manifest` as
  /// staging()/manifest.json and renames staging() into place. Returns the files listed.
  std::vector<ManifestFile> commit(nlohmann::json manifest);

 private:
  std::filesystem::path path_, staging_;
  detail::DirectoryLock lock_;
  bool committed_ = false;
  std::vector<std::string> notices_;
};

/// A shared hold on a directory being read (zenea map, zenea eval): no OutputDirectory can
/// replace it meanwhile. Throws InputError if one is writing it now. A directory whose parent
/// is not writable (a read-only data set) cannot be written by zenea either and is not locked.
class DirectoryReadLock {
 public:
  explicit DirectoryReadLock(const std::filesystem::path& directory);

 private:
  detail::DirectoryLock lock_;
};

/// Checks every file `directory`'s manifest lists (present, its size, its checksum); throws
/// InputError naming the first that differs or is missing. Returns the manifest.
nlohmann::json verify_manifest(const std::filesystem::path& directory);

/// Removes the files of a zenea directory that `remove` selects by their manifest name (a
/// finished sweep job dropping its run's capture and truth) and rewrites the manifest to list
/// what is left, the removed files under "removed" with the size and checksum they had: the
/// directory then passes verify_manifest() and says what was taken out. Holds the directory's
/// lock meanwhile. Throws InputError if it has no manifest or a listed file is not as listed.
/// Returns the names removed.
std::vector<std::string> remove_listed_files(const std::filesystem::path& directory,
                                             const std::function<bool(const std::string&)>& remove);

/// If `file` lies in a directory whose zenea manifest lists it, checks its size and checksum
/// (InputError naming it when they differ); a file of no zenea directory passes.
void verify_listed_file(const std::filesystem::path& file);

/// Throws InputError unless `input` lies outside `output_directory` (an output must never
/// replace, or be read back as, its own input). `what` names the input in the message.
void require_outside(const std::filesystem::path& output_directory,
                     const std::filesystem::path& input, const std::string& what);

}  // namespace zenea::sensor
