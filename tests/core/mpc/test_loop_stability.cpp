// The unconstrained receding-horizon loop on its design model: its poles against a reference
// built in other coordinates (tests/core/golden/gen_core_golden.py, loop_radius), and a plant
// on which Table 1's horizon is too short, closed in simulation.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/model/paper_model.hpp"
#include "core/mpc/closed_loop.hpp"
#include "core/signal/metrics.hpp"
#include "golden_core.hpp"

namespace mpc = motorlab::mpc;
namespace model = motorlab::model;
namespace sig = motorlab::signal;

namespace {

model::StateSpaceXd discretePaper() {
  model::StateSpaceXd d;
  EXPECT_TRUE(model::c2dZoh(model::paperModel<model::StateSpaceXd>(), 0.02, d).ok());
  return d;
}

// The slow motor of the reference: position and speed, tau 1 s, 0.02 m/s per % duty.
model::StateSpaceXd slowMotor() {
  model::StateSpaceXd d;
  d.A = Eigen::Map<const Eigen::Matrix<double, 2, 2, Eigen::RowMajor>>(golden::kSlowAd);
  d.B = Eigen::Map<const Eigen::Vector2d>(golden::kSlowBd);
  d.C = Eigen::Matrix2d::Identity();
  d.D = Eigen::Vector2d::Zero();
  d.ts = 0.02;
  return d;
}

}  // namespace

TEST(LoopStability, Table1OnThePaperModelHasTheReferenceRadiusAndNxPlusNuPoles) {
  // GIVEN the paper's model (4 states, position and speed out, one input) and Table 1
  mpc::HostMpc::Config table1;
  Eigen::VectorXcd poles;
  // WHEN the loop's poles are found
  ASSERT_TRUE(mpc::unconstrainedLoopPoles(discretePaper(), table1, poles).ok());
  // THEN nx + nu = 5 remain (the unweighted speed's consistency pole is left out) and the
  // largest is the reference's, stable.
  EXPECT_EQ(poles.size(), 5);
  EXPECT_NEAR(poles.cwiseAbs().maxCoeff(), golden::kLoopPaperRadius, 1e-9);
  EXPECT_LT(poles.cwiseAbs().maxCoeff(), 1.0);
  // And with the speed weighted too, where no gain column is zero to show which pole to drop.
  mpc::HostMpc::Config both;
  both.outputWeight.resize(2);
  both.outputWeight << 1.0, 0.5;
  double radius = 0;
  ASSERT_TRUE(mpc::unconstrainedLoopRadius(discretePaper(), both, radius).ok());
  EXPECT_NEAR(radius, golden::kLoopPaperBothRadius, 1e-9);
}

TEST(LoopStability, RandomModelsHaveTheRadiusOfTheLoopInThePlantsOwnCoordinates) {
  // GIVEN 40 random models of orders 1-4 with one or two outputs (some unweighted), horizons
  // 5-40, Nc 1-6, R 0.01-1, and their loops' radii built without the augmented model
  const int* dims = golden::kLoopDims;
  const double *a = golden::kLoopA, *b = golden::kLoopB, *c = golden::kLoopC, *q = golden::kLoopq;
  int unstable = 0;
  for (int i = 0; i < 40; ++i, dims += 4) {
    const int nx = dims[0], ny = dims[1];
    model::StateSpaceXd d;
    d.A = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(a, nx, nx);
    d.B = Eigen::Map<const Eigen::VectorXd>(b, nx);
    d.C = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(c, ny, nx);
    d.D = Eigen::VectorXd::Zero(ny);
    d.ts = 0.02;
    mpc::HostMpc::Config config;
    config.np = dims[2];
    config.nc = dims[3];
    config.outputWeight = Eigen::Map<const Eigen::VectorXd>(q, ny);
    config.inputWeight = q[ny];
    a += nx * nx;
    b += nx;
    c += ny * nx;
    q += ny + 1;
    // WHEN the C++ finds the loop's poles from the augmented form
    double radius = 0;
    ASSERT_TRUE(mpc::unconstrainedLoopRadius(d, config, radius).ok()) << "case " << i;
    // THEN the radius is the reference's
    EXPECT_NEAR(radius, golden::kLoopradius[i], 1e-7 * std::max(1.0, golden::kLoopradius[i]))
        << "case " << i << ": nx " << nx << ", ny " << ny;
    unstable += golden::kLoopradius[i] >= 1.0 ? 1 : 0;
  }
  // The sample holds both kinds (a sweep of stable loops only would not test the verdict).
  EXPECT_GT(unstable, 0);
  EXPECT_LT(unstable, 40);
}

TEST(LoopStability, OnASlowMotorNp30IsUnstableAndTheShortestStableHorizonIsFound) {
  // GIVEN a motor with a 1 s mechanical time constant and Table 1
  const model::StateSpaceXd motor = slowMotor();
  mpc::HostMpc::Config table1;
  // WHEN the loop at Np 30 is analysed
  double radius = 0;
  ASSERT_TRUE(mpc::unconstrainedLoopRadius(motor, table1, radius).ok());
  // THEN a pole lies outside the unit circle, as the reference has it, and the shortest stable
  // horizon is the reference's
  EXPECT_NEAR(radius, golden::kSlowRadiusNp30, 1e-9);
  EXPECT_GT(radius, 1.0);
  double stableRadius = 0;
  EXPECT_EQ(mpc::shortestStableHorizon(motor, table1, 60, &stableRadius),
            golden::kSlowStableFromNp);
  EXPECT_LT(stableRadius, 1.0);
  // No horizon up to 40 holds it.
  EXPECT_EQ(mpc::shortestStableHorizon(motor, table1, 40), 0);
}

TEST(LoopStability, TheVerdictIsWhatTheClosedLoopDoes) {
  // GIVEN the slow motor and a 0.5 m step, closed for 120 s at Np 30 and at Np 60
  const model::StateSpaceXd motor = slowMotor();
  sig::ReferenceSpec<double> step;
  step.amplitude = 0.5;
  mpc::ClosedLoopOptions opt;
  opt.duration = 120.0;
  const auto lastError = [](const mpc::ClosedLoopTrace& t) {
    double e = 0;
    for (std::size_t k = t.position.size() - 1000; k < t.position.size(); ++k)
      e = std::max(e, std::abs(t.position[k] - 0.5));
    return e;
  };
  mpc::HostMpc::Config config;
  mpc::ClosedLoopTrace np30, np60;
  ASSERT_TRUE(mpc::simulateClosedLoop(motor, config, step, opt, np30).ok());
  config.np = 60;
  double radius60 = 0;
  ASSERT_TRUE(mpc::unconstrainedLoopRadius(motor, config, radius60).ok());
  ASSERT_LT(radius60, 1.0);
  ASSERT_TRUE(mpc::simulateClosedLoop(motor, config, step, opt, np60).ok());
  // THEN at Np 30 the wheel is still swinging by more than the step in the last 20 s, and at
  // Np 60 it has landed
  EXPECT_GT(lastError(np30), 0.5);
  EXPECT_LT(lastError(np60), 0.005);
}

TEST(LoopStability, ASettingTheMpcRefusesIsRefusedByName) {
  mpc::HostMpc::Config bad;
  bad.np = 3;
  bad.nc = 4;  // more moves than the horizon
  Eigen::VectorXcd poles;
  const motorlab::Status s = mpc::unconstrainedLoopPoles(discretePaper(), bad, poles);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message).find("Nc"), std::string::npos) << s.message;
}
