// The Kalman gain by structure-preserving doubling on a model whose poles sit near z = 1 (as a
// rig with a load torque identifies), against scipy.linalg.solve_discrete_are
// (golden_estimators.py): fixed-point iteration of the Riccati equation needs ~10^5 sweeps here.
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include "core/estimate/kalman.hpp"
#include "golden_estimators.hpp"

namespace est = motorlab::estimate;

namespace {

template <typename Kalman>
typename Kalman::Model nearIntegrators() {
  using S = typename Kalman::Model::Scalar;
  typename Kalman::Model m;
  m.A = motorlab::test::fromRowMajor(golden_estimators::kNearA, 4, 4).cast<S>();
  m.B = motorlab::test::fromRowMajor(golden_estimators::kNearB, 4, 1).cast<S>();
  m.C = motorlab::test::fromRowMajor(golden_estimators::kNearC, 2, 4).cast<S>();
  m.D = Eigen::MatrixXd::Zero(2, 1).cast<S>();
  m.ts = S(0.02);
  return m;
}

template <typename S>
est::KalmanConfig<S, 2> bothOutputsMeasured() {
  est::KalmanConfig<S, 2> c;
  c.measuredOutputs = 2;
  c.inputNoiseVariance = S(1);
  c.stateNoiseVariance = S(1e-8);
  c.measurementNoiseVariance.resize(2);
  c.measurementNoiseVariance << S(1e-8), S(3.8e-5);
  c.maxIterations = 100;  // doubling steps: each squares the horizon covered
  c.tolerance = S(1e-9);
  return c;
}

}  // namespace

TEST(KalmanDoubling, NearIntegratorsMatchScipyDareWithinAHundredSteps) {
  using Kalman = est::KalmanEstimator<double, 8, 1, 2>;
  Kalman kf;
  ASSERT_TRUE(kf.setup(nearIntegrators<Kalman>(), bothOutputsMeasured<double>()).ok());
  const Eigen::MatrixXd expected = motorlab::test::fromRowMajor(golden_estimators::kNearGain, 4, 2);
  EXPECT_LT(motorlab::test::maxAbsDiff(kf.gain(), expected) / expected.cwiseAbs().maxCoeff(), 1e-6);
}

TEST(KalmanDoubling, TheDevicesFloatGainAgreesToFloatPrecision) {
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
