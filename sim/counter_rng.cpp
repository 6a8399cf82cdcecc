#include "sim/counter_rng.hpp"

#include <cmath>
#include <numbers>

namespace zenea::sim {

namespace {

std::uint64_t mix(std::uint64_t z) {  // SplitMix64 finaliser (Steele, Lea, Flood 2014)
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t absorb(std::uint64_t state, std::uint64_t word) {
  return mix(state + 0x9e3779b97f4a7c15ULL + word);
}

}  // namespace

std::uint64_t random_bits(const RandomKey& key) {
  std::uint64_t state = mix(key.seed);
  state = absorb(state, key.revolution);
  state = absorb(state, key.firing);
  state = absorb(state, (static_cast<std::uint64_t>(key.laser) << 32) | key.stream);
  return state;
}

double random_uniform(const RandomKey& key) {
  return static_cast<double>(random_bits(key) >> 11) * 0x1.0p-53;
}

double random_gaussian(const RandomKey& key) {
  RandomKey second = key;
  second.stream ^= 0x80000000u;
  const double u1 = 1.0 - random_uniform(key);  // (0, 1]: log stays finite
  const double u2 = random_uniform(second);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace zenea::sim
