// Hildreth's procedure against an exact active-set QP solution (numpy, by enumeration of the
// KKT conditions) on 60 random strictly convex, feasible problems, and on the degenerate MPC
// problems where duty and rate bounds meet (dependent active rows).
#include <gtest/gtest.h>

#include "../test_util.hpp"
#include <Eigen/LU>

#include "core/mpc/hildreth.hpp"
#include "golden_core.hpp"

using motorlab::test::fromRowMajor;

TEST(Hildreth, AgreesWithAnExactQpSolverOnRandomFeasibleProblems) {
  int offE = 0, offF = 0, offM = 0, offG = 0;
  double worst = 0;
  for (int k = 0; k < golden::kQpCount; ++k) {
    const int n = golden::kQpSizes[2 * k], m = golden::kQpSizes[2 * k + 1];
    const Eigen::MatrixXd e = fromRowMajor(golden::kQpE + offE, n, n);
    const Eigen::VectorXd f = Eigen::Map<const Eigen::VectorXd>(golden::kQpf + offF, n);
    const Eigen::MatrixXd mm = fromRowMajor(golden::kQpM + offM, m, n);
    const Eigen::VectorXd g = Eigen::Map<const Eigen::VectorXd>(golden::kQpg + offG, m);
    const Eigen::VectorXd expected = Eigen::Map<const Eigen::VectorXd>(golden::kQpx + offF, n);
    offE += n * n;
    offF += n;
    offM += m * n;
    offG += m;

    const Eigen::MatrixXd eInv = e.inverse();
    const Eigen::MatrixXd p = mm * eInv * mm.transpose();
    const Eigen::VectorXd d = g + mm * eInv * f;
    Eigen::VectorXd lambda = Eigen::VectorXd::Zero(m);
    const auto out = motorlab::mpc::hildreth(p, d, lambda, 20000, 1e-12);
    const Eigen::VectorXd x = -eInv * (f + mm.transpose() * lambda);
    EXPECT_TRUE(out.converged) << "problem " << k;
    const double err = (x - expected).cwiseAbs().maxCoeff() / (1.0 + expected.cwiseAbs().maxCoeff());
    worst = std::max(worst, err);
    EXPECT_LT(err, 1e-6) << "problem " << k << " n=" << n << " m=" << m;
    EXPECT_LE((mm * x - g).maxCoeff(), 1e-6) << "problem " << k;
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
}

// The Table 1 MPC's QP (Nc 4, u in +-20 %, du in +-2 %/sample) pushed hard towards a duty bound
// that j full-rate moves reach exactly: the optimal active set holds the duty row and the rate
// rows before it, which are linearly dependent. The polish skips dependent rows, so these end
// in the first or second sweep (before it, such steps took up to 41 sweeps).
TEST(Hildreth, DegenerateDutyAndRateBoundsEndInTwoSweeps) {
  ASSERT_GE(golden::kDegRankDeficient, 12) << "the golden set must exercise dependent active sets";
  const int n = 4, m = golden::kDegRows;
  const Eigen::MatrixXd e = fromRowMajor(golden::kDegE, n, n);
  const Eigen::MatrixXd mm = fromRowMajor(golden::kDegM, m, n);
  const Eigen::MatrixXd eInv = e.inverse();
  const Eigen::MatrixXd p = mm * eInv * mm.transpose();
  int worstSweeps = 0;
  for (int k = 0; k < golden::kDegCount; ++k) {
    const Eigen::VectorXd f = Eigen::Map<const Eigen::VectorXd>(golden::kDegf + n * k, n);
    const Eigen::VectorXd g = Eigen::Map<const Eigen::VectorXd>(golden::kDegg + m * k, m);
    const Eigen::VectorXd expected = Eigen::Map<const Eigen::VectorXd>(golden::kDegx + n * k, n);
    const Eigen::VectorXd d = g + mm * eInv * f;
    Eigen::VectorXd lambda = Eigen::VectorXd::Zero(m);
    const auto out = motorlab::mpc::hildreth<4>(p, d, lambda, 200, 1e-9);
    const Eigen::VectorXd x = -eInv * (f + mm.transpose() * lambda);
    EXPECT_TRUE(out.converged) << "problem " << k;
    EXPECT_LE(out.iterations, 2) << "problem " << k;
    worstSweeps = std::max(worstSweeps, out.iterations);
    EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-7 * (1.0 + expected.cwiseAbs().maxCoeff()))
        << "problem " << k;
    EXPECT_LE((mm * x - g).maxCoeff(), 1e-9) << "problem " << k;
  }
  RecordProperty("worst_sweeps", worstSweeps);

  // The same problems in float with the device's tolerance (DeviceMpc: hildreth<Nc> on
  // bounded float matrices): still exact to float precision within two sweeps.
  using MatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, 0, 24, 24>;
  using VecF = Eigen::Matrix<float, Eigen::Dynamic, 1, 0, 24, 1>;
  const MatF pf = p.cast<float>();
  for (int k = 0; k < golden::kDegCount; ++k) {
    const Eigen::VectorXd f = Eigen::Map<const Eigen::VectorXd>(golden::kDegf + n * k, n);
    const Eigen::VectorXd g = Eigen::Map<const Eigen::VectorXd>(golden::kDegg + m * k, m);
    const Eigen::VectorXd expected = Eigen::Map<const Eigen::VectorXd>(golden::kDegx + n * k, n);
    const VecF d = (g + mm * eInv * f).cast<float>();
    VecF lambda = VecF::Zero(m);
    const auto out = motorlab::mpc::hildreth<4>(pf, d, lambda, 100, 1e-4f);
    const Eigen::VectorXd x = -eInv * (f + mm.transpose() * lambda.cast<double>());
    EXPECT_TRUE(out.converged) << "float problem " << k;
    EXPECT_LE(out.iterations, 2) << "float problem " << k;
    EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-3 * (1.0 + expected.cwiseAbs().maxCoeff()))
        << "float problem " << k;
  }
}

TEST(Hildreth, ConflictingConstraintsGiveACompromiseNotACrash) {
  // x <= -1 and -x <= -1 (x >= 1): infeasible. Hildreth runs to its cap and leaves a violation.
  Eigen::MatrixXd e = Eigen::MatrixXd::Identity(1, 1);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(1);
  Eigen::MatrixXd mm(2, 1);
  mm << 1, -1;
  Eigen::VectorXd g(2);
  g << -1, -1;
  const Eigen::MatrixXd p = mm * mm.transpose();
  const Eigen::VectorXd d = g + mm * f;
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(2);
  const auto out = motorlab::mpc::hildreth(p, d, lambda, 50, 1e-10);
  EXPECT_FALSE(out.converged);
  EXPECT_EQ(out.iterations, 50);
  const Eigen::VectorXd x = -(f + mm.transpose() * lambda);
  EXPECT_TRUE(x.allFinite());
  EXPECT_GT((mm * x - g).maxCoeff(), 0.5);
}
