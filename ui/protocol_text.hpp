// Operator-facing names of protocol values (modes, boards, faults, versions).
#pragma once

#include <QString>

#include "core/protocol/frame.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::ui {

inline QString modeName(protocol::Mode m) {
  switch (m) {
    case protocol::Mode::kIdle:
      return QStringLiteral("idle");
    case protocol::Mode::kOpenLoop:
      return QStringLiteral("open loop");
    case protocol::Mode::kExcitation:
      return QStringLiteral("excitation");
    case protocol::Mode::kClosedLoop:
      return QStringLiteral("closed loop");
    default:
      return QStringLiteral("mode %1").arg(static_cast<int>(m));
  }
}

inline QString boardName(protocol::Board b) {
  switch (b) {
    case protocol::Board::kStm32f407Disco:
      return QStringLiteral("STM32F407 Discovery");
    case protocol::Board::kQemuNetduinoplus2:
      return QStringLiteral("QEMU netduinoplus2");
    case protocol::Board::kHost:
      return QStringLiteral("simulated (host board)");
    default:
      return QStringLiteral("unknown");
  }
}

inline QString faultName(protocol::FaultCode c) {
  switch (c) {
    case protocol::FaultCode::kLinkLost:
      return QStringLiteral("link lost (no valid frame for 300 ms)");
    case protocol::FaultCode::kEstop:
      return QStringLiteral("e-stop");
    case protocol::FaultCode::kPositionLimit:
      return QStringLiteral("position limit");
    case protocol::FaultCode::kSetpointUnderrun:
      return QStringLiteral("setpoint underrun");
    case protocol::FaultCode::kWatchdog:
      return QStringLiteral("watchdog (control step overran)");
    case protocol::FaultCode::kEstimatorDiverged:
      return QStringLiteral("estimator diverged");
    default:
      return QStringLiteral("fault %1").arg(static_cast<int>(c));
  }
}

inline QString firmwareVersion(const protocol::HelloAck& h) {
  QString hash;
  for (char c : h.gitHash) {
    if (c == '\0') break;
    hash += QLatin1Char(c);
  }
  QString v = QStringLiteral("%1.%2.%3").arg(h.fwMajor).arg(h.fwMinor).arg(h.fwPatch);
  if (!hash.isEmpty()) v += QStringLiteral(" (%1)").arg(hash);
  return v;
}

inline QString messageName(std::uint8_t type) {
  return QString::fromLatin1(protocol::messageTypeName(type));
}

inline QString protocolErrorName(protocol::Error e) {
  return QString::fromLatin1(protocol::errorName(e));
}

}  // namespace motorlab::ui
