// Encoder-corrected steady-state Kalman filter, for comparison with the sensorless estimator.
// The first nm outputs of the model are measured (position first: the encoder). Process noise is
// an input disturbance plus a small state term: Qn = var_u B B' + var_x I; measurement noise
// Rn = diag(var_y). The gain comes from the discrete Riccati equation for the a-priori
// covariance, solved by Newton's method in setup(); step work is two matrix-vector products.
//
// Per control period k:  correct(y_meas(k)) -> delta()/output() -> MPC u(k) -> propagate(u(k)).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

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
  int maxIterations = 20000;  // Newton (or, until the gain stabilises, Riccati) steps: ~10 do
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

  // Cold: it runs once per SET_MODEL / SET_ESTIMATOR, so GCC builds it for size (the device's
  // flash), not speed.
  [[gnu::cold]] Status setup(const Model& discrete, const Config& config,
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

    const auto cm = discrete.C.topRows(nm);
    Covariance qn(n, n);
    qn.noalias() = discrete.B.lazyProduct(discrete.B.transpose());
    qn *= config.inputNoiseVariance;
    qn.diagonal().array() += config.stateNoiseVariance;
    // The a-priori covariance P solves P = A P A' + Qn - A P Cm' (Cm P Cm' + Rn)^-1 Cm P A' (the
    // filter DARE), by Newton's method (G. A. Hewer, IEEE TAC 16, 1971) from doublingStart():
    // for the gain K of P, if its closed loop M = A (I - K Cm) is stable, the next P solves the
    // Lyapunov equation P = M P M' + Qn + A K Rn K' A' (Smith's doubling: a sum of positive
    // terms, so P stays positive in float too); quadratically convergent near the solution.
    // Doubling alone lost float's precision on a model with two poles at z = 1, silently (gains
    // up to 32x off on random such models) or without converging. Until a gain stabilises,
    // steps of the Riccati recursion, the loop's stability tried at steps 0, 1, 2, 4, ... and
    // then every 64th.
    Covariance p(n, n), m(n, n), q(n, n), tmp(n, n);
    Gain k(n, nm), ak(n, nm), akr(n, nm);  // K, A K, A K Rn
    const auto gainOf = [&]() __attribute__((cold)) {
      const model::BoundedMatrix<Scalar, MaxNx, MaxNy> pct = p.lazyProduct(cm.transpose());
      model::BoundedMatrix<Scalar, MaxNy, MaxNy> sInn = cm.lazyProduct(pct);
      sInn.diagonal() += rn;  // the innovation covariance Cm P Cm' + Rn, SPD
      if (!model::choleskyInPlace(sInn)) return false;
      model::BoundedMatrix<Scalar, MaxNy, MaxNx> kt = pct.transpose();
      model::choleskySolveInPlace(sInn, kt);
      k = kt.transpose();
      ak.noalias() = discrete.A.lazyProduct(k);
      akr = ak;
      for (int j = 0; j < nm; ++j) akr.col(j) *= rn[j];
      m = discrete.A;
      m.noalias() -= ak.lazyProduct(cm);
      return true;
    };
    // The covariance of gain K: the Lyapunov solution in p, or (loop not stable, or not tried)
    // the Riccati recursion's step from p; true in the first case.
    const auto covarianceOf = [&](bool tryLoop) __attribute__((cold)) {
      Covariance driven = qn;  // Qn + A K Rn K' A'
      driven.noalias() += akr.lazyProduct(ak.transpose());
      q = driven;
      Covariance loop = m;
      if (tryLoop && lyapunovInPlace(loop, q, tmp)) {
        p = q;
        return true;
      }
      q = driven;  // the doubling used q
      tmp.noalias() = m.lazyProduct(p);
      q.noalias() += tmp.lazyProduct(m.transpose());
      p = (q + q.transpose()).eval() * Scalar(0.5);
      return false;
    };
    {
      Covariance gn(n, n);  // Cm' Rn^-1 Cm
      model::BoundedMatrix<Scalar, MaxNx, MaxNy> ct = cm.transpose();
      for (int j = 0; j < nm; ++j) ct.col(j) /= rn[j];
      gn.noalias() = ct.lazyProduct(cm);
      p = doublingStart(discrete, qn, gn);
    }
    bool stabilised = false, converged = false, atFloor = false;
    // Newton's steps shrink (quadratically near the solution) until rounding: one no smaller
    // than the last is Scalar's floor (float resolves a DARE with poles near z = 1 to ~3e-4
    // only), accepted within 1e-3 of P.
    const Scalar floorTolerance = std::max(config.tolerance, Scalar(1e-3));
    Scalar lastChange = std::numeric_limits<Scalar>::infinity();
    for (int it = 0; it < config.maxIterations && !converged && !atFloor; ++it) {
      if (!gainOf())
        return Status::fail(ErrorCode::kSingular,
                            "kalman: the innovation covariance is not positive definite");
      if (!stabilised) {
        const bool tryLoop = (it & (it - 1)) == 0 || it % 64 == 0;
        stabilised = covarianceOf(tryLoop);  // then p is Newton's start
        if (!p.allFinite()) break;
        continue;
      }
      const Covariance last = p;
      if (!covarianceOf(true)) {
        // In float a barely stabilising start can give a next gain that is not: back to the
        // recursion (covarianceOf took its step).
        stabilised = false;
        lastChange = std::numeric_limits<Scalar>::infinity();
        continue;
      }
      const Scalar change = (p - last).cwiseAbs().maxCoeff();
      const Scalar size = std::max(Scalar(1e-30), p.cwiseAbs().maxCoeff());
      converged = change <= config.tolerance * size;
      atFloor = change >= lastChange && change <= floorTolerance * size;
      lastChange = change;
    }
    if (!p.allFinite())
      return Status::fail(ErrorCode::kNoConvergence,
                          "kalman: the Riccati solution diverged (is the measured output "
                          "detectable?)");
    if (!converged && !atFloor)
      return Status::fail(ErrorCode::kNoConvergence,
                          "kalman: the Riccati solution did not converge within maxIterations "
                          "(is the measured output detectable?)");
    if (!gainOf())
      return Status::fail(ErrorCode::kSingular,
                          "kalman: the innovation covariance is not positive definite");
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

  // Restarts from x0 (zero when empty) with the gain of the last setup(): no Riccati solve, so
  // it is cheap enough for the start of every run on the device.
  void reset(const StateVector& x0 = StateVector()) {
    if (!ready_) return;
    const int n = model_.nx();
    xPrior_ = x0.size() == n ? x0 : StateVector(StateVector::Zero(n));
    x_ = xPrior_;
    xPrevPost_ = x_;
    dx_.setZero(n);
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

  // A period without a measurement (the sensor could not say): the model's prediction stands,
  // x(k|k) = x(k|k-1), and the gain stays the steady state's. Cold: rare, built for size.
  [[gnu::cold]] void withoutMeasurement() {
    if (!ready_) return;
    innovation_.setZero(config_.measuredOutputs);
    xPrevPost_ = x_;
    x_ = xPrior_;
    dx_ = x_ - xPrevPost_;
    y_.noalias() = model_.C.lazyProduct(x_);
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

  // Solves W X = B1 and W X = B2 in place by Gaussian elimination with partial pivoting (W is
  // overwritten; no heap). False if W is numerically singular.
  [[gnu::cold]] static bool luSolveInPlace(Covariance& w, Covariance& b1, Covariance& b2) {
    const Eigen::Index n = w.rows();
    for (Eigen::Index c = 0; c < n; ++c) {
      Eigen::Index pivot = c;
      for (Eigen::Index r = c + 1; r < n; ++r) {
        if (std::fabs(w(r, c)) > std::fabs(w(pivot, c))) pivot = r;
      }
      if (!(std::fabs(w(pivot, c)) > Scalar(0)) || !std::isfinite(w(pivot, c))) return false;
      if (pivot != c) {
        w.row(c).swap(w.row(pivot));
        b1.row(c).swap(b1.row(pivot));
        b2.row(c).swap(b2.row(pivot));
      }
      for (Eigen::Index r = c + 1; r < n; ++r) {
        const Scalar f = w(r, c) / w(c, c);
        if (f == Scalar(0)) continue;
        w.row(r).tail(n - c) -= f * w.row(c).tail(n - c);
        b1.row(r) -= f * b1.row(c);
        b2.row(r) -= f * b2.row(c);
      }
    }
    for (Eigen::Index r = n; r-- > 0;) {
      for (Eigen::Index j = r + 1; j < n; ++j) {
        b1.row(r) -= w(r, j) * b1.row(j);
        b2.row(r) -= w(r, j) * b2.row(j);
      }
      b1.row(r) /= w(r, r);
      b2.row(r) /= w(r, r);
    }
    return true;
  }
  // D = M D M' + Q by Smith's doubling, Q given in d, M overwritten: D_{j+1} = D_j + M_j D_j M_j',
  // M_{j+1} = M_j^2. False when M is not stable (its powers do not die out within 2^64 steps).
  [[gnu::cold]] static bool lyapunovInPlace(Covariance& m, Covariance& d, Covariance& tmp) {
    // Once |M_j| < sqrt(eps) / 10 the next term is below eps |D| / 100.
    const Scalar small = Scalar(0.1) * std::sqrt(std::numeric_limits<Scalar>::epsilon());
    for (int j = 0; j < 64; ++j) {
      tmp.noalias() = m.lazyProduct(d);
      d.noalias() += tmp.lazyProduct(m.transpose());
      d = (d + d.transpose()).eval() * Scalar(0.5);
      tmp.noalias() = m.lazyProduct(m);
      m = tmp;
      const Scalar size = m.cwiseAbs().maxCoeff();
      if (!(size < Scalar(1e10)) || !d.allFinite()) return false;
      if (size < small) return true;
    }
    return false;
  }
  // The start of Newton's method: structure-preserving doubling on the DARE (E. K.-W. Chu,
  // H.-Y. Fan, W.-W. Lin, Lin Alg Appl 396, 2005), with Ak = A', Gk = Cm' Rn^-1 Cm, Hk = Qn:
  //   W = I + Gk Hk,   Ak+1 = Ak W^-1 Ak,
  //   Gk+1 = Gk + Ak W^-1 Gk Ak',   Hk+1 = Hk + Ak' Hk W^-1 Ak,
  // Hk -> P quadratically (each step doubles the horizon), where the Riccati recursion takes
  // thousands of steps to a stabilising gain on a model with two poles near z = 1. In float
  // its W can grow ill-conditioned and the iterates wander: the one that changed least (of 40
  // steps at most) is returned, for Newton to finish; Qn if none.
  [[gnu::cold]] static Covariance doublingStart(const Model& discrete, const Covariance& qn,
                                                const Covariance& gn) {
    const int n = discrete.nx();
    Covariance ak = discrete.A.transpose(), gk = gn, hk = qn, best = qn;
    Covariance w(n, n), s1(n, n), s2(n, n), tmp(n, n), nextH(n, n);
    Scalar bestChange = std::numeric_limits<Scalar>::infinity();
    for (int it = 0; it < 40; ++it) {
      w.setIdentity();
      w.noalias() += gk.lazyProduct(hk);
      s1 = ak;  // W^-1 Ak
      tmp.noalias() = gk.lazyProduct(ak.transpose());
      s2 = tmp;  // W^-1 Gk Ak'
      if (!luSolveInPlace(w, s1, s2)) break;
      nextH = hk;
      tmp.noalias() = hk.lazyProduct(s1);
      nextH.noalias() += ak.transpose().lazyProduct(tmp);
      nextH = (nextH + nextH.transpose()).eval() * Scalar(0.5);
      gk.noalias() += ak.lazyProduct(s2);
      gk = (gk + gk.transpose()).eval() * Scalar(0.5);
      tmp.noalias() = ak.lazyProduct(s1);
      ak = tmp;
      if (!nextH.allFinite() || !gk.allFinite() || !ak.allFinite()) break;
      const Scalar change = (nextH - hk).cwiseAbs().maxCoeff();
      hk = nextH;
      if (change < bestChange) {
        bestChange = change;
        best = hk;
      }
      if (change <= std::numeric_limits<Scalar>::epsilon() * hk.cwiseAbs().maxCoeff()) break;
    }
    return best;
  }
  Model model_{};
  Config config_{};
  Gain gain_;
  Covariance covariance_;
  StateVector x_, xPrior_, xPrevPost_, dx_;
  OutputVector y_, innovation_;
  bool ready_ = false;
};

}  // namespace motorlab::estimate
