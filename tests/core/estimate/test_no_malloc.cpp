// The friction and current estimators' step (correct/propagate) under Eigen's malloc blocker:
// EIGEN_RUNTIME_NO_MALLOC is defined for this binary, and the estimators are header templates
// instantiated here, so every Eigen expression on the step path is checked. Setup may allocate
// on the host (it does not on the device either, but that is the firmware link's check).
#include <gtest/gtest.h>

#include "core/estimate/current.hpp"
#include "core/estimate/friction.hpp"
#include "core/model/paper_model.hpp"

namespace est = motorlab::estimate;
namespace model = motorlab::model;

namespace {

template <typename S>
model::StateSpace<S, 6, 1, 2> paper() {
  model::StateSpace<double, 6, 1, 2> c = model::paperModel<model::StateSpace<double, 6, 1, 2>>();
  model::StateSpace<double, 6, 1, 2> d;
  EXPECT_TRUE(model::c2dZoh(c, 0.02, d).ok());
  model::StateSpace<S, 6, 1, 2> m;
  m.A = d.A.cast<S>();
  m.B = d.B.cast<S>();
  m.C = d.C.cast<S>();
  m.D = d.D.cast<S>();
  m.ts = static_cast<S>(d.ts);
  return m;
}

template <typename S>
void runBothUnderTheBlocker() {
  est::FrictionEstimator<S, 6, 1, 2> friction;
  est::FrictionModel<S> f;
  f.deadBand = S(2);
  f.levelPositive = S(2.5);
  f.levelNegative = S(-2.5);
  ASSERT_TRUE(friction.setup(paper<S>(), f).ok());
  est::CurrentEstimator<S, 6, 1, 2> current;
  typename est::CurrentEstimator<S, 6, 1, 2>::Config cc;
  ASSERT_TRUE(current.setup(paper<S>(), cc).ok());
  typename est::FrictionEstimator<S, 6, 1, 2>::InputVector u(1);
  int moving = 0, stuck = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 400; ++k) {
    // Drives that break away, reverse, and rest inside the hold band.
    u[0] = k < 100 ? S(8) : (k < 200 ? S(-12) : (k < 300 ? S(1) : S(6)));
    ASSERT_TRUE(friction.propagate(u).ok());
    const S amps = u[0] * S(0.24) / S(0.6) - S(0.1) * friction.output()[1];
    // Every fifth period clipped (at rest and moving): the model's path, and the measured period
    // after it.
    ASSERT_TRUE(current.correct(amps, S(24), k % 5 == 0).ok());
    ASSERT_TRUE(current.propagate(u).ok());
    (friction.stuck() ? stuck : moving) += 1;
    friction.reset(friction.output()[0]);  // also checked: reset and restart on the step path
    if (k % 100 == 0) current.restart();
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_GT(moving, 0);
}

}  // namespace

TEST(NoMalloc, FrictionAndCurrentEstimatorsAllocateNothingInFloat) {
  runBothUnderTheBlocker<float>();
}
TEST(NoMalloc, FrictionAndCurrentEstimatorsAllocateNothingInDouble) {
  runBothUnderTheBlocker<double>();
}

TEST(NoMalloc, TheBlockerIsActive) {
  Eigen::internal::set_is_malloc_allowed(false);
  EXPECT_DEATH(
      {
        Eigen::MatrixXd big(50, 50);
        big.setZero();
      },
      "");
  Eigen::internal::set_is_malloc_allowed(true);
}
