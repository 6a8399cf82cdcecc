#pragma once
// Output files appear complete or not at all: write to "<path>.tmp-<pid>", then rename.

#include <filesystem>
#include <functional>
#include <ostream>

namespace zenea::sensor {

/// Calls `write` with a binary stream to a temporary file beside `path`, then renames it into
/// place. On any exception the temporary is removed and the exception propagates; throws
/// InputError naming the path if it cannot be opened or written.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write);

}  // namespace zenea::sensor
