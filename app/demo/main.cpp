// Headless closed-loop demonstration: the paper's model (Eq. 1) under the paper's MPC (Table 1)
// tracking a 2 m step and a 2 m sine, with and without reference preview. Prints the tracking
// metrics. The plant here is the linear model itself; the nonlinear rig comes with core/plant.
#include <cstdio>
#include <cstring>

#include "core/model/paper_model.hpp"
#include "core/mpc/closed_loop.hpp"
#include "core/signal/metrics.hpp"

namespace {

using motorlab::Status;
namespace mpc = motorlab::mpc;
namespace sig = motorlab::signal;

int fail(const char* what, const Status& s) {
  std::fprintf(stderr, "motorlab-demo: %s: %s (%s)\n", what, s.message, motorlab::errorCodeName(s.code));
  return 2;
}

double maxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  bool quiet = argc > 1 && std::strcmp(argv[1], "--quiet") == 0;
  const auto continuous = motorlab::model::paperModel<motorlab::model::StateSpaceXd>();
  motorlab::model::StateSpaceXd plant;
  if (const Status s = motorlab::model::c2dZoh(continuous, 0.02, plant); !s.ok()) return fail("c2d", s);

  mpc::HostMpc::Config config;  // Table 1: Np 30, Nc 4, R 0.1; weights position 1, speed 0
  std::printf("MotorLab closed-loop demo: paper model (Eq. 1), MPC Np=%d Nc=%d Ts=0.02 s R=%.2f, "
              "duty limits -100..100 %%\n\n", config.np, config.nc, config.inputWeight);

  sig::ReferenceSpec<double> step;
  step.kind = sig::ReferenceKind::kStep;
  step.amplitude = 2.0;
  mpc::ClosedLoopOptions opt;
  opt.duration = 15.0;
  mpc::ClosedLoopTrace trace;
  if (const Status s = mpc::simulateClosedLoop(plant, config, step, opt, trace); !s.ok()) return fail("step", s);
  const auto m = sig::stepMetrics(trace.position.data(), trace.position.size(), 0.02, 0.0, 2.0);
  std::printf("2 m step:  rise %.2f s  overshoot %.1f %%  settling (2 %%) %.2f s  final error %.2e m  "
              "peak |duty| %.1f %%  capped QP steps %d\n",
              m.riseTime, m.overshoot, m.settlingTime, m.finalError, maxAbs(trace.u), trace.cappedSteps);

  sig::ReferenceSpec<double> sine;
  sine.kind = sig::ReferenceKind::kSine;
  sine.amplitude = 2.0;
  sine.period = 10.0;
  opt.duration = 30.0;
  for (bool preview : {false, true}) {
    opt.preview = preview;
    if (const Status s = mpc::simulateClosedLoop(plant, config, sine, opt, trace); !s.ok()) return fail("sine", s);
    const std::size_t skip = 500;  // judge after the first period
    std::printf("2 m sine (10 s), preview %-3s: RMS error %.4f m  max error %.4f m  peak |duty| %.1f %%\n",
                preview ? "on" : "off",
                sig::rmsError(trace.position.data(), trace.reference.data(), trace.position.size(), skip),
                sig::maxAbsError(trace.position.data(), trace.reference.data(), trace.position.size(), skip),
                maxAbs(trace.u));
  }
  if (!quiet) std::printf("\n(The GUI and the nonlinear simulated rig arrive with later issues.)\n");
  return 0;
}
