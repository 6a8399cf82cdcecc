#pragma once
// The project's exception types. Bad input from outside the program (files, packets, options)
// throws one of these; the message names the file, the offset or field, and what was expected.

#include <stdexcept>
#include <string>

namespace zenea {

/// A file or stream that is not what it claims to be (truncated pcap, broken calibration, ...).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A configuration value outside its allowed range; the message names the field and the range.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The check of a Config::validate(): throws ConfigError("<field>: must be <range>") unless `ok`.
inline void require_config(bool ok, const std::string& field, const std::string& range) {
  if (!ok) throw ConfigError(field + ": must be " + range);
}

}  // namespace zenea
