// step() and stepPreview() under Eigen's malloc blocker (EIGEN_RUNTIME_NO_MALLOC is defined for
// this whole test binary, and the implementation is instantiated here with its own maxima, so
// every Eigen expression on the step path is checked). Setup may allocate on the host.
#include <gtest/gtest.h>

#include <memory>

#include "core/estimate/kalman.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/model/paper_model.hpp"
#include "core/mpc/mpc_impl.hpp"

namespace mpc = motorlab::mpc;
namespace model = motorlab::model;

using TestMpc = mpc::Mpc<double, 7, 1, 2, 40, 8, 4>;
template class motorlab::mpc::Mpc<double, 7, 1, 2, 40, 8, 4>;

TEST(NoMalloc, MpcStepAndEstimatorsAllocateNothing) {
  TestMpc::Model m;
  ASSERT_TRUE(model::c2dZoh(model::paperModel<TestMpc::Model>(), 0.02, m).ok());
  auto c = std::make_unique<TestMpc>();
  TestMpc::Config cfg;
  cfg.duMin = TestMpc::InputVector::Constant(1, -10.0);
  cfg.duMax = TestMpc::InputVector::Constant(1, 10.0);
  cfg.yMin = TestMpc::OutputVector::Constant(2, -2.5);
  cfg.yMax = TestMpc::OutputVector::Constant(2, 2.5);
  cfg.outputConstraintSteps = 3;
  ASSERT_TRUE(c->setup(m, cfg).ok());
  motorlab::estimate::SensorlessEstimator<double, 7, 1, 2> est;
  ASSERT_TRUE(est.setup(m).ok());
  motorlab::estimate::KalmanEstimator<double, 7, 1, 2> kf;
  ASSERT_TRUE(kf.setup(m, {}).ok());
  TestMpc::OutputVector r(2), meas(1);
  TestMpc::PredVector traj(c->np() * 2);
  TestMpc::Result res;
  int constrainedSteps = 0;

  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 300; ++k) {
    r << (k < 150 ? 2.0 : -2.0), 0.0;
    for (int i = 0; i < c->np(); ++i) traj.segment(2 * i, 2) = r;
    const motorlab::Status s = (k % 2 == 0) ? c->step(est.delta(), est.output(), r, res)
                                            : c->stepPreview(est.delta(), est.output(), traj, res);
    ASSERT_TRUE(s.ok());
    constrainedSteps += res.status != mpc::SolveStatus::kUnconstrainedOptimal ? 1 : 0;
    ASSERT_TRUE(est.propagate(res.u).ok());
    meas << est.output()[0];
    ASSERT_TRUE(kf.correct(meas).ok());
    ASSERT_TRUE(kf.propagate(res.u).ok());
  }
  Eigen::internal::set_is_malloc_allowed(true);
  // The run exercised the QP, not only the unconstrained path.
  EXPECT_GT(constrainedSteps, 10);
}

TEST(NoMalloc, TheBlockerIsActive) {
  // Proves the check is live in this binary: a dynamic allocation under the blocker asserts.
  Eigen::internal::set_is_malloc_allowed(false);
  EXPECT_DEATH({ Eigen::MatrixXd big(50, 50); big.setZero(); }, "");
  Eigen::internal::set_is_malloc_allowed(true);
}
