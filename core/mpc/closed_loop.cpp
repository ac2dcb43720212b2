#include "core/mpc/closed_loop.hpp"

#include <cmath>
#include <memory>

#include "core/estimate/sensorless.hpp"

namespace motorlab::mpc {

Status simulateClosedLoop(const model::StateSpaceXd& design, const HostMpc::Config& config,
                          const signal::ReferenceSpec<double>& reference,
                          const ClosedLoopOptions& options, ClosedLoopTrace& trace) {
  if (const Status s = signal::validate(reference); !s.ok()) return s;
  if (!(options.duration > 0) || !std::isfinite(options.duration)) return Status::fail(ErrorCode::kInvalidArgument, "closed loop: duration must be finite and > 0");
  if (design.nx() > HostMpc::kMaxNx || design.ny() > HostMpc::kMaxNy || design.nu() > HostMpc::kMaxNu) return Status::fail(ErrorCode::kExceedsCapacity, "closed loop: the model exceeds the host MPC's maxima");
  const model::StateSpaceXd& plant = options.plant.A.size() == 0 ? design : options.plant;
  if (const Status s = model::validate(plant); !s.ok()) return s;
  if (plant.nu() != design.nu() || plant.ny() != design.ny() || plant.ts != design.ts) return Status::fail(ErrorCode::kDimensionMismatch, "closed loop: plant and design model differ in nu, ny or Ts");
  if (options.input_offset.size() != 0 &&
      (options.input_offset.size() != design.nu() || !options.input_offset.allFinite()))
    return Status::fail(ErrorCode::kDimensionMismatch,
                        "closed loop: input_offset must have nu finite entries");
  const Eigen::VectorXd u0 =
      options.input_offset.size() == 0 ? Eigen::VectorXd::Zero(design.nu()) : options.input_offset;

  // HostMpc is large (bounded storage); keep it off the stack.
  auto mpc = std::make_unique<HostMpc>();
  HostMpc::Model m;
  m.A = design.A; m.B = design.B; m.C = design.C; m.D = design.D; m.ts = design.ts;
  if (const Status s = mpc->setup(m, config); !s.ok()) return s;
  estimate::SensorlessEstimator<double, HostMpc::kMaxNx, HostMpc::kMaxNu, HostMpc::kMaxNy> est;
  if (const Status s = est.setup(m); !s.ok()) return s;

  const double ts = design.ts;
  const auto steps = static_cast<std::size_t>(std::lround(options.duration / ts));
  trace = ClosedLoopTrace{};
  Eigen::VectorXd x = Eigen::VectorXd::Zero(plant.nx());
  HostMpc::OutputVector r(design.ny());
  HostMpc::PredVector rs(mpc->np() * design.ny());
  HostMpc::Result res;
  for (std::size_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * ts;
    const Eigen::VectorXd y = plant.C * x;  // what the encoder would see
    r.setZero();
    r[0] = signal::referenceAt(reference, t);
    Status s;
    if (options.preview) {
      rs.setZero();
      for (int i = 0; i < mpc->np(); ++i) rs[i * design.ny()] = signal::referenceAt(reference, t + (i + 1) * ts);
      s = mpc->stepPreview(est.delta(), est.output(), rs, res);
    } else {
      s = mpc->step(est.delta(), est.output(), r, res);
    }
    if (!s.ok()) return s;
    trace.t.push_back(t);
    trace.reference.push_back(r[0]);
    trace.position.push_back(y[0]);
    trace.speed.push_back(design.ny() > 1 ? y[1] : 0.0);
    trace.u.push_back(res.u[0]);
    trace.solveIterations.push_back(res.iterations);
    trace.status.push_back(static_cast<int>(res.status));
    if (res.status == SolveStatus::kIterationCap) ++trace.cappedSteps;
    // Apply u(k): the plant and the estimator both advance on u - u0.
    const Eigen::VectorXd applied =
        Eigen::Map<const Eigen::VectorXd>(res.u.data(), res.u.size()) - u0;
    x = plant.A * x + plant.B * applied;
    HostMpc::InputVector ue(applied.size());
    for (Eigen::Index j = 0; j < applied.size(); ++j) ue[j] = applied[j];
    if (const Status e = est.propagate(ue); !e.ok()) return e;
  }
  return Status::success();
}

}  // namespace motorlab::mpc
