// The images' sinf / cosf (firmware/boards/common/float_trig.hpp) on the host against the
// double-precision library: within two float ulps of 1 over the angles the device forms, NaN
// for NaN and inf, bounded beyond.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "firmware/boards/common/float_trig.hpp"

namespace trig = motorlab::firmware::trig;

namespace {

// The worst |error| over n angles evenly spread on [-limit, limit], each a float.
double worstError(float limit, int n) {
  double worst = 0;
  for (int i = 0; i <= n; ++i) {
    const float x = -limit + 2.0f * limit * static_cast<float>(i) / static_cast<float>(n);
    worst = std::max(worst, std::abs(trig::sine(x) - std::sin(static_cast<double>(x))));
    worst = std::max(worst, std::abs(trig::cosine(x) - std::cos(static_cast<double>(x))));
  }
  return worst;
}

}  // namespace

TEST(FloatTrig, WithinTwoUlpsOfOneOverTheAnglesTheDeviceForms) {
  const double twoUlps = 2.0 * std::numeric_limits<float>::epsilon();  // 2.4e-7
  EXPECT_LT(worstError(3.2f, 200001), twoUlps);       // a period
  EXPECT_LT(worstError(1000.0f, 400001), twoUlps);    // 160 periods of a reference
  EXPECT_LT(worstError(100000.0f, 400001), twoUlps);  // an hour of a 0.23 s sine
  // At the quadrants' edges, where the reduction chooses its quarter.
  for (int q = -40000; q <= 40000; q += 7) {
    const float edge = static_cast<float>(q) * 0.785398163f;
    for (const float x : {std::nextafter(edge, -1e9f), edge, std::nextafter(edge, 1e9f)}) {
      ASSERT_NEAR(trig::sine(x), std::sin(static_cast<double>(x)), twoUlps) << x;
      ASSERT_NEAR(trig::cosine(x), std::cos(static_cast<double>(x)), twoUlps) << x;
    }
  }
}

TEST(FloatTrig, NanAndInfGiveNanAndHugeAnglesStayBounded) {
  for (const float x : {std::numeric_limits<float>::quiet_NaN(),
                        std::numeric_limits<float>::infinity(),
                        -std::numeric_limits<float>::infinity()}) {
    EXPECT_TRUE(std::isnan(trig::sine(x)));
    EXPECT_TRUE(std::isnan(trig::cosine(x)));
  }
  for (const float x : {3e5f, -7.7e6f, 1.6e7f, 5e9f, 3.4e38f, -3.4e38f}) {
    EXPECT_LE(std::abs(trig::sine(x)), 1.0f) << x;
    EXPECT_LE(std::abs(trig::cosine(x)), 1.0f) << x;
  }
}
