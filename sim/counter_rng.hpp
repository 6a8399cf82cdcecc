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
/// Standard normal: the inverse normal CDF (Wichura, AS 241, Appl. Statist. 37(3) 1988,
/// relative error ~1e-16) of one uniform in (0, 1) derived from `key`.
double random_gaussian(const RandomKey& key);

/// The same draws with the (seed, revolution, firing) words absorbed once for all lasers of a
/// firing: FiringRandom(key).bits(laser, stream) == random_bits(key with that laser, stream).
class FiringRandom {
 public:
  explicit FiringRandom(const RandomKey& key);  // key.laser and key.stream are ignored
  std::uint64_t bits(std::uint32_t laser, std::uint32_t stream) const;
  double uniform(std::uint32_t laser, std::uint32_t stream) const;
  double gaussian(std::uint32_t laser, std::uint32_t stream) const;

 private:
  std::uint64_t state_ = 0;
};

/// Inverse of the standard normal CDF for p in (0, 1) (AS 241, PPND16).
double inverse_normal_cdf(double p);

}  // namespace zenea::sim
