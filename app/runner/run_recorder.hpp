// Runs on a device: an excitation experiment or a closed-loop tracking run, recorded to a CSV
// as telemetry arrives. Shared by the GUI pages and motorlab-cli.
//
// A run sends its configuration, watches the ACKs (a NACK fails the run with the device's
// reason), records every telemetry sample of the run's mode, and ends when the device reports
// the excitation done, when the requested duration has been recorded, on abort (the motor is
// stopped), or on link loss / a device FAULT (the rows received so far stay on disk).
#pragma once

#include <functional>
#include <QObject>
#include <QPointer>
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
  protocol::SetReference reference;
  double duration = 10.0;  // [s] of closed loop to record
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
  // Configuration goes one command at a time: the next only after the device ACKed the last,
  // so a refused command stops the sequence before the motor is started on an old setup.
  template <typename M>
  void enqueue(const M& m);
  bool sendNext(QString& error);
  void onTelemetry(const protocol::Telemetry& t);
  void finish(RunOutcome::Status status, const QString& message);

  QPointer<DeviceLink> link_;
  RecordingWriter writer_;
  bool running_ = false;
  protocol::Mode runMode_ = protocol::Mode::kIdle;
  std::uint32_t plannedSamples_ = 0;
  bool haveFirst_ = false;
  std::uint32_t firstSample_ = 0;
  std::vector<protocol::Telemetry> samples_;
  std::vector<std::function<int()>> queue_;  // commands not sent yet; each returns its seq
  std::vector<QString> queueNames_;
  int pendingSeq_ = -1;  // the command waiting for its ACK
  QString pendingName_;
  QList<QMetaObject::Connection> connections_;
};

}  // namespace motorlab::app

Q_DECLARE_METATYPE(motorlab::app::RunOutcome)
