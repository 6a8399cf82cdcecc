#include "tools/progress.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace zenea::cli {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

TEST(ProgressBar, CountsUnitsOfAKnownTotal) {
  ProgressBar bar("map", "scans");
  bar.update(3, 12);
  EXPECT_THAT(bar.line(), StartsWith("map [#######.......................]  25% 3/12 scans "));
}

TEST(ProgressBar, CountsUnitsBesideAFractionMeasuredOtherwise) {
  ProgressBar bar("map", "revolutions");
  bar.update_fraction(0.5, 41);
  EXPECT_THAT(bar.line(), HasSubstr("]  50% 41 revolutions "));
}

TEST(ProgressBar, SecondsWithTheirDecimals) {
  ProgressBar bar("drive", "s", 1);
  bar.update(2.5, 10);
  EXPECT_THAT(bar.line(), HasSubstr("]  25% 2.5/10.0 s "));
}

TEST(ProgressBar, FinishingEarlyShowsTheCountReached) {
  ProgressBar bar("map", "scans");
  bar.update(2, 6);
  bar.finish();  // e.g. --max-revolutions 2
  EXPECT_THAT(bar.line(), HasSubstr("]  33% 2/6 scans "));
}

TEST(ProgressBar, WithoutAUnitOnlyTheFraction) {
  ProgressBar bar("mapping (paper)", "");
  bar.update_fraction(0.2);
  EXPECT_THAT(bar.line(), testing::MatchesRegex(R"(mapping \(paper\) \[#+\.+\]  20% [0-9.]+s)"));
}

}  // namespace
}  // namespace zenea::cli
