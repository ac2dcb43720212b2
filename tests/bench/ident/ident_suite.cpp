// The whole identification suite (tests/core/ident/gen_ident_suite.py): every case through the
// default pipeline, one line per case with the order, the decimation, the validation fit beside
// the true plant's and the time of identify(); exit 1 when a case misses issue 13's requirement
// (tests/core/ident/ident_suite.hpp). The test command runs the fast subset (IdentSuite in
// test_core_ident); this runs them all:
//   ident_suite [SUITE_DIR] [--csv] [--verbose]
// (--csv: name,order,decimation,seconds,fit... for scripts; --verbose: the order criterion per
// order and what became of every candidate)
#include <cstdio>
#include <cstring>

#include "ident_suite.hpp"

int main(int argc, char** argv) {
  namespace suite = motorlab::ident::suite;
  std::string dir = MOTORLAB_IDENT_SUITE_DIR;
  bool csv = false, verbose = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--csv") == 0)
      csv = true;
    else if (std::strcmp(argv[i], "--verbose") == 0)
      verbose = true;
    else
      dir = argv[i];
  }
  std::string error;
  const std::vector<suite::Case> cases = suite::readManifest(dir, error);
  if (!error.empty()) {
    std::fprintf(stderr, "ident_suite: %s\n", error.c_str());
    return 2;
  }
  int failed = 0;
  double total = 0;
  for (const suite::Case& c : cases) {
    const suite::Outcome o = suite::runCase(dir, c);
    total += o.seconds;
    if (!o.passed()) ++failed;
    if (csv) {
      std::printf("%s,%d,%d,%.6f", c.name.c_str(), o.order, o.decimation, o.seconds);
      for (Eigen::Index i = 0; i < o.fit.size(); ++i) std::printf(",%.4f", o.fit[i]);
      std::printf("\n");
      continue;
    }
    std::printf("%-24s N %6ld Ts %-7g order %d (true %d), decimation %2d, %8.1f ms, fit", c.name.c_str(),
                c.n, c.ts, o.order, c.nx, o.decimation, 1e3 * o.seconds);
    for (Eigen::Index i = 0; i < o.fit.size(); ++i)
      std::printf(" %.2f (true %.2f)", o.fit[i], c.true_fit[static_cast<size_t>(i)]);
    std::printf("%s\n", o.passed() ? "" : "  FAILED");
    if (!o.error.empty()) std::printf("    %s\n", o.error.c_str());
    for (const std::string& f : o.failures) std::printf("    %s\n", f.c_str());
    if (!verbose) continue;
    std::printf("    order by %s; %s\n", o.result.order_criterion.c_str(),
                o.result.decimation_reason.c_str());
    for (const auto& r : o.result.orders)
      std::printf("      order %2d: sv %10.4g  fit %7.2f %% (horizon %d)\n", r.order,
                  r.singular_value, r.fit, r.horizon);
    for (const auto& r : o.result.candidates)
      std::printf("      %-5s i=%2d order %d: %s\n", motorlab::ident::weightingName(r.weighting),
                  r.horizon, r.order, r.note.c_str());
    for (const auto& n : o.result.notes) std::printf("      note: %s\n", n.c_str());
  }
  if (!csv)
    std::printf("%zu cases, %d failed, identify() total %.2f s\n", cases.size(), failed, total);
  return failed == 0 ? 0 : 1;
}
