#include "app/runner/run_recorder.hpp"

#include <cmath>

#include "core/protocol/model_frame.hpp"

namespace motorlab::app {

namespace {
constexpr double kTs = 0.02;  // the device's control period [s]

}  // namespace

RunRecorder::RunRecorder(DeviceLink* link, QObject* parent) : QObject(parent), link_(link) {
  qRegisterMetaType<motorlab::app::RunOutcome>();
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
  QList<QPair<QString, QString>> meta = metadata;
  if (link_->hasDeviceInfo()) {
    const auto& info = link_->deviceInfo();
    meta.append({"firmware", QStringLiteral("%1.%2.%3 (%4)").arg(info.fwMajor).arg(info.fwMinor).arg(info.fwPatch)
                                 .arg(QString::fromLatin1(info.gitHash.data(), static_cast<qsizetype>(qstrnlen(info.gitHash.data(), info.gitHash.size()))))});
  }
  meta.append(qMakePair(QStringLiteral("link"), link_->description()));
  if (!writer_.open(path, telemetryColumns(), kTs, meta, error)) return false;
  samples_.clear();
  queue_.clear();
  queueNames_.clear();
  pendingSeq_ = -1;
  haveFirst_ = false;
  running_ = true;
  connections_ << connect(link_, &DeviceLink::telemetryReceived, this, &RunRecorder::onTelemetry);
  connections_ << connect(link_, &DeviceLink::ackReceived, this, [this](quint8 seq, quint8) {
    if (pendingSeq_ != static_cast<int>(seq)) return;
    pendingSeq_ = -1;
    QString sendError;
    if (!sendNext(sendError)) finish(RunOutcome::Status::kFailed, sendError);
  });
  connections_ << connect(link_, &DeviceLink::nackReceived, this, [this](const protocol::Nack& n) {
    if (pendingSeq_ != static_cast<int>(n.seq)) return;
    QString why = QString::fromLatin1(protocol::errorName(n.code));
    if (n.code == protocol::Error::kRejected) why += QStringLiteral(" (%1)").arg(QString::fromLatin1(errorCodeName(static_cast<ErrorCode>(n.detail))));
    link_->send(protocol::SetMode{});  // whatever was already accepted, the motor stays off
    finish(RunOutcome::Status::kFailed, QStringLiteral("the device refused %1: %2").arg(pendingName_, why));
  });
  connections_ << connect(link_, &DeviceLink::stateChanged, this, [this](DeviceLink::State s) {
    if (s != DeviceLink::State::Connected) finish(RunOutcome::Status::kFailed, QStringLiteral("link lost"));
  });
  connections_ << connect(link_, &DeviceLink::faultReceived, this, [this](const protocol::Fault& f) {
    const char* names[] = {"none", "link lost", "e-stop", "position limit", "setpoint underrun", "watchdog", "estimator diverged"};
    const auto i = static_cast<std::size_t>(f.code);
    if (f.code == protocol::FaultCode::kSetpointUnderrun) return;  // reported, not fatal
    finish(RunOutcome::Status::kFailed, QStringLiteral("device fault: %1").arg(QString::fromLatin1(i < std::size(names) ? names[i] : "unknown")));
  });
  return true;
}

template <typename M>
void RunRecorder::enqueue(const M& m) {
  queue_.push_back([this, m] { return link_->send(m); });
  queueNames_.push_back(QString::fromLatin1(protocol::messageTypeName(static_cast<std::uint8_t>(M::kType))));
}

bool RunRecorder::sendNext(QString& error) {
  if (queue_.empty()) return true;
  pendingName_ = queueNames_.front();
  const int seq = queue_.front()();
  queue_.erase(queue_.begin());
  queueNames_.erase(queueNames_.begin());
  if (seq < 0) {
    error = QStringLiteral("cannot send %1: %2").arg(pendingName_, link_->errorString());
    return false;
  }
  pendingSeq_ = seq;
  return true;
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
  plannedSamples_ = static_cast<std::uint32_t>(std::lround(excitation.duration / kTs));
  enqueue(excitation);
  if (sendNext(error)) return true;
  finish(RunOutcome::Status::kFailed, error);
  return false;
}

bool RunRecorder::startTracking(const TrackPlan& plan, const QString& path,
                                const QList<QPair<QString, QString>>& metadata, QString& error) {
  if (plan.model.nx() < 1 || !plan.model.isDiscrete() || std::abs(plan.model.ts - kTs) > 1e-9) {
    error = QStringLiteral("the model must be discrete at Ts = %1 s").arg(kTs);
    return false;
  }
  if (!(plan.duration > 0) || !std::isfinite(plan.duration)) {
    error = QStringLiteral("the duration must be a positive number of seconds");
    return false;
  }
  QList<QPair<QString, QString>> meta = metadata;
  meta.append(qMakePair(QStringLiteral("source"), QStringLiteral("closed loop")));
  if (!begin(path, meta, error)) return false;
  runMode_ = protocol::Mode::kClosedLoop;
  plannedSamples_ = static_cast<std::uint32_t>(std::lround(plan.duration / kTs));
  protocol::SetMode idle;  // a model can only change while not in closed loop
  protocol::SetMode closed;
  closed.mode = protocol::Mode::kClosedLoop;
  enqueue(idle);
  enqueue(protocol::setModelFrom(plan.model));
  enqueue(plan.mpc);
  enqueue(plan.estimator);
  enqueue(plan.reference);
  enqueue(closed);
  if (sendNext(error)) return true;
  finish(RunOutcome::Status::kFailed, error);
  return false;
}

void RunRecorder::abort() {
  if (!running_) return;
  if (link_ != nullptr) link_->send(protocol::SetMode{});
  finish(RunOutcome::Status::kAborted, QStringLiteral("aborted"));
}

void RunRecorder::onTelemetry(const protocol::Telemetry& t) {
  if (!running_) return;
  if (t.mode != runMode_) {
    // The excitation ends with the device back in idle and the done flag set.
    if (haveFirst_ && runMode_ == protocol::Mode::kExcitation && (t.statusFlags & protocol::flags::kExcitationDone) != 0) {
      finish(RunOutcome::Status::kCompleted, QString());
    }
    return;
  }
  if (!haveFirst_) {
    haveFirst_ = true;
    firstSample_ = t.sampleIndex;
  }
  QString error;
  if (!writer_.append(telemetryRow(t, firstSample_, kTs), error)) {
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
  for (const auto& c : connections_) disconnect(c);
  connections_.clear();
  RunOutcome outcome;
  outcome.status = status;
  outcome.message = message;
  outcome.path = writer_.path();
  outcome.rows = writer_.rows();
  writer_.close();
  emit finished(outcome);
}

}  // namespace motorlab::app
