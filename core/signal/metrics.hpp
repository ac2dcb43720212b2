// Tracking metrics over recorded runs (host side: the GUI, the CLI and the tests score runs
// with the same definitions).
#pragma once

#include <cstddef>

namespace motorlab::signal {

struct StepMetrics {
  double riseTime = -1;      // 10 % -> 90 % of the step [s]; -1 if never reached
  double overshoot = 0;      // peak beyond the target, % of the step size
  double settlingTime = -1;  // last entry into the +-band around the target [s]; -1 if never
  double finalError = 0;     // mean(y - target) over the last tail seconds [unit]
  double peak = 0;           // extreme value in the step direction [unit]
};

// y sampled at ts from the step instant on (y[0] at t = 0); the step goes from y0 to target.
// band: settling band as a fraction of the step size (0.02 = 2 %).
StepMetrics stepMetrics(const double* y, std::size_t n, double ts, double y0, double target,
                        double band = 0.02, double tail = 1.0);

// sqrt(mean((a - b)^2)) over samples [from, n).
double rmsError(const double* a, const double* b, std::size_t n, std::size_t from = 0);
// max |a - b| over samples [from, n).
double maxAbsError(const double* a, const double* b, std::size_t n, std::size_t from = 0);

}  // namespace motorlab::signal
