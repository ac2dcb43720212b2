// Framing of the MotorLab wire protocol (DESIGN.md "The wire protocol"):
//   on the wire:  COBS(type u8 | seq u8 | payload | crc16 LE) 0x00
//   crc16:        CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xor-out)
//                 over type, seq and payload
// A decoded frame (type..crc) is at most kMaxFrameSize = 256 bytes, so a payload is at most 252.
// Portable: no heap, no exceptions, no double.
#pragma once

#include <cstddef>
#include <cstdint>

namespace motorlab::protocol {

// Bumped on any incompatible change of framing or of a message layout. 2: CLEAR_FAULT,
// SET_LIMITS, LINK_COUNTERS; the latch in TELEMETRY and HELLO_ACK; the new fault codes.
// 3: SET_ESTIMATOR's friction estimator and the bridge's sensor constants; TELEMETRY's current and
// supply. 4: SET_RIG (the wheel radius and encoder counts per revolution), reported in HELLO_ACK;
// SET_ESTIMATOR's current estimator (the armature's constants) and its flags (friction
// feed-forward); TELEMETRY's calibrating flag. 5: the bridge's sensor constants move from
// SET_ESTIMATOR to SET_RIG (experiments run before any estimator), HELLO_ACK reports them.
// 6: the excitation kind `alternating steps`. 7: SET_ESTIMATOR(sensorless) is taken before any
// SET_MODEL (no layout changed; a version-6 device answered WRONG_MODE).
inline constexpr std::uint16_t kProtocolVersion = 7;

inline constexpr std::size_t kHeaderSize = 2;  // type, seq
inline constexpr std::size_t kCrcSize = 2;
inline constexpr std::size_t kMinFrameSize = kHeaderSize + kCrcSize;
inline constexpr std::size_t kMaxFrameSize = 256;  // decoded: type + seq + payload + crc
inline constexpr std::size_t kMaxPayloadSize = kMaxFrameSize - kHeaderSize - kCrcSize;  // 252
// COBS adds one code byte per 254 data bytes (at least one); plus the 0x00 delimiter.
inline constexpr std::size_t cobsMaxEncodedSize(std::size_t n) { return n + n / 254 + 1; }
inline constexpr std::size_t kMaxEncodedFrameSize = cobsMaxEncodedSize(kMaxFrameSize) + 1;  // 259
inline constexpr std::uint8_t kDelimiter = 0x00;

// Protocol errors: decode failures, and the code a NACK carries back to the host.
enum class Error : std::uint8_t {
  kOk = 0,
  kUnknownType,      // a frame whose type no decoder knows (the device NACKs and ignores it)
  kBadLength,        // payload length does not match the message layout
  kOutOfRange,       // a field outside its documented range (mode 7, Nc > Np, ...)
  kNotFinite,        // NaN or inf where a finite number is required
  kExceedsCapacity,  // larger than a compile-time limit of the device (nx > 6, ...)
  kBufferTooSmall,   // caller's output buffer cannot hold the result
  kPayloadTooLarge,  // payload > kMaxPayloadSize
  kCrc,              // frame CRC mismatch
  kFraming,          // invalid COBS or a frame shorter than type + seq + crc
  kOversize,         // no delimiter within kMaxEncodedFrameSize bytes
  kRejected,         // well-formed but refused by the device (NACK detail says why)
  kWrongMode,        // command not valid in the device's current mode
  kLatched,          // motion refused: the device is latched (NACK detail: the FaultCode)
  kFaultActive,      // CLEAR_FAULT refused: the cause has not gone (detail: the FaultCode)
  kCount
};

// Stable name for logs and tests ("crc", "unknown type", ...).
const char* errorName(Error e);

// CRC-16/CCITT-FALSE. Check value: crc16("123456789") == 0x29B1.
[[nodiscard]] std::uint16_t crc16(const std::uint8_t* data, std::size_t n,
                                  std::uint16_t crc = 0xFFFF);

// COBS-encodes n bytes into out (no delimiter appended). Returns the encoded size, or 0 when
// out cannot hold cobsMaxEncodedSize(n) bytes.
[[nodiscard]] std::size_t cobsEncode(const std::uint8_t* in, std::size_t n, std::uint8_t* out,
                                     std::size_t capacity);
// COBS-decodes n bytes (no delimiter) into out; out may equal in (decodes in place). Returns
// the decoded size, or -1 on invalid COBS (a zero byte, a code past the end, or out too small).
[[nodiscard]] int cobsDecode(const std::uint8_t* in, std::size_t n, std::uint8_t* out,
                             std::size_t capacity);

// A decoded, CRC-checked frame; payload points into the decoder's buffer (valid until the next
// feed) or into the caller's buffer.
struct Frame {
  std::uint8_t type = 0;
  std::uint8_t seq = 0;
  const std::uint8_t* payload = nullptr;
  std::size_t size = 0;  // payload bytes
};

// Builds a complete wire frame (COBS + trailing 0x00) into out. Returns bytes written, or 0
// when the payload is larger than kMaxPayloadSize or out is smaller than needed
// (kMaxEncodedFrameSize always suffices).
[[nodiscard]] std::size_t encodeFrame(std::uint8_t type, std::uint8_t seq,
                                      const std::uint8_t* payload, std::size_t size,
                                      std::uint8_t* out, std::size_t capacity);

// Decodes one wire frame body (the bytes before its 0x00 delimiter) into scratch, which must hold
// kMaxFrameSize bytes; out.payload then points into scratch. Errors: kOversize, kFraming, kCrc.
[[nodiscard]] Error decodeFrame(const std::uint8_t* encoded, std::size_t n, std::uint8_t* scratch,
                                Frame& out);

}  // namespace motorlab::protocol
