// The friction-aware sensorless estimator: the identified linear model driven by the duty minus
// the friction it implies, with the wheel sticking when friction wins. Nothing is measured; it
// supplies the MPC's augmented state [dx(k); y(k)] like the paper's estimator.
//
// Why the input side: with L small, i = (V − Ke ω)/R, and the mechanics
//   J dω/dt = Kt i − b ω − τc sgn ω − τload
// become J dω/dt = (Kt/R)(V − R (τc sgn ω + τload)/Kt) − (Kt Ke/R + b) ω: Coulomb friction and a
// constant load are an offset on the applied voltage that depends on the direction of motion.
// In duty units, with the driver's dead band dz(u) (0 for |u| below it, u outside):
//   moving forward   u_eff = dz(u) − levelPositive      (levelPositive = c (τc + τload))
//   moving backward  u_eff = dz(u) − levelNegative      (levelNegative = c (τload − τc))
//   at rest          stays at rest while levelNegative ≤ dz(u) ≤ levelPositive, else breaks away
// with c = 100 R / (Kt Vsupply). The linear model identified on u_eff (core/ident/friction.hpp)
// is then friction-free, and this estimator replays the nonlinearity in front of it.
//
// Sticking: when the model's speed would reverse inside a period, the wheel has stopped; unless
// the drive breaks away the other way it rests at the position it reached, and the state becomes
// the model's rest state there: x = w p with (A − I) w = 0 and C_position w = 1 (the position
// integrator's eigenvector, found at setup by least squares). At rest the state does not move.
//
// Per control period k:  read delta()/output()  ->  MPC computes u(k)  ->  propagate(u(k)).
#pragma once

#include <cmath>

#include "core/common/status.hpp"
#include "core/model/cholesky.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::estimate {

// Friction and dead band on the input side of a model, in the input's unit (duty %).
template <typename Scalar>
struct FrictionModel {
  Scalar deadBand = Scalar(0);       // |u| below this drives nothing (the bridge brakes), >= 0
  Scalar levelPositive = Scalar(0);  // input lost to friction while moving forward
  Scalar levelNegative = Scalar(0);  // ... while moving backward (usually < 0); <= levelPositive

  // The drive the bridge applies for a commanded input: the dead band removed.
  Scalar drive(Scalar u) const { return std::fabs(u) < deadBand ? Scalar(0) : u; }
  // The friction level of a direction of motion (+1 forward, -1 backward).
  Scalar level(int direction) const { return direction > 0 ? levelPositive : levelNegative; }
  // Friction feed-forward: the duty that drives a planned input u with the friction of the
  // direction of motion (+1, -1; 0 at rest) added, so the wheel sees u as the friction-free
  // model does. At rest the direction is the planned drive's once it exceeds a tenth of the
  // larger of the dead band and that direction's level: a near-zero u at the target, whose sign
  // noise flips, never becomes a ±level drive (chatter on a level identified a little high).
  // The gate was the whole dead band: a planned 2 % then broke away with 2 % to spare, and at
  // every step's target the wheel hunted 1-3 cm. The caller clamps the result to the duty
  // limits.
  Scalar compensate(Scalar u, int direction) const {
    int d = direction;
    if (d == 0) {
      const int planned = u > Scalar(0) ? 1 : -1;
      const Scalar gate = Scalar(0.1) * std::fmax(deadBand, std::fabs(level(planned)));
      d = std::fabs(u) <= gate ? 0 : planned;
    }
    return d == 0 ? u : u + level(d);
  }
};

template <typename Scalar>
[[nodiscard]] Status validate(const FrictionModel<Scalar>& f) {
  if (!std::isfinite(f.deadBand) || !std::isfinite(f.levelPositive) ||
      !std::isfinite(f.levelNegative))
    return Status::fail(ErrorCode::kNotFinite,
                        "friction: deadBand, levelPositive and levelNegative must be finite");
  if (f.deadBand < Scalar(0))
    return Status::fail(ErrorCode::kInvalidArgument, "friction: deadBand must be >= 0");
  if (f.levelNegative > f.levelPositive)
    return Status::fail(ErrorCode::kInvalidArgument,
                        "friction: levelNegative must not exceed levelPositive");
  return Status::success();
}

template <typename Scalar, int MaxNx, int MaxNu, int MaxNy>
class FrictionEstimator {
 public:
  using Model = model::StateSpace<Scalar, MaxNx, MaxNu, MaxNy>;
  using StateVector = typename Model::StateVector;
  using InputVector = typename Model::InputVector;
  using OutputVector = typename Model::OutputVector;
  using Friction = FrictionModel<Scalar>;

  // Takes the discrete model identified on the effective input (one input; output 0 the
  // position; output 1, if there is one, the speed, else the speed is the position's change
  // per sample) and the friction in front of it. Starts at rest at position 0. On failure
  // nothing changes.
  Status setup(const Model& discrete, const Friction& friction) {
    if (const Status s = model::validate(discrete); !s.ok()) return s;
    if (!discrete.isDiscrete())
      return Status::fail(ErrorCode::kInvalidArgument,
                          "friction estimator: the model must be discrete (Ts > 0)");
    if (discrete.nu() != 1)
      return Status::fail(ErrorCode::kDimensionMismatch,
                          "friction estimator: the model must have one input (the duty)");
    if (const Status s = validate(friction); !s.ok()) return s;
    StateVector rest;
    if (const Status s = restDirection(discrete, rest); !s.ok()) return s;
    model_ = discrete;
    friction_ = friction;
    rest_ = rest;
    reset();
    ready_ = true;
    return Status::success();
  }

  // Back to rest, at position 0 by default (the start of a run).
  void reset(Scalar position = Scalar(0)) {
    const int n = model_.nx();
    x_ = rest_ * position;
    xPrev_ = x_;
    dx_.setZero(n);
    trial_.setZero(n);
    y_.resize(model_.ny());
    y_.noalias() = model_.C.lazyProduct(x_);
    stuck_ = true;
    direction_ = 0;
    effectiveInput_ = Scalar(0);
  }

  // Restarts from a state x0 (a model state: moving if its speed is not zero). For simulations
  // from an estimated initial state; a run starts from reset().
  Status start(const StateVector& x0) {
    if (!ready_)
      return Status::fail(ErrorCode::kNotSetUp, "friction estimator: start() before setup()");
    if (x0.size() != model_.nx() || !x0.allFinite())
      return Status::fail(ErrorCode::kDimensionMismatch,
                          "friction estimator: x0 must have nx finite entries");
    x_ = x0;
    xPrev_ = x_;
    dx_.setZero(model_.nx());
    y_.noalias() = model_.C.lazyProduct(x_);
    trial_.noalias() = model_.A.lazyProduct(x_);
    const Scalar v = speedOf(trial_);
    direction_ = v > Scalar(0) ? 1 : (v < Scalar(0) ? -1 : 0);
    stuck_ = direction_ == 0;
    effectiveInput_ = Scalar(0);
    return Status::success();
  }

  // Advances one sample with the applied input u(k).
  Status propagate(const InputVector& u) {
    if (!ready_)
      return Status::fail(ErrorCode::kNotSetUp, "friction estimator: propagate() before setup()");
    if (u.size() != 1)
      return Status::fail(ErrorCode::kDimensionMismatch,
                          "friction estimator: u must have one entry");
    if (!u.allFinite())
      return Status::fail(ErrorCode::kNotFinite, "friction estimator: u has a NaN or inf entry");
    const Scalar d = friction_.drive(u[0]);
    xPrev_ = x_;
    if (stuck_) {
      const int breakaway =
          d > friction_.levelPositive ? 1 : (d < friction_.levelNegative ? -1 : 0);
      if (breakaway == 0) {
        effectiveInput_ = Scalar(0);  // static friction balances the drive: nothing moves
      } else {
        advance(d, breakaway);
        x_ = trial_;
        stuck_ = false;
        direction_ = breakaway;
      }
    } else {
      advance(d, direction_);
      if (Scalar(direction_) * speedOf(trial_) > Scalar(0)) {
        x_ = trial_;
      } else if (direction_ > 0 ? d < friction_.levelNegative : d > friction_.levelPositive) {
        // Stopped and driven beyond breakaway the other way: it reverses.
        direction_ = -direction_;
        advance(d, direction_);
        x_ = trial_;
      } else {
        // Stopped: it rests where it got to (no further than where it was heading).
        const Scalar p0 = positionOf(x_);
        const Scalar travel = positionOf(trial_) - p0;
        const Scalar p = Scalar(direction_) * travel > Scalar(0) ? p0 + travel : p0;
        x_ = rest_ * p;
        stuck_ = true;
        direction_ = 0;
        effectiveInput_ = Scalar(0);
      }
    }
    dx_ = x_ - xPrev_;
    y_.noalias() = model_.C.lazyProduct(x_);
    return Status::success();
  }

  const StateVector& state() const { return x_; }
  const StateVector& delta() const { return dx_; }   // x(k) - x(k-1)
  const OutputVector& output() const { return y_; }  // estimated [position; speed]
  const Model& model() const { return model_; }
  const Friction& friction() const { return friction_; }
  bool stuck() const { return stuck_; }
  int direction() const { return direction_; }                // +1 forward, -1 backward, 0 at rest
  Scalar effectiveInput() const { return effectiveInput_; }   // u_eff of the last sample
  const StateVector& restDirection() const { return rest_; }  // w: the rest state at p = 1
  bool isSetUp() const { return ready_; }

 private:
  // trial_ = A x + B (d − level(direction)).
  void advance(Scalar d, int direction) {
    effectiveInput_ = d - friction_.level(direction);
    trial_.noalias() = model_.A.lazyProduct(x_);
    trial_.noalias() += model_.B.col(0) * effectiveInput_;
  }

  Scalar positionOf(const StateVector& x) const { return model_.C.row(0).dot(x); }
  // Speed of a candidate next state: the speed output, or the position's change per sample.
  Scalar speedOf(const StateVector& next) const {
    if (model_.ny() > 1) return model_.C.row(1).dot(next);
    return (positionOf(next) - positionOf(x_)) / model_.ts;
  }

  // w minimising |(A − I) w|² + (C_position w − 1)²: exact for an integrator (an eigenvalue at
  // z = 1 seen by the position), by the normal equations and the tree's Cholesky (no heap).
  static Status restDirection(const Model& m, StateVector& w) {
    const int n = m.nx();
    model::BoundedMatrix<Scalar, MaxNx, MaxNx> shifted = m.A;
    shifted.diagonal().array() -= Scalar(1);
    model::BoundedMatrix<Scalar, MaxNx, MaxNx> normal(n, n);
    normal.noalias() = shifted.transpose().lazyProduct(shifted);
    normal.noalias() += m.C.row(0).transpose().lazyProduct(m.C.row(0));
    model::BoundedMatrix<Scalar, MaxNx, 1> rhs = m.C.row(0).transpose();
    if (!model::choleskyInPlace(normal))
      return Status::fail(
          ErrorCode::kSingular,
          "friction estimator: the model's rest state is not unique (is the position observable?)");
    model::choleskySolveInPlace(normal, rhs);
    w = rhs;
    // |(A − I) w| by coefficients, lazily (no temporary).
    const Scalar residual = shifted.lazyProduct(w).cwiseAbs().maxCoeff();
    const Scalar scale = w.cwiseAbs().maxCoeff();
    const Scalar p = m.C.row(0).dot(w);
    if (!w.allFinite() || !(std::fabs(p - Scalar(1)) < Scalar(1e-2)) ||
        !(residual <= Scalar(1e-3) * scale)) {
      return Status::fail(
          ErrorCode::kInvalidArgument,
          "friction estimator: the model has no position integrator (no eigenvalue at z = 1)");
    }
    return Status::success();
  }

  Model model_{};
  Friction friction_{};
  StateVector x_, xPrev_, dx_, trial_, rest_;
  OutputVector y_;
  bool stuck_ = true;
  int direction_ = 0;
  Scalar effectiveInput_ = Scalar(0);
  bool ready_ = false;
};

}  // namespace motorlab::estimate
