#include "core/ident/validate.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <complex>

#include "core/ident/internal.hpp"
#include "core/ident/preprocess.hpp"
#include "core/model/analysis.hpp"

namespace motorlab::ident {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

VectorXd fitPercent(const MatrixXd& y, const MatrixXd& yhat) {
  VectorXd f(y.rows());
  for (Index o = 0; o < y.rows(); ++o) {
    const double den = (y.row(o).array() - y.row(o).mean()).matrix().norm();
    const double num = (y.row(o) - yhat.row(o)).norm();
    f[o] = den > 0 ? 100.0 * (1.0 - num / den)
                   : (num == 0 ? 100.0 : -std::numeric_limits<double>::infinity());
  }
  return f;
}

VectorXd rmse(const MatrixXd& y, const MatrixXd& yhat) {
  VectorXd r(y.rows());
  for (Index o = 0; o < y.rows(); ++o)
    r[o] = std::sqrt((y.row(o) - yhat.row(o)).squaredNorm() /
                     static_cast<double>(std::max<Index>(1, y.cols())));
  return r;
}

namespace {
Error checkModelData(const model::StateSpaceXd& m, const MatrixXd& u, const MatrixXd& y) {
  if (Status s = model::validate(m); !s.ok()) return makeError(s.code, s.message);
  if (!m.isDiscrete())
    return makeError(ErrorCode::kInvalidArgument,
                     "validate: the model must be discrete (discretise it at the data's Ts)");
  if (u.rows() != m.nu() || y.rows() != m.ny() || u.cols() != y.cols()) {
    return makeError(ErrorCode::kDimensionMismatch,
                     "validate: u must be nu x N and y ny x N for this model");
  }
  if (u.cols() < 1) return makeError(ErrorCode::kInvalidArgument, "validate: no samples");
  if (!u.allFinite() || !y.allFinite())
    return makeError(ErrorCode::kNotFinite, "validate: the data have a NaN or inf sample");
  return {};
}
}  // namespace

Expected<VectorXd> estimateInitialState(const model::StateSpaceXd& m, const MatrixXd& u,
                                        const MatrixXd& y, const VectorXd& weights, double* rss) {
  if (Error e = checkModelData(m, u, y); e.code != ErrorCode::kOk) return e;
  const Index n = m.nx(), nu = m.nu(), l = m.ny(), N = u.cols();
  // One pass: the free response's residual e = y - yhat(x0 = 0) and the regressors C A^k of x0
  // (propagated transposed, (A^T)^k C^T, on the small square kernels: l n^2 per sample), into
  // the normal equations [Phi e]^T W [Phi e].
  VectorXd sw(l);
  for (Index o = 0; o < l; ++o) sw[o] = std::sqrt(weights.size() == l ? weights[o] : 1.0);
  const MatrixXd a = m.A, b = m.B, c = m.C, d = m.D, at = m.A.transpose();
  VectorXd x = VectorXd::Zero(n), xn(n), yh(l);
  MatrixXd phit = c.transpose(), phin(n, l);
  constexpr Index kBlock = 64;
  MatrixXd rows(n + 1, kBlock * l), gram = MatrixXd::Zero(n + 1, n + 1);
  // The simulation with the state dimension fixed at compile time, as simulateFrom's.
  const bool finite = internal::withFixedOrder(n, [&](auto order) {
    constexpr int kNx = decltype(order)::value;
    const Index nx = kNx > 0 ? kNx : n;
    Index filled = 0;
    for (Index k = 0; k < N; ++k) {
      const double* uk = u.data() + k * nu;
      internal::outputOf<kNx>(l, nx, c.data(), x.data(), d.data(), uk, nu, yh.data());
      for (Index o = 0; o < l; ++o) {
        double* row = rows.data() + (filled * l + o) * (nx + 1);
        const double* ph = phit.data() + o * nx;
        for (Index i = 0; i < nx; ++i) row[i] = sw[o] * ph[i];
        row[nx] = sw[o] * (y(o, k) - yh[o]);
      }
      if (++filled == kBlock || k + 1 == N) {
        gram.selfadjointView<Eigen::Lower>().rankUpdate(rows.leftCols(filled * l));
        filled = 0;
        // A non-finite row entry leaves its column's sum of squares non-finite (cheaper than a
        // scan of the block).
        if (!gram.diagonal().allFinite()) return false;
      }
      internal::stateStepOf<kNx>(nx, a.data(), x.data(), b.data(), uk, nu, xn.data());
      x.swap(xn);
      internal::squareTimesOf<kNx>(nx, at.data(), phit.data(), phin.data(), l);
      phit.swap(phin);
    }
    return true;
  });
  if (!finite)
    return makeError(ErrorCode::kNotFinite, "validate: the simulation overflowed (unstable model)");
  MatrixXd g = gram.topLeftCorner(n, n).selfadjointView<Eigen::Lower>();
  const VectorXd h = gram.row(n).head(n).transpose();  // the lower triangle is filled
  const MatrixXd g0 = g;
  g.diagonal().array() += 1e-12 * std::max(g.diagonal().maxCoeff(), 1e-300);
  VectorXd x0 = g.ldlt().solve(h);
  if (!x0.allFinite())
    return makeError(ErrorCode::kSingular,
                     "validate: the initial state is not identifiable from these data");
  if (rss != nullptr) *rss = std::max(0.0, gram(n, n) - x0.dot(2.0 * h - g0 * x0));
  return x0;
}

namespace {

// Divergence, fit and RMSE of c.yhat against y.
void judge(const MatrixXd& y, Comparison& c) {
  const double range = std::max(1e-300, (y.maxCoeff() - y.minCoeff()));
  c.diverged =
      !c.yhat.allFinite() || (c.yhat.cwiseAbs().maxCoeff() > 1e6 * range + y.cwiseAbs().maxCoeff());
  if (!c.yhat.allFinite())
    c.yhat = c.yhat.unaryExpr([](double v) { return std::isfinite(v) ? v : 0.0; });
  c.fit = fitPercent(y, c.yhat);
  c.rmse = rmse(y, c.yhat);
}

// The simulation of m from c.x0, judged against y.
void simulateFrom(const model::StateSpaceXd& m, const MatrixXd& u, const MatrixXd& y,
                  Comparison& c) {
  const Index n = m.nx(), N = u.cols(), nu = m.nu(), l = m.ny();
  c.yhat.resize(l, N);
  const MatrixXd a = m.A, b = m.B, cm = m.C, d = m.D;
  VectorXd x = c.x0, xn(n);
  // With the state dimension fixed at compile time: gemv's run-time loops at these sizes were
  // most of the pass.
  internal::withFixedOrder(n, [&](auto order) {
    constexpr int kNx = decltype(order)::value;
    const Index nx = kNx > 0 ? kNx : n;
    for (Index t = 0; t < N; ++t) {
      const double* ut = u.data() + t * nu;
      internal::outputOf<kNx>(l, nx, cm.data(), x.data(), d.data(), ut, nu, c.yhat.data() + t * l);
      internal::stateStepOf<kNx>(nx, a.data(), x.data(), b.data(), ut, nu, xn.data());
      x.swap(xn);
    }
  });
  judge(y, c);
}

}  // namespace

Expected<Comparison> compare(const model::StateSpaceXd& m, const MatrixXd& u, const MatrixXd& y,
                             int k, const MatrixXd& K) {
  if (Error e = checkModelData(m, u, y); e.code != ErrorCode::kOk) return e;
  if (k < 0)
    return makeError(ErrorCode::kInvalidArgument, "compare: the prediction horizon k must be >= 0");
  const Index n = m.nx(), N = u.cols();
  const bool has_k = K.size() > 0 && k > 0;
  if (has_k && (K.rows() != n || K.cols() != m.ny()))
    return makeError(ErrorCode::kDimensionMismatch, "compare: K must be nx x ny");
  Comparison c;
  // x0 for the predictor (or the simulation) by least squares on the same data.
  model::StateSpaceXd pred = m;
  if (has_k) {
    pred.A = m.A - K * m.C;
    pred.B = m.B - K * m.D;
  }
  if (!has_k) {
    Expected<VectorXd> x0 = estimateInitialState(m, u, y);
    if (!x0.ok()) return x0.error();
    c.x0 = x0.value();
  } else {
    // Predictor driven by [u; y]: estimate its initial state the same way.
    model::StateSpaceXd aug = pred;
    aug.B.resize(n, m.nu() + m.ny());
    aug.B << pred.B, K;
    aug.D = MatrixXd::Zero(m.ny(), m.nu() + m.ny());
    aug.D.leftCols(m.nu()) = m.D;
    MatrixXd uy(m.nu() + m.ny(), N);
    uy << u, y;
    Expected<VectorXd> x0 = estimateInitialState(aug, uy, y);
    if (!x0.ok()) return x0.error();
    c.x0 = x0.value();
  }
  if (!has_k) {
    simulateFrom(m, u, y, c);
    return c;
  }
  c.yhat.resize(m.ny(), N);
  // xp[t] = x(t | t-1) from the one-step predictor, then k - 1 open-loop steps.
  MatrixXd xp(n, N + 1);
  xp.col(0) = c.x0;
  for (Index t = 0; t < N; ++t) {
    xp.col(t + 1).noalias() = pred.A * xp.col(t) + pred.B * u.col(t) + K * y.col(t);
  }
  VectorXd x(n), xn(n);
  for (Index t = 0; t < N; ++t) {
    const Index s = std::max<Index>(0, t - (k - 1));
    x = xp.col(s);
    for (Index q = s; q < t; ++q) {
      xn.noalias() = m.A * x + m.B * u.col(q);
      x.swap(xn);
    }
    c.yhat.col(t).noalias() = m.C * x + m.D * u.col(t);
  }
  judge(y, c);
  return c;
}

Expected<Comparison> compareFrom(const model::StateSpaceXd& m, const MatrixXd& u, const MatrixXd& y,
                                 const VectorXd& x0) {
  if (Error e = checkModelData(m, u, y); e.code != ErrorCode::kOk) return e;
  if (x0.size() != m.nx())
    return makeError(ErrorCode::kDimensionMismatch, "compare: x0 must have nx entries");
  Comparison c;
  c.x0 = x0;
  simulateFrom(m, u, y, c);
  return c;
}

std::vector<std::string> validationDataProblems(const model::StateSpaceXd& m, const Dataset& d) {
  std::vector<std::string> out;
  const Index n = d.size();
  const Index need = std::max<Index>(50, Index(10) * m.nx());
  char buf[256];
  if (n < need) {
    std::snprintf(buf, sizeof(buf),
                  "too short to judge the model: %ld samples, at least %ld needed for an order-%d "
                  "model (the initial state is fitted too)",
                  static_cast<long>(n), static_cast<long>(need), m.nx());
    out.emplace_back(buf);
  }
  // The model's band: up to twice its fastest pole's frequency (integrators set none).
  double fastest = 0;  // rad/s
  const Eigen::VectorXcd z = model::poles(m);
  for (Index i = 0; i < z.size(); ++i) {
    if (std::abs(z[i]) > 0) fastest = std::max(fastest, std::abs(std::log(z[i])) / d.ts);
  }
  const double band_hz = 2.0 * fastest / (2.0 * 3.141592653589793);
  const double wn = std::min(0.9, band_hz * 2.0 * d.ts);
  for (int c = 0; c < d.nu(); ++c) {
    const std::string& name = d.inputs[static_cast<size_t>(c)].name;
    const Eigen::VectorXd u = d.u.row(c).transpose().array() - d.u.row(c).mean();
    const double var = u.squaredNorm();
    if (!(var > 1e-24 * std::max(1.0, d.u.row(c).squaredNorm()))) {
      out.push_back("input '" + name + "' is constant: it excites nothing to judge the model on");
      continue;
    }
    if (!(wn > 0) || wn >= 0.9 || n < need) continue;
    Expected<Sos> sos = butterworthSos(2, wn);
    if (!sos.ok()) continue;
    Expected<Eigen::VectorXd> low = sosfiltfilt(sos.value(), u);
    if (!low.ok()) continue;
    const double share = low->squaredNorm() / var;
    if (share < 0.01) {
      std::snprintf(buf, sizeof(buf),
                    "input '%s' has %.2g %% of its variance below %.3g Hz, the model's band: "
                    "no excitation where the model acts",
                    name.c_str(), 100.0 * share, band_hz);
      out.emplace_back(buf);
    }
  }
  return out;
}

Expected<ResidualAnalysis> analyseResiduals(const MatrixXd& e, const MatrixXd& u, int lags) {
  const Index N = e.cols();
  if (u.cols() != N)
    return makeError(ErrorCode::kDimensionMismatch,
                     "resid: residuals and inputs must have the same N");
  if (lags < 1 || lags >= N)
    return makeError(ErrorCode::kInvalidArgument, "resid: lags must be in 1..N-1");
  if (!e.allFinite() || !u.allFinite())
    return makeError(ErrorCode::kNotFinite, "resid: NaN or inf in the residuals or inputs");
  ResidualAnalysis r;
  r.band = 2.576 / std::sqrt(static_cast<double>(N));
  const Index ny = e.rows(), nu = u.rows();
  MatrixXd ec = e.colwise() - e.rowwise().mean();
  MatrixXd uc = u.colwise() - u.rowwise().mean();
  r.autocorrelation.resize(ny, lags + 1);
  r.crosscorrelation.resize(ny * nu, 2 * lags + 1);
  r.auto_outside = VectorXd::Zero(ny);
  r.cross_outside = VectorXd::Zero(ny * nu);
  for (Index o = 0; o < ny; ++o) {
    const double r0 = ec.row(o).squaredNorm();
    for (int tau = 0; tau <= lags; ++tau) {
      const double v = ec.row(o).head(N - tau).dot(ec.row(o).tail(N - tau));
      r.autocorrelation(o, tau) = r0 > 0 ? v / r0 : 0.0;
      if (tau > 0 && std::abs(r.autocorrelation(o, tau)) > r.band) r.auto_outside[o] += 1.0 / lags;
    }
    for (Index j = 0; j < nu; ++j) {
      const double den = std::sqrt(r0 * uc.row(j).squaredNorm());
      for (int tau = -lags; tau <= lags; ++tau) {
        // R_eu(tau) = sum_t e(t + tau) u(t)
        const Index len = N - std::abs(tau);
        const double v = tau >= 0 ? ec.row(o).tail(len).dot(uc.row(j).head(len))
                                  : ec.row(o).head(len).dot(uc.row(j).tail(len));
        const double c = den > 0 ? v / den : 0.0;
        r.crosscorrelation(o * nu + j, tau + lags) = c;
        if (std::abs(c) > r.band) r.cross_outside[o * nu + j] += 1.0 / (2 * lags + 1);
      }
    }
  }
  return r;
}

}  // namespace motorlab::ident
