#pragma once
// SIGINT and SIGTERM stop a command at its next progress step (ProgressBar::update), not at
// once: the command then unwinds, its temporaries and staging directory are removed, no output
// directory changes, and zenea exits with 130 (docs/run-directories.md). A second signal ends
// the process at once; the next run into the same directory removes what it left.

#include <stdexcept>

namespace zenea::cli {

/// Thrown where a command notices the signal; main() turns it into exit status 130.
class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(int signal);
  int signal() const { return signal_; }

 private:
  int signal_;
};

/// Installs the SIGINT and SIGTERM handlers (once, in main()).
void install_interruption_handlers();

/// Throws Interrupted if SIGINT or SIGTERM has arrived.
void throw_if_interrupted();

}  // namespace zenea::cli
