#pragma once
// A terminal progress bar for long commands, on stderr; silent when stderr is not a terminal
// (CI logs), except for the final line.

#include <chrono>
#include <cstddef>
#include <string>

namespace zenea::cli {

class ProgressBar {
 public:
  ProgressBar(std::string label, std::size_t total);
  ~ProgressBar();
  void update(std::size_t done);  // cheap: redraws at most every 100 ms
  void finish();

 private:
  void draw(std::size_t done);
  std::string label_;
  std::size_t total_;
  bool interactive_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace zenea::cli
