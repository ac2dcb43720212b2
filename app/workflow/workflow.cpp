#include "app/workflow/workflow.hpp"

#include <QDir>
#include <QEventLoop>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QTimer>
#include <cmath>

#include "app/link/serial_link.hpp"
#include "app/link/sim_link.hpp"
#include "core/ident/pem.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "core/model/analysis.hpp"
#include "core/mpc/closed_loop.hpp"
#include "core/signal/metrics.hpp"

namespace motorlab::app::workflow {

namespace {

constexpr double kTs = 0.02;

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

QJsonArray toJson(const Eigen::VectorXd& v) {
  QJsonArray a;
  for (Eigen::Index i = 0; i < v.size(); ++i) a.append(v[i]);
  return a;
}

}  // namespace

Step connectDevice(const QString& spec, std::unique_ptr<DeviceLink>& link, int timeoutMs) {
  if (spec == "sim" || spec.startsWith("sim:")) {
    auto sim = std::make_unique<SimLink>();
    double scale = 50.0;
    if (spec.startsWith("sim:")) {
      bool ok = false;
      scale = spec.mid(4).toDouble(&ok);
      if (!ok || !(scale > 0) || scale > 200) return Step::fail(kUsage, QStringLiteral("--device sim:SCALE needs a time scale in (0, 200], got '%1'").arg(spec.mid(4)));
    }
    sim->setTimeScale(scale);
    link = std::move(sim);
  } else if (spec == "qemu") {
    return Step::fail(kUsage, QStringLiteral("--device qemu: start the QEMU image with tools/run-qemu.sh and pass the pty path it prints"));
  } else if (spec.isEmpty()) {
    return Step::fail(kUsage, QStringLiteral("--device needs sim, sim:SCALE or a serial port path"));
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
    link->close();
    return Step::fail(kDeviceError, QStringLiteral("%1 did not answer HELLO within %2 ms").arg(link->description()).arg(timeoutMs));
  }
  return {};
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

Step identifyModel(const QString& csv, const IdentifySettings& s, ident::ModelFile& out,
                   const Progress& progress) {
  auto data = ident::readCsv(csv.toStdString());
  if (!data.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(csv, QString::fromStdString(data.error().message)));
  ident::Dataset d = data.value();
  if (s.smoothHz > 0) {
    if (const ident::Error e = ident::lowpassDataset(d, 2, s.smoothHz); e.code != ErrorCode::kOk) {
      return Step::fail(kDataError, QString::fromStdString(e.message));
    }
  }
  ident::IdentifyOptions opt;
  opt.order = s.order;
  opt.refine = s.refine;
  opt.pem.progress = [&](const ident::PemProgress& p) {
    if (progress) progress(QStringLiteral("identify: PEM iteration %1, cost %2").arg(p.iteration).arg(p.cost, 0, 'g', 4));
    return true;
  };
  if (progress) progress(QStringLiteral("identify: subspace start, order %1").arg(s.order));
  const auto fit = ident::identify(d, opt);
  if (!fit.ok()) return Step::fail(kDataError, QStringLiteral("identification failed: %1").arg(QString::fromStdString(fit.error().message)));
  const ident::IdentifyResult& r = fit.value();
  out = ident::ModelFile{};
  if (r.pem.continuous.nx() > 0) {
    out.continuous = r.pem.continuous;
    out.K = r.pem.K;
    out.x0 = r.pem.x0;
  } else {
    model::StateSpaceXd c;
    if (const Status st = model::d2cZoh(r.subspace.model, c); !st.ok()) return Step::fail(kDataError, QString::fromLatin1(st.message));
    out.continuous = c;
  }
  out.ts = d.ts;
  out.inputs = d.inputs;
  out.outputs = d.outputs;
  out.fit_estimation = r.fit;
  out.method = QStringLiteral("subspace (horizon %1) + PEM, order %2, inputs and outputs low-passed at %3 Hz")
                   .arg(r.horizon).arg(s.order).arg(s.smoothHz).toStdString();
  out.dataset = d.metadata;
  return {};
}

Step validateModel(const ident::ModelFile& m, const QString& csv, Eigen::VectorXd& fit, bool& diverged) {
  const auto data = ident::readCsv(csv.toStdString());
  if (!data.ok()) return Step::fail(kDataError, QStringLiteral("%1: %2").arg(csv, QString::fromStdString(data.error().message)));
  const auto d = m.discrete();
  if (!d.ok()) return Step::fail(kDataError, QString::fromStdString(d.error().message));
  if (std::abs(data.value().ts - m.ts) > 1e-9) return Step::fail(kDataError, QStringLiteral("%1: Ts %2 s differs from the model's %3 s").arg(csv).arg(data.value().ts).arg(m.ts));
  const auto c = ident::compare(d.value(), data.value().u, data.value().y);
  if (!c.ok()) return Step::fail(kDataError, QString::fromStdString(c.error().message));
  fit = c.value().fit;
  diverged = c.value().diverged;
  return {};
}

namespace {
// The host MPC's configuration for the settings a SET_MPC carries.
mpc::HostMpc::Config hostConfig(const protocol::SetMpc& m, int ny) {
  mpc::HostMpc::Config c;
  c.np = m.np;
  c.nc = m.nc;
  c.outputWeight.resize(ny);
  for (int i = 0; i < ny; ++i) c.outputWeight[i] = m.outputWeight[static_cast<std::size_t>(i)];
  c.inputWeight = m.rWeight;
  c.uMin.setConstant(1, m.uMin);
  c.uMax.setConstant(1, m.uMax);
  c.duMin.setConstant(1, m.duMin);
  c.duMax.setConstant(1, m.duMax);
  return c;
}

bool fitsHostMpc(const model::StateSpaceXd& d) {
  return d.nx() <= mpc::HostMpc::kMaxNx && d.nu() <= mpc::HostMpc::kMaxNu && d.ny() <= mpc::HostMpc::kMaxNy;
}
}  // namespace

Step designController(const model::StateSpaceXd& d, const protocol::SetMpc& settings, QJsonObject& out) {
  if (!fitsHostMpc(d)) return Step::fail(kDataError, QStringLiteral("the model (nx %1, ny %2) exceeds the MPC's maxima").arg(d.nx()).arg(d.ny()));
  auto c = std::make_unique<mpc::HostMpc>();
  mpc::HostMpc::Model m;
  m.A = d.A; m.B = d.B; m.C = d.C; m.D = d.D; m.ts = d.ts;
  if (const Status s = c->setup(m, hostConfig(settings, d.ny())); !s.ok()) return Step::fail(kUsage, QString::fromLatin1(s.message));
  QJsonArray ky, kmpc;
  for (Eigen::Index i = 0; i < c->Ky().cols(); ++i) ky.append(c->Ky()(0, i));
  for (Eigen::Index i = 0; i < c->Kmpc().cols(); ++i) kmpc.append(c->Kmpc()(0, i));
  out = QJsonObject{{"format", "motorlab-controller"}, {"Np", settings.np}, {"Nc", settings.nc},
                    {"R", settings.rWeight}, {"output_weights", QJsonArray{settings.outputWeight[0], settings.outputWeight[1]}},
                    {"u_limits_percent", QJsonArray{settings.uMin, settings.uMax}},
                    {"du_limits_percent", QJsonArray{settings.duMin, settings.duMax}},
                    {"Ts_s", d.ts}, {"constraints", c->constraintCount()}, {"Ky", ky}, {"Kmpc", kmpc}};
  return {};
}

Step simulateOnModel(const model::StateSpaceXd& d, const protocol::SetMpc& settings,
                     const protocol::SetReference& reference, double duration, QJsonObject& metrics) {
  if (!fitsHostMpc(d)) return Step::fail(kDataError, QStringLiteral("the model exceeds the MPC's maxima"));
  signal::ReferenceSpec<double> r;
  r.kind = reference.kind == protocol::ReferenceKind::kSine ? signal::ReferenceKind::kSine : signal::ReferenceKind::kStep;
  r.amplitude = reference.amplitude;
  r.period = reference.period;
  mpc::ClosedLoopOptions opt;
  opt.duration = duration;
  opt.preview = (settings.flags & protocol::SetMpc::kFlagReferencePreview) != 0;
  mpc::ClosedLoopTrace trace;
  if (const Status s = mpc::simulateClosedLoop(d, hostConfig(settings, d.ny()), r, opt, trace); !s.ok()) {
    return Step::fail(kUsage, QString::fromLatin1(s.message));
  }
  std::vector<protocol::Telemetry> samples(trace.t.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    samples[k].measuredPosition = static_cast<float>(trace.position[k]);
    samples[k].estimatedPosition = static_cast<float>(trace.position[k]);
    samples[k].reference = static_cast<float>(trace.reference[k]);
    samples[k].qpIterations = static_cast<std::uint16_t>(trace.solveIterations[k]);
  }
  metrics = trackingMetrics(samples, reference);
  double peak = 0;
  for (double u : trace.u) peak = std::max(peak, std::abs(u));
  metrics["peak_duty_percent"] = peak;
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
                            const protocol::SetReference& reference) {
  QJsonObject m;
  const std::size_t n = samples.size();
  if (n == 0) return m;
  std::vector<double> meas(n), est(n), ref(n);
  double itMax = 0, itSum = 0, solveMax = 0, solveSum = 0;
  for (std::size_t k = 0; k < n; ++k) {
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
    const auto s = signal::stepMetrics(meas.data(), n, kTs, 0.0, target);
    m["rise_time_s"] = s.riseTime;
    m["overshoot_percent"] = s.overshoot;
    m["settling_time_s"] = s.settlingTime;
    m["final_error_m"] = std::abs(s.finalError);
  } else {
    // After the first period, so the start-up transient is not scored.
    const auto skip = std::min<std::size_t>(n - 1, static_cast<std::size_t>(reference.period / kTs));
    m["rms_error_m"] = signal::rmsError(meas.data(), ref.data(), n, skip);
    m["max_error_m"] = signal::maxAbsError(meas.data(), ref.data(), n, skip);
  }
  m["estimate_rms_error_m"] = signal::rmsError(est.data(), meas.data(), n);
  m["estimate_drift_m"] = std::abs(est.back() - meas.back());
  m["qp_iterations_max"] = itMax;
  m["qp_iterations_mean"] = itSum / static_cast<double>(n);
  m["solve_time_us_max"] = solveMax;
  m["solve_time_us_mean"] = solveSum / static_cast<double>(n);
  return m;
}

Step replicate(const QString& deviceSpec, const QString& dir, const Progress& progress,
               QJsonObject& metrics) {
  QDir root(dir);
  if (!root.mkpath("experiments") || !root.mkpath("models") || !root.mkpath("runs")) {
    return Step::fail(kDataError, QStringLiteral("cannot create %1").arg(dir));
  }
  const QString estimation = root.filePath("experiments/estimation.csv");
  const QString validation = root.filePath("experiments/validation.csv");
  for (const QString& f : {estimation, validation}) QFile::remove(f);

  // 1. Two random-PWM experiments: one to estimate on, one to validate on.
  std::unique_ptr<DeviceLink> link;
  if (Step s = connectDevice(deviceSpec, link); !s.ok()) return s;
  protocol::StartExcitation ex;  // 60 s, levels 15..60 %, holds 5..25 samples
  ex.seed = 1;
  if (progress) progress("replicate: estimation experiment (60 s random PWM)");
  if (Step s = runExperiment(*link, ex, estimation, progress); !s.ok()) return s;
  ex.seed = 2;
  if (progress) progress("replicate: validation experiment (60 s random PWM, another seed)");
  if (Step s = runExperiment(*link, ex, validation, progress); !s.ok()) return s;
  link->close();  // identification blocks this thread; the device must not see a silent link

  // 2. Order-4 model, smoothed like the paper's speed, validated on the other run.
  ident::ModelFile model;
  if (Step s = identifyModel(estimation, {}, model, progress); !s.ok()) return s;
  Eigen::VectorXd fit;
  bool diverged = false;
  if (Step s = validateModel(model, validation, fit, diverged); !s.ok()) return s;
  model.fit_validation = fit;
  if (const ident::Error e = ident::writeModelJson(model, root.filePath("models/model.json").toStdString()); e.code != ErrorCode::kOk) {
    return Step::fail(kDataError, QString::fromStdString(e.message));
  }
  QJsonObject identification;
  identification["order"] = 4;
  identification["fit_estimation_percent"] = toJson(model.fit_estimation);
  identification["fit_validation_percent"] = toJson(fit);
  identification["validation_diverged"] = diverged;
  metrics["identification"] = identification;
  const auto discrete = model.discrete();
  if (!discrete.ok()) return Step::fail(kDataError, QString::fromStdString(discrete.error().message));

  // 3. Table 1 MPC, sensorless and with encoder feedback, on a 2 m step and a 2 m sine.
  if (Step s = connectDevice(deviceSpec, link); !s.ok()) return s;
  struct RunSpec {
    const char* name;
    protocol::ReferenceKind kind;
    bool preview;
    protocol::EstimatorKind estimator;
    double duration;
  };
  const RunSpec runs[] = {
      {"step_sensorless", protocol::ReferenceKind::kStep, false, protocol::EstimatorKind::kSensorless, 15},
      {"sine_sensorless", protocol::ReferenceKind::kSine, false, protocol::EstimatorKind::kSensorless, 30},
      {"sine_sensorless_preview", protocol::ReferenceKind::kSine, true, protocol::EstimatorKind::kSensorless, 30},
      {"step_encoder", protocol::ReferenceKind::kStep, false, protocol::EstimatorKind::kKalman, 15},
      {"sine_encoder_preview", protocol::ReferenceKind::kSine, true, protocol::EstimatorKind::kKalman, 30},
  };
  QJsonObject tracking;
  for (const RunSpec& r : runs) {
    TrackPlan plan;
    plan.model = discrete.value();
    plan.mpc.flags = r.preview ? protocol::SetMpc::kFlagReferencePreview : 0;
    plan.estimator.kind = r.estimator;
    plan.reference.kind = r.kind;
    plan.reference.amplitude = 2.0f;
    plan.reference.period = 10.0f;
    plan.duration = r.duration;
    const QString path = root.filePath(QStringLiteral("runs/%1.csv").arg(r.name));
    QFile::remove(path);
    if (progress) progress(QStringLiteral("replicate: %1").arg(r.name));
    std::vector<protocol::Telemetry> samples;
    if (Step s = runTracking(*link, plan, path, progress, samples); !s.ok()) return s;
    tracking[r.name] = trackingMetrics(samples, plan.reference);
  }
  metrics["tracking"] = tracking;
  QJsonObject settings;
  settings["Np"] = 30;
  settings["Nc"] = 4;
  settings["Ts_s"] = kTs;
  settings["R"] = 0.1;
  settings["output_weights"] = QJsonArray{1.0, 0.0};
  settings["duty_limits_percent"] = QJsonArray{-100.0, 100.0};
  metrics["mpc"] = settings;
  metrics["device"] = link->description();

  QFile out(root.filePath("metrics.json"));
  if (!out.open(QIODevice::WriteOnly | QIODevice::Truncate)) return Step::fail(kDataError, QStringLiteral("cannot write %1").arg(out.fileName()));
  out.write(QJsonDocument(metrics).toJson());
  return writeReport(root.filePath("report.md"), metrics);
}

Step writeReport(const QString& path, const QJsonObject& metrics) {
  const QJsonObject id = metrics["identification"].toObject();
  const QJsonObject tr = metrics["tracking"].toObject();
  const auto num = [](const QJsonValue& v, int decimals) { return QString::number(v.toDouble(), 'f', decimals); };
  QString md;
  md += "# Paper replication\n\n";
  md += QStringLiteral("Device: %1. Data, model and runs are in this folder; `metrics.json` holds every "
                       "number below.\n\n").arg(metrics["device"].toString());
  md += "## Settings (the paper's Table 1)\n\n| parameter | paper | here |\n| --- | --- | --- |\n";
  md += "| prediction horizon Np | 30 | 30 |\n| control horizon Nc | 4 | 4 |\n| sampling time Ts | 0.02 s | 0.02 s |\n";
  md += "| R (on ΔU) | 0.1 | 0.1 |\n| Q | I(4×4) | output weights position 1, speed 0 |\n";
  md += "| duty limits | — | −100…100 % |\n\n";
  md += "## Identification (order 4, random PWM, inputs and outputs low-passed alike)\n\n";
  md += "| output | fit, estimation run | fit, validation run | target |\n| --- | --- | --- | --- |\n";
  const QJsonArray fe = id["fit_estimation_percent"].toArray(), fv = id["fit_validation_percent"].toArray();
  md += QStringLiteral("| position | %1 % | %2 % | ≥ 97 % |\n").arg(num(fe[0], 2), num(fv[0], 2));
  md += QStringLiteral("| speed | %1 % | %2 % | ≥ 85 % |\n\n").arg(num(fe[1], 2), num(fv[1], 2));
  md += "## Tracking, judged against the encoder\n\n";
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
  md += "\nTargets (issue 7): sensorless step final error ≤ 0.10 m and overshoot ≤ 10 %; sensorless "
        "sine RMS ≤ 0.15 m with preview; encoder feedback ≤ 0.02 m.\n";
  QFile f(path);
  if (!f.open(QIODevice::WriteOnly | QIODevice::Truncate | QIODevice::Text)) return Step::fail(kDataError, QStringLiteral("cannot write %1").arg(path));
  f.write(md.toUtf8());
  return {};
}

}  // namespace motorlab::app::workflow
