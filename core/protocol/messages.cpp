#include "core/protocol/messages.hpp"

#include <cmath>
#include <limits>

namespace motorlab::protocol {

namespace {

bool finite(float x) { return std::isfinite(x); }

template <typename E>
bool enumInRange(E e) {
  return static_cast<std::uint8_t>(e) < static_cast<std::uint8_t>(E::kCount);
}

bool dutyInRange(float d) { return finite(d) && d >= -kMaxDuty && d <= kMaxDuty; }

// Reads an enum byte and range-checks it.
template <typename E>
bool readEnum(Reader& r, E& e) {
  e = static_cast<E>(r.u8());
  return enumInRange(e);
}

}  // namespace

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

const char* faultName(FaultCode code) {
  constexpr const char* kNames[] = {
      "none",
      "link lost",
      "e-stop",
      "position window",
      "setpoint underrun",
      "overrun",
      "estimate not finite",
      "estimate diverged from the encoder",
      "solver failure",
      "non-finite command",
  };
  static_assert(sizeof(kNames) / sizeof(kNames[0]) == static_cast<int>(FaultCode::kCount),
                "every FaultCode needs a name");
  const auto i = static_cast<unsigned>(code);
  return i < static_cast<unsigned>(FaultCode::kCount) ? kNames[i] : "unknown";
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
      "deadBand",
      "frictionPositive",
      "frictionNegative",
      "currentGain",
      "currentOffset",
      "supplyRatio",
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

namespace {

FieldError fieldError(Error code, Field field, const char* rule, float value, float min = 0.0f,
                      float max = 0.0f) {
  FieldError e;
  e.code = code;
  e.field = field;
  e.rule = rule;
  e.value = value;
  e.min = min;
  e.max = max;
  return e;
}

// An integer size in [1, limit]; above the wire maximum or the device's is "exceeds capacity".
FieldError checkCount(unsigned value, unsigned limit, Field field, const char* rule) {
  if (value >= 1 && value <= limit) return {};
  return fieldError(value == 0 ? Error::kOutOfRange : Error::kExceedsCapacity, field, rule,
                    static_cast<float>(value), 1.0f, static_cast<float>(limit));
}

FieldError checkFinite(float value, Field field) {
  if (finite(value)) return {};
  return fieldError(Error::kNotFinite, field, "finite", value);
}

FieldError checkNonNegative(float value, Field field, const char* rule) {
  if (!finite(value)) return fieldError(Error::kNotFinite, field, rule, value);
  if (value < 0.0f) return fieldError(Error::kOutOfRange, field, rule, value);
  return {};
}

}  // namespace

// ---- Messages without payload ------------------------------------------------------------------

#define MOTORLAB_EMPTY_MESSAGE(M)                 \
  Error validate(const M&) { return Error::kOk; } \
  void write(Writer&, const M&) {}                \
  Error read(Reader&, M&) { return Error::kOk; }

MOTORLAB_EMPTY_MESSAGE(Heartbeat)
MOTORLAB_EMPTY_MESSAGE(Stop)
MOTORLAB_EMPTY_MESSAGE(GetInfo)
MOTORLAB_EMPTY_MESSAGE(ClearFault)

#undef MOTORLAB_EMPTY_MESSAGE

// ---- HELLO -------------------------------------------------------------------------------------

Error validate(const Hello&) { return Error::kOk; }  // any version: the device answers with its own
void write(Writer& w, const Hello& m) { w.u16(m.protocolVersion); }
Error read(Reader& r, Hello& m) {
  m.protocolVersion = r.u16();
  return Error::kOk;
}

// ---- SET_MODE ----------------------------------------------------------------------------------

Error validate(const SetMode& m) {
  if (!enumInRange(m.mode)) return Error::kOutOfRange;
  if (!finite(m.duty)) return Error::kNotFinite;
  if (!dutyInRange(m.duty)) return Error::kOutOfRange;
  return Error::kOk;
}
void write(Writer& w, const SetMode& m) {
  w.u8(static_cast<std::uint8_t>(m.mode));
  w.f32(m.duty);
}
Error read(Reader& r, SetMode& m) {
  m.mode = static_cast<Mode>(r.u8());
  m.duty = r.f32();
  return Error::kOk;
}

// ---- SET_MODEL ---------------------------------------------------------------------------------

namespace {
// The sizes alone, before they index the arrays.
FieldError checkModelDims(const SetModel& m, const DeviceLimits& limits) {
  if (FieldError e = checkCount(m.nx, limits.maxNx, Field::kNx, "1 <= nx <= maxNx"); !e.ok()) {
    return e;
  }
  if (m.nu != kNu) {
    return fieldError(Error::kOutOfRange, Field::kInputs, "nu = 1 (the duty)", m.nu, 1.0f, 1.0f);
  }
  return checkCount(m.ny, limits.maxNy, Field::kNy, "1 <= ny <= maxNy");
}
}  // namespace

FieldError check(const SetModel& m, const DeviceLimits& limits) {
  if (FieldError e = checkModelDims(m, limits); !e.ok()) return e;
  if (!finite(m.ts)) return fieldError(Error::kNotFinite, Field::kTs, "ts > 0, finite", m.ts);
  if (!(m.ts > 0.0f)) return fieldError(Error::kOutOfRange, Field::kTs, "ts > 0", m.ts);
  if (limits.controlPeriodUs != 0) {
    // The device runs the model once per control period: it must be sampled at that period.
    const float period = static_cast<float>(limits.controlPeriodUs) * 1e-6f;
    if (std::fabs(m.ts - period) > 1e-6f) {
      return fieldError(Error::kOutOfRange, Field::kTs, "ts = the device's control period", m.ts,
                        period, period);
    }
  }
  const std::size_t nx = m.nx;
  for (std::size_t i = 0; i < nx * nx; ++i) {
    if (FieldError e = checkFinite(m.a[i], Field::kA); !e.ok()) return e;
  }
  for (std::size_t i = 0; i < nx * kNu; ++i) {
    if (FieldError e = checkFinite(m.b[i], Field::kB); !e.ok()) return e;
  }
  for (std::size_t i = 0; i < m.ny * nx; ++i) {
    if (FieldError e = checkFinite(m.c[i], Field::kC); !e.ok()) return e;
  }
  return {};
}
Error validate(const SetModel& m) {
  return check(m, kWireLimits).code;
}
void write(Writer& w, const SetModel& m) {
  w.u8(m.nx);
  w.u8(m.nu);
  w.u8(m.ny);
  w.f32(m.ts);
  const std::size_t nx = m.nx;
  for (std::size_t i = 0; i < nx * nx; ++i) w.f32(m.a[i]);
  for (std::size_t i = 0; i < nx * kNu; ++i) w.f32(m.b[i]);
  for (std::size_t i = 0; i < m.ny * nx; ++i) w.f32(m.c[i]);
}
Error read(Reader& r, SetModel& m) {
  m = SetModel{};
  m.nx = r.u8();
  m.nu = r.u8();
  m.ny = r.u8();
  if (!r.ok()) return Error::kBadLength;
  // Check the sizes before they index the arrays.
  if (const FieldError e = checkModelDims(m, kWireLimits); !e.ok()) return e.code;
  m.ts = r.f32();
  const std::size_t nx = m.nx;
  for (std::size_t i = 0; i < nx * nx; ++i) m.a[i] = r.f32();
  for (std::size_t i = 0; i < nx * kNu; ++i) m.b[i] = r.f32();
  for (std::size_t i = 0; i < m.ny * nx; ++i) m.c[i] = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- SET_MPC -----------------------------------------------------------------------------------

FieldError check(const SetMpc& m, const DeviceLimits& limits) {
  if (FieldError e = checkCount(m.np, limits.maxNp, Field::kNp, "1 <= Np <= maxNp"); !e.ok()) {
    return e;
  }
  const unsigned ncLimit = m.np < limits.maxNc ? m.np : limits.maxNc;
  if (m.nc == 0 || m.nc > ncLimit) {
    // Nc above the device's maximum is a capacity error; Nc above Np a range error.
    const Error code = m.nc > limits.maxNc ? Error::kExceedsCapacity : Error::kOutOfRange;
    return fieldError(code, Field::kNc, "1 <= Nc <= min(Np, maxNc)", m.nc, 1.0f,
                      static_cast<float>(ncLimit));
  }
  for (float w : m.outputWeight) {
    if (FieldError e = checkNonNegative(w, Field::kOutputWeight, "each >= 0, one > 0"); !e.ok()) {
      return e;
    }
  }
  if (!(m.outputWeight[0] > 0.0f) && !(m.outputWeight[1] > 0.0f)) {
    return fieldError(Error::kOutOfRange, Field::kOutputWeight, "each >= 0, one > 0", 0.0f);
  }
  if (!finite(m.rWeight)) return fieldError(Error::kNotFinite, Field::kRWeight, "R > 0", m.rWeight);
  if (!(m.rWeight > 0.0f))
    return fieldError(Error::kOutOfRange, Field::kRWeight, "R > 0", m.rWeight);
  const float bounds[] = {m.uMin, m.uMax, m.duMin, m.duMax};
  const Field boundFields[] = {Field::kUMin, Field::kUMax, Field::kDuMin, Field::kDuMax};
  for (int i = 0; i < 4; ++i) {
    if (FieldError e = checkFinite(bounds[i], boundFields[i]); !e.ok()) return e;
  }
  if (m.uMin < -kMaxDuty || !(m.uMin < m.uMax)) {
    return fieldError(Error::kOutOfRange, Field::kUMin, "-100 <= uMin < uMax [%]", m.uMin,
                      -kMaxDuty, m.uMax);
  }
  if (m.uMax > kMaxDuty) {
    return fieldError(Error::kOutOfRange, Field::kUMax, "uMin < uMax <= 100 [%]", m.uMax, m.uMin,
                      kMaxDuty);
  }
  if (!(m.duMin < 0.0f)) {
    return fieldError(Error::kOutOfRange, Field::kDuMin, "duMin < 0 [%/sample]", m.duMin);
  }
  if (!(m.duMax > 0.0f)) {
    return fieldError(Error::kOutOfRange, Field::kDuMax, "duMax > 0 [%/sample]", m.duMax);
  }
  if ((m.flags & ~SetMpc::kKnownFlags) != 0) {
    return fieldError(Error::kOutOfRange, Field::kFlags, "output bounds | reference preview",
                      m.flags);
  }
  for (std::size_t i = 0; i < kMaxNy; ++i) {
    if (FieldError e = checkFinite(m.yMin[i], Field::kYMin); !e.ok()) return e;
    if (FieldError e = checkFinite(m.yMax[i], Field::kYMax); !e.ok()) return e;
    if ((m.flags & SetMpc::kFlagOutputBounds) != 0 && m.yMin[i] > m.yMax[i]) {
      return fieldError(Error::kOutOfRange, Field::kYMin, "yMin <= yMax", m.yMin[i],
                        -std::numeric_limits<float>::infinity(), m.yMax[i]);
    }
  }
  if (m.maxIterations == 0 || m.maxIterations > limits.maxIterations) {
    return fieldError(m.maxIterations == 0 ? Error::kOutOfRange : Error::kExceedsCapacity,
                      Field::kMaxIterations, "1 <= maxIterations <= the device's cap",
                      m.maxIterations, 1.0f, static_cast<float>(limits.maxIterations));
  }
  if (!finite(m.tolerance)) {
    return fieldError(Error::kNotFinite, Field::kTolerance, "tolerance > 0", m.tolerance);
  }
  if (!(m.tolerance > 0.0f)) {
    return fieldError(Error::kOutOfRange, Field::kTolerance, "tolerance > 0", m.tolerance);
  }
  return {};
}
Error validate(const SetMpc& m) {
  return check(m, kWireLimits).code;
}
void write(Writer& w, const SetMpc& m) {
  w.u8(m.np);
  w.u8(m.nc);
  w.f32(m.outputWeight[0]);
  w.f32(m.outputWeight[1]);
  w.f32(m.rWeight);
  w.f32(m.uMin);
  w.f32(m.uMax);
  w.f32(m.duMin);
  w.f32(m.duMax);
  w.u8(m.flags);
  w.f32(m.yMin[0]);
  w.f32(m.yMin[1]);
  w.f32(m.yMax[0]);
  w.f32(m.yMax[1]);
  w.u16(m.maxIterations);
  w.f32(m.tolerance);
}
Error read(Reader& r, SetMpc& m) {
  m.np = r.u8();
  m.nc = r.u8();
  m.outputWeight[0] = r.f32();
  m.outputWeight[1] = r.f32();
  m.rWeight = r.f32();
  m.uMin = r.f32();
  m.uMax = r.f32();
  m.duMin = r.f32();
  m.duMax = r.f32();
  m.flags = r.u8();
  m.yMin[0] = r.f32();
  m.yMin[1] = r.f32();
  m.yMax[0] = r.f32();
  m.yMax[1] = r.f32();
  m.maxIterations = r.u16();
  m.tolerance = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- SET_ESTIMATOR -----------------------------------------------------------------------------

FieldError check(const SetEstimator& m, const DeviceLimits&) {
  if (!enumInRange(m.kind)) {
    return fieldError(Error::kOutOfRange, Field::kEstimatorKind, "sensorless, kalman or friction",
                      static_cast<float>(m.kind));
  }
  if (FieldError e = checkNonNegative(m.processNoise, Field::kProcessNoise, ">= 0"); !e.ok()) {
    return e;
  }
  if (FieldError e =
          checkNonNegative(m.positionNoise, Field::kPositionNoise, ">= 0, > 0 for kalman");
      !e.ok()) {
    return e;
  }
  if (m.kind == EstimatorKind::kKalman && !(m.positionNoise > 0.0f)) {
    return fieldError(Error::kOutOfRange, Field::kPositionNoise, ">= 0, > 0 for kalman",
                      m.positionNoise);
  }
  if (FieldError e = checkNonNegative(m.speedNoise, Field::kSpeedNoise, ">= 0"); !e.ok()) {
    return e;
  }
  const float friction[] = {m.deadBand, m.frictionPositive, m.frictionNegative};
  const Field frictionFields[] = {Field::kDeadBand, Field::kFrictionPositive,
                                  Field::kFrictionNegative};
  for (int i = 0; i < 3; ++i) {
    if (FieldError e = checkFinite(friction[i], frictionFields[i]); !e.ok()) return e;
  }
  if (m.deadBand < 0.0f || m.deadBand > kMaxDuty) {
    return fieldError(Error::kOutOfRange, Field::kDeadBand, "0 <= deadBand <= 100 [%]", m.deadBand,
                      0.0f, kMaxDuty);
  }
  if (m.frictionPositive < -kMaxDuty || m.frictionPositive > kMaxDuty) {
    return fieldError(Error::kOutOfRange, Field::kFrictionPositive,
                      "-100 <= frictionPositive <= 100 [%]", m.frictionPositive, -kMaxDuty,
                      kMaxDuty);
  }
  if (m.frictionNegative < -kMaxDuty || m.frictionNegative > m.frictionPositive) {
    return fieldError(Error::kOutOfRange, Field::kFrictionNegative,
                      "-100 <= frictionNegative <= frictionPositive [%]", m.frictionNegative,
                      -kMaxDuty, m.frictionPositive);
  }
  if (!finite(m.currentGain) || !(m.currentGain > 0.0f)) {
    return fieldError(finite(m.currentGain) ? Error::kOutOfRange : Error::kNotFinite,
                      Field::kCurrentGain, "currentGain > 0 [V/A]", m.currentGain);
  }
  if (FieldError e = checkFinite(m.currentOffset, Field::kCurrentOffset); !e.ok()) return e;
  if (!finite(m.supplyRatio) || !(m.supplyRatio > 0.0f) || m.supplyRatio > 1.0f) {
    return fieldError(finite(m.supplyRatio) ? Error::kOutOfRange : Error::kNotFinite,
                      Field::kSupplyRatio, "0 < supplyRatio <= 1", m.supplyRatio, 0.0f, 1.0f);
  }
  return {};
}
Error validate(const SetEstimator& m) {
  return check(m, kWireLimits).code;
}
void write(Writer& w, const SetEstimator& m) {
  w.u8(static_cast<std::uint8_t>(m.kind));
  w.f32(m.processNoise);
  w.f32(m.positionNoise);
  w.f32(m.speedNoise);
  w.f32(m.deadBand);
  w.f32(m.frictionPositive);
  w.f32(m.frictionNegative);
  w.f32(m.currentGain);
  w.f32(m.currentOffset);
  w.f32(m.supplyRatio);
}
Error read(Reader& r, SetEstimator& m) {
  m.kind = static_cast<EstimatorKind>(r.u8());
  m.processNoise = r.f32();
  m.positionNoise = r.f32();
  m.speedNoise = r.f32();
  m.deadBand = r.f32();
  m.frictionPositive = r.f32();
  m.frictionNegative = r.f32();
  m.currentGain = r.f32();
  m.currentOffset = r.f32();
  m.supplyRatio = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- START_EXCITATION --------------------------------------------------------------------------

Error validate(const StartExcitation& m) {
  if (!enumInRange(m.kind)) return Error::kOutOfRange;
  const float all[] = {m.duration, m.amplitude, m.minAmplitude, m.offset,
                       m.f0,       m.f1,        m.period,       m.positionLimit};
  for (float x : all) {
    if (!finite(x)) return Error::kNotFinite;
  }
  if (!(m.duration > 0.0f)) return Error::kOutOfRange;
  if (m.amplitude < 0.0f || std::fabs(m.offset) + m.amplitude > kMaxDuty) {
    return Error::kOutOfRange;
  }
  if (m.minAmplitude < 0.0f || m.minAmplitude > m.amplitude) return Error::kOutOfRange;
  if (m.holdMin == 0 || m.holdMax < m.holdMin) return Error::kOutOfRange;
  if (m.prbsOrder < StartExcitation::kMinPrbsOrder ||
      m.prbsOrder > StartExcitation::kMaxPrbsOrder) {
    return Error::kOutOfRange;
  }
  if (m.f0 < 0.0f || m.f1 < 0.0f || !(m.period > 0.0f)) return Error::kOutOfRange;
  if (m.steps == 0 || m.positionLimit < 0.0f) return Error::kOutOfRange;
  return Error::kOk;
}
void write(Writer& w, const StartExcitation& m) {
  w.u8(static_cast<std::uint8_t>(m.kind));
  w.u32(m.seed);
  w.f32(m.duration);
  w.f32(m.amplitude);
  w.f32(m.minAmplitude);
  w.f32(m.offset);
  w.u16(m.holdMin);
  w.u16(m.holdMax);
  w.u8(m.prbsOrder);
  w.f32(m.f0);
  w.f32(m.f1);
  w.f32(m.period);
  w.u8(m.steps);
  w.f32(m.positionLimit);
}
Error read(Reader& r, StartExcitation& m) {
  m.kind = static_cast<ExcitationKind>(r.u8());
  m.seed = r.u32();
  m.duration = r.f32();
  m.amplitude = r.f32();
  m.minAmplitude = r.f32();
  m.offset = r.f32();
  m.holdMin = r.u16();
  m.holdMax = r.u16();
  m.prbsOrder = r.u8();
  m.f0 = r.f32();
  m.f1 = r.f32();
  m.period = r.f32();
  m.steps = r.u8();
  m.positionLimit = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- SET_REFERENCE -----------------------------------------------------------------------------

Error validate(const SetReference& m) {
  if (!enumInRange(m.kind)) return Error::kOutOfRange;
  const float all[] = {m.amplitude, m.offset, m.start, m.period, m.slope, m.rampTime, m.holdTime};
  for (float x : all) {
    if (!finite(x)) return Error::kNotFinite;
  }
  switch (m.kind) {
    case ReferenceKind::kSine:
    case ReferenceKind::kSquare:
      if (!(m.period > 0.0f)) return Error::kOutOfRange;
      break;
    case ReferenceKind::kTrapezoid:
      if (!(m.rampTime > 0.0f) || m.holdTime < 0.0f) return Error::kOutOfRange;
      if (m.period < 2.0f * m.rampTime + m.holdTime) return Error::kOutOfRange;
      break;
    default:
      break;
  }
  return Error::kOk;
}
void write(Writer& w, const SetReference& m) {
  w.u8(static_cast<std::uint8_t>(m.kind));
  w.f32(m.amplitude);
  w.f32(m.offset);
  w.f32(m.start);
  w.f32(m.period);
  w.f32(m.slope);
  w.f32(m.rampTime);
  w.f32(m.holdTime);
  w.u32(m.totalSamples);
}
Error read(Reader& r, SetReference& m) {
  m.kind = static_cast<ReferenceKind>(r.u8());
  m.amplitude = r.f32();
  m.offset = r.f32();
  m.start = r.f32();
  m.period = r.f32();
  m.slope = r.f32();
  m.rampTime = r.f32();
  m.holdTime = r.f32();
  m.totalSamples = r.u32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- SETPOINT_CHUNK ----------------------------------------------------------------------------

Error validate(const SetpointChunk& m) {
  if (m.count == 0 || m.count > kMaxChunkSamples) return Error::kOutOfRange;
  for (std::size_t i = 0; i < m.count; ++i) {
    if (!finite(m.samples[i])) return Error::kNotFinite;
  }
  return Error::kOk;
}
void write(Writer& w, const SetpointChunk& m) {
  w.u32(m.startIndex);
  w.u8(m.count);
  for (std::size_t i = 0; i < m.count; ++i) w.f32(m.samples[i]);
}
Error read(Reader& r, SetpointChunk& m) {
  m = SetpointChunk{};
  m.startIndex = r.u32();
  m.count = r.u8();
  if (!r.ok()) return Error::kBadLength;
  if (m.count == 0 || m.count > kMaxChunkSamples) return Error::kOutOfRange;
  for (std::size_t i = 0; i < m.count; ++i) m.samples[i] = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- SET_TELEMETRY -----------------------------------------------------------------------------

Error validate(const SetTelemetry& m) {
  return m.decimation == 0 ? Error::kOutOfRange : Error::kOk;
}
void write(Writer& w, const SetTelemetry& m) {
  w.u16(m.rateHz);
  w.u16(m.decimation);
}
Error read(Reader& r, SetTelemetry& m) {
  m.rateHz = r.u16();
  m.decimation = r.u16();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- SET_LIMITS --------------------------------------------------------------------------------

FieldError check(const SetLimits& m, const DeviceLimits&) {
  if (FieldError e =
          checkNonNegative(m.positionWindow, Field::kPositionWindow, ">= 0 [m], 0 = off");
      !e.ok()) {
    return e;
  }
  return checkNonNegative(m.maxDivergence, Field::kMaxDivergence, ">= 0 [m], 0 = off");
}
Error validate(const SetLimits& m) {
  return check(m, kWireLimits).code;
}
void write(Writer& w, const SetLimits& m) {
  w.f32(m.positionWindow);
  w.f32(m.maxDivergence);
}
Error read(Reader& r, SetLimits& m) {
  m.positionWindow = r.f32();
  m.maxDivergence = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- HELLO_ACK ---------------------------------------------------------------------------------

Error validate(const HelloAck& m) {
  if (!enumInRange(m.board)) return Error::kOutOfRange;
  if (m.maxNx == 0 || m.maxNx > kMaxNx || m.maxNy == 0 || m.maxNy > kMaxNy) {
    return Error::kOutOfRange;
  }
  if (m.maxNp == 0 || m.maxNp > kMaxNp || m.maxNc == 0 || m.maxNc > kMaxNc) {
    return Error::kOutOfRange;
  }
  if (m.controlPeriodUs == 0 || m.maxIterations == 0) return Error::kOutOfRange;
  if (!enumInRange(m.latch)) return Error::kOutOfRange;
  return Error::kOk;
}
void write(Writer& w, const HelloAck& m) {
  w.u16(m.protocolVersion);
  w.u8(m.fwMajor);
  w.u8(m.fwMinor);
  w.u8(m.fwPatch);
  for (char c : m.gitHash) w.u8(static_cast<std::uint8_t>(c));
  w.u8(static_cast<std::uint8_t>(m.board));
  w.u8(m.maxNx);
  w.u8(m.maxNy);
  w.u8(m.maxNp);
  w.u8(m.maxNc);
  w.u16(m.setpointBuffer);
  w.u32(m.controlPeriodUs);
  w.u16(m.maxTelemetryRateHz);
  w.u16(m.maxIterations);
  w.u8(static_cast<std::uint8_t>(m.latch));
}
Error read(Reader& r, HelloAck& m) {
  m.protocolVersion = r.u16();
  m.fwMajor = r.u8();
  m.fwMinor = r.u8();
  m.fwPatch = r.u8();
  for (char& c : m.gitHash) c = static_cast<char>(r.u8());
  m.board = static_cast<Board>(r.u8());
  m.maxNx = r.u8();
  m.maxNy = r.u8();
  m.maxNp = r.u8();
  m.maxNc = r.u8();
  m.setpointBuffer = r.u16();
  m.controlPeriodUs = r.u32();
  m.maxTelemetryRateHz = r.u16();
  m.maxIterations = r.u16();
  m.latch = static_cast<FaultCode>(r.u8());
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- ACK / NACK --------------------------------------------------------------------------------

Error validate(const Ack&) { return Error::kOk; }
void write(Writer& w, const Ack& m) {
  w.u8(m.seq);
  w.u8(m.type);
}
Error read(Reader& r, Ack& m) {
  m.seq = r.u8();
  m.type = r.u8();
  return Error::kOk;
}

Error validate(const Nack& m) {
  return (m.code == Error::kOk || !enumInRange(m.code)) ? Error::kOutOfRange : Error::kOk;
}
void write(Writer& w, const Nack& m) {
  w.u8(m.seq);
  w.u8(m.type);
  w.u8(static_cast<std::uint8_t>(m.code));
  w.u8(m.detail);
}
Error read(Reader& r, Nack& m) {
  m.seq = r.u8();
  m.type = r.u8();
  m.code = static_cast<Error>(r.u8());
  m.detail = r.u8();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- TELEMETRY ---------------------------------------------------------------------------------

Error validate(const Telemetry& m) {
  if (!enumInRange(m.mode) || !enumInRange(m.latch)) return Error::kOutOfRange;
  if (!finite(m.u)) return Error::kNotFinite;
  if (!dutyInRange(m.u)) return Error::kOutOfRange;
  return Error::kOk;
}
void write(Writer& w, const Telemetry& m) {
  w.u64(m.timeUs);
  w.u32(m.sampleIndex);
  w.u8(static_cast<std::uint8_t>(m.mode));
  w.f32(m.u);
  w.i32(m.encoderCounts);
  w.f32(m.measuredPosition);
  w.f32(m.measuredSpeed);
  w.f32(m.estimatedPosition);
  w.f32(m.estimatedSpeed);
  w.f32(m.reference);
  w.u16(m.qpIterations);
  w.u16(m.solveTimeUs);
  w.u16(m.statusFlags);
  w.u8(static_cast<std::uint8_t>(m.latch));
  w.f32(m.current);
  w.f32(m.supply);
}
Error read(Reader& r, Telemetry& m) {
  m.timeUs = r.u64();
  m.sampleIndex = r.u32();
  m.mode = static_cast<Mode>(r.u8());
  m.u = r.f32();
  m.encoderCounts = r.i32();
  m.measuredPosition = r.f32();
  m.measuredSpeed = r.f32();
  m.estimatedPosition = r.f32();
  m.estimatedSpeed = r.f32();
  m.reference = r.f32();
  m.qpIterations = r.u16();
  m.solveTimeUs = r.u16();
  m.statusFlags = r.u16();
  m.latch = static_cast<FaultCode>(r.u8());
  m.current = r.f32();
  m.supply = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- FAULT -------------------------------------------------------------------------------------

Error validate(const Fault& m) {
  if (m.code == FaultCode::kNone || !enumInRange(m.code)) return Error::kOutOfRange;
  if (!enumInRange(m.modeBefore)) return Error::kOutOfRange;
  return Error::kOk;
}
void write(Writer& w, const Fault& m) {
  w.u8(static_cast<std::uint8_t>(m.code));
  w.u8(static_cast<std::uint8_t>(m.modeBefore));
  w.u64(m.timeUs);
  w.f32(m.value);
}
Error read(Reader& r, Fault& m) {
  m.code = static_cast<FaultCode>(r.u8());
  m.modeBefore = static_cast<Mode>(r.u8());
  m.timeUs = r.u64();
  m.value = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- LOG ---------------------------------------------------------------------------------------

Error validate(const Log& m) {
  if (!enumInRange(m.level) || m.length > kMaxLogText) return Error::kOutOfRange;
  return Error::kOk;
}
void write(Writer& w, const Log& m) {
  w.u8(static_cast<std::uint8_t>(m.level));
  for (std::size_t i = 0; i < m.length; ++i) w.u8(static_cast<std::uint8_t>(m.text[i]));
}
Error read(Reader& r, Log& m) {
  m = Log{};
  if (!readEnum(r, m.level)) return r.ok() ? Error::kOutOfRange : Error::kBadLength;
  if (r.remaining() > kMaxLogText) return Error::kBadLength;
  m.length = static_cast<std::uint8_t>(r.remaining());
  for (std::size_t i = 0; i < m.length; ++i) m.text[i] = static_cast<char>(r.u8());
  return Error::kOk;
}

// ---- CONTROLLER_INFO ---------------------------------------------------------------------------

Error validate(const ControllerInfo& m) {
  if (m.nx == 0 || m.ny == 0 || m.np == 0 || m.nc == 0 || m.nc > m.np) return Error::kOutOfRange;
  if (m.nx > kMaxNx || m.ny > kMaxNy || m.np > kMaxNp || m.nc > kMaxNc) {
    return Error::kExceedsCapacity;
  }
  for (std::size_t i = 0; i < m.ny; ++i) {
    if (!finite(m.ky[i])) return Error::kNotFinite;
  }
  for (std::size_t i = 0; i < std::size_t{m.nx} + m.ny; ++i) {
    if (!finite(m.kmpc[i])) return Error::kNotFinite;
  }
  return Error::kOk;
}
void write(Writer& w, const ControllerInfo& m) {
  w.u8(m.nx);
  w.u8(m.ny);
  w.u8(m.np);
  w.u8(m.nc);
  w.u16(m.constraints);
  for (std::size_t i = 0; i < m.ny; ++i) w.f32(m.ky[i]);
  for (std::size_t i = 0; i < std::size_t{m.nx} + m.ny; ++i) w.f32(m.kmpc[i]);
}
Error read(Reader& r, ControllerInfo& m) {
  m = ControllerInfo{};
  m.nx = r.u8();
  m.ny = r.u8();
  m.np = r.u8();
  m.nc = r.u8();
  m.constraints = r.u16();
  if (!r.ok()) return Error::kBadLength;
  // Check the sizes before they index the arrays.
  if (m.nx == 0 || m.ny == 0) return Error::kOutOfRange;
  if (m.nx > kMaxNx || m.ny > kMaxNy) return Error::kExceedsCapacity;
  for (std::size_t i = 0; i < m.ny; ++i) m.ky[i] = r.f32();
  for (std::size_t i = 0; i < std::size_t{m.nx} + m.ny; ++i) m.kmpc[i] = r.f32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

// ---- LINK_COUNTERS -----------------------------------------------------------------------------

Error validate(const LinkCountersReport&) {
  return Error::kOk;
}
void write(Writer& w, const LinkCountersReport& m) {
  w.u32(m.frames);
  w.u32(m.crcErrors);
  w.u32(m.framingErrors);
  w.u32(m.droppedBytes);
  w.u32(m.duplicates);
  w.u32(m.lostFrames);
  w.u32(m.txDropped);
}
Error read(Reader& r, LinkCountersReport& m) {
  m.frames = r.u32();
  m.crcErrors = r.u32();
  m.framingErrors = r.u32();
  m.droppedBytes = r.u32();
  m.duplicates = r.u32();
  m.lostFrames = r.u32();
  m.txDropped = r.u32();
  return r.ok() ? Error::kOk : Error::kBadLength;
}

}  // namespace motorlab::protocol
