#include "core/protocol/stream_decoder.hpp"

namespace motorlab::protocol {

namespace {
// The longest body (bytes before the delimiter) a valid frame can have.
constexpr std::size_t kMaxBody = cobsMaxEncodedSize(kMaxFrameSize);
constexpr std::uint8_t kMaxForwardGap = 128;
}  // namespace

void StreamDecoder::reject(Error e) {
  lastError_ = e;
  switch (e) {
    case Error::kCrc:
      ++counters_.crcErrors;
      break;
    case Error::kOversize:
      ++counters_.oversizeErrors;
      break;
    default:
      ++counters_.framingErrors;
      break;
  }
}

std::size_t StreamDecoder::feed(const std::uint8_t* data, std::size_t n, Frame& frame, bool& got) {
  got = false;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t byte = data[i];
    if (byte != kDelimiter) {
      if (discarding_) continue;
      if (length_ == kMaxBody) {
        // Count once, then skip to the next delimiter: that is where the next frame starts.
        reject(Error::kOversize);
        discarding_ = true;
        length_ = 0;
        continue;
      }
      buffer_[length_++] = byte;
      continue;
    }
    // Delimiter: a frame ends here.
    if (discarding_) {
      discarding_ = false;
      continue;
    }
    if (length_ == 0) continue;  // back-to-back delimiters are idle fill, not errors
    const std::size_t body = length_;
    length_ = 0;
    Frame f;
    const Error e = decodeFrame(buffer_, body, decoded_, f);
    if (e != Error::kOk) {
      reject(e);
      continue;
    }
    ++counters_.frames;
    if (haveSeq_) {
      const auto gap = static_cast<std::uint8_t>(f.seq - static_cast<std::uint8_t>(lastSeq_ + 1));
      if (gap != 0) {
        ++counters_.sequenceErrors;
        // A forward jump means frames were lost; a jump of half the range or more is a
        // repeat or reordering, flagged but not counted as losses.
        if (gap < kMaxForwardGap) counters_.lostFrames += gap;
      }
    }
    haveSeq_ = true;
    lastSeq_ = f.seq;
    frame = f;
    got = true;
    counters_.bytes += static_cast<std::uint32_t>(i + 1);
    return i + 1;
  }
  counters_.bytes += static_cast<std::uint32_t>(n);
  return n;
}

}  // namespace motorlab::protocol
