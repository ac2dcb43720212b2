// Hildreth's quadratic programming procedure (Hildreth 1957; Wang 2009, sec. 2.4).
// For  min 1/2 x'Ex + x'f  s.t.  Mx <= gamma  with E positive definite, the dual is
//   min 1/2 l'P l + l'd,  l >= 0,   P = M E^-1 M',  d = gamma + M E^-1 f,
// solved one multiplier at a time; then x = -E^-1 (f + M'l). It never reports infeasibility:
// conflicting constraints give a compromise, so the caller caps the sweeps and checks the
// remaining violation. Any l >= 0 is a valid start, which allows warm starts.
//
// Coordinate ascent converges only linearly when constraints are coupled (duty bounds over the
// horizon are), so after a sweep that changed the active set {i : l_i > 0} the multipliers are
// polished: starting from that set, a few rounds of an exact active-set method solve the dual
// on the set, drop the most negative multiplier or add the most violated row, until the KKT
// conditions hold (l >= 0, every row feasible). Then it is the exact optimum, found in a
// handful of sweeps instead of dozens. Rows that are linear combinations of rows already in the
// set (a duty bound reached by rate-bounded moves) are skipped: their multiplier stays 0.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "core/model/cholesky.hpp"

namespace motorlab::mpc {

struct HildrethOutcome {
  int iterations = 0;      // sweeps over all multipliers
  bool converged = false;  // tolerance met or an exact active-set solution verified
  bool polished = false;   // the exact active-set solution was taken
};

namespace detail {

// Exact dual solution near the active set of lambda, if one satisfying KKT is found within a
// few rounds. MaxActive must be at least the number of QP variables (the moves), which bounds
// the independent active rows (Eigen::Dynamic: 64); the sweeps remain the fallback.
template <int MaxActive, typename PMatrix, typename Vector>
bool polishActiveSet(const PMatrix& p, const Vector& d, Vector& lambda,
                     typename Vector::Scalar feasTol) {
  using S = typename Vector::Scalar;
  // Host callers without a bound get 64, far above any MPC's number of moves.
  constexpr int kCap = MaxActive == Eigen::Dynamic ? 64 : MaxActive;
  constexpr int kMaxRows =
      Vector::MaxRowsAtCompileTime == Eigen::Dynamic ? 1024 : Vector::MaxRowsAtCompileTime;
  constexpr int kRounds = 2 * kCap + 4;
  // A pivot below this fraction of its diagonal marks a row as dependent on the set.
  const S kDependent = S(1e3) * std::numeric_limits<S>::epsilon();
  using Small = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kCap, kCap>;
  using SmallVec = Eigen::Matrix<S, Eigen::Dynamic, 1, Eigen::ColMajor, kCap, 1>;
  const Eigen::Index m = d.size();
  if (m > kMaxRows) return false;
  bool inSet[kMaxRows];
  for (Eigen::Index i = 0; i < m; ++i) inSet[i] = lambda[i] > S(0);

  Eigen::Index idx[kCap];
  Small l(kCap, kCap);
  SmallVec la(kCap), dep(kCap);
  for (int round = 0; round < kRounds; ++round) {
    // Incremental Cholesky of P on the set; a row whose pivot vanishes depends on the rows
    // before it and leaves the set.
    Eigen::Index na = 0;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (!inSet[i]) continue;
      // At most as many independent rows as variables, and MaxActive is at least that.
      if (na == kCap) {
        inSet[i] = false;
        continue;
      }
      S diag = p(i, i);
      for (Eigen::Index b = 0; b < na; ++b) {
        S v = p(i, idx[b]);
        for (Eigen::Index k = 0; k < b; ++k) v -= l(na, k) * l(b, k);
        l(na, b) = v / l(b, b);
        diag -= l(na, b) * l(na, b);
      }
      if (!(diag > kDependent * p(i, i)) || !std::isfinite(diag)) {
        inSet[i] = false;
        continue;
      }
      l(na, na) = std::sqrt(diag);
      idx[na++] = i;
    }
    const auto factor = l.topLeftCorner(na, na);
    auto sol = la.head(na);
    for (Eigen::Index a = 0; a < na; ++a) sol[a] = -d[idx[a]];
    model::choleskySolveInPlace(factor, sol);
    if (!sol.allFinite()) return false;
    // A multiplier that wants to leave: drop the most negative and solve again.
    Eigen::Index leave = -1;
    for (Eigen::Index a = 0; a < na; ++a) {
      if (sol[a] < S(0) && (leave < 0 || sol[a] < sol[leave])) leave = a;
    }
    if (leave >= 0) {
      inSet[idx[leave]] = false;
      continue;
    }
    // Every row must be primal feasible: w_i = d_i + (P l)_i >= 0, and = 0 on the set (a
    // solve that misses that is ill-conditioned: the sweeps decide). The most violated row
    // joins the set.
    Eigen::Index enter = -1;
    S worst = -feasTol;
    for (Eigen::Index i = 0; i < m; ++i) {
      S w = d[i];
      for (Eigen::Index a = 0; a < na; ++a) w += p(i, idx[a]) * sol[a];
      if (inSet[i]) {
        if (std::abs(w) > feasTol) return false;
        continue;
      }
      if (w < worst) {
        worst = w;
        enter = i;
      }
    }
    if (enter >= 0) {
      // If the entering row is a combination sum(alpha_a row_a) of the set's rows, one of them
      // must make room: the one with the smallest l_a / alpha_a over alpha_a > 0, the first
      // that l - t alpha drives to zero (the ratio test of Goldfarb and Idnani's dual method).
      // No alpha_a > 0 means the row cannot be met with the set: infeasible. The rounds are
      // capped; a set that keeps changing is left to the sweeps.
      auto alpha = dep.head(na);
      for (Eigen::Index a = 0; a < na; ++a) alpha[a] = p(idx[a], enter);
      model::choleskySolveInPlace(factor, alpha);
      S pivot = p(enter, enter);
      for (Eigen::Index a = 0; a < na; ++a) pivot -= p(enter, idx[a]) * alpha[a];
      if (!(pivot > kDependent * p(enter, enter))) {
        Eigen::Index out = -1;
        for (Eigen::Index a = 0; a < na; ++a) {
          if (alpha[a] > S(0) && (out < 0 || sol[a] * alpha[out] < sol[out] * alpha[a])) out = a;
        }
        if (out < 0) return false;
        inSet[idx[out]] = false;
      }
      inSet[enter] = true;
      continue;
    }
    for (Eigen::Index i = 0; i < m; ++i) lambda[i] = S(0);
    for (Eigen::Index a = 0; a < na; ++a) lambda[idx[a]] = sol[a];
    return true;
  }
  return false;
}

}  // namespace detail

// Sweeps until sum(dl^2) <= tol^2 sum(l^2), an exact active-set solution is verified, or
// maxIterations. P must be symmetric (columns are read for rows, being contiguous). Rows with a
// non-positive diagonal get l = 0.
template <int MaxActive = Eigen::Dynamic, typename PMatrix, typename Vector>
HildrethOutcome hildreth(const PMatrix& p, const Vector& d, Vector& lambda, int maxIterations,
                         typename Vector::Scalar tolerance) {
  using S = typename Vector::Scalar;
  HildrethOutcome out;
  const Eigen::Index m = d.size();
  const S tol2 = tolerance * tolerance;
  const S feasTol = std::sqrt(tolerance) * (S(1) + d.cwiseAbs().maxCoeff()) * S(1e-3);
  // Polishing is tried after every sweep whose active set differs from the last one tried (a
  // signature of the set; a collision only delays a polish).
  std::uint32_t triedSignature = 0;
  for (int it = 1; it <= maxIterations; ++it) {
    S change = S(0), norm = S(0);
    std::uint32_t signature = 0;
    for (Eigen::Index i = 0; i < m; ++i) {
      const S pii = p(i, i);
      const S old = lambda[i];
      S next = S(0);
      if (pii > std::numeric_limits<S>::min()) {
        const S w = d[i] + p.col(i).dot(lambda) - pii * old;
        next = std::max(S(0), -w / pii);
      }
      lambda[i] = next;
      change += (next - old) * (next - old);
      norm += next * next;
      if (next > S(0)) signature = signature * 31u + static_cast<std::uint32_t>(i) + 1u;
    }
    out.iterations = it;
    if (change <= tol2 * norm) {
      out.converged = true;
      break;
    }
    if (signature != 0 && signature != triedSignature) {
      triedSignature = signature;
      if (detail::polishActiveSet<MaxActive>(p, d, lambda, feasTol)) {
        out.converged = true;
        out.polished = true;
        break;
      }
    }
  }
  return out;
}

}  // namespace motorlab::mpc
