#include "core/ident/identify.hpp"

#include <cmath>
#include <complex>
#include <limits>

#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "core/model/analysis.hpp"

namespace motorlab::ident {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double v, int precision = 4) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
  return buf;
}

std::string stabilisationNote(const Stabilisation& s) {
  std::string out;
  const auto add = [&](int count, const char* what) {
    if (count == 0) return;
    out += (out.empty() ? "stabilised: " : ", ") + std::to_string(count) + " " + what;
  };
  add(s.integrators, "pole(s) set to z = 1 (integrator)");
  add(s.reflected, "pole(s) reflected into the unit circle");
  add(s.mirrored, "real pole(s) at or left of z = 0 moved to |z|");
  return out;
}

std::string candidateName(int h, Weighting w) {
  return std::string(weightingName(w)) + " i=" + std::to_string(h);
}

}  // namespace

int decimationFor(const Eigen::VectorXcd& z, Eigen::Index samples, int parameters) {
  // Allowed turn per sample of each pole after decimation: 0.5 rad for a well-damped pole, less
  // for a resonance (0.5 * 2 zeta), whose peak magnifies the error of treating the decimated,
  // band-limited input as held constant over the longer sample (ZOH).
  double q_max = 50;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (!(std::abs(z[i]) > 0)) return 1;  // a pole at 0 is as fast as the sampling: keep the rate
    const std::complex<double> s = std::log(std::complex<double>(z[i]));  // s Ts
    const double w = std::abs(s);
    if (!(w > 0)) continue;  // an integrator sets no rate
    const double zeta = std::clamp(-s.real() / w, 0.0, 1.0);
    q_max = std::min(q_max, 0.5 * std::min(1.0, 2.0 * zeta) / w);
  }
  const Eigen::Index keep = std::max<Eigen::Index>(2000, Eigen::Index(30) * parameters);
  const auto q = static_cast<Eigen::Index>(std::floor(q_max));
  return static_cast<int>(std::clamp<Eigen::Index>(std::min(q, samples / keep), 1, 50));
}

Expected<IdentifyResult> identify(const Dataset& d, const IdentifyOptions& opt) {
  if (Error e = validateDataset(d); e.code != ErrorCode::kOk) return e;
  if (opt.horizons.empty() || opt.weightings.empty())
    return makeError(ErrorCode::kInvalidArgument,
                     "identify: give at least one horizon and one weighting");
  if (opt.decimation < 0)
    return makeError(ErrorCode::kInvalidArgument,
                     "identify: decimation must be 0 (automatic), 1 (none) or a factor >= 2");
  for (int c = 0; c < d.nu(); ++c) {
    const double mean = d.u.row(c).mean();
    if ((d.u.row(c).array() - mean).abs().maxCoeff() <= 1e-12 * std::max(1.0, std::abs(mean))) {
      return makeError(ErrorCode::kInvalidArgument,
                       "identify: input '" + d.inputs[static_cast<size_t>(c)].name +
                           "' is constant: not persistently exciting, nothing to identify");
    }
  }
  IdentifyResult best;

  // --- Decimation: from a first fit at the data's rate, unless given ------------------------
  int q = opt.decimation == 0 ? 1 : opt.decimation;
  if (opt.decimation == 0) {
    SubspaceOptions so;
    so.horizon = opt.horizons.front();
    so.order = opt.order;
    so.max_order = opt.max_order;
    so.selection = opt.selection;
    so.factorisation = opt.factorisation;
    Expected<SubspaceResult> first = subspaceIdentify(d, so);
    if (first.ok()) {
      const int n = first->order;
      q = decimationFor(model::poles(first->model), d.size(), n * (d.nu() + d.ny()));
      best.decimation_reason =
          q > 1 ? "the first fit's fastest pole needs " + num(d.ts * q, 3) + " s sampling"
                : "the first fit's poles need the data's rate";
    } else {
      best.decimation_reason = "no decimation: the first fit failed (" + first.error().message + ")";
    }
  } else if (q > 1) {
    best.decimation_reason = "decimation by " + std::to_string(q) + " as requested";
  }
  Dataset decimated;
  if (q > 1) {
    Expected<Dataset> dd = decimateDataset(d, q);
    if (!dd.ok()) return dd.error();
    decimated = std::move(dd.value());
  }
  const Dataset& data = q > 1 ? decimated : d;
  best.decimation = q;

  // --- Subspace candidates -----------------------------------------------------------------
  int order = opt.order;
  double best_score = -kInf;
  best.order_criterion = opt.order > 0                                  ? "fixed"
                         : opt.selection == OrderSelection::kBic ? "BIC"
                         : opt.selection == OrderSelection::kAic ? "AIC"
                                                                 : "singular-value gap";
  for (int h : opt.horizons) {
    for (Weighting wgt : opt.weightings) {
      CandidateReport rep;
      rep.horizon = h;
      rep.weighting = wgt;
      SubspaceOptions so;
      so.horizon = h;
      so.weighting = wgt;
      so.order = order;
      // A selected order stays within what this horizon and the data support.
      const Eigen::Index supported =
          data.size() - minSamplesFor(data.nu(), data.ny(), 0, h);
      so.max_order = static_cast<int>(std::clamp<Eigen::Index>(
          std::min<Eigen::Index>(opt.max_order, Eigen::Index(h) * data.ny() - 1), 1,
          std::max<Eigen::Index>(supported, 1)));
      so.selection = opt.selection;
      so.factorisation = opt.factorisation;
      so.estimate_d = opt.pem.estimate_d;
      Expected<SubspaceResult> s = subspaceIdentify(data, so);
      if (!s.ok()) {
        rep.note = s.error().message;
        best.candidates.push_back(rep);
        continue;
      }
      rep.order = s->order;
      if (order <= 0) {
        order = s->order;
        for (Eigen::Index n = 0; n < s->aic.size(); ++n) {
          OrderReport o;
          o.order = static_cast<int>(n + 1);
          o.criterion = s->aic[n];
          o.singular_value = s->singular_values[n];
          o.fit = s->fit_by_order[n];
          best.orders.push_back(o);
        }
      }
      Expected<Comparison> c = compare(s->model, data.u, data.y);
      if (!c.ok() || c->diverged) {
        rep.note = !c.ok() ? c.error().message : "its simulation diverges on the data";
        best.candidates.push_back(rep);
        continue;
      }
      rep.usable = true;
      rep.fit = c->fit.mean();
      rep.note = stabilisationNote(s->stabilisation);
      best.candidates.push_back(rep);
      if (rep.fit > best_score) {
        best_score = rep.fit;
        best.subspace = s.value();
        best.weighting = wgt;
        best.horizon = h;
        best.subspace_fit = c->fit;
      }
    }
  }
  if (!(best_score > -kInf)) {
    // One reason for all (the data are too short, not exciting): say it once.
    bool same = true;
    for (const CandidateReport& r : best.candidates) same = same && r.note == best.candidates[0].note;
    std::string why = "identify: no subspace candidate gave a model";
    if (same) {
      why += " (all " + std::to_string(best.candidates.size()) + "): " + best.candidates[0].note;
    } else {
      why += ":";
      for (const CandidateReport& r : best.candidates)
        why += " " + candidateName(r.horizon, r.weighting) + ": " + r.note + ";";
      why.pop_back();
    }
    return makeError(ErrorCode::kInvalidArgument, why);
  }
  for (CandidateReport& r : best.candidates) {
    if (r.horizon == best.horizon && r.weighting == best.weighting)
      r.note = "chosen" + (r.note.empty() ? std::string() : "; " + r.note);
    else if (r.usable)
      r.note = "fit " + num(r.fit) + " % below the chosen " + num(best_score) + " %" +
               (r.note.empty() ? std::string() : "; " + r.note);
  }

  // --- Refinement from the best candidate --------------------------------------------------
  model::StateSpaceXd continuous;
  if (Status st = model::d2cZoh(best.subspace.model, continuous); !st.ok())
    return makeError(st.code, std::string("identify: the chosen subspace model: ") + st.message);
  if (opt.refine) {
    PemOptions po = opt.pem;
    if (opt.auto_integrators && po.integrators == 0 && best.subspace.stabilisation.integrators > 0 &&
        po.structure == Structure::kFree) {
      po.integrators = 1;
      best.notes.push_back("PEM keeps the integrator the subspace start shows (pinned at s = 0)");
    }
    model::StateSpaceXd start = continuous;
    bool ok = true;
    if (opt.prediction_stage) {
      PemOptions pp = po;
      pp.focus = Focus::kPrediction;
      Expected<PemResult> pr = pemRefine(start, data.u, data.y, data.ts, pp);
      if (!pr.ok() && pr.error().code == ErrorCode::kCancelled) return pr.error();
      if (pr.ok()) {
        start = pr->continuous;
      } else {
        best.notes.push_back("the prediction-focus stage failed (" + pr.error().message + ")");
      }
    }
    po.focus = Focus::kSimulation;
    Expected<PemResult> pr = pemRefine(start, data.u, data.y, data.ts, po);
    if (!pr.ok()) {
      if (pr.error().code == ErrorCode::kCancelled) return pr.error();
      best.notes.push_back("PEM failed (" + pr.error().message + "); the subspace model is kept");
      ok = false;
    }
    if (ok) {
      best.pem = pr.value();
      continuous = best.pem.continuous;
    }
  }
  best.continuous = continuous;
  if (Status st = model::c2dZoh(continuous, d.ts, best.discrete_model); !st.ok())
    return makeError(st.code, std::string("identify: ") + st.message);
  Expected<Comparison> c = compare(best.discrete_model, d.u, d.y);
  if (!c.ok()) return c.error();
  best.fit = c->fit;

  // --- The selected order against the singular-value gap's, both refined ------------------
  // The criterion on subspace models can favour extra states that make up for a subspace bias
  // (closed-loop data, oversampling) which PEM removes at the lower order; so when the gap in
  // the singular values points elsewhere, both orders are refined and BIC decides on the
  // refined models' simulation residuals.
  if (opt.order == 0 && !best.orders.empty()) {
    const Eigen::VectorXd& sv = best.subspace.singular_values;
    int gap_order = 1;
    double widest = -1;
    const double floor = 1e-7 * sv[0];
    for (int n = 1; n <= static_cast<int>(best.orders.size()) && n < sv.size(); ++n) {
      const double gap = std::log(std::max(sv[n - 1], floor) / std::max(sv[n], floor));
      if (gap > widest) {
        widest = gap;
        gap_order = n;
      }
    }
    const int chosen = best.continuous.nx();
    if (gap_order != chosen) {
      IdentifyOptions other = opt;
      other.order = gap_order;
      other.decimation = best.decimation;
      Expected<IdentifyResult> alt = identify(d, other);
      if (!alt.ok() && alt.error().code == ErrorCode::kCancelled) return alt.error();
      const double nl = static_cast<double>(d.size() * d.ny());
      const auto bic = [&](const IdentifyResult& r) {
        Expected<Comparison> cmp = compare(r.discrete_model, d.u, d.y);
        if (!cmp.ok() || cmp->diverged) return kInf;
        double rss = 0;
        for (int o = 0; o < d.ny(); ++o) {
          const double var = (d.y.row(o).array() - d.y.row(o).mean()).square().sum();
          rss += (d.y.row(o) - cmp->yhat.row(o)).squaredNorm() / std::max(var, 1e-300);
        }
        const int n = r.continuous.nx();
        return nl * std::log(std::max(rss, 1e-300) / nl) +
               std::log(nl) * n * (d.nu() + d.ny() + 1);
      };
      const double bic_chosen = bic(best);
      const double bic_gap = alt.ok() ? bic(alt.value()) : kInf;
      best.order_criterion = "BIC of the refined models of orders " + std::to_string(chosen) +
                             " (BIC on the subspace models) and " + std::to_string(gap_order) +
                             " (singular-value gap): " + num(bic_chosen, 7) + " and " +
                             num(bic_gap, 7);
      if (bic_gap < bic_chosen) {
        std::vector<OrderReport> orders = std::move(best.orders);
        std::string criterion = std::move(best.order_criterion);
        std::vector<CandidateReport> tried = std::move(best.candidates);
        best = std::move(alt.value());
        best.orders = std::move(orders);
        best.order_criterion = std::move(criterion);
        for (CandidateReport& r : tried) {
          r.usable = false;
          r.note = "order " + std::to_string(r.order) + " lost to order " +
                   std::to_string(gap_order) + " on BIC after refinement";
          best.candidates.push_back(r);
        }
      }
    }
  }
  return best;
}

}  // namespace motorlab::ident
