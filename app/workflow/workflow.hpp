// The operator workflow as blocking steps over app/ and core/, shared by motorlab-cli and the
// GUI: connect, experiment, identify, validate, design, track, and the paper replication.
// Every step returns a Step: ok, or the exit category and a message that names the problem.
#pragma once

#include <QJsonObject>
#include <QString>
#include <QStringList>
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "app/files/controller_file.hpp"
#include "app/link/device_link.hpp"
#include "app/runner/run_recorder.hpp"
#include "core/ident/friction.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/model_file.hpp"
#include "core/ident/motor.hpp"
#include "core/ident/validate.hpp"
#include "core/plant/plant.hpp"
#include "core/signal/excitation.hpp"

namespace motorlab::sim {
struct Recording;
}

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
// `rig`: the simulated device's plant (the defaults when null); any other device has its own
// motor, so a rig given for one is a usage error. `told`: the wheel, encoder and sensor
// constants the device is told (SET_RIG, app/link/rig_sync), waited for; when null, the
// simulated device's are its plant's and any other device keeps its own.
Step connectDevice(const QString& spec, std::unique_ptr<DeviceLink>& link, int timeoutMs = 3000,
                   const plant::PlantParams<double>* rig = nullptr,
                   const protocol::SetRig* told = nullptr);
// A plant preset (resources/plants/*.json) for the simulated device; its errors name the file
// and the key.
Step loadRig(const QString& presetPath, plant::PlantParams<double>& rig);

// A device latched by an earlier STOP or fault refuses to move until CLEAR_FAULT. Ok when it is
// armed. Latched: with clearFault, sends CLEAR_FAULT (again while the wheel still turns, for a
// few seconds) and is ok once the device has re-armed; without, fails with kDeviceError saying
// why it is latched and that --clear-fault clears it. Nothing is ever cleared unasked.
Step armDevice(DeviceLink& link, bool clearFault, const Progress& progress);

// Runs an excitation and records it; blocks in a local event loop.
Step runExperiment(DeviceLink& link, const protocol::StartExcitation& ex, const QString& path,
                   const Progress& progress);

// Identification settings, one set for the CLI and the GUI (the Identify page is a view of
// these). The defaults are what `motorlab-cli identify` does with no options.
struct IdentifySettings {
  // The paper's; 0: selected (an extra state must raise a fit by more than half a point on
  // the subspace models; the chosen order is refined: ident::IdentifyOptions::parsimony).
  int order = 4;
  // Zero-phase 2nd-order Butterworth low-pass [Hz] on the inputs and outputs alike before the
  // fit; 0 = off. It must lie below the data's Nyquist frequency.
  double smoothHz = 0.0;
  // The model has no other constant term. kEstimated (default): a constant input offset u0 (the
  // model acts on u - u0: a friction or gravity force) is estimated with the dynamics when the
  // data show one (it must raise the start's fit by 5 points) and kept in the model
  // (ModelFile::input_offset), which every use of the model subtracts; kInitialOutputs: each
  // run's outputs start at 0; kNone: the data as recorded, no offset term.
  enum class Offsets { kNone, kEstimated, kInitialOutputs } offsets = Offsets::kEstimated;
  // Anti-alias decimation of the subspace start: 0 = chosen from a first fit, 1 = none, q >= 2.
  // The refinement always runs at the recorded rate.
  int decimation = 0;
  int horizon = 0;     // subspace block rows; 0 = try 10, 20, 40 and keep the best
  int weighting = -1;  // an ident::Weighting; -1 = try MOESP and CVA and keep the best
  bool refine = true;  // prediction-error refinement after the subspace start
  bool pinIntegrator = false;  // keep the pole nearest s = 0 an exact integrator
  // Pin an integrator when the subspace start shows one (ident::IdentifyOptions).
  bool autoIntegrator = true;
  int maxIterations = 40;
};

// One identification: the model and everything that was decided on the way. The fits are
// computed on the unfiltered data at the recorded rate (outputs started at 0 with
// kInitialOutputs), through the model's input offset, and the model is continuous with the
// recorded Ts: it runs at any control period (ModelFile::discrete, or c2d at the device's Ts).
struct IdentifyOutcome {
  ident::ModelFile model;       // fits filled in
  ident::IdentifyResult fit;    // candidates, orders, decimation, notes
  ident::Dataset estimationData;  // as fitted (outputs started at 0 with kInitialOutputs)
  ident::Comparison estimation;
  ident::Dataset validationData;  // size() == 0: none
  ident::Comparison validation;
  double seconds = 0;  // wall time of the fit
};

// (fraction 0..1, what is being done); called from the fitting thread.
using FitProgress = std::function<void(double, const QString&)>;

// Starts each run's outputs at 0 for IdentifySettings::Offsets::kInitialOutputs (either may be
// null); the other settings leave the data as recorded.
void removeOffsets(IdentifySettings::Offsets offsets, ident::Dataset* estimation,
                   ident::Dataset* validation);
// Simulation of a model on data from its best initial state, through its input offset: the
// comparison, or the reason.
ident::Expected<ident::Comparison> compareModel(const ident::ModelFile& model,
                                                const ident::Dataset& data);

// The identification on data in memory (validation.size() == 0: none). cancel may be null;
// a cancel returns kInternal with the message "cancelled".
Step identify(const ident::Dataset& estimation, const ident::Dataset& validation,
              const IdentifySettings& s, IdentifyOutcome& out, const FitProgress& progress,
              const std::atomic<bool>* cancel = nullptr);
// Estimation data file -> model (fits on the estimation data; validation filled by validate).
// columns: the operator's choice of time, input and output columns; empty: the file's own
// (app/workflow/csv_columns.hpp). The columns read are one progress line.
Step identifyModel(const QString& csv, const IdentifySettings& s, ident::ModelFile& out,
                   const Progress& progress, IdentifyOutcome* outcome = nullptr,
                   const ident::CsvOptions& columns = {});
// What was decided, one line each: the order and its criterion with the neighbouring orders,
// the decimation, every candidate and what became of it, the notes (motorlab-cli --verbose).
QStringList describeIdentification(const IdentifyOutcome& o);

// Simulation fit [%] per output on a data set from an estimated initial state. warnings: why
// these data cannot judge the model (too short, a constant input, no excitation in its band;
// ident::validationDataProblems); the fit is still computed. columns as identifyModel's; when
// empty, the model's own channel names where the file has them all. The columns read are one
// progress line.
Step validateModel(const ident::ModelFile& m, const QString& csv, Eigen::VectorXd& fit,
                   bool& diverged, QStringList* warnings = nullptr,
                   const ident::CsvOptions& columns = {}, const Progress& progress = {});

// The MPC of the given settings on a discrete model: the gains and the constraint count (the
// controller file's content; estimator and model are the caller's), or the controller's own
// error naming the parameter. A model's input offset does not enter the design: the MPC works
// on Delta u and [Delta x; y], from which a constant offset cancels; it enters the estimator
// (simulateOnModel, and the device: deviceModelLimits).
Step designController(const model::StateSpaceXd& discrete, const protocol::SetMpc& settings,
                      ControllerFile& out);
// Whether that MPC holds its own model while no constraint binds (mpc::unconstrainedLoopPoles):
// the largest |z| of the loop's poles, and when it is 1 or more, what would hold it with the
// other settings kept: the shortest Np the device takes, or else the largest R of R·10^(-k/2),
// k = 1..8 (a finite horizon with no terminal cost is not stable by construction; a longer one
// or a cheaper move restores it). Table 1's Np 30 spans 0.6 s; on a rig whose mechanical time
// constant is longer than that it can be unstable before friction or an estimate enter.
struct LoopVerdict {
  double radius = 0;
  double ts = 0;
  int np = 0;
  int stableFromNp = 0;           // radius >= 1 only: the shortest stable Np, 0 = none
  double stableFromNpRadius = 0;  // that Np's radius
  double stableR = 0;             // no Np did: the largest stable R at this Np, 0 = none
  double stableRRadius = 0;
  bool stable() const { return radius < 1.0; }
  // "stable on the model (largest pole |z| 0.9892, slowest mode 1.83 s)", or what is unstable
  // and which Np would hold it.
  QString text() const;
  // Numbers only (metrics.json's model_only holds nothing else): largest_pole_modulus, and
  // slowest_mode_s or growth_s, stable_from_Np and stable_R when unstable.
  QJsonObject toJson() const;
  static LoopVerdict fromJson(const QJsonObject& o, double ts, int np);
};
Step loopVerdict(const model::StateSpaceXd& discrete, const protocol::SetMpc& settings,
                 LoopVerdict& out);
// Closed loop of that MPC on the linear model itself (a design preview), with its metrics: the
// model and its sensorless estimate act on u - inputOffset (ModelFile::input_offset; empty =
// none), so peak_duty_percent includes the duty that holds the offset.
Step simulateOnModel(const model::StateSpaceXd& discrete, const protocol::SetMpc& settings,
                     const protocol::SetReference& reference, double duration, QJsonObject& metrics,
                     const Eigen::VectorXd& inputOffset = {});
// What a device cannot apply of a model yet, one sentence each (empty: all of it). Today the
// input offset: SET_MODEL (protocol v1) carries A, B, C and Ts only, so the device's estimators
// run the model on the raw duty and a sensorless estimate drifts by the offset's response.
// Every upload (Control page, track, replicate) and the rig preview report these.
QStringList deviceModelLimits(const ident::ModelFile& model);

// Closed loop on the device; the recording and its samples.
Step runTracking(DeviceLink& link, const TrackPlan& plan, const QString& path,
                 const Progress& progress, std::vector<protocol::Telemetry>& samples);

// ---- Estimators by name (core/protocol/estimator_names.hpp, the one table) ----
// The table's words, in its order: the CLI's choices, the Track page's list.
QStringList estimatorNames();
// A comma list of them ("all": every one) into kinds, in the list's order, each once; an
// unknown word fails with kUsage naming it and the known ones.
Step parseEstimatorList(const QString& list, std::vector<protocol::EstimatorKind>& out);

// What the estimators run on, from one identification: the paper's linear model, and the
// friction-aware fit (its linear part and friction) when there is one.
struct EstimatorModels {
  model::StateSpaceXd linear;  // discrete, at the device's Ts
  std::optional<ident::FrictionFit> friction;
  std::optional<ident::MotorFit> motor;  // R, L, Ke and the dead band (the current estimator's)
};
// Fills plan.model (what SET_MODEL carries) and plan.estimator (SET_ESTIMATOR: the device's
// defaults with the constants the kind needs) for a kind, as the harness does (sim::modelFor,
// sim::estimatorMessage): `friction` runs on the friction-aware fit's linear part with its
// levels and dead band; `current` on the linear model with R, L, Ke and the levels as its hold
// band; with frictionFeedForward (friction and current only; kUsage otherwise) the applied duty
// adds the Coulomb level in the direction of motion and the MPC plans on the friction-free part.
// Fails with kDataError when the models lack what the kind needs.
Step configureEstimator(protocol::EstimatorKind kind, const EstimatorModels& models,
                        TrackPlan& plan, bool frictionFeedForward = false);

// An excitation of core/sim (signal::ExcitationSpec) as the device's START_EXCITATION.
protocol::StartExcitation startExcitationOf(const signal::ExcitationSpec<float>& s);
// Experiments recorded one after another (run CSVs), as one core/sim Recording: positions
// continued across the rests between them, the current less the sensor's offset (the mean of
// every run's periods at rest before its first drive), each one a run of its own; current and
// supply NaN where the recordings have no such columns. `rig`: the sensors the device read them
// with (where its current sensor clips, which the armature fit leaves out).
Step rigRecording(const QStringList& paths, const protocol::SetRig& rig, sim::Recording& out);

// Tracking metrics of a run against the encoder (the truth), sampled every ts seconds; with the
// periods TELEMETRY flagged duty-limited and current-clipped.
QJsonObject trackingMetrics(const std::vector<protocol::Telemetry>& samples,
                            const protocol::SetReference& reference, double ts);
// What an operator should know of a run from its metrics' flagged periods: the duty limited,
// the current sensor clipped; empty when neither happened.
QStringList runWarnings(const QJsonObject& metrics);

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
  // The simulated device's rig (a plant preset); none: the defaults.
  std::optional<plant::PlantParams<double>> rig;
  // The estimator of the paper's runs (Figs. 6-8: "step_NAME", "sine_NAME",
  // "sine_NAME_preview"); the paper's is sensorless.
  protocol::EstimatorKind paperEstimator = protocol::EstimatorKind::kSensorless;
  // The estimator comparison (metrics.json "estimators", report.md's table and a figure each):
  // every kind listed, judged by the encoder on steps of 0.2, 0.5, 1, 2 and 5 m and one 2 m,
  // 10 s sine with preview: its first 30 s score the tracking and the estimate, all of it the
  // drift; empty: none. Paper schedule: 15 s steps, a 10 min sine (11 min 15 s of device time per
  // estimator); short: 10 s steps, a 1 min sine scored on its first 20 s (1 min 50 s); with any
  // of them, the estimation experiment is the paper's 60 s on
  // either schedule (the friction-aware fit needs it), and two staircases (59.2 s) follow the
  // validation experiment. The estimator named "current", when the table has it, also runs under
  // the mismatch (the rig's R 20 % above the identified value, a 50 mA current-sensor offset)
  // on the simulated device.
  std::vector<protocol::EstimatorKind> estimators;
  // The comparison's friction and current runs with friction feed-forward (SET_ESTIMATOR's flag;
  // the paper's runs never use it).
  bool frictionFeedForward = false;
  // A listed estimator the device refuses (firmware that does not know the kind): skipped with a
  // note in metrics.json and report.md; false: the replication fails naming it.
  bool skipRefusedEstimators = false;
};

// The whole paper replication into dir (experiments, model, runs, figures, metrics.json,
// report.md).
Step replicate(const QString& deviceSpec, const QString& dir, const ReplicateOptions& options,
               const Progress& progress, QJsonObject& metrics);

}  // namespace motorlab::app::workflow
