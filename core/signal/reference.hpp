// Position references as pure functions of time, so the MPC's preview r(k+1..k+Np) is just the
// same function evaluated ahead. Units are the output's (m for position).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/common/status.hpp"

namespace motorlab::signal {

enum class ReferenceKind : std::uint8_t {
  kStep,       // 0 before start, amplitude after
  kSine,       // amplitude sin(2 pi (t - start) / period), from start
  kSquare,     // +-amplitude with the given period, from start
  kRamp,       // slope (t - start), saturating at +-amplitude
  kTrapezoid,  // ramp up over rampTime, hold for holdTime, ramp down, rest; repeats with period
  kSamples,    // a list of samples at ts, holding the last one after the end
  kCount
};

template <typename Scalar>
struct ReferenceSpec {
  ReferenceKind kind = ReferenceKind::kStep;
  Scalar amplitude = Scalar(2);  // the paper's 2 m step and 2 m sine
  Scalar offset = Scalar(0);
  Scalar start = Scalar(0);      // [s]
  Scalar period = Scalar(10);    // [s] sine, square, trapezoid
  Scalar slope = Scalar(0.5);    // [unit/s] ramp
  Scalar rampTime = Scalar(2);   // [s] trapezoid
  Scalar holdTime = Scalar(3);   // [s] trapezoid
  // kSamples: the caller owns the storage and keeps it alive while the reference is used.
  const Scalar* samples = nullptr;
  std::int32_t sampleCount = 0;
  Scalar sampleTs = Scalar(0.02);
};

template <typename Scalar>
Status validate(const ReferenceSpec<Scalar>& s) {
  const auto finite = [](Scalar v) { return std::isfinite(v); };
  if (static_cast<int>(s.kind) >= static_cast<int>(ReferenceKind::kCount)) return Status::fail(ErrorCode::kInvalidArgument, "reference: unknown kind");
  if (!finite(s.amplitude) || !finite(s.offset) || !finite(s.start)) return Status::fail(ErrorCode::kNotFinite, "reference: amplitude, offset and start must be finite");
  switch (s.kind) {
    case ReferenceKind::kSine:
    case ReferenceKind::kSquare:
      if (!finite(s.period) || !(s.period > Scalar(0))) return Status::fail(ErrorCode::kInvalidArgument, "reference: period must be finite and > 0");
      break;
    case ReferenceKind::kRamp:
      if (!finite(s.slope)) return Status::fail(ErrorCode::kNotFinite, "reference: slope must be finite");
      break;
    case ReferenceKind::kTrapezoid:
      if (!finite(s.rampTime) || !(s.rampTime > Scalar(0))) return Status::fail(ErrorCode::kInvalidArgument, "reference: rampTime must be finite and > 0");
      if (!finite(s.holdTime) || s.holdTime < Scalar(0)) return Status::fail(ErrorCode::kInvalidArgument, "reference: holdTime must be finite and >= 0");
      if (!finite(s.period) || s.period < Scalar(2) * s.rampTime + s.holdTime) return Status::fail(ErrorCode::kInvalidArgument, "reference: trapezoid period must cover 2 rampTime + holdTime");
      break;
    case ReferenceKind::kSamples:
      if (s.samples == nullptr || s.sampleCount < 1) return Status::fail(ErrorCode::kInvalidArgument, "reference: a sample list needs at least one sample");
      if (!finite(s.sampleTs) || !(s.sampleTs > Scalar(0))) return Status::fail(ErrorCode::kInvalidArgument, "reference: sampleTs must be finite and > 0");
      for (std::int32_t i = 0; i < s.sampleCount; ++i) {
        if (!finite(s.samples[i])) return Status::fail(ErrorCode::kNotFinite, "reference: a sample is NaN or inf");
      }
      break;
    default: break;
  }
  return Status::success();
}

// r(t) for a validated spec.
template <typename Scalar>
Scalar referenceAt(const ReferenceSpec<Scalar>& s, Scalar t) {
  constexpr Scalar kTwoPi = Scalar(6.28318530717958647692);
  const Scalar tau = t - s.start;
  if (s.kind != ReferenceKind::kSamples && tau < Scalar(0)) return s.offset;
  switch (s.kind) {
    case ReferenceKind::kStep: return s.offset + s.amplitude;
    case ReferenceKind::kSine: return s.offset + s.amplitude * std::sin(kTwoPi * tau / s.period);
    case ReferenceKind::kSquare: {
      const Scalar phase = tau / s.period - std::floor(tau / s.period);
      return s.offset + (phase < Scalar(0.5) ? s.amplitude : -s.amplitude);
    }
    case ReferenceKind::kRamp: {
      const Scalar limit = std::fabs(s.amplitude);
      const Scalar r = s.slope * tau;
      return s.offset + (r > limit ? limit : (r < -limit ? -limit : r));
    }
    case ReferenceKind::kTrapezoid: {
      const Scalar local = tau - s.period * std::floor(tau / s.period);
      Scalar shape = Scalar(0);
      if (local < s.rampTime) {
        shape = local / s.rampTime;
      } else if (local < s.rampTime + s.holdTime) {
        shape = Scalar(1);
      } else if (local < Scalar(2) * s.rampTime + s.holdTime) {
        shape = Scalar(1) - (local - s.rampTime - s.holdTime) / s.rampTime;
      }
      return s.offset + s.amplitude * shape;
    }
    case ReferenceKind::kSamples: {
      if (tau <= Scalar(0)) return s.offset + s.samples[0];
      const auto i = static_cast<std::int32_t>(std::floor(tau / s.sampleTs + Scalar(1e-4)));
      return s.offset + s.samples[i < s.sampleCount ? i : s.sampleCount - 1];
    }
    default: return s.offset;
  }
}

}  // namespace motorlab::signal
