// QemuLink: the firmware image running in qemu-system-arm -M netduinoplus2, behind a DeviceLink.
// open() starts QEMU with the image's host link (USART2) on a pseudo-terminal, reads the pty's
// path from QEMU's "char device redirected to /dev/pts/N" line and opens it as a serial port
// (the same port settings SerialLink uses); close() kills QEMU. When QEMU exits by itself the
// link is lost and errorString() quotes QEMU's last output.
//
// The image: setImagePath(), else MOTORLAB_QEMU_IMAGE in the environment, else the build's
// firmware preset output, else the installed share/motorlab/firmware/ (see defaultImagePath()).
// open() blocks until QEMU has printed its pty (well under a second; at most bootTimeoutMs).
//
// QEMU runs the image in real time (SysTick at 50 Hz), so a link to it is never faster than the
// wall clock. Its pty backend notices a newly opened client by polling about once a second and
// drops the guest's output until then; DeviceLink repeats HELLO until it is answered.
#pragma once

#include <QProcess>
#include <QSerialPort>
#include <QStringList>

#include "app/link/device_link.hpp"

namespace motorlab::app {

class QemuLink final : public DeviceLink {
  Q_OBJECT

 public:
  explicit QemuLink(QObject* parent = nullptr);
  ~QemuLink() override;

  // Before open(). An empty path means defaultImagePath().
  void setImagePath(const QString& path) { imagePath_ = path; }
  QString imagePath() const { return imagePath_; }
  // Appended to QEMU's command line, e.g. {"-icount", "shift=7"}.
  void setExtraArguments(const QStringList& args) { extraArgs_ = args; }
  void setBootTimeoutMs(int ms) { bootTimeoutMs_ = ms; }

  // MOTORLAB_QEMU_IMAGE, else the first of the build's and the installed image that exists
  // (the build's path when neither does, so the error names where it was looked for).
  static QString defaultImagePath();
  // The image open() uses: imagePath() or defaultImagePath().
  QString resolvedImagePath() const;

  // Valid while open: QEMU's pty and the process id; everything QEMU printed so far.
  QString ptyPath() const { return pty_; }
  qint64 qemuProcessId() const { return qemu_.processId(); }
  QString qemuOutput() const { return output_; }

  QString description() const override;

 protected:
  bool openTransport(QString& error) override;
  void closeTransport() override;
  bool writeTransport(const QByteArray& bytes) override;

 private:
  void stopQemu();
  void onQemuFinished(int code, QProcess::ExitStatus status);
  QString quotedOutput() const;

  QProcess qemu_;
  QSerialPort port_;
  QString imagePath_;
  QString image_;  // the one running
  QString pty_;
  QString output_;
  QStringList extraArgs_;
  int bootTimeoutMs_ = 10000;
  bool closing_ = false;
};

}  // namespace motorlab::app
