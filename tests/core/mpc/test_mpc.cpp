// Design matrices and constrained moves of the Table 1 MPC against numpy/scipy golden values.
#include <gtest/gtest.h>

#include <memory>

#include "../test_util.hpp"
#include "core/model/paper_model.hpp"
#include "core/mpc/mpc.hpp"
#include "golden_core.hpp"

namespace mpc = motorlab::mpc;
namespace model = motorlab::model;
using motorlab::test::fromRowMajor;
using motorlab::test::maxAbsDiff;

namespace {

template <typename M>
typename M::Model discretePaper() {
  typename M::Model d;
  EXPECT_TRUE(model::c2dZoh(model::paperModel<typename M::Model>(), typename M::Scalar(0.02), d).ok());
  return d;
}

struct Table1 : ::testing::Test {
  std::unique_ptr<mpc::HostMpc> c = std::make_unique<mpc::HostMpc>();
  mpc::HostMpc::Config config;  // defaults are Table 1
  void SetUp() override { ASSERT_TRUE(c->setup(discretePaper<mpc::HostMpc>(), config).ok()); }
};

}  // namespace

TEST_F(Table1, DefaultsAreThePapersTable1) {
  EXPECT_EQ(c->np(), 30);
  EXPECT_EQ(c->nc(), 4);
  EXPECT_DOUBLE_EQ(c->config().inputWeight, 0.1);
  EXPECT_DOUBLE_EQ(c->config().outputWeight[0], 1.0);
  EXPECT_DOUBLE_EQ(c->config().outputWeight[1], 0.0);
  EXPECT_DOUBLE_EQ(c->config().uMin[0], -100.0);
  EXPECT_DOUBLE_EQ(c->config().uMax[0], 100.0);
  EXPECT_EQ(c->constraintCount(), 8);  // u <= 100 and u >= -100 over Nc = 4 moves
}

TEST_F(Table1, PredictionMatricesMatchWangsConstruction) {
  const auto f = fromRowMajor(golden::kF, golden::kFRows, golden::kFCols);
  const auto phi = fromRowMajor(golden::kPhi, golden::kPhiRows, golden::kPhiCols);
  ASSERT_EQ(c->F().rows(), 60);
  ASSERT_EQ(c->F().cols(), 6);
  ASSERT_EQ(c->Phi().cols(), 4);
  // Relative to the entries' size (F grows to ~1e2 through the position integrator); the
  // script forms matrix powers directly, we accumulate them, hence ~1e-11 and not 1e-15.
  EXPECT_LT(maxAbsDiff(c->F(), f) / f.cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT(maxAbsDiff(c->Phi(), phi) / phi.cwiseAbs().maxCoeff(), 1e-10);
  const auto h = fromRowMajor(golden::kH, 4, 4);
  EXPECT_LT(maxAbsDiff(c->H(), h) / h.cwiseAbs().maxCoeff(), 1e-10);
}

TEST_F(Table1, UnconstrainedGainsMatch) {
  const auto ky = fromRowMajor(golden::kKy, 1, 2);
  const auto kmpc = fromRowMajor(golden::kKmpc, 1, 6);
  EXPECT_LT(maxAbsDiff(c->Ky(), ky) / ky.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(maxAbsDiff(c->Kmpc(), kmpc) / kmpc.cwiseAbs().maxCoeff(), 1e-9);
  // Speed has no weight, so its reference has no gain.
  EXPECT_EQ(c->Ky()(0, 1), 0.0);
}

TEST_F(Table1, FirstMoveFromRestIsTheUnconstrainedOptimum) {
  mpc::HostMpc::StateVector dx = mpc::HostMpc::StateVector::Zero(4);
  mpc::HostMpc::OutputVector y = mpc::HostMpc::OutputVector::Zero(2), r(2);
  r << 2.0, 0.0;
  mpc::HostMpc::Result res;
  ASSERT_TRUE(c->step(dx, y, r, res).ok());
  EXPECT_EQ(res.status, mpc::SolveStatus::kUnconstrainedOptimal);
  EXPECT_NEAR(res.du[0], golden::kStepFreeDu[0], 1e-9);
  EXPECT_NEAR(res.u[0], golden::kStepFreeDu[0], 1e-9);
}

TEST_F(Table1, DutyBoundBindsAndTheMoveMatchesTheExactQp) {
  c->setLastInput(mpc::HostMpc::InputVector::Constant(1, -97.0));
  mpc::HostMpc::StateVector dx = mpc::HostMpc::StateVector::Zero(4);
  mpc::HostMpc::OutputVector y = mpc::HostMpc::OutputVector::Zero(2), r(2);
  r << 2.0, 0.0;
  mpc::HostMpc::Result res;
  ASSERT_TRUE(c->step(dx, y, r, res).ok());
  EXPECT_EQ(res.status, mpc::SolveStatus::kConverged);
  EXPECT_GT(res.activeConstraints, 0);
  EXPECT_NEAR(res.du[0], golden::kStepDuUBounded[0], 1e-6);
  EXPECT_NEAR(res.u[0], -97.0 + golden::kStepDuUBounded[0], 1e-6);
  EXPECT_LE(res.violation, 1e-7);
}

TEST(Mpc, RateBoundAndMidManoeuvreMovesMatchTheExactQp) {
  auto c = std::make_unique<mpc::HostMpc>();
  mpc::HostMpc::Config config;
  config.duMin = mpc::HostMpc::InputVector::Constant(1, -2.0);
  config.duMax = mpc::HostMpc::InputVector::Constant(1, 2.0);
  ASSERT_TRUE(c->setup(discretePaper<mpc::HostMpc>(), config).ok());
  EXPECT_EQ(c->constraintCount(), 16);
  mpc::HostMpc::OutputVector r(2);
  r << 2.0, 0.0;
  mpc::HostMpc::Result res;
  ASSERT_TRUE(c->step(mpc::HostMpc::StateVector::Zero(4), mpc::HostMpc::OutputVector::Zero(2), r, res).ok());
  EXPECT_NEAR(res.du[0], golden::kStepDuDuBounded[0], 1e-6);

  config.duMin[0] = -15.0;
  config.duMax[0] = 15.0;
  ASSERT_TRUE(c->setup(discretePaper<mpc::HostMpc>(), config).ok());
  c->setLastInput(mpc::HostMpc::InputVector::Constant(1, 90.0));
  mpc::HostMpc::StateVector dx(4);
  mpc::HostMpc::OutputVector y(2);
  dx << golden::kMidXa[0], golden::kMidXa[1], golden::kMidXa[2], golden::kMidXa[3];
  y << golden::kMidXa[4], golden::kMidXa[5];
  ASSERT_TRUE(c->step(dx, y, r, res).ok());
  EXPECT_NEAR(res.du[0], golden::kMidDu[0], 1e-6);
  EXPECT_LE(res.u[0], 100.0);
}

TEST(Mpc, FloatAndDoubleAgreeOnTheGains) {
  auto d = std::make_unique<mpc::HostMpc>();
  auto f = std::make_unique<mpc::DeviceMpc>();
  ASSERT_TRUE(d->setup(discretePaper<mpc::HostMpc>(), {}).ok());
  ASSERT_TRUE(f->setup(discretePaper<mpc::DeviceMpc>(), {}).ok());
  // Float keeps ~7 digits. H itself is well conditioned (cond ~1.1); the loss comes from the
  // model: the position row of C has entries ~100 that cancel to a DC gain of -7.3, and F
  // accumulates Aa^i over 30 steps. Stated tolerance 0.5 %; what it means for control is
  // checked by the 500-step closed-loop comparison.
  EXPECT_LT(maxAbsDiff(f->Ky(), d->Ky()) / d->Ky().cwiseAbs().maxCoeff(), 5e-3);
  EXPECT_LT(maxAbsDiff(f->Kmpc(), d->Kmpc()) / d->Kmpc().cwiseAbs().maxCoeff(), 5e-3);
}
