// The whole identification suite (tests/core/ident/gen_ident_suite.py): every case through the
// default pipeline, one line per case with the order, the decimation, the validation fit beside
// the true plant's and the time of identify(); exit 1 when a case misses issue 13's requirement
// (tests/core/ident/ident_suite.hpp). The test command runs the fast subset (IdentSuite in
// test_core_ident); this runs them all:
//   ident_suite [SUITE_DIR] [--csv] [--verbose] [--true-order] [--only NAME] [--repeat K]
// (--csv: name,order,decimation,seconds,cpu_seconds,fit... for scripts; --verbose: the order criterion per
// order and what became of every candidate; --true-order: each case at its plant's order, as
// Octave's n4sid is run beside it; --only: that case alone; --repeat: the least time of K runs,
// for a machine shared with other work)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "ident_suite.hpp"

int main(int argc, char** argv) {
  namespace suite = motorlab::ident::suite;
  std::string dir = MOTORLAB_IDENT_SUITE_DIR;
  bool csv = false, verbose = false, true_order = false;
  std::string only;
  int repeat = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--csv") == 0)
      csv = true;
    else if (std::strcmp(argv[i], "--verbose") == 0)
      verbose = true;
    else if (std::strcmp(argv[i], "--true-order") == 0)
      true_order = true;
    else if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc)
      only = argv[++i];
    else if (std::strcmp(argv[i], "--repeat") == 0 && i + 1 < argc)
      repeat = std::max(1, std::atoi(argv[++i]));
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
    if (!only.empty() && c.name != only) continue;
    suite::Outcome o = suite::runCase(dir, c, true_order ? c.nx : 0);
    for (int k = 1; k < repeat; ++k) {
      const suite::Outcome again = suite::runCase(dir, c, true_order ? c.nx : 0);
      o.seconds = std::min(o.seconds, again.seconds);
      o.cpu_seconds = std::min(o.cpu_seconds, again.cpu_seconds);
    }
    total += o.seconds;
    if (!o.passed()) ++failed;
    if (csv) {
      std::printf("%s,%d,%d,%.6f,%.6f", c.name.c_str(), o.order, o.decimation, o.seconds,
                  o.cpu_seconds);
      for (Eigen::Index i = 0; i < o.fit.size(); ++i) std::printf(",%.4f", o.fit[i]);
      std::printf("\n");
      continue;
    }
    std::printf("%-24s N %6ld Ts %-7g order %d (true %d), decimation %2d, %8.1f ms, fit",
                c.name.c_str(), c.n, c.ts, o.order, c.nx, o.decimation, 1e3 * o.seconds);
    for (Eigen::Index i = 0; i < o.fit.size(); ++i)
      std::printf(" %.2f (true %.2f)", o.fit[i], c.true_fit[static_cast<size_t>(i)]);
    std::printf("%s\n", o.passed() ? "" : "  FAILED");
    if (!o.error.empty()) std::printf("    %s\n", o.error.c_str());
    for (const std::string& f : o.failures) std::printf("    %s\n", f.c_str());
    if (!verbose) continue;
    std::printf("    order by %s; %s\n", o.result.order_criterion.c_str(),
                o.result.decimation_reason.c_str());
    std::printf("    PEM: %d iterations, %d passes over the data%s\n", o.result.pem.iterations,
                o.result.pem.evaluations, o.result.pem.converged ? "" : ", not converged");
    for (const auto& r : o.result.orders)
      std::printf(
          "      order %2d: sv %10.4g  fit %s%7.2f %% (horizon %d, rate /%d), refined %.2f %%\n",
          r.order, r.singular_value, r.fit_bound ? "<=" : "  ", r.fit, r.horizon, r.decimation,
          r.refined_fit);
    for (const auto& r : o.result.candidates)
      std::printf("      %-5s i=%2d order %d: %s\n", motorlab::ident::weightingName(r.weighting),
                  r.horizon, r.order, r.note.c_str());
    for (const auto& n : o.result.notes) std::printf("      note: %s\n", n.c_str());
  }
  if (!csv)
    std::printf("%zu cases, %d failed, identify() total %.2f s\n", cases.size(), failed, total);
  return failed == 0 ? 0 : 1;
}
