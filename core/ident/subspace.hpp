// Subspace identification of a discrete-time state-space model from input-output data.
//
// The block Hankel matrices of past and future inputs and outputs are LQ-factorised and the
// model order is read from the singular values of a weighted oblique projection, in the
// unifying framework of P. Van Overschee and B. De Moor, "Subspace Identification for Linear
// Systems", Kluwer 1996 (ch. 4; W1/W2 weightings: N4SID, MOESP as in M. Verhaegen, "Identification
// of the deterministic part of MIMO state space models given in innovations form from
// input-output data", Automatica 30(1), 1994, and Larimore's CVA). A and C come from the shift
// invariance of the extended observability matrix; B, D and x0 by linear least squares on
// simulated regressors.
//
// Memory grows with N only: the LQ factor is accumulated either from the correlation matrix of
// the Hankel data, computed by a lag recursion without forming the Hankel matrix (Cho, Xu and
// Kailath, "Fast recursive identification of state space models via exploitation of displacement
// structure", Automatica 30(1), 1994), or by block-wise Householder QR updates.
#pragma once

#include <Eigen/Core>

#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident {

enum class Weighting { kMoesp, kN4sid, kCva };
// kGap: largest log ratio of consecutive singular values. kAic: Akaike's criterion
// N ny ln(RSS / (N ny)) + 2 d on the output-error residuals of the model of each order
// (d = n (nu + ny) + ny nu [D] + n [x0]). kBic: the same with d ln(N ny) (Schwarz), which
// over-fits less on noisy data. With kAic and kBic the smallest order whose simulation residual
// is within 2.5 % of the criterion's choice is taken (parsimony: subspace models of successive
// orders are not nested fits, and a few extra states buy a fraction of a percent).
enum class OrderSelection { kGap, kAic, kBic };
enum class Factorisation {
  kCorrelation,  // H H^T by a lag recursion, then Cholesky: O(N i) time; fast
  kQr,           // block Householder updates of the LQ factor: O(N i^2) time; most accurate
};

const char* weightingName(Weighting w);

struct SubspaceOptions {
  Weighting weighting = Weighting::kMoesp;
  int horizon = 15;  // past = future horizon i (block rows); order <= i * ny
  int order = 0;     // 0: select automatically up to max_order
  int max_order = 10;
  OrderSelection selection = OrderSelection::kGap;
  bool estimate_d = false;
  bool estimate_x0 = true;
  Factorisation factorisation = Factorisation::kCorrelation;
  Eigen::Index block_size = 2048;  // samples per accumulation block
  // Move the poles that have no stable continuous-time equivalent (stabiliseDiscrete) before
  // B, D and x0 are estimated, so that every candidate simulates and converts for PEM.
  bool stabilise = true;
};

// What stabiliseDiscrete changed, pole by pole.
struct Stabilisation {
  int integrators = 0;  // real poles on or just outside z = 1 set to exactly 1
  int reflected = 0;    // poles outside the unit circle reflected inside (z -> 1 / conj(z))
  int mirrored = 0;     // real poles at or left of 0 (no ZOH equivalent) moved to |z|
  bool changed() const { return integrators + reflected + mirrored > 0; }
};

// Stabilises a discrete A in place, on its real Schur form (so a defective A, e.g. a double
// integrator, is handled), leaving every other pole exactly where it is:
// - a real pole in [1, 1 + integrator_tol] becomes exactly 1: the data cannot tell it from an
//   integrator (1 + integrator_tol grows by e^3 over the run for integrator_tol = 3 / N);
// - any other pole outside the unit circle is reflected inside, z -> 1 / conj(z), which keeps
//   its frequency and the magnitude of the frequency response (MATLAB's ssest does the same);
// - a real pole at or left of 0 (no continuous equivalent under ZOH) becomes |z| (at least
//   1e-3): the same decay per sample, without the alternating sign.
Stabilisation stabiliseDiscrete(Eigen::MatrixXd& a, double integrator_tol);

struct SubspaceResult {
  model::StateSpaceXd model;        // discrete, ts = sample time of the data, in the data's units
  Eigen::VectorXd x0;               // initial state of the estimation data (zero if not estimated)
  Eigen::VectorXd singular_values;  // of the weighted projection, largest first
  Eigen::VectorXd aic;              // criterion for order n at [n - 1] (kAic / kBic)
  // Simulation fit [%] of the model of order n at [n - 1] on the estimation data, all outputs
  // together (scaled channels, least-squares x0); NaN where no model came out. Filled when the
  // order was selected.
  Eigen::VectorXd fit_by_order;
  Stabilisation stabilisation;  // what was moved in the chosen model
  int order = 0;
};

// u is nu x N, y is ny x N (samples are columns), ts [s]. Channels are scaled to unit
// variance internally. Remove offsets first (removeOffsets): the model has no constant term.
// Errors: too few samples, a constant or not persistently exciting input, a singular problem.
Expected<SubspaceResult> subspaceIdentify(const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                                          double ts, const SubspaceOptions& options = {});
Expected<SubspaceResult> subspaceIdentify(const Dataset& d, const SubspaceOptions& options = {});

// B, D (optional) and x0 (optional) of a discrete model with given A, C by linear least
// squares on the data; B, D, x0 are written into `model` / x0. rss: weighted residual sum.
Error estimateBDx0(model::StateSpaceXd& model, const Eigen::Ref<const Eigen::MatrixXd>& u,
                   const Eigen::Ref<const Eigen::MatrixXd>& y, bool estimate_d, bool estimate_x0,
                   Eigen::VectorXd& x0, double* rss = nullptr, Eigen::Index block_size = 2048);

}  // namespace motorlab::ident
