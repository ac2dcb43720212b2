// Validation figures, bad identification problems, and model files / exports.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <charconv>
#include "core/ident/model_file.hpp"
#include "core/ident/identify.hpp"
#include "core/ident/subspace.hpp"
#include "core/ident/validate.hpp"
#include "ident_test_util.hpp"

namespace motorlab::ident {
namespace {

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(IdentValidate, FitAndRmseFollowTheirDefinitions) {
  Eigen::MatrixXd y(2, 4), yh(2, 4);
  y << 1, 2, 3, 4, 0, 0, 1, 1;
  yh << 1, 2, 3, 5, 0, 0, 1, 1;
  // ||y - mean|| = sqrt(1.5^2 * 2 + 0.5^2 * 2) = sqrt(5); ||e|| = 1.
  const Eigen::VectorXd f = fitPercent(y, yh);
  EXPECT_NEAR(f[0], 100.0 * (1.0 - 1.0 / std::sqrt(5.0)), 1e-12);
  EXPECT_DOUBLE_EQ(f[1], 100.0);
  const Eigen::VectorXd r = rmse(y, yh);
  EXPECT_DOUBLE_EQ(r[0], 0.5);
  EXPECT_DOUBLE_EQ(r[1], 0.0);
}

TEST(IdentValidate, ResidualWhitenessAndCrossCorrelationBands) {
  const Eigen::Index n = 4000;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  Eigen::MatrixXd u(1, n), white(1, n), coloured(1, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    u(0, k) = g(rng);
    white(0, k) = g(rng);
  }
  for (Eigen::Index k = 0; k < n; ++k)
    coloured(0, k) = white(0, k) + (k >= 2 ? 0.8 * u(0, k - 2) : 0.0);
  Expected<ResidualAnalysis> w = analyseResiduals(white, u, 20);
  ASSERT_TRUE(w.ok());
  EXPECT_NEAR(w->band, 2.576 / std::sqrt(4000.0), 1e-12);
  EXPECT_DOUBLE_EQ(w->autocorrelation(0, 0), 1.0);
  EXPECT_LE(w->auto_outside[0], 0.1);
  EXPECT_LE(w->cross_outside[0], 0.1);
  Expected<ResidualAnalysis> c = analyseResiduals(coloured, u, 20);
  ASSERT_TRUE(c.ok());
  // e(t) depends on u(t - 2): the cross-correlation at lag +2 is far outside the band.
  EXPECT_GT(c->crosscorrelation(0, 20 + 2), 5 * c->band);
  EXPECT_FALSE(analyseResiduals(white, u, 0).ok());
}

TEST(IdentValidate, KStepPredictionBetweenOneStepAndSimulation) {
  const model::StateSpaceXd truth = test::paperModel();
  const Dataset d =
      test::simulateDataset(truth, 0.02, test::randomPwm(1500, 5), Eigen::Vector2d(0.5, 0.01), 6);
  model::StateSpaceXd dm;
  ASSERT_TRUE(model::c2dZoh(truth, 0.02, dm).ok());
  // A deliberately wrong model (input gain off by 10 %) with a steady-state Kalman predictor
  // gain from the Riccati recursion (process noise on the input channel, measurement noise).
  dm.B *= 1.1;
  Eigen::MatrixXd p = Eigen::MatrixXd::Identity(4, 4);
  const Eigen::MatrixXd q = dm.B * dm.B.transpose() * 25.0;
  const Eigen::Matrix2d r = Eigen::Vector2d(0.25, 1e-4).asDiagonal();
  Eigen::MatrixXd k;
  for (int it = 0; it < 3000; ++it) {
    const Eigen::MatrixXd s = dm.C * p * dm.C.transpose() + r;
    k = dm.A * p * dm.C.transpose() * s.inverse();
    p = dm.A * p * dm.A.transpose() + q - k * s * k.transpose();
  }
  Expected<Comparison> sim = compare(dm, d.u, d.y);
  Expected<Comparison> p1 = compare(dm, d.u, d.y, 1, k);
  Expected<Comparison> p10 = compare(dm, d.u, d.y, 10, k);
  Expected<Comparison> zero_gain = compare(dm, d.u, d.y, 5, Eigen::MatrixXd::Zero(4, 2));
  ASSERT_TRUE(sim.ok() && p1.ok() && p10.ok() && zero_gain.ok());
  EXPECT_GT(p1->fit[0], p10->fit[0]);
  EXPECT_GT(p10->fit[0], sim->fit[0]);
  EXPECT_NEAR(zero_gain->fit[0], sim->fit[0], 1e-6);  // K = 0: prediction is simulation
}

TEST(IdentBadInput, ConstantInputIsNotPersistentlyExciting) {
  Dataset d = test::simulateDataset(test::paperModel(), 0.02,
                                    Eigen::MatrixXd::Constant(1, 600, 20.0), {}, 0);
  Expected<SubspaceResult> s = subspaceIdentify(d, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.error().message, "input 'u0' is constant: not persistently exciting"))
      << s.error().message;
  Expected<IdentifyResult> r = identify(d, {});
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(contains(r.error().message, "constant")) << r.error().message;
}

TEST(IdentBadInput, SingleSineIsNotPersistentlyExciting) {
  Eigen::MatrixXd u(1, 800);
  for (Eigen::Index k = 0; k < u.cols(); ++k)
    u(0, k) = 30.0 * std::sin(0.3 * static_cast<double>(k));
  Dataset d = test::simulateDataset(test::paperModel(), 0.02, u, {}, 0);
  Expected<SubspaceResult> s = subspaceIdentify(d, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.error().message, "not persistently exciting of order 30"))
      << s.error().message;
  EXPECT_TRUE(contains(s.error().message, "rank 2 of 30")) << s.error().message;
}

TEST(IdentBadInput, OutputsThatIgnoreTheInputAreSingular) {
  Dataset d = test::simulateDataset(test::paperModel(), 0.02, test::randomPwm(600, 3), {}, 0);
  d.y.setZero();
  Expected<SubspaceResult> s = subspaceIdentify(d, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kSingular);
  EXPECT_TRUE(contains(s.error().message, "do not respond to the inputs")) << s.error().message;
}

TEST(IdentBadInput, NonFiniteDataAndBadOptions) {
  Dataset d = test::simulateDataset(test::paperModel(), 0.02, test::randomPwm(600, 3), {}, 0);
  d.y(1, 17) = std::numeric_limits<double>::infinity();
  Expected<SubspaceResult> s = subspaceIdentify(d, {});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kNotFinite);
  EXPECT_TRUE(contains(s.error().message, "output 'y1' has a NaN or inf")) << s.error().message;
  d.y(1, 17) = 0;
  SubspaceOptions so;
  so.order = 40;
  so.horizon = 15;
  Expected<SubspaceResult> o = subspaceIdentify(d, so);
  ASSERT_FALSE(o.ok());
  EXPECT_TRUE(contains(o.error().message, "order 40 needs horizon * ny > order"))
      << o.error().message;
}

TEST(IdentBadInput, ModelThatWillNotConvertToContinuousTime) {
  // A z-pole at -0.5 has no continuous-time ZOH equivalent: PEM refuses it by name.
  model::StateSpaceXd dm;
  dm.A = Eigen::MatrixXd::Constant(1, 1, -0.5);
  dm.B = Eigen::MatrixXd::Ones(1, 1);
  dm.C = Eigen::MatrixXd::Ones(1, 1);
  dm.D = Eigen::MatrixXd::Zero(1, 1);
  dm.ts = 0.02;
  const Eigen::MatrixXd u = test::randomPwm(400, 9);
  Eigen::MatrixXd y;
  ASSERT_TRUE(model::simulate(dm, u, Eigen::VectorXd::Zero(1), y).ok());
  Expected<PemResult> r = pemRefine(dm, u, y, 0.02, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kUnsupported);
  EXPECT_TRUE(contains(r.error().message, "negative real axis")) << r.error().message;
  // A continuous model whose ZOH overflows.
  model::StateSpaceXd ct = dm;
  ct.ts = 0;
  ct.A(0, 0) = 1e6;
  Expected<PemResult> big = pemRefine(ct, u, y, 0.02, {});
  ASSERT_FALSE(big.ok());
  EXPECT_TRUE(contains(big.error().message, "pem: ")) << big.error().message;
}

// An unstable model's regressors overflow over a long run: B, D, x0 by least squares and the
// comparison's initial state each end with a clear error, not a model or a fit (both test the
// normal equations' diagonal once per block of samples).
TEST(IdentBadInput, UnstableModelOverflowsWithAnError) {
  model::StateSpaceXd m;
  m.A = Eigen::MatrixXd::Constant(1, 1, 1.5);  // 1.5^2000 overflows a double
  m.B = Eigen::MatrixXd::Zero(1, 1);
  m.C = Eigen::MatrixXd::Ones(1, 1);
  m.D = Eigen::MatrixXd::Zero(1, 1);
  m.ts = 0.02;
  const Eigen::MatrixXd u = Eigen::MatrixXd::Ones(1, 2000), y = Eigen::MatrixXd::Ones(1, 2000);
  model::StateSpaceXd copy = m;
  Expected<LinearPart> lp = estimateLinearPart(copy, u, y);
  ASSERT_FALSE(lp.ok());
  EXPECT_EQ(lp.error().code, ErrorCode::kNotFinite);
  EXPECT_TRUE(contains(lp.error().message, "overflowed while estimating B, D, x0"))
      << lp.error().message;
  Expected<Comparison> c = compare(m, u, y);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().code, ErrorCode::kNotFinite);
  EXPECT_TRUE(contains(c.error().message, "simulation overflowed")) << c.error().message;
}

ModelFile exampleModel() {
  ModelFile m;
  m.continuous = test::paperModel();
  m.ts = 0.02;
  m.K = Eigen::MatrixXd::Constant(4, 2, 0.01);
  m.x0 = Eigen::VectorXd::LinSpaced(4, -1, 1);
  m.inputs = {{"duty", "%"}};
  m.outputs = {{"position", "m"}, {"speed", "m/s"}};
  m.fit_estimation = Eigen::Vector2d(99.5, 98.25);
  m.fit_validation = Eigen::Vector2d(97.0, 96.5);
  m.method = "MOESP i=15 + PEM (simulation focus)";
  m.dataset = {{"source", "simulated device"}, {"seed", "42"}};
  return m;
}

TEST(IdentModelFile, JsonRoundTripIsExact) {
  const ModelFile m = exampleModel();
  Expected<std::string> text = modelToJson(m);
  ASSERT_TRUE(text.ok()) << text.error().message;
  EXPECT_TRUE(contains(text.value(), "\"format\": \"motorlab-model\""));
  EXPECT_TRUE(contains(text.value(), "\"discrete\""));
  Expected<ModelFile> back = modelFromJson(text.value());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->continuous.A, m.continuous.A);
  EXPECT_EQ(back->continuous.C, m.continuous.C);
  EXPECT_EQ(back->K, m.K);
  EXPECT_EQ(back->x0, m.x0);
  EXPECT_EQ(back->ts, 0.02);
  EXPECT_EQ(back->outputs[1].unit, "m/s");
  EXPECT_EQ(back->fit_validation, m.fit_validation);
  EXPECT_EQ(back->method, m.method);
  ASSERT_EQ(back->dataset.size(), 2u);
  EXPECT_EQ(back->dataset[1].second, "42");
  const std::string path = ::testing::TempDir() + "ident_model.json";
  ASSERT_EQ(writeModelJson(m, path).code, ErrorCode::kOk);
  Expected<ModelFile> file = readModelJson(path);
  ASSERT_TRUE(file.ok()) << file.error().message;
  EXPECT_EQ(file->continuous.B, m.continuous.B);
  std::remove(path.c_str());
}

TEST(IdentModelFile, BadFilesNameTheProblem) {
  Expected<ModelFile> a = modelFromJson(
      "{\"format\": \"motorlab-model\", \"version\": 1, \"Ts_s\": 0.02,\n \"continuous\": {\"A\": [[1, 2], [3]]}}");
  ASSERT_FALSE(a.ok());
  EXPECT_TRUE(contains(a.error().message, "continuous.A")) << a.error().message;
  Expected<ModelFile> b = modelFromJson("{\"format\": \"other\"}");
  ASSERT_FALSE(b.ok());
  EXPECT_TRUE(contains(b.error().message, "expected 'motorlab-model'")) << b.error().message;
  Expected<ModelFile> c = modelFromJson("{\"format\": \"motorlab-model\",}");
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(contains(c.error().message, "line 1, column "))
      << c.error().message;  // where the parse error is
  Expected<ModelFile> d = modelFromJson(
      "{\"format\": \"motorlab-model\", \"version\": 1, \"Ts_s\": 0.02, \"continuous\": {\"A\": [[1]], \"B\": "
      "[[1], [2]], \"C\": [[1]], \"D\": [[0]]}}");
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(contains(d.error().message, "continuous.B: must be 1 x")) << d.error().message;
}

TEST(IdentModelFile, OctaveAndCExports) {
  const ModelFile m = exampleModel();
  Expected<std::string> oct = exportOctave(m);
  ASSERT_TRUE(oct.ok());
  EXPECT_TRUE(contains(oct.value(), "Ac = [-1.333, 7.031, -0.42, -3.491; "));
  EXPECT_TRUE(contains(oct.value(), "Ts = 0.02;"));
  EXPECT_TRUE(contains(oct.value(), "sysd = c2d(sysc, Ts, 'zoh');"));
  EXPECT_TRUE(contains(oct.value(), "sysc.OutputName = {'position', 'speed'};"));
  Expected<std::string> h = exportCHeader(m, "paper_model");
  ASSERT_TRUE(h.ok());
  EXPECT_TRUE(contains(h.value(), "#define PAPER_MODEL_NX 4"));
  EXPECT_TRUE(contains(h.value(), "static const double paper_model_A[16] = {"));
  EXPECT_TRUE(contains(h.value(), "static const double paper_model_ts = 0.02;"));
  Expected<model::StateSpaceXd> d = m.discrete();
  ASSERT_TRUE(d.ok());
  char shortest[32];  // the exports write each number in its shortest round-trip form
  const auto end = std::to_chars(shortest, shortest + sizeof shortest, d->A(0, 0)).ptr;
  EXPECT_TRUE(contains(h.value(), std::string(shortest, end)));
  Expected<std::string> bad = exportCHeader(m, "9lives");
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(contains(bad.error().message, "not a C identifier"));
}

}  // namespace
}  // namespace motorlab::ident
