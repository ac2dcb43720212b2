// A free-running 32-bit timer counter extended to 64 bits and read in microseconds: each
// reading adds the counts since the previous one, right as long as readings come less than 2^32
// counts apart (51 s at 84 MHz, 4.3 s at QEMU's 1 GHz TIM5; the control step reads it at 50 Hz).
// Pure logic: the boards feed it their TIM5 count (with interrupts off, as it has one state for
// every reader), the host tests run it as is.
#pragma once

#include <cstdint>

namespace motorlab::firmware::common {

class MicrosecondClock {
 public:
  explicit MicrosecondClock(std::uint32_t countsPerUs = 1, std::uint32_t first = 0)
      : countsPerUs_(countsPerUs), last_(first) {}
  // Whole microseconds and the counts left over, each delta divided in 32 bits (the M4's UDIV):
  // the same figure as total counts / countsPerUs, without the 700-byte 64-bit division.
  std::uint64_t update(std::uint32_t raw) {
    const std::uint32_t delta = raw - last_;
    last_ = raw;
    us_ += delta / countsPerUs_;
    rest_ += delta % countsPerUs_;
    if (rest_ >= countsPerUs_) {
      rest_ -= countsPerUs_;
      ++us_;
    }
    return us_;
  }

 private:
  std::uint32_t countsPerUs_;
  std::uint32_t last_;
  std::uint32_t rest_ = 0;  // < countsPerUs_
  std::uint64_t us_ = 0;
};

}  // namespace motorlab::firmware::common
