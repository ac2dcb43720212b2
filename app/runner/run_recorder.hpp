// Runs on a device: an excitation experiment or a closed-loop tracking run, recorded to a CSV
// as telemetry arrives. Shared by the GUI pages and motorlab-cli.
//
// A run sends its configuration, watches the ACKs (a NACK fails the run with the device's
// reason), records every telemetry sample of the run's mode, and ends when the device reports
// the excitation done, when the requested duration has been recorded, on abort (the motor is
// stopped), on link loss, or after a device FAULT (an e-stop included) once the wheel is seen at
// rest: the coast-down after a fault is recorded too. The rows received stay on disk.
//
// CommandSequence is the configuration part on its own (the Control page's upload uses it):
// commands go one at a time, each only after the device ACKed the one before. Every sequence on
// a link is cancelled before a STOP leaves on it (DeviceLink::stopRequested).
#pragma once

#include <functional>
#include <QHash>
#include <QObject>
#include <QPointer>
#include <QTimer>
#include <vector>

#include "app/link/device_link.hpp"
#include "app/session/recording.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::app {

struct RunOutcome {
  enum class Status { kCompleted, kAborted, kFailed };
  Status status = Status::kFailed;
  QString message;  // why it failed or was aborted; empty when completed
  QString path;     // the recording
  qint64 rows = 0;
};

// What a tracking run needs on the device.
struct TrackPlan {
  model::StateSpaceXd model;  // discrete, at the device's Ts
  protocol::SetMpc mpc;
  protocol::SetEstimator estimator;
  protocol::SetReference reference;  // ignored when setpoints is not empty
  // A streamed reference [m], one sample per control period: sent in SETPOINT_CHUNKs, the
  // device's buffer filled before closed loop starts and kept ahead of it during the run. The
  // device holds the last sample after the end.
  std::vector<float> setpoints;
  double duration = 10.0;  // [s] of closed loop to record
};

// Sends device commands one at a time: the next only after the device ACKed the last, so a
// refused command stops the sequence before anything after it (a mode change, say) is applied.
// Ends with completed(), or failed() naming the refused command and the device's reason
// ("the device refused SET_MPC: rejected (invalid argument)"), a lost link, or no answer.
class CommandSequence : public QObject {
  Q_OBJECT

 public:
  explicit CommandSequence(DeviceLink* link, QObject* parent = nullptr);

  template <typename M>
  void add(const M& m) {
    queue_.push_back([this, m] { return link_->send(m); });
    names_.push_back(QString::fromLatin1(protocol::messageTypeName(static_cast<std::uint8_t>(M::kType))));
  }
  // A new model, the paper's estimator first: the device checks the estimator in force against
  // a new model, and the one in force may not run on it (the friction estimator on a model with
  // two poles at z = 1: no unique rest state), though the one sent after would. The paper's
  // runs on any model the device takes. The estimator wanted follows SET_MODEL (and SET_MPC).
  void addModel(const model::StateSpaceXd& discrete);
  // Sends the first command. False (nothing pending) if the link is not connected or the first
  // command cannot be sent; an empty sequence completes at once.
  bool start(QString& error);
  // Stops waiting; nothing more is sent and no signal follows.
  void cancel();
  bool isRunning() const { return running_; }

 signals:
  void completed();
  void failed(const QString& message);
  void commandAcked(const QString& name);

 private:
  bool sendNext(QString& error);
  void fail(const QString& message);
  void stopListening();

  QPointer<DeviceLink> link_;
  std::vector<std::function<int()>> queue_;  // commands not sent yet; each returns its seq
  std::vector<QString> names_;
  int pendingSeq_ = -1;  // the command waiting for its ACK
  QString pendingName_;
  bool running_ = false;
  QTimer answerTimeout_;
  QList<QMetaObject::Connection> connections_;
};

class RunRecorder : public QObject {
  Q_OBJECT

 public:
  explicit RunRecorder(DeviceLink* link, QObject* parent = nullptr);

  // Starts an excitation; recording to path (a new file) with the given provenance.
  bool startExperiment(const protocol::StartExcitation& excitation, const QString& path,
                       const QList<QPair<QString, QString>>& metadata, QString& error);
  // Loads model, MPC, estimator and reference, then runs closed loop for plan.duration.
  bool startTracking(const TrackPlan& plan, const QString& path,
                     const QList<QPair<QString, QString>>& metadata, QString& error);
  // Stops the motor and ends the run as aborted.
  void abort();

  bool isRunning() const { return running_; }
  const std::vector<protocol::Telemetry>& samples() const { return samples_; }

 signals:
  void progress(double fraction);  // 0..1 of the planned samples
  void sampleRecorded(const motorlab::protocol::Telemetry& sample);
  void finished(const motorlab::app::RunOutcome& outcome);

 private:
  bool begin(const QString& path, const QList<QPair<QString, QString>>& metadata, QString& error);
  // Configuration goes through a CommandSequence, so a refused command stops it before the
  // motor is started on an old setup.
  bool startSequence(QString& error);
  void onTelemetry(const protocol::Telemetry& t);
  void onFault(const protocol::Fault& f);
  void beginStopping(const QString& message);
  // Streamed reference: chunks up to `until` (exclusive), never past the device's buffer.
  void sendSetpoints(std::uint32_t until);
  void finish(RunOutcome::Status status, const QString& message);

  QPointer<DeviceLink> link_;
  RecordingWriter writer_;
  QList<QPair<QString, QString>> header_;  // the recording's provenance, written with its columns
  bool sensing_ = false;                   // the run's first sample carried current and supply
  bool running_ = false;
  protocol::Mode runMode_ = protocol::Mode::kIdle;
  std::uint32_t plannedSamples_ = 0;
  // After a FAULT: the run fails with this message once the wheel is seen at rest.
  bool stopping_ = false;
  QString faultMessage_;
  bool clippedAtRestNoted_ = false;  // faultMessage_ says the calibration's current clipped
  QTimer restTimeout_;  // ... or when the device never reports rest
  bool haveFirst_ = false;
  std::uint32_t firstSample_ = 0;
  std::vector<protocol::Telemetry> samples_;
  CommandSequence* sequence_ = nullptr;  // the current run's configuration
  std::vector<float> setpoints_;         // streamed reference of the current run
  double ts_ = 0.0;                      // [s] the device's control period (HELLO_ACK)
  std::uint32_t setpointsSent_ = 0;
  std::uint32_t setpointBuffer_ = 0;     // the device's buffer [samples]
  QHash<quint8, std::uint32_t> chunkStarts_;  // seq of a chunk sent during the run -> its start
  QList<QMetaObject::Connection> connections_;
};

}  // namespace motorlab::app

Q_DECLARE_METATYPE(motorlab::app::RunOutcome)
