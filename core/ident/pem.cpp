#include "core/ident/pem.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/ident/validate.hpp"
#include "core/model/analysis.hpp"
#include "core/model/expm.hpp"

namespace motorlab::ident {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Model in the search coordinates: scaled channels, a = A ts, b = B ts (dimensionless).
struct Params {
  MatrixXd a, b, c, d, k;
};

enum class Slot : std::uint8_t { kA, kB, kC, kD, kK };
struct Entry {
  Slot slot;
  Index r, c;
};

class Problem {
 public:
  Problem(const MatrixXd& u, const MatrixXd& y, const VectorXd& w, bool est_x0,
          const std::atomic<bool>* cancel)
      : u_(u), y_(y), sqrt_w_(w.cwiseSqrt()), w_(w), est_x0_(est_x0), cancel_(cancel) {}

  std::vector<Entry> free;
  Params base;
  // Kinematic structure: C.row(speed) = kappa * a.row(0).
  int kin_speed = -1;
  double kin_kappa = 0;
  int evaluations = 0;

  Params unpack(const VectorXd& theta) const {
    Params p = base;
    for (size_t q = 0; q < free.size(); ++q) {
      const Entry& e = free[q];
      MatrixXd& m = e.slot == Slot::kA   ? p.a
                    : e.slot == Slot::kB ? p.b
                    : e.slot == Slot::kC ? p.c
                    : e.slot == Slot::kD ? p.d
                                         : p.k;
      m(e.r, e.c) = theta[static_cast<Index>(q)];
    }
    if (kin_speed >= 0) p.c.row(kin_speed) = kin_kappa * p.a.row(0);
    return p;
  }

  VectorXd pack(const Params& p) const {
    VectorXd theta(static_cast<Index>(free.size()));
    for (size_t q = 0; q < free.size(); ++q) {
      const Entry& e = free[q];
      const MatrixXd& m = e.slot == Slot::kA   ? p.a
                          : e.slot == Slot::kB ? p.b
                          : e.slot == Slot::kC ? p.c
                          : e.slot == Slot::kD ? p.d
                                               : p.k;
      theta[static_cast<Index>(q)] = m(e.r, e.c);
    }
    return theta;
  }

  static bool discretise(const Params& p, MatrixXd& ad, MatrixXd& bd) {
    const Index n = p.a.rows(), m = p.b.cols();
    MatrixXd blk = MatrixXd::Zero(n + m, n + m);
    blk.topLeftCorner(n, n) = p.a;
    blk.topRightCorner(n, m) = p.b;
    MatrixXd e;
    if (!model::expm(blk, e).ok()) return false;
    ad = e.topLeftCorner(n, n);
    bd = e.topRightCorner(n, m);
    return true;
  }

  // Weighted residuals (N * ny) with x0 eliminated; returns false when the cancel flag is set.
  // A model that overflows gets an infinite cost.
  bool residuals(const VectorXd& theta, VectorXd& r, VectorXd* x0_out = nullptr) {
    ++evaluations;
    if (cancel_ != nullptr && cancel_->load(std::memory_order_relaxed)) return false;
    const Params p = unpack(theta);
    const Index n = p.a.rows(), m = u_.rows(), l = y_.rows(), N = u_.cols();
    r.resize(N * l);
    MatrixXd ad, bd;
    if (!discretise(p, ad, bd)) {
      r.setConstant(kInf);
      return true;
    }
    const MatrixXd abar = ad - p.k * p.c;
    const MatrixXd bbar = bd - p.k * p.d;
    const Index nf = est_x0_ ? n : 0;
    const Index stride = l * (nf + 1);
    buf_.resize(N * stride);
    std::vector<double> x(static_cast<size_t>(n), 0.0), xn(static_cast<size_t>(n));
    // The free response's regressors C A^k (l x n, column-major), propagated as rows: l n^2
    // per sample instead of the n^3 of A^k itself.
    std::vector<double> phi(static_cast<size_t>(l * n)), phn(static_cast<size_t>(l * n));
    std::copy(p.c.data(), p.c.data() + l * n, phi.begin());
    const double* A = abar.data();
    const double* B = bbar.data();
    const double* C = p.c.data();
    const double* D = p.d.data();
    const double* K = p.k.data();
    double big = 0;
    for (Index t = 0; t < N; ++t) {
      const double* ut = u_.data() + t * m;
      const double* yt = y_.data() + t * l;
      double* out = buf_.data() + t * stride;
      for (Index o = 0; o < l; ++o) {
        double s = 0;
        for (Index i = 0; i < n; ++i) s += C[o + i * l] * x[static_cast<size_t>(i)];
        for (Index j = 0; j < m; ++j) s += D[o + j * l] * ut[j];
        out[o] = s;
        for (Index c = 0; c < nf; ++c) out[l + c * l + o] = phi[static_cast<size_t>(o + c * l)];
      }
      for (Index i = 0; i < n; ++i) {
        double s = 0;
        for (Index q = 0; q < n; ++q) s += A[i + q * n] * x[static_cast<size_t>(q)];
        for (Index j = 0; j < m; ++j) s += B[i + j * n] * ut[j];
        for (Index o = 0; o < l; ++o) s += K[i + o * n] * yt[o];
        xn[static_cast<size_t>(i)] = s;
      }
      x.swap(xn);
      if (nf > 0) {
        for (Index c = 0; c < n; ++c) {
          for (Index o = 0; o < l; ++o) {
            double s = 0;
            for (Index q = 0; q < n; ++q) s += phi[static_cast<size_t>(o + q * l)] * A[q + c * n];
            phn[static_cast<size_t>(o + c * l)] = s;
          }
        }
        phi.swap(phn);
      }
      if ((t & 63) == 0) {
        for (Index i = 0; i < n; ++i) big = std::max(big, std::abs(x[static_cast<size_t>(i)]));
        if (nf > 0) big = std::max(big, std::abs(phi[0]) + std::abs(phi.back()));
        if (!(big < 1e100)) {
          r.setConstant(kInf);
          return true;
        }
      }
    }
    VectorXd x0 = VectorXd::Zero(n);
    if (nf > 0) {
      MatrixXd g = MatrixXd::Zero(n, n);
      VectorXd h = VectorXd::Zero(n);
      for (Index t = 0; t < N; ++t) {
        const double* out = buf_.data() + t * stride;
        for (Index o = 0; o < l; ++o) {
          const Eigen::Map<const VectorXd, 0, Eigen::InnerStride<>> psi(out + l + o, n,
                                                                        Eigen::InnerStride<>(l));
          const double e = y_(o, t) - out[o];
          g.noalias() += w_[o] * psi * psi.transpose();
          h.noalias() += (w_[o] * e) * psi;
        }
      }
      g.diagonal().array() += 1e-12 * std::max(g.diagonal().maxCoeff(), 1e-300);
      x0 = g.ldlt().solve(h);
      if (!x0.allFinite()) x0.setZero();
    }
    for (Index t = 0; t < N; ++t) {
      const double* out = buf_.data() + t * stride;
      for (Index o = 0; o < l; ++o) {
        double yh = out[o];
        for (Index c = 0; c < nf; ++c) yh += out[l + c * l + o] * x0[c];
        r[t * l + o] = sqrt_w_[o] * (y_(o, t) - yh);
      }
    }
    if (!r.allFinite()) r.setConstant(kInf);
    if (x0_out != nullptr) *x0_out = x0;
    return true;
  }

 private:
  const MatrixXd& u_;
  const MatrixXd& y_;
  VectorXd sqrt_w_;
  VectorXd w_;
  bool est_x0_;
  const std::atomic<bool>* cancel_;
  std::vector<double> buf_;
};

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
  const bool kin = opt.structure == Structure::kKinematic;
  if (kin && (l < 2 || opt.position_output == opt.speed_output || opt.position_output < 0 ||
              opt.speed_output < 0 || opt.position_output >= l || opt.speed_output >= l)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "pem: the kinematic structure needs distinct position and speed outputs");
  }
  const Index p_est = n * n + n * m + n * l + (opt.estimate_d ? l * m : 0) +
                      (opt.focus == Focus::kPrediction ? n * l : 0);
  if (N * l < 2 * p_est)
    return makeError(ErrorCode::kInvalidArgument, "too few samples: N = " + std::to_string(N) +
                                                      " for " + std::to_string(p_est) +
                                                      " parameters");

  // Continuous initial model.
  model::StateSpaceXd ct = initial;
  if (initial.isDiscrete()) {
    if (Status s = model::d2cZoh(initial, ct); !s.ok())
      return makeError(s.code, std::string("pem: initial model: ") + s.message);
  }
  // Channel scaling.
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

  Params p0;
  p0.a = ct.A * ts;
  p0.b = ct.B * su.asDiagonal() * ts;
  p0.c = sy.cwiseInverse().asDiagonal() * ct.C;
  p0.d = opt.estimate_d ? MatrixXd(sy.cwiseInverse().asDiagonal() * ct.D * su.asDiagonal())
                        : MatrixXd::Zero(l, m);
  p0.k = MatrixXd::Zero(n, l);
  if (initial_k.size() == n * l) p0.k = initial_k * sy.asDiagonal();

  auto transform = [&](const MatrixXd& t) {
    const MatrixXd ti = t.inverse();
    p0.a = ti * p0.a * t;
    p0.b = ti * p0.b;
    p0.c = p0.c * t;
    p0.k = ti * p0.k;
  };
  // Whiten the states of the initial model on these data, for a well-scaled search.
  {
    model::StateSpaceXd dm;
    MatrixXd ad, bd;
    if (!Problem::discretise(p0, ad, bd))
      return makeError(ErrorCode::kNotFinite, "pem: the initial model will not discretise");
    Expected<VectorXd> x0 = [&]() -> Expected<VectorXd> {
      dm.A = ad;
      dm.B = bd;
      dm.C = p0.c;
      dm.D = p0.d;
      dm.ts = ts;
      return estimateInitialState(dm, us, ys);
    }();
    if (x0.ok()) {
      MatrixXd cov = MatrixXd::Zero(n, n);
      VectorXd x = x0.value(), xn(n);
      for (Index t = 0; t < N && x.allFinite(); ++t) {
        cov.noalias() += x * x.transpose();
        xn.noalias() = ad * x + bd * us.col(t);
        x.swap(xn);
      }
      cov /= static_cast<double>(N);
      cov.diagonal().array() += 1e-9 * cov.diagonal().maxCoeff() + 1e-300;
      Eigen::LLT<MatrixXd> llt(cov);
      if (llt.info() == Eigen::Success && cov.allFinite()) transform(llt.matrixL());
    }
  }

  Problem prob(us, ys, w, opt.estimate_x0, opt.cancel);
  bool pin_col0 = false;
  if (!kin && opt.integrators == 1) {
    Eigen::EigenSolver<MatrixXd> es(p0.a);
    Index best = 0;
    for (Index i = 1; i < n; ++i) {
      if (std::abs(es.eigenvalues()[i]) < std::abs(es.eigenvalues()[best])) best = i;
    }
    if (std::abs(es.eigenvalues()[best].imag()) > 1e-9)
      return makeError(ErrorCode::kInvalidArgument,
                       "pem: the pole nearest s = 0 is complex; cannot pin an integrator");
    VectorXd v = es.eigenvectors().col(best).real();
    v.normalize();
    MatrixXd q = Eigen::HouseholderQR<MatrixXd>(v).householderQ();
    transform(q);
    p0.a.col(0).setZero();
    pin_col0 = true;
  }
  const double kappa = kin ? sy[opt.position_output] / (sy[opt.speed_output] * ts) : 0.0;
  if (kin) {
    const VectorXd cp = p0.c.row(opt.position_output).transpose();
    if (!(cp.norm() > 0))
      return makeError(ErrorCode::kSingular,
                       "pem: the initial model does not see the position output");
    MatrixXd q = Eigen::HouseholderQR<MatrixXd>(cp).householderQ();
    MatrixXd t(n, n);
    t.col(0) = cp / cp.squaredNorm();
    t.rightCols(n - 1) = q.rightCols(n - 1);
    transform(t);
    p0.c.row(opt.position_output).setZero();
    p0.c(opt.position_output, 0) = 1.0;
    p0.b.row(0).setZero();
    p0.d.row(opt.position_output).setZero();
    p0.d.row(opt.speed_output).setZero();
    if (opt.integrators == 1) {
      p0.a.col(0).setZero();
      pin_col0 = true;
    }
    prob.kin_speed = opt.speed_output;
    prob.kin_kappa = kappa;
  }
  prob.base = p0;
  for (Index c = 0; c < n; ++c) {
    for (Index r = 0; r < n; ++r) {
      if (!(pin_col0 && c == 0)) prob.free.push_back({Slot::kA, r, c});
    }
  }
  for (Index c = 0; c < m; ++c) {
    for (Index r = kin ? 1 : 0; r < n; ++r) prob.free.push_back({Slot::kB, r, c});
  }
  for (Index c = 0; c < n; ++c) {
    for (Index r = 0; r < l; ++r) {
      if (!kin || (r != opt.position_output && r != opt.speed_output))
        prob.free.push_back({Slot::kC, r, c});
    }
  }
  if (opt.estimate_d) {
    for (Index c = 0; c < m; ++c) {
      for (Index r = 0; r < l; ++r) {
        if (!kin || (r != opt.position_output && r != opt.speed_output))
          prob.free.push_back({Slot::kD, r, c});
      }
    }
  }
  if (opt.focus == Focus::kPrediction) {
    for (Index c = 0; c < l; ++c) {
      for (Index r = 0; r < n; ++r) prob.free.push_back({Slot::kK, r, c});
    }
  }
  const Index np = static_cast<Index>(prob.free.size());
  VectorXd theta = prob.pack(p0);
  VectorXd r;
  if (!prob.residuals(theta, r)) return cancelled(0);
  const double norm_n = static_cast<double>(N * l);
  double cost = r.squaredNorm() / norm_n;
  if (!std::isfinite(cost))
    return makeError(ErrorCode::kNotFinite,
                     "pem: the initial model's response overflowed (unstable initial model)");
  PemResult res;
  res.initial_cost = cost;

  MatrixXd jac(N * l, np);
  VectorXd rp;
  double lambda = 1e-3;
  int small_steps = 0;
  int it = 0;
  for (; it < opt.max_iterations; ++it) {
    if (opt.progress && !opt.progress(PemProgress{it, cost, lambda})) return cancelled(it);
    for (Index q = 0; q < np; ++q) {
      const double h = 1e-7 * std::max(std::abs(theta[q]), 1e-2);
      VectorXd tp = theta;
      tp[q] += h;
      if (!prob.residuals(tp, rp)) return cancelled(it);
      if (!rp.allFinite()) {
        tp[q] = theta[q] - h;
        if (!prob.residuals(tp, rp)) return cancelled(it);
        jac.col(q) = (r - rp) / h;
      } else {
        jac.col(q) = (rp - r) / h;
      }
    }
    if (!jac.allFinite())
      return makeError(ErrorCode::kNotFinite, "pem: the Jacobian is not finite");
    MatrixXd hess(np, np);
    hess.setZero();
    hess.selfadjointView<Eigen::Lower>().rankUpdate(jac.transpose());
    hess = hess.selfadjointView<Eigen::Lower>();
    const VectorXd grad = jac.transpose() * r;
    const VectorXd diag =
        hess.diagonal().cwiseMax(1e-12 * std::max(hess.diagonal().maxCoeff(), 1e-300));
    bool accepted = false;
    for (int tries = 0; tries < 12; ++tries) {
      MatrixXd aug = hess;
      aug.diagonal() += lambda * diag;
      const VectorXd step = aug.ldlt().solve(-grad);
      if (!step.allFinite()) {
        lambda *= 10;
        continue;
      }
      const VectorXd tn = theta + step;
      if (!prob.residuals(tn, rp)) return cancelled(it);
      const double cn = rp.squaredNorm() / norm_n;
      if (std::isfinite(cn) && cn < cost) {
        const double rel = (cost - cn) / cost;
        theta = tn;
        r.swap(rp);
        cost = cn;
        lambda = std::max(lambda / 5, 1e-9);
        accepted = true;
        small_steps = rel < opt.tolerance ? small_steps + 1 : 0;
        break;
      }
      lambda *= 8;
    }
    if (!accepted || small_steps >= 2) {
      res.converged = true;
      ++it;
      break;
    }
  }
  res.iterations = it;
  VectorXd x0s;
  if (!prob.residuals(theta, r, &x0s)) return cancelled(it);
  res.cost = r.squaredNorm() / norm_n;
  res.evaluations = prob.evaluations;

  // Back to the data's units.
  const Params p = prob.unpack(theta);
  const double state_scale =
      kin ? sy[opt.position_output] : 1.0;  // kinematic: x[0] in position units
  res.continuous.A = p.a / ts;
  res.continuous.B = state_scale * p.b * su.cwiseInverse().asDiagonal() / ts;
  res.continuous.C = sy.asDiagonal() * p.c / state_scale;
  res.continuous.D = sy.asDiagonal() * p.d * su.cwiseInverse().asDiagonal();
  res.continuous.ts = 0.0;
  res.K = state_scale * p.k * sy.cwiseInverse().asDiagonal();
  res.x0 = state_scale * x0s;
  if (Status s = model::c2dZoh(res.continuous, ts, res.discrete); !s.ok())
    return makeError(s.code, std::string("pem: ") + s.message);
  return res;
}

}  // namespace motorlab::ident
