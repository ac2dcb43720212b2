// The back-EMF estimator fed with what the rig's ADC averages (core/plant's true current and
// supply at the conversion instants, so the estimator's arithmetic is tested apart from the
// sensor's quantisation), with the DESIGN.md constants as the "identified" ones.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "../test_util.hpp"
#include "core/estimate/current.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/plant/plant.hpp"
#include "golden_estimators.hpp"

namespace est = motorlab::estimate;
using motorlab::ErrorCode;
using Current = est::CurrentEstimator<double, 8, 1, 2>;
using Model = Current::Model;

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

// The rig's constants: R, Ke at the wheel (0.504 / 0.13 V per m/s), the effective L of a mean
// over 20 conversions that end with the period (L - R T / (2 * 20)), the friction's hold band
// in duty (100 R tauC / (Kt Vs) = 2.48 %) and the 2 % dead band.
Current::Config rigConfig(double resistance = 0.6) {
  Current::Config c;
  c.motor.resistance = resistance;
  c.motor.inductance = 1.5e-3 - 0.6 * 0.02 / 40.0;
  c.motor.backEmf = 0.504 / 0.13;
  c.motor.deadBand = 2.0;
  c.motor.holdDutyPositive = 100.0 * 0.6 * 0.5 / (0.504 * 24.0);
  c.motor.holdDutyNegative = -c.motor.holdDutyPositive;
  c.currentNoise = 0.01;
  return c;
}

Current::InputVector duty(double u) {
  return Current::InputVector::Constant(1, u);
}

}  // namespace

TEST(CurrentEstimator, ItsOdometerFollowsTheRigWhereTheLinearModelCannot) {
  // GIVEN the estimator and the paper's open-loop model on the same physics, WHEN a duty
  // profile with accelerations, holds, reversals and stops drives the rig,
  Current e;
  est::SensorlessEstimator<double, 8, 1, 2> linear;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  ASSERT_TRUE(linear.setup(rigModel()).ok());
  motorlab::plant::Plant<double> rig;
  std::vector<double> u;
  for (double level : {5.0, 15.0, 2.2, -9.0, -2.3, 25.0, 0.0, -4.0, 0.0}) {
    for (int k = 0; k < 50; ++k) u.push_back(level);
  }
  double worst = 0, worstLinear = 0, travel = 0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    ASSERT_TRUE(e.correct(rig.sampledCurrent(), rig.sampledSupply()).ok());
    worst = std::max(worst, std::fabs(e.output()[0] - rig.position()));
    worstLinear = std::max(worstLinear, std::fabs(linear.output()[0] - rig.position()));
    travel = std::max(travel, std::fabs(rig.position()));
    ASSERT_TRUE(e.propagate(duty(u[k])).ok());
    ASSERT_TRUE(linear.propagate(duty(u[k])).ok());
    rig.step(u[k], 0.02);
  }
  // THEN the estimate stays within 5 mm of a 1.5 m excursion (half the 0.01 m a step must end
  // within), the linear model's is off by more than 20 times that, and the stops read as stops.
  EXPECT_GT(travel, 1.0);
  EXPECT_LT(worst, 0.005);
  EXPECT_GT(worstLinear, 20 * worst);
  EXPECT_TRUE(e.stuck());
  EXPECT_EQ(e.backEmfSpeed(), 0.0);
}

TEST(CurrentEstimator, AtRestItMeasuresTheWindingsResistance) {
  // GIVEN an identified R 20 % below the winding's (a hot motor), WHEN the calibration duty is
  // held at rest for a few periods,
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig(0.48)).ok());
  const double cal = e.calibrationDuty();
  EXPECT_NEAR(cal, 0.5 * (2.0 + rigConfig().motor.holdDutyPositive), 1e-12);
  motorlab::plant::Plant<double> rig;
  rig.step(cal, 0.02);  // the current's rise: not used
  for (int k = 0; k < 5; ++k) {
    rig.step(cal, 0.02);
    ASSERT_TRUE(e.observeCalibration(rig.sampledCurrent(), rig.sampledSupply(), cal).ok());
  }
  // THEN the 20 % error is down to 2 % (what is left is the identified R's small prior weight;
  // samples at rest during the run take it further), and the wheel never moved.
  EXPECT_TRUE(rig.stuck());
  EXPECT_NEAR(e.resistance(), 0.6, 0.02 * 0.6);
  EXPECT_EQ(e.observeCalibration(0.0, 24.0, 10.0).code, ErrorCode::kInvalidArgument);
}

TEST(CurrentEstimator, AStuckWheelStaysStuckUntilTheCurrentShowsABreakaway) {
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  // A drive beyond the band that draws no current (the bridge's dead band was wider than
  // thought): still at rest, the odometer unmoved.
  ASSERT_TRUE(e.propagate(duty(3.0)).ok());
  ASSERT_TRUE(e.correct(0.0, 24.0).ok());
  EXPECT_TRUE(e.stuck());
  EXPECT_EQ(e.odometer(), 0.0);
  // The same drive with its stall current (V / R = 1.2 A): it breaks away.
  ASSERT_TRUE(e.propagate(duty(3.0)).ok());
  ASSERT_TRUE(e.correct(1.2, 24.0).ok());
  EXPECT_FALSE(e.stuck());
}

TEST(CurrentEstimator, TheSensorsOffsetIsTheMeanAtRestAndEachRunTakesItAfresh) {
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  for (double a : {0.04, 0.06, 0.05, 0.05}) e.observeOffset(a);
  EXPECT_NEAR(e.currentOffset(), 0.05, 1e-12);
  e.restart();
  EXPECT_NEAR(e.currentOffset(), 0.05, 1e-12);  // kept until new readings come
  e.observeOffset(-0.02);
  EXPECT_NEAR(e.currentOffset(), -0.02, 1e-12);
  // With the offset removed, a sensor reading 50 mA high at rest gives no speed.
  ASSERT_TRUE(e.correct(-0.02, 24.0).ok());
  EXPECT_EQ(e.backEmfSpeed(), 0.0);
}

TEST(CurrentEstimator, RejectsBadConfigurationByName) {
  Current e;
  EXPECT_EQ(e.correct(0.0, 24.0).code, ErrorCode::kNotSetUp);
  const auto message = [&](void (*change)(Current::Config&)) {
    Current::Config c = rigConfig();
    change(c);
    return std::string(e.setup(rigModel(), c).message);
  };
  EXPECT_NE(message([](auto& c) { c.motor.resistance = 0; }).find("motor.resistance"),
            std::string::npos);
  EXPECT_NE(message([](auto& c) { c.motor.backEmf = -1; }).find("motor.backEmf"),
            std::string::npos);
  EXPECT_NE(message([](auto& c) { c.motor.holdDutyNegative = 5; }).find("holdDutyNegative"),
            std::string::npos);
  EXPECT_NE(message([](auto& c) { c.currentNoise = 0; }).find("currentNoise"), std::string::npos);
  EXPECT_NE(message([](auto& c) { c.holdMargin = 0.7; }).find("holdMargin"), std::string::npos);
  EXPECT_NE(message([](auto& c) { c.resistanceMemory = 0; }).find("resistanceMemory"),
            std::string::npos);
  EXPECT_NE(message([](auto& c) { c.motor.inductance = NAN; }).find("NaN"), std::string::npos);
  Model speedless = rigModel();
  speedless.C = speedless.C.topRows(1).eval();
  speedless.D = Eigen::MatrixXd::Zero(1, 1);
  EXPECT_EQ(e.setup(speedless, rigConfig()).code, ErrorCode::kDimensionMismatch);
  ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  EXPECT_EQ(e.correct(NAN, 24.0).code, ErrorCode::kNotFinite);
}
