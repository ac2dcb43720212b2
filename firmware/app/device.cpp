#include "firmware/app/device.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace motorlab::firmware {

namespace {

using protocol::Error;
using protocol::FaultCode;
using protocol::MessageType;
using protocol::Mode;

constexpr float kPi = 3.14159265f;
constexpr std::uint32_t kLinkReportEvery = 1000000u / kControlPeriodUs;  // LINK_COUNTERS: 1 s

// The CRC of a frame's type, seq and payload: what makes a repeat a repeat.
std::uint16_t frameCrc(const protocol::Frame& f) {
  std::uint16_t crc = protocol::crc16(&f.type, 1);
  crc = protocol::crc16(&f.seq, 1, crc);
  return protocol::crc16(f.payload, f.size, crc);
}

// A NACK's detail for a configuration check: the field it named.
std::uint8_t fieldDetail(const protocol::FieldError& e) {
  return static_cast<std::uint8_t>(e.field);
}

}  // namespace

// Routes each decoded command to Device::apply; the result becomes an ACK or a NACK.
struct Device::Dispatch {
  Device& device;
  Answer result;
  template <typename M>
  void operator()(const M& m) {
    result = device.apply(m);
  }
};

Device::Device(hal::Board& board, const DeviceIdentity& identity)
    : board_(board), identity_(identity) {
  board_.setDuty(0.0f);
  board_.setBridgeEnabled(false);
  lastCounts_ = board_.encoderCounts();
  lastRxUs_ = board_.timeUs();
  // The paper's wheel on the board's encoder and the default sensors, until SET_RIG says otherwise.
  protocol::SetRig rig;
  rig.countsPerRev = static_cast<std::uint32_t>(board_.countsPerRev());
  if (!configureRig(rig).ok()) configureRig(protocol::SetRig{}).ok();
}

// ---- Link ------------------------------------------------------------------------------------

void Device::poll() {
  std::uint8_t buffer[64];
  for (;;) {
    std::uint64_t arrivedUs = 0;
    const std::size_t n = board_.serialRead(buffer, sizeof buffer, arrivedUs);
    if (n == 0) break;
    // Every frame that ends in this chunk arrived no earlier than its first byte.
    decoder_.feedAll(buffer, n, [&](const protocol::Frame& f) { handleFrame(f, arrivedUs); });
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

void Device::answer(const protocol::Frame& f, const Answer& a) {
  if (a.code == Error::kOk) {
    send(protocol::Ack{f.seq, f.type});
    return;
  }
  ++counters_.nacks;
  send(protocol::Nack{f.seq, f.type, a.code, a.detail});
}

void Device::handleFrame(const protocol::Frame& f, std::uint64_t arrivedUs) {
  if (arrivedUs > lastRxUs_) lastRxUs_ = arrivedUs;
  ++counters_.commands;
  const auto type = static_cast<MessageType>(f.type);
  // STOP acts on its type alone: before its length, its payload or a repeat is looked at.
  if (type == MessageType::kStop) {
    answer(f, apply(protocol::Stop{}));
    return;
  }
  const bool infoRequest = type == MessageType::kHello || type == MessageType::kGetInfo;
  const std::uint16_t crc = frameCrc(f);
  if (const RecentFrame* repeat = findRecent(f.seq, crc); repeat != nullptr) {
    // The host sent the same frame again (it missed our answer): answer, do not execute.
    ++counters_.duplicates;
    if (infoRequest && repeat->answer.code == Error::kOk) {
      sendHelloAck();
    } else {
      answer(f, repeat->answer);
    }
    return;
  }
  if (type == MessageType::kHello) recentCount_ = 0;  // a new session numbers afresh
  Dispatch dispatch{*this, {}};
  protocol::FieldError why;
  const Error decoded = protocol::dispatchCommand(f, dispatch, why);
  const Answer a = decoded != Error::kOk ? Answer{decoded, fieldDetail(why)} : dispatch.result;
  if (type != MessageType::kHeartbeat) remember(f.seq, crc, a);  // heartbeats fill no slot
  if (a.code == Error::kOk && infoRequest) return;               // answered with HELLO_ACK
  answer(f, a);
  // The host checks the gains the device built against its own design.
  if (a.code == Error::kOk &&
      (type == MessageType::kSetMpc || (type == MessageType::kSetModel && mpcLoaded_))) {
    sendControllerInfo();
  }
}

const Device::RecentFrame* Device::findRecent(std::uint8_t seq, std::uint16_t crc) const {
  for (std::size_t i = 0; i < recentCount_; ++i) {
    const RecentFrame& r = recent_[i];
    if (r.seq == seq && r.crc == crc && counters_.commands - r.received <= kRepeatWindowFrames)
      return &r;
  }
  return nullptr;
}

void Device::remember(std::uint8_t seq, std::uint16_t crc, const Answer& a) {
  recent_[recentNext_] = RecentFrame{crc, seq, counters_.commands, a};
  recentNext_ = (recentNext_ + 1) % kRecentFrames;
  if (recentCount_ < kRecentFrames) ++recentCount_;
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

void Device::sendHelloAck() {
  const protocol::DeviceLimits& l = protocol::kDeviceLimits;
  protocol::HelloAck a;
  a.fwMajor = kFirmwareMajor;
  a.fwMinor = kFirmwareMinor;
  a.fwPatch = kFirmwarePatch;
  const std::size_t len = std::strlen(identity_.gitHash);
  for (std::size_t i = 0; i < a.gitHash.size() && i < len; ++i) a.gitHash[i] = identity_.gitHash[i];
  a.board = identity_.board;
  a.maxNx = l.maxNx;
  a.maxNy = l.maxNy;
  a.maxNp = l.maxNp;
  a.maxNc = l.maxNc;
  a.setpointBuffer = static_cast<std::uint16_t>(kSetpointBuffer);
  a.controlPeriodUs = l.controlPeriodUs;
  a.maxTelemetryRateHz = static_cast<std::uint16_t>(1000000u / kControlPeriodUs);
  a.maxIterations = l.maxIterations;
  a.latch = latch_;
  a.wheelRadius = rig_.wheelRadius;
  a.countsPerRev = rig_.countsPerRev;
  a.currentGain = rig_.currentGain;
  a.currentOffset = rig_.currentOffset;
  a.supplyRatio = rig_.supplyRatio;
  send(a);
}

void Device::sendLinkCounters() {
  const protocol::LinkCounters& c = decoder_.counters();
  protocol::LinkCountersReport r;
  r.frames = c.frames;
  r.crcErrors = c.crcErrors;
  r.framingErrors = c.framingErrors + c.oversizeErrors;
  r.droppedBytes = board_.serialRxDropped();
  r.duplicates = counters_.duplicates;
  r.lostFrames = c.lostFrames;
  r.txDropped = counters_.txDropped;
  send(r);
}

// ---- Commands ------------------------------------------------------------------------------

Device::Answer Device::motionAllowed() const {
  if (latch_ != FaultCode::kNone) return {Error::kLatched, static_cast<std::uint8_t>(latch_)};
  return {};
}

Device::Answer Device::apply(const protocol::Hello&) {
  // Whatever version the host speaks, it gets ours and decides.
  decoder_.resetSequence();
  sendHelloAck();
  return {};
}

Device::Answer Device::apply(const protocol::GetInfo&) {
  sendHelloAck();
  return {};
}

Device::Answer Device::apply(const protocol::Heartbeat&) {
  return {};
}

Device::Answer Device::apply(const protocol::Stop&) {
  estop();
  return {};
}

Device::Answer Device::apply(const protocol::ClearFault&) {
  if (latch_ == FaultCode::kNone) return {};
  // The link is back (this frame came over it); what may remain is the wheel still turning.
  if (!atRest()) return {Error::kFaultActive, static_cast<std::uint8_t>(latch_)};
  latch_ = FaultCode::kNone;
  board_.setLed(hal::Led::kFault, false);
  return {};
}

Device::Answer Device::apply(const protocol::SetMode& m) {
  switch (m.mode) {
    case Mode::kIdle:
      if (driving()) stopMotor();
      return {};
    case Mode::kOpenLoop:
      if (const Answer a = motionAllowed(); a.code != Error::kOk) return a;
      openLoopDuty_ = m.duty;
      if (mode_ != Mode::kOpenLoop) beginRun(Mode::kOpenLoop);
      return {};
    case Mode::kClosedLoop:
      if (const Answer a = motionAllowed(); a.code != Error::kOk) return a;
      if (!modelLoaded_ || !mpcLoaded_) return {Error::kWrongMode};  // SET_MODEL + SET_MPC first
      if (mode_ != Mode::kClosedLoop) beginRun(Mode::kClosedLoop);
      return {};
    default:  // an excitation starts with START_EXCITATION; latched, say that first
      if (const Answer a = motionAllowed(); a.code != Error::kOk) return a;
      return {Error::kWrongMode};
  }
}

namespace {
Device::Model modelFrom(const protocol::SetModel& m) {
  Device::Model model;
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
  return model;
}
}  // namespace

Device::Answer Device::apply(const protocol::SetModel& m) {
  if (driving()) return {Error::kWrongMode};  // stop before replacing the model
  if (const protocol::FieldError e = protocol::check(m, protocol::kDeviceLimits); !e.ok()) {
    return {e.code, fieldDetail(e)};
  }
  const Model model = modelFrom(m);
  const auto rejected = [](const Status& s) {
    return Answer{Error::kRejected, static_cast<std::uint8_t>(s.code)};
  };
  // Validate everything against the new model before touching the running configuration.
  if (const Status s = model::validate(model); !s.ok()) return rejected(s);
  if (mpcLoaded_) {
    if (const Status s = configureMpc(model, mpcMessage_); !s.ok()) return rejected(s);
  }
  if (const Status s = configureEstimator(model, estimatorMessage_); !s.ok()) {
    // Put the MPC and the estimator back on the model that still runs; they were accepted
    // before, so they succeed.
    if (mpcLoaded_) configureMpc(model_, mpcMessage_).ok();
    if (modelLoaded_) configureEstimator(model_, estimatorMessage_).ok();
    return rejected(s);
  }
  model_ = model;
  modelLoaded_ = true;
  return {};
}

Status Device::configureMpc(const Model& model, const protocol::SetMpc& m) {
  const auto c = protocol::mpcConfigFrom<Mpc::Config>(m, model.ny(), Mpc::kMaxOutputSteps);
  // setup() validates before it changes anything, and keeps the applied input: bumpless.
  return mpc_.setup(model, c);
}

Status Device::configureEstimator(const Model& model, const protocol::SetEstimator& m) {
  // The slow part (a Riccati solve for kalman and current): only here, when the command arrives.
  if (m.kind == protocol::EstimatorKind::kKalman || m.kind == protocol::EstimatorKind::kCurrent)
    ++counters_.kalmanDesigns;
  if (const Status s = chosen_.configure(model, m); !s.ok()) return s;
  // The sensorless estimator is always kept ready: it is the paper's method and the fallback.
  return sensorless_.setup(model);
}

Device::Answer Device::apply(const protocol::SetMpc& m) {
  if (const protocol::FieldError e = protocol::check(m, protocol::kDeviceLimits); !e.ok()) {
    return {e.code, fieldDetail(e)};
  }
  if (!modelLoaded_) return {Error::kWrongMode};  // SET_MODEL first: the MPC is built on it
  if (const Status s = configureMpc(model_, m); !s.ok()) {
    return {Error::kRejected, static_cast<std::uint8_t>(s.code)};
  }
  mpcMessage_ = m;
  mpcLoaded_ = true;
  preview_ = (m.flags & protocol::SetMpc::kFlagReferencePreview) != 0;
  return {};
}

Device::Answer Device::apply(const protocol::SetEstimator& m) {
  if (driving()) return {Error::kWrongMode};
  if (const protocol::FieldError e = protocol::check(m, protocol::kDeviceLimits); !e.ok()) {
    return {e.code, fieldDetail(e)};
  }
  if (!modelLoaded_) {
    // The paper's estimator needs nothing but the model, built when SET_MODEL comes: hosts send
    // it before every new model (the estimator in force is checked against a new model).
    if (m.kind != protocol::EstimatorKind::kSensorless) return {Error::kWrongMode};
    estimatorMessage_ = m;
    return {};
  }
  // A failed setup changes nothing: the old choice is configured again (it was accepted on this
  // model, so it succeeds) and stays in force.
  if (const Status s = configureEstimator(model_, m); !s.ok()) {
    configureEstimator(model_, estimatorMessage_).ok();
    return {Error::kRejected, static_cast<std::uint8_t>(s.code)};
  }
  estimatorMessage_ = m;
  return {};
}

Device::Answer Device::apply(const protocol::StartExcitation& m) {
  if (const Answer a = motionAllowed(); a.code != Error::kOk) return a;
  if (mode_ == Mode::kClosedLoop) return {Error::kWrongMode};
  const Status st = excitation_.reset(protocol::excitationSpecFrom(m, kControlPeriodS));
  if (!st.ok()) return {Error::kRejected, static_cast<std::uint8_t>(st.code)};
  beginRun(Mode::kExcitation);
  excitationLimit_ = m.positionLimit;
  return {};
}

Device::Answer Device::apply(const protocol::SetReference& m) {
  const bool running = mode_ == Mode::kClosedLoop;
  if (m.kind == protocol::ReferenceKind::kStreamed) {
    // Mid-run the stream starts at the run's next sample and, until its first sample arrives,
    // holds the reference in force now instead of dropping to 0.
    streamHold_ = running ? referenceAt(runSample()) : 0.0f;
    streamed_ = true;
    streamStart_ = running ? runSample() : 0u;
    streamTotal_ = m.totalSamples;
    streamedUntil_ = 0;
    return {};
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
  if (const Status s = signal::validate(r); !s.ok()) {
    return {Error::kRejected, static_cast<std::uint8_t>(s.code)};
  }
  reference_ = r;
  streamed_ = false;
  return {};
}

Device::Answer Device::apply(const protocol::SetpointChunk& m) {
  if (!streamed_) return {Error::kWrongMode};
  // The stream sample the next control step reads; nothing before it matters any more.
  const std::uint32_t k = runSample();
  const std::uint32_t readIndex =
      mode_ == Mode::kClosedLoop && k > streamStart_ ? k - streamStart_ : 0u;
  // Contiguous (a resend may overlap), and never overwriting a sample not yet used.
  if (m.startIndex > streamedUntil_) return {Error::kOutOfRange};
  const std::uint32_t end = m.startIndex + m.count;
  if (end > readIndex + kSetpointBuffer) return {Error::kExceedsCapacity};
  if (end <= readIndex) return {};  // all of it already past
  for (std::uint32_t i = 0; i < m.count; ++i) {
    const std::uint32_t index = m.startIndex + i;
    if (index >= readIndex) setpoints_[index % kSetpointBuffer] = m.samples[i];
  }
  if (end > streamedUntil_) streamedUntil_ = end;
  return {};
}

Device::Answer Device::apply(const protocol::SetTelemetry& m) {
  const std::uint32_t maxRate = 1000000u / kControlPeriodUs;
  if (m.rateHz == 0) {
    telemetryEvery_ = 0;
  } else {
    // At most (50 / 1) * 65535 steps: no overflow in 32 bits.
    const std::uint32_t rate = m.rateHz > maxRate ? maxRate : m.rateHz;
    telemetryEvery_ = (maxRate / rate) * m.decimation;
  }
  telemetryCountdown_ = telemetryEvery_;
  return {};
}

Device::Answer Device::apply(const protocol::SetLimits& m) {
  if (driving()) return {Error::kWrongMode};  // limits change at rest
  if (const protocol::FieldError e = protocol::check(m, protocol::kDeviceLimits); !e.ok()) {
    return {e.code, fieldDetail(e)};
  }
  limits_ = m;
  return {};
}

protocol::FieldError Device::configureRig(const protocol::SetRig& m) {
  if (driving()) return protocol::FieldError{Error::kWrongMode};  // a run's units stay its own
  if (const protocol::FieldError e = protocol::check(m, protocol::kDeviceLimits); !e.ok()) return e;
  rig_ = m;
  metresPerCount_ = 2.0f * kPi * m.wheelRadius / static_cast<float>(m.countsPerRev);
  return {};
}

Device::Answer Device::apply(const protocol::SetRig& m) {
  const protocol::FieldError e = configureRig(m);
  return {e.code, fieldDetail(e)};
}

// ---- Runs and stops ----------------------------------------------------------------------------

void Device::beginRun(Mode mode) {
  mode_ = mode;
  runFlags_ = 0;
  excitationLimit_ = 0.0f;
  if (modelLoaded_) {
    // The motor is at rest at the start of a run: the estimate starts from rest at x = 0. The
    // Kalman gain is kept: its Riccati iteration ran when SET_ESTIMATOR or SET_MODEL arrived.
    sensorless_.setup(model_).ok();
    chosen_.restart();
  }
  // `current` first measures at rest what drifts (the sensor's offset, the winding's R).
  calibrating_ = mode == Mode::kClosedLoop && modelLoaded_ &&
                 chosen_.kind() == protocol::EstimatorKind::kCurrent;
  if (calibrating_) calibration_.begin(chosen_.current());
  startRunClock(sampleIndex_);             // the next step's
  board_.setBridgeEnabled(!calibrating_);  // the offset is read with the bridge off
  board_.setLed(hal::Led::kActive, true);
}

void Device::startRunClock(std::uint32_t firstSample) {
  runStart_ = firstSample;
  countsAtStart_ = board_.encoderCounts();
  lastCounts_ = countsAtStart_;
  measuredPosition_ = 0.0f;
  measuredSpeed_ = 0.0f;
  if (mpcLoaded_) {
    mpc_.reset();
    mpc_.setLastInput(Mpc::InputVector::Constant(1, duty_));
  }
}

void Device::stopMotor() {
  duty_ = 0.0f;
  board_.setDuty(0.0f);
  board_.setBridgeEnabled(false);
  mode_ = Mode::kIdle;
  board_.setLed(hal::Led::kActive, false);
}

void Device::estop() {
  const Mode before = mode_;
  stopMotor();
  // The first cause is kept: a STOP on a device already latched by a fault does not hide it.
  if (latch_ == FaultCode::kNone) latch_ = FaultCode::kEstop;
  board_.setLed(hal::Led::kFault, true);
  protocol::Fault f;
  f.code = FaultCode::kEstop;
  f.modeBefore = before;
  f.timeUs = board_.timeUs();
  send(f);
}

void Device::fault(FaultCode code, float value) {
  protocol::Fault f;
  f.code = code;
  f.modeBefore = mode_;
  f.timeUs = board_.timeUs();
  f.value = value;
  stopMotor();
  if (latch_ == FaultCode::kNone) latch_ = code;
  board_.setLed(hal::Led::kFault, true);
  send(f);
}

// ---- The control step
// ----------------------------------------------------------------------------

float Device::referenceAt(std::uint32_t k) {
  if (!streamed_) return signal::referenceAt(reference_, static_cast<float>(k) * kControlPeriodS);
  if (k < streamStart_) return streamHold_;
  std::uint32_t i = k - streamStart_;
  if (streamTotal_ != 0 && i >= streamTotal_) i = streamTotal_ - 1;  // hold the end
  if (i < streamedUntil_ && i + kSetpointBuffer >= streamedUntil_) {
    return setpoints_[i % kSetpointBuffer];
  }
  return streamedUntil_ > 0 ? setpoints_[(streamedUntil_ - 1) % kSetpointBuffer] : streamHold_;
}

const Device::Mpc::OutputVector& Device::estimate() const {
  return chosen_.kind() == protocol::EstimatorKind::kSensorless ? sensorless_.output()
                                                                : chosen_.output();
}

const Device::Mpc::StateVector& Device::estimateDelta() const {
  return chosen_.kind() == protocol::EstimatorKind::kSensorless ? sensorless_.delta()
                                                                : chosen_.delta();
}

void Device::runCalibration(float& u) {
  if (!std::isfinite(current_) || !std::isfinite(supply_)) {
    fault(FaultCode::kEstimateNotFinite, 0.0f);  // the board gives no current to estimate from
    return;
  }
  if (const Status s = calibration_.step(chosen_.current(), current_, supply_, currentClipped_, u);
      !s.ok()) {
    fault(FaultCode::kEstimateNotFinite, static_cast<float>(s.code));
    return;
  }
  board_.setBridgeEnabled(u != 0.0f);
}

void Device::runClosedLoop(float& u, std::uint16_t& iterations, std::uint16_t& flags) {
  if (chosen_.kind() == protocol::EstimatorKind::kKalman) {
    Mpc::OutputVector meas(1);
    meas[0] = measuredPosition_;
    chosen_.kalman().correct(meas).ok();
  } else if (chosen_.kind() == protocol::EstimatorKind::kCurrent) {
    if (!chosen_.current().correct(current_, supply_, currentClipped_).ok()) {
      fault(FaultCode::kEstimateNotFinite, 0.0f);  // no current or supply reading
      return;
    }
  }
  const Mpc::StateVector& dx = estimateDelta();
  const Mpc::OutputVector& y = estimate();
  if (!dx.allFinite() || !y.allFinite()) {
    fault(FaultCode::kEstimateNotFinite, 0.0f);
    return;
  }
  const std::uint32_t k = runSample();
  if (streamed_ && k >= streamStart_) {
    const std::uint32_t i = k - streamStart_;
    if (i >= streamedUntil_ && (streamTotal_ == 0 || i < streamTotal_)) {
      flags |= protocol::flags::kSetpointUnderrun;
      ++counters_.underruns;
    }
  }
  // The QP in float keeps its constraints and its direction for position errors up to about
  // 1e5 m; a reference farther than kMaxReferenceReach from the estimate is seen at that reach,
  // which changes nothing a rig can do (the duty saturates metres before). One that overflowed
  // float stays infinite, for the MPC to refuse (a solver failure).
  const auto reachable = [&](float r) {
    if (!std::isfinite(r)) return r;
    const float low = y[0] - kMaxReferenceReach, high = y[0] + kMaxReferenceReach;
    return r < low ? low : (r > high ? high : r);
  };
  const float uPrev = mpc_.lastInput()[0];
  Mpc::Result result;
  Status s;
  if (preview_) {
    const int ny = mpc_.ny();
    trajectory_.setZero(mpc_.np() * ny);
    for (int i = 0; i < mpc_.np(); ++i) {
      trajectory_[i * ny] = reachable(referenceAt(k + 1u + static_cast<std::uint32_t>(i)));
    }
    s = mpc_.stepPreview(dx, y, trajectory_, result);
  } else {
    Mpc::OutputVector r = Mpc::OutputVector::Zero(mpc_.ny());
    r[0] = reachable(referenceAt(k));
    s = mpc_.step(dx, y, r, result);
  }
  if (!s.ok()) {
    fault(FaultCode::kSolverFailure, static_cast<float>(s.code));
    return;
  }
  u = result.u[0];
  if (!std::isfinite(u)) return;  // the caller faults
  // The MPC's own input is its last one (its Δu); the motor gets it with friction compensated.
  // Its bounds on u and Δu hold whatever the QP's rounding left.
  const float duLow = uPrev + mpcMessage_.duMin, duHigh = uPrev + mpcMessage_.duMax;
  u = u > duHigh ? duHigh : (u < duLow ? duLow : u);
  u = u > mpcMessage_.uMax ? mpcMessage_.uMax : (u < mpcMessage_.uMin ? mpcMessage_.uMin : u);
  mpc_.setLastInput(Mpc::InputVector::Constant(1, u));
  if ((estimatorMessage_.flags & protocol::SetEstimator::kFlagFrictionFeedForward) != 0) {
    u = protocol::frictionModelFrom<float>(estimatorMessage_).compensate(u, chosen_.direction());
  }
  iterations = static_cast<std::uint16_t>(result.iterations);
  if (result.status == mpc::SolveStatus::kIterationCap) flags |= protocol::flags::kQpIterationCap;
  if (result.activeConstraints > 0) flags |= protocol::flags::kConstraintActive;
}

void Device::checkLimits(std::uint16_t& flags) {
  // The position window: SET_LIMITS', tightened during an excitation by its own limit.
  float window = limits_.positionWindow;
  if (mode_ == Mode::kExcitation && excitationLimit_ > 0.0f &&
      (window == 0.0f || excitationLimit_ < window)) {
    window = excitationLimit_;
  }
  if (window > 0.0f && std::fabs(measuredPosition_) > window) {
    flags |= protocol::flags::kPositionWindow;
    if (driving()) fault(FaultCode::kPositionWindow, measuredPosition_);
    return;
  }
  // The estimate for this sample against the encoder, in every mode that drives the motor.
  if (!driving() || !modelLoaded_ || !(limits_.maxDivergence > 0.0f)) return;
  const Mpc::OutputVector& y = estimate();
  if (!y.allFinite()) {
    fault(FaultCode::kEstimateNotFinite, 0.0f);
    return;
  }
  const float divergence = measuredPosition_ - y[0];
  if (std::fabs(divergence) > limits_.maxDivergence) {
    fault(FaultCode::kEstimateDivergence, divergence);
  }
}

void Device::controlStep(std::uint32_t periods) {
  ++counters_.controlSteps;
  const std::uint64_t now = board_.timeUs();
  stepStartUs_ = now;
  const std::uint32_t startCycles = board_.cycleCount();
  if (periods == 0) periods = 1;  // called without a tick: count it as one

  // The period is counted, not assumed: ticks that passed without a step were missed.
  if (periods > 1) {
    counters_.missedPeriods += periods - 1;
    if (driving()) fault(FaultCode::kOverrun, static_cast<float>(periods - 1));
  }

  // Encoder: relative to the run start; wrap-safe through unsigned differences.
  const std::int32_t counts = board_.encoderCounts();
  const auto delta = static_cast<std::int32_t>(static_cast<std::uint32_t>(counts) - static_cast<std::uint32_t>(lastCounts_));
  const auto sinceStart = static_cast<std::int32_t>(static_cast<std::uint32_t>(counts) - static_cast<std::uint32_t>(countsAtStart_));
  lastCounts_ = counts;
  measuredPosition_ = static_cast<float>(sinceStart) * metresPerCount_;
  measuredSpeed_ =
      static_cast<float>(delta) * metresPerCount_ / (static_cast<float>(periods) * kControlPeriodS);
  // The bridge's current and supply over the period that just ended, in A and V.
  if (hal::SenseReading sense; board_.readSense(sense)) {
    current_ = (sense.currentVolts - rig_.currentOffset) / rig_.currentGain;
    supply_ = sense.supplyVolts / rig_.supplyRatio;
    currentClipped_ = sense.currentClipped;
  } else {
    current_ = supply_ = std::numeric_limits<float>::quiet_NaN();
    currentClipped_ = false;
  }
  const bool still = (delta < 0 ? -delta : delta) <= static_cast<std::int32_t>(periods);
  stillPeriods_ = still ? (stillPeriods_ < kRestPeriods ? stillPeriods_ + 1 : kRestPeriods) : 0;

  std::uint16_t flags = runFlags_;
  if (currentClipped_) flags |= protocol::flags::kCurrentClipped;
  // Liveness: the motor never runs on a silent link. Stop at the last tick that still precedes
  // the deadline (last valid frame + 300 ms, less the guard), not at the first one after it.
  const std::uint64_t silence = now > lastRxUs_ ? now - lastRxUs_ : 0u;
  if (silence > linkTimeoutUs_) flags |= protocol::flags::kLinkLost;
  if (driving() && silence + kControlPeriodUs + kLinkGuardUs > linkTimeoutUs_) {
    ++counters_.linkLossStops;
    fault(FaultCode::kLinkLost, static_cast<float>(silence) * 1e-3f);
  }
  checkLimits(flags);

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
        stopMotor();
      } else {
        u = excitation_.next();
      }
      break;
    case Mode::kClosedLoop:
      if (calibrating_) {
        flags |= protocol::flags::kCalibrating;
        runCalibration(u);
      } else {
        reference = referenceAt(runSample());
        runClosedLoop(u, iterations, flags);
      }
      break;
    default:
      break;
  }
  if (!std::isfinite(u)) {
    if (driving()) fault(FaultCode::kNonFiniteCommand, 0.0f);
    u = 0.0f;
  }

  // Duty limits: the bridge's +-100 % and the MPC's own bounds.
  float lo = -protocol::kMaxDuty, hi = protocol::kMaxDuty;
  if (mpcLoaded_) {
    lo = mpcMessage_.uMin > lo ? mpcMessage_.uMin : lo;
    hi = mpcMessage_.uMax < hi ? mpcMessage_.uMax : hi;
  }
  if (u > hi || u < lo) {
    u = u > hi ? hi : lo;
    flags |= protocol::flags::kDutyLimited;
  }
  if (!driving()) u = 0.0f;
  duty_ = u;
  board_.setDuty(u);

  // The estimate for this sample, reported before this step's input moves it on.
  float estimatedPosition = 0.0f, estimatedSpeed = 0.0f;
  if (modelLoaded_) {
    const Mpc::OutputVector& y = estimate();
    estimatedPosition = y[0];
    estimatedSpeed = y.size() > 1 ? y[1] : 0.0f;
    // The estimate follows the input actually applied (the paper's sensorless estimator); a
    // calibration's duties hold the wheel at rest and move no estimate.
    if (!calibrating_) {
      const Mpc::InputVector uv = Mpc::InputVector::Constant(1, u);
      sensorless_.propagate(uv).ok();
      chosen_.propagate(uv).ok();
    }
  }
  if (calibrating_ && (!driving() || calibration_.finished())) {
    // The calibration is over (or the run stopped): the run's sample 0 is the next step's.
    calibrating_ = false;
    if (driving()) {
      startRunClock(sampleIndex_ + periods);
      board_.setBridgeEnabled(true);
    }
  }

  // The step must end before the next period begins (the watchdog is kicked when it has).
  board_.kickWatchdog();
  const std::uint64_t stepUs = board_.timeUs() - stepStartUs_;
  if (stepUs >= kControlPeriodUs && driving()) {
    fault(FaultCode::kOverrun, static_cast<float>(stepUs) / static_cast<float>(kControlPeriodUs));
  }

  if (modelLoaded_) flags |= protocol::flags::kModelLoaded;
  if (mpcLoaded_) flags |= protocol::flags::kMpcLoaded;
  if (latch_ != FaultCode::kNone) flags |= protocol::flags::kLatched;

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
  if (counters_.controlSteps % kLinkReportEvery == 0) sendLinkCounters();
  board_.setLed(hal::Led::kHeartbeat, (sampleIndex_ / 25u) % 2u == 0u);
  board_.setLed(hal::Led::kLink, !(silence > linkTimeoutUs_));
  sampleIndex_ += periods;
}

void Device::sendTelemetry(protocol::Telemetry& t) {
  t.timeUs = board_.timeUs();
  t.sampleIndex = sampleIndex_;
  t.mode = mode_;
  t.u = duty_;
  t.encoderCounts = lastCounts_;
  t.measuredPosition = measuredPosition_;
  t.measuredSpeed = measuredSpeed_;
  t.latch = latch_;
  t.current = current_;
  t.supply = supply_;
  send(t);
}

}  // namespace motorlab::firmware
