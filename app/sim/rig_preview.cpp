#include "app/sim/rig_preview.hpp"

#include <cmath>

#include "app/runner/run_recorder.hpp"
#include "app/sim/host_board_client.hpp"
#include "core/protocol/model_frame.hpp"

namespace motorlab::app {

RigPreview previewOnRig(const model::StateSpaceXd& discrete, const protocol::SetMpc& mpc,
                        const protocol::SetEstimator& estimator,
                        const protocol::SetReference& reference, double duration) {
  RigPreview out;
  firmware::SimulatedDevice sim("preview");
  HostBoardClient host(sim);
  // Sends one command of the upload and lets the device answer it.
  const auto accepted = [&](const auto& m) {
    using M = std::decay_t<decltype(m)>;
    const QString name =
        QString::fromLatin1(protocol::messageTypeName(static_cast<std::uint8_t>(M::kType)));
    if constexpr (requires { protocol::check(m, protocol::kWireLimits); }) {
      // What the wire cannot carry is named by its field; the device's own limits it checks.
      if (const protocol::FieldError fe = protocol::check(m, protocol::kWireLimits); !fe.ok()) {
        out.error = QStringLiteral("%1 cannot be sent: %2").arg(name, fieldErrorText(fe));
        return false;
      }
    }
    std::uint8_t frame[protocol::kMaxEncodedFrameSize];
    std::size_t size = 0;
    if (const protocol::Error e = protocol::encodeMessage(m, 0, frame, sizeof frame, size);
        e != protocol::Error::kOk) {
      out.error = QStringLiteral("%1 cannot be sent: %2")
                      .arg(name, QString::fromLatin1(protocol::errorName(e)));
      return false;
    }
    const std::size_t nacks = host.nacks.size();
    if (host.command(m)) return true;
    out.error = host.nacks.size() > nacks
                    ? QStringLiteral("the device logic refused %1: %2")
                          .arg(name, nackReason(host.nacks.back()))
                    : QStringLiteral("the device logic did not answer %1").arg(name);
    return false;
  };
  host.send(protocol::Hello{});  // answered by HELLO_ACK, not ACK
  sim.step();
  host.drain();
  protocol::SetMode closed;
  closed.mode = protocol::Mode::kClosedLoop;
  // The paper's estimator before the model, as CommandSequence::addModel sends it.
  if (!accepted(protocol::SetEstimator{}) || !accepted(protocol::setModelFrom(discrete)) ||
      !accepted(mpc) || !accepted(estimator) ||
      !accepted(reference) || !accepted(closed)) {
    return out;
  }
  const auto wanted = static_cast<std::size_t>(std::lround(duration / discrete.ts));
  std::size_t seen = 0;  // host.telemetry already looked at
  // One period per turn, a heartbeat every 5 (100 ms, well inside the device's 300 ms).
  for (std::size_t k = 1; out.samples.size() < wanted; ++k) {
    if (k > 4 * wanted + 100) {
      out.error = QStringLiteral("the device logic sent no closed-loop telemetry");
      return out;
    }
    if (k % 5 == 0) host.send(protocol::Heartbeat{});
    sim.step();
    host.drain();
    for (; seen < host.telemetry.size(); ++seen) {
      if (host.telemetry[seen].mode == protocol::Mode::kClosedLoop) {
        out.samples.push_back(host.telemetry[seen]);
      }
    }
    if (sim.device().mode() != protocol::Mode::kClosedLoop) {
      out.error = QStringLiteral("the device logic stopped the preview run");
      if (!host.faults.empty()) out.fault = host.faults.back().code;
      return out;
    }
  }
  out.samples.resize(wanted);
  return out;
}

}  // namespace motorlab::app
