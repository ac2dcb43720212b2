// Prediction-error refinement of a state-space model, the step MATLAB's ssest takes after its
// subspace start (L. Ljung, "System Identification: Theory for the User", 2nd ed., 1999, ch. 7
// and 10):
//   x(k+1) = Ad x + Bd (u - u0) + K (y - C x - D (u - u0)),  y = C x + D (u - u0)
// (K = 0: simulation focus), minimising sum_k sum_o w_o e_o(k)^2 by Levenberg-Marquardt
// (Marquardt 1963). The search runs on the ZOH-discrete form at the data's Ts, which is one to
// one with the continuous model (a z-pole on the negative real axis, which has no continuous
// equivalent, is never accepted), and returns the continuous model.
//
// - The Jacobian is analytic: one sensitivity recursion per search direction, in the same pass
//   over the data as the simulation, accumulated into the normal equations (memory does not grow
//   with N).
// - The directions are data-driven local coordinates (T. McKelvey, A. Helmersson, T. Ribarits,
//   "Data driven local coordinates for multivariable linear systems and their application to
//   system identification", Automatica 40(9), 2004): the orthogonal complement of the
//   similarity transforms' tangent space, n (nu + ny) directions instead of n^2 + n (nu + ny).
// - The initial state and the input offset u0 enter the output linearly and are eliminated by
//   least squares in every evaluation (variable projection, Golub & Pereyra 1973, with Kaufman's
//   Jacobian).
// - Channels are scaled to unit variance and the states whitened before the search.
// - Stability is never forced: a pole at s = 0 (an integrator) stays where the data put it, and
//   `integrators = 1` pins it exactly.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <optional>

#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident {

enum class Focus { kSimulation, kPrediction };

struct PemProgress {
  int iteration = 0;
  double cost = 0;    // weighted mean square residual (scaled channels)
  double lambda = 0;  // Levenberg-Marquardt damping
};

struct PemOptions {
  Focus focus = Focus::kSimulation;
  bool estimate_d = false;
  bool estimate_x0 = true;
  // The model acts on u - u0 with a constant input offset u0 (a friction or gravity force, an
  // ambient level) estimated with the dynamics; false: u0 = 0.
  bool estimate_input_offset = false;
  // Number of poles pinned at s = 0 (0 or 1): the real pole nearest s = 0 of the initial model
  // becomes an exact integrator and stays one.
  int integrators = 0;
  // Per-output weights in 1/(output unit)^2; empty = 1 / variance of each output.
  Eigen::VectorXd output_weights;
  int max_iterations = 40;
  // Converged when the Gauss-Newton step promises, or a step achieves, a relative decrease of
  // the cost below this (MATLAB ssest's SearchOptions.Tolerance, 0.01 %).
  double tolerance = 1e-4;
  // Also converged when the last `stall_iterations` accepted steps together raised the
  // simulation fit (100 (1 - sqrt(cost)) on the scaled channels, in points) by less than
  // `stall_fit_gain`: a search that crawls along a shallow valley (a mode the order cannot hold,
  // time constants decades apart) buys hundredths of a point per pass over the data. 0: off.
  double stall_fit_gain = 0.01;
  int stall_iterations = 4;
  // A model to try against the start before any sensitivity pass (simulation focus; continuous,
  // or discrete at any ts): when it lowers the cost on these data by less than `tolerance`
  // (relative), the start is returned as converged after two cost passes, with no
  // normal-equations pass. identify passes what the search on the record's first samples
  // reached from the same start in one or two steps: a step the record does not confirm fitted
  // that window's noise. In the Gauss-Newton model no step lowers the cost by more than the
  // promise that `tolerance` bounds, so a start that test finds converged passes this one too
  // (not conversely). Otherwise, or if either cost overflows, the search runs as without.
  std::optional<model::StateSpaceXd> challenger;
  // The initial model's least-squares x0 on these data (a subspace fit's), or empty. With an
  // integrator pinned, x0 estimated and no input offset, the pinned model is costed anyway: the
  // states are then whitened from this x0 and the initial model itself is not costed (a pass
  // saved; the basis moves by the rounding of the two least squares).
  Eigen::VectorXd initial_x0;
  // Called once per iteration; return false to cancel. May be empty.
  std::function<bool(const PemProgress&)> progress;
  // Polled during every pass over the data; true cancels. May be null.
  const std::atomic<bool>* cancel = nullptr;
};

struct PemResult {
  model::StateSpaceXd continuous;  // ts = 0
  model::StateSpaceXd discrete;    // ZOH at the data's Ts
  Eigen::MatrixXd K;               // discrete predictor gain nx x ny (zero for simulation focus)
  Eigen::VectorXd x0;              // initial state of the estimation data
  Eigen::VectorXd input_offset;    // u0 [input units] (zero unless estimated)
  double initial_cost = 0;
  double cost = 0;  // weighted mean square residual, scaled channels
  int iterations = 0;
  int evaluations = 0;  // passes over the data
  int directions = 0;   // search directions per iteration
  bool converged = false;
};

// `initial` continuous, or discrete at ts (a discrete model at another sample time is converted
// through continuous time; a z-pole on the negative real axis is refused). u nu x N, y ny x N,
// ts [s]. initial_k (nx x ny) starts the predictor gain for prediction focus.
Expected<PemResult> pemRefine(const model::StateSpaceXd& initial, const Eigen::MatrixXd& u,
                              const Eigen::MatrixXd& y, double ts, const PemOptions& options = {},
                              const Eigen::MatrixXd& initial_k = {});

}  // namespace motorlab::ident
