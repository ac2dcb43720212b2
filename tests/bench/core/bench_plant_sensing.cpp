// One 20 ms period of core/plant with the current-sensing bridge's noise on (the presets' 50 mA
// and 2 mV per conversion, 20 conversions, 40 normals a period) against the same period with
// noise-free sensors (the PlantParams defaults; BM_PlantPeriod in bench_protocol), same run.
#include <benchmark/benchmark.h>

#include "core/plant/plant.hpp"

namespace {

template <typename T>
void run(benchmark::State& state, bool noisy) {
  motorlab::plant::PlantParams<T> p;
  if (noisy) {
    p.currentSenseNoise = static_cast<T>(0.05);
    p.supplySenseNoise = static_cast<T>(0.002);
  }
  motorlab::plant::Plant<T> plant;
  if (!plant.configure(p).ok()) std::abort();
  int k = 0;
  for (auto _ : state) {
    plant.step(static_cast<T>((k++ % 100) < 50 ? 60 : -60), static_cast<T>(0.02));
    benchmark::DoNotOptimize(plant.currentSenseCode());
  }
}

void BM_PlantPeriodQuietSensors(benchmark::State& state) {
  run<double>(state, false);
}
void BM_PlantPeriodNoisySensors(benchmark::State& state) {
  run<double>(state, true);
}
void BM_PlantPeriodNoisySensorsFloat(benchmark::State& state) {
  run<float>(state, true);
}

}  // namespace

BENCHMARK(BM_PlantPeriodQuietSensors)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PlantPeriodNoisySensors)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PlantPeriodNoisySensorsFloat)->Repetitions(5)->ReportAggregatesOnly(true);
