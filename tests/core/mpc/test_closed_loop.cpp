// Closed loop: the paper's model (Eq. 1) under the Table 1 MPC, with the sensorless estimator;
// and the unconstrained loop's poles against a reference built in other coordinates
// (tests/core/golden/gen_core_golden.py, loop_radius), with a plant on which Table 1's horizon
// is too short, closed in simulation.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "core/estimate/sensorless.hpp"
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

sig::ReferenceSpec<double> sine2m() {
  sig::ReferenceSpec<double> r;
  r.kind = sig::ReferenceKind::kSine;
  r.amplitude = 2.0;
  r.period = 10.0;
  return r;
}

double maxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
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

TEST(ClosedLoop, GivenTable1MpcWhenA2mStepThenItSettlesWithZeroErrorWithinTheDutyLimits) {
  // GIVEN the paper's model and the Table 1 MPC with duty limits -100..100 %
  sig::ReferenceSpec<double> step;  // 2 m step at t = 0
  mpc::ClosedLoopOptions opt;
  opt.duration = 40.0;
  mpc::ClosedLoopTrace trace;
  // WHEN it tracks a 2 m step
  ASSERT_TRUE(mpc::simulateClosedLoop(discretePaper(), {}, step, opt, trace).ok());
  // THEN it lands on 2 m with no steady-state error (the embedded integrator) ...
  const auto m = sig::stepMetrics(trace.position.data(), trace.position.size(), 0.02, 0.0, 2.0);
  EXPECT_NEAR(trace.position.back(), 2.0, 1e-6);
  EXPECT_LT(std::abs(m.finalError), 1e-5);
  // ... with the response this model gives (overshoot ~28 %, as the paper-model notes say) ...
  EXPECT_GT(m.overshoot, 20.0);
  EXPECT_LT(m.overshoot, 35.0);
  EXPECT_LT(m.riseTime, 1.5);
  EXPECT_GT(m.settlingTime, 0.0);
  EXPECT_LT(m.settlingTime, 12.0);
  // ... and the duty never leaves its limits although it comes close.
  EXPECT_LE(maxAbs(trace.u), 100.0);
  EXPECT_GT(maxAbs(trace.u), 90.0);
  EXPECT_EQ(trace.cappedSteps, 0);
}

TEST(ClosedLoop, GivenAnInputOffsetWhenA2mStepThenItLandsWithTheDutyShiftedByTheOffset) {
  // GIVEN the paper's model acting on u - u0 with u0 = 3 % (a friction-like offset), and the
  // same model without one
  sig::ReferenceSpec<double> step;
  mpc::ClosedLoopOptions plain;
  plain.duration = 40.0;
  mpc::ClosedLoopOptions offset = plain;
  offset.input_offset = Eigen::VectorXd::Constant(1, 3.0);
  mpc::ClosedLoopTrace a, b;
  // WHEN the Table 1 MPC tracks a 2 m step on each
  ASSERT_TRUE(mpc::simulateClosedLoop(discretePaper(), {}, step, plain, a).ok());
  ASSERT_TRUE(mpc::simulateClosedLoop(discretePaper(), {}, step, offset, b).ok());
  // THEN both land on 2 m, and the duty that holds it differs by exactly the offset: the plant
  // and the estimator both saw u - u0, and the embedded integrator found u0.
  EXPECT_NEAR(a.position.back(), 2.0, 1e-5);
  EXPECT_NEAR(b.position.back(), 2.0, 1e-5);
  EXPECT_NEAR(b.u.back() - a.u.back(), 3.0, 1e-5);
  // A wrong-sized offset is refused by name.
  offset.input_offset = Eigen::VectorXd::Zero(2);
  const motorlab::Status s = mpc::simulateClosedLoop(discretePaper(), {}, step, offset, b);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message).find("input_offset"), std::string::npos);
}

TEST(ClosedLoop, GivenTheSineWhenPreviewIsOnThenTheErrorDrops) {
  mpc::ClosedLoopOptions opt;
  opt.duration = 30.0;
  mpc::ClosedLoopTrace plain, preview;
  ASSERT_TRUE(mpc::simulateClosedLoop(discretePaper(), {}, sine2m(), opt, plain).ok());
  opt.preview = true;
  ASSERT_TRUE(mpc::simulateClosedLoop(discretePaper(), {}, sine2m(), opt, preview).ok());
  const std::size_t skip = 500;  // after the first period
  const double rmsPlain = sig::rmsError(plain.position.data(), plain.reference.data(), plain.position.size(), skip);
  const double rmsPreview = sig::rmsError(preview.position.data(), preview.reference.data(), preview.position.size(), skip);
  // Tracks: the error is a lag, well below the 2 m amplitude (1.41 m RMS of the sine itself).
  EXPECT_LT(rmsPlain, 0.6);
  // Preview at least halves it.
  EXPECT_LT(rmsPreview, 0.5 * rmsPlain);
  EXPECT_LE(maxAbs(preview.u), 100.0);
}

TEST(ClosedLoop, FloatDeviceAndDoubleHostAgreeOver500Steps) {
  // The same loop written out: the device configuration in float against the host in double.
  auto host = std::make_unique<mpc::HostMpc>();
  auto dev = std::make_unique<mpc::DeviceMpc>();
  mpc::HostMpc::Model hm;
  mpc::DeviceMpc::Model dm;
  ASSERT_TRUE(model::c2dZoh(model::paperModel<mpc::HostMpc::Model>(), 0.02, hm).ok());
  ASSERT_TRUE(model::c2dZoh(model::paperModel<mpc::DeviceMpc::Model>(), 0.02f, dm).ok());
  ASSERT_TRUE(host->setup(hm, {}).ok());
  ASSERT_TRUE(dev->setup(dm, {}).ok());
  motorlab::estimate::SensorlessEstimator<double, 8, 1, 2> he;
  motorlab::estimate::SensorlessEstimator<float, 6, 1, 2> de;
  ASSERT_TRUE(he.setup(hm).ok());
  ASSERT_TRUE(de.setup(dm).ok());
  mpc::HostMpc::Result hr;
  mpc::DeviceMpc::Result dr;
  double worstU = 0, worstY = 0;
  for (int k = 0; k < 500; ++k) {
    const double r = k < 250 ? 2.0 : -1.0;
    mpc::HostMpc::OutputVector hrf(2);
    hrf << r, 0.0;
    mpc::DeviceMpc::OutputVector drf(2);
    drf << static_cast<float>(r), 0.0f;
    ASSERT_TRUE(host->step(he.delta(), he.output(), hrf, hr).ok());
    ASSERT_TRUE(dev->step(de.delta(), de.output(), drf, dr).ok());
    worstU = std::max(worstU, std::abs(hr.u[0] - dr.u[0]));
    worstY = std::max(worstY, std::abs(he.output()[0] - de.output()[0]));
    ASSERT_TRUE(he.propagate(hr.u).ok());
    ASSERT_TRUE(de.propagate(dr.u).ok());
  }
  // Stated tolerance: 0.5 % duty and 5 mm of position over a 2 m / 3 m manoeuvre.
  EXPECT_LT(worstU, 0.5);
  EXPECT_LT(worstY, 5e-3);
  RecordProperty("worst_duty_difference", std::to_string(worstU));
  RecordProperty("worst_position_difference", std::to_string(worstY));
}

TEST(ClosedLoop, RetuneWhileRunningIsBumpless) {
  auto c = std::make_unique<mpc::HostMpc>();
  mpc::HostMpc::Model m;
  ASSERT_TRUE(model::c2dZoh(model::paperModel<mpc::HostMpc::Model>(), 0.02, m).ok());
  mpc::HostMpc::Config cfg;
  cfg.duMin = mpc::HostMpc::InputVector::Constant(1, -5.0);
  cfg.duMax = mpc::HostMpc::InputVector::Constant(1, 5.0);
  ASSERT_TRUE(c->setup(m, cfg).ok());
  motorlab::estimate::SensorlessEstimator<double, 8, 1, 2> est;
  ASSERT_TRUE(est.setup(m).ok());
  mpc::HostMpc::OutputVector r(2);
  r << 2.0, 0.0;
  mpc::HostMpc::Result res;
  double last = 0;
  for (int k = 0; k < 200; ++k) {
    if (k == 100) {
      cfg.inputWeight = 0.01;  // a much more aggressive controller, mid-manoeuvre
      ASSERT_TRUE(c->setup(m, cfg).ok());
    }
    ASSERT_TRUE(c->step(est.delta(), est.output(), r, res).ok());
    if (k == 100) {
      EXPECT_LE(std::abs(res.u[0] - last), 5.0 + 1e-9);
    }
    last = res.u[0];
    ASSERT_TRUE(est.propagate(res.u).ok());
  }
}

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
