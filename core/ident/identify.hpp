// The whole ssest-like pipeline on one data set:
// 1. a first subspace fit at the recorded rate picks an anti-alias decimation for the start when
//    the data are oversampled for the dynamics (decimationFor);
// 2. subspace candidates (horizons x weightings, one correlation for all of them) at the given
//    order, or with the order selected (the smallest order whose simulation error is within the
//    parsimony margin of the best order's), each stabilised and scored by its simulation fit;
// 3. prediction-error refinement of the best candidate on the data at the recorded rate (so the
//    model is fitted to what was recorded, never to the filtered, decimated copy).
// Every candidate that is not used says why, and the order choice carries its criterion and
// every order's figures, so a caller can show the operator what was decided.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "core/ident/dataset.hpp"
#include "core/ident/expected.hpp"
#include "core/ident/pem.hpp"
#include "core/ident/subspace.hpp"
#include "core/model/state_space.hpp"

namespace motorlab::ident {

struct IdentifyOptions {
  // Subspace horizons to try; empty = 10, 20, 40 (at most 160 / (nu + ny) and what the data
  // support), each at least order + 1.
  std::vector<int> horizons;
  std::vector<Weighting> weightings{Weighting::kMoesp, Weighting::kCva};
  int order = 0;  // 0: selected
  int max_order = 10;
  // Order selection: an extra state must raise a simulation fit by more than this many points
  // [%] to be kept, on the subspace models (all outputs together): the smallest order n that no
  // order k > n beats by more than parsimony (k - n). Only that order is refined. What a state
  // buys on a nonlinear plant (friction, a dead band) is a few tenths; a missing mode costs
  // points.
  double parsimony = 0.5;
  Factorisation factorisation = Factorisation::kCorrelation;
  // Anti-alias decimation of the subspace start: 0 = chosen from a first fit (decimationFor),
  // 1 = none, q >= 2 = by q. The refinement always runs at the data's own rate.
  int decimation = 0;
  bool refine = true;
  bool prediction_stage = false;  // prediction focus first, then simulation focus
  // With pem.integrators = 0: pin an integrator in PEM when the start has one (a real pole at
  // z = 1, where the stabilisation puts a pole just outside), and refine again with it pinned
  // when the free search ends with a pole just right of s = 0 (0 < s T < 0.1, T the run's
  // length), which the data cannot tell from an integrator.
  bool auto_integrators = true;
  // The model acts on u - u0 with a constant input offset u0 estimated with the dynamics (a
  // friction or gravity force) when the data show one: it must raise the subspace start's
  // simulation fit by at least 5 points, else u0 = 0. pem.estimate_input_offset follows.
  bool estimate_input_offset = false;
  PemOptions pem;
};

// One subspace candidate and what became of it.
struct CandidateReport {
  int decimation = 1;  // the rate it was fitted at: the data's divided by this
  int horizon = 0;
  Weighting weighting = Weighting::kMoesp;
  int order = 0;
  bool usable = false;
  double fit = 0;    // simulation fit on (the first 20 000 samples of) the fitted data [%]
  std::string note;  // why it was not usable, or what stabilisation moved
};

// The order criterion, per order (when the order was selected).
struct OrderReport {
  int order = 0;
  double singular_value = 0;  // sigma_order of the longest horizon's projection, first rate
  double fit = 0;             // best subspace simulation fit of that order over the rates [%]
  // fit is an upper bound: past the chosen order + 1 the table only tells whether an order beats
  // the chosen one, and its least squares stopped once its first samples showed it cannot.
  bool fit_bound = false;
  int horizon = 0;            // where that fit came from: the horizon and the rate's
  int decimation = 1;         // decimation
  double refined_fit = std::numeric_limits<double>::quiet_NaN();  // after PEM, when refined [%]
};

struct IdentifyResult {
  SubspaceResult subspace;  // the chosen candidate (at the start's rate)
  Weighting weighting = Weighting::kMoesp;
  int horizon = 0;
  double subspace_fit = 0;  // its simulation fit, all outputs together, on the fitted data [%]
  PemResult pem;            // valid when refined (continuous.nx() > 0)
  model::StateSpaceXd continuous;      // the final model, ts = 0
  model::StateSpaceXd discrete_model;  // the final model by ZOH at the data's Ts
  Eigen::VectorXd input_offset;        // u0 the model acts on u - u0 with (zero: none)
  Eigen::VectorXd fit;                 // simulation fit of the final model on the data given [%]
  int decimation = 1;  // the chosen start's rate: the data's divided by this (1: its own)
  std::string decimation_reason;
  std::string order_criterion;      // how the order was decided, with the figures
  std::vector<OrderReport> orders;  // every order tried when selected (empty when fixed)
  std::vector<CandidateReport> candidates;
  std::vector<std::string> notes;  // what else happened (a pinned integrator, a dropped offset)
  const model::StateSpaceXd& discrete() const { return discrete_model; }
};

// The decimation factor for data whose first-fit model has discrete poles z at the data's
// rate: after decimation every pole turns at most 0.2 rad per sample (30 samples per time
// constant), a resonance of damping zeta < 0.5 at most 0.2 * 2 zeta; at least 2000
// samples and 30 per model parameter remain, and q <= 50. 1 when the data are not oversampled.
int decimationFor(const Eigen::VectorXcd& z, Eigen::Index samples, int parameters);

Expected<IdentifyResult> identify(const Dataset& d, const IdentifyOptions& options = {});

}  // namespace motorlab::ident
