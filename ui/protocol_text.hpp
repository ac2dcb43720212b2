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

// protocol::faultDescription as a QString, and the number of a code this build does not know.
inline QString faultSummary(protocol::FaultCode c) {
  if (static_cast<unsigned>(c) >= static_cast<unsigned>(protocol::FaultCode::kCount))
    return QStringLiteral("fault %1").arg(static_cast<int>(c));
  return QString::fromLatin1(protocol::faultDescription(c));
}

// A FAULT for people: what happened, with its value where the code gives it one ("the wheel
// left the position window at 10.03 m").
inline QString faultText(const protocol::Fault& f) {
  const QString what = faultSummary(f.code);
  const double v = static_cast<double>(f.value);
  switch (f.code) {
    case protocol::FaultCode::kPositionWindow:
      return QStringLiteral("%1 at %2 m").arg(what).arg(v, 0, 'f', 2);
    case protocol::FaultCode::kEstimateDivergence:
      return QStringLiteral("%1 by %2 m").arg(what).arg(v, 0, 'f', 3);
    case protocol::FaultCode::kLinkLost:
      return QStringLiteral("link lost: no valid frame for %1 ms").arg(v, 0, 'f', 0);
    case protocol::FaultCode::kOverrun:
      return QStringLiteral("%1 (%2 control periods)").arg(what).arg(v, 0, 'g', 3);
    case protocol::FaultCode::kSolverFailure:
      return QStringLiteral("%1 (solver status %2)").arg(what).arg(static_cast<int>(v));
    default:
      return what;  // E-STOP and the others carry no value
  }
}

// Why nothing may drive the motor while the device is latched (the banner's Clear re-arms it).
inline QString latchedReason(protocol::FaultCode cause) {
  return QStringLiteral("the device is stopped (%1): Clear it first (Ctrl+Shift+R)")
      .arg(faultSummary(cause));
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
