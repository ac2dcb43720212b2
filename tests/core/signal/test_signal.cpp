#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>
#include <vector>

#include "core/signal/excitation.hpp"
#include "core/signal/metrics.hpp"
#include "core/signal/prng.hpp"
#include "core/signal/reference.hpp"
#include "golden_core.hpp"

namespace sig = motorlab::signal;
using motorlab::ErrorCode;

TEST(Prng, MatchesAnIndependentImplementation) {
  sig::Xoshiro128pp a(1), b(12345);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(a.next(), golden::kXoshiroSeed1[i]) << i;
    EXPECT_EQ(b.next(), golden::kXoshiroSeed12345[i]) << i;
  }
}

TEST(Prng, UniformIsExactInFloatAndDouble) {
  sig::Xoshiro128pp a(7), b(7);
  for (int i = 0; i < 1000; ++i) {
    const float f = a.uniform<float>();
    const double d = b.uniform<double>();
    EXPECT_EQ(static_cast<double>(f), d);
    EXPECT_GE(d, 0.0);
    EXPECT_LT(d, 1.0);
  }
}

TEST(Prng, UniformIntCoversTheRangeOnly) {
  sig::Xoshiro128pp r(3);
  std::set<int> seen;
  for (int i = 0; i < 2000; ++i) {
    const int v = r.uniformInt(5, 9);
    ASSERT_GE(v, 5);
    ASSERT_LE(v, 9);
    seen.insert(v);
  }
  EXPECT_EQ(seen.size(), 5u);
}

TEST(RandomPwm, LevelsAndHoldsStayInTheirRangesAndAreZeroMeanish) {
  sig::ExcitationSpec<double> s;  // 60 s at 50 Hz, |u| in 15..60 %, holds 5..25 samples
  sig::Excitation<double> ex;
  ASSERT_TRUE(ex.reset(s).ok());
  std::vector<double> u;
  while (!ex.finished()) u.push_back(ex.next());
  ASSERT_EQ(u.size(), 3000u);
  double mean = 0;
  int run = 1, shortest = 1 << 30, longest = 0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    EXPECT_GE(std::abs(u[k]), 15.0);
    EXPECT_LE(std::abs(u[k]), 60.0);
    mean += u[k] / static_cast<double>(u.size());
    if (k > 0 && u[k] == u[k - 1]) {
      ++run;
    } else if (k > 0) {
      shortest = std::min(shortest, run);
      longest = std::max(longest, run);
      run = 1;
    }
  }
  // A run can merge two holds of the same level only with probability ~0 (continuous levels).
  EXPECT_GE(shortest, 5);
  EXPECT_LE(longest, 25);
  EXPECT_LT(std::abs(mean), 2.0);
  // The duty-time sum (what an integrating plant turns into position) stays bounded.
  double sum = 0, worst = 0;
  for (double v : u) worst = std::max(worst, std::abs(sum += v));
  EXPECT_LT(worst, 5 * 60.0 * 25);
  EXPECT_EQ(ex.next(), 0.0);  // after the duration the motor gets nothing
}

TEST(RandomPwm, FloatAndDoubleGiveTheSameSequenceForASeed) {
  sig::ExcitationSpec<double> sd;
  sd.seed = 42;
  sig::ExcitationSpec<float> sf;
  sf.seed = 42;
  sig::Excitation<double> d;
  sig::Excitation<float> f;
  ASSERT_TRUE(d.reset(sd).ok());
  ASSERT_TRUE(f.reset(sf).ok());
  for (int k = 0; k < 3000; ++k) EXPECT_NEAR(d.next(), static_cast<double>(f.next()), 1e-5);
}

TEST(Prbs, HasMaximumLengthPeriodForEveryOrder) {
  for (int n = 3; n <= 16; ++n) {
    sig::ExcitationSpec<double> s;
    s.kind = sig::ExcitationKind::kPrbs;
    s.prbsOrder = n;
    s.holdMin = 1;
    const int period = (1 << n) - 1;
    s.duration = 2.0 * period * s.ts;
    sig::Excitation<double> ex;
    ASSERT_TRUE(ex.reset(s).ok());
    std::vector<double> u(2 * period);
    for (auto& v : u) v = ex.next();
    for (int k = 0; k < period; ++k) ASSERT_EQ(u[k], u[k + period]) << "order " << n;
    // No shorter period: the sequence is not periodic with any proper divisor.
    for (int p = 1; p < period; ++p) {
      if (period % p != 0) continue;
      bool same = true;
      for (int k = 0; k + p < period && same; ++k) same = u[k] == u[k + p];
      EXPECT_FALSE(same) << "order " << n << " repeats after " << p;
    }
    int ones = 0;
    for (int k = 0; k < period; ++k) ones += u[k] > 0 ? 1 : 0;
    EXPECT_EQ(ones, 1 << (n - 1)) << "order " << n;  // an m-sequence has 2^(n-1) ones
  }
}

TEST(Chirp, SweepsFromF0ToF1) {
  sig::ExcitationSpec<double> s;
  s.kind = sig::ExcitationKind::kChirp;
  s.f0 = 0.5;
  s.f1 = 5.0;
  s.duration = 20.0;
  s.ts = 0.001;
  s.amplitude = 40;
  sig::Excitation<double> ex;
  ASSERT_TRUE(ex.reset(s).ok());
  std::vector<double> u;
  while (!ex.finished()) u.push_back(ex.next());
  // Zero crossings in the first and the last second: 2 f per second.
  auto crossings = [&](std::size_t from, std::size_t to) {
    int c = 0;
    for (std::size_t k = from + 1; k < to; ++k) c += (u[k - 1] < 0) != (u[k] < 0) ? 1 : 0;
    return c;
  };
  EXPECT_NEAR(crossings(0, 1000), 2 * 0.73, 1.5);    // mean frequency 0.5..0.73 Hz
  EXPECT_NEAR(crossings(19000, 20000), 2 * 4.89, 1.5);
  double peak = 0;
  for (double v : u) peak = std::max(peak, std::abs(v));
  EXPECT_NEAR(peak, 40.0, 1e-3);
}

TEST(Multisine, PeakIsTheAmplitudeAndItIsPeriodic) {
  sig::ExcitationSpec<double> s;
  s.kind = sig::ExcitationKind::kMultisine;
  s.period = 10.0;
  s.f1 = 3.0;  // 30 harmonics of 0.1 Hz
  s.amplitude = 50.0;
  s.duration = 20.0;
  sig::Excitation<double> ex;
  ASSERT_TRUE(ex.reset(s).ok());
  std::vector<double> u;
  while (!ex.finished()) u.push_back(ex.next());
  double peak = 0;
  for (double v : u) peak = std::max(peak, std::abs(v));
  EXPECT_NEAR(peak, 50.0, 1e-9);
  for (std::size_t k = 0; k < 500; ++k) EXPECT_NEAR(u[k], u[k + 500], 1e-9);
}

TEST(Steps, StaircaseVisitsEveryLevel) {
  sig::ExcitationSpec<double> s;
  s.kind = sig::ExcitationKind::kSteps;
  s.steps = 4;
  s.amplitude = 40;
  s.holdMin = 10;
  s.duration = 20 * 10 * 0.02;
  sig::Excitation<double> ex;
  ASSERT_TRUE(ex.reset(s).ok());
  std::set<double> levels;
  while (!ex.finished()) levels.insert(ex.next());
  EXPECT_EQ(levels.size(), 9u);  // -40, -30, ..., 40
  EXPECT_EQ(*levels.begin(), -40.0);
  EXPECT_EQ(*levels.rbegin(), 40.0);
}

// The levels hold by hold, as excitation.hpp specifies them (amplitude/n per step): 0, then
// pairs of one sign and the same pair of the other, growing (+1, +2, -1, -2, ...; an odd n
// ends +n, -n), and the way out mirrored back; the cycle repeats.
TEST(AlternatingSteps, PairsOfLevelsAlternateInSignOutAndBack) {
  const auto expectCycles = [](int steps, std::vector<double> cycle, int cycles) {
    sig::ExcitationSpec<double> s;
    s.kind = sig::ExcitationKind::kAlternatingSteps;
    s.steps = steps;
    s.amplitude = 10.0 * steps;
    s.holdMin = 3;
    s.duration = static_cast<double>(cycles * cycle.size() * 3) * 0.02;
    sig::Excitation<double> ex;
    ASSERT_TRUE(ex.reset(s).ok());
    for (int c = 0; c < cycles; ++c)
      for (double level : cycle)
        for (int k = 0; k < s.holdMin; ++k)
          EXPECT_EQ(ex.next(), level) << steps << " steps, cycle " << c;
    EXPECT_TRUE(ex.finished());
  };
  expectCycles(4, {0, 10, 20, -10, -20, 30, 40, -30, -40, -30, 40, 30, -20, -10, 20, 10}, 2);
  expectCycles(3, {0, 10, 20, -10, -20, 30, -30, 30, -20, -10, 20, 10}, 1);
  expectCycles(1, {0, 10, -10, 10}, 1);
  // The staircase's checks hold for it too.
  sig::ExcitationSpec<double> s;
  s.kind = sig::ExcitationKind::kAlternatingSteps;
  s.steps = 0;
  sig::Excitation<double> ex;
  EXPECT_NE(std::strstr(ex.reset(s).message, "steps"), nullptr);
  s.steps = 3;
  s.holdMin = 0;
  EXPECT_NE(std::strstr(ex.reset(s).message, "hold"), nullptr);
}

TEST(Excitation, BadSpecsAreNamed) {
  sig::Excitation<double> ex;
  sig::ExcitationSpec<double> s;
  s.amplitude = 120;
  motorlab::Status st = ex.reset(s);
  EXPECT_EQ(st.code, ErrorCode::kInvalidArgument);
  EXPECT_NE(std::strstr(st.message, "amplitude"), nullptr);
  s = {};
  s.holdMin = 10;
  s.holdMax = 5;
  EXPECT_NE(std::strstr(ex.reset(s).message, "hold"), nullptr);
  s = {};
  s.kind = sig::ExcitationKind::kChirp;
  s.f1 = 30;  // above Nyquist at 50 Hz
  EXPECT_NE(std::strstr(ex.reset(s).message, "Nyquist"), nullptr);
  s = {};
  s.ts = std::nan("");
  EXPECT_NE(std::strstr(ex.reset(s).message, "ts"), nullptr);
  s = {};
  s.kind = sig::ExcitationKind::kPrbs;
  s.prbsOrder = 20;
  EXPECT_NE(std::strstr(ex.reset(s).message, "prbsOrder"), nullptr);
}

TEST(Reference, ShapesAtKnownTimes) {
  sig::ReferenceSpec<double> r;
  EXPECT_EQ(sig::referenceAt(r, 0.0), 2.0);  // the paper's 2 m step
  r.start = 1.0;
  EXPECT_EQ(sig::referenceAt(r, 0.5), 0.0);
  r = {};
  r.kind = sig::ReferenceKind::kSine;
  EXPECT_NEAR(sig::referenceAt(r, 2.5), 2.0, 1e-12);
  EXPECT_NEAR(sig::referenceAt(r, 7.5), -2.0, 1e-12);
  r.kind = sig::ReferenceKind::kSquare;
  EXPECT_EQ(sig::referenceAt(r, 4.9), 2.0);
  EXPECT_EQ(sig::referenceAt(r, 5.1), -2.0);
  r.kind = sig::ReferenceKind::kRamp;
  EXPECT_NEAR(sig::referenceAt(r, 2.0), 1.0, 1e-12);
  EXPECT_EQ(sig::referenceAt(r, 10.0), 2.0);
  r.kind = sig::ReferenceKind::kTrapezoid;  // ramp 2 s, hold 3 s, period 10 s
  EXPECT_NEAR(sig::referenceAt(r, 1.0), 1.0, 1e-12);
  EXPECT_EQ(sig::referenceAt(r, 3.0), 2.0);
  EXPECT_NEAR(sig::referenceAt(r, 6.0), 1.0, 1e-12);
  EXPECT_EQ(sig::referenceAt(r, 8.0), 0.0);
  const double samples[] = {0.5, 1.0, 1.5};
  r.kind = sig::ReferenceKind::kSamples;
  r.samples = samples;
  r.sampleCount = 3;
  EXPECT_EQ(sig::referenceAt(r, 0.02), 1.0);
  EXPECT_EQ(sig::referenceAt(r, 5.0), 1.5);  // holds the last sample
}

TEST(Reference, BadSpecsAreNamed) {
  sig::ReferenceSpec<double> r;
  r.kind = sig::ReferenceKind::kSine;
  r.period = 0;
  EXPECT_NE(std::strstr(sig::validate(r).message, "period"), nullptr);
  r = {};
  r.kind = sig::ReferenceKind::kSamples;
  EXPECT_NE(std::strstr(sig::validate(r).message, "sample"), nullptr);
  r = {};
  r.amplitude = std::nan("");
  EXPECT_EQ(sig::validate(r).code, ErrorCode::kNotFinite);
}

TEST(Metrics, StepMetricsOfAKnownResponse) {
  // Second-order underdamped response, zeta = 0.5, wn = 2 rad/s: overshoot exp(-pi z/sqrt(1-z^2)).
  const double z = 0.5, wn = 2.0, ts = 0.001;
  std::vector<double> y(20000);
  const double wd = wn * std::sqrt(1 - z * z);
  for (std::size_t k = 0; k < y.size(); ++k) {
    const double t = static_cast<double>(k) * ts;
    y[k] = 2.0 * (1 - std::exp(-z * wn * t) * (std::cos(wd * t) + z / std::sqrt(1 - z * z) * std::sin(wd * t)));
  }
  const auto m = sig::stepMetrics(y.data(), y.size(), ts, 0.0, 2.0);
  EXPECT_NEAR(m.overshoot, 100 * std::exp(-M_PI * z / std::sqrt(1 - z * z)), 0.05);  // 16.3 %
  EXPECT_NEAR(m.riseTime, 0.82, 0.02);  // 10-90 % rise time of this system
  EXPECT_NEAR(m.settlingTime, 4.0 / (z * wn), 0.5);  // ~4 time constants for 2 %
  EXPECT_NEAR(m.finalError, 0.0, 1e-6);
}
