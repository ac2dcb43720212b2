#include "core/ident/pem.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/ident/internal.hpp"
#include "core/model/analysis.hpp"

namespace motorlab::ident {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Below this fraction of the free response's squared norm, the cost from the normal equations
// has lost too many digits to cancellation (Problem::evaluate).
constexpr double kCancellation = 1e-6;

// The model in the search coordinates: discrete, scaled channels (u / su, y / sy).
struct Model {
  MatrixXd a, b, c, d, k;  // n x n, n x m, l x n, l x m, n x l
};

// The cost of a model with its initial state and input offset at their least-squares optimum.
struct Evaluation {
  double cost = kInf;  // weighted mean square residual
  VectorXd x0, u0;
};

// Where each matrix lives in the parameter vector: vec(a) | vec(b) | vec(c) [| vec(d)] [| vec(k)],
// column-major.
struct Layout {
  Index n, m, l;
  bool has_d, has_k;
  Index ob() const { return n * n; }
  Index oc() const { return ob() + n * m; }
  Index od() const { return oc() + l * n; }
  Index ok() const { return od() + (has_d ? l * m : 0); }
  Index size() const { return ok() + (has_k ? n * l : 0); }

  VectorXd pack(const Model& p) const {
    VectorXd t(size());
    t.head(n * n) = p.a.reshaped();
    t.segment(ob(), n * m) = p.b.reshaped();
    t.segment(oc(), l * n) = p.c.reshaped();
    if (has_d) t.segment(od(), l * m) = p.d.reshaped();
    if (has_k) t.segment(ok(), n * l) = p.k.reshaped();
    return t;
  }
  Model unpack(const VectorXd& t) const {
    Model p;
    p.a = t.head(n * n).reshaped(n, n);
    p.b = t.segment(ob(), n * m).reshaped(n, m);
    p.c = t.segment(oc(), l * n).reshaped(l, n);
    p.d = has_d ? MatrixXd(t.segment(od(), l * m).reshaped(l, m)) : MatrixXd::Zero(l, m);
    p.k = has_k ? MatrixXd(t.segment(ok(), n * l).reshaped(n, l)) : MatrixXd::Zero(n, l);
    return p;
  }
};

// A state transform x = T z applied to the model: (T^-1 a T, T^-1 b, c T, d, T^-1 k).
void transform(Model& p, const MatrixXd& t) {
  const MatrixXd ti = t.inverse();
  p.a = ti * p.a * t;
  p.b = ti * p.b;
  p.c = p.c * t;
  p.k = ti * p.k;
}

// No z-pole on the negative real axis (or at 0): the model has a continuous ZOH equivalent.
bool convertible(const MatrixXd& a) {
  const Eigen::VectorXcd z = Eigen::EigenSolver<MatrixXd>(a, false).eigenvalues();
  for (Index i = 0; i < z.size(); ++i) {
    if (!std::isfinite(z[i].real()) || !std::isfinite(z[i].imag())) return false;
    if (std::abs(z[i].imag()) <= 1e-12 * std::max(1.0, std::abs(z[i])) && z[i].real() <= 0.0)
      return false;
  }
  return true;
}

// Every eigenvalue of the predictor's A - K C inside the unit circle.
bool stablePredictor(const Model& p) {
  const Eigen::VectorXcd z = Eigen::EigenSolver<MatrixXd>(p.a - p.k * p.c, false).eigenvalues();
  for (Index i = 0; i < z.size(); ++i) {
    if (!(std::abs(z[i]) < 1.0)) return false;
  }
  return true;
}

class Problem {
 public:
  Problem(const MatrixXd& u, const MatrixXd& y, const VectorXd& w, const Layout& lay,
          const PemOptions& opt)
      : u_(u),
        y_(y),
        w_(w),
        sw_(w.cwiseSqrt()),
        lay_(lay),
        est_x0_(opt.estimate_x0),
        est_u0_(opt.estimate_input_offset),
        cancel_(opt.cancel) {}

  std::vector<bool> fixed;  // per parameter (Layout order): held at its value
  int evaluations = 0;

  Index linearCount() const { return (est_x0_ ? lay_.n : 0) + (est_u0_ ? lay_.m : 0); }

  // The cost with x0 and u0 at their least-squares optimum, in one pass: the residual of the
  // free response e = y - yhat(x0 = 0, u0 = 0) and the regressors of x0 (C P^k) and u0 (the
  // negated step response) accumulate into normal equations. False when cancelled.
  bool evaluate(const Model& p, Evaluation& ev) {
    return internal::withFixedOrder(
        lay_.n, [&](auto order) { return evaluateOf<decltype(order)::value>(p, ev); });
  }
  // evaluate with the state dimension Nx fixed at compile time (0: at run time).
  template <int Nx>
  bool evaluateOf(const Model& p, Evaluation& ev) {
    ++evaluations;
    const Index n = Nx > 0 ? Nx : lay_.n, m = lay_.m, l = lay_.l, N = u_.cols();
    const Index nl = linearCount();
    const MatrixXd pa = p.a - p.k * p.c;
    const MatrixXd pat = pa.transpose();
    const MatrixXd qb = p.b - p.k * p.d;
    VectorXd x = VectorXd::Zero(n), xn(n), yh(l);
    MatrixXd phit = p.c.transpose(), phin(n, l);  // (C P^k)^T
    MatrixXd s = MatrixXd::Zero(n, m), sn(n, m);  // state response to a step u0 = -1
    MatrixXd cs(l, m);
    // [sqrt(w) regressors | sqrt(w) e] of a block of samples as columns, then one rank update.
    constexpr Index kBlock = 64;
    MatrixXd rows(nl + 1, kBlock * l), gram = MatrixXd::Zero(nl + 1, nl + 1);
    Index filled = 0;
    double big = 0;
    for (Index t = 0; t < N; ++t) {
      const double* ut = u_.data() + t * m;
      const double* yt = y_.data() + t * l;
      internal::outputOf<Nx>(l, n, p.c.data(), x.data(), p.d.data(), ut, m, yh.data());
      if (est_u0_) {
        internal::gemm(l, lay_.n, m, p.c.data(), s.data(), cs.data());
        cs -= p.d;
      }
      for (Index o = 0; o < l; ++o) {
        double* row = rows.data() + (filled * l + o) * (nl + 1);
        const double sw = sw_[o];
        Index col = 0;
        if (est_x0_) {
          const double* ph = phit.data() + o * n;
          for (Index i = 0; i < n; ++i) row[col++] = sw * ph[i];
        }
        if (est_u0_) {
          for (Index j = 0; j < m; ++j) row[col++] = sw * cs(o, j);
        }
        row[nl] = sw * (yt[o] - yh[o]);
      }
      if (++filled == kBlock || t + 1 == N) {
        gram.selfadjointView<Eigen::Lower>().rankUpdate(rows.leftCols(filled * l));
        filled = 0;
      }
      internal::squareTimesOf<Nx>(n, pa.data(), x.data(), xn.data(), 1);
      for (Index j = 0; j < m; ++j) {
        const double* qj = qb.data() + j * n;
        for (Index i = 0; i < n; ++i) xn[i] += qj[i] * ut[j];
      }
      if (lay_.has_k) internal::gemv(n, l, p.k.data(), yt, xn.data(), true);
      x.swap(xn);
      if (est_x0_) {
        internal::squareTimesOf<Nx>(n, pat.data(), phit.data(), phin.data(), l);
        phit.swap(phin);
      }
      if (est_u0_) {
        internal::squareTimesOf<Nx>(n, pa.data(), s.data(), sn.data(), m);
        sn -= qb;
        s.swap(sn);
      }
      if ((t & 255) == 255) {
        if (cancelled()) return false;
        big = std::max(big, x.cwiseAbs().maxCoeff());
        if (est_x0_) big = std::max(big, phit.cwiseAbs().maxCoeff());
        if (!(big < 1e100)) {
          ev.cost = kInf;
          return true;
        }
      }
    }
    const MatrixXd g = gram.topLeftCorner(nl, nl).selfadjointView<Eigen::Lower>();
    const VectorXd h = gram.row(nl).head(nl).transpose();  // the lower triangle is filled
    const double see = gram(nl, nl);
    VectorXd theta = VectorXd::Zero(nl);
    if (nl > 0) {
      MatrixXd gr = g;
      gr.diagonal().array() += 1e-12 * std::max(gr.diagonal().maxCoeff(), 1e-300);
      theta = gr.ldlt().solve(h);
      if (!theta.allFinite()) theta.setZero();
    }
    ev.x0 = est_x0_ ? VectorXd(theta.head(n)) : VectorXd::Zero(n);
    ev.u0 = est_u0_ ? VectorXd(theta.tail(m)) : VectorXd::Zero(m);
    const double rest = see - theta.dot(2.0 * h - g * theta);
    // The normal equations lose the cost to cancellation when x0 and u0 explain nearly all of
    // the free response (an unstable mode's regressors grow by orders of magnitude over the
    // run, and rounding can leave 0 or less): then the residual is summed directly.
    if (nl > 0 && !(rest > kCancellation * see)) {
      if (!residual(p, ev)) return false;
    } else {
      ev.cost = std::max(0.0, rest) / static_cast<double>(N * l);
    }
    if (!std::isfinite(ev.cost)) ev.cost = kInf;
    return true;
  }

  // The cost at ev's x0 and u0, summed sample by sample. False when cancelled.
  bool residual(const Model& p, Evaluation& ev) {
    const Index n = lay_.n, m = lay_.m, l = lay_.l, N = u_.cols();
    const MatrixXd pa = p.a - p.k * p.c;
    const MatrixXd qb = p.b - p.k * p.d;
    VectorXd x = ev.x0, xn(n), v(m), yh(l);
    double sum = 0;
    for (Index t = 0; t < N; ++t) {
      for (Index j = 0; j < m; ++j) v[j] = u_(j, t) - ev.u0[j];
      yh.noalias() = p.c * x + p.d * v;
      for (Index o = 0; o < l; ++o) {
        const double e = y_(o, t) - yh[o];
        sum += w_[o] * e * e;
      }
      xn.noalias() = pa * x + qb * v + p.k * y_.col(t);
      x.swap(xn);
      if ((t & 255) == 255 && cancelled()) return false;
    }
    ev.cost = sum / static_cast<double>(N * l);
    return true;
  }

  // Normal equations of the residual r = sqrt(w) (y - yhat) in the search directions (columns
  // of `dirs`, parameter space) followed by x0 and u0: hess = J^T J, grad = J^T r, at x0 and u0
  // from `ev`. One pass; the sensitivity of the state along each direction is propagated
  // beside the state itself. Blocks of samples: the recursions run sample by sample, what
  // drives them and what they output as matrix products over the block.
  // With `at_p` the same pass also evaluates p: the residual is linear in x0 and u0, so their
  // optimum at p and the cost there follow from the pass's own x0 | u0 block (an accepted trial
  // point is not simulated twice). The normal equations are then linearised at ev's x0 and u0,
  // not at p's optimum; the reduced system in pemRefine eliminates the difference.
  bool normalEquations(const Model& p, const Evaluation& ev, const MatrixXd& dirs, MatrixXd& hess,
                       VectorXd& grad, Evaluation* at_p = nullptr) {
    return internal::withFixedOrder(lay_.n, [&](auto order) {
      return normalEquationsOf<decltype(order)::value>(p, ev, dirs, hess, grad, at_p);
    });
  }
  // normalEquations with the state dimension Nx fixed at compile time (0: at run time).
  template <int Nx>
  bool normalEquationsOf(const Model& p, const Evaluation& ev, const MatrixXd& dirs,
                         MatrixXd& hess, VectorXd& grad, Evaluation* at_p) {
    ++evaluations;
    const Index n = Nx > 0 ? Nx : lay_.n, m = lay_.m, l = lay_.l, N = u_.cols();
    const Index nd = dirs.cols(), nl = linearCount(), np = nd + nl;
    const MatrixXd pa = p.a - p.k * p.c;
    const MatrixXd pat = pa.transpose();
    const MatrixXd qb = p.b - p.k * p.d;
    // Per direction: the state sensitivity is driven by [dP dQ dK] [x; u - u0; y] and the
    // output's by [dC dD] [x; u - u0]; with simulation focus (K = 0, no dK) y drives nothing.
    const Index nv = n + m + (lay_.has_k ? l : 0);
    MatrixXd drive(n * nd, nv), out(l * nd, n + m);
    for (Index q = 0; q < nd; ++q) {
      const Model dq = lay_.unpack(dirs.col(q));
      drive.block(q * n, 0, n, n) = dq.a - dq.k * p.c - p.k * dq.c;
      drive.block(q * n, n, n, m) = dq.b - dq.k * p.d - p.k * dq.d;
      if (lay_.has_k) drive.block(q * n, n + m, n, l) = dq.k;
      out.block(q * l, 0, l, n) = dq.c;
      out.block(q * l, n, l, m) = dq.d;
    }
    constexpr Index kBlock = 64;
    MatrixXd vb(nv, kBlock);         // [x; u - u0] (and y with K) per sample
    MatrixXd phib(n * l, kBlock);    // (C P^k)^T per sample, the x0 regressors
    MatrixXd sb(n * m, kBlock);      // state response to a step u0 = -1
    MatrixXd sensb(n, nd * kBlock);  // the state sensitivities per sample
    MatrixXd ob(l * nd, kBlock), csb(l, nd * kBlock), cs(l, m);
    MatrixXd rows(np + 1, kBlock * l), gram = MatrixXd::Zero(np + 1, np + 1);
    VectorXd x = ev.x0, xn(n);
    MatrixXd phit = p.c.transpose(), phin(n, l);
    MatrixXd s = MatrixXd::Zero(n, m), sn(n, m);
    MatrixXd sens = MatrixXd::Zero(n, nd), sensn(n, nd);
    for (Index t0 = 0; t0 < N; t0 += kBlock) {
      const Index T = std::min(kBlock, N - t0);
      for (Index k = 0; k < T; ++k) {
        const Index t = t0 + k;
        const double* ut = u_.data() + t * m;
        const double* yt = y_.data() + t * l;
        double* v = vb.data() + k * nv;
        std::copy(x.data(), x.data() + n, v);
        for (Index j = 0; j < m; ++j) v[n + j] = ut[j] - ev.u0[j];
        if (lay_.has_k) std::copy(yt, yt + l, v + n + m);
        if (est_x0_) std::copy(phit.data(), phit.data() + n * l, phib.data() + k * n * l);
        if (est_u0_) std::copy(s.data(), s.data() + n * m, sb.data() + k * n * m);
        internal::squareTimesOf<Nx>(n, pa.data(), x.data(), xn.data(), 1);
        internal::gemv(n, m, qb.data(), v + n, xn.data(), true);
        if (lay_.has_k) internal::gemv(n, l, p.k.data(), yt, xn.data(), true);
        x.swap(xn);
        if (est_x0_) {
          internal::squareTimesOf<Nx>(n, pat.data(), phit.data(), phin.data(), l);
          phit.swap(phin);
        }
        if (est_u0_) {
          internal::squareTimesOf<Nx>(n, pa.data(), s.data(), sn.data(), m);
          sn -= qb;
          s.swap(sn);
        }
      }
      ob.leftCols(T).noalias() = out * vb.topRows(n + m).leftCols(T);
      for (Index k = 0; k < T; ++k) {
        std::copy(sens.data(), sens.data() + n * nd, sensb.data() + k * n * nd);
        internal::squareTimesOf<Nx>(n, pa.data(), sens.data(), sensn.data(), nd);
        // What drives them, sum_j v_j drive.col(j): long axpys (a block product at an inner
        // size of n + m cost several times more in packing).
        internal::gemv(n * nd, nv, drive.data(), vb.data() + k * nv, sensn.data(), true);
        sens.swap(sensn);
      }
      csb.leftCols(nd * T).noalias() = p.c * sensb.leftCols(nd * T);
      for (Index k = 0; k < T; ++k) {
        const double* v = vb.data() + k * nv;
        if (est_u0_) {
          cs.noalias() = p.c * sb.col(k).reshaped(n, m);
          cs -= p.d;
        }
        for (Index o = 0; o < l; ++o) {
          double* row = rows.data() + (k * l + o) * (np + 1);
          const double sw = sw_[o];
          const double* csk = csb.data() + k * nd * l;
          const double* obk = ob.data() + k * nd * l;
          for (Index q = 0; q < nd; ++q) row[q] = -sw * (obk[q * l + o] + csk[q * l + o]);
          Index col = nd;
          if (est_x0_) {
            const double* ph = phib.data() + k * n * l + o * n;
            for (Index i = 0; i < n; ++i) row[col++] = -sw * ph[i];
          }
          if (est_u0_) {
            for (Index j = 0; j < m; ++j) row[col++] = -sw * cs(o, j);
          }
          double yh = 0;
          for (Index i = 0; i < n; ++i) yh += p.c(o, i) * v[i];
          for (Index j = 0; j < m; ++j) yh += p.d(o, j) * v[n + j];
          row[np] = sw * (y_(o, t0 + k) - yh);
        }
      }
      gram.selfadjointView<Eigen::Lower>().rankUpdate(rows.leftCols(T * l));
      if (cancelled()) return false;
    }
    hess = gram.topLeftCorner(np, np).selfadjointView<Eigen::Lower>();
    grad = gram.row(np).head(np).transpose();
    if (at_p != nullptr) return costFromNormalEquations(p, ev, hess, grad, gram(np, np), *at_p);
    return true;
  }

  // The cost of p at its optimal x0 and u0 from the normal equations of a pass linearised at
  // ev's x0 and u0 (hess, grad: directions then x0 | u0; see: the residual's sum of squares).
  // The x0 | u0 block gives the step delta = -H^-1 g to the optimum and the cost see + g^T
  // delta. False when cancelled.
  bool costFromNormalEquations(const Model& p, const Evaluation& ev, const MatrixXd& hess,
                               const VectorXd& grad, double see, Evaluation& out) {
    const Index n = lay_.n, m = lay_.m, l = lay_.l, N = u_.cols(), nl = linearCount();
    VectorXd delta = VectorXd::Zero(nl);
    if (nl > 0) {
      MatrixXd hll = hess.bottomRightCorner(nl, nl);
      hll.diagonal().array() += 1e-12 * std::max(hll.diagonal().maxCoeff(), 1e-300);
      delta = -hll.ldlt().solve(grad.tail(nl));
      if (!delta.allFinite()) delta.setZero();
    }
    out.x0 = est_x0_ ? VectorXd(ev.x0 + delta.head(n)) : VectorXd::Zero(n);
    out.u0 = est_u0_ ? VectorXd(ev.u0 + delta.tail(m)) : VectorXd::Zero(m);
    const double rest = see + grad.tail(nl).dot(delta);
    out.cost = kInf;
    if (!std::isfinite(see) || !hess.allFinite() || !grad.allFinite()) return true;
    // As in evaluate: the cost lost to cancellation is summed sample by sample.
    if (nl > 0 && !(rest > kCancellation * see)) return residual(p, out);
    out.cost = std::max(0.0, rest) / static_cast<double>(N * l);
    if (!std::isfinite(out.cost)) out.cost = kInf;
    return true;
  }

  // Data-driven local coordinates at p: an orthonormal basis of the free parameters'
  // directions that no state transform produces. A transform x = (I + X) z moves the model
  // along (aX - Xa, -Xb, cX, 0, -Xk); only the X that keep the fixed parameters fixed count.
  MatrixXd localDirections(const Model& p) const {
    const Index n = lay_.n, np = lay_.size();
    MatrixXd tangent = MatrixXd::Zero(np, n * n);
    for (Index rr = 0; rr < n; ++rr) {
      for (Index ss = 0; ss < n; ++ss) {
        Model t;
        t.a = MatrixXd::Zero(n, n);
        t.a.col(ss) += p.a.col(rr);
        t.a.row(rr) -= p.a.row(ss);
        t.b = MatrixXd::Zero(n, lay_.m);
        t.b.row(rr) = -p.b.row(ss);
        t.c = MatrixXd::Zero(lay_.l, n);
        t.c.col(ss) = p.c.col(rr);
        t.d = MatrixXd::Zero(lay_.l, lay_.m);
        t.k = MatrixXd::Zero(n, lay_.l);
        t.k.row(rr) = -p.k.row(ss);
        tangent.col(rr * n + ss) = lay_.pack(t);
      }
    }
    std::vector<Index> free_rows, fixed_rows;
    for (Index i = 0; i < np; ++i)
      (fixed[static_cast<size_t>(i)] ? fixed_rows : free_rows).push_back(i);
    MatrixXd allowed = tangent(free_rows, Eigen::all);
    if (!fixed_rows.empty()) {
      const MatrixXd tf = tangent(fixed_rows, Eigen::all);
      Eigen::FullPivLU<MatrixXd> lu(tf);
      lu.setThreshold(1e-10);
      allowed = allowed * lu.kernel();
    }
    const Index nf = static_cast<Index>(free_rows.size());
    Eigen::ColPivHouseholderQR<MatrixXd> qr(allowed);
    qr.setThreshold(1e-9);
    const Index rank = qr.rank();
    const MatrixXd q = qr.householderQ() * MatrixXd::Identity(nf, nf);
    MatrixXd dirs = MatrixXd::Zero(np, nf - rank);
    for (Index i = 0; i < nf; ++i)
      dirs.row(free_rows[static_cast<size_t>(i)]) = q.row(i).tail(nf - rank);
    return dirs;
  }

 private:
  bool cancelled() const { return cancel_ != nullptr && cancel_->load(std::memory_order_relaxed); }

  const MatrixXd& u_;
  const MatrixXd& y_;
  VectorXd w_, sw_;
  Layout lay_;
  bool est_x0_, est_u0_;
  const std::atomic<bool>* cancel_;
};

// The ZOH-discrete model at ts; `what` names it in the errors.
Expected<model::StateSpaceXd> discreteAt(const model::StateSpaceXd& m, double ts,
                                         const std::string& what) {
  model::StateSpaceXd dm = m;
  if (!m.isDiscrete() || std::abs(m.ts - ts) > 1e-12 * ts) {
    model::StateSpaceXd ct = m;
    if (m.isDiscrete()) {
      if (Status s = model::d2cZoh(m, ct); !s.ok())
        return makeError(s.code, "pem: " + what + " model: " + s.message);
    }
    if (Status s = model::c2dZoh(ct, ts, dm); !s.ok() || !dm.A.allFinite() || !dm.B.allFinite())
      return makeError(ErrorCode::kNotFinite,
                       "pem: the " + what + " model will not discretise at Ts");
  } else if (!convertible(m.A)) {
    model::StateSpaceXd ct;
    const Status s = model::d2cZoh(m, ct);
    return makeError(s.ok() ? ErrorCode::kUnsupported : s.code,
                     "pem: " + what + " model: " + s.message);
  }
  return dm;
}

Error cancelled(int it) {
  return makeError(ErrorCode::kCancelled, "pem: cancelled at iteration " + std::to_string(it));
}

}  // namespace

Expected<PemResult> pemRefine(const model::StateSpaceXd& initial, const MatrixXd& u,
                              const MatrixXd& y, double ts, const PemOptions& opt,
                              const MatrixXd& initial_k) {
  if (Status s = model::validate(initial); !s.ok())
    return makeError(s.code, std::string("pem: initial ") + s.message);
  const Index n = initial.nx(), m = u.rows(), l = y.rows(), N = u.cols();
  if (initial.nu() != m || initial.ny() != l || y.cols() != N)
    return makeError(ErrorCode::kDimensionMismatch,
                     "pem: the data do not match the model's nu and ny");
  if (!u.allFinite() || !y.allFinite())
    return makeError(ErrorCode::kNotFinite, "pem: the data have a NaN or inf sample");
  if (!(ts > 0.0)) return makeError(ErrorCode::kInvalidArgument, "pem: Ts must be > 0");
  if (opt.integrators < 0 || opt.integrators > 1)
    return makeError(ErrorCode::kInvalidArgument, "pem: integrators must be 0 or 1");
  if (opt.output_weights.size() != 0 &&
      (opt.output_weights.size() != l || !(opt.output_weights.array() >= 0).all() ||
       !(opt.output_weights.array() > 0).any())) {
    return makeError(ErrorCode::kInvalidArgument,
                     "pem: output_weights needs ny non-negative entries, not all zero");
  }
  if (opt.initial_x0.size() != 0 && (opt.initial_x0.size() != n || !opt.initial_x0.allFinite()))
    return makeError(ErrorCode::kInvalidArgument,
                     "pem: initial_x0 needs nx finite entries (or none)");
  const bool prediction = opt.focus == Focus::kPrediction;
  const Index p_est = n * (m + l) + (opt.estimate_d ? l * m : 0) + (prediction ? n * l : 0) +
                      (opt.estimate_x0 ? n : 0) + (opt.estimate_input_offset ? m : 0);
  if (N * l < 2 * p_est)
    return makeError(ErrorCode::kInvalidArgument, "too few samples: N = " + std::to_string(N) +
                                                      " for " + std::to_string(p_est) +
                                                      " parameters");

  Expected<model::StateSpaceXd> discrete = discreteAt(initial, ts, "initial");
  if (!discrete.ok()) return discrete.error();
  const model::StateSpaceXd& dm = discrete.value();
  model::StateSpaceXd challenger;
  if (opt.challenger) {
    if (prediction)
      return makeError(ErrorCode::kInvalidArgument,
                       "pem: a challenger is for simulation focus only");
    const model::StateSpaceXd& c = *opt.challenger;
    if (Status s = model::validate(c); !s.ok())
      return makeError(s.code, std::string("pem: challenger ") + s.message);
    if (c.nx() != n || c.nu() != m || c.ny() != l)
      return makeError(ErrorCode::kDimensionMismatch,
                       "pem: the challenger's nx, nu and ny differ from the initial model's");
    Expected<model::StateSpaceXd> cd = discreteAt(c, ts, "challenger");
    if (!cd.ok()) return cd.error();
    challenger = std::move(cd.value());
  }
  // Channel scaling (no centring: an offset is the model's, through u0).
  VectorXd su(m), sy(l);
  MatrixXd us(m, N), ys(l, N);
  for (Index c = 0; c < m; ++c) {
    const double s = std::sqrt((u.row(c).array() - u.row(c).mean()).square().mean());
    su[c] = s > 0 ? s : 1.0;
    us.row(c) = u.row(c) / su[c];
  }
  for (Index c = 0; c < l; ++c) {
    const double s = std::sqrt((y.row(c).array() - y.row(c).mean()).square().mean());
    sy[c] = s > 0 ? s : 1.0;
    ys.row(c) = y.row(c) / sy[c];
  }
  VectorXd w = VectorXd::Ones(l);
  if (opt.output_weights.size() == l) w = opt.output_weights.cwiseProduct(sy.cwiseAbs2());

  // A discrete model at ts in the search coordinates (K = 0).
  const auto scaled = [&](const model::StateSpaceXd& dmod) {
    Model p;
    p.a = dmod.A;
    p.b = dmod.B * su.asDiagonal();
    p.c = sy.cwiseInverse().asDiagonal() * dmod.C;
    p.d = opt.estimate_d ? MatrixXd(sy.cwiseInverse().asDiagonal() * dmod.D * su.asDiagonal())
                         : MatrixXd::Zero(l, m);
    p.k = MatrixXd::Zero(n, l);
    return p;
  };
  Model p0 = scaled(dm);
  if (prediction && initial_k.rows() == n && initial_k.cols() == l)
    p0.k = initial_k * sy.asDiagonal();

  const Layout lay{n, m, l, opt.estimate_d, prediction};
  Problem prob(us, ys, w, lay, opt);
  prob.fixed.assign(static_cast<size_t>(lay.size()), false);
  Evaluation ev;
  if (opt.integrators == 1 && opt.estimate_x0 && !opt.estimate_input_offset &&
      opt.initial_x0.size() > 0) {
    ev.x0 = opt.initial_x0;  // the cost is the pinned model's, below
    ev.u0 = VectorXd::Zero(m);
  } else {
    if (!prob.evaluate(p0, ev)) return cancelled(0);
    if (!std::isfinite(ev.cost))
      return makeError(ErrorCode::kNotFinite,
                       "pem: the initial model's response overflowed (unstable initial model)");
  }

  // Whiten the states of the initial model on these data, for a well-scaled search. The
  // transform leaves the cost where it is and moves x0 to L^-1 x0.
  {
    MatrixXd cov = MatrixXd::Zero(n, n);
    const MatrixXd pa = p0.a - p0.k * p0.c, qb = p0.b - p0.k * p0.d;
    constexpr Index kBlock = 64;
    MatrixXd xb(n, kBlock);
    VectorXd x = ev.x0, xn(n), v(m);
    Index filled = 0;
    for (Index t = 0; t < N; ++t) {
      xb.col(filled) = x;
      if (++filled == kBlock || t + 1 == N) {
        cov.selfadjointView<Eigen::Lower>().rankUpdate(xb.leftCols(filled));
        filled = 0;
        if (!x.allFinite()) break;
      }
      for (Index j = 0; j < m; ++j) v[j] = us(j, t) - ev.u0[j];
      internal::squareTimes(n, pa.data(), x.data(), xn.data(), 1);
      internal::gemv(n, m, qb.data(), v.data(), xn.data(), true);
      if (lay.has_k) internal::gemv(n, l, p0.k.data(), ys.data() + t * l, xn.data(), true);
      x.swap(xn);
    }
    cov = cov.selfadjointView<Eigen::Lower>();
    cov /= static_cast<double>(N);
    cov.diagonal().array() += 1e-9 * cov.diagonal().maxCoeff() + 1e-300;
    Eigen::LLT<MatrixXd> llt(cov);
    if (llt.info() == Eigen::Success && cov.allFinite()) {
      const MatrixXd t = llt.matrixL();
      transform(p0, t);
      ev.x0 = t.triangularView<Eigen::Lower>().solve(ev.x0);
    }
  }
  // Pin an integrator: the real pole nearest z = 1 becomes exactly 1, in a basis where it is
  // the first state (the first column of a is e1, and stays so).
  if (opt.integrators == 1) {
    Eigen::EigenSolver<MatrixXd> es(p0.a);
    Index best = 0;
    for (Index i = 1; i < n; ++i) {
      if (std::abs(es.eigenvalues()[i] - 1.0) < std::abs(es.eigenvalues()[best] - 1.0)) best = i;
    }
    if (std::abs(es.eigenvalues()[best].imag()) > 1e-9)
      return makeError(ErrorCode::kInvalidArgument,
                       "pem: the pole nearest s = 0 is complex; cannot pin an integrator");
    VectorXd v = es.eigenvectors().col(best).real();
    v.normalize();
    const MatrixXd q = Eigen::HouseholderQR<MatrixXd>(v).householderQ();
    transform(p0, q);
    ev.x0 = q.transpose() * ev.x0;  // the old optimum in the new basis (q is orthogonal)
    p0.a.col(0).setZero();
    p0.a(0, 0) = 1.0;
    for (Index r = 0; r < n; ++r) prob.fixed[static_cast<size_t>(r)] = true;
  }

  VectorXd theta = lay.pack(p0);
  // The challenger's test (PemOptions::challenger): the start's cost (again, when the pinned
  // pole moved it) beside the challenger's.
  bool start_holds = false;
  if (opt.challenger) {
    Evaluation start = ev, rival;
    if (opt.integrators == 1 && !prob.evaluate(p0, start)) return cancelled(0);
    if (!prob.evaluate(scaled(challenger), rival)) return cancelled(0);
    if (std::isfinite(start.cost) && std::isfinite(rival.cost) &&
        rival.cost >= (1.0 - opt.tolerance) * start.cost) {
      ev = std::move(start);
      start_holds = true;
    }
  }
  // The normal equations at theta (with dirs), when a pass that evaluated theta left them.
  MatrixXd dirs, hess;
  VectorXd grad;
  bool linearised = false;
  if (opt.integrators == 1 && !start_holds) {
    // The pinned pole moved the model: its cost again, from the first normal-equations pass
    // (linearised at the old x0 and u0).
    dirs = prob.localDirections(p0);
    Evaluation pinned;
    if (dirs.cols() == 0 ? !prob.evaluate(p0, pinned)
                         : !prob.normalEquations(p0, ev, dirs, hess, grad, &pinned))
      return cancelled(0);
    ev = std::move(pinned);
    linearised = dirs.cols() > 0;
    if (!std::isfinite(ev.cost))
      return makeError(ErrorCode::kNotFinite,
                       "pem: the initial model's response overflowed (unstable initial model)");
  }
  PemResult res;
  res.initial_cost = ev.cost;

  const Index nl = prob.linearCount();
  double lambda = 1e-3;
  int it = 0;
  // The fit after each accepted step (points), for the stall test.
  const double mean_w = w.mean();
  const auto fitOf = [mean_w](double cost) { return 100.0 * (1.0 - std::sqrt(cost / mean_w)); };
  std::vector<double> fits{fitOf(ev.cost)};
  // The first trial of an iteration runs as a normal-equations pass (its cost from the same
  // pass) when the last step was accepted at its first trial and achieved at least kFuseGain of
  // the decrease its Gauss-Newton model promised: the next step, at a fifth of the damping, is
  // then likely accepted too. A refused fused trial costs a sensitivity pass for a cost.
  // kFuseGain from the suite: converging searches achieve 0.94-1.03 of the promise; the damping
  // of three_decades' search alternates between refusals and acceptances, and at 0.75 its
  // full-rate search refused a fused trial after a step that achieved 0.87.
  constexpr double kFuseGain = 0.9;
  bool fuse = true;
  res.converged = start_holds;
  for (; !start_holds && it < opt.max_iterations; ++it) {
    if (opt.progress && !opt.progress(PemProgress{it, ev.cost, lambda})) return cancelled(it);
    if (!linearised) {
      const Model p = lay.unpack(theta);
      dirs = prob.localDirections(p);
      if (dirs.cols() == 0) break;
      if (!prob.normalEquations(p, ev, dirs, hess, grad)) return cancelled(it);
    }
    linearised = false;
    const Index nd = dirs.cols();
    res.directions = static_cast<int>(nd);
    if (!hess.allFinite() || !grad.allFinite())
      return makeError(ErrorCode::kNotFinite, "pem: the Jacobian is not finite");
    // Eliminate x0 and u0: the reduced Gauss-Newton system. Their block is at its optimum, or
    // (normal equations from an accepted trial's pass) one Gauss-Newton step from it, which the
    // reduction takes.
    MatrixXd hr = hess.topLeftCorner(nd, nd);
    VectorXd gr = grad.head(nd);
    if (nl > 0) {
      MatrixXd hll = hess.bottomRightCorner(nl, nl);
      hll.diagonal().array() += 1e-12 * std::max(hll.diagonal().maxCoeff(), 1e-300);
      const Eigen::LDLT<MatrixXd> ldl(hll);
      const MatrixXd hlt = hess.bottomLeftCorner(nl, nd);
      hr -= hlt.transpose() * ldl.solve(hlt);
      gr -= hlt.transpose() * ldl.solve(grad.tail(nl));
    }
    const VectorXd diag =
        hr.diagonal().cwiseMax(1e-12 * std::max(hr.diagonal().maxCoeff(), 1e-300));
    // Converged when the Gauss-Newton step would improve the cost by less than the tolerance:
    // the decrease of r^T r is g^T H^-1 g.
    double expected = kInf;
    {
      MatrixXd hg = hr;
      hg.diagonal() += 1e-10 * diag;
      expected = gr.dot(hg.ldlt().solve(gr));
      if (std::isfinite(expected) &&
          expected < opt.tolerance * ev.cost * static_cast<double>(N * l)) {
        res.converged = true;
        break;
      }
    }
    // A last step: the Gauss-Newton model promises less than kLastStep tolerances. A step that
    // achieves at least kFuseGain of that promise ends the search: the trial is costed by a
    // plain pass instead of a normal-equations pass whose only use would be to find it
    // converged. Over the suite and EMPS the promise after such a step was at most 0.33 of the
    // one before (EMPS at 50 Hz; 0.27 over the suite), so the search stops with less than 2.4
    // tolerances promised: a relative decrease of the cost below 2.4e-4 forgone, under
    // (100 - fit) x 1.2e-4 fit points. (At 3, the tolerance itself, two_mass_spring's and
    // mimo_noise_20's searches spent that pass after promises of 6.2 and 4.5 tolerances.)
    constexpr double kLastStep = 7.0;
    const bool last =
        std::isfinite(expected) &&
        expected < kLastStep * opt.tolerance * ev.cost * static_cast<double>(N * l);
    bool accepted = false, small = false, first = true, done = false;
    for (int tries = 0; tries < 12; ++tries) {
      MatrixXd aug = hr;
      aug.diagonal() += lambda * diag;
      const VectorXd step = aug.ldlt().solve(-gr);
      if (!step.allFinite()) {
        lambda *= 10;
        continue;
      }
      const VectorXd tn = theta + dirs * step;
      const Model pn = lay.unpack(tn);
      Evaluation en;
      // No z-pole without a continuous equivalent; with prediction focus a stable predictor
      // (a predictor gain that makes A - K C unstable predicts nothing beyond its data).
      if (!convertible(pn.a) || (prediction && !stablePredictor(pn))) {
        lambda *= 8;
        continue;
      }
      const bool first_trial = first, fused = fuse && first && !last;
      first = false;
      MatrixXd dirs_n, hess_n;
      VectorXd grad_n;
      if (fused) {
        dirs_n = prob.localDirections(pn);
        if (!prob.normalEquations(pn, ev, dirs_n, hess_n, grad_n, &en)) return cancelled(it);
      } else if (!prob.evaluate(pn, en)) {
        return cancelled(it);
      }
      if (std::isfinite(en.cost) && en.cost < ev.cost) {
        const double rel = (ev.cost - en.cost) / ev.cost;
        // The decrease of r^T r the reduced Gauss-Newton model promised for this step.
        const double promised = -(2.0 * gr.dot(step) + step.dot(hr * step));
        const double achieved = (ev.cost - en.cost) * static_cast<double>(N * l);
        theta = tn;
        ev = en;
        lambda = std::max(lambda / 5, 1e-9);
        accepted = true;
        small = rel < opt.tolerance;
        fuse = first_trial && promised > 0 && achieved >= kFuseGain * promised;
        done = last && achieved >= kFuseGain * expected;
        if (fused && dirs_n.cols() > 0) {
          dirs = std::move(dirs_n);
          hess = std::move(hess_n);
          grad = std::move(grad_n);
          linearised = true;
        }
        break;
      }
      lambda *= 8;
    }
    if (accepted) fits.push_back(fitOf(ev.cost));
    const auto k = static_cast<size_t>(std::max(1, opt.stall_iterations));
    const bool stalled = opt.stall_fit_gain > 0 && fits.size() > k &&
                         fits.back() - fits[fits.size() - 1 - k] < opt.stall_fit_gain;
    if (!accepted || small || stalled || done) {
      res.converged = true;
      ++it;
      break;
    }
  }
  res.iterations = it;
  res.cost = ev.cost;
  res.evaluations = prob.evaluations;

  // Back to the data's units and to continuous time.
  const Model p = lay.unpack(theta);
  model::StateSpaceXd disc;
  disc.A = p.a;
  disc.B = p.b * su.cwiseInverse().asDiagonal();
  disc.C = sy.asDiagonal() * p.c;
  disc.D = sy.asDiagonal() * p.d * su.cwiseInverse().asDiagonal();
  disc.ts = ts;
  if (Status s = model::d2cZoh(disc, res.continuous); !s.ok())
    return makeError(s.code, std::string("pem: ") + s.message);
  if (opt.integrators == 1) res.continuous.A.col(0).setZero();
  res.K = p.k * sy.cwiseInverse().asDiagonal();
  res.x0 = ev.x0;
  res.input_offset = ev.u0.cwiseProduct(su);
  if (Status s = model::c2dZoh(res.continuous, ts, res.discrete); !s.ok())
    return makeError(s.code, std::string("pem: ") + s.message);
  return res;
}

}  // namespace motorlab::ident
