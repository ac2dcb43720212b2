// Unblocked Cholesky factorisation and solves for the small SPD matrices of the controller and
// the filter (H of the MPC, the innovation covariance). Eigen's LLT switches to blocked level-3
// kernels whose workspace may come from the heap; these loops never allocate, so setup() can
// run on the device during a live retune.
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace motorlab::model {

// Overwrites the lower triangle of a with L (a = L L'); the strict upper triangle is not read.
// Returns false if a is not (numerically) positive definite.
template <typename Matrix>
bool choleskyInPlace(Matrix& a) {
  using S = typename Matrix::Scalar;
  const Eigen::Index n = a.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    S diag = a(j, j);
    for (Eigen::Index k = 0; k < j; ++k) diag -= a(j, k) * a(j, k);
    if (!(diag > S(0)) || !std::isfinite(diag)) return false;
    const S ljj = std::sqrt(diag);
    a(j, j) = ljj;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      S v = a(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= a(i, k) * a(j, k);
      a(i, j) = v / ljj;
    }
  }
  return true;
}

// Solves L L' X = B in place (B becomes X), L from choleskyInPlace.
template <typename Factor, typename Rhs>
void choleskySolveInPlace(const Factor& l, Rhs& b) {
  using S = typename Rhs::Scalar;
  const Eigen::Index n = l.rows();
  for (Eigen::Index c = 0; c < b.cols(); ++c) {
    for (Eigen::Index i = 0; i < n; ++i) {  // forward: L z = b
      S v = b(i, c);
      for (Eigen::Index k = 0; k < i; ++k) v -= l(i, k) * b(k, c);
      b(i, c) = v / l(i, i);
    }
    for (Eigen::Index i = n; i-- > 0;) {  // backward: L' x = z
      S v = b(i, c);
      for (Eigen::Index k = i + 1; k < n; ++k) v -= l(k, i) * b(k, c);
      b(i, c) = v / l(i, i);
    }
  }
}

}  // namespace motorlab::model
