// Sensorless estimation from the motor current: back-EMF speed fused with the identified model.
//
// Over one control period the armature circuit V = R i + L di/dt + Ke v averages exactly to
//   v̄ = (V̄ − R ī − L (i_end − i_start)/T) / Ke,
// with V̄ = supply · dz(u)/100 from the duty the bridge applied (0 inside its dead band, where it
// brakes), ī and the supply averaged over the period by the ADC, and Ke referred to the model's
// speed unit (V per m/s at the wheel). The current's change is taken between consecutive period
// means, which sums to the same total, so the position, the sum of v̄ T, keeps no error from it.
// That odometer and v̄ are the two measurements of a steady-state Kalman filter on the
// identified model (KalmanEstimator with both outputs measured), which supplies the MPC's
// augmented state.
//
// A stuck wheel reads as stuck (Karnopp's stick-slip, with the friction of the friction-aware
// fit): at rest the wheel stays at rest while the drive lies inside the hold band
// [holdDutyNegative, holdDutyPositive] (at rest i = V/R, so the hold condition Kt i ≤ τc is one
// on the duty, whatever R); it breaks away when the drive leaves the band and the current shows
// the drive (inside the dead band the bridge applies none). Moving, it stops when the drive is
// inside the band (so friction decelerates it) and the back-EMF speed has fallen to what noise
// and a small resistance error explain (near the band's edges, where friction decelerates
// slowly, once that has held for a few periods). At rest the speed is 0 and the odometer stands
// still once the wheel has settled (till then it may creep, and the odometer follows the back-EMF
// speed). A duty at the dead band's edge is read as applied or not, whichever continues the
// speed (the identified band is a little off the bridge's).
//
// The winding resistance is the constant that drifts in use (copper: +0.4 %/K), and a wrong R
// turns every ampere into a speed error of ΔR i/Ke; an error δ in the current sensor's offset
// is one of R δ/Ke. Both are measured wherever the wheel is known to rest: the offset with the
// bridge off (i = 0), R with a drive inside the hold band, in a calibration at rest before a
// run (observeOffset(), calibrationDuty(), observeCalibration()) and whenever the wheel sticks
// during a run. At rest the period's mean current lags a change of the drive, and the lag is
// all there is to it: the current settles within the period (L/R is a few ms), so
//   V̄(k) = R ī(k) + c (V̄(k) − V̄(k−1)),
// c the share of the step that the mean misses (≈ L/(R T), less as the ADC's conversions sit
// at the period's end). R and c are fitted together by least squares with exponential
// forgetting, c from the drive's steps into and out of the dead band at rest. The identified L
// will not do for it: the drive ramps at every reversal (0.1 V a period at rest, on 0.8 V), and
// an L identified at half the ADC's effective one read R 0.5 % high, 0.03 m/min of drift on
// cart_18v's load current. Nor do the first periods after the stop test passes: the wheel may
// still creep there (0.02 m/s, 2 % of a rest drive's volts), so learning waits restSettlePeriods.
//
// A sensor clips: a period whose conversions read the ADC's rail (hard accelerations on a sensor
// with a small range, an ACS712's 2.5 V zero into a 3 V ADC leaves +2.7 A) has a mean that only
// bounds the current, and its back-EMF speed would be wrong by R Δi / Ke. Such a period measures
// nothing: the filter runs on the model (its prediction), nothing is learnt at rest, and at rest
// the current's sign alone shows a drive beyond the hold band. The odometer follows the model's
// travel less the model's lead over the speed measured before the stretch (the filter's speed
// need not be the measured one), and the carried speed's error at the first measured period
// after the stretch is taken to have grown linearly over it: half of it times the stretch's
// length goes to the odometer. On tests/data/plants/bench_12v.json, seeds 21-28: the 2 m step's
// final error -0.0011 … -0.0075 m, a 1 m square wave's drift 0.006-0.041 m/min (following the
// model's own travel, before the calibration's length followed the noise: -0.0007 … -0.0151 m and
// 0.019-0.073 m/min; taking the clipped readings as true, seed 21: -0.014 m and 0.064 m/min).
//
// Per control period k:  correct(ī(k), supply(k)) -> delta()/output() -> MPC u(k) ->
// propagate(u(k)), where ī(k) and supply(k) are the means over the period that u(k-1) drove.
#pragma once

#include <cmath>

#include "core/common/status.hpp"
#include "core/estimate/kalman.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::estimate {

// The armature circuit and the friction band, referred to the model's units.
template <typename Scalar>
struct MotorConstants {
  Scalar resistance = Scalar(0.6);     // R [Ω] > 0
  Scalar inductance = Scalar(1.5e-3);  // L [H] >= 0
  Scalar backEmf = Scalar(3.877);      // Ke [V per unit of the speed output, V·s/m] > 0
  Scalar deadBand = Scalar(2);         // [duty %] >= 0: the bridge brakes below it
  // [duty %] the band of drives friction holds at rest (FrictionModel's levels).
  Scalar holdDutyPositive = Scalar(2.5);
  Scalar holdDutyNegative = Scalar(-2.5);
};

template <typename Scalar, int MaxNy>
struct CurrentEstimatorConfig {
  MotorConstants<Scalar> motor;
  Scalar currentNoise = Scalar(0.02);  // [A] std dev of a period's mean current, > 0
  // The Kalman filter on the model: process noise as in KalmanConfig, and how far the odometer
  // may be from the truth per sample [position unit²].
  Scalar inputNoiseVariance = Scalar(1);  // [duty %²]
  Scalar stateNoiseVariance = Scalar(1e-8);
  Scalar positionNoiseVariance = Scalar(1e-8);
  // The relative error of R that the stop test allows for, in [0, 1).
  Scalar resistanceTolerance = Scalar(0.05);
  // The hold band is narrowed by this fraction of its width for the stop test, in [0, 0.5):
  // near the band's edges friction hardly decelerates the wheel.
  Scalar holdMargin = Scalar(0.1);
  // Between the narrowed band and the band's edge the wheel stops too, only more slowly: the
  // stop test passes there once this many periods in a row read a speed at rest, >= 1.
  int slowStopPeriods = 10;
  // At rest, a drive beyond the hold band breaks away once the current reaches this fraction of
  // the band's edge in current (a drive inside the dead band draws none), in (0, 1].
  Scalar breakawayCurrentFraction = Scalar(0.5);
  bool adaptResistance = true;
  Scalar resistanceMemory = Scalar(200);  // [samples at rest] of the least-squares window, >= 1
  // [A²] weight of the identified R, > 0: a regulariser, not a belief. Against the calibration's
  // 24 periods at a 20 % hotter winding's 0.67 A (11 A²), 0.25 A² held it 0.4 % low, 0.0015 m/s
  // of back-EMF speed on cart_18v's 1.1 A.
  Scalar resistancePriorWeight = Scalar(0.01);
  Scalar lagPriorWeight = Scalar(0.25);  // [V²] weight of the lag c = L/(R T) as identified, > 0
  Scalar minAdaptCurrent = Scalar(0.2);  // [A] smaller driven rest currents do not adapt R
  // [periods] after the stop test passes before a period counts as at rest for R and the
  // offset (the wheel may still creep), >= 1.
  int restSettlePeriods = 3;
  // [samples] of the offset's running mean at rest with the bridge off, >= 1 (the calibration's
  // are its first).
  int offsetMemory = 1000;
  // [duty %] how far the identified dead band may be from the bridge's, >= 0. A duty that close
  // to its edge may have been applied or not, and the two differ by the whole drive (at 2 % of
  // 24 V, 0.12 m/s of back-EMF speed on the paper's rig): of the two the speed nearer the last
  // one is taken, since inertia allows no jump within a period.
  Scalar deadBandUncertainty = Scalar(0.25);
  int maxIterations = 100;  // Riccati solver steps (setup only)
  Scalar tolerance = Scalar(1e-9);
};

template <typename Scalar, int MaxNx, int MaxNu, int MaxNy>
class CurrentEstimator {
 public:
  using Model = model::StateSpace<Scalar, MaxNx, MaxNu, MaxNy>;
  using Config = CurrentEstimatorConfig<Scalar, MaxNy>;
  using Filter = KalmanEstimator<Scalar, MaxNx, MaxNu, MaxNy>;
  using StateVector = typename Model::StateVector;
  using InputVector = typename Model::InputVector;
  using OutputVector = typename Model::OutputVector;

  // Takes the discrete model (one input, the duty; output 0 the position, output 1 the speed)
  // and the constants, and solves the filter's gain. Starts at rest at position 0 with R as
  // identified and the sensor's offset cleared. On failure nothing changes. Cold: once per
  // command, built for size (the device's flash).
  [[gnu::cold]] Status setup(const Model& discrete, const Config& config) {
    const MotorConstants<Scalar>& m = config.motor;
    if (discrete.nu() != 1 || discrete.ny() < 2)
      return Status::fail(
          ErrorCode::kDimensionMismatch,
          "current estimator: the model needs one input (duty) and outputs position and speed");
    const Scalar all[] = {m.resistance,
                          m.inductance,
                          m.backEmf,
                          m.deadBand,
                          m.holdDutyPositive,
                          m.holdDutyNegative,
                          config.currentNoise,
                          config.positionNoiseVariance,
                          config.resistanceTolerance,
                          config.holdMargin,
                          config.breakawayCurrentFraction,
                          config.resistanceMemory,
                          config.resistancePriorWeight,
                          config.lagPriorWeight,
                          config.minAdaptCurrent,
                          config.deadBandUncertainty};
    for (Scalar v : all) {
      if (!std::isfinite(v))
        return Status::fail(ErrorCode::kNotFinite, "current estimator: a constant is NaN or inf");
    }
    if (!(m.resistance > Scalar(0)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: motor.resistance must be > 0");
    if (m.inductance < Scalar(0))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: motor.inductance must be >= 0");
    if (!(m.backEmf > Scalar(0)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: motor.backEmf must be > 0");
    if (m.deadBand < Scalar(0))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: motor.deadBand must be >= 0");
    if (m.holdDutyNegative > m.holdDutyPositive)
      return Status::fail(
          ErrorCode::kInvalidArgument,
          "current estimator: motor.holdDutyNegative must not exceed holdDutyPositive");
    if (!(config.currentNoise > Scalar(0)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: currentNoise must be > 0");
    if (!(config.positionNoiseVariance > Scalar(0)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: positionNoiseVariance must be > 0");
    if (config.resistanceTolerance < Scalar(0) || config.resistanceTolerance >= Scalar(1))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: resistanceTolerance must be within [0, 1)");
    if (config.holdMargin < Scalar(0) || config.holdMargin >= Scalar(0.5))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: holdMargin must be within [0, 0.5)");
    if (config.slowStopPeriods < 1)
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: slowStopPeriods must be >= 1");
    if (!(config.breakawayCurrentFraction > Scalar(0)) ||
        config.breakawayCurrentFraction > Scalar(1))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: breakawayCurrentFraction must be within (0, 1]");
    if (!(config.resistanceMemory >= Scalar(1)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: resistanceMemory must be >= 1 sample");
    if (!(config.resistancePriorWeight > Scalar(0)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: resistancePriorWeight must be > 0");
    if (!(config.lagPriorWeight > Scalar(0)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: lagPriorWeight must be > 0");
    if (config.restSettlePeriods < 1)
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: restSettlePeriods must be >= 1");
    if (config.offsetMemory < 1)
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: offsetMemory must be >= 1 sample");
    if (config.minAdaptCurrent < Scalar(0))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: minAdaptCurrent must be >= 0");
    if (config.deadBandUncertainty < Scalar(0))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: deadBandUncertainty must be >= 0");

    KalmanConfig<Scalar, MaxNy> kc;
    kc.measuredOutputs = 2;
    kc.inputNoiseVariance = config.inputNoiseVariance;
    kc.stateNoiseVariance = config.stateNoiseVariance;
    const Scalar speedSigma = m.resistance * config.currentNoise / m.backEmf;
    kc.measurementNoiseVariance.resize(2);
    kc.measurementNoiseVariance << config.positionNoiseVariance, speedSigma * speedSigma;
    kc.maxIterations = config.maxIterations;
    kc.tolerance = config.tolerance;
    if (const Status s = filter_.setup(discrete, kc); !s.ok()) return s;
    config_ = config;
    ts_ = discrete.ts;
    const Scalar width = m.holdDutyPositive - m.holdDutyNegative;
    stopLow_ = m.holdDutyNegative + config.holdMargin * width;
    stopHigh_ = m.holdDutyPositive - config.holdMargin * width;
    speedSigma_ = speedSigma;
    forget_ = Scalar(1) - Scalar(1) / config.resistanceMemory;
    resistance_ = m.resistance;
    lag_ = m.inductance / (m.resistance * ts_);
    iiSum_ = config.resistancePriorWeight;
    stepSum_ = config.lagPriorWeight;
    iStepSum_ = Scalar(0);
    viSum_ = m.resistance * config.resistancePriorWeight;
    vStepSum_ = lag_ * config.lagPriorWeight;
    offsetSamples_ = noiseSamples_ = 0;
    offsetSquares_ = Scalar(0);
    offset_ = Scalar(0);
    ready_ = true;
    restart();
    return Status::success();
  }

  // Back to rest at position 0 (the start of a run); the tracked resistance and the sensor's
  // offset are kept, and the next observeOffset() starts a new mean.
  void restart() {
    newOffsetMean_ = true;
    filter_.reset();
    measured_.setZero(2);
    odometer_ = speed_ = modelPosition_ = modelSpeed_ = lead_ = Scalar(0);
    lastDrive_ = previousDrive_ = lastDuty_ = previousDuty_ = lastCurrent_ = Scalar(0);
    haveCurrent_ = false;
    stuck_ = true;
    restPeriods_ = config_.restSettlePeriods;  // a run starts at rest, settled
    slowPeriods_ = 0;
    clippedRun_ = 0;
    direction_ = 0;
  }

  // One reading of the current sensor [A, as read] while the bridge is off and the wheel at
  // rest: the readings' mean becomes the sensor's offset, their spread the sensor's noise.
  void observeOffset(Scalar current) {
    if (!std::isfinite(current)) return;
    if (newOffsetMean_) {
      offsetSamples_ = noiseSamples_ = 0;
      offsetSquares_ = Scalar(0);
    }
    newOffsetMean_ = false;
    const Scalar before = offset_;
    trackOffset(current);
    offsetSquares_ += (current - before) * (current - offset_);  // Welford's
    ++noiseSamples_;
  }

  // [speed unit] The back-EMF speed's standard deviation in one period at rest, R s / Ke, with s
  // the spread of the readings of the last calibration's observeOffset() (0 before two): a mean
  // of n such periods leaves this over sqrt(n) of speed error, from the offset or from R.
  Scalar restSpeedNoise() const {
    if (noiseSamples_ < 2) return Scalar(0);
    const Scalar variance = offsetSquares_ / static_cast<Scalar>(noiseSamples_ - 1);
    return resistance_ * std::sqrt(variance) / config_.motor.backEmf;
  }

  // The duty [%] that measures R at rest: halfway between the dead band and the hold band's
  // edge on the side with room, so the wheel stays put; 0 when the band leaves no room.
  Scalar calibrationDuty() const {
    const MotorConstants<Scalar>& m = config_.motor;
    const Scalar up = m.holdDutyPositive - m.deadBand;
    const Scalar down = -m.holdDutyNegative - m.deadBand;
    if (!(up > Scalar(0)) && !(down > Scalar(0))) return Scalar(0);
    return up >= down ? m.deadBand + Scalar(0.5) * up : -(m.deadBand + Scalar(0.5) * down);
  }

  // A period at rest with `duty` applied since the period before (steady current): measures R.
  Status observeCalibration(Scalar current, Scalar supply, Scalar duty) {
    if (!ready_)
      return Status::fail(ErrorCode::kNotSetUp,
                          "current estimator: observeCalibration() before setup()");
    if (!std::isfinite(current) || !std::isfinite(supply) || !std::isfinite(duty))
      return Status::fail(ErrorCode::kNotFinite,
                          "current estimator: current, supply or duty is NaN or inf");
    const Scalar d = std::fabs(duty) < config_.motor.deadBand ? Scalar(0) : duty;
    if (d < config_.motor.holdDutyNegative || d > config_.motor.holdDutyPositive)
      return Status::fail(ErrorCode::kInvalidArgument,
                          "current estimator: the calibration duty is outside the hold band");
    const Scalar volts = supply * d / Scalar(100);
    learnAtRest(volts, Scalar(0), current - offset_);
    // The calibration's last driven period is the one before the run's first reading (a period
    // off): that reading holds the current's tail.
    previousDrive_ = d;
    previousDuty_ = duty;
    return Status::success();
  }

  // Measurement update with the period's mean current [A, as read] and supply [V]; `clipped`:
  // some conversion of the period read the ADC's rail (hal::SenseReading::currentClipped).
  Status correct(Scalar current, Scalar supply, bool clipped = false) {
    if (!ready_)
      return Status::fail(ErrorCode::kNotSetUp, "current estimator: correct() before setup()");
    if (!std::isfinite(current) || !std::isfinite(supply))
      return Status::fail(ErrorCode::kNotFinite,
                          "current estimator: current or supply is NaN or inf");
    const MotorConstants<Scalar>& m = config_.motor;
    const Scalar i = current - offset_;
    const Scalar d = lastDrive_;
    // After a clipped period its reading stands in for the current it bounds: of the same sign
    // and nearer the truth than no change (L Δi / Ke of position is all a wrong Δi costs).
    const Scalar di = haveCurrent_ ? i - lastCurrent_ : Scalar(0);
    lastCurrent_ = i;
    haveCurrent_ = true;
    Scalar emf = supply * d / Scalar(100) - m.inductance * di / ts_;
    Scalar v = (emf - resistance_ * i) / m.backEmf;
    const bool nearDeadBand =
        std::fabs(std::fabs(lastDuty_) - m.deadBand) <= config_.deadBandUncertainty;
    if (nearDeadBand) {
      // Applied or not: the other hypothesis, kept if its speed continues the last one better
      // (the linear model's prediction would not do: it knows neither stiction nor braking).
      const Scalar other =
          (d == Scalar(0) ? supply * lastDuty_ / Scalar(100) : Scalar(0)) - m.inductance * di / ts_;
      const Scalar vOther = (other - resistance_ * i) / m.backEmf;
      if (std::fabs(vOther - speed_) < std::fabs(v - speed_)) {
        emf = other;
        v = vOther;
      }
    }
    if (clipped) return correctClipped(i, d);
    // What noise and the allowed resistance error explain of a back-EMF speed at rest.
    const Scalar still =
        Scalar(3) * speedSigma_ + config_.resistanceTolerance * std::fabs(emf) / m.backEmf;
    if (stuck_) {
      // Breaks away when the drive leaves the hold band and the current shows it: at rest
      // i = V/R, and the band's edge in current is level·supply/(100 R) with the R the levels
      // were identified with. A drive the bridge did not apply (the dead band's edge) draws no
      // current; and a back-EMF speed alone never counts, since from rest inertia forbids a
      // jump to speed.
      const Scalar edge = (d > Scalar(0) ? m.holdDutyPositive : m.holdDutyNegative) * supply /
                          (Scalar(100) * m.resistance);
      if (beyondHold(d) && std::fabs(i) >= config_.breakawayCurrentFraction * std::fabs(edge) &&
          i * d > Scalar(0)) {
        breakAway(d);
      }
    } else {
      const bool held = d >= m.holdDutyNegative && d <= m.holdDutyPositive;
      slowPeriods_ = held && std::fabs(v) <= still ? slowPeriods_ + 1 : 0;
      if ((d >= stopLow_ && d <= stopHigh_ && Scalar(direction_) * v <= still) ||
          slowPeriods_ >= config_.slowStopPeriods) {
        stuck_ = true;
        restPeriods_ = 0;
        slowPeriods_ = 0;
        direction_ = 0;
      } else if (Scalar(direction_) * v < -still) {
        direction_ = -direction_;  // driven through zero speed without sticking
      }
    }
    if (stuck_) {
      // Settled at rest and the bridge's drive in this period and the one before known (a duty
      // at the dead band's edge may or may not have been applied): the bridge off in both reads
      // the sensor's offset, any drive R and the lag.
      const bool known =
          std::fabs(std::fabs(previousDuty_) - m.deadBand) > config_.deadBandUncertainty &&
          !nearDeadBand;
      if (restPeriods_ >= config_.restSettlePeriods && known) {
        if (d == Scalar(0) && previousDrive_ == Scalar(0)) {
          trackOffset(current);
        } else {
          const Scalar volts = supply * d / Scalar(100);
          learnAtRest(volts, volts - supply * previousDrive_ / Scalar(100), i);
        }
      }
      // The stop test passes while the wheel may still creep (on bench_12v 0.05 m/s decelerating
      // over four periods after a forward stroke, 2 mm of odometer a stop): until it has settled
      // the odometer follows the back-EMF speed, whose noise is zero-mean.
      speed_ = restPeriods_ < config_.restSettlePeriods ? v : Scalar(0);
      ++restPeriods_;
    } else {
      speed_ = v;
    }
    odometer_ += speed_ * ts_;
    measured_[0] = odometer_;
    measured_[1] = speed_;
    const Status s = filter_.correct(measured_);
    if (s.ok() && clippedRun_ > 0 && !stuck_) {
      // The carried speed's error at the clipped stretch's end (this period's measured speed
      // against the model's prediction less its lead), grown from none at its start (a ramp,
      // e k / (N + 1) in its N periods): what the odometer missed over them.
      const Scalar predicted = measured_[1] - filter_.innovation()[1] - lead_;
      odometer_ += (speed_ - predicted) * ts_ * Scalar(clippedRun_) / Scalar(2);
    }
    modelPosition_ = filter_.output()[0];
    modelSpeed_ = filter_.output()[1];
    clippedRun_ = 0;
    return s;
  }

  // Time update with the applied duty u(k) [%].
  Status propagate(const InputVector& u) {
    if (!ready_)
      return Status::fail(ErrorCode::kNotSetUp, "current estimator: propagate() before setup()");
    if (const Status s = filter_.propagate(u); !s.ok()) return s;
    previousDrive_ = lastDrive_;
    previousDuty_ = lastDuty_;
    lastDuty_ = u[0];
    lastDrive_ = std::fabs(u[0]) < config_.motor.deadBand ? Scalar(0) : u[0];
    return Status::success();
  }

  const StateVector& state() const { return filter_.state(); }
  const StateVector& delta() const { return filter_.delta(); }
  const OutputVector& output() const { return filter_.output(); }
  Scalar odometer() const { return odometer_; }      // integrated back-EMF speed [position unit]
  // Of the last period, 0 at rest; the model's where the current clipped.
  Scalar backEmfSpeed() const { return speed_; }
  Scalar resistance() const { return resistance_; }  // the winding's, as tracked [Ω]
  Scalar currentLag() const { return lag_; }         // c: the share of a drive step the mean misses
  Scalar currentOffset() const { return offset_; }   // [A]
  bool stuck() const { return stuck_; }
  int direction() const { return direction_; }  // +1 forward, -1 backward, 0 at rest
  bool isSetUp() const { return ready_; }

 private:
  bool beyondHold(Scalar drive) const {
    return drive > config_.motor.holdDutyPositive || drive < config_.motor.holdDutyNegative;
  }
  void breakAway(Scalar drive) {
    stuck_ = false;
    direction_ = drive > Scalar(0) ? 1 : -1;
  }

  // A period whose current clipped: its mean i [A] is only a bound on the current's, so there is
  // no back-EMF speed to measure and nothing at rest to learn from. At rest a drive beyond the
  // hold band that the clipped current shows (its sign) breaks away: the current is at least
  // the rail's, and at rest i = V/R beyond the band's edge whatever the sensor's range. Moving,
  // the filter runs on the model alone (its prediction is the period's estimate) and the odometer
  // follows it, so the next measured period continues the position from there (and corrects
  // it: correct()); the stop test waits for a speed to test. (The clipped back-EMF speed bounds
  // the speed on the current's side, but loosely: on bench_12v, taken as a measurement where the
  // model passed it, it made the 2 m step's error worse, -0.012 against -0.008 m.) Cold: rare
  // periods, built for size (the device's flash); they do less than a measured one.
  [[gnu::cold]] Status correctClipped(Scalar i, Scalar d) {
    if (stuck_ && beyondHold(d) && i * d > Scalar(0)) breakAway(d);
    slowPeriods_ = 0;
    if (!stuck_) {
      // The model's travel less its lead over the last measured speed: on bench_12v the model
      // led the wheel by 0.03 m/s as a clipped acceleration began, and by 0.1 m/s within it.
      if (clippedRun_ == 0) lead_ = modelSpeed_ - speed_;
      filter_.withoutMeasurement();
      ++clippedRun_;
      odometer_ += filter_.output()[0] - modelPosition_ - lead_ * ts_;
      speed_ = filter_.output()[1] - lead_;
      modelPosition_ = filter_.output()[0];
      modelSpeed_ = filter_.output()[1];
      return Status::success();
    }
    ++restPeriods_;
    speed_ = Scalar(0);
    measured_[0] = odometer_;
    measured_[1] = speed_;
    const Status s = filter_.correct(measured_);
    modelPosition_ = filter_.output()[0];
    modelSpeed_ = filter_.output()[1];
    return s;
  }

  // One period at rest with the bridge off since the period before: i = 0, the reading is the
  // sensor's offset (a running mean over the last offsetMemory such periods).
  void trackOffset(Scalar current) {
    if (offsetSamples_ < config_.offsetMemory) ++offsetSamples_;
    offset_ += (current - offset_) / static_cast<Scalar>(offsetSamples_);
  }

  // One period at rest: V = R i + c ΔV (the drive V and its change since the period before),
  // R and c by least squares with exponential forgetting, from the identified values' priors.
  // A driven period with too little current says little of R and is left out; the bridge going
  // off still shows the lag (V = 0, the current's tail c ΔV/R). R stays within [R/2, 2 R] of the
  // identified R (copper's +0.4 %/K: 2 R is 250 K hotter) whatever a wrong sample claims.
  void learnAtRest(Scalar volts, Scalar step, Scalar current) {
    if (!config_.adaptResistance) return;
    if (volts != Scalar(0) ? !(std::fabs(current) >= config_.minAdaptCurrent) : step == Scalar(0))
      return;
    iiSum_ = forget_ * iiSum_ + current * current;
    iStepSum_ = forget_ * iStepSum_ + current * step;
    stepSum_ = forget_ * stepSum_ + step * step;
    viSum_ = forget_ * viSum_ + volts * current;
    vStepSum_ = forget_ * vStepSum_ + volts * step;
    const Scalar det = iiSum_ * stepSum_ - iStepSum_ * iStepSum_;
    if (!(det > Scalar(0))) return;
    const Scalar r0 = config_.motor.resistance;
    const Scalar r = (stepSum_ * viSum_ - iStepSum_ * vStepSum_) / det;
    lag_ = (iiSum_ * vStepSum_ - iStepSum_ * viSum_) / det;
    resistance_ =
        r < Scalar(0.5) * r0 ? Scalar(0.5) * r0 : (r > Scalar(2) * r0 ? Scalar(2) * r0 : r);
  }

  Filter filter_;
  Config config_{};
  OutputVector measured_;
  Scalar ts_ = Scalar(0.02);
  Scalar stopLow_ = Scalar(0), stopHigh_ = Scalar(0);
  Scalar speedSigma_ = Scalar(0);
  Scalar resistance_ = Scalar(0);
  Scalar forget_ = Scalar(1);
  Scalar lag_ = Scalar(0);
  // The normal equations of V = R i + c ΔV at rest, with forgetting: Σi², ΣiΔV, ΣΔV², ΣVi, ΣVΔV.
  Scalar iiSum_ = Scalar(0), iStepSum_ = Scalar(0), stepSum_ = Scalar(0);
  Scalar viSum_ = Scalar(0), vStepSum_ = Scalar(0);
  Scalar odometer_ = Scalar(0), speed_ = Scalar(0);
  Scalar lastDrive_ = Scalar(0), previousDrive_ = Scalar(0), lastCurrent_ = Scalar(0);
  Scalar lastDuty_ = Scalar(0), previousDuty_ = Scalar(0);  // [%] as commanded
  bool haveCurrent_ = false;
  Scalar offset_ = Scalar(0);
  int offsetSamples_ = 0;
  int noiseSamples_ = 0;              // observeOffset()'s readings since restart()
  Scalar offsetSquares_ = Scalar(0);  // their Σ(reading − mean)²
  bool newOffsetMean_ = true;
  bool stuck_ = true;
  int restPeriods_ = 0;
  int slowPeriods_ = 0;  // moving, in a row with the drive in the hold band and no speed
  int clippedRun_ = 0;   // moving, in a row whose current clipped
  // The filter's position and speed of the last period, and through a clipped stretch its
  // speed's lead over the speed measured before it.
  Scalar modelPosition_ = Scalar(0), modelSpeed_ = Scalar(0), lead_ = Scalar(0);
  int direction_ = 0;
  bool ready_ = false;
};

// The calibration at rest before a run, period by period, as the device and the host harness run
// it: the bridge off for offsetPeriods (the current sensor's offset), then the estimator's
// calibrationDuty() for resistancePeriods (R at rest; the first period, the current's rise, is
// not used; none when the hold band leaves no room for a drive), then one period off, so the
// run's first reading is of a period at rest with the bridge off.
//
// Both counts are minima. A mean of n periods at rest leaves restSpeedNoise() / sqrt(n) of
// back-EMF speed error (from the offset, or from R at the calibration's current), and a speed
// error integrates into the position for the whole run, so the calibration goes on for as many
// periods as that takes to reach speedTolerance, up to maxMultiple times the minima: the
// sensor's noise, measured in the offset's periods, and R / Ke set the length, not the rig's
// name. On bench_12v (R / Ke 0.52 V/A per V s/m, 11 mA a period) 100 / 50 periods left 0.6 mm/s
// at one sigma, a sine's 30 s estimate RMS up to 0.0134 m over 8 seeds (bound 0.01).
//
// Per control period: step(estimator, readings of the period that just ended, duty) gives the
// duty for the period that begins (0: the bridge off), until finished(); the next period's
// readings are then the run's first (correct()). A clipped reading that the calibration would
// use refuses it: at rest, the bridge off or at a drive friction holds, the current is small,
// so the sensor's zero or range does not fit the ADC, and neither offset nor R can be measured.
template <typename Estimator>
class RestCalibration {
 public:
  using Scalar = typename Estimator::InputVector::Scalar;

  // 100 / 50 at least: over noise seeds of three rigs the calibration's own noise (the offset to
  // sigma 1.9 mA, R to 0.34 % at 50 / 25 on cart_18v) was what missed a sine's 0.01 m estimate
  // RMS: 6 of 48 runs at 50 / 25, 3 at 100 / 50, none at 500 / 250 (BENCHMARKS.md, issue 14
  // wave 6). 2.5e-4 m/s is 7.5 mm over a 30 s run; the quiet default rig stays near 100 / 50. A
  // tolerance that is not > 0 keeps the minima.
  explicit RestCalibration(int offsetPeriods = 100, int resistancePeriods = 50, int maxMultiple = 5,
                           Scalar speedTolerance = Scalar(2.5e-4))
      : offsetPeriods_(offsetPeriods < 1 ? 1 : offsetPeriods),
        resistancePeriods_(resistancePeriods < 0 ? 0 : resistancePeriods),
        maxMultiple_(maxMultiple < 1 || !(speedTolerance > Scalar(0)) ? 1 : maxMultiple),
        speedTolerance_(speedTolerance > Scalar(0) ? speedTolerance : Scalar(1)) {}

  // Starts over (after the estimator's restart(), which clears its offset mean).
  void begin(const Estimator& estimator) {
    period_ = 0;
    offsets_ = offsetPeriods_;
    duty_ = estimator.calibrationDuty();
    driven_ = drivenPeriods(resistancePeriods_);
  }

  bool finished() const { return period_ >= periods(); }
  // As planned so far: the offset's periods may grow until the last of them has been read.
  int periods() const { return offsets_ + driven_ + 1; }

  // The readings [A as read, V, whether the current clipped] of the period that just ended (not
  // used at the first call) and the duty [%] for the period that begins.
  Status step(Estimator& estimator, Scalar current, Scalar supply, bool clipped, Scalar& duty) {
    duty = Scalar(0);
    if (finished()) return Status::success();
    const int p = period_++;
    const bool offsetPeriod = p >= 1 && p <= offsets_;
    if (clipped && (offsetPeriod || resistancePeriod(p)))
      return Status::fail(ErrorCode::kInvalidArgument,
                          "rest calibration: the current sensor read the ADC's rail at rest");
    if (offsetPeriod) {
      estimator.observeOffset(current);
      if (p == offsets_) planFromNoise(estimator.restSpeedNoise());
    }
    if (resistancePeriod(p)) {
      if (const Status s = estimator.observeCalibration(current, supply, duty_); !s.ok()) return s;
    }
    if (p >= offsets_ && p < offsets_ + driven_) duty = duty_;
    return Status::success();
  }

 private:
  // The periods at the calibration duty for `wanted` of them (the first, the current's rise, is
  // not used, so at least 2), none without a duty.
  int drivenPeriods(int wanted) const {
    return duty_ != Scalar(0) && resistancePeriods_ >= 2 ? wanted : 0;
  }
  bool resistancePeriod(int p) const { return p >= offsets_ + 2 && p <= offsets_ + driven_; }

  // After the last planned offset period: the periods a mean needs for speedTolerance at this
  // noise, within the minima and maxMultiple times them; the offset's go on by one at a time
  // until they have as many.
  void planFromNoise(Scalar speedNoise) {
    const Scalar ratio = speedNoise / speedTolerance_;
    const Scalar wanted = ratio * ratio;
    const auto upTo = [wanted](int least, int most) {
      return wanted <= Scalar(least)
                 ? least
                 : (wanted >= Scalar(most) ? most : static_cast<int>(wanted) + 1);
    };
    if (upTo(offsetPeriods_, maxMultiple_ * offsetPeriods_) > offsets_) ++offsets_;
    driven_ = drivenPeriods(upTo(resistancePeriods_, maxMultiple_ * resistancePeriods_));
  }

  int offsetPeriods_, resistancePeriods_, maxMultiple_;
  Scalar speedTolerance_;
  int offsets_ = 0;
  int driven_ = 0;
  int period_ = 0;
  Scalar duty_ = Scalar(0);
};

}  // namespace motorlab::estimate
