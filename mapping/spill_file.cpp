#include "mapping/spill_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "sensor_model/errors.hpp"

namespace zenea::mapping {

SpillFile::SpillFile(const std::filesystem::path& directory, const std::string& what)
    : directory_(directory), what_(what) {
  fd_ = ::open(directory.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd_ >= 0) return;
  // No O_TMPFILE on this file system: a named file, removed at once.
  const auto path = directory / (".spill-" + std::to_string(::getpid()));
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd_ < 0) throw InputError(name() + ": cannot create (" + std::strerror(errno) + ")");
  ::unlink(path.c_str());
}

SpillFile::~SpillFile() {
  if (fd_ >= 0) ::close(fd_);
}

SpillFile::SpillFile(SpillFile&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      end_(other.end_),
      directory_(std::move(other.directory_)),
      what_(std::move(other.what_)) {}

SpillFile& SpillFile::operator=(SpillFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    end_ = other.end_;
    directory_ = std::move(other.directory_);
    what_ = std::move(other.what_);
  }
  return *this;
}

std::string SpillFile::name() const { return (directory_ / ("(" + what_ + ")")).string(); }

std::uint64_t SpillFile::append(const void* data, std::size_t bytes) {
  const std::uint64_t offset = end_;
  write_at(offset, data, bytes);
  return offset;
}

void SpillFile::write_at(std::uint64_t offset, const void* data, std::size_t bytes) {
  const auto* from = static_cast<const char*>(data);
  for (std::size_t done = 0; done < bytes;) {
    const ssize_t n = ::pwrite(fd_, from + done, bytes - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw InputError(name() + ": write failed (disk full?)");
    done += std::size_t(n);
  }
  end_ = std::max(end_, offset + bytes);
}

void SpillFile::read_at(std::uint64_t offset, void* out, std::size_t bytes) const {
  auto* to = static_cast<char*>(out);
  for (std::size_t done = 0; done < bytes;) {
    const ssize_t n = ::pread(fd_, to + done, bytes - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw InputError(name() + ": read failed (" + (n < 0 ? std::strerror(errno) : "cut short") +
                       ")");
    done += std::size_t(n);
  }
}

}  // namespace zenea::mapping
