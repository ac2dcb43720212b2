// Test models: the rig's linear physics and its SET_MODEL frame (no test framework needed).
#pragma once

#include <cstdlib>

#include "core/model/state_space.hpp"
#include "core/protocol/model_frame.hpp"

namespace motorlab::test {

// A SET_MODEL frame from a discrete double model.
inline protocol::SetModel toSetModel(const model::StateSpaceXd& d) { return protocol::setModelFrom(d); }

// The rig's linear physics (DESIGN.md defaults, Coulomb friction and dead band left out), in
// continuous time: states [i, omega, theta], input duty [%], outputs position [m] and speed [m/s].
inline model::StateSpaceXd rigLinearPhysics() {
  const double R = 0.6, L = 1.5e-3, Ke = 0.504, J = 0.05, b = 0.009, r = 0.13, V = 24.0;
  model::StateSpaceXd c;
  c.A = Eigen::MatrixXd::Zero(3, 3);
  c.A << -R / L, -Ke / L, 0, Ke / J, -b / J, 0, 0, 1, 0;
  c.B = Eigen::MatrixXd::Zero(3, 1);
  c.B(0, 0) = V / 100.0 / L;
  c.C = Eigen::MatrixXd::Zero(2, 3);
  c.C(0, 2) = r;
  c.C(1, 1) = r;
  c.D = Eigen::MatrixXd::Zero(2, 1);
  return c;
}

// The same at the device's 20 ms.
inline model::StateSpaceXd rigLinearModel() {
  model::StateSpaceXd d;
  if (!model::c2dZoh(rigLinearPhysics(), 0.02, d).ok()) std::abort();  // constant, valid input
  return d;
}

}  // namespace motorlab::test
