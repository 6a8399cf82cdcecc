#include "sensor_model/atomic_file.hpp"

#include <unistd.h>

#include <fstream>

#include "sensor_model/errors.hpp"

namespace zenea::sensor {

void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write) {
  std::error_code error;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), error);
  if (error)
    throw InputError(path.string() + ": cannot create its directory (" + error.message() + ")");
  const auto temporary = std::filesystem::path(path.string() + ".tmp-" + std::to_string(getpid()));
  try {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path.string() + ": cannot open for writing");
    write(out);
    out.flush();
    if (!out) throw InputError(path.string() + ": write failed (disk full?)");
    out.close();
    std::filesystem::rename(temporary, path);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
}

}  // namespace zenea::sensor
