// sin and cos in binary32 for the Cortex-M4F images, in place of newlib's sinf / cosf, whose
// exact reduction of any argument (__kernel_rem_pio2f and its 2/pi table) is 3 KiB of the
// 64 KiB flash budget. Every argument here is an angle of a reference or an excitation (2 pi t /
// T) or the plant's: well within 1e5 rad, where a three-part Cody-Waite reduction is as good as
// the float argument itself. Beyond, the reduction loses bits gradually (at 2^24 rad a float's
// spacing is 2 rad anyway) and the result stays in [-1, 1]; NaN and inf give NaN.
// Constants: float_trig_fit.py beside this file. Header-only so the host tests run it.
#pragma once

#include <cmath>
#include <cstdint>

namespace motorlab::firmware::trig {

// pi/2 = part1 + part2 + part3; the first two have 8 significant bits, so q * part is exact
// for |q| < 2^16.
inline constexpr float kPio2Part1 = 1.570312500e+00f;
inline constexpr float kPio2Part2 = 4.825592041e-04f;
inline constexpr float kPio2Part3 = 1.267590847e-06f;
inline constexpr float kTwoOverPi = 0.636619772f;
// sin r = r + r^3 (kSin1 + kSin2 r^2 + kSin3 r^4), cos r = 1 - r^2/2 + r^4 (kCos1 + ...),
// |r| <= pi/4: within 1e-7 there.
inline constexpr float kSin1 = -1.666665524e-01f;
inline constexpr float kSin2 = 8.332165889e-03f;
inline constexpr float kSin3 = -1.951593295e-04f;
inline constexpr float kCos1 = 4.166664556e-02f;
inline constexpr float kCos2 = -1.388734090e-03f;
inline constexpr float kCos3 = 2.443583253e-05f;

inline float sinPoly(float r) {
  const float z = r * r;
  return r + (r * z) * (kSin1 + z * (kSin2 + z * kSin3));
}
inline float cosPoly(float r) {
  const float z = r * r;
  return (1.0f - 0.5f * z) + (z * z) * (kCos1 + z * (kCos2 + z * kCos3));
}

// sin(x) for quarter = 0, cos(x) for quarter = 1: the angle x + quarter * pi/2.
inline float sinOfQuarter(float x, std::uint32_t quarter) {
  if (!std::isfinite(x)) return x - x;  // NaN
  // The quadrant count x 2/pi fits int32 up to pi 2^30 rad; 2^30 keeps a margin. Angles that
  // large carry no phase in float anyway.
  if (std::fabs(x) >= 1073741824.0f) x = 0.0f;
  const float qf = x * kTwoOverPi;
  const auto q = static_cast<std::int32_t>(qf < 0.0f ? qf - 0.5f : qf + 0.5f);
  const float n = static_cast<float>(q);
  const float r = ((x - n * kPio2Part1) - n * kPio2Part2) - n * kPio2Part3;
  switch ((static_cast<std::uint32_t>(q) + quarter) & 3u) {
    case 0: return sinPoly(r);
    case 1: return cosPoly(r);
    case 2: return -sinPoly(r);
    default: return -cosPoly(r);
  }
}

inline float sine(float x) { return sinOfQuarter(x, 0); }
inline float cosine(float x) { return sinOfQuarter(x, 1); }

}  // namespace motorlab::firmware::trig
