// Encoder-corrected steady-state Kalman filter, for comparison with the sensorless estimator.
// The first nm outputs of the model are measured (position first: the encoder). Process noise is
// an input disturbance plus a small state term: Qn = var_u B B' + var_x I; measurement noise
// Rn = diag(var_y). The gain comes from the discrete Riccati equation solved by fixed-point
// iteration of the a-priori covariance in setup(); step work is two matrix-vector products.
//
// Per control period k:  correct(y_meas(k)) -> delta()/output() -> MPC u(k) -> propagate(u(k)).
#pragma once

#include <cmath>

#include "core/common/status.hpp"
#include "core/model/cholesky.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::estimate {

template <typename Scalar, int MaxNy>
struct KalmanConfig {
  int measuredOutputs = 1;                 // the first nm outputs are measured
  Scalar inputNoiseVariance = Scalar(1);   // [duty %^2]
  Scalar stateNoiseVariance = Scalar(1e-8);
  // Per measured output [unit^2]. Empty: an encoder's quantisation, (2 pi 0.13 / 2000)^2 / 12.
  model::BoundedVector<Scalar, MaxNy> measurementNoiseVariance;
  int maxIterations = 20000;
  Scalar tolerance = Scalar(1e-9);
};

template <typename Scalar, int MaxNx, int MaxNu, int MaxNy>
class KalmanEstimator {
 public:
  using Model = model::StateSpace<Scalar, MaxNx, MaxNu, MaxNy>;
  using Config = KalmanConfig<Scalar, MaxNy>;
  using StateVector = typename Model::StateVector;
  using InputVector = typename Model::InputVector;
  using OutputVector = typename Model::OutputVector;
  using Gain = model::BoundedMatrix<Scalar, MaxNx, MaxNy>;

  Status setup(const Model& discrete, const Config& config,
               const StateVector& x0 = StateVector()) {
    if (const Status s = model::validate(discrete); !s.ok()) return s;
    if (!discrete.isDiscrete()) return Status::fail(ErrorCode::kInvalidArgument, "kalman: the model must be discrete (Ts > 0)");
    const int n = discrete.nx();
    const int nm = config.measuredOutputs;
    if (nm < 1 || nm > discrete.ny()) return Status::fail(ErrorCode::kInvalidArgument, "kalman: measuredOutputs must be within 1..ny");
    if (!(config.inputNoiseVariance >= Scalar(0)) || !std::isfinite(config.inputNoiseVariance)) return Status::fail(ErrorCode::kInvalidArgument, "kalman: inputNoiseVariance must be finite and >= 0");
    if (!(config.stateNoiseVariance >= Scalar(0)) || !std::isfinite(config.stateNoiseVariance)) return Status::fail(ErrorCode::kInvalidArgument, "kalman: stateNoiseVariance must be finite and >= 0");
    model::BoundedVector<Scalar, MaxNy> rn = config.measurementNoiseVariance;
    if (rn.size() == 0) {
      const Scalar q = Scalar(2.0 * 3.14159265358979 * 0.13 / 2000.0);
      rn.setConstant(nm, q * q / Scalar(12));
    }
    if (rn.size() != nm) return Status::fail(ErrorCode::kDimensionMismatch, "kalman: measurementNoiseVariance must have measuredOutputs entries");
    if (!rn.allFinite() || !(rn.array() > Scalar(0)).all()) return Status::fail(ErrorCode::kInvalidArgument, "kalman: measurementNoiseVariance entries must be finite and > 0");
    if (x0.size() != 0 && x0.size() != n) return Status::fail(ErrorCode::kDimensionMismatch, "kalman: x0 must have nx entries");

    const auto& a = discrete.A;
    const auto cm = discrete.C.topRows(nm);
    Covariance qn(n, n);
    qn.noalias() = discrete.B.lazyProduct(discrete.B.transpose());
    qn *= config.inputNoiseVariance;
    qn.diagonal().array() += config.stateNoiseVariance;
    Covariance p = qn;
    Covariance next(n, n);
    Gain k(n, nm);
    bool converged = false;
    for (int it = 0; it < config.maxIterations && !converged; ++it) {
      // Innovation covariance S = Cm P Cm' + Rn and filter gain K = P Cm' S^-1.
      const model::BoundedMatrix<Scalar, MaxNx, MaxNy> pct = p.lazyProduct(cm.transpose());
      model::BoundedMatrix<Scalar, MaxNy, MaxNy> s = cm.lazyProduct(pct);
      s.diagonal() += rn;
      // K' = S^-1 (P Cm')' by Cholesky: S is SPD, and this never allocates.
      if (!model::choleskyInPlace(s)) return Status::fail(ErrorCode::kSingular, "kalman: the innovation covariance is not positive definite");
      model::BoundedMatrix<Scalar, MaxNy, MaxNx> kt = pct.transpose();
      model::choleskySolveInPlace(s, kt);
      k = kt.transpose();
      // P+ = A (P - K Cm P) A' + Qn
      Covariance post = p;
      post.noalias() -= k.lazyProduct(pct.transpose());
      next.noalias() = a.lazyProduct(post).lazyProduct(a.transpose());
      next += qn;
      next = (next + next.transpose()).eval() * Scalar(0.5);
      if (!next.allFinite()) return Status::fail(ErrorCode::kNoConvergence, "kalman: the Riccati iteration diverged (is the measured output observable?)");
      const Scalar change = (next - p).cwiseAbs().maxCoeff();
      converged = change <= config.tolerance * std::max(Scalar(1e-30), next.cwiseAbs().maxCoeff());
      p = next;
    }
    if (!converged) return Status::fail(ErrorCode::kNoConvergence, "kalman: the Riccati iteration did not converge within maxIterations");

    model_ = discrete;
    config_ = config;
    config_.measurementNoiseVariance = rn;
    gain_ = k;
    covariance_ = p;
    xPrior_ = x0.size() == 0 ? StateVector(StateVector::Zero(n)) : x0;
    x_ = xPrior_;
    xPrevPost_ = x_;
    dx_.setZero(n);
    innovation_.setZero(nm);
    y_.resize(discrete.ny());
    y_.noalias() = model_.C.lazyProduct(x_);
    ready_ = true;
    return Status::success();
  }

  // Starts again from rest (x = 0) with the gain of the last setup(): no Riccati iteration, so
  // it is cheap enough for the start of every run on the device.
  void restart() {
    if (!ready_) return;
    xPrior_.setZero(model_.nx());
    x_ = xPrior_;
    xPrevPost_ = x_;
    dx_.setZero(model_.nx());
    innovation_.setZero(config_.measuredOutputs);
    y_.noalias() = model_.C.lazyProduct(x_);
  }

  // Measurement update with the measured outputs (nm values, e.g. encoder position [m]).
  Status correct(const OutputVector& measured) {
    if (!ready_) return Status::fail(ErrorCode::kNotSetUp, "kalman: correct() before setup()");
    const int nm = config_.measuredOutputs;
    if (measured.size() != nm) return Status::fail(ErrorCode::kDimensionMismatch, "kalman: measured must have measuredOutputs entries");
    if (!measured.allFinite()) return Status::fail(ErrorCode::kNotFinite, "kalman: measurement has a NaN or inf entry");
    innovation_ = measured;
    innovation_.noalias() -= model_.C.topRows(nm).lazyProduct(xPrior_);
    xPrevPost_ = x_;
    x_ = xPrior_;
    x_.noalias() += gain_.lazyProduct(innovation_);
    dx_ = x_ - xPrevPost_;
    y_.noalias() = model_.C.lazyProduct(x_);
    return Status::success();
  }

  // Time update with the applied input: x(k+1|k) = A x(k|k) + B u(k).
  Status propagate(const InputVector& u) {
    if (!ready_) return Status::fail(ErrorCode::kNotSetUp, "kalman: propagate() before setup()");
    if (u.size() != model_.nu()) return Status::fail(ErrorCode::kDimensionMismatch, "kalman: u must have nu entries");
    if (!u.allFinite()) return Status::fail(ErrorCode::kNotFinite, "kalman: u has a NaN or inf entry");
    xPrior_.noalias() = model_.A.lazyProduct(x_);
    xPrior_.noalias() += model_.B.lazyProduct(u);
    return Status::success();
  }

  const StateVector& state() const { return x_; }      // x(k|k)
  const StateVector& delta() const { return dx_; }     // x(k|k) - x(k-1|k-1)
  const OutputVector& output() const { return y_; }    // C x(k|k)
  const OutputVector& innovation() const { return innovation_; }
  const Gain& gain() const { return gain_; }
  // Steady-state a-priori error covariance P (the Riccati solution) [output units^2].
  const model::BoundedMatrix<Scalar, MaxNx, MaxNx>& covariance() const { return covariance_; }
  bool isSetUp() const { return ready_; }

 private:
  using Covariance = model::BoundedMatrix<Scalar, MaxNx, MaxNx>;
  Model model_{};
  Config config_{};
  Gain gain_;
  Covariance covariance_;
  StateVector x_, xPrior_, xPrevPost_, dx_;
  OutputVector y_, innovation_;
  bool ready_ = false;
};

}  // namespace motorlab::estimate
