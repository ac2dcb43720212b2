#include "ui/workflow/identify_worker.hpp"

#include <QElapsedTimer>
#include <QThread>
#include <algorithm>
#include <cmath>

#include "core/ident/pem.hpp"
#include "core/model/analysis.hpp"

namespace motorlab::ui {

namespace {
QString text(const std::string& s) {
  return QString::fromStdString(s);
}
}  // namespace

void removeOffsets(IdentifySettings::Offsets offsets, ident::Dataset* estimation,
                   ident::Dataset* validation) {
  if (offsets == IdentifySettings::Offsets::kInputMean && estimation != nullptr &&
      estimation->size() > 0) {
    const Eigen::VectorXd mean = estimation->u.rowwise().mean();
    estimation->u.colwise() -= mean;
    if (validation != nullptr && validation->nu() == mean.size()) validation->u.colwise() -= mean;
  } else if (offsets == IdentifySettings::Offsets::kInitialOutputs) {
    for (ident::Dataset* ds : {estimation, validation}) {
      if (ds == nullptr || ds->size() == 0) continue;
      const Eigen::VectorXd first = ds->y.col(0);
      ds->y.colwise() -= first;
    }
  }
}

ident::Expected<ident::Comparison> compareModel(const ident::ModelFile& model,
                                                const ident::Dataset& data) {
  if (data.nu() != model.continuous.nu() || data.ny() != model.continuous.ny()) {
    return ident::Error{ErrorCode::kDimensionMismatch,
                        "the data has " + std::to_string(data.nu()) + " input(s) and " +
                            std::to_string(data.ny()) + " output(s), the model " +
                            std::to_string(model.continuous.nu()) + " and " +
                            std::to_string(model.continuous.ny())};
  }
  if (std::abs(data.ts - model.ts) > 1e-9 * model.ts) {
    return ident::Error{ErrorCode::kInvalidArgument, "the data's Ts " + std::to_string(data.ts) +
                                                         " s differs from the model's " +
                                                         std::to_string(model.ts) + " s"};
  }
  const auto discrete = model.discrete();
  if (!discrete.ok()) return discrete.error();
  return ident::compare(discrete.value(), data.u, data.y);
}

IdentifyWorker::IdentifyWorker(QObject* parent) : QObject(parent) {}

IdentifyWorker::~IdentifyWorker() {
  if (m_thread != nullptr) {
    m_cancel = true;
    m_thread->wait();
    delete m_thread;
  }
}

bool IdentifyWorker::start(IdentifyRequest request) {
  if (m_thread != nullptr) return false;
  m_cancel = false;
  m_cancelled = false;
  m_error.clear();
  auto req = std::make_shared<const IdentifyRequest>(std::move(request));
  auto pending = std::make_shared<IdentifyResult>();
  auto error = std::make_shared<QString>();
  auto ok = std::make_shared<bool>(false);
  // `this` outlives the thread: the destructor waits for it.
  m_thread = QThread::create([this, req, pending, error, ok] {
    *ok = run(*req, *pending, *error, &m_cancel, [this](double f, const QString& t) {
      QMetaObject::invokeMethod(
          this, [this, f, t] { emit progress(f, t); }, Qt::QueuedConnection);
    });
  });
  // Queued to this thread, after every progress event the fit posted.
  connect(m_thread, &QThread::finished, this, [this, pending, error, ok] {
    m_thread->deleteLater();
    m_thread = nullptr;
    if (*ok) {
      m_result = pending;
    } else {
      m_error = *error;
      m_cancelled = m_cancel.load();
    }
    emit finished(*ok);
  });
  m_thread->start();
  return true;
}

void IdentifyWorker::cancel() {
  if (m_thread != nullptr) m_cancel = true;
}

bool IdentifyWorker::run(const IdentifyRequest& r, IdentifyResult& out, QString& error,
                         const std::atomic<bool>* cancel, const ProgressFn& progress) {
  QElapsedTimer clock;
  clock.start();
  const auto report = [&](double f, const QString& t) {
    if (progress) progress(f, t);
  };
  const auto cancelled = [&] { return cancel != nullptr && cancel->load(); };
  const auto fail = [&](const QString& message) {
    error = message;
    return false;
  };
  const IdentifySettings& s = r.settings;
  if (const ident::Error e = ident::validateDataset(r.estimation); e.code != ErrorCode::kOk)
    return fail(QStringLiteral("estimation data: %1").arg(text(e.message)));
  const bool haveValidation = r.validation.size() > 0;
  if (haveValidation) {
    if (const ident::Error e = ident::validateDataset(r.validation); e.code != ErrorCode::kOk)
      return fail(QStringLiteral("validation data: %1").arg(text(e.message)));
    if (r.validation.nu() != r.estimation.nu() || r.validation.ny() != r.estimation.ny())
      return fail(QStringLiteral("validation data: %1 input(s) and %2 output(s), the estimation "
                                 "data %3 and %4")
                      .arg(r.validation.nu())
                      .arg(r.validation.ny())
                      .arg(r.estimation.nu())
                      .arg(r.estimation.ny()));
    if (std::abs(r.validation.ts - r.estimation.ts) > 1e-9 * r.estimation.ts)
      return fail(QStringLiteral("validation data: Ts %1 s differs from the estimation data's %2 s")
                      .arg(r.validation.ts)
                      .arg(r.estimation.ts));
  }
  if (s.order < 1) return fail(QStringLiteral("order: must be at least 1, got %1").arg(s.order));
  if (s.decimate < 1)
    return fail(
        QStringLiteral("decimation: the factor must be at least 1, got %1").arg(s.decimate));
  const double nyquist = 0.5 / r.estimation.ts;
  if (s.smoothHz < 0 || s.smoothHz >= nyquist)
    return fail(QStringLiteral("smoothing: %1 Hz must be within 0 (off) and the Nyquist "
                               "frequency %2 Hz")
                    .arg(s.smoothHz)
                    .arg(nyquist));

  // --- Preprocessing -----------------------------------------------------------------------
  report(0.02, QStringLiteral("preprocessing"));
  ident::Dataset est = r.estimation;
  ident::Dataset val = r.validation;
  removeOffsets(s.offsets, &est, haveValidation ? &val : nullptr);
  ident::Dataset fitData = est;
  if (s.smoothHz > 0) {
    if (const ident::Error e = ident::lowpassDataset(fitData, 2, s.smoothHz);
        e.code != ErrorCode::kOk)
      return fail(QStringLiteral("smoothing: %1").arg(text(e.message)));
  }
  if (s.decimate > 1) {
    auto d = ident::decimateDataset(fitData, s.decimate);
    if (!d.ok()) return fail(QStringLiteral("decimation: %1").arg(text(d.error().message)));
    fitData = std::move(d.value());
  }
  if (cancelled()) return fail(QStringLiteral("cancelled"));

  // --- Subspace start and prediction-error refinement ----------------------------------------
  ident::IdentifyOptions opt;
  opt.order = s.order;
  opt.max_order = std::max(opt.max_order, s.order);
  if (s.horizon > 0) opt.horizons = {s.horizon};
  if (s.weighting >= 0) opt.weightings = {static_cast<ident::Weighting>(s.weighting)};
  opt.refine = s.refine;
  opt.pem.max_iterations = std::max(1, s.maxIterations);
  opt.pem.integrators = s.pinIntegrator ? 1 : 0;
  opt.pem.cancel = cancel;
  opt.pem.progress = [&](const ident::PemProgress& p) {
    const double f = std::min(1.0, static_cast<double>(p.iteration) / opt.pem.max_iterations);
    report(0.15 + 0.8 * f, QStringLiteral("PEM iteration %1 of at most %2, cost %3")
                               .arg(p.iteration)
                               .arg(opt.pem.max_iterations)
                               .arg(p.cost, 0, 'g', 4));
    return !cancelled();
  };
  report(0.05, QStringLiteral("subspace candidates, order %1").arg(s.order));
  const auto fit = ident::identify(fitData, opt);
  if (cancelled() || (!fit.ok() && fit.error().code == ErrorCode::kCancelled))
    return fail(QStringLiteral("cancelled"));
  if (!fit.ok())
    return fail(QStringLiteral("identification failed: %1").arg(text(fit.error().message)));
  const ident::IdentifyResult& res = fit.value();

  ident::ModelFile& m = out.model;
  m = ident::ModelFile{};
  if (res.pem.continuous.nx() > 0) {
    m.continuous = res.pem.continuous;
    m.x0 = res.pem.x0;
    // A predictor gain belongs to the Ts it was fitted at.
    if (s.decimate == 1) m.K = res.pem.K;
  } else {
    model::StateSpaceXd c;
    if (const Status st = model::d2cZoh(res.subspace.model, c); !st.ok())
      return fail(QStringLiteral("the subspace model has no continuous form: %1")
                      .arg(QString::fromLatin1(st.message)));
    m.continuous = c;
    m.x0 = res.subspace.x0;
  }
  m.ts = r.estimation.ts;
  m.inputs = r.estimation.inputs;
  m.outputs = r.estimation.outputs;
  QString method = QStringLiteral("subspace (%1, horizon %2)")
                       .arg(QString::fromLatin1(ident::weightingName(res.weighting)))
                       .arg(res.horizon);
  if (s.refine)
    method += QStringLiteral(" + PEM (simulation focus%1)")
                  .arg(s.pinIntegrator ? QStringLiteral(", integrator pinned") : QString());
  method += QStringLiteral(", order %1").arg(s.order);
  if (s.smoothHz > 0)
    method += QStringLiteral(", inputs and outputs low-passed at %1 Hz").arg(s.smoothHz);
  if (s.decimate > 1) method += QStringLiteral(", decimated by %1").arg(s.decimate);
  if (s.offsets == IdentifySettings::Offsets::kInputMean)
    method += QStringLiteral(", input mean removed");
  if (s.offsets == IdentifySettings::Offsets::kInitialOutputs)
    method += QStringLiteral(", outputs started at 0");
  m.method = method.toStdString();
  m.dataset = r.estimation.metadata;

  // --- Judged on the unfiltered data -------------------------------------------------------------
  report(0.96, QStringLiteral("validating"));
  auto ce = compareModel(m, est);
  if (!ce.ok())
    return fail(QStringLiteral("simulating the model on the estimation data: %1")
                    .arg(text(ce.error().message)));
  out.estimation = ce.value();
  m.fit_estimation = out.estimation.fit;
  if (haveValidation) {
    auto cv = compareModel(m, val);
    if (!cv.ok())
      return fail(QStringLiteral("simulating the model on the validation data: %1")
                      .arg(text(cv.error().message)));
    out.validation = cv.value();
    m.fit_validation = out.validation.fit;
  }
  out.singularValues = res.subspace.singular_values;
  out.horizon = res.horizon;
  out.weighting = QString::fromLatin1(ident::weightingName(res.weighting));
  out.pemIterations = res.pem.iterations;
  out.estimationData = std::move(est);
  out.validationData = std::move(val);
  out.seconds = static_cast<double>(clock.nsecsElapsed()) * 1e-9;
  report(1.0, QStringLiteral("done"));
  return true;
}

}  // namespace motorlab::ui
