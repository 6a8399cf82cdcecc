#include "sim/counter_rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace zenea::sim {
namespace {

TEST(CounterRng, InverseNormalCdfAtKnownQuantiles) {
  // Standard normal quantiles (Abramowitz & Stegun table 26.5; 1e-12 tail to 7 digits).
  EXPECT_DOUBLE_EQ(inverse_normal_cdf(0.5), 0.0);
  EXPECT_NEAR(inverse_normal_cdf(0.975), 1.959963984540054, 1e-14);
  EXPECT_NEAR(inverse_normal_cdf(0.841344746068543), 1.0, 1e-12);
  EXPECT_NEAR(inverse_normal_cdf(0.99865010196837), 3.0, 1e-10);  // beyond the central region
  EXPECT_NEAR(inverse_normal_cdf(1e-12), -7.034483825, 1e-8);     // p < exp(-25): third region
  EXPECT_DOUBLE_EQ(inverse_normal_cdf(0.2), -inverse_normal_cdf(0.8));
}

// The simulator draws a window's noise 16 at a time: the same values as one at a time, in the
// central region, at its bounds and in both tails, for a count that is not a multiple of 16.
TEST(CounterRng, InverseNormalCdfOfASpanIsTheScalarOneDrawByDraw) {
  std::vector<double> p;
  for (int i = 0; i < 1000; ++i)
    p.push_back(random_uniform({3, 0, static_cast<std::uint64_t>(i), 0, 0}));
  for (const double edge : {0.075, 0.925, 0.5 - 0.425, 0.5 + 0.425, 1e-300, 1e-12, 1 - 1e-12, 0.5})
    p.insert(p.begin() + 37, edge);
  p.resize(p.size() - 3);  // 1005 draws
  std::vector<double> out(p.size(), 0.0);
  inverse_normal_cdf(p, out);
  for (std::size_t i = 0; i < p.size(); ++i)
    ASSERT_EQ(out[i], inverse_normal_cdf(p[i])) << "draw " << i << ", p = " << p[i];
}

TEST(CounterRng, FiringRandomIsTheSameDrawAsTheFullKey) {
  const RandomKey firing{7, 1u << 30, 123456, 0, 0};
  const FiringRandom random(firing);
  for (std::uint32_t laser = 0; laser < 64; ++laser)
    for (std::uint32_t stream : {0u, 1u, 17u}) {
      RandomKey key = firing;
      key.laser = laser;
      key.stream = stream;
      ASSERT_EQ(random.bits(laser, stream), random_bits(key));
      ASSERT_EQ(random.uniform(laser, stream), random_uniform(key));
      ASSERT_EQ(random.gaussian(laser, stream), random_gaussian(key));
    }
}

TEST(CounterRng, GaussianDrawsHaveTheStandardNormalMoments) {
  double sum = 0, sum2 = 0, within3 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = random_gaussian({1, 0, static_cast<std::uint64_t>(i), 5, 0});
    sum += x;
    sum2 += x * x;
    within3 += std::abs(x) <= 3.0;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);              // 4.5 standard errors
  EXPECT_NEAR(sum2 / n, 1.0, 0.015);            // sd of the mean of x^2: sqrt(2/n) = 0.0032
  EXPECT_NEAR(within3 / n, 0.9973002, 0.0006);  // sd sqrt(p(1-p)/n) = 0.00012
}

}  // namespace
}  // namespace zenea::sim
