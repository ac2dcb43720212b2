#include "core/ident/identify.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <map>
#include <tuple>

#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "core/model/analysis.hpp"

namespace motorlab::ident {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr Eigen::Index kRankWindow = 20000;
// A long record (at least 4 kPemWindow samples) refines on its first kPemWindow samples first.
constexpr Eigen::Index kPemWindow = 10000;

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

std::string candidateName(const CandidateReport& r) {
  return std::string(weightingName(r.weighting)) + " i=" + std::to_string(r.horizon) +
         (r.decimation > 1 ? " /" + std::to_string(r.decimation) : "");
}

// The number of singular values clearly above the noise floor, the median of those beyond
// `top` (the orders that are never fitted): at most top, at least 1.
int significantOrder(const Eigen::VectorXd& sv, int top) {
  const Eigen::Index tail = sv.size() - top;
  if (tail < 1) return top;
  std::vector<double> t(sv.data() + top, sv.data() + sv.size());
  std::nth_element(t.begin(), t.begin() + static_cast<long>(t.size() / 2), t.end());
  const double floor = t[t.size() / 2];
  int n = 1;
  while (n < top && sv[n] > 3.0 * floor) ++n;
  return n;
}

}  // namespace

int decimationFor(const Eigen::VectorXcd& z, Eigen::Index samples, int parameters) {
  // Allowed turn per sample of each pole after decimation: 0.2 rad for a well-damped pole, less
  // for a resonance (0.2 * 2 zeta), whose peak magnifies the error of treating the decimated,
  // band-limited input as held constant over the longer sample (ZOH); at 0.5 rad that error
  // already biases a subspace start by a few per cent.
  double q_max = 50;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (!(std::abs(z[i]) > 0)) return 1;  // a pole at 0 is as fast as the sampling: keep the rate
    const std::complex<double> s = std::log(std::complex<double>(z[i]));  // s Ts
    const double w = std::abs(s);
    if (!(w > 0)) continue;  // an integrator sets no rate
    const double zeta = std::clamp(-s.real() / w, 0.0, 1.0);
    q_max = std::min(q_max, 0.2 * std::min(1.0, 2.0 * zeta) / w);
  }
  const Eigen::Index keep = std::max<Eigen::Index>(2000, Eigen::Index(30) * parameters);
  const auto q = static_cast<Eigen::Index>(std::floor(q_max));
  return static_cast<int>(std::clamp<Eigen::Index>(std::min(q, samples / keep), 1, 50));
}

Expected<IdentifyResult> identify(const Dataset& d, const IdentifyOptions& opt) {
  if (Error e = validateDataset(d); e.code != ErrorCode::kOk) return e;
  if (opt.weightings.empty())
    return makeError(ErrorCode::kInvalidArgument, "identify: give at least one weighting");
  if (opt.decimation < 0)
    return makeError(ErrorCode::kInvalidArgument,
                     "identify: decimation must be 0 (automatic), 1 (none) or a factor >= 2");
  if (opt.order < 0 || opt.max_order < 1 || (opt.order == 0 && opt.max_order > 20))
    return makeError(ErrorCode::kInvalidArgument,
                     "identify: order must be >= 1 or 0 (selected up to max_order 1..20)");
  if (!(opt.parsimony >= 0))
    return makeError(ErrorCode::kInvalidArgument, "identify: parsimony must be >= 0");
  for (int h : opt.horizons) {
    if (h < 1) return makeError(ErrorCode::kInvalidArgument, "identify: horizons must be >= 1");
  }
  for (int c = 0; c < d.nu(); ++c) {
    const double mean = d.u.row(c).mean();
    if ((d.u.row(c).array() - mean).abs().maxCoeff() <= 1e-12 * std::max(1.0, std::abs(mean))) {
      return makeError(ErrorCode::kInvalidArgument,
                       "identify: input '" + d.inputs[static_cast<size_t>(c)].name +
                           "' is constant: not persistently exciting, nothing to identify");
    }
  }
  const int m = d.nu(), l = d.ny();
  const int top_order = opt.order > 0 ? opt.order : opt.max_order;
  // Horizons: 10, 20 and 40, each at least order / ny + 1, within what a 2 i (nu + ny)
  // correlation of at most 160 rows and the data support.
  const int min_h = top_order / l + 1;
  const int cap = std::max(min_h, 80 / (m + l));
  std::vector<int> wanted = opt.horizons;
  if (wanted.empty()) {
    for (int h : {10, 20, 40}) wanted.push_back(std::clamp(h, min_h, cap));
  }
  const auto supported = [&](Eigen::Index n, int h) {
    return n >= minSamplesFor(m, l, opt.order > 0 ? opt.order : 1, h);
  };
  IdentifyResult best;

  // --- Decimation of the start: from a first fit at the data's rate, unless given -----------
  Expected<SubspaceProblem> first = makeError(ErrorCode::kInvalidArgument, "too few samples");
  Expected<SubspaceProblem::Projection> first_projection = first.error();
  // The first fit's projection in the other weightings the candidates use, from its oblique
  // projection, when the level at the data's rate takes them over (not decimated).
  Expected<SubspaceProblem::Oblique> first_oblique = first.error();
  std::vector<std::pair<Weighting, Expected<SubspaceProblem::Projection>>> first_others;
  int first_h = 0;
  double slowest = kInf;  // the first fit's slowest pole but integrators, |s| [rad/s]
  int q = opt.decimation == 0 ? 1 : opt.decimation;
  if (opt.decimation == 0) {
    for (int w : wanted) {
      if (supported(d.size(), w)) first_h = std::max(first_h, w);
    }
    if (first_h > 0) first = SubspaceProblem::create(d.u, d.y, d.ts, first_h, opt.factorisation);
    if (first.ok()) {
      first_oblique = first->oblique(first_h);
      first_projection = first_oblique.ok() ? first->weigh(first_oblique.value(), Weighting::kMoesp)
                                            : Expected<SubspaceProblem::Projection>(
                                                  first_oblique.error());
    } else {
      first_projection = first.error();
    }
    const Expected<SubspaceProblem::Projection>& fp = first_projection;
    Expected<Eigen::VectorXcd> z = makeError(ErrorCode::kInvalidArgument, "");
    int n1 = 0;
    if (fp.ok()) {
      // Every pole the data show, so that none is decimated away: the fixed order, or the
      // singular values above the noise floor.
      n1 = opt.order > 0
               ? opt.order
               : significantOrder(fp->singular_values, std::min(opt.max_order, first_h * l - 1));
      z = first->poles(fp.value(), n1);
    }
    if (z.ok()) {
      q = decimationFor(z.value(), d.size(), n1 * (m + l));
      if (q == 1) {
        for (Weighting w : opt.weightings) {
          if (w != Weighting::kMoesp)
            first_others.emplace_back(w, first->weigh(first_oblique.value(), w));
        }
      }
      const double run = static_cast<double>(d.size()) * d.ts;
      for (Eigen::Index i = 0; i < z.value().size(); ++i) {
        const double w = std::abs(std::log(std::complex<double>(z.value()[i]))) / d.ts;  // |s|
        if (w * run >= 0.1) slowest = std::min(slowest, w);  // integrators set no time scale
      }
      best.decimation_reason = q > 1 ? "the first fit's fastest pole needs " + num(d.ts * q, 3) +
                                           " s sampling: the start is fitted on the data "
                                           "decimated by " +
                                           std::to_string(q)
                                     : "the first fit's poles need the data's rate";
    } else {
      best.decimation_reason = "no decimation: the first fit failed (" +
                               (fp.ok() ? z.error().message : fp.error().message) + ")";
    }
  } else {
    best.decimation_reason = q > 1 ? "the start is fitted on the data decimated by " +
                                         std::to_string(q) + " as requested"
                                   : "no decimation, as requested";
  }

  // --- Subspace candidates at that rate and, when the longest horizon spans less than half
  // of the slowest time constant there and the data are long enough, at 4 and 16 times it: a
  // coarser rate sees the slow modes a short horizon at the fast rate cannot (time constants
  // decades apart). Every start is refined at the recorded rate.
  struct Slot {
    int horizon;
    Weighting weighting;
    Expected<SubspaceProblem::Projection> projection;
  };
  struct Level {
    int q = 1;
    Dataset data;  // empty at q = 1 (d itself)
    Expected<SubspaceProblem> prob = makeError(ErrorCode::kInvalidArgument, "");
    std::vector<Slot> slots;
    const Dataset& of(const Dataset& full) const { return q > 1 ? data : full; }
  };
  std::vector<Level> levels;
  const Eigen::Index keep = std::max<Eigen::Index>(2000, Eigen::Index(30) * top_order * (m + l));
  for (int f = 1; f <= 16; f *= 4) {
    Level lv;
    lv.q = q * f;
    const double window = static_cast<double>(*std::max_element(wanted.begin(), wanted.end())) *
                          d.ts * q * (f / 4.0) * slowest;  // at the previous level
    if (f > 1 && (opt.decimation != 0 || window >= 0.5 || d.size() / lv.q < keep || lv.q > 400))
      break;
    if (lv.q > 1) {
      Expected<Dataset> dd = levels.empty()
                                 ? decimateDataset(d, lv.q)
                                 : decimateDataset(levels.back().of(d), lv.q / levels.back().q);
      if (!dd.ok()) return dd.error();
      lv.data = std::move(dd.value());
    }
    const Dataset& data = lv.of(d);
    std::vector<int> horizons;
    for (int h : wanted) {
      if (supported(data.size(), h) &&
          std::find(horizons.begin(), horizons.end(), h) == horizons.end())
        horizons.push_back(h);
    }
    if (horizons.empty()) horizons.push_back(*std::min_element(wanted.begin(), wanted.end()));
    std::sort(horizons.begin(), horizons.end());
    const bool reused = lv.q == 1 && first.ok() && first->maxHorizon() >= horizons.back();
    if (reused)
      lv.prob = std::move(first);  // the first fit's correlation serves again
    else
      lv.prob =
          SubspaceProblem::create(data.u, data.y, data.ts, horizons.back(), opt.factorisation);
    // The first fit's projections too, when they are among these.
    const auto earlier = [&](int h, Weighting w) -> const Expected<SubspaceProblem::Projection>* {
      if (!reused || h != first_h || !first_projection.ok()) return nullptr;
      if (w == Weighting::kMoesp) return &first_projection;
      for (const auto& [fw, fp] : first_others) {
        if (fw == w) return &fp;
      }
      return nullptr;
    };
    for (int h : horizons) {
      std::vector<Weighting> todo;
      for (Weighting w : opt.weightings) {
        if (earlier(h, w) == nullptr) todo.push_back(w);
      }
      Expected<std::vector<SubspaceProblem::Projection>> pr =
          !lv.prob.ok()  ? Expected<std::vector<SubspaceProblem::Projection>>(lv.prob.error())
          : todo.empty() ? Expected<std::vector<SubspaceProblem::Projection>>(
                               std::vector<SubspaceProblem::Projection>{})
                         : lv.prob->project(h, todo);
      size_t k = 0;
      for (Weighting w : opt.weightings) {
        if (const Expected<SubspaceProblem::Projection>* e = earlier(h, w); e != nullptr) {
          lv.slots.push_back({h, w, *e});
          continue;
        }
        lv.slots.push_back({h, w,
                            pr.ok() ? Expected<SubspaceProblem::Projection>(pr.value()[k++])
                                    : Expected<SubspaceProblem::Projection>(pr.error())});
      }
    }
    levels.push_back(std::move(lv));
  }
  if (levels.size() > 1) {
    best.decimation_reason += "; also at " + std::to_string(levels[1].q) +
                              (levels.size() > 2 ? " and " + std::to_string(levels[2].q) : "") +
                              " for slow modes; the refinement runs at the recorded rate";
  } else if (q > 1) {
    best.decimation_reason += "; the refinement runs at the recorded rate";
  }
  SubspaceProblem::ModelOptions mo;
  mo.estimate_d = opt.pem.estimate_d;
  mo.estimate_input_offset = opt.estimate_input_offset;
  // Candidates and orders are ranked on the first kRankWindow samples of each rate (their B, D,
  // x0 and fit); the chosen start is estimated again on all of them. On a 10^5-sample record
  // the ranking passes were most of the time, and 20 000 samples rank simulation fits to a few
  // hundredths of a point (10 000 flipped ties between starts: on motor_2khz_1e5 to one without
  // the integrator, which doubled the refinement).
  mo.window = kRankWindow;
  // A subspace model per (slot, order, offset estimated), shared by the order table and the
  // candidates.
  std::map<std::tuple<const void*, int, bool>, Expected<SubspaceResult>> models;
  const auto modelOf = [&](const Level& lv, const Slot& s,
                           int n) -> const Expected<SubspaceResult>& {
    const auto key = std::make_tuple(static_cast<const void*>(&s), n, mo.estimate_input_offset);
    auto it = models.find(key);
    if (it == models.end())
      it = models.emplace(key, lv.prob->model(s.projection.value(), n, mo)).first;
    return it->second;
  };

  const Eigen::Index rank_n = std::min(d.size(), kRankWindow);
  const Eigen::MatrixXd u_rank = d.u.leftCols(rank_n), y_rank = d.y.leftCols(rank_n);
  Eigen::VectorXd spread(l);  // 1 / the energy of each output about its mean
  for (int o = 0; o < l; ++o)
    spread[o] =
        1.0 / std::max((y_rank.row(o).array() - y_rank.row(o).mean()).square().sum(), 1e-300);
  // The best start of order n: the best candidate of each rate by its own fit, and of those the
  // best simulation fit at the recorded rate; what became of each candidate.
  struct Start {
    bool ok = false;
    SubspaceResult model;
    Weighting weighting = Weighting::kMoesp;
    int horizon = 0;
    int decimation = 1;
    const Level* level = nullptr;
    const Slot* slot = nullptr;
    std::vector<CandidateReport> reports;
  };
  const auto startAt = [&](int n) {
    Start st;
    double best_score = -kInf;
    for (const Level& lv : levels) {
      const Dataset& data = lv.of(d);
      double best_fit = -kInf;
      Start ls;
      for (const Slot& s : lv.slots) {
        CandidateReport rep;
        rep.horizon = s.horizon;
        rep.weighting = s.weighting;
        rep.decimation = lv.q;
        rep.order = n;
        if (!s.projection.ok()) {
          rep.note = s.projection.error().message;
        } else if (data.size() < minSamplesFor(m, l, n, s.horizon)) {
          rep.note = "too few samples: N = " + std::to_string(data.size()) + ", order " +
                     std::to_string(n) + " with horizon " + std::to_string(s.horizon) +
                     " needs at least " + std::to_string(minSamplesFor(m, l, n, s.horizon));
        } else if (const Expected<SubspaceResult>& r = modelOf(lv, s, n); !r.ok()) {
          rep.note = r.error().message;
        } else {
          rep.usable = true;
          rep.fit = r->fit;
          rep.note = stabilisationNote(r->stabilisation);
          if (rep.fit > best_fit) {
            best_fit = rep.fit;
            ls.ok = true;
            ls.model = r.value();
            ls.weighting = s.weighting;
            ls.horizon = s.horizon;
            ls.decimation = lv.q;
            ls.level = &lv;
            ls.slot = &s;
          }
        }
        st.reports.push_back(rep);
      }
      if (!ls.ok) continue;
      double score = best_fit;
      if (levels.size() > 1) {
        // Rates compete on the recorded data: the simulation residual from the best initial
        // state, each output relative to its spread.
        model::StateSpaceXd ct, dm;
        score = -kInf;
        double rss = kInf;
        if (model::d2cZoh(ls.model.model, ct).ok() && model::c2dZoh(ct, d.ts, dm).ok() &&
            estimateInitialState(dm, u_rank.colwise() - ls.model.input_offset, y_rank, spread, &rss)
                .ok())
          score = -rss;
      }
      if (score > best_score) {
        best_score = score;
        st.ok = true;
        st.model = std::move(ls.model);
        st.weighting = ls.weighting;
        st.horizon = ls.horizon;
        st.decimation = ls.decimation;
        st.level = ls.level;
        st.slot = ls.slot;
      }
    }
    if (st.ok && st.level->of(d).size() > mo.window) {
      // The chosen candidate on all the data.
      SubspaceProblem::ModelOptions all = mo;
      all.window = 0;
      if (Expected<SubspaceResult> r = st.level->prob->model(st.slot->projection.value(), n, all);
          r.ok())
        st.model = std::move(r.value());
    }
    double chosen_fit = -kInf;
    for (const CandidateReport& r : st.reports) {
      if (st.ok && r.horizon == st.horizon && r.weighting == st.weighting &&
          r.decimation == st.decimation)
        chosen_fit = r.fit;
    }
    for (CandidateReport& r : st.reports) {
      if (st.ok && r.horizon == st.horizon && r.weighting == st.weighting &&
          r.decimation == st.decimation)
        r.note = "chosen" + (r.note.empty() ? std::string() : "; " + r.note);
      else if (r.usable && r.decimation == st.decimation)
        r.note = "fit " + num(r.fit) + " % below the chosen " + num(chosen_fit) + " %" +
                 (r.note.empty() ? std::string() : "; " + r.note);
      else if (r.usable)
        r.note = "fit " + num(r.fit) + " % at its rate; the rate's best lost on the recorded data" +
                 (r.note.empty() ? std::string() : "; " + r.note);
    }
    return st;
  };

  // The subspace order table (first weighting, every horizon), and the order it points at: the
  // smallest n that no higher order k beats by more than the parsimony margin per added state,
  // fit(k) - fit(n) > parsimony (k - n).
  int order = opt.order;
  const double margin = opt.parsimony;
  if (order == 0) {
    std::vector<double> fit_of(static_cast<size_t>(opt.max_order + 1), -kInf);
    std::vector<int> from(static_cast<size_t>(opt.max_order + 1), 0);
    std::vector<int> rate(static_cast<size_t>(opt.max_order + 1), 1);
    std::vector<bool> tried(static_cast<size_t>(opt.max_order + 1), false);
    std::vector<bool> bound(static_cast<size_t>(opt.max_order + 1), false);  // fit_of: a bound
    // The longest horizon of each rate (the first weighting): the most it can see.
    std::vector<std::pair<const Level*, const Slot*>> widest;
    const SubspaceProblem::Projection* longest = nullptr;
    for (const Level& lv : levels) {
      const Slot* w = nullptr;
      for (const Slot& s : lv.slots) {
        if (s.weighting == opt.weightings.front() && s.projection.ok() &&
            (w == nullptr || s.horizon > w->horizon))
          w = &s;
      }
      if (w == nullptr) continue;
      widest.emplace_back(&lv, w);
      if (lv.q == levels.front().q) longest = &w->projection.value();
    }
    // The table's entry of order n. With a finite `beat` only whether it exceeds beat matters:
    // each rate's least squares stops once its first samples show that it cannot, and the
    // entry is then an upper bound <= beat (the orders that only confirm the choice cost a
    // fraction of a pass: they were most of the table's time at N = 10^5).
    const auto fitAt = [&](int n, double beat) {
      const auto k = static_cast<size_t>(n);
      if (tried[k] && (!bound[k] || (beat < kInf && fit_of[k] <= beat))) return fit_of[k];
      tried[k] = true;
      fit_of[k] = -kInf;
      bound[k] = false;
      for (const auto& [lv, s] : widest) {
        if (n > std::min(opt.max_order, s->horizon * l - 1) ||
            lv->of(d).size() < minSamplesFor(m, l, n, s->horizon))
          continue;
        const auto key = std::make_tuple(static_cast<const void*>(s), n, mo.estimate_input_offset);
        Expected<SubspaceResult> bounded = makeError(ErrorCode::kInvalidArgument, "");
        const Expected<SubspaceResult>* r = nullptr;
        if (beat == kInf || models.count(key) > 0) {
          r = &modelOf(*lv, *s, n);
        } else {
          SubspaceProblem::ModelOptions mb = mo;
          mb.beat_fit = beat;
          bounded = lv->prob->model(s->projection.value(), n, mb);
          if (bounded.ok() && !bounded->fit_bound) {
            r = &models.emplace(key, std::move(bounded)).first->second;
          } else {
            r = &bounded;
          }
        }
        if (r->ok() && r->value().fit > fit_of[k]) {
          fit_of[k] = r->value().fit;
          bound[k] = r->value().fit_bound;
          from[k] = s->horizon;
          rate[k] = lv->q;
        }
      }
      return fit_of[k];
    };
    // An order k > n beats n when fit(k) - fit(n) > margin (k - n); a fit is at most 100 %, so
    // only k < n + (100 - fit(n)) / margin can: the table stops at the last such k (and shows at
    // least the next order).
    for (int n = 1; n <= opt.max_order && order == 0; ++n) {
      const double fn = fitAt(n, kInf);
      if (fn == -kInf) continue;
      int reach = opt.max_order;
      if (margin > 0)
        reach = static_cast<int>(std::min<double>(
            opt.max_order, std::max<double>(n + 1, n + std::ceil((100.0 - fn) / margin) - 1)));
      bool beaten = false;
      // n + 1 exactly (the neighbour the reports show), beyond it only whether k beats n.
      for (int k = n + 1; k <= reach && !beaten; ++k)
        beaten = fitAt(k, k == n + 1 ? kInf : fn + margin * (k - n)) - fn > margin * (k - n);
      if (!beaten) order = n;
    }
    for (int n = 1; n <= opt.max_order; ++n) {
      if (fit_of[static_cast<size_t>(n)] == -kInf) continue;
      OrderReport o;
      o.order = n;
      o.fit = fit_of[static_cast<size_t>(n)];
      o.fit_bound = bound[static_cast<size_t>(n)];
      o.horizon = from[static_cast<size_t>(n)];
      o.decimation = rate[static_cast<size_t>(n)];
      if (longest != nullptr && n <= longest->singular_values.size())
        o.singular_value = longest->singular_values[n - 1];
      best.orders.push_back(o);
    }
    if (order == 0) order = best.orders.empty() ? 1 : best.orders.back().order;
  }
  Start start = startAt(order);
  if (!start.ok) {
    // One reason for all (the data are too short, not exciting): say it once.
    best.candidates = start.reports;
    bool same = true;
    for (const CandidateReport& r : best.candidates)
      same = same && r.note == best.candidates[0].note;
    std::string why = "identify: no subspace candidate gave a model";
    if (same) {
      why += " (all " + std::to_string(best.candidates.size()) + "): " + best.candidates[0].note;
    } else {
      why += ":";
      for (const CandidateReport& r : best.candidates)
        why += " " + candidateName(r) + ": " + r.note + ";";
      why.pop_back();
    }
    return makeError(ErrorCode::kInvalidArgument, why);
  }

  // The input offset, kept only when the data show one: it must raise the start's simulation
  // fit by at least 5 points. On the simulated rig (symmetric friction, no offset) the offset an
  // uneven excitation suggests raised it by 0.001 to 2.2 points over 24 runs and cost up to 4
  // points of validation fit; on EMPS (a real force offset) it raised it by 32 to 47 points.
  bool offset = opt.estimate_input_offset;
  if (offset) {
    SubspaceProblem::ModelOptions none = mo;
    none.estimate_input_offset = false;
    none.window = 0;  // as the start's own fit
    const Slot* chosen = nullptr;
    const Level* at = nullptr;
    for (const Level& lv : levels) {
      for (const Slot& s : lv.slots) {
        if (lv.q == start.decimation && s.horizon == start.horizon &&
            s.weighting == start.weighting) {
          chosen = &s;
          at = &lv;
        }
      }
    }
    Expected<SubspaceResult> plain = at->prob->model(chosen->projection.value(), order, none);
    const double gain = plain.ok() ? start.model.fit - plain->fit : kInf;
    std::string values;
    for (Eigen::Index j = 0; j < m; ++j)
      values += (j ? ", " : "") + num(start.model.input_offset[j], 3);
    if (gain < 5.0) {
      offset = false;
      mo.estimate_input_offset = false;
      best.notes.push_back("no input offset: estimated with the start (" + values +
                           "), it raises its fit by " + num(gain, 2) + " points only (< 5)");
      start = startAt(order);
    } else {
      best.notes.push_back(
          "input offset estimated with the dynamics: it raises the start's fit by " + num(gain, 3) +
          " points");
    }
  }

  // The candidates' problems (a scaled copy of the data at each rate) are done with: released
  // before the refinement scales a copy of the record of its own, which then takes their pages
  // instead of fresh ones.
  start.level = nullptr;
  start.slot = nullptr;
  models.clear();
  levels.clear();

  // --- Refinement at the data's own rate ----------------------------------------------------
  struct Refined {
    Start start;
    model::StateSpaceXd continuous;
    PemResult pem;
    Eigen::VectorXd input_offset;
    std::vector<std::string> notes;
    Eigen::VectorXd fit;  // simulation fit per output on d [%]
  };
  const double run = static_cast<double>(d.size()) * d.ts;
  const auto refine = [&](Start st) -> Expected<Refined> {
    Refined out;
    bool refined = false;  // PEM's model, with its initial state
    if (Status e = model::d2cZoh(st.model.model, out.continuous); !e.ok())
      return makeError(e.code, std::string("identify: the chosen subspace model: ") + e.message);
    out.input_offset = offset ? st.model.input_offset : Eigen::VectorXd::Zero(m);
    if (opt.refine) {
      PemOptions po = opt.pem;
      po.estimate_input_offset = offset;
      // The start's integrator (a real pole the stabilisation set at z = 1, or estimated
      // there) is pinned, so PEM does not push it unstable.
      const bool auto_pin = opt.auto_integrators && po.integrators == 0;
      if (auto_pin) {
        const Eigen::VectorXcd p = model::poles(out.continuous);
        for (Eigen::Index i = 0; i < p.size(); ++i) {
          if (std::abs(p[i].imag()) < 1e-12 && std::abs(p[i]) * run < 1e-6) {
            po.integrators = 1;
            out.notes.push_back("PEM keeps the integrator the subspace start shows (pinned at s = 0)");
            break;
          }
        }
      }
      model::StateSpaceXd from = st.model.model;
      bool from_start = true;  // PEM starts from the subspace model itself
      if (opt.prediction_stage) {
        PemOptions pp = po;
        pp.focus = Focus::kPrediction;
        Expected<PemResult> pr = pemRefine(from, d.u, d.y, d.ts, pp);
        if (!pr.ok() && pr.error().code == ErrorCode::kCancelled) return pr.error();
        if (pr.ok()) {
          from = pr->continuous;
          from_start = false;
        } else {
          out.notes.push_back("the prediction-focus stage failed (" + pr.error().message + ")");
        }
      }
      po.focus = Focus::kSimulation;
      if (d.size() >= 4 * kPemWindow) {
        // A search that crawls along a shallow valley (a mode the order cannot hold) spends
        // most of its passes there; the first kPemWindow samples place that optimum at a
        // fraction of the cost. A start the probe leaves after one or two steps was already next
        // to the optimum (closer than the window's own optimum is to the record's): the
        // record's search then runs from it, if at all.
        Expected<PemResult> pw = pemRefine(from, d.u.leftCols(kPemWindow),
                                           d.y.leftCols(kPemWindow), d.ts, po);
        if (!pw.ok() && pw.error().code == ErrorCode::kCancelled) return pw.error();
        // A probe that drove a pole into the right half-plane (a slow mode or an integrator the
        // short window cannot tell apart) is no start for the record. One that stopped after
        // one or two steps is the record's challenger: the record's search runs only if that
        // step lowers the record's cost too (PemOptions::challenger).
        if (pw.ok() && pw->iterations >= 1 &&
            (model::poles(pw->continuous).real().array() <= 0.0).all()) {
          if (pw->iterations >= 3) {
            from = pw->continuous;
            from_start = false;
          } else {
            po.challenger = pw->continuous;
          }
        }
      }
      // The start's own least-squares x0 on the record serves PEM's whitening (a pass saved
      // when PEM pins an integrator), if PEM starts from that model at that rate.
      if (from_start && st.decimation == 1) po.initial_x0 = st.model.x0;
      Expected<PemResult> pr = pemRefine(from, d.u, d.y, d.ts, po);
      if (pr.ok() && auto_pin && po.integrators == 0) {
        // A free search that ends with a real pole just right of 0, one that moves the
        // response by less than 10 % over the run, found an integrator the data cannot tell
        // from a slow mode: refined again from there with it pinned.
        const Eigen::VectorXcd p = model::poles(pr->continuous);
        for (Eigen::Index i = 0; i < p.size(); ++i) {
          if (std::abs(p[i].imag()) < 1e-12 && p[i].real() > 0 && p[i].real() * run < 0.1) {
            PemOptions pinned = po;
            pinned.integrators = 1;
            pinned.challenger.reset();  // they were the first start's, not this one's
            pinned.initial_x0.resize(0);
            Expected<PemResult> again = pemRefine(pr->continuous, d.u, d.y, d.ts, pinned);
            if (!again.ok() && again.error().code == ErrorCode::kCancelled) return again.error();
            if (again.ok()) {
              out.notes.push_back("PEM found a pole at s = +" + num(p[i].real(), 3) +
                                  " 1/s (s T < 0.1 over the " + num(run, 3) +
                                  " s run): refined again with it pinned at s = 0");
              pr = std::move(again);
            }
            break;
          }
        }
      }
      if (pr.ok()) {
        out.pem = std::move(pr.value());
        out.continuous = out.pem.continuous;
        out.input_offset = out.pem.input_offset;
        refined = true;
      } else {
        if (pr.error().code == ErrorCode::kCancelled) return pr.error();
        out.notes.push_back("PEM failed (" + pr.error().message + "); the subspace model is kept");
      }
    }
    model::StateSpaceXd dm;
    if (Status e = model::c2dZoh(out.continuous, d.ts, dm); !e.ok())
      return makeError(e.code, std::string("identify: ") + e.message);
    // PEM's search ended at its least-squares x0 (weighted as the search was): the fit is
    // that simulation, not a least-squares pass for x0 of its own (a tenth of the time on the
    // oversampled cases). The subspace start is judged from the best x0.
    const Eigen::MatrixXd u_eff = d.u.colwise() - out.input_offset;
    Expected<Comparison> c = refined && out.pem.x0.size() == dm.nx()
                                 ? compareFrom(dm, u_eff, d.y, out.pem.x0)
                                 : compare(dm, u_eff, d.y);
    out.fit = c.ok() && !c->diverged ? c->fit : Eigen::VectorXd::Constant(l, -kInf);
    out.start = std::move(st);
    return out;
  };
  Expected<Refined> chosen = refine(std::move(start));
  if (!chosen.ok()) return chosen.error();
  if (opt.order == 0) {
    // Only the chosen order is refined (as MATLAB's ssest does): refining the next order too
    // doubled the time of every selected fit and, over the whole suite, never changed the
    // choice by more than its margin (tests/bench/ident, BENCHMARKS.md issue 13 wave 3).
    for (OrderReport& o : best.orders) {
      if (o.order == order) o.refined_fit = chosen->fit.mean();
    }
    best.order_criterion =
        "the smallest order no higher order beats by more than " + num(margin, 3) +
        " fit points per added state (subspace simulation fits, all outputs together): " +
        std::to_string(order) + ", refined to " + num(chosen->fit.mean(), 5) +
        " % (mean over the outputs)";
  } else {
    best.order_criterion = "fixed";
  }

  Refined& fin = chosen.value();
  best.subspace = std::move(fin.start.model);
  best.weighting = fin.start.weighting;
  best.horizon = fin.start.horizon;
  best.decimation = fin.start.decimation;
  best.subspace_fit = best.subspace.fit;
  best.candidates = std::move(fin.start.reports);
  best.pem = std::move(fin.pem);
  best.continuous = fin.continuous;
  best.input_offset = fin.input_offset;
  for (std::string& n : fin.notes) best.notes.push_back(std::move(n));
  if (Status st = model::c2dZoh(best.continuous, d.ts, best.discrete_model); !st.ok())
    return makeError(st.code, std::string("identify: ") + st.message);
  best.fit = fin.fit;
  return best;
}

}  // namespace motorlab::ident
