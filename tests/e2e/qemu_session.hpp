// What the firmware-in-the-loop tests share: boot an image in qemu-system-arm -M netduinoplus2
// with its USART2 on a pseudo-terminal (the second -serial), and measure the link-loss stop
// over that link. QEMU runs in real time; the tests run RUN_SERIAL so its clock is not starved.
#pragma once

#include <QElapsedTimer>
#include <QFileInfo>
#include <QObject>
#include <QProcess>
#include <QRegularExpression>
#include <QStandardPaths>
#include <QString>
#include <QTest>
#include <algorithm>
#include <limits>
#include <vector>

#include "app/link/serial_link.hpp"

namespace motorlab::test {

class QemuSession {
 public:
  ~QemuSession() { stop(); }

  // Why the image cannot run here (qemu-system-arm or the image missing), or empty.
  static QString unavailable(const QString& image) {
    if (QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")).isEmpty()) {
      return QStringLiteral("qemu-system-arm not found on PATH (Debian: qemu-system-arm)");
    }
    if (!QFileInfo::exists(image)) {
      return QStringLiteral(
                 "image %1 not built (cmake --preset firmware && cmake --build --preset "
                 "firmware)")
          .arg(image);
    }
    return {};
  }

  // Boots the image; the pty path, or empty with output() saying why.
  QString boot(const QString& image) {
    // netduinoplus2 wires -serial N to USART(N+1): the first is USART1 (unused), the second
    // USART2, the firmware's link.
    QStringList args{"-M",  "netduinoplus2", "-nographic", "-monitor", "none", "-kernel",
                     image, "-serial",       "null",       "-serial",  "pty"};
    // E.g. "-icount shift=7" to measure the control step in instructions (BENCHMARKS.md).
    args += QProcess::splitCommand(qEnvironmentVariable("MOTORLAB_QEMU_ARGS"));
    qemu_.setProgram(QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")));
    qemu_.setArguments(args);
    qemu_.setProcessChannelMode(QProcess::MergedChannels);
    qemu_.start();
    if (!qemu_.waitForStarted(5000)) {
      output_ = qemu_.errorString();
      return {};
    }
    const QRegularExpression redirected(
        QStringLiteral("char device redirected to (/dev/pts/\\d+)"));
    QElapsedTimer waited;
    waited.start();
    while (waited.elapsed() < 10000) {
      if (!qemu_.waitForReadyRead(1000) && qemu_.state() != QProcess::Running) break;
      output_ += QString::fromLocal8Bit(qemu_.readAll());
      if (const auto m = redirected.match(output_); m.hasMatch()) return m.captured(1);
    }
    return {};
  }
  QString output() const { return output_; }

  void stop() {
    if (qemu_.state() == QProcess::NotRunning) return;
    qemu_.terminate();
    if (!qemu_.waitForFinished(3000)) qemu_.kill();
    qemu_.waitForFinished(1000);
  }

 private:
  QProcess qemu_;
  QString output_;
};

// Waits for the first HELLO_ACK. QEMU's pty backend notices a newly opened client by polling
// (about once a second) and drops guest output until then, so the answer to the HELLO sent at
// open may be lost: telemetry arriving proves the path is up, then GET_INFO asks again.
inline bool waitForHello(app::SerialLink& link, const std::vector<protocol::Telemetry>& samples) {
  if (!QTest::qWaitFor([&] { return link.hasDeviceInfo() || !samples.empty(); }, 5000)) {
    return false;
  }
  if (!link.hasDeviceInfo() && link.send(protocol::GetInfo{}) < 0) return false;
  return QTest::qWaitFor([&] { return link.hasDeviceInfo(); }, 3000);
}

struct LinkLossStop {
  qint64 stopMs = -1;      // last frame written -> u = 0 on the device (on the host's clock)
  qint64 receivedMs = -1;  // last frame written -> the u = 0 sample received here
  protocol::Fault fault;   // the device's FAULT
};

// The link-loss stop: the heartbeats stop (the port stays open) and one last frame leaves. The
// device's clock is mapped onto the host's from the telemetry of the second before (each
// sample's arrival minus its device time, the smallest of them: the mapping carries the
// shortest delivery, so it errs late, never early), which puts the device's own time of its
// first u = 0 sample on the host's clock: stopMs counts the line's latency towards the device
// but not the report's way back, which receivedMs adds. -1: no stop within 2 s.
inline LinkLossStop linkLossStop(app::SerialLink& link) {
  LinkLossStop out;
  QElapsedTimer clock;
  clock.start();
  qint64 offsetUs = std::numeric_limits<qint64>::max();  // host µs - device µs
  qint64 stopDeviceUs = -1;
  bool faulted = false;
  const auto onTelemetry = QObject::connect(
      &link, &app::DeviceLink::telemetryReceived, &link, [&](const protocol::Telemetry& t) {
        const qint64 deviceUs = static_cast<qint64>(t.timeUs);
        if (stopDeviceUs >= 0) return;
        if (out.receivedMs == -2 && t.mode == protocol::Mode::kIdle && t.u == 0.0f) {
          stopDeviceUs = deviceUs;
          out.receivedMs = clock.elapsed();
          return;
        }
        offsetUs = std::min(offsetUs, clock.nsecsElapsed() / 1000 - deviceUs);
      });
  const auto onFault = QObject::connect(&link, &app::DeviceLink::faultReceived, &link,
                                        [&](const protocol::Fault& f) {
                                          out.fault = f;
                                          faulted = true;
                                        });
  QTest::qWait(1000);  // the mapping, from the telemetry of this second
  link.setTiming(3600000, 7200000);  // no more heartbeats, and the host never calls it lost
  out.receivedMs = -2;               // from here the first u = 0 sample is the stop
  const qint64 sentUs = clock.nsecsElapsed() / 1000;
  const bool stopped = link.send(protocol::Heartbeat{}) >= 0 &&
                       QTest::qWaitFor([&] { return stopDeviceUs >= 0 && faulted; }, 2000);
  QObject::disconnect(onTelemetry);
  QObject::disconnect(onFault);
  link.setTiming(100, 1000);
  if (!stopped) return LinkLossStop{};
  out.receivedMs -= sentUs / 1000;
  out.stopMs = (stopDeviceUs + offsetUs - sentUs) / 1000;
  return out;
}

}  // namespace motorlab::test
