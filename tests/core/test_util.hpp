// Small helpers shared by the core tests.
#pragma once

#include <Eigen/Core>

namespace motorlab::test {

// A row-major golden array as an Eigen matrix.
inline Eigen::MatrixXd fromRowMajor(const double* data, int rows, int cols) {
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      data, rows, cols);
}

template <typename A, typename B>
double maxAbsDiff(const A& a, const B& b) {
  return (a.template cast<double>() - b.template cast<double>()).cwiseAbs().maxCoeff();
}

}  // namespace motorlab::test
