// Hildreth's quadratic programming procedure (Hildreth 1957; Wang 2009, sec. 2.4).
// For  min 1/2 x'Ex + x'f  s.t.  Mx <= gamma  with E positive definite, the dual is
//   min 1/2 l'P l + l'd,  l >= 0,   P = M E^-1 M',  d = gamma + M E^-1 f,
// solved one multiplier at a time; then x = -E^-1 (f + M'l). It never reports infeasibility:
// conflicting constraints give a compromise, so the caller caps the sweeps and checks the
// remaining violation. Any l >= 0 is a valid start, which allows warm starts.
//
// Coordinate ascent converges only linearly when constraints are coupled (duty bounds over the
// horizon are), so after a sweep that changed the active set {i : l_i > 0} the multipliers are
// polished: the dual is solved exactly on that set, and the result is kept only if it satisfies
// the KKT conditions (l >= 0, every inactive row feasible). Then it is the exact optimum, found
// in a handful of sweeps instead of dozens.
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

// Exact dual solution on the active set of lambda, if it satisfies KKT. MaxActive bounds the
// workspace (Eigen::Dynamic on the host); larger active sets are left to the sweeps.
template <int MaxActive, typename PMatrix, typename Vector>
bool polishActiveSet(const PMatrix& p, const Vector& d, Vector& lambda,
                     typename Vector::Scalar feasTol) {
  using S = typename Vector::Scalar;
  // Host callers without a bound get 64, far above any MPC's number of moves.
  constexpr int kCap = MaxActive == Eigen::Dynamic ? 64 : MaxActive;
  using Small = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kCap, kCap>;
  using SmallVec = Eigen::Matrix<S, Eigen::Dynamic, 1, Eigen::ColMajor, kCap, 1>;
  const Eigen::Index m = d.size();
  Eigen::Index idx[kCap];
  Eigen::Index na = 0;
  for (Eigen::Index i = 0; i < m; ++i) {
    if (lambda[i] > S(0)) {
      if (na == kCap) return false;
      idx[na++] = i;
    }
  }
  if (na == 0) return false;
  Small paa(na, na);
  SmallVec rhs(na);
  for (Eigen::Index a = 0; a < na; ++a) {
    rhs[a] = -d[idx[a]];
    for (Eigen::Index b = 0; b < na; ++b) paa(a, b) = p(idx[a], idx[b]);
  }
  // P restricted to linearly independent active rows is positive definite; dependent rows
  // (the same bound reached twice) fail the factorisation and are left to the sweeps.
  if (!model::choleskyInPlace(paa)) return false;
  SmallVec la = rhs;
  model::choleskySolveInPlace(paa, la);
  if (!la.allFinite()) return false;
  for (Eigen::Index a = 0; a < na; ++a) {
    if (la[a] < S(0)) return false;  // a multiplier that wants to leave: not the optimum yet
  }
  // Every row must be primal feasible: w_i = d_i + (P l)_i >= 0 (= 0 on the active set).
  for (Eigen::Index i = 0; i < m; ++i) {
    S w = d[i];
    for (Eigen::Index a = 0; a < na; ++a) w += p(i, idx[a]) * la[a];
    if (w < -feasTol) return false;
  }
  for (Eigen::Index i = 0; i < m; ++i) lambda[i] = S(0);
  for (Eigen::Index a = 0; a < na; ++a) lambda[idx[a]] = la[a];
  return true;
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
