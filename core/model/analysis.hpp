// Host-side analysis of dynamic-size double models: poles, stability, DC gain, d2c and
// simulation. Kept out of the device build (EigenSolver and the matrix logarithm are large).
#pragma once

#include <Eigen/Core>
#include <complex>

#include "core/common/status.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::model {

// Eigenvalues of A: s-plane poles for a continuous model, z-plane poles for a discrete one.
Eigen::VectorXcd poles(const StateSpaceXd& m);

// Continuous: every Re(s) < 0. Discrete: every |z| < 1. A pole on the boundary (an
// integrator) is not stable.
bool isStable(const StateSpaceXd& m);

// Steady-state gain ny x nu: D - C A^-1 B (continuous) or D + C (I - A)^-1 B (discrete).
// Fails with kSingular when the model has a pole at s = 0 / z = 1 (an integrator).
Status dcGain(const StateSpaceXd& m, Eigen::MatrixXd& gain);

// Inverse of c2dZoh by the matrix logarithm of [[Ad, Bd], [0, I]]. A z-pole on the negative
// real axis (or at 0) has no real continuous counterpart and is refused.
Status d2cZoh(const StateSpaceXd& discrete, StateSpaceXd& continuous);

// Simulates a discrete model from x0 over the columns of u (nu x N); y is ny x N, and the
// state after the last sample is left in x_end when it is given.
Status simulate(const StateSpaceXd& discrete, const Eigen::MatrixXd& u,
                const Eigen::VectorXd& x0, Eigen::MatrixXd& y, Eigen::VectorXd* x_end = nullptr);

}  // namespace motorlab::model
