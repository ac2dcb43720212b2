// Subspace identification of a discrete-time state-space model from input-output data.
//
// The block Hankel matrices of past and future inputs and outputs are LQ-factorised and the
// model order is read from the singular values of a weighted oblique projection, in the
// unifying framework of P. Van Overschee and B. De Moor, "Subspace Identification for Linear
// Systems", Kluwer 1996 (ch. 4; W1/W2 weightings: N4SID, MOESP as in M. Verhaegen, "Identification
// of the deterministic part of MIMO state space models given in innovations form from
// input-output data", Automatica 30(1), 1994, and Larimore's CVA). A and C come from the shift
// invariance of the extended observability matrix; B, D, x0 (and a constant input offset) by
// linear least squares on simulated regressors.
//
// Memory grows with N only: the LQ factor is accumulated either from the correlation matrix of
// the Hankel data, computed by a lag recursion without forming the Hankel matrix (Cho, Xu and
// Kailath, "Fast recursive identification of state space models via exploitation of displacement
// structure", Automatica 30(1), 1994), or by block-wise Householder QR updates. The correlation
// of the longest horizon holds every shorter one, so a SubspaceProblem computes it once for all
// the horizons, weightings and orders it is asked for.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <vector>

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
  // A constant input offset u0 (the model acts on u - u0) estimated with B, D and x0.
  bool estimate_input_offset = false;
  Factorisation factorisation = Factorisation::kCorrelation;
  Eigen::Index block_size = 2048;  // samples per accumulation block (kQr)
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
  Eigen::VectorXd input_offset;     // u0 [input units] (zero if not estimated)
  Eigen::VectorXd singular_values;  // of the weighted projection, largest first
  Eigen::VectorXd aic;              // criterion for order n at [n - 1] (kAic / kBic)
  // Simulation fit [%] of the model of order n at [n - 1] on the estimation data, all outputs
  // together (scaled channels, least-squares x0); NaN where no model came out. Filled when the
  // order was selected by kAic or kBic.
  Eigen::VectorXd fit_by_order;
  Stabilisation stabilisation;  // what was moved in the chosen model
  double fit = 0;               // simulation fit [%] of the chosen model, all outputs together
  bool fit_bound = false;       // fit is an upper bound, no model (ModelOptions::beat_fit)
  int order = 0;
};

// One data set prepared for subspace fits: the channels scaled to unit variance and the
// correlation of the block Hankel data of the longest horizon, from which every shorter
// horizon is taken. Then, per horizon and weighting, the singular values of the weighted
// projection; per order, a model.
class SubspaceProblem {
 public:
  // u is nu x N, y is ny x N (samples are columns), ts [s]. Errors: a NaN, a constant input,
  // too few samples for max_horizon, a singular correlation.
  static Expected<SubspaceProblem> create(const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                                          double ts, int max_horizon,
                                          Factorisation factorisation = Factorisation::kCorrelation,
                                          Eigen::Index block_size = 2048);

  struct Projection {
    int horizon = 0;
    Weighting weighting = Weighting::kMoesp;
    Eigen::MatrixXd basis;            // left singular vectors (CVA: unweighted), l i x l i
    Eigen::VectorXd singular_values;  // largest first
  };
  // Errors: an input not persistently exciting of order 2 horizon, outputs that do not respond.
  Expected<Projection> project(int horizon, Weighting weighting) const;
  // The same for several weightings, which share everything up to the weighting (one per
  // weighting, in their order).
  Expected<std::vector<Projection>> project(int horizon,
                                            const std::vector<Weighting>& weightings) const;
  // What every weighting at one horizon shares (the oblique projection), so that a weighting
  // can be added later without computing it again: project(i, ws) is oblique(i) then weigh()
  // for each of ws.
  struct Oblique {
    int horizon = 0;
    Eigen::MatrixXd ob;   // oblique projection of the future outputs, l i x 2 i (nu + ny)
    Eigen::MatrixXd rfp;  // future outputs orthogonal to the future inputs
    Eigen::MatrixXd q1;   // orthonormal basis of the future inputs' row space
  };
  Expected<Oblique> oblique(int horizon) const;
  Expected<Projection> weigh(const Oblique& o, Weighting weighting) const;

  struct ModelOptions {
    bool estimate_d = false;
    bool estimate_x0 = true;
    bool estimate_input_offset = false;
    bool stabilise = true;
    // B, D, x0, u0 and the fit from the first this many samples only (0 or more than the
    // data: all of them). Ranking many candidates on long records needs no more than a window;
    // the chosen one is then estimated on all the data.
    Eigen::Index window = 0;
    // Only whether the fit exceeds this matters (the order table: can a higher order beat the
    // one it is tested against): the least squares stops once its first samples show it cannot,
    // and the result has only `fit`, an upper bound (fit_bound), and the singular values.
    double beat_fit = std::numeric_limits<double>::infinity();
  };
  // The model of order n (1 <= n < horizon * ny) from a projection, in the data's units; fit and
  // stabilisation filled. Errors: a rank-deficient observability matrix, an overflow.
  Expected<SubspaceResult> model(const Projection& p, int n, const ModelOptions& options) const;
  // Only the discrete poles of that model (A by shift invariance, stabilised): no pass over the
  // data.
  Expected<Eigen::VectorXcd> poles(const Projection& p, int n) const;

  // The past horizon the data support: the order p of the ARX model y(t) = sum_{k=1..p} (A_k
  // y(t-k) + B_k u(t-k)) + B_0 u(t) + e that minimises Akaike's criterion j ln det(Sigma_p) +
  // 2 p (nu + ny) ny, p <= max_horizon (MATLAB's N4Horizon does the same). All orders come from
  // one Cholesky factor of the correlation, in time order (kCorrelation; kQr returns
  // max_horizon).
  int arxHorizon() const;

  Eigen::Index samples() const { return z_.cols(); }
  int maxHorizon() const { return max_horizon_; }

 private:
  Eigen::MatrixXd z_;  // [u / su; y / sy]
  Eigen::VectorXd su_, sy_;
  double ts_ = 0;
  int m_ = 0, l_ = 0, max_horizon_ = 0;
  Factorisation factorisation_ = Factorisation::kCorrelation;
  Eigen::Index block_size_ = 2048;
  Eigen::MatrixXd phi_;  // correlation of the max_horizon Hankel data (kCorrelation)
};

// u is nu x N, y is ny x N (samples are columns), ts [s]. Channels are scaled to unit
// variance internally. Remove offsets first or estimate the input offset: the model has no
// other constant term. Errors: too few samples, a constant or not persistently exciting input,
// a singular problem.
Expected<SubspaceResult> subspaceIdentify(const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                                          double ts, const SubspaceOptions& options = {});
Expected<SubspaceResult> subspaceIdentify(const Dataset& d, const SubspaceOptions& options = {});

// What estimateLinearPart estimates besides B (always).
struct LinearPartOptions {
  bool estimate_d = false;
  bool estimate_x0 = true;
  bool estimate_input_offset = false;
  // Only whether the residual sum of squares is below this matters: the pass stops once the
  // samples so far leave more (then `stopped`, and rss is that lower bound).
  double stop_rss = std::numeric_limits<double>::infinity();
};
struct LinearPart {
  Eigen::VectorXd x0;
  Eigen::VectorXd input_offset;  // u0 (zero if not estimated)
  double rss = 0;                // residual sum of squares of the simulation
  bool stopped = false;          // above stop_rss: B, D, x0 and u0 not estimated (zero)
};
// B, D (optional), x0 (optional) and a constant input offset (optional) of a discrete model with
// given A, C by linear least squares on the data (one pass, memory independent of N); B and D
// are written into `model`. The offset is estimated as a free state offset b0 (and output
// offset d0 with D) and returned as the u0 with [B; D] u0 closest to -[b0; d0].
Expected<LinearPart> estimateLinearPart(model::StateSpaceXd& model,
                                        const Eigen::Ref<const Eigen::MatrixXd>& u,
                                        const Eigen::Ref<const Eigen::MatrixXd>& y,
                                        const LinearPartOptions& options = {});

}  // namespace motorlab::ident
