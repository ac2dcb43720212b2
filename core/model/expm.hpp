// Matrix exponential by scaling and squaring with a diagonal Pade approximant (Moler & Van Loan,
// "Nineteen dubious ways...", 2003, method 3). Degree 6 after scaling ||A||_1 <= 0.5 gives a
// relative truncation error below 1e-16, enough for double and far more than float needs.
// Works on fixed, bounded and dynamic Eigen matrices; allocates only if the matrix type does.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>

#include "core/common/status.hpp"

namespace motorlab::model {

template <typename MatrixIn, typename MatrixOut>
Status expm(const Eigen::MatrixBase<MatrixIn>& a, MatrixOut& result) {
  using Scalar = typename MatrixIn::Scalar;
  using Plain = typename MatrixIn::PlainObject;
  const Eigen::Index n = a.rows();
  if (n != a.cols()) return Status::fail(ErrorCode::kDimensionMismatch, "expm: matrix must be square");
  if (!a.allFinite()) return Status::fail(ErrorCode::kNotFinite, "expm: matrix has a NaN or inf entry");

  // ||A||_1 = largest absolute column sum.
  const Scalar norm = a.cwiseAbs().colwise().sum().maxCoeff();
  int squarings = 0;
  Scalar scale = Scalar(1);
  while (norm * scale > Scalar(0.5) && squarings < 64) {
    scale *= Scalar(0.5);
    ++squarings;
  }
  const Plain x = a * scale;

  // Pade(6,6): c_k = c_{k-1} (q - k + 1) / (k (2q - k + 1)), q = 6.
  constexpr int kDegree = 6;
  Plain power = x;
  Plain numer = Plain::Identity(n, n);
  Plain denom = Plain::Identity(n, n);
  Scalar c = Scalar(1);
  for (int k = 1; k <= kDegree; ++k) {
    c = c * Scalar(kDegree - k + 1) / Scalar(k * (2 * kDegree - k + 1));
    if (k > 1) power = (power * x).eval();
    numer += c * power;
    denom += ((k % 2 == 0) ? c : -c) * power;
  }
  Eigen::PartialPivLU<Plain> lu(denom);
  Plain e = lu.solve(numer);
  for (int i = 0; i < squarings; ++i) e = (e * e).eval();
  if (!e.allFinite()) return Status::fail(ErrorCode::kNotFinite, "expm: result overflowed");
  result = e;
  return Status::success();
}

}  // namespace motorlab::model
