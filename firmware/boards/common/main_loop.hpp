// The images' main loop: poll the link whenever an interrupt brought work, one control step per
// tick (or per batch of ticks, counted), sleep (WFI) in between. Interrupts are masked around the
// idle check so that one arriving after it still wakes the WFI.
#pragma once

#include "firmware/app/device.hpp"
#include "firmware/boards/common/cortex_m4.hpp"

namespace motorlab::firmware {

// Board needs takeTick() (the ticks since the last call: more than one means a control period
// was missed, which the device counts and, while driving, stops on) and idle() (no pending work).
template <typename Board>
[[noreturn]] void runMainLoop(Board& board, Device& device) {
  for (;;) {
    device.poll();
    if (const std::uint32_t ticks = board.takeTick(); ticks != 0) device.controlStep(ticks);
    cm4::disableIrq();
    if (board.idle()) cm4::waitForInterrupt();
    cm4::enableIrq();
  }
}

}  // namespace motorlab::firmware
