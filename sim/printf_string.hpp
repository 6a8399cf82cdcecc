#pragma once
// printf-style formatting into a std::string, for messages with fixed-precision numbers
// (Debian's GCC 12 has no std::format).

#include <cstdio>
#include <string>

namespace zenea::sim {

/// `pattern` with `values` as std::snprintf formats them, cut at 600 characters.
inline std::string printf_string(const char* pattern, auto... values) {
  char text[600];
  std::snprintf(text, sizeof text, pattern, values...);
  return text;
}

}  // namespace zenea::sim
