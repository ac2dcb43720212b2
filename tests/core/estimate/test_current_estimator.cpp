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

// The stop test passes below what noise and a resistance error explain of a back-EMF speed (here
// 0.02 m/s), and a wheel decelerating slowly inside the hold band still moves then. On bench_12v
// the odometer stood still through 4 such periods after every forward stroke, 2 mm a stop.
TEST(CurrentEstimator, TheOdometerFollowsTheWheelUntilItHasSettledAfterAStop) {
  // GIVEN twice the friction (a hold band of +-4.96 %, wider than the 2 % dead band) and the
  // device's default current noise, WHEN the wheel runs at 8 % and the drive drops to 3.5 %
  // (inside the band: friction decelerates it by 0.015 m/s a period),
  Current::Config c = rigConfig();
  c.currentNoise = 0.02;
  c.motor.holdDutyPositive *= 2.0;
  c.motor.holdDutyNegative *= 2.0;
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), c).ok());
  motorlab::plant::PlantParams<double> p;
  p.tauC *= 2.0;
  motorlab::plant::Plant<double> rig;
  ASSERT_TRUE(rig.configure(p).ok());
  int stoppedEarly = 0;
  for (double level : {8.0, 3.5}) {
    for (int k = 0; k < 60; ++k) {
      ASSERT_TRUE(e.correct(rig.sampledCurrent(), rig.sampledSupply()).ok());
      stoppedEarly += e.stuck() && !rig.stuck() ? 1 : 0;
      ASSERT_TRUE(e.propagate(duty(level)).ok());
      rig.step(level, 0.02);
    }
  }
  // THEN the stop test passed while the wheel still moved (0.017 m/s over that period), and the
  // odometer at rest is within 0.05 mm of the wheel (standing still from the stop test on, it
  // was 0.35 mm short).
  EXPECT_GE(stoppedEarly, 1);
  EXPECT_TRUE(e.stuck());
  EXPECT_TRUE(rig.stuck());
  EXPECT_NEAR(e.odometer(), rig.position(), 5e-5);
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
  // THEN the 20 % error is down to 0.5 % (a 0.75 % error is cart_18v's 0.05 m/min of drift on
  // its load current; what is left is the identified R's small prior weight), and the wheel
  // never moved.
  EXPECT_TRUE(rig.stuck());
  EXPECT_NEAR(e.resistance(), 0.6, 0.005 * 0.6);
  EXPECT_EQ(e.observeCalibration(0.0, 24.0, 10.0).code, ErrorCode::kInvalidArgument);
}

// At every reversal the MPC ramps the drive through the hold band while the wheel rests, and the
// period's mean current lags each step of it (L/R = 2.5 ms here, on 20 ms periods). R taken as
// (V - L dI/T)/I with the identified L reads that lag wherever the L is off: with an L at half
// the ADC's effective one (cart_18v's identification) it read R 0.5-1 % high, 0.03-0.06 m/min of
// drift on that rig's load current. The lag is fitted beside R from the drive's steps at rest.
TEST(CurrentEstimator, AtRestARampingDriveReadsTheWindingsResistanceWhateverTheIdentifiedL) {
  // GIVEN a rig whose friction holds the wheel up to 7.4 % duty, the estimator told an L of half
  // the effective one (and, in a second run, none),
  motorlab::plant::PlantParams<double> p;
  p.tauC = 1.5;
  const double hold = 100.0 * p.R * p.tauC / (p.Ke * p.vSupply);
  for (const double inductanceShare : {0.5, 0.0}) {
    Current::Config c = rigConfig();
    c.motor.inductance *= inductanceShare;
    c.motor.holdDutyPositive = hold;
    c.motor.holdDutyNegative = -hold;
    Current e;
    ASSERT_TRUE(e.setup(rigModel(), c).ok());
    motorlab::plant::Plant<double> rig;
    ASSERT_TRUE(rig.configure(p).ok());
    // WHEN the drive rests off, then ramps 0.4 % a period from the dead band to 7 % and drops
    // off again, 20 times, alternating in sign (the wheel never moves),
    std::vector<double> u;
    for (int ramp = 0; ramp < 20; ++ramp) {
      u.insert(u.end(), 5, 0.0);
      for (double d = 2.2; d <= 7.0; d += 0.4) u.push_back(ramp % 2 == 0 ? d : -d);
    }
    u.insert(u.end(), 5, 0.0);
    for (const double duty_k : u) {
      ASSERT_TRUE(e.correct(rig.sampledCurrent(), rig.sampledSupply()).ok());
      ASSERT_TRUE(e.propagate(duty(duty_k)).ok());
      rig.step(duty_k, 0.02);
    }
    ASSERT_TRUE(rig.stuck());
    ASSERT_EQ(rig.position(), 0.0);
    // THEN R is the winding's within 0.1 % and the lag is the ADC's: the mean of 20 conversions
    // at 1 ms spacing, the last at the period's end, misses sum_j exp(-j ms / tau) / 20 of a step.
    EXPECT_NEAR(e.resistance(), p.R, 1e-3 * p.R) << "L share " << inductanceShare;
    const double tau = p.L / p.R;
    double lag = 0.0;
    for (int j = 1; j <= 20; ++j) lag += std::exp(-j * 1e-3 / tau) / 20.0;
    EXPECT_NEAR(e.currentLag(), lag, 0.05 * lag) << "L share " << inductanceShare;
  }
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

// A duty between the identified dead band and the bridge's (the fit resolves the band to 0.1 %)
// was either applied or not, and the two readings of the current differ by the whole drive: at
// 2 % of 24 V, 0.12 m/s, 2.4 mm of odometer in one period. Whichever way the identification
// erred, the estimate keeps to the speed the wheel's inertia allows.
TEST(CurrentEstimator, ADutyAtTheDeadBandsEdgeReadsAsTheBridgeAppliedIt) {
  // GIVEN the wheel at speed on 20 %, WHEN the drive ramps down through the bridge's 2 % dead
  // band in 0.1 % steps to -10 % (the MPC bringing it to a stop: 2.05 applied, 1.95 braked),
  std::vector<double> u(60, 20.0);
  for (int k = 0; k <= 200; ++k) u.push_back(10.05 - 0.1 * k);
  const auto odometerError = [&](double identifiedDeadBand) {
    Current::Config c = rigConfig();
    c.motor.deadBand = identifiedDeadBand;
    Current e;
    EXPECT_TRUE(e.setup(rigModel(), c).ok());
    motorlab::plant::Plant<double> rig;
    for (const double duty_k : u) {
      EXPECT_TRUE(e.correct(rig.sampledCurrent(), rig.sampledSupply()).ok());
      EXPECT_TRUE(e.propagate(duty(duty_k)).ok());
      rig.step(duty_k, 0.02);
    }
    EXPECT_TRUE(e.correct(rig.sampledCurrent(), rig.sampledSupply()).ok());
    return e.odometer() - rig.position();
  };
  // THEN with the band identified 0.1 % narrow or wide the odometer ends within 1 mm of where
  // the exact band leaves it (read the identified band's way, the period at 1.95 % adds 3 mm;
  // what stays is R learned at rest from other periods).
  const double exact = odometerError(2.0);
  EXPECT_NEAR(odometerError(1.9), exact, 1e-3);
  EXPECT_NEAR(odometerError(2.1), exact, 1e-3);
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

// The calibration at rest before a run, period by period (the device's and the harness's
// schedule): with the bridge off the offset, then the calibration duty for R, then a period off.
TEST(RestCalibration, OffsetThenResistanceThenAPeriodOffOnTheRig) {
  // GIVEN a current sensor reading 50 mA high and a winding 20 % hotter than identified,
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig(0.5)).ok());
  est::RestCalibration<Current> calibration(25, 6);
  calibration.begin(e);
  EXPECT_EQ(calibration.periods(), 25 + 6 + 1);
  motorlab::plant::Plant<double> rig;
  std::vector<double> duties;
  double current = 0.0, supply = 0.0, u = 0.0;
  while (!calibration.finished()) {
    ASSERT_TRUE(calibration.step(e, current, supply, false, u).ok());
    duties.push_back(u);
    rig.step(u, 0.02);
    current = rig.sampledCurrent() + 0.05;
    supply = rig.sampledSupply();
  }
  // THEN 25 periods off, 6 at the calibration duty, one off; the offset is the rest's 50 mA (the
  // first reading, of the period before, is not used), R has moved most of the way from 0.5 to
  // the winding's 0.6 ohm (the 5 periods after the current's rise, against the prior's weight),
  // and the wheel never moved.
  ASSERT_EQ(duties.size(), 32u);
  for (std::size_t k = 0; k < duties.size(); ++k) {
    EXPECT_EQ(duties[k], k >= 25 && k < 31 ? e.calibrationDuty() : 0.0) << k;
  }
  EXPECT_NEAR(e.currentOffset(), 0.05, 1e-9);
  EXPECT_NEAR(e.resistance(), 0.6, 0.03 * 0.6);
  EXPECT_TRUE(rig.stuck());
  EXPECT_EQ(rig.position(), 0.0);
  double after = u;
  EXPECT_TRUE(calibration.step(e, current, supply, false, after).ok());  // finished: nothing more
  EXPECT_EQ(after, 0.0);
}

TEST(RestCalibration, WithoutRoomInTheHoldBandOnlyTheOffset) {
  // A dead band as wide as the hold band: no duty measures R at rest.
  Current::Config c = rigConfig();
  c.motor.deadBand = c.motor.holdDutyPositive;
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), c).ok());
  EXPECT_EQ(e.calibrationDuty(), 0.0);
  est::RestCalibration<Current> calibration(25, 6);
  calibration.begin(e);
  EXPECT_EQ(calibration.periods(), 25 + 1);
  double u = 1.0;
  int periods = 0;
  while (!calibration.finished()) {
    ASSERT_TRUE(calibration.step(e, 0.02, 24.0, false, u).ok());
    EXPECT_EQ(u, 0.0);
    ++periods;
  }
  EXPECT_EQ(periods, 26);
  EXPECT_NEAR(e.currentOffset(), 0.02, 1e-12);
  EXPECT_EQ(e.resistance(), 0.6);
}

// The calibration's length from the sensor's noise: a mean of n periods at rest leaves
// R s / (Ke sqrt(n)) of back-EMF speed error (s: a period's reading's standard deviation), which
// the run integrates into its position. On bench_12v (R / Ke 0.52, s 11 mA) 100 / 50 periods left
// up to 0.6 mm/s, a 30 s sine's estimate RMS up to 0.014 m (bound 0.01).
namespace {

// The calibration's periods (offset, at its duty) on readings alternating +-spread about a 50 mA
// offset with the bridge off and reading V / R + 50 mA at the duty (R as identified).
struct CalibrationLength {
  int offsetPeriods = 0, drivenPeriods = 0;
  double spread = 0;  // [A] the sample standard deviation of the offset's readings
};
CalibrationLength calibrate(double spread) {
  Current e;
  EXPECT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  est::RestCalibration<Current> calibration(25, 6);
  calibration.begin(e);
  CalibrationLength n;
  std::vector<double> offsetReadings;  // of the periods off before the duty's (used a step later)
  double u = 0.0, reading = 0.0;
  for (int p = 0; !calibration.finished() && p < 1000; ++p) {
    EXPECT_TRUE(calibration.step(e, reading, 24.0, false, u).ok());
    if (u == 0.0) {
      reading = 0.05 + (p % 2 == 0 ? spread : -spread);
      if (n.drivenPeriods == 0) offsetReadings.push_back(reading);
    } else {
      ++n.drivenPeriods;
      reading = 0.05 + 24.0 * u / 100.0 / 0.6;
    }
  }
  EXPECT_TRUE(calibration.finished());
  n.offsetPeriods = static_cast<int>(offsetReadings.size());
  double mean = 0, squares = 0;
  for (double r : offsetReadings) mean += r / static_cast<double>(offsetReadings.size());
  for (double r : offsetReadings) squares += (r - mean) * (r - mean);
  n.spread = std::sqrt(squares / static_cast<double>(offsetReadings.size() - 1));
  return n;
}

}  // namespace

TEST(RestCalibration, ASensorsNoiseLengthensItUpToFiveTimes) {
  const double speedPerAmp = 0.6 / (0.504 / 0.13), tolerance = 2.5e-4;
  // A quiet sensor (3 mA: 0.46 mm/s a period) keeps the minima, 25 / 6 periods;
  const CalibrationLength quiet = calibrate(0.003);
  EXPECT_EQ(quiet.offsetPeriods, 25);
  EXPECT_EQ(quiet.drivenPeriods, 6);
  // a noisier one (10 mA: 1.5 mm/s) calibrates the offset until its mean is within the tolerance
  // (40 periods), and R at the duty for as many, up to five times the minimum (30);
  const CalibrationLength noisy = calibrate(0.01);
  EXPECT_EQ(noisy.offsetPeriods, 40);
  EXPECT_LE(speedPerAmp * noisy.spread / std::sqrt(noisy.offsetPeriods), tolerance);
  EXPECT_GT(speedPerAmp * noisy.spread / std::sqrt(noisy.offsetPeriods - 1), tolerance);
  EXPECT_EQ(noisy.drivenPeriods, 30);
  // and a very noisy one (20 mA) stops at five times the minima (its mean then 1.1 tolerances).
  const CalibrationLength loud = calibrate(0.02);
  EXPECT_EQ(loud.offsetPeriods, 125);
  EXPECT_EQ(loud.drivenPeriods, 30);
  EXPECT_GT(speedPerAmp * loud.spread / std::sqrt(125.0), tolerance);
}

// A current sensor that clips: an ACS712-like 185 mV/A around 2.5 V into the 3 V ADC reads at
// most +2.7 A, and the rig at rest draws 24 V x 40 % / 0.6 ohm = 16 A. The readings are the
// ADC's (core/plant's codes and its rail flag), converted with the sensor's constants.
namespace {

struct ClippingSensor {
  motorlab::plant::Plant<double> rig;
  ClippingSensor() {
    motorlab::plant::PlantParams<double> p;
    p.currentSenseGain = 0.185;
    p.currentSenseOffset = 2.5;
    EXPECT_TRUE(rig.configure(p).ok());
    rig.step(0.0, 0.02);  // a period at rest: the ADC's first means
  }
  double amps() const { return (rig.codeVolts(rig.currentSenseCode()) - 2.5) / 0.185; }
  double volts() const { return rig.codeVolts(rig.supplySenseCode()) / 0.1; }
  bool clipped() const { return rig.currentSenseClipped(); }
};

// |odometer - position| [m] at rest after a hard start (40 %, then a hold at 10 % and a stop),
// the readings' rail flag passed on or not (as the estimator took them before), and the periods
// that clipped.
double errorAfterAHardStart(bool flagged, int& clippedPeriods) {
  Current e;
  EXPECT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  ClippingSensor sensor;
  std::vector<double> u(15, 40.0);
  u.resize(65, 10.0);
  u.resize(115, 0.0);
  double worst = 0;
  clippedPeriods = 0;
  for (const double duty_k : u) {
    clippedPeriods += sensor.clipped() ? 1 : 0;
    EXPECT_TRUE(e.correct(sensor.amps(), sensor.volts(), flagged && sensor.clipped()).ok());
    worst = std::max(worst, std::fabs(e.odometer() - sensor.rig.position()));
    EXPECT_TRUE(e.propagate(duty(duty_k)).ok());
    sensor.rig.step(duty_k, 0.02);
  }
  EXPECT_TRUE(e.stuck());
  std::printf("%s: worst %.4f m, at the end %+.4f m of %.3f m\n", flagged ? "flagged" : "unflagged",
              worst, e.odometer() - sensor.rig.position(), sensor.rig.position());
  return std::fabs(e.odometer() - sensor.rig.position());
}

}  // namespace

TEST(CurrentEstimator, AClippedPeriodMeasuresNoSpeedTheModelCarriesTheEstimate) {
  // GIVEN the clipping sensor, WHEN a 40 % drive starts the wheel from rest (its current at the
  // rail for a run of periods) and it then holds 10 % and stops,
  int clipped = 0, clippedUnflagged = 0;
  const double flagged = errorAfterAHardStart(true, clipped);
  const double unflagged = errorAfterAHardStart(false, clippedUnflagged);
  // THEN the sensor did clip (14 periods), the estimate with the rail flag ends within 5 mm of
  // the wheel after a run of 1.1 m (half the 0.01 m a step must end within; within the clipped
  // stretch the model alone ran 26 mm ahead, and the speed measured after it took that back),
  // and taking the clipped readings as true (the estimator before the flag) ends off by more
  // than 10 times that (0.18 m).
  EXPECT_GE(clipped, 10);
  EXPECT_EQ(clipped, clippedUnflagged);
  EXPECT_LT(flagged, 0.005);
  EXPECT_GT(unflagged, 10 * flagged);
}

TEST(CurrentEstimator, AClippedPeriodAtRestLearnsNothing) {
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  // Settled at rest with the bridge off: a clipped reading is no offset,
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(e.correct(0.0, 24.0).ok());
  ASSERT_TRUE(e.correct(2.7, 24.0, true).ok());
  EXPECT_EQ(e.currentOffset(), 0.0);
  EXPECT_EQ(e.backEmfSpeed(), 0.0);
  // and a drive inside the hold band whose current clips (a tiny range) is no R: the wheel is
  // held whatever the reading, and the resistance stays the identified one.
  for (int k = 0; k < 10; ++k) {
    ASSERT_TRUE(e.propagate(duty(2.3)).ok());
    ASSERT_TRUE(e.correct(0.1, 24.0, true).ok());
    EXPECT_TRUE(e.stuck());
  }
  EXPECT_EQ(e.resistance(), 0.6);
  EXPECT_NEAR(e.currentLag(), rigConfig().motor.inductance / (0.6 * 0.02), 1e-12);
  EXPECT_EQ(e.odometer(), 0.0);
}

TEST(CurrentEstimator, AClippedCurrentInTheDrivesDirectionBreaksAway) {
  // At rest a drive beyond the hold band: a reading at the rail below the breakaway current
  // (half the band's edge, 0.6 A here: a 0.3 A sensor) still says the current is at least that,
  // so the wheel is driven hard;
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  ASSERT_TRUE(e.propagate(duty(40.0)).ok());
  ASSERT_TRUE(e.correct(0.3, 24.0, true).ok());
  EXPECT_FALSE(e.stuck());
  EXPECT_EQ(e.direction(), 1);
  // a reading at the other rail (against the drive) shows no drive: still at rest.
  Current other;
  ASSERT_TRUE(other.setup(rigModel(), rigConfig()).ok());
  ASSERT_TRUE(other.propagate(duty(40.0)).ok());
  ASSERT_TRUE(other.correct(-0.3, 24.0, true).ok());
  EXPECT_TRUE(other.stuck());
}

TEST(RestCalibration, RefusesAClippedReadingByName) {
  // A sensor whose zero sits on the ADC's rail: the calibration at rest cannot measure the offset
  // and says why, in the offset's periods and in R's.
  for (const int clippedPeriod : {3, 27}) {
    Current e;
    ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
    est::RestCalibration<Current> calibration(25, 6);
    calibration.begin(e);
    double u = 0.0;
    motorlab::Status last = motorlab::Status::success();
    for (int p = 0; p <= clippedPeriod && last.ok(); ++p)
      last = calibration.step(e, 0.02, 24.0, p == clippedPeriod, u);
    EXPECT_EQ(last.code, ErrorCode::kInvalidArgument) << clippedPeriod;
    EXPECT_NE(std::strstr(last.message, "rail"), nullptr) << last.message;
    EXPECT_EQ(e.resistance(), 0.6);
  }
  // The first reading (of the period before the calibration) is not used: no refusal.
  Current e;
  ASSERT_TRUE(e.setup(rigModel(), rigConfig()).ok());
  est::RestCalibration<Current> calibration(25, 6);
  calibration.begin(e);
  double u = 0.0;
  EXPECT_TRUE(calibration.step(e, 2.7, 24.0, true, u).ok());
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
