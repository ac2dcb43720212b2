// A host end for the simulated device in virtual time (no link, no wall clock): encodes
// commands into its serial queue and decodes everything it sends back. The Control page's rig
// preview (app/sim/rig_preview) and the device tests share it.
#pragma once

#include <vector>

#include "core/protocol/messages.hpp"
#include "core/protocol/stream_decoder.hpp"
#include "firmware/boards/host/host_board.hpp"

namespace motorlab::app {

struct HostBoardClient {
  firmware::SimulatedDevice& sim;
  protocol::StreamDecoder decoder;
  std::uint8_t seq = 0;
  std::vector<protocol::Telemetry> telemetry;
  std::vector<protocol::Ack> acks;
  std::vector<protocol::Nack> nacks;
  std::vector<protocol::Fault> faults;
  std::vector<protocol::HelloAck> hellos;
  std::vector<protocol::ControllerInfo> controllerInfos;
  std::vector<protocol::LinkCountersReport> linkReports;
  std::vector<std::uint8_t> lastFrame;  // the bytes of the last frame sent, for resend()
  // Commands that could not be encoded, reports that did not decode, commands left unanswered.
  int protocolErrors = 0;

  explicit HostBoardClient(firmware::SimulatedDevice& s) : sim(s) {}

  template <typename M>
  std::uint8_t send(const M& m) {
    std::uint8_t frame[protocol::kMaxEncodedFrameSize];
    std::size_t n = 0;
    if (protocol::encodeMessage(m, seq, frame, sizeof frame, n) != protocol::Error::kOk) {
      ++protocolErrors;
      return seq++;
    }
    return transmit(frame, n);
  }
  // A frame of any type and payload, as a foreign or faulty client might send it (no checks).
  std::uint8_t sendRaw(protocol::MessageType type, const std::uint8_t* payload, std::size_t size) {
    std::uint8_t frame[protocol::kMaxEncodedFrameSize];
    const std::size_t n = protocol::encodeFrame(static_cast<std::uint8_t>(type), seq, payload, size,
                                                frame, sizeof frame);
    if (n == 0) {
      ++protocolErrors;
      return seq++;
    }
    return transmit(frame, n);
  }
  // A message's layout without the encoder's checks (a value the device must refuse itself).
  template <typename M>
  std::uint8_t sendUnchecked(const M& m) {
    std::uint8_t payload[protocol::kMaxPayloadSize];
    protocol::Writer w(payload, sizeof payload);
    protocol::write(w, m);
    return sendRaw(M::kType, payload, w.size());
  }
  // The last frame again, byte for byte (same seq): what a host does when an answer is lost.
  void resend() { sim.board().hostWrite(lastFrame.data(), lastFrame.size()); }

  // Reads what the device sent so far.
  void drain() {
    std::uint8_t buf[4096];
    for (;;) {
      const std::size_t n = sim.board().hostRead(buf, sizeof buf);
      if (n == 0) break;
      decoder.feedAll(buf, n, [this](const protocol::Frame& f) {
        const protocol::Error e = protocol::dispatchReport(f, [this](const auto& m) { keep(m); });
        if (e != protocol::Error::kOk) ++protocolErrors;
      });
    }
  }

  // Steps the device, sending a heartbeat every 5 periods (100 ms) like the host does.
  void run(int periods, bool heartbeats = true) {
    for (int i = 0; i < periods; ++i) {
      if (heartbeats && i % 5 == 0) send(protocol::Heartbeat{});
      sim.step();
      drain();
    }
  }

  // Sends a command, steps once so the device handles it, and tells whether it was ACKed.
  template <typename M>
  bool command(const M& m) {
    return answered(send(m));
  }
  // The same for a command sent without the encoder's checks.
  template <typename M>
  bool commandUnchecked(const M& m) {
    return answered(sendUnchecked(m));
  }
  // The NACK of the last refused command.
  const protocol::Nack& lastNack() const { return nacks.back(); }

 private:
  std::uint8_t transmit(const std::uint8_t* frame, std::size_t n) {
    lastFrame.assign(frame, frame + n);
    sim.board().hostWrite(frame, n);
    return seq++;
  }

  bool answered(std::uint8_t s) {
    const std::size_t acksBefore = acks.size(), nacksBefore = nacks.size();
    sim.step();
    drain();
    for (std::size_t i = acksBefore; i < acks.size(); ++i) {
      if (acks[i].seq == s) return true;
    }
    for (std::size_t i = nacksBefore; i < nacks.size(); ++i) {
      if (nacks[i].seq == s) return false;
    }
    ++protocolErrors;  // neither ACK nor NACK
    return false;
  }

  void keep(const protocol::Telemetry& m) { telemetry.push_back(m); }
  void keep(const protocol::Ack& m) { acks.push_back(m); }
  void keep(const protocol::Nack& m) { nacks.push_back(m); }
  void keep(const protocol::Fault& m) { faults.push_back(m); }
  void keep(const protocol::HelloAck& m) { hellos.push_back(m); }
  void keep(const protocol::Log&) {}
  void keep(const protocol::ControllerInfo& m) { controllerInfos.push_back(m); }
  void keep(const protocol::LinkCountersReport& m) { linkReports.push_back(m); }
};

}  // namespace motorlab::app
