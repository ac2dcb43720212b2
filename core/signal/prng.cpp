#include "core/signal/prng.hpp"

namespace motorlab::signal {

namespace {
constexpr std::uint32_t rotl(std::uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }

// splitmix32 (a 32-bit variant of Steele et al.'s splitmix64 finaliser).
std::uint32_t splitmix32(std::uint32_t& state) {
  std::uint32_t z = (state += 0x9E3779B9u);
  z = (z ^ (z >> 16)) * 0x85EBCA6Bu;
  z = (z ^ (z >> 13)) * 0xC2B2AE35u;
  return z ^ (z >> 16);
}
}  // namespace

void Xoshiro128pp::reseed(std::uint32_t seed) {
  std::uint32_t state = seed;
  for (auto& word : s_) word = splitmix32(state);
  if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0u) s_[0] = 1u;
}

std::uint32_t Xoshiro128pp::next() {
  const std::uint32_t result = rotl(s_[0] + s_[3], 7) + s_[0];
  const std::uint32_t t = s_[1] << 9;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 11);
  return result;
}

std::int32_t Xoshiro128pp::uniformInt(std::int32_t lo, std::int32_t hi) {
  if (hi <= lo) return lo;
  const std::uint32_t span = static_cast<std::uint32_t>(hi - lo) + 1u;
  // Lemire's multiply-shift: unbiased enough for excitation hold times (span << 2^32).
  const std::uint64_t product = static_cast<std::uint64_t>(next()) * span;
  return lo + static_cast<std::int32_t>(product >> 32);
}

}  // namespace motorlab::signal
