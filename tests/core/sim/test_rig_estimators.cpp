// Issue 14's "Must show" on the host: each rig identified from its own random-PWM experiment,
// the device's control period (core/sim) with the Table 1 MPC, judged by the encoder. The bounds
// are the issue's. Drift here is over a 2-minute sine (6000 periods, with the same m/min bound);
// the 10-minute runs are in tests/bench/core/bench_estimators (BENCHMARKS.md).
//
// Debug (ASan) builds identify with one subspace candidate and 3 PEM iterations and check the
// default rig only: the replication's full identification takes minutes there. The paper's
// figures need the replication's own identification and are checked in optimised builds.
#include <gtest/gtest.h>

#include "rig_fixture.hpp"

namespace motorlab::sim::test {
namespace {

#ifdef NDEBUG
constexpr bool kOptimised = true;
#else
constexpr bool kOptimised = false;
#endif

constexpr double kDriftSeconds = 120.0;

const IdentifiedRig& rig(const char* preset) {
  return identified(preset, !kOptimised);
}

// Every step size's final error within `bound` [m].
void expectSteps(const IdentifiedRig& r, const plant::PlantParams<double>& params, Estimator e,
                 double bound) {
  for (double metres : kStepSizes) {
    const double error = stepError(r, params, e, metres);
    EXPECT_LE(std::fabs(error), bound)
        << estimatorName(e) << ", " << metres << " m step: " << error;
  }
}

// The 2 m sine with preview (30 s): estimate RMS within `estimateBound`, tracking RMS within
// `againstKalman` of kalman's on the same rig.
void expectSine(const IdentifiedRig& r, const plant::PlantParams<double>& params, Estimator e,
                double estimateBound, double againstKalman) {
  const RunTrace trace = sine(r, params, e, 30.0);
  const double kalman = trackingRms(sine(r, params, Estimator::kKalman, 30.0), 10.0);
  EXPECT_LE(estimateRms(trace), estimateBound) << estimatorName(e);
  EXPECT_LE(trackingRms(trace, 10.0), kalman + againstKalman)
      << estimatorName(e) << " against kalman's " << kalman;
}

void expectDrift(const IdentifiedRig& r, const plant::PlantParams<double>& params, Estimator e,
                 double bound) {
  const double drift = driftPerMinute(sine(r, params, e, kDriftSeconds), 10.0);
  EXPECT_LE(drift, bound) << estimatorName(e) << " [m/min]";
}

}  // namespace

// 3. The paper's estimator as the replication measures it today (issue 14's table: target minus
// encoder, 2 m step 0.003 m; 0.2 / 0.5 / 1 / 5 m: +0.10 / +0.054 / +0.022 / -0.094 m; sine
// 0.119 m RMS; heavy_load 4.9 m/min), to the issue's rounding: the harness mirrors the device.
TEST(RigSensorless, ReproducesTheReplicationsFigures) {
  if (!kOptimised) GTEST_SKIP() << "needs the replication's identification: optimised builds only";
  const IdentifiedRig& r = rig("default");
  const double issue[] = {0.10, 0.054, 0.022, -0.003, -0.094};
  for (int i = 0; i < 5; ++i) {
    const double missed = -stepError(r, r.params, Estimator::kSensorless, kStepSizes[i]);
    const double tolerance = i == 0 ? 0.005 : 0.0015;  // 0.10 is given to two digits
    EXPECT_NEAR(std::fabs(missed), std::fabs(issue[i]), tolerance) << kStepSizes[i] << " m";
    if (i != 3) {
      EXPECT_GT(missed * issue[i], 0.0) << kStepSizes[i] << " m: sign";
    }
  }
  EXPECT_NEAR(trackingRms(sine(r, r.params, Estimator::kSensorless, 30.0), 10.0), 0.119, 0.0015);
  const IdentifiedRig& heavy = rig("heavy_load");
  EXPECT_NEAR(
      driftPerMinute(sine(heavy, heavy.params, Estimator::kSensorless, kDriftSeconds), 10.0), 4.9,
      0.1);
}

// 1. friction: every step <= 0.02 m; sine estimate RMS <= 0.03 m, tracking within 0.02 m of
// kalman's; drift <= 0.5 m/min on heavy_load.
TEST(RigFriction, DefaultRig) {
  const IdentifiedRig& r = rig("default");
  expectSteps(r, r.params, Estimator::kFriction, 0.02);
  expectSine(r, r.params, Estimator::kFriction, 0.03, 0.02);
}

TEST(RigFriction, HeavyLoadDrift) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  const IdentifiedRig& r = rig("heavy_load");
  expectDrift(r, r.params, Estimator::kFriction, 0.5);
}

// 2. current: every step <= 0.01 m; sine estimate RMS <= 0.01 m, tracking within 0.005 m of
// kalman's; drift <= 0.05 m/min on both presets. Mismatch (R +20 %, 50 mA offset): steps
// <= 0.03 m, estimate RMS <= 0.03 m, drift <= 0.2 m/min.
TEST(RigCurrent, DefaultRig) {
  const IdentifiedRig& r = rig("default");
  expectSteps(r, r.params, Estimator::kCurrent, 0.01);
  // A stuck wheel reads as stuck: over the last second of a 0.2 m step the wheel rests (the
  // encoder holds), the back-EMF speed is held at 0 and the estimate stands still.
  RunOptions o;
  o.reference.amplitude = 0.2f;
  const RunTrace step = run(r, r.params, Estimator::kCurrent, o);
  for (std::size_t k = step.t.size() - 50; k < step.t.size(); ++k) {
    ASSERT_EQ(step.encoder[k], step.encoder.back()) << step.t[k];
    EXPECT_EQ(step.emfSpeed[k], 0.0) << step.t[k];
    EXPECT_NEAR(step.estimate[k], step.estimate.back(), 1e-4) << step.t[k];
  }
  expectSine(r, r.params, Estimator::kCurrent, 0.01, 0.005);
  expectDrift(r, r.params, Estimator::kCurrent, 0.05);
}

TEST(RigCurrent, DefaultRigUnderTheMismatch) {
  const IdentifiedRig& r = rig("default");
  const plant::PlantParams<double> hot = mismatched(r.params);
  expectSteps(r, hot, Estimator::kCurrent, 0.03);
  const RunTrace trace = sine(r, hot, Estimator::kCurrent, 30.0);
  EXPECT_LE(estimateRms(trace), 0.03);
  // The estimator found the hot winding: its R went from the identified 0.6 ohm to within 3 %
  // of the rig's 0.72 (at rest before the run and at the sine's reversals).
  EXPECT_NEAR(r.models.motor.resistance, 0.6, 0.01 * 0.6);
  EXPECT_NEAR(trace.resistance.back(), hot.R, 0.03 * hot.R);
  expectDrift(r, hot, Estimator::kCurrent, 0.2);
}

TEST(RigCurrent, HeavyLoadDrift) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  const IdentifiedRig& r = rig("heavy_load");
  expectDrift(r, r.params, Estimator::kCurrent, 0.05);
  expectDrift(r, mismatched(r.params), Estimator::kCurrent, 0.2);
}

// 4. The same bounds on a rig unlike both (resources/plants/cart_18v.json), nothing retuned but
// the identification.
TEST(RigNewPreset, FrictionAndCurrentHoldTheSameBounds) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  const IdentifiedRig& r = rig("cart_18v");
  expectSteps(r, r.params, Estimator::kFriction, 0.02);
  expectSine(r, r.params, Estimator::kFriction, 0.03, 0.02);
  expectDrift(r, r.params, Estimator::kFriction, 0.5);
  expectSteps(r, r.params, Estimator::kCurrent, 0.01);
  expectSine(r, r.params, Estimator::kCurrent, 0.01, 0.005);
  expectDrift(r, r.params, Estimator::kCurrent, 0.05);
  const plant::PlantParams<double> hot = mismatched(r.params);
  expectSteps(r, hot, Estimator::kCurrent, 0.03);
  EXPECT_LE(estimateRms(sine(r, hot, Estimator::kCurrent, 30.0)), 0.03);
  expectDrift(r, hot, Estimator::kCurrent, 0.2);
}

// The identification behind them recovers the rig's physics (DESIGN.md's constants).
TEST(RigIdentification, RecoversTheDefaultRigsConstants) {
  const IdentifiedRig& r = rig("default");
  const auto& m = r.models;
  // Friction level in duty: 100 R tauC / (Kt Vs) = 2.48 % each way; the dead band 2 %, within
  // the fine staircase's 0.1 % step.
  const double level = 100.0 * 0.6 * 0.5 / (0.504 * 24.0);
  EXPECT_NEAR(m.friction.levelPositive, level, 0.02 * level);
  EXPECT_NEAR(m.friction.levelNegative, -level, 0.02 * level);
  EXPECT_NEAR(m.motor.dead_band, 2.0, 0.1);
  EXPECT_NEAR(m.motor.resistance, 0.6, 0.01 * 0.6);
  EXPECT_NEAR(m.motor.back_emf, 0.504 / 0.13, 0.005 * 0.504 / 0.13);
}

}  // namespace motorlab::sim::test
