// The identification suite's fast subset (gen_ident_suite.py, manifest column fast = 1): each
// case through the default pipeline must meet issue 13's requirement (ident_suite.hpp). The
// whole suite, with the slow cases, is tests/bench/ident/ident_suite.
#include <gtest/gtest.h>

#include "ident_suite.hpp"

namespace motorlab::ident {
namespace {

TEST(IdentSuite, FastCasesReachTheTruePlantsFitAndKeepItsIntegrators) {
  std::string error;
  const std::vector<suite::Case> cases = suite::readManifest(MOTORLAB_IDENT_SUITE_DIR, error);
  ASSERT_TRUE(error.empty()) << error;
  int fast = 0;
  for (const suite::Case& c : cases) {
    if (!c.fast) continue;
    ++fast;
    const suite::Outcome o = suite::runCase(MOTORLAB_IDENT_SUITE_DIR, c);
    EXPECT_TRUE(o.error.empty()) << c.name << ": " << o.error;
    for (const std::string& f : o.failures) ADD_FAILURE() << c.name << ": " << f;
    // The order table's rule: no listed higher order beats the chosen n by the margin per added
    // state, n + 1 is listed, and no order is listed that could not beat it even at a 100 % fit
    // (k >= n + (100 - fit(n)) / margin, past n + 1).
    const double margin = IdentifyOptions{}.parsimony;
    double fit_n = -1;
    bool next_listed = false;
    for (const OrderReport& r : o.result.orders) {
      if (r.order == o.order) fit_n = r.fit;
      next_listed = next_listed || r.order == o.order + 1;
    }
    EXPECT_TRUE(next_listed || o.order == IdentifyOptions{}.max_order) << c.name;
    for (const OrderReport& r : o.result.orders) {
      if (r.order <= o.order) continue;
      EXPECT_LE(r.fit - fit_n, margin * (r.order - o.order)) << c.name << " order " << r.order;
      if (r.order > o.order + 1) {
        EXPECT_LT(r.order, o.order + (100.0 - fit_n) / margin) << c.name << " order " << r.order;
      }
    }
    std::printf("%-24s order %d (true %d), decimation %2d, %4.0f ms, fit", c.name.c_str(), o.order,
                c.nx, o.decimation, 1e3 * o.seconds);
    for (Eigen::Index i = 0; i < o.fit.size(); ++i)
      std::printf(" %.2f (true %.2f)", o.fit[i], c.true_fit[static_cast<size_t>(i)]);
    std::printf("\n");
  }
  EXPECT_GE(fast, 7);
}

}  // namespace
}  // namespace motorlab::ident
