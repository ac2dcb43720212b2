#include "app/workflow/tune_to_spec.hpp"

#include <QJsonArray>
#include <algorithm>
#include <cmath>

namespace motorlab::app::workflow {

namespace {

// A step that never settles scores as far beyond any settling limit.
constexpr double kNeverSettled = 1e3;
constexpr double kUnusable = 1e9;  // a rig run the device logic refused or stopped
// The rig costs about this many model runs (10 kHz plant sub-steps under the device logic).
constexpr double kRigCost = 8.0;

struct Key {
  const char* name;
  double lo, hi;  // allowed [lo, hi] (lo itself only when zeroAllowed)
  bool zeroAllowed;
  const char* allowed;
  std::optional<double> TuneSpec::*field;
};
constexpr Key kKeys[] = {
    {"overshoot", 0, 1000, true, "a number in [0, 1000] %", &TuneSpec::overshootPercent},
    {"settling", 0, 3600, false, "a number in (0, 3600] s", &TuneSpec::settlingS},
    {"rms", 0, 100, false, "a number in (0, 100] m", &TuneSpec::sineRmsM},
    {"duty", 0, 100, false, "a number in (0, 100] %", &TuneSpec::peakDutyPercent},
    {"du", 0, 200, false, "a number in (0, 200] %/sample", &TuneSpec::duLimitPercent},
};

QString number(double v) {
  return QString::number(v, 'g', 4);
}

TuneMetrics metricsOf(const QJsonObject& step, const QJsonObject& sine) {
  TuneMetrics m;
  m.overshootPercent = step["overshoot_percent"].toDouble();
  m.settlingS = step["settling_time_s"].toDouble(-1);
  m.sineRmsM = sine["rms_error_m"].toDouble();
  m.peakDutyPercent =
      std::max(step["peak_duty_percent"].toDouble(), sine["peak_duty_percent"].toDouble());
  m.peakDuPercent = std::max(step["peak_du_percent"].toDouble(), sine["peak_du_percent"].toDouble());
  return m;
}

// The worst metric over its limit (<= 1: every stated limit holds), and what misses.
double score(const TuneSpec& spec, const TuneMetrics& m, QStringList* misses) {
  double worst = 0;
  const auto judge = [&](const std::optional<double>& limit, double ratio, const QString& what) {
    if (!limit) return;
    worst = std::max(worst, ratio);
    if (ratio > 1 && misses != nullptr) *misses << what;
  };
  if (spec.overshootPercent) {
    const double v = std::max(0.0, m.overshootPercent);
    judge(spec.overshootPercent, v / std::max(*spec.overshootPercent, 1e-9),
          QStringLiteral("overshoot %1 % > %2 %").arg(v, 0, 'f', 1).arg(number(*spec.overshootPercent)));
  }
  if (spec.settlingS) {
    const bool never = m.settlingS < 0;
    judge(spec.settlingS, never ? kNeverSettled : m.settlingS / *spec.settlingS,
          never ? QStringLiteral("the step did not settle")
                : QStringLiteral("settling %1 s > %2 s").arg(m.settlingS, 0, 'f', 2).arg(number(*spec.settlingS)));
  }
  if (spec.sineRmsM) {
    judge(spec.sineRmsM, m.sineRmsM / *spec.sineRmsM,
          QStringLiteral("sine RMS %1 m > %2 m").arg(m.sineRmsM, 0, 'f', 3).arg(number(*spec.sineRmsM)));
  }
  if (spec.peakDutyPercent) {
    judge(spec.peakDutyPercent, m.peakDutyPercent / *spec.peakDutyPercent,
          QStringLiteral("peak duty %1 % > %2 %").arg(m.peakDutyPercent, 0, 'f', 1).arg(number(*spec.peakDutyPercent)));
  }
  if (spec.duLimitPercent) {
    // Imposed as a constraint; held to 1 % so that a QP stopped at its cap still counts.
    judge(spec.duLimitPercent, m.peakDuPercent / (*spec.duLimitPercent * 1.01),
          QStringLiteral("|Δu| %1 %/sample > %2").arg(m.peakDuPercent, 0, 'f', 1).arg(number(*spec.duLimitPercent)));
  }
  return worst;
}

QString describeMetrics(const TuneSpec& spec, const TuneMetrics& m, double within) {
  QStringList parts;
  parts << QStringLiteral("overshoot %1 %").arg(std::max(0.0, m.overshootPercent), 0, 'f', 1)
        << QStringLiteral("settling %1").arg(settlingText(m.settlingS, within))
        << QStringLiteral("sine RMS %1 m").arg(m.sineRmsM, 0, 'f', 3)
        << QStringLiteral("peak duty %1 %").arg(m.peakDutyPercent, 0, 'f', 0);
  if (spec.duLimitPercent) parts << QStringLiteral("|Δu| %1 %/sample").arg(m.peakDuPercent, 0, 'f', 1);
  return parts.join(QStringLiteral(", "));
}

QString describeWeights(const protocol::SetMpc& m, bool horizons) {
  QString s = QStringLiteral("R %1, speed weight %2").arg(number(m.rWeight)).arg(number(m.outputWeight[1]));
  if (horizons) s += QStringLiteral(", Np %1, Nc %2").arg(m.np).arg(m.nc);
  return s;
}

QJsonObject toJson(const TuneMetrics& m) {
  return {{"overshoot_percent", m.overshootPercent}, {"settling_time_s", m.settlingS},
          {"sine_rms_error_m", m.sineRmsM},          {"peak_duty_percent", m.peakDutyPercent},
          {"peak_du_percent", m.peakDuPercent}};
}

}  // namespace

bool TuneSpec::empty() const {
  for (const Key& k : kKeys)
    if (this->*k.field) return false;
  return true;
}

bool TuneSpec::parse(const QString& text, TuneSpec& out, QString& error) {
  out = TuneSpec{};
  QStringList names;
  for (const Key& k : kKeys) names << QString::fromLatin1(k.name);
  for (const QString& raw : text.split(QLatin1Char(','), Qt::SkipEmptyParts)) {
    const QString item = raw.trimmed();
    const qsizetype eq = item.indexOf(QLatin1Char('='));
    const QString key = item.left(eq).trimmed();
    const Key* k = std::find_if(std::begin(kKeys), std::end(kKeys),
                                [&](const Key& c) { return key == QLatin1String(c.name); });
    if (eq < 0 || k == std::end(kKeys)) {
      error = QStringLiteral("'%1' is not a limit; the keys are %2, each as key=value")
                  .arg(item, names.join(QStringLiteral(", ")));
      return false;
    }
    bool ok = false;
    const QString value = item.mid(eq + 1).trimmed();
    const double v = value.toDouble(&ok);
    const bool inRange = ok && std::isfinite(v) && v <= k->hi && (v > k->lo || (k->zeroAllowed && v == k->lo));
    if (!inRange) {
      error = QStringLiteral("%1=%2: %1 must be %3").arg(key, value, QString::fromUtf8(k->allowed));
      return false;
    }
    if (out.*k->field) {
      error = QStringLiteral("%1 is given twice").arg(key);
      return false;
    }
    out.*k->field = v;
  }
  if (out.empty()) {
    error = QStringLiteral("no limits given; e.g. overshoot=10,settling=3,rms=0.03");
    return false;
  }
  return true;
}

QString TuneSpec::text() const {
  QStringList parts;
  for (const Key& k : kKeys)
    if (this->*k.field) parts << QStringLiteral("%1=%2").arg(QLatin1String(k.name), number(*(this->*k.field)));
  return parts.join(QLatin1Char(','));
}

QString TuneSpec::describe() const {
  QStringList parts;
  if (overshootPercent) parts << QStringLiteral("overshoot <= %1 %").arg(number(*overshootPercent));
  if (settlingS) parts << QStringLiteral("settling <= %1 s").arg(number(*settlingS));
  if (sineRmsM) parts << QStringLiteral("sine RMS <= %1 m").arg(number(*sineRmsM));
  if (peakDutyPercent) parts << QStringLiteral("peak duty <= %1 %").arg(number(*peakDutyPercent));
  if (duLimitPercent) parts << QStringLiteral("|Δu| <= %1 %/sample").arg(number(*duLimitPercent));
  return parts.join(QStringLiteral(", "));
}

int TuneSpace::size() const {
  int horizons = 0;
  if (!searchHorizons) {
    horizons = 1;
  } else {
    for (int p : np)
      for (int c : nc) horizons += p >= 1 && p <= limits.maxNp && c >= 1 &&
                                   c <= std::min<int>(p, limits.maxNc);
  }
  return horizons * static_cast<int>(r.size() * speedWeight.size());
}

QJsonObject TuneResult::toJson() const {
  QJsonArray list;
  for (const TuneCandidate& c : candidates) {
    QJsonObject o{{"Np", c.mpc.np},
                  {"Nc", c.mpc.nc},
                  {"R", static_cast<double>(c.mpc.rWeight)},
                  {"speed_weight", static_cast<double>(c.mpc.outputWeight[1])},
                  {"model", workflow::toJson(c.model)},
                  {"model_score", c.modelScore},
                  {"score", c.score},
                  {"meets", c.meets},
                  {"misses", QJsonArray::fromStringList(c.misses)}};
    if (c.rig) o["rig"] = workflow::toJson(*c.rig);
    if (!c.rigError.isEmpty()) o["rig_error"] = c.rigError;
    list.append(o);
  }
  return {{"spec", spec.text()},
          {"met", met},
          {"rig_runs", rigRuns},
          {"summary", summary},
          {"candidates", list}};
}

Step tuneToSpec(const model::StateSpaceXd& discrete, const protocol::SetMpc& base,
                const protocol::SetEstimator& estimator, const TuneSpec& spec,
                const TuneSpace& space, TuneResult& out, const TuneProgress& progress,
                const std::atomic<bool>* cancel) {
  out = TuneResult{};
  out.spec = spec;
  if (spec.empty()) return Step::fail(kUsage, QStringLiteral("the spec states no limit"));
  // The weight sets: the base with R and the speed weight (and Np, Nc) of the grid.
  std::vector<std::pair<int, int>> horizons;
  if (space.searchHorizons) {
    for (int p : space.np)
      for (int c : space.nc) horizons.emplace_back(p, c);
  } else {
    horizons.emplace_back(base.np, base.nc);
  }
  std::vector<protocol::SetMpc> sets;
  for (const auto& [np, nc] : horizons) {
    for (double r : space.r) {
      for (double w : space.speedWeight) {
        protocol::SetMpc m = base;
        m.np = static_cast<std::uint8_t>(np);
        m.nc = static_cast<std::uint8_t>(nc);
        m.rWeight = static_cast<float>(r);
        m.outputWeight = {1.0f, static_cast<float>(w)};
        if (spec.duLimitPercent) {
          m.duMin = static_cast<float>(-*spec.duLimitPercent);
          m.duMax = static_cast<float>(*spec.duLimitPercent);
        }
        if (protocol::check(m, space.limits).ok()) sets.push_back(m);
      }
    }
  }
  if (sets.empty()) {
    return Step::fail(kUsage, QStringLiteral("no weight set of the search space is within the "
                                             "device's limits (Np <= %1, Nc <= min(Np, %2))")
                                  .arg(space.limits.maxNp)
                                  .arg(space.limits.maxNc));
  }
  const int rigRuns = space.rigBudget <= 0 ? static_cast<int>(sets.size())
                                           : std::min<int>(space.rigBudget, static_cast<int>(sets.size()));
  const double totalCost = static_cast<double>(sets.size()) + kRigCost * rigRuns;
  double done = 0;
  const auto report = [&](const QString& what) {
    if (progress) progress(std::min(1.0, done / totalCost), what);
  };

  // 1. Every weight set on the linear model.
  PreviewOptions modelOnly = space.preview;
  modelOnly.onRig = false;
  const double within = space.preview.stepSeconds;
  for (const protocol::SetMpc& m : sets) {
    DesignPreview p;
    const Step s = previewDesign(discrete, m, estimator, modelOnly, p, cancel);
    if (s.message == QLatin1String("cancelled")) return s;
    done += 1;
    if (!s.ok()) continue;  // a setting the controller refuses is no candidate
    TuneCandidate c;
    c.mpc = m;
    c.model = metricsOf(p.step.model, p.sine.model);
    c.modelScore = score(spec, c.model, nullptr);
    c.score = c.modelScore;
    out.candidates.push_back(c);
    if (static_cast<int>(done) % 8 == 0)
      report(QStringLiteral("on the model: %1 of %2 weight sets").arg(static_cast<int>(done)).arg(sets.size()));
  }
  if (out.candidates.empty()) {
    return Step::fail(kUsage, QStringLiteral("no weight set of the search space makes a controller "
                                             "on this model"));
  }
  std::stable_sort(out.candidates.begin(), out.candidates.end(),
                   [](const TuneCandidate& a, const TuneCandidate& b) { return a.modelScore < b.modelScore; });

  // 2. The best of them on the rig, which decides.
  const int onRig = std::min<int>(rigRuns, static_cast<int>(out.candidates.size()));
  for (int i = 0; i < onRig; ++i) {
    TuneCandidate& c = out.candidates[static_cast<std::size_t>(i)];
    report(QStringLiteral("on the rig: %1 of %2 (%3)").arg(i + 1).arg(onRig).arg(describeWeights(c.mpc, space.searchHorizons)));
    DesignPreview p;
    const Step s = previewDesign(discrete, c.mpc, estimator, space.preview, p, cancel);
    if (s.message == QLatin1String("cancelled")) return s;
    done += kRigCost;
    ++out.rigRuns;
    if (!s.ok() || !p.rigError.isEmpty()) {
      c.rigError = s.ok() ? p.rigError : s.message;
      c.score = kUnusable;
      c.misses = {QStringLiteral("the rig run failed: %1").arg(c.rigError)};
      continue;
    }
    c.rig = metricsOf(p.step.rig, p.sine.rig);
    c.score = score(spec, *c.rig, &c.misses);
    c.meets = c.score <= 1.0;
  }
  for (std::size_t i = static_cast<std::size_t>(onRig); i < out.candidates.size(); ++i) {
    TuneCandidate& c = out.candidates[i];
    score(spec, c.model, &c.misses);
  }
  // The rig's verdicts first (best score first), then the model-only ones.
  const auto ranOnRig = [](const TuneCandidate& c) { return c.rig.has_value() || !c.rigError.isEmpty(); };
  std::stable_sort(out.candidates.begin(), out.candidates.end(),
                   [&](const TuneCandidate& a, const TuneCandidate& b) {
                     if (ranOnRig(a) != ranOnRig(b)) return ranOnRig(a);
                     return a.score < b.score;
                   });
  done = totalCost;
  report(QStringLiteral("done"));

  const TuneCandidate& best = out.candidates.front();
  out.met = best.meets;
  const bool all = out.rigRuns == static_cast<int>(out.candidates.size());
  const QString searched =
      QStringLiteral("Searched %1 weight sets (R %2..%3, speed weight %4..%5%6) on the model and "
                     "ran %7 on the rig")
          .arg(out.candidates.size())
          .arg(number(space.r.front()), number(space.r.back()))
          .arg(number(space.speedWeight.front()), number(space.speedWeight.back()))
          .arg(space.searchHorizons ? QStringLiteral(", Np and Nc") : QString())
          .arg(all ? QStringLiteral("every one") : QStringLiteral("the %1 best").arg(out.rigRuns));
  const TuneMetrics& reached = best.rig ? *best.rig : best.model;
  if (out.met) {
    out.summary = QStringLiteral("%1. %2 meets %3 on the rig: %4.")
                      .arg(searched, describeWeights(best.mpc, space.searchHorizons), spec.describe(),
                           describeMetrics(spec, reached, within));
  } else {
    out.summary =
        QStringLiteral("%1. %2 meets %3 on the rig; the closest, %4, reaches %5 (%6).")
            .arg(searched,
                 all ? QStringLiteral("No weight set in the search space")
                     : QStringLiteral("None of the %1 run on the rig").arg(out.rigRuns),
                 spec.describe(), describeWeights(best.mpc, space.searchHorizons),
                 describeMetrics(spec, reached, within), best.misses.join(QStringLiteral("; ")));
  }
  return {};
}

}  // namespace motorlab::app::workflow
