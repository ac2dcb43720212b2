#include "app/link/device_link.hpp"

#include "core/common/status.hpp"

namespace motorlab::app {

QString fieldErrorText(const protocol::FieldError& e) {
  const auto number = [](float v) { return QString::number(static_cast<double>(v), 'g', 6); };
  QString text = QStringLiteral("%1 = %2: %3")
                     .arg(QString::fromLatin1(protocol::fieldName(e.field)), number(e.value),
                          QString::fromLatin1(e.rule));
  if (e.min != 0.0f || e.max != 0.0f) {
    text += e.min == e.max ? QStringLiteral(", here %1").arg(number(e.min))
                           : QStringLiteral(", here %1 .. %2").arg(number(e.min), number(e.max));
  }
  return text;
}

QString nackReason(const protocol::Nack& n) {
  QString why = QString::fromLatin1(protocol::errorName(n.code));
  if (n.detail == 0) return why;
  switch (n.code) {
    case protocol::Error::kRejected:
      return why + QStringLiteral(" (%1)").arg(
                       QString::fromLatin1(errorCodeName(static_cast<ErrorCode>(n.detail))));
    case protocol::Error::kOutOfRange:
    case protocol::Error::kNotFinite:
    case protocol::Error::kExceedsCapacity:
      return why + QStringLiteral(" (field %1)")
                       .arg(QString::fromLatin1(
                           protocol::fieldName(static_cast<protocol::Field>(n.detail))));
    case protocol::Error::kLatched:
      return QStringLiteral("the device is latched after %1: clear it first (CLEAR_FAULT)")
          .arg(
              QString::fromLatin1(protocol::faultName(static_cast<protocol::FaultCode>(n.detail))));
    case protocol::Error::kFaultActive:
      return QStringLiteral("the cause of the latch (%1) has not gone: the wheel still turns")
          .arg(
              QString::fromLatin1(protocol::faultName(static_cast<protocol::FaultCode>(n.detail))));
    default:
      return why;
  }
}

DeviceLink::DeviceLink(QObject* parent) : QObject(parent) {
  qRegisterMetaType<motorlab::protocol::HelloAck>();
  qRegisterMetaType<motorlab::protocol::Telemetry>();
  qRegisterMetaType<motorlab::protocol::Nack>();
  qRegisterMetaType<motorlab::protocol::Fault>();
  qRegisterMetaType<motorlab::protocol::ControllerInfo>();
  qRegisterMetaType<motorlab::protocol::LinkCountersReport>();
  qRegisterMetaType<motorlab::protocol::FaultCode>();
  heartbeat_.setTimerType(Qt::PreciseTimer);
  connect(&heartbeat_, &QTimer::timeout, this, &DeviceLink::tick);
  clock_.start();
}

DeviceLink::~DeviceLink() = default;

void DeviceLink::setTiming(int heartbeatMs, int timeoutMs) {
  heartbeatMs_ = std::max(1, heartbeatMs);
  timeoutMs_ = std::max(heartbeatMs_ * 2, timeoutMs);
  if (heartbeat_.isActive()) heartbeat_.start(heartbeatMs_);
}

bool DeviceLink::open() {
  if (state_ != State::Disconnected) return true;
  QString error;
  if (!openTransport(error)) {
    setError(error);
    return false;
  }
  decoder_.reset();
  decoder_.resetSequence();
  haveInfo_ = false;
  haveDeviceCounters_ = false;
  latch_ = protocol::FaultCode::kNone;
  heartbeatSentAt_.clear();
  sinceValidFrame_.start();
  setState(State::Connected);
  heartbeat_.start(heartbeatMs_);
  // A lone delimiter first: whatever junk the device's decoder holds ends as one bad frame
  // instead of spoiling the HELLO.
  writeTransport(QByteArray(1, '\0'));
  lastHelloMs_ = clock_.elapsed();
  send(protocol::Hello{});
  return true;
}

void DeviceLink::close() {
  if (state_ == State::Disconnected) return;
  heartbeat_.stop();
  closeTransport();
  setState(State::Disconnected);
}

void DeviceLink::setError(const QString& message) {
  error_ = message;
  emit errorOccurred(message);
}

void DeviceLink::transportFailed(const QString& message) {
  setError(message);
  if (state_ == State::Connected) setState(State::Lost);
}

void DeviceLink::setState(State s) {
  if (s == state_) return;
  state_ = s;
  emit stateChanged(s);
}

int DeviceLink::writeFrame(const std::uint8_t* frame, std::size_t size, std::uint8_t type) {
  const std::uint8_t seq = txSeq_++;
  if (!writeTransport(QByteArray(reinterpret_cast<const char*>(frame), static_cast<qsizetype>(size)))) {
    setError(QStringLiteral("write failed: %1").arg(description()));
    return -1;
  }
  stats_.bytesOut += size;
  ++stats_.framesOut;
  if (type == static_cast<std::uint8_t>(protocol::MessageType::kHeartbeat)) {
    heartbeatSentAt_.insert(seq, clock_.elapsed());
    if (heartbeatSentAt_.size() > 64) heartbeatSentAt_.clear();  // unanswered ones age out
  }
  return seq;
}

void DeviceLink::bytesArrived(const QByteArray& bytes) {
  stats_.bytesIn += static_cast<quint64>(bytes.size());
  decoder_.feedAll(reinterpret_cast<const std::uint8_t*>(bytes.constData()),
                   static_cast<std::size_t>(bytes.size()),
                   [this](const protocol::Frame& f) { onFrame(f); });
  const protocol::LinkCounters& c = decoder_.counters();
  stats_.crcErrors = c.crcErrors;
  stats_.framingErrors = c.framingErrors + c.oversizeErrors;
  stats_.sequenceErrors = c.sequenceErrors;
  stats_.lostFrames = c.lostFrames;
}

void DeviceLink::setLatch(protocol::FaultCode cause) {
  if (cause == latch_) return;
  latch_ = cause;
  emit latchChanged(cause);
}

void DeviceLink::onFrame(const protocol::Frame& f) {
  ++stats_.framesIn;
  sinceValidFrame_.restart();
  validFrameArrived();
  if (state_ == State::Lost) setState(State::Connected);
  struct Handler {
    DeviceLink& link;
    void operator()(const protocol::HelloAck& m) {
      if (m.protocolVersion != protocol::kProtocolVersion) {
        link.setError(QStringLiteral("the device speaks protocol version %1, this host %2")
                          .arg(m.protocolVersion)
                          .arg(protocol::kProtocolVersion));
      }
      link.info_ = m;
      link.haveInfo_ = true;
      link.setLatch(m.latch);
      emit link.helloReceived(m);
    }
    void operator()(const protocol::Telemetry& m) {
      link.setLatch(m.latch);
      emit link.telemetryReceived(m);
    }
    void operator()(const protocol::LinkCountersReport& m) {
      link.deviceCounters_ = m;
      link.haveDeviceCounters_ = true;
      emit link.deviceCountersReceived(m);
    }
    void operator()(const protocol::Ack& m) {
      const auto it = link.heartbeatSentAt_.find(m.seq);
      if (it != link.heartbeatSentAt_.end() &&
          m.type == static_cast<std::uint8_t>(protocol::MessageType::kHeartbeat)) {
        link.stats_.rttMs = static_cast<double>(link.clock_.elapsed() - it.value());
        link.rttSum_ += link.stats_.rttMs;
        link.stats_.rttMeanMs = link.rttSum_ / static_cast<double>(++link.rttCount_);
        link.heartbeatSentAt_.erase(it);
      }
      emit link.ackReceived(m.seq, m.type);
    }
    void operator()(const protocol::Nack& m) {
      ++link.stats_.nacks;
      emit link.nackReceived(m);
    }
    void operator()(const protocol::Fault& m) { emit link.faultReceived(m); }
    void operator()(const protocol::ControllerInfo& m) { emit link.controllerInfoReceived(m); }
    void operator()(const protocol::Log& m) {
      emit link.logReceived(static_cast<int>(m.level),
                            QString::fromUtf8(m.text.data(), static_cast<qsizetype>(m.length)));
    }
  };
  Handler handler{*this};
  if (protocol::dispatchReport(f, handler) == protocol::Error::kOk) return;
  ++stats_.decodeErrors;
  // Another protocol version's HELLO_ACK may not decode, but its first field is the version.
  if (f.type == static_cast<std::uint8_t>(protocol::MessageType::kHelloAck) && f.size >= 2) {
    protocol::Reader r(f.payload, f.size);
    const std::uint16_t version = r.u16();
    if (version != protocol::kProtocolVersion) {
      setError(
          QStringLiteral("the device speaks protocol version %1, this host %2: update one of them")
              .arg(version)
              .arg(protocol::kProtocolVersion));
    }
  }
}

void DeviceLink::tick() {
  if (state_ == State::Disconnected) return;
  send(protocol::Heartbeat{});
  // Some ports drop what is written before the far end has noticed the connection (QEMU's pty
  // polls for a client about once a second): ask again until the device has answered.
  if (!haveInfo_ && clock_.elapsed() - lastHelloMs_ >= 1000) {
    lastHelloMs_ = clock_.elapsed();
    send(protocol::Hello{});
  }
  if (const qint64 silence = silenceMs(); state_ == State::Connected && silence > timeoutMs_) {
    setError(QStringLiteral("link lost: no valid frame for %1 ms").arg(silence));
    setState(State::Lost);
  }
  const qint64 now = clock_.elapsed();
  if (now - lastSecondMark_ >= 1000) {
    stats_.framesPerSecond = static_cast<double>(stats_.framesIn - framesAtLastSecond_) * 1000.0 /
                             static_cast<double>(now - lastSecondMark_);
    framesAtLastSecond_ = stats_.framesIn;
    lastSecondMark_ = now;
  }
  emit statisticsChanged();
}

}  // namespace motorlab::app
