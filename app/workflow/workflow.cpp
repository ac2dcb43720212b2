#include "app/workflow/workflow.hpp"

#include <QDir>
#include <QElapsedTimer>
#include <QEventLoop>
#include <QFile>
#include <QJsonArray>
#include <QTimer>
#include <cmath>
#include <map>

#include "app/files/metrics_file.hpp"
#include "app/link/qemu_link.hpp"
#include "app/link/rig_sync.hpp"
#include "app/link/serial_link.hpp"
#include "app/link/sim_link.hpp"
#include "app/workflow/csv_columns.hpp"
#include "app/workflow/recordings.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "core/model/analysis.hpp"
#include "core/mpc/closed_loop.hpp"
#include "core/plant/preset_json.hpp"
#include "core/protocol/core_config.hpp"
#include "core/protocol/estimator_names.hpp"
#include "core/protocol/model_frame.hpp"
#include "core/signal/metrics.hpp"
#include "core/sim/rig.hpp"

namespace motorlab::app::workflow {

namespace {

// Waits for a RunRecorder to finish, at most timeoutMs of wall time.
Step waitForRun(RunRecorder& run, int timeoutMs, RunOutcome& outcome) {
  QEventLoop loop;
  bool done = false;
  QObject::connect(&run, &RunRecorder::finished, &loop, [&](const RunOutcome& o) {
    outcome = o;
    done = true;
    loop.quit();
  });
  QTimer::singleShot(timeoutMs, &loop, &QEventLoop::quit);
  loop.exec();
  if (!done) {
    run.abort();
    return Step::fail(kDeviceError, QStringLiteral("the device did not finish the run in %1 s").arg(timeoutMs / 1000));
  }
  if (outcome.status != RunOutcome::Status::kCompleted) {
    return Step::fail(kDeviceError, QStringLiteral("%1 (%2 rows kept in %3)").arg(outcome.message).arg(outcome.rows).arg(outcome.path));
  }
  return {};
}

double timeScaleOf(const DeviceLink& link) {
  const auto* sim = qobject_cast<const SimLink*>(&link);
  return sim != nullptr ? sim->timeScale() : 1.0;
}

// Waits until the idle device reports the wheel at rest (|speed| < 1 mm/s for 10 samples), at
// most maxDeviceS of device time, so every run starts from rest whatever the host's pace
// between runs (a real-time device gets less idle time between commands than a fast
// simulation). False if the wheel still moves then (the run starts anyway).
bool waitForRest(DeviceLink& link, double maxDeviceS) {
  QEventLoop loop;
  int still = 0;
  bool rest = false;
  const auto c = QObject::connect(&link, &DeviceLink::telemetryReceived, &loop, [&](const protocol::Telemetry& t) {
    still = t.mode == protocol::Mode::kIdle && std::abs(t.measuredSpeed) < 1e-3f ? still + 1 : 0;
    if (still >= 10) {
      rest = true;
      loop.quit();
    }
  });
  QTimer::singleShot(static_cast<int>(maxDeviceS * 1000.0 / timeScaleOf(link)), &loop, &QEventLoop::quit);
  loop.exec();
  QObject::disconnect(c);
  return rest;
}

QJsonArray toJson(const Eigen::VectorXd& v) {
  QJsonArray a;
  for (Eigen::Index i = 0; i < v.size(); ++i) a.append(v[i]);
  return a;
}

}  // namespace

Step loadRig(const QString& presetPath, plant::PlantParams<double>& rig) {
  const auto preset = plant::loadPreset(presetPath.toStdString());
  if (!preset.ok()) return Step::fail(kDataError, QString::fromStdString(preset.error().message));
  rig = preset.value().params;
  return {};
}

Step connectDevice(const QString& spec, std::unique_ptr<DeviceLink>& link, int timeoutMs,
                   const plant::PlantParams<double>* rig, const protocol::SetRig* told) {
  const bool simulated = spec == "sim" || spec.startsWith("sim:");
  if (rig != nullptr && !simulated) {
    return Step::fail(kUsage, QStringLiteral("a plant preset (--plant) is for the simulated device (sim, sim:SCALE); '%1' drives its own motor").arg(spec));
  }
  if (simulated) {
    auto sim = std::make_unique<SimLink>();
    if (rig != nullptr) sim->setPlantParams(*rig);
    double scale = 50.0;
    if (spec.startsWith("sim:")) {
      bool ok = false;
      scale = spec.mid(4).toDouble(&ok);
      if (!ok || !(scale > 0) || scale > 200) return Step::fail(kUsage, QStringLiteral("--device sim:SCALE needs a time scale in (0, 200], got '%1'").arg(spec.mid(4)));
    }
    sim->setTimeScale(scale);  // its silence is counted in device time: stalls are not losses
    link = std::move(sim);
  } else if (spec == "qemu" || spec.startsWith("qemu:")) {
    auto qemu = std::make_unique<QemuLink>();
    if (spec.startsWith("qemu:")) {
      if (spec.size() == 5) return Step::fail(kUsage, QStringLiteral("--device qemu:IMAGE needs an image path after 'qemu:'"));
      qemu->setImagePath(spec.mid(5));
    }
    // QEMU's pty notices the client about once a second and drops output until then; HELLO is
    // repeated each second, so allow a couple of repeats.
    timeoutMs = std::max(timeoutMs, 5000);
    link = std::move(qemu);
  } else if (spec.isEmpty()) {
    return Step::fail(kUsage, QStringLiteral("--device needs sim, sim:SCALE, qemu, qemu:IMAGE or a serial port path"));
  } else {
    auto serial = std::make_unique<SerialLink>();
    serial->setPortName(spec);
    serial->setAutoReconnect(false);
    link = std::move(serial);
  }
  if (!link->open()) return Step::fail(kDeviceError, link->errorString());
  QEventLoop loop;
  QObject::connect(link.get(), &DeviceLink::helloReceived, &loop, &QEventLoop::quit);
  QTimer::singleShot(timeoutMs, &loop, &QEventLoop::quit);
  loop.exec();
  if (!link->hasDeviceInfo()) {
    // A link that failed on the way (QEMU died) says why; the timeout alone says nothing.
    const QString why = link->errorString().isEmpty() ? QString() : QStringLiteral(": ") + link->errorString();
    const QString what = link->description();
    link->close();
    return Step::fail(kDeviceError, QStringLiteral("%1 did not answer HELLO within %2 ms%3").arg(what).arg(timeoutMs).arg(why));
  }
  // The device measures with the rig: the one given, or the simulated plant's (sent as to any
  // board, though the simulated device starts with it).
  const auto* sim = qobject_cast<const SimLink*>(link.get());
  const std::optional<protocol::SetRig> wanted = told != nullptr ? std::optional(*told)
                                                 : sim != nullptr
                                                     ? std::optional(rigOf(sim->plantParams()))
                                                     : std::nullopt;
  if (QString error; wanted && !applyRig(*link, *wanted, timeoutMs, error)) {
    link->close();
    return Step::fail(kDeviceError, error);
  }
  return {};
}

Step armDevice(DeviceLink& link, bool clearFault, const Progress& progress) {
  const protocol::FaultCode latch = link.deviceLatch();
  if (latch == protocol::FaultCode::kNone) return {};
  const QString cause = QString::fromLatin1(protocol::faultName(latch));
  if (!clearFault) {
    return Step::fail(
        kDeviceError,
        QStringLiteral("the device is latched after %1 (an earlier stop or fault): it "
                       "refuses to move until cleared; run again with --clear-fault "
                       "once the cause has gone")
            .arg(cause));
  }
  // The wheel may still coast: CLEAR_FAULT is refused until it is at rest, so it is repeated.
  QElapsedTimer clock;
  clock.start();
  QString refused;
  while (clock.elapsed() < 5000) {
    const int seq = link.send(protocol::ClearFault{});
    if (seq < 0) return Step::fail(kDeviceError, link.errorString());
    bool answered = false, acked = false;
    QEventLoop loop;
    const auto ack =
        QObject::connect(&link, &DeviceLink::ackReceived, &loop, [&](quint8 s, quint8) {
          if (static_cast<int>(s) != seq) return;
          answered = acked = true;
          loop.quit();
        });
    const auto nack =
        QObject::connect(&link, &DeviceLink::nackReceived, &loop, [&](const protocol::Nack& n) {
          if (static_cast<int>(n.seq) != seq) return;
          answered = true;
          refused = nackReason(n);
          loop.quit();
        });
    QTimer::singleShot(2000, &loop, &QEventLoop::quit);
    loop.exec();
    QObject::disconnect(ack);
    QObject::disconnect(nack);
    if (acked) {
      if (progress) progress(QStringLiteral("cleared the device's latch (%1)").arg(cause));
      return {};
    }
    if (!answered)
      return Step::fail(kDeviceError, QStringLiteral("the device did not answer CLEAR_FAULT"));
    QEventLoop pause;
    QTimer::singleShot(200, &pause, &QEventLoop::quit);
    pause.exec();
  }
  return Step::fail(kDeviceError,
                    QStringLiteral("the device stays latched after %1: %2").arg(cause, refused));
}

Step runExperiment(DeviceLink& link, const protocol::StartExcitation& ex, const QString& path,
                   const Progress& progress) {
  RunRecorder run(&link);
  int lastTenth = -1;
  QObject::connect(&run, &RunRecorder::progress, &run, [&](double f) {
    const int tenth = static_cast<int>(f * 10);
    if (tenth != lastTenth && progress) progress(QStringLiteral("experiment: %1 %").arg(tenth * 10));
    lastTenth = tenth;
  });
  QString error;
  if (!run.startExperiment(ex, path, {{"plant", link.description()}}, error)) return Step::fail(kDeviceError, error);
  RunOutcome outcome;
  const int timeoutMs = static_cast<int>(ex.duration * 1000.0 / timeScaleOf(link)) + 10000;
  return waitForRun(run, timeoutMs, outcome);
}

void removeOffsets(IdentifySettings::Offsets offsets, ident::Dataset* estimation,
                   ident::Dataset* validation) {
  if (offsets != IdentifySettings::Offsets::kInitialOutputs) return;
  for (ident::Dataset* ds : {estimation, validation}) {
    if (ds == nullptr || ds->size() == 0) continue;
    const Eigen::VectorXd first = ds->y.col(0);
    ds->y.colwise() -= first;
  }
}

namespace {
// One rate: two logs whose stamps jitter about one grid differ in Ts in the last digits.
bool sameTs(double a, double b) { return std::abs(a - b) <= 1e-6 * b; }
}  // namespace

ident::Expected<ident::Comparison> compareModel(const ident::ModelFile& model,
                                                const ident::Dataset& data) {
  if (data.nu() != model.continuous.nu() || data.ny() != model.continuous.ny()) {
    return ident::Error{ErrorCode::kDimensionMismatch,
                        "the data has " + std::to_string(data.nu()) + " input(s) and " +
                            std::to_string(data.ny()) + " output(s), the model " +
                            std::to_string(model.continuous.nu()) + " and " +
                            std::to_string(model.continuous.ny())};
  }
  if (!sameTs(data.ts, model.ts)) {
    return ident::Error{ErrorCode::kInvalidArgument, "the data's Ts " + std::to_string(data.ts) +
                                                         " s differs from the model's " +
                                                         std::to_string(model.ts) + " s"};
  }
  const auto discrete = model.discrete();
  if (!discrete.ok()) return discrete.error();
  if (model.input_offset.size() == data.nu())
    return ident::compare(discrete.value(), data.u.colwise() - model.input_offset, data.y);
  return ident::compare(discrete.value(), data.u, data.y);
}

namespace {
QString text(const std::string& s) { return QString::fromStdString(s); }
}  // namespace

Step identify(const ident::Dataset& estimation, const ident::Dataset& validation,
              const IdentifySettings& s, IdentifyOutcome& out, const FitProgress& progress,
              const std::atomic<bool>* cancel) {
  QElapsedTimer clock;
  clock.start();
  const auto report = [&](double f, const QString& t) {
    if (progress) progress(f, t);
  };
  const auto cancelled = [&] { return cancel != nullptr && cancel->load(); };
  const auto fail = [](const QString& message) { return Step::fail(kDataError, message); };
  const auto usage = [](const QString& message) { return Step::fail(kUsage, message); };
  if (const ident::Error e = ident::validateDataset(estimation); e.code != ErrorCode::kOk)
    return fail(QStringLiteral("estimation data: %1").arg(text(e.message)));
  const bool haveValidation = validation.size() > 0;
  if (haveValidation) {
    if (const ident::Error e = ident::validateDataset(validation); e.code != ErrorCode::kOk)
      return fail(QStringLiteral("validation data: %1").arg(text(e.message)));
    if (validation.nu() != estimation.nu() || validation.ny() != estimation.ny())
      return fail(QStringLiteral("validation data: %1 input(s) and %2 output(s), the estimation "
                                 "data %3 and %4")
                      .arg(validation.nu()).arg(validation.ny()).arg(estimation.nu()).arg(estimation.ny()));
    if (!sameTs(validation.ts, estimation.ts))
      return fail(QStringLiteral("validation data: Ts %1 s differs from the estimation data's %2 s")
                      .arg(validation.ts).arg(estimation.ts));
  }
  if (s.order < 0 || s.order > 10)
    return usage(QStringLiteral("order: must be 1..10, or 0 (selected), got %1").arg(s.order));
  if (s.decimation < 0)
    return usage(QStringLiteral("decimation: must be 0 (automatic), 1 (none) or a factor >= 2, got %1").arg(s.decimation));
  const double nyquist = 0.5 / estimation.ts;
  if (s.smoothHz < 0 || s.smoothHz >= nyquist)
    return usage(QStringLiteral("smoothing: %1 Hz must be within 0 (off) and the data's Nyquist "
                                "frequency %2 Hz").arg(s.smoothHz).arg(nyquist));

  // --- Preprocessing: output offsets from both runs alike, smoothing of the fitted data only --
  report(0.02, QStringLiteral("preprocessing"));
  ident::Dataset est = estimation;
  ident::Dataset val = validation;
  removeOffsets(s.offsets, &est, haveValidation ? &val : nullptr);
  ident::Dataset fitData = est;
  if (s.smoothHz > 0) {
    if (const ident::Error e = ident::lowpassDataset(fitData, 2, s.smoothHz); e.code != ErrorCode::kOk)
      return fail(QStringLiteral("smoothing: %1").arg(text(e.message)));
  }
  if (cancelled()) return Step::fail(kInternal, QStringLiteral("cancelled"));

  // --- Decimation, subspace candidates and prediction-error refinement ---------------------
  ident::IdentifyOptions opt;
  opt.order = s.order;
  opt.decimation = s.decimation;
  if (s.horizon > 0) opt.horizons = {s.horizon};
  if (s.weighting >= 0) opt.weightings = {static_cast<ident::Weighting>(s.weighting)};
  opt.refine = s.refine;
  opt.estimate_input_offset = s.offsets == IdentifySettings::Offsets::kEstimated;
  opt.pem.max_iterations = std::max(1, s.maxIterations);
  opt.pem.integrators = s.pinIntegrator ? 1 : 0;
  opt.auto_integrators = s.autoIntegrator;
  opt.pem.cancel = cancel;
  opt.pem.progress = [&](const ident::PemProgress& p) {
    const double f = std::min(1.0, static_cast<double>(p.iteration) / opt.pem.max_iterations);
    report(0.15 + 0.8 * f, QStringLiteral("PEM iteration %1 of at most %2, cost %3")
                               .arg(p.iteration).arg(opt.pem.max_iterations).arg(p.cost, 0, 'g', 4));
    return !cancelled();
  };
  report(0.05, s.order > 0 ? QStringLiteral("subspace candidates, order %1").arg(s.order)
                           : QStringLiteral("subspace candidates, order selected"));
  const auto fit = ident::identify(fitData, opt);
  if (cancelled() || (!fit.ok() && fit.error().code == ErrorCode::kCancelled))
    return Step::fail(kInternal, QStringLiteral("cancelled"));
  if (!fit.ok()) {
    QString why = QStringLiteral("identification failed: %1").arg(text(fit.error().message));
    if (s.smoothHz > 0)
      why += QStringLiteral(" (after the zero-phase low-pass at %1 Hz, %2 % of the Nyquist "
                            "frequency: try without --smooth)")
                 .arg(s.smoothHz).arg(100.0 * s.smoothHz / nyquist, 0, 'g', 3);
    return fail(why);
  }
  out.fit = fit.value();
  const ident::IdentifyResult& res = out.fit;

  ident::ModelFile& m = out.model;
  m = ident::ModelFile{};
  m.continuous = res.continuous;
  if (res.pem.continuous.nx() > 0) {
    m.x0 = res.pem.x0;
    m.K = res.pem.K;  // fitted at the recorded Ts
  } else {
    m.x0 = res.subspace.x0;
  }
  m.ts = estimation.ts;
  if (res.input_offset.size() > 0 && res.input_offset.cwiseAbs().maxCoeff() > 0)
    m.input_offset = res.input_offset;
  m.inputs = estimation.inputs;
  m.outputs = estimation.outputs;
  QString method = QStringLiteral("subspace (%1, horizon %2)")
                       .arg(QString::fromLatin1(ident::weightingName(res.weighting))).arg(res.horizon);
  if (res.pem.continuous.nx() > 0)
    method += QStringLiteral(" + PEM (simulation focus%1)")
                  .arg(s.pinIntegrator ? QStringLiteral(", integrator pinned") : QString());
  method += QStringLiteral(", order %1 (%2)").arg(res.continuous.nx()).arg(s.order > 0 ? QStringLiteral("fixed") : text(res.order_criterion));
  if (s.smoothHz > 0) method += QStringLiteral(", inputs and outputs low-passed at %1 Hz").arg(s.smoothHz);
  if (res.decimation > 1)
    method += QStringLiteral(", start on the data decimated by %1 (Ts %2 s)")
                  .arg(res.decimation)
                  .arg(estimation.ts * res.decimation);
  if (m.input_offset.size() > 0) {
    QStringList values;
    for (Eigen::Index j = 0; j < m.input_offset.size(); ++j)
      values << QString::number(m.input_offset[j], 'g', 4);
    method += QStringLiteral(", input offset %1 estimated").arg(values.join(QStringLiteral(", ")));
  }
  if (s.offsets == IdentifySettings::Offsets::kInitialOutputs) method += QStringLiteral(", outputs started at 0");
  m.method = method.toStdString();
  m.dataset = estimation.metadata;

  // --- Judged on the unfiltered data at the recorded rate -------------------------------------
  report(0.96, QStringLiteral("validating"));
  auto ce = compareModel(m, est);
  if (!ce.ok())
    return fail(QStringLiteral("simulating the model on the estimation data: %1").arg(text(ce.error().message)));
  out.estimation = ce.value();
  m.fit_estimation = out.estimation.fit;
  if (haveValidation) {
    auto cv = compareModel(m, val);
    if (!cv.ok())
      return fail(QStringLiteral("simulating the model on the validation data: %1").arg(text(cv.error().message)));
    out.validation = cv.value();
    m.fit_validation = out.validation.fit;
  } else {
    out.validation = ident::Comparison{};
  }
  out.estimationData = std::move(est);
  out.validationData = haveValidation ? std::move(val) : ident::Dataset{};
  out.seconds = static_cast<double>(clock.nsecsElapsed()) * 1e-9;
  report(1.0, QStringLiteral("done"));
  return {};
}

Step identifyModel(const QString& csv, const IdentifySettings& s, ident::ModelFile& out,
                   const Progress& progress, IdentifyOutcome* outcome,
                   const ident::CsvOptions& columns) {
  ColumnChoice chosen;
  QString error;
  if (!chooseColumns(csv, columns, nullptr, chosen, error)) return Step::fail(kDataError, error);
  auto data = ident::readCsv(csv.toStdString(), chosen.options);
  if (!data.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(csv, text(data.error().message)));
  if (progress) progress(QStringLiteral("identify: %1").arg(describeColumns(csv, data.value(), chosen)));
  IdentifyOutcome o;
  int lastIteration = -1;
  const Step st = identify(data.value(), ident::Dataset{}, s, o, [&](double, const QString& t) {
    // One line per stage and per PEM iteration.
    if (!progress) return;
    if (t.startsWith(QStringLiteral("PEM iteration"))) {
      const int it = t.section(' ', 2, 2).toInt();
      if (it == lastIteration) return;
      lastIteration = it;
    }
    progress(QStringLiteral("identify: %1").arg(t));
  });
  // A guess of which column is which is the first suspect of a fit that failed.
  if (!st.ok() && chosen.source == ColumnSource::kGuessed)
    return Step::fail(st.exit, QStringLiteral("%1; %2").arg(st.message, describeColumns(csv, data.value(), chosen)));
  if (!st.ok()) return st;
  out = o.model;
  if (outcome != nullptr) *outcome = std::move(o);
  return {};
}

QStringList describeIdentification(const IdentifyOutcome& o) {
  const ident::IdentifyResult& r = o.fit;
  QStringList lines;
  const int n = r.continuous.nx();
  lines << QStringLiteral("order %1 by %2").arg(n).arg(text(r.order_criterion));
  for (const ident::OrderReport& q : r.orders) {
    if (std::abs(q.order - n) > 1) continue;  // the chosen order and its neighbours
    lines << QStringLiteral(
                 "  order %1%2: singular value %3, subspace simulation fit %4 % (horizon %5%6)%7")
                 .arg(q.order)
                 .arg(q.order == n ? QStringLiteral(" (chosen)") : QString())
                 .arg(q.singular_value, 0, 'g', 4)
                 .arg(q.fit, 0, 'f', 2)
                 .arg(q.horizon)
                 .arg(q.decimation > 1 ? QStringLiteral(" at 1/%1 of the rate").arg(q.decimation)
                                       : QString())
                 .arg(std::isnan(q.refined_fit)
                          ? QString()
                          : QStringLiteral(", refined %1 %").arg(q.refined_fit, 0, 'f', 2));
  }
  lines << QStringLiteral("decimation %1: %2").arg(r.decimation).arg(text(r.decimation_reason));
  for (const ident::CandidateReport& c : r.candidates) {
    lines << QStringLiteral("candidate %1 horizon %2%3 order %4: %5")
                 .arg(QString::fromLatin1(ident::weightingName(c.weighting)))
                 .arg(c.horizon)
                 .arg(c.decimation > 1 ? QStringLiteral(" at 1/%1 of the rate").arg(c.decimation)
                                       : QString())
                 .arg(c.order)
                 .arg(c.note.empty() ? QStringLiteral("usable, fit %1 %").arg(c.fit, 0, 'f', 2)
                                     : text(c.note));
  }
  for (const std::string& note : r.notes) lines << text(note);
  return lines;
}

Step validateModel(const ident::ModelFile& m, const QString& csv, Eigen::VectorXd& fit, bool& diverged,
                   QStringList* warnings, const ident::CsvOptions& columns, const Progress& progress) {
  ColumnChoice chosen;
  QString error;
  if (!chooseColumns(csv, columns, &m, chosen, error)) return Step::fail(kDataError, error);
  const auto data = ident::readCsv(csv.toStdString(), chosen.options);
  if (!data.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(csv, text(data.error().message)));
  if (progress) progress(QStringLiteral("validate: %1").arg(describeColumns(csv, data.value(), chosen)));
  const auto d = m.discrete();
  if (!d.ok()) return Step::fail(kDataError, text(d.error().message));
  if (!sameTs(data.value().ts, m.ts)) return Step::fail(kDataError, QStringLiteral("%1: Ts %2 s differs from the model's %3 s").arg(csv).arg(data.value().ts).arg(m.ts));
  const auto c = compareModel(m, data.value());
  if (!c.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(csv, text(c.error().message)));
  fit = c.value().fit;
  diverged = c.value().diverged;
  if (warnings != nullptr) {
    warnings->clear();
    for (const std::string& w : ident::validationDataProblems(d.value(), data.value()))
      warnings->append(QStringLiteral("%1: %2").arg(csv, text(w)));
  }
  return {};
}

namespace {
bool fitsHostMpc(const model::StateSpaceXd& d) {
  return d.nx() <= mpc::HostMpc::kMaxNx && d.nu() <= mpc::HostMpc::kMaxNu && d.ny() <= mpc::HostMpc::kMaxNy;
}
}  // namespace

Step designController(const model::StateSpaceXd& d, const protocol::SetMpc& settings, ControllerFile& out) {
  if (!fitsHostMpc(d)) return Step::fail(kDataError, QStringLiteral("the model (nx %1, ny %2) exceeds the MPC's maxima").arg(d.nx()).arg(d.ny()));
  auto c = std::make_unique<mpc::HostMpc>();
  mpc::HostMpc::Model m;
  m.A = d.A; m.B = d.B; m.C = d.C; m.D = d.D; m.ts = d.ts;
  if (const Status s = c->setup(m, protocol::mpcConfigFrom<mpc::HostMpc::Config>(settings, d.ny())); !s.ok()) return Step::fail(kUsage, QString::fromLatin1(s.message));
  out = ControllerFile{};
  out.mpc = settings;
  out.ts = d.ts;
  out.constraints = c->constraintCount();
  for (Eigen::Index i = 0; i < c->Ky().cols(); ++i) out.ky.push_back(c->Ky()(0, i));
  for (Eigen::Index i = 0; i < c->Kmpc().cols(); ++i) out.kmpc.push_back(c->Kmpc()(0, i));
  return {};
}

Step loopVerdict(const model::StateSpaceXd& d, const protocol::SetMpc& settings, LoopVerdict& out) {
  if (!fitsHostMpc(d))
    return Step::fail(kDataError, QStringLiteral("the model (nx %1, ny %2) exceeds the MPC's maxima")
                                      .arg(d.nx())
                                      .arg(d.ny()));
  const auto config = protocol::mpcConfigFrom<mpc::HostMpc::Config>(settings, d.ny());
  out = LoopVerdict{};
  out.ts = d.ts;
  if (const Status s = mpc::unconstrainedLoopRadius(d, config, out.radius); !s.ok())
    return Step::fail(kUsage, QString::fromLatin1(s.message));
  out.np = settings.np;
  if (out.stable()) return {};
  out.stableFromNp = mpc::shortestStableHorizon(d, config, protocol::kDeviceLimits.maxNp,
                                                &out.stableFromNpRadius);
  if (out.stableFromNp > 0) return {};
  for (int k = 1; k <= 8; ++k) {
    mpc::HostMpc::Config cheaper = config;
    // As SET_MPC carries it.
    cheaper.inputWeight = static_cast<float>(settings.rWeight * std::pow(10.0, -0.5 * k));
    double r = 0;
    if (mpc::unconstrainedLoopRadius(d, cheaper, r).ok() && r < 1.0) {
      out.stableR = cheaper.inputWeight;
      out.stableRRadius = r;
      break;
    }
  }
  return {};
}

namespace {
// The time a pole of modulus r takes to shrink (r < 1) or grow (r > 1) by e [s].
double modeSeconds(double radius, double ts) { return ts / std::abs(std::log(radius)); }
}  // namespace

QString LoopVerdict::text() const {
  if (stable())
    return QStringLiteral("stable on the model with no constraint active (largest pole |z| %1, "
                          "slowest mode %2 s)")
        .arg(radius, 0, 'f', 4)
        .arg(modeSeconds(radius, ts), 0, 'g', 3);
  QString s = radius == 1.0
                  ? QStringLiteral("UNSTABLE on its own model: a pole on the unit circle (|z| 1)")
                  : QStringLiteral("UNSTABLE on its own model: a pole at |z| %1 grows by e "
                                   "every %2 s")
                        .arg(radius, 0, 'f', 4)
                        .arg(modeSeconds(radius, ts), 0, 'g', 3);
  if (stableFromNp > 0)
    return s + QStringLiteral("; the shortest stable Np with these weights is %1 (|z| %2, slowest "
                              "mode %3 s)")
                   .arg(stableFromNp)
                   .arg(stableFromNpRadius, 0, 'f', 4)
                   .arg(modeSeconds(stableFromNpRadius, ts), 0, 'g', 3);
  s += QStringLiteral("; no Np up to the device's %1 is stable with these weights")
           .arg(protocol::kDeviceLimits.maxNp);
  if (stableR > 0)
    return s + QStringLiteral("; R %1 holds it at Np %2 (|z| %3, slowest mode %4 s)")
                   .arg(stableR, 0, 'g', 3)
                   .arg(np)
                   .arg(stableRRadius, 0, 'f', 4)
                   .arg(modeSeconds(stableRRadius, ts), 0, 'g', 3);
  return s;
}

QJsonObject LoopVerdict::toJson() const {
  QJsonObject o{{"largest_pole_modulus", radius}};
  if (stable()) o["slowest_mode_s"] = modeSeconds(radius, ts);
  else if (radius > 1.0) o["growth_s"] = modeSeconds(radius, ts);
  if (!stable()) {
    o["stable_from_Np"] = stableFromNp;
    o["stable_from_Np_modulus"] = stableFromNpRadius;
    o["stable_R"] = stableR;
    o["stable_R_modulus"] = stableRRadius;
  }
  return o;
}

LoopVerdict LoopVerdict::fromJson(const QJsonObject& o, double ts, int np) {
  LoopVerdict v;
  v.ts = ts;
  v.np = np;
  v.radius = o["largest_pole_modulus"].toDouble();
  v.stableFromNp = o["stable_from_Np"].toInt();
  v.stableFromNpRadius = o["stable_from_Np_modulus"].toDouble();
  v.stableR = o["stable_R"].toDouble();
  v.stableRRadius = o["stable_R_modulus"].toDouble();
  return v;
}

QStringList deviceModelLimits(const ident::ModelFile& model) {
  QStringList out;
  if (model.input_offset.size() > 0 && model.input_offset.cwiseAbs().maxCoeff() > 0) {
    QStringList values;
    for (Eigen::Index j = 0; j < model.input_offset.size(); ++j) {
      const std::string unit = j < static_cast<Eigen::Index>(model.inputs.size())
                                   ? model.inputs[static_cast<std::size_t>(j)].unit
                                   : std::string();
      values << QStringLiteral("%1 %2")
                    .arg(model.input_offset[j], 0, 'g', 4)
                    .arg(text(unit))
                    .trimmed();
    }
    out << QStringLiteral(
               "the device does not apply the model's input offset (%1): SET_MODEL carries no "
               "offset yet, so its estimators run the model on the raw duty and the sensorless "
               "estimate drifts by the offset's response")
               .arg(values.join(QStringLiteral(", ")));
  }
  return out;
}

Step simulateOnModel(const model::StateSpaceXd& d, const protocol::SetMpc& settings,
                     const protocol::SetReference& reference, double duration, QJsonObject& metrics,
                     const Eigen::VectorXd& inputOffset) {
  if (!fitsHostMpc(d)) return Step::fail(kDataError, QStringLiteral("the model exceeds the MPC's maxima"));
  signal::ReferenceSpec<double> r;
  r.kind = reference.kind == protocol::ReferenceKind::kSine ? signal::ReferenceKind::kSine : signal::ReferenceKind::kStep;
  r.amplitude = reference.amplitude;
  r.period = reference.period;
  mpc::ClosedLoopOptions opt;
  opt.duration = duration;
  opt.preview = (settings.flags & protocol::SetMpc::kFlagReferencePreview) != 0;
  opt.input_offset = inputOffset;
  mpc::ClosedLoopTrace trace;
  if (const Status s = mpc::simulateClosedLoop(d, protocol::mpcConfigFrom<mpc::HostMpc::Config>(settings, d.ny()), r, opt, trace); !s.ok()) {
    return Step::fail(kUsage, QString::fromLatin1(s.message));
  }
  std::vector<protocol::Telemetry> samples(trace.t.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    samples[k].measuredPosition = static_cast<float>(trace.position[k]);
    samples[k].estimatedPosition = static_cast<float>(trace.position[k]);
    samples[k].reference = static_cast<float>(trace.reference[k]);
    samples[k].qpIterations = static_cast<std::uint16_t>(trace.solveIterations[k]);
  }
  metrics = trackingMetrics(samples, reference, d.ts);
  double peak = 0;
  for (double u : trace.u) peak = std::max(peak, std::abs(u));
  metrics["peak_duty_percent"] = peak;
  return {};
}

QStringList estimatorNames() {
  QStringList names;
  for (const protocol::EstimatorName& e : protocol::kEstimatorNames)
    names << QString::fromLatin1(e.name);
  return names;
}

Step parseEstimatorList(const QString& list, std::vector<protocol::EstimatorKind>& out) {
  out.clear();
  if (list.trimmed() == QLatin1String("none")) return {};
  if (list.trimmed() == QLatin1String("all")) {
    for (const protocol::EstimatorName& e : protocol::kEstimatorNames) out.push_back(e.kind);
    return {};
  }
  for (const QString& word : list.split(',')) {
    protocol::EstimatorKind kind{};
    const QString name = word.trimmed();
    if (!protocol::estimatorFromName(name.toStdString(), kind)) {
      return Step::fail(kUsage,
                        QStringLiteral("unknown estimator '%1' (this build knows %2; or all, none)")
                            .arg(name, estimatorNames().join(", ")));
    }
    if (std::find(out.begin(), out.end(), kind) == out.end()) out.push_back(kind);
  }
  return {};
}

Step configureEstimator(protocol::EstimatorKind kind, const EstimatorModels& models,
                        TrackPlan& plan, bool frictionFeedForward) {
  using protocol::EstimatorKind;
  const QString name = QString::fromLatin1(protocol::estimatorName(kind));
  if (frictionFeedForward && kind != EstimatorKind::kFriction && kind != EstimatorKind::kCurrent)
    return Step::fail(kUsage, QStringLiteral("friction feed-forward needs the friction or the "
                                             "current estimator, not %1")
                                  .arg(name));
  // current holds a stuck wheel within the friction levels: both need the friction-aware fit.
  const bool needsFriction = kind == EstimatorKind::kFriction || kind == EstimatorKind::kCurrent;
  if (needsFriction && !models.friction) {
    return Step::fail(kDataError,
                      QStringLiteral("the %1 estimator needs the friction-aware fit (its linear "
                                     "part, levels and dead band)")
                          .arg(name));
  }
  if (kind == EstimatorKind::kCurrent && !models.motor) {
    return Step::fail(kDataError,
                      QStringLiteral("the current estimator needs the armature's constants "
                                     "(R, L, Ke)"));
  }
  // The harness's own choice of model and message (core/sim), so the device runs what the
  // estimators' tests judged.
  sim::RigModels rig;
  rig.linear = models.linear;
  rig.frictionLinear = models.friction ? models.friction->discrete : models.linear;
  if (models.friction) rig.friction = models.friction->friction;
  rig.motor = models.motor;
  plan.model = sim::modelFor(rig, kind, frictionFeedForward);
  plan.estimator = sim::estimatorMessage(rig, kind, frictionFeedForward);
  return {};
}

Step runTracking(DeviceLink& link, const TrackPlan& plan, const QString& path,
                 const Progress& progress, std::vector<protocol::Telemetry>& samples) {
  RunRecorder run(&link);
  QString error;
  if (!run.startTracking(plan, path, {}, error)) return Step::fail(kDeviceError, error);
  if (progress) progress(QStringLiteral("track: %1 s closed loop").arg(plan.duration));
  RunOutcome outcome;
  const int timeoutMs = static_cast<int>(plan.duration * 1000.0 / timeScaleOf(link)) + 10000;
  const Step s = waitForRun(run, timeoutMs, outcome);
  samples = run.samples();
  return s;
}

QJsonObject trackingMetrics(const std::vector<protocol::Telemetry>& samples,
                            const protocol::SetReference& reference, double ts) {
  QJsonObject m;
  const std::size_t n = samples.size();
  if (n == 0) return m;
  std::vector<double> meas(n), est(n), ref(n);
  double itMax = 0, itSum = 0, solveMax = 0, solveSum = 0;
  int dutyLimited = 0, currentClipped = 0;
  for (std::size_t k = 0; k < n; ++k) {
    dutyLimited += (samples[k].statusFlags & protocol::flags::kDutyLimited) != 0 ? 1 : 0;
    currentClipped += (samples[k].statusFlags & protocol::flags::kCurrentClipped) != 0 ? 1 : 0;
    meas[k] = samples[k].measuredPosition;
    est[k] = samples[k].estimatedPosition;
    ref[k] = samples[k].reference;
    itMax = std::max(itMax, static_cast<double>(samples[k].qpIterations));
    itSum += samples[k].qpIterations;
    solveMax = std::max(solveMax, static_cast<double>(samples[k].solveTimeUs));
    solveSum += samples[k].solveTimeUs;
  }
  m["samples"] = static_cast<double>(n);
  if (reference.kind == protocol::ReferenceKind::kStep) {
    const double target = reference.offset + reference.amplitude;
    const auto s = signal::stepMetrics(meas.data(), n, ts, 0.0, target);
    m["rise_time_s"] = s.riseTime;
    m["overshoot_percent"] = s.overshoot;
    m["settling_time_s"] = s.settlingTime;
    m["final_error_m"] = std::abs(s.finalError);
  } else {
    // After the first period, so the start-up transient is not scored.
    const auto skip = std::min<std::size_t>(n - 1, static_cast<std::size_t>(reference.period / ts));
    m["rms_error_m"] = signal::rmsError(meas.data(), ref.data(), n, skip);
    m["max_error_m"] = signal::maxAbsError(meas.data(), ref.data(), n, skip);
  }
  m["estimate_rms_error_m"] = signal::rmsError(est.data(), meas.data(), n);
  m["estimate_drift_m"] = std::abs(est.back() - meas.back());
  m["qp_iterations_max"] = itMax;
  m["qp_iterations_mean"] = itSum / static_cast<double>(n);
  m["solve_time_us_max"] = solveMax;
  m["solve_time_us_mean"] = solveSum / static_cast<double>(n);
  m["duty_limited_periods"] = dutyLimited;
  m["current_clipped_periods"] = currentClipped;
  return m;
}

QStringList runWarnings(const QJsonObject& metrics) {
  QStringList warnings;
  const int samples = metrics["samples"].toInt();
  if (const int n = metrics["duty_limited_periods"].toInt(); n > 0)
    warnings << QStringLiteral(
                    "the duty was limited in %1 of %2 periods (the MPC asked for more "
                    "than its duty limits allow)")
                    .arg(n)
                    .arg(samples);
  if (const int n = metrics["current_clipped_periods"].toInt(); n > 0)
    warnings << QStringLiteral(
                    "the current sensor read the ADC's rail in %1 of %2 periods: there "
                    "the reading only bounds the current, and the current estimator "
                    "ran on the model (a sensor with more range, or less drive)")
                    .arg(n)
                    .arg(samples);
  return warnings;
}

Step writeFigureCsv(const FigureData& figure, const QString& path) {
  QFile f(path);
  if (!f.open(QIODevice::WriteOnly | QIODevice::Truncate | QIODevice::Text)) {
    return Step::fail(kDataError, QStringLiteral("cannot write %1: %2").arg(path, f.errorString()));
  }
  QStringList header{QStringLiteral("t_s")};
  std::vector<const FigureSeries*> columns;
  for (const FigurePanel& p : figure.panels) {
    for (const FigureSeries& s : p.series) {
      header << QStringLiteral("%1/%2").arg(p.yLabel, s.name).replace(',', ';');
      columns.push_back(&s);
    }
  }
  QByteArray out = header.join(',').toUtf8() + '\n';
  for (std::size_t k = 0; k < figure.t.size(); ++k) {
    out += QByteArray::number(figure.t[k], 'g', 8);
    for (const FigureSeries* s : columns) {
      out += ',';
      if (k < s->y.size()) out += QByteArray::number(s->y[k], 'g', 8);
    }
    out += '\n';
  }
  if (f.write(out) != out.size()) return Step::fail(kDataError, QStringLiteral("cannot write %1: %2").arg(path, f.errorString()));
  return {};
}

namespace {

struct RunSpec {
  const char* name;  // %1: the paper's estimator
  protocol::ReferenceKind kind;
  bool preview;
  bool encoder;     // kalman (encoder feedback) instead of the paper's estimator
  double duration;  // [s] paper schedule
  double shortDuration;
};

constexpr RunSpec kRuns[] = {
    {"step_%1", protocol::ReferenceKind::kStep, false, false, 15, 10},
    {"sine_%1", protocol::ReferenceKind::kSine, false, false, 30, 20},
    {"sine_%1_preview", protocol::ReferenceKind::kSine, true, false, 30, 20},
    {"step_encoder", protocol::ReferenceKind::kStep, false, true, 15, 10},
    {"sine_encoder_preview", protocol::ReferenceKind::kSine, true, true, 30, 20},
};

// The estimator comparison's step sizes [m] (metrics keys: QString::number of each).
constexpr double kComparisonSteps[] = {0.2, 0.5, 1.0, 2.0, 5.0};

// Issue 14's bounds beside each estimator's row of report.md, by name (a name the table does not
// hold yet simply has no row): steps, estimate RMS on the sine, tracking against kalman's, drift.
struct ComparisonBounds {
  const char* name;
  const char* steps;
  const char* estimateRms;
  const char* tracking;
  const char* drift;
};
constexpr ComparisonBounds kComparisonBounds[] = {
    {"sensorless", "the paper's", "—", "—", "—"},
    {"friction", "≤ 0.02 m", "≤ 0.03 m", "kalman's + 0.02 m", "≤ 0.5 m/min (heavy_load)"},
    {"current", "≤ 0.01 m", "≤ 0.01 m", "kalman's + 0.005 m", "≤ 0.05 m/min"},
    {"current, mismatch", "≤ 0.03 m", "≤ 0.03 m", "—", "≤ 0.2 m/min"},
    {"kalman", "(encoder feedback)", "—", "the reference", "—"},
};

}  // namespace

// The identification experiment's segments after the random PWM (core/sim's, which the harness
// identifies the friction-aware fit and the armature from) as the device's START_EXCITATION.
protocol::StartExcitation startExcitationOf(const signal::ExcitationSpec<float>& s) {
  protocol::StartExcitation ex;
  ex.kind = static_cast<protocol::ExcitationKind>(s.kind);  // the same values (test_protocol)
  ex.seed = s.seed;
  ex.duration = s.duration;
  ex.amplitude = s.amplitude;
  ex.minAmplitude = std::min(s.minAmplitude, s.amplitude);
  ex.offset = s.offset;
  // core/sim's segments are within the wire's ranges (u16 holds, u8 steps).
  ex.holdMin = static_cast<std::uint16_t>(s.holdMin);
  ex.holdMax = static_cast<std::uint16_t>(std::max(s.holdMin, s.holdMax));
  ex.steps = static_cast<std::uint8_t>(s.steps);
  return ex;
}

// Experiments recorded one after another, as one core/sim Recording: positions continued across
// the rests between them, the current less the sensor's offset at rest, each one a run of its
// own (the armature fit must not read one's last duty against the next one's first current:
// that made R 21 % low). The offset is the mean current of every run's periods at rest before
// its first drive (its first sample reads the period before it, the bridge off): one sample alone
// left the random-PWM run's currents up to 30 mA off on heavy_load's sensor noise, and its
// armature fit R 1.2 % low and L 0.
// `rig`: the one the device read them with (its current sensor clips where the armature fit must
// not look).
Step rigRecording(const QStringList& paths, const protocol::SetRig& rig, sim::Recording& out) {
  std::vector<protocol::Telemetry> all;
  out = sim::Recording{};
  float carried = 0.0f;
  double restSum = 0.0;
  int restSamples = 0;
  for (const QString& path : paths) {
    TelemetryRecording rec;
    QString error;
    if (!readTelemetryRecording(path, rec, error)) return Step::fail(kDataError, error);
    if (rec.samples.empty())
      return Step::fail(kDataError, QStringLiteral("%1: no samples").arg(path));
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      restSum += rec.samples[k].current;
      ++restSamples;
      if (rec.samples[k].u != 0.0f) break;  // the next sample reads this period's drive
    }
    out.segmentStarts.push_back(static_cast<Eigen::Index>(all.size()));
    if (!all.empty()) out.runStarts.push_back(static_cast<Eigen::Index>(all.size()));
    for (protocol::Telemetry t : rec.samples) {
      t.measuredPosition += carried;
      all.push_back(t);
    }
    carried = all.back().measuredPosition;
    out.motion.ts = rec.ts;
  }
  const auto offset = static_cast<float>(restSum / restSamples);
  for (protocol::Telemetry& t : all) t.current -= offset;
  const auto n = static_cast<Eigen::Index>(all.size());
  ident::Dataset& d = out.motion;
  d.time.resize(n);
  d.u.resize(1, n);
  d.y.resize(2, n);
  d.inputs = {{"duty", "%"}};
  d.outputs = {{"position", "m"}, {"speed", "m/s"}};
  out.current.resize(n);
  out.supply.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const protocol::Telemetry& t = all[static_cast<std::size_t>(k)];
    d.time[k] = static_cast<double>(k) * d.ts;
    d.u(0, k) = t.u;
    d.y(0, k) = t.measuredPosition;
    d.y(1, k) = t.measuredSpeed;
    out.current[k] = t.current;
    out.supply[k] = t.supply;
  }
  sim::SenseScale scale;  // the device's ADC with the rig's current sensor
  scale.currentGain = rig.currentGain;
  scale.currentOffset = rig.currentOffset;
  out.currentRange = scale.currentRange();
  return {};
}

namespace {

// Whether the device takes a plan's estimator: its model and SET_ESTIMATOR with nothing moving
// (HELLO_ACK does not list a device's estimators; firmware older than a kind refuses it).
bool deviceTakes(DeviceLink& link, const TrackPlan& plan, QString& why) {
  CommandSequence sequence(&link);
  sequence.addModel(plan.model);
  sequence.add(plan.estimator);
  QEventLoop loop;
  bool taken = false;
  QObject::connect(&sequence, &CommandSequence::completed, &loop, [&] {
    taken = true;
    loop.quit();
  });
  QObject::connect(&sequence, &CommandSequence::failed, &loop, [&](const QString& m) {
    why = m;
    loop.quit();
  });
  if (!sequence.start(why)) return false;
  loop.exec();  // the sequence's own answer timeout ends it when the device is silent
  return taken;
}

// A run's telemetry as core/sim's trace, which the comparison's scores are defined on.
sim::RunTrace traceOf(const std::vector<protocol::Telemetry>& samples, std::size_t count) {
  sim::RunTrace t;
  count = std::min(count, samples.size());
  for (std::size_t k = 0; k < count; ++k) {
    t.t.push_back(static_cast<double>(k) * sim::kTs);
    t.reference.push_back(samples[k].reference);
    t.encoder.push_back(samples[k].measuredPosition);
    t.estimate.push_back(samples[k].estimatedPosition);
    t.duty.push_back(samples[k].u);
    t.current.push_back(samples[k].current);
  }
  return t;
}

using Runs = std::map<QString, std::vector<protocol::Telemetry>>;

std::vector<double> column(const std::vector<protocol::Telemetry>& s, float protocol::Telemetry::*field) {
  std::vector<double> out(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) out[k] = static_cast<double>(s[k].*field);
  return out;
}

std::vector<double> timeAxis(std::size_t n, double ts) {
  std::vector<double> t(n);
  for (std::size_t k = 0; k < n; ++k) t[k] = static_cast<double>(k) * ts;
  return t;
}

std::vector<double> row(const Eigen::MatrixXd& m, Eigen::Index r) {
  std::vector<double> out(static_cast<std::size_t>(m.cols()));
  for (Eigen::Index k = 0; k < m.cols(); ++k) out[static_cast<std::size_t>(k)] = m(r, k);
  return out;
}

// The paper's Figs 2-4 and 6-8 (Fig. 5 is the block diagram) and the encoder-feedback
// comparison the paper has no figure for.
Step replicationFigures(const QString& estimationCsv, const QString& validationCsv,
                        const ident::ModelFile& model, const model::StateSpaceXd& discrete,
                        double smoothHz, const Runs& runs, const QString& paperEstimator,
                        std::vector<FigureData>& figures) {
  const auto est = ident::readCsv(estimationCsv.toStdString());
  if (!est.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(estimationCsv, QString::fromStdString(est.error().message)));
  const auto val = ident::readCsv(validationCsv.toStdString());
  if (!val.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(validationCsv, QString::fromStdString(val.error().message)));
  const ident::Dataset& e = est.value();
  const ident::Dataset& v = val.value();
  if (e.u.rows() < 1 || v.y.rows() < 2) return Step::fail(kDataError, QStringLiteral("the experiments need a duty input and position and speed outputs"));
  const auto cmp = compareModel(model, v);
  if (!cmp.ok()) return Step::fail(kDataError, QString::fromStdString(cmp.error().message));
  ident::Dataset smooth = v;
  if (const ident::Error err = ident::lowpassDataset(smooth, 2, smoothHz); err.code != ErrorCode::kOk) {
    return Step::fail(kDataError, QString::fromStdString(err.message));
  }
  const auto fitText = [&](Eigen::Index o) { return QString::number(cmp.value().fit[o], 'f', 1); };

  FigureData f2{"fig2_excitation", "Fig. 2 - random PWM excitation (estimation run)",
                "The duty the device applied during the estimation experiment (the paper's Fig. 2).",
                QStringLiteral("time [s]"), timeAxis(static_cast<std::size_t>(e.u.cols()), discrete.ts), {}};
  f2.panels.push_back({"duty [%]", {{"u", row(e.u, 0), false}}});
  figures.push_back(f2);

  const auto tv = timeAxis(static_cast<std::size_t>(v.y.cols()), discrete.ts);
  FigureData f3{"fig3_position_validation", "Fig. 3 - position validation",
                QStringLiteral("Measured position of the validation run against the model's simulation from an "
                               "estimated initial state; fit %1 % (the paper's Fig. 3).").arg(fitText(0)),
                QStringLiteral("time [s]"), tv, {}};
  f3.panels.push_back({"position [m]", {{"measured", row(v.y, 0), false}, {"model", row(cmp.value().yhat, 0), true}}});
  figures.push_back(f3);

  FigureData f4{"fig4_speed_validation", "Fig. 4 - speed validation",
                QStringLiteral("Measured speed, the same low-passed at %1 Hz as for identification, and the "
                               "model's; fit %2 % against the raw speed (the paper's Fig. 4 shows the filter's effect).")
                    .arg(smoothHz).arg(fitText(1)),
                QStringLiteral("time [s]"), tv, {}};
  f4.panels.push_back({"speed [m/s]", {{"measured", row(v.y, 1), false}, {"low-passed", row(smooth.y, 1), false},
                                       {"model", row(cmp.value().yhat, 1), true}}});
  figures.push_back(f4);

  const auto run = [&](const char* name) -> const std::vector<protocol::Telemetry>& {
    const QString key = QString::fromLatin1(name);
    return runs.at(key.contains("%1") ? key.arg(paperEstimator) : key);
  };
  using T = protocol::Telemetry;
  {
    const auto& s = run("step_%1");
    FigureData f{"fig6_step_tracking", QStringLiteral("Fig. 6 - 2 m step, %1").arg(paperEstimator),
                 "Sensorless MPC (the model is the position sensor) on a 2 m step: the reference, the "
                 "model's estimate the MPC controls, and the encoder that judges it (the paper's Fig. 6).",
                 QStringLiteral("time [s]"), timeAxis(s.size(), discrete.ts), {}};
    f.panels.push_back({"position [m]", {{"reference", column(s, &T::reference), true},
                                         {"estimate", column(s, &T::estimatedPosition), false},
                                         {"encoder", column(s, &T::measuredPosition), false}}});
    figures.push_back(f);
  }
  {
    const auto& plain = run("sine_%1");
    const auto& preview = run("sine_%1_preview");
    FigureData f{"fig7_sine_tracking", QStringLiteral("Fig. 7 - 2 m sine (10 s period), %1, with and without preview").arg(paperEstimator),
                 "Sensorless MPC on a 2 m, 10 s sine: the encoder without and with reference preview, and "
                 "the estimate with preview (the paper's Fig. 7).",
                 QStringLiteral("time [s]"), timeAxis(std::max(plain.size(), preview.size()), discrete.ts), {}};
    f.panels.push_back({"position [m]", {{"reference", column(preview, &T::reference), true},
                                         {"encoder, no preview", column(plain, &T::measuredPosition), false},
                                         {"encoder, preview", column(preview, &T::measuredPosition), false},
                                         {"estimate, preview", column(preview, &T::estimatedPosition), true}}});
    figures.push_back(f);
    FigureData f8{"fig8_sine_speed", "Fig. 8 - speed during the sine tracking (preview)",
                  "Speed during the sensorless sine tracking with preview: the encoder's and the model's "
                  "(the paper's Fig. 8).",
                  QStringLiteral("time [s]"), timeAxis(preview.size(), discrete.ts), {}};
    f8.panels.push_back({"speed [m/s]", {{"encoder", column(preview, &T::measuredSpeed), false},
                                         {"estimate", column(preview, &T::estimatedSpeed), true}}});
    figures.push_back(f8);
  }
  {
    const auto& sl = run("step_%1");
    const auto& en = run("step_encoder");
    const auto& ss = run("sine_%1_preview");
    const auto& se = run("sine_encoder_preview");
    FigureData f{"fig9_encoder_feedback", QStringLiteral("Encoder feedback against %1 (no figure in the paper)").arg(paperEstimator),
                 "The same MPC with the encoder fed back through a Kalman filter against the sensorless "
                 "runs: the encoder's position on the step (top) and the sine with preview (bottom).",
                 QStringLiteral("time [s]"), timeAxis(std::max({sl.size(), en.size(), ss.size(), se.size()}), discrete.ts), {}};
    f.panels.push_back({"step position [m]", {{"reference", column(en, &T::reference), true},
                                              {paperEstimator, column(sl, &T::measuredPosition), false},
                                              {"encoder feedback", column(en, &T::measuredPosition), false}}});
    f.panels.push_back({"sine position [m]", {{"reference", column(se, &T::reference), true},
                                              {paperEstimator, column(ss, &T::measuredPosition), false},
                                              {"encoder feedback", column(se, &T::measuredPosition), false}}});
    figures.push_back(f);
  }
  return {};
}

// What the MPC reaches on its own identified model (no friction, no noise, no estimation
// error): the floor the device runs cannot beat under the same settings.
Step modelOnlyEvidence(const model::StateSpaceXd& discrete, const Eigen::VectorXd& inputOffset,
                       QJsonObject& out) {
  protocol::SetReference step;
  protocol::SetReference sine;
  sine.kind = protocol::ReferenceKind::kSine;
  sine.amplitude = 2.0f;
  sine.period = 10.0f;
  protocol::SetMpc table1;
  protocol::SetMpc preview;
  preview.flags = protocol::SetMpc::kFlagReferencePreview;
  LoopVerdict loop;
  if (Step s = loopVerdict(discrete, table1, loop); !s.ok()) return s;
  out["loop_table1"] = loop.toJson();
  QJsonObject m;
  if (Step s = simulateOnModel(discrete, table1, step, 15, m, inputOffset); !s.ok()) return s;
  out["step_table1"] = m;
  if (Step s = simulateOnModel(discrete, preview, sine, 30, m, inputOffset); !s.ok()) return s;
  out["sine_preview_table1"] = m;
  // Table 1 against neighbouring tunings: which settings could meet the 10 % overshoot and
  // 0.02 m sine targets even with a perfect model.
  struct Tuning {
    int np, nc;
    double r;
  };
  QJsonArray tunings;
  for (const Tuning& t : {Tuning{30, 4, 0.1}, Tuning{30, 1, 0.1}, Tuning{30, 8, 0.1}, Tuning{30, 4, 0.01},
                          Tuning{30, 4, 1.0}, Tuning{50, 4, 0.1}}) {
    protocol::SetMpc tuned;
    tuned.np = static_cast<std::uint8_t>(t.np);
    tuned.nc = static_cast<std::uint8_t>(t.nc);
    tuned.rWeight = static_cast<float>(t.r);
    QJsonObject st, si;
    if (Step s = simulateOnModel(discrete, tuned, step, 15, st, inputOffset); !s.ok()) return s;
    tuned.flags = protocol::SetMpc::kFlagReferencePreview;
    if (Step s = simulateOnModel(discrete, tuned, sine, 30, si, inputOffset); !s.ok()) return s;
    tunings.append(QJsonObject{{"Np", t.np}, {"Nc", t.nc}, {"R", t.r}, {"step_overshoot_percent", st["overshoot_percent"]},
                               {"step_rise_time_s", st["rise_time_s"]}, {"step_settling_time_s", st["settling_time_s"]},
                               {"step_peak_duty_percent", st["peak_duty_percent"]}, {"sine_preview_rms_error_m", si["rms_error_m"]}});
  }
  out["tunings"] = tunings;
  return {};
}

}  // namespace

Step replicate(const QString& deviceSpec, const QString& dir, const ReplicateOptions& options,
               const Progress& progress, QJsonObject& metrics) {
  QDir root(dir);
  // Nothing the operator keeps there is overwritten: a new or empty folder, or an earlier
  // replication's (its metrics.json reads as one), which is replaced.
  if (root.exists() && !root.isEmpty(QDir::AllEntries | QDir::NoDotAndDotDot | QDir::Hidden)) {
    QJsonObject earlier;
    QString why;
    if (!readMetricsFile(root.filePath("metrics.json"), earlier, why)) {
      return Step::fail(kDataError,
                        QStringLiteral("%1 is not empty and holds no earlier replication (%2): "
                                       "give a new or empty folder, nothing in it is overwritten")
                            .arg(dir, why));
    }
    if (progress) progress(QStringLiteral("replicate: replacing the earlier replication in %1").arg(dir));
  }
  if (!root.mkpath("experiments") || !root.mkpath("models") || !root.mkpath("runs") || !root.mkpath("figures")) {
    return Step::fail(kDataError, QStringLiteral("cannot create %1").arg(dir));
  }
  const bool onQemu = deviceSpec == "qemu" || deviceSpec.startsWith("qemu:");
  const bool shortSchedule = options.schedule == ReplicateOptions::Schedule::kShort ||
                             (options.schedule == ReplicateOptions::Schedule::kAuto && onQemu);
  const plant::PlantParams<double>* rig = options.rig ? &*options.rig : nullptr;
  const QString estimation = root.filePath("experiments/estimation.csv");
  const QString validation = root.filePath("experiments/validation.csv");
  for (const QString& f : {estimation, validation}) QFile::remove(f);
  QJsonArray notes;  // what the replication could not do as asked, and why

  // 1. Two random-PWM experiments: one to estimate on, one to validate on.
  std::unique_ptr<DeviceLink> link;
  if (Step s = connectDevice(deviceSpec, link, 3000, rig); !s.ok()) return s;
  if (Step s = armDevice(*link, options.clearFault, progress); !s.ok()) return s;
  metrics["device"] = link->description();
  const protocol::SetRig rigInForce = reportedRig(link->deviceInfo());
  // Random PWM held 5..25 samples, levels 40..60 % (the Experiment page's default): the rig's
  // Coulomb friction costs ~2.5 % of duty at any level, which levels close to one another turn
  // into a near-constant gain loss a linear model absorbs; the paper's 15..60 % validates at
  // ~94 % position instead of >= 97 %.
  protocol::StartExcitation ex;
  ex.minAmplitude = 40.0f;
  ex.seed = 1;
  // The estimators beyond the paper's run on the friction-aware fit and the armature's
  // constants, identified like core/sim's harness from the estimation run and two runs of
  // steps in pairs alternating in sign: slow ones to ±25 % (the friction map) and fine ones to
  // ±6 % (the dead band, from the current). The friction-aware fit needs the paper's 60 s of random PWM (on the short
  // schedule's 30 s its 2 m and 5 m steps ended 0.03 and 0.08 m off, bound 0.02), so with them
  // the estimation run is 60 s on either schedule.
  const bool identifyBeyond =
      !options.estimators.empty() || options.paperEstimator != protocol::EstimatorKind::kSensorless;
  ex.duration = shortSchedule && !identifyBeyond ? 30.0f : 60.0f;
  if (progress) progress(QStringLiteral("replicate: estimation experiment (%1 s random PWM)").arg(ex.duration));
  if (Step s = runExperiment(*link, ex, estimation, progress); !s.ok()) return s;
  ex.seed = 2;
  ex.duration = shortSchedule ? 20.0f : 60.0f;
  waitForRest(*link, 5.0);
  if (progress) progress(QStringLiteral("replicate: validation experiment (%1 s random PWM, another seed)").arg(ex.duration));
  if (Step s = runExperiment(*link, ex, validation, progress); !s.ok()) return s;
  QStringList beyondRuns{estimation};
  if (identifyBeyond) {
    const auto segments = sim::identificationExperiment();
    const char* names[] = {"friction_map", "dead_band"};
    for (std::size_t i = 1; i < segments.size() && i <= 2; ++i) {
      const QString path = root.filePath(QStringLiteral("experiments/%1.csv").arg(names[i - 1]));
      QFile::remove(path);
      const protocol::StartExcitation steps = startExcitationOf(segments[i]);
      waitForRest(*link, 5.0);
      if (progress)
        progress(QStringLiteral("replicate: %1 experiment (%2 s of steps to ±%3 %, in pairs "
                                "alternating in sign)")
                     .arg(names[i - 1])
                     .arg(steps.duration)
                     .arg(steps.amplitude));
      if (Step s = runExperiment(*link, steps, path, progress); !s.ok()) return s;
      beyondRuns << path;
    }
  }
  link->close();  // identification blocks this thread; the device must not see a silent link

  // 2. Order-4 model, smoothed like the paper's speed (8 Hz at the device's 50 Hz), fitted at
  // the recorded rate, validated on the other run.
  IdentifySettings identifySettings;
  identifySettings.order = 4;
  identifySettings.smoothHz = 8.0;
  identifySettings.decimation = 1;
  identifySettings.offsets = IdentifySettings::Offsets::kNone;
  ident::ModelFile model;
  if (Step s = identifyModel(estimation, identifySettings, model, progress); !s.ok()) return s;
  Eigen::VectorXd fit;
  bool diverged = false;
  if (Step s = validateModel(model, validation, fit, diverged); !s.ok()) return s;
  model.fit_validation = fit;
  if (const ident::Error e = ident::writeModelJson(model, root.filePath("models/model.json").toStdString()); e.code != ErrorCode::kOk) {
    return Step::fail(kDataError, QString::fromStdString(e.message));
  }
  QJsonObject identification;
  identification["order"] = identifySettings.order;
  identification["fit_estimation_percent"] = toJson(model.fit_estimation);
  identification["fit_validation_percent"] = toJson(fit);
  identification["validation_diverged"] = diverged;
  const auto discrete = model.discrete();
  if (!discrete.ok()) return Step::fail(kDataError, QString::fromStdString(discrete.error().message));
  // The position fit against the validation run's length: the integrated position's simulation
  // error grows with time faster than the position's spread does, so one fit number needs its
  // run length beside it.
  if (const auto val = ident::readCsv(validation.toStdString()); val.ok()) {
    QJsonArray byLength;
    for (const double seconds : {10.0, 20.0, 30.0, 60.0}) {
      const auto n = static_cast<Eigen::Index>(std::lround(seconds / discrete.value().ts));
      if (n > val.value().u.cols()) break;
      auto head = ident::trim(val.value(), 0, n);
      if (!head.ok()) break;
      const auto c = compareModel(model, head.value());
      if (!c.ok()) break;
      byLength.append(QJsonObject{{"seconds", seconds}, {"fit_percent", toJson(c.value().fit)}});
    }
    identification["fit_validation_by_length"] = byLength;
  }
  metrics["identification"] = identification;
  EstimatorModels estimatorModels;
  estimatorModels.linear = discrete.value();
  if (identifyBeyond) {
    sim::Recording recording;
    if (Step s = rigRecording(beyondRuns, rigInForce, recording); !s.ok()) return s;
    if (progress) progress("replicate: friction-aware fit and the armature's constants");
    sim::RigIdentifyOptions o;
    // Its linear model is not used (the replication's is above): the cheapest fit it takes.
    o.linearHorizons = {10};
    o.linearPemIterations = 1;
    const auto rigModels = sim::identifyRig(recording, o);
    if (!rigModels.ok())
      return Step::fail(kDataError, QStringLiteral("friction-aware fit: %1")
                                        .arg(QString::fromStdString(rigModels.error().message)));
    ident::FrictionFit frictionFit;
    frictionFit.discrete = rigModels.value().frictionLinear;
    frictionFit.friction = rigModels.value().friction;
    estimatorModels.friction = frictionFit;
    estimatorModels.motor = rigModels.value().motor;
    const estimate::FrictionModel<double>& levels = frictionFit.friction;
    metrics["friction_fit"] = QJsonObject{{"dead_band_percent", levels.deadBand},
                                          {"level_positive_percent", levels.levelPositive},
                                          {"level_negative_percent", levels.levelNegative}};
    if (const auto& motor = rigModels.value().motor) {
      // What the current estimator runs on (a rig preset's own R and Ke to compare with).
      metrics["armature"] = QJsonObject{{"resistance_ohm", motor->resistance},
                                        {"inductance_h", motor->inductance},
                                        {"back_emf_v_s_per_m", motor->back_emf},
                                        {"residual_rms_v", motor->residual_rms}};
    } else {
      notes.append(QStringLiteral("the device reports no current: the friction fit's dead band "
                                  "is 0 and there is no armature for the current estimator"));
    }
  }

  // 3. Table 1 MPC, sensorless and with encoder feedback, on a 2 m step and a 2 m sine.
  if (Step s = connectDevice(deviceSpec, link, 3000, rig); !s.ok()) return s;
  if (Step s = armDevice(*link, options.clearFault, progress); !s.ok()) return s;
  QJsonObject tracking;
  QJsonArray retried;
  Runs runs;
  // The rig the simulated device is told when it is not its plant's own (the mismatch: the
  // sensor's datasheet constants on an offset sensor); null: its plant's.
  const protocol::SetRig* told = nullptr;
  // One run from rest, recorded to path. A real-time device on a loaded host can miss heartbeats
  // for 300 ms and stop the motor (as it must): the run is repeated once from rest, on a fresh
  // connection if the link went; a second failure ends the replication.
  const auto track = [&](const QString& name, const TrackPlan& plan, const QString& path,
                         const plant::PlantParams<double>* runRig,
                         std::vector<protocol::Telemetry>& samples) -> Step {
    QFile::remove(path);
    if (progress) progress(QStringLiteral("replicate: %1").arg(name));
    if (!waitForRest(*link, 5.0) && progress)
      progress("replicate: the wheel still moves after 5 s idle; starting anyway");
    samples.clear();
    if (Step s = runTracking(*link, plan, path, progress, samples); !s.ok()) {
      if (s.exit != kDeviceError) return s;
      if (progress)
        progress(
            QStringLiteral("replicate: %1 failed (%2); repeating it once").arg(name, s.message));
      retried.append(QJsonObject{{"run", name}, {"reason", s.message}});
      QFile::remove(path + ".failed");
      QFile::rename(path, path + ".failed");
      if (link->state() != DeviceLink::State::Connected) {
        link->close();
        if (Step c = connectDevice(deviceSpec, link, 3000, runRig, told); !c.ok()) return c;
      }
      waitForRest(*link, 5.0);
      // The stop latched the device: only --clear-fault re-arms it for the repeat.
      if (Step c = armDevice(*link, options.clearFault, progress); !c.ok()) return c;
      samples.clear();
      return runTracking(*link, plan, path, progress, samples);
    }
    return {};
  };
  const QString paperName = QString::fromLatin1(protocol::estimatorName(options.paperEstimator));
  for (const RunSpec& r : kRuns) {
    TrackPlan plan;
    if (Step s = configureEstimator(
            r.encoder ? protocol::EstimatorKind::kKalman : options.paperEstimator, estimatorModels,
            plan);
        !s.ok())
      return s;
    plan.mpc.flags = r.preview ? protocol::SetMpc::kFlagReferencePreview : 0;
    plan.reference.kind = r.kind;
    plan.reference.amplitude = 2.0f;
    plan.reference.period = 10.0f;
    plan.duration = shortSchedule ? r.shortDuration : r.duration;
    const QString spec = QString::fromLatin1(r.name);
    const QString name = spec.contains("%1") ? spec.arg(paperName) : spec;
    std::vector<protocol::Telemetry> samples;
    if (Step s =
            track(name, plan, root.filePath(QStringLiteral("runs/%1.csv").arg(name)), rig, samples);
        !s.ok())
      return s;
    tracking[name] = trackingMetrics(samples, plan.reference, plan.model.ts);
    runs[name] = std::move(samples);
  }

  // 3b. The estimator comparison, judged by the encoder.
  std::vector<FigureData> comparisonFigures;
  if (!options.estimators.empty()) {
    if (std::abs(discrete.value().ts - sim::kTs) > 1e-9) {
      return Step::fail(kDeviceError,
                        QStringLiteral("the estimator comparison's scores are defined at "
                                       "the 20 ms control period; the device runs %1 s")
                            .arg(discrete.value().ts));
    }
    const double stepS = shortSchedule ? 10.0 : 15.0, sineS = shortSchedule ? 20.0 : 30.0,
                 driftS = shortSchedule ? 60.0 : 600.0;
    metrics["estimator_runs"] = QJsonObject{{"step_s", stepS},
                                            {"sine_s", sineS},
                                            {"drift_s", driftS},
                                            {"friction_feed_forward", options.frictionFeedForward}};
    if (!root.mkpath("runs/estimators"))
      return Step::fail(kDataError, QStringLiteral("cannot create %1/runs/estimators").arg(dir));
    // Steps, then one preview sine: its first sineS seconds score the tracking and the
    // estimate (as a sineS run would: every run starts from rest), all of it the drift.
    // One comparison run, recorded under runs/estimators/NAME.csv.
    const auto trackEstimatorRun = [&](const QString& name, const TrackPlan& plan,
                                       const plant::PlantParams<double>* runRig,
                                       std::vector<protocol::Telemetry>& samples) {
      return track(name, plan, root.filePath(QStringLiteral("runs/estimators/%1.csv").arg(name)),
                   runRig, samples);
    };
    const auto compare = [&](protocol::EstimatorKind kind, const QString& label,
                             const plant::PlantParams<double>* runRig, QJsonObject& scores,
                             FigureData* figure) -> Step {
      TrackPlan plan;
      const bool feedForward =
          options.frictionFeedForward &&
          (kind == protocol::EstimatorKind::kFriction || kind == protocol::EstimatorKind::kCurrent);
      if (Step s = configureEstimator(kind, estimatorModels, plan, feedForward); !s.ok()) return s;
      QJsonObject steps;
      // The smallest and the largest step, each as a fraction of its size (the table has every
      // final error): a sticking wheel shows as a response that stops short of 1.
      FigurePanel stepPanel{"encoder / step size [-]", {}};
      for (const double size : kComparisonSteps) {
        plan.mpc.flags = 0;
        plan.reference = protocol::SetReference{};
        plan.reference.amplitude = static_cast<float>(size);
        plan.duration = stepS;
        const QString name = QStringLiteral("%1_step_%2").arg(label).arg(size);
        std::vector<protocol::Telemetry> samples;
        if (Step s = trackEstimatorRun(name, plan, runRig, samples); !s.ok()) return s;
        const sim::RunTrace trace = traceOf(samples, samples.size());
        steps[QString::number(size)] = sim::stepFinalError(trace, size);
        if (size == kComparisonSteps[0] || size == std::end(kComparisonSteps)[-1]) {
          std::vector<double> fraction(trace.encoder.size());
          for (std::size_t k = 0; k < fraction.size(); ++k) fraction[k] = trace.encoder[k] / size;
          if (stepPanel.series.empty())
            stepPanel.series.push_back({"reference", std::vector<double>(fraction.size(), 1.0), true});
          stepPanel.series.push_back({QStringLiteral("encoder, %1 m step").arg(size), fraction, false});
        }
      }
      scores["step_final_error_m"] = steps;
      plan.mpc.flags = protocol::SetMpc::kFlagReferencePreview;
      plan.reference = protocol::SetReference{};
      plan.reference.kind = protocol::ReferenceKind::kSine;
      plan.reference.amplitude = 2.0f;
      plan.reference.period = 10.0f;
      plan.duration = driftS;
      const QString name = QStringLiteral("%1_sine").arg(label);
      std::vector<protocol::Telemetry> samples;
      if (Step s = trackEstimatorRun(name, plan, runRig, samples); !s.ok()) return s;
      const sim::RunTrace head =
          traceOf(samples, static_cast<std::size_t>(std::lround(sineS / sim::kTs)));
      scores["sine_preview_rms_m"] = sim::trackingRms(head, plan.reference.period);
      scores["sine_estimate_rms_m"] = sim::estimateRms(head);
      scores["drift_m_per_min"] =
          sim::driftPerMinute(traceOf(samples, samples.size()), plan.reference.period);
      if (figure != nullptr) {
        figure->name = QStringLiteral("estimator_%1").arg(label);
        figure->title =
            QStringLiteral("Estimator %1 - 2 m sine with preview and the steps").arg(label);
        figure->caption = QStringLiteral(
                              "The %1 estimator under the Table 1 MPC: the reference, the estimate "
                              "and the encoder on the "
                              "first %2 s of the 2 m, 10 s sine with preview (top), and the "
                              "encoder on the 0.2 and 5 m steps as a fraction of the step "
                              "(bottom; every step's final error is in the table).")
                              .arg(label)
                              .arg(sineS);
        figure->t = timeAxis(
            std::max(head.t.size(), static_cast<std::size_t>(std::lround(stepS / sim::kTs))),
            sim::kTs);
        figure->panels.push_back({"sine position [m]",
                                  {{"reference", head.reference, true},
                                   {"estimate", head.estimate, false},
                                   {"encoder", head.encoder, false}}});
        figure->panels.push_back(stepPanel);
      }
      return {};
    };
    QJsonObject estimators;
    std::vector<protocol::EstimatorKind> compared;
    for (const protocol::EstimatorKind kind : options.estimators) {
      const QString name = QString::fromLatin1(protocol::estimatorName(kind));
      if (kind == protocol::EstimatorKind::kCurrent && !estimatorModels.motor) {
        notes.append(QStringLiteral("the current estimator is not compared: no current readings"));
        continue;
      }
      TrackPlan probe;
      if (Step s = configureEstimator(kind, estimatorModels, probe); !s.ok()) return s;
      waitForRest(*link, 5.0);  // idle: a refusal then is the estimator's
      if (QString why; !deviceTakes(*link, probe, why)) {
        if (!options.skipRefusedEstimators || !why.startsWith("the device refused SET_ESTIMATOR"))
          return Step::fail(kDeviceError, QStringLiteral("the %1 estimator: %2").arg(name, why));
        notes.append(QStringLiteral("the device does not take the %1 estimator (%2): not compared")
                         .arg(name, why));
        continue;
      }
      compared.push_back(kind);
      QJsonObject scores;
      FigureData figure;
      if (Step s = compare(kind, name, rig, scores, &figure); !s.ok()) return s;
      estimators[name] = scores;
      comparisonFigures.push_back(figure);
    }
    // The mismatch, for the estimator that reads the current: a hot winding and an offset current
    // sensor, which only the simulated device's rig can be given.
    protocol::EstimatorKind currentKind{};
    const bool hasCurrent = protocol::estimatorFromName("current", currentKind) &&
                            std::find(compared.begin(), compared.end(), currentKind) !=
                                compared.end();
    if (hasCurrent && deviceSpec.startsWith("sim")) {
      const plant::PlantParams<double> nominal = options.rig.value_or(plant::PlantParams<double>{});
      plant::PlantParams<double> hot = nominal;
      hot.R *= 1.2;
      hot.currentSenseOffset += 0.050 * hot.currentSenseGain;  // 50 mA
      const protocol::SetRig datasheet = rigOf(nominal);  // the device knows the nominal sensor
      told = &datasheet;
      link->close();
      if (Step s = connectDevice(deviceSpec, link, 3000, &hot, told); !s.ok()) return s;
      if (Step s = armDevice(*link, options.clearFault, progress); !s.ok()) return s;
      QJsonObject scores;
      if (Step s = compare(currentKind, "current_mismatch", &hot, scores, nullptr); !s.ok())
        return s;
      told = nullptr;  // datasheet ends here
      QJsonObject current = estimators["current"].toObject();
      current["mismatch"] = scores;
      estimators["current"] = current;
    } else if (hasCurrent) {
      notes.append("the mismatch runs need the simulated device's rig (--device sim): not run");
    }
    metrics["estimators"] = estimators;
  }
  link->close();
  metrics["tracking"] = tracking;
  metrics["retried_runs"] = retried;
  if (!notes.isEmpty()) metrics["notes"] = notes;
  metrics["schedule"] = shortSchedule ? "short" : "paper";
  QJsonObject settings;
  settings["Np"] = 30;
  settings["Nc"] = 4;
  settings["Ts_s"] = discrete.value().ts;  // the device's period: the recordings are at it
  settings["R"] = 0.1;
  settings["output_weights"] = QJsonArray{1.0, 0.0};
  settings["duty_limits_percent"] = QJsonArray{-100.0, 100.0};
  metrics["mpc"] = settings;

  // 4. The MPC on its own model: the floor for the device runs under the same settings.
  QJsonObject evidence;
  if (Step s = modelOnlyEvidence(discrete.value(), model.input_offset, evidence); !s.ok()) return s;
  metrics["model_only"] = evidence;

  // 5. The figures: data beside each, PNGs when a renderer is given.
  if (progress) progress("replicate: figures");
  std::vector<FigureData> figures;
  if (Step s = replicationFigures(estimation, validation, model, discrete.value(),
                                  identifySettings.smoothHz, runs, paperName, figures);
      !s.ok())
    return s;
  figures.insert(figures.end(), comparisonFigures.begin(), comparisonFigures.end());
  QJsonArray figureList;
  for (const FigureData& f : figures) {
    const QString csv = QStringLiteral("figures/%1.csv").arg(f.name);
    if (Step s = writeFigureCsv(f, root.filePath(csv)); !s.ok()) return s;
    QJsonObject entry{{"name", f.name}, {"title", f.title}, {"caption", f.caption}, {"csv", csv}};
    if (options.renderFigure) {
      const QString png = QStringLiteral("figures/%1.png").arg(f.name);
      if (Step s = options.renderFigure(f, root.filePath(png)); !s.ok()) return s;
      entry["png"] = png;
    }
    figureList.append(entry);
  }
  metrics["figures"] = figureList;

  if (QString error; !writeMetricsFile(metrics, root.filePath("metrics.json"), error)) return Step::fail(kDataError, error);
  return writeReport(root.filePath("report.md"), metrics);
}

Step writeReport(const QString& path, const QJsonObject& metrics) {
  const QJsonObject id = metrics["identification"].toObject();
  const QJsonObject tr = metrics["tracking"].toObject();
  const auto num = [](const QJsonValue& v, int decimals) { return QString::number(v.toDouble(), 'f', decimals); };
  QHash<QString, QJsonObject> figures;
  for (const auto& v : metrics["figures"].toArray()) figures.insert(v.toObject()["name"].toString(), v.toObject());
  // A figure where it belongs: the PNG if drawn, else a link to its data.
  const auto figure = [&](const QString& name) {
    if (!figures.contains(name)) return QString();
    const QJsonObject f = figures.value(name);
    QString md;
    if (f.contains("png")) md += QStringLiteral("![%1](%2)\n\n").arg(f["title"].toString(), f["png"].toString());
    md += QStringLiteral("*%1.* %2 Data: [`%3`](%3).\n\n").arg(f["title"].toString(), f["caption"].toString(), f["csv"].toString());
    return md;
  };
  QString md;
  md += "# Paper replication\n\n";
  md += QStringLiteral("Device: %1 (%2 schedule). Data, model and runs are in this folder; `metrics.json` "
                       "holds every number below.\n\n")
            .arg(metrics["device"].toString(), metrics["schedule"].toString());
  md += "## Settings (the paper's Table 1)\n\n| parameter | paper | here |\n| --- | --- | --- |\n";
  md += QStringLiteral("| prediction horizon Np | 30 | 30 |\n| control horizon Nc | 4 | 4 |\n| sampling time Ts | 0.02 s | %1 s |\n")
            .arg(metrics["mpc"].toObject()["Ts_s"].toDouble());
  md += "| R (on ΔU) | 0.1 | 0.1 |\n| Q | I(4×4) | output weights position 1, speed 0 |\n";
  md += "| duty limits | — | −100…100 % |\n\n";
  md += "## Identification (order 4, random PWM, inputs and outputs low-passed alike)\n\n";
  md += figure("fig2_excitation");
  md += "| output | fit, estimation run | fit, validation run | target |\n| --- | --- | --- | --- |\n";
  const QJsonArray fe = id["fit_estimation_percent"].toArray(), fv = id["fit_validation_percent"].toArray();
  md += QStringLiteral("| position | %1 % | %2 % | ≥ 97 % |\n").arg(num(fe[0], 2), num(fv[0], 2));
  md += QStringLiteral("| speed | %1 % | %2 % | ≥ 85 % |\n\n").arg(num(fe[1], 2), num(fv[1], 2));
  if (const QJsonArray byLength = id["fit_validation_by_length"].toArray(); !byLength.isEmpty()) {
    md += "The same model on the first seconds of the validation run (the integrated position's "
          "simulation error grows with the run's length):\n\n| validation data | position fit | speed fit |\n"
          "| --- | --- | --- |\n";
    for (const auto& v : byLength) {
      const QJsonObject o = v.toObject();
      md += QStringLiteral("| first %1 s | %2 % | %3 % |\n")
                .arg(o["seconds"].toDouble())
                .arg(num(o["fit_percent"].toArray()[0], 2), num(o["fit_percent"].toArray()[1], 2));
    }
    md += "\n";
  }
  md += figure("fig3_position_validation");
  md += figure("fig4_speed_validation");
  md += "## Tracking, judged against the encoder\n\n";
  md += "(The paper's Fig. 5 is the MPC's block diagram: no data to replicate.)\n\n";
  md += "| run | final error | overshoot | rise | settling | RMS error | estimate drift | QP sweeps max |\n";
  md += "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (auto it = tr.begin(); it != tr.end(); ++it) {
    const QJsonObject r = it.value().toObject();
    const auto cell = [&](const char* key, const char* unit, int d) {
      return r.contains(key) ? QStringLiteral("%1 %2").arg(num(r[key], d), QString::fromLatin1(unit)) : QStringLiteral("—");
    };
    md += QStringLiteral("| %1 | %2 | %3 | %4 | %5 | %6 | %7 | %8 |\n")
              .arg(it.key(), cell("final_error_m", "m", 3), cell("overshoot_percent", "%", 1), cell("rise_time_s", "s", 2),
                   cell("settling_time_s", "s", 2), cell("rms_error_m", "m", 3), cell("estimate_drift_m", "m", 3))
              .arg(num(r["qp_iterations_max"], 0));
  }
  for (const auto& v : metrics["retried_runs"].toArray()) {
    md += QStringLiteral("\n%1 was repeated once: the first attempt failed (%2; its rows are in runs/%1.csv.failed).\n")
              .arg(v.toObject()["run"].toString(), v.toObject()["reason"].toString());
  }
  md += "\nTargets (issue 7): sensorless step final error ≤ 0.10 m and overshoot ≤ 10 %; sensorless "
        "sine RMS ≤ 0.15 m with preview; encoder feedback ≤ 0.02 m.\n\n";
  md += figure("fig6_step_tracking");
  md += figure("fig7_sine_tracking");
  md += figure("fig8_sine_speed");
  md += figure("fig9_encoder_feedback");
  if (const QJsonObject est = metrics["estimators"].toObject(); !est.isEmpty()) {
    const QJsonObject runs = metrics["estimator_runs"].toObject();
    md += "## Estimators beyond the paper, judged against the encoder\n\n";
    md += QStringLiteral(
              "The Table 1 MPC with each estimator on the identified models (the friction "
              "estimator on the friction-aware fit: dead band %1 %, friction %2 / %3 % of duty). "
              "Steps of 0.2 to 5 m (%4 s each; final error: encoder − target over the last "
              "second), a 2 m, 10 s sine with preview (RMS of its first %5 s after the first "
              "period: reference − encoder, and estimate − encoder over all of them), and the "
              "drift of estimate − encoder over %6 s of the same sine. Bounds: issue 14's.\n\n")
              .arg(num(metrics["friction_fit"].toObject()["dead_band_percent"], 2),
                   num(metrics["friction_fit"].toObject()["level_positive_percent"], 2),
                   num(metrics["friction_fit"].toObject()["level_negative_percent"], 2))
              .arg(runs["step_s"].toDouble())
              .arg(runs["sine_s"].toDouble())
              .arg(runs["drift_s"].toDouble());
    if (const QJsonObject a = metrics["armature"].toObject(); !a.isEmpty()) {
      md += QStringLiteral(
                "The current estimator's armature, fitted to the same experiments: R %1 Ω, "
                "L %2 mH, Ke %3 V/(m/s) (residual %4 V RMS).\n\n")
                .arg(num(a["resistance_ohm"], 3), num(a["inductance_h"].toDouble() * 1e3, 2),
                     num(a["back_emf_v_s_per_m"], 3), num(a["residual_rms_v"], 3));
    }
    md +=
        "| estimator | 0.2 m | 0.5 m | 1 m | 2 m | 5 m | step bound | sine tracking RMS | bound | "
        "estimate RMS | bound | drift | bound |\n";
    md += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    const auto row = [&](const QString& label, const QJsonObject& e) {
      const ComparisonBounds* b = nullptr;
      for (const ComparisonBounds& c : kComparisonBounds)
        if (label == QLatin1String(c.name)) b = &c;
      const auto bound = [&](const char* ComparisonBounds::*field) {
        return b != nullptr ? QString::fromUtf8(b->*field) : QStringLiteral("—");
      };
      QString line = "| " + label + " |";
      const QJsonObject steps = e["step_final_error_m"].toObject();
      for (const double size : kComparisonSteps)
        line += QStringLiteral(" %1 m |").arg(num(steps[QString::number(size)], 4));
      line += QStringLiteral(" %1 | %2 m | %3 | %4 m | %5 | %6 m/min | %7 |\n")
                  .arg(bound(&ComparisonBounds::steps), num(e["sine_preview_rms_m"], 4),
                       bound(&ComparisonBounds::tracking), num(e["sine_estimate_rms_m"], 4),
                       bound(&ComparisonBounds::estimateRms), num(e["drift_m_per_min"], 4),
                       bound(&ComparisonBounds::drift));
      return line;
    };
    // In the table's order (estimator_names.hpp), the mismatch under its estimator.
    for (const protocol::EstimatorName& n : protocol::kEstimatorNames) {
      const QString name = QString::fromLatin1(n.name);
      if (!est.contains(name)) continue;
      md += row(name, est[name].toObject());
      if (const QJsonObject mm = est[name].toObject()["mismatch"].toObject(); !mm.isEmpty())
        md += row(name + ", mismatch", mm);
    }
    md += "\n";
    for (const auto& v : metrics["notes"].toArray())
      md += QStringLiteral("Note: %1.\n\n").arg(v.toString());
    for (const protocol::EstimatorName& n : protocol::kEstimatorNames)
      md += figure(QStringLiteral("estimator_%1").arg(QString::fromLatin1(n.name)));
  }
  const QJsonObject mo = metrics["model_only"].toObject();
  if (!mo.isEmpty()) {
    md += "## The MPC on its own model (the floor for the device runs)\n\n";
    md += "The Table 1 MPC closed around the identified linear model itself: no friction, no dead band, "
          "no noise, the state known exactly. What it does here is what the tuning does; the device "
          "runs add the plant's nonlinearity and the estimate's error on top.\n\n";
    if (mo.contains("loop_table1"))
      md += QStringLiteral("Table 1's loop is %1.\n\n")
                .arg(LoopVerdict::fromJson(mo["loop_table1"].toObject(),
                                           metrics["mpc"].toObject()["Ts_s"].toDouble(), 30)
                         .text());
    const QJsonObject st = mo["step_table1"].toObject(), si = mo["sine_preview_table1"].toObject();
    md += "| run on the model | overshoot | rise | settling | RMS error | peak duty |\n| --- | --- | --- | --- | --- | --- |\n";
    md += QStringLiteral("| 2 m step, Table 1 | %1 % | %2 s | %3 s | — | %4 % |\n")
              .arg(num(st["overshoot_percent"], 1), num(st["rise_time_s"], 2), num(st["settling_time_s"], 2), num(st["peak_duty_percent"], 0));
    md += QStringLiteral("| 2 m sine with preview, Table 1 | — | — | — | %1 m | %2 % |\n\n")
              .arg(num(si["rms_error_m"], 3), num(si["peak_duty_percent"], 0));
    md += "Table 1 (first row) against neighbouring tunings, on the same model (settling −1: not within "
          "2 % in 15 s; ✓: meets issue 7's 10 % overshoot or 0.02 m sine target):\n\n";
    md += "| Np | Nc | R | step overshoot | rise | settling | peak duty | sine RMS, preview |\n";
    md += "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& v : mo["tunings"].toArray()) {
      const QJsonObject t = v.toObject();
      const double os = t["step_overshoot_percent"].toDouble(), rms = t["sine_preview_rms_error_m"].toDouble();
      md += QStringLiteral("| %1 | %2 | %3 | %4 %%5 | %6 s | %7 s | %8 % | %9 m%10 |\n")
                .arg(t["Np"].toInt()).arg(t["Nc"].toInt()).arg(t["R"].toDouble())
                .arg(num(os, 1), os <= 10.0 ? " ✓" : "", num(t["step_rise_time_s"], 2), num(t["step_settling_time_s"], 2),
                     num(t["step_peak_duty_percent"], 0), num(rms, 3), rms <= 0.02 ? " ✓" : "");
    }
    md += "\n";
  }
  QFile f(path);
  if (!f.open(QIODevice::WriteOnly | QIODevice::Truncate | QIODevice::Text)) return Step::fail(kDataError, QStringLiteral("cannot write %1").arg(path));
  f.write(md.toUtf8());
  return {};
}

}  // namespace motorlab::app::workflow
