#include "core/protocol/messages.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <type_traits>

#include "core/protocol/layout.hpp"

namespace motorlab::protocol {

const char* messageTypeName(std::uint8_t type) {
  switch (static_cast<MessageType>(type)) {
    case MessageType::kHello:
      return "HELLO";
    case MessageType::kHeartbeat:
      return "HEARTBEAT";
    case MessageType::kStop:
      return "STOP";
    case MessageType::kSetMode:
      return "SET_MODE";
    case MessageType::kSetModel:
      return "SET_MODEL";
    case MessageType::kSetMpc:
      return "SET_MPC";
    case MessageType::kSetEstimator:
      return "SET_ESTIMATOR";
    case MessageType::kStartExcitation:
      return "START_EXCITATION";
    case MessageType::kSetReference:
      return "SET_REFERENCE";
    case MessageType::kSetpointChunk:
      return "SETPOINT_CHUNK";
    case MessageType::kSetTelemetry:
      return "SET_TELEMETRY";
    case MessageType::kGetInfo:
      return "GET_INFO";
    case MessageType::kClearFault:
      return "CLEAR_FAULT";
    case MessageType::kSetLimits:
      return "SET_LIMITS";
    case MessageType::kSetRig:
      return "SET_RIG";
    case MessageType::kHelloAck:
      return "HELLO_ACK";
    case MessageType::kAck:
      return "ACK";
    case MessageType::kNack:
      return "NACK";
    case MessageType::kTelemetry:
      return "TELEMETRY";
    case MessageType::kFault:
      return "FAULT";
    case MessageType::kLog:
      return "LOG";
    case MessageType::kControllerInfo:
      return "CONTROLLER_INFO";
    case MessageType::kLinkCounters:
      return "LINK_COUNTERS";
  }
  return "UNKNOWN";
}

namespace {
// Every fault code's name and its description for an operator, in FaultCode order: one table,
// so a new code cannot leave either behind. The device build keeps no descriptions (flash).
struct FaultText {
  const char* name;
  const char* description;
};
constexpr const char* describe(const char* text) {
  return layout::ruleText(text);
}
constexpr FaultText kFaultTexts[] = {
    {"none", describe("no fault")},
    {"link lost", describe("link lost (no valid frame for 300 ms)")},
    {"e-stop", describe("E-STOP")},
    {"position window", describe("the wheel left the position window")},
    {"setpoint underrun", describe("setpoint underrun")},
    {"overrun", describe("control period overrun")},
    {"estimate not finite", describe("the estimate is not finite")},
    {"estimate diverged from the encoder", describe("the estimate diverged from the encoder")},
    {"solver failure", describe("the MPC step failed")},
    {"non-finite command", describe("a non-finite duty")},
};
static_assert(sizeof(kFaultTexts) / sizeof(kFaultTexts[0]) == static_cast<int>(FaultCode::kCount),
              "every FaultCode needs a name and a description");
constexpr FaultText kUnknownFault{"unknown", describe("an unknown fault")};

const FaultText& faultText(FaultCode code) {
  const auto i = static_cast<unsigned>(code);
  return i < static_cast<unsigned>(FaultCode::kCount) ? kFaultTexts[i] : kUnknownFault;
}
}  // namespace

const char* faultName(FaultCode code) {
  return faultText(code).name;
}
const char* faultDescription(FaultCode code) {
  return faultText(code).description;
}

const char* fieldName(Field f) {
  constexpr const char* kNames[] = {
      "none",
      "nx",
      "nu",
      "ny",
      "ts",
      "A",
      "B",
      "C",
      "Np",
      "Nc",
      "outputWeight",
      "rWeight",
      "uMin",
      "uMax",
      "duMin",
      "duMax",
      "flags",
      "yMin",
      "yMax",
      "maxIterations",
      "tolerance",
      "kind",
      "processNoise",
      "positionNoise",
      "speedNoise",
      "positionWindow",
      "maxDivergence",
      "mode",
      "duty",
      "duration",
      "amplitude",
      "minAmplitude",
      "offset",
      "holdMin",
      "holdMax",
      "prbsOrder",
      "f0",
      "f1",
      "period",
      "steps",
      "positionLimit",
      "start",
      "slope",
      "rampTime",
      "holdTime",
      "count",
      "samples",
      "decimation",
      "board",
      "maxNx",
      "maxNy",
      "maxNp",
      "maxNc",
      "controlPeriodUs",
      "latch",
      "code",
      "modeBefore",
      "u",
      "level",
      "ky",
      "kmpc",
      "deadBand",
      "frictionPositive",
      "frictionNegative",
      "currentGain",
      "currentOffset",
      "supplyRatio",
      "wheelRadius",
      "countsPerRev",
      "resistance",
      "inductance",
      "backEmf",
      "currentNoise",
  };
  static_assert(sizeof(kNames) / sizeof(kNames[0]) == static_cast<int>(Field::kCount),
                "every Field needs a name");
  const auto i = static_cast<unsigned>(f);
  return i < static_cast<unsigned>(Field::kCount) ? kNames[i] : "unknown";
}

DeviceLimits limitsOf(const HelloAck& info) {
  DeviceLimits l;
  l.maxNx = info.maxNx;
  l.maxNy = info.maxNy;
  l.maxNp = info.maxNp;
  l.maxNc = info.maxNc;
  l.maxIterations = info.maxIterations;
  l.controlPeriodUs = info.controlPeriodUs;
  return l;
}

// ---- The payloads -------------------------------------------------------------------------------
//
// Each message's fields in wire order, described once (layout.hpp); the rules that relate two
// fields follow its table as code. MOTORLAB_DEFINE_MESSAGE derives check, validate, write and
// read from them and asserts the payload size the README's table gives (at most, for the
// variable ones).

namespace {

using layout::capacity;
using layout::countOf;
using layout::duty;
using layout::FieldSpec;
using layout::finite;
using layout::flagsIn;
using layout::known;
using layout::Limit;
using layout::negative;
using layout::none;
using layout::nonNegative;
using layout::nonZero;
using layout::percent;
using layout::positive;
using layout::productOf;
using layout::range;
using layout::restOfPayload;
using layout::sumOf;

constexpr layout::Fields kNoFields{};

FieldError refuse(Error code, Field field, const char* rule, float value, float min = 0.0f,
                  float max = 0.0f) {
  FieldError e;
  e.code = code;
  e.field = field;
  e.rule = layout::ruleText(rule);
  e.value = value;
  e.min = min;
  e.max = max;
  return e;
}

// Messages whose fields are independent of each other.
template <typename M>
FieldError related(const M&, const DeviceLimits&) {
  return {};
}

}  // namespace

#define MOTORLAB_DEFINE_MESSAGE(M, FIELDS, PAYLOAD_BYTES)                                 \
  static_assert(std::is_trivially_copyable_v<M> && std::is_standard_layout_v<M>);         \
  static_assert(layout::sizeAtCapacity(FIELDS) == (PAYLOAD_BYTES), #M "'s payload size"); \
  static_assert(layout::sizeAtCapacity(FIELDS) <= kMaxPayloadSize);                       \
  FieldError check(const M& m, const DeviceLimits& limits) {                              \
    const FieldError e = layout::check(FIELDS, &m, limits);                               \
    return e.ok() ? related(m, limits) : e;                                               \
  }                                                                                       \
  Error validate(const M& m) {                                                            \
    return check(m, kWireLimits).code;                                                    \
  }                                                                                       \
  void write(Writer& w, const M& m) {                                                     \
    layout::write(w, FIELDS, &m);                                                         \
  }                                                                                       \
  FieldError read(const std::uint8_t* payload, std::size_t size, M& m) {                  \
    m = M{};                                                                              \
    const FieldError e = layout::read(payload, size, FIELDS, &m);                         \
    return e.ok() ? related(m, kWireLimits) : e;                                          \
  }

// ---- Messages without payload ------------------------------------------------------------------

MOTORLAB_DEFINE_MESSAGE(Heartbeat, kNoFields, 0)
MOTORLAB_DEFINE_MESSAGE(Stop, kNoFields, 0)
MOTORLAB_DEFINE_MESSAGE(GetInfo, kNoFields, 0)
MOTORLAB_DEFINE_MESSAGE(ClearFault, kNoFields, 0)

// ---- HELLO -------------------------------------------------------------------------------------

namespace {
// Any version: the device answers with its own and the host decides.
constexpr FieldSpec kHello[] = {
    MOTORLAB_FIELD(Hello, protocolVersion, Field::kNone, none()),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(Hello, kHello, 2)

// ---- SET_MODE ----------------------------------------------------------------------------------

namespace {
constexpr FieldSpec kSetMode[] = {
    MOTORLAB_FIELD(SetMode, mode, Field::kMode,
                   known<Mode>("idle, open loop, excitation or closed loop")),
    MOTORLAB_FIELD(SetMode, duty, Field::kDuty, duty("-100 <= duty <= 100 [%]")),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetMode, kSetMode, 5)

// ---- SET_MODEL ---------------------------------------------------------------------------------

namespace {
constexpr std::uint8_t kModelNx = MOTORLAB_COUNT(SetModel, nx);
constexpr std::uint8_t kModelNu = MOTORLAB_COUNT(SetModel, nu);
constexpr std::uint8_t kModelNy = MOTORLAB_COUNT(SetModel, ny);
constexpr FieldSpec kSetModel[] = {
    MOTORLAB_FIELD(SetModel, nx, Field::kNx, capacity(Limit::kMaxNx, "1 <= nx <= maxNx")),
    MOTORLAB_FIELD(SetModel, nu, Field::kInputs, range(kNu, kNu, "nu = 1 (the duty)")),
    MOTORLAB_FIELD(SetModel, ny, Field::kNy, capacity(Limit::kMaxNy, "1 <= ny <= maxNy")),
    MOTORLAB_FIELD(SetModel, ts, Field::kTs, positive("ts > 0 [s]")),
    MOTORLAB_FIELD(SetModel, a, Field::kA, finite(), productOf(kModelNx, kModelNx)),
    MOTORLAB_FIELD(SetModel, b, Field::kB, finite(), productOf(kModelNx, kModelNu)),
    MOTORLAB_FIELD(SetModel, c, Field::kC, finite(), productOf(kModelNy, kModelNx)),
};

FieldError related(const SetModel& m, const DeviceLimits& limits) {
  if (limits.controlPeriodUs == 0) return {};
  // The device runs the model once per control period: it must be sampled at that period.
  const float period = static_cast<float>(limits.controlPeriodUs) * 1e-6f;
  if (std::fabs(m.ts - period) > 1e-6f) {
    return refuse(Error::kOutOfRange, Field::kTs, "ts = the device's control period", m.ts, period,
                  period);
  }
  return {};
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetModel, kSetModel,
                        3 + 4 + 4 * (kMaxNx * kMaxNx + kMaxNx * kNu + kMaxNy * kMaxNx))

// ---- SET_MPC -----------------------------------------------------------------------------------

namespace {
constexpr const char* kNcRule = "1 <= Nc <= min(Np, maxNc)";
constexpr const char* kOutputWeightRule = "each >= 0, one > 0";
constexpr const char* kUMinRule = "-100 <= uMin < uMax [%]";
constexpr const char* kYBoundsRule = "yMin <= yMax";
constexpr FieldSpec kSetMpc[] = {
    MOTORLAB_FIELD(SetMpc, np, Field::kNp, capacity(Limit::kMaxNp, "1 <= Np <= maxNp")),
    MOTORLAB_FIELD(SetMpc, nc, Field::kNc, capacity(Limit::kMaxNc, kNcRule)),
    MOTORLAB_FIELD(SetMpc, outputWeight, Field::kOutputWeight, nonNegative(kOutputWeightRule)),
    MOTORLAB_FIELD(SetMpc, rWeight, Field::kRWeight, positive("R > 0")),
    MOTORLAB_FIELD(SetMpc, uMin, Field::kUMin, duty(kUMinRule)),
    MOTORLAB_FIELD(SetMpc, uMax, Field::kUMax, duty("uMin < uMax <= 100 [%]")),
    MOTORLAB_FIELD(SetMpc, duMin, Field::kDuMin, negative("duMin < 0 [%/sample]")),
    MOTORLAB_FIELD(SetMpc, duMax, Field::kDuMax, positive("duMax > 0 [%/sample]")),
    MOTORLAB_FIELD(SetMpc, flags, Field::kFlags,
                   flagsIn(SetMpc::kKnownFlags, "output bounds | reference preview")),
    MOTORLAB_FIELD(SetMpc, yMin, Field::kYMin, finite(kYBoundsRule)),
    MOTORLAB_FIELD(SetMpc, yMax, Field::kYMax, finite(kYBoundsRule)),
    MOTORLAB_FIELD(SetMpc, maxIterations, Field::kMaxIterations,
                   capacity(Limit::kMaxIterations, "1 <= maxIterations <= the device's cap")),
    MOTORLAB_FIELD(SetMpc, tolerance, Field::kTolerance, positive("tolerance > 0")),
};

FieldError related(const SetMpc& m, const DeviceLimits& limits) {
  if (m.nc > m.np) {
    const unsigned ncLimit = m.np < limits.maxNc ? m.np : limits.maxNc;
    return refuse(Error::kOutOfRange, Field::kNc, kNcRule, m.nc, 1.0f, static_cast<float>(ncLimit));
  }
  if (!(m.outputWeight[0] > 0.0f) && !(m.outputWeight[1] > 0.0f)) {
    return refuse(Error::kOutOfRange, Field::kOutputWeight, kOutputWeightRule, 0.0f);
  }
  if (!(m.uMin < m.uMax)) {
    return refuse(Error::kOutOfRange, Field::kUMin, kUMinRule, m.uMin, -kMaxDuty, m.uMax);
  }
  if ((m.flags & SetMpc::kFlagOutputBounds) != 0) {
    for (std::size_t i = 0; i < kMaxNy; ++i) {
      if (m.yMin[i] > m.yMax[i]) {
        return refuse(Error::kOutOfRange, Field::kYMin, kYBoundsRule, m.yMin[i],
                      -std::numeric_limits<float>::infinity(), m.yMax[i]);
      }
    }
  }
  return {};
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetMpc, kSetMpc, 53)

// ---- SET_ESTIMATOR -----------------------------------------------------------------------------

namespace {
constexpr const char* kPositionNoiseRule = ">= 0, > 0 for kalman";
constexpr const char* kFrictionNegativeRule = "-100 <= frictionNegative <= frictionPositive [%]";
constexpr const char* kResistanceRule = ">= 0, > 0 for current [ohm]";
constexpr const char* kBackEmfRule = ">= 0, > 0 for current [V s/m]";
constexpr const char* kCurrentNoiseRule = ">= 0, > 0 for current [A]";
constexpr const char* kEstimatorFlagsRule = "friction feed-forward (friction or current only)";
constexpr FieldSpec kSetEstimator[] = {
    MOTORLAB_FIELD(SetEstimator, kind, Field::kKind,
                   known<EstimatorKind>("sensorless, kalman, friction or current")),
    MOTORLAB_FIELD(SetEstimator, processNoise, Field::kProcessNoise, nonNegative()),
    MOTORLAB_FIELD(SetEstimator, positionNoise, Field::kPositionNoise,
                   nonNegative(kPositionNoiseRule)),
    MOTORLAB_FIELD(SetEstimator, speedNoise, Field::kSpeedNoise, nonNegative()),
    MOTORLAB_FIELD(SetEstimator, deadBand, Field::kDeadBand, percent("0 <= deadBand <= 100 [%]")),
    MOTORLAB_FIELD(SetEstimator, frictionPositive, Field::kFrictionPositive,
                   duty("-100 <= frictionPositive <= 100 [%]")),
    MOTORLAB_FIELD(SetEstimator, frictionNegative, Field::kFrictionNegative,
                   duty(kFrictionNegativeRule)),
    MOTORLAB_FIELD(SetEstimator, resistance, Field::kResistance, nonNegative(kResistanceRule)),
    MOTORLAB_FIELD(SetEstimator, inductance, Field::kInductance, nonNegative(">= 0 [H]")),
    MOTORLAB_FIELD(SetEstimator, backEmf, Field::kBackEmf, nonNegative(kBackEmfRule)),
    MOTORLAB_FIELD(SetEstimator, currentNoise, Field::kCurrentNoise,
                   nonNegative(kCurrentNoiseRule)),
    MOTORLAB_FIELD(SetEstimator, flags, Field::kFlags,
                   flagsIn(SetEstimator::kKnownFlags, kEstimatorFlagsRule)),
};

FieldError related(const SetEstimator& m, const DeviceLimits&) {
  if (m.kind == EstimatorKind::kKalman && !(m.positionNoise > 0.0f)) {
    return refuse(Error::kOutOfRange, Field::kPositionNoise, kPositionNoiseRule, m.positionNoise);
  }
  if (m.frictionNegative > m.frictionPositive) {
    return refuse(Error::kOutOfRange, Field::kFrictionNegative, kFrictionNegativeRule,
                  m.frictionNegative, -kMaxDuty, m.frictionPositive);
  }
  if (m.kind == EstimatorKind::kCurrent) {
    if (!(m.resistance > 0.0f))
      return refuse(Error::kOutOfRange, Field::kResistance, kResistanceRule, m.resistance);
    if (!(m.backEmf > 0.0f))
      return refuse(Error::kOutOfRange, Field::kBackEmf, kBackEmfRule, m.backEmf);
    if (!(m.currentNoise > 0.0f))
      return refuse(Error::kOutOfRange, Field::kCurrentNoise, kCurrentNoiseRule, m.currentNoise);
  }
  const bool frictionKnown =
      m.kind == EstimatorKind::kFriction || m.kind == EstimatorKind::kCurrent;
  if ((m.flags & SetEstimator::kFlagFrictionFeedForward) != 0 && !frictionKnown) {
    return refuse(Error::kOutOfRange, Field::kFlags, kEstimatorFlagsRule,
                  static_cast<float>(m.flags));
  }
  return {};
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetEstimator, kSetEstimator, 42)

// ---- START_EXCITATION --------------------------------------------------------------------------

namespace {
constexpr const char* kMinAmplitudeRule = "0 <= minAmplitude <= amplitude [%]";
constexpr const char* kOffsetRule = "|offset| + amplitude <= 100 [%]";
constexpr const char* kHoldMaxRule = "holdMax >= holdMin [samples]";
constexpr FieldSpec kStartExcitation[] = {
    MOTORLAB_FIELD(StartExcitation, kind, Field::kKind,
                   known<ExcitationKind>(
                       "random PWM, PRBS, chirp, multisine, steps or alternating steps")),
    MOTORLAB_FIELD(StartExcitation, seed, Field::kNone, none()),
    MOTORLAB_FIELD(StartExcitation, duration, Field::kDuration, positive("duration > 0 [s]")),
    MOTORLAB_FIELD(StartExcitation, amplitude, Field::kAmplitude,
                   percent("0 <= amplitude <= 100 [%]")),
    MOTORLAB_FIELD(StartExcitation, minAmplitude, Field::kMinAmplitude,
                   nonNegative(kMinAmplitudeRule)),
    MOTORLAB_FIELD(StartExcitation, offset, Field::kOffset, finite(kOffsetRule)),
    MOTORLAB_FIELD(StartExcitation, holdMin, Field::kHoldMin, nonZero("holdMin >= 1 [samples]")),
    MOTORLAB_FIELD(StartExcitation, holdMax, Field::kHoldMax, nonZero(kHoldMaxRule)),
    MOTORLAB_FIELD(StartExcitation, prbsOrder, Field::kPrbsOrder,
                   range(StartExcitation::kMinPrbsOrder, StartExcitation::kMaxPrbsOrder,
                         "3 <= prbsOrder <= 16")),
    MOTORLAB_FIELD(StartExcitation, f0, Field::kF0, nonNegative("f0 >= 0 [Hz]")),
    MOTORLAB_FIELD(StartExcitation, f1, Field::kF1, nonNegative("f1 >= 0 [Hz]")),
    MOTORLAB_FIELD(StartExcitation, period, Field::kPeriod, positive("period > 0 [s]")),
    MOTORLAB_FIELD(StartExcitation, steps, Field::kSteps, nonZero("steps >= 1")),
    MOTORLAB_FIELD(StartExcitation, positionLimit, Field::kPositionLimit,
                   nonNegative(">= 0 [m], 0 = none")),
};

FieldError related(const StartExcitation& m, const DeviceLimits&) {
  if (m.minAmplitude > m.amplitude) {
    return refuse(Error::kOutOfRange, Field::kMinAmplitude, kMinAmplitudeRule, m.minAmplitude, 0.0f,
                  m.amplitude);
  }
  const float offsetLimit = kMaxDuty - m.amplitude;
  if (std::fabs(m.offset) > offsetLimit) {
    return refuse(Error::kOutOfRange, Field::kOffset, kOffsetRule, m.offset, -offsetLimit,
                  offsetLimit);
  }
  if (m.holdMax < m.holdMin) {
    return refuse(Error::kOutOfRange, Field::kHoldMax, kHoldMaxRule, m.holdMax, m.holdMin,
                  std::numeric_limits<std::uint16_t>::max());
  }
  return {};
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(StartExcitation, kStartExcitation, 43)

// ---- SET_REFERENCE -----------------------------------------------------------------------------

namespace {
constexpr const char* kReferencePeriodRule = "period > 0 [s] for sine, square and trapezoid";
constexpr const char* kRampTimeRule = "rampTime > 0 [s] for a trapezoid";
constexpr const char* kHoldTimeRule = "holdTime >= 0 [s], 2 rampTime + holdTime <= period";
constexpr FieldSpec kSetReference[] = {
    MOTORLAB_FIELD(SetReference, kind, Field::kKind,
                   known<ReferenceKind>("step, sine, square, ramp, trapezoid or streamed")),
    MOTORLAB_FIELD(SetReference, amplitude, Field::kAmplitude, finite()),
    MOTORLAB_FIELD(SetReference, offset, Field::kOffset, finite()),
    MOTORLAB_FIELD(SetReference, start, Field::kStart, finite()),
    MOTORLAB_FIELD(SetReference, period, Field::kPeriod, finite(kReferencePeriodRule)),
    MOTORLAB_FIELD(SetReference, slope, Field::kSlope, finite()),
    MOTORLAB_FIELD(SetReference, rampTime, Field::kRampTime, finite(kRampTimeRule)),
    MOTORLAB_FIELD(SetReference, holdTime, Field::kHoldTime, finite(kHoldTimeRule)),
    MOTORLAB_FIELD(SetReference, totalSamples, Field::kNone, none()),
};

FieldError related(const SetReference& m, const DeviceLimits&) {
  switch (m.kind) {
    case ReferenceKind::kSine:
    case ReferenceKind::kSquare:
      if (!(m.period > 0.0f)) {
        return refuse(Error::kOutOfRange, Field::kPeriod, kReferencePeriodRule, m.period);
      }
      break;
    case ReferenceKind::kTrapezoid:
      if (!(m.rampTime > 0.0f)) {
        return refuse(Error::kOutOfRange, Field::kRampTime, kRampTimeRule, m.rampTime);
      }
      if (m.holdTime < 0.0f) {
        return refuse(Error::kOutOfRange, Field::kHoldTime, kHoldTimeRule, m.holdTime);
      }
      if (m.period < 2.0f * m.rampTime + m.holdTime) {
        return refuse(Error::kOutOfRange, Field::kPeriod, kHoldTimeRule, m.period,
                      2.0f * m.rampTime + m.holdTime, std::numeric_limits<float>::infinity());
      }
      break;
    default:
      break;
  }
  return {};
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetReference, kSetReference, 33)

// ---- SETPOINT_CHUNK ----------------------------------------------------------------------------

namespace {
constexpr FieldSpec kSetpointChunk[] = {
    MOTORLAB_FIELD(SetpointChunk, startIndex, Field::kNone, none()),
    MOTORLAB_FIELD(SetpointChunk, count, Field::kSampleCount,
                   range(1, kMaxChunkSamples, "1 <= count <= 50")),
    MOTORLAB_FIELD(SetpointChunk, samples, Field::kSamples, finite(),
                   countOf(MOTORLAB_COUNT(SetpointChunk, count))),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetpointChunk, kSetpointChunk, 5 + 4 * kMaxChunkSamples)

// ---- SET_TELEMETRY -----------------------------------------------------------------------------

namespace {
constexpr FieldSpec kSetTelemetry[] = {
    MOTORLAB_FIELD(SetTelemetry, rateHz, Field::kNone, none()),
    MOTORLAB_FIELD(SetTelemetry, decimation, Field::kDecimation, nonZero("decimation >= 1")),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetTelemetry, kSetTelemetry, 4)

// ---- SET_LIMITS --------------------------------------------------------------------------------

namespace {
constexpr const char* kLimitRule = ">= 0 [m], 0 = off";
constexpr FieldSpec kSetLimits[] = {
    MOTORLAB_FIELD(SetLimits, positionWindow, Field::kPositionWindow, nonNegative(kLimitRule)),
    MOTORLAB_FIELD(SetLimits, maxDivergence, Field::kMaxDivergence, nonNegative(kLimitRule)),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetLimits, kSetLimits, 8)

// ---- SET_RIG -----------------------------------------------------------------------------------

namespace {
constexpr const char* kWheelRadiusRule = "0.005 < wheelRadius <= 2 [m]";
constexpr const char* kCountsPerRevRule = "1 <= countsPerRev <= 1048576";
constexpr const char* kCurrentGainRule = "currentGain > 0 [V/A]";
constexpr const char* kSupplyRatioRule = "0 < supplyRatio <= 1";
constexpr FieldSpec kSetRig[] = {
    MOTORLAB_FIELD(SetRig, wheelRadius, Field::kWheelRadius, finite(kWheelRadiusRule)),
    MOTORLAB_FIELD(SetRig, countsPerRev, Field::kCountsPerRev, none()),
    MOTORLAB_FIELD(SetRig, currentGain, Field::kCurrentGain, positive(kCurrentGainRule)),
    MOTORLAB_FIELD(SetRig, currentOffset, Field::kCurrentOffset, finite()),
    MOTORLAB_FIELD(SetRig, supplyRatio, Field::kSupplyRatio, positive(kSupplyRatioRule)),
};

// The ranges, beyond the table's byte-sized rules, refused with both ends named; HELLO_ACK's
// report of the rig in force meets them too. Not inlined into its four callers: 192 bytes of the
// device's flash.
[[gnu::noinline]] FieldError rigRanges(float wheelRadius, std::uint32_t countsPerRev,
                                       float supplyRatio) {
  if (!(wheelRadius > kMinWheelRadiusM) || wheelRadius > kMaxWheelRadiusM) {
    return refuse(Error::kOutOfRange, Field::kWheelRadius, kWheelRadiusRule, wheelRadius,
                  kMinWheelRadiusM, kMaxWheelRadiusM);
  }
  if (countsPerRev < 1 || countsPerRev > kMaxCountsPerRev) {
    return refuse(Error::kOutOfRange, Field::kCountsPerRev, kCountsPerRevRule,
                  static_cast<float>(countsPerRev), 1.0f, static_cast<float>(kMaxCountsPerRev));
  }
  if (supplyRatio > 1.0f) {
    return refuse(Error::kOutOfRange, Field::kSupplyRatio, kSupplyRatioRule, supplyRatio, 0.0f,
                  1.0f);
  }
  return {};
}

FieldError related(const SetRig& m, const DeviceLimits&) {
  return rigRanges(m.wheelRadius, m.countsPerRev, m.supplyRatio);
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(SetRig, kSetRig, 20)

// ---- HELLO_ACK ---------------------------------------------------------------------------------

namespace {
constexpr FieldSpec kHelloAck[] = {
    MOTORLAB_FIELD(HelloAck, protocolVersion, Field::kNone, none()),
    MOTORLAB_FIELD(HelloAck, fwMajor, Field::kNone, none()),
    MOTORLAB_FIELD(HelloAck, fwMinor, Field::kNone, none()),
    MOTORLAB_FIELD(HelloAck, fwPatch, Field::kNone, none()),
    MOTORLAB_FIELD(HelloAck, gitHash, Field::kNone, none()),
    MOTORLAB_FIELD(HelloAck, board, Field::kBoard, known<Board>("a known board")),
    MOTORLAB_FIELD(HelloAck, maxNx, Field::kLimitNx, range(1, kMaxNx, "1 <= maxNx <= 6")),
    MOTORLAB_FIELD(HelloAck, maxNy, Field::kLimitNy, range(1, kMaxNy, "1 <= maxNy <= 2")),
    MOTORLAB_FIELD(HelloAck, maxNp, Field::kLimitNp, range(1, kMaxNp, "1 <= maxNp <= 60")),
    MOTORLAB_FIELD(HelloAck, maxNc, Field::kLimitNc, range(1, kMaxNc, "1 <= maxNc <= 10")),
    MOTORLAB_FIELD(HelloAck, setpointBuffer, Field::kNone, none()),
    MOTORLAB_FIELD(HelloAck, controlPeriodUs, Field::kControlPeriod, nonZero(">= 1 [us]")),
    MOTORLAB_FIELD(HelloAck, maxTelemetryRateHz, Field::kNone, none()),
    MOTORLAB_FIELD(HelloAck, maxIterations, Field::kMaxIterations, nonZero()),
    MOTORLAB_FIELD(HelloAck, latch, Field::kLatch, known<FaultCode>("a known fault or none")),
    MOTORLAB_FIELD(HelloAck, wheelRadius, Field::kWheelRadius, finite(kWheelRadiusRule)),
    MOTORLAB_FIELD(HelloAck, countsPerRev, Field::kCountsPerRev, none()),
    MOTORLAB_FIELD(HelloAck, currentGain, Field::kCurrentGain, positive(kCurrentGainRule)),
    MOTORLAB_FIELD(HelloAck, currentOffset, Field::kCurrentOffset, finite()),
    MOTORLAB_FIELD(HelloAck, supplyRatio, Field::kSupplyRatio, positive(kSupplyRatioRule)),
};

FieldError related(const HelloAck& m, const DeviceLimits&) {
  return rigRanges(m.wheelRadius, m.countsPerRev, m.supplyRatio);
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(HelloAck, kHelloAck, 49)

// ---- ACK / NACK --------------------------------------------------------------------------------

namespace {
constexpr FieldSpec kAck[] = {
    MOTORLAB_FIELD(Ack, seq, Field::kNone, none()),
    MOTORLAB_FIELD(Ack, type, Field::kNone, none()),
};
constexpr FieldSpec kNack[] = {
    MOTORLAB_FIELD(Nack, seq, Field::kNone, none()),
    MOTORLAB_FIELD(Nack, type, Field::kNone, none()),
    MOTORLAB_FIELD(Nack, code, Field::kCode, known<Error>("a protocol error other than ok", 1)),
    MOTORLAB_FIELD(Nack, detail, Field::kNone, none()),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(Ack, kAck, 2)
MOTORLAB_DEFINE_MESSAGE(Nack, kNack, 4)

// ---- TELEMETRY ---------------------------------------------------------------------------------

namespace {
constexpr FieldSpec kTelemetry[] = {
    MOTORLAB_FIELD(Telemetry, timeUs, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, sampleIndex, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, mode, Field::kMode, known<Mode>("a known mode")),
    MOTORLAB_FIELD(Telemetry, u, Field::kU, duty("-100 <= u <= 100 [%]")),
    MOTORLAB_FIELD(Telemetry, encoderCounts, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, measuredPosition, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, measuredSpeed, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, estimatedPosition, Field::kNone, none()),  // NaN when diverged
    MOTORLAB_FIELD(Telemetry, estimatedSpeed, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, reference, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, qpIterations, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, solveTimeUs, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, statusFlags, Field::kNone, none()),
    MOTORLAB_FIELD(Telemetry, latch, Field::kLatch, known<FaultCode>("a known fault or none")),
    MOTORLAB_FIELD(Telemetry, current, Field::kNone, none()),  // NaN: the board has no sensing
    MOTORLAB_FIELD(Telemetry, supply, Field::kNone, none()),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(Telemetry, kTelemetry, 56)

// ---- FAULT -------------------------------------------------------------------------------------

namespace {
constexpr FieldSpec kFault[] = {
    MOTORLAB_FIELD(Fault, code, Field::kCode, known<FaultCode>("a known fault", 1)),
    MOTORLAB_FIELD(Fault, modeBefore, Field::kModeBefore, known<Mode>("a known mode")),
    MOTORLAB_FIELD(Fault, timeUs, Field::kNone, none()),
    MOTORLAB_FIELD(Fault, value, Field::kNone, none()),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(Fault, kFault, 14)

// ---- LOG ---------------------------------------------------------------------------------------

namespace {
constexpr FieldSpec kLog[] = {
    MOTORLAB_FIELD(Log, level, Field::kLevel, known<LogLevel>("debug, info, warning or error")),
    MOTORLAB_FIELD(Log, text, Field::kNone, none(), restOfPayload(MOTORLAB_COUNT(Log, length))),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(Log, kLog, 1 + kMaxLogText)

// ---- CONTROLLER_INFO ---------------------------------------------------------------------------

namespace {
constexpr std::uint8_t kInfoNx = MOTORLAB_COUNT(ControllerInfo, nx);
constexpr std::uint8_t kInfoNy = MOTORLAB_COUNT(ControllerInfo, ny);
constexpr FieldSpec kControllerInfo[] = {
    MOTORLAB_FIELD(ControllerInfo, nx, Field::kNx, capacity(kMaxNx, "1 <= nx <= 6")),
    MOTORLAB_FIELD(ControllerInfo, ny, Field::kNy, capacity(kMaxNy, "1 <= ny <= 2")),
    MOTORLAB_FIELD(ControllerInfo, np, Field::kNp, capacity(kMaxNp, "1 <= Np <= 60")),
    MOTORLAB_FIELD(ControllerInfo, nc, Field::kNc, capacity(kMaxNc, "1 <= Nc <= min(Np, 10)")),
    MOTORLAB_FIELD(ControllerInfo, constraints, Field::kNone, none()),
    MOTORLAB_FIELD(ControllerInfo, ky, Field::kKy, finite(), countOf(kInfoNy)),
    MOTORLAB_FIELD(ControllerInfo, kmpc, Field::kKmpc, finite(), sumOf(kInfoNx, kInfoNy)),
};

FieldError related(const ControllerInfo& m, const DeviceLimits&) {
  if (m.nc > m.np) {
    return refuse(Error::kOutOfRange, Field::kNc, "1 <= Nc <= min(Np, 10)", m.nc, 1.0f, m.np);
  }
  return {};
}
}  // namespace
MOTORLAB_DEFINE_MESSAGE(ControllerInfo, kControllerInfo, 6 + 4 * (kMaxNy + kMaxNx + kMaxNy))

// ---- LINK_COUNTERS -----------------------------------------------------------------------------

namespace {
constexpr FieldSpec kLinkCounters[] = {
    MOTORLAB_FIELD(LinkCountersReport, frames, Field::kNone, none()),
    MOTORLAB_FIELD(LinkCountersReport, crcErrors, Field::kNone, none()),
    MOTORLAB_FIELD(LinkCountersReport, framingErrors, Field::kNone, none()),
    MOTORLAB_FIELD(LinkCountersReport, droppedBytes, Field::kNone, none()),
    MOTORLAB_FIELD(LinkCountersReport, duplicates, Field::kNone, none()),
    MOTORLAB_FIELD(LinkCountersReport, lostFrames, Field::kNone, none()),
    MOTORLAB_FIELD(LinkCountersReport, txDropped, Field::kNone, none()),
};
}  // namespace
MOTORLAB_DEFINE_MESSAGE(LinkCountersReport, kLinkCounters, 28)

#undef MOTORLAB_DEFINE_MESSAGE
}  // namespace motorlab::protocol
