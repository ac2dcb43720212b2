// The whole ssest-like pipeline on one data set: anti-alias decimation chosen from a first fit,
// subspace candidates (horizons x weightings, order fixed or selected), each stabilised and
// scored by its simulation fit, then prediction-error refinement of the best one. Every
// candidate that is not used says why, and the order choice carries its criterion and the
// neighbouring orders, so a caller can show the operator what was decided.
#pragma once

#include <string>
#include <vector>

#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/ident/pem.hpp"
#include "core/ident/subspace.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident {

struct IdentifyOptions {
  std::vector<int> horizons{15, 10, 20};  // the first also selects the order
  std::vector<Weighting> weightings{Weighting::kMoesp, Weighting::kCva, Weighting::kN4sid};
  int order = 0;  // 0: select (on the first usable candidate)
  int max_order = 10;
  OrderSelection selection = OrderSelection::kBic;  // AIC over-fits noisy data
  Factorisation factorisation = Factorisation::kCorrelation;
  // Anti-alias decimation before the fit: 0 = chosen from a first fit (decimationFor), 1 = none,
  // q >= 2 = by q. The model is continuous, so it is returned at the data's own Ts either way.
  int decimation = 0;
  bool refine = true;
  bool prediction_stage = false;  // prediction focus first, then simulation focus
  // With pem.integrators = 0: pin an integrator in PEM when the subspace start has a pole it
  // could not tell from z = 1 (Stabilisation::integrators), so PEM does not push it unstable.
  bool auto_integrators = true;
  PemOptions pem;
};

// One subspace candidate and what became of it.
struct CandidateReport {
  int horizon = 0;
  Weighting weighting = Weighting::kMoesp;
  int order = 0;
  bool usable = false;
  double fit = 0;    // mean simulation fit on the fitted data [%] (usable only)
  std::string note;  // why it was not usable, or what stabilisation moved
};

// The order criterion on the first candidate, per order.
struct OrderReport {
  int order = 0;
  double criterion = 0;       // BIC (or AIC) of the output-error model
  double singular_value = 0;  // sigma_order of the weighted projection
  double fit = 0;             // simulation fit of that order's subspace model [%]
};

struct IdentifyResult {
  SubspaceResult subspace;  // the chosen candidate (on the decimated data)
  Weighting weighting = Weighting::kMoesp;
  int horizon = 0;
  Eigen::VectorXd subspace_fit;  // simulation fit of the chosen candidate on the fitted data [%]
  PemResult pem;                 // valid when refined (continuous.nx() > 0)
  model::StateSpaceXd continuous;  // the final model, ts = 0
  model::StateSpaceXd discrete_model;  // the final model by ZOH at the data's Ts
  Eigen::VectorXd fit;  // simulation fit of the final model on the data given [%]
  int decimation = 1;   // factor the fit ran at (1: the data's own rate)
  std::string decimation_reason;
  std::string order_criterion;      // "fixed", "BIC", "AIC" or "singular-value gap"
  std::vector<OrderReport> orders;  // every order tried when selected (empty when fixed)
  std::vector<CandidateReport> candidates;
  std::vector<std::string> notes;  // what else happened (a failed refinement, kept subspace)
  const model::StateSpaceXd& discrete() const { return discrete_model; }
};

// The decimation factor for data whose first-fit model has discrete poles z at the data's
// rate: after decimation every pole turns at most 0.5 rad per sample (about 12 samples per
// time constant), a resonance of damping zeta < 0.5 at most 0.5 * 2 zeta; at least 2000
// samples and 30 per model parameter remain, and q <= 50. 1 when the data are not oversampled.
int decimationFor(const Eigen::VectorXcd& z, Eigen::Index samples, int parameters);

Expected<IdentifyResult> identify(const Dataset& d, const IdentifyOptions& options = {});

}  // namespace motorlab::ident
