// Serial ports and links for the layers above app/ (the GUI): they see ports as entries and
// links as DeviceLink, never QSerialPort (DESIGN.md's dependency rule).
#pragma once

#include <QList>
#include <QString>
#include <memory>

#include "app/link/device_link.hpp"

namespace motorlab::app {

struct SerialPortEntry {
  QString name;         // e.g. ttyACM0
  QString systemPath;   // e.g. /dev/ttyACM0
  QString description;  // e.g. "STM32 STLink"
  QString manufacturer;
  QString serialNumber;
  quint16 vendorId = 0;  // 0 when unknown
  quint16 productId = 0;
  // ST-LINK/V2-1 (the STM32F407G-DISC1's probe): VID 0x0483.
  bool looksLikeStLink() const { return vendorId == 0x0483; }
  // "ttyACM0 — STM32 STLink (0483:374b)"
  QString label() const;
};

QList<SerialPortEntry> listSerialPorts();

std::unique_ptr<DeviceLink> makeSerialLink(const QString& port, qint32 baud, bool autoReconnect);

}  // namespace motorlab::app
