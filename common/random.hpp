#pragma once
// Seeded, local random streams. Every random choice in the toolkit draws from an Rng
// built from a user seed, so results never depend on thread count or scheduling.
//
// Hand-written (xoshiro256** + SplitMix64 seeding, Box-Muller normals) rather than
// <random> distributions, because std::normal_distribution and friends are
// implementation-defined: the same seed must give the same numbers with any standard
// library.
#include <cmath>
#include <cstdint>
#include <numbers>

namespace fizzy {

// SplitMix64 step: a good 64-bit mixer, used to seed streams and derive sub-seeds.
inline std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Seed of the i-th independent sub-stream of `seed` (trial i, environment i, ...).
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t i) {
  std::uint64_t x = seed ^ (0xD1B54A32D192ED03ULL * (i + 1));
  splitmix64(x);
  return splitmix64(x);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) {
    std::uint64_t x = seed;
    for (auto& s : s_) s = splitmix64(x);
  }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal by Box-Muller (one draw per call; the pair's second half is
  // dropped so that the stream position depends only on the number of calls).
  double normal() {
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  double normal(double mean, double stddev) { return mean + stddev * normal(); }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

}  // namespace fizzy
