#include "app/runner/run_recorder.hpp"

#include <algorithm>
#include <cmath>

#include "app/link/control_period.hpp"
#include "core/protocol/model_frame.hpp"

namespace motorlab::app {

namespace {
// The wheel is at rest after a stop: u = 0 and below 1 mm/s.
constexpr float kRestSpeed = 1e-3f;
// How long a run that got a FAULT waits for the wheel to be reported at rest [s, device time].
constexpr double kCoastDownS = 5.0;

}  // namespace

// ---- CommandSequence -------------------------------------------------------------------------

void CommandSequence::addModel(const model::StateSpaceXd& discrete) {
  add(protocol::SetEstimator{});  // kind sensorless
  add(protocol::setModelFrom(discrete));
}

CommandSequence::CommandSequence(DeviceLink* link, QObject* parent) : QObject(parent), link_(link) {
  answerTimeout_.setSingleShot(true);
  connect(&answerTimeout_, &QTimer::timeout, this, [this] {
    fail(QStringLiteral("the device did not answer %1").arg(pendingName_));
  });
}

bool CommandSequence::start(QString& error) {
  if (running_) {
    error = QStringLiteral("a command sequence is already in progress");
    return false;
  }
  if (link_ == nullptr || link_->state() != DeviceLink::State::Connected) {
    error = QStringLiteral("the device is not connected");
    return false;
  }
  running_ = true;
  pendingSeq_ = -1;
  connections_ << connect(link_, &DeviceLink::ackReceived, this, [this](quint8 seq, quint8) {
    if (pendingSeq_ != static_cast<int>(seq)) return;
    pendingSeq_ = -1;
    answerTimeout_.stop();
    emit commandAcked(pendingName_);
    if (!running_) return;  // a slot cancelled the sequence: no signal follows
    QString sendError;
    if (!sendNext(sendError)) fail(sendError);
  });
  connections_ << connect(link_, &DeviceLink::nackReceived, this, [this](const protocol::Nack& n) {
    if (pendingSeq_ != static_cast<int>(n.seq)) return;
    fail(QStringLiteral("the device refused %1: %2").arg(pendingName_, nackReason(n)));
  });
  connections_ << connect(link_, &DeviceLink::stateChanged, this, [this](DeviceLink::State s) {
    if (s != DeviceLink::State::Connected) fail(QStringLiteral("link lost"));
  });
  // A STOP is leaving: nothing queued may follow it, not even on an ACK already in flight.
  connections_ << connect(link_, &DeviceLink::stopRequested, this,
                          [this] { fail(QStringLiteral("stopped (E-STOP)")); });
  if (sendNext(error)) return true;
  stopListening();
  return false;
}

bool CommandSequence::sendNext(QString& error) {
  if (queue_.empty()) {
    stopListening();
    emit completed();
    return true;
  }
  pendingName_ = names_.front();
  const int seq = queue_.front()();
  queue_.erase(queue_.begin());
  names_.erase(names_.begin());
  if (seq < 0) {
    error = link_->errorString();  // "cannot send SET_MPC: ..." names the command
    return false;
  }
  pendingSeq_ = seq;
  // Generous: the link itself is declared lost after timeoutMs without any frame.
  answerTimeout_.start(std::max(1000, 3 * link_->timeoutMs()));
  return true;
}

void CommandSequence::fail(const QString& message) {
  if (!running_) return;
  stopListening();
  emit failed(message);
}

void CommandSequence::cancel() { stopListening(); }

void CommandSequence::stopListening() {
  running_ = false;
  pendingSeq_ = -1;
  queue_.clear();
  names_.clear();
  answerTimeout_.stop();
  for (const auto& c : connections_) disconnect(c);
  connections_.clear();
}

// ---- RunRecorder -----------------------------------------------------------------------------

RunRecorder::RunRecorder(DeviceLink* link, QObject* parent) : QObject(parent), link_(link) {
  qRegisterMetaType<motorlab::app::RunOutcome>();
  restTimeout_.setSingleShot(true);
  connect(&restTimeout_, &QTimer::timeout, this, [this] {
    finish(RunOutcome::Status::kFailed,
           faultMessage_ + QStringLiteral(" (the wheel was not seen at rest)"));
  });
}

bool RunRecorder::begin(const QString& path, const QList<QPair<QString, QString>>& metadata, QString& error) {
  if (running_) {
    error = QStringLiteral("a run is already in progress");
    return false;
  }
  if (link_ == nullptr || link_->state() != DeviceLink::State::Connected) {
    error = QStringLiteral("the device is not connected");
    return false;
  }
  ts_ = reportedControlPeriodS(link_);
  if (ts_ <= 0) {
    error = QStringLiteral("the device has not reported its control period (no HELLO_ACK yet)");
    return false;
  }
  QList<QPair<QString, QString>> meta = metadata;
  if (link_->hasDeviceInfo()) {
    const auto& info = link_->deviceInfo();
    meta.append({"firmware", QStringLiteral("%1.%2.%3 (%4)").arg(info.fwMajor).arg(info.fwMinor).arg(info.fwPatch)
                                 .arg(QString::fromLatin1(info.gitHash.data(), static_cast<qsizetype>(qstrnlen(info.gitHash.data(), info.gitHash.size()))))});
  }
  meta.append(qMakePair(QStringLiteral("link"), link_->description()));
  // The columns wait for the first sample: it tells whether the board senses current and supply.
  if (!writer_.create(path, error)) return false;
  header_ = meta;
  samples_.clear();
  haveFirst_ = false;
  stopping_ = false;
  faultMessage_.clear();
  clippedAtRestNoted_ = false;
  running_ = true;
  if (sequence_ != nullptr) sequence_->deleteLater();
  sequence_ = new CommandSequence(link_, this);
  connect(sequence_, &CommandSequence::failed, this, [this](const QString& message) {
    if (stopping_) return;  // an E-STOP cancelled it: the coast-down is being recorded
    if (link_ != nullptr)
      link_->send(protocol::SetMode{});  // whatever was accepted, the motor stays off
    finish(RunOutcome::Status::kFailed, message);
  });
  // Connected before the sequence starts, so this runs before the sequence's own cancel.
  connections_ << connect(link_, &DeviceLink::stopRequested, this,
                          [this] { beginStopping(QStringLiteral("stopped: E-STOP")); });
  connections_ << connect(link_, &DeviceLink::telemetryReceived, this, &RunRecorder::onTelemetry);
  connections_ << connect(link_, &DeviceLink::stateChanged, this, [this](DeviceLink::State s) {
    if (s != DeviceLink::State::Connected) finish(RunOutcome::Status::kFailed, QStringLiteral("link lost"));
  });
  connections_ << connect(link_, &DeviceLink::faultReceived, this, &RunRecorder::onFault);
  return true;
}

void RunRecorder::onFault(const protocol::Fault& f) {
  if (f.code == protocol::FaultCode::kSetpointUnderrun) return;  // reported, not fatal
  beginStopping(
      QStringLiteral("device fault: %1").arg(QString::fromLatin1(protocol::faultName(f.code))));
}

void RunRecorder::beginStopping(const QString& message) {
  if (!running_ || stopping_) return;
  // The motor is being stopped; record the coast-down until the wheel is at rest.
  stopping_ = true;
  faultMessage_ = message;
  if (sequence_ != nullptr) sequence_->cancel();
  const double scale = link_ != nullptr ? static_cast<double>(link_->heartbeatMs()) / 100.0 : 1.0;
  restTimeout_.start(static_cast<int>(kCoastDownS * 1000.0 * scale));
}

bool RunRecorder::startSequence(QString& error) {
  if (sequence_->start(error)) return true;
  finish(RunOutcome::Status::kFailed, error);
  return false;
}

bool RunRecorder::startExperiment(const protocol::StartExcitation& excitation, const QString& path,
                                  const QList<QPair<QString, QString>>& metadata, QString& error) {
  if (const protocol::Error e = protocol::validate(excitation); e != protocol::Error::kOk) {
    error = QStringLiteral("invalid excitation: %1").arg(QString::fromLatin1(protocol::errorName(e)));
    return false;
  }
  QList<QPair<QString, QString>> meta = metadata;
  meta.append(qMakePair(QStringLiteral("source"), QStringLiteral("excitation")));
  meta.append(qMakePair(QStringLiteral("seed"), QString::number(excitation.seed)));
  if (!begin(path, meta, error)) return false;
  runMode_ = protocol::Mode::kExcitation;
  plannedSamples_ = static_cast<std::uint32_t>(std::lround(excitation.duration / ts_));
  sequence_->add(excitation);
  return startSequence(error);
}

bool RunRecorder::startTracking(const TrackPlan& plan, const QString& path,
                                const QList<QPair<QString, QString>>& metadata, QString& error) {
  const double deviceTs = reportedControlPeriodS(link_);
  if (plan.model.nx() < 1 || !plan.model.isDiscrete() || std::abs(plan.model.ts - deviceTs) > 1e-9) {
    error = QStringLiteral("the model must be discrete at the device's Ts = %1 s").arg(deviceTs);
    return false;
  }
  if (!(plan.duration > 0) || !std::isfinite(plan.duration)) {
    error = QStringLiteral("the duration must be a positive number of seconds");
    return false;
  }
  const bool streamed = !plan.setpoints.empty();
  if (streamed) {
    for (std::size_t i = 0; i < plan.setpoints.size(); ++i) {
      if (!std::isfinite(plan.setpoints[i])) {
        error = QStringLiteral("streamed reference sample %1 is not a finite number").arg(i);
        return false;
      }
    }
    if (link_ == nullptr || !link_->hasDeviceInfo() || link_->deviceInfo().setpointBuffer == 0) {
      error = QStringLiteral("the device reported no setpoint buffer: it cannot take a streamed reference");
      return false;
    }
  }
  QList<QPair<QString, QString>> meta = metadata;
  meta.append(qMakePair(QStringLiteral("source"), QStringLiteral("closed loop")));
  if (!begin(path, meta, error)) return false;
  runMode_ = protocol::Mode::kClosedLoop;
  plannedSamples_ = static_cast<std::uint32_t>(std::lround(plan.duration / ts_));
  setpoints_ = plan.setpoints;
  setpointsSent_ = 0;
  setpointBuffer_ = streamed ? link_->deviceInfo().setpointBuffer : 0;
  protocol::SetMode idle;  // a model can only change while not in closed loop
  protocol::SetMode closed;
  closed.mode = protocol::Mode::kClosedLoop;
  sequence_->add(idle);
  sequence_->addModel(plan.model);
  sequence_->add(plan.mpc);
  sequence_->add(plan.estimator);
  if (streamed) {
    protocol::SetReference r;
    r.kind = protocol::ReferenceKind::kStreamed;
    r.totalSamples = static_cast<std::uint32_t>(setpoints_.size());
    sequence_->add(r);
    // Fill the device's buffer before the loop starts; telemetry keeps it ahead afterwards.
    const auto prefill = std::min<std::size_t>(setpoints_.size(), setpointBuffer_);
    for (std::size_t start = 0; start < prefill; start += protocol::kMaxChunkSamples) {
      protocol::SetpointChunk c;
      c.startIndex = static_cast<std::uint32_t>(start);
      c.count = static_cast<std::uint8_t>(std::min(protocol::kMaxChunkSamples, prefill - start));
      for (std::size_t i = 0; i < c.count; ++i) c.samples[i] = setpoints_[start + i];
      sequence_->add(c);
    }
    setpointsSent_ = static_cast<std::uint32_t>(prefill);
    // Chunks in flight are kept until ACKed. A chunk lost on the way is never answered, and
    // the next one is refused (it leaves a gap): streaming resumes from the earliest chunk
    // not ACKed, and the refusals of the chunks after it are then ignored.
    connections_ << connect(link_, &DeviceLink::ackReceived, this, [this](quint8 seq, quint8 type) {
      if (type == static_cast<quint8>(protocol::MessageType::kSetpointChunk)) chunkStarts_.remove(seq);
    });
    connections_ << connect(link_, &DeviceLink::nackReceived, this, [this](const protocol::Nack& n) {
      if (!chunkStarts_.contains(n.seq)) return;
      for (const std::uint32_t start : std::as_const(chunkStarts_)) setpointsSent_ = std::min(setpointsSent_, start);
      chunkStarts_.clear();
    });
  } else {
    sequence_->add(plan.reference);
  }
  sequence_->add(closed);
  return startSequence(error);
}

void RunRecorder::sendSetpoints(std::uint32_t until) {
  until = std::min<std::uint32_t>(until, static_cast<std::uint32_t>(setpoints_.size()));
  // Whole chunks while far from the end, so the link does not carry one frame per sample.
  while (setpointsSent_ < until &&
         (until - setpointsSent_ >= protocol::kMaxChunkSamples || until == setpoints_.size())) {
    protocol::SetpointChunk c;
    c.startIndex = setpointsSent_;
    c.count = static_cast<std::uint8_t>(std::min<std::uint32_t>(protocol::kMaxChunkSamples, until - setpointsSent_));
    for (std::uint32_t i = 0; i < c.count; ++i) c.samples[i] = setpoints_[setpointsSent_ + i];
    const int seq = link_->send(c);
    if (seq < 0) return;
    chunkStarts_.insert(static_cast<quint8>(seq), setpointsSent_);
    setpointsSent_ += c.count;
  }
}

void RunRecorder::abort() {
  if (!running_) return;
  if (sequence_ != nullptr) sequence_->cancel();  // nothing queued follows the idle
  if (link_ != nullptr) link_->send(protocol::SetMode{});
  finish(RunOutcome::Status::kAborted, QStringLiteral("aborted"));
}

void RunRecorder::onTelemetry(const protocol::Telemetry& t) {
  if (!running_) return;
  if (stopping_) {
    // A `current` run's calibration at rest refuses a clipped reading (the fault says only that
    // the estimate failed); the step that faulted reports both flags.
    constexpr std::uint16_t kClippedAtRest =
        protocol::flags::kCalibrating | protocol::flags::kCurrentClipped;
    if ((t.statusFlags & kClippedAtRest) == kClippedAtRest && !clippedAtRestNoted_) {
      clippedAtRestNoted_ = true;
      faultMessage_ += QStringLiteral(
          " (the current sensor read the ADC's rail in the calibration at rest: its zero or gain "
          "does not fit the ADC's range)");
    }
    // After a FAULT every sample is kept, whatever the mode, until the wheel is at rest.
    QString error;
    if (haveFirst_ && !writer_.append(telemetryRow(t, firstSample_, ts_, sensing_), error)) {
      finish(RunOutcome::Status::kFailed, error);
      return;
    }
    if (haveFirst_) {
      samples_.push_back(t);
      emit sampleRecorded(t);
    }
    if (t.mode == protocol::Mode::kIdle && t.u == 0.0f && std::abs(t.measuredSpeed) < kRestSpeed) {
      finish(RunOutcome::Status::kFailed, faultMessage_);
    }
    return;
  }
  if (t.mode != runMode_) {
    // The excitation ends with the device back in idle and the done flag set.
    if (haveFirst_ && runMode_ == protocol::Mode::kExcitation && (t.statusFlags & protocol::flags::kExcitationDone) != 0) {
      finish(RunOutcome::Status::kCompleted, QString());
    }
    return;
  }
  // A `current` run's calibration at rest comes first (flagged): the run, its sample 0 (the
  // reference's t = 0, the encoder's zero) and its planned length begin after it.
  if (runMode_ == protocol::Mode::kClosedLoop && (t.statusFlags & protocol::flags::kCalibrating) != 0)
    return;
  if (!haveFirst_) {
    haveFirst_ = true;
    firstSample_ = t.sampleIndex;
    sensing_ = hasSensing(t);
    if (QString error; !writer_.writeHeader(telemetryColumns(sensing_), ts_, header_, error)) {
      finish(RunOutcome::Status::kFailed, error);
      return;
    }
  }
  // The device is at or past this sample, so its buffer has room up to here + its size.
  if (!setpoints_.empty()) sendSetpoints(t.sampleIndex - firstSample_ + setpointBuffer_);
  QString error;
  if (!writer_.append(telemetryRow(t, firstSample_, ts_, sensing_), error)) {
    finish(RunOutcome::Status::kFailed, error);
    return;
  }
  samples_.push_back(t);
  emit sampleRecorded(t);
  if (plannedSamples_ > 0) emit progress(std::min(1.0, static_cast<double>(samples_.size()) / plannedSamples_));
  if (runMode_ == protocol::Mode::kClosedLoop && samples_.size() >= plannedSamples_) {
    if (link_ != nullptr) link_->send(protocol::SetMode{});  // back to idle: u = 0
    finish(RunOutcome::Status::kCompleted, QString());
  }
}

void RunRecorder::finish(RunOutcome::Status status, const QString& message) {
  if (!running_) return;
  running_ = false;
  restTimeout_.stop();
  if (sequence_ != nullptr) sequence_->cancel();
  for (const auto& c : connections_) disconnect(c);
  connections_.clear();
  chunkStarts_.clear();
  RunOutcome outcome;
  outcome.status = status;
  outcome.message = message;
  outcome.path = writer_.path();
  outcome.rows = writer_.rows();
  // A run that ended before its first sample still leaves a recording with its header.
  if (QString ignored; writer_.isOpen() && !writer_.hasHeader())
    writer_.writeHeader(telemetryColumns(false), ts_, header_, ignored);
  writer_.close();
  emit finished(outcome);
}

}  // namespace motorlab::app
