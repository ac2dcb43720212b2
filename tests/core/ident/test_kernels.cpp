// The per-sample kernels of core/ident/internal.hpp against the library products whose rounding
// they keep (the passes over the data must give the same models to the last bit).
#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "core/ident/internal.hpp"

namespace motorlab::ident {
namespace {

// check(std::integral_constant<int, N>) for each N of the sequence, in order.
template <int... N, typename Check>
void forSizes(std::integer_sequence<int, N...>, Check check) {
  (check(std::integral_constant<int, N>{}), ...);
}
constexpr std::integer_sequence<int, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10> kUpTo10;

template <int N>
void expectLibraryRounding(std::mt19937& gen) {
  std::normal_distribution<double> normal;
  constexpr Eigen::Index kCols = 2000;
  Eigen::Matrix<double, N, N> a;
  Eigen::Matrix<double, N, Eigen::Dynamic> b(N, kCols), ours(N, kCols);
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(gen);
  // Magnitudes over six decades, so that the order of the sums shows in the last bits.
  for (Eigen::Index i = 0; i < b.size(); ++i) b.data()[i] = normal(gen) * std::exp(3 * normal(gen));
  internal::squareTimes(N, a.data(), b.data(), ours.data(), kCols);
  Eigen::Index differ = 0;
  for (Eigen::Index j = 0; j < kCols; ++j) {
    const Eigen::Matrix<double, N, 1> library = a * b.col(j);
    differ += (library.array() != ours.col(j).array()).count();
  }
  EXPECT_EQ(differ, 0) << "N = " << N;
}

TEST(IdentKernels, SquareTimesRoundsAsTheLibrarysFixedSizeProduct) {
  std::mt19937 gen(13);
  forSizes(kUpTo10, [&](auto n) { expectLibraryRounding<decltype(n)::value>(gen); });
}

// squareTimesDrivenOf against the product then the drive added column by column.
template <int N>
void expectDrivenAsTwoSteps(std::mt19937& gen) {
  std::normal_distribution<double> normal;
  constexpr Eigen::Index kCols = 3, kFirst = 1;  // an undriven column, then two driven ones
  Eigen::Matrix<double, N, N> a;
  Eigen::Matrix<double, N, kCols> b, ours, twoSteps;
  Eigen::Matrix<double, N, 1> drive;
  Eigen::Vector2d s;
  for (int trial = 0; trial < 500; ++trial) {
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(gen);
    for (Eigen::Index i = 0; i < b.size(); ++i)
      b.data()[i] = normal(gen) * std::exp(3 * normal(gen));
    for (Eigen::Index i = 0; i < N; ++i) drive[i] = normal(gen);
    s << normal(gen) * 1e3, normal(gen) * 1e-3;
    internal::squareTimesDrivenOf<N>(N, a.data(), b.data(), ours.data(), kCols, kFirst,
                                     drive.data(), s.data());
    internal::squareTimes(N, a.data(), b.data(), twoSteps.data(), kCols);
    for (Eigen::Index j = kFirst; j < kCols; ++j)
      for (Eigen::Index i = 0; i < N; ++i) twoSteps(i, j) += drive[i] * s[j - kFirst];
    ASSERT_EQ(ours, twoSteps) << "N = " << N;
  }
  // The run-time size (N = 0) takes the same two steps.
  Eigen::Matrix<double, N, kCols> runtime;
  internal::squareTimesDrivenOf<0>(N, a.data(), b.data(), runtime.data(), kCols, kFirst,
                                   drive.data(), s.data());
  EXPECT_EQ(runtime, ours) << "N = " << N;
}

TEST(IdentKernels, TheDrivenProductRoundsAsTheProductThenTheDrive) {
  std::mt19937 gen(7);
  forSizes(kUpTo10, [&](auto n) { expectDrivenAsTwoSteps<decltype(n)::value>(gen); });
}

// stateStepOf against y = A x + B u summed element by element from zero, A's columns then B's.
template <int N>
void expectStateStepInOrder(std::mt19937& gen) {
  std::normal_distribution<double> normal;
  constexpr Eigen::Index kInputs = 2;
  Eigen::Matrix<double, N, N> a;
  Eigen::Matrix<double, N, kInputs> b;
  Eigen::Matrix<double, N, 1> x, ours, runtime, inOrder;
  Eigen::Matrix<double, kInputs, 1> u;
  for (int trial = 0; trial < 500; ++trial) {
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(gen);
    for (Eigen::Index i = 0; i < b.size(); ++i) b.data()[i] = normal(gen);
    for (Eigen::Index i = 0; i < N; ++i) x[i] = normal(gen) * std::exp(3 * normal(gen));
    u << normal(gen) * 1e3, normal(gen);
    internal::stateStepOf<N>(N, a.data(), x.data(), b.data(), u.data(), kInputs, ours.data());
    internal::stateStepOf<0>(N, a.data(), x.data(), b.data(), u.data(), kInputs, runtime.data());
    for (Eigen::Index r = 0; r < N; ++r) {
      double sum = 0.0;
      for (Eigen::Index i = 0; i < N; ++i) sum += a(r, i) * x[i];
      for (Eigen::Index j = 0; j < kInputs; ++j) sum += b(r, j) * u[j];
      inOrder[r] = sum;
    }
    ASSERT_EQ(ours, inOrder) << "N = " << N;
    ASSERT_EQ(runtime, inOrder) << "N = " << N;
  }
}

TEST(IdentKernels, TheStateStepSumsInOrder) {
  std::mt19937 gen(11);
  forSizes(std::integer_sequence<int, 1, 2, 3, 4, 5, 6, 7>{},
           [&](auto n) { expectStateStepInOrder<decltype(n)::value>(gen); });
}

TEST(IdentKernels, SquareTimesMayWriteOverItsInput) {
  Eigen::Matrix3d a;
  a << 1, 2, 3, 4, 5, 6, 7, 8, 10;
  Eigen::Vector3d x(1.0, -2.0, 0.5);
  const Eigen::Vector3d expected(1.0 * 1 - 2.0 * 2 + 0.5 * 3, 4.0 - 10.0 + 3.0, 7.0 - 16.0 + 5.0);
  internal::squareTimes(3, a.data(), x.data(), x.data(), 1);
  EXPECT_EQ(x, expected);
}

}  // namespace
}  // namespace motorlab::ident
