#include "core/signal/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace motorlab::signal {

StepMetrics stepMetrics(const double* y, std::size_t n, double ts, double y0, double target,
                        double band, double tail) {
  StepMetrics m;
  const double size = target - y0;
  if (n == 0 || size == 0.0) return m;
  // Progress along the step: 0 at y0, 1 at the target.
  const auto progress = [&](std::size_t k) { return (y[k] - y0) / size; };
  double t10 = -1, t90 = -1;
  double peakProgress = -1e300;
  for (std::size_t k = 0; k < n; ++k) {
    const double p = progress(k);
    if (t10 < 0 && p >= 0.1) t10 = static_cast<double>(k) * ts;
    if (t90 < 0 && p >= 0.9) t90 = static_cast<double>(k) * ts;
    peakProgress = std::max(peakProgress, p);
  }
  if (t10 >= 0 && t90 >= 0) m.riseTime = t90 - t10;
  m.overshoot = std::max(0.0, (peakProgress - 1.0) * 100.0);
  m.peak = y0 + peakProgress * size;
  // Settling: the first sample after which the response never leaves the band.
  std::size_t lastOut = n;  // n = never out
  for (std::size_t k = n; k-- > 0;) {
    if (std::fabs(progress(k) - 1.0) > band) {
      lastOut = k;
      break;
    }
  }
  if (lastOut == n) {
    m.settlingTime = 0.0;
  } else if (lastOut + 1 < n) {
    m.settlingTime = static_cast<double>(lastOut + 1) * ts;
  }
  const auto tailSamples = std::max<std::size_t>(1, std::min<std::size_t>(n, static_cast<std::size_t>(tail / ts)));
  double sum = 0;
  for (std::size_t k = n - tailSamples; k < n; ++k) sum += y[k] - target;
  m.finalError = sum / static_cast<double>(tailSamples);
  return m;
}

double rmsError(const double* a, const double* b, std::size_t n, std::size_t from) {
  if (from >= n) return 0.0;
  double sum = 0;
  for (std::size_t k = from; k < n; ++k) sum += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(sum / static_cast<double>(n - from));
}

double maxAbsError(const double* a, const double* b, std::size_t n, std::size_t from) {
  double worst = 0;
  for (std::size_t k = from; k < n; ++k) worst = std::max(worst, std::fabs(a[k] - b[k]));
  return worst;
}

}  // namespace motorlab::signal
