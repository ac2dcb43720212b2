// Issue 14's `current` bounds over the plant's noise seeds: each preset's identification
// experiment and runs repeated with the preset's "seed" replaced (as a copy of the preset
// would), identified afresh per seed as `replicate` does, and the same under the mismatch.
// A single seed shows one realisation of the sensors' noise; the bounds are the and
// must hold on every seed. Prints one row per seed and the worst per case; exits 1 if a bound
// fails. Not a ctest entry: ~1.5 s CPU per seed and case (10-minute drift runs).
//
//   current_seed_sweep [first_seed [count [preset ...]]]   (default: 11 8 default heavy_load
//   cart_18v; a preset with a '/' is a file: tests/data/plants/bench_12v.json)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "rig_fixture.hpp"

namespace sim = motorlab::sim;
using sim::Estimator;

namespace {

struct Score {
  double worstStep = 0, estimateRms = 0, trackingOverKalman = 0, drift = 0, resistance = 0;
};

Score score(const sim::test::IdentifiedRig& r, const motorlab::plant::PlantParams<double>& params,
            bool mismatch) {
  Score s;
  for (double metres : sim::test::kStepSizes)
    s.worstStep = std::max(s.worstStep,
                           std::fabs(sim::test::stepError(r, params, Estimator::kCurrent, metres)));
  const sim::RunTrace sine = sim::test::sine(r, params, Estimator::kCurrent, 30.0);
  s.estimateRms = sim::estimateRms(sine);
  if (!mismatch) {
    const double kalman =
        sim::trackingRms(sim::test::sine(r, params, Estimator::kKalman, 30.0), 10.0);
    s.trackingOverKalman = sim::trackingRms(sine, 10.0) - kalman;
  }
  const sim::RunTrace drift = sim::test::sine(r, params, Estimator::kCurrent, 600.0);
  s.drift = sim::driftPerMinute(drift, 10.0);
  s.resistance = drift.resistance.back() / params.R;
  return s;
}

// The tracking column: against kalman's on the same rig, none under the mismatch (the issue
// bounds it for the nominal rig only).
std::string trackingCell(bool mismatch, double overKalman) {
  char cell[16];
  std::snprintf(cell, sizeof cell, "%+.4f", overKalman);
  return mismatch ? "-" : cell;
}

}  // namespace

int main(int argc, char** argv) {
  const unsigned first = argc > 1 ? static_cast<unsigned>(std::atoi(argv[1])) : 11u;
  const int count = argc > 2 ? std::atoi(argv[2]) : 8;
  std::vector<std::string> presets{"default", "heavy_load", "cart_18v"};
  if (argc > 3) presets.assign(argv + 3, argv + argc);
  int failures = 0;
  std::printf(
      "| rig | seed | worst step [m] | estimate RMS [m] | tracking - kalman's [m] | drift [m/min] "
      "| "
      "tracked R / rig's |\n| --- | --- | --- | --- | --- | --- | --- |\n");
  for (const std::string& preset : presets) {
    for (bool mismatch : {false, true}) {
      Score worst;
      worst.trackingOverKalman = -1;
      double rLow = 10, rHigh = 0;
      for (int n = 0; n < count; ++n) {
        const unsigned seed = first + static_cast<unsigned>(n);
        const auto rigPtr = preset.find('/') == std::string::npos
                                ? sim::test::identify(preset, false, seed)
                                : sim::test::identifyFile(preset, false, seed);
        const sim::test::IdentifiedRig& r = *rigPtr;
        const auto params = mismatch ? sim::test::mismatched(r.params) : r.params;
        const Score s = score(r, params, mismatch);
        const std::string rig = preset + (mismatch ? " (mismatch)" : "");
        std::printf("| %s | %u | %.4f | %.4f | %s | %.4f | %.4f |\n", rig.c_str(), seed,
                    s.worstStep, s.estimateRms,
                    trackingCell(mismatch, s.trackingOverKalman).c_str(), s.drift, s.resistance);
        std::fflush(stdout);
        const double stepBound = mismatch ? 0.03 : 0.01, rmsBound = mismatch ? 0.03 : 0.01,
                     driftBound = mismatch ? 0.2 : 0.05;
        const bool ok = s.worstStep <= stepBound && s.estimateRms <= rmsBound &&
                        s.drift <= driftBound && (mismatch || s.trackingOverKalman <= 0.005);
        if (!ok) {
          ++failures;
          std::printf("FAIL: %s seed %u\n", rig.c_str(), seed);
        }
        worst.worstStep = std::max(worst.worstStep, s.worstStep);
        worst.estimateRms = std::max(worst.estimateRms, s.estimateRms);
        worst.trackingOverKalman = std::max(worst.trackingOverKalman, s.trackingOverKalman);
        worst.drift = std::max(worst.drift, s.drift);
        rLow = std::min(rLow, s.resistance);
        rHigh = std::max(rHigh, s.resistance);
      }
      std::printf("| **%s%s, worst of %d** | | %.4f | %.4f | %s | %.4f | %.4f-%.4f |\n",
                  preset.c_str(), mismatch ? " (mismatch)" : "", count, worst.worstStep,
                  worst.estimateRms, trackingCell(mismatch, worst.trackingOverKalman).c_str(),
                  worst.drift, rLow, rHigh);
    }
  }
  std::printf("%s\n", failures == 0 ? "every bound holds on every seed" : "SOME BOUNDS FAIL");
  return failures == 0 ? 0 : 1;
}
