// The QEMU board: `qemu-system-arm -M netduinoplus2` (STM32F405). QEMU 7.2 emulates the USARTs,
// SysTick and the NVIC but no RCC, GPIO, TIM1/8 or encoder interface, so this board:
// - skips the clock set-up (RCC reads return 0: waiting on a ready flag would hang) and runs on
//   QEMU's fixed 168 MHz core clock;
// - talks to the host on USART2 (QEMU's second -serial): RX by the RXNE interrupt (IRQ 38); TX
//   leaves at once, as QEMU transmits each DR write synchronously (common/stm32f4_usart.hpp);
// - ticks at 50 Hz from SysTick, and in that tick steps core/plant (float) as the motor with the
//   duty the device logic last set, so the motor runs in (emulated) real time like the rig;
// - counts cycles with SysTick (QEMU 7.2 has no DWT or DEMCR: "-d unimp" reports the PPB at
//   0xE0001000 unassigned and it reads 0); SysTick in plain QEMU follows the host's wall clock
//   and under -icount the instruction count;
// - tells time from TIM5 running free at QEMU's 1 GHz timer clock, not from counted SysTick
//   periods: when the host stalls QEMU, its SysTick drops the periods it missed, and a clock
//   made of them would lag (the link-loss deadline would come late in real time).
// firmware/app and core are the same code as on the Discovery board.
#pragma once

#include <atomic>
#include <cstdint>

#include "core/plant/plant.hpp"
#include "firmware/boards/common/microsecond_clock.hpp"
#include "firmware/boards/common/stm32f4_usart.hpp"
#include "firmware/hal/board.hpp"

namespace motorlab::firmware {

class QemuBoard final : public hal::Board {
 public:
  static constexpr std::uint32_t kCoreClockHz = 168000000;  // QEMU's stm32f405 SYSCLK
  static constexpr std::uint32_t kTickHz = 50;
  static constexpr std::uint32_t kCyclesPerTick = kCoreClockHz / kTickHz;
  static_assert(kCyclesPerTick - 1 <= cm4::kSysTickMaxLoad, "SysTick reload is 24 bits");

  // Starts SysTick and USART2; the plant starts at rest with the default rig parameters.
  void start();

  // hal::Board
  std::uint64_t timeUs() override;
  std::uint32_t cycleCount() override;
  std::uint32_t cyclesPerUs() override { return kCoreClockHz / 1000000u; }
  void setDuty(float percent) override { duty_.store(percent, std::memory_order_relaxed); }
  void setBridgeEnabled(bool on) override { bridge_.store(on, std::memory_order_relaxed); }
  std::int32_t encoderCounts() override { return counts_.load(std::memory_order_relaxed); }
  std::int32_t countsPerRev() override { return plant_.params().countsPerRev; }
  // The plant's ADC codes over the last tick's period.
  bool readSense(hal::SenseReading& reading) override;
  std::size_t serialRead(std::uint8_t* data, std::size_t capacity,
                         std::uint64_t& arrivedUs) override {
    return usart_.read(data, capacity, arrivedUs);
  }
  std::size_t serialWrite(const std::uint8_t* data, std::size_t size) override {
    return usart_.write(data, size);
  }
  std::uint32_t serialRxDropped() override { return usart_.rxOverruns(); }
  void kickWatchdog() override {}          // QEMU emulates no independent watchdog
  void setLed(hal::Led, bool) override {}  // nor GPIO: the LEDs have nowhere to go

  // Main loop: the ticks since the last call.
  std::uint32_t takeTick() {
    const std::uint32_t ticks = ticks_.load(std::memory_order_acquire);
    const std::uint32_t n = ticks - ticksTaken_;
    ticksTaken_ = ticks;
    return n;
  }
  // Main loop: true when there is nothing to do until the next interrupt.
  bool idle() const {
    return ticks_.load(std::memory_order_relaxed) == ticksTaken_ && usart_.rxEmpty();
  }

  // Interrupt handlers.
  void onSysTick();
  void onUsart() {
    usart_.onInterrupt([this] { return timeUs(); });
  }

 private:
  // The tick count and the cycles elapsed in the current tick, consistent with each other.
  void snapshot(std::uint32_t& ticks, std::uint32_t& elapsed);

  plant::Plant<float> plant_;
  std::atomic<float> duty_{0.0f};
  std::atomic<bool> bridge_{false};
  std::atomic<std::int32_t> counts_{0};
  // The ADC's means of the last period [V at the pins], written by the tick with the counts.
  std::atomic<float> currentVolts_{0.0f};
  std::atomic<float> supplyVolts_{0.0f};
  std::atomic<bool> currentClipped_{false};
  std::atomic<std::uint32_t> ticks_{0};
  std::uint32_t ticksTaken_ = 0;    // main loop only
  common::MicrosecondClock clock_;  // TIM5, read with interrupts off
  stm32f4::Usart<512, 1024> usart_;
};

}  // namespace motorlab::firmware
