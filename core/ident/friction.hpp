// Friction-aware identification: the linear model of identify() with a friction and dead-band
// term on its input side (the physics and the estimator that replays it are in
// core/estimate/friction.hpp):
//   u_eff = dz(u) − levelPositive   while the axis moves forward
//   u_eff = dz(u) − levelNegative   while it moves backward
//   u_eff = 0                       while it rests (friction balances the drive)
// A Hammerstein-like grey box whose nonlinearity depends on the direction of motion. It is
// fitted from the same experiments as the linear model, where the measured motion (the speed
// output, or the position's change) tells the direction of every sample:
//   1. levels from the steady-state friction map, where the data hold the input long enough
//      for the speed to settle (a slow staircase, the classic constant-velocity friction test):
//      u = a v + levelPositive [v > 0] + levelNegative [v < 0]; else levels 0;
//   2. the linear model on u_eff (identify()), on the first linear_samples if given;
//   3. optionally (iterations > 0), with the model's dynamics fixed the output is linear in its
//      gain, the two levels and the initial state: y = g G[dz(u) m] − g levelPositive G[s+]
//      − g levelNegative G[s−] + O x0 (m: moving, s±: moving forward/backward), by linear least
//      squares; then the model refined by prediction error (pemRefine) on the new u_eff; 3
//      repeated. Data with no settled holds (closed-loop records) need these iterations;
//   4. (joint, on by default) when the levels did not come from the steady-state map, the
//      levels and the linear part together by the simulation error. The stick logic's fit is not
//      smooth in the levels (a level moves where the simulated axis stops, and from there on the
//      position), so the search runs on a smooth friction,
//      u_eff = dz(u) − levelPositive σ − levelNegative (1 − σ), σ = (1 + tanh(v/ε))/2, v the
//      model's own speed, with ε shrinking from 0.3 to 0.01 of the RMS speed (continuation),
//      the position integrator held at z = 1 (the stick logic rests on it); the result is the
//      model, of the start and each ε's, whose stick-logic simulation fits the data best;
//   5. (the cascade) without the steady-state map, at an order above 2 (or the selected one),
//      steps 2..4 run first at order 2, the input-side friction's own dynamics (the position
//      integrator and one mechanical pole), then at the asked order three times: from order 2's
//      levels, from levels 0, and from the linear fit of the raw input less its mean (that mean
//      both levels: friction-free while the axis moves) through step 4. An asked order's model is
//      a candidate only when its linear part has no pole on or outside the unit circle besides
//      the integrator (step 4 skips such models too); the result is the candidate (or order
//      2's, then of nx 2) whose stick-logic simulation fits the data best, each candidate's
//      figure and the choice in `notes`. Without the cascade, at order 3 and 4 on EMPS the first
//      fit (levels 0, the force offset unexplained) grew a pole at z = 1.002 that later steps
//      kept: a drift that validated at 18.7 / -44.5 %. Without the linear start, order 4 kept
//      order 2's fit, 1.1 points under the linear fit of order 4 on the validation run.
// The dead band is the driver's (a firmware or datasheet value): the experiments of the
// paper's kind (|u| of 40..60 %) never enter it, so the data cannot tell it.
//
// A low-pass on the data (the paper smooths its speed) is applied here, after u_eff is formed
// from the raw samples, to u_eff and y alike.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/estimate/friction.hpp"
#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/validate.hpp"

namespace motorlab::ident {

using FrictionModel = estimate::FrictionModel<double>;

// Outputs as the estimator reads them: output 0 the position; output 1, if there is one, the
// speed (else the direction comes from the position's change per sample).
struct FrictionFitOptions {
  IdentifyOptions identify;  // the linear part's fit (order, PEM settings)
  double dead_band = 0;      // [input unit] the driver's, >= 0
  // |speed| at or below which a sample counts as at rest [output unit/s]; 0: 1 % of the RMS.
  double rest_speed = 0;
  int iterations = 0;         // least squares of the levels + PEM, after the first fit
  bool joint = true;          // step 4 (data without settled holds only)
  int joint_iterations = 30;  // Levenberg-Marquardt iterations per ε, >= 0
  double lowpass_hz = 0;      // zero-phase Butterworth on u_eff and y; 0 = none
  int lowpass_order = 2;
  // Step 2 on the first samples only (> 0): the excitation that spans the operating range,
  // where a friction map's slow levels and reversals would set the gain (the friction
  // estimator integrates a 1 % gain error into 5 cm over a 5 m move); 0 = all of the data.
  Eigen::Index linear_samples = 0;
};

struct FrictionFit {
  model::StateSpaceXd discrete;  // the linear part, identified on u_eff
  model::StateSpaceXd continuous;
  FrictionModel friction;
  IdentifyResult first;       // the first linear fit (levels from the steady map, order 2, or 0)
  bool steady_state = false;  // the levels started from the steady-state map
  int steady_points = 0;      // settled holds found for it
  Eigen::VectorXd fit;        // [%] per output: simulateWithFriction on the estimation data
  int iterations = 0;
  std::vector<std::string> notes;  // the cascade's candidates and choice (step 5)
};

// The effective input of measured data: direction from the measured motion. Columns of u;
// `moving_sign` (optional) gets +1 / -1 / 0 per sample.
Eigen::VectorXd effectiveInput(const Dataset& d, const FrictionModel& f,
                               const FrictionFitOptions& options,
                               Eigen::VectorXd* moving_sign = nullptr);

Expected<FrictionFit> identifyWithFriction(const Dataset& d,
                                           const FrictionFitOptions& options = {});

// The friction-aware model simulated on u (1 x N) with its own stick logic; fit and RMSE against
// y as compare() gives them. The initial state: with estimate_x0, the one whose simulation is
// closest to y (Gauss-Newton on the simulation error from the linear part's least-squares x0
// for the input the measured motion implies), as compare() estimates a linear model's; else at
// rest at the first measured position.
Expected<Comparison> simulateWithFriction(const model::StateSpaceXd& discrete,
                                          const FrictionModel& friction, const Eigen::MatrixXd& u,
                                          const Eigen::MatrixXd& y, bool estimate_x0 = true);

}  // namespace motorlab::ident
