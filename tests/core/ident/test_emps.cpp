// Real data: the EMPS benchmark (tests/data/emps). Estimate on the estimation run, simulate
// the validation run from an estimated initial state, as the benchmark prescribes.
#include <gtest/gtest.h>

#include "core/ident/identify.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/validate.hpp"
#include "ident_test_util.hpp"

namespace motorlab::ident {
namespace {

Dataset load(const char* file) {
  CsvOptions o;
  o.time_column = "time_s";
  o.input_columns = {"force_in_N"};
  o.output_columns = {"position_m"};
  Expected<Dataset> d = readCsv(std::string(MOTORLAB_EMPS_DIR) + "/" + file, o);
  EXPECT_TRUE(d.ok()) << d.error().message;
  return d.ok() ? d.value() : Dataset{};
}

TEST(IdentEmps, LoadsBothRuns) {
  const Dataset est = load("emps_estimation.csv");
  const Dataset val = load("emps_validation.csv");
  EXPECT_EQ(est.size(), 24841);
  EXPECT_EQ(val.size(), 24841);
  EXPECT_NEAR(est.ts, 0.001, 1e-12);
  EXPECT_EQ(est.inputs[0].name, "force_in_N");
  EXPECT_EQ(val.outputs[0].name, "position_m");
}

void runEmps(int q, int order, double* fit_out) {
  Dataset est = load("emps_estimation.csv");
  Dataset val = load("emps_validation.csv");
  if (q > 1) {
    Expected<Dataset> e = decimateDataset(est, q);
    Expected<Dataset> v = decimateDataset(val, q);
    ASSERT_TRUE(e.ok() && v.ok());
    est = e.value();
    val = v.value();
  }
  // The force offset (friction, gravity) is part of the model: estimated with the dynamics and
  // applied to the validation run alike; the integrator is pinned because the start shows it.
  IdentifyOptions io;
  io.order = order;
  io.estimate_input_offset = true;
  Expected<IdentifyResult> r = identify(est, io);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_LT(r->input_offset[0], -0.05) << "the axis needs about -0.09 N to hold still";
  const Eigen::MatrixXd u = val.u.colwise() - r->input_offset;
  model::StateSpaceXd sub;
  ASSERT_TRUE(model::c2dZoh(
                  [&] {
                    model::StateSpaceXd ct;
                    EXPECT_TRUE(model::d2cZoh(r->subspace.model, ct).ok());
                    return ct;
                  }(),
                  val.ts, sub)
                  .ok());
  Expected<Comparison> cs = compare(sub, val.u.colwise() - r->subspace.input_offset, val.y);
  Expected<Comparison> c = compare(r->discrete(), u, val.y);
  ASSERT_TRUE(c.ok() && cs.ok());
  std::printf(
      "q %d order %d: %s h %d subspace val fit %.2f, pem est fit %.2f val fit %.2f (iters %d)\n", q,
      order, weightingName(r->weighting), r->horizon, cs->fit[0], r->fit[0], c->fit[0],
      r->pem.iterations);
  const auto p = model::poles(r->pem.continuous);
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    std::printf("  pole %.5f %+.5fj\n", p[i].real(), p[i].imag());
    EXPECT_LE(p[i].real(), 1e-9) << "unstable pole at order " << order;
  }
  EXPECT_EQ(r->pem.continuous.nx(), order);
  EXPECT_FALSE(c->diverged);
  *fit_out = c->fit[0];
}

TEST(IdentEmps, Rate1kHz) {
  if (!test::kOptimised) GTEST_SKIP() << "full-length real-data fit runs in optimised builds only";
  for (int order = 2; order <= 4; ++order) {
    double fit = 0;
    runEmps(1, order, &fit);
    EXPECT_GE(fit, 92.0) << "order " << order;
  }
}

TEST(IdentEmps, Rate50Hz) {  // 1243 samples after decimation: runs in every build
  for (int order = 2; order <= 4; ++order) {
    double fit = 0;
    runEmps(20, order, &fit);
    EXPECT_GE(fit, 88.0) << "order " << order;
  }
}

}  // namespace
}  // namespace motorlab::ident
