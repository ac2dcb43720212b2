#include "core/ident/motor.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace motorlab::ident {

namespace {

struct Sample {
  Eigen::Index k;  // row k: period k - 1
  double duty;     // applied over period k - 1
};

// R, Ke (, L) by least squares over the rows, with the drive under a dead band.
Eigen::VectorXd armatureFit(const std::vector<Sample>& rows, double deadBand,
                            const Eigen::VectorXd& supply, const Eigen::VectorXd& current,
                            const Eigen::VectorXd& speed, double ts, bool inductance, double* rms) {
  const int params = inductance ? 3 : 2;
  Eigen::MatrixXd a(static_cast<Eigen::Index>(rows.size()), params);
  Eigen::VectorXd b(a.rows());
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    const Sample& s = rows[static_cast<std::size_t>(r)];
    a(r, 0) = current[s.k];
    a(r, 1) = speed[s.k];
    if (inductance) a(r, 2) = (current[s.k] - current[s.k - 1]) / ts;
    b[r] = std::fabs(s.duty) < deadBand ? 0.0 : supply[s.k] * s.duty / 100.0;
  }
  const Eigen::VectorXd theta = a.colPivHouseholderQr().solve(b);
  if (rms != nullptr)
    *rms = std::sqrt((a * theta - b).squaredNorm() /
                     std::max<double>(1, static_cast<double>(a.rows())));
  return theta;
}

}  // namespace

Expected<MotorFit> fitMotor(const Eigen::VectorXd& duty, const Eigen::VectorXd& supply,
                            const Eigen::VectorXd& current, const Eigen::VectorXd& speed,
                            const MotorFitOptions& options) {
  const Eigen::Index n = duty.size();
  if (supply.size() != n || current.size() != n || speed.size() != n)
    return makeError(ErrorCode::kDimensionMismatch,
                     "motor fit: duty, supply, current and speed must have the same length");
  if (!duty.allFinite() || !supply.allFinite() || !current.allFinite() || !speed.allFinite())
    return makeError(ErrorCode::kNotFinite, "motor fit: a sample is NaN or inf");
  if (!(options.ts > 0) || !std::isfinite(options.ts))
    return makeError(ErrorCode::kInvalidArgument, "motor fit: ts must be finite and > 0");
  if (!(options.dead_band >= 0) || !std::isfinite(options.dead_band))
    return makeError(ErrorCode::kInvalidArgument, "motor fit: dead_band must be finite and >= 0");
  if (!(options.dead_band_search_max > 0))
    return makeError(ErrorCode::kInvalidArgument, "motor fit: dead_band_search_max must be > 0");
  if (!(options.current_range >= 0))
    return makeError(ErrorCode::kInvalidArgument, "motor fit: current_range must be >= 0");
  const double limit = options.current_range > 0 ? 0.95 * options.current_range
                                                 : std::numeric_limits<double>::infinity();

  // Row k: period k - 1, its duty held since period k - 3, periods k - 1 .. k read in range,
  // all in the run that holds k.
  std::vector<Eigen::Index> starts = options.run_starts;
  std::sort(starts.begin(), starts.end());
  auto nextStart = starts.begin();
  Eigen::Index runStart = 0;
  std::vector<Sample> held;
  for (Eigen::Index k = 3; k < n; ++k) {
    while (nextStart != starts.end() && *nextStart <= k) runStart = *nextStart++;
    if (k - 3 < runStart) continue;
    const bool steady = duty[k - 1] == duty[k - 2] && duty[k - 2] == duty[k - 3];
    const bool inRange = std::fabs(current[k]) < limit && std::fabs(current[k - 1]) < limit;
    if (steady && inRange && duty[k - 1] != 0.0) held.push_back({k, duty[k - 1]});
  }
  const int params = options.fit_inductance ? 3 : 2;
  const auto driven = [&](double deadBand) {
    std::vector<Sample> rows;
    for (const Sample& s : held) {
      if (std::fabs(s.duty) >= deadBand) rows.push_back(s);
    }
    return rows;
  };
  MotorFit fit;
  fit.dead_band = options.dead_band;
  if (options.estimate_dead_band) {
    std::vector<Sample> high, low;
    for (const Sample& s : held)
      (std::fabs(s.duty) > options.dead_band_search_max ? high : low).push_back(s);
    std::vector<double> levels;
    for (const Sample& s : low) levels.push_back(std::fabs(s.duty));
    std::sort(levels.begin(), levels.end());
    levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
    if (static_cast<int>(high.size()) >= 10 * params && levels.size() >= 2) {
      const Eigen::VectorXd theta = armatureFit(high, 0.0, supply, current, speed, options.ts,
                                                options.fit_inductance, nullptr);
      // Candidates: below every level, between two neighbours, above every level.
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j <= levels.size(); ++j) {
        const double candidate = j == 0 ? 0.0
                                        : (j == levels.size() ? levels.back() * 1.001
                                                              : 0.5 * (levels[j - 1] + levels[j]));
        double cost = 0;
        for (const Sample& s : low) {
          const double volts = std::fabs(s.duty) < candidate ? 0.0 : supply[s.k] * s.duty / 100.0;
          double model = theta[0] * current[s.k] + theta[1] * speed[s.k];
          if (options.fit_inductance)
            model += theta[2] * (current[s.k] - current[s.k - 1]) / options.ts;
          cost += (volts - model) * (volts - model);
        }
        if (cost < best) {
          best = cost;
          fit.dead_band = candidate;
        }
      }
      fit.dead_band_estimated = true;
    }
  }
  const std::vector<Sample> rows = driven(fit.dead_band);
  if (static_cast<int>(rows.size()) < 10 * params)
    return makeError(ErrorCode::kInvalidArgument,
                     "motor fit: too few driven periods with a held duty (" +
                         std::to_string(rows.size()) +
                         "; the fit needs the duty held for 3 periods at a time)");
  const Eigen::VectorXd theta = armatureFit(rows, fit.dead_band, supply, current, speed, options.ts,
                                            options.fit_inductance, &fit.residual_rms);
  if (!theta.allFinite())
    return makeError(
        ErrorCode::kSingular,
        "motor fit: the least-squares problem is singular (does the data move at several speeds?)");
  fit.resistance = theta[0];
  fit.back_emf = theta[1];
  fit.inductance = options.fit_inductance ? std::max(0.0, theta[2]) : 0.0;
  fit.rows = static_cast<Eigen::Index>(rows.size());
  if (!(fit.resistance > 0) || !(fit.back_emf > 0))
    return makeError(
        ErrorCode::kInvalidArgument,
        "motor fit: R or Ke came out non-positive (is the current's sign or scale right?)");
  return fit;
}

}  // namespace motorlab::ident
