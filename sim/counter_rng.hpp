#pragma once
// Counter-based random numbers: every draw is a pure function of (seed, revolution, firing,
// laser, stream), so simulated bytes do not depend on thread count or scheduling.

#include <cstdint>
#include <span>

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

/// Inverse of the standard normal CDF for p in (0, 1) (AS 241, PPND16).
double inverse_normal_cdf(double p);
/// inverse_normal_cdf() of every p, into out (as long as p), with the same values: the central
/// region's rational function 16 draws at a time (the draws' independent chains in vector lanes),
/// the tails one at a time.
void inverse_normal_cdf(std::span<const double> p, std::span<double> out);

/// The hash's steps, inline for the simulator's per-pulse draws.
namespace random_detail {
inline std::uint64_t mix(std::uint64_t z) {  // SplitMix64 finaliser (Steele, Lea, Flood 2014)
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
inline std::uint64_t absorb(std::uint64_t state, std::uint64_t word) {
  return mix(state + 0x9e3779b97f4a7c15ULL + word);
}
inline double uniform_of(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }
// Open interval (0, 1): the 53-bit grid shifted by half a step, so the quantile stays finite.
inline double open_uniform_of(std::uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}
}  // namespace random_detail

/// The same draws with the (seed, revolution, firing) words absorbed once for all lasers of a
/// firing: FiringRandom(key).bits(laser, stream) == random_bits(key with that laser, stream).
class FiringRandom {
 public:
  FiringRandom() = default;                     // state 0, until assigned
  explicit FiringRandom(const RandomKey& key);  // key.laser and key.stream are ignored
  std::uint64_t bits(std::uint32_t laser, std::uint32_t stream) const {
    return random_detail::absorb(state_, (static_cast<std::uint64_t>(laser) << 32) | stream);
  }
  double uniform(std::uint32_t laser, std::uint32_t stream) const {
    return random_detail::uniform_of(bits(laser, stream));
  }
  double gaussian(std::uint32_t laser, std::uint32_t stream) const {
    return inverse_normal_cdf(random_detail::open_uniform_of(bits(laser, stream)));
  }

 private:
  std::uint64_t state_ = 0;
};

}  // namespace zenea::sim
