// Identification benchmarks (figures in BENCHMARKS.md, section Identification).
//   bench_ident --benchmark_filter='Identify|Subspace10k|ReadCsv20MB'  timings, CSV bytes/s
//   /usr/bin/time -v bench_ident --benchmark_filter=Subspace1M    peak memory at N = 10^6
//   /usr/bin/time -v bench_ident --benchmark_filter=ReadCsv200MB  peak memory of a 200 MB file
#include <benchmark/benchmark.h>

#include <cstdio>
#include <random>
#include <string>

#include "core/ident/identify.hpp"
#include "core/ident/subspace.hpp"
#include "core/model/analysis.hpp"
#include "core/model/paper_model.hpp"

namespace {

using motorlab::ident::Dataset;
namespace model = motorlab::model;
namespace ident = motorlab::ident;

model::StateSpaceXd paperModel() {
  return model::paperModel<model::StateSpaceXd>();
}

// The paper's random PWM through Eq. 1 at Ts = 0.02 s, 1 % output noise.
Dataset paperData(Eigen::Index n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> level(-50, 50);
  std::uniform_int_distribution<int> hold(5, 40);
  std::normal_distribution<double> g;
  Dataset d;
  d.u.resize(1, n);
  for (Eigen::Index k = 0; k < n;) {
    const double v = level(rng);
    for (int h = hold(rng); h > 0 && k < n; --h) d.u(0, k++) = v;
  }
  model::StateSpaceXd dm;
  (void)model::c2dZoh(paperModel(), 0.02, dm);
  (void)model::simulate(dm, d.u, Eigen::VectorXd::Zero(4), d.y);
  for (Eigen::Index o = 0; o < 2; ++o) {
    const double s = std::sqrt((d.y.row(o).array() - d.y.row(o).mean()).square().mean());
    for (Eigen::Index k = 0; k < n; ++k) d.y(o, k) += 0.01 * s * g(rng);
  }
  d.ts = 0.02;
  d.time = Eigen::VectorXd::LinSpaced(n, 0.0, 0.02 * static_cast<double>(n - 1));
  d.inputs = {{"duty", "%"}};
  d.outputs = {{"position", "m"}, {"speed", "m/s"}};
  return d;
}

// The default pipeline at order 4 (Arg 4: horizons 10, 20, 26 x MOESP, CVA, then PEM at the
// recorded rate) and with the order selected (Arg 0).
void BM_IdentifyN3000(benchmark::State& state) {
  const Dataset d = paperData(3000);
  ident::IdentifyOptions io;
  io.order = static_cast<int>(state.range(0));
  int order = 0, iters = 0;
  for (auto _ : state) {
    auto r = ident::identify(d, io);
    if (!r.ok())
      state.SkipWithError(r.error().message.c_str());
    else {
      order = r->subspace.order;
      iters = r->pem.iterations;
    }
    benchmark::DoNotOptimize(r);
  }
  state.counters["order"] = order;
  state.counters["pem_iterations"] = iters;
}
BENCHMARK(BM_IdentifyN3000)->Arg(4)->Arg(0)->Unit(benchmark::kMillisecond);

// One subspace candidate then PEM (order 4): the ssest-like minimum.
void BM_SubspacePemN3000(benchmark::State& state) {
  const Dataset d = paperData(3000);
  ident::IdentifyOptions io;
  io.order = 4;
  io.horizons = {15};
  io.weightings = {ident::Weighting::kMoesp};
  int iters = 0;
  for (auto _ : state) {
    auto r = ident::identify(d, io);
    if (!r.ok())
      state.SkipWithError(r.error().message.c_str());
    else
      iters = r->pem.iterations;
    benchmark::DoNotOptimize(r);
  }
  state.counters["pem_iterations"] = iters;
}
BENCHMARK(BM_SubspacePemN3000)->Unit(benchmark::kMillisecond);

void subspaceAt(benchmark::State& state, Eigen::Index n, ident::Factorisation f) {
  const Dataset d = paperData(n);
  ident::SubspaceOptions so;
  so.factorisation = f;
  for (auto _ : state) {
    auto r = ident::subspaceIdentify(d, so);
    if (!r.ok()) state.SkipWithError(r.error().message.c_str());
    benchmark::DoNotOptimize(r);
  }
}
void BM_SubspaceAicN3000(benchmark::State& state) {
  const Dataset d = paperData(3000);
  ident::SubspaceOptions so;
  so.selection = ident::OrderSelection::kAic;
  int order = 0;
  for (auto _ : state) {
    auto r = ident::subspaceIdentify(d, so);
    if (!r.ok())
      state.SkipWithError(r.error().message.c_str());
    else
      order = r->order;
    benchmark::DoNotOptimize(r);
  }
  state.counters["order"] = order;
}
BENCHMARK(BM_SubspaceAicN3000)->Unit(benchmark::kMillisecond);
void BM_Subspace10k(benchmark::State& state) {
  subspaceAt(state, 10000, ident::Factorisation::kCorrelation);
}
void BM_Subspace10kQr(benchmark::State& state) {
  subspaceAt(state, 10000, ident::Factorisation::kQr);
}
void BM_Subspace1M(benchmark::State& state) {
  subspaceAt(state, 1000000, ident::Factorisation::kCorrelation);
}
void BM_Subspace1MQr(benchmark::State& state) {
  subspaceAt(state, 1000000, ident::Factorisation::kQr);
}
// The CSV reader on a recording like the device's (13 columns, 3 of them used), written once
// to a temporary file of about `rows` rows: bytes per second of the file.
std::string recordingFile(Eigen::Index rows) {
  const std::string path = "/tmp/motorlab_bench_recording_" + std::to_string(rows) + ".csv";
  if (std::FILE* probe = std::fopen(path.c_str(), "rb")) {
    std::fclose(probe);
    return path;
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return path;
  std::fputs(
      "# Ts: 0.001\n# units: s,%,m,m/s,m,m/s,m,counts,-,us,-,-,us\n"
      "# roles: time,input,output,output,ignore,ignore,ignore,ignore,ignore,ignore,ignore,"
      "ignore,ignore\ntime,duty,position,speed,estimated_position,estimated_speed,"
      "reference,encoder_counts,qp_iterations,solve_time,mode,status_flags,device_time\n",
      f);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  for (Eigen::Index k = 0; k < rows; ++k) {
    std::fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,0,%ld,0,1,2,0,%ld\n", 0.001 * k,
                 60 * g(rng), g(rng), g(rng), g(rng), g(rng), static_cast<long>(k),
                 static_cast<long>(100000 + 1000 * k));
  }
  std::fclose(f);
  return path;
}
void readRecording(benchmark::State& state, Eigen::Index rows) {
  const std::string path = recordingFile(rows);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    state.SkipWithError("cannot write the recording");
    return;
  }
  std::fseek(f, 0, SEEK_END);
  const long bytes = std::ftell(f);
  std::fclose(f);
  for (auto _ : state) {
    auto d = ident::readCsv(path);
    if (!d.ok()) state.SkipWithError(d.error().message.c_str());
    benchmark::DoNotOptimize(d);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * bytes);
}
void BM_ReadCsv20MB(benchmark::State& state) {
  readRecording(state, 150000);
}
BENCHMARK(BM_ReadCsv20MB)->Unit(benchmark::kMillisecond);
// About 200 MB: run alone under /usr/bin/time -v for the peak memory.
void BM_ReadCsv200MB(benchmark::State& state) {
  readRecording(state, 1500000);
}
BENCHMARK(BM_ReadCsv200MB)->Unit(benchmark::kMillisecond)->Iterations(1);

// Only generates the data: the baseline for the memory figures.
void BM_DataOnly1M(benchmark::State& state) {
  for (auto _ : state) {
    const Dataset d = paperData(1000000);
    benchmark::DoNotOptimize(d.y.data());
  }
}
BENCHMARK(BM_Subspace10k)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Subspace10kQr)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Subspace1M)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_Subspace1MQr)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_DataOnly1M)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
