#include "app/workflow/design_preview.hpp"

#include <algorithm>
#include <cmath>

#include "app/sim/rig_preview.hpp"
#include "core/mpc/closed_loop.hpp"
#include "core/protocol/core_config.hpp"

namespace motorlab::app::workflow {

namespace {

// STM32F407: 168 MHz, and about three cycles per single-precision multiply-add once the operand
// loads are counted (no cache in front of the SRAM).
constexpr double kMcuHz = 168e6;
constexpr double kCyclesPerMac = 3.0;

// Largest |u| and |Δu| per sample of a duty sequence.
void addPeaks(const std::vector<double>& u, QJsonObject& metrics) {
  double peak = 0, du = 0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    peak = std::max(peak, std::abs(u[k]));
    if (k > 0) du = std::max(du, std::abs(u[k] - u[k - 1]));
  }
  metrics["peak_duty_percent"] = peak;
  metrics["peak_du_percent"] = du;
}

bool cancelled(const std::atomic<bool>* cancel) {
  return cancel != nullptr && cancel->load();
}

}  // namespace

QJsonObject DesignPreview::metrics() const {
  QJsonObject m{{"loop", loop.toJson()}, {"model_step", step.model}, {"model_sine", sine.model}};
  if (!step.rig.isEmpty()) m["device_step"] = step.rig;
  if (!sine.rig.isEmpty()) m["device_sine"] = sine.rig;
  if (!rigError.isEmpty()) m["device_error"] = rigError;
  return m;
}

double stm32StepMicroseconds(const model::StateSpaceXd& d, const protocol::SetMpc& m,
                             int constraints, int sweeps) {
  const int nAug = d.nx() + d.ny();
  const double macs = static_cast<double>(m.np) * d.ny() * nAug +
                      static_cast<double>(m.nc) * m.np * d.ny() +
                      static_cast<double>(sweeps) * constraints * constraints +
                      static_cast<double>(constraints) * (m.nc + nAug);
  return macs * kCyclesPerMac / kMcuHz * 1e6;
}

QString settlingText(double seconds, double within) {
  if (seconds < 0) return QStringLiteral("> %1 s (not settled by the end)").arg(within);
  return QStringLiteral("%1 s").arg(seconds, 0, 'f', 2);
}

Step previewDesign(const model::StateSpaceXd& d, const protocol::SetMpc& m,
                   const protocol::SetEstimator& est, const PreviewOptions& options,
                   DesignPreview& out, const std::atomic<bool>* cancel) {
  out = DesignPreview{};
  out.mpc = m;
  out.estimator = est;
  if (Step s = designController(d, m, out.design); !s.ok()) return s;
  if (Step s = loopVerdict(d, m, out.loop); !s.ok()) return s;
  out.design.estimator = est;
  const bool preview = (m.flags & protocol::SetMpc::kFlagReferencePreview) != 0;
  const auto config = protocol::mpcConfigFrom<mpc::HostMpc::Config>(m, d.ny());
  struct Run {
    protocol::ReferenceKind kind;
    double amplitude, period, duration;
    PreviewTrace* trace;
  } runs[] = {{protocol::ReferenceKind::kStep, options.stepAmplitude, options.sinePeriod,
               options.stepSeconds, &out.step},
              {protocol::ReferenceKind::kSine, options.sineAmplitude, options.sinePeriod,
               options.sineSeconds, &out.sine}};
  for (const Run& r : runs) {
    if (cancelled(cancel)) return Step::fail(kInternal, QStringLiteral("cancelled"));
    protocol::SetReference ref;
    ref.kind = r.kind;
    ref.amplitude = static_cast<float>(r.amplitude);
    ref.period = static_cast<float>(r.period);
    signal::ReferenceSpec<double> spec;
    spec.kind = r.kind == protocol::ReferenceKind::kSine ? signal::ReferenceKind::kSine
                                                         : signal::ReferenceKind::kStep;
    spec.amplitude = r.amplitude;
    spec.period = r.period;
    mpc::ClosedLoopOptions opt;
    opt.duration = r.duration;
    opt.preview = preview;
    opt.input_offset = options.inputOffset;
    mpc::ClosedLoopTrace trace;
    if (const Status s = mpc::simulateClosedLoop(d, config, spec, opt, trace); !s.ok()) {
      return Step::fail(kUsage, QStringLiteral("model preview: %1").arg(QString::fromLatin1(s.message)));
    }
    PreviewTrace& p = *r.trace;
    p.t = trace.t;
    p.reference = trace.reference;
    p.position = trace.position;
    p.u = trace.u;
    // Scored as a run on the device is (app::workflow::simulateOnModel's scoring), with the
    // position limits too.
    std::vector<protocol::Telemetry> modelRun(trace.t.size());
    for (std::size_t k = 0; k < modelRun.size(); ++k) {
      modelRun[k].measuredPosition = static_cast<float>(trace.position[k]);
      modelRun[k].estimatedPosition = static_cast<float>(trace.position[k]);
      modelRun[k].reference = static_cast<float>(trace.reference[k]);
      modelRun[k].qpIterations = static_cast<std::uint16_t>(trace.solveIterations[k]);
    }
    p.model = trackingMetrics(modelRun, ref, d.ts);
    addPeaks(p.u, p.model);
    if (!options.onRig || !out.rigError.isEmpty()) continue;
    if (cancelled(cancel)) return Step::fail(kInternal, QStringLiteral("cancelled"));
    const RigPreview rig = previewOnRig(d, m, est, ref, r.duration);
    if (!rig.ok()) {
      out.rigError = rig.fault ? QStringLiteral("%1 (%2)").arg(
                                     rig.error, QString::fromLatin1(protocol::faultName(*rig.fault)))
                               : rig.error;
      continue;
    }
    for (const protocol::Telemetry& s : rig.samples) {
      p.encoder.push_back(s.measuredPosition);
      p.estimate.push_back(s.estimatedPosition);
      p.rigDuty.push_back(s.u);
    }
    p.rig = trackingMetrics(rig.samples, ref, d.ts);
    addPeaks(p.rigDuty, p.rig);
    out.qpSweepsMax = std::max(out.qpSweepsMax, p.rig["qp_iterations_max"].toInt());
    out.hostSolveUsMax = std::max(out.hostSolveUsMax, p.rig["solve_time_us_max"].toDouble());
  }
  out.stm32SolveUs = stm32StepMicroseconds(d, m, out.design.constraints, out.qpSweepsMax);
  return {};
}

}  // namespace motorlab::app::workflow
