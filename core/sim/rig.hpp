// The device's control period on the host, for evaluating estimators against the encoder.
//
// Every period mirrors firmware/app's Device::controlStep on the host board: the encoder read
// relative to the run's start (float), the bridge's current and supply from the ADC codes of
// core/plant turned into A and V with the sensor's nominal constants, the estimator's
// correction, the MPC step (float DeviceMpc, reference or preview), the duty clamped to the
// MPC's bounds, the estimate recorded before the input moves it on, the estimator propagated
// with the applied duty, and the rig (core/plant, double, 100 µs sub-steps) run for 20 ms.
// Experiments run the same way with the device's excitation generator (float).
//
// The models come from core/ident on an experiment on the same rig: the paper's linear model
// from its random-PWM segment exactly as the replication identifies it (zero-phase 8 Hz
// low-pass on every channel, order 4, subspace + PEM), and, for the new estimators, the
// friction-aware fit and the armature's constants from the whole experiment (two staircases
// follow the random PWM). Before each run the device rests (the current sensor's offset) and,
// for `current`, holds a small duty at rest (the winding's R). Host only: dynamic sizes and the
// identification pipeline.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/estimate/current.hpp"
#include "core/estimate/friction.hpp"
#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/ident/motor.hpp"
#include "core/model/state_space.hpp"
#include "core/plant/plant.hpp"
#include "core/protocol/estimator_names.hpp"
#include "core/protocol/messages.hpp"
#include "core/signal/excitation.hpp"
#include "core/signal/reference.hpp"

namespace motorlab::sim {

inline constexpr double kTs = 0.02;  // [s] the device's control period

using Rig = plant::Plant<double>;

// What the firmware knows of its sensors: the nominal constants that turn ADC codes into amperes
// and volts (a rig's real sensor may differ: an offset is calibrated at rest).
struct SenseScale {
  double currentGain = 0.045;  // [V/A]
  double currentOffset = 1.5;  // [V] at zero current
  double supplyRatio = 0.1;    // [-]
  double adcReference = 3.0;   // [V]
  int adcBits = 12;

  // The constants a rig's preset states (its sensors' datasheet values).
  static SenseScale nominal(const plant::PlantParams<double>& p);
  double amps(double code) const;
  double volts(double code) const;
  // The same as the firmware computes them in its control step: the pin's voltage as a float
  // (hal::SenseReading), then float arithmetic with SET_RIG's float constants, so the
  // harness's estimator sees the device's very numbers.
  float deviceAmps(double code) const;
  float deviceVolts(double code) const;
  double currentRange() const;  // [A] the smaller |current| at which the ADC clips
};

// An experiment as the device records it, with the bridge's readings beside it. Sample k: the
// duty applied over period k; position and speed read at its start (speed: the count difference
// over period k - 1); current and supply: the ADC's means over period k - 1.
struct Recording {
  ident::Dataset motion;    // input duty [%]; outputs position [m], speed [m/s]
  Eigen::VectorXd current;  // [A], the sensor's offset calibrated at rest before the run
  Eigen::VectorXd supply;   // [V]
  std::vector<Eigen::Index> segmentStarts;  // first sample of each excitation segment
  // Samples where a separately recorded experiment begins (the device rested between, unseen):
  // empty when the segments ran back to back.
  std::vector<Eigen::Index> runStarts;
  double currentRange = 0;  // [A] where the current sensor clips (SenseScale::currentRange)
};

// The identification experiment, three segments back to back: the replication's random PWM
// (levels 40..60 %, held 5..25 samples, 60 s, the paper's model is fitted on it alone), slow
// pairs of levels alternating in sign to ±25 %, 1 s each (the steady-state friction map: Coulomb
// level per direction; alternating, it travels 2.3 m where a staircase ran 12.3 m out)
// and the same finer, to ±6 % in 0.1 % steps held 0.08 s (the dead band, from the current).
// 119 s in all.
std::vector<signal::ExcitationSpec<float>> identificationExperiment(std::uint32_t seed = 1);

// Runs excitations back to back as one record on the rig (from wherever it rests), after
// restSeconds at rest with the bridge off, which calibrate the current sensor's offset.
ident::Expected<Recording> recordExperiment(
    Rig& rig, const std::vector<signal::ExcitationSpec<float>>& segments, const SenseScale& scale,
    double restSeconds = 0.5);

struct RigIdentifyOptions {
  int order = 4;
  double smoothHz = 8.0;  // zero-phase low-pass on every channel alike (the replication's)
  // The paper's linear fit: identify()'s subspace candidates and PEM iterations (its defaults,
  // the replication's, when empty / 0; debug builds of the tests take fewer).
  std::vector<int> linearHorizons;
  int linearPemIterations = 0;
  // The driver's dead band [duty %]: estimated from the current (ident::fitMotor) unless a value
  // >= 0 is given; 0 without current readings (they alone show it).
  double deadBand = -1.0;
  int frictionIterations = 0;  // ident::FrictionFitOptions::iterations
  // The friction-aware fit's linear part: it starts from the steady-state map's levels, and one
  // subspace candidate with a short PEM refinement fits it as well as identify()'s full search.
  std::vector<int> frictionHorizons{15};
  int frictionPemIterations = 10;
};

// The models the estimators run on, identified from one experiment: the paper's linear model
// from its first segment (the replication's random PWM), the friction-aware fit and the
// armature's constants from all of it (a slow low-amplitude segment after the first shows the
// friction).
struct RigModels {
  model::StateSpaceXd linear;          // discrete: the paper's linear model
  model::StateSpaceXd frictionLinear;  // discrete: the linear part of the friction-aware fit
  estimate::FrictionModel<double> friction;
  // R, L, Ke and the dead band; none from a recording without current and supply readings (a
  // board without current sensing: the current estimator cannot run there).
  std::optional<ident::MotorFit> motor;
};

ident::Expected<RigModels> identifyRig(const Recording& estimation,
                                       const RigIdentifyOptions& options = {});

// The estimators are the device's (SET_ESTIMATOR's kinds, named by protocol::estimatorName).
using Estimator = protocol::EstimatorKind;
using protocol::estimatorName;

// What the device is sent to run an estimator on identified models: the SET_MODEL's model (the
// friction-aware fit's linear part for `friction`, and for `current` with friction feed-forward:
// the MPC then plans on the friction-free plant the compensation makes; else the paper's linear
// model, whose fit folds the friction into its gain, so compensating on it overdrives) and the
// SET_ESTIMATOR (the device's defaults for the Kalman's tuning; the friction levels for
// `friction`; R, L, Ke, the dead band and the friction levels as the hold band for `current`;
// the friction feed-forward flag if asked).
const model::StateSpaceXd& modelFor(const RigModels& models, Estimator estimator,
                                    bool frictionFeedForward = false);
protocol::SetEstimator estimatorMessage(const RigModels& models, Estimator estimator,
                                        bool frictionFeedForward = false);

struct RunOptions {
  signal::ReferenceSpec<float> reference;  // as the device evaluates it (float)
  bool preview = false;                    // the MPC sees r(k+1..k+Np)
  double duration = 15.0;                  // [s]
  // At rest before the run: the bridge off (the current sensor's offset), then, for `current`,
  // calibrationPeriods at its calibration duty (R at rest) and a period off
  // (estimate::RestCalibration, as the device runs it, with its defaults: at least 100 and 50
  // periods, up to 5 times that on a noisy sensor).
  double restSeconds = 2.0;
  int calibrationPeriods = 50;
};

struct RunTrace {
  std::vector<double> t;           // [s] from the run's start
  std::vector<double> reference;   // [m]
  std::vector<double> encoder;     // [m] the device's measured position: the judge
  std::vector<double> estimate;    // [m] the estimator's position, before this sample's input
  std::vector<double> duty;        // [%] applied
  std::vector<double> current;     // [A] the bridge's mean current over the period before, as read
  int clippedPeriods = 0;          // whose current read the ADC's rail: no speed measured
  std::vector<double> resistance;  // [Ω] the current estimator's tracked R (empty otherwise)
  std::vector<double> emfSpeed;    // [m/s] its back-EMF speed, 0 while it holds the wheel stuck
};

// The device's control loop: configured once (the MPC's and the estimator's setup, the slow work
// the device does when SET_MODEL, SET_MPC and SET_ESTIMATOR arrive) and run many times, each
// run from rest with positions relative to its start. The MPC is Table 1's (Np 30, Nc 4,
// R 0.1, output weights 1/0) with the device's SET_MPC defaults (protocol::mpcConfigFrom).
// Each estimator runs on modelFor()'s model and from the SET_ESTIMATOR the device would be sent
// (estimatorMessage(): kalman encoder-corrected with the device's defaults).
// With frictionFeedForward (friction and current only, SET_ESTIMATOR's flag) the applied duty adds
// the identified Coulomb level in the direction of motion (FrictionModel::compensate).
class DeviceLoop {
 public:
  DeviceLoop();
  ~DeviceLoop();
  DeviceLoop(const DeviceLoop&) = delete;
  DeviceLoop& operator=(const DeviceLoop&) = delete;

  ident::Error configure(const RigModels& models, Estimator estimator,
                         bool frictionFeedForward = false);
  ident::Expected<RunTrace> run(Rig& rig, const RunOptions& options, const SenseScale& scale);
  Estimator estimator() const { return estimator_; }

 private:
  struct Parts;
  std::unique_ptr<Parts> parts_;
  Estimator estimator_ = Estimator::kSensorless;
  bool feedForward_ = false;
  bool configured_ = false;
};

// ---- Scores (the replication's definitions) ----
// Mean of encoder − target over the last second [m] (signed).
double stepFinalError(const RunTrace& trace, double target);
// RMS of reference − encoder after the first `skipSeconds` [m].
double trackingRms(const RunTrace& trace, double skipSeconds);
// RMS of estimate − encoder over the whole run [m].
double estimateRms(const RunTrace& trace);
// How fast estimate − encoder grows [m per minute]: the change of its mean over one reference
// period, from the first period to the last, over the time between them (so the error's
// oscillation within a period does not count).
double driftPerMinute(const RunTrace& trace, double period);

}  // namespace motorlab::sim
