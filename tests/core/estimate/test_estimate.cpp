#include <gtest/gtest.h>

#include <cstring>
#include <memory>

#include "../test_util.hpp"
#include "core/estimate/kalman.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/model/analysis.hpp"
#include "core/model/paper_model.hpp"
#include "core/mpc/mpc.hpp"
#include "core/signal/excitation.hpp"
#include "golden_core.hpp"

namespace model = motorlab::model;
namespace est = motorlab::estimate;
using motorlab::ErrorCode;
using Model = model::StateSpace<double, 8, 1, 2>;
using Sensorless = est::SensorlessEstimator<double, 8, 1, 2>;
using Kalman = est::KalmanEstimator<double, 8, 1, 2>;

namespace {
Model discretePaper() {
  Model d;
  EXPECT_TRUE(model::c2dZoh(model::paperModel<Model>(), 0.02, d).ok());
  return d;
}
}  // namespace

TEST(Sensorless, IsTheModelDrivenByTheAppliedInput) {
  const Model m = discretePaper();
  Sensorless e;
  ASSERT_TRUE(e.setup(m).ok());
  motorlab::signal::Excitation<double> ex;
  ASSERT_TRUE(ex.reset({}).ok());
  // Reference: the model simulated by the host analysis code over the same input.
  model::StateSpaceXd dx;
  dx.A = m.A; dx.B = m.B; dx.C = m.C; dx.D = m.D; dx.ts = m.ts;
  Eigen::MatrixXd u(1, 500);
  for (int k = 0; k < 500; ++k) u(0, k) = ex.next();
  Eigen::MatrixXd y;
  Eigen::VectorXd xEnd;
  ASSERT_TRUE(model::simulate(dx, u, Eigen::VectorXd::Zero(4), y, &xEnd).ok());
  Eigen::VectorXd prev = Eigen::VectorXd::Zero(4);
  for (int k = 0; k < 500; ++k) {
    EXPECT_NEAR(e.output()[0], y(0, k), 1e-9 * (1 + std::abs(y(0, k))));
    Sensorless::InputVector uk = Sensorless::InputVector::Constant(1, u(0, k));
    prev = e.state();
    ASSERT_TRUE(e.propagate(uk).ok());
    // Delta is what the MPC's augmented state needs: x(k+1) - x(k).
    EXPECT_LT((e.delta() - (e.state() - prev)).norm(), 1e-15);
  }
  EXPECT_LT((e.state() - xEnd).norm(), 1e-9 * (1 + xEnd.norm()));
}

TEST(Sensorless, RejectsBadInput) {
  Sensorless e;
  Sensorless::InputVector u = Sensorless::InputVector::Constant(1, 1.0);
  EXPECT_EQ(e.propagate(u).code, ErrorCode::kNotSetUp);
  Model m = discretePaper();
  m.ts = 0;
  EXPECT_EQ(e.setup(m).code, ErrorCode::kInvalidArgument);
  ASSERT_TRUE(e.setup(discretePaper()).ok());
  u[0] = std::numeric_limits<double>::infinity();
  const motorlab::Status s = e.propagate(u);
  EXPECT_EQ(s.code, ErrorCode::kNotFinite);
  EXPECT_NE(std::strstr(s.message, "u"), nullptr);
}

TEST(Kalman, SteadyStateGainMatchesScipyDare) {
  Kalman kf;
  ASSERT_TRUE(kf.setup(discretePaper(), {}).ok());
  const Eigen::MatrixXd expected = motorlab::test::fromRowMajor(golden::kKalmanGain, 4, 1);
  EXPECT_LT(motorlab::test::maxAbsDiff(kf.gain(), expected) / expected.cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Kalman, GivenAWrongModelWhenTheEncoderCorrectsThenTheEstimateStaysOnTheTruth) {
  // GIVEN a "true" plant whose input gain is 20 % higher than the model's
  const Model m = discretePaper();
  Model truth = m;
  truth.B *= 1.2;
  Kalman kf;
  Sensorless open;
  ASSERT_TRUE(kf.setup(m, {}).ok());
  ASSERT_TRUE(open.setup(m).ok());
  motorlab::signal::Excitation<double> ex;
  ASSERT_TRUE(ex.reset({}).ok());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(4);
  double worstKf = 0, worstOpen = 0;
  const double lsb = 2 * 3.14159265358979 * 0.13 / 2000;  // encoder resolution [m]
  for (int k = 0; k < 2000; ++k) {
    const double pos = (truth.C * x)(0);
    Kalman::OutputVector meas(1);
    meas << std::round(pos / lsb) * lsb;  // quantised like the encoder
    ASSERT_TRUE(kf.correct(meas).ok());
    worstKf = std::max(worstKf, std::abs(kf.output()[0] - pos));
    worstOpen = std::max(worstOpen, std::abs(open.output()[0] - pos));
    const double u = ex.next();
    Kalman::InputVector uk = Kalman::InputVector::Constant(1, u);
    ASSERT_TRUE(kf.propagate(uk).ok());
    ASSERT_TRUE(open.propagate(uk).ok());
    x = truth.A * x + truth.B * u;
  }
  // THEN the corrected estimate stays within a few encoder counts while the sensorless one drifts.
  EXPECT_LT(worstKf, 20 * lsb);
  EXPECT_GT(worstOpen, 50 * worstKf);
}

TEST(Kalman, RejectsBadConfigurationByName) {
  Kalman kf;
  est::KalmanConfig<double, 2> c;
  c.measuredOutputs = 3;
  motorlab::Status s = kf.setup(discretePaper(), c);
  EXPECT_EQ(s.code, ErrorCode::kInvalidArgument);
  EXPECT_NE(std::strstr(s.message, "measuredOutputs"), nullptr);
  c = {};
  c.inputNoiseVariance = -1;
  s = kf.setup(discretePaper(), c);
  EXPECT_NE(std::strstr(s.message, "inputNoiseVariance"), nullptr);
  c = {};
  c.measurementNoiseVariance = Kalman::OutputVector::Constant(1, 0.0);
  s = kf.setup(discretePaper(), c);
  EXPECT_NE(std::strstr(s.message, "measurementNoiseVariance"), nullptr);
  Kalman::OutputVector meas(2);
  meas << 0, 0;
  EXPECT_EQ(kf.correct(meas).code, ErrorCode::kNotSetUp);
}
