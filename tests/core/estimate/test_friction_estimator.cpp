// The friction-aware sensorless estimator against the physics it claims to replay: the rig's
// linear physics (golden_estimators.py, in a mixed basis) with the friction the DESIGN.md
// constants imply, driven open loop beside the nonlinear rig (core/plant).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "../test_util.hpp"
#include "core/estimate/friction.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/plant/plant.hpp"
#include "golden_estimators.hpp"

namespace est = motorlab::estimate;
namespace model = motorlab::model;
using motorlab::ErrorCode;
using Friction = est::FrictionEstimator<double, 8, 1, 2>;
using Model = Friction::Model;

namespace {

Model rigModel() {
  Model m;
  m.A = motorlab::test::fromRowMajor(golden_estimators::kRigA, 3, 3);
  m.B = motorlab::test::fromRowMajor(golden_estimators::kRigB, 3, 1);
  m.C = motorlab::test::fromRowMajor(golden_estimators::kRigC, 2, 3);
  m.D = Eigen::MatrixXd::Zero(2, 1);
  m.ts = 0.02;
  return m;
}

// The rig's friction in duty: c = 100 R tauC / (Kt Vsupply) = 2.48 % each way, dead band 2 %.
est::FrictionModel<double> rigFriction() {
  est::FrictionModel<double> f;
  f.deadBand = 2.0;
  f.levelPositive = 100.0 * 0.6 * 0.5 / (0.504 * 24.0);
  f.levelNegative = -f.levelPositive;
  return f;
}

Friction::InputVector duty(double u) {
  return Friction::InputVector::Constant(1, u);
}

}  // namespace

TEST(FrictionEstimator, TheRestStateIsThePositionIntegratorsEigenvector) {
  Friction e;
  ASSERT_TRUE(e.setup(rigModel(), rigFriction()).ok());
  const Eigen::MatrixXd expected = motorlab::test::fromRowMajor(golden_estimators::kRigRest, 3, 1);
  EXPECT_LT(motorlab::test::maxAbsDiff(e.restDirection(), expected), 1e-9);
  e.reset(1.5);
  EXPECT_NEAR(e.output()[0], 1.5, 1e-12);
  EXPECT_NEAR(e.output()[1], 0.0, 1e-12);
  EXPECT_TRUE(e.stuck());
}

TEST(FrictionEstimator, GivenADriveInsideTheHoldBandTheWheelStaysPut) {
  Friction e;
  ASSERT_TRUE(e.setup(rigModel(), rigFriction()).ok());
  e.reset(0.7);
  const double held = e.output()[0];
  EXPECT_NEAR(held, 0.7, 1e-12);
  for (double u : {1.0, 2.3, -2.4, 2.47, 0.0, -1.9}) {
    ASSERT_TRUE(e.propagate(duty(u)).ok());
    EXPECT_TRUE(e.stuck()) << u;
    EXPECT_EQ(e.output()[0], held) << u;
    EXPECT_EQ(e.delta().norm(), 0.0) << u;
    EXPECT_EQ(e.effectiveInput(), 0.0) << u;
  }
  // Beyond the level it breaks away, with only the excess driving.
  ASSERT_TRUE(e.propagate(duty(3.0)).ok());
  EXPECT_FALSE(e.stuck());
  EXPECT_EQ(e.direction(), 1);
  EXPECT_NEAR(e.effectiveInput(), 3.0 - rigFriction().levelPositive, 1e-12);
  EXPECT_GT(e.output()[1], 0.0);
}

TEST(FrictionEstimator, OpenLoopItFollowsTheNonlinearRigWhereTheLinearModelCannot) {
  // GIVEN the rig and both estimators on its physics, WHEN duty staircases with holds inside the
  // hold band, reversals and coasting to a stop drive all three open loop,
  Friction friction;
  est::SensorlessEstimator<double, 8, 1, 2> linear;
  ASSERT_TRUE(friction.setup(rigModel(), rigFriction()).ok());
  ASSERT_TRUE(linear.setup(rigModel()).ok());
  motorlab::plant::Plant<double> rig;
  std::vector<double> u;
  for (double level : {6.0, 2.3, 0.0, -4.0, -2.3, 12.0, 1.0, -8.0, 3.5, 0.0}) {
    for (int k = 0; k < 75; ++k) u.push_back(level);
  }
  double worstFriction = 0, worstLinear = 0, travel = 0;
  int stuckAgree = 0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    rig.step(u[k], 0.02);
    ASSERT_TRUE(friction.propagate(duty(u[k])).ok());
    ASSERT_TRUE(linear.propagate(duty(u[k])).ok());
    worstFriction = std::max(worstFriction, std::fabs(friction.output()[0] - rig.position()));
    worstLinear = std::max(worstLinear, std::fabs(linear.output()[0] - rig.position()));
    travel = std::max(travel, std::fabs(rig.position()));
    stuckAgree += friction.stuck() == rig.stuck() ? 1 : 0;
  }
  // THEN the friction-aware estimate stays within 1 % of the largest excursion (here ~1 m) and
  // sticks when the rig does (but for the periods that straddle a stop), while the linear
  // model's errs by tens of times that.
  EXPECT_GT(travel, 0.5);
  EXPECT_LT(worstFriction, 0.01 * travel);
  EXPECT_GT(worstLinear, 20 * worstFriction);
  EXPECT_GT(stuckAgree, static_cast<int>(u.size()) - 20);
}

TEST(FrictionEstimator, DrivenThroughZeroBeyondTheOtherLevelItReverses) {
  Friction e;
  ASSERT_TRUE(e.setup(rigModel(), rigFriction()).ok());
  for (int k = 0; k < 50; ++k) ASSERT_TRUE(e.propagate(duty(8.0)).ok());
  ASSERT_EQ(e.direction(), 1);
  int k = 0;
  while (e.direction() == 1 && k++ < 100) ASSERT_TRUE(e.propagate(duty(-20.0)).ok());
  EXPECT_EQ(e.direction(), -1);
  EXPECT_FALSE(e.stuck());
}

TEST(FrictionEstimator, RejectsWhatItCannotRun) {
  Friction e;
  EXPECT_EQ(e.propagate(duty(1.0)).code, ErrorCode::kNotSetUp);
  est::FrictionModel<double> inverted = rigFriction();
  std::swap(inverted.levelPositive, inverted.levelNegative);
  motorlab::Status s = e.setup(rigModel(), inverted);
  EXPECT_EQ(s.code, ErrorCode::kInvalidArgument);
  EXPECT_NE(std::strstr(s.message, "levelNegative"), nullptr);
  est::FrictionModel<double> negativeBand = rigFriction();
  negativeBand.deadBand = -1;
  EXPECT_NE(std::strstr(e.setup(rigModel(), negativeBand).message, "deadBand"), nullptr);
  Model stable = rigModel();
  stable.A *= 0.9;  // no eigenvalue at z = 1: no rest state
  s = e.setup(stable, rigFriction());
  EXPECT_NE(std::strstr(s.message, "integrator"), nullptr) << s.message;
  // Two inputs (only a host model with dynamic sizes can hold them).
  est::FrictionEstimator<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic> host;
  model::StateSpaceXd twoInputs;
  twoInputs.A = rigModel().A;
  twoInputs.B = Eigen::MatrixXd::Ones(3, 2);
  twoInputs.C = rigModel().C;
  twoInputs.D = Eigen::MatrixXd::Zero(2, 2);
  twoInputs.ts = 0.02;
  EXPECT_EQ(host.setup(twoInputs, rigFriction()).code, ErrorCode::kDimensionMismatch);
  ASSERT_TRUE(e.setup(rigModel(), rigFriction()).ok());
  EXPECT_EQ(e.propagate(duty(NAN)).code, ErrorCode::kNotFinite);
}

// Friction feed-forward: the level of the direction of motion on top of the planned duty; at
// rest the planned drive's direction once it passes a tenth of the larger of the dead band and
// that direction's level (here 0.25 % forward, 0.225 % backward), nothing below.
TEST(FrictionFeedForward, AddsTheLevelOfTheDirectionOfMotionAndNothingForANearZeroDriveAtRest) {
  est::FrictionModel<double> f;
  f.deadBand = 2.0;
  f.levelPositive = 2.5;
  f.levelNegative = -2.25;
  EXPECT_DOUBLE_EQ(f.compensate(10.0, +1), 12.5);
  EXPECT_DOUBLE_EQ(f.compensate(-1.0, +1), 1.5);  // braking while moving forward: friction helps
  EXPECT_DOUBLE_EQ(f.compensate(-10.0, -1), -12.25);
  EXPECT_DOUBLE_EQ(f.compensate(3.0, 0), 5.5);  // at rest, driven forward: breaks away
  EXPECT_DOUBLE_EQ(f.compensate(-2.0, 0), -4.25);
  EXPECT_DOUBLE_EQ(f.compensate(1.9, 0), 4.4);  // inside the dead band, past the gate
  EXPECT_DOUBLE_EQ(f.compensate(0.3, 0), 2.8);
  EXPECT_DOUBLE_EQ(f.compensate(0.25, 0), 0.25);  // at the gate: as planned
  EXPECT_DOUBLE_EQ(f.compensate(-0.23, 0), -2.48);
  EXPECT_DOUBLE_EQ(f.compensate(-0.2, 0), -0.2);
  EXPECT_DOUBLE_EQ(f.compensate(-0.01, 0), -0.01);
  EXPECT_DOUBLE_EQ(f.compensate(0.0, 0), 0.0);
  // Without a dead band (a board without current sensing) the gate is the level's tenth.
  f.deadBand = 0.0;
  EXPECT_DOUBLE_EQ(f.compensate(0.2, 0), 0.2);
  EXPECT_DOUBLE_EQ(f.compensate(0.3, 0), 2.8);
}
