// SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number
// generators", 2014): small, fast and the same on every platform. The
// renderer's scenes, the simulator's per-frame noise and the simulated
// operators' streams derive their seeds with it.
#pragma once

#include <cstdint>

namespace vap::vision {

inline constexpr std::uint64_t kSplitMixGamma = 0x9E3779B97F4A7C15ULL;

// One step: the output for the state z (before its increment by the gamma).
inline std::uint64_t splitmix64(std::uint64_t z) {
  z += kSplitMixGamma;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// An independent seed for stream `salt` of `seed`: the (salt + 1)-th output
// of the generator started at seed.
inline std::uint64_t split_seed(std::uint64_t seed, std::uint64_t salt) {
  return splitmix64(seed + kSplitMixGamma * salt);
}

}  // namespace vap::vision
