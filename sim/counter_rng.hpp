#pragma once
// Counter-based random numbers: every draw is a pure function of (seed, revolution, firing,
// laser, stream), so simulated bytes do not depend on thread count or scheduling.

#include <cstdint>

namespace zenea::sim {

struct RandomKey {
  std::uint64_t seed = 0;
  std::uint64_t revolution = 0;
  std::uint64_t firing = 0;
  std::uint32_t laser = 0;
  std::uint32_t stream = 0;  // which quantity: range noise, dropout, sub-ray jitter, ...
};

/// 64 random bits for `key`: SplitMix64 finaliser rounds over the key words (a keyed hash, not a
/// sequence), which passes BigCrush when used as a counter-based generator.
std::uint64_t random_bits(const RandomKey& key);
/// Uniform in [0, 1).
double random_uniform(const RandomKey& key);
/// Standard normal, Box-Muller over two independent uniforms derived from `key`.
double random_gaussian(const RandomKey& key);

}  // namespace zenea::sim
