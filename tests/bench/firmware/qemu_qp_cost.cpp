// The control step's cost on the Cortex-M4 code, measured in QEMU (BENCHMARKS.md "Firmware"):
// the QP's cost per Hildreth iteration at the device's largest problem, what SET_MPC.maxIterations
// may be capped at (core/protocol/core_config.hpp kDeviceMaxIterations), and the worst control
// step with each estimator.
//
//   qemu_qp_cost IMAGE [CAP...]        (default caps: 5 20 40)
//   qemu_qp_cost --estimators IMAGE
//
// Every run boots IMAGE under qemu-system-arm -M netduinoplus2 -icount shift=0 (the virtual clock
// advances 1 ns per guest instruction, so the firmware's solveTimeUs x 1000 is the control step's
// instruction count to +-1000; shift=7, 128 ns, would stretch the capped steps past the 20 ms
// period and the device would stop on its overrun guard).
//
// Caps: a 6-state model (the rig's 3 states and 3 more) and the largest MPC the device takes
// (Np 50, Nc 6, duty, rate and output bounds at 4 horizon steps: 40 constraint rows) whose output
// bounds cannot be met, so Hildreth runs to the cap at every step, on a 2 m step for 2 s. Prints
// the worst step per cap and the line through them: instructions = base + perIteration x
// iterations.
//
// Estimators: sensorless, kalman, friction and current (DESIGN.md's rig: dead band 2 %, Coulomb
// levels ±2.48 %, R 0.6 ohm, L 1.5 mH, Ke 3.877 V s/m), each on the rig's 3-state model and on
// the 6-state one, with the Table 1 MPC (Np 30, Nc 4, R 0.1) under u in ±20 %, du in ±2 %/sample
// (so the QP works), a 2 m step for 8 s (current: after its calibration at rest). Prints each
// run's mean and worst step in instructions and in µs at 168 MHz and 1 CPI.
#include <QCoreApplication>
#include <QElapsedTimer>
#include <QProcess>
#include <QRegularExpression>
#include <QStandardPaths>
#include <QTimer>
#include <algorithm>
#include <cstdio>
#include <vector>

#include "app/link/serial_link.hpp"
#include "core/protocol/estimator_names.hpp"
#include "firmware/rig_model.hpp"

namespace proto = motorlab::protocol;

namespace {

bool waitFor(const std::function<bool()>& done, int timeoutMs) {
  QElapsedTimer clock;
  clock.start();
  while (!done() && clock.elapsed() < timeoutMs) {
    QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  }
  return done();
}

// The rig's linear model with three more stable, weakly coupled states: the device's nx = 6.
proto::SetModel sixStateModel() {
  const motorlab::model::StateSpaceXd rig = motorlab::test::rigLinearModel();
  motorlab::model::StateSpaceXd d;
  d.ts = rig.ts;
  d.A = Eigen::MatrixXd::Zero(6, 6);
  d.A.topLeftCorner(3, 3) = rig.A;
  d.A.bottomRightCorner(3, 3) = Eigen::Vector3d(0.9, 0.8, 0.7).asDiagonal();
  d.B = Eigen::MatrixXd::Zero(6, 1);
  d.B.topRows(3) = rig.B;
  d.B.bottomRows(3).setConstant(0.01);
  d.C = Eigen::MatrixXd::Zero(2, 6);
  d.C.leftCols(3) = rig.C;
  d.C.rightCols(3).setConstant(1e-3);
  d.D = Eigen::MatrixXd::Zero(2, 1);
  return proto::setModelFrom(d);
}

// A booted image behind a SerialLink, its telemetry collected.
class QemuRun {
 public:
  ~QemuRun() {
    link_.close();
    qemu_.terminate();
    qemu_.waitForFinished(3000);
  }

  bool boot(const QString& image) {
    qemu_.setProcessChannelMode(QProcess::MergedChannels);
    qemu_.start(QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")),
                {"-M", "netduinoplus2", "-nographic", "-monitor", "none", "-kernel", image,
                 "-serial", "null", "-serial", "pty", "-icount", "shift=0"});
    if (!qemu_.waitForStarted(5000)) return false;
    QString output, pty;
    const QRegularExpression redirected(
        QStringLiteral("char device redirected to (/dev/pts/\\d+)"));
    waitFor(
        [&] {
          output += QString::fromLocal8Bit(qemu_.readAll());
          if (const auto m = redirected.match(output); m.hasMatch()) pty = m.captured(1);
          return !pty.isEmpty();
        },
        10000);
    if (pty.isEmpty()) return false;
    link_.setPortName(pty);
    link_.setAutoReconnect(false);
    QObject::connect(&link_, &motorlab::app::DeviceLink::telemetryReceived,
                     [this](const proto::Telemetry& t) { samples.push_back(t); });
    QObject::connect(&link_, &motorlab::app::DeviceLink::faultReceived, [](const proto::Fault& f) {
      std::fprintf(stderr, "qemu_qp_cost: FAULT %s\n", proto::faultName(f.code));
    });
    QObject::connect(&link_, &motorlab::app::DeviceLink::nackReceived, [](const proto::Nack& n) {
      std::fprintf(stderr, "qemu_qp_cost: the device refused %s: %s\n",
                   proto::messageTypeName(n.type), qPrintable(motorlab::app::nackReason(n)));
    });
    return link_.open() && waitFor([&] { return link_.hasDeviceInfo() || !samples.empty(); }, 8000);
  }

  template <typename M>
  bool send(const M& m) {
    if (link_.send(m) >= 0) return true;
    std::fprintf(stderr, "qemu_qp_cost: %s\n", qPrintable(link_.errorString()));
    return false;
  }

  // Waits for n closed-loop samples past the calibration (or the timeout).
  void runClosedLoop(long n, int timeoutMs) {
    waitFor([&] { return closedLoop().size() >= static_cast<std::size_t>(n); }, timeoutMs);
  }
  std::vector<proto::Telemetry> closedLoop() const {
    std::vector<proto::Telemetry> out;
    for (const auto& t : samples) {
      if (t.mode == proto::Mode::kClosedLoop && (t.statusFlags & proto::flags::kCalibrating) == 0)
        out.push_back(t);
    }
    return out;
  }

  std::vector<proto::Telemetry> samples;

 private:
  QProcess qemu_;
  motorlab::app::SerialLink link_;
};

struct Measured {
  int cap = 0;
  int steps = 0;       // steps at the cap
  double worstUs = 0;  // solveTimeUs of the worst of them
};

bool measure(const QString& image, int cap, Measured& out) {
  QemuRun run;
  if (!run.boot(image)) return false;
  proto::SetMpc mpc;
  mpc.np = 50;
  mpc.nc = 6;
  mpc.uMin = -5.0f;
  mpc.uMax = 5.0f;
  mpc.duMin = -1.0f;
  mpc.duMax = 1.0f;
  mpc.flags = proto::SetMpc::kFlagOutputBounds;
  mpc.yMin = {1.95f, -0.01f};  // the position at 2 m from the first horizon step on: infeasible
  mpc.yMax = {2.05f, 0.01f};
  mpc.maxIterations = static_cast<std::uint16_t>(cap);
  mpc.tolerance = 1e-30f;
  if (!run.send(sixStateModel()) || !run.send(mpc) || !run.send(proto::SetReference{}) ||
      !run.send(proto::SetMode{proto::Mode::kClosedLoop, 0.0f})) {
    return false;
  }
  run.runClosedLoop(100, 60000);
  out.cap = cap;
  for (const auto& t : run.closedLoop()) {
    if (t.qpIterations != cap) continue;
    ++out.steps;
    out.worstUs = std::max(out.worstUs, static_cast<double>(t.solveTimeUs));
  }
  return out.steps > 0;
}

// The SET_ESTIMATOR of each kind for DESIGN.md's rig.
proto::SetEstimator rigEstimator(proto::EstimatorKind kind) {
  proto::SetEstimator m;
  m.kind = kind;
  m.deadBand = 2.0f;
  m.frictionPositive = 100.0f * 0.6f * (0.5f / 0.504f) / 24.0f;  // tauC / Kt at rest: 2.48 %
  m.frictionNegative = -m.frictionPositive;
  m.resistance = 0.6f;
  m.inductance = 1.5e-3f;
  m.backEmf = 0.504f / 0.13f;
  return m;
}

struct StepCost {
  int steps = 0;
  double meanUs = 0, worstUs = 0;
  int maxIterations = 0;
};

bool measureEstimator(const QString& image, const proto::SetModel& model, proto::EstimatorKind kind,
                      StepCost& out) {
  QemuRun run;
  if (!run.boot(image)) return false;
  proto::SetMpc mpc;  // Table 1, the QP at work
  mpc.uMin = -20.0f;
  mpc.uMax = 20.0f;
  mpc.duMin = -2.0f;
  mpc.duMax = 2.0f;
  if (!run.send(model) || !run.send(mpc) || !run.send(rigEstimator(kind)) ||
      !run.send(proto::SetReference{}) ||
      !run.send(proto::SetMode{proto::Mode::kClosedLoop, 0.0f})) {
    return false;
  }
  run.runClosedLoop(400, 120000);
  const std::vector<proto::Telemetry> steps = run.closedLoop();
  for (const auto& t : steps) {
    out.meanUs += t.solveTimeUs;
    out.worstUs = std::max(out.worstUs, static_cast<double>(t.solveTimeUs));
    out.maxIterations = std::max(out.maxIterations, static_cast<int>(t.qpIterations));
  }
  out.steps = static_cast<int>(steps.size());
  if (out.steps > 0) out.meanUs /= out.steps;
  return out.steps >= 400;
}

int estimators(const QString& image) {
  const struct {
    const char* name;
    proto::SetModel model;
  } models[] = {{"rig (nx 3)", motorlab::test::toSetModel(motorlab::test::rigLinearModel())},
                {"6 states", sixStateModel()}};
  std::printf(
      "| estimator | model | steps | QP sweeps max | instructions mean / worst | "
      "µs at 168 MHz, 1 CPI, worst |\n| --- | --- | --- | --- | --- | --- |\n");
  int failures = 0;
  for (const auto& m : models) {
    for (unsigned k = 0; k < static_cast<unsigned>(proto::EstimatorKind::kCount); ++k) {
      const auto kind = static_cast<proto::EstimatorKind>(k);
      StepCost c;
      if (!measureEstimator(image, m.model, kind, c)) {
        std::fprintf(stderr, "qemu_qp_cost: %s on %s: only %d closed-loop steps\n",
                     proto::estimatorName(kind), m.name, c.steps);
        ++failures;
        continue;
      }
      std::printf("| %s | %s | %d | %d | %.0f / %.0f | %.1f |\n", proto::estimatorName(kind),
                  m.name, c.steps, c.maxIterations, c.meanUs * 1000.0, c.worstUs * 1000.0,
                  c.worstUs * 1000.0 / 168.0);
      std::fflush(stdout);
    }
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  QCoreApplication app(argc, argv);
  const QStringList args = app.arguments();
  if (args.size() < 2 || (args[1] == QStringLiteral("--estimators") && args.size() != 3)) {
    std::fprintf(stderr, "usage: qemu_qp_cost IMAGE [CAP...] | qemu_qp_cost --estimators IMAGE\n");
    return 64;
  }
  if (args[1] == QStringLiteral("--estimators")) return estimators(args[2]);
  std::vector<int> caps;
  for (int i = 2; i < args.size(); ++i) caps.push_back(args[i].toInt());
  if (caps.empty()) caps = {5, 20, 40};
  std::vector<Measured> results;
  for (int cap : caps) {
    Measured m;
    if (!measure(args[1], cap, m)) {
      std::fprintf(stderr, "qemu_qp_cost: cap %d: no step at the cap was measured\n", cap);
      return 1;
    }
    const double instructions = m.worstUs * 1000.0;
    std::printf("cap %3d: %3d steps at the cap, worst solveTimeUs %6.0f -> %8.0f instructions\n",
                cap, m.steps, m.worstUs, instructions);
    results.push_back(m);
  }
  if (results.size() >= 2) {
    const Measured& a = results.front();
    const Measured& b = results.back();
    const double ia = a.worstUs * 1000.0, ib = b.worstUs * 1000.0;
    const double perIteration = (ib - ia) / (b.cap - a.cap);
    std::printf("per iteration %.0f instructions, base %.0f instructions\n", perIteration,
                ia - perIteration * a.cap);
  }
  return 0;
}
