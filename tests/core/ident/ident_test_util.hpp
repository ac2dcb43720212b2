// Shared helpers for the core/ident tests: the paper's model and its random-PWM excitation.
#pragma once

#include <Eigen/Core>
#include <random>

#include "core/ident/dataset.hpp"
#include "core/model/analysis.hpp"
#include "core/model/paper_model.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident::test {

// Debug (and sanitizer) builds run smaller problems; thresholds hold for both sizes.
#ifdef NDEBUG
inline constexpr bool kOptimised = true;
#else
inline constexpr bool kOptimised = false;
#endif

// Eq. 1 of the paper (resources/paper-model.json): duty [%] -> position [m], speed [m/s].
inline model::StateSpaceXd paperModel() { return model::paperModel<model::StateSpaceXd>(); }

// The paper's excitation: random duty levels in [-amp, amp] % held for random times in
// [min_hold, max_hold] samples.
inline Eigen::MatrixXd randomPwm(Eigen::Index n, unsigned seed, double amp = 50.0, int min_hold = 5,
                                 int max_hold = 40) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> level(-amp, amp);
  std::uniform_int_distribution<int> hold(min_hold, max_hold);
  Eigen::MatrixXd u(1, n);
  Eigen::Index k = 0;
  while (k < n) {
    const double v = level(rng);
    for (int h = hold(rng); h > 0 && k < n; --h) u(0, k++) = v;
  }
  return u;
}

// A dataset simulated from a continuous model by ZOH at ts, with white noise of the given
// standard deviations added to the outputs.
inline Dataset simulateDataset(const model::StateSpaceXd& ct, double ts, const Eigen::MatrixXd& u,
                               const Eigen::VectorXd& noise_std, unsigned seed,
                               const Eigen::VectorXd& x0 = Eigen::VectorXd()) {
  model::StateSpaceXd dm;
  (void)model::c2dZoh(ct, ts, dm);
  Dataset d;
  const Eigen::VectorXd x = x0.size() ? x0 : Eigen::VectorXd::Zero(ct.nx());
  (void)model::simulate(dm, u, x, d.y);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (Eigen::Index o = 0; o < d.y.rows(); ++o) {
    for (Eigen::Index k = 0; k < d.y.cols(); ++k)
      d.y(o, k) += noise_std.size() ? noise_std[o] * g(rng) : 0.0;
  }
  d.u = u;
  d.ts = ts;
  d.time = Eigen::VectorXd::LinSpaced(u.cols(), 0.0, ts * static_cast<double>(u.cols() - 1));
  for (Eigen::Index i = 0; i < u.rows(); ++i) d.inputs.push_back({"u" + std::to_string(i), "%"});
  for (Eigen::Index o = 0; o < d.y.rows(); ++o) d.outputs.push_back({"y" + std::to_string(o), ""});
  return d;
}

}  // namespace motorlab::ident::test
