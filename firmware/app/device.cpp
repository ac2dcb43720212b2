#include "firmware/app/device.hpp"

#include <cmath>
#include <cstring>

#include "core/protocol/core_config.hpp"

namespace motorlab::firmware {

namespace {

using protocol::Error;
using protocol::FaultCode;
using protocol::Mode;

constexpr float kPi = 3.14159265f;

Error rejected(const Status& s, std::uint8_t& detail) {
  detail = static_cast<std::uint8_t>(s.code);
  return Error::kRejected;
}

}  // namespace

// Routes each decoded command to Device::apply; the result becomes an ACK or a NACK.
struct Device::Dispatch {
  Device& device;
  Error result = Error::kOk;
  template <typename M>
  void operator()(const M& m) {
    result = device.apply(m);
  }
};

Device::Device(hal::Board& board, const DeviceIdentity& identity)
    : board_(board), identity_(identity) {
  board_.setDuty(0.0f);
  lastCounts_ = board_.encoderCounts();
  lastRxUs_ = board_.timeUs();
}

// ---- Link ------------------------------------------------------------------------------------

void Device::poll() {
  std::uint8_t buffer[64];
  for (;;) {
    const std::size_t n = board_.serialRead(buffer, sizeof buffer);
    if (n == 0) break;
    decoder_.feedAll(buffer, n, [this](const protocol::Frame& f) { handleFrame(f); });
  }
}

template <typename M>
void Device::send(const M& message) {
  std::uint8_t frame[protocol::kMaxEncodedFrameSize];
  std::size_t size = 0;
  if (protocol::encodeMessage(message, txSeq_, frame, sizeof frame, size) != Error::kOk) return;
  ++txSeq_;
  // A frame that does not fit whole is dropped, never sent in part.
  if (board_.serialWrite(frame, size) != size) ++counters_.txDropped;
}

void Device::nack(const protocol::Frame& f, Error code, std::uint8_t detail) {
  ++counters_.nacks;
  protocol::Nack n;
  n.seq = f.seq;
  n.type = f.type;
  n.code = code;
  n.detail = detail;
  send(n);
}

void Device::handleFrame(const protocol::Frame& f) {
  lastRxUs_ = board_.timeUs();
  linkLostReported_ = false;
  ++counters_.commands;
  Dispatch dispatch{*this};
  lastRejectDetail_ = 0;
  const Error decoded = protocol::dispatchCommand(f, dispatch);
  const Error result = decoded != Error::kOk ? decoded : dispatch.result;
  if (result != Error::kOk) {
    nack(f, result, lastRejectDetail_);
    return;
  }
  // HELLO and GET_INFO are answered with HELLO_ACK instead.
  const auto type = static_cast<protocol::MessageType>(f.type);
  if (type == protocol::MessageType::kHello || type == protocol::MessageType::kGetInfo) return;
  protocol::Ack ack;
  ack.seq = f.seq;
  ack.type = f.type;
  send(ack);
  // The host checks the gains the device built against its own design.
  if (type == protocol::MessageType::kSetMpc || (type == protocol::MessageType::kSetModel && mpcLoaded_)) {
    sendControllerInfo();
  }
}

void Device::sendControllerInfo() {
  protocol::ControllerInfo info;
  info.nx = static_cast<std::uint8_t>(model_.nx());
  info.ny = static_cast<std::uint8_t>(model_.ny());
  info.np = mpcMessage_.np;
  info.nc = mpcMessage_.nc;
  info.constraints = static_cast<std::uint16_t>(mpc_.constraintCount());
  const auto ky = mpc_.Ky();
  const auto kmpc = mpc_.Kmpc();
  for (int i = 0; i < info.ny; ++i) info.ky[static_cast<std::size_t>(i)] = ky(0, i);
  for (int i = 0; i < info.nx + info.ny; ++i) info.kmpc[static_cast<std::size_t>(i)] = kmpc(0, i);
  send(info);
}

// ---- Commands ------------------------------------------------------------------------------

Error Device::apply(const protocol::Hello& m) {
  if (m.protocolVersion != protocol::kProtocolVersion) return Error::kRejected;
  decoder_.resetSequence();
  return apply(protocol::GetInfo{});
}

Error Device::apply(const protocol::GetInfo&) {
  protocol::HelloAck a;
  a.fwMajor = kFirmwareMajor;
  a.fwMinor = kFirmwareMinor;
  a.fwPatch = kFirmwarePatch;
  const std::size_t len = std::strlen(identity_.gitHash);
  for (std::size_t i = 0; i < a.gitHash.size() && i < len; ++i) a.gitHash[i] = identity_.gitHash[i];
  a.board = identity_.board;
  a.maxNx = static_cast<std::uint8_t>(Mpc::kMaxNx);
  a.maxNy = static_cast<std::uint8_t>(Mpc::kMaxNy);
  a.maxNp = static_cast<std::uint8_t>(Mpc::kMaxNp);
  a.maxNc = static_cast<std::uint8_t>(Mpc::kMaxNc);
  a.setpointBuffer = static_cast<std::uint16_t>(kSetpointBuffer);
  a.controlPeriodUs = kControlPeriodUs;
  a.maxTelemetryRateHz = static_cast<std::uint16_t>(1000000u / kControlPeriodUs);
  send(a);
  return Error::kOk;
}

Error Device::apply(const protocol::Heartbeat&) { return Error::kOk; }

Error Device::apply(const protocol::Stop&) {
  const Mode before = mode_;
  stopMotor(Mode::kIdle);
  lastFault_ = FaultCode::kEstop;
  protocol::Fault f;
  f.code = FaultCode::kEstop;
  f.modeBefore = before;
  f.timeUs = board_.timeUs();
  send(f);
  return Error::kOk;
}

Error Device::apply(const protocol::SetMode& m) {
  switch (m.mode) {
    case Mode::kIdle:
      stopMotor(Mode::kIdle);
      return Error::kOk;
    case Mode::kOpenLoop:
      openLoopDuty_ = m.duty;
      if (mode_ != Mode::kOpenLoop) beginRun(Mode::kOpenLoop);
      return Error::kOk;
    case Mode::kClosedLoop:
      if (!modelLoaded_ || !mpcLoaded_) return Error::kWrongMode;  // needs SET_MODEL + SET_MPC
      if (mode_ != Mode::kClosedLoop) beginRun(Mode::kClosedLoop);
      return Error::kOk;
    default:
      return Error::kWrongMode;  // an excitation starts with START_EXCITATION
  }
}

Error Device::apply(const protocol::SetModel& m) {
  if (mode_ == Mode::kClosedLoop) return Error::kWrongMode;  // stop before replacing the model
  Model model;
  model.A.resize(m.nx, m.nx);
  model.B.resize(m.nx, m.nu);
  model.C.resize(m.ny, m.nx);
  model.D.setZero(m.ny, m.nu);
  for (int i = 0; i < m.nx; ++i) {
    for (int j = 0; j < m.nx; ++j) model.A(i, j) = m.a[static_cast<std::size_t>(i * m.nx + j)];
    model.B(i, 0) = m.b[static_cast<std::size_t>(i)];
  }
  for (int i = 0; i < m.ny; ++i) {
    for (int j = 0; j < m.nx; ++j) model.C(i, j) = m.c[static_cast<std::size_t>(i * m.nx + j)];
  }
  model.ts = m.ts;
  if (std::fabs(m.ts - kControlPeriodS) > 1e-6f) {
    lastRejectDetail_ = static_cast<std::uint8_t>(ErrorCode::kInvalidArgument);
    return Error::kRejected;  // the model must be sampled at the control period
  }
  // Validate everything against the new model before touching the running configuration.
  if (const Status s = model::validate(model); !s.ok()) return rejected(s, lastRejectDetail_);
  if (mpcLoaded_) {
    if (const Status s = configureMpc(model, mpcMessage_); !s.ok()) {
      return rejected(s, lastRejectDetail_);
    }
  }
  if (const Status s = configureEstimator(model, estimatorMessage_); !s.ok()) {
    // Put the MPC back on the model that still runs; it was accepted before, so it succeeds.
    if (mpcLoaded_) configureMpc(model_, mpcMessage_).ok();
    return rejected(s, lastRejectDetail_);
  }
  model_ = model;
  modelLoaded_ = true;
  return Error::kOk;
}

Status Device::configureMpc(const Model& model, const protocol::SetMpc& m) {
  const auto c = protocol::mpcConfigFrom<Mpc::Config>(m, model.ny(), Mpc::kMaxOutputSteps);
  // setup() validates before it changes anything, and keeps the applied input: bumpless.
  return mpc_.setup(model, c);
}

Status Device::configureEstimator(const Model& model, const protocol::SetEstimator& m) {
  if (m.kind == protocol::EstimatorKind::kKalman) {
    estimate::KalmanConfig<float, 2> kc;
    kc.measuredOutputs = 1;  // the encoder position
    kc.inputNoiseVariance = m.processNoise;
    kc.stateNoiseVariance = m.processNoise * 1e-4f;
    kc.measurementNoiseVariance.setConstant(1, m.positionNoise);
    kc.maxIterations = 5000;
    kc.tolerance = 1e-6f;
    if (const Status s = kalman_.setup(model, kc); !s.ok()) return s;
  }
  // The sensorless estimator is always kept ready: it is the paper's method and the fallback.
  return sensorless_.setup(model);
}

Error Device::apply(const protocol::SetMpc& m) {
  if (!modelLoaded_) return Error::kWrongMode;  // SET_MODEL first: the MPC is built on it
  if (const Status s = configureMpc(model_, m); !s.ok()) return rejected(s, lastRejectDetail_);
  mpcMessage_ = m;
  mpcLoaded_ = true;
  preview_ = (m.flags & protocol::SetMpc::kFlagReferencePreview) != 0;
  return Error::kOk;
}

Error Device::apply(const protocol::SetEstimator& m) {
  if (mode_ == Mode::kClosedLoop) return Error::kWrongMode;
  if (!modelLoaded_) return Error::kWrongMode;
  if (const Status s = configureEstimator(model_, m); !s.ok()) {
    // The sensorless estimator is untouched by a failed Kalman setup; keep the old choice.
    configureEstimator(model_, estimatorMessage_).ok();
    return rejected(s, lastRejectDetail_);
  }
  estimatorMessage_ = m;
  return Error::kOk;
}

Error Device::apply(const protocol::StartExcitation& m) {
  if (mode_ == Mode::kClosedLoop) return Error::kWrongMode;
  const auto s = protocol::excitationSpecFrom(m, kControlPeriodS);
  const Status st = excitation_.reset(s);
  if (!st.ok()) return rejected(st, lastRejectDetail_);
  positionLimit_ = m.positionLimit;
  beginRun(Mode::kExcitation);
  return Error::kOk;
}

Error Device::apply(const protocol::SetReference& m) {
  if (m.kind == protocol::ReferenceKind::kStreamed) {
    streamed_ = true;
    streamTotal_ = m.totalSamples;
    streamedUntil_ = 0;
    lastSetpoint_ = 0.0f;
    return Error::kOk;
  }
  signal::ReferenceSpec<float> r;
  switch (m.kind) {
    case protocol::ReferenceKind::kSine: r.kind = signal::ReferenceKind::kSine; break;
    case protocol::ReferenceKind::kSquare: r.kind = signal::ReferenceKind::kSquare; break;
    case protocol::ReferenceKind::kRamp: r.kind = signal::ReferenceKind::kRamp; break;
    case protocol::ReferenceKind::kTrapezoid: r.kind = signal::ReferenceKind::kTrapezoid; break;
    default: r.kind = signal::ReferenceKind::kStep; break;
  }
  r.amplitude = m.amplitude;
  r.offset = m.offset;
  r.start = m.start;
  r.period = m.period;
  r.slope = m.slope;
  r.rampTime = m.rampTime;
  r.holdTime = m.holdTime;
  if (const Status s = signal::validate(r); !s.ok()) return rejected(s, lastRejectDetail_);
  reference_ = r;
  streamed_ = false;
  return Error::kOk;
}

Error Device::apply(const protocol::SetpointChunk& m) {
  if (!streamed_) return Error::kWrongMode;
  const std::uint32_t readIndex = mode_ == Mode::kClosedLoop ? sampleIndex_ - runStart_ : 0u;
  // Contiguous (a resend may overlap), and never overwriting a sample not yet used.
  if (m.startIndex > streamedUntil_) return Error::kOutOfRange;
  const std::uint32_t end = m.startIndex + m.count;
  if (end > readIndex + kSetpointBuffer) return Error::kExceedsCapacity;
  if (m.startIndex + m.count <= readIndex) return Error::kOk;  // all of it already past
  for (std::uint32_t i = 0; i < m.count; ++i) {
    const std::uint32_t index = m.startIndex + i;
    if (index >= readIndex) setpoints_[index % kSetpointBuffer] = m.samples[i];
  }
  if (end > streamedUntil_) streamedUntil_ = end;
  return Error::kOk;
}

Error Device::apply(const protocol::SetTelemetry& m) {
  const std::uint32_t maxRate = 1000000u / kControlPeriodUs;
  if (m.rateHz == 0) {
    telemetryEvery_ = 0;
  } else {
    const std::uint32_t rate = m.rateHz > maxRate ? maxRate : m.rateHz;
    telemetryEvery_ = static_cast<std::uint16_t>((maxRate / rate) * m.decimation);
  }
  telemetryCountdown_ = telemetryEvery_;
  return Error::kOk;
}

// ---- Runs ------------------------------------------------------------------------------------

void Device::beginRun(Mode mode) {
  mode_ = mode;
  runStart_ = sampleIndex_;
  countsAtStart_ = board_.encoderCounts();
  lastCounts_ = countsAtStart_;
  measuredPosition_ = 0.0f;
  measuredSpeed_ = 0.0f;
  runFlags_ = 0;
  lastFault_ = FaultCode::kNone;
  if (mode != Mode::kExcitation) positionLimit_ = 0.0f;
  if (modelLoaded_) {
    // The motor is at rest at the start of a run: the estimate starts from rest at x = 0.
    sensorless_.setup(model_).ok();
    if (estimatorMessage_.kind == protocol::EstimatorKind::kKalman) {
      configureEstimator(model_, estimatorMessage_).ok();
    }
  }
  if (mpcLoaded_) {
    mpc_.reset();
    mpc_.setLastInput(Mpc::InputVector::Constant(1, duty_));
  }
  board_.setLed(hal::Led::kActive, true);
}

void Device::stopMotor(Mode next) {
  duty_ = 0.0f;
  board_.setDuty(0.0f);
  mode_ = next;
  board_.setLed(hal::Led::kActive, false);
}

void Device::fault(FaultCode code, float value) {
  protocol::Fault f;
  f.code = code;
  f.modeBefore = mode_;
  f.timeUs = board_.timeUs();
  f.value = value;
  lastFault_ = code;
  stopMotor(Mode::kIdle);
  board_.setLed(hal::Led::kFault, true);
  send(f);
}

float Device::referenceAt(std::uint32_t index) {
  if (!streamed_) return signal::referenceAt(reference_, static_cast<float>(index) * kControlPeriodS);
  if (streamTotal_ != 0 && index >= streamTotal_) index = streamTotal_ - 1;  // hold the end
  if (index < streamedUntil_ && index + kSetpointBuffer >= streamedUntil_) {
    return setpoints_[index % kSetpointBuffer];
  }
  return streamedUntil_ > 0 ? setpoints_[(streamedUntil_ - 1) % kSetpointBuffer] : 0.0f;
}

void Device::runClosedLoop(float& u, std::uint16_t& iterations, std::uint16_t& flags) {
  const bool kalman = estimatorMessage_.kind == protocol::EstimatorKind::kKalman;
  if (kalman) {
    Mpc::OutputVector meas(1);
    meas[0] = measuredPosition_;
    kalman_.correct(meas).ok();
  }
  const Mpc::StateVector& dx = kalman ? kalman_.delta() : sensorless_.delta();
  const Mpc::OutputVector& y = kalman ? kalman_.output() : sensorless_.output();
  if (!dx.allFinite() || !y.allFinite()) {
    fault(FaultCode::kEstimatorDiverged, 0.0f);
    u = 0.0f;
    return;
  }
  const std::uint32_t k = sampleIndex_ - runStart_;
  if (streamed_ && k >= streamedUntil_ && (streamTotal_ == 0 || k < streamTotal_)) {
    flags |= protocol::flags::kSetpointUnderrun;
    ++counters_.underruns;
  }
  Mpc::Result result;
  Status s;
  if (preview_) {
    const int ny = mpc_.ny();
    trajectory_.setZero(mpc_.np() * ny);
    for (int i = 0; i < mpc_.np(); ++i) trajectory_[i * ny] = referenceAt(k + 1u + static_cast<std::uint32_t>(i));
    s = mpc_.stepPreview(dx, y, trajectory_, result);
  } else {
    Mpc::OutputVector r = Mpc::OutputVector::Zero(mpc_.ny());
    r[0] = referenceAt(k);
    s = mpc_.step(dx, y, r, result);
  }
  if (!s.ok()) {
    fault(FaultCode::kEstimatorDiverged, 0.0f);
    u = 0.0f;
    return;
  }
  u = result.u[0];
  iterations = static_cast<std::uint16_t>(result.iterations);
  if (result.status == mpc::SolveStatus::kIterationCap) flags |= protocol::flags::kQpIterationCap;
  if (result.activeConstraints > 0) flags |= protocol::flags::kConstraintActive;
}

void Device::controlStep() {
  ++counters_.controlSteps;
  board_.kickWatchdog();
  const std::uint64_t now = board_.timeUs();
  const std::uint32_t startCycles = board_.cycleCount();

  // Encoder: relative to the run start; wrap-safe through unsigned differences.
  const std::int32_t counts = board_.encoderCounts();
  const float metresPerCount = 2.0f * kPi * kWheelRadiusM / static_cast<float>(board_.countsPerRev());
  const auto delta = static_cast<std::int32_t>(static_cast<std::uint32_t>(counts) - static_cast<std::uint32_t>(lastCounts_));
  const auto sinceStart = static_cast<std::int32_t>(static_cast<std::uint32_t>(counts) - static_cast<std::uint32_t>(countsAtStart_));
  lastCounts_ = counts;
  measuredPosition_ = static_cast<float>(sinceStart) * metresPerCount;
  measuredSpeed_ = static_cast<float>(delta) * metresPerCount / kControlPeriodS;

  std::uint16_t flags = runFlags_;
  // Liveness: the motor never runs on a silent link.
  const bool silent = now - lastRxUs_ > kLinkTimeoutUs;
  if (silent) flags |= protocol::flags::kLinkLost;
  if (silent && mode_ != Mode::kIdle && !linkLostReported_) {
    linkLostReported_ = true;
    ++counters_.linkLossStops;
    fault(FaultCode::kLinkLost, static_cast<float>(now - lastRxUs_) * 1e-3f);
  }
  if (positionLimit_ > 0.0f && mode_ != Mode::kIdle && std::fabs(measuredPosition_) > positionLimit_) {
    flags |= protocol::flags::kPositionLimit;
    fault(FaultCode::kPositionLimit, measuredPosition_);
  }

  float u = 0.0f;
  float reference = 0.0f;
  std::uint16_t iterations = 0;
  switch (mode_) {
    case Mode::kOpenLoop:
      u = openLoopDuty_;
      break;
    case Mode::kExcitation:
      if (excitation_.finished()) {
        runFlags_ |= protocol::flags::kExcitationDone;
        flags |= protocol::flags::kExcitationDone;
        stopMotor(Mode::kIdle);
      } else {
        u = excitation_.next();
      }
      break;
    case Mode::kClosedLoop:
      reference = referenceAt(sampleIndex_ - runStart_);
      runClosedLoop(u, iterations, flags);
      break;
    default:
      break;
  }

  // Duty limits: the bridge's +-100 % and, in closed loop, the MPC's own bounds.
  float lo = -protocol::kMaxDuty, hi = protocol::kMaxDuty;
  if (mpcLoaded_) {
    lo = mpcMessage_.uMin > lo ? mpcMessage_.uMin : lo;
    hi = mpcMessage_.uMax < hi ? mpcMessage_.uMax : hi;
  }
  if (!std::isfinite(u)) u = 0.0f;
  if (u > hi || u < lo) {
    u = u > hi ? hi : lo;
    flags |= protocol::flags::kDutyLimited;
  }
  if (mode_ == Mode::kIdle) u = 0.0f;
  duty_ = u;
  board_.setDuty(u);
  if (mode_ == Mode::kClosedLoop) mpc_.setLastInput(Mpc::InputVector::Constant(1, u));

  // The estimate for this sample, reported before this step's input moves it on.
  float estimatedPosition = 0.0f, estimatedSpeed = 0.0f;
  if (modelLoaded_) {
    const bool kalman = estimatorMessage_.kind == protocol::EstimatorKind::kKalman;
    const Mpc::OutputVector& y = kalman ? kalman_.output() : sensorless_.output();
    estimatedPosition = y[0];
    estimatedSpeed = y.size() > 1 ? y[1] : 0.0f;
  }
  // The estimate follows the input actually applied (the paper's sensorless estimator).
  if (modelLoaded_) {
    const Mpc::InputVector uv = Mpc::InputVector::Constant(1, u);
    sensorless_.propagate(uv).ok();
    if (estimatorMessage_.kind == protocol::EstimatorKind::kKalman) kalman_.propagate(uv).ok();
  }
  if (modelLoaded_) flags |= protocol::flags::kModelLoaded;
  if (mpcLoaded_) flags |= protocol::flags::kMpcLoaded;
  if (lastFault_ != FaultCode::kNone) flags |= protocol::flags::kFault;
  if (lastFault_ == FaultCode::kEstop) flags |= protocol::flags::kEstop;

  const std::uint32_t cycles = board_.cycleCount() - startCycles;
  const std::uint32_t us = cycles / board_.cyclesPerUs();
  if (telemetryEvery_ != 0 && --telemetryCountdown_ == 0) {
    telemetryCountdown_ = telemetryEvery_;
    protocol::Telemetry t;
    t.estimatedPosition = estimatedPosition;
    t.estimatedSpeed = estimatedSpeed;
    t.reference = reference;
    t.qpIterations = iterations;
    t.solveTimeUs = static_cast<std::uint16_t>(us > 65535u ? 65535u : us);
    t.statusFlags = flags;
    sendTelemetry(t);
  }
  board_.setLed(hal::Led::kHeartbeat, (sampleIndex_ / 25u) % 2u == 0u);
  board_.setLed(hal::Led::kLink, !silent);
  ++sampleIndex_;
}

void Device::sendTelemetry(protocol::Telemetry& t) {
  t.timeUs = board_.timeUs();
  t.sampleIndex = sampleIndex_;
  t.mode = mode_;
  t.u = duty_;
  t.encoderCounts = lastCounts_;
  t.measuredPosition = measuredPosition_;
  t.measuredSpeed = measuredSpeed_;
  send(t);
}

}  // namespace motorlab::firmware
