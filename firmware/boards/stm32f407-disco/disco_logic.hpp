// The Discovery board's pure logic: arithmetic between physical quantities and register
// values, with no register access, so tests/firmware builds and checks it on the host.
#pragma once

#include <cstdint>

namespace motorlab::firmware::disco {

// ---- Clocks (RM0090 §7.3.2 RCC_PLLCFGR, §7.2 "Clocks") --------------------------------------
// f_VCO = f_in / M * N, SYSCLK = f_VCO / P, USB/SDIO = f_VCO / Q. Constraints: 1 <= f_in/M <= 2
// MHz (2 MHz recommended for jitter, 1 MHz used here so 8 MHz and 16 MHz both divide exactly),
// 100 <= f_VCO <= 432 MHz, SYSCLK <= 168 MHz, the 48 MHz clock <= 48 MHz.
struct PllConfig {
  std::uint32_t m = 0;  // 2..63
  std::uint32_t n = 0;  // 50..432
  std::uint32_t p = 0;  // 2, 4, 6 or 8
  std::uint32_t q = 0;  // 2..15
};

// The PLL factors for 168 MHz SYSCLK and 48 MHz from an input of whole MHz (8 MHz HSE or the
// 16 MHz HSI fallback); m = 0 when the input cannot give 1 MHz.
constexpr PllConfig pll168MHz(std::uint32_t inputHz) {
  if (inputHz % 1000000u != 0 || inputHz / 1000000u < 2 || inputHz / 1000000u > 63) return {};
  return PllConfig{inputHz / 1000000u, 336, 2, 7};  // 1 MHz * 336 = 336 MHz; /2 = 168; /7 = 48
}
constexpr std::uint32_t pllOutputHz(std::uint32_t inputHz, const PllConfig& c) {
  return c.m == 0 ? 0 : inputHz / c.m * c.n / c.p;
}
// RCC_PLLCFGR fields: PLLM 5:0, PLLN 14:6, PLLP 17:16 as (P/2 - 1), PLLSRC 22, PLLQ 27:24.
constexpr std::uint32_t pllcfgrFields(const PllConfig& c, bool fromHse) {
  return c.m | (c.n << 6) | ((c.p / 2u - 1u) << 16) | ((fromHse ? 1u : 0u) << 22) | (c.q << 24);
}

// The bus clocks the firmware runs on, from the clock set-up's outcome.
//   kHsePll, kHsiPll  the PLL at 168 MHz from the 8 MHz crystal or the 16 MHz HSI
//   kHsi              the bare 16 MHz HSI (the PLL did not lock)
//   kNoRcc            no RCC answers: RCC_CR reads 0, which silicon never does (HSION and HSIRDY
//                     are set out of reset, RM0090 §7.3.1). QEMU 7.2's netduinoplus2 maps the
//                     RCC as unimplemented; its core runs at a fixed 168 MHz and its TIM2-5 count
//                     at 1 GHz (hw/arm/stm32f405_soc.c, the timers' "clock-frequency").
enum class ClockSource : std::uint8_t { kHsePll, kHsiPll, kHsi, kNoRcc };
struct ClockTree {
  ClockSource source = ClockSource::kHsi;
  std::uint32_t sysclkHz = 16000000;  // = HCLK (AHB prescaler 1)
  std::uint32_t apb1Hz = 16000000;    // <= 42 MHz
  std::uint32_t apb2Hz = 16000000;    // <= 84 MHz
  // Timer clocks: twice the APB clock when its prescaler is not 1 (RM0090 §7.2).
  std::uint32_t apb1TimerHz = 16000000;  // TIM2-7, TIM12-14
  std::uint32_t apb2TimerHz = 16000000;  // TIM1, TIM8-11
};
// With the PLL at 168 MHz: APB1 = HCLK/4 = 42 MHz, APB2 = HCLK/2 = 84 MHz (their maxima).
constexpr ClockTree clockTree(ClockSource source) {
  switch (source) {
    case ClockSource::kHsePll:
    case ClockSource::kHsiPll:
      return ClockTree{source, 168000000, 42000000, 84000000, 84000000, 168000000};
    case ClockSource::kNoRcc:
      return ClockTree{source, 168000000, 42000000, 84000000, 1000000000, 1000000000};
    default:
      return ClockTree{};
  }
}

// Flash wait states for HCLK at 2.7-3.6 V (RM0090 §3.5.1 Table 10): one per 30 MHz.
constexpr std::uint32_t flashWaitStates(std::uint32_t hclkHz) {
  return (hclkHz - 1u) / 30000000u;
}

// ---- USART (RM0090 §30.3.4) ------------------------------------------------------------------
// BRR for oversampling by 16: USARTDIV = fck / (16 baud) as 12.4 fixed point, which is
// fck / baud rounded to the nearest integer.
constexpr std::uint32_t usartBrr(std::uint32_t fckHz, std::uint32_t baud) {
  return (fckHz + baud / 2u) / baud;
}

// ---- PWM (RM0090 §17.3.10, PWM mode 1, edge-aligned, up-counting) ----------------------------
// The output is high while CNT < CCR; with ARR + 1 counts per period, CCR = ARR + 1 is 100 %.
struct PwmTiming {
  std::uint32_t prescaler = 0;  // PSC
  std::uint32_t reload = 0;     // ARR
};
// The timing for a PWM frequency with the finest resolution a 16-bit counter allows.
constexpr PwmTiming pwmTiming(std::uint32_t timerHz, std::uint32_t pwmHz) {
  const std::uint32_t counts = timerHz / pwmHz;  // per period, at prescaler 1
  const std::uint32_t prescaler = (counts - 1u) / 65536u;
  return PwmTiming{prescaler, counts / (prescaler + 1u) - 1u};
}

struct BridgeCommand {
  std::uint32_t compare = 0;  // CCR
  bool reverse = false;       // the direction pin
};
// Duty [%] (-100..100, sign = direction; NaN and out-of-range are clipped, NaN to 0) to the
// compare value, rounded to the nearest count.
constexpr BridgeCommand bridgeCommand(float dutyPercent, std::uint32_t reload) {
  if (!(dutyPercent == dutyPercent)) return {};  // NaN: stop
  const bool reverse = dutyPercent < 0.0f;
  float magnitude = reverse ? -dutyPercent : dutyPercent;
  if (magnitude > 100.0f) magnitude = 100.0f;
  const float counts = magnitude * static_cast<float>(reload + 1u) / 100.0f;
  return BridgeCommand{static_cast<std::uint32_t>(counts + 0.5f), reverse};
}

// ---- Control tick (RM0090 §18, TIM2-5) ---------------------------------------------------------
// The tick is TIM2's update event with the prescaler left at 1 (PSC = 0, its reset value) and
// the 32-bit auto-reload at one control period's counts: an update every (ARR + 1) counts.
constexpr std::uint32_t tickReload(std::uint32_t timerHz, std::uint32_t tickHz) {
  return timerHz / tickHz - 1u;
}

// ---- Encoder (RM0090 §18.3.12, encoder mode 3: x4, 500 P/R -> 2000 counts/rev) ---------------
// The timer's 16-bit counter extended to 32 bits: each reading adds the signed 16-bit
// difference since the previous one, which is right as long as the shaft moves less than 32767
// counts between readings (the rig's 434 rpm is 14.5 k counts/s; the device reads at 50 Hz).
// The result wraps like a 32-bit counter, as hal::Board specifies.
class EncoderUnwrapper {
 public:
  explicit EncoderUnwrapper(std::uint16_t first = 0) : last_(first) {}
  std::int32_t update(std::uint16_t raw) {
    const auto delta = static_cast<std::int16_t>(static_cast<std::uint16_t>(raw - last_));
    last_ = raw;
    total_ = static_cast<std::uint32_t>(
        total_ + static_cast<std::uint32_t>(static_cast<std::int32_t>(delta)));
    return static_cast<std::int32_t>(total_);
  }

 private:
  std::uint16_t last_;
  std::uint32_t total_ = 0;  // unsigned: wraps without undefined behaviour
};

}  // namespace motorlab::firmware::disco
