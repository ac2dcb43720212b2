// motorlab-cli: every step of the workflow as a command, over the same app/ code as the GUI.
// `motorlab-cli --help` lists the commands, `motorlab-cli COMMAND --help` their options with
// units, ranges and defaults; both come from the tables below (README.md has the overview).
//
// It lives in cli/, beside app/ and ui/ rather than in either: it links app/ for the workflow
// and ui/report for the figures (QCustomPlot), which app/ must not include. The renderer
// reaches app/workflow through ReplicateOptions::renderFigure.
//
// Progress goes to stderr; results to stdout (JSON with --json). Exit codes: 0 ok, 1 a check
// failed, 64 usage, 65 bad data or file, 69 device error, 70 internal error.
#include <QCoreApplication>
#include <QDir>
#include <QEventLoop>
#include <QFile>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QStringList>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "app/command_line/command_options.hpp"
#include "app/flash/flasher.hpp"
#include "app/link/control_period.hpp"
#include "app/link/rig_sync.hpp"
#include "app/workflow/estimator_fits.hpp"
#include "app/workflow/tune_to_spec.hpp"
#include "app/workflow/workflow.hpp"
#include "core/protocol/core_config.hpp"
#include "core/protocol/estimator_names.hpp"
#include "ui/report/figures.hpp"

using namespace motorlab::app;
using namespace motorlab::app::workflow;
using motorlab::app::cli::CommandSpec;
using motorlab::app::cli::OptionSpec;
using motorlab::app::cli::ParsedOptions;
using motorlab::app::cli::ParseResult;
namespace proto = motorlab::protocol;

namespace {

constexpr const char* kProgram = "motorlab-cli";

// --- the option tables -------------------------------------------------------------------

const OptionSpec kJson = OptionSpec::flag("json", "print the result as one JSON object on stdout");

OptionSpec deviceOption(const QString& defaultValue = {}) {
  OptionSpec o = OptionSpec::text("device", "DEV",
                                  "sim (the simulated device at 50x real time), sim:SCALE, qemu "
                                  "(the firmware image in QEMU, real time), qemu:IMAGE, or a "
                                  "serial port path");
  o.defaultValue = defaultValue;
  return o;
}

const OptionSpec kPlant = OptionSpec::text(
    "plant", "FILE",
    "the simulated device's rig: a plant preset (resources/plants/*.json); only with --device "
    "sim or sim:SCALE");

// The rig the device measures with (SET_RIG): its geometry and its bridge's sensors. Any of them
// alone takes the others from --plant, or the paper's rig (0.13 m, 2000 counts/rev, 0.045 V/A
// at 1.5 V, 0.1); none: --plant's for the simulated device, and any other device keeps its own
// (info prints it).
const OptionSpec kWheelRadius =
    OptionSpec::number("wheel-radius", "M", "m", "", proto::kMinWheelRadiusM,
                       proto::kMaxWheelRadiusM, "the rig's wheel radius, sent to the device")
        .above();
const OptionSpec kCountsPerRev =
    OptionSpec::integer("counts-per-rev", "N", "counts/rev", "", 1, proto::kMaxCountsPerRev,
                        "the encoder's counts per wheel revolution, sent to the device");
constexpr double kUnbounded = std::numeric_limits<double>::infinity();
const OptionSpec kCurrentGain =
    OptionSpec::number("current-gain", "G", "V/A", "", 0, kUnbounded,
                       "the current sensor's gain at the ADC pin, sent to the device")
        .above();
const OptionSpec kCurrentOffset =
    OptionSpec::number("current-offset", "V", "V", "", -kUnbounded, kUnbounded,
                       "the current sensor's pin voltage at zero current, sent to the device");
const OptionSpec kSupplyRatio =
    OptionSpec::number("supply-ratio", "K", "", "", 0, 1,
                       "the supply divider's ratio (pin volts per supply volt), sent to the device")
        .above();
const std::vector<OptionSpec> kRigOptions{kWheelRadius, kCountsPerRev, kCurrentGain, kCurrentOffset,
                                          kSupplyRatio};

const OptionSpec kFrictionFeedForward = OptionSpec::flag(
    "friction-feed-forward",
    "add the friction-aware fit's Coulomb level to the applied duty in the direction of motion "
    "(friction and current estimators; off: the paper's MPC)");
const OptionSpec kClearFault = OptionSpec::flag(
    "clear-fault",
    "clear a device that an earlier stop or fault left latched (once the wheel is at rest) "
    "before anything moves; without it a latched device is named, and a command that would move "
    "the motor fails (info still answers)");

// --estimator: the words of the one estimator table (core/protocol/estimator_names.hpp).
OptionSpec estimatorOption(const QString& help = QStringLiteral(
                               "the state estimate: sensorless (the model alone, the paper's), "
                               "friction (the friction-aware fit), current (back-EMF from the "
                               "bridge's current; the fit and the armature's R, L, Ke), kalman "
                               "(corrected by the encoder), or any other this build knows; "
                               "friction and current take their constants from the model file "
                               "(identify --friction-data) unless given below")) {
  return OptionSpec::choice("estimator", estimatorNames(), "sensorless", help);
}

// replicate --estimators.
OptionSpec estimatorsOption() {
  OptionSpec o = OptionSpec::text("estimators", "LIST",
                                  "the estimators to compare (metrics.json \"estimators\", "
                                  "report.md's table): a comma list of " +
                                      estimatorNames().join(", ") + ", or all, or none");
  o.defaultValue = QStringLiteral("all");
  return o;
}

// The MPC settings of design, simulate and track: the paper's Table 1 by default. The table
// holds the wire format's ranges; mpcSettings applies the device's own check.
std::vector<OptionSpec> mpcOptions() {
  return {
      OptionSpec::integer("np", "N", "samples", "30", 1, 60, "prediction horizon Np"),
      OptionSpec::integer("nc", "N", "samples", "4", 1, 10, "control horizon Nc (at most Np)"),
      OptionSpec::number("r", "R", "", "0.1", 0, 1e9, "weight R on the input moves ΔU").above(),
      OptionSpec::number("weight-position", "W", "", "1", 0, 1e9, "output weight on position"),
      OptionSpec::number("weight-speed", "W", "", "0", 0, 1e9, "output weight on speed"),
      OptionSpec::number("umin", "PCT", "%", "-100", -100, 100, "lowest duty"),
      OptionSpec::number("umax", "PCT", "%", "100", -100, 100, "highest duty"),
      OptionSpec::number("du", "PCT", "% per sample", "100", 0, 200, "largest duty move |Δu|")
          .above(),
  };
}

// design and simulate: the sample time the model is discretised at.
const OptionSpec kSampleTime = OptionSpec::number(
    "ts", "S", "s", "", 0, 10,
    "discretise the model at this sample time instead of its file's (the device runs at its "
    "control period, 0.02 s; track discretises there by itself)")
                                   .above();

// The reference of simulate and track.
std::vector<OptionSpec> referenceOptions() {
  return {
      OptionSpec::choice("reference", {"step", "sine"}, "step", "position reference"),
      OptionSpec::number("amplitude", "M", "m", "2", -100, 100, "step height or sine amplitude"),
      OptionSpec::number("period", "S", "s", "10", 0.1, 3600, "sine period"),
      OptionSpec::number("duration", "S", "s", "15", 0.02, 3600, "length of the closed-loop run"),
      OptionSpec::flag("preview", "let the MPC see the reference's future (reference preview)"),
  };
}

std::vector<OptionSpec> join(std::vector<std::vector<OptionSpec>> groups) {
  std::vector<OptionSpec> all;
  for (auto& g : groups) all.insert(all.end(), g.begin(), g.end());
  all.push_back(kJson);
  return all;
}

// experiment --excitation: the identification experiment's runs (app/workflow/estimator_fits).
QStringList excitationChoices() {
  QStringList names;
  for (const ExperimentRun& r : identificationRuns()) names << r.name;
  return names;
}
QString excitationHelp() {
  QStringList lines;
  for (const ExperimentRun& r : identificationRuns())
    lines << QStringLiteral("%1: %2").arg(r.name, r.description);
  return QStringLiteral("one run of the identification experiment instead of --seed, --duration, "
                        "--amplitude, --min-amplitude: ") +
         lines.join("; ");
}

// identify / validate: which columns of a CSV recording (app/workflow/csv_columns.hpp).
const std::vector<OptionSpec> kColumnOptions{
    OptionSpec::text("time", "NAME",
                     "the time column; default the file's '# roles:' time, else its first column"),
    OptionSpec::text("input", "NAMES",
                     "the input columns, a comma list (with --output); default the file's "
                     "'# roles:' line, else every column between the first and the last"),
    OptionSpec::text("output", "NAMES",
                     "the output columns, a comma list (with --input); default the file's "
                     "'# roles:' line, else its last column")};

struct Command {
  CommandSpec spec;
  int (*run)(const ParsedOptions&);
  bool draws = false;  // needs a QApplication (QCustomPlot) rather than a QCoreApplication
};

int cmdInfo(const ParsedOptions& o);
int cmdExperiment(const ParsedOptions& o);
int cmdIdentify(const ParsedOptions& o);
int cmdValidate(const ParsedOptions& o);
int cmdDesign(const ParsedOptions& o);
int cmdSimulate(const ParsedOptions& o);
int cmdTrack(const ParsedOptions& o);
int cmdReplicate(const ParsedOptions& o);
int cmdFlash(const ParsedOptions& o);

const std::vector<Command>& commands() {
  static const std::vector<Command> all{
      {{"info", "the device's HELLO_ACK: firmware, board, limits, control period",
        "Connects to the device and prints what it says about itself.",
        join({{deviceOption().needed(), kPlant, kClearFault}, kRigOptions})},
       cmdInfo},
      {{"experiment", "record a random-PWM excitation on the device",
        "Plays the paper's random PWM (random levels held for random times) on the device and "
        "streams the recording into a CSV file with its units and provenance. --excitation "
        "plays one run of the identification experiment instead (its parameters are fixed): "
        "record random-pwm, friction-map and dead-band and give the last two to identify "
        "--friction-data for the friction and current estimators.",
        join({{deviceOption().needed(),
               OptionSpec::text("out", "FILE", "the CSV recording to write (never overwritten)")
                   .needed(),
               OptionSpec::choice("excitation", excitationChoices(), "", excitationHelp()),
               OptionSpec::integer("seed", "N", "", "1", 0, 4294967295.0,
                                   "seed of the random sequence (the same on host and device)"),
               OptionSpec::number("duration", "S", "s", "60", 0.02, 3600, "length"),
               OptionSpec::number("amplitude", "PCT", "%", "60", 1, 100, "largest duty level"),
               OptionSpec::number("min-amplitude", "PCT", "%", "15", 0, 100,
                                  "smallest duty level (at most --amplitude)"),
               kPlant, kClearFault},
              kRigOptions})},
       cmdExperiment},
      {{"identify", "fit a state-space model to a recording (subspace + PEM)",
        "Identifies a continuous-time state-space model from an excitation recording and writes "
        "it as a model file (.json) with its fit on the estimation data.",
        join({{OptionSpec::text("data", "FILE", "the estimation recording (.csv)").needed(),
               OptionSpec::text("out", "FILE", "the model file to write (.json)").needed(),
               OptionSpec::integer("order", "N", "", "4", 1, 10,
                                   "model order; auto: an extra state must raise a fit by more "
                                   "than half a point (subspace models; the chosen one refined)")
                   .orWord("auto", 0),
               OptionSpec::number("smooth", "HZ", "Hz", "0", 0, 1e6,
                                  "zero-phase low-pass on input and outputs alike, below the "
                                  "data's Nyquist frequency; 0 = none"),
               OptionSpec::text(
                   "friction-data", "FILES",
                   "also fit the friction-aware model (levels per direction, dead band, its own "
                   "linear part) and the armature's constants (R, L, Ke; from the current and "
                   "supply columns) on --data and these recordings, a comma list: the "
                   "identification experiment's friction-map and dead-band runs (experiment "
                   "--excitation); printed beside the linear fit and saved in the model file"),
               OptionSpec::flag("verbose",
                                "print the order decision with its neighbouring orders and what "
                                "became of every subspace candidate")},
              kColumnOptions})},
       cmdIdentify},
      {{"validate", "a model's simulation fit on another recording",
        "Simulates the model on a recording from an estimated initial state and prints the fit "
        "per output, 100 (1 - |y - ŷ| / |y - mean y|). Exits 1 when a fit is below --min-fit.",
        join({{OptionSpec::text("model", "FILE", "the model file (.json)").needed(),
               OptionSpec::text("data", "FILE", "the validation recording (.csv)").needed(),
               OptionSpec::number("min-fit", "PCT", "%", "", -1e9, 100,
                                  "the lowest fit that passes; no check when absent"),
               OptionSpec::flag("strict",
                                "exit 1 when the data cannot judge the model (too short, a "
                                "constant input, no excitation in the model's band); without "
                                "it that is a warning")},
              kColumnOptions})},
       cmdValidate},
      {{"design", "the MPC's gains on a model, or weights tuned to a spec",
        "Designs Wang's embedded-integrator MPC on the model discretised at its Ts and prints the "
        "unconstrained gains Ky and Kmpc (Δu = Ky r - Kmpc x). With --spec it searches R and the "
        "speed weight (and with --search-horizons Np and Nc) for a design that meets the limits "
        "on the model and on the simulated rig (the device logic on the nonlinear plant, judged by "
        "the encoder), prints the trade-off and designs the best; it exits 1 when none meets them.",
        join({{OptionSpec::text("model", "FILE", "the model file (.json)").needed(), kSampleTime,
               OptionSpec::text("out", "FILE", "also write the design as a controller file"),
               OptionSpec::text("spec", "LIMITS",
                                "tune to these limits: overshoot=PCT,settling=S,rms=M,duty=PCT,"
                                "du=PCT (any of them; a 2 m step and a 2 m, 10 s sine)"),
               OptionSpec::choice("estimator", {"sensorless", "kalman"}, "sensorless",
                                  "the estimator the rig runs with under --spec (as track's)"),
               OptionSpec::flag("preview",
                                "the design sees the reference's future (reference "
                                "preview), in the --spec runs too"),
               OptionSpec::flag("search-horizons", "with --spec, search Np and Nc as well"),
               OptionSpec::integer("rig-runs", "N", "", "16", 0, 10000,
                                   "with --spec, how many of the best weight sets on the model are "
                                   "run on the rig; 0 = all")},
              mpcOptions()})},
       cmdDesign},
      {{"simulate", "the MPC in closed loop on the linear model itself",
        "Closes the loop around the model (a design preview: no friction, no noise) and prints "
        "the tracking metrics.",
        join({{OptionSpec::text("model", "FILE", "the model file (.json)").needed(), kSampleTime},
              referenceOptions(),
              mpcOptions()})},
       cmdSimulate},
      {{"track", "the MPC in closed loop on the device",
        "Uploads the model and the MPC, runs the reference on the device, records the run and "
        "prints the tracking metrics against the encoder.",
        join({{deviceOption().needed(),
               OptionSpec::text("model", "FILE", "the model file (.json)").needed(),
               OptionSpec::text("out", "FILE", "the CSV run to write (never overwritten)").needed(),
               estimatorOption(),
               OptionSpec::number("dead-band", "PCT", "%", "", 0, 100,
                                  "friction, current: the driver's dead band (default: the model "
                                  "file's friction-aware fit)"),
               OptionSpec::number("friction-positive", "PCT", "%", "", -100, 100,
                                  "friction, current: duty lost to friction moving forward "
                                  "(default: the model file's)"),
               OptionSpec::number("friction-negative", "PCT", "%", "", -100, 100,
                                  "friction, current: duty lost to friction moving backward "
                                  "(default: the model file's)"),
               OptionSpec::number("resistance", "OHM", "Ω", "", 1e-6, 1e3,
                                  "current: the armature's resistance R (default: the model "
                                  "file's armature)"),
               OptionSpec::number("inductance", "H", "H", "", 0, 10,
                                  "current: the armature's inductance L (default: the model "
                                  "file's)"),
               OptionSpec::number("back-emf", "V/(M/S)", "V per m/s", "", 1e-6, 1e3,
                                  "current: the back-EMF constant Ke in volts per m/s of the "
                                  "wheel (default: the model file's)"),
               kFrictionFeedForward, kPlant, kClearFault},
              kRigOptions,
              referenceOptions(),
              mpcOptions()})},
       cmdTrack},
      {{"replicate", "the paper end to end, with report.md",
        "Two random-PWM experiments, order-4 identification and validation, the Table 1 MPC "
        "sensorless and with encoder feedback on a 2 m step and a 2 m sine; writes the data, the "
        "paper's figures (PNG and CSV), metrics.json and report.md into --out; then the estimator "
        "comparison (--estimators) against the encoder on five steps and a long sine.",
        join({{OptionSpec::text("out", "DIR", "the folder to write into").needed(),
               deviceOption("sim"),
               OptionSpec::choice("schedule", {"auto", "paper", "short"}, "auto",
                                  "run lengths: the paper's (4 min of device time, and 11 min 15 s "
                                  "per compared estimator), short (2 min and 1 min 50 s, for "
                                  "real-time devices and tests), auto (short on QEMU)"),
               estimatorOption("the estimator of the paper's runs (Figs. 6-8)"), estimatorsOption(),
               kFrictionFeedForward, kPlant, kClearFault}})},
       cmdReplicate,
       true},
      {{"flash", "write a firmware image to the board",
        "Flashes the image with st-flash, openocd or dfu-util and verifies it.",
        join({{OptionSpec::text("image", "FILE", "the firmware image (.bin or .elf)").needed(),
               OptionSpec::choice("tool", {"st-flash", "openocd", "dfu-util"}, "st-flash",
                                  "the flashing program"),
               OptionSpec::flag("no-verify", "skip reading the flash back")}})},
       cmdFlash},
  };
  return all;
}

QString programHelp() {
  QString text = QStringLiteral(
      "usage: motorlab-cli [--json] COMMAND [options]\n\n"
      "Every step of the MotorLab workflow without the GUI. `motorlab-cli COMMAND --help` lists "
      "a command's options with their units, ranges and defaults.\n\ncommands:\n");
  for (const Command& c : commands()) {
    text += QStringLiteral("  %1%2\n").arg(c.spec.name, -12).arg(c.spec.summary);
  }
  text += QStringLiteral(
      "\nexit codes: 0 ok, 1 a requested check failed, 64 usage, 65 bad data or file, 69 device "
      "error, 70 internal error\n");
  return text;
}

// --- output --------------------------------------------------------------------------------

bool gJson = false;

void print(const QString& s) {
  std::fprintf(stdout, "%s\n", qPrintable(s));
}
void progressLine(const QString& s) {
  std::fprintf(stderr, "%s\n", qPrintable(s));
}

int usage(const QString& why, const QString& command = {}) {
  std::fprintf(stderr, "%s: %s\n", kProgram, qPrintable(why));
  std::fprintf(stderr, "see %s %s--help\n", kProgram,
               command.isEmpty() ? "" : qPrintable(command + QLatin1Char(' ')));
  return kUsage;
}

int fail(const Step& s) {
  std::fprintf(stderr, "%s: %s\n", kProgram, qPrintable(s.message));
  return s.exit;
}

void emitResult(const QJsonObject& result, const QString& text) {
  print(gJson ? QString::fromUtf8(QJsonDocument(result).toJson(QJsonDocument::Compact)) : text);
}

QJsonArray toJson(const Eigen::VectorXd& v) {
  QJsonArray arr;
  for (Eigen::Index i = 0; i < v.size(); ++i) arr.append(v[i]);
  return arr;
}

// --- option groups to protocol settings ----------------------------------------------------

bool mpcSettings(const ParsedOptions& o, proto::SetMpc& m, QString& error) {
  m.np = static_cast<std::uint8_t>(o.integer("np"));
  m.nc = static_cast<std::uint8_t>(o.integer("nc"));
  m.rWeight = static_cast<float>(o.number("r"));
  m.outputWeight = {static_cast<float>(o.number("weight-position")),
                    static_cast<float>(o.number("weight-speed"))};
  m.uMin = static_cast<float>(o.number("umin"));
  m.uMax = static_cast<float>(o.number("umax"));
  m.duMin = static_cast<float>(-o.number("du"));
  m.duMax = static_cast<float>(o.number("du"));
  if (o.flag("preview")) m.flags |= proto::SetMpc::kFlagReferencePreview;
  // The device's own check (protocol::check with its limits), reported under the option's name.
  if (const proto::FieldError e = proto::check(m, proto::kDeviceLimits); !e.ok()) {
    const QHash<proto::Field, QString> option{
        {proto::Field::kNp, "--np"},
        {proto::Field::kNc, "--nc"},
        {proto::Field::kRWeight, "--r"},
        {proto::Field::kOutputWeight, "--weight-position/--weight-speed"},
        {proto::Field::kUMin, "--umin"},
        {proto::Field::kUMax, "--umax"},
        {proto::Field::kDuMin, "--du"},
        {proto::Field::kDuMax, "--du"}};
    error = QStringLiteral("%1: %2").arg(option.value(e.field, QStringLiteral("MPC")),
                                         fieldErrorText(e));
    return false;
  }
  return true;
}

void referenceSettings(const ParsedOptions& o, proto::SetReference& ref, double& duration) {
  ref.kind =
      o.text("reference") == "sine" ? proto::ReferenceKind::kSine : proto::ReferenceKind::kStep;
  ref.amplitude = static_cast<float>(o.number("amplitude"));
  ref.period = static_cast<float>(o.number("period"));
  duration = o.number("duration");
}

// The model file's discrete model, and the file itself for its other terms (input offset). ts > 0:
// discretised at that sample time instead of the file's (the file's model is continuous).
Step loadDiscreteModel(const QString& path, motorlab::model::StateSpaceXd& d,
                       motorlab::ident::ModelFile* file = nullptr, double ts = 0) {
  auto model = motorlab::ident::readModelJson(path.toStdString());
  if (!model.ok()) return Step::fail(kDataError, QString::fromStdString(model.error().message));
  if (ts > 0) model.value().ts = ts;
  const auto discrete = model.value().discrete();
  if (!discrete.ok())
    return Step::fail(kDataError, QStringLiteral("%1: %2").arg(
                                      path, QString::fromStdString(discrete.error().message)));
  d = discrete.value();
  if (file != nullptr) *file = model.value();
  return {};
}

// The device of --device, on the rig of --plant when one is given, told the rig of
// --wheel-radius, --counts-per-rev, --current-gain, --current-offset and --supply-ratio when any
// is (the others from --plant or the defaults). A value SET_RIG would refuse as a float (1e-50
// V/A) is a usage error naming its option, as the option's own range is.
Step connect(const ParsedOptions& o, std::unique_ptr<DeviceLink>& link) {
  motorlab::plant::PlantParams<double> rig;
  if (o.isSet("plant")) {
    if (Step s = loadRig(o.text("plant"), rig); !s.ok()) return s;
  }
  proto::SetRig told = rigOf(rig);
  bool anyTold = false;
  const auto number = [&](const char* name, float& field) {
    if (!o.isSet(name)) return;
    field = static_cast<float>(o.number(name));
    anyTold = true;
  };
  number("wheel-radius", told.wheelRadius);
  if (o.isSet("counts-per-rev")) {
    told.countsPerRev = static_cast<std::uint32_t>(o.integer("counts-per-rev"));
    anyTold = true;
  }
  number("current-gain", told.currentGain);
  number("current-offset", told.currentOffset);
  number("supply-ratio", told.supplyRatio);
  if (const proto::FieldError e = proto::check(told, proto::kWireLimits); anyTold && !e.ok()) {
    static const std::pair<proto::Field, const char*> kOptionOf[] = {
        {proto::Field::kWheelRadius, "--wheel-radius"},
        {proto::Field::kCountsPerRev, "--counts-per-rev"},
        {proto::Field::kCurrentGain, "--current-gain"},
        {proto::Field::kCurrentOffset, "--current-offset"},
        {proto::Field::kSupplyRatio, "--supply-ratio"}};
    const auto* option = std::find_if(std::begin(kOptionOf), std::end(kOptionOf),
                                      [&](const auto& p) { return p.first == e.field; });
    return Step::fail(kUsage, QStringLiteral("%1: %2 (%3 as the device's float)")
                                  .arg(QString::fromLatin1(option != std::end(kOptionOf)
                                                               ? option->second
                                                               : proto::fieldName(e.field)),
                                       QString::fromLatin1(e.rule))
                                  .arg(static_cast<double>(e.value)));
  }
  return connectDevice(o.text("device"), link, 3000, o.isSet("plant") ? &rig : nullptr,
                       anyTold ? &told : nullptr);
}

// --- the commands --------------------------------------------------------------------------

// design --spec: the search (progress on stderr); m becomes the best weight set.
int tuneDesign(const ParsedOptions& o, const motorlab::model::StateSpaceXd& d, proto::SetMpc& m,
               TuneResult& result) {
  TuneSpec spec;
  QString error;
  if (!TuneSpec::parse(o.text("spec"), spec, error)) return usage("--spec: " + error, "design");
  proto::SetEstimator estimator;
  estimator.kind = o.text("estimator") == "kalman" ? proto::EstimatorKind::kKalman
                                                   : proto::EstimatorKind::kSensorless;
  TuneSpace space;
  space.searchHorizons = o.flag("search-horizons");
  space.rigBudget = static_cast<int>(o.integer("rig-runs"));
  int lastTenth = -1;
  const auto progress = [&](double f, const QString& what) {
    if (static_cast<int>(f * 10) == lastTenth) return;
    lastTenth = static_cast<int>(f * 10);
    progressLine(QStringLiteral("tune: %1 % (%2)").arg(static_cast<int>(f * 100)).arg(what));
  };
  progressLine(QStringLiteral("tune: %1 weight sets against %2").arg(space.size()).arg(spec.describe()));
  if (Step s = tuneToSpec(d, m, estimator, spec, space, result, progress); !s.ok()) return fail(s);
  m = result.best()->mpc;
  return kOk;
}

QString tradeOffTable(const TuneResult& r, int rows) {
  QStringList lines{QStringLiteral("%1 %2 %3 %4 %5 %6 %7 %8  %9")
                        .arg("Np", 3).arg("Nc", 3).arg("R", 8).arg("w_speed", 8)
                        .arg("overshoot%", 10).arg("settling_s", 10).arg("sine_rms_m", 10)
                        .arg("peak_duty%", 10).arg("verdict")};
  int shown = 0;
  for (const TuneCandidate& c : r.candidates) {
    if (shown++ == rows) break;
    const TuneMetrics& m = c.rig ? *c.rig : c.model;
    lines << QStringLiteral("%1 %2 %3 %4 %5 %6 %7 %8  %9")
                 .arg(c.mpc.np, 3).arg(c.mpc.nc, 3).arg(c.mpc.rWeight, 8, 'g', 3)
                 .arg(c.mpc.outputWeight[1], 8, 'g', 3).arg(m.overshootPercent, 10, 'f', 1)
                 .arg(m.settlingS < 0 ? QStringLiteral("never") : QString::number(m.settlingS, 'f', 2), 10)
                 .arg(m.sineRmsM, 10, 'f', 3).arg(m.peakDutyPercent, 10, 'f', 0)
                 .arg(!c.rig && c.rigError.isEmpty() ? QStringLiteral("model only")
                      : c.meets                     ? QStringLiteral("meets (rig)")
                                                    : QStringLiteral("misses (rig): ") + c.misses.join("; "));
  }
  return lines.join('\n');
}

int cmdDesign(const ParsedOptions& o) {
  QString error;
  proto::SetMpc m;
  if (!mpcSettings(o, m, error)) return usage(error, "design");
  for (const char* tuneOnly : {"search-horizons", "rig-runs"})
    if (o.isSet(tuneOnly) && !o.isSet("spec"))
      return usage(QStringLiteral("--%1 needs --spec").arg(tuneOnly), "design");
  if (o.isSet("ts") && o.isSet("spec"))
    return usage("--spec runs on the simulated rig at its own period: no --ts with it", "design");
  motorlab::model::StateSpaceXd d;
  if (Step s = loadDiscreteModel(o.text("model"), d, nullptr, o.number("ts")); !s.ok())
    return fail(s);
  TuneResult tuned;
  if (o.isSet("spec")) {
    if (const int rc = tuneDesign(o, d, m, tuned); rc != kOk) return rc;
  }
  ControllerFile design;
  if (Step s = designController(d, m, design); !s.ok()) return fail(s);
  LoopVerdict loop;
  if (Step s = loopVerdict(d, m, loop); !s.ok()) return fail(s);
  // Said on stderr whatever the output format: a design that cannot hold its own model.
  if (!loop.stable())
    std::fprintf(stderr, "motorlab-cli: warning: the design is %s\n", qPrintable(loop.text()));
  design.model = o.text("model");
  design.estimator.kind = o.text("estimator") == "kalman" ? proto::EstimatorKind::kKalman
                                                          : proto::EstimatorKind::kSensorless;
  if (o.isSet("out") && !writeControllerFile(design, o.text("out"), error)) {
    return fail(Step::fail(kDataError, error));
  }
  const int rc = o.isSet("spec") && !tuned.met ? kCheckFailed : kOk;
  if (gJson && o.isSet("spec")) {
    const auto doc = QJsonDocument::fromJson(QByteArray::fromStdString(controllerToJson(design)));
    print(QString::fromUtf8(QJsonDocument(QJsonObject{{"controller", doc.object()},
                                                      {"tune", tuned.toJson()}})
                                .toJson(QJsonDocument::Compact)));
    return rc;
  }
  if (gJson) {
    std::fputs(controllerToJson(design).c_str(), stdout);  // the controller file's document
    return kOk;
  }
  if (o.isSet("spec")) print(tradeOffTable(tuned, 12) + QStringLiteral("\n\n") + tuned.summary + QStringLiteral("\n"));
  QStringList ky, kmpc;
  for (double v : design.ky) ky << QString::number(v, 'g', 5);
  for (double v : design.kmpc) kmpc << QString::number(v, 'g', 5);
  print(QStringLiteral("Np %1 Nc %2 R %3 weights %4 / %5\nKy   = [%6]\nKmpc = [%7]\nloop: %8")
            .arg(m.np)
            .arg(m.nc)
            .arg(m.rWeight)
            .arg(m.outputWeight[0])
            .arg(m.outputWeight[1])
            .arg(ky.join(", "), kmpc.join(", "), loop.text()));
  return rc;
}

int cmdSimulate(const ParsedOptions& o) {
  QString error;
  proto::SetMpc m;
  proto::SetReference ref;
  double duration = 0;
  if (!mpcSettings(o, m, error)) return usage(error, "simulate");
  referenceSettings(o, ref, duration);
  motorlab::model::StateSpaceXd d;
  motorlab::ident::ModelFile file;
  if (Step s = loadDiscreteModel(o.text("model"), d, &file, o.number("ts")); !s.ok()) return fail(s);
  QJsonObject metrics;
  if (Step s = simulateOnModel(d, m, ref, duration, metrics, file.input_offset); !s.ok())
    return fail(s);
  QStringList text;
  for (auto it = metrics.begin(); it != metrics.end(); ++it)
    text << QStringLiteral("%1 %2").arg(it.key()).arg(it.value().toDouble(), 0, 'g', 4);
  emitResult(metrics, text.join("\n"));
  return kOk;
}

int cmdInfo(const ParsedOptions& o) {
  std::unique_ptr<DeviceLink> link;
  if (Step s = connect(o, link); !s.ok()) return fail(s);
  const proto::FaultCode latch = link->deviceLatch();
  if (latch != proto::FaultCode::kNone && o.flag("clear-fault")) {
    if (Step s = armDevice(*link, true, progressLine); !s.ok()) return fail(s);
  } else if (latch != proto::FaultCode::kNone) {
    progressLine(armDevice(*link, false, progressLine).message);  // says so; info still answers
  }
  const proto::HelloAck& h = link->deviceInfo();
  const QString hash = QString::fromLatin1(
      h.gitHash.data(), static_cast<qsizetype>(qstrnlen(h.gitHash.data(), h.gitHash.size())));
  QJsonObject r{
      {"protocol", h.protocolVersion},
      {"firmware", QStringLiteral("%1.%2.%3").arg(h.fwMajor).arg(h.fwMinor).arg(h.fwPatch)},
      {"git", hash},
      {"board", static_cast<int>(h.board)},
      {"max_nx", h.maxNx},
      {"max_np", h.maxNp},
      {"max_nc", h.maxNc},
      {"control_period_us", static_cast<double>(h.controlPeriodUs)},
      {"wheel_radius_m", static_cast<double>(h.wheelRadius)},
      {"counts_per_rev", static_cast<double>(h.countsPerRev)},
      {"current_gain_v_per_a", static_cast<double>(h.currentGain)},
      {"current_offset_v", static_cast<double>(h.currentOffset)},
      {"supply_ratio", static_cast<double>(h.supplyRatio)},
      {"latched", latch == proto::FaultCode::kNone || o.flag("clear-fault")
                      ? QJsonValue()
                      : QJsonValue(QString::fromLatin1(proto::faultName(latch)))}};
  emitResult(
      r, QStringLiteral(
             "device: %1, firmware %2 (%3), protocol %4, limits nx<=%5 Np<=%6 Nc<=%7, Ts %8 us, "
             "rig %9")
             .arg(link->description(), r["firmware"].toString(), hash)
             .arg(h.protocolVersion)
             .arg(h.maxNx)
             .arg(h.maxNp)
             .arg(h.maxNc)
             .arg(h.controlPeriodUs)
             .arg(rigText(reportedRig(h))));
  return kOk;
}

int cmdExperiment(const ParsedOptions& o) {
  for (const char* own : {"seed", "duration", "amplitude", "min-amplitude"}) {
    if (o.isSet("excitation") && o.isSet(own))
      return usage(QStringLiteral("--%1 is not used with --excitation (its runs are fixed)").arg(own),
                   "experiment");
  }
  if (o.number("min-amplitude") > o.number("amplitude"))
    return usage("--min-amplitude must not exceed --amplitude", "experiment");
  proto::StartExcitation ex;
  ex.seed = static_cast<std::uint32_t>(o.integer("seed"));
  ex.duration = static_cast<float>(o.number("duration"));
  ex.amplitude = static_cast<float>(o.number("amplitude"));
  ex.minAmplitude = static_cast<float>(o.number("min-amplitude"));
  QString what = QStringLiteral("random PWM (seed %1)").arg(ex.seed);
  if (o.isSet("excitation")) {
    for (const ExperimentRun& r : identificationRuns()) {
      if (r.name == o.text("excitation")) {
        ex = r.excitation;
        what = r.name;
      }
    }
  }
  const QString out = o.text("out");
  if (QFileInfo::exists(out))
    return fail(Step::fail(kDataError,
                           QStringLiteral("%1 exists; recordings are never overwritten").arg(out)));
  std::unique_ptr<DeviceLink> link;
  if (Step s = connect(o, link); !s.ok()) return fail(s);
  if (Step s = armDevice(*link, o.flag("clear-fault"), progressLine); !s.ok()) return fail(s);
  if (Step s = runExperiment(*link, ex, out, progressLine); !s.ok()) return fail(s);
  emitResult(QJsonObject{{"recording", out},
                         {"excitation", o.isSet("excitation") ? o.text("excitation")
                                                              : QStringLiteral("random")},
                         {"seed", static_cast<double>(ex.seed)},
                         {"duration_s", static_cast<double>(ex.duration)}},
             QStringLiteral("recorded %1 s of %2 to %3").arg(ex.duration).arg(what, out));
  return kOk;
}

// --time, --input, --output; false with the usage error.
bool columnOptions(const ParsedOptions& o, motorlab::ident::CsvOptions& out, QString& error) {
  if (o.isSet("input") != o.isSet("output")) {
    error = QStringLiteral("--input and --output go together");
    return false;
  }
  const auto list = [](const QString& text) {
    std::vector<std::string> names;
    for (const QString& name : text.split(',', Qt::SkipEmptyParts))
      if (!name.trimmed().isEmpty()) names.push_back(name.trimmed().toStdString());
    return names;
  };
  out.time_column = o.text("time").trimmed().toStdString();
  out.input_columns = list(o.text("input"));
  out.output_columns = list(o.text("output"));
  if (o.isSet("input") && (out.input_columns.empty() || out.output_columns.empty())) {
    error = QStringLiteral("--input and --output each name at least one column");
    return false;
  }
  return true;
}

int cmdIdentify(const ParsedOptions& o) {
  motorlab::ident::CsvOptions columns;
  if (QString error; !columnOptions(o, columns, error)) return usage(error, "identify");
  IdentifySettings s;
  s.order = static_cast<int>(o.integer("order"));  // 0: the library selects it
  s.smoothHz = o.number("smooth");
  motorlab::ident::ModelFile model;
  IdentifyOutcome outcome;
  if (Step st = identifyModel(o.text("data"), s, model, progressLine, &outcome, columns); !st.ok())
    return fail(st);
  if (o.flag("verbose")) {
    for (const QString& line : describeIdentification(outcome))
      progressLine(QStringLiteral("identify: %1").arg(line));
  }
  QStringList warnings;
  if (o.isSet("friction-data")) {
    QStringList recordings{o.text("data")};
    for (const QString& path : o.text("friction-data").split(',', Qt::SkipEmptyParts))
      recordings << path.trimmed();
    if (Step st = identifyEstimatorFits(recordings, model, progressLine, &warnings); !st.ok())
      return fail(st);
    for (const QString& w : warnings)
      std::fprintf(stderr, "motorlab-cli: warning: %s\n", qPrintable(w));
  }
  if (const auto e = motorlab::ident::writeModelJson(model, o.text("out").toStdString());
      e.code != motorlab::ErrorCode::kOk) {
    return fail(Step::fail(kDataError, QString::fromStdString(e.message)));
  }
  const auto order = static_cast<int>(model.continuous.nx());
  // Each output by the data's name for it (y0, position, ...), as validate prints them.
  const auto percent = [&model](const Eigen::VectorXd& fit) {
    QStringList parts;
    for (Eigen::Index i = 0; i < fit.size(); ++i) {
      const auto k = static_cast<std::size_t>(i);
      parts << QStringLiteral("%1 %2 %")
                   .arg(k < model.outputs.size() ? QString::fromStdString(model.outputs[k].name)
                                                 : QString::number(i))
                   .arg(fit[i], 0, 'f', 2);
    }
    return parts.join(", ");
  };
  QJsonObject result{{"model", o.text("out")},
                     {"order", order},
                     {"order_criterion", QString::fromStdString(outcome.fit.order_criterion)},
                     {"decimation", outcome.fit.decimation},
                     {"fit_estimation_percent", toJson(model.fit_estimation)}};
  QStringList text{QStringLiteral("order-%1 model written to %2")
                       .arg(order)
                       .arg(o.text("out")),
                   QStringLiteral("linear fit on the estimation data: %1")
                       .arg(percent(model.fit_estimation))};
  if (model.friction) {
    const auto& f = model.friction->friction;
    result["friction"] = QJsonObject{{"fit_estimation_percent", toJson(model.friction->fit)},
                                     {"dead_band_percent", f.deadBand},
                                     {"level_positive_percent", f.levelPositive},
                                     {"level_negative_percent", f.levelNegative}};
    text << QStringLiteral("friction-aware fit on the estimation data: %1; friction %2 % "
                           "forward, %3 % backward, dead band %4 %")
                .arg(percent(model.friction->fit))
                .arg(f.levelPositive, 0, 'f', 2)
                .arg(f.levelNegative, 0, 'f', 2)
                .arg(f.deadBand, 0, 'f', 2);
  }
  if (model.armature) {
    const auto& a = *model.armature;
    result["armature"] = QJsonObject{{"resistance_ohm", a.resistance},
                                     {"inductance_h", a.inductance},
                                     {"back_emf_v_per_m_s", a.back_emf},
                                     {"dead_band_percent", a.dead_band}};
    text << QStringLiteral("armature: R %1 Ω, L %2 mH, Ke %3 V per m/s, dead band %4 %")
                .arg(a.resistance, 0, 'g', 4)
                .arg(a.inductance * 1e3, 0, 'g', 4)
                .arg(a.back_emf, 0, 'g', 4)
                .arg(a.dead_band, 0, 'f', 2);
  }
  if (!warnings.isEmpty()) result["warnings"] = QJsonArray::fromStringList(warnings);
  emitResult(result, text.join('\n'));
  return kOk;
}

int cmdValidate(const ParsedOptions& o) {
  motorlab::ident::CsvOptions columns;
  if (QString error; !columnOptions(o, columns, error)) return usage(error, "validate");
  const auto model = motorlab::ident::readModelJson(o.text("model").toStdString());
  if (!model.ok())
    return fail(Step::fail(kDataError, QString::fromStdString(model.error().message)));
  Eigen::VectorXd fit;
  bool diverged = false;
  QStringList warnings;
  if (Step s = validateModel(model.value(), o.text("data"), fit, diverged, &warnings, columns,
                             progressLine);
      !s.ok())
    return fail(s);
  for (const QString& w : warnings)
    std::fprintf(stderr, "motorlab-cli: warning: %s\n", qPrintable(w));
  QStringList parts;
  bool pass = !diverged && !(o.flag("strict") && !warnings.isEmpty());
  for (Eigen::Index i = 0; i < fit.size(); ++i) {
    const QString name =
        i < static_cast<Eigen::Index>(model.value().outputs.size())
            ? QString::fromStdString(model.value().outputs[static_cast<std::size_t>(i)].name)
            : QString::number(i);
    parts << QStringLiteral("%1 %2 %").arg(name).arg(fit[i], 0, 'f', 2);
    if (o.isSet("min-fit")) pass = pass && fit[i] >= o.number("min-fit");
  }
  emitResult(QJsonObject{{"fit_percent", toJson(fit)},
                         {"diverged", diverged},
                         {"pass", pass},
                         {"warnings", QJsonArray::fromStringList(warnings)}},
             QStringLiteral("simulation fit: %1%2")
                 .arg(parts.join(", "), diverged ? " (the simulation diverged)" : ""));
  return pass ? kOk : kCheckFailed;
}

int cmdTrack(const ParsedOptions& o) {
  QString error;
  TrackPlan plan;
  if (!mpcSettings(o, plan.mpc, error)) return usage(error, "track");
  referenceSettings(o, plan.reference, plan.duration);
  motorlab::ident::ModelFile file;
  if (Step s = loadDiscreteModel(o.text("model"), plan.model, &file); !s.ok()) return fail(s);
  const QStringList limits = deviceModelLimits(file);
  for (const QString& w : limits)
    std::fprintf(stderr, "motorlab-cli: warning: %s\n", qPrintable(w));
  const QString out = o.text("out");
  if (QFileInfo::exists(out))
    return fail(Step::fail(kDataError,
                           QStringLiteral("%1 exists; recordings are never overwritten").arg(out)));
  proto::EstimatorKind kind{};
  proto::estimatorFromName(o.text("estimator").toStdString(), kind);  // a choice of the table
  EstimatorModels models;
  if (Step s = estimatorModelsOf(file, models); !s.ok()) return fail(s);
  // The friction-aware fit (friction; current's hold band) and the armature's constants
  // (current) come from the model file (identify --friction-data); each option overrides its
  // value. Without the file's fit every option of the group is needed.
  const char* frictionOptions[] = {"dead-band", "friction-positive", "friction-negative"};
  const char* motorOptions[] = {"resistance", "inductance", "back-emf"};
  const bool needsFriction =
      kind == proto::EstimatorKind::kFriction || kind == proto::EstimatorKind::kCurrent;
  const bool needsMotor = kind == proto::EstimatorKind::kCurrent;
  const QString estimatorWord = o.text("estimator");
  const auto checkGroup = [&](const char* const* names, std::size_t count, bool needed,
                              bool inFile, const QString& what) -> QString {
    for (std::size_t i = 0; i < count; ++i) {
      if (needed && !inFile && !o.isSet(names[i]))
        return QStringLiteral("--estimator %1 needs --%2 (%3): %4 has none (identify "
                              "--friction-data fits it)")
            .arg(estimatorWord, names[i], what, o.text("model"));
      if (!needed && o.isSet(names[i]))
        return QStringLiteral("--%1 is not used by --estimator %2").arg(names[i], estimatorWord);
    }
    return {};
  };
  if (QString e = checkGroup(frictionOptions, 3, needsFriction, models.friction.has_value(),
                             "the friction-aware fit's");
      !e.isEmpty())
    return usage(e, "track");
  if (QString e = checkGroup(motorOptions, 3, needsMotor, models.motor.has_value(),
                             "the armature's constants");
      !e.isEmpty())
    return usage(e, "track");
  if (o.flag("friction-feed-forward") && !needsFriction)
    return usage(QStringLiteral("--friction-feed-forward needs --estimator friction or current"),
                 "track");
  // The plan from the file's models with the options' overrides, at the model's Ts to check it
  // before connecting, and again at the device's period when that differs.
  const auto planAt = [&](double ts) -> Step {
    if (Step s = estimatorModelsOf(file, models, ts); !s.ok()) return s;
    if (needsFriction && !models.friction) {
      // Levels typed in without the file's fit: its linear part is the model's.
      motorlab::ident::FrictionFit fit;
      fit.discrete = models.linear;
      models.friction = fit;
    }
    if (needsFriction) {
      auto& f = models.friction->friction;
      if (o.isSet("dead-band")) f.deadBand = o.number("dead-band");
      if (o.isSet("friction-positive")) f.levelPositive = o.number("friction-positive");
      if (o.isSet("friction-negative")) f.levelNegative = o.number("friction-negative");
    }
    if (needsMotor) {
      if (!models.motor) {
        models.motor = motorlab::ident::MotorFit{};
        models.motor->dead_band = models.friction->friction.deadBand;
      }
      auto& motor = *models.motor;
      if (o.isSet("resistance")) motor.resistance = o.number("resistance");
      if (o.isSet("inductance")) motor.inductance = o.number("inductance");
      if (o.isSet("back-emf")) motor.back_emf = o.number("back-emf");
      if (o.isSet("dead-band")) motor.dead_band = o.number("dead-band");
    }
    return configureEstimator(kind, models, plan, o.flag("friction-feed-forward"));
  };
  if (Step s = planAt(0); !s.ok()) return fail(s);
  std::unique_ptr<DeviceLink> link;
  if (Step s = connect(o, link); !s.ok()) return fail(s);
  // A model identified at another rate (its file is continuous) runs at the device's period.
  if (const double deviceTs = reportedControlPeriodS(link.get());
      deviceTs > 0 && std::abs(deviceTs - file.ts) > 1e-9 * deviceTs) {
    if (Step s = planAt(deviceTs); !s.ok()) return fail(s);
    progressLine(QStringLiteral("track: the model (Ts %1 s) discretised at the device's control "
                                "period, %2 s")
                     .arg(file.ts)
                     .arg(deviceTs));
  }
  if (Step s = armDevice(*link, o.flag("clear-fault"), progressLine); !s.ok()) return fail(s);
  std::vector<proto::Telemetry> samples;
  if (Step s = runTracking(*link, plan, out, progressLine, samples); !s.ok()) return fail(s);
  QJsonObject m = trackingMetrics(samples, plan.reference, plan.model.ts);
  QStringList text;
  for (auto it = m.begin(); it != m.end(); ++it)
    text << QStringLiteral("%1 %2").arg(it.key()).arg(it.value().toDouble(), 0, 'g', 4);
  const QStringList flagged = runWarnings(m);
  for (const QString& w : flagged) text << QStringLiteral("warning: %1").arg(w);
  if (!limits.isEmpty() || !flagged.isEmpty())
    m["warnings"] = QJsonArray::fromStringList(limits + flagged);
  emitResult(m, text.join("\n"));
  return kOk;
}

int cmdFlash(const ParsedOptions& o) {
  const QString toolName = o.text("tool");
  FlashRequest request;
  request.tool = toolName == "openocd"    ? FlashTool::kOpenOcd
                 : toolName == "dfu-util" ? FlashTool::kDfuUtil
                                          : FlashTool::kStFlash;
  request.image = o.text("image");
  request.verify = !o.flag("no-verify");
  // As the Firmware page does: a text file or a picture is not written to the board.
  if (QFileInfo::exists(request.image)) {
    if (const QString problem = firmwareImageProblem(request.image); !problem.isEmpty())
      return fail(Step::fail(kDataError, problem));
  }
  Flasher flasher;
  int lastPercent = -1;
  QObject::connect(&flasher, &Flasher::progress, &flasher, [&](int percent, const QString& stage) {
    if (percent / 10 != lastPercent / 10)
      progressLine(QStringLiteral("flash: %1 % %2").arg(percent).arg(stage));
    lastPercent = percent;
  });
  bool ok = false;
  QString message;
  QEventLoop loop;
  QObject::connect(&flasher, &Flasher::finished, &loop, [&](bool success, const QString& m) {
    ok = success;
    message = m;
    loop.quit();
  });
  if (!flasher.start(request)) {
    ok = false;
    message = flasher.errorString();
  } else {
    loop.exec();
  }
  const FlashError e = flasher.error();
  if (!ok) {
    // A file the user named is a data error; everything the tool or the board says is a device one.
    return fail(Step::fail(e == FlashError::kImageMissing ? kDataError : kDeviceError, message));
  }
  emitResult(QJsonObject{{"image", request.image}, {"tool", toolName}, {"message", message}},
             message);
  return kOk;
}

// replicate's text result: the numbers of report.md that answer the paper, as a table.
QString replicationSummary(const QJsonObject& metrics, const QString& report) {
  const QJsonObject id = metrics["identification"].toObject();
  const QJsonArray fe = id["fit_estimation_percent"].toArray(),
                   fv = id["fit_validation_percent"].toArray();
  const auto cell = [](const QJsonObject& run, const char* key, const char* unit, int decimals) {
    return run.contains(key)
               ? QStringLiteral("%1 %2").arg(run[key].toDouble(), 0, 'f', decimals).arg(unit)
               : QStringLiteral("-");
  };
  QString text = QStringLiteral("paper replication on %1 (%2 schedule)\n\n")
                     .arg(metrics["device"].toString(), metrics["schedule"].toString());
  text += QStringLiteral(
              "identification, order %1: fit position %2 % / %3 %, speed %4 % / %5 % "
              "(estimation / validation run)\n\n")
              .arg(id["order"].toInt())
              .arg(fe[0].toDouble(), 0, 'f', 2)
              .arg(fv[0].toDouble(), 0, 'f', 2)
              .arg(fe[1].toDouble(), 0, 'f', 2)
              .arg(fv[1].toDouble(), 0, 'f', 2);
  text += QStringLiteral("%1 %2 %3 %4 %5 %6\n")
              .arg("run", -24)
              .arg("final error", -12)
              .arg("overshoot", -10)
              .arg("settling", -9)
              .arg("RMS error", -10)
              .arg("estimate drift");
  const QJsonObject tracking = metrics["tracking"].toObject();
  for (auto it = tracking.begin(); it != tracking.end(); ++it) {
    const QJsonObject r = it.value().toObject();
    text += QStringLiteral("%1 %2 %3 %4 %5 %6\n")
                .arg(it.key(), -24)
                .arg(cell(r, "final_error_m", "m", 3), -12)
                .arg(cell(r, "overshoot_percent", "%", 1), -10)
                .arg(cell(r, "settling_time_s", "s", 2), -9)
                .arg(cell(r, "rms_error_m", "m", 3), -10)
                .arg(cell(r, "estimate_drift_m", "m", 3));
  }
  // The estimator comparison, one row each (report.md has the bounds beside them).
  const QJsonObject estimators = metrics["estimators"].toObject();
  if (!estimators.isEmpty()) {
    text += QStringLiteral("\n%1 %2 %3 %4 %5\n")
                .arg("estimator", -12)
                .arg("worst step error", -17)
                .arg("sine RMS", -9)
                .arg("estimate RMS", -13)
                .arg("drift");
    const auto row = [&](const QString& name, const QJsonObject& e) {
      double worst = 0;
      const QJsonObject steps = e["step_final_error_m"].toObject();
      for (auto it = steps.begin(); it != steps.end(); ++it)
        worst = std::max(worst, std::abs(it.value().toDouble()));
      text += QStringLiteral("%1 %2 %3 %4 %5\n")
                  .arg(name, -12)
                  .arg(QStringLiteral("%1 m").arg(worst, 0, 'f', 4), -17)
                  .arg(QStringLiteral("%1 m").arg(e["sine_preview_rms_m"].toDouble(), 0, 'f', 3), -9)
                  .arg(QStringLiteral("%1 m").arg(e["sine_estimate_rms_m"].toDouble(), 0, 'f', 4), -13)
                  .arg(QStringLiteral("%1 m/min").arg(e["drift_m_per_min"].toDouble(), 0, 'g', 3));
    };
    for (const proto::EstimatorName& n : proto::kEstimatorNames) {
      const QString name = QString::fromLatin1(n.name);
      if (!estimators.contains(name)) continue;
      row(name, estimators[name].toObject());
      if (const QJsonObject mm = estimators[name].toObject()["mismatch"].toObject(); !mm.isEmpty())
        row(name + ", mismatch", mm);
    }
  }
  return text + QStringLiteral("\nreport: %1").arg(report);
}

int cmdReplicate(const ParsedOptions& o) {
  ReplicateOptions options;
  const QString schedule = o.text("schedule");
  options.schedule = schedule == "paper"   ? ReplicateOptions::Schedule::kPaper
                     : schedule == "short" ? ReplicateOptions::Schedule::kShort
                                           : ReplicateOptions::Schedule::kAuto;
  options.renderFigure = &motorlab::report::savePng;
  options.clearFault = o.flag("clear-fault");
  proto::estimatorFromName(o.text("estimator").toStdString(), options.paperEstimator);
  if (Step s = parseEstimatorList(o.text("estimators"), options.estimators); !s.ok())
    return usage("--estimators: " + s.message, "replicate");
  // "all": every one this device takes; a list names what must run.
  options.skipRefusedEstimators = o.text("estimators").trimmed() == "all";
  options.frictionFeedForward = o.flag("friction-feed-forward");
  if (o.isSet("plant")) {
    motorlab::plant::PlantParams<double> rig;
    if (Step s = loadRig(o.text("plant"), rig); !s.ok()) return fail(s);
    options.rig = rig;
  }
  QJsonObject metrics;
  if (Step s = replicate(o.text("device"), o.text("out"), options, progressLine, metrics); !s.ok())
    return fail(s);
  emitResult(metrics,
             replicationSummary(
                 metrics, QFileInfo(QDir(o.text("out")).filePath("report.md")).absoluteFilePath()));
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  QStringList args;
  for (int i = 1; i < argc; ++i) args << QString::fromLocal8Bit(argv[i]);

  // Options before the command word are the program's own: --json and --help.
  qsizetype at = 0;
  for (; at < args.size() && args[at].startsWith(QLatin1Char('-')); ++at) {
    if (args[at] == "--json") {
      gJson = true;
    } else if (args[at] == "--help" || args[at] == "-h") {
      std::fputs(qPrintable(programHelp()), stdout);
      return kOk;
    } else {
      return usage(QStringLiteral("unknown option '%1' before the command").arg(args[at]));
    }
  }
  if (at == args.size()) return usage(QStringLiteral("no command given"));
  const QString name = args[at];
  const auto command = std::find_if(commands().begin(), commands().end(),
                                    [&](const Command& c) { return c.spec.name == name; });
  if (command == commands().end()) return usage(QStringLiteral("unknown command '%1'").arg(name));

  const ParseResult parsed = motorlab::app::cli::parseCommand(command->spec, args.mid(at + 1));
  switch (parsed.status) {
    case ParseResult::Status::kHelp:
      std::fputs(qPrintable(motorlab::app::cli::helpText(kProgram, command->spec)), stdout);
      return kOk;
    case ParseResult::Status::kError:
      return usage(parsed.error, name);
    case ParseResult::Status::kInternal:
      std::fprintf(stderr, "%s: internal error: %s\n", kProgram, qPrintable(parsed.error));
      return kInternal;
    case ParseResult::Status::kOk:
      break;
  }
  gJson = gJson || parsed.options.flag("json");
  // Only replicate draws (QCustomPlot needs a QApplication); the rest stay console-only.
  const auto app = command->draws ? motorlab::report::makeApplication(argc, argv)
                                  : std::make_unique<QCoreApplication>(argc, argv);
  return command->run(parsed.options);
}
