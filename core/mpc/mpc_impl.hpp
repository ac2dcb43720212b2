// Member definitions of Mpc. Included only where a configuration is instantiated
// (core/mpc/instantiate.cpp and tests that need their own maxima), so the Eigen-heavy code is
// compiled once and not in every file that uses an MPC.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/model/cholesky.hpp"
#include "core/mpc/hildreth.hpp"
#include "core/mpc/mpc.hpp"

namespace motorlab::mpc {

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
void Mpc<S, NX, NU, NY, NP, NC, NOS>::reset() {
  if (nu_ > 0) uPrev_.setZero(nu_);
  lambda_.setZero(m_.rows());
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
Status Mpc<S, NX, NU, NY, NP, NC, NOS>::validateConfig(const Model& plant, Config& c) const {
  using motorlab::ErrorCode;
  if (const Status s = model::validate(plant); !s.ok()) return s;
  if (!plant.isDiscrete()) return Status::fail(ErrorCode::kInvalidArgument, "mpc: the plant model must be discrete (Ts > 0)");
  if (c.np < 1) return Status::fail(ErrorCode::kInvalidArgument, "mpc: Np must be >= 1");
  if (c.nc < 1) return Status::fail(ErrorCode::kInvalidArgument, "mpc: Nc must be >= 1");
  if (c.np > NP) return Status::fail(ErrorCode::kExceedsCapacity, "mpc: Np exceeds the compile-time maximum");
  if (c.nc > NC) return Status::fail(ErrorCode::kExceedsCapacity, "mpc: Nc exceeds the compile-time maximum");
  if (c.nc > c.np) return Status::fail(ErrorCode::kInvalidArgument, "mpc: Nc must not exceed Np");
  if (!std::isfinite(c.inputWeight) || !(c.inputWeight > S(0))) return Status::fail(ErrorCode::kInvalidArgument, "mpc: R (weight on du) must be finite and > 0");
  if (c.maxIterations < 1) return Status::fail(ErrorCode::kInvalidArgument, "mpc: maxIterations must be >= 1");
  if (!std::isfinite(c.tolerance) || !(c.tolerance > S(0))) return Status::fail(ErrorCode::kInvalidArgument, "mpc: tolerance must be finite and > 0");
  if (c.outputConstraintSteps < 0 || c.outputConstraintSteps > c.np) return Status::fail(ErrorCode::kInvalidArgument, "mpc: outputConstraintSteps must be within 0..Np");
  if (c.outputConstraintSteps > NOS) return Status::fail(ErrorCode::kExceedsCapacity, "mpc: outputConstraintSteps exceeds the compile-time maximum");
  {
    // Predictions grow like ||Ad^Np||: refuse a model so unstable over the horizon that F and
    // H would overflow, before any member is touched.
    model::BoundedMatrix<S, NX, NX> power = plant.A;
    model::BoundedMatrix<S, NX, NX> next(plant.nx(), plant.nx());
    const S limit = std::sqrt(std::numeric_limits<S>::max()) * S(1e-3);
    for (int i = 1; i < c.np; ++i) {
      next.noalias() = power.lazyProduct(plant.A);
      power = next;
      if (!(power.cwiseAbs().maxCoeff() < limit)) return Status::fail(ErrorCode::kNotFinite, "mpc: the model grows without bound over Np (predictions overflow)");
    }
  }

  const int nu = plant.nu();
  const int ny = plant.ny();
  constexpr S kInf = Config::kInf;
  // Defaults for what was left empty.
  if (c.outputWeight.size() == 0) {
    c.outputWeight.setZero(ny);
    c.outputWeight[0] = S(1);
  }
  if (c.uMin.size() == 0) c.uMin.setConstant(nu, S(-100));
  if (c.uMax.size() == 0) c.uMax.setConstant(nu, S(100));
  if (c.duMin.size() == 0) c.duMin.setConstant(nu, -kInf);
  if (c.duMax.size() == 0) c.duMax.setConstant(nu, kInf);
  if (c.yMin.size() == 0) c.yMin.setConstant(ny, -kInf);
  if (c.yMax.size() == 0) c.yMax.setConstant(ny, kInf);

  if (c.outputWeight.size() != ny) return Status::fail(ErrorCode::kDimensionMismatch, "mpc: outputWeight must have ny entries");
  if (c.uMin.size() != nu || c.uMax.size() != nu) return Status::fail(ErrorCode::kDimensionMismatch, "mpc: uMin/uMax must have nu entries");
  if (c.duMin.size() != nu || c.duMax.size() != nu) return Status::fail(ErrorCode::kDimensionMismatch, "mpc: duMin/duMax must have nu entries");
  if (c.yMin.size() != ny || c.yMax.size() != ny) return Status::fail(ErrorCode::kDimensionMismatch, "mpc: yMin/yMax must have ny entries");
  if (!c.outputWeight.allFinite()) return Status::fail(ErrorCode::kNotFinite, "mpc: outputWeight has a NaN or inf entry");
  if ((c.outputWeight.array() < S(0)).any()) return Status::fail(ErrorCode::kInvalidArgument, "mpc: outputWeight entries must be >= 0");
  if (!(c.outputWeight.array() > S(0)).any()) return Status::fail(ErrorCode::kInvalidArgument, "mpc: at least one outputWeight must be > 0");
  // Bounds may be +-inf but never NaN; a lower bound above its upper bound is infeasible.
  const auto hasNaN = [](const auto& v) { return v.array().isNaN().any(); };
  if (hasNaN(c.uMin) || hasNaN(c.uMax)) return Status::fail(ErrorCode::kNotFinite, "mpc: uMin/uMax has a NaN entry");
  if (hasNaN(c.duMin) || hasNaN(c.duMax)) return Status::fail(ErrorCode::kNotFinite, "mpc: duMin/duMax has a NaN entry");
  if (hasNaN(c.yMin) || hasNaN(c.yMax)) return Status::fail(ErrorCode::kNotFinite, "mpc: yMin/yMax has a NaN entry");
  if ((c.uMin.array() > c.uMax.array()).any()) return Status::fail(ErrorCode::kInfeasibleBounds, "mpc: uMin is above uMax");
  if ((c.duMin.array() > c.duMax.array()).any()) return Status::fail(ErrorCode::kInfeasibleBounds, "mpc: duMin is above duMax");
  // du = 0 must be admissible, or the input could never settle.
  if ((c.duMin.array() > S(0)).any() || (c.duMax.array() < S(0)).any()) return Status::fail(ErrorCode::kInfeasibleBounds, "mpc: duMin..duMax must include 0");
  if ((c.yMin.array() > c.yMax.array()).any()) return Status::fail(ErrorCode::kInfeasibleBounds, "mpc: yMin is above yMax");
  return Status::success();
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
void Mpc<S, NX, NU, NY, NP, NC, NOS>::buildPredictionMatrices(const Model& p, const Config& c) {
  const int nx = p.nx(), nu = p.nu(), ny = p.ny();
  const int n = nx + ny;
  aa_.setZero(n, n);
  aa_.topLeftCorner(nx, nx) = p.A;
  aa_.bottomLeftCorner(ny, nx).noalias() = p.C.lazyProduct(p.A);
  aa_.bottomRightCorner(ny, ny).setIdentity();
  ba_.resize(n, nu);
  ba_.topRows(nx) = p.B;
  ba_.bottomRows(ny).noalias() = p.C.lazyProduct(p.B);

  // F: block i is Ca Aa^(i+1), i.e. the bottom ny rows of Aa^(i+1) since Ca = [0 I].
  f_.resize(c.np * ny, n);
  model::BoundedMatrix<S, kMaxAug, kMaxAug> power = aa_;
  model::BoundedMatrix<S, kMaxAug, kMaxAug> next(n, n);
  for (int i = 0; i < c.np; ++i) {
    f_.middleRows(i * ny, ny) = power.bottomRows(ny);
    next.noalias() = power.lazyProduct(aa_);
    power = next;
  }
  // Phi: block (i, j) = Ca Aa^(i-j) Ba for i >= j, built from the Markov parameters.
  phi_.setZero(c.np * ny, c.nc * nu);
  model::BoundedMatrix<S, kMaxAug, NU> v = ba_;
  model::BoundedMatrix<S, kMaxAug, NU> vNext(n, nu);
  for (int k = 0; k < c.np; ++k) {
    for (int j = 0; j < c.nc && j + k < c.np; ++j) {
      phi_.block((j + k) * ny, j * nu, ny, nu) = v.bottomRows(ny);
    }
    vNext.noalias() = aa_.lazyProduct(v);
    v = vNext;
  }
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
void Mpc<S, NX, NU, NY, NP, NC, NOS>::buildConstraints(const Config& c) {
  const int moves = c.nc * nu_;
  const int n = nx_ + ny_;
  int rows = 0;
  // Counts the rows first so the matrices are sized once.
  for (int a = 0; a < nu_; ++a) {
    rows += (std::isfinite(c.uMax[a]) ? c.nc : 0) + (std::isfinite(c.uMin[a]) ? c.nc : 0);
    rows += (std::isfinite(c.duMax[a]) ? c.nc : 0) + (std::isfinite(c.duMin[a]) ? c.nc : 0);
  }
  for (int o = 0; o < ny_; ++o) {
    rows += (std::isfinite(c.yMax[o]) ? c.outputConstraintSteps : 0) +
            (std::isfinite(c.yMin[o]) ? c.outputConstraintSteps : 0);
  }
  m_.setZero(rows, moves);
  fRows_.setZero(rows, n);
  int r = 0;
  const auto addRow = [&](RowKind kind, int index, int step) {
    rows_[r] = RowInfo{kind, static_cast<std::uint8_t>(index), static_cast<std::uint8_t>(step)};
    return r++;
  };
  for (int a = 0; a < nu_; ++a) {
    for (int j = 0; j < c.nc; ++j) {
      // u(k+j) = u(k-1) + sum_{l<=j} du(k+l)
      if (std::isfinite(c.uMax[a])) {
        const int row = addRow(RowKind::kUMax, a, j);
        for (int l = 0; l <= j; ++l) m_(row, l * nu_ + a) = S(1);
      }
      if (std::isfinite(c.uMin[a])) {
        const int row = addRow(RowKind::kUMin, a, j);
        for (int l = 0; l <= j; ++l) m_(row, l * nu_ + a) = S(-1);
      }
      if (std::isfinite(c.duMax[a])) m_(addRow(RowKind::kDuMax, a, j), j * nu_ + a) = S(1);
      if (std::isfinite(c.duMin[a])) m_(addRow(RowKind::kDuMin, a, j), j * nu_ + a) = S(-1);
    }
  }
  for (int q = 0; q < c.outputConstraintSteps; ++q) {
    // Evenly spread over the horizon, always including its last step.
    const int step = ((q + 1) * c.np + c.outputConstraintSteps - 1) / c.outputConstraintSteps - 1;
    for (int o = 0; o < ny_; ++o) {
      const int predRow = step * ny_ + o;
      if (std::isfinite(c.yMax[o])) {
        const int row = addRow(RowKind::kYMax, o, step);
        m_.row(row) = phi_.row(predRow);
        fRows_.row(row) = f_.row(predRow);
      }
      if (std::isfinite(c.yMin[o])) {
        const int row = addRow(RowKind::kYMin, o, step);
        m_.row(row) = -phi_.row(predRow);
        fRows_.row(row) = -f_.row(predRow);
      }
    }
  }
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
Status Mpc<S, NX, NU, NY, NP, NC, NOS>::setup(const Model& plant, const Config& requested) {
  Config c = requested;
  if (const Status s = validateConfig(plant, c); !s.ok()) return s;

  // validateConfig() has checked everything that can fail, so from here on the members are
  // overwritten and the running controller is replaced only by a complete new one.
  const bool sameInputs = setUp_ && nu_ == plant.nu();
  nx_ = plant.nx();
  nu_ = plant.nu();
  ny_ = plant.ny();
  buildPredictionMatrices(plant, c);

  // H = Phi' Qbar Phi + R I with Qbar = diag(outputWeight) repeated Np times; R > 0 makes it
  // positive definite, and the growth check bounded its entries.
  const int moves = c.nc * nu_;
  const int pred = c.np * ny_;
  model::BoundedMatrix<S, kMaxMoves, kMaxPred> phiTQ(moves, pred);
  for (int i = 0; i < pred; ++i) phiTQ.col(i) = phi_.row(i).transpose() * c.outputWeight[i % ny_];
  h_.resize(moves, moves);
  h_.noalias() = phiTQ.lazyProduct(phi_);
  h_.diagonal().array() += c.inputWeight;
  model::BoundedMatrix<S, kMaxMoves, kMaxMoves> factor = h_;
  if (!model::choleskyInPlace(factor)) {
    setUp_ = false;  // unreachable with R > 0 and bounded entries; never step on a broken H
    return Status::fail(ErrorCode::kSingular, "mpc: H = Phi'QPhi + R is not positive definite");
  }
  kFull_ = phiTQ;
  model::choleskySolveInPlace(factor, kFull_);
  kx_.resize(moves, nx_ + ny_);
  kx_.noalias() = kFull_.lazyProduct(f_);
  kr_.setZero(moves, ny_);
  for (int i = 0; i < pred; ++i) kr_.col(i % ny_) += kFull_.col(i);

  buildConstraints(c);
  g_ = m_.transpose() * S(0.5);
  model::choleskySolveInPlace(factor, g_);
  p_.resize(m_.rows(), m_.rows());
  p_.noalias() = m_.lazyProduct(g_);

  config_ = c;
  // Bumpless retune: the applied input carries over, so the next du starts from it.
  if (!sameInputs) uPrev_.setZero(nu_);
  lambda_.setZero(m_.rows());
  xa_.setZero(nx_ + ny_);
  dU_.setZero(moves);
  dUFree_.setZero(moves);
  gamma_.setZero(m_.rows());
  d_.setZero(m_.rows());
  setUp_ = true;
  return Status::success();
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
void Mpc<S, NX, NU, NY, NP, NC, NOS>::fillConstraintBounds() {
  const Config& c = config_;
  for (Eigen::Index r = 0; r < m_.rows(); ++r) {
    const RowInfo& info = rows_[r];
    switch (info.kind) {
      case RowKind::kUMax: gamma_[r] = c.uMax[info.input] - uPrev_[info.input]; break;
      case RowKind::kUMin: gamma_[r] = -c.uMin[info.input] + uPrev_[info.input]; break;
      case RowKind::kDuMax: gamma_[r] = c.duMax[info.input]; break;
      case RowKind::kDuMin: gamma_[r] = -c.duMin[info.input]; break;
      // fRows_ carries the sign of its row: -y <= -yMin becomes -F xa - Phi dU <= -yMin.
      case RowKind::kYMax: gamma_[r] = c.yMax[info.input] - fRows_.row(r).dot(xa_); break;
      case RowKind::kYMin: gamma_[r] = -c.yMin[info.input] - fRows_.row(r).dot(xa_); break;
    }
  }
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
Status Mpc<S, NX, NU, NY, NP, NC, NOS>::solve(Result& result) {
  const Eigen::Index m = m_.rows();
  result.status = SolveStatus::kUnconstrainedOptimal;
  result.iterations = 0;
  result.activeConstraints = 0;
  result.violation = S(0);
  dU_ = dUFree_;
  if (m > 0) {
    fillConstraintBounds();
    d_.noalias() = gamma_ - m_.lazyProduct(dUFree_);
    if (d_.minCoeff() < S(0)) {
      // Warm start from the last step's multipliers (any l >= 0 is a valid start).
      const HildrethOutcome h = hildreth<kMaxMoves>(p_, d_, lambda_, config_.maxIterations, config_.tolerance);
      result.iterations = h.iterations;
      result.status = h.converged ? SolveStatus::kConverged : SolveStatus::kIterationCap;
      dU_.noalias() -= g_.lazyProduct(lambda_);
      for (Eigen::Index i = 0; i < m; ++i) result.activeConstraints += lambda_[i] > S(0) ? 1 : 0;
      S worst = S(0);
      for (Eigen::Index r = 0; r < m; ++r) worst = std::max(worst, m_.row(r).dot(dU_) - gamma_[r]);
      result.violation = worst;
    } else {
      lambda_.setZero();
    }
  }
  // Receding horizon: apply the first move. The clamp only removes what an iteration cap left
  // over; the solver has already respected the limits to its tolerance.
  result.u.resize(nu_);
  result.du.resize(nu_);
  for (int a = 0; a < nu_; ++a) {
    const S u = std::clamp(uPrev_[a] + dU_[a], config_.uMin[a], config_.uMax[a]);
    result.du[a] = u - uPrev_[a];
    result.u[a] = u;
    uPrev_[a] = u;
  }
  return Status::success();
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
Status Mpc<S, NX, NU, NY, NP, NC, NOS>::step(const StateVector& dx, const OutputVector& y,
                                             const OutputVector& reference, Result& result) {
  if (!setUp_) return Status::fail(ErrorCode::kNotSetUp, "mpc: step() before a successful setup()");
  if (dx.size() != nx_ || y.size() != ny_ || reference.size() != ny_) return Status::fail(ErrorCode::kDimensionMismatch, "mpc: dx, y and reference must have nx, ny and ny entries");
  if (!dx.allFinite() || !y.allFinite() || !reference.allFinite()) return Status::fail(ErrorCode::kNotFinite, "mpc: dx, y or reference has a NaN or inf entry");
  xa_.head(nx_) = dx;
  xa_.tail(ny_) = y;
  dUFree_.noalias() = kr_.lazyProduct(reference);
  dUFree_.noalias() -= kx_.lazyProduct(xa_);
  return solve(result);
}

template <typename S, int NX, int NU, int NY, int NP, int NC, int NOS>
Status Mpc<S, NX, NU, NY, NP, NC, NOS>::stepPreview(const StateVector& dx, const OutputVector& y,
                                                    const PredVector& trajectory, Result& result) {
  if (!setUp_) return Status::fail(ErrorCode::kNotSetUp, "mpc: step() before a successful setup()");
  if (dx.size() != nx_ || y.size() != ny_ || trajectory.size() != config_.np * ny_) return Status::fail(ErrorCode::kDimensionMismatch, "mpc: dx, y and trajectory must have nx, ny and Np*ny entries");
  if (!dx.allFinite() || !y.allFinite() || !trajectory.allFinite()) return Status::fail(ErrorCode::kNotFinite, "mpc: dx, y or trajectory has a NaN or inf entry");
  xa_.head(nx_) = dx;
  xa_.tail(ny_) = y;
  dUFree_.noalias() = kFull_.lazyProduct(trajectory);
  dUFree_.noalias() -= kx_.lazyProduct(xa_);
  return solve(result);
}

}  // namespace motorlab::mpc
