#include "core/ident/subspace.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "core/ident/internal.hpp"

namespace motorlab::ident {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Row of H (and of the r x r factor) holding variable c of time block a: inputs of all 2i
// blocks first, then outputs: [U_p; U_f; Y_p; Y_f].
struct Layout {
  int m, l, i;
  Index row(int a, int c) const {
    return c < m ? Index(a) * m + c : Index(2) * i * m + Index(a) * l + (c - m);
  }
  Index size() const { return Index(2) * i * (m + l); }
};

// Lower-triangular L with L L^T = H H^T / j, H the 2i-block Hankel matrix of z = [u; y].
Expected<MatrixXd> correlationFactor(const MatrixXd& z, const Layout& lay, Index j,
                                     MatrixXd* phi_out) {
  const int w = lay.m + lay.l;
  const int blocks = 2 * lay.i;
  MatrixXd phi(lay.size(), lay.size());
  std::vector<MatrixXd> g(static_cast<size_t>(blocks));
  for (int d = 0; d < blocks; ++d)
    g[static_cast<size_t>(d)].noalias() = z.middleCols(0, j) * z.middleCols(d, j).transpose();
  for (int a = 0; a < blocks; ++a) {
    for (int d = 0; a + d < blocks; ++d) {
      MatrixXd& gd = g[static_cast<size_t>(d)];  // G(a, a + d)
      if (a > 0) {
        gd.noalias() += z.col(a - 1 + j) * z.col(a - 1 + d + j).transpose();
        gd.noalias() -= z.col(a - 1) * z.col(a - 1 + d).transpose();
      }
      const int b = a + d;
      for (int c1 = 0; c1 < w; ++c1) {
        for (int c2 = 0; c2 < w; ++c2) {
          const double v = gd(c1, c2) / static_cast<double>(j);
          phi(lay.row(a, c1), lay.row(b, c2)) = v;
          phi(lay.row(b, c2), lay.row(a, c1)) = v;
        }
      }
    }
  }
  if (phi_out != nullptr) *phi_out = phi;
  // Noise-free data make phi singular (rank 2im + n): a relative jitter near the rounding level
  // of the correlation keeps Cholesky defined and perturbs singular values by ~1e-7 only.
  const double scale = phi.diagonal().mean();
  for (double jitter = 1e-14; jitter < 1e-6; jitter *= 100) {
    MatrixXd reg = phi;
    reg.diagonal().array() += jitter * scale;
    Eigen::LLT<MatrixXd> llt(reg);
    if (llt.info() == Eigen::Success) return MatrixXd(llt.matrixL());
  }
  return makeError(ErrorCode::kSingular,
                   "subspace: the data correlation matrix is not positive definite");
}

Expected<MatrixXd> qrFactor(const MatrixXd& z, const Layout& lay, Index j, Index block) {
  const int w = lay.m + lay.l;
  const int blocks = 2 * lay.i;
  internal::IncrementalQr qr(lay.size());
  MatrixXd rows;
  for (Index k0 = 0; k0 < j; k0 += block) {
    const Index nb = std::min(block, j - k0);
    rows.resize(nb, lay.size());
    for (Index k = 0; k < nb; ++k) {
      for (int a = 0; a < blocks; ++a) {
        for (int c = 0; c < w; ++c) rows(k, lay.row(a, c)) = z(c, k0 + k + a);
      }
    }
    qr.add(rows);
  }
  MatrixXd r = MatrixXd::Zero(lay.size(), lay.size());
  r.topRows(qr.r().rows()) = qr.r();
  return MatrixXd(r.transpose() / std::sqrt(static_cast<double>(j)));
}

// Rows of x projected onto the orthogonal complement of the row space of `basis` (both with
// the same number of columns); q1 is an orthonormal basis of that row space.
MatrixXd perp(const MatrixXd& x, const MatrixXd& q1) {
  return x - (x * q1) * q1.transpose();
}

// A and C from the extended observability matrix by shift invariance.
bool shiftInvariance(const MatrixXd& gamma, int l, int n, MatrixXd& a, MatrixXd& c) {
  const Index rows = gamma.rows() - l;
  c = gamma.topRows(l).leftCols(n);
  Eigen::CompleteOrthogonalDecomposition<MatrixXd> cod(gamma.topRows(rows).leftCols(n));
  if (cod.rank() < n) return false;
  a = cod.solve(gamma.bottomRows(rows).leftCols(n));
  return a.allFinite();
}

}  // namespace

Stabilisation stabiliseDiscrete(MatrixXd& a, double integrator_tol) {
  Stabilisation st;
  const Index n = a.rows();
  if (n == 0 || !a.allFinite()) return st;
  Eigen::RealSchur<MatrixXd> schur(a);
  if (schur.info() != Eigen::Success) return st;
  MatrixXd t = schur.matrixT();
  constexpr double kMinMagnitude = 1e-3;
  for (Index k = 0; k < n;) {
    const bool pair = k + 1 < n && t(k + 1, k) != 0.0;
    if (pair) {
      // 2 x 2 block of a complex pair: scaling the block scales both eigenvalues.
      const double det = t(k, k) * t(k + 1, k + 1) - t(k, k + 1) * t(k + 1, k);  // |z|^2
      if (det > 1.0) {
        t.block(k, k, 2, 2) /= det;
        st.reflected += 2;
      }
      k += 2;
      continue;
    }
    double& z = t(k, k);
    if (z >= 1.0 && z <= 1.0 + integrator_tol) {
      if (z != 1.0) ++st.integrators;
      z = 1.0;
    } else if (std::abs(z) > 1.0) {
      z = 1.0 / z;
      ++st.reflected;
    }
    if (z < kMinMagnitude) {
      z = std::max(std::abs(z), kMinMagnitude);
      ++st.mirrored;
    }
    ++k;
  }
  if (st.changed()) a = schur.matrixU() * t * schur.matrixU().transpose();
  return st;
}

const char* weightingName(Weighting w) {
  switch (w) {
    case Weighting::kMoesp:
      return "MOESP";
    case Weighting::kN4sid:
      return "N4SID";
    case Weighting::kCva:
      return "CVA";
  }
  return "?";
}

Error estimateBDx0(model::StateSpaceXd& mdl, const Eigen::Ref<const MatrixXd>& u,
                   const Eigen::Ref<const MatrixXd>& y, bool estimate_d, bool estimate_x0,
                   VectorXd& x0, double* rss, Index block_size) {
  const int n = mdl.nx();
  const int m = static_cast<int>(u.rows());
  const int l = static_cast<int>(y.rows());
  const Index N = u.cols();
  const Index nx0 = estimate_x0 ? n : 0;
  const Index nd = estimate_d ? Index(l) * m : 0;
  const Index p = nx0 + Index(n) * m + nd;
  internal::IncrementalQr qr(p + 1);
  MatrixXd pow_a = MatrixXd::Identity(n, n);  // A^k
  std::vector<MatrixXd> xs(static_cast<size_t>(m),
                           MatrixXd::Zero(n, n));  // regressor states per input
  MatrixXd rows(std::min(block_size, N) * l, p + 1);
  MatrixXd tmp(n, n);
  Index filled = 0;
  for (Index k = 0; k < N; ++k) {
    for (int o = 0; o < l; ++o) {
      auto row = rows.row(filled * l + o);
      row.setZero();
      if (estimate_x0) row.head(n).noalias() = mdl.C.row(o) * pow_a;
      for (int jj = 0; jj < m; ++jj)
        row.segment(nx0 + Index(jj) * n, n).noalias() = mdl.C.row(o) * xs[static_cast<size_t>(jj)];
      if (estimate_d) {
        for (int jj = 0; jj < m; ++jj) row(nx0 + Index(n) * m + Index(jj) * l + o) = u(jj, k);
      }
      row(p) = y(o, k);
    }
    for (int jj = 0; jj < m; ++jj) {
      MatrixXd& x = xs[static_cast<size_t>(jj)];
      tmp.noalias() = mdl.A * x;
      tmp.diagonal().array() += u(jj, k);
      x.swap(tmp);
    }
    if (estimate_x0) {
      tmp.noalias() = mdl.A * pow_a;
      pow_a.swap(tmp);
    }
    if (++filled * l == rows.rows() || k + 1 == N) {
      if (!rows.topRows(filled * l).allFinite()) {
        return makeError(
            ErrorCode::kNotFinite,
            "subspace: the model's response overflowed while estimating B, D, x0 (unstable A)");
      }
      qr.add(rows.topRows(filled * l));
      filled = 0;
    }
  }
  const VectorXd theta = internal::solveAccumulated(qr.r(), rss);
  if (!theta.allFinite())
    return makeError(ErrorCode::kSingular,
                     "subspace: the least-squares problem for B, D, x0 is singular");
  x0 = estimate_x0 ? VectorXd(theta.head(n)) : VectorXd::Zero(n);
  mdl.B.resize(n, m);
  for (int jj = 0; jj < m; ++jj) mdl.B.col(jj) = theta.segment(nx0 + Index(jj) * n, n);
  mdl.D = MatrixXd::Zero(l, m);
  if (estimate_d) {
    for (int jj = 0; jj < m; ++jj)
      mdl.D.col(jj) = theta.segment(nx0 + Index(n) * m + Index(jj) * l, l);
  }
  return {};
}

Expected<SubspaceResult> subspaceIdentify(const Dataset& d, const SubspaceOptions& options) {
  if (Error e = validateDataset(d); e.code != ErrorCode::kOk) return e;
  for (int c = 0; c < d.nu(); ++c) {
    const double mean = d.u.row(c).mean();
    if ((d.u.row(c).array() - mean).abs().maxCoeff() <= 1e-12 * std::max(1.0, std::abs(mean))) {
      return makeError(ErrorCode::kInvalidArgument, "subspace: input '" +
                                                        d.inputs[static_cast<size_t>(c)].name +
                                                        "' is constant: not persistently exciting");
    }
  }
  return subspaceIdentify(d.u, d.y, d.ts, options);
}

Expected<SubspaceResult> subspaceIdentify(const MatrixXd& u, const MatrixXd& y, double ts,
                                          const SubspaceOptions& opt) {
  const int m = static_cast<int>(u.rows());
  const int l = static_cast<int>(y.rows());
  const Index N = u.cols();
  const int i = opt.horizon;
  if (m < 1 || l < 1 || y.cols() != N)
    return makeError(ErrorCode::kDimensionMismatch,
                     "subspace: u (nu x N) and y (ny x N) must have the same N");
  if (!u.allFinite() || !y.allFinite())
    return makeError(ErrorCode::kNotFinite, "subspace: the data have a NaN or inf sample");
  if (!(ts > 0.0)) return makeError(ErrorCode::kInvalidArgument, "subspace: Ts must be > 0");
  if (i < 1) return makeError(ErrorCode::kInvalidArgument, "subspace: horizon must be >= 1");
  const int max_order = opt.order > 0 ? opt.order : opt.max_order;
  if (max_order < 1 || max_order >= i * l + (opt.order > 0 ? 1 : 0)) {
    return makeError(ErrorCode::kInvalidArgument, "subspace: order " + std::to_string(max_order) +
                                                      " needs horizon * ny > order (horizon " +
                                                      std::to_string(i) + ", ny " +
                                                      std::to_string(l) + ")");
  }
  const Layout lay{m, l, i};
  const Index need = static_cast<Index>(2 * i * (m + l) + max_order + 2 * i - 1);
  if (N < need) {
    return makeError(ErrorCode::kInvalidArgument, "too few samples: N = " + std::to_string(N) +
                                                      ", order " + std::to_string(max_order) +
                                                      " with horizon " + std::to_string(i) +
                                                      " needs at least " + std::to_string(need));
  }
  const Index j = N - 2 * i + 1;

  // Unit-variance scaling of every channel.
  VectorXd su(m), sy(l);
  MatrixXd z(m + l, N);
  for (int c = 0; c < m + l; ++c) {
    const auto row = c < m ? u.row(c) : y.row(c - m);
    const double mean = row.mean();
    double s = std::sqrt((row.array() - mean).square().mean());
    if (c < m && !(s > 1e-12 * std::max(1.0, std::abs(mean)))) {
      return makeError(ErrorCode::kInvalidArgument, "subspace: input " + std::to_string(c + 1) +
                                                        " is constant: not persistently exciting");
    }
    if (!(s > 0.0)) s = std::max(std::abs(mean), 1.0);
    (c < m ? su[c] : sy[c - m]) = s;
    z.row(c) = row / s;
  }

  MatrixXd phi;
  Expected<MatrixXd> fac = opt.factorisation == Factorisation::kQr
                               ? qrFactor(z, lay, j, opt.block_size)
                               : correlationFactor(z, lay, j, &phi);
  if (!fac.ok()) return fac.error();
  const MatrixXd& L = fac.value();
  const Index mi = Index(m) * i, li = Index(l) * i, mi2 = 2 * mi, r = lay.size();

  // Persistency of excitation: the 2i-block input Hankel matrix must have full row rank.
  {
    const MatrixXd luu = L.topLeftCorner(mi2, mi2);
    Eigen::JacobiSVD<MatrixXd> svd(luu);
    const VectorXd s = svd.singularValues();
    Index rank = 0;
    for (Index k = 0; k < s.size(); ++k) rank += s[k] > 1e-6 * s[0];
    if (rank < mi2) {
      return makeError(ErrorCode::kInvalidArgument,
                       "subspace: the input is not persistently exciting of order " +
                           std::to_string(2 * i) + " (input Hankel rank " + std::to_string(rank) +
                           " of " + std::to_string(mi2) +
                           "; a constant or a single sine is not enough)");
    }
  }

  const MatrixXd ru = L.block(mi, 0, mi, mi2);
  const MatrixXd rf = L.block(mi2 + li, 0, li, r);
  MatrixXd rp(mi + li, r);
  rp << L.block(0, 0, mi, r), L.block(mi2, 0, li, r);
  const MatrixXd q1 =
      Eigen::HouseholderQR<MatrixXd>(ru.transpose()).householderQ() * MatrixXd::Identity(mi2, mi);
  MatrixXd rfp = rf, rpp = rp;
  rfp.leftCols(mi2) = perp(rf.leftCols(mi2), q1);
  rpp.leftCols(mi2) = perp(rp.leftCols(mi2), q1);
  // Oblique projection of the future outputs along the future inputs onto the past.
  Eigen::CompleteOrthogonalDecomposition<MatrixXd> cod(rpp.transpose());
  cod.setThreshold(1e-10);
  const MatrixXd ob = cod.solve(rfp.transpose()).transpose() * rp;
  MatrixXd wow = ob;
  if (opt.weighting != Weighting::kN4sid) wow.leftCols(mi2) = perp(ob.leftCols(mi2), q1);
  MatrixXd w1i;
  if (opt.weighting == Weighting::kCva) {
    MatrixXd wc = rfp * rfp.transpose();
    wc.diagonal().array() += 1e-10 * wc.diagonal().mean();
    w1i = Eigen::LLT<MatrixXd>(wc).matrixL();
    wow = w1i.triangularView<Eigen::Lower>().solve(wow);
  }
  Eigen::BDCSVD<MatrixXd> svd(wow, Eigen::ComputeThinU);
  if (!svd.singularValues().allFinite())
    return makeError(ErrorCode::kSingular, "subspace: the SVD of the weighted projection failed");
  SubspaceResult res;
  res.singular_values = svd.singularValues();
  MatrixXd uu = svd.matrixU();
  if (opt.weighting == Weighting::kCva) uu = w1i * uu;
  const VectorXd& sv = res.singular_values;
  if (!(sv[0] > 0.0))
    return makeError(
        ErrorCode::kSingular,
        "subspace: the outputs do not respond to the inputs (all singular values zero)");

  auto modelOfOrder = [&](int n, model::StateSpaceXd& mdl, VectorXd& x0, double* rss,
                          Stabilisation* stab) -> Error {
    MatrixXd gamma = uu.leftCols(n) * sv.head(n).cwiseSqrt().asDiagonal();
    MatrixXd a, c;
    if (!shiftInvariance(gamma, l, n, a, c))
      return makeError(
          ErrorCode::kSingular,
          "subspace: the observability matrix is rank deficient at order " + std::to_string(n));
    Stabilisation st;
    if (opt.stabilise) st = stabiliseDiscrete(a, 3.0 / static_cast<double>(N));
    if (stab != nullptr) *stab = st;
    mdl.A = a;
    mdl.C = c;
    mdl.ts = ts;
    return estimateBDx0(mdl, z.topRows(m), z.bottomRows(l), opt.estimate_d, opt.estimate_x0, x0,
                        rss, opt.block_size);
  };

  int order = opt.order;
  if (order <= 0) {
    const int top = std::min<int>(max_order, static_cast<int>(sv.size()) - 1);
    res.aic = VectorXd::Constant(top, std::numeric_limits<double>::infinity());
    res.fit_by_order = VectorXd::Constant(top, std::numeric_limits<double>::quiet_NaN());
    const double nl = static_cast<double>(N) * l;
    // Residuals below 1e-10 of the output energy are rounding: exact data would otherwise
    // reward every extra state.
    const MatrixXd yc = z.bottomRows(l).colwise() - z.bottomRows(l).rowwise().mean();
    const double energy = yc.squaredNorm();
    const double rss_floor = 1e-10 * z.bottomRows(l).squaredNorm();
    const double penalty = opt.selection == OrderSelection::kAic ? 2.0 : std::log(nl);
    for (int n = 1; n <= top; ++n) {
      model::StateSpaceXd mdl;
      VectorXd x0;
      double rss = 0;
      if (modelOfOrder(n, mdl, x0, &rss, nullptr).code != ErrorCode::kOk) continue;
      const double params = n * (m + l) + (opt.estimate_d ? l * m : 0) + (opt.estimate_x0 ? n : 0);
      res.aic[n - 1] = nl * std::log(std::max(rss, rss_floor) / nl) + penalty * params;
      if (energy > 0) res.fit_by_order[n - 1] = 100.0 * (1.0 - std::sqrt(rss / energy));
    }
    if (opt.selection == OrderSelection::kGap) {
      double best = -1;
      // Singular values below 1e-7 of the largest are rounding (exact data): clamp them so
      // that gaps inside the noise floor do not count.
      const double floor = 1e-7 * sv[0];
      for (int n = 1; n <= top; ++n) {
        const double gap = std::log(std::max(sv[n - 1], floor) / std::max(sv[n], floor));
        if (gap > best) {
          best = gap;
          order = n;
        }
      }
    } else {
      double best = std::numeric_limits<double>::infinity();
      for (int n = 1; n <= top; ++n) {
        if (res.aic[n - 1] < best) {
          best = res.aic[n - 1];
          order = n;
        }
      }
      if (order <= 0) return makeError(ErrorCode::kSingular, "subspace: no order gave a model");
      // Parsimony: subspace models of successive orders are not nested least-squares fits, so
      // on N ~ 10^4 samples the criterion can still favour a few extra states for a residual
      // a fraction of a percent smaller. The smallest order whose residual is within 2.5 % of
      // the criterion's choice is taken instead.
      const double limit = 1.025 * (100.0 - res.fit_by_order[order - 1]);
      for (int n = 1; n < order; ++n) {
        if (100.0 - res.fit_by_order[n - 1] <= limit) {
          order = n;
          break;
        }
      }
    }
  }
  res.order = order;
  if (Error e = modelOfOrder(order, res.model, res.x0, nullptr, &res.stabilisation);
      e.code != ErrorCode::kOk)
    return e;
  // Undo the channel scaling.
  res.model.B = res.model.B * su.cwiseInverse().asDiagonal();
  res.model.C = sy.asDiagonal() * res.model.C;
  res.model.D = sy.asDiagonal() * res.model.D * su.cwiseInverse().asDiagonal();
  if (!res.model.A.allFinite() || !res.model.B.allFinite() || !res.model.C.allFinite()) {
    return makeError(ErrorCode::kSingular,
                     "subspace: the estimate is not finite (singular problem)");
  }
  return res;
}

}  // namespace motorlab::ident
