// The device's estimator steps in float (the firmware's instantiation, Mpc<float, 6, ...> sizes)
// on the paper's model: the paper's sensorless propagate and the encoder Kalman filter as the
// anchors of the same run, beside the friction estimator (stick logic included: the duty
// alternates between breaking away and holding) and the current estimator (correct + propagate).
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "core/estimate/current.hpp"
#include "core/estimate/friction.hpp"
#include "core/estimate/kalman.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/model/paper_model.hpp"

namespace est = motorlab::estimate;
namespace model = motorlab::model;

namespace {

using DeviceModel = model::StateSpace<float, 6, 1, 2>;
using Input = DeviceModel::InputVector;

DeviceModel devicePaper() {
  using Host = model::StateSpace<double, 6, 1, 2>;
  Host d;
  if (!model::c2dZoh(model::paperModel<Host>(), 0.02, d).ok()) std::abort();
  DeviceModel m;
  m.A = d.A.cast<float>();
  m.B = d.B.cast<float>();
  m.C = d.C.cast<float>();
  m.D = d.D.cast<float>();
  m.ts = 0.02f;
  return m;
}

// Duties that break away, run, stop and hold: 8 % for 20 samples, then 1 % (inside the band).
float dutyAt(long k) {
  return (k / 20) % 2 == 0 ? 8.0f : 1.0f;
}

void BM_SensorlessEstimatorStepFloat(benchmark::State& state) {
  est::SensorlessEstimator<float, 6, 1, 2> e;
  if (!e.setup(devicePaper()).ok()) std::abort();
  Input u(1);
  long k = 0;
  for (auto _ : state) {
    u[0] = dutyAt(k++);
    benchmark::DoNotOptimize(e.propagate(u));
  }
}

void BM_KalmanEstimatorStepFloat(benchmark::State& state) {
  est::KalmanEstimator<float, 6, 1, 2> e;
  est::KalmanConfig<float, 2> c;
  c.tolerance = 1e-6f;
  if (!e.setup(devicePaper(), c).ok()) std::abort();
  Input u(1);
  DeviceModel::OutputVector meas = DeviceModel::OutputVector::Constant(1, 0.1f);
  long k = 0;
  for (auto _ : state) {
    u[0] = dutyAt(k++);
    benchmark::DoNotOptimize(e.correct(meas));
    benchmark::DoNotOptimize(e.propagate(u));
  }
}

void BM_FrictionEstimatorStepFloat(benchmark::State& state) {
  est::FrictionEstimator<float, 6, 1, 2> e;
  est::FrictionModel<float> f;
  f.deadBand = 2.0f;
  f.levelPositive = 2.5f;
  f.levelNegative = -2.5f;
  if (!e.setup(devicePaper(), f).ok()) std::abort();
  Input u(1);
  long k = 0, stuck = 0;
  for (auto _ : state) {
    u[0] = dutyAt(k++);
    benchmark::DoNotOptimize(e.propagate(u));
    stuck += e.stuck() ? 1 : 0;
  }
  state.counters["stuck_fraction"] = static_cast<double>(stuck) / static_cast<double>(k);
}

void BM_CurrentEstimatorStepFloat(benchmark::State& state) {
  est::CurrentEstimator<float, 6, 1, 2> e;
  est::CurrentEstimatorConfig<float, 2> c;
  c.tolerance = 1e-6f;
  if (!e.setup(devicePaper(), c).ok()) std::abort();
  Input u(1);
  long k = 0;
  for (auto _ : state) {
    u[0] = dutyAt(k++);
    // A current that breaks away at 8 % and holds at 1 % (V / R at rest).
    const float amps = u[0] > 4.0f ? 1.5f : 0.4f;
    benchmark::DoNotOptimize(e.correct(amps, 24.0f));
    benchmark::DoNotOptimize(e.propagate(u));
  }
}

}  // namespace

BENCHMARK(BM_SensorlessEstimatorStepFloat)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_KalmanEstimatorStepFloat)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_FrictionEstimatorStepFloat)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_CurrentEstimatorStepFloat)->Repetitions(5)->ReportAggregatesOnly(true);
