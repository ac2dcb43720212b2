#include "app/link/qemu_link.hpp"

#include <QCoreApplication>
#include <QDir>
#include <QElapsedTimer>
#include <QFileInfo>
#include <QRegularExpression>
#include <QStandardPaths>

#include "app/link/serial_link.hpp"

#ifdef Q_OS_LINUX
#include <sys/prctl.h>

#include <csignal>
#endif

namespace motorlab::app {

namespace {
// Enough of QEMU's output to quote a fatal error and its register dump.
constexpr qsizetype kKeptOutput = 4096;
constexpr char kImageName[] = "motorlab-fw-qemu.elf";
}  // namespace

QemuLink::QemuLink(QObject* parent) : DeviceLink(parent) {
  qemu_.setProcessChannelMode(QProcess::MergedChannels);
#ifdef Q_OS_LINUX
  // QEMU must not outlive its host (a killed motorlab-cli): the kernel stops it with us.
  qemu_.setChildProcessModifier([] { ::prctl(PR_SET_PDEATHSIG, SIGTERM); });
#endif
  connect(&qemu_, &QProcess::readyRead, this, [this] {
    output_ += QString::fromLocal8Bit(qemu_.readAll());
    if (output_.size() > kKeptOutput) output_ = output_.right(kKeptOutput);
  });
  connect(&qemu_, &QProcess::finished, this, &QemuLink::onQemuFinished);
  connect(&port_, &QSerialPort::readyRead, this, [this] { bytesArrived(port_.readAll()); });
  connect(&port_, &QSerialPort::errorOccurred, this, [this](QSerialPort::SerialPortError e) {
    if (e == QSerialPort::NoError || closing_) return;
    const QString message = QStringLiteral("%1: %2").arg(pty_, port_.errorString());
    // A port error usually means QEMU is ending: give its exit a moment to be seen, so the loss
    // is reported with QEMU's own words (onQemuFinished) rather than the pty's.
    if (qemu_.state() != QProcess::NotRunning) qemu_.waitForFinished(500);
    if (qemu_.state() == QProcess::NotRunning) return;
    if (SerialLink::isPortGone(e)) {
      if (port_.isOpen()) port_.close();
      transportFailed(message);
    } else {
      setError(message);
    }
  });
}

QemuLink::~QemuLink() {
  close();
  stopQemu();  // also when open() failed half-way
}

QString QemuLink::defaultImagePath() {
  const QString env = qEnvironmentVariable("MOTORLAB_QEMU_IMAGE");
  if (!env.isEmpty()) return env;
  const QString built = QStringLiteral(MOTORLAB_QEMU_IMAGE_BUILD);
  if (QFileInfo::exists(built)) return built;
  // An installed motorlab-cli or motorlab: PREFIX/bin next to PREFIX/share/motorlab/firmware.
  if (QCoreApplication::instance() != nullptr) {
    const QString installed =
        QDir(QCoreApplication::applicationDirPath())
            .filePath(QStringLiteral("../share/motorlab/firmware/") + QLatin1String(kImageName));
    if (QFileInfo::exists(installed)) return QDir::cleanPath(installed);
  }
  return built;
}

QString QemuLink::resolvedImagePath() const {
  return imagePath_.isEmpty() ? defaultImagePath() : imagePath_;
}

QString QemuLink::description() const {
  const QString image = QFileInfo(image_.isEmpty() ? resolvedImagePath() : image_).fileName();
  if (pty_.isEmpty()) return QStringLiteral("QEMU netduinoplus2 running %1").arg(image);
  const QString exited =
      qemu_.state() == QProcess::NotRunning ? QStringLiteral(", exited") : QString();
  return QStringLiteral("QEMU netduinoplus2 running %1 on %2%3").arg(image, pty_, exited);
}

QString QemuLink::quotedOutput() const {
  const QString text = output_.trimmed();
  return text.isEmpty() ? QStringLiteral("(no output)") : QStringLiteral("\"%1\"").arg(text);
}

bool QemuLink::openTransport(QString& error) {
  const QString qemu = QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm"));
  if (qemu.isEmpty()) {
    error =
        QStringLiteral("qemu-system-arm not found on PATH (Debian: apt install qemu-system-arm)");
    return false;
  }
  image_ = resolvedImagePath();
  if (!QFileInfo(image_).isFile()) {
    error = QStringLiteral(
                "QEMU firmware image %1 not found (build it: cmake --preset firmware && "
                "cmake --build --preset firmware, or set MOTORLAB_QEMU_IMAGE)")
                .arg(image_);
    return false;
  }
  stopQemu();
  output_.clear();
  pty_.clear();
  closing_ = true;  // until the port is open, failures are open()'s error, not a lost link
  // netduinoplus2 wires -serial N to USART(N+1): USART1 is unused, USART2 is the firmware's link.
  QStringList args{"-M",   "netduinoplus2", "-nographic", "-monitor", "none", "-kernel",
                   image_, "-serial",       "null",       "-serial",  "pty"};
  args += extraArgs_;
  qemu_.start(qemu, args);
  if (!qemu_.waitForStarted(5000)) {
    error = QStringLiteral("cannot start %1: %2").arg(qemu, qemu_.errorString());
    return false;
  }
  const QRegularExpression redirected(QStringLiteral("char device redirected to (/dev/\\S+)"));
  QElapsedTimer waited;
  waited.start();
  while (pty_.isEmpty() && waited.elapsed() < bootTimeoutMs_ &&
         qemu_.state() == QProcess::Running) {
    qemu_.waitForReadyRead(200);  // the readyRead handler appends to output_
    if (const auto m = redirected.match(output_); m.hasMatch()) pty_ = m.captured(1);
  }
  if (pty_.isEmpty()) {
    const bool exited = qemu_.state() == QProcess::NotRunning;
    output_ += QString::fromLocal8Bit(qemu_.readAll());
    error = exited ? QStringLiteral("QEMU exited (code %1) before opening its serial port: %2")
                         .arg(qemu_.exitCode())
                         .arg(quotedOutput())
                   : QStringLiteral("QEMU printed no serial port within %1 ms: %2")
                         .arg(bootTimeoutMs_)
                         .arg(quotedOutput());
    stopQemu();
    return false;
  }
  // A pty ignores the baud rate; the rest is every serial link's.
  if (QString why; !SerialLink::openPort(port_, pty_, SerialLink::kDefaultBaud, why)) {
    error = QStringLiteral("QEMU's serial port: %1").arg(why);
    stopQemu();
    return false;
  }
  if (qemu_.state() != QProcess::Running) {  // it died while the port opened
    error = QStringLiteral("QEMU exited (code %1) right after start: %2")
                .arg(qemu_.exitCode())
                .arg(quotedOutput());
    port_.close();
    return false;
  }
  closing_ = false;
  return true;
}

void QemuLink::closeTransport() {
  closing_ = true;
  if (port_.isOpen()) port_.close();
  stopQemu();
}

bool QemuLink::writeTransport(const QByteArray& bytes) {
  if (!port_.isOpen() || qemu_.state() != QProcess::Running) return false;
  return port_.write(bytes) == bytes.size();
}

void QemuLink::stopQemu() {
  if (qemu_.state() == QProcess::NotRunning) return;
  closing_ = true;
  qemu_.terminate();
  if (!qemu_.waitForFinished(3000)) {
    qemu_.kill();
    qemu_.waitForFinished(1000);
  }
}

void QemuLink::onQemuFinished(int code, QProcess::ExitStatus status) {
  if (closing_) return;
  output_ += QString::fromLocal8Bit(qemu_.readAll());
  if (port_.isOpen()) port_.close();
  const QString how = status == QProcess::CrashExit ? QStringLiteral("crashed")
                                                    : QStringLiteral("exited (code %1)").arg(code);
  transportFailed(QStringLiteral("QEMU %1; the firmware is gone: %2").arg(how, quotedOutput()));
}

}  // namespace motorlab::app
