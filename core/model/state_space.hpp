// Linear time-invariant state-space models, continuous (ts == 0) or discrete (ts > 0):
//   x' = A x + B u,  y = C x + D u        (x' = dx/dt, or x(k+1))
// Sizes are run-time values bounded by compile-time maxima, so the device version
// (StateSpace<float, 6, 1, 2>) has fixed storage and never allocates, while the host version
// (StateSpace<double>, all maxima Eigen::Dynamic) is fully dynamic.
#pragma once

#include <Eigen/Core>

#include "core/common/status.hpp"
#include "core/model/expm.hpp"

namespace motorlab::model {

// Eigen requires row-major storage for a matrix that can only ever have one row.
constexpr int boundedStorage(int maxRows, int maxCols) {
  return ((maxRows == 1 && maxCols != 1) ? Eigen::RowMajor : Eigen::ColMajor) | Eigen::AutoAlign;
}
template <typename Scalar, int MaxRows, int MaxCols>
using BoundedMatrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic,
                                    boundedStorage(MaxRows, MaxCols), MaxRows, MaxCols>;
template <typename Scalar, int MaxRows>
using BoundedVector =
    Eigen::Matrix<Scalar, Eigen::Dynamic, 1, Eigen::ColMajor | Eigen::AutoAlign, MaxRows, 1>;

// Sum of two compile-time maxima, Dynamic if either is.
constexpr int maxSum(int a, int b) {
  return (a == Eigen::Dynamic || b == Eigen::Dynamic) ? Eigen::Dynamic : a + b;
}
constexpr int maxProduct(int a, int b) {
  return (a == Eigen::Dynamic || b == Eigen::Dynamic) ? Eigen::Dynamic : a * b;
}

template <typename Scalar_, int MaxNx = Eigen::Dynamic, int MaxNu = Eigen::Dynamic,
          int MaxNy = Eigen::Dynamic>
struct StateSpace {
  using Scalar = Scalar_;
  static constexpr int kMaxNx = MaxNx;
  static constexpr int kMaxNu = MaxNu;
  static constexpr int kMaxNy = MaxNy;
  using MatrixA = BoundedMatrix<Scalar, MaxNx, MaxNx>;
  using MatrixB = BoundedMatrix<Scalar, MaxNx, MaxNu>;
  using MatrixC = BoundedMatrix<Scalar, MaxNy, MaxNx>;
  using MatrixD = BoundedMatrix<Scalar, MaxNy, MaxNu>;
  using StateVector = BoundedVector<Scalar, MaxNx>;
  using InputVector = BoundedVector<Scalar, MaxNu>;
  using OutputVector = BoundedVector<Scalar, MaxNy>;

  MatrixA A;
  MatrixB B;
  MatrixC C;
  MatrixD D;
  Scalar ts = Scalar(0);  // sample time [s]; 0 means continuous time

  int nx() const { return static_cast<int>(A.rows()); }
  int nu() const { return static_cast<int>(B.cols()); }
  int ny() const { return static_cast<int>(C.rows()); }
  bool isDiscrete() const { return ts > Scalar(0); }
};

using StateSpaceXd = StateSpace<double>;

// Checks sizes against each other and the maxima, and that every entry is finite.
template <typename SS>
Status validate(const SS& m) {
  const auto n = m.A.rows();
  if (n < 1 || m.A.cols() != n) return Status::fail(ErrorCode::kDimensionMismatch, "model: A must be square and non-empty");
  if (m.B.rows() != n || m.B.cols() < 1) return Status::fail(ErrorCode::kDimensionMismatch, "model: B must have as many rows as A");
  if (m.C.cols() != n || m.C.rows() < 1) return Status::fail(ErrorCode::kDimensionMismatch, "model: C must have as many columns as A");
  if (m.D.rows() != m.C.rows() || m.D.cols() != m.B.cols()) return Status::fail(ErrorCode::kDimensionMismatch, "model: D must be ny x nu");
  if (!m.A.allFinite()) return Status::fail(ErrorCode::kNotFinite, "model: A has a NaN or inf entry");
  if (!m.B.allFinite()) return Status::fail(ErrorCode::kNotFinite, "model: B has a NaN or inf entry");
  if (!m.C.allFinite()) return Status::fail(ErrorCode::kNotFinite, "model: C has a NaN or inf entry");
  if (!m.D.allFinite()) return Status::fail(ErrorCode::kNotFinite, "model: D has a NaN or inf entry");
  if (!(m.ts >= typename SS::Scalar(0)) || !Eigen::numext::isfinite(m.ts)) return Status::fail(ErrorCode::kInvalidArgument, "model: Ts must be finite and >= 0");
  return Status::success();
}

// Zero-order-hold discretisation: exp([[A, B], [0, 0]] ts) = [[Ad, Bd], [0, I]].
// C and D carry over unchanged.
template <typename Scalar, int MaxNx, int MaxNu, int MaxNy>
Status c2dZoh(const StateSpace<Scalar, MaxNx, MaxNu, MaxNy>& continuous, Scalar ts,
              StateSpace<Scalar, MaxNx, MaxNu, MaxNy>& discrete) {
  if (const Status s = validate(continuous); !s.ok()) return s;
  if (continuous.isDiscrete()) return Status::fail(ErrorCode::kInvalidArgument, "c2d: the model is already discrete");
  if (!(ts > Scalar(0)) || !Eigen::numext::isfinite(ts)) return Status::fail(ErrorCode::kInvalidArgument, "c2d: Ts must be finite and > 0");
  const int n = continuous.nx();
  const int m = continuous.nu();
  constexpr int kMaxAug = maxSum(MaxNx, MaxNu);
  BoundedMatrix<Scalar, kMaxAug, kMaxAug> block(n + m, n + m);
  block.setZero();
  block.topLeftCorner(n, n) = continuous.A * ts;
  block.topRightCorner(n, m) = continuous.B * ts;
  BoundedMatrix<Scalar, kMaxAug, kMaxAug> e(n + m, n + m);
  if (const Status s = expm(block, e); !s.ok()) return s;
  discrete.A = e.topLeftCorner(n, n);
  discrete.B = e.topRightCorner(n, m);
  discrete.C = continuous.C;
  discrete.D = continuous.D;
  discrete.ts = ts;
  return Status::success();
}

}  // namespace motorlab::model
