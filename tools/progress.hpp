#pragma once
// A terminal progress bar for long commands, on stderr; silent when stderr is not a terminal
// (CI logs), except for the final line. It counts what the command works through (revolutions,
// packets, simulated seconds), of a known total, or beside a fraction measured otherwise (the
// bytes of a capture read so far, when its revolutions are not known in advance).

#include <chrono>
#include <optional>
#include <string>

namespace zenea::cli {

class ProgressBar {
 public:
  /// `unit`: what is counted, e.g. "revolutions"; `decimals` of the count shown (0 for counts).
  ProgressBar(std::string label, std::string unit, int decimals = 0);
  ~ProgressBar();
  /// `done` of `total` units. Cheap: redraws at most every 100 ms. Where a command stops on
  /// SIGINT/SIGTERM: both updates throw Interrupted (tools/interruption.hpp) once one arrived.
  void update(double done, double total);
  /// `done` units so far, with `fraction` of the work done by another measure (no unit: only
  /// the fraction is shown).
  void update_fraction(double fraction, double done = 0.0);
  /// The final line: the count the last update reached (a stage that counts nothing: 100 %),
  /// and the time taken.
  void finish();
  /// What the bar shows now, e.g. "map [#####.....]  50% 12 revolutions 3.1s".
  std::string line() const;

 private:
  void maybe_draw();
  void draw();
  std::string label_, unit_;
  int decimals_;
  double done_ = 0.0, fraction_ = 0.0;
  std::optional<double> total_;
  bool interactive_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace zenea::cli
