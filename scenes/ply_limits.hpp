#pragma once
// Limits before allocation for PLY meshes, checked before assimp reads them. Debian's assimp 5.2
// trusts a PLY file: its header parser reads on for ever past the end of a file without
// end_header (a 162-byte one found by scene_fuzz), it loops over every instance a header
// announces whether or not the file holds it (4 billion of them in a 100-byte file) and it sizes
// a list by its count before reading the items (4 billion items: 32 GB). check_ply_limits reads
// the file once as assimp would, without keeping it, and refuses a header that does not end or
// counts that the bytes after it cannot hold.

#include <filesystem>

namespace zenea::scenes {

/// Throws InputError naming the file and what is wrong when `path` is a PLY file (its first
/// line is "ply") whose header is malformed, or whose body cannot hold what its header
/// announces: an element's instances (ASCII: one line each; binary: their bytes) or a list's
/// items. Any other file passes unread beyond its first line.
void check_ply_limits(const std::filesystem::path& path);

}  // namespace zenea::scenes
