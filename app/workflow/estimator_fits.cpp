#include "app/workflow/estimator_fits.hpp"

#include <cmath>

#include "core/ident/friction.hpp"
#include "core/ident/preprocess.hpp"
#include "core/model/analysis.hpp"
#include "core/sim/rig.hpp"

namespace motorlab::app::workflow {

std::vector<ExperimentRun> identificationRuns() {
  const auto segments = sim::identificationExperiment();
  const ExperimentRun runs[] = {
      {QStringLiteral("random-pwm"),
       QStringLiteral("random PWM, levels 40..60 % held 5..25 samples, 60 s (the linear fit)"), {}},
      {QStringLiteral("friction-map"),
       QStringLiteral("slow pairs of levels alternating in sign to ±25 %, 1 s each, 40 s (the "
                      "friction levels)"),
       {}},
      {QStringLiteral("dead-band"),
       QStringLiteral("fine alternating pairs to ±6 % in 0.1 % steps, 19.2 s (the dead band, "
                      "from the current)"),
       {}},
  };
  std::vector<ExperimentRun> out;
  for (std::size_t i = 0; i < segments.size() && i < std::size(runs); ++i) {
    ExperimentRun r = runs[i];
    r.excitation = startExcitationOf(segments[i]);
    out.push_back(r);
  }
  return out;
}

namespace {

// Whether the input is held at 0 < |u| <= kSlowLevel for kSlowHoldSeconds somewhere.
bool hasSlowSegment(const ident::Dataset& d) {
  const auto needed = static_cast<Eigen::Index>(std::ceil(kSlowHoldSeconds / d.ts));
  Eigen::Index held = 0;
  for (Eigen::Index k = 0; k < d.u.cols(); ++k) {
    const double u = d.u(0, k);
    const bool slow = u != 0.0 && std::abs(u) <= kSlowLevel;
    held = slow && k > 0 && u == d.u(0, k - 1) ? held + 1 : (slow ? 1 : 0);
    if (held >= needed) return true;
  }
  return false;
}

}  // namespace

Step identifyEstimatorFits(const QStringList& recordings, ident::ModelFile& model,
                           const Progress& progress, QStringList* notes) {
  if (recordings.isEmpty())
    return Step::fail(kUsage, QStringLiteral("the friction-aware fit needs recordings"));
  sim::Recording recording;
  // A run CSV does not say which sensor read it: the clipping range is the default sensor's.
  if (Step s = rigRecording(recordings, protocol::SetRig{}, recording); !s.ok()) return s;
  if (!hasSlowSegment(recording.motion)) {
    return Step::fail(
        kDataError,
        QStringLiteral("%1: no slow low-amplitude segment (the duty held at most %2 % for %3 s or "
                       "longer), which the friction-aware fit needs: record the friction map "
                       "(motorlab-cli experiment --excitation friction-map, or the Experiment "
                       "page's identification experiment) and give it too")
            .arg(recordings.join(", "))
            .arg(kSlowLevel)
            .arg(kSlowHoldSeconds));
  }
  sim::RigIdentifyOptions options;  // the replication's
  // The friction-aware fit at the linear model's order (--order, or the one selected).
  if (model.continuous.nx() > 0) options.order = static_cast<int>(model.continuous.nx());
  // identifyRig's own linear model is not used (the caller's is): the cheapest fit it takes.
  options.linearHorizons = {10};
  options.linearPemIterations = 1;
  if (progress)
    progress(QStringLiteral("identify: friction-aware fit and the armature's constants"));
  const auto fitted = sim::identifyRig(recording, options);
  if (!fitted.ok())
    return Step::fail(kDataError, QStringLiteral("friction-aware fit: %1")
                                      .arg(QString::fromStdString(fitted.error().message)));
  ident::ModelFriction friction;
  friction.friction = fitted.value().friction;
  friction.discrete = fitted.value().frictionLinear;
  model.armature = fitted.value().motor;
  if (!model.armature && notes != nullptr)
    *notes << QStringLiteral(
        "the recordings have no current and supply columns (a board without current sensing): "
        "the friction fit's dead band is 0 and there are no armature constants (R, L, Ke)");
  // Its fit on the estimation run (the first recording), where the linear model's is reported.
  const Eigen::Index first = recording.segmentStarts.size() > 1 ? recording.segmentStarts[1]
                                                                : recording.motion.u.cols();
  const auto estimation = ident::trim(recording.motion, 0, first);
  if (estimation.ok()) {
    const auto c = ident::simulateWithFriction(friction.discrete, friction.friction,
                                               estimation.value().u, estimation.value().y);
    if (c.ok()) friction.fit = c.value().fit;
  }
  model.friction = friction;
  return {};
}

Step estimatorModelsOf(const ident::ModelFile& model, EstimatorModels& out, double ts) {
  ident::ModelFile at = model;
  if (ts > 0) at.ts = ts;
  const auto discrete = at.discrete();
  if (!discrete.ok()) return Step::fail(kDataError, QString::fromStdString(discrete.error().message));
  out = EstimatorModels{};
  out.linear = discrete.value();
  if (model.friction) {
    ident::FrictionFit fit;
    fit.discrete = model.friction->discrete;
    if (std::abs(at.ts - model.ts) > 1e-12 * model.ts) {
      model::StateSpaceXd continuous;
      Status s = model::d2cZoh(model.friction->discrete, continuous);
      if (s.ok()) s = model::c2dZoh(continuous, at.ts, fit.discrete);
      if (!s.ok())
        return Step::fail(kDataError,
                          QStringLiteral("the friction-aware fit (at Ts %1 s) cannot be resampled "
                                         "at the device's %2 s: %3")
                              .arg(model.ts)
                              .arg(at.ts)
                              .arg(QString::fromLatin1(s.message)));
    }
    fit.friction = model.friction->friction;
    fit.fit = model.friction->fit;
    out.friction = fit;
  }
  if (model.armature) out.motor = *model.armature;
  return {};
}

}  // namespace motorlab::app::workflow
