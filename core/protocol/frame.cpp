#include "core/protocol/frame.hpp"

#include <array>

namespace motorlab::protocol {

namespace {

constexpr std::uint16_t kCrcPoly = 0x1021;
constexpr std::uint8_t kCobsMaxCode = 0xFF;  // a run of 254 non-zero bytes, no implied zero

// Byte-wise table: 512 bytes of flash, ~8x faster than the bit loop.
constexpr std::array<std::uint16_t, 256> makeCrcTable() {
  std::array<std::uint16_t, 256> table{};
  for (unsigned i = 0; i < 256; ++i) {
    auto crc = static_cast<std::uint16_t>(i << 8);
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000u) ? static_cast<std::uint16_t>((crc << 1) ^ kCrcPoly)
                            : static_cast<std::uint16_t>(crc << 1);
    }
    table[i] = crc;
  }
  return table;
}

constexpr std::array<std::uint16_t, 256> kCrcTable = makeCrcTable();

constexpr const char* kErrorNames[] = {
    "ok",         "unknown type",     "bad length",         "out of range",
    "not finite", "exceeds capacity", "buffer too small",   "payload too large",
    "crc",        "framing",          "oversize",           "rejected",
    "wrong mode", "latched",          "fault still active",
};
static_assert(sizeof(kErrorNames) / sizeof(kErrorNames[0]) == static_cast<int>(Error::kCount),
              "every protocol Error needs a name");

}  // namespace

const char* errorName(Error e) {
  const auto i = static_cast<unsigned>(e);
  return i < static_cast<unsigned>(Error::kCount) ? kErrorNames[i] : "unknown";
}

std::uint16_t crc16(const std::uint8_t* data, std::size_t n, std::uint16_t crc) {
  for (std::size_t i = 0; i < n; ++i) {
    crc = static_cast<std::uint16_t>((crc << 8) ^ kCrcTable[((crc >> 8) ^ data[i]) & 0xFFu]);
  }
  return crc;
}

std::size_t cobsEncode(const std::uint8_t* in, std::size_t n, std::uint8_t* out,
                       std::size_t capacity) {
  if (capacity < cobsMaxEncodedSize(n)) return 0;
  std::size_t codeAt = 0;  // where the current block's code byte goes
  std::size_t w = 1;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[codeAt] = code;
      codeAt = w++;
      code = 1;
      continue;
    }
    out[w++] = in[i];
    ++code;
    // A full block closes; a new one opens only if data follows (canonical COBS: 254 non-zero
    // bytes encode as FF + data, without a trailing 01).
    if (code == kCobsMaxCode && i + 1 < n) {
      out[codeAt] = code;
      codeAt = w++;
      code = 1;
    }
  }
  out[codeAt] = code;
  return w;
}

int cobsDecode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t capacity) {
  std::size_t r = 0;
  std::size_t w = 0;
  while (r < n) {
    const std::uint8_t code = in[r++];
    if (code == 0) return -1;
    const std::size_t run = code - 1u;
    if (run > n - r || w + run > capacity) return -1;
    for (std::size_t k = 0; k < run; ++k) {
      if (in[r] == 0) return -1;
      out[w++] = in[r++];
    }
    // Every block but the last and the 0xFF blocks stands for a zero that followed it.
    if (code != kCobsMaxCode && r < n) {
      if (w >= capacity) return -1;
      out[w++] = 0;
    }
  }
  return static_cast<int>(w);
}

std::size_t encodeFrame(std::uint8_t type, std::uint8_t seq, const std::uint8_t* payload,
                        std::size_t size, std::uint8_t* out, std::size_t capacity) {
  if (size > kMaxPayloadSize) return 0;
  std::uint8_t raw[kMaxFrameSize];
  raw[0] = type;
  raw[1] = seq;
  for (std::size_t i = 0; i < size; ++i) raw[kHeaderSize + i] = payload[i];
  const std::size_t body = kHeaderSize + size;
  const std::uint16_t crc = crc16(raw, body);
  raw[body] = static_cast<std::uint8_t>(crc);
  raw[body + 1] = static_cast<std::uint8_t>(crc >> 8);
  const std::size_t rawSize = body + kCrcSize;
  if (capacity < cobsMaxEncodedSize(rawSize) + 1) return 0;
  const std::size_t n = cobsEncode(raw, rawSize, out, capacity - 1);
  if (n == 0) return 0;
  out[n] = kDelimiter;
  return n + 1;
}

Error decodeFrame(const std::uint8_t* encoded, std::size_t n, std::uint8_t* scratch, Frame& out) {
  if (n > cobsMaxEncodedSize(kMaxFrameSize)) return Error::kOversize;
  const int decoded = cobsDecode(encoded, n, scratch, kMaxFrameSize);
  if (decoded < 0 || static_cast<std::size_t>(decoded) < kMinFrameSize) return Error::kFraming;
  const auto size = static_cast<std::size_t>(decoded);
  const std::size_t body = size - kCrcSize;
  const auto got = static_cast<std::uint16_t>(scratch[body] | (scratch[body + 1] << 8));
  if (crc16(scratch, body) != got) return Error::kCrc;
  out.type = scratch[0];
  out.seq = scratch[1];
  out.payload = scratch + kHeaderSize;
  out.size = body - kHeaderSize;
  return Error::kOk;
}

}  // namespace motorlab::protocol
