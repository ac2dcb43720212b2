// Internal helpers shared by the ident .cpp files (not part of the public API).
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <type_traits>

namespace motorlab::ident::internal {

// Small dense kernels for the per-sample recursions (n <= ~10): plain loops over column-major
// storage, which beat Eigen's dynamic-size dispatch at these sizes.
// y = A x (add: y += A x); A is rows x cols, column-major. Four columns per sweep over y (a
// quarter of the loads and stores of y), each element still summed column by column in order:
// the same rounding as one column at a time.
inline void gemv(Eigen::Index rows, Eigen::Index cols, const double* a, const double* x, double* y,
                 bool add = false) {
  if (!add) std::fill(y, y + rows, 0.0);
  Eigen::Index c = 0;
  for (; c + 4 <= cols; c += 4) {
    const double x0 = x[c], x1 = x[c + 1], x2 = x[c + 2], x3 = x[c + 3];
    const double* a0 = a + c * rows;
    const double* a1 = a0 + rows;
    const double* a2 = a1 + rows;
    const double* a3 = a2 + rows;
    for (Eigen::Index r = 0; r < rows; ++r)
      y[r] = (((y[r] + a0[r] * x0) + a1[r] * x1) + a2[r] * x2) + a3[r] * x3;
  }
  for (; c < cols; ++c) {
    const double xc = x[c];
    const double* ac = a + c * rows;
    for (Eigen::Index r = 0; r < rows; ++r) y[r] += ac[r] * xc;
  }
}
// y = C x + D u for l x n C and l x nu D (column-major), each element summed from zero over C's
// columns, then D's, as gemv sums it (the same rounding without gemv's run-time loops, which
// were most of a pass's own instructions at these sizes); for N = n fixed at compile time (0: at
// run time).
template <int N>
inline void outputOf(Eigen::Index l, Eigen::Index n, const double* c, const double* x,
                     const double* d, const double* u, Eigen::Index nu, double* y) {
  const Eigen::Index nx = N > 0 ? N : n;
  for (Eigen::Index o = 0; o < l; ++o) {
    double sum = 0.0;
    for (Eigen::Index i = 0; i < nx; ++i) sum += c[i * l + o] * x[i];
    for (Eigen::Index j = 0; j < nu; ++j) sum += d[j * l + o] * u[j];
    y[o] = sum;
  }
}
// C = A B (add: C += A B); A rows x inner, B inner x cols, C rows x cols, all column-major.
inline void gemm(Eigen::Index rows, Eigen::Index inner, Eigen::Index cols, const double* a,
                 const double* b, double* c, bool add = false) {
  for (Eigen::Index j = 0; j < cols; ++j) gemv(rows, inner, a, b + j * inner, c + j * rows, add);
}

// Two doubles as one SSE register (GCC/Clang vector extension): lane by lane the same multiply
// and add as scalars.
typedef double Pair __attribute__((vector_size(16), aligned(8), may_alias));

// The sum of p[S .. S + L) as the library sums a fixed-size row times a vector: split in halves.
template <int S, int L>
inline double halvedSum(const double* p) {
  if constexpr (L == 1) {
    return p[S];
  } else {
    return halvedSum<S, L / 2>(p) + halvedSum<S + L / 2, L - L / 2>(p);
  }
}

// Column j of C = A B for N x N A, plus `drive` times s when drive is given (C's column then
// is A b + s drive, the product rounded first), rounded as the library's fixed-size product
// Map<Matrix<N, N>> * Map<Matrix<N, 1>> rounds: rows in pairs summed over k in order, an odd
// last row summed in halves; bitwise the same for N <= 8 and 10, not 9.
template <int N>
inline void productColumn(const double* a, const double* x, double* out, const double* drive,
                          double s) {
  constexpr int kPairs = N / 2;
  Pair acc[kPairs > 0 ? kPairs : 1];
  const Pair x0 = {x[0], x[0]};
  for (int r = 0; r < kPairs; ++r) acc[r] = reinterpret_cast<const Pair*>(a)[r] * x0;
  for (int k = 1; k < N; ++k) {
    const Pair xk = {x[k], x[k]};
    const Pair* ak = reinterpret_cast<const Pair*>(a + k * N);
    for (int r = 0; r < kPairs; ++r) acc[r] = ak[r] * xk + acc[r];
  }
  double last = 0.0;
  if constexpr (2 * kPairs < N) {
    double p[N];
    for (int k = 0; k < N; ++k) p[k] = a[k * N + (N - 1)] * x[k];
    last = halvedSum<0, N>(p);
  }
  if (drive != nullptr) {
    const Pair sp = {s, s};
    for (int r = 0; r < kPairs; ++r) acc[r] += reinterpret_cast<const Pair*>(drive)[r] * sp;
    if constexpr (2 * kPairs < N) last += drive[N - 1] * s;
  }
  for (int r = 0; r < kPairs; ++r) {  // written after the reads: out may be x
    out[2 * r] = acc[r][0];
    out[2 * r + 1] = acc[r][1];
  }
  if constexpr (2 * kPairs < N) out[N - 1] = last;
}

// C = A B for N x N A (productColumn's rounding; N = 9 on the library's product) with a fifth
// fewer instructions than the library's.
template <int N>
void squareTimesFixed(const double* a, const double* b, double* c, Eigen::Index cols) {
  if constexpr (N == 9 || N > 10) {
    const Eigen::Map<const Eigen::Matrix<double, N, N>> am(a);
    for (Eigen::Index j = 0; j < cols; ++j) {
      Eigen::Map<Eigen::Matrix<double, N, 1>>(c + j * N).noalias() =
          am * Eigen::Map<const Eigen::Matrix<double, N, 1>>(b + j * N);
    }
  } else {
    for (Eigen::Index j = 0; j < cols; ++j)
      productColumn<N>(a, b + j * N, c + j * N, nullptr, 0.0);
  }
}
// y = A x + B u for n x n A and n x nu B (column-major), each element summed from zero over A's
// columns, then B's, in order (the rounding of the scalar loops and of gemv); for N = n fixed
// at compile time (0: at run time) the rows in register pairs.
template <int N>
inline void stateStepOf(Eigen::Index n, const double* a, const double* x, const double* b,
                        const double* u, Eigen::Index nu, double* y) {
  if constexpr (N > 0) {
    constexpr int kPairs = N / 2;
    for (int r = 0; r < kPairs; ++r) {
      Pair acc = {0.0, 0.0};
      for (int i = 0; i < N; ++i) {
        const Pair xi = {x[i], x[i]};
        acc += *reinterpret_cast<const Pair*>(a + i * N + 2 * r) * xi;
      }
      for (Eigen::Index j = 0; j < nu; ++j) {
        const Pair uj = {u[j], u[j]};
        acc += *reinterpret_cast<const Pair*>(b + j * N + 2 * r) * uj;
      }
      y[2 * r] = acc[0];
      y[2 * r + 1] = acc[1];
    }
    if constexpr (2 * kPairs < N) {
      double sum = 0.0;
      for (int i = 0; i < N; ++i) sum += a[i * N + N - 1] * x[i];
      for (Eigen::Index j = 0; j < nu; ++j) sum += b[j * N + N - 1] * u[j];
      y[N - 1] = sum;
    }
  } else {
    for (Eigen::Index r = 0; r < n; ++r) {
      double sum = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) sum += a[i * n + r] * x[i];
      for (Eigen::Index j = 0; j < nu; ++j) sum += b[j * n + r] * u[j];
      y[r] = sum;
    }
  }
}

// C = A B for a square n x n A and B n x cols: sizes up to 10 run on fixed-size kernels (the
// state recursions of every pass over the data), larger ones on gemm.
inline void squareTimes(Eigen::Index n, const double* a, const double* b, double* c,
                        Eigen::Index cols) {
  switch (n) {
    case 1:
      return squareTimesFixed<1>(a, b, c, cols);
    case 2:
      return squareTimesFixed<2>(a, b, c, cols);
    case 3:
      return squareTimesFixed<3>(a, b, c, cols);
    case 4:
      return squareTimesFixed<4>(a, b, c, cols);
    case 5:
      return squareTimesFixed<5>(a, b, c, cols);
    case 6:
      return squareTimesFixed<6>(a, b, c, cols);
    case 7:
      return squareTimesFixed<7>(a, b, c, cols);
    case 8:
      return squareTimesFixed<8>(a, b, c, cols);
    case 9:
      return squareTimesFixed<9>(a, b, c, cols);
    case 10:
      return squareTimesFixed<10>(a, b, c, cols);
    default:
      return gemm(n, n, cols, a, b, c);
  }
}

// f(std::integral_constant<int, N>{}) with N = n for 1 <= n <= 10 and N = 0 (a run-time size)
// otherwise: the per-sample passes over the data take their state dimension as a compile-time
// constant where they can (their small loops unrolled; the same operations in the same order).
template <class F>
decltype(auto) withFixedOrder(Eigen::Index n, F&& f) {
  switch (n) {
    case 1: return f(std::integral_constant<int, 1>{});
    case 2: return f(std::integral_constant<int, 2>{});
    case 3: return f(std::integral_constant<int, 3>{});
    case 4: return f(std::integral_constant<int, 4>{});
    case 5: return f(std::integral_constant<int, 5>{});
    case 6: return f(std::integral_constant<int, 6>{});
    case 7: return f(std::integral_constant<int, 7>{});
    case 8: return f(std::integral_constant<int, 8>{});
    case 9: return f(std::integral_constant<int, 9>{});
    case 10: return f(std::integral_constant<int, 10>{});
    default: return f(std::integral_constant<int, 0>{});
  }
}
// C = A B as squareTimes, for N = n fixed at compile time (N = 0: n at run time).
template <int N>
void squareTimesOf(Eigen::Index n, const double* a, const double* b, double* c,
                   Eigen::Index cols) {
  if constexpr (N > 0) {
    squareTimesFixed<N>(a, b, c, cols);
  } else {
    squareTimes(n, a, b, c, cols);
  }
}
// C = A B as squareTimesOf, then column first + j of C += s[j] drive for j < cols - first (the
// same two roundings, in one sweep where N allows).
template <int N>
void squareTimesDrivenOf(Eigen::Index n, const double* a, const double* b, double* c,
                         Eigen::Index cols, Eigen::Index first, const double* drive,
                         const double* s) {
  if constexpr (N > 0 && N != 9 && N <= 10) {
    for (Eigen::Index j = 0; j < cols; ++j)
      productColumn<N>(a, b + j * N, c + j * N, j < first ? nullptr : drive,
                       j < first ? 0.0 : s[j - first]);
  } else {
    squareTimesOf<N>(n, a, b, c, cols);
    for (Eigen::Index j = first; j < cols; ++j) {
      double* out = c + j * n;
      for (Eigen::Index i = 0; i < n; ++i) out[i] += drive[i] * s[j - first];
    }
  }
}

// The triangular factor R of a tall matrix given row block by row block: memory stays
// (cols + block) x cols however many rows are added (Golub & Van Loan, sec. 5.2 updating).
class IncrementalQr {
 public:
  explicit IncrementalQr(Eigen::Index cols) : cols_(cols), r_(Eigen::MatrixXd::Zero(0, cols)) {}
  void add(const Eigen::Ref<const Eigen::MatrixXd>& rows) {
    if (rows.rows() == 0) return;
    stacked_.resize(r_.rows() + rows.rows(), cols_);
    stacked_.topRows(r_.rows()) = r_;
    stacked_.bottomRows(rows.rows()) = rows;
    Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(stacked_);
    const Eigen::Index k = std::min(stacked_.rows(), cols_);
    r_ = stacked_.topRows(k).triangularView<Eigen::Upper>();
  }
  // Upper-triangular, rows = min(rows added, cols).
  const Eigen::MatrixXd& r() const { return r_; }

 private:
  Eigen::Index cols_;
  Eigen::MatrixXd r_;
  Eigen::MatrixXd stacked_;
};

// Linear least squares from an accumulated [Phi | y] factor: returns theta and the residual
// sum of squares. Rank-deficient columns get the minimum-norm solution.
inline Eigen::VectorXd solveAccumulated(const Eigen::MatrixXd& r_full, double* rss) {
  const Eigen::Index p = r_full.cols() - 1;
  Eigen::MatrixXd r = Eigen::MatrixXd::Zero(p + 1, p + 1);
  r.topRows(std::min(r_full.rows(), p + 1)) = r_full.topRows(std::min(r_full.rows(), p + 1));
  if (rss != nullptr) *rss = r(p, p) * r(p, p);
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(r.topLeftCorner(p, p));
  cod.setThreshold(1e-12);
  return cod.solve(r.topRightCorner(p, 1));
}

}  // namespace motorlab::ident::internal
