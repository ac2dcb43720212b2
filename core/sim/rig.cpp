#include "core/sim/rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "core/estimate/kalman.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/ident/friction.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/preprocess.hpp"
#include "core/mpc/mpc.hpp"
#include "core/protocol/core_config.hpp"
#include "core/signal/metrics.hpp"

namespace motorlab::sim {

namespace {

using Mpc = mpc::DeviceMpc;
using DeviceModel = Mpc::Model;
constexpr int kNx = Mpc::kMaxNx, kNu = Mpc::kMaxNu, kNy = Mpc::kMaxNy;
constexpr float kTsF = 0.02f;

ident::Error fail(const Status& s, const char* where) {
  return ident::makeError(s.code, std::string(where) + ": " + s.message);
}

// SET_MODEL carries floats: the device's model.
DeviceModel toDevice(const model::StateSpaceXd& d) {
  DeviceModel m;
  m.A = d.A.cast<float>();
  m.B = d.B.cast<float>();
  m.C = d.C.cast<float>();
  m.D = Eigen::MatrixXf::Zero(d.ny(), d.nu());
  m.ts = static_cast<float>(d.ts);
  return m;
}

// The device's encoder reading: relative to the run's start, wrap-safe, in float.
struct Encoder {
  std::int32_t start = 0, last = 0;
  float metresPerCount = 0;
  float position = 0, speed = 0;
  void begin(const Rig& rig) {
    start = last = rig.encoderCounts();
    metresPerCount = static_cast<float>(rig.metresPerCount());
    position = speed = 0;
  }
  void read(const Rig& rig) {
    const std::int32_t counts = rig.encoderCounts();
    const auto delta = static_cast<std::int32_t>(static_cast<std::uint32_t>(counts) -
                                                 static_cast<std::uint32_t>(last));
    const auto since = static_cast<std::int32_t>(static_cast<std::uint32_t>(counts) -
                                                 static_cast<std::uint32_t>(start));
    last = counts;
    position = static_cast<float>(since) * metresPerCount;
    speed = static_cast<float>(delta) * metresPerCount / kTsF;
  }
};

// The bridge off for `seconds`: the mean current read meanwhile is the sensor's offset [A].
double restAndCalibrate(Rig& rig, const SenseScale& scale, double seconds) {
  const auto n = static_cast<int>(std::lround(seconds / kTs));
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    rig.step(0.0, kTs);
    sum += scale.amps(rig.currentSenseCode());
  }
  return n > 0 ? sum / n : 0.0;
}

using CurrentFilter = estimate::CurrentEstimator<float, kNx, kNu, kNy>;

// The current estimator's calibration at rest, period by period as the device runs it.
Status calibrateAtRest(Rig& rig, const SenseScale& scale, const RunOptions& o,
                       CurrentFilter& estimator) {
  estimate::RestCalibration<CurrentFilter> calibration(
      static_cast<int>(std::lround(o.restSeconds / kTs)), o.calibrationPeriods);
  calibration.begin(estimator);
  float amps = 0.0f, volts = 0.0f, duty = 0.0f;
  bool clipped = false;
  while (!calibration.finished()) {
    if (const Status s = calibration.step(estimator, amps, volts, clipped, duty); !s.ok()) return s;
    rig.step(static_cast<double>(duty), kTs);
    amps = scale.deviceAmps(rig.currentSenseCode());
    volts = scale.deviceVolts(rig.supplySenseCode());
    clipped = rig.currentSenseClipped();
  }
  return Status::success();
}

}  // namespace

SenseScale SenseScale::nominal(const plant::PlantParams<double>& p) {
  SenseScale s;
  s.currentGain = p.currentSenseGain;
  s.currentOffset = p.currentSenseOffset;
  s.supplyRatio = p.supplySenseRatio;
  s.adcReference = p.adcReference;
  s.adcBits = p.adcBits;
  return s;
}

double SenseScale::amps(double code) const {
  return (code * adcReference / static_cast<double>(1u << adcBits) - currentOffset) / currentGain;
}

double SenseScale::currentRange() const {
  return std::min(currentOffset, adcReference - currentOffset) / currentGain;
}

float SenseScale::deviceAmps(double code) const {
  const auto pin = static_cast<float>(code * adcReference / static_cast<double>(1u << adcBits));
  return (pin - static_cast<float>(currentOffset)) / static_cast<float>(currentGain);
}

float SenseScale::deviceVolts(double code) const {
  const auto pin = static_cast<float>(code * adcReference / static_cast<double>(1u << adcBits));
  return pin / static_cast<float>(supplyRatio);
}

double SenseScale::volts(double code) const {
  return code * adcReference / static_cast<double>(1u << adcBits) / supplyRatio;
}

std::vector<signal::ExcitationSpec<float>> identificationExperiment(std::uint32_t seed) {
  signal::ExcitationSpec<float> pwm;  // app/workflow replicate's estimation experiment
  pwm.minAmplitude = 40.0f;
  pwm.amplitude = 60.0f;
  pwm.seed = seed;
  pwm.duration = 60.0f;
  signal::ExcitationSpec<float> friction;
  friction.kind = signal::ExcitationKind::kAlternatingSteps;
  friction.amplitude = 25.0f;
  friction.steps = 10;
  friction.holdMin = 50;
  friction.duration = 4.0f * 10.0f * 50.0f * kTsF;  // 0, +2.5, +5, -2.5, -5 .. ±25 and back
  signal::ExcitationSpec<float> deadBand = friction;  // alternating too, 0.1 % steps
  deadBand.amplitude = 6.0f;
  deadBand.steps = 60;
  deadBand.holdMin = 4;
  deadBand.duration = 4.0f * 60.0f * 4.0f * kTsF;
  return {pwm, friction, deadBand};
}

ident::Expected<Recording> recordExperiment(
    Rig& rig, const std::vector<signal::ExcitationSpec<float>>& segments, const SenseScale& scale,
    double restSeconds) {
  if (segments.empty())
    return ident::makeError(ErrorCode::kInvalidArgument, "experiment: no excitation segment");
  std::vector<signal::Excitation<float>> excitations(segments.size());
  Eigen::Index n = 0;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    if (const Status s = excitations[i].reset(segments[i]); !s.ok()) return fail(s, "experiment");
    n += excitations[i].totalSamples();
  }
  if (!(restSeconds >= 0))
    return ident::makeError(ErrorCode::kInvalidArgument, "experiment: restSeconds must be >= 0");
  const double offset = restAndCalibrate(rig, scale, restSeconds);
  Recording rec;
  ident::Dataset& d = rec.motion;
  d.ts = kTs;
  d.time.resize(n);
  d.u.resize(1, n);
  d.y.resize(2, n);
  d.inputs = {{"duty", "%"}};
  d.outputs = {{"position", "m"}, {"speed", "m/s"}};
  d.setMeta("source", "excitation (core/sim)");
  d.setMeta("seed", std::to_string(segments.front().seed));
  rec.currentRange = scale.currentRange();
  rec.current.resize(n);
  rec.supply.resize(n);
  Encoder encoder;
  encoder.begin(rig);
  std::size_t segment = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    encoder.read(rig);
    while (excitations[segment].finished()) ++segment;
    if (excitations[segment].index() == 0) rec.segmentStarts.push_back(k);
    float u = excitations[segment].next();
    if (!std::isfinite(u)) u = 0.0f;
    u = std::clamp(u, -100.0f, 100.0f);
    d.time[k] = static_cast<double>(k) * kTs;
    d.u(0, k) = u;
    d.y(0, k) = encoder.position;
    d.y(1, k) = encoder.speed;
    rec.current[k] = scale.amps(rig.currentSenseCode()) - offset;
    rec.supply[k] = scale.volts(rig.supplySenseCode());
    rig.step(static_cast<double>(u), kTs);
  }
  return rec;
}

ident::Expected<RigModels> identifyRig(const Recording& estimation,
                                       const RigIdentifyOptions& options) {
  RigModels out;
  // The replication's linear model (app/workflow identifyModel) on the first segment.
  ident::Dataset smoothed = estimation.motion;
  if (estimation.segmentStarts.size() > 1) {
    auto first = ident::trim(estimation.motion, 0, estimation.segmentStarts[1]);
    if (!first.ok()) return first.error();
    smoothed = first.value();
  }
  if (options.smoothHz > 0) {
    if (const ident::Error e = ident::lowpassDataset(smoothed, 2, options.smoothHz);
        e.code != ErrorCode::kOk)
      return e;
  }
  ident::IdentifyOptions io;
  io.order = options.order;
  if (!options.linearHorizons.empty()) {
    io.horizons = options.linearHorizons;
    io.weightings = {ident::Weighting::kMoesp};
  }
  if (options.linearPemIterations > 0) io.pem.max_iterations = options.linearPemIterations;
  auto linear = ident::identify(smoothed, io);
  if (!linear.ok())
    return ident::makeError(linear.error().code, "linear fit: " + linear.error().message);
  out.linear = linear.value().discrete();

  // A board without current sensing records none (NaN): no armature, and the dead band is 0
  // unless given.
  const bool sensed = estimation.current.size() == estimation.motion.u.cols() &&
                      estimation.supply.size() == estimation.motion.u.cols() &&
                      estimation.current.allFinite() && estimation.supply.allFinite();
  double deadBand = std::max(0.0, options.deadBand);
  if (sensed) {
    ident::MotorFitOptions mo;
    mo.ts = estimation.motion.ts;
    mo.estimate_dead_band = options.deadBand < 0;
    mo.dead_band = deadBand;
    mo.current_range = estimation.currentRange;
    mo.run_starts = estimation.runStarts;
    auto motor = ident::fitMotor(estimation.motion.u.row(0).transpose(), estimation.supply,
                                 estimation.current, estimation.motion.y.row(1).transpose(), mo);
    if (!motor.ok()) return motor.error();
    out.motor = motor.value();
    deadBand = out.motor->dead_band;
  }

  ident::FrictionFitOptions fo;
  fo.identify.order = options.order;
  fo.dead_band = deadBand;
  fo.lowpass_hz = options.smoothHz;
  fo.iterations = options.frictionIterations;
  // The linear part, as the paper's model, on the random PWM (the steps' range of duty); the
  // levels from the friction map.
  if (estimation.segmentStarts.size() > 1) fo.linear_samples = estimation.segmentStarts[1];
  if (!options.frictionHorizons.empty()) {
    fo.identify.horizons = options.frictionHorizons;
    fo.identify.weightings = {ident::Weighting::kMoesp};
  }
  if (options.frictionPemIterations > 0)
    fo.identify.pem.max_iterations = options.frictionPemIterations;
  auto friction = ident::identifyWithFriction(estimation.motion, fo);
  if (!friction.ok()) return friction.error();
  out.frictionLinear = friction.value().discrete;
  out.friction = friction.value().friction;
  return out;
}

struct DeviceLoop::Parts {
  Mpc mpc;
  Mpc::Config config;
  DeviceModel model;
  estimate::SensorlessEstimator<float, kNx, kNu, kNy> sensorless;
  estimate::KalmanEstimator<float, kNx, kNu, kNy> kalman;
  estimate::FrictionEstimator<float, kNx, kNu, kNy> friction;
  CurrentFilter current;
  estimate::FrictionModel<float> feedForward;  // the levels compensated (with feedForward_)
};

DeviceLoop::DeviceLoop() : parts_(std::make_unique<Parts>()) {}
DeviceLoop::~DeviceLoop() = default;

const model::StateSpaceXd& modelFor(const RigModels& models, Estimator estimator,
                                    bool frictionFeedForward) {
  const bool frictionFree = estimator == Estimator::kFriction ||
                            (estimator == Estimator::kCurrent && frictionFeedForward);
  return frictionFree ? models.frictionLinear : models.linear;
}

protocol::SetEstimator estimatorMessage(const RigModels& models, Estimator estimator,
                                        bool frictionFeedForward) {
  protocol::SetEstimator m;  // the device's defaults: the Kalman's tuning
  m.kind = estimator;
  if (estimator == Estimator::kFriction) m = protocol::frictionEstimatorFrom(models.friction);
  if (estimator == Estimator::kCurrent && models.motor) {
    estimate::MotorConstants<double> motor;
    motor.resistance = models.motor->resistance;
    motor.inductance = models.motor->inductance;
    motor.backEmf = models.motor->back_emf;
    motor.deadBand = models.motor->dead_band;
    motor.holdDutyPositive = models.friction.levelPositive;
    motor.holdDutyNegative = models.friction.levelNegative;
    m = protocol::currentEstimatorFrom(motor);
  }
  if (frictionFeedForward) m.flags |= protocol::SetEstimator::kFlagFrictionFeedForward;
  return m;
}

ident::Error DeviceLoop::configure(const RigModels& models, Estimator estimator,
                                   bool frictionFeedForward) {
  configured_ = false;
  if (estimator == Estimator::kCurrent && !models.motor)
    return ident::makeError(ErrorCode::kInvalidArgument,
                            "current: no armature constants (the recording had no current)");
  Parts& p = *parts_;
  p.model = toDevice(modelFor(models, estimator, frictionFeedForward));
  // Table 1 with the device's SET_MPC defaults, built as the device builds it.
  Mpc::Config& c = p.config;
  c = protocol::mpcConfigFrom<Mpc::Config>(protocol::SetMpc{}, p.model.ny());
  if (const Status s = p.mpc.setup(p.model, c); !s.ok()) return fail(s, "mpc");
  // The SET_ESTIMATOR the device would be sent, checked as the device checks it.
  const protocol::SetEstimator m = estimatorMessage(models, estimator, frictionFeedForward);
  if (const protocol::FieldError e = protocol::check(m, protocol::kDeviceLimits); !e.ok())
    return ident::makeError(
        ErrorCode::kInvalidArgument,
        std::string("SET_ESTIMATOR: ") + protocol::fieldName(e.field) + ": " + e.rule);
  Status s;
  switch (estimator) {
    case Estimator::kKalman:
      s = p.kalman.setup(p.model, protocol::kalmanConfigFrom<float, kNy>(m));
      break;
    case Estimator::kFriction:
      s = p.friction.setup(p.model, protocol::frictionModelFrom<float>(m));
      break;
    case Estimator::kCurrent:
      s = p.current.setup(p.model, protocol::currentConfigFrom<float, kNy>(m));
      break;
    default:
      s = p.sensorless.setup(p.model);
      break;
  }
  if (!s.ok()) return fail(s, estimatorName(estimator));
  p.feedForward = protocol::frictionModelFrom<float>(m);
  estimator_ = estimator;
  feedForward_ = frictionFeedForward;
  configured_ = true;
  return {};
}

ident::Expected<RunTrace> DeviceLoop::run(Rig& rig, const RunOptions& o, const SenseScale& scale) {
  if (!configured_)
    return ident::makeError(ErrorCode::kNotSetUp, "run: the loop is not configured");
  if (const Status s = signal::validate(o.reference); !s.ok()) return fail(s, "run");
  if (!(o.duration > 0) || !std::isfinite(o.duration))
    return ident::makeError(ErrorCode::kInvalidArgument, "run: duration must be finite and > 0");
  if (!(o.restSeconds >= 0))
    return ident::makeError(ErrorCode::kInvalidArgument, "run: restSeconds must be >= 0");
  Parts& p = *parts_;
  const Estimator e = estimator_;
  // The start of a run (firmware/app beginRun): the estimate from rest at x = 0.
  switch (e) {
    case Estimator::kKalman:
      p.kalman.reset();
      break;
    case Estimator::kFriction:
      p.friction.reset();
      break;
    case Estimator::kCurrent:
      p.current.restart();
      break;
    default:
      if (const Status s = p.sensorless.setup(p.model); !s.ok()) return fail(s, "run: sensorless");
      break;
  }
  if (e == Estimator::kCurrent) {
    if (const Status s = calibrateAtRest(rig, scale, o, p.current); !s.ok())
      return fail(s, "run: calibration");
  } else {
    restAndCalibrate(rig, scale, o.restSeconds);
  }
  Encoder encoder;
  encoder.begin(rig);
  p.mpc.reset();
  p.mpc.setLastInput(Mpc::InputVector::Constant(1, 0.0f));

  const auto steps = static_cast<std::size_t>(std::lround(o.duration / kTs));
  const int ny = p.model.ny();
  RunTrace trace;
  for (auto* v :
       {&trace.t, &trace.reference, &trace.encoder, &trace.estimate, &trace.duty, &trace.current})
    v->reserve(steps);
  Mpc::OutputVector meas(1);
  Mpc::OutputVector r = Mpc::OutputVector::Zero(ny);
  Mpc::PredVector trajectory;
  Mpc::Result result;
  Mpc::InputVector uv(1);
  for (std::size_t k = 0; k < steps; ++k) {
    encoder.read(rig);
    const float amps = scale.deviceAmps(rig.currentSenseCode());
    if (e == Estimator::kKalman) {
      meas[0] = encoder.position;
      if (const Status s = p.kalman.correct(meas); !s.ok()) return fail(s, "run: kalman");
    } else if (e == Estimator::kCurrent) {
      const float volts = scale.deviceVolts(rig.supplySenseCode());
      if (const Status s = p.current.correct(amps, volts, rig.currentSenseClipped()); !s.ok())
        return fail(s, "run: current");
    }
    const Mpc::StateVector* dx = nullptr;
    const Mpc::OutputVector* y = nullptr;
    switch (e) {
      case Estimator::kKalman:
        dx = &p.kalman.delta();
        y = &p.kalman.output();
        break;
      case Estimator::kFriction:
        dx = &p.friction.delta();
        y = &p.friction.output();
        break;
      case Estimator::kCurrent:
        dx = &p.current.delta();
        y = &p.current.output();
        break;
      default:
        dx = &p.sensorless.delta();
        y = &p.sensorless.output();
        break;
    }
    if (!dx->allFinite() || !y->allFinite())
      return ident::makeError(ErrorCode::kNotFinite,
                              std::string("run: the ") + estimatorName(e) + " estimate diverged");
    const auto index = static_cast<std::uint32_t>(k);
    const float reference = signal::referenceAt(o.reference, static_cast<float>(index) * kTsF);
    Status s;
    if (o.preview) {
      trajectory.setZero(p.mpc.np() * ny);
      for (int i = 0; i < p.mpc.np(); ++i) {
        trajectory[i * ny] = signal::referenceAt(
            o.reference, static_cast<float>(index + 1u + static_cast<std::uint32_t>(i)) * kTsF);
      }
      s = p.mpc.stepPreview(*dx, *y, trajectory, result);
    } else {
      r[0] = reference;
      s = p.mpc.step(*dx, *y, r, result);
    }
    if (!s.ok()) return fail(s, "run: mpc step");
    float u = result.u[0];
    if (!std::isfinite(u)) u = 0.0f;
    u = std::clamp(u, p.config.uMin[0], p.config.uMax[0]);
    // The MPC's own input is its last (its Δu); the rig gets it with the friction compensated.
    p.mpc.setLastInput(Mpc::InputVector::Constant(1, u));
    if (feedForward_) {
      const int direction =
          e == Estimator::kFriction ? p.friction.direction() : p.current.direction();
      u = std::clamp(p.feedForward.compensate(u, direction), p.config.uMin[0], p.config.uMax[0]);
    }

    trace.t.push_back(static_cast<double>(k) * kTs);
    trace.reference.push_back(reference);
    trace.encoder.push_back(encoder.position);
    trace.estimate.push_back((*y)[0]);
    trace.duty.push_back(u);
    trace.current.push_back(amps);
    trace.clippedPeriods += rig.currentSenseClipped() ? 1 : 0;
    if (e == Estimator::kCurrent) {
      trace.resistance.push_back(p.current.resistance());
      trace.emfSpeed.push_back(p.current.backEmfSpeed());
    }

    uv[0] = u;
    switch (e) {
      case Estimator::kKalman:
        s = p.kalman.propagate(uv);
        break;
      case Estimator::kFriction:
        s = p.friction.propagate(uv);
        break;
      case Estimator::kCurrent:
        s = p.current.propagate(uv);
        break;
      default:
        s = p.sensorless.propagate(uv);
        break;
    }
    if (!s.ok()) return fail(s, "run: propagate");
    rig.step(static_cast<double>(u), kTs);
  }
  return trace;
}

double stepFinalError(const RunTrace& trace, double target) {
  const auto m = signal::stepMetrics(trace.encoder.data(), trace.encoder.size(), kTs, 0.0, target);
  return m.finalError;
}

double trackingRms(const RunTrace& trace, double skipSeconds) {
  const auto n = trace.encoder.size();
  const auto skip =
      std::min<std::size_t>(n, static_cast<std::size_t>(std::lround(skipSeconds / kTs)));
  return signal::rmsError(trace.encoder.data(), trace.reference.data(), n, skip);
}

double estimateRms(const RunTrace& trace) {
  return signal::rmsError(trace.estimate.data(), trace.encoder.data(), trace.estimate.size());
}

double driftPerMinute(const RunTrace& trace, double period) {
  const auto n = trace.encoder.size();
  const auto m = static_cast<std::size_t>(std::lround(period / kTs));
  if (m == 0 || n < 2 * m) return 0.0;
  const auto meanError = [&](std::size_t from) {
    double sum = 0;
    for (std::size_t k = from; k < from + m; ++k) sum += trace.estimate[k] - trace.encoder[k];
    return sum / static_cast<double>(m);
  };
  const std::size_t lastStart = (n / m - 1) * m;
  const double minutes = static_cast<double>(lastStart) * kTs / 60.0;
  return std::fabs(meanError(lastStart) - meanError(0)) / minutes;
}

}  // namespace motorlab::sim
