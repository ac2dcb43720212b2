#include "app/link/serial_link.hpp"

#include <QSerialPortInfo>

namespace motorlab::app {

SerialLink::SerialLink(QObject* parent) : DeviceLink(parent) {
  connect(&port_, &QSerialPort::readyRead, this, [this] { bytesArrived(port_.readAll()); });
  connect(&port_, &QSerialPort::errorOccurred, this, &SerialLink::onError);
  reconnect_.setInterval(1000);
  connect(&reconnect_, &QTimer::timeout, this, &SerialLink::tryReconnect);
}

SerialLink::~SerialLink() { close(); }

QList<SerialPortEntry> SerialLink::availablePorts() {
  QList<SerialPortEntry> out;
  for (const QSerialPortInfo& info : QSerialPortInfo::availablePorts()) {
    SerialPortEntry e;
    e.name = info.portName();
    e.systemPath = info.systemLocation();
    e.description = info.description();
    e.manufacturer = info.manufacturer();
    e.serialNumber = info.serialNumber();
    if (info.hasVendorIdentifier()) e.vendorId = info.vendorIdentifier();
    if (info.hasProductIdentifier()) e.productId = info.productIdentifier();
    out.append(e);
  }
  return out;
}

QString SerialLink::description() const {
  return QStringLiteral("%1 at %2 baud").arg(portName_).arg(baud_);
}

bool SerialLink::openPort(QSerialPort& port, const QString& name, qint32 baud, QString& error) {
  port.setPortName(name);
  port.setBaudRate(baud);
  port.setDataBits(QSerialPort::Data8);
  port.setParity(QSerialPort::NoParity);
  port.setStopBits(QSerialPort::OneStop);
  port.setFlowControl(QSerialPort::NoFlowControl);
  if (!port.open(QIODevice::ReadWrite)) {
    error = QStringLiteral("cannot open %1: %2").arg(name, port.errorString());
    return false;
  }
  port.clear();
  return true;
}

bool SerialLink::isPortGone(QSerialPort::SerialPortError e) {
  return e == QSerialPort::ResourceError || e == QSerialPort::PermissionError ||
         e == QSerialPort::DeviceNotFoundError;
}

bool SerialLink::openTransport(QString& error) {
  if (portName_.isEmpty()) {
    error = QStringLiteral("no serial port chosen");
    return false;
  }
  closing_ = false;
  return openPort(port_, portName_, baud_, error);
}

void SerialLink::closeTransport() {
  closing_ = true;
  reconnect_.stop();
  if (port_.isOpen()) port_.close();
}

bool SerialLink::writeTransport(const QByteArray& bytes) {
  if (!port_.isOpen()) return false;
  return port_.write(bytes) == bytes.size();
}

void SerialLink::onError(QSerialPort::SerialPortError e) {
  if (e == QSerialPort::NoError || closing_) return;
  if (isPortGone(e)) {
    const QString message = QStringLiteral("%1: %2").arg(portName_, port_.errorString());
    if (port_.isOpen()) port_.close();
    transportFailed(message);
    if (autoReconnect_ && state() != State::Disconnected) reconnect_.start();
  } else {
    setError(QStringLiteral("%1: %2").arg(portName_, port_.errorString()));
  }
}

void SerialLink::tryReconnect() {
  if (state() == State::Disconnected) {
    reconnect_.stop();
    return;
  }
  ++reconnectAttempts_;
  QString error;
  if (openTransport(error)) {
    reconnect_.stop();
    send(protocol::Hello{});  // a new session; frames resume the link state
  }
}

}  // namespace motorlab::app
