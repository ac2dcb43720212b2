// Protocol throughput. Budget (DESIGN.md): decode >= 50 MB/s on the host, no heap.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <type_traits>
#include <vector>

#include "core/protocol/messages.hpp"
#include "core/protocol/stream_decoder.hpp"

namespace p = motorlab::protocol;

namespace {

// 1 MiB-ish of TELEMETRY frames (the device's steady traffic), varied values.
std::vector<std::uint8_t> telemetryStream(std::size_t frames) {
  std::vector<std::uint8_t> out;
  std::mt19937 gen(1);
  std::uniform_real_distribution<float> x(-3.0f, 3.0f);
  for (std::size_t i = 0; i < frames; ++i) {
    p::Telemetry t;
    t.timeUs = i * 20000u;
    t.sampleIndex = static_cast<std::uint32_t>(i);
    t.mode = p::Mode::kClosedLoop;
    t.u = x(gen) * 30.0f;
    t.encoderCounts = static_cast<std::int32_t>(i * 13);
    t.measuredPosition = x(gen);
    t.measuredSpeed = x(gen);
    t.estimatedPosition = x(gen);
    t.estimatedSpeed = x(gen);
    t.reference = x(gen);
    t.qpIterations = 4;
    t.solveTimeUs = 17;
    std::uint8_t buf[p::kMaxEncodedFrameSize];
    std::size_t n = 0;
    if (p::encodeMessage(t, static_cast<std::uint8_t>(i), buf, sizeof buf, n) != p::Error::kOk) {
      break;
    }
    out.insert(out.end(), buf, buf + n);
  }
  return out;
}

std::vector<std::uint8_t> setpointStream(std::size_t frames) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i < frames; ++i) {
    p::SetpointChunk c;
    c.startIndex = static_cast<std::uint32_t>(i * p::kMaxChunkSamples);
    c.count = p::kMaxChunkSamples;
    for (std::size_t k = 0; k < p::kMaxChunkSamples; ++k)
      c.samples[k] = 0.01f * static_cast<float>(k + i);
    std::uint8_t buf[p::kMaxEncodedFrameSize];
    std::size_t n = 0;
    if (p::encodeMessage(c, static_cast<std::uint8_t>(i), buf, sizeof buf, n) != p::Error::kOk) {
      break;
    }
    out.insert(out.end(), buf, buf + n);
  }
  return out;
}

// Framing only: COBS, CRC, sequence check.
void BM_StreamDecoder_Telemetry(benchmark::State& state) {
  const auto stream = telemetryStream(20000);
  p::StreamDecoder d;
  std::size_t frames = 0;
  for (auto _ : state) {
    d.feedAll(stream.data(), stream.size(), [&](const p::Frame& f) { frames += f.size; });
    benchmark::DoNotOptimize(frames);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * stream.size()));
  state.counters["bad"] = d.counters().badFrames();
}
BENCHMARK(BM_StreamDecoder_Telemetry);

// Framing + message decode with range checks, as the host does for every frame.
void BM_DecodeTelemetryMessages(benchmark::State& state) {
  const auto stream = telemetryStream(20000);
  p::StreamDecoder d;
  float sum = 0.0f;
  for (auto _ : state) {
    d.feedAll(stream.data(), stream.size(), [&](const p::Frame& f) {
      const p::Error e = p::dispatchReport(f, [&](const auto& m) {
        if constexpr (std::is_same_v<std::decay_t<decltype(m)>, p::Telemetry>) sum += m.u;
      });
      benchmark::DoNotOptimize(e);
    });
    benchmark::DoNotOptimize(sum);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * stream.size()));
}
BENCHMARK(BM_DecodeTelemetryMessages);

// The largest host -> device traffic: setpoint chunks, decoded as the device does.
void BM_DecodeSetpointChunks(benchmark::State& state) {
  const auto stream = setpointStream(5000);
  p::StreamDecoder d;
  float sum = 0.0f;
  for (auto _ : state) {
    d.feedAll(stream.data(), stream.size(), [&](const p::Frame& f) {
      const p::Error e = p::dispatchCommand(f, [&](const auto& m) {
        if constexpr (std::is_same_v<std::decay_t<decltype(m)>, p::SetpointChunk>)
          sum += m.samples[0];
      });
      benchmark::DoNotOptimize(e);
    });
    benchmark::DoNotOptimize(sum);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * stream.size()));
}
BENCHMARK(BM_DecodeSetpointChunks);

void BM_EncodeTelemetry(benchmark::State& state) {
  p::Telemetry t;
  t.u = 12.0f;
  std::uint8_t buf[p::kMaxEncodedFrameSize];
  std::size_t n = 0;
  std::uint8_t seq = 0;
  for (auto _ : state) {
    const p::Error e = p::encodeMessage(t, seq++, buf, sizeof buf, n);
    benchmark::DoNotOptimize(e);
    benchmark::DoNotOptimize(buf);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_EncodeTelemetry);

}  // namespace

// Not protocol, but the other half of the simulated device's cost: one 20 ms control period of
// the plant (200 sub-steps of 100 µs), for the real-time factor estimate.
#include "core/plant/plant.hpp"

namespace {

template <typename T>
void BM_PlantPeriod(benchmark::State& state) {
  motorlab::plant::Plant<T> plant;
  int k = 0;
  for (auto _ : state) {
    plant.step(static_cast<T>((k++ % 100) < 50 ? 60 : -60), static_cast<T>(0.02));
    benchmark::DoNotOptimize(plant.encoderCounts());
  }
  state.counters["substeps"] = plant.substeps();
}
BENCHMARK(BM_PlantPeriod<double>);
BENCHMARK(BM_PlantPeriod<float>);

}  // namespace
