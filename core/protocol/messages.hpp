// Messages of the MotorLab wire protocol (DESIGN.md "The wire protocol"), as plain structs with
// explicit little-endian layouts. Every field is listed in wire order with its type and unit;
// floats are IEEE-754 binary32. Decoders check the exact payload length and every range and
// return an Error; encoders refuse what a decoder would refuse, so a frame that leaves one end
// always passes the other end's checks.
//
// Layout changes bump kProtocolVersion (frame.hpp). Portable: no heap, no exceptions, no double.
//
// Each payload is described once, field by field (messages.cpp, over core/protocol/layout.hpp),
// and that description drives the encoder, the decoder and the one validator, check(), which
// is parameterised by a device's limits: the decoders run it with the wire format's own maxima
// (kWireLimits), the device with its compile-time limits, the host with the limits the device
// reported in HELLO_ACK. It names the field and the allowed range.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/protocol/frame.hpp"
#include "core/protocol/wire.hpp"

namespace motorlab::protocol {

// ---- Limits that fix payload sizes ----------------------------------------------------------

inline constexpr std::uint8_t kMaxNx = 6;            // model states
inline constexpr std::uint8_t kNu = 1;               // model inputs (the duty)
inline constexpr std::uint8_t kMaxNy = 2;            // model outputs (position, speed)
inline constexpr std::uint8_t kMaxNp = 60;           // prediction horizon (the host's core/mpc)
inline constexpr std::uint8_t kMaxNc = 10;           // control horizon (the host's core/mpc)
inline constexpr std::size_t kMaxChunkSamples = 50;  // setpoints per SETPOINT_CHUNK
inline constexpr std::size_t kMaxLogText = 200;      // bytes of LOG text
inline constexpr std::size_t kGitHashSize = 8;       // short hash, ASCII, zero padded
inline constexpr float kMaxDuty = 100.0f;            // [%] duty limit of the H-bridge
// The rig geometries SET_RIG takes: a wheel of 5 mm to 2 m radius, an encoder of 1 to 2^20
// counts per revolution (a 20-bit absolute encoder; the quadrature counter wraps at 2^32).
inline constexpr float kMinWheelRadiusM = 0.005f;  // exclusive
inline constexpr float kMaxWheelRadiusM = 2.0f;    // inclusive
inline constexpr std::uint32_t kMaxCountsPerRev = 1u << 20;
// The rig of DESIGN.md (the paper's): a 0.13 m wheel, a 500 P/R quadrature encoder, and the
// bridge's sensors the firmware assumed before SET_RIG carried them (45 mV/A about 1.5 V, 1:10).
inline constexpr float kDefaultWheelRadiusM = 0.13f;
inline constexpr std::uint32_t kDefaultCountsPerRev = 2000;
inline constexpr float kDefaultCurrentGain = 0.045f;  // [V/A]
inline constexpr float kDefaultCurrentOffset = 1.5f;  // [V]
inline constexpr float kDefaultSupplyRatio = 0.1f;    // [-]

// ---- Message types ----------------------------------------------------------------------------

// Host -> device types are below 0x80, device -> host types from 0x80.
enum class MessageType : std::uint8_t {
  kHello = 0x01,
  kHeartbeat = 0x02,
  kStop = 0x03,
  kSetMode = 0x04,
  kSetModel = 0x05,
  kSetMpc = 0x06,
  kSetEstimator = 0x07,
  kStartExcitation = 0x08,
  kSetReference = 0x09,
  kSetpointChunk = 0x0A,
  kSetTelemetry = 0x0B,
  kGetInfo = 0x0C,
  kClearFault = 0x0D,
  kSetLimits = 0x0E,
  kSetRig = 0x0F,

  kHelloAck = 0x81,
  kAck = 0x82,
  kNack = 0x83,
  kTelemetry = 0x84,
  kFault = 0x85,
  kLog = 0x86,
  kControllerInfo = 0x87,
  kLinkCounters = 0x88,
};

inline constexpr bool isHostToDevice(std::uint8_t type) { return type < 0x80; }
// Stable name ("SET_MODEL"), or "UNKNOWN".
const char* messageTypeName(std::uint8_t type);

enum class Mode : std::uint8_t { kIdle = 0, kOpenLoop, kExcitation, kClosedLoop, kCount };
enum class Board : std::uint8_t {
  kUnknown = 0,
  kStm32f407Disco,
  kQemuNetduinoplus2,
  kHost,
  kCount
};
// kFriction: the identified model run on the duty minus the friction it implies, with stick
// logic (estimate::FrictionEstimator); SET_MODEL then carries the friction-aware fit's linear part.
// kCurrent: back-EMF speed from the bridge's current and supply fused with the model in a Kalman
// filter (estimate::CurrentEstimator); SET_MODEL carries the paper's linear model.
enum class EstimatorKind : std::uint8_t { kSensorless = 0, kKalman, kFriction, kCurrent, kCount };
// Their names and descriptions: the one table in estimator_names.hpp.
enum class ExcitationKind : std::uint8_t {
  kRandomPwm = 0,
  kPrbs,
  kChirp,
  kMultisine,
  kSteps,
  kAlternatingSteps,
  kCount
};
enum class ReferenceKind : std::uint8_t {
  kStep = 0,
  kSine,
  kSquare,
  kRamp,
  kTrapezoid,
  kStreamed,
  kCount
};
// Why the device stopped. Every code but kSetpointUnderrun latches the device (docs/safety.md):
// u = 0, the bridge off, motion refused until CLEAR_FAULT once the cause has gone.
enum class FaultCode : std::uint8_t {
  kNone = 0,
  kLinkLost,            // no valid frame within 300 ms while driving (value: ms silent)
  kEstop,               // STOP received
  kPositionWindow,      // the encoder left the position window (value: position [m])
  kSetpointUnderrun,    // a streamed sample had not arrived (the last one is held); no latch
  kOverrun,             // a control period was missed (value: periods missed)
  kEstimateNotFinite,   // the estimate became NaN or inf
  kEstimateDivergence,  // |encoder - estimate| beyond SET_LIMITS.maxDivergence (value: [m])
  kSolverFailure,       // the MPC step failed (value: motorlab::ErrorCode)
  kNonFiniteCommand,    // the mode computed a NaN or inf duty
  kCount
};
// Stable name ("position window"), or "unknown".
const char* faultName(FaultCode code);
// What happened, for an operator ("the wheel left the position window"), or "an unknown fault";
// "" in the device build. Names and descriptions come from one table (messages.cpp).
const char* faultDescription(FaultCode code);
enum class LogLevel : std::uint8_t { kDebug = 0, kInfo, kWarning, kError, kCount };

// TELEMETRY status flag bits (bit 4 is unassigned since protocol 2).
namespace flags {
inline constexpr std::uint16_t kQpIterationCap = 1u << 0;    // Hildreth stopped at its cap
inline constexpr std::uint16_t kConstraintActive = 1u << 1;  // some constraint binds
inline constexpr std::uint16_t kSetpointUnderrun = 1u << 2;
inline constexpr std::uint16_t kLinkLost = 1u << 3;        // no valid frame for 300 ms
inline constexpr std::uint16_t kDutyLimited = 1u << 5;     // u clipped by a duty limit
inline constexpr std::uint16_t kPositionWindow = 1u << 6;  // the encoder is outside the window
inline constexpr std::uint16_t kLatched = 1u << 7;         // stopped, TELEMETRY.latch says why
inline constexpr std::uint16_t kExcitationDone = 1u << 8;
inline constexpr std::uint16_t kModelLoaded = 1u << 9;
inline constexpr std::uint16_t kMpcLoaded = 1u << 10;
// A closed-loop run of the `current` estimator starts by calibrating at rest (the current
// sensor's offset with the bridge off, then R at a small duty): the run's sample 0 follows.
inline constexpr std::uint16_t kCalibrating = 1u << 11;
// Some conversion of the period's current read the ADC's rail (code 0 or full scale): the
// reading (TELEMETRY.current) only bounds the current, and `current` measured no speed from it.
// Set in every mode. Added within protocol 7: the layout is unchanged and hosts ignore bits
// they do not know.
inline constexpr std::uint16_t kCurrentClipped = 1u << 12;
}  // namespace flags

// ---- Host -> device ---------------------------------------------------------------------------

// The host opens a session; the device answers HELLO_ACK with its own version, whatever the
// host's (the host decides whether it can talk to it).                 payload: 2 bytes
struct Hello {
  static constexpr MessageType kType = MessageType::kHello;
  std::uint16_t protocolVersion = kProtocolVersion;  // u16: the host's kProtocolVersion
  friend bool operator==(const Hello&, const Hello&) = default;
};

// Liveness, every 100 ms; the device ACKs it (the host measures round-trip time). payload: 0
struct Heartbeat {
  static constexpr MessageType kType = MessageType::kHeartbeat;
  friend bool operator==(const Heartbeat&, const Heartbeat&) = default;
};

// E-stop: u = 0, bridge off, the device latches. Always honoured: the device acts on the frame
// type alone, before any length check (a STOP with a stray payload still stops). payload: 0
struct Stop {
  static constexpr MessageType kType = MessageType::kStop;
  friend bool operator==(const Stop&, const Stop&) = default;
};

// payload: 5 bytes
struct SetMode {
  static constexpr MessageType kType = MessageType::kSetMode;
  Mode mode = Mode::kIdle;  // u8 < Mode::kCount
  float duty = 0.0f;        // f32 [%] in [-100, 100]; used by kOpenLoop only
  friend bool operator==(const SetMode&, const SetMode&) = default;
};

// Discrete model x+ = A x + B u, y = C x (D = 0: a ZOH model of a strictly proper plant).
// payload: 3 + 4 + 4 (nx² + nx·nu + ny·nx) bytes, at most 223
struct SetModel {
  static constexpr MessageType kType = MessageType::kSetModel;
  std::uint8_t nx = 0;    // u8 in [1, kMaxNx]
  std::uint8_t nu = kNu;  // u8 == kNu
  std::uint8_t ny = 0;    // u8 in [1, kMaxNy]
  float ts = 0.0f;        // f32 [s] > 0, the sample time
  // Row-major, only the first nx·nx / nx·nu / ny·nx entries are on the wire; all finite.
  std::array<float, kMaxNx * kMaxNx> a{};
  std::array<float, kMaxNx * kNu> b{};
  std::array<float, kMaxNy * kMaxNx> c{};
  float& A(int i, int j) { return a[static_cast<std::size_t>(i * nx + j)]; }
  float& C(int i, int j) { return c[static_cast<std::size_t>(i * nx + j)]; }
  friend bool operator==(const SetModel&, const SetModel&) = default;
};

// MPC tuning (Wang's formulation, DESIGN.md core/mpc). Ranges: check(SetMpc, limits). 53 bytes
struct SetMpc {
  static constexpr std::uint8_t kFlagOutputBounds = 1u << 0;      // yMin/yMax are active
  static constexpr std::uint8_t kFlagReferencePreview = 1u << 1;  // use future references
  static constexpr std::uint8_t kKnownFlags = kFlagOutputBounds | kFlagReferencePreview;
  static constexpr MessageType kType = MessageType::kSetMpc;
  std::uint8_t np = 30;                                // u8 in [1, maxNp]
  std::uint8_t nc = 4;                                 // u8 in [1, min(np, maxNc)]
  std::array<float, kMaxNy> outputWeight{1.0f, 0.0f};  // f32 x2, >= 0, one > 0: position, speed
  float rWeight = 0.1f;                                // f32 > 0, weight on ΔU
  float uMin = -100.0f;                                // f32 [%], -100 <= uMin < uMax <= 100
  float uMax = 100.0f;
  float duMin = -100.0f;  // f32 [%/sample], duMin < 0 < duMax
  float duMax = 100.0f;
  std::uint8_t flags = 0;             // u8, only kKnownFlags bits
  std::array<float, kMaxNy> yMin{};   // f32 x2 [m, m/s], on the wire always; yMin <= yMax
                                      // checked when kFlagOutputBounds is set
  std::array<float, kMaxNy> yMax{};   // f32 x2
  std::uint16_t maxIterations = 50;   // u16 in [1, the device's cap], Hildreth's iteration cap
  float tolerance = 1e-4f;            // f32 > 0, Hildreth's convergence tolerance
  friend bool operator==(const SetMpc&, const SetMpc&) = default;
};

// payload: 42 bytes
struct SetEstimator {
  // The MPC's applied duty adds the identified Coulomb level in the direction of motion (friction
  // and current only): u + frictionPositive moving forward, u + frictionNegative backward. The
  // MPC then plans for a friction-free plant: SET_MODEL carries the friction-aware fit's linear
  // part (a linear fit of the raw duty has the friction folded into its gain).
  static constexpr std::uint8_t kFlagFrictionFeedForward = 1u << 0;
  static constexpr std::uint8_t kKnownFlags = kFlagFrictionFeedForward;
  static constexpr MessageType kType = MessageType::kSetEstimator;
  EstimatorKind kind = EstimatorKind::kSensorless;  // u8 < kCount
  float processNoise = 1e-4f;   // f32 >= 0, Kalman Q (scaled identity); unused if sensorless
  float positionNoise = 1e-6f;  // f32 >= 0 [m²], Kalman R for the position output; > 0 for Kalman
  float speedNoise = 1e-2f;     // f32 >= 0 [(m/s)²], Kalman R for the speed output
  // The friction-aware fit (estimate::FrictionModel), used by kFriction:
  float deadBand = 0.0f;          // f32 [%] in [0, 100]: |duty| below it drives nothing
  float frictionPositive = 0.0f;  // f32 [%] in [-100, 100]: duty lost to friction moving forward
  float frictionNegative = 0.0f;  // f32 [%] in [-100, frictionPositive]: ... moving backward
  // The armature (estimate::MotorConstants, identified with the encoder), used by kCurrent with
  // the dead band and the Coulomb levels above (the band friction holds at rest):
  float resistance = 0.0f;     // f32 [ohm] >= 0, > 0 for current: R as identified
  float inductance = 0.0f;     // f32 [H] >= 0
  float backEmf = 0.0f;        // f32 [V s/m] >= 0, > 0 for current: Ke at the wheel
  float currentNoise = 0.02f;  // f32 [A] >= 0, > 0 for current: a period's mean current, std dev
  std::uint8_t flags = 0;      // u8, only kKnownFlags; feed-forward only for friction, current
  friend bool operator==(const SetEstimator&, const SetEstimator&) = default;
};

// The excitation is generated on the device from seed + parameters, so the host can reproduce
// it bit for bit. Fields map 1:1 onto signal::ExcitationSpec (core/signal/excitation.hpp; the
// sample time is the device's control period). The device also runs signal::validate and NACKs
// kRejected with its ErrorCode as detail.                             payload: 43 bytes
struct StartExcitation {
  static constexpr std::uint8_t kMinPrbsOrder = 3;
  static constexpr std::uint8_t kMaxPrbsOrder = 16;
  static constexpr MessageType kType = MessageType::kStartExcitation;
  ExcitationKind kind = ExcitationKind::kRandomPwm;  // u8 < kCount
  std::uint32_t seed = 1;                            // u32, PRNG seed
  float duration = 60.0f;                            // f32 [s] > 0
  float amplitude = 60.0f;                           // f32 [%] in [0, 100], largest |u|
  float minAmplitude = 15.0f;  // f32 [%] in [0, amplitude], random PWM smallest |u|
  float offset = 0.0f;         // f32 [%], |offset| + amplitude <= 100
  std::uint16_t holdMin = 5;   // u16 >= 1 [samples], random PWM shortest hold; PRBS/steps hold
  std::uint16_t holdMax = 25;  // u16 >= holdMin [samples], random PWM longest hold
  std::uint8_t prbsOrder = 9;  // u8 in [3, 16], PRBS register length
  float f0 = 0.1f;             // f32 [Hz] >= 0, chirp start
  float f1 = 5.0f;             // f32 [Hz] >= 0, chirp end; multisine highest harmonic
  float period = 10.0f;        // f32 [s] > 0, multisine period
  std::uint8_t steps = 5;      // u8 >= 1, (alternating) staircase levels each side of zero
  float positionLimit = 0.0f;  // f32 [m] >= 0, |x| limit of this experiment on top of SET_LIMITS'
                               // position window; 0 = none. Raises FAULT(position window).
  friend bool operator==(const StartExcitation&, const StartExcitation&) = default;
};

// Reference generator on the device (fields map 1:1 onto signal::ReferenceSpec,
// core/signal/reference.hpp), or kStreamed for samples sent in SETPOINT_CHUNKs at the control
// period (signal::ReferenceKind::kSamples).                            payload: 33 bytes
struct SetReference {
  static constexpr MessageType kType = MessageType::kSetReference;
  ReferenceKind kind = ReferenceKind::kStep;  // u8 < kCount
  float amplitude = 2.0f;          // f32 [m] finite (step height, sine/square amplitude, plateau)
  float offset = 0.0f;             // f32 [m] finite
  float start = 0.0f;              // f32 [s] finite, from the start of closed loop
  float period = 10.0f;            // f32 [s] > 0 for sine/square/trapezoid
  float slope = 0.5f;              // f32 [m/s] finite, ramp
  float rampTime = 2.0f;           // f32 [s] > 0 for a trapezoid
  float holdTime = 3.0f;           // f32 [s] >= 0; trapezoid period >= 2 rampTime + holdTime
  std::uint32_t totalSamples = 0;  // u32, kStreamed: samples to expect (0 = open-ended)
  friend bool operator==(const SetReference&, const SetReference&) = default;
};

// Streamed reference samples. startIndex counts from the stream's first sample, which is the
// run's first sample, or the run's current one when SET_REFERENCE(streamed) arrives during
// closed loop.                                             payload: 5 + 4·count bytes (<= 205)
struct SetpointChunk {
  static constexpr MessageType kType = MessageType::kSetpointChunk;
  std::uint32_t startIndex = 0;                   // u32, sample index of samples[0]
  std::uint8_t count = 0;                         // u8 in [1, kMaxChunkSamples]
  std::array<float, kMaxChunkSamples> samples{};  // f32 x count [m], finite
  friend bool operator==(const SetpointChunk&, const SetpointChunk&) = default;
};

// payload: 4 bytes
struct SetTelemetry {
  static constexpr MessageType kType = MessageType::kSetTelemetry;
  std::uint16_t rateHz = 50;     // u16 [Hz], 0 = off; the device clamps to what it can send
  std::uint16_t decimation = 1;  // u16 >= 1, send every Nth sample of that rate
  friend bool operator==(const SetTelemetry&, const SetTelemetry&) = default;
};

// The device answers with HELLO_ACK.                                  payload: 0
struct GetInfo {
  static constexpr MessageType kType = MessageType::kGetInfo;
  friend bool operator==(const GetInfo&, const GetInfo&) = default;
};

// Re-arms a latched device once the cause has gone (the link is back, the wheel at rest):
// ACKed, or NACKed kFaultActive with the cause as detail. ACKed when nothing is latched.
// payload: 0
struct ClearFault {
  static constexpr MessageType kType = MessageType::kClearFault;
  friend bool operator==(const ClearFault&, const ClearFault&) = default;
};

// Limits that hold in every mode that drives the motor, kept across runs (and across
// CLEAR_FAULT) until the next SET_LIMITS; both off after reset. Positions are the encoder's,
// relative to the run's start. Refused while the motor is driven.      payload: 8 bytes
struct SetLimits {
  static constexpr MessageType kType = MessageType::kSetLimits;
  float positionWindow = 0.0f;  // f32 [m] >= 0: |encoder| <= window, else FAULT; 0 = off
  float maxDivergence = 0.0f;   // f32 [m] >= 0: |encoder - estimate| bound (needs a model); 0 = off
  friend bool operator==(const SetLimits&, const SetLimits&) = default;
};

// The rig: its geometry, what turns encoder counts into metres (position = counts · 2π r / counts
// per revolution), and its bridge's sensors, what turns hal::SenseReading's pin volts into
// TELEMETRY's amperes and volts. Kept across runs until the next SET_RIG; after reset the
// device's own (0.13 m, its board's counts, the defaults' sensors). Refused while the motor is
// driven: the last good rig stays. HELLO_ACK reports the one in force.   payload: 20 bytes
struct SetRig {
  static constexpr MessageType kType = MessageType::kSetRig;
  float wheelRadius = kDefaultWheelRadiusM;  // f32 [m] in (kMinWheelRadiusM, kMaxWheelRadiusM]
  std::uint32_t countsPerRev = kDefaultCountsPerRev;  // u32 in [1, kMaxCountsPerRev], at the wheel
  float currentGain = kDefaultCurrentGain;            // f32 [V/A] > 0 at the current-sense pin
  float currentOffset = kDefaultCurrentOffset;        // f32 [V] finite, the pin at zero current
  float supplyRatio = kDefaultSupplyRatio;            // f32 in (0, 1], the supply divider's
  friend bool operator==(const SetRig&, const SetRig&) = default;
};

// ---- Device -> host ---------------------------------------------------------------------------

// The device's identity, limits, safety state and rig.               payload: 49 bytes
struct HelloAck {
  static constexpr MessageType kType = MessageType::kHelloAck;
  std::uint16_t protocolVersion = kProtocolVersion;  // u16
  std::uint8_t fwMajor = 0;                          // u8 x3, firmware version
  std::uint8_t fwMinor = 0;
  std::uint8_t fwPatch = 0;
  std::array<char, kGitHashSize> gitHash{};  // 8 bytes ASCII, zero padded
  Board board = Board::kUnknown;             // u8 < kCount
  std::uint8_t maxNx = kMaxNx;               // u8 in [1, kMaxNx], compile-time limits
  std::uint8_t maxNy = kMaxNy;               // u8 in [1, kMaxNy]
  std::uint8_t maxNp = kMaxNp;               // u8 in [1, kMaxNp]
  std::uint8_t maxNc = kMaxNc;               // u8 in [1, kMaxNc]
  std::uint16_t setpointBuffer = 0;          // u16 [samples], streamed-reference buffer
  std::uint32_t controlPeriodUs = 20000;     // u32 [µs] >= 1
  std::uint16_t maxTelemetryRateHz = 50;     // u16 [Hz]
  std::uint16_t maxIterations = 1;           // u16 >= 1, largest SET_MPC.maxIterations
  FaultCode latch = FaultCode::kNone;        // u8 < kCount, why it is latched; kNone = armed
  // The rig in force, SET_RIG's fields in its order and ranges:
  float wheelRadius = kDefaultWheelRadiusM;           // f32 [m]
  std::uint32_t countsPerRev = kDefaultCountsPerRev;  // u32
  float currentGain = kDefaultCurrentGain;            // f32 [V/A]
  float currentOffset = kDefaultCurrentOffset;        // f32 [V]
  float supplyRatio = kDefaultSupplyRatio;            // f32 [-]
  friend bool operator==(const HelloAck&, const HelloAck&) = default;
};

// payload: 2 bytes
struct Ack {
  static constexpr MessageType kType = MessageType::kAck;
  std::uint8_t seq = 0;   // u8, seq of the acknowledged frame
  std::uint8_t type = 0;  // u8, its type
  friend bool operator==(const Ack&, const Ack&) = default;
};

// payload: 4 bytes
struct Nack {
  static constexpr MessageType kType = MessageType::kNack;
  std::uint8_t seq = 0;     // u8, seq of the refused frame
  std::uint8_t type = 0;    // u8, its type (may be an unknown one)
  Error code = Error::kOk;  // u8 in [1, Error::kCount)
  // u8: kRejected: the motorlab::ErrorCode; kOutOfRange / kNotFinite / kExceedsCapacity: the
  // Field a configuration check named (0 when none); kLatched / kFaultActive: the FaultCode
  // of the latch; else 0.
  std::uint8_t detail = 0;
  friend bool operator==(const Nack&, const Nack&) = default;
};

// One control sample.                                                    payload: 56 bytes
struct Telemetry {
  static constexpr MessageType kType = MessageType::kTelemetry;
  std::uint64_t timeUs = 0;        // u64 [µs] device time
  std::uint32_t sampleIndex = 0;   // u32, control periods since reset (not per run)
  Mode mode = Mode::kIdle;         // u8 < kCount
  float u = 0.0f;                  // f32 [%] applied duty, finite, in [-100, 100]
  std::int32_t encoderCounts = 0;  // i32, since reset; SET_RIG.countsPerRev a wheel revolution
  float measuredPosition = 0.0f;   // f32 [m], from the encoder's count at the run's start
  float measuredSpeed = 0.0f;      // f32 [m/s]
  float estimatedPosition = 0.0f;  // f32 [m] (may be non-finite if the estimator diverged)
  float estimatedSpeed = 0.0f;     // f32 [m/s]
  float reference = 0.0f;          // f32 [m]
  std::uint16_t qpIterations = 0;  // u16
  std::uint16_t solveTimeUs = 0;   // u16 [µs] of the control step (any mode), saturates
  std::uint16_t statusFlags = 0;   // u16, flags::k*
  FaultCode latch = FaultCode::kNone;  // u8 < kCount, why the device is latched; kNone = armed
  // The bridge's mean current [A] and supply [V] over the period before (SET_RIG's sensor
  // constants); NaN when the board has no sensing.
  float current = 0.0f;  // f32
  float supply = 0.0f;   // f32
  friend bool operator==(const Telemetry&, const Telemetry&) = default;
};

// payload: 14 bytes
struct Fault {
  static constexpr MessageType kType = MessageType::kFault;
  FaultCode code = FaultCode::kNone;  // u8 in [1, kCount)
  Mode modeBefore = Mode::kIdle;      // u8 < Mode::kCount, the mode the fault ended
  std::uint64_t timeUs = 0;           // u64 [µs] device time
  float value = 0.0f;                 // f32, code-specific (position at a limit, ms silent)
  friend bool operator==(const Fault&, const Fault&) = default;
};

// payload: 1 + length bytes (length <= kMaxLogText)
struct Log {
  static constexpr MessageType kType = MessageType::kLog;
  LogLevel level = LogLevel::kInfo;      // u8 < kCount
  std::uint8_t length = 0;               // not on the wire: the rest of the payload is the text
  std::array<char, kMaxLogText> text{};  // UTF-8 bytes, not terminated
  friend bool operator==(const Log&, const Log&) = default;
};

// The running controller's first-move gains, sent after the ACK of every SET_MPC, and of a
// SET_MODEL when an MPC is loaded, so the host can check the device built what it designed:
// du(k) = Ky r(k) - Kmpc [dx(k); y(k)].           payload: 6 + 4·(2 ny + nx) bytes (<= 46)
struct ControllerInfo {
  static constexpr MessageType kType = MessageType::kControllerInfo;
  std::uint8_t nx = 0;            // u8 in [1, kMaxNx], model states
  std::uint8_t ny = 0;            // u8 in [1, kMaxNy], outputs
  std::uint8_t np = 0;            // u8 in [1, kMaxNp], horizons in force
  std::uint8_t nc = 0;            // u8 in [1, min(np, kMaxNc)]
  std::uint16_t constraints = 0;  // u16, rows of the QP's constraint matrix
  std::array<float, kMaxNy> ky{};             // f32 x ny, finite
  std::array<float, kMaxNx + kMaxNy> kmpc{};  // f32 x (nx + ny), finite
  friend bool operator==(const ControllerInfo&, const ControllerInfo&) = default;
};

// The device's own link counters since reset, once a second, so the host shows both ends.
// payload: 28 bytes
struct LinkCountersReport {
  static constexpr MessageType kType = MessageType::kLinkCounters;
  std::uint32_t frames = 0;         // u32, valid frames received
  std::uint32_t crcErrors = 0;      // u32, frames with a bad CRC
  std::uint32_t framingErrors = 0;  // u32, bad COBS, too short, or oversize
  std::uint32_t droppedBytes = 0;   // u32, bytes the UART or its buffer lost before decoding
  std::uint32_t duplicates = 0;     // u32, repeated frames answered again, not executed again
  std::uint32_t lostFrames = 0;     // u32, frames missing by sequence number
  std::uint32_t txDropped = 0;      // u32, frames the device could not queue for sending
  friend bool operator==(const LinkCountersReport&, const LinkCountersReport&) = default;
};

// ---- Checks -----------------------------------------------------------------------------------

// What a device can take: the wire format's own maxima (kWireLimits, what the decoders accept)
// or a device's, from its HELLO_ACK (limitsOf).
struct DeviceLimits {
  std::uint8_t maxNx = kMaxNx;
  std::uint8_t maxNy = kMaxNy;
  std::uint8_t maxNp = kMaxNp;
  std::uint8_t maxNc = kMaxNc;
  std::uint16_t maxIterations = 65535;  // largest Hildreth iteration cap
  std::uint32_t controlPeriodUs = 0;    // SET_MODEL.ts must equal it; 0 = any ts > 0
};
inline constexpr DeviceLimits kWireLimits{};
DeviceLimits limitsOf(const HelloAck& info);

// The fields a refusal can name (a NACK's detail carries the value). Values are on the wire:
// new fields are appended.
enum class Field : std::uint8_t {
  kNone = 0,
  kNx,
  kInputs,
  kNy,
  kTs,
  kA,
  kB,
  kC,
  kNp,
  kNc,
  kOutputWeight,
  kRWeight,
  kUMin,
  kUMax,
  kDuMin,
  kDuMax,
  kFlags,
  kYMin,
  kYMax,
  kMaxIterations,
  kTolerance,
  kKind,  // SET_ESTIMATOR's, START_EXCITATION's and SET_REFERENCE's kind
  kProcessNoise,
  kPositionNoise,
  kSpeedNoise,
  kPositionWindow,
  kMaxDivergence,
  kMode,  // SET_MODE's and TELEMETRY's mode
  kDuty,
  kDuration,
  kAmplitude,
  kMinAmplitude,
  kOffset,
  kHoldMin,
  kHoldMax,
  kPrbsOrder,
  kF0,
  kF1,
  kPeriod,
  kSteps,
  kPositionLimit,
  kStart,
  kSlope,
  kRampTime,
  kHoldTime,
  kSampleCount,  // SETPOINT_CHUNK's count
  kSamples,
  kDecimation,
  kBoard,
  kLimitNx,  // HELLO_ACK's maxNx, maxNy, maxNp, maxNc
  kLimitNy,
  kLimitNp,
  kLimitNc,
  kControlPeriod,
  kLatch,
  kCode,  // NACK's and FAULT's code
  kModeBefore,
  kU,
  kLevel,
  kKy,
  kKmpc,
  kDeadBand,
  kFrictionPositive,
  kFrictionNegative,
  kCurrentGain,
  kCurrentOffset,
  kSupplyRatio,
  kWheelRadius,
  kCountsPerRev,
  kResistance,
  kInductance,
  kBackEmf,
  kCurrentNoise,
  kCount
};
// The field's name as its struct spells it ("Np", "rWeight"), or "unknown".
const char* fieldName(Field f);

// The outcome of a check: kOk, or the first offending field, the rule it broke in words and,
// where the rule is a range, its ends for these limits (so the host can say "Nc = 8: 1 <= Nc
// <= min(Np, maxNc), here 1..6"). Static strings only: it runs on the device.
struct FieldError {
  Error code = Error::kOk;
  Field field = Field::kNone;
  const char* rule = "";
  float min = 0.0f;  // the allowed range; min == max == 0 when the rule is not a range
  float max = 0.0f;
  float value = 0.0f;  // the value given
  bool ok() const { return code == Error::kOk; }
};

// ---- Per-message layout (defined in messages.cpp) ----------------------------------------------

// One description of each payload drives all four (core/protocol/layout.hpp):
//   check:    every range of every field, then the rules that relate fields, for these limits;
//             the first offending field, named.
//   validate: check() with the wire format's own limits (kWireLimits): what a decoder accepts.
//   write:    the layout alone, unchecked (a test's way to send what a device must refuse).
//   read:     parses a payload: kBadLength unless it is exactly the layout's length, else what
//             validate() says, field named; sizes are checked before they index an array.
#define MOTORLAB_PROTOCOL_MESSAGE(M)                                              \
  [[nodiscard]] FieldError check(const M& m, const DeviceLimits& limits);         \
  [[nodiscard]] Error validate(const M& m);                                       \
  void write(Writer& w, const M& m);                                              \
  [[nodiscard]] FieldError read(const std::uint8_t* payload, std::size_t size, M& m);

MOTORLAB_PROTOCOL_MESSAGE(Hello)
MOTORLAB_PROTOCOL_MESSAGE(Heartbeat)
MOTORLAB_PROTOCOL_MESSAGE(Stop)
MOTORLAB_PROTOCOL_MESSAGE(SetMode)
MOTORLAB_PROTOCOL_MESSAGE(SetModel)
MOTORLAB_PROTOCOL_MESSAGE(SetMpc)
MOTORLAB_PROTOCOL_MESSAGE(SetEstimator)
MOTORLAB_PROTOCOL_MESSAGE(StartExcitation)
MOTORLAB_PROTOCOL_MESSAGE(SetReference)
MOTORLAB_PROTOCOL_MESSAGE(SetpointChunk)
MOTORLAB_PROTOCOL_MESSAGE(SetTelemetry)
MOTORLAB_PROTOCOL_MESSAGE(GetInfo)
MOTORLAB_PROTOCOL_MESSAGE(ClearFault)
MOTORLAB_PROTOCOL_MESSAGE(SetLimits)
MOTORLAB_PROTOCOL_MESSAGE(SetRig)
MOTORLAB_PROTOCOL_MESSAGE(HelloAck)
MOTORLAB_PROTOCOL_MESSAGE(Ack)
MOTORLAB_PROTOCOL_MESSAGE(Nack)
MOTORLAB_PROTOCOL_MESSAGE(Telemetry)
MOTORLAB_PROTOCOL_MESSAGE(Fault)
MOTORLAB_PROTOCOL_MESSAGE(Log)
MOTORLAB_PROTOCOL_MESSAGE(ControllerInfo)
MOTORLAB_PROTOCOL_MESSAGE(LinkCountersReport)

#undef MOTORLAB_PROTOCOL_MESSAGE

// ---- Generic encode / decode --------------------------------------------------------------------

// Serialises a valid message into a payload buffer; size receives the payload length.
template <typename M>
[[nodiscard]] Error encodePayload(const M& m, std::uint8_t* out, std::size_t capacity,
                                  std::size_t& size) {
  size = 0;
  if (const Error e = validate(m); e != Error::kOk) return e;
  Writer w(out, capacity);
  write(w, m);
  if (!w.ok()) return Error::kBufferTooSmall;
  size = w.size();
  return Error::kOk;
}

// A complete wire frame (COBS + 0x00) for a valid message; written receives its length.
template <typename M>
[[nodiscard]] Error encodeMessage(const M& m, std::uint8_t seq, std::uint8_t* out,
                                  std::size_t capacity, std::size_t& written) {
  written = 0;
  std::uint8_t payload[kMaxPayloadSize];
  std::size_t size = 0;
  if (const Error e = encodePayload(m, payload, sizeof payload, size); e != Error::kOk) return e;
  written = encodeFrame(static_cast<std::uint8_t>(M::kType), seq, payload, size, out, capacity);
  return written == 0 ? Error::kBufferTooSmall : Error::kOk;
}

// Parses a payload: exact length, every range; `why` names the offending field. On error `m` is
// unspecified.
template <typename M>
[[nodiscard]] Error decodePayload(const std::uint8_t* payload, std::size_t size, M& m,
                                  FieldError& why) {
  why = read(payload, size, m);
  return why.code;
}
template <typename M>
[[nodiscard]] Error decodePayload(const std::uint8_t* payload, std::size_t size, M& m) {
  FieldError why;
  return decodePayload(payload, size, m, why);
}

// Decodes a frame as M; kUnknownType when the frame is of another type.
template <typename M>
[[nodiscard]] Error decodeMessage(const Frame& f, M& m) {
  if (f.type != static_cast<std::uint8_t>(M::kType)) return Error::kUnknownType;
  return decodePayload(f.payload, f.size, m);
}

namespace detail {
template <typename M, typename Handler>
Error decodeAndCall(const Frame& f, Handler& handler, FieldError& why) {
  M m;
  const Error e = decodePayload(f.payload, f.size, m, why);
  if (e == Error::kOk) handler(static_cast<const M&>(m));
  return e;
}
}  // namespace detail

// Decodes a host -> device frame and calls handler(const M&) with the message. Returns
// kUnknownType for any other type (the device NACKs it), or the decode error (NACK code; `why`
// names the field of a configuration message).
template <typename Handler>
[[nodiscard]] Error dispatchCommand(const Frame& f, Handler&& handler, FieldError& why) {
  why = FieldError{};
  switch (static_cast<MessageType>(f.type)) {
    case MessageType::kHello:
      return detail::decodeAndCall<Hello>(f, handler, why);
    case MessageType::kHeartbeat:
      return detail::decodeAndCall<Heartbeat>(f, handler, why);
    case MessageType::kStop:
      return detail::decodeAndCall<Stop>(f, handler, why);
    case MessageType::kSetMode:
      return detail::decodeAndCall<SetMode>(f, handler, why);
    case MessageType::kSetModel:
      return detail::decodeAndCall<SetModel>(f, handler, why);
    case MessageType::kSetMpc:
      return detail::decodeAndCall<SetMpc>(f, handler, why);
    case MessageType::kSetEstimator:
      return detail::decodeAndCall<SetEstimator>(f, handler, why);
    case MessageType::kStartExcitation:
      return detail::decodeAndCall<StartExcitation>(f, handler, why);
    case MessageType::kSetReference:
      return detail::decodeAndCall<SetReference>(f, handler, why);
    case MessageType::kSetpointChunk:
      return detail::decodeAndCall<SetpointChunk>(f, handler, why);
    case MessageType::kSetTelemetry:
      return detail::decodeAndCall<SetTelemetry>(f, handler, why);
    case MessageType::kGetInfo:
      return detail::decodeAndCall<GetInfo>(f, handler, why);
    case MessageType::kClearFault:
      return detail::decodeAndCall<ClearFault>(f, handler, why);
    case MessageType::kSetLimits:
      return detail::decodeAndCall<SetLimits>(f, handler, why);
    case MessageType::kSetRig:
      return detail::decodeAndCall<SetRig>(f, handler, why);
    default:
      return Error::kUnknownType;
  }
}
template <typename Handler>
[[nodiscard]] Error dispatchCommand(const Frame& f, Handler&& handler) {
  FieldError why;
  return dispatchCommand(f, handler, why);
}

// Decodes a device -> host frame and calls handler(const M&); kUnknownType for other types.
template <typename Handler>
[[nodiscard]] Error dispatchReport(const Frame& f, Handler&& handler) {
  FieldError why;
  switch (static_cast<MessageType>(f.type)) {
    case MessageType::kHelloAck:
      return detail::decodeAndCall<HelloAck>(f, handler, why);
    case MessageType::kAck:
      return detail::decodeAndCall<Ack>(f, handler, why);
    case MessageType::kNack:
      return detail::decodeAndCall<Nack>(f, handler, why);
    case MessageType::kTelemetry:
      return detail::decodeAndCall<Telemetry>(f, handler, why);
    case MessageType::kFault:
      return detail::decodeAndCall<Fault>(f, handler, why);
    case MessageType::kLog:
      return detail::decodeAndCall<Log>(f, handler, why);
    case MessageType::kControllerInfo:
      return detail::decodeAndCall<ControllerInfo>(f, handler, why);
    case MessageType::kLinkCounters:
      return detail::decodeAndCall<LinkCountersReport>(f, handler, why);
    default:
      return Error::kUnknownType;
  }
}

}  // namespace motorlab::protocol
