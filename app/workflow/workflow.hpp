// The operator workflow as blocking steps over app/ and core/, shared by motorlab-cli and the
// GUI: connect, experiment, identify, validate, design, track, and the paper replication.
// Every step returns a Step: ok, or the exit category and a message that names the problem.
#pragma once

#include <QJsonObject>
#include <QString>
#include <functional>
#include <memory>
#include <vector>

#include "app/link/device_link.hpp"
#include "app/runner/run_recorder.hpp"
#include "core/ident/model_file.hpp"

namespace motorlab::app::workflow {

// Exit codes (sysexits.h where one fits).
enum Exit : int {
  kOk = 0,
  kCheckFailed = 1,  // the command ran but a requested check did not pass
  kUsage = 64,       // bad command line
  kDataError = 65,   // a file that is missing, malformed or unusable
  kDeviceError = 69, // no device, no answer, a refusal or a lost link
  kInternal = 70,
};

struct Step {
  Exit exit = kOk;
  QString message;
  bool ok() const { return exit == kOk; }
  static Step fail(Exit e, const QString& m) { return {e, m}; }
};

// Progress lines for long steps go to stderr through this (never to stdout).
using Progress = std::function<void(const QString&)>;

// "sim", "sim:SCALE" (time scale, default 50), "qemu" (the firmware image in QEMU, real time;
// the image as QemuLink finds it), "qemu:IMAGE", or a serial port path. Waits for HELLO_ACK.
Step connectDevice(const QString& spec, std::unique_ptr<DeviceLink>& link, int timeoutMs = 3000);

// A device latched by an earlier STOP or fault refuses to move until CLEAR_FAULT. Ok when it is
// armed. Latched: with clearFault, sends CLEAR_FAULT (again while the wheel still turns, for a
// few seconds) and is ok once the device has re-armed; without, fails with kDeviceError saying
// why it is latched and that --clear-fault clears it. Nothing is ever cleared unasked.
Step armDevice(DeviceLink& link, bool clearFault, const Progress& progress);

// Runs an excitation and records it; blocks in a local event loop.
Step runExperiment(DeviceLink& link, const protocol::StartExcitation& ex, const QString& path,
                   const Progress& progress);

struct IdentifySettings {
  int order = 4;
  double smoothHz = 8.0;  // zero-phase low-pass on input and outputs alike; 0 = none
  bool refine = true;
};
// Estimation data -> model file (fits on the estimation data; validation filled by validate).
Step identifyModel(const QString& csv, const IdentifySettings& s, ident::ModelFile& out,
                   const Progress& progress);
// Simulation fit [%] per output on a data set from an estimated initial state.
Step validateModel(const ident::ModelFile& m, const QString& csv, Eigen::VectorXd& fit,
                   bool& diverged);

// The MPC of the given settings on a discrete model: the gains and the design matrices' sizes,
// or the controller's own error naming the parameter.
Step designController(const model::StateSpaceXd& discrete, const protocol::SetMpc& settings,
                      QJsonObject& out);
// Closed loop of that MPC on the linear model itself (a design preview), with its metrics.
Step simulateOnModel(const model::StateSpaceXd& discrete, const protocol::SetMpc& settings,
                     const protocol::SetReference& reference, double duration, QJsonObject& metrics);

// Closed loop on the device; the recording and its samples.
Step runTracking(DeviceLink& link, const TrackPlan& plan, const QString& path,
                 const Progress& progress, std::vector<protocol::Telemetry>& samples);

// Tracking metrics of a run against the encoder (the truth).
QJsonObject trackingMetrics(const std::vector<protocol::Telemetry>& samples,
                            const protocol::SetReference& reference);

// report.md: the settings beside the paper's Table 1, every metric as tables, and the figures
// listed in metrics["figures"] beside them.
Step writeReport(const QString& path, const QJsonObject& metrics);

// One figure's data: a common time axis and panels stacked under it, each with named series.
struct FigureSeries {
  QString name;  // legend entry and CSV column
  std::vector<double> y;
  bool dashed = false;  // references and models; measurements are solid
};
struct FigurePanel {
  QString yLabel;  // with the unit, "position [m]"
  std::vector<FigureSeries> series;
};
struct FigureData {
  QString name;     // file stem, "fig6_step_tracking"
  QString title;    // "Fig. 6 - ..."
  QString caption;  // for report.md: what it shows, against what in the paper
  QString xLabel = QStringLiteral("time [s]");
  std::vector<double> t;
  std::vector<FigurePanel> panels;
};
// NAME.csv: t then one column per series, "panel/series" named; series shorter than t leave
// their cells empty.
Step writeFigureCsv(const FigureData& figure, const QString& path);
// Draws a figure into a PNG. app/ has no widgets: motorlab-cli passes ui/report's renderer.
using FigureRenderer = std::function<Step(const FigureData&, const QString& pngPath)>;

struct ReplicateOptions {
  // Paper: 60 s experiments, 15 s steps, 30 s sines (4 min of device time). Short: 30 s and
  // 20 s experiments, 10 s steps, 20 s sines (2 min 10 s), for real-time devices such as
  // QEMU. Auto: short on QEMU, the paper's elsewhere.
  enum class Schedule { kAuto, kPaper, kShort };
  Schedule schedule = Schedule::kAuto;
  FigureRenderer renderFigure;  // empty: the figures' CSVs only
  // Clear a latched device (armDevice) at each connection and before a run is repeated.
  bool clearFault = false;
};

// The whole paper replication into dir (experiments, model, runs, figures, metrics.json,
// report.md).
Step replicate(const QString& deviceSpec, const QString& dir, const ReplicateOptions& options,
               const Progress& progress, QJsonObject& metrics);

}  // namespace motorlab::app::workflow
