// The STM32F407G-DISC1 board (STM32F407VG, 8 MHz crystal X2 on the HSE, driven as a crystal: HSEON,
// no bypass, as ST's own Discovery examples do). Pin map
// (docs/hardware.md has the wiring):
//   PA2 / PA3   USART2 TX / RX, AF7: the host link at 115200 8N1
//   PB4 / PB5   TIM3 CH1 / CH2, AF2: encoder A / B (encoder mode 3, x4: 2000 counts/rev)
//   PE9         TIM1 CH1, AF1: H-bridge PWM, 20 kHz
//   PE11        H-bridge direction (high = reverse)
//   PE13        H-bridge enable (high = driving; low = outputs off, also on any fault)
//   PD12..PD15  LEDs green (heartbeat), orange (run active), red (fault), blue (link)
// Timers: TIM6 gives the 50 Hz control tick and, counting at 1 MHz, the microsecond clock;
// the DWT cycle counter times the control step. The independent watchdog (~100 ms) is kicked
// by every control step.
#pragma once

#include <atomic>
#include <cstdint>

#include "firmware/boards/common/stm32f4_usart.hpp"
#include "firmware/boards/stm32f407-disco/disco_logic.hpp"
#include "firmware/hal/board.hpp"

namespace motorlab::firmware {

class DiscoBoard final : public hal::Board {
 public:
  static constexpr std::uint32_t kPwmHz = 20000;
  static constexpr std::uint32_t kTickHz = 50;
  static constexpr std::uint32_t kTickUs = 1000000u / kTickHz;
  static constexpr std::uint32_t kBaud = 115200;
  static constexpr std::int32_t kCountsPerRev = 2000;  // 500 P/R, both edges of A and B

  // Clocks, GPIO, PWM (bridge disabled, 0 %), encoder, tick, USART2, DWT, then the watchdog.
  void start();
  const disco::ClockTree& clocks() const { return clocks_; }

  // hal::Board
  std::uint64_t timeUs() override;
  std::uint32_t cycleCount() override;
  std::uint32_t cyclesPerUs() override { return clocks_.sysclkHz / 1000000u; }
  void setDuty(float percent) override;
  std::int32_t encoderCounts() override;
  std::int32_t countsPerRev() override { return kCountsPerRev; }
  std::size_t serialRead(std::uint8_t* data, std::size_t capacity) override {
    return usart_.read(data, capacity);
  }
  std::size_t serialWrite(const std::uint8_t* data, std::size_t size) override {
    return usart_.write(data, size);
  }
  void kickWatchdog() override;
  void setLed(hal::Led led, bool on) override;

  bool takeTick() { return tickPending_.exchange(false, std::memory_order_acquire); }
  bool idle() const { return !tickPending_.load(std::memory_order_relaxed) && usart_.rxEmpty(); }

  void onTick();
  void onUsart() { usart_.onInterrupt(); }
  // Bridge off (enable low, 0 % PWM, TIM1 outputs disabled): callable from any context, also
  // before start().
  static void faultStop();

 private:
  static disco::ClockSource startClocks();

  disco::ClockTree clocks_{};
  std::uint32_t pwmReload_ = 0;
  disco::EncoderUnwrapper encoder_;
  std::atomic<std::uint32_t> ticks_{0};
  std::atomic<bool> tickPending_{false};
  stm32f4::Usart<512, 1024> usart_;
};

}  // namespace motorlab::firmware
