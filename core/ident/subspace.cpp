#include "core/ident/subspace.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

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

using internal::Pair;

// The lag products g[d] = z(:, 0 : j) z(:, d : d + j)^T for d < blocks, in one sweep over the
// data, summed exactly as the library's product z.middleCols(0, j) * z.middleCols(d, j)^T sums
// them (each entry in time order within the library's depth blocks of kc samples, the blocks'
// sums added in order): the same values to the last bit. The library's product ran once per
// lag and spent most of its instructions packing 2 or 3 rows; a change of rounding here flips
// EMPS's start at 1 kHz (BENCHMARKS.md, issue 13 wave 4). Each depth block is read transposed
// (its samples and the blocks - 1 after them, each channel contiguous) into one buffer: a
// transposed copy of the record was a record-sized block whose pages the allocator returned
// and faulted in again on every call.
std::vector<MatrixXd> lagProducts(const MatrixXd& z, int blocks, Index j) {
  const Index w = z.rows();
  std::vector<MatrixXd> g(static_cast<size_t>(blocks), MatrixXd::Zero(w, w));
  Index kc = j, mc = w, nc = w;
  Eigen::internal::computeProductBlockingSizes<double, double, 1, Index>(kc, mc, nc, 1);
  constexpr int kTile = 8;  // lags summed side by side, in four pairs
  MatrixXd zt(std::min(kc, j) + blocks - 1, w);
  for (Index k0 = 0; k0 < j; k0 += kc) {
    const Index k1 = std::min(j, k0 + kc), span = std::min(k1 - k0 + blocks - 1, z.cols() - k0);
    zt.topRows(span) = z.middleCols(k0, span).transpose();
    for (Index c1 = 0; c1 < w; ++c1) {
      const double* a = zt.data() + c1 * zt.rows();  // a[t]: channel c1 at sample k0 + t
      for (Index c2 = 0; c2 < w; ++c2) {
        const double* b = zt.data() + c2 * zt.rows();
        int d0 = 0;
        for (; d0 + kTile <= blocks; d0 += kTile) {
          Pair s0 = {0.0, 0.0}, s1 = s0, s2 = s0, s3 = s0;
          for (Index t = 0; t < k1 - k0; ++t) {
            const Pair at = {a[t], a[t]};
            const Pair* bt = reinterpret_cast<const Pair*>(b + t + d0);
            s0 += at * bt[0];
            s1 += at * bt[1];
            s2 += at * bt[2];
            s3 += at * bt[3];
          }
          const double sums[kTile] = {s0[0], s0[1], s1[0], s1[1], s2[0], s2[1], s3[0], s3[1]};
          for (int q = 0; q < kTile; ++q) g[static_cast<size_t>(d0 + q)](c1, c2) += sums[q];
        }
        for (; d0 < blocks; ++d0) {
          double s = 0.0;
          for (Index t = 0; t < k1 - k0; ++t) s += a[t] * b[t + d0];
          g[static_cast<size_t>(d0)](c1, c2) += s;
        }
      }
    }
  }
  return g;
}

// H H^T / j for the 2i-block Hankel matrix H of z = [u; y], j = N - 2i + 1 columns, by a lag
// recursion over the 2i block lags.
MatrixXd correlation(const MatrixXd& z, const Layout& lay, Index j) {
  const int w = lay.m + lay.l;
  const int blocks = 2 * lay.i;
  MatrixXd phi(lay.size(), lay.size());
  std::vector<MatrixXd> g = lagProducts(z, blocks, j);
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
  return phi;
}

// Lower-triangular L with L L^T = phi. Noise-free data make phi singular (rank 2im + n): a
// relative jitter near the rounding level of the correlation keeps Cholesky defined and
// perturbs singular values by ~1e-7 only.
Expected<MatrixXd> choleskyFactor(const MatrixXd& phi) {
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

MatrixXd qrFactor(const MatrixXd& z, const Layout& lay, Index j, Index block) {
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

Error tooFewSamples(Index n, int order, int horizon, Index need) {
  return makeError(ErrorCode::kInvalidArgument, "too few samples: N = " + std::to_string(n) +
                                                    ", order " + std::to_string(order) +
                                                    " with horizon " + std::to_string(horizon) +
                                                    " needs at least " + std::to_string(need));
}

// Where estimateLinearPart's parameters live in a regression row (see there), and what it
// estimates; its rows enter the normal equations kRegressorBlock samples at a time.
constexpr Index kRegressorBlock = 128;
struct RegressorLayout {
  Index n, m, l, p, od, o_d0, o_b0;
  bool x0s, ds, off;
};

// The minimum-norm solution of equilibrated normal equations [Phi y]^T [Phi y] given by their
// lower triangle (rank-deficient columns, such as the x0 of a state the data never see, get 0),
// and its residual sum of squares. False when singular.
bool solveNormalEquations(MatrixXd gram, VectorXd& theta, double& rss) {
  const Index p = gram.rows() - 1;
  gram = gram.selfadjointView<Eigen::Lower>();
  VectorXd scale = gram.diagonal().head(p).cwiseSqrt();
  for (Index i = 0; i < p; ++i) scale[i] = scale[i] > 0 ? 1.0 / scale[i] : 0.0;
  const MatrixXd gs = scale.asDiagonal() * gram.topLeftCorner(p, p) * scale.asDiagonal();
  const VectorXd hs = scale.asDiagonal() * gram.col(p).head(p);
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(gs);
  if (es.info() != Eigen::Success) return false;
  const VectorXd ev = es.eigenvalues();
  const double floor = 1e-12 * std::max(ev.maxCoeff(), 1e-300);
  VectorXd coef = es.eigenvectors().transpose() * hs;
  for (Index i = 0; i < p; ++i) coef[i] = ev[i] > floor ? coef[i] / ev[i] : 0.0;
  theta = scale.asDiagonal() * (es.eigenvectors() * coef);
  if (!theta.allFinite()) return false;
  rss = std::max(0.0, gram(p, p) - theta.dot(gram.col(p).head(p)));
  return true;
}

// The residual sum of squares that the same least squares leaves, for the early stop: the
// equilibrated normal equations by LDLT with a 1e-12 ridge on their unit diagonal (at p = 30
// and N = 2000 the eigendecomposition at every checkpoint cost more than the stop saved; the
// ridge raises the residual by far less than the stop's 1 % margin). -inf when it fails.
double residualOf(const MatrixXd& gram) {
  const Index p = gram.rows() - 1;
  VectorXd scale = gram.diagonal().head(p).cwiseSqrt();
  for (Index i = 0; i < p; ++i) scale[i] = scale[i] > 0 ? 1.0 / scale[i] : 0.0;
  MatrixXd gs = scale.asDiagonal() *
                MatrixXd(gram.topLeftCorner(p, p).selfadjointView<Eigen::Lower>()) *
                scale.asDiagonal();
  gs.diagonal().array() += 1e-12;
  const VectorXd hs = scale.asDiagonal() * gram.row(p).head(p).transpose();
  const Eigen::LDLT<MatrixXd> ldlt(gs);
  const VectorXd theta = ldlt.solve(hs);
  if (ldlt.info() != Eigen::Success || !theta.allFinite())
    return -std::numeric_limits<double>::infinity();
  return gram(p, p) - hs.dot(theta);
}

enum class PassEnd { kDone, kOverflow, kAboveStop };

// estimateLinearPart's pass over the data: the regression rows of a block of samples, then one
// rank update of the normal equations. N > 0 fixes the state dimension at compile time (the
// per-sample loops unrolled: the pass's own loops were a third of its instructions), N = 0
// takes it at run time; the same operations in the same order either way. With a finite
// stop_rss the least squares of the samples so far is solved at 1/32, 1/16, ..., 1/2 and 3/4 of
// them: their residual only grows with more samples, so once it is above stop_rss the pass
// ends (kAboveStop, `rss` that lower bound).
template <int N>
PassEnd accumulateRegressors(const RegressorLayout& r, const MatrixXd& at, const MatrixXd& ct,
                             const Eigen::Ref<const MatrixXd>& u,
                             const Eigen::Ref<const MatrixXd>& y, double stop_rss, MatrixXd& rows,
                             MatrixXd& gram, double& rss) {
  const Index n = N > 0 ? N : r.n, m = r.m, l = r.l, p = r.p, od = r.od, o_d0 = r.o_d0,
              o_b0 = r.o_b0, total = u.cols();
  const bool x0s = r.x0s, ds = r.ds, off = r.off;
  const Index lead = (x0s ? 1 : 0) + m;
  const double one = 1.0;  // the offset's regressor is driven by 1
  const bool stops = std::isfinite(stop_rss);
  Index checkpoint = std::max<Index>(total / 32, 1), eighths = 0;  // the next; eighths past 1/2
  Index filled = 0;
  for (Index t = 0; t < total; ++t) {
    const double* ut = u.data() + t * u.outerStride();
    const Index cur = filled;
    for (Index o = 0; o < l; ++o) {
      double* row = rows.data() + (cur * l + o) * (p + 1);
      if (ds) {
        std::fill(row + od, row + od + l * m, 0.0);
        for (Index j = 0; j < m; ++j) row[od + j * l + o] = ut[j];
      }
      if (off && ds) {
        std::fill(row + o_d0, row + o_d0 + l, 0.0);
        row[o_d0 + o] = 1.0;
      }
      row[p] = y(o, t);
    }
    if (++filled == kRegressorBlock || t + 1 == total) {
      gram.selfadjointView<Eigen::Lower>().rankUpdate(rows.leftCols(filled * l));
      filled = 0;
      // A non-finite regressor leaves its column's sum of squares non-finite: the diagonal
      // tells (a scan of the block cost a tenth of the pass).
      if (!gram.diagonal().allFinite()) return PassEnd::kOverflow;
      if (stops && t + 1 >= checkpoint && t + 1 < total) {
        rss = residualOf(gram);
        if (rss > stop_rss) return PassEnd::kAboveStop;
        if (checkpoint < total / 2) {
          checkpoint *= 2;
        } else {
          eighths += 2;
          checkpoint = total / 2 + eighths * (total / 8);
        }
      }
    }
    if (t + 1 == total) break;
    // The next sample's regressors: z <- A^T z + C_o^T v.
    for (Index o = 0; o < l; ++o) {
      const double* zc = rows.data() + (cur * l + o) * (p + 1);
      double* zn = rows.data() + (filled * l + o) * (p + 1);
      const double* co = ct.data() + o * n;
      internal::squareTimesDrivenOf<N>(n, at.data(), zc, zn, lead, x0s ? 1 : 0, co, ut);
      if (off) internal::squareTimesDrivenOf<N>(n, at.data(), zc + o_b0, zn + o_b0, 1, 0, co, &one);
    }
  }
  return PassEnd::kDone;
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

Expected<LinearPart> estimateLinearPart(model::StateSpaceXd& mdl,
                                        const Eigen::Ref<const MatrixXd>& u,
                                        const Eigen::Ref<const MatrixXd>& y,
                                        const LinearPartOptions& opt) {
  const Index n = mdl.nx(), m = u.rows(), l = y.rows();
  const bool x0s = opt.estimate_x0, ds = opt.estimate_d, off = opt.estimate_input_offset;
  // Parameters: x0 | B (column by column) | D (column by column) | b0 | d0, then the target.
  const Index ox = 0, ob = ox + (x0s ? n : 0), od = ob + n * m, o_b0 = od + (ds ? l * m : 0);
  const Index o_d0 = o_b0 + (off ? n : 0), p = o_d0 + (off && ds ? l : 0);
  // Per output o, the regressors of its row are states of x+ = A^T x + C_o^T v driven by
  // v = 0 (x0: C_o A^k), u_j (column j of B), 1 (b0): n-vectors that live in the row itself
  // (x0 and B contiguous from 0, b0 at o_b0), the recursion reading sample t's row and writing
  // sample t + 1's.
  const MatrixXd ct = mdl.C.transpose();  // column o = C_o^T
  // Rows of the regression for a block of samples, stored as columns (one per sample and
  // output), then one rank update of the normal equations [Phi y]^T [Phi y].
  MatrixXd rows = MatrixXd::Zero(p + 1, kRegressorBlock * l), gram = MatrixXd::Zero(p + 1, p + 1);
  for (Index o = 0; o < l; ++o) {
    if (x0s) rows.col(o).head(n) = ct.col(o);
  }
  const MatrixXd at = mdl.A.transpose();
  const RegressorLayout lay{n, m, l, p, od, o_d0, o_b0, x0s, ds, off};
  LinearPart out;
  const PassEnd end = internal::withFixedOrder(n, [&](auto fixed) {
    return accumulateRegressors<decltype(fixed)::value>(lay, at, ct, u, y, opt.stop_rss, rows,
                                                        gram, out.rss);
  });
  if (end == PassEnd::kOverflow) {
    return makeError(
        ErrorCode::kNotFinite,
        "subspace: the model's response overflowed while estimating B, D, x0 (unstable A)");
  }
  out.x0 = VectorXd::Zero(n);
  out.input_offset = VectorXd::Zero(m);
  if (end == PassEnd::kAboveStop) {
    out.stopped = true;
    mdl.B = MatrixXd::Zero(n, m);
    mdl.D = MatrixXd::Zero(l, m);
    return out;
  }
  VectorXd theta;
  if (!solveNormalEquations(gram, theta, out.rss))
    return makeError(ErrorCode::kSingular,
                     "subspace: the least-squares problem for B, D, x0 is singular");
  if (x0s) out.x0 = theta.segment(ox, n);
  mdl.B = theta.segment(ob, n * m).reshaped(n, m);
  mdl.D = ds ? MatrixXd(theta.segment(od, l * m).reshaped(l, m)) : MatrixXd::Zero(l, m);
  if (off) {
    MatrixXd bd(n + (ds ? l : 0), m);
    VectorXd c(bd.rows());
    bd.topRows(n) = mdl.B;
    c.head(n) = -theta.segment(o_b0, n);
    if (ds) {
      bd.bottomRows(l) = mdl.D;
      c.tail(l) = -theta.segment(o_d0, l);
    }
    out.input_offset = Eigen::CompleteOrthogonalDecomposition<MatrixXd>(bd).solve(c);
    if (!out.input_offset.allFinite()) out.input_offset.setZero();
  }
  return out;
}

Expected<SubspaceProblem> SubspaceProblem::create(const MatrixXd& u, const MatrixXd& y, double ts,
                                                  int max_horizon, Factorisation factorisation,
                                                  Index block_size) {
  const int m = static_cast<int>(u.rows());
  const int l = static_cast<int>(y.rows());
  const Index N = u.cols();
  if (m < 1 || l < 1 || y.cols() != N)
    return makeError(ErrorCode::kDimensionMismatch,
                     "subspace: u (nu x N) and y (ny x N) must have the same N");
  if (!u.allFinite() || !y.allFinite())
    return makeError(ErrorCode::kNotFinite, "subspace: the data have a NaN or inf sample");
  if (!(ts > 0.0)) return makeError(ErrorCode::kInvalidArgument, "subspace: Ts must be > 0");
  if (max_horizon < 1)
    return makeError(ErrorCode::kInvalidArgument, "subspace: horizon must be >= 1");
  const Index need = minSamplesFor(m, l, 1, max_horizon);
  if (N < need) return tooFewSamples(N, 1, max_horizon, need);
  SubspaceProblem p;
  p.m_ = m;
  p.l_ = l;
  p.ts_ = ts;
  p.max_horizon_ = max_horizon;
  p.factorisation_ = factorisation;
  p.block_size_ = std::max<Index>(block_size, 1);
  p.su_.resize(m);
  p.sy_.resize(l);
  p.z_.resize(m + l, N);
  // Unit-variance scaling of every channel (no centring: an offset is the model's).
  for (int c = 0; c < m + l; ++c) {
    const auto row = c < m ? u.row(c) : y.row(c - m);
    const double mean = row.mean();
    double s = std::sqrt((row.array() - mean).square().mean());
    if (c < m && !(s > 1e-12 * std::max(1.0, std::abs(mean)))) {
      return makeError(ErrorCode::kInvalidArgument, "subspace: input " + std::to_string(c + 1) +
                                                        " is constant: not persistently exciting");
    }
    if (!(s > 0.0)) s = std::max(std::abs(mean), 1.0);
    (c < m ? p.su_[c] : p.sy_[c - m]) = s;
    p.z_.row(c) = row / s;
  }
  if (factorisation == Factorisation::kCorrelation)
    p.phi_ = correlation(p.z_, Layout{m, l, max_horizon}, N - 2 * max_horizon + 1);
  return p;
}

int SubspaceProblem::arxHorizon() const {
  if (factorisation_ != Factorisation::kCorrelation) return max_horizon_;
  const int m = m_, l = l_, w = m + l;
  const Layout big{m, l, max_horizon_};
  // Time order, inputs before outputs within a sample: the Cholesky block of y(t) is the
  // residual of y(t) given everything before it and u(t).
  const int blocks = std::min(2 * max_horizon_, max_horizon_ + 1);
  std::vector<Index> idx;
  for (int a = 0; a < blocks; ++a)
    for (int c = 0; c < w; ++c) idx.push_back(big.row(a, c));
  Expected<MatrixXd> f = choleskyFactor(phi_(idx, idx));
  if (!f.ok()) return max_horizon_;
  const double j = static_cast<double>(samples() - 2 * max_horizon_ + 1);
  int best = 1;
  double best_aic = std::numeric_limits<double>::infinity();
  for (int p = 1; p < blocks; ++p) {
    const auto ly = f->block(Index(p) * w + m, Index(p) * w + m, l, l);
    double logdet = 0;
    for (int o = 0; o < l; ++o) logdet += 2.0 * std::log(std::max(std::abs(ly(o, o)), 1e-300));
    const double aic = j * logdet + 2.0 * p * w * l;
    if (aic < best_aic) {
      best_aic = aic;
      best = p;
    }
  }
  return best;
}

Expected<SubspaceProblem::Projection> SubspaceProblem::project(int i, Weighting weighting) const {
  Expected<std::vector<Projection>> all = project(i, std::vector<Weighting>{weighting});
  if (!all.ok()) return all.error();
  return std::move(all.value().front());
}

Expected<std::vector<SubspaceProblem::Projection>> SubspaceProblem::project(
    int i, const std::vector<Weighting>& weightings) const {
  Expected<Oblique> o = oblique(i);
  if (!o.ok()) return o.error();
  std::vector<Projection> all;
  for (Weighting weighting : weightings) {
    Expected<Projection> p = weigh(o.value(), weighting);
    if (!p.ok()) return p.error();
    all.push_back(std::move(p.value()));
  }
  return all;
}

Expected<SubspaceProblem::Oblique> SubspaceProblem::oblique(int i) const {
  const int m = m_, l = l_;
  if (i < 1 || i > max_horizon_)
    return makeError(ErrorCode::kInvalidArgument, "subspace: horizon " + std::to_string(i) +
                                                      " must be in 1.." +
                                                      std::to_string(max_horizon_));
  const Layout lay{m, l, i};
  MatrixXd L;
  if (factorisation_ == Factorisation::kQr) {
    L = qrFactor(z_, lay, z_.cols() - 2 * i + 1, block_size_);
  } else {
    // The horizon-i correlation is the block of the longest horizon's for lags below 2i.
    const Layout big{m, l, max_horizon_};
    std::vector<Index> idx;
    idx.reserve(static_cast<size_t>(lay.size()));
    for (int a = 0; a < 2 * i; ++a)
      for (int c = 0; c < m; ++c) idx.push_back(big.row(a, c));
    for (int a = 0; a < 2 * i; ++a)
      for (int c = m; c < m + l; ++c) idx.push_back(big.row(a, c));
    Expected<MatrixXd> f = choleskyFactor(phi_(idx, idx));
    if (!f.ok()) return f.error();
    L = std::move(f.value());
  }
  const Index mi = Index(m) * i, li = Index(l) * i, mi2 = 2 * mi, r = lay.size();

  // Persistency of excitation: the 2i-block input Hankel matrix must have full row rank.
  // Its singular values are the square roots of the eigenvalues of L_uu L_uu^T. L_uu is
  // triangular, and lambda_max <= |L_uu|_F^2, lambda_min >= 1 / |L_uu^-1|_F^2: a product of the
  // two a decade inside the test's 1e12 (far above the eigenvalues' rounding) passes it without
  // them, at a fraction of the instructions.
  const MatrixXd luu = L.topLeftCorner(mi2, mi2);
  const MatrixXd luu_inv =
      luu.triangularView<Eigen::Lower>().solve(MatrixXd::Identity(mi2, mi2));
  const double bound = luu.squaredNorm() * luu_inv.squaredNorm();
  if (!(bound < 1e11)) {
    Eigen::SelfAdjointEigenSolver<MatrixXd> es(luu * luu.transpose(), Eigen::EigenvaluesOnly);
    const VectorXd s = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    Index rank = 0;
    for (Index k = 0; k < s.size(); ++k) rank += s[k] > 1e-6 * s.maxCoeff();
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
  Oblique o;
  o.horizon = i;
  o.ob = cod.solve(rfp.transpose()).transpose() * rp;
  o.rfp = std::move(rfp);
  o.q1 = q1;
  return o;
}

Expected<SubspaceProblem::Projection> SubspaceProblem::weigh(const Oblique& o,
                                                             Weighting weighting) const {
  const Index mi2 = o.q1.rows();
  MatrixXd wow = o.ob;
  if (weighting != Weighting::kN4sid) wow.leftCols(mi2) = perp(o.ob.leftCols(mi2), o.q1);
  MatrixXd w1i;
  if (weighting == Weighting::kCva) {
    MatrixXd wc = o.rfp * o.rfp.transpose();
    wc.diagonal().array() += 1e-10 * wc.diagonal().mean();
    w1i = Eigen::LLT<MatrixXd>(wc).matrixL();
    wow = w1i.triangularView<Eigen::Lower>().solve(wow);
  }
  // Left singular vectors and singular values from the eigen-decomposition of wow wow^T
  // (l i x l i): a fraction of a full SVD of the wide wow, and exact enough for the leading
  // directions (the squared singular values keep 1e-8 of the largest).
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(wow * wow.transpose());
  if (es.info() != Eigen::Success || !es.eigenvalues().allFinite())
    return makeError(ErrorCode::kSingular, "subspace: the SVD of the weighted projection failed");
  Projection out;
  out.horizon = o.horizon;
  out.weighting = weighting;
  out.singular_values = es.eigenvalues().reverse().cwiseMax(0.0).cwiseSqrt();
  out.basis = es.eigenvectors().rowwise().reverse();
  if (weighting == Weighting::kCva) out.basis = w1i * out.basis;
  if (!(out.singular_values[0] > 0.0))
    return makeError(
        ErrorCode::kSingular,
        "subspace: the outputs do not respond to the inputs (all singular values zero)");
  return out;
}

Expected<Eigen::VectorXcd> SubspaceProblem::poles(const Projection& pr, int n) const {
  if (n < 1 || n >= pr.horizon * l_ || n > pr.singular_values.size())
    return makeError(ErrorCode::kInvalidArgument, "subspace: order " + std::to_string(n) +
                                                      " needs horizon * ny > order (horizon " +
                                                      std::to_string(pr.horizon) + ", ny " +
                                                      std::to_string(l_) + ")");
  const MatrixXd gamma = pr.basis.leftCols(n) * pr.singular_values.head(n).cwiseSqrt().asDiagonal();
  MatrixXd a, c;
  if (!shiftInvariance(gamma, l_, n, a, c))
    return makeError(
        ErrorCode::kSingular,
        "subspace: the observability matrix is rank deficient at order " + std::to_string(n));
  stabiliseDiscrete(a, 3.0 / static_cast<double>(samples()));
  return Eigen::VectorXcd(Eigen::EigenSolver<MatrixXd>(a, false).eigenvalues());
}

Expected<SubspaceResult> SubspaceProblem::model(const Projection& pr, int n,
                                                const ModelOptions& opt) const {
  const int m = m_, l = l_;
  if (n < 1 || n >= pr.horizon * l || n > pr.singular_values.size())
    return makeError(ErrorCode::kInvalidArgument, "subspace: order " + std::to_string(n) +
                                                      " needs horizon * ny > order (horizon " +
                                                      std::to_string(pr.horizon) + ", ny " +
                                                      std::to_string(l) + ")");
  const VectorXd& sv = pr.singular_values;
  const MatrixXd gamma = pr.basis.leftCols(n) * sv.head(n).cwiseSqrt().asDiagonal();
  SubspaceResult res;
  MatrixXd a, c;
  if (!shiftInvariance(gamma, l, n, a, c))
    return makeError(
        ErrorCode::kSingular,
        "subspace: the observability matrix is rank deficient at order " + std::to_string(n));
  if (opt.stabilise) res.stabilisation = stabiliseDiscrete(a, 3.0 / static_cast<double>(samples()));
  res.model.A = a;
  res.model.C = c;
  res.model.ts = ts_;
  LinearPartOptions lo;
  lo.estimate_d = opt.estimate_d;
  lo.estimate_x0 = opt.estimate_x0;
  lo.estimate_input_offset = opt.estimate_input_offset;
  const Index w = opt.window > 0 ? std::min(opt.window, z_.cols()) : z_.cols();
  const auto ys = z_.bottomRows(l).leftCols(w);  // a view: a copy was record-sized at window 0
  const double energy = (ys.colwise() - ys.rowwise().mean()).squaredNorm();
  // fit <= beat_fit exactly when rss >= energy (1 - beat_fit / 100)^2; the pass stops 1 % above
  // that (a margin over the rounding of the two solutions).
  if (opt.beat_fit < 100.0 && energy > 0) {
    const double rel = std::max(0.0, 1.0 - opt.beat_fit / 100.0);
    lo.stop_rss = 1.01 * energy * rel * rel;
  }
  Expected<LinearPart> lp =
      estimateLinearPart(res.model, z_.topRows(m).leftCols(w), ys, lo);
  if (!lp.ok()) return lp.error();
  res.fit = energy > 0 ? 100.0 * (1.0 - std::sqrt(lp->rss / energy)) : 0.0;
  if (lp->stopped) {
    res.fit_bound = true;
    res.order = n;
    res.singular_values = sv;
    return res;
  }
  res.x0 = lp->x0;
  res.input_offset = lp->input_offset.cwiseProduct(su_);
  res.singular_values = sv;
  res.order = n;
  // Undo the channel scaling.
  res.model.B = res.model.B * su_.cwiseInverse().asDiagonal();
  res.model.C = sy_.asDiagonal() * res.model.C;
  res.model.D = sy_.asDiagonal() * res.model.D * su_.cwiseInverse().asDiagonal();
  if (!res.model.A.allFinite() || !res.model.B.allFinite() || !res.model.C.allFinite()) {
    return makeError(ErrorCode::kSingular,
                     "subspace: the estimate is not finite (singular problem)");
  }
  return res;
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
  const int i = opt.horizon;
  if (i < 1) return makeError(ErrorCode::kInvalidArgument, "subspace: horizon must be >= 1");
  const int max_order = opt.order > 0 ? opt.order : opt.max_order;
  if (max_order < 1 || max_order >= i * l + (opt.order > 0 ? 1 : 0)) {
    return makeError(ErrorCode::kInvalidArgument, "subspace: order " + std::to_string(max_order) +
                                                      " needs horizon * ny > order (horizon " +
                                                      std::to_string(i) + ", ny " +
                                                      std::to_string(l) + ")");
  }
  if (m >= 1 && l >= 1 && u.cols() == y.cols()) {
    const Index need = minSamplesFor(m, l, max_order, i);
    if (u.cols() < need) return tooFewSamples(u.cols(), max_order, i, need);
  }
  Expected<SubspaceProblem> prob =
      SubspaceProblem::create(u, y, ts, i, opt.factorisation, opt.block_size);
  if (!prob.ok()) return prob.error();
  Expected<SubspaceProblem::Projection> pr = prob->project(i, opt.weighting);
  if (!pr.ok()) return pr.error();
  const VectorXd& sv = pr->singular_values;
  SubspaceProblem::ModelOptions mo;
  mo.estimate_d = opt.estimate_d;
  mo.estimate_x0 = opt.estimate_x0;
  mo.estimate_input_offset = opt.estimate_input_offset;
  mo.stabilise = opt.stabilise;

  int order = opt.order;
  VectorXd aic, fit_by_order;
  if (order <= 0) {
    const int top = std::min<int>(max_order, static_cast<int>(sv.size()) - 1);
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
      aic = VectorXd::Constant(top, std::numeric_limits<double>::infinity());
      fit_by_order = VectorXd::Constant(top, std::numeric_limits<double>::quiet_NaN());
      const double nl = static_cast<double>(u.cols()) * l;
      const double penalty = opt.selection == OrderSelection::kAic ? 2.0 : std::log(nl);
      for (int n = 1; n <= top; ++n) {
        Expected<SubspaceResult> r = prob->model(pr.value(), n, mo);
        if (!r.ok()) continue;
        // Residuals below 1e-10 of the output energy are rounding: exact data would otherwise
        // reward every extra state.
        const double rel = std::max(std::pow(1.0 - r->fit / 100.0, 2), 1e-10);
        const double params =
            n * (m + l) + (opt.estimate_d ? l * m : 0) + (opt.estimate_x0 ? n : 0);
        aic[n - 1] = nl * std::log(rel) + penalty * params;
        fit_by_order[n - 1] = r->fit;
      }
      double best = std::numeric_limits<double>::infinity();
      for (int n = 1; n <= top; ++n) {
        if (aic[n - 1] < best) {
          best = aic[n - 1];
          order = n;
        }
      }
      if (order <= 0) return makeError(ErrorCode::kSingular, "subspace: no order gave a model");
      // Parsimony: subspace models of successive orders are not nested least-squares fits, so
      // on N ~ 10^4 samples the criterion can still favour a few extra states for a residual
      // a fraction of a percent smaller. The smallest order whose residual is within 2.5 % of
      // the criterion's choice is taken instead.
      const double limit = 1.025 * (100.0 - fit_by_order[order - 1]);
      for (int n = 1; n < order; ++n) {
        if (100.0 - fit_by_order[n - 1] <= limit) {
          order = n;
          break;
        }
      }
    }
  }
  Expected<SubspaceResult> res = prob->model(pr.value(), order, mo);
  if (!res.ok()) return res.error();
  res->aic = aic;
  res->fit_by_order = fit_by_order;
  return res;
}

}  // namespace motorlab::ident
