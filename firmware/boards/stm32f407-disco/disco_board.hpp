// The STM32F407G-DISC1 board (STM32F407VG, 8 MHz crystal X2 on the HSE, driven as a crystal: HSEON,
// no bypass, as ST's own Discovery examples do). Pin map
// (docs/hardware.md has the wiring):
//   PA2 / PA3   USART2 TX / RX, AF7: the host link at 115200 8N1
//   PB4 / PB5   TIM3 CH1 / CH2, AF2: encoder A / B (encoder mode 3, x4: 2000 counts/rev)
//   PE9         TIM1 CH1, AF1: H-bridge PWM, 20 kHz
//   PB0 / PB1   ADC1 IN8 / IN9, analog: the current-sense output / the supply divider
//   PE11        H-bridge direction (high = reverse)
//   PE13        H-bridge enable (high = driving; low = outputs off, also on any fault)
//   PD12..PD15  LEDs green (heartbeat), orange (run active), red (fault), blue (link)
// Timers: TIM2's update event is the 50 Hz control tick; TIM5 runs free as the microsecond
// clock (the device's time and the stamps of received bytes); the DWT cycle counter times the
// control step. ADC1 converts the current sense and the supply at every PWM period, in the middle
// of the on-time (TIM1 compare 2), and DMA2 stream 0 moves the results into a circular buffer
// whose halves the DMA interrupt sums (disco_logic.hpp). The independent watchdog (~100 ms) is kicked by every control step. The bridge
// is enabled only while the device drives the motor.
//
// The same image runs in QEMU 7.2 (-M netduinoplus2, USART2 on the second -serial). QEMU models
// TIM2-5 but not TIM6, and neither the RCC, GPIO, TIM1/3 functions nor the DWT, so the board
// recognises a missing RCC (disco::ClockSource::kNoRcc) and then takes QEMU's fixed clocks,
// reads no encoder (the counts stay 0: the wheel at rest), starts no ADC (QEMU has no DMA model:
// no sensing) and times the step with TIM5. Two
// quirks of QEMU 7.2's timer model shape the set-up on every board: it re-arms the update after
// ARR plus its counter offset (from its reset, or from the last PSC, CNT or EGR.UG write), and
// its CNT does not wrap at ARR. So the image leaves PSC at its reset value 0, writes none of
// them, arms TIM2 with its ARR write last, reads time from TIM5 counting freely over 32 bits,
// and keeps TIM2 in phase with TIM5 (onTick()). On silicon that is the plain RM0090 set-up, an
// update every ARR + 1 counts, and the phase never needs correcting.
#pragma once

#include <atomic>
#include <cstdint>

#include "firmware/boards/common/microsecond_clock.hpp"
#include "firmware/boards/common/stm32f4_usart.hpp"
#include "firmware/boards/stm32f407-disco/disco_logic.hpp"
#include "firmware/hal/board.hpp"

namespace motorlab::firmware {

class DiscoBoard final : public hal::Board {
 public:
  static constexpr std::uint32_t kPwmHz = 20000;
  static constexpr std::uint32_t kTickHz = 50;
  static constexpr std::uint32_t kBaud = 115200;
  static constexpr std::int32_t kCountsPerRev = 2000;  // 500 P/R, both edges of A and B

  // Clocks, GPIO, PWM (bridge disabled, 0 %), encoder, tick, USART2, DWT, then the watchdog.
  void start();
  const disco::ClockTree& clocks() const { return clocks_; }

  // hal::Board
  std::uint64_t timeUs() override;
  std::uint32_t cycleCount() override;
  std::uint32_t cyclesPerUs() override;
  void setDuty(float percent) override;
  std::int32_t encoderCounts() override;
  std::int32_t countsPerRev() override { return kCountsPerRev; }
  void setBridgeEnabled(bool on) override;
  bool readSense(hal::SenseReading& reading) override;
  std::size_t serialRead(std::uint8_t* data, std::size_t capacity,
                         std::uint64_t& arrivedUs) override {
    return usart_.read(data, capacity, arrivedUs);
  }
  std::size_t serialWrite(const std::uint8_t* data, std::size_t size) override {
    return usart_.write(data, size);
  }
  std::uint32_t serialRxDropped() override { return usart_.rxOverruns(); }
  void kickWatchdog() override;
  void setLed(hal::Led led, bool on) override;

  // Main loop: the ticks since the last call; true in idle() when none is pending.
  std::uint32_t takeTick() {
    const std::uint32_t ticks = ticks_.load(std::memory_order_acquire);
    const std::uint32_t n = ticks - ticksTaken_;
    ticksTaken_ = ticks;
    return n;
  }
  bool idle() const {
    return ticks_.load(std::memory_order_relaxed) == ticksTaken_ && usart_.rxEmpty();
  }

  void onTick();
  void onUsart() {
    usart_.onInterrupt([this] { return timeUs(); });
  }
  void onSenseDma();
  // Bridge off (enable low, 0 % PWM, TIM1 outputs disabled): callable from any context, also
  // before start().
  static void faultStop();

 private:
  static disco::ClockSource startClocks();
  void startSensing();

  // ADC results, (current, supply) pairs, as DMA2 writes them: two halves of one millisecond.
  static constexpr std::uint32_t kSensePairsPerHalf = kPwmHz / 1000u;
  volatile std::uint16_t senseBuffer_[2u * 2u * kSensePairsPerHalf]{};
  disco::SenseAccumulator sense_;  // the DMA interrupt's and readSense()'s, interrupts off
  bool sensing_ = false;           // the ADC runs and no DMA error stopped it

  disco::ClockTree clocks_{};
  std::uint32_t pwmReload_ = 0;
  disco::EncoderUnwrapper encoder_;
  common::MicrosecondClock clock_;  // TIM5, read with interrupts off
  bool cycleCounter_ = false;      // DWT CYCCNT runs (not in QEMU: TIM5 counts instead)
  std::uint32_t tickReload_ = 0;   // TIM2 ARR for one control period
  std::uint32_t tickEpoch_ = 0;    // TIM5 count of tick 0 (the tick interrupt only)
  std::atomic<std::uint32_t> ticks_{0};
  std::uint32_t ticksTaken_ = 0;  // main loop only
  stm32f4::Usart<512, 1024> usart_;
};

}  // namespace motorlab::firmware
