// libFuzzer target for the wire protocol: the streaming decoder and every message decoder.
//
// Input byte 0 selects the mode:
//   even: the rest is a raw byte stream for StreamDecoder (in chunks sized by byte 1), as the
//         serial port would deliver it;
//   odd:  bytes 1, 2 are type and seq and the rest a payload, framed with a correct CRC first,
//         so the fuzzer reaches the message decoders without having to forge CRCs.
// Properties checked (a violation traps, which libFuzzer reports as a crash):
//   - a frame the decoder accepts has a payload of at most kMaxPayloadSize bytes;
//   - a message that decodes re-encodes to exactly the same payload bytes;
//   - counters add up: bytes fed == input size, frames + bad frames <= delimiters seen.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "core/protocol/frame.hpp"
#include "core/protocol/messages.hpp"
#include "core/protocol/stream_decoder.hpp"

namespace p = motorlab::protocol;

namespace {

void require(bool condition) {
  if (!condition) __builtin_trap();
}

void checkFrame(const p::Frame& f) {
  require(f.size <= p::kMaxPayloadSize);
  auto reencode = [&](const auto& m) {
    std::uint8_t buf[p::kMaxPayloadSize];
    std::size_t n = 0;
    require(p::encodePayload(m, buf, sizeof buf, n) == p::Error::kOk);
    require(n == f.size && std::memcmp(buf, f.payload, n) == 0);
  };
  const p::Error e =
      p::isHostToDevice(f.type) ? p::dispatchCommand(f, reencode) : p::dispatchReport(f, reencode);
  require(static_cast<unsigned>(e) < static_cast<unsigned>(p::Error::kCount));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  p::StreamDecoder decoder;
  std::size_t delimiters = 0;
  std::size_t fed = 0;
  auto feed = [&](const std::uint8_t* bytes, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) delimiters += bytes[i] == p::kDelimiter ? 1 : 0;
    fed += n;
    decoder.feedAll(bytes, n, checkFrame);
  };

  if ((data[0] & 1u) == 0) {
    const std::size_t chunk = size > 1 ? static_cast<std::size_t>(data[1] % 64) + 1 : 1;
    for (std::size_t at = 1; at < size; at += chunk) {
      feed(data + at, at + chunk <= size ? chunk : size - at);
    }
  } else if (size >= 3) {
    std::uint8_t wire[p::kMaxEncodedFrameSize];
    const std::size_t payload = size - 3 <= p::kMaxPayloadSize ? size - 3 : p::kMaxPayloadSize;
    const std::size_t n = p::encodeFrame(data[1], data[2], data + 3, payload, wire, sizeof wire);
    require(n > 0);
    feed(wire, n);
    require(decoder.counters().frames == 1);  // a correctly framed frame is always accepted
  }
  const p::LinkCounters& c = decoder.counters();
  require(c.bytes == fed);
  require(c.frames + c.crcErrors + c.framingErrors <= delimiters + c.oversizeErrors);
  return 0;
}
