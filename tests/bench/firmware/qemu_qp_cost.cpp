// The QP's cost per Hildreth iteration on the Cortex-M4 code, at the device's largest problem,
// measured in QEMU: what SET_MPC.maxIterations may be capped at (core/protocol/core_config.hpp
// kDeviceMaxIterations, BENCHMARKS.md "Firmware").
//
//   qemu_qp_cost IMAGE [CAP...]        (default caps: 5 20 40)
//
// For each cap, boots IMAGE under qemu-system-arm -M netduinoplus2 -icount shift=0 (the virtual
// clock advances 1 ns per guest instruction, so the firmware's solveTimeUs x 1000 is the control
// step's instruction count to +-1000; shift=7, 128 ns, would stretch these steps past the 20 ms
// period and the device would stop on its overrun guard), loads a 6-state model (the rig's 3 states
// and 3 more) and the largest MPC the device takes (Np 50, Nc 6, duty, rate and output bounds at 4
// horizon steps: 40 constraint rows) whose output bounds cannot be met, so Hildreth runs to the cap
// at every step, and runs a 2 m step for 2 s. Prints the worst step per cap and the line through
// them: instructions = base + perIteration x iterations.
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

struct Measured {
  int cap = 0;
  int steps = 0;       // steps at the cap
  double worstUs = 0;  // solveTimeUs of the worst of them
};

bool measure(const QString& image, int cap, Measured& out) {
  QProcess qemu;
  qemu.setProcessChannelMode(QProcess::MergedChannels);
  qemu.start(QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")),
             {"-M", "netduinoplus2", "-nographic", "-monitor", "none", "-kernel", image, "-serial",
              "null", "-serial", "pty", "-icount", "shift=0"});
  if (!qemu.waitForStarted(5000)) return false;
  QString output, pty;
  const QRegularExpression redirected(QStringLiteral("char device redirected to (/dev/pts/\\d+)"));
  waitFor(
      [&] {
        output += QString::fromLocal8Bit(qemu.readAll());
        if (const auto m = redirected.match(output); m.hasMatch()) pty = m.captured(1);
        return !pty.isEmpty();
      },
      10000);
  if (pty.isEmpty()) return false;
  motorlab::app::SerialLink link;
  link.setPortName(pty);
  link.setAutoReconnect(false);
  std::vector<proto::Telemetry> samples;
  QObject::connect(&link, &motorlab::app::DeviceLink::telemetryReceived,
                   [&](const proto::Telemetry& t) { samples.push_back(t); });
  QObject::connect(&link, &motorlab::app::DeviceLink::faultReceived, [&](const proto::Fault& f) {
    std::fprintf(stderr, "qemu_qp_cost: FAULT %s\n", proto::faultName(f.code));
  });
  QObject::connect(&link, &motorlab::app::DeviceLink::nackReceived, [&](const proto::Nack& n) {
    std::fprintf(stderr, "qemu_qp_cost: the device refused %s: %s\n",
                 proto::messageTypeName(n.type), qPrintable(motorlab::app::nackReason(n)));
  });
  if (!link.open() || !waitFor([&] { return link.hasDeviceInfo() || !samples.empty(); }, 8000)) {
    return false;
  }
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
  if (link.send(sixStateModel()) < 0 || link.send(mpc) < 0 ||
      link.send(proto::SetReference{}) < 0 ||
      link.send(proto::SetMode{proto::Mode::kClosedLoop, 0.0f}) < 0) {
    std::fprintf(stderr, "qemu_qp_cost: %s\n", qPrintable(link.errorString()));
    return false;
  }
  waitFor(
      [&] {
        return std::count_if(samples.begin(), samples.end(), [](const auto& t) {
                 return t.mode == proto::Mode::kClosedLoop;
               }) >= 100;
      },
      60000);
  out.cap = cap;
  for (const auto& t : samples) {
    if (t.mode != proto::Mode::kClosedLoop || t.qpIterations != cap) continue;
    ++out.steps;
    out.worstUs = std::max(out.worstUs, static_cast<double>(t.solveTimeUs));
  }
  link.close();
  qemu.terminate();
  qemu.waitForFinished(3000);
  return out.steps > 0;
}

}  // namespace

int main(int argc, char** argv) {
  QCoreApplication app(argc, argv);
  const QStringList args = app.arguments();
  if (args.size() < 2) {
    std::fprintf(stderr, "usage: qemu_qp_cost IMAGE [CAP...]\n");
    return 64;
  }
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
