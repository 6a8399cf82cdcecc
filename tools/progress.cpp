#include "tools/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "tools/interruption.hpp"

namespace zenea::cli {

ProgressBar::ProgressBar(std::string label, std::string unit, int decimals)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      decimals_(decimals),
      interactive_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

ProgressBar::~ProgressBar() {
  if (!finished_ && interactive_) std::fputs("\n", stderr);
}

void ProgressBar::update(double done, double total) {
  done_ = done;
  total_ = total;
  fraction_ = total > 0 ? done / total : 1.0;
  maybe_draw();
}

void ProgressBar::update_fraction(double fraction, double done) {
  done_ = done;
  fraction_ = fraction;
  maybe_draw();
}

void ProgressBar::maybe_draw() {
  throw_if_interrupted();
  if (!interactive_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100) && fraction_ < 1.0) return;
  last_draw_ = now;
  draw();
}

void ProgressBar::finish() {
  if (finished_) return;
  finished_ = true;
  if (unit_.empty()) fraction_ = 1.0;  // nothing counted: finished is done
  draw();
  std::fputs("\n", stderr);
}

std::string ProgressBar::line() const {
  constexpr int kWidth = 30;
  const double fraction = std::clamp(fraction_, 0.0, 1.0);
  std::string bar(static_cast<std::size_t>(fraction * kWidth), '#');
  bar.resize(kWidth, '.');
  char count[96] = "";  // no unit: nothing counted
  if (!unit_.empty() && total_) {
    std::snprintf(count, sizeof count, " %.*f/%.*f %s", decimals_, done_, decimals_, *total_,
                  unit_.c_str());
  } else if (!unit_.empty()) {
    std::snprintf(count, sizeof count, " %.*f %s", decimals_, done_, unit_.c_str());
  }
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  char text[256];
  std::snprintf(text, sizeof text, "%s [%s] %3.0f%%%s %.1fs", label_.c_str(), bar.c_str(),
                fraction * 100.0, count, elapsed_s);
  return text;
}

void ProgressBar::draw() {
  // Trailing spaces clear what a longer previous line left.
  std::fprintf(stderr, "\r%s   ", line().c_str());
  std::fflush(stderr);
}

}  // namespace zenea::cli
