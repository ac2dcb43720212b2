// Issue 14's "Must show" on the host: each rig identified from its own random-PWM experiment,
// the device's control period (core/sim) with the Table 1 MPC, judged by the encoder. The bounds
// are the issue's. Drift here is over a 2-minute sine (6000 periods, with the same m/min bound);
// the 10-minute runs are in tests/bench/core/bench_estimators (BENCHMARKS.md).
//
// Debug (ASan) builds identify with one subspace candidate and 3 PEM iterations and check the
// default rig only: the replication's full identification takes minutes there. The paper's
// estimator is checked against the device's on whichever model the build identified.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>

#include "app/sim/host_board_client.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "core/protocol/core_config.hpp"
#include "core/protocol/model_frame.hpp"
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
                 double bound, bool feedForward = false) {
  for (double metres : kStepSizes) {
    const double error = stepError(r, params, e, metres, feedForward);
    EXPECT_LE(std::fabs(error), bound) << estimatorName(e) << (feedForward ? " + feed-forward" : "")
                                       << ", " << metres << " m step: " << error;
  }
}

// The 2 m sine with preview (30 s): estimate RMS within `estimateBound`, tracking RMS within
// `againstKalman` of kalman's on the same rig.
void expectSine(const IdentifiedRig& r, const plant::PlantParams<double>& params, Estimator e,
                double estimateBound, double againstKalman, bool feedForward = false) {
  const RunTrace trace = sine(r, params, e, 30.0, feedForward);
  const double kalman = trackingRms(sine(r, params, Estimator::kKalman, 30.0), 10.0);
  EXPECT_LE(estimateRms(trace), estimateBound)
      << estimatorName(e) << (feedForward ? " + feed-forward" : "");
  EXPECT_LE(trackingRms(trace, 10.0), kalman + againstKalman)
      << estimatorName(e) << (feedForward ? " + feed-forward" : "") << " against kalman's "
      << kalman;
}

void expectDrift(const IdentifiedRig& r, const plant::PlantParams<double>& params, Estimator e,
                 double bound) {
  const double drift = driftPerMinute(sine(r, params, e, kDriftSeconds), 10.0);
  EXPECT_LE(drift, bound) << estimatorName(e) << " [m/min]";
}

}  // namespace

// 3. The paper's `sensorless` row unchanged: the paper's estimator is what it was, so its figures
// are whatever the identified model makes of the rig. What must hold on any identification (the
// model moves whenever identification improves; issue 13 did, and others will): the harness's
// sensorless figures are the device's own (firmware::SimulatedDevice sent what `replicate` sends:
// the identified model, the default SET_MPC, SET_ESTIMATOR sensorless), and the device's estimate
// is the identified model run open loop on the duty it applied, nothing else.
//
// History, not a bound: issue 14's table was measured with the identification of its day (2 m
// step 0.003 m; 0.2 / 0.5 / 1 / 5 m: +0.10 / +0.054 / +0.022 / -0.094 m; sine with preview 0.119 m
// RMS; heavy_load 4.9 m/min). After issue 13's identification the same estimator gave 0.050 at
// 0.5 m, 0.015 at 2 m, 0.135 at 5 m and 0.110 m RMS on the sine.
namespace {

// The device's run of the same reference: its closed-loop telemetry as a RunTrace, so the
// replication's scores (stepFinalError, trackingRms, driftPerMinute) judge both alike.
RunTrace deviceRun(const IdentifiedRig& r, const plant::PlantParams<double>& params,
                   const protocol::SetReference& reference, bool preview, double seconds,
                   std::vector<protocol::Telemetry>* telemetry = nullptr,
                   Estimator e = Estimator::kSensorless, bool frictionFeedForward = false) {
  firmware::SimulatedDevice sim;
  EXPECT_TRUE(sim.configurePlant(params).ok());
  app::HostBoardClient host{sim};
  protocol::SetMpc mpc;  // Table 1, the device's defaults
  if (preview) mpc.flags = protocol::SetMpc::kFlagReferencePreview;
  protocol::SetMode closed;
  closed.mode = protocol::Mode::kClosedLoop;
  EXPECT_TRUE(host.command(protocol::setModelFrom(modelFor(r.models, e, frictionFeedForward))));
  EXPECT_TRUE(host.command(mpc));
  EXPECT_TRUE(host.command(estimatorMessage(r.models, e, frictionFeedForward)));
  EXPECT_TRUE(host.command(reference));
  // The rig from rest as the harness's fresh one is, so the current sensor's noise is the same
  // sequence in both (the calibration at rest reads it).
  EXPECT_TRUE(sim.configurePlant(params).ok());
  // The device converts with the harness's constants (SenseScale, the preset's nominal ones): a
  // mismatched sensor is known to neither. Set directly, as SET_RIG would, without a period run.
  protocol::SetRig told = sim.device().rig();
  told.currentGain = static_cast<float>(r.scale.currentGain);
  told.currentOffset = static_cast<float>(r.scale.currentOffset);
  told.supplyRatio = static_cast<float>(r.scale.supplyRatio);
  EXPECT_TRUE(sim.device().configureRig(told).ok());
  host.telemetry.clear();
  EXPECT_TRUE(host.command(closed));
  const auto periods = static_cast<std::size_t>(std::lround(seconds / kTs));
  host.run(static_cast<int>(periods) + 200);  // and the current estimator's 151 at rest
  EXPECT_EQ(host.protocolErrors, 0);
  RunTrace trace;
  std::vector<protocol::Telemetry> run;
  for (const protocol::Telemetry& t : host.telemetry) {
    if (t.mode != protocol::Mode::kClosedLoop || run.size() == periods) continue;
    if ((t.statusFlags & protocol::flags::kCalibrating) != 0) continue;
    run.push_back(t);
    trace.t.push_back(static_cast<double>(trace.t.size()) * kTs);
    trace.reference.push_back(t.reference);
    trace.encoder.push_back(t.measuredPosition);
    trace.estimate.push_back(t.estimatedPosition);
    trace.duty.push_back(t.u);
  }
  EXPECT_EQ(run.size(), periods) << "closed-loop samples";
  if (telemetry) *telemetry = std::move(run);
  return trace;
}

protocol::SetReference stepOf(double metres) {
  protocol::SetReference s;
  s.kind = protocol::ReferenceKind::kStep;
  s.amplitude = static_cast<float>(metres);
  return s;
}

protocol::SetReference sineReference() {  // the replication's: 2 m, 10 s
  protocol::SetReference s;
  s.kind = protocol::ReferenceKind::kSine;
  s.amplitude = 2.0f;
  s.period = 10.0f;
  return s;
}

// Harness and device run the same float MPC on the same model against the same rig; they may
// part only by float rounding in the order of operations, far below the encoder's count
// (2 pi 0.13 m / 2000 = 0.41 mm).
constexpr double kSameRun = 1e-4;  // [m]

}  // namespace

TEST(RigSensorless, HarnessFiguresAreTheDevicesOnTheSameModel) {
  const IdentifiedRig& r = rig("default");
  for (double metres : kStepSizes) {
    const double harness = stepError(r, r.params, Estimator::kSensorless, metres);
    const double device =
        stepFinalError(deviceRun(r, r.params, stepOf(metres), false, 15.0), metres);
    EXPECT_NEAR(harness, device, kSameRun) << metres << " m step";
    char key[48];
    std::snprintf(key, sizeof key, "step_%g_m_final_error_m", metres);
    RecordProperty(key, std::to_string(harness));
  }
  const double harness = trackingRms(sine(r, r.params, Estimator::kSensorless, 30.0), 10.0);
  const double device = trackingRms(deviceRun(r, r.params, sineReference(), true, 30.0), 10.0);
  EXPECT_NEAR(harness, device, kSameRun) << "sine with preview, tracking RMS";
  RecordProperty("sine_preview_rms_m", std::to_string(harness));
}

TEST(RigSensorless, HeavyLoadDriftIsTheDevicesOnTheSameModel) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  const IdentifiedRig& r = rig("heavy_load");
  const double harness =
      driftPerMinute(sine(r, r.params, Estimator::kSensorless, kDriftSeconds), 10.0);
  const double device =
      driftPerMinute(deviceRun(r, r.params, sineReference(), true, kDriftSeconds), 10.0);
  EXPECT_NEAR(harness, device, kSameRun) << "m/min";
  RecordProperty("heavy_load_drift_m_per_min", std::to_string(harness));
}

// The device's sensorless estimate is the paper's: the identified model (double, from rest) run
// open loop on the duty the device applied, the encoder nowhere in it. Checked on a step with
// stiction in it (0.2 m: the wheel sticks, the model moves on) to float precision.
TEST(RigSensorless, DevicesEstimateIsTheModelOpenLoopOnTheAppliedDuty) {
  const IdentifiedRig& r = rig("default");
  std::vector<protocol::Telemetry> samples;
  deviceRun(r, r.params, stepOf(0.2), false, 15.0, &samples);
  const model::StateSpaceXd& m = r.models.linear;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m.A.rows());
  double largest = 0.0, apart = 0.0;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const double y = (m.C.row(0) * x)(0);
    largest = std::max(largest, std::fabs(y));
    apart = std::max(apart, std::fabs(y - samples[k].estimatedPosition));
    x = m.A * x + m.B * static_cast<double>(samples[k].u);
  }
  EXPECT_GT(largest, 0.1);  // it did move
  EXPECT_LE(apart, 1e-4 * largest) << "the estimate left the model's open-loop simulation";
  // The wheel stuck short of where the model believes it is: the estimate is not the encoder.
  EXPECT_GT(std::fabs(samples.back().estimatedPosition - samples.back().measuredPosition), 0.01);
}

// The device's `friction`, `kalman` and `current` (SET_ESTIMATOR) are the harness's: the same
// figures on the same models, so the Must show below holds for the device. `current` also under
// the mismatch (R 20 % hot, 50 mA sensor offset: the device's calibration at rest is the
// harness's).
TEST(RigDevice, CurrentRunsAsInTheHarness) {
  const IdentifiedRig& r = rig("default");
  for (const plant::PlantParams<double>& params : {r.params, mismatched(r.params)}) {
    const char* which = &params == &r.params ? "default" : "mismatch";
    for (double metres : {0.2, 2.0}) {
      const double harness = stepError(r, params, Estimator::kCurrent, metres);
      const double device = stepFinalError(
          deviceRun(r, params, stepOf(metres), false, 15.0, nullptr, Estimator::kCurrent), metres);
      EXPECT_NEAR(harness, device, kSameRun) << which << ", " << metres << " m step";
    }
    const RunTrace harness = sine(r, params, Estimator::kCurrent, 30.0);
    const RunTrace device =
        deviceRun(r, params, sineReference(), true, 30.0, nullptr, Estimator::kCurrent);
    EXPECT_NEAR(trackingRms(harness, 10.0), trackingRms(device, 10.0), kSameRun)
        << which << ", sine tracking RMS";
    EXPECT_NEAR(estimateRms(harness), estimateRms(device), kSameRun)
        << which << ", sine estimate RMS";
  }
}

TEST(RigDevice, FrictionAndKalmanRunAsInTheHarness) {
  const IdentifiedRig& r = rig("default");
  for (Estimator e : {Estimator::kFriction, Estimator::kKalman}) {
    for (double metres : {0.2, 2.0}) {
      const double harness = stepError(r, r.params, e, metres);
      const double device =
          stepFinalError(deviceRun(r, r.params, stepOf(metres), false, 15.0, nullptr, e), metres);
      EXPECT_NEAR(harness, device, kSameRun) << estimatorName(e) << ", " << metres << " m step";
    }
    const RunTrace harness = sine(r, r.params, e, 30.0);
    const RunTrace device = deviceRun(r, r.params, sineReference(), true, 30.0, nullptr, e);
    EXPECT_NEAR(trackingRms(harness, 10.0), trackingRms(device, 10.0), kSameRun)
        << estimatorName(e) << ", sine tracking RMS";
    EXPECT_NEAR(estimateRms(harness), estimateRms(device), kSameRun)
        << estimatorName(e) << ", sine estimate RMS";
  }
}

// Friction feed-forward (SET_ESTIMATOR's flag) on the device is the harness's: same figures.
TEST(RigDevice, FrictionFeedForwardRunsAsInTheHarness) {
  const IdentifiedRig& r = rig("default");
  for (Estimator e : {Estimator::kFriction, Estimator::kCurrent}) {
    for (double metres : {0.2, 2.0}) {
      const double harness = stepError(r, r.params, e, metres, true);
      const double device = stepFinalError(
          deviceRun(r, r.params, stepOf(metres), false, 15.0, nullptr, e, true), metres);
      EXPECT_NEAR(harness, device, kSameRun) << estimatorName(e) << ", " << metres << " m step";
    }
    const RunTrace harness = sine(r, r.params, e, 30.0, true);
    const RunTrace device = deviceRun(r, r.params, sineReference(), true, 30.0, nullptr, e, true);
    EXPECT_NEAR(trackingRms(harness, 10.0), trackingRms(device, 10.0), kSameRun)
        << estimatorName(e) << ", sine tracking RMS";
    EXPECT_NEAR(estimateRms(harness), estimateRms(device), kSameRun)
        << estimatorName(e) << ", sine estimate RMS";
  }
}

// What friction feed-forward does on the default rig, against the same estimator without it:
// the sine bounds still hold with it on (friction: estimate RMS <= 0.03 m, tracking
// within 0.02 m of kalman's; current: 0.01, 0.005) and friction's steps (0.02 m); the figures of
// both are printed and recorded (BENCHMARKS.md). Feed-forward is off by default; with it the
// steps hold their estimators' bounds too (friction 0.02 m, current 0.01 m). Until the
// compensation at rest was gated at a tenth of the dead band or the level (compensate), not at
// the whole dead band, the wheel hunted at every step's target (the MPC's integral action wound
// up to the dead band, the level went on top, the wheel broke away and stopped 1-3 cm on):
// `current` missed by 0.011-0.013 m.
TEST(RigFeedForward, DefaultRig) {
  const IdentifiedRig& r = rig("default");
  const double kalman = trackingRms(sine(r, r.params, Estimator::kKalman, 30.0), 10.0);
  RecordProperty("kalman_sine_preview_rms_m", std::to_string(kalman));
  for (Estimator e : {Estimator::kFriction, Estimator::kCurrent}) {
    for (bool on : {false, true}) {
      const std::string key = std::string(estimatorName(e)) + (on ? "_ff" : "");
      std::string line = key + ": steps";
      for (double metres : kStepSizes) {
        const double error = stepError(r, r.params, e, metres, on);
        char text[32];
        std::snprintf(text, sizeof text, " %+.4f", error);
        line += text;
        RecordProperty(key + "_step_" + std::to_string(metres), std::to_string(error));
      }
      const RunTrace trace = sine(r, r.params, e, 30.0, on);
      char text[96];
      std::snprintf(text, sizeof text, "; sine tracking %.4f, estimate %.4f m RMS",
                    trackingRms(trace, 10.0), estimateRms(trace));
      std::printf("%s%s (kalman %.4f)\n", line.c_str(), text, kalman);
      RecordProperty(key + "_sine_preview_rms_m", std::to_string(trackingRms(trace, 10.0)));
    }
  }
  expectSteps(r, r.params, Estimator::kFriction, 0.02, true);
  expectSine(r, r.params, Estimator::kFriction, 0.03, 0.02, true);
  expectSteps(r, r.params, Estimator::kCurrent, 0.01, true);
  expectSine(r, r.params, Estimator::kCurrent, 0.01, 0.005, true);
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
  ASSERT_TRUE(r.models.motor);
  EXPECT_NEAR(r.models.motor->resistance, 0.6, 0.01 * 0.6);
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
TEST(RigNewPreset, FrictionHoldsTheSameBounds) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  const IdentifiedRig& r = rig("cart_18v");
  expectSteps(r, r.params, Estimator::kFriction, 0.02);
  expectSine(r, r.params, Estimator::kFriction, 0.03, 0.02);
  expectDrift(r, r.params, Estimator::kFriction, 0.5);
}

TEST(RigNewPreset, CurrentHoldsTheSameBounds) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  const IdentifiedRig& r = rig("cart_18v");
  expectSteps(r, r.params, Estimator::kCurrent, 0.01);
  expectSine(r, r.params, Estimator::kCurrent, 0.01, 0.005);
  expectDrift(r, r.params, Estimator::kCurrent, 0.05);
  const plant::PlantParams<double> hot = mismatched(r.params);
  expectSteps(r, hot, Estimator::kCurrent, 0.03);
  expectDrift(r, hot, Estimator::kCurrent, 0.2);
}

// The same bounds over eight other realisations of the rig's noise (the preset's "seed" 11-18,
// each identified afresh, as `replicate --plant` on a copy of the preset would), with 10-minute
// drifts. Before the current estimator fitted the current's lag at rest beside R and waited for
// the wheel to settle after a stop, its R ran 0.4-1.1 % high on every one of them (1.0044-1.0110
// ohm against 1.0) and seed 18 missed: drift 0.097 m/min, 1 m step 0.0109 m. Before the
// calibration at rest lasted as long as the sensor's noise needs (at 100 / 50 periods), the
// calibration's noise missed the sine's estimate RMS on seeds 16 and 17 (0.0146, 0.0133 m).
TEST(RigNewPreset, CurrentHoldsItsStepsAndDriftOverNoiseSeeds) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  for (std::uint32_t seed = 11; seed <= 18; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto r = identify("cart_18v", false, seed);
    expectSteps(*r, r->params, Estimator::kCurrent, 0.01);
    expectSine(*r, r->params, Estimator::kCurrent, 0.01, 0.005);
    EXPECT_LE(driftPerMinute(sine(*r, r->params, Estimator::kCurrent, 600.0), 10.0), 0.05);
    const plant::PlantParams<double> hot = mismatched(r->params);
    expectSteps(*r, hot, Estimator::kCurrent, 0.03);
    EXPECT_LE(driftPerMinute(sine(*r, hot, Estimator::kCurrent, 600.0), 10.0), 0.2);
  }
}

// heavy_load (its 17 % load current, a sagging supply, 80 mA of noise a conversion) over the same
// seeds: at 100 / 50 periods of calibration seed 16 missed a step and the sine's estimate RMS
// (0.0115 m at 0.2 m, 0.0110 m); now that its calibration lasts as its sensor's noise needs
// (205-290 periods in all, of 151 before) the worst are 0.0084 and 0.0074 m (BENCHMARKS.md,
// issue 14 wave 7).
TEST(RigHeavyLoad, CurrentHoldsItsStepsAndSineOverNoiseSeeds) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  for (std::uint32_t seed = 11; seed <= 18; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto r = identify("heavy_load", false, seed);
    expectSteps(*r, r->params, Estimator::kCurrent, 0.01);
    expectSine(*r, r->params, Estimator::kCurrent, 0.01, 0.005);
  }
}

// Under the mismatch the sine's estimate RMS within 0.03 m. Before the calibration at rest took
// 25 periods at its duty (it took 6) this missed at 0.037 m: the few periods at 0.7 A left R 1.5 %
// low (the identified R's prior), 0.01 m/s of back-EMF speed on this rig's 1.6 A. Now, over this
// seed and 8 others of the rig's noise: 0.004-0.027 m (steps <= 0.018 m, drift <= 0.052 m/min).
TEST(RigNewPreset, CurrentEstimateUnderTheMismatch) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  const IdentifiedRig& r = rig("cart_18v");
  EXPECT_LE(estimateRms(sine(r, mismatched(r.params), Estimator::kCurrent, 30.0)), 0.03);
}

// The paper's linear model of every rig is a refinement of its subspace start, never a model
// that simulates the estimation data worse. After issue 13's second wave, PEM took its cost from
// the normal equations alone; with an unstable mode in a step of the search the cost cancelled to
// 0, the search stopped there, and cart_18v's model simulated its own position at -62 % (start:
// 52 %) with a pole at z = 1.008, which no estimator on it could fix.
TEST(RigIdentification, RefinementFitsNoWorseThanItsStart) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  for (const char* preset : {"default", "heavy_load", "cart_18v"}) {
    const IdentifiedRig& r = rig(preset);
    // identifyRig's linear fit: the first segment, 8 Hz zero-phase low-pass, order 4.
    auto first = ident::trim(r.recording.motion, 0, r.recording.segmentStarts[1]);
    ASSERT_TRUE(first.ok());
    ident::Dataset d = first.value();
    ASSERT_EQ(ident::lowpassDataset(d, 2, 8.0).code, ErrorCode::kOk);
    ident::IdentifyOptions io;
    io.order = 4;
    auto fit = ident::identify(d, io);
    ASSERT_TRUE(fit.ok()) << preset;
    auto start = ident::compare(fit->subspace.model, d.u, d.y);
    auto refined = ident::compare(r.models.linear, d.u, d.y);
    ASSERT_TRUE(start.ok() && refined.ok()) << preset;
    for (Eigen::Index o = 0; o < d.ny(); ++o) {
      EXPECT_GE(refined->fit[o], start->fit[o]) << preset << ", output " << o;
    }
  }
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
  ASSERT_TRUE(m.motor);
  EXPECT_NEAR(m.motor->dead_band, 2.0, 0.1);
  EXPECT_NEAR(m.motor->resistance, 0.6, 0.01 * 0.6);
  EXPECT_NEAR(m.motor->back_emf, 0.504 / 0.13, 0.005 * 0.504 / 0.13);
}

// The friction map runs as its own experiment from the Experiment page, inside the device's
// position window, which is 10 m by default (LinkManager::defaultSafetyLimits) and counts from
// the run's start. A staircase 0 -> +25 -> -25 -> 0 % ran 12.3 m out on the default rig and
// faulted there; pairs of levels alternating in sign stay within a few holds' travel.
TEST(RigIdentification, FrictionMapStaysInsideTheDefaultPositionWindow) {
  const double window = 10.0;
  const auto segments = identificationExperiment();
  for (const char* preset : {"default", "heavy_load", "cart_18v"}) {
    const IdentifiedRig& r = rig(preset);
    const Eigen::Index from = r.recording.segmentStarts[1], to = r.recording.segmentStarts[2];
    const auto position = r.recording.motion.y.row(0);
    double farthest = 0;
    for (Eigen::Index k = from; k < to; ++k)
      farthest = std::max(farthest, std::fabs(position[k] - position[from]));
    std::printf("%s: the friction map travels at most %.2f m from its start\n", preset, farthest);
    EXPECT_LT(farthest, window) << preset;
    // and still moves at every level past the friction (its purpose): the largest level drives
    // far more than the encoder's resolution
    EXPECT_GT(farthest, 0.1) << preset;
  }
  EXPECT_EQ(segments[1].kind, signal::ExcitationKind::kAlternatingSteps);
}

// A board without current sensing records no current (NaN in the run CSVs): the friction-aware
// fit still comes, with the dead band 0 (only the current shows it), and no armature, so the
// current estimator is refused by name and the friction estimator runs. (Until now the
// armature fit ran on the readings replicate had zeroed, and failed.)
TEST(RigIdentification, WithoutCurrentReadingsTheFrictionFitAlone) {
  const IdentifiedRig& r = rig("default");
  Recording unsensed = r.recording;
  unsensed.current.setConstant(std::numeric_limits<double>::quiet_NaN());
  unsensed.supply.setConstant(std::numeric_limits<double>::quiet_NaN());
  RigIdentifyOptions o;
  o.linearHorizons = {15};
  o.linearPemIterations = 3;
  o.frictionPemIterations = kOptimised ? 10 : 3;
  const auto models = identifyRig(unsensed, o);
  ASSERT_TRUE(models.ok()) << models.error().message;
  EXPECT_FALSE(models.value().motor);
  EXPECT_EQ(models.value().friction.deadBand, 0.0);
  // The levels as the sensed fit has them (the steady-state map reads them in duty, from the
  // motion alone).
  EXPECT_NEAR(models.value().friction.levelPositive, r.models.friction.levelPositive, 0.5);
  EXPECT_NEAR(models.value().friction.levelNegative, r.models.friction.levelNegative, 0.5);
  DeviceLoop loop;
  const ident::Error refused = loop.configure(models.value(), Estimator::kCurrent);
  EXPECT_NE(refused.message.find("no armature"), std::string::npos) << refused.message;
  EXPECT_EQ(loop.configure(models.value(), Estimator::kFriction).code, ErrorCode::kOk);
}

// A rig whose current sensor clips (tests/data/plants/bench_12v.json: a 12 V bench motor, an
// ACS712-like 185 mV/A around 2.5 V into the 3 V ADC: +2.7 A, where a 12 V stall draws 12 A).
// Its mechanical time constant is the paper's rig's (0.13 s against 0.12 s), so Table 1's MPC
// holds it: `kalman` ends its 2 m step at +0.0009 m. The 2 m step clips its first 10 periods
// of acceleration, a 1 m square wave (6 s period) every edge. Taking the clipped readings as
// true, `current` ended the 2 m step at -0.014 m and drifted 0.064 m/min over the square wave;
// the bounds (steps <= 0.01 m, drift <= 0.05 m/min) hold now that a clipped period
// measures no speed (-0.008 m, 0.039 m/min; -0.006 m, 0.035 m/min since the odometer follows the
// model's travel less its lead). What is left: the 5 m step (100 % duty, 15 periods clipped)
// ends at -0.03 m, from -0.27 m: through the clipped stretch the identified linear model runs
// ahead of the wheel (by about 0.1 m/s of 1-4 m/s, the shape of its response to a hard
// acceleration: at the stretch's end the speeds agree again, so the correction there finds
// little). The sine's 2 m / 10 s never clips here. The preset's other noise seeds: below.
TEST(RigClippingSensor, CurrentHoldsTheStepAndDriftThroughClippedPeriods) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  static const auto r =
      identifyFile(std::string(MOTORLAB_TEST_PLANTS_DIR) + "/bench_12v.json", false);
  EXPECT_NEAR(r->scale.currentRange(), (3.0 - 2.5) / 0.185, 1e-9);
  RunOptions step;
  step.reference.amplitude = 2.0f;
  const RunTrace kalman = run(*r, r->params, Estimator::kKalman, step);
  EXPECT_LE(std::fabs(stepFinalError(kalman, 2.0)), 0.01) << "Table 1 holds the rig";
  const RunTrace current = run(*r, r->params, Estimator::kCurrent, step);
  EXPECT_GE(current.clippedPeriods, 5) << "the step's acceleration clips";
  EXPECT_LE(std::fabs(stepFinalError(current, 2.0)), 0.01);
  RecordProperty("step_2_m_final_error_m", std::to_string(stepFinalError(current, 2.0)));

  RunOptions square;
  square.reference.kind = signal::ReferenceKind::kSquare;
  square.reference.amplitude = 1.0f;
  square.reference.period = 6.0f;
  square.duration = kDriftSeconds;
  const RunTrace edges = run(*r, r->params, Estimator::kCurrent, square);
  EXPECT_GE(edges.clippedPeriods, 100) << "every edge clips";
  const double drift = driftPerMinute(edges, 6.0);
  EXPECT_LE(drift, 0.05) << "[m/min]";
  RecordProperty("square_drift_m_per_min", std::to_string(drift));
  expectDrift(*r, r->params, Estimator::kCurrent, 0.05);
}

// The same rig over its noise seeds 21-28, with the sine's bounds beside the step's and the
// square wave's. Its R / Ke (0.52 V/A per V s/m, 3.4 times the default rig's) makes each mA of
// the current sensor's offset 0.5 mm/s of back-EMF speed: calibrated at rest over 100 / 50
// periods the sine's estimate RMS reached 0.0134 m (3 seeds of 8 over 0.01), the 2 m step missed
// on 2 (-0.0151, -0.0118 m) and the square wave's drift on 2 (0.050, 0.073 m/min). Now the
// calibration lasts as the sensor's noise needs (500 / 250 periods here), the odometer follows
// the wheel's creep after a stop, and a clipped stretch carries the model's travel less its lead.
TEST(RigClippingSensor, CurrentHoldsTheSineStepAndSquareOverNoiseSeeds) {
  if (!kOptimised) GTEST_SKIP() << "optimised builds only (identification under ASan)";
  for (std::uint32_t seed = 21; seed <= 28; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto r =
        identifyFile(std::string(MOTORLAB_TEST_PLANTS_DIR) + "/bench_12v.json", false, seed);
    expectSine(*r, r->params, Estimator::kCurrent, 0.01, 0.005);
    EXPECT_LE(std::fabs(stepError(*r, r->params, Estimator::kCurrent, 2.0)), 0.01);
    RunOptions square;
    square.reference.kind = signal::ReferenceKind::kSquare;
    square.reference.amplitude = 1.0f;
    square.reference.period = 6.0f;
    square.duration = kDriftSeconds;
    EXPECT_LE(driftPerMinute(run(*r, r->params, Estimator::kCurrent, square), 6.0), 0.05)
        << "[m/min]";
  }
}

}  // namespace motorlab::sim::test
