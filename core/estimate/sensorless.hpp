// The paper's sensorless estimator: the identified discrete model, driven by the input that was
// actually applied, is the estimate of position and speed. Nothing is measured; the encoder only
// judges the estimate. It supplies the MPC's augmented state [dx(k); y(k)].
//
// Per control period k:  read delta()/output()  ->  MPC computes u(k)  ->  propagate(u(k)).
#pragma once

#include "core/common/status.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::estimate {

template <typename Scalar, int MaxNx, int MaxNu, int MaxNy>
class SensorlessEstimator {
 public:
  using Model = model::StateSpace<Scalar, MaxNx, MaxNu, MaxNy>;
  using StateVector = typename Model::StateVector;
  using InputVector = typename Model::InputVector;
  using OutputVector = typename Model::OutputVector;

  // Takes the discrete model and starts from x0 (zero when empty). On failure nothing changes.
  Status setup(const Model& discrete, const StateVector& x0 = StateVector()) {
    if (const Status s = model::validate(discrete); !s.ok()) return s;
    if (!discrete.isDiscrete()) return Status::fail(ErrorCode::kInvalidArgument, "estimator: the model must be discrete (Ts > 0)");
    if (x0.size() != 0 && x0.size() != discrete.nx()) return Status::fail(ErrorCode::kDimensionMismatch, "estimator: x0 must have nx entries");
    if (x0.size() != 0 && !x0.allFinite()) return Status::fail(ErrorCode::kNotFinite, "estimator: x0 has a NaN or inf entry");
    model_ = discrete;
    if (x0.size() == 0) {
      x_.setZero(discrete.nx());
    } else {
      x_ = x0;
    }
    xPrev_ = x_;
    dx_.setZero(discrete.nx());
    next_.setZero(discrete.nx());
    y_.resize(discrete.ny());
    y_.noalias() = model_.C.lazyProduct(x_);
    ready_ = true;
    return Status::success();
  }

  // Advances the model by one sample with the applied input u(k): x(k+1) = Ad x(k) + Bd u(k).
  Status propagate(const InputVector& u) {
    if (!ready_) return Status::fail(ErrorCode::kNotSetUp, "estimator: propagate() before setup()");
    if (u.size() != model_.nu()) return Status::fail(ErrorCode::kDimensionMismatch, "estimator: u must have nu entries");
    if (!u.allFinite()) return Status::fail(ErrorCode::kNotFinite, "estimator: u has a NaN or inf entry");
    next_.noalias() = model_.A.lazyProduct(x_);
    next_.noalias() += model_.B.lazyProduct(u);
    xPrev_ = x_;
    x_ = next_;
    dx_ = x_ - xPrev_;
    // y(k) = C x(k); D is zero for a strictly proper identified model and is ignored here.
    y_.noalias() = model_.C.lazyProduct(x_);
    return Status::success();
  }

  const StateVector& state() const { return x_; }
  const StateVector& delta() const { return dx_; }     // x(k) - x(k-1)
  const OutputVector& output() const { return y_; }    // estimated [position; speed]
  const Model& model() const { return model_; }
  bool isSetUp() const { return ready_; }

 private:
  Model model_{};
  StateVector x_, xPrev_, dx_, next_;
  OutputVector y_;
  bool ready_ = false;
};

}  // namespace motorlab::estimate
