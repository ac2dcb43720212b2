// Streaming frame decoder: bytes in (any chunking), CRC-checked frames out. Fixed buffer, no
// heap, O(1) per byte. It resynchronises on the next 0x00 after any garbage, so a lost,
// truncated or corrupted frame costs that frame only, and it counts what went wrong.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/protocol/frame.hpp"

namespace motorlab::protocol {

struct LinkCounters {
  std::uint32_t bytes = 0;           // bytes fed
  std::uint32_t frames = 0;          // frames accepted (CRC good)
  std::uint32_t crcErrors = 0;       // well-framed but CRC mismatch
  std::uint32_t framingErrors = 0;   // invalid COBS or shorter than type + seq + crc
  std::uint32_t oversizeErrors = 0;  // no delimiter within kMaxEncodedFrameSize bytes
  std::uint32_t sequenceErrors = 0;  // accepted frames whose seq was not last + 1
  std::uint32_t lostFrames = 0;      // sum of forward seq gaps < 128 (frames never arrived intact)

  std::uint32_t badFrames() const { return crcErrors + framingErrors + oversizeErrors; }
};

class StreamDecoder {
 public:
  // Consumes bytes from data[0..n) up to and including the delimiter of the first good frame.
  // Returns the number of bytes consumed; `frame` is set and `got` true when a frame completed
  // (its payload stays valid until the next call). Call again with the rest.
  std::size_t feed(const std::uint8_t* data, std::size_t n, Frame& frame, bool& got);

  // Feeds all bytes, calling onFrame(const Frame&) for every good frame.
  template <typename OnFrame>
  void feedAll(const std::uint8_t* data, std::size_t n, OnFrame&& onFrame) {
    while (n > 0) {
      Frame f;
      bool got = false;
      const std::size_t used = feed(data, n, f, got);
      if (got) onFrame(static_cast<const Frame&>(f));
      data += used;
      n -= used;
    }
  }

  // Drops a partial frame (e.g. after a reconnect); counters are kept.
  void reset() {
    length_ = 0;
    discarding_ = false;
  }
  // Forgets the last sequence number, so the next frame starts a new sequence (new session).
  void resetSequence() { haveSeq_ = false; }

  const LinkCounters& counters() const { return counters_; }
  void clearCounters() { counters_ = {}; }
  // The error of the last rejected frame, kOk if none yet.
  Error lastError() const { return lastError_; }

 private:
  void reject(Error e);

  std::uint8_t buffer_[kMaxEncodedFrameSize];  // encoded bytes of the frame in progress
  std::uint8_t decoded_[kMaxFrameSize];        // the last good frame, decoded
  std::size_t length_ = 0;
  bool discarding_ = false;  // an oversize frame is skipped up to the next delimiter
  bool haveSeq_ = false;
  std::uint8_t lastSeq_ = 0;
  Error lastError_ = Error::kOk;
  LinkCounters counters_;
};

}  // namespace motorlab::protocol
