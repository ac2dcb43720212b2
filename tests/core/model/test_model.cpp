#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "../test_util.hpp"
#include "core/model/analysis.hpp"
#include "core/model/paper_model.hpp"
#include "golden_core.hpp"

using motorlab::ErrorCode;
using motorlab::Status;
using motorlab::model::StateSpaceXd;
using motorlab::test::fromRowMajor;
using motorlab::test::maxAbsDiff;
namespace model = motorlab::model;

namespace {
StateSpaceXd paper() { return model::paperModel<StateSpaceXd>(); }
}  // namespace

TEST(PaperModel, MatchesTheJsonTheGoldenScriptsRead) {
  const StateSpaceXd m = paper();
  EXPECT_EQ(maxAbsDiff(m.A, fromRowMajor(golden::kPaperA, 4, 4)), 0.0);
  EXPECT_EQ(maxAbsDiff(m.B, fromRowMajor(golden::kPaperB, 4, 1)), 0.0);
  EXPECT_EQ(maxAbsDiff(m.C, fromRowMajor(golden::kPaperC, 2, 4)), 0.0);
}

TEST(C2d, ZohOfThePaperModelMatchesScipyExpm) {
  StateSpaceXd d;
  ASSERT_TRUE(model::c2dZoh(paper(), 0.02, d).ok());
  EXPECT_LT(maxAbsDiff(d.A, fromRowMajor(golden::kPaperAd, 4, 4)), 1e-13);
  EXPECT_LT(maxAbsDiff(d.B, fromRowMajor(golden::kPaperBd, 4, 1)), 1e-14);
  EXPECT_DOUBLE_EQ(d.ts, 0.02);
  EXPECT_EQ(maxAbsDiff(d.C, paper().C), 0.0);
}

TEST(C2d, FloatFixedSizeAgreesWithDouble) {
  using Device = model::StateSpace<float, 6, 1, 2>;
  Device c = model::paperModel<Device>();
  Device d;
  ASSERT_TRUE(model::c2dZoh(c, 0.02f, d).ok());
  EXPECT_LT(maxAbsDiff(d.A, fromRowMajor(golden::kPaperAd, 4, 4)), 2e-6);
  EXPECT_LT(maxAbsDiff(d.B, fromRowMajor(golden::kPaperBd, 4, 1)), 2e-7);
}

TEST(C2d, LargeNormNeedsSquaringAndStaysAccurate) {
  // A stiff diagonal system: exp(-500 * 0.02) = exp(-10).
  StateSpaceXd c;
  c.A = Eigen::MatrixXd::Identity(2, 2) * -500.0;
  c.A(1, 1) = 3.0;
  c.B = Eigen::MatrixXd::Ones(2, 1);
  c.C = Eigen::MatrixXd::Identity(2, 2);
  c.D = Eigen::MatrixXd::Zero(2, 1);
  StateSpaceXd d;
  ASSERT_TRUE(model::c2dZoh(c, 0.02, d).ok());
  EXPECT_NEAR(d.A(0, 0), std::exp(-10.0), 1e-15);
  EXPECT_NEAR(d.A(1, 1), std::exp(0.06), 1e-14);
  EXPECT_NEAR(d.B(0, 0), (1 - std::exp(-10.0)) / 500.0, 1e-16);
  EXPECT_NEAR(d.B(1, 0), (std::exp(0.06) - 1) / 3.0, 1e-15);
}

TEST(C2d, RejectsBadInputByName) {
  StateSpaceXd d;
  StateSpaceXd c = paper();
  Status s = model::c2dZoh(c, -0.02, d);
  EXPECT_EQ(s.code, ErrorCode::kInvalidArgument);
  EXPECT_NE(std::strstr(s.message, "Ts"), nullptr);
  c.A(1, 2) = std::numeric_limits<double>::quiet_NaN();
  s = model::c2dZoh(c, 0.02, d);
  EXPECT_EQ(s.code, ErrorCode::kNotFinite);
  EXPECT_NE(std::strstr(s.message, "A"), nullptr);
  c = paper();
  c.B = Eigen::MatrixXd::Ones(3, 1);
  s = model::c2dZoh(c, 0.02, d);
  EXPECT_EQ(s.code, ErrorCode::kDimensionMismatch);
  EXPECT_NE(std::strstr(s.message, "B"), nullptr);
}

TEST(D2c, RoundTripRecoversThePaperModel) {
  StateSpaceXd d, back;
  ASSERT_TRUE(model::c2dZoh(paper(), 0.02, d).ok());
  ASSERT_TRUE(model::d2cZoh(d, back).ok());
  EXPECT_LT(maxAbsDiff(back.A, paper().A), 1e-9);
  EXPECT_LT(maxAbsDiff(back.B, paper().B), 1e-11);
  EXPECT_EQ(back.ts, 0.0);
}

TEST(D2c, RefusesANegativeRealPole) {
  StateSpaceXd d;
  d.A = Eigen::MatrixXd::Identity(2, 2) * 0.5;
  d.A(1, 1) = -0.3;
  d.B = Eigen::MatrixXd::Ones(2, 1);
  d.C = Eigen::MatrixXd::Ones(1, 2);
  d.D = Eigen::MatrixXd::Zero(1, 1);
  d.ts = 0.02;
  StateSpaceXd c;
  const motorlab::Status s = model::d2cZoh(d, c);
  EXPECT_EQ(s.code, ErrorCode::kUnsupported);
  EXPECT_NE(std::strstr(s.message, "negative real"), nullptr);
}

TEST(Analysis, PolesDcGainAndStabilityOfThePaperModel) {
  const StateSpaceXd m = paper();
  Eigen::VectorXcd p = model::poles(m);
  std::sort(p.data(), p.data() + p.size(), [](auto a, auto b) {
    return a.real() < b.real() || (a.real() == b.real() && a.imag() < b.imag());
  });
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(p[i].real(), golden::kPaperPolesRe[i], 1e-9);
    EXPECT_NEAR(p[i].imag(), golden::kPaperPolesIm[i], 1e-9);
  }
  EXPECT_TRUE(model::isStable(m));  // the slow pole at -0.00244 is still in the left half plane
  Eigen::MatrixXd g;
  ASSERT_TRUE(model::dcGain(m, g).ok());
  EXPECT_NEAR(g(0, 0), golden::kPaperDcGain[0], 1e-6 * std::abs(golden::kPaperDcGain[0]));
  EXPECT_NEAR(g(1, 0), golden::kPaperDcGain[1], 1e-9);
  EXPECT_NEAR(g(1, 0), 0.0587, 5e-4);  // speed gain [m/s per %]: 5.9 m/s at 100 %
}

TEST(Analysis, AnIntegratorIsNeitherStableNorHasADcGain) {
  StateSpaceXd m;
  m.A = Eigen::MatrixXd::Zero(2, 2);
  m.A(0, 1) = 1.0;
  m.A(1, 1) = -2.0;
  m.B = Eigen::MatrixXd::Zero(2, 1);
  m.B(1, 0) = 1.0;
  m.C = Eigen::MatrixXd::Identity(2, 2);
  m.D = Eigen::MatrixXd::Zero(2, 1);
  EXPECT_FALSE(model::isStable(m));
  Eigen::MatrixXd g;
  const motorlab::Status s = model::dcGain(m, g);
  EXPECT_EQ(s.code, ErrorCode::kSingular);
  EXPECT_NE(std::strstr(s.message, "integrator"), nullptr);
}

TEST(Analysis, SimulateMatchesTheRecursionAndChecksSizes) {
  StateSpaceXd d;
  ASSERT_TRUE(model::c2dZoh(paper(), 0.02, d).ok());
  Eigen::MatrixXd u = Eigen::MatrixXd::Constant(1, 100, 50.0);
  Eigen::MatrixXd y;
  Eigen::VectorXd xEnd;
  ASSERT_TRUE(model::simulate(d, u, Eigen::VectorXd::Zero(4), y, &xEnd).ok());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(4);
  for (int k = 0; k < 100; ++k) x = d.A * x + d.B * 50.0;
  EXPECT_LT((xEnd - x).norm(), 1e-9);
  EXPECT_LT(std::abs(y(1, 99) - (d.C * (d.A.inverse() * (x - d.B * 50.0)))(1)), 1e-9);
  EXPECT_EQ(model::simulate(d, Eigen::MatrixXd::Zero(2, 5), Eigen::VectorXd::Zero(4), y).code,
            ErrorCode::kDimensionMismatch);
}
