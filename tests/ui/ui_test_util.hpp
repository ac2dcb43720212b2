// Helpers the ui/ tests share: find a widget by objectName (warning when it is missing, so a
// renamed widget fails with its name), and connect a LinkManager to the simulated device and
// wait for its HELLO_ACK.
#pragma once

#include <QString>
#include <QTest>
#include <QWidget>

#include "ui/connect/link_manager.hpp"

namespace motorlab::test {

template <typename W>
W* find(QWidget& root, const char* name) {
  W* w = root.findChild<W*>(QString::fromLatin1(name));
  if (!w) qWarning("no widget %s", name);
  return w;
}

// timeScale: device time per wall-clock time (1 = real time).
inline bool connectSim(ui::LinkManager& links, double timeScale, int timeoutMs = 3000) {
  if (!links.connectSimulated(timeScale)) return false;
  return QTest::qWaitFor([&] { return links.link() && links.link()->hasDeviceInfo(); }, timeoutMs);
}

}  // namespace motorlab::test
