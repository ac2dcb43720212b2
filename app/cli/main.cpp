// motorlab-cli: every step of the workflow as a command, over the same app/ code as the GUI.
//
//   motorlab-cli [--json] info       --device DEV
//   motorlab-cli [--json] experiment --device DEV --out FILE.csv [--seed N] [--duration S]
//                                    [--amplitude PCT] [--min-amplitude PCT]
//   motorlab-cli [--json] identify   --data FILE.csv --out MODEL.json [--order N] [--smooth HZ]
//   motorlab-cli [--json] validate   --model MODEL.json --data FILE.csv [--min-fit PCT]
//   motorlab-cli [--json] design     --model MODEL.json [--out CTRL.json] [MPC]
//   motorlab-cli [--json] simulate   --model MODEL.json [REF] [MPC]   closed loop on the model
//   motorlab-cli [--json] track      --device DEV --model MODEL.json --out FILE.csv [REF] [MPC]
//                                    [--estimator sensorless|kalman]
//     MPC: [--np 30] [--nc 4] [--r 0.1] [--weight-position 1] [--weight-speed 0]
//          [--umin -100] [--umax 100] [--du 100]          (the paper's Table 1 by default)
//     REF: [--reference step|sine] [--amplitude M] [--period S] [--duration S] [--preview]
//   motorlab-cli [--json] replicate  --out DIR [--device DEV] [--schedule auto|paper|short]
//                                    (figures/*.png and their data, metrics.json, report.md)
//   motorlab-cli [--json] flash      --image FILE [--tool st-flash|openocd|dfu-util] [--no-verify]
//
// DEV is sim (the simulated device, 50x real time), sim:SCALE, qemu (the firmware image in
// QEMU, real time; the image from MOTORLAB_QEMU_IMAGE or the build), qemu:IMAGE, or a serial
// port path. A device latched by an earlier stop or fault refuses to move: info, experiment,
// track and replicate say so and fail (69) unless --clear-fault asks them to clear it.
// Progress goes to stderr; results to stdout (JSON with --json). Exit codes: 0 ok, 1 a check
// failed, 64 usage, 65 bad data or file, 69 device error, 70 internal error.
#include <QCoreApplication>
#include <QEventLoop>
#include <QFile>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QStringList>
#include <cstdio>

#include "app/flash/flasher.hpp"
#include "app/workflow/workflow.hpp"
#include "core/protocol/core_config.hpp"
#include "ui/report/figures.hpp"

using namespace motorlab::app;
using namespace motorlab::app::workflow;
namespace proto = motorlab::protocol;

namespace {

struct Args {
  QString command;
  QHash<QString, QString> options;
  QSet<QString> flags;
  bool json = false;

  QString value(const QString& key, const QString& fallback = {}) const { return options.value(key, fallback); }
};

const QSet<QString> kFlags{"json", "preview", "help", "no-verify", "clear-fault"};
const QHash<QString, QStringList> kCommandOptions{
    {"info", {"device", "clear-fault"}},
    {"experiment", {"device", "out", "seed", "duration", "amplitude", "min-amplitude", "clear-fault"}},
    {"identify", {"data", "out", "order", "smooth"}},
    {"validate", {"model", "data", "min-fit"}},
    {"design", {"model", "out", "np", "nc", "r", "weight-position", "weight-speed", "umin", "umax", "du"}},
    {"simulate", {"model", "reference", "amplitude", "period", "duration", "preview", "np", "nc", "r", "weight-position", "weight-speed", "umin", "umax", "du"}},
    {"track", {"device", "model", "out", "reference", "amplitude", "period", "duration", "preview", "estimator", "np", "nc", "r", "weight-position", "weight-speed", "umin", "umax", "du", "clear-fault"}},
    {"replicate", {"out", "device", "schedule", "clear-fault"}},
    {"flash", {"image", "tool", "no-verify"}},
};

void print(const QString& s) { std::fprintf(stdout, "%s\n", qPrintable(s)); }
void progressLine(const QString& s) { std::fprintf(stderr, "%s\n", qPrintable(s)); }

int usage(const QString& why) {
  std::fprintf(stderr, "motorlab-cli: %s\n", qPrintable(why));
  std::fprintf(stderr,
               "usage: motorlab-cli [--json] COMMAND [OPTIONS]\n"
               "commands: info, experiment, identify, validate, design, simulate, track, replicate, flash\n"
               "see the comment at the top of app/cli/main.cpp or README.md for the options\n");
  return kUsage;
}

int fail(const Step& s) {
  std::fprintf(stderr, "motorlab-cli: %s\n", qPrintable(s.message));
  return s.exit;
}

bool parse(const QStringList& argv, Args& a, QString& error) {
  for (int i = 1; i < argv.size(); ++i) {
    const QString& arg = argv[i];
    if (arg.startsWith("--")) {
      const QString key = arg.mid(2);
      if (kFlags.contains(key)) {
        a.flags.insert(key);
        if (key == "json") a.json = true;
        continue;
      }
      if (i + 1 >= argv.size()) {
        error = QStringLiteral("--%1 needs a value").arg(key);
        return false;
      }
      a.options.insert(key, argv[++i]);
    } else if (a.command.isEmpty()) {
      a.command = arg;
    } else {
      error = QStringLiteral("unexpected argument '%1'").arg(arg);
      return false;
    }
  }
  if (a.command.isEmpty()) {
    error = QStringLiteral("no command given");
    return false;
  }
  if (!kCommandOptions.contains(a.command)) {
    error = QStringLiteral("unknown command '%1'").arg(a.command);
    return false;
  }
  const QStringList allowed = kCommandOptions.value(a.command);
  for (auto it = a.options.cbegin(); it != a.options.cend(); ++it) {
    if (!allowed.contains(it.key())) {
      error = QStringLiteral("%1 does not take --%2").arg(a.command, it.key());
      return false;
    }
  }
  for (const QString& f : a.flags) {
    if (f != "json" && !allowed.contains(f)) {
      error = QStringLiteral("%1 does not take --%2").arg(a.command, f);
      return false;
    }
  }
  return true;
}

// A number option within [lo, hi]; a clear usage error otherwise.
bool number(const Args& a, const QString& key, double fallback, double lo, double hi, double& out, QString& error) {
  if (!a.options.contains(key)) {
    out = fallback;
    return true;
  }
  bool ok = false;
  out = a.options.value(key).toDouble(&ok);
  if (!ok || !(out >= lo && out <= hi)) {
    error = QStringLiteral("--%1 must be a number in [%2, %3], got '%4'").arg(key).arg(lo).arg(hi).arg(a.options.value(key));
    return false;
  }
  return true;
}

bool required(const Args& a, const QStringList& keys, QString& error) {
  for (const QString& k : keys) {
    if (!a.options.contains(k)) {
      error = QStringLiteral("%1 needs --%2").arg(a.command, k);
      return false;
    }
  }
  return true;
}

void emitResult(const Args& a, const QJsonObject& result, const QString& text) {
  if (a.json) {
    print(QString::fromUtf8(QJsonDocument(result).toJson(QJsonDocument::Compact)));
  } else {
    print(text);
  }
}

QJsonArray toJson(const Eigen::VectorXd& v) {
  QJsonArray arr;
  for (Eigen::Index i = 0; i < v.size(); ++i) arr.append(v[i]);
  return arr;
}

// The MPC settings of design, simulate and track; Table 1 by default. The ranges are the
// device's own check (protocol::check with its limits), reported under the option's name.
bool mpcOptions(const Args& a, proto::SetMpc& m, QString& error) {
  double np = 30, nc = 4, r = 0.1, wp = 1, ws = 0, umin = -100, umax = 100, du = 100;
  if (!number(a, "np", 30, 0, 255, np, error) || !number(a, "nc", 4, 0, 255, nc, error) ||
      !number(a, "r", 0.1, -1e30, 1e30, r, error) || !number(a, "weight-position", 1, -1e30, 1e30, wp, error) ||
      !number(a, "weight-speed", 0, -1e30, 1e30, ws, error) || !number(a, "umin", -100, -1e30, 1e30, umin, error) ||
      !number(a, "umax", 100, -1e30, 1e30, umax, error) || !number(a, "du", 100, -1e30, 1e30, du, error)) {
    return false;
  }
  m.np = static_cast<std::uint8_t>(np);
  m.nc = static_cast<std::uint8_t>(nc);
  m.rWeight = static_cast<float>(r);
  m.outputWeight = {static_cast<float>(wp), static_cast<float>(ws)};
  m.uMin = static_cast<float>(umin);
  m.uMax = static_cast<float>(umax);
  m.duMin = static_cast<float>(-du);
  m.duMax = static_cast<float>(du);
  if (a.flags.contains("preview")) m.flags |= proto::SetMpc::kFlagReferencePreview;
  if (const proto::FieldError e = proto::check(m, proto::kDeviceLimits); !e.ok()) {
    const QHash<proto::Field, QString> option{
        {proto::Field::kNp, "--np"},       {proto::Field::kNc, "--nc"},
        {proto::Field::kRWeight, "--r"},   {proto::Field::kOutputWeight, "--weight-position/--weight-speed"},
        {proto::Field::kUMin, "--umin"},   {proto::Field::kUMax, "--umax"},
        {proto::Field::kDuMin, "--du"},    {proto::Field::kDuMax, "--du"}};
    error = QStringLiteral("%1: %2").arg(option.value(e.field, QStringLiteral("MPC")), fieldErrorText(e));
    return false;
  }
  return true;
}

bool referenceOptions(const Args& a, proto::SetReference& ref, double& duration, QString& error) {
  const QString kind = a.value("reference", "step");
  if (kind != "step" && kind != "sine") {
    error = QStringLiteral("--reference must be step or sine, got '%1'").arg(kind);
    return false;
  }
  double amplitude = 2, period = 10;
  if (!number(a, "amplitude", 2, -100, 100, amplitude, error) || !number(a, "period", 10, 0.1, 3600, period, error) ||
      !number(a, "duration", 15, 0.02, 3600, duration, error)) {
    return false;
  }
  ref.kind = kind == "step" ? proto::ReferenceKind::kStep : proto::ReferenceKind::kSine;
  ref.amplitude = static_cast<float>(amplitude);
  ref.period = static_cast<float>(period);
  return true;
}

Step loadDiscreteModel(const QString& path, motorlab::model::StateSpaceXd& d) {
  const auto model = motorlab::ident::readModelJson(path.toStdString());
  if (!model.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(path, QString::fromStdString(model.error().message)));
  const auto discrete = model.value().discrete();
  if (!discrete.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(path, QString::fromStdString(discrete.error().message)));
  d = discrete.value();
  return {};
}

int cmdDesign(const Args& a) {
  QString error;
  proto::SetMpc m;
  if (!required(a, {"model"}, error) || !mpcOptions(a, m, error)) return usage(error);
  motorlab::model::StateSpaceXd d;
  if (Step s = loadDiscreteModel(a.value("model"), d); !s.ok()) return fail(s);
  QJsonObject gains;
  if (Step s = designController(d, m, gains); !s.ok()) return fail(s);
  if (a.options.contains("out")) {
    QFile f(a.value("out"));
    if (!f.open(QIODevice::WriteOnly | QIODevice::Truncate)) return fail(Step::fail(kDataError, QStringLiteral("cannot write %1").arg(a.value("out"))));
    f.write(QJsonDocument(gains).toJson());
  }
  QStringList ky, kmpc;
  for (const auto& v : gains["Ky"].toArray()) ky << QString::number(v.toDouble(), 'g', 5);
  for (const auto& v : gains["Kmpc"].toArray()) kmpc << QString::number(v.toDouble(), 'g', 5);
  emitResult(a, gains, QStringLiteral("Np %1 Nc %2 R %3\nKy   = [%4]\nKmpc = [%5]").arg(m.np).arg(m.nc).arg(m.rWeight).arg(ky.join(", "), kmpc.join(", ")));
  return kOk;
}

int cmdSimulate(const Args& a) {
  QString error;
  proto::SetMpc m;
  proto::SetReference ref;
  double duration = 15;
  if (!required(a, {"model"}, error) || !mpcOptions(a, m, error) || !referenceOptions(a, ref, duration, error)) return usage(error);
  motorlab::model::StateSpaceXd d;
  if (Step s = loadDiscreteModel(a.value("model"), d); !s.ok()) return fail(s);
  QJsonObject metrics;
  if (Step s = simulateOnModel(d, m, ref, duration, metrics); !s.ok()) return fail(s);
  QStringList text;
  for (auto it = metrics.begin(); it != metrics.end(); ++it) text << QStringLiteral("%1 %2").arg(it.key()).arg(it.value().toDouble(), 0, 'g', 4);
  emitResult(a, metrics, text.join("\n"));
  return kOk;
}

int cmdInfo(const Args& a) {
  QString error;
  if (!required(a, {"device"}, error)) return usage(error);
  std::unique_ptr<DeviceLink> link;
  if (Step s = connectDevice(a.value("device"), link); !s.ok()) return fail(s);
  const proto::FaultCode latch = link->deviceLatch();
  if (latch != proto::FaultCode::kNone && a.flags.contains("clear-fault")) {
    if (Step s = armDevice(*link, true, progressLine); !s.ok()) return fail(s);
  } else if (latch != proto::FaultCode::kNone) {
    progressLine(armDevice(*link, false, progressLine).message);  // says so; info still answers
  }
  const proto::HelloAck& h = link->deviceInfo();
  const QString hash = QString::fromLatin1(h.gitHash.data(), static_cast<qsizetype>(qstrnlen(h.gitHash.data(), h.gitHash.size())));
  QJsonObject r{{"protocol", h.protocolVersion},
                {"firmware", QStringLiteral("%1.%2.%3").arg(h.fwMajor).arg(h.fwMinor).arg(h.fwPatch)},
                {"git", hash},
                {"board", static_cast<int>(h.board)},
                {"max_nx", h.maxNx},
                {"max_np", h.maxNp},
                {"max_nc", h.maxNc},
                {"control_period_us", static_cast<double>(h.controlPeriodUs)},
                {"latched", latch == proto::FaultCode::kNone || a.flags.contains("clear-fault")
                                ? QJsonValue() : QJsonValue(QString::fromLatin1(proto::faultName(latch)))}};
  emitResult(a, r, QStringLiteral("device: %1, firmware %2 (%3), protocol %4, limits nx<=%5 Np<=%6 Nc<=%7, Ts %8 us")
                       .arg(link->description(), r["firmware"].toString(), hash).arg(h.protocolVersion)
                       .arg(h.maxNx).arg(h.maxNp).arg(h.maxNc).arg(h.controlPeriodUs));
  return kOk;
}

int cmdExperiment(const Args& a) {
  QString error;
  if (!required(a, {"device", "out"}, error)) return usage(error);
  proto::StartExcitation ex;
  double seed = 1, duration = 60, amplitude = 60, minAmplitude = 15;
  if (!number(a, "seed", 1, 0, 4294967295.0, seed, error) || !number(a, "duration", 60, 0.02, 3600, duration, error) ||
      !number(a, "amplitude", 60, 1, 100, amplitude, error) || !number(a, "min-amplitude", 15, 0, 100, minAmplitude, error)) {
    return usage(error);
  }
  if (minAmplitude > amplitude) return usage("--min-amplitude must not exceed --amplitude");
  ex.seed = static_cast<std::uint32_t>(seed);
  ex.duration = static_cast<float>(duration);
  ex.amplitude = static_cast<float>(amplitude);
  ex.minAmplitude = static_cast<float>(minAmplitude);
  if (QFileInfo::exists(a.value("out"))) return fail(Step::fail(kDataError, QStringLiteral("%1 exists; recordings are never overwritten").arg(a.value("out"))));
  std::unique_ptr<DeviceLink> link;
  if (Step s = connectDevice(a.value("device"), link); !s.ok()) return fail(s);
  if (Step s = armDevice(*link, a.flags.contains("clear-fault"), progressLine); !s.ok()) return fail(s);
  if (Step s = runExperiment(*link, ex, a.value("out"), progressLine); !s.ok()) return fail(s);
  emitResult(a, QJsonObject{{"recording", a.value("out")}, {"seed", seed}, {"duration_s", duration}},
             QStringLiteral("recorded %1 s of random PWM (seed %2) to %3").arg(duration).arg(seed).arg(a.value("out")));
  return kOk;
}

int cmdIdentify(const Args& a) {
  QString error;
  if (!required(a, {"data", "out"}, error)) return usage(error);
  double order = 4, smooth = 8;
  if (!number(a, "order", 4, 1, 8, order, error) || !number(a, "smooth", 8, 0, 1000, smooth, error)) return usage(error);
  IdentifySettings s;
  s.order = static_cast<int>(order);
  s.smoothHz = smooth;
  motorlab::ident::ModelFile model;
  if (Step st = identifyModel(a.value("data"), s, model, progressLine); !st.ok()) return fail(st);
  if (const auto e = motorlab::ident::writeModelJson(model, a.value("out").toStdString()); e.code != motorlab::ErrorCode::kOk) {
    return fail(Step::fail(kDataError, QString::fromStdString(e.message)));
  }
  emitResult(a, QJsonObject{{"model", a.value("out")}, {"order", s.order}, {"fit_estimation_percent", toJson(model.fit_estimation)}},
             QStringLiteral("order-%1 model written to %2; fit on the estimation data: %3 %")
                 .arg(s.order).arg(a.value("out")).arg(model.fit_estimation.size() > 0 ? model.fit_estimation[0] : 0.0, 0, 'f', 2));
  return kOk;
}

int cmdValidate(const Args& a) {
  QString error;
  if (!required(a, {"model", "data"}, error)) return usage(error);
  double minFit = -1e9;
  if (!number(a, "min-fit", -1e9, -1e9, 100, minFit, error)) return usage(error);
  const auto model = motorlab::ident::readModelJson(a.value("model").toStdString());
  if (!model.ok()) return fail(Step::fail(kDataError, QStringLiteral("%1: %2").arg(a.value("model"), QString::fromStdString(model.error().message))));
  Eigen::VectorXd fit;
  bool diverged = false;
  if (Step s = validateModel(model.value(), a.value("data"), fit, diverged); !s.ok()) return fail(s);
  QStringList parts;
  bool pass = !diverged;
  for (Eigen::Index i = 0; i < fit.size(); ++i) {
    const QString name = i < static_cast<Eigen::Index>(model.value().outputs.size()) ? QString::fromStdString(model.value().outputs[static_cast<std::size_t>(i)].name) : QString::number(i);
    parts << QStringLiteral("%1 %2 %").arg(name).arg(fit[i], 0, 'f', 2);
    pass = pass && fit[i] >= minFit;
  }
  emitResult(a, QJsonObject{{"fit_percent", toJson(fit)}, {"diverged", diverged}, {"pass", pass}},
             QStringLiteral("simulation fit: %1%2").arg(parts.join(", "), diverged ? " (the simulation diverged)" : ""));
  return pass ? kOk : kCheckFailed;
}

int cmdTrack(const Args& a) {
  QString error;
  if (!required(a, {"device", "model", "out"}, error)) return usage(error);
  const QString estimator = a.value("estimator", "sensorless");
  if (estimator != "sensorless" && estimator != "kalman") return usage(QStringLiteral("--estimator must be sensorless or kalman, got '%1'").arg(estimator));
  TrackPlan plan;
  if (!mpcOptions(a, plan.mpc, error) || !referenceOptions(a, plan.reference, plan.duration, error)) return usage(error);
  if (Step s = loadDiscreteModel(a.value("model"), plan.model); !s.ok()) return fail(s);
  if (QFileInfo::exists(a.value("out"))) return fail(Step::fail(kDataError, QStringLiteral("%1 exists; recordings are never overwritten").arg(a.value("out"))));
  plan.estimator.kind = estimator == "kalman" ? proto::EstimatorKind::kKalman : proto::EstimatorKind::kSensorless;
  std::unique_ptr<DeviceLink> link;
  if (Step s = connectDevice(a.value("device"), link); !s.ok()) return fail(s);
  if (Step s = armDevice(*link, a.flags.contains("clear-fault"), progressLine); !s.ok()) return fail(s);
  std::vector<proto::Telemetry> samples;
  if (Step s = runTracking(*link, plan, a.value("out"), progressLine, samples); !s.ok()) return fail(s);
  const QJsonObject m = trackingMetrics(samples, plan.reference);
  QStringList text;
  for (auto it = m.begin(); it != m.end(); ++it) text << QStringLiteral("%1 %2").arg(it.key()).arg(it.value().toDouble(), 0, 'g', 4);
  emitResult(a, m, text.join("\n"));
  return kOk;
}

int cmdFlash(const Args& a) {
  QString error;
  if (!required(a, {"image"}, error)) return usage(error);
  const QString toolName = a.value("tool", "st-flash");
  FlashRequest request;
  if (toolName == "st-flash") {
    request.tool = FlashTool::kStFlash;
  } else if (toolName == "openocd") {
    request.tool = FlashTool::kOpenOcd;
  } else if (toolName == "dfu-util") {
    request.tool = FlashTool::kDfuUtil;
  } else {
    return usage(QStringLiteral("--tool must be st-flash, openocd or dfu-util, got '%1'").arg(toolName));
  }
  request.image = a.value("image");
  request.verify = !a.flags.contains("no-verify");
  Flasher flasher;
  int lastPercent = -1;
  QObject::connect(&flasher, &Flasher::progress, &flasher, [&](int percent, const QString& stage) {
    if (percent / 10 != lastPercent / 10) progressLine(QStringLiteral("flash: %1 % %2").arg(percent).arg(stage));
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
  emitResult(a, QJsonObject{{"image", request.image}, {"tool", toolName}, {"message", message}}, message);
  return kOk;
}

int cmdReplicate(const Args& a) {
  QString error;
  if (!required(a, {"out"}, error)) return usage(error);
  ReplicateOptions options;
  const QString schedule = a.value("schedule", "auto");
  if (schedule == "paper") {
    options.schedule = ReplicateOptions::Schedule::kPaper;
  } else if (schedule == "short") {
    options.schedule = ReplicateOptions::Schedule::kShort;
  } else if (schedule != "auto") {
    return usage(QStringLiteral("--schedule must be auto, paper or short, got '%1'").arg(schedule));
  }
  options.renderFigure = &motorlab::report::savePng;
  options.clearFault = a.flags.contains("clear-fault");
  QJsonObject metrics;
  if (Step s = replicate(a.value("device", "sim"), a.value("out"), options, progressLine, metrics); !s.ok()) return fail(s);
  emitResult(a, metrics, QString::fromUtf8(QJsonDocument(metrics).toJson(QJsonDocument::Indented)).trimmed());
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  QStringList argList;
  for (int i = 0; i < argc; ++i) argList << QString::fromLocal8Bit(argv[i]);
  Args a;
  QString error;
  if (!parse(argList, a, error)) return usage(error);
  // Only replicate draws (QCustomPlot needs a QApplication); the rest stay console-only.
  const auto app = a.command == "replicate" ? motorlab::report::makeApplication(argc, argv)
                                            : std::make_unique<QCoreApplication>(argc, argv);
  if (a.command == "info") return cmdInfo(a);
  if (a.command == "experiment") return cmdExperiment(a);
  if (a.command == "identify") return cmdIdentify(a);
  if (a.command == "validate") return cmdValidate(a);
  if (a.command == "design") return cmdDesign(a);
  if (a.command == "simulate") return cmdSimulate(a);
  if (a.command == "track") return cmdTrack(a);
  if (a.command == "replicate") return cmdReplicate(a);
  if (a.command == "flash") return cmdFlash(a);
  return usage(QStringLiteral("unknown command '%1'").arg(a.command));
}
