// Control-core costs on the host: MPC step (unconstrained optimum; constraints active), setup
// (a live retune), estimator steps and c2d. Budget: constrained step <= 2 us median.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "core/estimate/kalman.hpp"
#include "core/estimate/sensorless.hpp"
#include "core/model/paper_model.hpp"
#include "core/mpc/mpc.hpp"

namespace mpc = motorlab::mpc;
namespace model = motorlab::model;
using Mpc = mpc::HostMpc;

namespace {

Mpc::Model discretePaper() {
  Mpc::Model d;
  if (!model::c2dZoh(model::paperModel<Mpc::Model>(), 0.02, d).ok()) std::abort();
  return d;
}

Mpc::Config constrainedConfig() {
  Mpc::Config c;  // Table 1, duty -100..100 %
  c.duMin = Mpc::InputVector::Constant(1, -10.0);
  c.duMax = Mpc::InputVector::Constant(1, 10.0);
  return c;
}

// States met during a 2 m step, with the input that preceded each one, split by whether the QP
// had constraints to handle there.
struct Recorded {
  std::vector<Mpc::StateVector> dx;
  std::vector<Mpc::OutputVector> y;
  std::vector<double> uPrev;
  std::vector<double> reference;
};

Recorded record(bool active) {
  auto c = std::make_unique<Mpc>();
  const Mpc::Model m = discretePaper();
  if (!c->setup(m, constrainedConfig()).ok()) std::abort();
  motorlab::estimate::SensorlessEstimator<double, 8, 1, 2> est;
  if (!est.setup(m).ok()) std::abort();
  Recorded rec;
  Mpc::OutputVector r(2);
  Mpc::Result res;
  for (int k = 0; k < 1500; ++k) {
    r << ((k / 250) % 2 == 0 ? 2.0 : -2.0), 0.0;
    const double before = c->lastInput()[0];
    const Mpc::StateVector dx = est.delta();
    const Mpc::OutputVector y = est.output();
    if (!c->step(dx, y, r, res).ok()) std::abort();
    if ((res.status != mpc::SolveStatus::kUnconstrainedOptimal) == active) {
      rec.dx.push_back(dx);
      rec.y.push_back(y);
      rec.uPrev.push_back(before);
      rec.reference.push_back(r[0]);
    }
    if (!est.propagate(res.u).ok()) std::abort();
  }
  return rec;
}

void runRecorded(benchmark::State& state, bool active) {
  const Recorded rec = record(active);
  auto c = std::make_unique<Mpc>();
  if (rec.dx.empty() || !c->setup(discretePaper(), constrainedConfig()).ok()) {
    state.SkipWithError("no recorded states");
    return;
  }
  Mpc::OutputVector r(2);
  r << 2.0, 0.0;
  Mpc::Result res;
  std::size_t i = 0;
  long iterations = 0;
  for (auto _ : state) {
    c->setLastInput(Mpc::InputVector::Constant(1, rec.uPrev[i]));
    r[0] = rec.reference[i];
    benchmark::DoNotOptimize(c->step(rec.dx[i], rec.y[i], r, res));
    iterations += res.iterations;
    i = (i + 1) % rec.dx.size();
  }
  state.counters["states"] = static_cast<double>(rec.dx.size());
  state.counters["qp_sweeps"] = benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
}

void BM_MpcStepUnconstrainedOptimum(benchmark::State& s) { runRecorded(s, false); }
void BM_MpcStepConstraintsActive(benchmark::State& s) { runRecorded(s, true); }

void BM_MpcSetupRetune(benchmark::State& state) {
  auto c = std::make_unique<Mpc>();
  const Mpc::Model m = discretePaper();
  Mpc::Config cfg = constrainedConfig();
  double r = 0.1;
  for (auto _ : state) {
    cfg.inputWeight = r;
    r = r == 0.1 ? 0.2 : 0.1;
    benchmark::DoNotOptimize(c->setup(m, cfg));
  }
}

void BM_MpcStepDeviceFloat(benchmark::State& state) {
  // The device configuration compiled for the host, for a rough relative figure.
  auto c = std::make_unique<mpc::DeviceMpc>();
  mpc::DeviceMpc::Model m;
  if (!model::c2dZoh(model::paperModel<mpc::DeviceMpc::Model>(), 0.02f, m).ok()) std::abort();
  mpc::DeviceMpc::Config cfg;
  cfg.duMin = mpc::DeviceMpc::InputVector::Constant(1, -10.0f);
  cfg.duMax = mpc::DeviceMpc::InputVector::Constant(1, 10.0f);
  if (!c->setup(m, cfg).ok()) std::abort();
  motorlab::estimate::SensorlessEstimator<float, 6, 1, 2> est;
  if (!est.setup(m).ok()) std::abort();
  mpc::DeviceMpc::OutputVector r(2);
  mpc::DeviceMpc::Result res;
  int k = 0;
  for (auto _ : state) {
    r << ((k++ / 250) % 2 == 0 ? 2.0f : -2.0f), 0.0f;
    benchmark::DoNotOptimize(c->step(est.delta(), est.output(), r, res));
    benchmark::DoNotOptimize(est.propagate(res.u));
  }
}

void BM_SensorlessEstimatorStep(benchmark::State& state) {
  motorlab::estimate::SensorlessEstimator<double, 8, 1, 2> est;
  if (!est.setup(discretePaper()).ok()) std::abort();
  Mpc::InputVector u = Mpc::InputVector::Constant(1, 10.0);
  for (auto _ : state) {
    u[0] = -u[0];
    benchmark::DoNotOptimize(est.propagate(u));
  }
}

void BM_KalmanEstimatorStep(benchmark::State& state) {
  motorlab::estimate::KalmanEstimator<double, 8, 1, 2> kf;
  if (!kf.setup(discretePaper(), {}).ok()) std::abort();
  Mpc::InputVector u = Mpc::InputVector::Constant(1, 10.0);
  Mpc::OutputVector meas = Mpc::OutputVector::Constant(1, 0.1);
  for (auto _ : state) {
    u[0] = -u[0];
    benchmark::DoNotOptimize(kf.correct(meas));
    benchmark::DoNotOptimize(kf.propagate(u));
  }
}

void BM_C2dPaperModel(benchmark::State& state) {
  const auto c = model::paperModel<model::StateSpace<double, 8, 1, 2>>();
  model::StateSpace<double, 8, 1, 2> d;
  for (auto _ : state) benchmark::DoNotOptimize(model::c2dZoh(c, 0.02, d));
}

}  // namespace

BENCHMARK(BM_MpcStepUnconstrainedOptimum)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_MpcStepConstraintsActive)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_MpcStepDeviceFloat)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_MpcSetupRetune)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_SensorlessEstimatorStep)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_KalmanEstimatorStep)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_C2dPaperModel)->Repetitions(5)->ReportAggregatesOnly(true);
