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

// ---- Current and supply sensing: ADC1 + DMA2 (RM0090 §13 ADC, §10 DMA) ----------------------
// ADC1 converts two regular channels in scan mode, the current-sense pin then the supply
// divider's, at every TIM1 compare-2 event: TIM1 channel 2 (no pin: PE11 is a GPIO) runs in PWM
// mode 2, whose reference rises at CCR2, in the middle of the bridge's on-time, so a high-side
// sense output (VNH5019 CS, BTS7960 IS) reads the armature current and the ripple averages out.
// DMA2 stream 0 channel 0 (the ADC1 request, §10.3.3 Table 43) writes each result into a circular
// buffer and interrupts at each half, whose samples the interrupt adds to the period's sums; the
// control tick takes the sums. 20 kHz PWM: 400 pairs per 20 ms period.

// ADC_CCR.ADCPRE (§13.13.16, bits 17:16: PCLK2 / 2, 4, 6, 8): the smallest divider that keeps
// the ADC clock within 36 MHz (the datasheet's maximum at 2.4-3.6 V).
constexpr std::uint32_t adcPrescalerField(std::uint32_t apb2Hz) {
  for (std::uint32_t field = 0; field < 3; ++field) {
    if (apb2Hz / (2u * (field + 1u)) <= 36000000u) return field;
  }
  return 3;
}
constexpr std::uint32_t adcClockHz(std::uint32_t apb2Hz) {
  return apb2Hz / (2u * (adcPrescalerField(apb2Hz) + 1u));
}

// Sampling time codes of ADC_SMPRx (§13.13.4-5): 3, 15, 28, 56, 84, 112, 144, 480 cycles.
constexpr std::uint32_t kAdcSampleCycles[8] = {3, 15, 28, 56, 84, 112, 144, 480};
// 84 cycles (4 us at 21 MHz): the sense outputs' source impedance (a few kOhm behind an RC
// filter) settles within it.
constexpr std::uint32_t kAdcSampleCode = 4;
// One conversion at 12 bits: sampling + 12 cycles (§13.5).
constexpr std::uint32_t adcConversionCycles(std::uint32_t sampleCode) {
  return kAdcSampleCycles[sampleCode & 7u] + 12u;
}
// The two conversions end within a PWM period: the next trigger finds the ADC ready.
constexpr bool adcPairFitsPwmPeriod(std::uint32_t apb2Hz, std::uint32_t pwmHz,
                                    std::uint32_t sampleCode) {
  return 2u * adcConversionCycles(sampleCode) * static_cast<std::uint64_t>(pwmHz) <
         adcClockHz(apb2Hz);
}
// ADC_SMPR1 (channels 10-18) or ADC_SMPR2 (0-9): the field of one channel, 3 bits each.
constexpr std::uint32_t adcSampleTimeField(std::uint32_t channel, std::uint32_t code) {
  return code << (3u * (channel % 10u));
}
// ADC_SQR1.L (bits 23:20) = conversions - 1; ADC_SQR3: SQ1 bits 4:0, SQ2 bits 9:5.
constexpr std::uint32_t adcSqr1Length(std::uint32_t conversions) {
  return (conversions - 1u) << 20;
}
constexpr std::uint32_t adcSqr3(std::uint32_t first, std::uint32_t second) {
  return first | (second << 5);
}
// ADC_CR1 (§13.13.2): SCAN (bit 8), 12-bit resolution (RES = 00, bits 25:24).
inline constexpr std::uint32_t kAdcCr1Scan = 1u << 8;
// The largest 12-bit result (right-aligned, ADC_CR2.ALIGN = 0, §13.13.3): a conversion at it or
// at 0 is at a rail, where the pin's voltage may be beyond what the code says.
inline constexpr std::uint32_t kAdcFullScaleCode = 4095u;
// ADC_CR2 (§13.13.3): ADON (0), DMA (8), DDS (9: DMA requests go on after the last transfer,
// for a circular buffer), EXTSEL = 0001 TIM1_CC2 (bits 27:24, §13.6 Table 69), EXTEN = 01
// rising edge (bits 29:28).
inline constexpr std::uint32_t kAdcCr2Adon = 1u << 0;
inline constexpr std::uint32_t kAdcCr2TriggeredScan =
    kAdcCr2Adon | (1u << 8) | (1u << 9) | (1u << 24) | (1u << 28);

// DMA_SxCR (§10.5.5): CHSEL (27:25) = channel, PL (17:16) = high, MSIZE (14:13) and PSIZE
// (12:11) = 16 bits, MINC (10), CIRC (8), DIR (7:6) = peripheral to memory, TCIE (4), HTIE (3),
// EN (0) set separately, last.
constexpr std::uint32_t dmaStreamConfig(std::uint32_t channel) {
  return (channel << 25) | (2u << 16) | (1u << 13) | (1u << 11) | (1u << 10) | (1u << 8) |
         (1u << 4) | (1u << 3);
}
inline constexpr std::uint32_t kDmaSxCrEn = 1u << 0;
// DMA_LISR / DMA_LIFCR (§10.5.1, §10.5.3), stream 0: FEIF0 (0), DMEIF0 (2), TEIF0 (3), HTIF0
// (4), TCIF0 (5).
inline constexpr std::uint32_t kDmaStream0Half = 1u << 4;
inline constexpr std::uint32_t kDmaStream0Complete = 1u << 5;
inline constexpr std::uint32_t kDmaStream0Errors = (1u << 0) | (1u << 2) | (1u << 3);
inline constexpr std::uint32_t kDmaStream0All = 0x3Du;

// TIM1 CCR2, the conversions' trigger: the middle of the on-time (CCR1 / 2), at least count 1
// (a PWM mode 2 reference at CCR2 = 0 never rises) and, with no on-time at all, the middle of the
// period.
constexpr std::uint32_t senseCompare(std::uint32_t compare1, std::uint32_t reload) {
  if (compare1 < 2u) return (reload + 1u) / 2u;
  const std::uint32_t mid = compare1 / 2u;
  return mid > reload ? reload : mid;
}

// The sums of one control period's conversions, fed from the DMA interrupt (one half of the
// circular buffer at a time) and taken by the control step, and whether a current conversion
// read a rail (code 0 or kAdcFullScaleCode): the current sensor clipped.
class SenseAccumulator {
 public:
  // Adds `pairs` interleaved (current, supply) results.
  void add(const volatile std::uint16_t* samples, std::uint32_t pairs) {
    bool rail = false;
    for (std::uint32_t i = 0; i < pairs; ++i) {
      const std::uint16_t current = samples[2u * i];
      rail |= (current == 0u) | (current == kAdcFullScaleCode);  // no branch per sample
      current_ += current;
      supply_ += samples[2u * i + 1u];
    }
    currentClipped_ |= rail;
    count_ += pairs;
  }
  // The means since the last take as volts at the pins (code · vref / 2^bits) and whether the
  // current clipped, and a new period begins; false (nothing changed) when no conversion came.
  bool take(float vref, std::uint32_t bits, float& currentVolts, float& supplyVolts,
            bool& currentClipped) {
    if (count_ == 0) return false;
    const float scale = vref / (static_cast<float>(1u << bits) * static_cast<float>(count_));
    currentVolts = static_cast<float>(current_) * scale;
    supplyVolts = static_cast<float>(supply_) * scale;
    currentClipped = currentClipped_;
    current_ = supply_ = count_ = 0;
    currentClipped_ = false;
    return true;
  }

 private:
  std::uint32_t current_ = 0;  // 12-bit codes: 10^6 pairs before a sum could overflow
  std::uint32_t supply_ = 0;
  std::uint32_t count_ = 0;
  bool currentClipped_ = false;
};

}  // namespace motorlab::firmware::disco
