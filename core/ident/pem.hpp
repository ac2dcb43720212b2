// Prediction-error refinement of a continuous-time state-space model, the step MATLAB's ssest
// takes after its subspace start (L. Ljung, "System Identification: Theory for the User",
// 2nd ed., 1999, ch. 7 and 10):
//   dx/dt = A x + B u,  y = C x + D u,  discretised by ZOH at every evaluation,
//   x(k+1) = Ad x + Bd u + K (y - C x - D u)   (K = 0: simulation focus)
// minimising sum_k sum_o w_o e_o(k)^2 by Levenberg-Marquardt (Marquardt 1963) with a
// forward-difference Jacobian. The initial state is eliminated by linear least squares inside
// every residual evaluation (variable projection, Golub & Pereyra 1973), channels are scaled to
// unit variance and the states whitened before the search. Stability is never forced: a pole
// at s = 0 (an integrator) stays where the data put it, and `integrators = 1` pins it exactly.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>

#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/ident/subspace.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident {

enum class Focus { kSimulation, kPrediction };

enum class Structure {
  kFree,       // every entry of A, B, C (and D if estimated) free
  kKinematic,  // y[speed] = d/dt y[position]: C[pos] = e1', C[speed] = A[0,:], B[0,:] = 0, D = 0 on
               // both
};

struct PemProgress {
  int iteration = 0;
  double cost = 0;    // weighted mean square residual (scaled channels)
  double lambda = 0;  // Levenberg-Marquardt damping
};

struct PemOptions {
  Focus focus = Focus::kSimulation;
  Structure structure = Structure::kFree;
  int position_output = 0;  // for kKinematic
  int speed_output = 1;
  bool estimate_d = false;
  bool estimate_x0 = true;
  // Number of poles pinned at s = 0 (0 or 1): the one nearest 0 in the initial model becomes an
  // exact integrator (a zero column of A in a transformed basis) and stays one.
  int integrators = 0;
  // Per-output weights in 1/(output unit)^2; empty = 1 / variance of each output.
  Eigen::VectorXd output_weights;
  int max_iterations = 40;
  double tolerance = 1e-7;  // relative cost decrease that counts as converged
  // Called once per iteration; return false to cancel. May be empty.
  std::function<bool(const PemProgress&)> progress;
  // Polled during every residual evaluation; true cancels. May be null.
  const std::atomic<bool>* cancel = nullptr;
};

struct PemResult {
  model::StateSpaceXd continuous;  // ts = 0
  model::StateSpaceXd discrete;    // ZOH at the data's Ts
  Eigen::MatrixXd K;               // discrete predictor gain nx x ny (zero for simulation focus)
  Eigen::VectorXd x0;              // initial state of the estimation data
  double initial_cost = 0;
  double cost = 0;  // weighted mean square residual, scaled channels
  int iterations = 0;
  int evaluations = 0;
  bool converged = false;
};

// `initial` continuous or discrete (a discrete one is converted by d2c; a z-pole on the
// negative real axis is refused). u nu x N, y ny x N, ts [s].
Expected<PemResult> pemRefine(const model::StateSpaceXd& initial, const Eigen::MatrixXd& u,
                              const Eigen::MatrixXd& y, double ts, const PemOptions& options = {},
                              const Eigen::MatrixXd& initial_k = {});

}  // namespace motorlab::ident
