#pragma once
// A scratch file for what the mapper moves out of memory (the 3D map's voxel tiles, the 2D
// canvas's tiles): unnamed (O_TMPFILE) in a given directory, else named and removed at once,
// so nothing is left behind whatever ends the process. Errors name the file as `what` in that
// directory and say what failed (a full disk: "write failed (disk full?)").

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace zenea::mapping {

class SpillFile {
 public:
  SpillFile() = default;  // closed: open() before use
  SpillFile(const std::filesystem::path& directory, const std::string& what);
  ~SpillFile();
  SpillFile(SpillFile&& other) noexcept;
  SpillFile& operator=(SpillFile&& other) noexcept;
  SpillFile(const SpillFile&) = delete;
  SpillFile& operator=(const SpillFile&) = delete;

  bool is_open() const { return fd_ >= 0; }
  /// Writes `bytes` at the end of the file; returns where.
  std::uint64_t append(const void* data, std::size_t bytes);
  /// Writes `bytes` at `offset` (over what was there).
  void write_at(std::uint64_t offset, const void* data, std::size_t bytes);
  /// Reads `bytes` from `offset`; throws InputError if the file ends before.
  void read_at(std::uint64_t offset, void* out, std::size_t bytes) const;
  std::uint64_t size() const { return end_; }

 private:
  std::string name() const;

  int fd_ = -1;
  std::uint64_t end_ = 0;
  std::filesystem::path directory_;
  std::string what_;
};

}  // namespace zenea::mapping
