// Host-side closed-loop simulation of the MPC against a linear discrete plant, with the
// sensorless estimator (the model itself) or with perfect output feedback. Used by the demo,
// the design previews and the tests; the nonlinear rig lives in core/plant.
#pragma once

#include <vector>

#include "core/common/status.hpp"
#include "core/mpc/mpc.hpp"
#include "core/signal/reference.hpp"

namespace motorlab::mpc {

struct ClosedLoopOptions {
  double duration = 10.0;  // [s]
  bool preview = false;    // feed r(k+1..k+Np) instead of holding r(k)
  // The plant the controller acts on; empty A = the design model itself.
  model::StateSpaceXd plant;
  // The model's constant input offset u0 (ident::ModelFile::input_offset): the plant and the
  // sensorless estimator both act on u - u0, as the device applies it; empty = none. The
  // controller is offset-free by construction (Delta u form) and needs no change.
  Eigen::VectorXd input_offset;
};

struct ClosedLoopTrace {
  std::vector<double> t, reference, position, speed, u, solveIterations;
  std::vector<int> status;  // SolveStatus per step
  int cappedSteps = 0;
};

// The poles (z-plane) of the loop the receding-horizon law closes around its own design model
// while no constraint binds, with the state known exactly (as the sensorless estimator knows it
// on its model): xa(k+1) = (Aa - Ba Kmpc) xa(k) + Ba Ky r. The augmented state carries ny
// outputs for nu inputs, so ny - nu of its poles sit at z = 1 whatever the gains (the outputs'
// consistency with the state, which no input moves); those are left out, nx + nu poles remain.
// A pole on or outside the unit circle means the design is unstable on its own model; no
// estimator or constraint can be relied on to save it.
Status unconstrainedLoopPoles(const model::StateSpaceXd& discreteModel,
                              const HostMpc::Config& config, Eigen::VectorXcd& poles);

// The largest |z| of those poles.
Status unconstrainedLoopRadius(const model::StateSpaceXd& discreteModel,
                               const HostMpc::Config& config, double& radius);

// The shortest prediction horizon in [config.nc, maxNp] whose unconstrained loop is stable on
// the model, the rest of the configuration as given; 0 when none is. A stable horizon can
// still be slow: its radius tells.
int shortestStableHorizon(const model::StateSpaceXd& discreteModel, HostMpc::Config config,
                          int maxNp, double* radius = nullptr);

// Discrete design model, MPC settings, position reference: runs and records every sample.
Status simulateClosedLoop(const model::StateSpaceXd& discreteModel, const HostMpc::Config& config,
                          const signal::ReferenceSpec<double>& reference,
                          const ClosedLoopOptions& options, ClosedLoopTrace& trace);

}  // namespace motorlab::mpc
