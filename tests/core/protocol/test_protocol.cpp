#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "core/protocol/core_config.hpp"
#include "core/protocol/estimator_names.hpp"
#include "core/protocol/frame.hpp"
#include "core/protocol/messages.hpp"
#include "core/protocol/stream_decoder.hpp"
#include "core/signal/excitation.hpp"
#include "core/signal/reference.hpp"
#include "golden_frames.hpp"

namespace p = motorlab::protocol;
using Bytes = std::vector<std::uint8_t>;

// Counts heap allocations while armed, to show the decode path allocates nothing.
namespace {
bool gCountAllocations = false;
int gAllocations = 0;
}  // namespace

void* operator new(std::size_t n) {
  if (gCountAllocations) ++gAllocations;
  if (void* q = std::malloc(n == 0 ? 1 : n)) return q;
  std::abort();
}
// GCC flags free() on memory from the replaced operator new, which is malloc here by design.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void operator delete(void* q) noexcept { std::free(q); }
void operator delete(void* q, std::size_t) noexcept { std::free(q); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

namespace {

template <typename M>
Bytes wire(const M& m, std::uint8_t seq) {
  std::uint8_t buf[p::kMaxEncodedFrameSize];
  std::size_t n = 0;
  const p::Error e = p::encodeMessage(m, seq, buf, sizeof buf, n);
  EXPECT_EQ(e, p::Error::kOk) << p::errorName(e);
  return Bytes(buf, buf + n);
}

template <typename M>
Bytes payloadOf(const M& m) {
  std::uint8_t buf[p::kMaxPayloadSize];
  std::size_t n = 0;
  EXPECT_EQ(p::encodePayload(m, buf, sizeof buf, n), p::Error::kOk);
  return Bytes(buf, buf + n);
}

// Decodes all frames of a byte stream.
struct Received {
  std::uint8_t type;
  std::uint8_t seq;
  Bytes payload;
};
std::vector<Received> decodeAll(p::StreamDecoder& d, const Bytes& bytes) {
  std::vector<Received> out;
  d.feedAll(bytes.data(), bytes.size(), [&](const p::Frame& f) {
    out.push_back({f.type, f.seq, Bytes(f.payload, f.payload + f.size)});
  });
  return out;
}

template <typename M>
M roundTrip(const M& m, std::uint8_t seq, std::size_t expectedPayload) {
  const Bytes w = wire(m, seq);
  p::StreamDecoder d;
  const auto frames = decodeAll(d, w);
  EXPECT_EQ(frames.size(), 1u);
  M back{};
  if (frames.size() != 1) return back;
  EXPECT_EQ(frames[0].type, static_cast<std::uint8_t>(M::kType));
  EXPECT_EQ(frames[0].seq, seq);
  EXPECT_EQ(frames[0].payload.size(), expectedPayload) << p::messageTypeName(frames[0].type);
  p::Frame f{frames[0].type, frames[0].seq, frames[0].payload.data(), frames[0].payload.size()};
  EXPECT_EQ(p::decodeMessage(f, back), p::Error::kOk);
  return back;
}

template <typename M>
p::Error decodeBytes(const Bytes& payload, M& m) {
  return p::decodePayload(payload.data(), payload.size(), m);
}

p::SetModel sampleModel() {
  p::SetModel m;
  m.nx = 4;
  m.ny = 2;
  m.ts = 0.02f;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) m.A(i, j) = (i == j ? 0.9f : 0.01f * static_cast<float>(i - j));
    m.b[static_cast<std::size_t>(i)] = 0.001f * static_cast<float>(i + 1);
  }
  m.C(0, 0) = 1.0f;
  m.C(1, 1) = 1.0f;
  m.C(1, 3) = -0.5f;
  return m;
}

}  // namespace

// START_EXCITATION and SET_REFERENCE carry core/signal's specs field for field, kinds included.
template <typename A, typename B>
constexpr bool sameValue(A a, B b) {
  return static_cast<int>(a) == static_cast<int>(b);
}
static_assert(sameValue(p::ExcitationKind::kRandomPwm,
                        motorlab::signal::ExcitationKind::kRandomPwm));
static_assert(sameValue(p::ExcitationKind::kPrbs, motorlab::signal::ExcitationKind::kPrbs));
static_assert(sameValue(p::ExcitationKind::kChirp, motorlab::signal::ExcitationKind::kChirp));
static_assert(sameValue(p::ExcitationKind::kMultisine,
                        motorlab::signal::ExcitationKind::kMultisine));
static_assert(sameValue(p::ExcitationKind::kSteps, motorlab::signal::ExcitationKind::kSteps));
static_assert(sameValue(p::ExcitationKind::kAlternatingSteps,
                        motorlab::signal::ExcitationKind::kAlternatingSteps));
static_assert(sameValue(p::ExcitationKind::kCount, motorlab::signal::ExcitationKind::kCount));
static_assert(sameValue(p::ReferenceKind::kStep, motorlab::signal::ReferenceKind::kStep));
static_assert(sameValue(p::ReferenceKind::kSine, motorlab::signal::ReferenceKind::kSine));
static_assert(sameValue(p::ReferenceKind::kSquare, motorlab::signal::ReferenceKind::kSquare));
static_assert(sameValue(p::ReferenceKind::kRamp, motorlab::signal::ReferenceKind::kRamp));
static_assert(sameValue(p::ReferenceKind::kTrapezoid, motorlab::signal::ReferenceKind::kTrapezoid));
static_assert(sameValue(p::ReferenceKind::kStreamed, motorlab::signal::ReferenceKind::kSamples));
static_assert(sameValue(p::ReferenceKind::kCount, motorlab::signal::ReferenceKind::kCount));

namespace {
// A START_EXCITATION with every field away from its default (golden_frames.py's seq 16).
p::StartExcitation chirpExcitation() {
  p::StartExcitation ex;
  ex.kind = p::ExcitationKind::kChirp;
  ex.seed = 0xDEADBEEF;
  ex.duration = 60.0f;
  ex.amplitude = 60.0f;
  ex.minAmplitude = 20.0f;
  ex.offset = -10.0f;
  ex.holdMin = 2;
  ex.holdMax = 25;
  ex.prbsOrder = 11;
  ex.f0 = 0.1f;
  ex.f1 = 10.0f;
  ex.period = 5.0f;
  ex.steps = 4;
  ex.positionLimit = 1.5f;
  return ex;
}
}  // namespace

TEST(Messages, DefaultsMatchTheSignalSpecs) {
  const p::StartExcitation ex;
  const motorlab::signal::ExcitationSpec<float> spec;
  EXPECT_EQ(ex.amplitude, spec.amplitude);
  EXPECT_EQ(ex.minAmplitude, spec.minAmplitude);
  EXPECT_EQ(ex.holdMin, spec.holdMin);
  EXPECT_EQ(ex.holdMax, spec.holdMax);
  EXPECT_EQ(ex.prbsOrder, spec.prbsOrder);
  EXPECT_EQ(ex.f0, spec.f0);
  EXPECT_EQ(ex.f1, spec.f1);
  EXPECT_EQ(ex.period, spec.period);
  EXPECT_EQ(ex.steps, spec.steps);
  EXPECT_EQ(ex.duration, spec.duration);
  const p::SetReference ref;
  const motorlab::signal::ReferenceSpec<float> r;
  EXPECT_EQ(ref.amplitude, r.amplitude);
  EXPECT_EQ(ref.period, r.period);
  EXPECT_EQ(ref.slope, r.slope);
  EXPECT_EQ(ref.rampTime, r.rampTime);
  EXPECT_EQ(ref.holdTime, r.holdTime);
}

// ---- CRC and COBS -------------------------------------------------------------------------------

TEST(Crc16, CcittFalseCheckValue) {
  const char* check = "123456789";
  EXPECT_EQ(p::crc16(reinterpret_cast<const std::uint8_t*>(check), 9), 0x29B1);
  EXPECT_EQ(p::crc16(nullptr, 0), 0xFFFF);
  // Incremental = one shot.
  const auto* b = reinterpret_cast<const std::uint8_t*>(check);
  EXPECT_EQ(p::crc16(b + 4, 5, p::crc16(b, 4)), 0x29B1);
}

TEST(Cobs, KnownVectors) {
  const Bytes in = {0x11, 0x22, 0x00, 0x33};
  std::uint8_t out[16];
  ASSERT_EQ(p::cobsEncode(in.data(), in.size(), out, sizeof out), 5u);
  EXPECT_EQ(Bytes(out, out + 5), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
  const std::uint8_t zero = 0;
  ASSERT_EQ(p::cobsEncode(&zero, 1, out, sizeof out), 2u);
  EXPECT_EQ(Bytes(out, out + 2), (Bytes{0x01, 0x01}));
  ASSERT_EQ(p::cobsEncode(nullptr, 0, out, sizeof out), 1u);
  EXPECT_EQ(out[0], 0x01);
}

TEST(Cobs, RoundTripAllSizesAndRejectsGarbage) {
  std::mt19937 gen(3);
  for (std::size_t n = 0; n <= 600; ++n) {
    Bytes in(n);
    for (auto& b : in) b = static_cast<std::uint8_t>(gen() % 4 == 0 ? 0 : gen());
    if (n % 3 == 0) std::fill(in.begin(), in.end(), 0x5A);  // long non-zero runs
    Bytes enc(p::cobsMaxEncodedSize(n));
    const std::size_t m = p::cobsEncode(in.data(), n, enc.data(), enc.size());
    ASSERT_GT(m, 0u);
    ASSERT_LE(m, p::cobsMaxEncodedSize(n));
    for (std::size_t i = 0; i < m; ++i) ASSERT_NE(enc[i], 0) << n;
    Bytes dec(n + 1);
    ASSERT_EQ(p::cobsDecode(enc.data(), m, dec.data(), dec.size()), static_cast<int>(n));
    dec.resize(n);
    ASSERT_EQ(dec, in);
    // In place, as the stream decoder does.
    Bytes inplace(enc.begin(), enc.begin() + static_cast<long>(m));
    ASSERT_EQ(p::cobsDecode(inplace.data(), m, inplace.data(), inplace.size()),
              static_cast<int>(n));
  }
  std::uint8_t out[8];
  const std::uint8_t pastEnd[] = {0x05, 0x11, 0x22};
  EXPECT_EQ(p::cobsDecode(pastEnd, sizeof pastEnd, out, sizeof out), -1);
  const std::uint8_t innerZero[] = {0x03, 0x11, 0x00};
  EXPECT_EQ(p::cobsDecode(innerZero, sizeof innerZero, out, sizeof out), -1);
  const std::uint8_t tooBig[] = {0x09, 1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(p::cobsDecode(tooBig, sizeof tooBig, out, 4), -1);
  EXPECT_EQ(p::cobsEncode(tooBig, sizeof tooBig, out, sizeof out), 0u);  // 10 > 8
}

TEST(Frame, RefusesOversizedPayloadAndSmallBuffers) {
  std::uint8_t payload[p::kMaxPayloadSize + 1] = {};
  std::uint8_t out[p::kMaxEncodedFrameSize + 8];
  EXPECT_EQ(p::encodeFrame(1, 0, payload, p::kMaxPayloadSize + 1, out, sizeof out), 0u);
  EXPECT_GT(p::encodeFrame(1, 0, payload, p::kMaxPayloadSize, out, sizeof out), 0u);
  EXPECT_EQ(p::encodeFrame(1, 0, payload, 10, out, 10), 0u);
  EXPECT_EQ(p::kMaxPayloadSize, 252u);
  EXPECT_EQ(p::kMaxEncodedFrameSize, 259u);
}

// ---- Golden frames from the independent generator ----------------------------------------------

namespace {

// A message encodes to the generator's bytes, and those bytes decode back to the message.
template <typename M, std::size_t N>
void expectGolden(const M& m, std::uint8_t seq, const std::uint8_t (&golden)[N]) {
  const Bytes expected(std::begin(golden), std::end(golden));
  EXPECT_EQ(wire(m, seq), expected) << p::messageTypeName(static_cast<std::uint8_t>(M::kType));
  p::StreamDecoder d;
  const auto frames = decodeAll(d, expected);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].seq, seq);
  const p::Frame f{frames[0].type, frames[0].seq, frames[0].payload.data(),
                   frames[0].payload.size()};
  M back{};
  ASSERT_EQ(p::decodeMessage(f, back), p::Error::kOk)
      << p::messageTypeName(static_cast<std::uint8_t>(M::kType));
  EXPECT_TRUE(back == m) << p::messageTypeName(static_cast<std::uint8_t>(M::kType));
}

}  // namespace

TEST(Golden, EveryMessageTypeEncodesToAndDecodesFromTheSpecifiedBytes) {
  expectGolden(p::Hello{}, golden::kHelloSeq, golden::kHelloWire);
  expectGolden(p::Heartbeat{}, golden::kHeartbeatSeq, golden::kHeartbeatWire);
  expectGolden(p::Stop{}, golden::kStopSeq, golden::kStopWire);
  expectGolden(p::SetMode{p::Mode::kClosedLoop, 12.5f}, golden::kSetModeSeq, golden::kSetModeWire);

  p::SetModel model;
  model.nx = 2;
  model.ny = 2;
  model.ts = 0.02f;
  model.a = {1.0f, 0.02f, 0.0f, 0.9f};
  model.b = {0.001f, 0.05f};
  model.c = {1.0f, 0.0f, 0.0f, 1.0f};
  expectGolden(model, golden::kSetModelSeq, golden::kSetModelWire);
  p::SetModel model31;
  model31.nx = 3;
  model31.ny = 1;
  model31.ts = 0.02f;
  model31.a = {1.0f, 0.02f, 0.0f, 0.0f, 0.95f, 0.01f, 0.0f, -0.1f, 0.8f};
  model31.b = {0.0f, 0.001f, 0.05f};
  model31.c = {1.0f, 0.0f, 0.5f};
  expectGolden(model31, golden::kSetModelNx3Ny1Seq, golden::kSetModelNx3Ny1Wire);

  p::SetMpc mpc;
  mpc.np = 30;
  mpc.nc = 4;
  mpc.outputWeight = {1.0f, 0.05f};
  mpc.rWeight = 0.1f;
  mpc.uMin = -80.0f;
  mpc.uMax = 90.0f;
  mpc.duMin = -20.0f;
  mpc.duMax = 25.0f;
  mpc.flags = p::SetMpc::kFlagOutputBounds | p::SetMpc::kFlagReferencePreview;
  mpc.yMin = {-3.0f, -6.0f};
  mpc.yMax = {3.0f, 6.0f};
  mpc.maxIterations = 60;
  mpc.tolerance = 1e-5f;
  expectGolden(mpc, golden::kSetMpcSeq, golden::kSetMpcWire);

  expectGolden(p::SetEstimator{p::EstimatorKind::kKalman, 1e-3f, 2e-6f, 0.05f},
               golden::kSetEstimatorKalmanSeq, golden::kSetEstimatorKalmanWire);

  const p::StartExcitation ex = chirpExcitation();
  expectGolden(ex, golden::kStartExcitationSeq, golden::kStartExcitationWire);
  p::StartExcitation map;  // the identification experiment's friction map (core/sim)
  map.kind = p::ExcitationKind::kAlternatingSteps;
  map.seed = 1;
  map.duration = 40.0f;
  map.amplitude = 25.0f;
  map.minAmplitude = 15.0f;
  map.offset = 0.0f;
  map.holdMin = 50;
  map.holdMax = 50;
  map.steps = 10;
  map.positionLimit = 0.0f;
  expectGolden(map, golden::kStartExcitationAlternatingSeq,
               golden::kStartExcitationAlternatingWire);

  expectGolden(p::SetReference{p::ReferenceKind::kTrapezoid, 2.0f, -0.5f, 1.0f, 8.0f, 0.75f, 2.5f,
                               1.5f, 1200},
               golden::kSetReferenceSeq, golden::kSetReferenceWire);

  p::SetEstimator friction;
  friction.kind = p::EstimatorKind::kFriction;
  friction.deadBand = 2.0f;
  friction.frictionPositive = 2.5f;
  friction.frictionNegative = -2.25f;
  expectGolden(friction, golden::kSetEstimatorSeq, golden::kSetEstimatorWire);

  // DESIGN.md's rig, its hold band a little asymmetric.
  motorlab::estimate::MotorConstants<float> motor;
  motor.resistance = 0.6f;
  motor.inductance = 1.5e-3f;
  motor.backEmf = 3.877f;
  motor.deadBand = 2.0f;
  motor.holdDutyPositive = 2.48f;
  motor.holdDutyNegative = -2.5f;
  p::SetEstimator current = p::currentEstimatorFrom(motor);
  current.flags = p::SetEstimator::kFlagFrictionFeedForward;
  expectGolden(current, golden::kSetEstimatorCurrentSeq, golden::kSetEstimatorCurrentWire);

  p::SetpointChunk chunk;
  chunk.startIndex = 1000;
  chunk.count = 3;
  chunk.samples[0] = 0.0f;
  chunk.samples[1] = 0.5f;
  chunk.samples[2] = -2.0f;
  expectGolden(chunk, golden::kSetpointChunkSeq, golden::kSetpointChunkWire);

  expectGolden(p::SetTelemetry{50, 4}, golden::kSetTelemetrySeq, golden::kSetTelemetryWire);
  expectGolden(p::GetInfo{}, golden::kGetInfoSeq, golden::kGetInfoWire);
  expectGolden(p::ClearFault{}, golden::kClearFaultSeq, golden::kClearFaultWire);
  expectGolden(p::SetLimits{1.5f, 0.25f}, golden::kSetLimitsSeq, golden::kSetLimitsWire);

  p::HelloAck hello;
  hello.protocolVersion = 5;
  hello.fwMinor = 2;
  std::memcpy(hello.gitHash.data(), "abcd1234", 8);
  hello.board = p::Board::kStm32f407Disco;
  hello.maxNx = 6;
  hello.maxNy = 2;
  hello.maxNp = 50;
  hello.maxNc = 6;
  hello.setpointBuffer = 256;
  hello.controlPeriodUs = 20000;
  hello.maxTelemetryRateHz = 50;
  hello.maxIterations = 60;
  hello.latch = p::FaultCode::kEstop;
  hello.wheelRadius = 0.13f;
  hello.countsPerRev = 2000;
  hello.currentGain = 0.09f;
  hello.currentOffset = 1.65f;
  hello.supplyRatio = 0.125f;
  expectGolden(hello, golden::kHelloAckSeq, golden::kHelloAckWire);
  expectGolden(p::SetRig{0.05f, 4096, 0.066f, 2.5f, 1.0f / 11.0f}, golden::kSetRigSeq,
               golden::kSetRigWire);

  expectGolden(p::Ack{200, 0x05}, golden::kAckSeq, golden::kAckWire);
  expectGolden(p::Nack{42, 0x05, p::Error::kExceedsCapacity, 4}, golden::kNackSeq,
               golden::kNackWire);
  expectGolden(p::Nack{7, 0x04, p::Error::kLatched, 1}, golden::kNackLatchedSeq,
               golden::kNackLatchedWire);

  p::Telemetry t;
  t.timeUs = 123456789012ull;
  t.sampleIndex = 4242;
  t.mode = p::Mode::kClosedLoop;
  t.u = -37.5f;
  t.encoderCounts = -2000;
  t.measuredPosition = -0.8168f;
  t.measuredSpeed = 1.25f;
  t.estimatedPosition = -0.8f;
  t.estimatedSpeed = 1.2f;
  t.reference = -1.0f;
  t.qpIterations = 7;
  t.solveTimeUs = 35;
  t.statusFlags = p::flags::kConstraintActive | p::flags::kModelLoaded | p::flags::kLatched;
  t.latch = p::FaultCode::kOverrun;
  t.current = -3.25f;
  t.supply = 23.5f;
  expectGolden(t, golden::kTelemetrySeq, golden::kTelemetryWire);

  expectGolden(p::Fault{p::FaultCode::kLinkLost, p::Mode::kClosedLoop, 987654321ull, 300.0f},
               golden::kFaultSeq, golden::kFaultWire);

  p::Log log;
  log.level = p::LogLevel::kWarning;
  const char* text = "model rejected: nx > 6";
  log.length = static_cast<std::uint8_t>(std::strlen(text));
  std::memcpy(log.text.data(), text, log.length);
  expectGolden(log, golden::kLogSeq, golden::kLogWire);

  p::ControllerInfo info;
  info.nx = 2;
  info.ny = 2;
  info.np = 30;
  info.nc = 4;
  info.constraints = 16;
  info.ky = {0.75f, 0.0f};
  info.kmpc[0] = 12.5f;
  info.kmpc[1] = -3.25f;
  info.kmpc[2] = 0.75f;
  expectGolden(info, golden::kControllerInfoSeq, golden::kControllerInfoWire);
  p::ControllerInfo info31;
  info31.nx = 3;
  info31.ny = 1;
  info31.np = 30;
  info31.nc = 4;
  info31.constraints = 8;
  info31.ky[0] = 0.5f;
  info31.kmpc[0] = 10.0f;
  info31.kmpc[1] = -2.0f;
  info31.kmpc[2] = 0.25f;
  info31.kmpc[3] = 0.5f;
  expectGolden(info31, golden::kControllerInfoNx3Ny1Seq, golden::kControllerInfoNx3Ny1Wire);

  expectGolden(p::LinkCountersReport{100000, 3, 2, 17, 1, 4, 0}, golden::kLinkCountersSeq,
               golden::kLinkCountersWire);
}

TEST(Golden, LongFrameUsesTheFullCobsBlock) {
  std::uint8_t out[p::kMaxEncodedFrameSize];
  const std::size_t n = p::encodeFrame(golden::kLongType, golden::kLongSeq, golden::kLongPayload,
                                       golden::kLongPayloadSize, out, sizeof out);
  EXPECT_EQ(Bytes(out, out + n), Bytes(std::begin(golden::kLongWire), std::end(golden::kLongWire)));
  EXPECT_EQ(out[0], 0xFF);
}

TEST(Golden, StreamDecoderAcceptsEveryGoldenFrame) {
  Bytes stream;
  auto add = [&](const auto& arr) { stream.insert(stream.end(), std::begin(arr), std::end(arr)); };
  add(golden::kHelloWire);
  add(golden::kHeartbeatWire);
  add(golden::kSetModeWire);
  add(golden::kSetModelWire);
  add(golden::kSetpointChunkWire);
  add(golden::kNackWire);
  add(golden::kTelemetryWire);
  add(golden::kLongWire);
  add(golden::kHelloAckWire);
  p::StreamDecoder d;
  const auto frames = decodeAll(d, stream);
  ASSERT_EQ(frames.size(), 9u);
  EXPECT_EQ(frames[2].type, golden::kSetModeType);
  EXPECT_EQ(frames[2].payload, Bytes(golden::kSetModePayload, golden::kSetModePayload + 5));
  EXPECT_EQ(frames[7].payload.size(), 252u);
  EXPECT_EQ(d.counters().badFrames(), 0u);

  p::SetpointChunk chunk;
  p::Frame f{frames[4].type, frames[4].seq, frames[4].payload.data(), frames[4].payload.size()};
  ASSERT_EQ(p::decodeMessage(f, chunk), p::Error::kOk);
  EXPECT_EQ(chunk.startIndex, 1000u);
  EXPECT_EQ(chunk.count, 3);
  EXPECT_EQ(chunk.samples[2], -2.0f);

  p::HelloAck hello;
  p::Frame h{frames[8].type, frames[8].seq, frames[8].payload.data(), frames[8].payload.size()};
  ASSERT_EQ(p::decodeMessage(h, hello), p::Error::kOk);
  EXPECT_EQ(hello.maxIterations, 60);
  EXPECT_EQ(hello.latch, p::FaultCode::kEstop);
  EXPECT_EQ(p::limitsOf(hello).maxNp, 50);
  EXPECT_EQ(p::limitsOf(hello).controlPeriodUs, 20000u);
  EXPECT_EQ(hello.wheelRadius, 0.13f);
  EXPECT_EQ(hello.countsPerRev, 2000u);
}

// ---- Every message round-trips ------------------------------------------------------------------

TEST(Messages, EveryTypeRoundTrips) {
  EXPECT_EQ(roundTrip(p::Hello{7}, 1, 2), p::Hello{7});
  EXPECT_EQ(roundTrip(p::Heartbeat{}, 2, 0), p::Heartbeat{});
  EXPECT_EQ(roundTrip(p::Stop{}, 3, 0), p::Stop{});
  EXPECT_EQ(roundTrip(p::SetMode{p::Mode::kOpenLoop, -42.25f}, 4, 5),
            (p::SetMode{p::Mode::kOpenLoop, -42.25f}));

  const p::SetModel model = sampleModel();
  EXPECT_EQ(roundTrip(model, 5, 3 + 4 + 4 * (16 + 4 + 8)), model);
  p::SetModel full;
  full.nx = p::kMaxNx;
  full.ny = p::kMaxNy;
  full.ts = 0.001f;
  for (std::size_t i = 0; i < full.a.size(); ++i) full.a[i] = static_cast<float>(i) * 0.5f - 3.0f;
  full.b.fill(0.25f);
  full.c.fill(-1.0f);
  EXPECT_EQ(roundTrip(full, 6, 223), full);

  EXPECT_EQ(roundTrip(p::ClearFault{}, 21, 0), p::ClearFault{});
  EXPECT_EQ(roundTrip(p::SetLimits{2.5f, 0.3f}, 22, 8), (p::SetLimits{2.5f, 0.3f}));
  EXPECT_EQ(roundTrip(p::LinkCountersReport{1, 2, 3, 4, 5, 6, 7}, 23, 28),
            (p::LinkCountersReport{1, 2, 3, 4, 5, 6, 7}));

  p::SetMpc mpc;
  mpc.np = 60;
  mpc.nc = 10;
  mpc.outputWeight = {1.0f, 0.05f};
  mpc.rWeight = 0.1f;
  mpc.uMin = -80.0f;
  mpc.uMax = 90.0f;
  mpc.duMin = -20.0f;
  mpc.duMax = 25.0f;
  mpc.flags = p::SetMpc::kFlagOutputBounds | p::SetMpc::kFlagReferencePreview;
  mpc.yMin = {-3.0f, -6.0f};
  mpc.yMax = {3.0f, 6.0f};
  mpc.maxIterations = 250;
  mpc.tolerance = 1e-5f;
  EXPECT_EQ(roundTrip(mpc, 7, 53), mpc);

  const p::SetEstimator est{p::EstimatorKind::kFriction, 1e-3f, 2e-6f, 0.05f, 1.5f, 2.5f, -3.0f};
  EXPECT_EQ(roundTrip(est, 8, 42), est);
  p::SetEstimator current = est;
  current.kind = p::EstimatorKind::kCurrent;
  current.resistance = 0.6f;
  current.inductance = 1.5e-3f;
  current.backEmf = 3.877f;
  current.currentNoise = 0.03f;
  current.flags = p::SetEstimator::kFlagFrictionFeedForward;
  EXPECT_EQ(roundTrip(current, 8, 42), current);

  const p::StartExcitation ex = chirpExcitation();
  EXPECT_EQ(roundTrip(ex, 9, 43), ex);

  const p::SetReference ref{
      p::ReferenceKind::kTrapezoid, 2.0f, -0.5f, 1.0f, 8.0f, 0.75f, 2.5f, 1.5f, 0};
  EXPECT_EQ(roundTrip(ref, 10, 33), ref);

  p::SetpointChunk chunk;
  chunk.startIndex = 123456;
  chunk.count = p::kMaxChunkSamples;
  for (std::size_t i = 0; i < p::kMaxChunkSamples; ++i)
    chunk.samples[i] = std::sin(0.1f * static_cast<float>(i));
  EXPECT_EQ(roundTrip(chunk, 11, 205), chunk);

  EXPECT_EQ(roundTrip(p::SetTelemetry{1000, 4}, 12, 4), (p::SetTelemetry{1000, 4}));
  EXPECT_EQ(roundTrip(p::GetInfo{}, 13, 0), p::GetInfo{});

  p::HelloAck ack;
  ack.fwMajor = 1;
  ack.fwMinor = 2;
  ack.fwPatch = 3;
  std::memcpy(ack.gitHash.data(), "a1b2c3d4", 8);
  ack.board = p::Board::kQemuNetduinoplus2;
  ack.maxNx = 6;
  ack.maxNy = 2;
  ack.maxNp = 40;
  ack.maxNc = 8;
  ack.setpointBuffer = 512;
  ack.controlPeriodUs = 20000;
  ack.maxTelemetryRateHz = 1000;
  ack.maxIterations = 500;
  ack.latch = p::FaultCode::kNonFiniteCommand;
  ack.wheelRadius = 2.0f;
  ack.countsPerRev = p::kMaxCountsPerRev;
  ack.currentGain = 1e-3f;
  ack.currentOffset = -0.25f;
  ack.supplyRatio = 1.0f;
  EXPECT_EQ(roundTrip(ack, 14, 49), ack);
  EXPECT_EQ(roundTrip(p::SetRig{0.0051f, 1, 2.0f, 0.0f, 1e-3f}, 24, 20),
            (p::SetRig{0.0051f, 1, 2.0f, 0.0f, 1e-3f}));

  EXPECT_EQ(roundTrip(p::Ack{200, 0x05}, 15, 2), (p::Ack{200, 0x05}));
  const p::Nack nack{17, 0x44, p::Error::kUnknownType, 0};
  EXPECT_EQ(roundTrip(nack, 16, 4), nack);

  p::Telemetry t;
  t.timeUs = 0xFFFFFFFF12ull;
  t.sampleIndex = 99;
  t.mode = p::Mode::kExcitation;
  t.u = 100.0f;
  t.encoderCounts = std::numeric_limits<std::int32_t>::min();
  t.measuredPosition = 1.0f;
  t.measuredSpeed = -2.0f;
  t.estimatedPosition = 1.5f;
  t.estimatedSpeed = -2.5f;
  t.reference = 3.0f;
  t.qpIterations = 65535;
  t.solveTimeUs = 12;
  t.statusFlags = 0xFFFF;
  t.latch = p::FaultCode::kEstimateDivergence;
  t.current = 12.5f;
  t.supply = 22.75f;
  EXPECT_EQ(roundTrip(t, 17, 56), t);

  const p::Fault fault{p::FaultCode::kLinkLost, p::Mode::kClosedLoop, 987654321ull, 300.0f};
  EXPECT_EQ(roundTrip(fault, 18, 14), fault);

  p::Log log;
  log.level = p::LogLevel::kWarning;
  const char* msg = "model rejected: nx > 6";
  log.length = static_cast<std::uint8_t>(std::strlen(msg));
  std::memcpy(log.text.data(), msg, log.length);
  EXPECT_EQ(roundTrip(log, 19, 1 + log.length), log);

  p::ControllerInfo info;
  info.nx = p::kMaxNx;
  info.ny = p::kMaxNy;
  info.np = 30;
  info.nc = 4;
  info.constraints = 16;
  info.ky = {0.5f, -0.25f};
  for (std::size_t i = 0; i < info.kmpc.size(); ++i) info.kmpc[i] = static_cast<float>(i) - 2.5f;
  EXPECT_EQ(roundTrip(info, 20, 6 + 4 * (2 + p::kMaxNx + 2)), info);
}

// ---- Decoders check lengths and ranges
// -----------------------------------------------------------

TEST(Messages, WrongLengthIsBadLength) {
  Bytes mode = payloadOf(p::SetMode{p::Mode::kIdle, 0.0f});
  p::SetMode m;
  Bytes shorter(mode.begin(), mode.end() - 1);
  EXPECT_EQ(decodeBytes(shorter, m), p::Error::kBadLength);
  mode.push_back(0);
  EXPECT_EQ(decodeBytes(mode, m), p::Error::kBadLength);

  p::Stop stop;
  EXPECT_EQ(decodeBytes(Bytes{1}, stop), p::Error::kBadLength);

  // A model whose nx promises more matrices than the payload has.
  Bytes model = payloadOf(sampleModel());
  p::SetModel sm;
  EXPECT_EQ(decodeBytes(Bytes(model.begin(), model.end() - 4), sm), p::Error::kBadLength);
  model.insert(model.end(), {0, 0, 0, 0});
  EXPECT_EQ(decodeBytes(model, sm), p::Error::kBadLength);

  // A chunk whose count does not match its samples.
  Bytes chunk = {0, 0, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0, 0};  // count 3, only 2 samples
  p::SetpointChunk c;
  EXPECT_EQ(decodeBytes(chunk, c), p::Error::kBadLength);

  p::Log log;
  EXPECT_EQ(decodeBytes(Bytes(2 + p::kMaxLogText, 'a'), log), p::Error::kOutOfRange);  // level 'a'
  Bytes longLog(1 + p::kMaxLogText + 1, 'a');
  longLog[0] = 1;
  EXPECT_EQ(decodeBytes(longLog, log), p::Error::kBadLength);
  EXPECT_EQ(decodeBytes(Bytes{}, log), p::Error::kBadLength);

  // Gains promised by nx/ny but cut short, and sizes past the arrays before they are read.
  p::ControllerInfo info;
  info.nx = 2;
  info.ny = 1;
  info.np = 30;
  info.nc = 4;
  Bytes infoBytes = payloadOf(info);
  p::ControllerInfo back;
  EXPECT_EQ(decodeBytes(Bytes(infoBytes.begin(), infoBytes.end() - 1), back), p::Error::kBadLength);
  EXPECT_EQ(decodeBytes(Bytes{7, 2, 30, 4, 0, 0}, back), p::Error::kExceedsCapacity);
  EXPECT_EQ(decodeBytes(Bytes{2, 0, 30, 4, 0, 0}, back), p::Error::kOutOfRange);
  info.nc = 11;  // above the wire's Nc
  EXPECT_EQ(p::validate(info), p::Error::kExceedsCapacity);
  info.np = 5;
  info.nc = 6;  // within Nc's capacity, above Np
  EXPECT_EQ(p::validate(info), p::Error::kOutOfRange);
  info.np = 30;
  info.nc = 4;
  info.kmpc[2] = std::nanf("");
  EXPECT_EQ(p::validate(info), p::Error::kNotFinite);
}

TEST(Messages, OutOfRangeAndNonFiniteFieldsAreRefused) {
  p::SetMode m;
  EXPECT_EQ(decodeBytes(Bytes{4, 0, 0, 0, 0}, m), p::Error::kOutOfRange);  // mode 4
  EXPECT_EQ(p::validate(p::SetMode{p::Mode::kOpenLoop, 100.5f}), p::Error::kOutOfRange);
  EXPECT_EQ(p::validate(p::SetMode{p::Mode::kOpenLoop, std::nanf("")}), p::Error::kNotFinite);
  EXPECT_EQ(p::validate(p::SetMode{p::Mode::kOpenLoop, -100.0f}), p::Error::kOk);

  p::SetModel sm;
  EXPECT_EQ(decodeBytes(Bytes{7, 1, 2}, sm), p::Error::kExceedsCapacity);  // nx 7 before arrays
  EXPECT_EQ(decodeBytes(Bytes{2, 1, 3}, sm), p::Error::kExceedsCapacity);
  EXPECT_EQ(decodeBytes(Bytes{0, 1, 1}, sm), p::Error::kOutOfRange);
  EXPECT_EQ(decodeBytes(Bytes{2, 2, 1}, sm), p::Error::kOutOfRange);  // nu must be 1
  p::SetModel model = sampleModel();
  model.ts = 0.0f;
  EXPECT_EQ(p::validate(model), p::Error::kOutOfRange);
  model = sampleModel();
  model.A(3, 2) = std::numeric_limits<float>::infinity();
  EXPECT_EQ(p::validate(model), p::Error::kNotFinite);
  model = sampleModel();
  model.a[20] = std::nanf("");  // outside the 4x4 block: not on the wire, not checked
  EXPECT_EQ(p::validate(model), p::Error::kOk);

  p::SetMpc mpc;
  EXPECT_EQ(p::validate(mpc), p::Error::kOk);  // defaults are the paper's tuning
  mpc.np = 8;
  mpc.nc = 9;
  EXPECT_EQ(p::validate(mpc), p::Error::kOutOfRange);  // Nc > Np
  mpc.nc = 11;
  EXPECT_EQ(p::validate(mpc), p::Error::kExceedsCapacity);  // and > the wire's maximum
  mpc = {};
  mpc.np = 61;
  EXPECT_EQ(p::validate(mpc), p::Error::kExceedsCapacity);
  mpc = {};
  mpc.rWeight = -0.1f;
  EXPECT_EQ(p::validate(mpc), p::Error::kOutOfRange);
  mpc = {};
  mpc.uMin = 50.0f;
  mpc.uMax = 40.0f;
  EXPECT_EQ(p::validate(mpc), p::Error::kOutOfRange);
  mpc = {};
  mpc.flags = 0x80;
  EXPECT_EQ(p::validate(mpc), p::Error::kOutOfRange);
  mpc = {};
  mpc.flags = p::SetMpc::kFlagOutputBounds;
  mpc.yMin = {1.0f, 0.0f};
  mpc.yMax = {0.0f, 0.0f};
  EXPECT_EQ(p::validate(mpc), p::Error::kOutOfRange);
  mpc.flags = 0;  // bounds inactive: their values do not matter
  EXPECT_EQ(p::validate(mpc), p::Error::kOk);
  mpc = {};
  mpc.tolerance = 0.0f;
  EXPECT_EQ(p::validate(mpc), p::Error::kOutOfRange);
  mpc = {};
  mpc.duMax = std::numeric_limits<float>::infinity();
  EXPECT_EQ(p::validate(mpc), p::Error::kNotFinite);

  p::StartExcitation ex;  // defaults: the paper-like random PWM, valid
  EXPECT_EQ(p::validate(ex), p::Error::kOk);
  ex.offset = 50.0f;  // 60 + 50 > 100 %
  EXPECT_EQ(p::validate(ex), p::Error::kOutOfRange);
  ex = {};
  ex.holdMin = 5;
  ex.holdMax = 4;
  EXPECT_EQ(p::validate(ex), p::Error::kOutOfRange);
  ex = {};
  ex.minAmplitude = 70.0f;  // above the amplitude
  EXPECT_EQ(p::validate(ex), p::Error::kOutOfRange);
  ex = {};
  ex.prbsOrder = 17;
  EXPECT_EQ(p::validate(ex), p::Error::kOutOfRange);
  ex = {};
  ex.duration = 0.0f;
  EXPECT_EQ(p::validate(ex), p::Error::kOutOfRange);
  ex = {};
  ex.f1 = std::numeric_limits<float>::infinity();
  EXPECT_EQ(p::validate(ex), p::Error::kNotFinite);

  p::SetReference ref;  // defaults: the paper's 2 m step
  EXPECT_EQ(p::validate(ref), p::Error::kOk);
  ref.kind = p::ReferenceKind::kSine;
  ref.period = 0.0f;  // a sine needs a period
  EXPECT_EQ(p::validate(ref), p::Error::kOutOfRange);
  ref = {};
  ref.kind = p::ReferenceKind::kTrapezoid;
  ref.period = 6.0f;  // < 2·2 + 3 s
  EXPECT_EQ(p::validate(ref), p::Error::kOutOfRange);
  ref.period = 7.0f;
  EXPECT_EQ(p::validate(ref), p::Error::kOk);
  ref = {};
  ref.kind = p::ReferenceKind::kRamp;
  ref.slope = -0.25f;  // a ramp may go down
  EXPECT_EQ(p::validate(ref), p::Error::kOk);
  ref.start = std::nanf("");
  EXPECT_EQ(p::validate(ref), p::Error::kNotFinite);

  p::SetpointChunk c;
  EXPECT_EQ(decodeBytes(Bytes{0, 0, 0, 0, 51}, c), p::Error::kOutOfRange);
  EXPECT_EQ(decodeBytes(Bytes{0, 0, 0, 0, 0}, c), p::Error::kOutOfRange);
  EXPECT_EQ(decodeBytes(Bytes{0, 0, 0, 0, 1, 0x00, 0x00, 0xC0, 0x7F}, c), p::Error::kNotFinite);

  EXPECT_EQ(p::validate(p::SetTelemetry{50, 0}), p::Error::kOutOfRange);
  EXPECT_EQ(p::validate(p::Nack{1, 2, p::Error::kOk, 0}), p::Error::kOutOfRange);
  p::Fault f;
  EXPECT_EQ(p::validate(f), p::Error::kOutOfRange);  // kNone is not a fault
  p::HelloAck ack;
  ack.maxNx = 7;
  EXPECT_EQ(p::validate(ack), p::Error::kOutOfRange);

  // An encoder refuses what a decoder would refuse.
  std::uint8_t out[p::kMaxEncodedFrameSize];
  std::size_t n = 99;
  EXPECT_EQ(p::encodeMessage(p::SetTelemetry{50, 0}, 0, out, sizeof out, n), p::Error::kOutOfRange);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(p::encodeMessage(p::SetTelemetry{50, 1}, 0, out, 5, n), p::Error::kBufferTooSmall);
}

// ---- One configuration check, parameterised by the device's limits --------------------------

TEST(Check, NamesTheFieldAndTheRangeForTheDevicesLimits) {
  p::DeviceLimits disco;  // what a Discovery board reports in HELLO_ACK
  disco.maxNx = 6;
  disco.maxNy = 2;
  disco.maxNp = 50;
  disco.maxNc = 6;
  disco.maxIterations = 150;
  disco.controlPeriodUs = 20000;

  p::SetMpc mpc;  // Table 1: fine for the device and the wire
  EXPECT_TRUE(p::check(mpc, disco).ok());
  mpc.np = 55;  // fits the wire (60), not the device (50)
  EXPECT_TRUE(p::check(mpc, p::kWireLimits).ok());
  p::FieldError e = p::check(mpc, disco);
  EXPECT_EQ(e.code, p::Error::kExceedsCapacity);
  EXPECT_EQ(e.field, p::Field::kNp);
  EXPECT_STREQ(p::fieldName(e.field), "Np");
  EXPECT_EQ(e.min, 1.0f);
  EXPECT_EQ(e.max, 50.0f);
  EXPECT_EQ(e.value, 55.0f);

  mpc = {};
  mpc.nc = 8;  // > the device's 6
  e = p::check(mpc, disco);
  EXPECT_EQ(e.code, p::Error::kExceedsCapacity);
  EXPECT_EQ(e.field, p::Field::kNc);
  EXPECT_EQ(e.max, 6.0f);
  mpc.np = 5;
  mpc.nc = 6;  // <= maxNc but > Np: a range error, the range is min(Np, maxNc)
  e = p::check(mpc, disco);
  EXPECT_EQ(e.code, p::Error::kOutOfRange);
  EXPECT_EQ(e.max, 5.0f);

  mpc = {};
  mpc.rWeight = 0.0f;  // the MPC needs R > 0
  e = p::check(mpc, disco);
  EXPECT_EQ(e.field, p::Field::kRWeight);
  EXPECT_STREQ(e.rule, "R > 0");
  mpc = {};
  mpc.outputWeight = {0.0f, 0.0f};
  EXPECT_EQ(p::check(mpc, disco).field, p::Field::kOutputWeight);
  mpc = {};
  mpc.maxIterations = 151;  // above the device's cap
  e = p::check(mpc, disco);
  EXPECT_EQ(e.code, p::Error::kExceedsCapacity);
  EXPECT_EQ(e.field, p::Field::kMaxIterations);
  EXPECT_EQ(e.max, 150.0f);
  mpc = {};
  mpc.uMin = -120.0f;
  e = p::check(mpc, disco);
  EXPECT_EQ(e.field, p::Field::kUMin);
  EXPECT_EQ(e.min, -100.0f);
  EXPECT_EQ(e.max, 100.0f);  // below uMax
  mpc = {};
  mpc.duMin = std::nanf("");
  e = p::check(mpc, disco);
  EXPECT_EQ(e.code, p::Error::kNotFinite);
  EXPECT_EQ(e.field, p::Field::kDuMin);

  p::SetModel model = sampleModel();  // Ts 0.02 s: the device's period
  EXPECT_TRUE(p::check(model, disco).ok());
  model.ts = 0.01f;  // any Ts > 0 on the wire, only the control period on the device
  EXPECT_TRUE(p::check(model, p::kWireLimits).ok());
  e = p::check(model, disco);
  EXPECT_EQ(e.field, p::Field::kTs);
  EXPECT_FLOAT_EQ(e.min, 0.02f);
  disco.maxNx = 3;  // a smaller device
  e = p::check(sampleModel(), disco);
  EXPECT_EQ(e.code, p::Error::kExceedsCapacity);
  EXPECT_EQ(e.field, p::Field::kNx);
  EXPECT_EQ(e.max, 3.0f);

  p::SetEstimator est{p::EstimatorKind::kKalman, 1e-3f, 0.0f, 0.0f};  // Kalman needs R > 0
  e = p::check(est, disco);
  EXPECT_EQ(e.field, p::Field::kPositionNoise);
  est.kind = p::EstimatorKind::kSensorless;  // unused there
  EXPECT_TRUE(p::check(est, disco).ok());
  // friction: a dead band in [0, 100] %, Coulomb levels backward <= forward within +-100 %.
  est.kind = p::EstimatorKind::kFriction;
  est.deadBand = 2.0f;
  est.frictionPositive = 2.5f;
  est.frictionNegative = -2.4f;
  EXPECT_TRUE(p::check(est, disco).ok());
  est.deadBand = -0.5f;
  e = p::check(est, disco);
  EXPECT_EQ(e.field, p::Field::kDeadBand);
  EXPECT_EQ(e.code, p::Error::kOutOfRange);
  EXPECT_EQ(e.max, 100.0f);
  est.deadBand = 2.0f;
  est.frictionPositive = std::nanf("");
  EXPECT_EQ(p::check(est, disco).field, p::Field::kFrictionPositive);
  EXPECT_EQ(p::check(est, disco).code, p::Error::kNotFinite);
  est.frictionPositive = 2.5f;
  est.frictionNegative = 3.0f;  // above the forward level
  e = p::check(est, disco);
  EXPECT_EQ(e.field, p::Field::kFrictionNegative);
  EXPECT_EQ(e.max, 2.5f);
  EXPECT_STREQ(p::fieldName(e.field), "frictionNegative");
  est.frictionNegative = -2.4f;
  est.kind = static_cast<p::EstimatorKind>(4);  // beyond current
  EXPECT_EQ(p::check(est, disco).field, p::Field::kKind);
  // current: R > 0 and Ke > 0 as identified, L >= 0, the sensor's noise > 0; the hold band is
  // friction's levels.
  est.kind = p::EstimatorKind::kCurrent;
  e = p::check(est, disco);  // R, L, Ke not given
  EXPECT_EQ(e.field, p::Field::kResistance);
  EXPECT_EQ(e.code, p::Error::kOutOfRange);
  EXPECT_STREQ(p::fieldName(e.field), "resistance");
  est.resistance = 0.6f;
  EXPECT_EQ(p::check(est, disco).field, p::Field::kBackEmf);
  est.backEmf = 3.877f;
  EXPECT_TRUE(p::check(est, disco).ok());
  est.inductance = -1e-3f;
  e = p::check(est, disco);
  EXPECT_EQ(e.field, p::Field::kInductance);
  EXPECT_STREQ(p::fieldName(e.field), "inductance");
  est.inductance = std::nanf("");
  EXPECT_EQ(p::check(est, disco).code, p::Error::kNotFinite);
  est.inductance = 1.5e-3f;
  est.currentNoise = 0.0f;
  EXPECT_EQ(p::check(est, disco).field, p::Field::kCurrentNoise);
  est.currentNoise = 0.02f;
  est.resistance = std::numeric_limits<float>::infinity();
  EXPECT_EQ(p::check(est, disco).field, p::Field::kResistance);
  EXPECT_EQ(p::check(est, disco).code, p::Error::kNotFinite);
  est.resistance = 0.6f;
  // Friction feed-forward: friction and current only (the others know no friction); no other bit.
  est.flags = p::SetEstimator::kFlagFrictionFeedForward;
  EXPECT_TRUE(p::check(est, disco).ok());
  est.kind = p::EstimatorKind::kFriction;
  EXPECT_TRUE(p::check(est, disco).ok());
  est.kind = p::EstimatorKind::kKalman;
  est.positionNoise = 1e-6f;
  e = p::check(est, disco);
  EXPECT_EQ(e.field, p::Field::kFlags);
  EXPECT_EQ(e.code, p::Error::kOutOfRange);
  est.kind = p::EstimatorKind::kFriction;
  est.flags = 0x02;
  EXPECT_EQ(p::check(est, disco).field, p::Field::kFlags);
  est.flags = 0;
  est.kind = p::EstimatorKind::kSensorless;
  EXPECT_TRUE(p::check(est, disco).ok());

  EXPECT_EQ(p::check(p::SetLimits{-1.0f, 0.0f}, disco).field, p::Field::kPositionWindow);
  EXPECT_EQ(p::check(p::SetLimits{1.0f, std::nanf("")}, disco).code, p::Error::kNotFinite);
  EXPECT_TRUE(p::check(p::SetLimits{0.0f, 0.0f}, disco).ok());  // both off

  // SET_RIG: 0.005 m < radius <= 2 m, 1 <= counts per revolution <= 2^20.
  EXPECT_TRUE(p::check(p::SetRig{}, disco).ok());
  EXPECT_TRUE(p::check(p::SetRig{2.0f, 1u << 20}, disco).ok());
  for (const float r : {0.005f, 0.0f, -0.13f, 2.001f}) {
    e = p::check(p::SetRig{r, 2000}, disco);
    EXPECT_EQ(e.code, p::Error::kOutOfRange) << r;
    EXPECT_EQ(e.field, p::Field::kWheelRadius) << r;
    EXPECT_STREQ(p::fieldName(e.field), "wheelRadius");
    EXPECT_EQ(e.min, 0.005f);
    EXPECT_EQ(e.max, 2.0f);
    EXPECT_EQ(e.value, r);
  }
  e = p::check(p::SetRig{std::nanf(""), 2000}, disco);
  EXPECT_EQ(e.code, p::Error::kNotFinite);
  EXPECT_EQ(e.field, p::Field::kWheelRadius);
  EXPECT_EQ(p::check(p::SetRig{std::numeric_limits<float>::infinity(), 2000}, disco).code,
            p::Error::kNotFinite);
  e = p::check(p::SetRig{0.13f, 0}, disco);
  EXPECT_EQ(e.code, p::Error::kOutOfRange);
  EXPECT_EQ(e.field, p::Field::kCountsPerRev);
  EXPECT_STREQ(p::fieldName(e.field), "countsPerRev");
  e = p::check(p::SetRig{0.13f, (1u << 20) + 1}, disco);
  EXPECT_EQ(e.field, p::Field::kCountsPerRev);
  EXPECT_EQ(e.min, 1.0f);
  EXPECT_EQ(e.max, 1048576.0f);
  // Its sensors: current gain > 0 [V/A], a finite offset [V], a supply ratio in (0, 1].
  p::SetRig rig;
  for (const float gain : {0.0f, -0.045f}) {
    rig.currentGain = gain;
    e = p::check(rig, disco);
    EXPECT_EQ(e.code, p::Error::kOutOfRange) << gain;
    EXPECT_EQ(e.field, p::Field::kCurrentGain) << gain;
    EXPECT_STREQ(p::fieldName(e.field), "currentGain");
  }
  rig.currentGain = std::nanf("");
  EXPECT_EQ(p::check(rig, disco).code, p::Error::kNotFinite);
  rig.currentGain = 0.09f;
  rig.currentOffset = std::numeric_limits<float>::infinity();
  e = p::check(rig, disco);
  EXPECT_EQ(e.code, p::Error::kNotFinite);
  EXPECT_EQ(e.field, p::Field::kCurrentOffset);
  rig.currentOffset = -0.5f;  // any finite pin voltage at zero current
  EXPECT_TRUE(p::check(rig, disco).ok());
  for (const float ratio : {0.0f, -0.1f, 1.001f}) {
    rig.supplyRatio = ratio;
    e = p::check(rig, disco);
    EXPECT_EQ(e.code, p::Error::kOutOfRange) << ratio;
    EXPECT_EQ(e.field, p::Field::kSupplyRatio) << ratio;
    EXPECT_STREQ(p::fieldName(e.field), "supplyRatio");
  }
  EXPECT_EQ(e.max, 1.0f);  // the range's upper end named
  rig.supplyRatio = 1.0f;
  EXPECT_TRUE(p::check(rig, disco).ok());
}

// Every message's fields are described once; a refusal of any message names its field and
// range, not only the configuration messages'.
TEST(Check, EveryMessageNamesTheFieldItRefuses) {
  p::SetMode mode{p::Mode::kOpenLoop, 120.0f};
  p::FieldError e = p::check(mode, p::kWireLimits);
  EXPECT_EQ(e.code, p::Error::kOutOfRange);
  EXPECT_EQ(e.field, p::Field::kDuty);
  EXPECT_EQ(e.min, -100.0f);
  EXPECT_EQ(e.max, 100.0f);
  EXPECT_EQ(e.value, 120.0f);

  p::StartExcitation ex;  // amplitude 60 %: the offset may be at most 40 % either way
  ex.offset = -45.0f;
  e = p::check(ex, p::kWireLimits);
  EXPECT_EQ(e.field, p::Field::kOffset);
  EXPECT_STREQ(p::fieldName(e.field), "offset");
  EXPECT_EQ(e.min, -40.0f);
  EXPECT_EQ(e.max, 40.0f);
  ex = {};
  ex.prbsOrder = 2;
  e = p::check(ex, p::kWireLimits);
  EXPECT_EQ(e.field, p::Field::kPrbsOrder);
  EXPECT_EQ(e.min, 3.0f);
  EXPECT_EQ(e.max, 16.0f);

  p::SetReference ref;
  ref.kind = p::ReferenceKind::kTrapezoid;
  ref.period = 6.0f;  // < 2 * 2 + 3 s
  e = p::check(ref, p::kWireLimits);
  EXPECT_EQ(e.field, p::Field::kPeriod);
  EXPECT_EQ(e.min, 7.0f);

  // The decoders name it too: a SETPOINT_CHUNK's count before its samples are read, a sample.
  p::SetpointChunk chunk;
  const std::uint8_t tooMany[] = {0, 0, 0, 0, 51};
  e = p::read(tooMany, sizeof tooMany, chunk);
  EXPECT_EQ(e.code, p::Error::kOutOfRange);
  EXPECT_EQ(e.field, p::Field::kSampleCount);
  EXPECT_STREQ(p::fieldName(e.field), "count");
  EXPECT_EQ(e.max, 50.0f);
  const std::uint8_t nanSample[] = {0, 0, 0, 0, 1, 0x00, 0x00, 0xC0, 0x7F};
  e = p::read(nanSample, sizeof nanSample, chunk);
  EXPECT_EQ(e.code, p::Error::kNotFinite);
  EXPECT_EQ(e.field, p::Field::kSamples);

  // Reports: a host learns which field of a device's frame it refused.
  p::Telemetry t;
  t.u = std::numeric_limits<float>::infinity();
  e = p::check(t, p::kWireLimits);
  EXPECT_EQ(e.code, p::Error::kNotFinite);
  EXPECT_EQ(e.field, p::Field::kU);
  p::Fault f;  // kNone is not a fault
  EXPECT_EQ(p::check(f, p::kWireLimits).field, p::Field::kCode);
  p::HelloAck hello;
  hello.maxNc = 11;
  e = p::check(hello, p::kWireLimits);
  EXPECT_EQ(e.field, p::Field::kLimitNc);
  EXPECT_EQ(e.max, 10.0f);
  hello.maxNc = 6;
  hello.wheelRadius = 3.0f;  // a device reporting a geometry SET_RIG would refuse
  EXPECT_EQ(p::check(hello, p::kWireLimits).field, p::Field::kWheelRadius);
  hello.wheelRadius = 0.13f;
  hello.supplyRatio = 2.0f;  // ... or sensors
  EXPECT_EQ(p::check(hello, p::kWireLimits).field, p::Field::kSupplyRatio);
  hello.supplyRatio = 0.1f;
  hello.currentGain = 0.0f;
  EXPECT_EQ(p::check(hello, p::kWireLimits).field, p::Field::kCurrentGain);
}

TEST(Check, TheDecoderNamesTheFieldItRefused) {
  p::SetMpc mpc;
  mpc.np = 61;  // beyond what the wire format takes
  std::uint8_t payload[p::kMaxPayloadSize];
  p::Writer w(payload, sizeof payload);
  write(w, mpc);  // the raw layout, as a foreign client would send it
  const p::Frame f{static_cast<std::uint8_t>(p::MessageType::kSetMpc), 1, payload, w.size()};
  p::FieldError why;
  int handled = 0;
  EXPECT_EQ(p::dispatchCommand(
                f, [&](const auto&) { ++handled; }, why),
            p::Error::kExceedsCapacity);
  EXPECT_EQ(handled, 0);
  EXPECT_EQ(why.field, p::Field::kNp);
  EXPECT_EQ(why.max, 60.0f);

  // A SET_MODEL whose nx is refused before its arrays are read still names nx.
  const std::uint8_t model[] = {9, 1, 2};
  const p::Frame m{static_cast<std::uint8_t>(p::MessageType::kSetModel), 2, model, 3};
  EXPECT_EQ(p::dispatchCommand(
                m, [&](const auto&) { ++handled; }, why),
            p::Error::kExceedsCapacity);
  EXPECT_EQ(why.field, p::Field::kNx);
  EXPECT_STREQ(p::faultName(p::FaultCode::kPositionWindow), "position window");
  EXPECT_STREQ(p::errorName(p::Error::kLatched), "latched");
}

// Names and descriptions of faults come from one table: every code has both, and no two codes
// share either (a new code without its texts does not build: messages.cpp's static_assert).
TEST(Messages, EveryFaultCodeHasANameAndADescription) {
  std::set<std::string> names, descriptions;
  for (unsigned i = 0; i < static_cast<unsigned>(p::FaultCode::kCount); ++i) {
    const auto code = static_cast<p::FaultCode>(i);
    const std::string name = p::faultName(code), description = p::faultDescription(code);
    EXPECT_FALSE(name.empty()) << i;
    EXPECT_NE(name, "unknown") << i;
    EXPECT_FALSE(description.empty()) << i;
    EXPECT_NE(description, p::faultDescription(static_cast<p::FaultCode>(0xFF))) << i;
    EXPECT_TRUE(names.insert(name).second) << "two codes named " << name;
    EXPECT_TRUE(descriptions.insert(description).second) << "two codes described " << description;
  }
  EXPECT_STREQ(p::faultName(p::FaultCode::kCount), "unknown");
  EXPECT_STREQ(p::faultDescription(p::FaultCode::kPositionWindow),
               "the wheel left the position window");
  EXPECT_STREQ(p::faultName(p::FaultCode::kEstop), "e-stop");
}

TEST(Messages, DispatchReportsUnknownTypesForNack) {
  int commands = 0;
  int models = 0;
  auto handler = [&](const auto& m) {
    ++commands;
    if constexpr (std::is_same_v<std::decay_t<decltype(m)>, p::SetModel>) ++models;
  };
  const std::uint8_t payload[1] = {0};
  p::Frame unknown{0x42, 5, payload, 0};
  EXPECT_EQ(p::dispatchCommand(unknown, handler), p::Error::kUnknownType);
  p::Frame report{static_cast<std::uint8_t>(p::MessageType::kTelemetry), 5, payload, 0};
  EXPECT_EQ(p::dispatchCommand(report, handler), p::Error::kUnknownType);  // wrong direction
  EXPECT_EQ(commands, 0);

  const Bytes model = payloadOf(sampleModel());
  p::Frame ok{static_cast<std::uint8_t>(p::MessageType::kSetModel), 6, model.data(), model.size()};
  EXPECT_EQ(p::dispatchCommand(ok, handler), p::Error::kOk);
  EXPECT_EQ(models, 1);
  p::Frame truncated{ok.type, 7, model.data(), model.size() - 1};
  EXPECT_EQ(p::dispatchCommand(truncated, handler), p::Error::kBadLength);
  EXPECT_EQ(models, 1);  // a bad frame never reaches the handler

  int reports = 0;
  const Bytes tel = payloadOf(p::Telemetry{});
  p::Frame t{static_cast<std::uint8_t>(p::MessageType::kTelemetry), 1, tel.data(), tel.size()};
  EXPECT_EQ(p::dispatchReport(t, [&](const auto&) { ++reports; }), p::Error::kOk);
  EXPECT_EQ(p::dispatchReport(ok, [&](const auto&) { ++reports; }), p::Error::kUnknownType);
  EXPECT_EQ(reports, 1);
  EXPECT_STREQ(p::messageTypeName(0x05), "SET_MODEL");
  EXPECT_STREQ(p::messageTypeName(0x42), "UNKNOWN");
  EXPECT_STREQ(p::errorName(p::Error::kCrc), "crc");
}

// ---- Streaming decoder
// ---------------------------------------------------------------------------

namespace {

// A stream of n telemetry frames with seq 0, 1, 2, ... and sampleIndex = i.
Bytes telemetryStream(int n, std::vector<std::size_t>* offsets = nullptr) {
  Bytes out;
  for (int i = 0; i < n; ++i) {
    p::Telemetry t;
    t.sampleIndex = static_cast<std::uint32_t>(i);
    t.u = static_cast<float>(i % 200) - 100.0f;
    t.encoderCounts = i * 7;
    t.timeUs = static_cast<std::uint64_t>(i) * 20000u;
    if (offsets) offsets->push_back(out.size());
    const Bytes w = wire(t, static_cast<std::uint8_t>(i));
    out.insert(out.end(), w.begin(), w.end());
  }
  return out;
}

}  // namespace

TEST(StreamDecoder, ByteByByteEqualsBulk) {
  const Bytes s = telemetryStream(40);
  p::StreamDecoder bulk;
  const auto a = decodeAll(bulk, s);
  p::StreamDecoder single;
  std::vector<Received> b;
  for (std::uint8_t byte : s) {
    single.feedAll(&byte, 1, [&](const p::Frame& f) {
      b.push_back({f.type, f.seq, Bytes(f.payload, f.payload + f.size)});
    });
  }
  ASSERT_EQ(a.size(), 40u);
  ASSERT_EQ(b.size(), 40u);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].payload, b[i].payload);
  EXPECT_EQ(bulk.counters().bytes, s.size());
  EXPECT_EQ(single.counters().frames, 40u);
  EXPECT_EQ(single.counters().sequenceErrors, 0u);
}

TEST(StreamDecoder, RandomBytesAreNeverAccepted) {
  std::mt19937 gen(11);
  Bytes noise(200000);
  for (auto& b : noise) b = static_cast<std::uint8_t>(gen());
  p::StreamDecoder d;
  const auto frames = decodeAll(d, noise);
  EXPECT_EQ(frames.size(), 0u);
  // About one delimiter per 256 random bytes, each ending a bad frame of some kind.
  EXPECT_GT(d.counters().badFrames(), 500u);
  EXPECT_GT(d.counters().framingErrors + d.counters().crcErrors, 0u);
  EXPECT_EQ(d.counters().bytes, noise.size());

  // Resynchronises: after a delimiter, good frames decode again.
  Bytes tail = {0x00};
  const Bytes good = telemetryStream(5);
  tail.insert(tail.end(), good.begin(), good.end());
  const auto after = decodeAll(d, tail);
  ASSERT_EQ(after.size(), 5u);
  EXPECT_EQ(after[4].seq, 4);
}

TEST(StreamDecoder, GarbageWithoutDelimiterCostsOneFrameAndIsCounted) {
  std::vector<std::size_t> offsets;
  const Bytes good = telemetryStream(3, &offsets);
  Bytes s = {0x13, 0x37, 0x42};  // junk glued to the first frame
  s.insert(s.end(), good.begin(), good.end());
  p::StreamDecoder d;
  const auto frames = decodeAll(d, s);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].seq, 1);
  EXPECT_EQ(d.counters().badFrames(), 1u);
}

TEST(StreamDecoder, TruncatedFramesAreCountedAndTheNextFrameDecodes) {
  std::vector<std::size_t> offsets;
  const Bytes one = telemetryStream(1, &offsets);
  const Bytes next = wire(p::Hello{}, 1);
  for (std::size_t cut = 1; cut + 1 < one.size(); ++cut) {
    Bytes s(one.begin(), one.begin() + static_cast<long>(cut));
    s.push_back(0x00);  // the line went quiet, a delimiter arrives
    s.insert(s.end(), next.begin(), next.end());
    p::StreamDecoder d;
    const auto frames = decodeAll(d, s);
    ASSERT_EQ(frames.size(), 1u) << cut;
    EXPECT_EQ(frames[0].type, static_cast<std::uint8_t>(p::MessageType::kHello));
    EXPECT_EQ(d.counters().badFrames(), 1u) << cut;
    EXPECT_EQ(d.counters().frames, 1u);
  }
}

TEST(StreamDecoder, EveryBitFlipIsRejected) {
  const Bytes one = telemetryStream(1);
  const Bytes next = wire(p::Hello{}, 1);
  int flips = 0;
  for (std::size_t i = 0; i + 1 < one.size(); ++i) {  // not the delimiter
    for (int bit = 0; bit < 8; ++bit) {
      Bytes bad = one;
      bad.at(i) = static_cast<std::uint8_t>(bad.at(i) ^ (1u << bit));
      Bytes s(1, 0x00);
      s.insert(s.end(), bad.begin(), bad.end());
      s.insert(s.end(), next.begin(), next.end());
      p::StreamDecoder d;
      const auto frames = decodeAll(d, s);
      ++flips;
      // Only the untouched HELLO comes through; the corrupted telemetry is counted, not accepted.
      ASSERT_EQ(frames.size(), 1u) << "byte " << i << " bit " << bit;
      EXPECT_EQ(frames[0].type, static_cast<std::uint8_t>(p::MessageType::kHello));
      EXPECT_GE(d.counters().badFrames(), 1u);
    }
  }
  EXPECT_EQ(flips, static_cast<int>(8 * (one.size() - 1)));
}

TEST(StreamDecoder, OversizeIsSkippedToTheNextDelimiter) {
  Bytes s(1000, 0x55);
  s.push_back(0x00);
  const Bytes good = telemetryStream(2);
  s.insert(s.end(), good.begin(), good.end());
  p::StreamDecoder d;
  const auto frames = decodeAll(d, s);
  EXPECT_EQ(frames.size(), 2u);
  EXPECT_EQ(d.counters().oversizeErrors, 1u);
  EXPECT_EQ(d.counters().badFrames(), 1u);
  EXPECT_EQ(d.lastError(), p::Error::kOversize);
}

TEST(StreamDecoder, CountsSequenceGapsWithWrapAround) {
  Bytes s;
  for (int seq : {250, 251, 252, 253, 254, 255, 0, 1, 5, 6, 6}) {
    const Bytes w = wire(p::Heartbeat{}, static_cast<std::uint8_t>(seq));
    s.insert(s.end(), w.begin(), w.end());
  }
  p::StreamDecoder d;
  EXPECT_EQ(decodeAll(d, s).size(), 11u);
  EXPECT_EQ(d.counters().sequenceErrors, 2u);  // 1 -> 5, and the repeated 6
  EXPECT_EQ(d.counters().lostFrames, 3u);      // the repeat is flagged, not counted as 255 lost
  d.resetSequence();
  const Bytes w = wire(p::Heartbeat{}, 100);
  EXPECT_EQ(decodeAll(d, w).size(), 1u);
  EXPECT_EQ(d.counters().sequenceErrors, 2u);
}

TEST(StreamDecoder, LongRunWithByteCorruptionCountsEveryBadFrame) {
  // 1e-3 byte corruption (random byte value) over ~3 MB of telemetry.
  constexpr int kFrames = 60000;
  constexpr double kByteErrorRate = 1e-3;
  std::vector<std::size_t> offsets;
  Bytes s = telemetryStream(kFrames, &offsets);
  offsets.push_back(s.size());
  std::mt19937_64 gen(2024);
  std::bernoulli_distribution hit(kByteErrorRate);
  std::vector<bool> touched(kFrames, false);
  int corruptions = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!hit(gen)) continue;
    const auto old = s[i];
    do {
      s[i] = static_cast<std::uint8_t>(gen());
    } while (s[i] == old);
    ++corruptions;
    const auto frame = static_cast<std::size_t>(
        std::upper_bound(offsets.begin(), offsets.end(), i) - offsets.begin() - 1);
    touched[frame] = true;
    // A damaged delimiter merges this frame into the next one.
    if (i == offsets[frame + 1] - 1 && frame + 1 < touched.size()) touched[frame + 1] = true;
  }
  // A frame is clean when neither its bytes nor the delimiter before it were touched.
  std::vector<bool> clean(kFrames);
  for (int i = 0; i < kFrames; ++i)
    clean[static_cast<std::size_t>(i)] = !touched[static_cast<std::size_t>(i)];

  p::StreamDecoder d;
  std::vector<bool> got(kFrames, false);
  int accepted = 0;
  int wrong = 0;
  const Bytes expectedPayloadSizeProbe = payloadOf(p::Telemetry{});
  d.feedAll(s.data(), s.size(), [&](const p::Frame& f) {
    ++accepted;
    p::Telemetry t;
    if (p::decodeMessage(f, t) != p::Error::kOk || t.sampleIndex >= kFrames ||
        static_cast<std::uint8_t>(t.sampleIndex) != f.seq ||
        t.encoderCounts != static_cast<std::int32_t>(t.sampleIndex) * 7 ||
        t.timeUs != static_cast<std::uint64_t>(t.sampleIndex) * 20000u) {
      ++wrong;
      return;
    }
    got[t.sampleIndex] = true;
  });
  EXPECT_GT(corruptions, 2000);
  EXPECT_EQ(wrong, 0);  // no corrupted frame accepted
  int cleanCount = 0;
  for (int i = 0; i < kFrames; ++i) {
    const auto k = static_cast<std::size_t>(i);
    cleanCount += clean[k] ? 1 : 0;
    ASSERT_EQ(got[k], clean[k]) << "frame " << i;  // accepted exactly the clean ones
  }
  EXPECT_EQ(accepted, cleanCount);
  const auto& c = d.counters();
  EXPECT_EQ(c.frames, static_cast<std::uint32_t>(accepted));
  // Every frame that did not arrive is visible as a sequence gap, and every damaged stretch
  // between two delimiters is counted as a bad frame.
  EXPECT_EQ(c.lostFrames, static_cast<std::uint32_t>(kFrames - accepted));
  EXPECT_GE(c.badFrames(), c.sequenceErrors);
  EXPECT_GT(c.crcErrors, 0u);
  EXPECT_GT(c.framingErrors, 0u);
  EXPECT_EQ(expectedPayloadSizeProbe.size(), 56u);
}

TEST(StreamDecoder, DecodingAllocatesNothing) {
  const Bytes s = telemetryStream(200);
  p::StreamDecoder d;
  int decoded = 0;
  gAllocations = 0;
  gCountAllocations = true;
  d.feedAll(s.data(), s.size(), [&](const p::Frame& f) {
    p::Telemetry t;
    if (p::decodeMessage(f, t) == p::Error::kOk) ++decoded;
    std::uint8_t out[p::kMaxEncodedFrameSize];
    std::size_t n = 0;
    if (p::encodeMessage(t, f.seq, out, sizeof out, n) == p::Error::kOk) ++decoded;
  });
  gCountAllocations = false;
  EXPECT_EQ(decoded, 400);
  EXPECT_EQ(gAllocations, 0);
}

// The estimators' one name table: every kind has its name and parses back; nothing else parses.
TEST(Protocol, EstimatorNamesAreOneTableThatParsesBack) {
  const char* names[] = {"sensorless", "kalman", "friction", "current"};
  for (unsigned i = 0; i < static_cast<unsigned>(p::EstimatorKind::kCount); ++i) {
    const auto kind = static_cast<p::EstimatorKind>(i);
    EXPECT_STREQ(p::estimatorName(kind), names[i]);
    p::EstimatorKind parsed = p::EstimatorKind::kCount;
    ASSERT_TRUE(p::estimatorFromName(names[i], parsed)) << names[i];
    EXPECT_EQ(parsed, kind);
  }
  EXPECT_STREQ(p::estimatorName(p::EstimatorKind::kCount), "unknown");
  p::EstimatorKind kind = p::EstimatorKind::kKalman;
  EXPECT_FALSE(p::estimatorFromName("Current", kind));  // exact, as the CLI documents it
  EXPECT_FALSE(p::estimatorFromName("", kind));
  EXPECT_EQ(kind, p::EstimatorKind::kKalman);
}
