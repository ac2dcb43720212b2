// Issue 14's Must show in full, with the 10-minute drifts the test command shortens to 2 minutes:
// every estimator on every rig preset (and `current` under the mismatch), identified from the
// rig's own experiment, run through the device's control period (core/sim) and judged by the
// encoder. Prints a markdown table (BENCHMARKS.md), the cost of the runs, and exits 1 if a bound
// of the issue fails. Not a ctest entry: ~1 min of CPU.
//
//   estimators_report [preset ...]      (default: default heavy_load cart_18v)
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "rig_fixture.hpp"

namespace sim = motorlab::sim;
using sim::Estimator;

namespace {

double cpuSeconds() {
  return static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
}

struct Row {
  std::string rig, estimator;
  double steps[5];
  double sineRms = 0, estimateRms = 0, drift = 0;
};

Row score(const sim::test::IdentifiedRig& r, const motorlab::plant::PlantParams<double>& params,
          Estimator e, const std::string& rigName, double driftSeconds) {
  Row row;
  row.rig = rigName;
  row.estimator = sim::estimatorName(e);
  for (int i = 0; i < 5; ++i)
    row.steps[i] = sim::test::stepError(r, params, e, sim::test::kStepSizes[i]);
  const sim::RunTrace sine = sim::test::sine(r, params, e, 30.0);
  row.sineRms = sim::trackingRms(sine, 10.0);
  row.estimateRms = sim::estimateRms(sine);
  row.drift = sim::driftPerMinute(sim::test::sine(r, params, e, driftSeconds), 10.0);
  return row;
}

int failures = 0;
void check(bool ok, const std::string& what) {
  if (!ok) {
    ++failures;
    std::printf("FAIL: %s\n", what.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> presets{"default", "heavy_load", "cart_18v"};
  if (argc > 1) presets.assign(argv + 1, argv + argc);
  const double driftSeconds = 600.0;
  std::vector<Row> rows;
  double runCpu = 0;
  for (const std::string& preset : presets) {
    const double t0 = cpuSeconds();
    const sim::test::IdentifiedRig& r = sim::test::identified(preset, false);
    std::printf(
        "%s: identified in %.2f s CPU (experiment, linear fit, friction-aware fit, motor fit); "
        "friction levels %+.3f / %+.3f %%, dead band %.2f %%, R %.4f ohm, Ke %.4f V/(m/s)\n",
        preset.c_str(), cpuSeconds() - t0, r.models.friction.levelPositive,
        r.models.friction.levelNegative, r.models.motor->dead_band, r.models.motor->resistance,
        r.models.motor->back_emf);
    const double t1 = cpuSeconds();
    Row kalman{};
    for (Estimator e :
         {Estimator::kSensorless, Estimator::kFriction, Estimator::kCurrent, Estimator::kKalman}) {
      rows.push_back(score(r, r.params, e, preset, driftSeconds));
      if (e == Estimator::kKalman) kalman = rows.back();
    }
    rows.push_back(score(r, sim::test::mismatched(r.params), Estimator::kCurrent,
                         preset + " (mismatch)", driftSeconds));
    runCpu += cpuSeconds() - t1;
    // The bounds (issue 14, Must show 1, 2 and 4).
    for (const Row& row : rows) {
      if (row.rig.rfind(preset, 0) != 0) continue;
      const bool mismatch = row.rig.find("mismatch") != std::string::npos;
      const std::string name = row.rig + " " + row.estimator;
      if (row.estimator == "friction") {
        // Steps and sine on the default rig and the new one; on heavy_load the issue asks drift.
        if (preset != "heavy_load") {
          for (double s : row.steps) check(std::fabs(s) <= 0.02, name + " step <= 0.02 m");
          check(row.estimateRms <= 0.03, name + " sine estimate RMS <= 0.03 m");
          check(row.sineRms <= kalman.sineRms + 0.02, name + " tracking within 0.02 m of kalman's");
        }
        check(row.drift <= 0.5, name + " drift <= 0.5 m/min");
      } else if (row.estimator == "current") {
        const double step = mismatch ? 0.03 : 0.01, est = mismatch ? 0.03 : 0.01,
                     drift = mismatch ? 0.2 : 0.05;
        for (double s : row.steps) check(std::fabs(s) <= step, name + " step bound");
        check(row.estimateRms <= est, name + " sine estimate RMS bound");
        check(mismatch || row.sineRms <= kalman.sineRms + 0.005,
              name + " tracking within 0.005 m of kalman's");
        check(row.drift <= drift, name + " drift bound");
      }
    }
  }
  std::printf(
      "\n| rig | estimator | 0.2 m | 0.5 m | 1 m | 2 m | 5 m | sine RMS [m] | estimate RMS [m] | "
      "drift, 10 min [m/min] |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (const Row& row : rows) {
    std::printf("| %s | %s |", row.rig.c_str(), row.estimator.c_str());
    for (double s : row.steps) std::printf(" %+.4f |", s);
    std::printf(" %.4f | %.4f | %.4f |\n", row.sineRms, row.estimateRms, row.drift);
  }
  std::printf(
      "\nStep columns: final error, encoder - target, mean over the last second of 15 s.\n");
  std::printf(
      "Runs: %.1f s CPU for %zu rows (each: 5 steps of 15 s, a 30 s and a 10 min sine), "
      "%.1f us CPU per simulated 20 ms period.\n",
      runCpu, rows.size(),
      1e6 * runCpu / (static_cast<double>(rows.size()) * (5 * 750 + 1500 + 30000)));
  std::printf("%s\n", failures == 0 ? "all bounds hold" : "SOME BOUNDS FAIL");
  return failures == 0 ? 0 : 1;
}
