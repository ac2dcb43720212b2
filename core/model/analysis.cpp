#include "core/model/analysis.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <unsupported/Eigen/MatrixFunctions>
#include <cmath>

namespace motorlab::model {

Eigen::VectorXcd poles(const StateSpaceXd& m) {
  Eigen::EigenSolver<Eigen::MatrixXd> solver(m.A, /*computeEigenvectors=*/false);
  return solver.eigenvalues();
}

bool isStable(const StateSpaceXd& m) {
  const Eigen::VectorXcd p = poles(m);
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    if (m.isDiscrete() ? !(std::abs(p[i]) < 1.0) : !(p[i].real() < 0.0)) return false;
  }
  return true;
}

Status dcGain(const StateSpaceXd& m, Eigen::MatrixXd& gain) {
  if (const Status s = validate(m); !s.ok()) return s;
  const Eigen::Index n = m.nx();
  const Eigen::MatrixXd a = m.isDiscrete() ? Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n) - m.A)
                                           : Eigen::MatrixXd(-m.A);
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(a);
  // Relative threshold: a pole within ~1e-12 of the integrator counts as one.
  if (lu.rank() < n) return Status::fail(ErrorCode::kSingular, "dcGain: the model has an integrator (pole at s = 0 / z = 1)");
  gain = m.D + m.C * lu.solve(m.B);
  return Status::success();
}

Status d2cZoh(const StateSpaceXd& discrete, StateSpaceXd& continuous) {
  if (const Status s = validate(discrete); !s.ok()) return s;
  if (!discrete.isDiscrete()) return Status::fail(ErrorCode::kInvalidArgument, "d2c: the model is not discrete (Ts = 0)");
  const Eigen::VectorXcd z = poles(discrete);
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (std::abs(z[i].imag()) <= 1e-12 * std::max(1.0, std::abs(z[i])) && z[i].real() <= 0.0) {
      return Status::fail(ErrorCode::kUnsupported,
                          "d2c: a z-pole on the negative real axis or at 0 has no continuous "
                          "equivalent under ZOH");
    }
  }
  const Eigen::Index n = discrete.nx();
  const Eigen::Index m = discrete.nu();
  Eigen::MatrixXd block = Eigen::MatrixXd::Identity(n + m, n + m);
  block.topLeftCorner(n, n) = discrete.A;
  block.topRightCorner(n, m) = discrete.B;
  const Eigen::MatrixXd log = block.log() / discrete.ts;
  if (!log.allFinite()) return Status::fail(ErrorCode::kNotFinite, "d2c: the matrix logarithm did not converge");
  continuous.A = log.topLeftCorner(n, n);
  continuous.B = log.topRightCorner(n, m);
  continuous.C = discrete.C;
  continuous.D = discrete.D;
  continuous.ts = 0.0;
  return Status::success();
}

Status simulate(const StateSpaceXd& discrete, const Eigen::MatrixXd& u, const Eigen::VectorXd& x0,
                Eigen::MatrixXd& y, Eigen::VectorXd* x_end) {
  if (const Status s = validate(discrete); !s.ok()) return s;
  if (!discrete.isDiscrete()) return Status::fail(ErrorCode::kInvalidArgument, "simulate: the model must be discrete");
  if (u.rows() != discrete.nu()) return Status::fail(ErrorCode::kDimensionMismatch, "simulate: u must have nu rows");
  if (x0.size() != discrete.nx()) return Status::fail(ErrorCode::kDimensionMismatch, "simulate: x0 must have nx entries");
  y.resize(discrete.ny(), u.cols());
  Eigen::VectorXd x = x0;
  Eigen::VectorXd next(x.size());
  for (Eigen::Index k = 0; k < u.cols(); ++k) {
    y.col(k).noalias() = discrete.C * x + discrete.D * u.col(k);
    next.noalias() = discrete.A * x + discrete.B * u.col(k);
    x.swap(next);
  }
  if (x_end != nullptr) *x_end = x;
  return Status::success();
}

}  // namespace motorlab::model
