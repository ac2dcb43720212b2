// SerialLink: a DeviceLink over a serial port (the Discovery board's ST-LINK virtual COM port,
// a USB-serial adapter, a pseudo-terminal served by motorlab-sim, QEMU's pty).
// With auto-reconnect on, a port that disappears is retried every second until it returns.
#pragma once

#include <QList>
#include <QSerialPort>
#include <QTimer>

#include "app/link/device_link.hpp"
#include "app/link/link_factory.hpp"

namespace motorlab::app {

class SerialLink final : public DeviceLink {
  Q_OBJECT

 public:
  explicit SerialLink(QObject* parent = nullptr);
  ~SerialLink() override;

  static QList<SerialPortEntry> availablePorts();
  static constexpr qint32 kDefaultBaud = 115200;  // the firmware's USART

  // The port handling every serial link shares (QemuLink opens QEMU's pty with it): 8N1, no
  // flow control, opened read-write and emptied; false with "cannot open NAME: why".
  static bool openPort(QSerialPort& port, const QString& name, qint32 baud, QString& error);
  // Errors after which the port is gone (unplugged, or the simulator or QEMU behind it ended),
  // as opposed to a failed read or write on a port that is still there.
  static bool isPortGone(QSerialPort::SerialPortError e);

  void setPortName(const QString& nameOrPath) { portName_ = nameOrPath; }
  QString portName() const { return portName_; }
  void setBaudRate(qint32 baud) { baud_ = baud; }
  qint32 baudRate() const { return baud_; }
  void setAutoReconnect(bool on) { autoReconnect_ = on; }
  bool autoReconnect() const { return autoReconnect_; }
  int reconnectAttempts() const { return reconnectAttempts_; }

  QString description() const override;

 protected:
  bool openTransport(QString& error) override;
  void closeTransport() override;
  bool writeTransport(const QByteArray& bytes) override;

 private:
  void onError(QSerialPort::SerialPortError e);
  void tryReconnect();

  QSerialPort port_;
  QString portName_;
  qint32 baud_ = kDefaultBaud;
  bool autoReconnect_ = true;
  bool closing_ = false;
  QTimer reconnect_;
  int reconnectAttempts_ = 0;
};

}  // namespace motorlab::app
