// Owned randomness: every random stream is a std::mt19937_64 derived from explicit integers
// (scene seed, trial index, purpose), never from a global RNG or the clock.
#pragma once

#include <cstdint>
#include <random>

namespace pb {

// Purposes of the streams derived from one seed, so that adding draws to one stream never
// shifts another (e.g. depth noise does not change the drop poses).
enum class RngStream : std::uint64_t {
  kPlacement = 1,
  kTarget = 2,
  kLights = 3,
  kDepthNoise = 4,
  kDetector = 5,
  kPlanner = 6,
  kPerturbation = 7,
  kObjects = 8,  // which library entries a scene draws, their sizes and colours
};

// SplitMix64 finaliser: a bijective mix, so distinct inputs give unrelated seeds.
constexpr std::uint64_t MixSeed(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline std::mt19937_64 DeriveRng(std::uint64_t seed, RngStream stream,
                                 std::uint64_t index = 0) {
  return std::mt19937_64(
      MixSeed(MixSeed(MixSeed(seed) ^ static_cast<std::uint64_t>(stream)) ^ index));
}

}  // namespace pb
