// The armature's constants from an identification experiment that also records the motor
// current and the supply (a current-sensing bridge), with the encoder's speed as the truth:
//
//   V̄ = R ī + Ke v̄ + L Δī/T      per control period, V̄ = supply · dz(u)/100
//
// by linear least squares, Ke referred to the speed's unit (V per m/s at the wheel, Ke/r). The
// ADC's mean current over a period is taken at M conversion instants ending at the period's
// end, which adds (i_end − i_start)/(2M) to the true mean: the fitted L is the inductance less
// R T/(2M), which is what the current estimator's Δī/T term needs.
//
// Samples, indexed as the device records them: duty[k] is applied over period k; supply[k],
// current[k] and speed[k] are the means over period k - 1 (read at the start of step k). Rows
// are the periods whose duty has been held for three periods (after a change, the mean
// currents of the first periods do not follow the L Δī/T term: the electrical transient sits
// inside the first one) and that read within the current sensor's range (a clipped conversion
// biases the mean).
//
// The dead band: inside it the bridge applies nothing (it brakes), so V̄ = 0 there. With
// estimate_dead_band the fit first takes R, Ke, L from the periods driven well above any dead
// band (|u| > dead_band_search_max), then picks the dead band between two neighbouring low duty
// levels of the data that best explains their periods (V̄ = 0 below it), and fits again on every
// driven period (at rest inside the hold band these read R alone: V̄ = R ī). The data need
// held levels from 0 to past the dead band (a fine staircase) for it; otherwise the given
// dead_band stays.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/ident/expected.hpp"

namespace motorlab::ident {

struct MotorFitOptions {
  double ts = 0.02;      // [s] control period, > 0
  double dead_band = 0;  // [duty %] the driver's, >= 0 (the start when estimated)
  bool estimate_dead_band = false;
  double dead_band_search_max = 10;  // [duty %] the largest dead band considered
  bool fit_inductance = true;        // false: L = 0
  // [A] the current sensor's range: periods whose mean comes within 5 % of it may hold clipped
  // conversions and are left out with their neighbours; 0: no limit.
  double current_range = 0;
  // Samples where a separately recorded run begins (experiments joined with rests between):
  // a row's history (the three periods before it) must not reach across one.
  std::vector<Eigen::Index> run_starts;
};

struct MotorFit {
  double resistance = 0;  // R [Ω]
  double inductance = 0;  // L [H] (the effective one, see above)
  double back_emf = 0;    // Ke [V per speed unit]
  double dead_band = 0;   // [duty %] as given, or as estimated
  bool dead_band_estimated = false;
  double residual_rms = 0;  // [V]
  Eigen::Index rows = 0;
};

Expected<MotorFit> fitMotor(const Eigen::VectorXd& duty, const Eigen::VectorXd& supply,
                            const Eigen::VectorXd& current, const Eigen::VectorXd& speed,
                            const MotorFitOptions& options = {});

}  // namespace motorlab::ident
