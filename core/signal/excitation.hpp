// Excitation signals for identification experiments, sample by sample so the device needs no
// buffer: an experiment travels as kind + parameters + seed, and host and device produce the
// same samples (integer PRNG; levels exact to float rounding).
#pragma once

#include <cstdint>

#include "core/common/status.hpp"
#include "core/signal/prng.hpp"

namespace motorlab::signal {

enum class ExcitationKind : std::uint8_t {
  kRandomPwm,  // the paper's: random levels held for random times, drift-bounded
  kPrbs,       // maximum-length pseudo-random binary sequence, +-amplitude
  kChirp,      // linear frequency sweep f0 -> f1 over the duration
  kMultisine,  // harmonics of 1/period up to f1, Schroeder phases, scaled to peak = amplitude
  kSteps,      // staircase from -amplitude to +amplitude and back, each level held
  // Pairs of levels alternating in sign, growing to +-amplitude and back (0, +1, +2, -1, -2,
  // +3, +4, -3, -4 .. +-n, then the way back mirrored; steps of amplitude/n), each held: a
  // friction map whose travel stays within a few holds' worth, where a staircase's runs out one
  // way for half its duration.
  kAlternatingSteps,
  kCount
};

template <typename Scalar>
struct ExcitationSpec {
  ExcitationKind kind = ExcitationKind::kRandomPwm;
  Scalar ts = Scalar(0.02);          // sample time [s]
  Scalar amplitude = Scalar(60);     // largest |u| [duty %]
  Scalar minAmplitude = Scalar(15);  // random PWM: smallest |u| (clears dead band, stiction) [%]
  Scalar offset = Scalar(0);         // added to every sample [%]
  std::int32_t holdMin = 5;          // random PWM: shortest hold [samples]; PRBS/steps: the hold
  std::int32_t holdMax = 25;         // random PWM: longest hold [samples]
  std::int32_t prbsOrder = 9;        // PRBS register length (3..16): period 2^n - 1 holds
  Scalar f0 = Scalar(0.1);           // chirp start; multisine base = 1/period [Hz]
  Scalar f1 = Scalar(5);             // chirp end; multisine highest harmonic [Hz]
  Scalar period = Scalar(10);        // multisine period [s]
  std::int32_t steps = 5;            // (alternating) staircase levels on each side of zero
  Scalar duration = Scalar(60);      // [s]; the chirp needs it, others stop producing after it
  std::uint32_t seed = 1;
};

template <typename Scalar>
Status validate(const ExcitationSpec<Scalar>& spec);

template <typename Scalar>
class Excitation {
 public:
  // Validates and restarts from sample 0. On failure the generator keeps its old spec.
  Status reset(const ExcitationSpec<Scalar>& spec);
  // The next sample [duty %]; 0 once the duration is over.
  Scalar next();
  bool finished() const { return index_ >= total_; }
  std::int32_t index() const { return index_; }
  std::int32_t totalSamples() const { return total_; }
  const ExcitationSpec<Scalar>& spec() const { return spec_; }

 private:
  Scalar multisineRaw(Scalar t) const;

  ExcitationSpec<Scalar> spec_{};
  Xoshiro128pp rng_{};
  std::int32_t index_ = 0;
  std::int32_t total_ = 0;
  std::int32_t holdLeft_ = 0;
  Scalar level_ = Scalar(0);
  Scalar integral_ = Scalar(0);  // random PWM: sum of level x hold [% samples]
  std::uint32_t lfsr_ = 1;
  std::int32_t stair_ = 0;     // staircase position
  std::int32_t stairDir_ = 1;
  std::int32_t harmonics_ = 0;
  Scalar multisineScale_ = Scalar(1);
};

}  // namespace motorlab::signal
