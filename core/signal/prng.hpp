// xoshiro128++ (Blackman & Vigna, 2019): 32-bit integer operations only, so the host and the
// Cortex-M4 produce the same sequence from the same seed. Seeded through splitmix32 so that
// nearby seeds give unrelated streams and the all-zero state cannot occur.
#pragma once

#include <cstdint>

namespace motorlab::signal {

class Xoshiro128pp {
 public:
  explicit Xoshiro128pp(std::uint32_t seed = 1) { reseed(seed); }

  void reseed(std::uint32_t seed);
  std::uint32_t next();

  // Uniform in [0, 1) with 24 random bits: exact in float and in double, so both builds see
  // the same value.
  template <typename Scalar>
  Scalar uniform() {
    return static_cast<Scalar>(next() >> 8) * static_cast<Scalar>(1.0f / 16777216.0f);
  }
  // Uniform integer in [lo, hi] (inclusive); hi < lo gives lo.
  std::int32_t uniformInt(std::int32_t lo, std::int32_t hi);

 private:
  std::uint32_t s_[4]{};
};

}  // namespace motorlab::signal
