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
