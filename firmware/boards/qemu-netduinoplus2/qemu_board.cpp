#include "firmware/boards/qemu-netduinoplus2/qemu_board.hpp"

namespace motorlab::firmware {

namespace {
// Priorities (0 = most urgent): the USART before the tick, so a byte is taken before the plant
// step (~200 sub-steps) runs.
constexpr std::uint8_t kUsartPriority = 1;
constexpr std::uint8_t kSysTickPriority = 2;
constexpr float kTickSeconds = 1.0f / static_cast<float>(QemuBoard::kTickHz);
// TIM5 (RM0090 §2.3 Table 1, registers §18.4), which QEMU 7.2 clocks at 1 GHz
// (hw/arm/stm32f405_soc.c) and which needs no RCC enable there.
constexpr std::uint32_t kTim5 = 0x40000C00;
constexpr std::uint32_t kTimCr1 = 0x00, kTimCnt = 0x24, kTimArr = 0x2C;
constexpr std::uint32_t kCr1Cen = 1u << 0;
constexpr std::uint32_t kTim5CountsPerUs = 1000;
}  // namespace

void QemuBoard::start() {
  plant_.reset();
  counts_.store(plant_.encoderCounts(), std::memory_order_relaxed);
  // SysTick priority: SHPR3 bits 31:24 (PM0214 §4.4.8).
  cm4::reg(cm4::kScbShpr3) = (cm4::reg(cm4::kScbShpr3) & 0x00FFFFFFu) |
                             (static_cast<std::uint32_t>(kSysTickPriority << 4) << 24);
  cm4::reg(cm4::kSysTickLoad) = kCyclesPerTick - 1;
  cm4::reg(cm4::kSysTickVal) = 0;
  cm4::reg(cm4::kSysTickCtrl) =
      cm4::kSysTickEnable | cm4::kSysTickTickInt | cm4::kSysTickClkSourceCpu;
  cm4::reg(kTim5 + kTimArr) = 0xFFFFFFFFu;  // free-running over 32 bits
  cm4::reg(kTim5 + kTimCr1) = kCr1Cen;
  clock_ = common::MicrosecondClock(kTim5CountsPerUs, cm4::reg(kTim5 + kTimCnt));
  usart_.start(0, kUsartPriority);
}

void QemuBoard::onSysTick() {
  // The motor runs the last period on the duty that was applied during it (none with the bridge
  // off).
  const float duty =
      bridge_.load(std::memory_order_relaxed) ? duty_.load(std::memory_order_relaxed) : 0.0f;
  plant_.step(duty, kTickSeconds);
  counts_.store(plant_.encoderCounts(), std::memory_order_relaxed);
  currentVolts_.store(plant_.codeVolts(plant_.currentSenseCode()), std::memory_order_relaxed);
  supplyVolts_.store(plant_.codeVolts(plant_.supplySenseCode()), std::memory_order_relaxed);
  currentClipped_.store(plant_.currentSenseClipped(), std::memory_order_relaxed);
  ticks_.fetch_add(1, std::memory_order_release);
}

void QemuBoard::snapshot(std::uint32_t& ticks, std::uint32_t& elapsed) {
  // With interrupts off the tick count cannot move. A reload that happened before the PENDSTSET
  // check belongs to a tick not yet counted: count it and read VAL again, after that reload.
  cm4::disableIrq();
  ticks = ticks_.load(std::memory_order_relaxed);
  std::uint32_t val = cm4::reg(cm4::kSysTickVal);
  if ((cm4::reg(cm4::kScbIcsr) & cm4::kIcsrPendStSet) != 0) {
    val = cm4::reg(cm4::kSysTickVal);
    ++ticks;
  }
  cm4::enableIrq();
  elapsed = kCyclesPerTick - 1u - val;  // SysTick counts down from LOAD
}

bool QemuBoard::readSense(hal::SenseReading& reading) {
  reading.currentVolts = currentVolts_.load(std::memory_order_relaxed);
  reading.supplyVolts = supplyVolts_.load(std::memory_order_relaxed);
  reading.currentClipped = currentClipped_.load(std::memory_order_relaxed);
  return true;
}

std::uint32_t QemuBoard::cycleCount() {
  std::uint32_t ticks = 0, elapsed = 0;
  snapshot(ticks, elapsed);
  return ticks * kCyclesPerTick + elapsed;  // wraps like DWT_CYCCNT
}

std::uint64_t QemuBoard::timeUs() {
  // From the main loop and the USART interrupt alike: one reader at a time.
  cm4::disableIrq();
  const std::uint64_t us = clock_.update(cm4::reg(kTim5 + kTimCnt));
  cm4::enableIrq();
  return us;
}

}  // namespace motorlab::firmware
