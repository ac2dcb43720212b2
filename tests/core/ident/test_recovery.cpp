// Recovery of known systems from simulated data: the paper's model (Eq. 1) excited by its
// random PWM, and an exact integrator.
#include <gtest/gtest.h>

#include <algorithm>
#include <complex>

#include "core/ident/identify.hpp"
#include "core/ident/subspace.hpp"
#include "core/ident/validate.hpp"
#include "ident_test_util.hpp"

namespace motorlab::ident {
namespace {

using test::kOptimised;

constexpr double kTs = 0.02;
const Eigen::Index kN = kOptimised ? 3000 : 1500;

// Continuous poles sorted by real part (slowest first).
std::vector<std::complex<double>> sortedPoles(const model::StateSpaceXd& m) {
  const Eigen::VectorXcd p = model::poles(m);
  std::vector<std::complex<double>> v(p.data(), p.data() + p.size());
  std::sort(v.begin(), v.end(), [](auto a, auto b) { return a.real() > b.real(); });
  return v;
}

TEST(IdentRecovery, PaperModelNoiseFree) {
  const model::StateSpaceXd truth = test::paperModel();
  const Dataset est = test::simulateDataset(truth, kTs, test::randomPwm(kN, 1), {}, 0);
  const Dataset val = test::simulateDataset(truth, kTs, test::randomPwm(kN, 2), {}, 0,
                                            Eigen::VectorXd::Ones(4) * 0.01);

  SubspaceOptions so;
  Expected<SubspaceResult> s = subspaceIdentify(est, so);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->order, 4);
  so.selection = OrderSelection::kAic;
  Expected<SubspaceResult> s_aic = subspaceIdentify(est, so);
  ASSERT_TRUE(s_aic.ok()) << s_aic.error().message;
  EXPECT_EQ(s_aic->order, 4);

  IdentifyOptions io;
  Expected<IdentifyResult> r = identify(est, io);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->subspace.order, 4);
  Expected<Comparison> c = compare(r->discrete(), val.u, val.y);
  ASSERT_TRUE(c.ok()) << c.error().message;
  std::printf("subspace fit %.5f  pem fit est %.5f %.5f  val %.5f %.5f iters %d evals %d\n",
              r->subspace_fit, r->fit[0], r->fit[1], c->fit[0], c->fit[1],
              r->pem.iterations, r->pem.evaluations);
  EXPECT_GE(c->fit[0], 99.9);
  EXPECT_GE(c->fit[1], 99.9);
  const auto p = sortedPoles(r->pem.continuous);
  for (auto q : p) std::printf("pole %.6f %+.6fj\n", q.real(), q.imag());
  EXPECT_NEAR(p[0].real(), -0.00244, 0.0002);
  EXPECT_NEAR(p[0].imag(), 0.0, 1e-9);
}

}  // namespace
}  // namespace motorlab::ident

namespace motorlab::ident {
namespace {

// Fit of a model against the noise-free truth on a held-out run.
Eigen::VectorXd heldOutFit(const model::StateSpaceXd& discrete, const Dataset& clean) {
  Expected<Comparison> c = compare(discrete, clean.u, clean.y);
  EXPECT_TRUE(c.ok());
  return c.ok() ? c->fit : Eigen::VectorXd::Zero(clean.ny());
}

TEST(IdentRecovery, PaperModelWithNoiseDegradesGracefully) {
  const model::StateSpaceXd truth = test::paperModel();
  const Eigen::MatrixXd u_est = test::randomPwm(kN, 11);
  const Dataset clean_est = test::simulateDataset(truth, kTs, u_est, {}, 0);
  const Eigen::VectorXd ystd =
      (clean_est.y.colwise() - clean_est.y.rowwise().mean()).rowwise().norm() /
      std::sqrt(static_cast<double>(kN));
  const Dataset val = test::simulateDataset(truth, kTs, test::randomPwm(kN, 12), {}, 0);
  // noise std as a fraction of each output's std, and the held-out fit each must reach [%]
  const double levels[] = {0.01, 0.05, 0.2};
  // (half the data in Debug/sanitizer builds: lower bounds for 5 % and 20 %)
  const double min_fit[] = {99.7, kOptimised ? 99.0 : 98.3, kOptimised ? 95.0 : 93.0};
  double previous = 100.0;
  for (int q = 0; q < 3; ++q) {
    const Dataset est = test::simulateDataset(truth, kTs, u_est, levels[q] * ystd, 100 + q);
    Expected<IdentifyResult> r = identify(est, IdentifyOptions{});
    ASSERT_TRUE(r.ok()) << r.error().message;
    if (levels[q] <= 0.05) {  // at 20 % BIC may drop the weak 4th state
      EXPECT_EQ(r->subspace.order, 4) << "noise " << levels[q];
    }
    const Eigen::VectorXd fit = heldOutFit(r->discrete(), val);
    const auto p = sortedPoles(r->pem.continuous);
    std::printf("noise %.2f: held-out fit %.3f %.3f, slow pole %.5f\n", levels[q], fit[0], fit[1],
                p[0].real());
    EXPECT_GE(fit.minCoeff(), min_fit[q]) << "noise " << levels[q];
    if (levels[q] <= 0.05) {
      EXPECT_NEAR(p[0].real(), -0.00244, 0.0005) << "noise " << levels[q];
    }
    EXPECT_LE(fit.minCoeff(), previous + 0.05);
    previous = fit.minCoeff();
  }
}

// Motor-like plant with an exact integrator: speed v' = -2 v + 1.5 u, position p' = v.
model::StateSpaceXd integratorPlant() {
  model::StateSpaceXd m;
  m.A.resize(2, 2);
  m.A << 0, 1, 0, -2;
  m.B.resize(2, 1);
  m.B << 0, 1.5;
  m.C = Eigen::MatrixXd::Identity(2, 2);
  m.D = Eigen::MatrixXd::Zero(2, 1);
  return m;
}

double poleNearestZero(const model::StateSpaceXd& m) {
  const Eigen::VectorXcd p = model::poles(m);
  double best = 1e300;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    if (std::abs(p[i]) < std::abs(best)) best = p[i].real();
  }
  return best;
}

TEST(IdentRecovery, ExactIntegratorIsKept) {
  const model::StateSpaceXd truth = integratorPlant();
  const Dataset est = test::simulateDataset(truth, kTs, test::randomPwm(kN, 21, 1.0), {}, 0);
  const Dataset val = test::simulateDataset(truth, kTs, test::randomPwm(kN, 22, 1.0), {}, 0);
  Expected<IdentifyResult> r = identify(est, IdentifyOptions{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->subspace.order, 2);
  // Free parameters, nothing forced: the integrator stays at s = 0 (not pushed stable).
  EXPECT_NEAR(poleNearestZero(r->pem.continuous), 0.0, 1e-6);
  EXPECT_GE(heldOutFit(r->discrete(), val).minCoeff(), 99.99);

  // With noise, pinned (integrators = 1): exactly zero.
  const Dataset noisy = test::simulateDataset(truth, kTs, est.u, Eigen::Vector2d(0.02, 0.02), 23);
  IdentifyOptions io;
  io.pem.integrators = 1;
  Expected<IdentifyResult> pinned = identify(noisy, io);
  ASSERT_TRUE(pinned.ok()) << pinned.error().message;
  EXPECT_EQ(poleNearestZero(pinned->pem.continuous), 0.0);
  EXPECT_GE(heldOutFit(pinned->discrete(), val).minCoeff(), 99.0);

}

TEST(IdentRecovery, PredictionFocusAndProgressAndCancel) {
  // A stable plant: with an integrator the predictor starts marginal (A - K C = A at K = 0) and
  // on output-error data the search's first step can leave it just unstable, which prediction
  // focus refuses, so whether it iterates at all would hang on rounding.
  model::StateSpaceXd truth = integratorPlant();
  truth.A(0, 0) = -1.0;
  const Dataset est = test::simulateDataset(truth, kTs, test::randomPwm(kN, 31, 1.0),
                                            Eigen::Vector2d(0.01, 0.01), 32);
  Expected<SubspaceResult> s = subspaceIdentify(est, {});
  ASSERT_TRUE(s.ok());
  PemOptions po;
  po.focus = Focus::kPrediction;
  // Output-error data: the optimal predictor gain is near 0, and the search would stop at once;
  // with no tolerance it keeps iterating (and the cancel below can land at iteration 1).
  po.tolerance = 0;
  po.max_iterations = 5;
  int calls = 0;
  po.progress = [&](const PemProgress& p) {
    ++calls;
    EXPECT_TRUE(std::isfinite(p.cost));
    return true;
  };
  Expected<PemResult> r = pemRefine(s->model, est.u, est.y, est.ts, po);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GT(calls, 0);
  EXPECT_LE(r->cost, r->initial_cost);
  EXPECT_EQ(r->K.rows(), 2);
  EXPECT_GT(r->K.norm(), 0.0);  // the predictor gain was estimated
  // One-step prediction beats simulation on noisy data.
  Expected<Comparison> k1 = compare(r->discrete, est.u, est.y, 1, r->K);
  ASSERT_TRUE(k1.ok());
  EXPECT_GE(k1->fit.minCoeff(), 90.0);

  po.progress = [](const PemProgress& p) { return p.iteration < 1; };
  Expected<PemResult> c = pemRefine(s->model, est.u, est.y, est.ts, po);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().code, ErrorCode::kCancelled);
  EXPECT_NE(c.error().message.find("cancelled at iteration 1"), std::string::npos)
      << c.error().message;

  // The two-stage pipeline (prediction focus, then simulation focus) as DESIGN.md recommends.
  // At the true order: the stages are compared, not the order choice.
  IdentifyOptions single;
  single.order = 2;
  IdentifyOptions io = single;
  io.prediction_stage = true;
  Expected<IdentifyResult> two = identify(est, io);
  ASSERT_TRUE(two.ok()) << two.error().message;
  Expected<IdentifyResult> one = identify(est, single);
  ASSERT_TRUE(one.ok());
  // Fit on the noisy estimation data is bounded by the noise: the true plant's own fit there.
  // The two stages do no worse than one, and within a point of the truth.
  const Dataset clean = test::simulateDataset(truth, kTs, est.u, {}, 0);
  const Eigen::VectorXd true_fit =
      100.0 * (1.0 - (est.y - clean.y).rowwise().norm().array() /
                         (est.y.colwise() - est.y.rowwise().mean()).rowwise().norm().array());
  EXPECT_GE(two->fit.minCoeff(), one->fit.minCoeff() - 0.1);
  EXPECT_GE(two->fit.minCoeff(), true_fit.minCoeff() - 1.0) << true_fit.transpose();
  EXPECT_EQ(two->pem.K.norm(), 0.0);  // the final stage is simulation focus

  std::atomic<bool> flag{true};
  po.progress = nullptr;
  po.cancel = &flag;
  Expected<PemResult> f = pemRefine(s->model, est.u, est.y, est.ts, po);
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.error().code, ErrorCode::kCancelled);
}

TEST(IdentRecovery, OutputWeightsTradeFitBetweenOutputs) {
  // Order 2 cannot fit the 4th-order paper model exactly: the weights decide which output wins.
  const model::StateSpaceXd truth = test::paperModel();
  const Dataset est = test::simulateDataset(truth, kTs, test::randomPwm(kN, 51), {}, 0);
  SubspaceOptions so;
  so.order = 2;
  Expected<SubspaceResult> s = subspaceIdentify(est, so);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Eigen::VectorXd var =
      (est.y.colwise() - est.y.rowwise().mean()).rowwise().squaredNorm() / static_cast<double>(kN);
  Eigen::VectorXd fits[2];
  for (int favour = 0; favour < 2; ++favour) {
    PemOptions po;
    po.output_weights = var.cwiseInverse();
    po.output_weights[favour] *= 100.0;
    Expected<PemResult> r = pemRefine(s->model, est.u, est.y, kTs, po);
    ASSERT_TRUE(r.ok()) << r.error().message;
    Expected<Comparison> c = compare(r->discrete, est.u, est.y);
    ASSERT_TRUE(c.ok());
    fits[favour] = c->fit;
  }
  EXPECT_GT(fits[0][0], fits[1][0]);
  EXPECT_GT(fits[1][1], fits[0][1]);
  PemOptions bad;
  bad.output_weights = Eigen::Vector2d(-1.0, 1.0);
  Expected<PemResult> b = pemRefine(s->model, est.u, est.y, kTs, bad);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().message.find("output_weights"), std::string::npos);
}

TEST(IdentRecovery, AChallengerDecidesWhetherTheSearchRuns) {
  // Order 2 on the 4th-order paper model with noise: the subspace start is well off PEM's
  // optimum, which the search reaches in several steps.
  const model::StateSpaceXd truth = test::paperModel();
  const Dataset est = test::simulateDataset(truth, kTs, test::randomPwm(kN, 61),
                                            Eigen::Vector2d(0.01, 0.01), 62);
  SubspaceOptions so;
  so.order = 2;
  Expected<SubspaceResult> s = subspaceIdentify(est, so);
  ASSERT_TRUE(s.ok()) << s.error().message;
  Expected<PemResult> free = pemRefine(s->model, est.u, est.y, kTs);
  ASSERT_TRUE(free.ok()) << free.error().message;
  ASSERT_GE(free->iterations, 2);
  ASSERT_LT(free->cost, 0.99 * free->initial_cost);

  // From the optimum, challenged by the worse start: the optimum is returned as it came, after
  // two passes (its cost, the challenger's) and no step.
  PemOptions po;
  po.challenger = s->model;
  Expected<PemResult> kept = pemRefine(free->continuous, est.u, est.y, kTs, po);
  ASSERT_TRUE(kept.ok()) << kept.error().message;
  EXPECT_TRUE(kept->converged);
  EXPECT_EQ(kept->iterations, 0);
  EXPECT_EQ(kept->evaluations, 2);
  EXPECT_EQ(kept->cost, kept->initial_cost);
  EXPECT_NEAR(kept->cost, free->cost, 1e-9 * free->cost);

  // From the start, challenged by the optimum (which lowers the cost): the search runs as it
  // does without a challenger, one pass more.
  po.challenger = free->continuous;
  Expected<PemResult> run = pemRefine(s->model, est.u, est.y, kTs, po);
  ASSERT_TRUE(run.ok()) << run.error().message;
  EXPECT_EQ(run->iterations, free->iterations);
  EXPECT_EQ(run->cost, free->cost);
  EXPECT_EQ(run->evaluations, free->evaluations + 1);

  // A challenger of another order, or with prediction focus, is refused by name.
  PemOptions other;
  other.challenger = truth;
  Expected<PemResult> b = pemRefine(s->model, est.u, est.y, kTs, other);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().code, ErrorCode::kDimensionMismatch);
  EXPECT_NE(b.error().message.find("challenger's nx, nu and ny"), std::string::npos)
      << b.error().message;
  other.challenger = s->model;
  other.focus = Focus::kPrediction;
  b = pemRefine(s->model, est.u, est.y, kTs, other);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(b.error().message.find("challenger is for simulation focus only"), std::string::npos)
      << b.error().message;
}

TEST(IdentRecovery, ThePinnedSearchWhitensFromTheStartsX0) {
  // An integrator pinned: the pinned model is costed by the first pass anyway, so with the
  // start's own least-squares x0 given the initial model is not costed. Everything else is
  // the same search: the same steps to the rounding of the two least squares for x0.
  const model::StateSpaceXd truth = integratorPlant();
  const Dataset est = test::simulateDataset(truth, kTs, test::randomPwm(kN, 71, 1.0),
                                            Eigen::Vector2d(0.02, 0.02), 72);
  SubspaceOptions so;
  so.order = 2;
  Expected<SubspaceResult> s = subspaceIdentify(est, so);
  ASSERT_TRUE(s.ok()) << s.error().message;
  PemOptions po;
  po.integrators = 1;
  Expected<PemResult> plain = pemRefine(s->model, est.u, est.y, kTs, po);
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  po.initial_x0 = s->x0;
  Expected<PemResult> given = pemRefine(s->model, est.u, est.y, kTs, po);
  ASSERT_TRUE(given.ok()) << given.error().message;
  EXPECT_EQ(given->evaluations, plain->evaluations - 1);
  EXPECT_EQ(given->iterations, plain->iterations);
  EXPECT_NEAR(given->cost, plain->cost, 1e-9 * plain->cost);
  EXPECT_NEAR(given->initial_cost, plain->initial_cost, 1e-9 * plain->initial_cost);
  EXPECT_EQ(poleNearestZero(given->continuous), 0.0);
  // An x0 of the wrong size is refused by name.
  po.initial_x0 = Eigen::VectorXd::Zero(3);
  Expected<PemResult> sized = pemRefine(s->model, est.u, est.y, kTs, po);
  ASSERT_FALSE(sized.ok());
  EXPECT_EQ(sized.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(sized.error().message.find("initial_x0 needs nx finite entries"), std::string::npos)
      << sized.error().message;
}

TEST(IdentRecovery, WeightingsAndFactorisationsAgreeOnExactData) {
  const model::StateSpaceXd truth = test::paperModel();
  const Dataset est = test::simulateDataset(truth, kTs, test::randomPwm(kN, 41), {}, 0);
  const Dataset val = test::simulateDataset(truth, kTs, test::randomPwm(kN, 42), {}, 0);
  for (Weighting w : {Weighting::kMoesp, Weighting::kN4sid, Weighting::kCva}) {
    for (Factorisation f : {Factorisation::kCorrelation, Factorisation::kQr}) {
      SubspaceOptions so;
      so.weighting = w;
      so.factorisation = f;
      so.block_size = 500;  // several blocks
      Expected<SubspaceResult> s = subspaceIdentify(est, so);
      ASSERT_TRUE(s.ok()) << s.error().message;
      EXPECT_EQ(s->order, 4) << weightingName(w);
      EXPECT_GE(heldOutFit(s->model, val).minCoeff(), 99.0)
          << weightingName(w) << " " << static_cast<int>(f);
    }
  }
}

}  // namespace
}  // namespace motorlab::ident
