// DeviceLink: the host's end of the wire protocol, over any byte transport. Subclasses move
// bytes (SerialLink: a serial port; SimLink: the simulated device in-process); this class
// frames, decodes, keeps the link alive and counts.
//
// Liveness (DESIGN.md): a HEARTBEAT every 100 ms; the link is declared lost when no valid frame
// arrived for 1 s, even if the port stays open, and recovers by itself when frames return.
// The round-trip time is measured on the heartbeats' ACKs. HELLO is repeated every second until
// the device answers it.
//
// Safety: sending STOP first emits stopRequested(), synchronously, so every CommandSequence on
// the link cancels what it had queued before the STOP leaves (a queued start never overrides a
// stop). A configuration message is checked against the limits the device reported in
// HELLO_ACK before it is sent (protocol::check), and refused with the field and its range. The
// device's latch (TELEMETRY, HELLO_ACK) and its own link counters (LINK_COUNTERS) are kept.
//
// Threading: a DeviceLink lives in one thread (the GUI's, usually); all signals are emitted
// from it. Nothing here blocks.
#pragma once

#include <QElapsedTimer>
#include <QHash>
#include <QObject>
#include <QString>
#include <QTimer>
#include <array>
#include <type_traits>

#include "core/protocol/messages.hpp"
#include "core/protocol/stream_decoder.hpp"

namespace motorlab::app {

struct LinkStatistics {
  quint64 bytesIn = 0;
  quint64 bytesOut = 0;
  quint64 framesIn = 0;
  quint64 framesOut = 0;
  quint32 crcErrors = 0;
  quint32 framingErrors = 0;  // framing + oversize
  quint32 sequenceErrors = 0;
  quint32 lostFrames = 0;
  quint32 decodeErrors = 0;    // good frames whose payload did not decode
  quint32 nacks = 0;
  double framesPerSecond = 0;  // over the last second
  double rttMs = -1;           // last heartbeat round trip, -1 before the first
  double rttMeanMs = -1;
};

// "Nc = 8: 1 <= Nc <= min(Np, maxNc), here 1 .. 6": a refused field in words.
QString fieldErrorText(const protocol::FieldError& e);
// A NACK's reason as operators read it: the code, and its detail (the field, the device's
// ErrorCode, or the cause of a latch).
QString nackReason(const protocol::Nack& n);

class DeviceLink : public QObject {
  Q_OBJECT

 public:
  enum class State { Disconnected, Connected, Lost };
  Q_ENUM(State)

  explicit DeviceLink(QObject* parent = nullptr);
  ~DeviceLink() override;

  // Opens the transport, sends HELLO and starts the heartbeat. False with errorString() set
  // when the transport cannot open.
  bool open();
  void close();

  // Encodes and sends a message; returns its sequence number, or -1 if the link is closed or
  // the message is invalid (errorString() says which field).
  template <typename M>
  int send(const M& message) {
    std::array<std::uint8_t, protocol::kMaxEncodedFrameSize> frame{};
    std::size_t size = 0;
    const QString name =
        QString::fromLatin1(protocol::messageTypeName(static_cast<std::uint8_t>(M::kType)));
    if (state_ == State::Disconnected) {
      setError(QStringLiteral("cannot send %1: not connected").arg(name));
      return -1;
    }
    if constexpr (requires { protocol::check(message, protocol::kWireLimits); }) {
      // What this device takes, not only what the wire carries.
      const protocol::FieldError fe =
          protocol::check(message, haveInfo_ ? protocol::limitsOf(info_) : protocol::kWireLimits);
      if (!fe.ok()) {
        setError(QStringLiteral("cannot send %1: %2").arg(name, fieldErrorText(fe)));
        return -1;
      }
    }
    if constexpr (std::is_same_v<M, protocol::Stop>) emit stopRequested();
    const protocol::Error e = protocol::encodeMessage(message, txSeq_, frame.data(), frame.size(), size);
    if (e != protocol::Error::kOk) {
      setError(QStringLiteral("cannot send %1: %2")
                   .arg(name, QString::fromLatin1(protocol::errorName(e))));
      return -1;
    }
    return writeFrame(frame.data(), size, static_cast<std::uint8_t>(M::kType));
  }

  State state() const { return state_; }
  const LinkStatistics& statistics() const { return stats_; }
  QString errorString() const { return error_; }
  // The device's answer to the last HELLO (valid once helloReceived fired).
  const protocol::HelloAck& deviceInfo() const { return info_; }
  bool hasDeviceInfo() const { return haveInfo_; }
  // Why the device is latched, from its last TELEMETRY or HELLO_ACK; kNone while armed.
  protocol::FaultCode deviceLatch() const { return latch_; }
  // The device's own link counters, once a second (valid once deviceCountersReceived fired).
  const protocol::LinkCountersReport& deviceCounters() const { return deviceCounters_; }
  bool hasDeviceCounters() const { return haveDeviceCounters_; }

  // Heartbeat period and loss timeout [ms]; defaults 100 and 1000. SimLink shortens them when
  // the simulated device runs faster than real time.
  void setTiming(int heartbeatMs, int timeoutMs);
  int heartbeatMs() const { return heartbeatMs_; }
  int timeoutMs() const { return timeoutMs_; }

  virtual QString description() const = 0;

 signals:
  void stateChanged(motorlab::app::DeviceLink::State state);
  void errorOccurred(const QString& message);
  void helloReceived(const motorlab::protocol::HelloAck& info);
  void telemetryReceived(const motorlab::protocol::Telemetry& sample);
  void ackReceived(quint8 seq, quint8 type);
  void nackReceived(const motorlab::protocol::Nack& nack);
  void faultReceived(const motorlab::protocol::Fault& fault);
  void logReceived(int level, const QString& text);
  // The gains the device built after an accepted SET_MPC (or SET_MODEL with an MPC loaded).
  void controllerInfoReceived(const motorlab::protocol::ControllerInfo& info);
  void deviceCountersReceived(const motorlab::protocol::LinkCountersReport& counters);
  // The device latched (cause != kNone) or was re-armed (kNone).
  void latchChanged(motorlab::protocol::FaultCode cause);
  // A STOP is about to be sent: cancel whatever was queued (emitted synchronously).
  void stopRequested();
  void statisticsChanged();

 protected:
  // Transport: open/close the byte channel, write bytes (false on a write error).
  virtual bool openTransport(QString& error) = 0;
  virtual void closeTransport() = 0;
  virtual bool writeTransport(const QByteArray& bytes) = 0;
  // How long the link has been silent, against the loss timeout: wall time since the last
  // valid frame. A link to a device that runs on another clock can count that clock instead.
  virtual qint64 silenceMs() const { return sinceValidFrame_.elapsed(); }
  // Called for every frame that passed the CRC, before it is handled.
  virtual void validFrameArrived() {}
  // Subclasses call this with every chunk of bytes from the device.
  void bytesArrived(const QByteArray& bytes);
  // Subclasses call this when the transport itself failed (port unplugged).
  void transportFailed(const QString& message);
  void setError(const QString& message);

 private:
  int writeFrame(const std::uint8_t* frame, std::size_t size, std::uint8_t type);
  void onFrame(const protocol::Frame& frame);
  void setLatch(protocol::FaultCode cause);
  void tick();
  void setState(State s);

  State state_ = State::Disconnected;
  QString error_;
  protocol::StreamDecoder decoder_;
  std::uint8_t txSeq_ = 0;
  LinkStatistics stats_;
  protocol::HelloAck info_{};
  bool haveInfo_ = false;
  protocol::FaultCode latch_ = protocol::FaultCode::kNone;
  protocol::LinkCountersReport deviceCounters_{};
  bool haveDeviceCounters_ = false;
  QTimer heartbeat_;
  QElapsedTimer sinceValidFrame_;
  QElapsedTimer clock_;
  QHash<quint8, qint64> heartbeatSentAt_;  // seq -> clock_ ms
  double rttSum_ = 0;
  quint64 rttCount_ = 0;
  quint64 framesAtLastSecond_ = 0;
  qint64 lastSecondMark_ = 0;
  qint64 lastHelloMs_ = 0;
  int heartbeatMs_ = 100;
  int timeoutMs_ = 1000;
};

}  // namespace motorlab::app

Q_DECLARE_METATYPE(motorlab::protocol::HelloAck)
Q_DECLARE_METATYPE(motorlab::protocol::Telemetry)
Q_DECLARE_METATYPE(motorlab::protocol::Nack)
Q_DECLARE_METATYPE(motorlab::protocol::Fault)
Q_DECLARE_METATYPE(motorlab::protocol::ControllerInfo)
Q_DECLARE_METATYPE(motorlab::protocol::LinkCountersReport)
Q_DECLARE_METATYPE(motorlab::protocol::FaultCode)
