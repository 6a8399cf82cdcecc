#include "sim/counter_rng.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

namespace zenea::sim {

namespace {

using random_detail::absorb;
using random_detail::mix;
using random_detail::open_uniform_of;
using random_detail::uniform_of;

// Coefficients of Wichura's three rational approximations (AS 241, PPND16): the central
// region |p - 0.5| <= 0.425 needs no transcendental function (85 % of the draws); the tail
// r = sqrt(-log(min(p, 1 - p))) <= 5, and the far tail beyond.
constexpr double kCentralNumerator[8] = {3.3871328727963666080e0,  1.3314166789178437745e+2,
                                         1.9715909503065514427e+3, 1.3731693765509461125e+4,
                                         4.5921953931549871457e+4, 6.7265770927008700853e+4,
                                         3.3430575583588128105e+4, 2.5090809287301226727e+3};
constexpr double kCentralDenominator[8] = {1.0,
                                           4.2313330701600911252e+1,
                                           6.8718700749205790830e+2,
                                           5.3941960214247511077e+3,
                                           2.1213794301586595867e+4,
                                           3.9307895800092710610e+4,
                                           2.8729085735721942674e+4,
                                           5.2264952788528545610e+3};
constexpr double kTailNumerator[8] = {1.42343711074968357734e0,  4.63033784615654529590e0,
                                      5.76949722146069140550e0,  3.64784832476320460504e0,
                                      1.27045825245236838258e0,  2.41780725177450611770e-1,
                                      2.27238449892691845833e-2, 7.74545014278341407640e-4};
constexpr double kTailDenominator[8] = {1.0,
                                        2.05319162663775882187e0,
                                        1.67638483018380384940e0,
                                        6.89767334985100004550e-1,
                                        1.48103976427480074590e-1,
                                        1.51986665636164571966e-2,
                                        5.47593808499534494600e-4,
                                        1.05075007164441684324e-9};
constexpr double kFarTailNumerator[8] = {6.65790464350110377720e0,  5.46378491116411436990e0,
                                         1.78482653991729133580e0,  2.96560571828504891230e-1,
                                         2.65321895265761230930e-2, 1.24266094738807843860e-3,
                                         2.71155556874348757815e-5, 2.01033439929228813265e-7};
constexpr double kFarTailDenominator[8] = {1.0,
                                           5.99832206555887937690e-1,
                                           1.36929880922735805310e-1,
                                           1.48753612908506148525e-2,
                                           7.86869131145613259100e-4,
                                           1.84631831751005468180e-5,
                                           1.42151175831644588870e-7,
                                           2.04426310338993978564e-15};

// Horner evaluation of c[0] + c[1] x + ... + c[7] x^7, written out: GCC -O2 keeps the loop, which
// was 40 % of a normal draw's instructions (T: double, or an Eigen array for lanes).
template <class T>
T poly7(const double (&c)[8], const T& x) {
  return ((((((c[7] * x + c[6]) * x + c[5]) * x + c[4]) * x + c[3]) * x + c[2]) * x + c[1]) * x +
         c[0];
}

// Beyond the central region: r = sqrt(-log(min(p, 1 - p))), and the quantile's magnitude from it
// (the tail's rational function up to kTailBoundary, the far tail's beyond).
constexpr double kCentralHalfWidth = 0.425;  // |p - 0.5| up to this: the central region
constexpr double kTailCentre = 1.6;          // the tail's rational function is in r - kTailCentre
constexpr double kTailBoundary = 5.0;
bool central(double q) { return std::abs(q) <= kCentralHalfWidth; }
double tail_r(double p, double q) { return std::sqrt(-std::log(q < 0 ? p : 1.0 - p)); }
double tail_quantile(double r) {
  return r <= kTailBoundary
             ? (r -= kTailCentre, poly7(kTailNumerator, r) / poly7(kTailDenominator, r))
             : (r -= kTailBoundary, poly7(kFarTailNumerator, r) / poly7(kFarTailDenominator, r));
}
double with_sign_of(double q, double magnitude) { return q < 0 ? -magnitude : magnitude; }

}  // namespace

std::uint64_t random_bits(const RandomKey& key) {
  return FiringRandom(key).bits(key.laser, key.stream);
}

double random_uniform(const RandomKey& key) { return uniform_of(random_bits(key)); }

double random_gaussian(const RandomKey& key) {
  return inverse_normal_cdf(open_uniform_of(random_bits(key)));
}

FiringRandom::FiringRandom(const RandomKey& key) {
  state_ = mix(key.seed);
  state_ = absorb(state_, key.revolution);
  state_ = absorb(state_, key.firing);
}

double inverse_normal_cdf(double p) {
  const double q = p - 0.5;
  if (central(q)) {
    const double r = 0.180625 - q * q;
    return q * poly7(kCentralNumerator, r) / poly7(kCentralDenominator, r);
  }
  return with_sign_of(q, tail_quantile(tail_r(p, q)));
}

void inverse_normal_cdf(std::span<const double> p, std::span<double> out) {
  using Lanes = Eigen::Array<double, 16, 1>;
  constexpr std::size_t kLanes = Lanes::SizeAtCompileTime;
  constexpr std::size_t kChunk = 16 * kLanes;
  const std::size_t full = p.size() - p.size() % kLanes;
  for (std::size_t chunk = 0; chunk < full; chunk += kChunk) {
    const std::size_t end = std::min(full, chunk + kChunk);
    for (std::size_t i = chunk; i < end; i += kLanes) {
      const Lanes q = Eigen::Map<const Lanes>(p.data() + i) - 0.5;
      const Lanes r = 0.180625 - q * q;
      Eigen::Map<Lanes>(out.data() + i) =
          q * poly7(kCentralNumerator, r) / poly7(kCentralDenominator, r);
    }
    // The chunk's tail draws (15 %), gathered without a branch per draw, their rational function
    // in lanes too: one at a time, their tests and chains were a third of the draws' time.
    std::array<std::size_t, kChunk> tail;
    std::size_t tails = 0;
    for (std::size_t i = chunk; i < end; ++i) {
      tail[tails] = i;
      tails += central(p[i] - 0.5) ? 0 : 1;
    }
    for (std::size_t first = 0; first < tails; first += kLanes) {
      const std::size_t count = std::min(kLanes, tails - first);
      Lanes r = Lanes::Constant(kTailBoundary);  // spare lanes: any r of the near tail
      for (std::size_t k = 0; k < count; ++k) {
        const double p_k = p[tail[first + k]];
        r[static_cast<Eigen::Index>(k)] = tail_r(p_k, p_k - 0.5);
      }
      const Lanes x = r - kTailCentre;
      const Lanes near = poly7(kTailNumerator, x) / poly7(kTailDenominator, x);
      for (std::size_t k = 0; k < count; ++k) {
        const auto lane = static_cast<Eigen::Index>(k);
        const std::size_t i = tail[first + k];
        out[i] = with_sign_of(p[i] - 0.5,
                              r[lane] <= kTailBoundary ? near[lane] : tail_quantile(r[lane]));
      }
    }
  }
  for (std::size_t i = full; i < p.size(); ++i) out[i] = inverse_normal_cdf(p[i]);
}

}  // namespace zenea::sim
