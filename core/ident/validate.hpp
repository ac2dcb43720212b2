// Model validation as a controls engineer does it with MATLAB's compare/resid (Ljung,
// "System Identification: Theory for the User", 2nd ed., ch. 16): fit %, RMSE, k-step-ahead
// prediction, and residual whiteness / independence from the input with 99 % bands.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident {

// fit_o = 100 (1 - ||y_o - yhat_o|| / ||y_o - mean(y_o)||) per output row [%].
Eigen::VectorXd fitPercent(const Eigen::MatrixXd& y, const Eigen::MatrixXd& yhat);
// Root-mean-square error per output row [output units].
Eigen::VectorXd rmse(const Eigen::MatrixXd& y, const Eigen::MatrixXd& yhat);

// Least-squares initial state of a discrete model for measured (u, y): the x0 that makes
// the simulated output closest to y (weights per output; empty = 1). rss, when given, receives
// the weighted residual sum of squares of that simulation (one pass over the data).
Expected<Eigen::VectorXd> estimateInitialState(const model::StateSpaceXd& discrete,
                                               const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                                               const Eigen::VectorXd& weights = {},
                                               double* rss = nullptr);

struct Comparison {
  Eigen::MatrixXd yhat;  // ny x N
  Eigen::VectorXd x0;
  Eigen::VectorXd fit;    // [%] per output
  Eigen::VectorXd rmse;   // per output
  bool diverged = false;  // the simulation overflowed or grew beyond 1e6 x the data range
};

// Simulation (horizon k = 0 means infinite: pure simulation) from an estimated initial state,
// or the k-step-ahead prediction with the predictor gain K (nx x ny; zero gives simulation):
// x(t+1|t) = A x + B u + K (y - C x - D u), then k - 1 open-loop steps.
Expected<Comparison> compare(const model::StateSpaceXd& discrete, const Eigen::MatrixXd& u,
                             const Eigen::MatrixXd& y, int k = 0, const Eigen::MatrixXd& K = {});
// The simulation from a given initial state x0 (nx), judged as compare judges it.
Expected<Comparison> compareFrom(const model::StateSpaceXd& discrete, const Eigen::MatrixXd& u,
                                 const Eigen::MatrixXd& y, const Eigen::VectorXd& x0);

// Why a data set cannot judge a discrete model (empty: it can), one sentence each naming the
// channel: too short (fewer than max(50, 10 nx) samples: the least-squares initial state
// absorbs the error), a constant input, or an input with less than 1 % of its variance below
// twice the model's fastest pole frequency (no excitation in the model's band). A fit on such
// data says little either way; motorlab-cli validate warns, and fails with --strict.
std::vector<std::string> validationDataProblems(const model::StateSpaceXd& discrete,
                                                const Dataset& data);

struct ResidualAnalysis {
  Eigen::MatrixXd autocorrelation;   // ny x (lags + 1), normalised, lag 0..lags
  Eigen::MatrixXd crosscorrelation;  // (ny * nu) x (2 lags + 1), lags -lags..lags; row o * nu + j
  double band = 0;                   // 99 % band: 2.576 / sqrt(N)
  Eigen::VectorXd auto_outside;      // fraction of lags 1..lags outside the band, per output
  Eigen::VectorXd cross_outside;     // fraction outside, per (output, input) pair
};
// e = y - yhat: residuals (ny x N); u the inputs (nu x N).
Expected<ResidualAnalysis> analyseResiduals(const Eigen::MatrixXd& e, const Eigen::MatrixXd& u,
                                            int lags = 25);

}  // namespace motorlab::ident
