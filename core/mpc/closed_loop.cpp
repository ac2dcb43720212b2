#include "core/mpc/closed_loop.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>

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

Status unconstrainedLoopPoles(const model::StateSpaceXd& design, const HostMpc::Config& config,
                              Eigen::VectorXcd& poles) {
  if (const Status s = model::validate(design); !s.ok()) return s;
  if (design.nx() > HostMpc::kMaxNx || design.ny() > HostMpc::kMaxNy ||
      design.nu() > HostMpc::kMaxNu)
    return Status::fail(ErrorCode::kExceedsCapacity,
                        "closed loop: the model exceeds the host MPC's maxima");
  auto mpc = std::make_unique<HostMpc>();
  HostMpc::Model m;
  m.A = design.A; m.B = design.B; m.C = design.C; m.D = design.D; m.ts = design.ts;
  if (const Status s = mpc->setup(m, config); !s.ok()) return s;
  const Eigen::Index nx = design.nx(), ny = design.ny(), nu = design.nu(), na = nx + ny;
  Eigen::MatrixXd aa = Eigen::MatrixXd::Zero(na, na);
  aa.topLeftCorner(nx, nx) = design.A;
  aa.bottomLeftCorner(ny, nx) = design.C * design.A;
  aa.bottomRightCorner(ny, ny).setIdentity();
  Eigen::MatrixXd ba(na, nu);
  ba.topRows(nx) = design.B;
  ba.bottomRows(ny) = design.C * design.B;
  Eigen::MatrixXd kmpc(nu, na);
  for (Eigen::Index i = 0; i < nu; ++i)
    for (Eigen::Index j = 0; j < na; ++j) kmpc(i, j) = mpc->Kmpc()(i, j);
  const Eigen::EigenSolver<Eigen::MatrixXd> solver(aa - ba * kmpc, false);
  if (solver.info() != Eigen::Success)
    return Status::fail(ErrorCode::kNoConvergence,
                        "closed loop: the loop's eigenvalues did not converge");
  const Eigen::VectorXcd all = solver.eigenvalues();
  // Leave out the ny - nu poles nearest z = 1: the consistency modes above.
  std::vector<Eigen::Index> order(static_cast<std::size_t>(na));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return std::abs(all[a] - 1.0) < std::abs(all[b] - 1.0);
  });
  const Eigen::Index drop = std::max<Eigen::Index>(ny - nu, 0);
  poles.resize(na - drop);
  for (Eigen::Index i = drop; i < na; ++i) poles[i - drop] = all[order[static_cast<std::size_t>(i)]];
  return Status::success();
}

Status unconstrainedLoopRadius(const model::StateSpaceXd& design, const HostMpc::Config& config,
                               double& radius) {
  Eigen::VectorXcd poles;
  if (const Status s = unconstrainedLoopPoles(design, config, poles); !s.ok()) return s;
  radius = poles.size() == 0 ? 0.0 : poles.cwiseAbs().maxCoeff();
  return Status::success();
}

int shortestStableHorizon(const model::StateSpaceXd& design, HostMpc::Config config, int maxNp,
                          double* radius) {
  for (int np = std::max(config.nc, 1); np <= std::min(maxNp, HostMpc::kMaxNp); ++np) {
    config.np = np;
    double r = 0;
    if (unconstrainedLoopRadius(design, config, r).ok() && r < 1.0) {
      if (radius != nullptr) *radius = r;
      return np;
    }
  }
  return 0;
}

}  // namespace motorlab::mpc
