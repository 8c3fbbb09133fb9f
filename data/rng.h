#ifndef FLOWCLAS_DATA_RNG_H_
#define FLOWCLAS_DATA_RNG_H_

// Seeding and sampling that give the same numbers on every platform and thread schedule.
//
// Each training sample owns a generator seeded from (run seed, sample index) through SplitMix64,
// so sample k is the same whichever worker thread makes it and whenever:
//
//   std::mt19937_64 rng(SampleSeed(seed, k));
//   int64_t y = UniformInt(rng, 0, h - 1);     // inclusive bounds
//   bool flip = Bernoulli(rng, 0.5);
//
// std::uniform_int_distribution and friends are not used on purpose: their algorithms are
// implementation-defined, so libstdc++ and libc++ would draw different crops from the same seed.

#include <cstdint>
#include <random>

namespace flowclas::data {

// SplitMix64 finaliser: a well-mixed 64-bit hash.
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The seed of sample `index` in stream `stream` of a run seeded with `seed`.
inline uint64_t SampleSeed(uint64_t seed, uint64_t index, uint64_t stream = 0) {
  return SplitMix64(SplitMix64(SplitMix64(seed) ^ index) ^ (stream * 0xD1B54A32D192ED03ull));
}

// Uniform integer in [lo, hi] (hi >= lo). The modulo bias is below 2^-40 for ranges < 2^24.
inline int64_t UniformInt(std::mt19937_64& rng, int64_t lo, int64_t hi) {
  const uint64_t n = static_cast<uint64_t>(hi - lo) + 1;
  return lo + static_cast<int64_t>(rng() % n);
}

// Uniform double in [0, 1) from the top 53 bits.
inline double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

inline double UniformReal(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * Uniform01(rng);
}

inline bool Bernoulli(std::mt19937_64& rng, double p) { return Uniform01(rng) < p; }

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_RNG_H_
