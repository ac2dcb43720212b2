// The nonlinear rig of DESIGN.md "The simulated plant": an MY1016Z2-like DC gear motor driving a
// wheel, behind a PWM H-bridge and a quadrature encoder. All quantities are referred to the
// output shaft.
//
//   driver      V = (u/100)·(Vsupply − Rs·|i|), V = 0 inside the dead band |u| < deadBand
//               (the bridge then shorts the armature: brake mode)
//   armature    L di/dt = V − R i − Ke ω
//   mechanics   J dω/dt = Kt i − b ω − τc·sgn(ω) − τload,   Kt = Ke
//               stick-slip (Karnopp): at rest the wheel holds while |Kt i − τload| ≤ τc;
//               a speed that would cross zero inside a sub-step stops at zero and sticks
//   wheel       x = r θ
//   encoder     countsPerRev counts/rev (500 P/R quadrature = 2000) on the output shaft;
//               measured speed = count difference over the control period
//   sensing     what a current-sensing bridge gives the board's ADC: the armature current
//               through a bidirectional sense output, v = offset + gain·(i + noise), and the
//               bridge supply through a divider, v = ratio·(Vsupply − Rs·|i|) + noise; each
//               conversion clipped to [0, Vref] and rounded to the ADC's code, and
//               adcSamplesPerPeriod conversions spread evenly over each period (the last at its
//               end) averaged, as a timer-triggered ADC with DMA delivers them
//
// Integration, per sub-step h (period/ceil(period/maxSubstep), default ≤ 100 µs): the current
// by the exact exponential solution for V and ω held over h, unconditionally stable whatever
// L/R (2.5 ms here); then the speed semi-implicitly (viscous term implicit) with the new
// current. The electro-mechanical coupling gain per sub-step is ~1e-4, so float is as stable
// as double; the angle is kept as whole counts + a fraction so it stays exact in float.
//
// Templated on the scalar: float on the device (no heap, no double), double on the host.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/common/status.hpp"
#include "core/signal/prng.hpp"

namespace motorlab::plant {

template <typename T>
struct PlantParams {
  // Defaults: DESIGN.md, matching the paper's rig (no load: 434 rpm = 5.9 m/s, 1.8 A at 24 V).
  T R = static_cast<T>(0.6);                   // [Ω] armature resistance, > 0
  T L = static_cast<T>(1.5e-3);                // [H] armature inductance, > 0
  T Ke = static_cast<T>(0.504);                // [V·s/rad] back-EMF constant = Kt [N·m/A], > 0
  T J = static_cast<T>(0.05);                  // [kg·m²] inertia at the output shaft, > 0
  T b = static_cast<T>(0.009);                 // [N·m·s/rad] viscous friction, >= 0
  T tauC = static_cast<T>(0.5);                // [N·m] Coulomb (= static) friction, >= 0
  T wheelRadius = static_cast<T>(0.13);        // [m], > 0
  T vSupply = static_cast<T>(24.0);            // [V], > 0
  T deadBand = static_cast<T>(2.0);            // [%] of duty, in [0, 50]
  T supplyResistance = static_cast<T>(0.0);    // [Ω] supply droop: Vsupply − Rs·|i|, >= 0
  T loadTorque = static_cast<T>(0.0);          // [N·m] external torque against positive rotation
  std::int32_t countsPerRev = 2000;            // encoder counts per output revolution, > 0
  T encoderNoiseCounts = static_cast<T>(0.0);  // [counts] std dev added to the read count, >= 0
  T speedNoise = static_cast<T>(0.0);          // [m/s] std dev added to the measured speed, >= 0
  std::uint32_t seed = 1;                      // noise PRNG seed
  T maxSubstep = static_cast<T>(1e-4);         // [s] longest integration sub-step, in [1e-6, 1e-3]

  // Current and supply sensing. The defaults: a ratiometric bidirectional Hall sensor
  // (ACS711-like: 45 mV/A, zero at half of its 3 V supply, ±33 A before the ADC clips) and a
  // 90 k / 10 k supply divider (30 V full scale). A VNH5019's CS or a BTS7960's IS pin reads
  // the high-side switch's current only, so it reads nothing while the bridge brakes: a
  // back-EMF estimate needs the current's sign through braking too.
  T currentSenseGain = static_cast<T>(0.045);  // [V/A] at the ADC pin, > 0
  T currentSenseOffset = static_cast<T>(1.5);  // [V] at zero current, in [0, adcReference]
  T currentSenseNoise = static_cast<T>(0.0);   // [A] std dev per conversion, >= 0
  T supplySenseRatio = static_cast<T>(0.1);    // [-] divider ratio, in (0, 1]
  T supplySenseNoise = static_cast<T>(0.0);    // [V] std dev per conversion at the pin, >= 0
  // The board's ADC (STM32F4: 12 bits, VREF+ = VDD = 3 V on the Discovery board).
  T adcReference = static_cast<T>(3.0);   // [V], > 0
  std::int32_t adcBits = 12;              // in [6, 16]
  std::int32_t adcSamplesPerPeriod = 20;  // conversions averaged per period, in [1, 1000]
};

// Checks every parameter; the message names it, e.g. "plant.R: must be positive".
template <typename T>
[[nodiscard]] Status validate(const PlantParams<T>& p) {
  const auto bad = [](const char* what) { return Status::fail(ErrorCode::kInvalidArgument, what); };
  const T all[] = {p.R,
                   p.L,
                   p.Ke,
                   p.J,
                   p.b,
                   p.tauC,
                   p.wheelRadius,
                   p.vSupply,
                   p.deadBand,
                   p.supplyResistance,
                   p.loadTorque,
                   p.encoderNoiseCounts,
                   p.speedNoise,
                   p.maxSubstep,
                   p.currentSenseGain,
                   p.currentSenseOffset,
                   p.currentSenseNoise,
                   p.supplySenseRatio,
                   p.supplySenseNoise,
                   p.adcReference};
  for (T x : all) {
    if (!std::isfinite(x))
      return Status::fail(ErrorCode::kNotFinite, "plant: a parameter is not finite");
  }
  const T zero = static_cast<T>(0);
  if (!(p.R > zero)) return bad("plant.R: must be positive");
  if (!(p.L > zero)) return bad("plant.L: must be positive");
  if (!(p.Ke > zero)) return bad("plant.Ke: must be positive");
  if (!(p.J > zero)) return bad("plant.J: must be positive");
  if (p.b < zero) return bad("plant.b: must not be negative");
  if (p.tauC < zero) return bad("plant.tauC: must not be negative");
  if (!(p.wheelRadius > zero)) return bad("plant.wheelRadius: must be positive");
  if (!(p.vSupply > zero)) return bad("plant.vSupply: must be positive");
  if (p.deadBand < zero || p.deadBand > static_cast<T>(50)) {
    return bad("plant.deadBand: must be in [0, 50] %");
  }
  if (p.supplyResistance < zero) return bad("plant.supplyResistance: must not be negative");
  if (p.countsPerRev <= 0) return bad("plant.countsPerRev: must be positive");
  if (p.encoderNoiseCounts < zero) return bad("plant.encoderNoiseCounts: must not be negative");
  if (p.speedNoise < zero) return bad("plant.speedNoise: must not be negative");
  // At most 20 000 sub-steps a 20 ms period: a preset of 1e-12 s would stall the simulation.
  if (!(p.maxSubstep >= static_cast<T>(1e-6)) || p.maxSubstep > static_cast<T>(1e-3)) {
    return bad("plant.maxSubstep: must be in [1e-6, 1e-3] s");
  }
  if (!(p.adcReference > zero)) return bad("plant.adcReference: must be positive");
  if (!(p.currentSenseGain > zero)) return bad("plant.currentSenseGain: must be positive");
  if (p.currentSenseOffset < zero || p.currentSenseOffset > p.adcReference) {
    return bad("plant.currentSenseOffset: must be in [0, adcReference] V");
  }
  if (p.currentSenseNoise < zero) return bad("plant.currentSenseNoise: must not be negative");
  if (!(p.supplySenseRatio > zero) || p.supplySenseRatio > static_cast<T>(1)) {
    return bad("plant.supplySenseRatio: must be in (0, 1]");
  }
  if (p.supplySenseNoise < zero) return bad("plant.supplySenseNoise: must not be negative");
  if (p.adcBits < 6 || p.adcBits > 16) return bad("plant.adcBits: must be in [6, 16]");
  if (p.adcSamplesPerPeriod < 1 || p.adcSamplesPerPeriod > 1000) {
    return bad("plant.adcSamplesPerPeriod: must be in [1, 1000]");
  }
  return Status::success();
}

template <typename T>
class Plant {
 public:
  using Params = PlantParams<T>;

  Plant() { reset(); }

  // Validates and takes the parameters; the state returns to rest at x = 0. On error the
  // previous parameters and state stay.
  [[nodiscard]] Status configure(const Params& p) {
    const Status s = validate(p);
    if (!s.ok()) return s;
    params_ = p;
    cachedDt_ = static_cast<T>(-1);
    reset();
    return s;
  }

  // Back to rest at x = 0, current 0, stuck; the noise PRNG restarts from the seed.
  void reset() {
    current_ = omega_ = voltage_ = static_cast<T>(0);
    counts_ = 0;
    frac_ = static_cast<T>(0);
    stuck_ = true;
    measuredCounts_ = 0;
    measuredSpeed_ = static_cast<T>(0);
    lastReadCounts_ = 0;
    time_ = static_cast<T>(0);
    rng_.reseed(params_.seed);
    // A stream of its own, so sensing leaves the encoder's noise sequence as it was.
    senseRng_.reseed(params_.seed ^ 0x5E115E11u);
    supply_ = params_.vSupply;
    currentCode_ = supplyCode_ = sampledCurrent_ = sampledSupply_ = static_cast<T>(0);
    currentClipped_ = false;
    senseSums_ = SenseSums{};
    sensePhase_ = 0;
  }

  // Advances by dt [s] (one control period) with the duty u [%] held, clipped to ±100 %.
  // Updates the encoder reading and the measured speed over this period, and the ADC's means.
  void step(T duty, T dt) {
    advance(duty, dt, dt);
    finishSensePeriod();
  }

  // A slice of a control period of length `period` [s] (a board that runs the motor in slices:
  // the host board polls its link every millisecond). The ADC's conversions keep their even
  // spacing, period / adcSamplesPerPeriod, across the slices; finishSensePeriod() at the
  // period's end turns the conversions since the last one into the means. The encoder reading
  // and its measured speed are those of the slice.
  void advance(T duty, T dt, T period) {
    if (!(dt > static_cast<T>(0))) return;
    prepare(dt);
    const T u = clamp(duty, static_cast<T>(-100), static_cast<T>(100));
    const bool driven = std::fabs(u) >= params_.deadBand;
    // The ADC's conversions spread evenly over the period (Bresenham over its sub-steps): the
    // last at its end.
    const T steps = std::round(period / h_);
    const int perPeriod = steps < static_cast<T>(1) ? 1 : static_cast<int>(steps);
    const int conversions = params_.adcSamplesPerPeriod;
    for (int k = 0; k < substeps_; ++k) {
      substep(u, driven);
      sensePhase_ += conversions;
      while (sensePhase_ >= perPeriod) {
        sensePhase_ -= perPeriod;
        convert();
      }
    }
    time_ += dt;

    // Encoder: the count read at the end of the slice, with optional read noise.
    std::int64_t read = counts_;
    if (params_.encoderNoiseCounts > static_cast<T>(0)) {
      read += static_cast<std::int64_t>(std::lround(gaussian() * params_.encoderNoiseCounts));
    }
    measuredCounts_ = read;
    measuredSpeed_ = static_cast<T>(read - lastReadCounts_) * metresPerCount() / dt;
    if (params_.speedNoise > static_cast<T>(0)) measuredSpeed_ += gaussian() * params_.speedNoise;
    lastReadCounts_ = read;
  }

  // Ends a sensing period: the means of its conversions (none: the last means stay).
  void finishSensePeriod() {
    sensePhase_ = 0;
    if (senseSums_.conversions == 0) return;
    const T count = static_cast<T>(senseSums_.conversions);
    currentCode_ = static_cast<T>(senseSums_.currentCodes) / count;
    supplyCode_ = static_cast<T>(senseSums_.supplyCodes) / count;
    sampledCurrent_ = senseSums_.current / count;
    sampledSupply_ = senseSums_.supply / count;
    currentClipped_ = senseSums_.currentClipped;
    senseSums_ = SenseSums{};
  }

  // ---- What the firmware sees ----
  // The quadrature counter as a 32-bit timer would hold it (wraps).
  std::int32_t encoderCounts() const { return static_cast<std::int32_t>(measuredCounts_); }
  std::int64_t encoderCounts64() const { return measuredCounts_; }
  T measuredPosition() const { return static_cast<T>(measuredCounts_) * metresPerCount(); }  // [m]
  T measuredSpeed() const { return measuredSpeed_; }  // [m/s] over the last period
  // The ADC's codes over the last period, averaged: the current sense and the supply divider.
  T currentSenseCode() const { return currentCode_; }  // [counts]
  T supplySenseCode() const { return supplyCode_; }    // [counts]
  // Whether any of the last period's current conversions read a rail (code 0 or 2^bits − 1): its
  // mean is then only a bound on the current's.
  bool currentSenseClipped() const { return currentClipped_; }
  // The same as the voltage at the ADC pin [V] (code · Vref / 2^bits).
  T codeVolts(T code) const {
    return code * params_.adcReference / static_cast<T>(1u << params_.adcBits);
  }

  // ---- Ground truth ----
  T position() const {  // [m]
    return (static_cast<T>(counts_) + frac_) * metresPerCount();
  }
  T speed() const { return omega_ * params_.wheelRadius; }  // [m/s]
  T omega() const { return omega_; }                        // [rad/s] output shaft
  T angle() const { return (static_cast<T>(counts_) + frac_) * radiansPerCount(); }  // [rad]
  T current() const { return current_; }                                             // [A]
  T voltage() const { return voltage_; }  // [V] at the armature in the last sub-step
  // The true current and bridge supply averaged over the last period's conversion instants.
  T sampledCurrent() const { return sampledCurrent_; }  // [A]
  T sampledSupply() const { return sampledSupply_; }    // [V]
  bool stuck() const { return stuck_; }                 // held by static friction
  T time() const { return time_; }                      // [s] simulated
  int substeps() const { return substeps_; }            // per period of the last step()

  void setLoadTorque(T tau) { params_.loadTorque = tau; }  // [N·m], a disturbance at run time
  const Params& params() const { return params_; }

  T metresPerCount() const { return radiansPerCount() * params_.wheelRadius; }
  T radiansPerCount() const {
    return static_cast<T>(2.0 * 3.14159265358979323846) / static_cast<T>(params_.countsPerRev);
  }

 private:
  static T clamp(T x, T lo, T hi) { return x < lo ? lo : (x > hi ? hi : x); }
  static T sign(T x) {
    return x > static_cast<T>(0) ? static_cast<T>(1)
                                 : (x < static_cast<T>(0) ? static_cast<T>(-1) : static_cast<T>(0));
  }

  void prepare(T dt) {
    if (dt == cachedDt_) return;
    cachedDt_ = dt;
    const T n = std::ceil(dt / params_.maxSubstep);
    substeps_ = n < static_cast<T>(1) ? 1 : static_cast<int>(n);
    h_ = dt / static_cast<T>(substeps_);
    decay_ = std::exp(-h_ * params_.R / params_.L);
  }

  void substep(T u, bool driven) {
    const Params& p = params_;
    const T zero = static_cast<T>(0);
    // Driver: supply droop from the previous current; brake (short) inside the dead band.
    const T supply = std::fmax(p.vSupply - p.supplyResistance * std::fabs(current_), zero);
    supply_ = supply;
    voltage_ = driven ? supply * u / static_cast<T>(100) : zero;

    // Armature: exact for V and ω held over h.
    const T iSteady = (voltage_ - p.Ke * omega_) / p.R;
    current_ = iSteady + (current_ - iSteady) * decay_;

    // Mechanics with stick-slip.
    const T drive = p.Ke * current_ - p.loadTorque;  // Kt = Ke
    if (stuck_) {
      if (std::fabs(drive) <= p.tauC) {
        omega_ = zero;  // static friction balances the drive torque
      } else {
        omega_ = h_ * (drive - p.tauC * sign(drive)) / (p.J + h_ * p.b);
        stuck_ = false;
      }
    } else {
      const T next = (p.J * omega_ + h_ * (drive - p.tauC * sign(omega_))) / (p.J + h_ * p.b);
      if (next * omega_ < zero || next == zero) {
        // Crossing zero inside a sub-step: friction stops the wheel; breakaway is checked
        // against the static friction from the next sub-step on.
        omega_ = zero;
        stuck_ = true;
      } else {
        omega_ = next;
      }
    }

    // Angle as whole counts + fraction in [0, 1) count: exact in float for any run length.
    frac_ += omega_ * h_ / radiansPerCount();
    const T whole = std::floor(frac_);
    if (whole != zero) {
      counts_ += static_cast<std::int64_t>(whole);
      frac_ -= whole;
    }
  }

  // One conversion of each sensed channel at the end of a sub-step.
  void convert() {
    const Params& p = params_;
    T vCurrent = p.currentSenseOffset + p.currentSenseGain * current_;
    T vSupply = p.supplySenseRatio * supply_;
    if (p.currentSenseNoise > static_cast<T>(0) || p.supplySenseNoise > static_cast<T>(0)) {
      T g1, g2;
      gaussianPair(senseRng_, g1, g2);
      vCurrent += p.currentSenseGain * p.currentSenseNoise * g1;
      vSupply += p.supplySenseNoise * g2;
    }
    const std::uint32_t currentCode = adcCode(vCurrent);
    senseSums_.currentClipped |= currentCode == 0u || currentCode == (1u << params_.adcBits) - 1u;
    senseSums_.currentCodes += currentCode;
    senseSums_.supplyCodes += adcCode(vSupply);
    senseSums_.current += current_;
    senseSums_.supply += supply_;
    ++senseSums_.conversions;
  }

  // The code of an ideal ADC: v / (Vref / 2^bits) rounded, clipped to [0, 2^bits − 1].
  std::uint32_t adcCode(T volts) const {
    const T full = static_cast<T>(1u << params_.adcBits);
    const T code = std::floor(volts / params_.adcReference * full + static_cast<T>(0.5));
    return static_cast<std::uint32_t>(clamp(code, static_cast<T>(0), full - static_cast<T>(1)));
  }

  // Standard normal by Box–Muller from the shared PRNG (same sequence on host and device).
  T gaussian() {
    const T tiny = static_cast<T>(1.0 / 16777216.0);
    const T u1 = rng_.template uniform<T>() + tiny;  // (0, 1]
    const T u2 = rng_.template uniform<T>();
    return std::sqrt(static_cast<T>(-2) * std::log(u1)) *
           std::cos(static_cast<T>(2.0 * 3.14159265358979323846) * u2);
  }
  // Two independent standard normals from one Box–Muller draw.
  static void gaussianPair(signal::Xoshiro128pp& rng, T& a, T& b) {
    const T tiny = static_cast<T>(1.0 / 16777216.0);
    const T u1 = rng.template uniform<T>() + tiny;  // (0, 1]
    const T angle = static_cast<T>(2.0 * 3.14159265358979323846) * rng.template uniform<T>();
    const T radius = std::sqrt(static_cast<T>(-2) * std::log(u1));
    a = radius * std::cos(angle);
    b = radius * std::sin(angle);
  }

  struct SenseSums {
    std::uint32_t currentCodes = 0;
    std::uint32_t supplyCodes = 0;
    T current{};
    T supply{};
    int conversions = 0;
    bool currentClipped = false;
  };

  Params params_{};
  signal::Xoshiro128pp rng_{1};
  signal::Xoshiro128pp senseRng_{1};
  T current_{};
  T omega_{};
  T voltage_{};
  std::int64_t counts_ = 0;
  T frac_{};
  bool stuck_ = true;
  std::int64_t measuredCounts_ = 0;
  std::int64_t lastReadCounts_ = 0;
  T measuredSpeed_{};
  T time_{};
  T cachedDt_ = static_cast<T>(-1);
  int substeps_ = 1;
  T h_{};
  T decay_{};
  T supply_{};  // [V] at the bridge in the last sub-step
  SenseSums senseSums_{};
  int sensePhase_ = 0;  // Bresenham phase of the conversions within the current period
  T currentCode_{};
  bool currentClipped_ = false;
  T supplyCode_{};
  T sampledCurrent_{};
  T sampledSupply_{};
};

}  // namespace motorlab::plant
