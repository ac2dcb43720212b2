// The images' float -> int64 conversion (firmware/boards/common/float_to_int64.cpp, which
// replaces libgcc's double-based __aeabi_f2lz) against the compiler's own cast on the host.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

extern "C" long long __aeabi_f2lz(float value);

TEST(FloatToInt64, MatchesTheCastOverTheRange) {
  const float samples[] = {0.0f,        -0.0f,      0.4f,        0.999f,       1.0f,
                           -1.0f,       1.5f,       -1.5f,       2.0f,         123.75f,
                           -8388607.5f, 8388608.0f, 16777216.0f, -16777217.0f, 1e10f,
                           -1e12f,      9.2e18f,    -9.2e18f,    1e-30f};
  for (float f : samples) EXPECT_EQ(__aeabi_f2lz(f), static_cast<long long>(f)) << f;
  // Every exponent, both signs, a few mantissas.
  for (int e = -10; e < 63; ++e) {
    for (float m : {1.0f, 1.25f, 1.9999999f}) {
      const float f = std::ldexp(m, e);
      EXPECT_EQ(__aeabi_f2lz(f), static_cast<long long>(f)) << f;
      EXPECT_EQ(__aeabi_f2lz(-f), static_cast<long long>(-f)) << -f;
    }
  }
}

TEST(FloatToInt64, SaturatesOutOfRange) {
  EXPECT_EQ(__aeabi_f2lz(1e30f), std::numeric_limits<long long>::max());
  EXPECT_EQ(__aeabi_f2lz(-1e30f), std::numeric_limits<long long>::min());
  EXPECT_EQ(__aeabi_f2lz(-9223372036854775808.0f), std::numeric_limits<long long>::min());
}
