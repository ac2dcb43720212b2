#include "app/link/link_factory.hpp"

#include "app/link/serial_link.hpp"

namespace motorlab::app {

QString SerialPortEntry::label() const {
  QString text = name;
  if (!description.isEmpty()) text += QStringLiteral(" — ") + description;
  if (vendorId != 0 || productId != 0) {
    text += QStringLiteral(" (%1:%2)")
                .arg(vendorId, 4, 16, QLatin1Char('0'))
                .arg(productId, 4, 16, QLatin1Char('0'));
  }
  return text;
}

QList<SerialPortEntry> listSerialPorts() { return SerialLink::availablePorts(); }

std::unique_ptr<DeviceLink> makeSerialLink(const QString& port, qint32 baud, bool autoReconnect) {
  auto link = std::make_unique<SerialLink>();
  link->setPortName(port);
  link->setBaudRate(baud);
  link->setAutoReconnect(autoReconnect);
  return link;
}

}  // namespace motorlab::app
