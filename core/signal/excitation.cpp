#include "core/signal/excitation.hpp"

#include <cmath>

namespace motorlab::signal {

namespace {
template <typename Scalar>
constexpr Scalar kPi = Scalar(3.14159265358979323846);

// Taps (Fibonacci LFSR, feedback from the listed bits) for maximum-length sequences, n = 3..16.
constexpr std::uint32_t kPrbsTaps[17] = {0,      0,      0,      0x6,    0xC,    0x14,
                                         0x30,   0x60,   0xB8,   0x110,  0x240,  0x500,
                                         0xE08,  0x1C80, 0x3802, 0x6000, 0xD008};

std::uint32_t parity(std::uint32_t v) {
  v ^= v >> 16;
  v ^= v >> 8;
  v ^= v >> 4;
  v ^= v >> 2;
  v ^= v >> 1;
  return v & 1u;
}

// The alternating staircase's way out, hold j = 1 .. 2 n, in steps of amplitude / n: pairs of
// levels of one sign, then the same pair of the other, growing: +1, +2, -1, -2, +3, +4, -3, -4
// ... (an odd n ends +n, -n). The second of each pair follows a step of the same sign, so it
// settles as a staircase's level does, where a sign reversal may not within the hold on a
// slow axis; and no run of one sign lasts more than two holds.
std::int32_t alternatingLevel(std::int32_t j, std::int32_t n) {
  const std::int32_t pair = (j - 1) / 4, slot = (j - 1) % 4;
  const std::int32_t low = 2 * pair + 1;
  if (low + 1 > n) return slot == 0 ? n : -n;
  const std::int32_t magnitude = low + slot % 2;
  return slot < 2 ? magnitude : -magnitude;
}
}  // namespace

template <typename Scalar>
Status validate(const ExcitationSpec<Scalar>& s) {
  const auto finite = [](Scalar v) { return std::isfinite(v); };
  if (static_cast<int>(s.kind) >= static_cast<int>(ExcitationKind::kCount)) return Status::fail(ErrorCode::kInvalidArgument, "excitation: unknown kind");
  if (!finite(s.ts) || !(s.ts > Scalar(0))) return Status::fail(ErrorCode::kInvalidArgument, "excitation: ts must be finite and > 0");
  if (!finite(s.duration) || !(s.duration > Scalar(0))) return Status::fail(ErrorCode::kInvalidArgument, "excitation: duration must be finite and > 0");
  if (s.duration / s.ts > Scalar(2e9)) return Status::fail(ErrorCode::kInvalidArgument, "excitation: duration / ts is too many samples");
  if (!finite(s.amplitude) || !(s.amplitude > Scalar(0)) || s.amplitude > Scalar(100)) return Status::fail(ErrorCode::kInvalidArgument, "excitation: amplitude must be within (0, 100] %");
  if (!finite(s.offset) || std::fabs(s.offset) + s.amplitude > Scalar(100)) return Status::fail(ErrorCode::kInvalidArgument, "excitation: |offset| + amplitude must not exceed 100 %");
  switch (s.kind) {
    case ExcitationKind::kRandomPwm:
      if (!finite(s.minAmplitude) || s.minAmplitude < Scalar(0) || s.minAmplitude > s.amplitude) return Status::fail(ErrorCode::kInvalidArgument, "excitation: minAmplitude must be within 0..amplitude");
      if (s.holdMin < 1 || s.holdMax < s.holdMin) return Status::fail(ErrorCode::kInvalidArgument, "excitation: hold times need 1 <= holdMin <= holdMax");
      break;
    case ExcitationKind::kPrbs:
      if (s.prbsOrder < 3 || s.prbsOrder > 16) return Status::fail(ErrorCode::kInvalidArgument, "excitation: prbsOrder must be within 3..16");
      if (s.holdMin < 1) return Status::fail(ErrorCode::kInvalidArgument, "excitation: holdMin (the PRBS clock) must be >= 1");
      break;
    case ExcitationKind::kChirp:
      if (!finite(s.f0) || !finite(s.f1) || s.f0 < Scalar(0) || !(s.f1 > Scalar(0))) return Status::fail(ErrorCode::kInvalidArgument, "excitation: chirp needs 0 <= f0 and f1 > 0");
      if (s.f0 >= Scalar(0.5) / s.ts || s.f1 >= Scalar(0.5) / s.ts) return Status::fail(ErrorCode::kInvalidArgument, "excitation: chirp frequencies must stay below Nyquist (0.5 / ts)");
      break;
    case ExcitationKind::kMultisine:
      if (!finite(s.period) || !(s.period > s.ts * Scalar(4))) return Status::fail(ErrorCode::kInvalidArgument, "excitation: multisine period must exceed 4 samples");
      if (!finite(s.f1) || s.f1 < Scalar(1) / s.period || s.f1 >= Scalar(0.5) / s.ts) return Status::fail(ErrorCode::kInvalidArgument, "excitation: multisine f1 must be within 1/period .. Nyquist");
      if (s.f1 * s.period > Scalar(200)) return Status::fail(ErrorCode::kInvalidArgument, "excitation: multisine has more than 200 harmonics");
      break;
    case ExcitationKind::kSteps:
    case ExcitationKind::kAlternatingSteps:
      if (s.steps < 1 || s.steps > 100) return Status::fail(ErrorCode::kInvalidArgument, "excitation: steps must be within 1..100");
      if (s.holdMin < 1) return Status::fail(ErrorCode::kInvalidArgument, "excitation: holdMin (the step hold) must be >= 1");
      break;
    case ExcitationKind::kCount: break;
  }
  return Status::success();
}

template <typename Scalar>
Scalar Excitation<Scalar>::multisineRaw(Scalar t) const {
  Scalar sum = Scalar(0);
  for (std::int32_t k = 1; k <= harmonics_; ++k) {
    // Schroeder phases keep the crest factor low (Schroeder 1970).
    const Scalar phase = -kPi<Scalar> * Scalar(k) * Scalar(k - 1) / Scalar(harmonics_);
    sum += std::cos(Scalar(2) * kPi<Scalar> * Scalar(k) * t / spec_.period + phase);
  }
  return sum;
}

template <typename Scalar>
Status Excitation<Scalar>::reset(const ExcitationSpec<Scalar>& spec) {
  if (const Status s = validate(spec); !s.ok()) return s;
  spec_ = spec;
  rng_.reseed(spec.seed);
  index_ = 0;
  total_ = static_cast<std::int32_t>(std::lround(spec.duration / spec.ts));
  holdLeft_ = 0;
  level_ = Scalar(0);
  integral_ = Scalar(0);
  lfsr_ = 1u + (spec.seed % ((1u << spec.prbsOrder) - 1u));  // any non-zero start
  stair_ = 0;
  stairDir_ = 1;
  harmonics_ = 0;
  if (spec.kind == ExcitationKind::kMultisine) {
    harmonics_ = static_cast<std::int32_t>(spec.f1 * spec.period + Scalar(1e-3));
    // Scale to the requested peak, found over one period on the sample grid.
    const auto n = static_cast<std::int32_t>(std::lround(spec.period / spec.ts));
    Scalar peak = Scalar(0);
    for (std::int32_t i = 0; i < n; ++i) peak = std::fmax(peak, std::fabs(multisineRaw(Scalar(i) * spec.ts)));
    multisineScale_ = peak > Scalar(0) ? spec.amplitude / peak : Scalar(0);
  }
  return Status::success();
}

template <typename Scalar>
Scalar Excitation<Scalar>::next() {
  if (index_ >= total_) return Scalar(0);
  const Scalar t = Scalar(index_) * spec_.ts;
  Scalar u = Scalar(0);
  switch (spec_.kind) {
    case ExcitationKind::kRandomPwm:
      if (holdLeft_ == 0) {
        const Scalar magnitude =
            spec_.minAmplitude + (spec_.amplitude - spec_.minAmplitude) * rng_.uniform<Scalar>();
        bool positive = (rng_.next() & 1u) != 0u;
        // The plant integrates duty into position: when the duty-time sum has wandered more
        // than four longest holds at full amplitude from zero, the sign is chosen to bring it
        // back, so the position stays bounded and the record is near zero-mean.
        const Scalar bound = Scalar(4) * spec_.amplitude * Scalar(spec_.holdMax);
        if (integral_ > bound) positive = false;
        if (integral_ < -bound) positive = true;
        level_ = positive ? magnitude : -magnitude;
        holdLeft_ = rng_.uniformInt(spec_.holdMin, spec_.holdMax);
        integral_ += level_ * Scalar(holdLeft_);
      }
      --holdLeft_;
      u = level_;
      break;
    case ExcitationKind::kPrbs:
      if (holdLeft_ == 0) {
        const std::uint32_t bit = parity(lfsr_ & kPrbsTaps[spec_.prbsOrder]);
        lfsr_ = ((lfsr_ << 1) | bit) & ((1u << spec_.prbsOrder) - 1u);
        level_ = (lfsr_ & 1u) ? spec_.amplitude : -spec_.amplitude;
        holdLeft_ = spec_.holdMin;
      }
      --holdLeft_;
      u = level_;
      break;
    case ExcitationKind::kChirp: {
      // Phase of a linear sweep: 2 pi (f0 t + (f1 - f0) t^2 / (2 T)).
      const Scalar phase = Scalar(2) * kPi<Scalar> *
                           (spec_.f0 * t + (spec_.f1 - spec_.f0) * t * t / (Scalar(2) * spec_.duration));
      u = spec_.amplitude * std::sin(phase);
      break;
    }
    case ExcitationKind::kMultisine:
      u = multisineScale_ * multisineRaw(t);
      break;
    case ExcitationKind::kSteps:
      if (holdLeft_ == 0) {
        if (index_ > 0) {
          if (stair_ + stairDir_ > spec_.steps || stair_ + stairDir_ < -spec_.steps) stairDir_ = -stairDir_;
          stair_ += stairDir_;
        }
        level_ = spec_.amplitude * Scalar(stair_) / Scalar(spec_.steps);
        holdLeft_ = spec_.holdMin;
      }
      --holdLeft_;
      u = level_;
      break;
    case ExcitationKind::kAlternatingSteps: {
      // Hold j of each cycle of 4 n: 0; j = 1 .. 2 n the way out, the way back mirrored.
      const std::int32_t n = spec_.steps;
      const std::int32_t j = (index_ / spec_.holdMin) % (4 * n);
      const std::int32_t level = j == 0 ? 0 : alternatingLevel(j <= 2 * n ? j : 4 * n - j, n);
      u = spec_.amplitude * Scalar(level) / Scalar(n);
      break;
    }
    case ExcitationKind::kCount: break;
  }
  ++index_;
  return u + spec_.offset;
}

template Status validate(const ExcitationSpec<float>&);
template class Excitation<float>;
#if !defined(MOTORLAB_DEVICE_BUILD)
template Status validate(const ExcitationSpec<double>&);
template class Excitation<double>;
#endif

}  // namespace motorlab::signal
