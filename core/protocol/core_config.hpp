// What the device builds from its commands, in one place: its limits, SET_MPC -> mpc::MpcConfig,
// SET_ESTIMATOR -> the estimators' configurations and START_EXCITATION -> signal::ExcitationSpec.
// The firmware, the host's designs and previews, and the GUI's excitation preview all call these,
// so the host computes exactly what the device will run.
#pragma once

#include <cstddef>

#include "core/estimate/current.hpp"
#include "core/estimate/friction.hpp"
#include "core/estimate/kalman.hpp"
#include "core/mpc/mpc.hpp"
#include "core/protocol/messages.hpp"
#include "core/signal/excitation.hpp"

namespace motorlab::protocol {

// ---- The device's limits ------------------------------------------------------------------------
// firmware/app reports these in HELLO_ACK and checks every configuration against them; the host
// checks a design against them before any device has answered (offline design, the CLI).

inline constexpr std::uint32_t kDeviceControlPeriodUs = 20000;  // 50 Hz, the paper's Ts

// The largest SET_MPC.maxIterations the device takes, so that the worst control step ends in
// half the 20 ms period. Measured on the Cortex-M4 code in QEMU (tests/bench/firmware/
// qemu_qp_cost.cpp, BENCHMARKS.md "Firmware"): at the device's largest problem (nx 6, Np 50,
// Nc 6, 40 constraint rows) and a QP that never converges, a step costs 27.6 k instructions +
// 9.3 k per Hildreth iteration. Half the period at 168 MHz and a pessimistic 2 cycles per
// instruction is 840 k instructions: (840 k - 27.6 k) / 9.3 k = 87, less 10 % for what the
// measurement leaves out (the telemetry frame, a Kalman correction): 80. The other half of the
// period stays for the interrupts and a live retune's setup. A step that still runs past the
// period stops the motor: FAULT(overrun).
inline constexpr std::uint16_t kDeviceMaxIterations = 80;

inline constexpr DeviceLimits kDeviceLimits{static_cast<std::uint8_t>(mpc::DeviceMpc::kMaxNx),
                                            static_cast<std::uint8_t>(mpc::DeviceMpc::kMaxNy),
                                            static_cast<std::uint8_t>(mpc::DeviceMpc::kMaxNp),
                                            static_cast<std::uint8_t>(mpc::DeviceMpc::kMaxNc),
                                            kDeviceMaxIterations,
                                            kDeviceControlPeriodUs};

// The controller's configuration for a SET_MPC on a model with ny outputs. Output bounds, when
// flagged, are imposed at min(Np, maxOutputSteps) horizon steps (the device's maximum by
// default, so host and device impose the same rows).
template <typename Config>
Config mpcConfigFrom(const SetMpc& m, int ny, int maxOutputSteps = mpc::DeviceMpc::kMaxOutputSteps) {
  using S = typename Config::OutputVector::Scalar;
  Config c;
  c.np = m.np;
  c.nc = m.nc;
  c.outputWeight.resize(ny);
  for (int i = 0; i < ny; ++i) c.outputWeight[i] = static_cast<S>(m.outputWeight[static_cast<std::size_t>(i)]);
  c.inputWeight = static_cast<S>(m.rWeight);
  c.uMin.setConstant(1, static_cast<S>(m.uMin));
  c.uMax.setConstant(1, static_cast<S>(m.uMax));
  c.duMin.setConstant(1, static_cast<S>(m.duMin));
  c.duMax.setConstant(1, static_cast<S>(m.duMax));
  if ((m.flags & SetMpc::kFlagOutputBounds) != 0) {
    c.yMin.resize(ny);
    c.yMax.resize(ny);
    for (int i = 0; i < ny; ++i) {
      c.yMin[i] = static_cast<S>(m.yMin[static_cast<std::size_t>(i)]);
      c.yMax[i] = static_cast<S>(m.yMax[static_cast<std::size_t>(i)]);
    }
    c.outputConstraintSteps = m.np < maxOutputSteps ? m.np : maxOutputSteps;
  }
  c.maxIterations = m.maxIterations;
  c.tolerance = static_cast<S>(m.tolerance);
  return c;
}

// The Kalman filter of a SET_ESTIMATOR(kalman): the encoder's position measured (R =
// positionNoise), Q = processNoise on the input and 1e-4 of it on the states.
template <typename S, int MaxNy>
estimate::KalmanConfig<S, MaxNy> kalmanConfigFrom(const SetEstimator& m) {
  estimate::KalmanConfig<S, MaxNy> kc;
  kc.measuredOutputs = 1;
  kc.inputNoiseVariance = static_cast<S>(m.processNoise);
  kc.stateNoiseVariance = static_cast<S>(m.processNoise) * S(1e-4);
  kc.measurementNoiseVariance.setConstant(1, static_cast<S>(m.positionNoise));
  kc.maxIterations = 5000;
  kc.tolerance = S(1e-6);
  return kc;
}

// The friction in front of the model of a SET_ESTIMATOR(friction).
template <typename S>
estimate::FrictionModel<S> frictionModelFrom(const SetEstimator& m) {
  estimate::FrictionModel<S> f;
  f.deadBand = static_cast<S>(m.deadBand);
  f.levelPositive = static_cast<S>(m.frictionPositive);
  f.levelNegative = static_cast<S>(m.frictionNegative);
  return f;
}

// The SET_ESTIMATOR(friction) that runs an identified friction model (its inverse).
template <typename S>
SetEstimator frictionEstimatorFrom(const estimate::FrictionModel<S>& f) {
  SetEstimator m;
  m.kind = EstimatorKind::kFriction;
  m.deadBand = static_cast<float>(f.deadBand);
  m.frictionPositive = static_cast<float>(f.levelPositive);
  m.frictionNegative = static_cast<float>(f.levelNegative);
  return m;
}

// The current estimator of a SET_ESTIMATOR(current): the armature's constants, the dead band
// and, as the band friction holds at rest, the Coulomb levels; the filter's tuning is
// CurrentEstimatorConfig's, with a Riccati tolerance that float reaches.
template <typename S, int MaxNy>
estimate::CurrentEstimatorConfig<S, MaxNy> currentConfigFrom(const SetEstimator& m) {
  estimate::CurrentEstimatorConfig<S, MaxNy> c;
  c.motor.resistance = static_cast<S>(m.resistance);
  c.motor.inductance = static_cast<S>(m.inductance);
  c.motor.backEmf = static_cast<S>(m.backEmf);
  c.motor.deadBand = static_cast<S>(m.deadBand);
  c.motor.holdDutyPositive = static_cast<S>(m.frictionPositive);
  c.motor.holdDutyNegative = static_cast<S>(m.frictionNegative);
  c.currentNoise = static_cast<S>(m.currentNoise);
  c.tolerance = S(1e-6);
  return c;
}

// The SET_ESTIMATOR(current) that runs identified motor constants (their hold band the friction
// levels).
template <typename S>
SetEstimator currentEstimatorFrom(const estimate::MotorConstants<S>& motor) {
  SetEstimator m;
  m.kind = EstimatorKind::kCurrent;
  m.resistance = static_cast<float>(motor.resistance);
  m.inductance = static_cast<float>(motor.inductance);
  m.backEmf = static_cast<float>(motor.backEmf);
  m.deadBand = static_cast<float>(motor.deadBand);
  m.frictionPositive = static_cast<float>(motor.holdDutyPositive);
  m.frictionNegative = static_cast<float>(motor.holdDutyNegative);
  return m;
}

// The excitation generator's specification for a START_EXCITATION at sample time ts.
template <typename S>
signal::ExcitationSpec<S> excitationSpecFrom(const StartExcitation& m, S ts) {
  signal::ExcitationSpec<S> s;
  switch (m.kind) {
    case ExcitationKind::kPrbs: s.kind = signal::ExcitationKind::kPrbs; break;
    case ExcitationKind::kChirp: s.kind = signal::ExcitationKind::kChirp; break;
    case ExcitationKind::kMultisine: s.kind = signal::ExcitationKind::kMultisine; break;
    case ExcitationKind::kSteps: s.kind = signal::ExcitationKind::kSteps; break;
    case ExcitationKind::kAlternatingSteps:
      s.kind = signal::ExcitationKind::kAlternatingSteps;
      break;
    default: s.kind = signal::ExcitationKind::kRandomPwm; break;
  }
  s.ts = ts;
  s.amplitude = static_cast<S>(m.amplitude);
  s.minAmplitude = static_cast<S>(m.minAmplitude);
  s.offset = static_cast<S>(m.offset);
  s.holdMin = m.holdMin;
  s.holdMax = m.holdMax;
  s.prbsOrder = m.prbsOrder;
  s.f0 = static_cast<S>(m.f0);
  s.f1 = static_cast<S>(m.f1);
  s.period = static_cast<S>(m.period);
  s.steps = m.steps;
  s.duration = static_cast<S>(m.duration);
  s.seed = m.seed;
  return s;
}

}  // namespace motorlab::protocol
