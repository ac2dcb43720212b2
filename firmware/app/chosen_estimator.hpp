// The estimator beside the paper's that SET_ESTIMATOR chose: Kalman (encoder), friction or
// current. One runs at a time, so the three share one storage (the device has 32 KiB of RAM and
// each holds a copy of the model): a union whose member is built in place when chosen and
// destroyed when another is. No heap, no RTTI, no exceptions.
#pragma once

#include <memory>
#include <new>

#include "core/common/status.hpp"
#include "core/estimate/current.hpp"
#include "core/estimate/friction.hpp"
#include "core/estimate/kalman.hpp"
#include "core/mpc/mpc.hpp"
#include "core/protocol/core_config.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::firmware {

class ChosenEstimator {
 public:
  static constexpr int kNx = mpc::DeviceMpc::kMaxNx;
  static constexpr int kNu = mpc::DeviceMpc::kMaxNu;
  static constexpr int kNy = mpc::DeviceMpc::kMaxNy;
  using Model = mpc::DeviceMpc::Model;
  using Kalman = estimate::KalmanEstimator<float, kNx, kNu, kNy>;
  using Friction = estimate::FrictionEstimator<float, kNx, kNu, kNy>;
  using Current = estimate::CurrentEstimator<float, kNx, kNu, kNy>;

  ChosenEstimator() {}
  ~ChosenEstimator() { clear(); }
  ChosenEstimator(const ChosenEstimator&) = delete;
  ChosenEstimator& operator=(const ChosenEstimator&) = delete;

  // The kind built and set up; kSensorless when none is (the paper's estimator runs).
  protocol::EstimatorKind kind() const { return kind_; }

  // Builds and sets up the estimator of m's kind on the model (the slow part: a Riccati solve).
  // The one before is gone whatever the outcome: on failure none is left, and the caller
  // configures again the choice that was in force (accepted before, so it succeeds).
  Status configure(const Model& model, const protocol::SetEstimator& m) {
    clear();
    Status s = Status::success();
    switch (m.kind) {
      case protocol::EstimatorKind::kKalman:
        s = (new (&storage_.kalman) Kalman())
                ->setup(model, protocol::kalmanConfigFrom<float, kNy>(m));
        break;
      case protocol::EstimatorKind::kFriction:
        s = (new (&storage_.friction) Friction())
                ->setup(model, protocol::frictionModelFrom<float>(m));
        break;
      case protocol::EstimatorKind::kCurrent:
        s = (new (&storage_.current) Current())
                ->setup(model, protocol::currentConfigFrom<float, kNy>(m));
        break;
      default:
        return s;
    }
    kind_ = m.kind;
    if (!s.ok()) clear();
    return s;
  }

  // Back to rest at x = 0: the start of a run.
  void restart() {
    switch (kind_) {
      case protocol::EstimatorKind::kKalman:
        storage_.kalman.reset();
        break;
      case protocol::EstimatorKind::kFriction:
        storage_.friction.reset();
        break;
      case protocol::EstimatorKind::kCurrent:
        storage_.current.restart();
        break;
      default:
        break;
    }
  }

  // The time update with the applied duty.
  Status propagate(const Kalman::InputVector& u) {
    switch (kind_) {
      case protocol::EstimatorKind::kKalman:
        return storage_.kalman.propagate(u);
      case protocol::EstimatorKind::kFriction:
        return storage_.friction.propagate(u);
      case protocol::EstimatorKind::kCurrent:
        return storage_.current.propagate(u);
      default:
        return Status::success();
    }
  }

  // The estimate for the MPC (valid unless kind() is kSensorless).
  const Kalman::OutputVector& output() const {
    switch (kind_) {
      case protocol::EstimatorKind::kFriction:
        return storage_.friction.output();
      case protocol::EstimatorKind::kCurrent:
        return storage_.current.output();
      default:
        return storage_.kalman.output();
    }
  }
  const Kalman::StateVector& delta() const {
    switch (kind_) {
      case protocol::EstimatorKind::kFriction:
        return storage_.friction.delta();
      case protocol::EstimatorKind::kCurrent:
        return storage_.current.delta();
      default:
        return storage_.kalman.delta();
    }
  }
  // The direction of motion it believes (+1, -1; 0 at rest): friction and current only.
  int direction() const {
    switch (kind_) {
      case protocol::EstimatorKind::kFriction:
        return storage_.friction.direction();
      case protocol::EstimatorKind::kCurrent:
        return storage_.current.direction();
      default:
        return 0;
    }
  }

  // The built estimator of that kind (only when kind() says so).
  Kalman& kalman() { return storage_.kalman; }
  Current& current() { return storage_.current; }
  const Current& current() const { return storage_.current; }

 private:
  void clear() {
    switch (kind_) {
      case protocol::EstimatorKind::kKalman:
        std::destroy_at(&storage_.kalman);
        break;
      case protocol::EstimatorKind::kFriction:
        std::destroy_at(&storage_.friction);
        break;
      case protocol::EstimatorKind::kCurrent:
        std::destroy_at(&storage_.current);
        break;
      default:
        break;
    }
    kind_ = protocol::EstimatorKind::kSensorless;
  }

  union Storage {
    Storage() {}
    ~Storage() {}
    Kalman kalman;
    Friction friction;
    Current current;
  } storage_;
  protocol::EstimatorKind kind_ = protocol::EstimatorKind::kSensorless;
};

}  // namespace motorlab::firmware
