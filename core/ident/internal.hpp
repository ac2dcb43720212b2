// Internal helpers shared by the ident .cpp files (not part of the public API).
#pragma once

#include <Eigen/Dense>

namespace motorlab::ident::internal {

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
