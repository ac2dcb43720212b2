// The simulated device's real-time factor: the device logic (sensorless estimator + Table 1
// MPC with duty and du limits) on the host board, with the nonlinear rig sub-stepped at 100 us,
// tracking a 2 m square wave. One iteration = one 20 ms control period.
#include <benchmark/benchmark.h>

#include <memory>

#include "core/protocol/messages.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "firmware/rig_model.hpp"

namespace proto = motorlab::protocol;

namespace {

template <typename M>
void send(motorlab::firmware::SimulatedDevice& sim, const M& m, std::uint8_t seq) {
  std::uint8_t frame[proto::kMaxEncodedFrameSize];
  std::size_t n = 0;
  if (proto::encodeMessage(m, seq, frame, sizeof frame, n) != proto::Error::kOk) std::abort();
  sim.board().hostWrite(frame, n);
  sim.step();
}

void BM_SimulatedDeviceClosedLoopPeriod(benchmark::State& state) {
  auto sim = std::make_unique<motorlab::firmware::SimulatedDevice>();
  std::uint8_t seq = 0;
  send(*sim, motorlab::test::toSetModel(motorlab::test::rigLinearModel()), seq++);
  proto::SetMpc mpc;
  mpc.duMin = -20.0f;
  mpc.duMax = 20.0f;
  send(*sim, mpc, seq++);
  proto::SetReference ref;
  ref.kind = proto::ReferenceKind::kSquare;
  ref.amplitude = 2.0f;
  ref.period = 8.0f;
  send(*sim, ref, seq++);
  proto::SetMode mode;
  mode.mode = proto::Mode::kClosedLoop;
  send(*sim, mode, seq++);
  if (sim->device().mode() != proto::Mode::kClosedLoop) {
    state.SkipWithError("device did not enter closed loop");
    return;
  }
  std::uint8_t sink[4096];
  int k = 0;
  for (auto _ : state) {
    if (++k % 5 == 0) send(*sim, proto::Heartbeat{}, seq++);  // keeps the link alive
    sim->step();
    while (sim->board().hostRead(sink, sizeof sink) > 0) {
    }
  }
  state.counters["realtime_factor"] = benchmark::Counter(
      0.02 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_SimulatedDeviceClosedLoopPeriod)->Repetitions(5)->ReportAggregatesOnly(true);
