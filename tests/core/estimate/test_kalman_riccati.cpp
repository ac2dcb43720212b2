// The Kalman gain (Newton's method on the filter DARE, kalman.hpp) on models whose poles sit near
// z = 1 (as a rig with a load torque identifies), against scipy.linalg.solve_discrete_are
// (golden_estimators.py): fixed-point iteration of the Riccati equation needs ~10^5 sweeps here.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <random>
#include <string>

#include "../test_util.hpp"
#include "core/estimate/kalman.hpp"
#include "golden_estimators.hpp"

namespace est = motorlab::estimate;

namespace {

template <typename Kalman>
typename Kalman::Model modelOf(const double* a, const double* b, const double* c) {
  using S = typename Kalman::Model::Scalar;
  typename Kalman::Model m;
  m.A = motorlab::test::fromRowMajor(a, 4, 4).cast<S>();
  m.B = motorlab::test::fromRowMajor(b, 4, 1).cast<S>();
  m.C = motorlab::test::fromRowMajor(c, 2, 4).cast<S>();
  m.D = Eigen::MatrixXd::Zero(2, 1).cast<S>();
  m.ts = S(0.02);
  return m;
}

template <typename Kalman>
typename Kalman::Model nearIntegrators() {
  return modelOf<Kalman>(golden_estimators::kNearA, golden_estimators::kNearB,
                         golden_estimators::kNearC);
}

// Poles 1, 1.0000214, 0.957, 0.851: identified at order 4 on a 12 V bench rig with a load.
template <typename Kalman>
typename Kalman::Model benchRig() {
  return modelOf<Kalman>(golden_estimators::kBenchA, golden_estimators::kBenchB,
                         golden_estimators::kBenchC);
}

template <typename S>
est::KalmanConfig<S, 2> bothOutputsMeasured() {
  est::KalmanConfig<S, 2> c;
  c.measuredOutputs = 2;
  c.inputNoiseVariance = S(1);
  c.stateNoiseVariance = S(1e-8);
  c.measurementNoiseVariance.resize(2);
  c.measurementNoiseVariance << S(1e-8), S(3.8e-5);
  c.maxIterations = 100;  // as the current estimator's
  c.tolerance = S(1e-9);
  return c;
}

}  // namespace

TEST(KalmanRiccati, NearIntegratorsMatchScipyDareWithinAHundredSteps) {
  using Kalman = est::KalmanEstimator<double, 8, 1, 2>;
  Kalman kf;
  ASSERT_TRUE(kf.setup(nearIntegrators<Kalman>(), bothOutputsMeasured<double>()).ok());
  const Eigen::MatrixXd expected = motorlab::test::fromRowMajor(golden_estimators::kNearGain, 4, 2);
  EXPECT_LT(motorlab::test::maxAbsDiff(kf.gain(), expected) / expected.cwiseAbs().maxCoeff(), 1e-6);
}

TEST(KalmanRiccati, TheDevicesFloatGainAgreesToFloatPrecision) {
  using Kalman = est::KalmanEstimator<float, 6, 1, 2>;
  Kalman kf;
  est::KalmanConfig<float, 2> c = bothOutputsMeasured<float>();
  c.tolerance = 1e-6f;
  ASSERT_TRUE(kf.setup(nearIntegrators<Kalman>(), c).ok());
  const Eigen::MatrixXd expected = motorlab::test::fromRowMajor(golden_estimators::kNearGain, 4, 2);
  // Float cannot resolve this DARE to double's 1e-6; within 1 % the filter's error variance
  // moves only to second order.
  EXPECT_LT(motorlab::test::maxAbsDiff(kf.gain(), expected) / expected.cwiseAbs().maxCoeff(), 1e-2);
}

// The current estimator's filter on the bench rig's model (position and back-EMF speed measured,
// R 2 ohm, Ke 5 V/(m/s), 0.02 A of current noise): the device refused it ("singular") while
// the Riccati equation was solved by doubling, which float could not carry through its two poles
// at z = 1. Double to scipy's 1e-6, float to 1 %, both within the current estimator's 100 steps.
template <typename S>
est::KalmanConfig<S, 2> currentEstimatorsFilter() {
  est::KalmanConfig<S, 2> c = bothOutputsMeasured<S>();
  const double speedSigma = 2.0 * 0.02 / 5.0;
  c.measurementNoiseVariance << S(1e-8), S(speedSigma * speedSigma);
  return c;
}

// The gain set up on the bench rig's model, relative to scipy's (largest entry's scale).
template <typename Kalman>
void expectBenchGainWithin(const est::KalmanConfig<typename Kalman::Model::Scalar, 2>& c,
                           double relative) {
  Kalman kf;
  const motorlab::Status s = kf.setup(benchRig<Kalman>(), c);
  ASSERT_TRUE(s.ok()) << s.message;
  const Eigen::MatrixXd expected =
      motorlab::test::fromRowMajor(golden_estimators::kBenchGain, 4, 2);
  EXPECT_LT(motorlab::test::maxAbsDiff(kf.gain(), expected) / expected.cwiseAbs().maxCoeff(),
            relative);
}

TEST(KalmanRiccati, TwoPolesAtOneOfABenchRigMatchScipyDare) {
  expectBenchGainWithin<est::KalmanEstimator<double, 8, 1, 2>>(currentEstimatorsFilter<double>(),
                                                               1e-6);
}

TEST(KalmanRiccati, TwoPolesAtOneOfABenchRigSetUpInFloatAsOnTheDevice) {
  est::KalmanConfig<float, 2> c = currentEstimatorsFilter<float>();
  c.tolerance = 1e-6f;  // the device's (protocol/core_config.hpp)
  expectBenchGainWithin<est::KalmanEstimator<float, 6, 1, 2>>(c, 1e-2);
}

// No stabilising gain exists when an integrator is not seen by the measured output: the setup
// fails with a message that says so, and within its step cap.
TEST(KalmanRiccati, AnUndetectableIntegratorIsRefusedWithAReason) {
  using Kalman = est::KalmanEstimator<double, 8, 1, 2>;
  Kalman::Model m;
  m.A = (Eigen::MatrixXd(2, 2) << 1.0, 0.0, 0.0, 0.9).finished();
  m.B = (Eigen::MatrixXd(2, 1) << 0.01, 0.02).finished();
  m.C = (Eigen::MatrixXd(1, 2) << 0.0, 1.0).finished();
  m.D = Eigen::MatrixXd::Zero(1, 1);
  m.ts = 0.02;
  est::KalmanConfig<double, 2> c;
  c.maxIterations = 200;
  Kalman kf;
  const motorlab::Status s = kf.setup(m, c);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message).find("detectable"), std::string::npos) << s.message;
  EXPECT_FALSE(kf.isSetUp());
}

// No silently wrong gain: on random models of order 2..6 with the integrator and, in most, a
// second pole within 1e-4 of z = 1, one or two outputs measured, every gain setup() returns in
// double stabilises the filter's loop (|eig(A (I - K Cm))| < 1) and every float gain is within
// 2 % of double's. Doubling alone returned 7 double gains of 400 that did not stabilise
// (|z| up to 1.00005) and 89 float gains more than 2 % off (up to 32x); those are refusals now.
// Double must set up at least 95 % of them and float three quarters (it reached 98 % / 78 %).
TEST(KalmanRiccati, RandomModelsWithPolesNearOneGetAStabilisingGainOrARefusal) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0, 1);
  std::uniform_real_distribution<double> uniform(0, 1);
  const int total = 400;
  int doubleOk = 0, floatOk = 0;
  for (int t = 0; t < total; ++t) {
    const int n = 2 + t % 5, nm = 1 + (t / 5) % 2;
    Eigen::MatrixXd basis(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) basis(i, j) = normal(rng);
    Eigen::VectorXd poles(n);
    poles[0] = 1.0;
    for (int i = 1; i < n; ++i)
      poles[i] = (i == 1 && uniform(rng) < 0.7) ? 1.0 + (uniform(rng) - 0.5) * 2e-4
                                                : 0.2 + 0.79 * uniform(rng);
    const Eigen::MatrixXd a = basis * poles.asDiagonal() * basis.inverse();
    Eigen::MatrixXd b(n, 1), c(2, n);
    for (int i = 0; i < n; ++i) b(i, 0) = 0.01 * normal(rng);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < n; ++j) c(i, j) = normal(rng);
    const auto gainOf = [&](auto scalar, Eigen::MatrixXd& gain) {
      using S = decltype(scalar);
      using Kalman = est::KalmanEstimator<S, 6, 1, 2>;
      typename Kalman::Model m;
      m.A = a.cast<S>();
      m.B = b.cast<S>();
      m.C = c.cast<S>();
      m.D = Eigen::MatrixXd::Zero(2, 1).cast<S>();
      m.ts = S(0.02);
      est::KalmanConfig<S, 2> config;
      config.measuredOutputs = nm;
      config.measurementNoiseVariance.resize(nm);
      config.measurementNoiseVariance[0] = S(1e-8);
      if (nm > 1) config.measurementNoiseVariance[1] = S(4e-5);
      config.maxIterations = 5000;  // the device's (protocol/core_config.hpp)
      config.tolerance = sizeof(S) == 4 ? S(1e-6) : S(1e-9);
      Kalman kf;
      if (!kf.setup(m, config).ok()) return false;
      gain = kf.gain().template cast<double>();
      return true;
    };
    Eigen::MatrixXd gainDouble, gainFloat;
    const bool inDouble = gainOf(0.0, gainDouble), inFloat = gainOf(0.0f, gainFloat);
    doubleOk += inDouble;
    floatOk += inFloat;
    if (inDouble) {
      const Eigen::MatrixXd loop =
          a * (Eigen::MatrixXd::Identity(n, n) - gainDouble * c.topRows(nm));
      EXPECT_LT(loop.eigenvalues().cwiseAbs().maxCoeff(), 1.0) << "model " << t;
    }
    if (inDouble && inFloat) {
      EXPECT_LT(motorlab::test::maxAbsDiff(gainFloat, gainDouble) /
                    gainDouble.cwiseAbs().maxCoeff(),
                0.02)
          << "model " << t;
    }
  }
  std::printf("random models: double set up %d / %d, float %d / %d\n", doubleOk, total, floatOk,
              total);
  EXPECT_GE(doubleOk, total * 95 / 100);
  EXPECT_GE(floatOk, total * 3 / 4);
}
