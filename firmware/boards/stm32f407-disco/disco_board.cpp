#include "firmware/boards/stm32f407-disco/disco_board.hpp"

namespace motorlab::firmware {

namespace {

using cm4::clearBits;
using cm4::reg;
using cm4::setBits;

// ---- Addresses and bits, RM0090 (section per block) -----------------------------------------
// Memory map, §2.3 Table 1.
constexpr std::uint32_t kRcc = 0x40023800;
constexpr std::uint32_t kFlashIf = 0x40023C00;
constexpr std::uint32_t kGpioA = 0x40020000;
constexpr std::uint32_t kGpioB = 0x40020400;
constexpr std::uint32_t kGpioD = 0x40020C00;
constexpr std::uint32_t kGpioE = 0x40021000;
constexpr std::uint32_t kTim1 = 0x40010000;
constexpr std::uint32_t kTim2 = 0x40000000;
constexpr std::uint32_t kTim3 = 0x40000400;
constexpr std::uint32_t kTim5 = 0x40000C00;
constexpr std::uint32_t kIwdg = 0x40003000;
constexpr std::uint32_t kAdc1 = 0x40012000;
constexpr std::uint32_t kAdcCommon = 0x40012300;
constexpr std::uint32_t kDma2 = 0x40026400;
constexpr unsigned kTim2Irq = 28;         // TIM2 global interrupt, §12.2 Table 61
constexpr unsigned kDma2Stream0Irq = 56;  // DMA2 stream 0

// RCC, §7.3.
constexpr std::uint32_t kRccCr = kRcc + 0x00;
constexpr std::uint32_t kRccPllCfgr = kRcc + 0x04;
constexpr std::uint32_t kRccCfgr = kRcc + 0x08;
constexpr std::uint32_t kRccAhb1Enr = kRcc + 0x30;
constexpr std::uint32_t kRccApb1Enr = kRcc + 0x40;
constexpr std::uint32_t kRccApb2Enr = kRcc + 0x44;
constexpr std::uint32_t kCrHsiRdy = 1u << 1;
constexpr std::uint32_t kCrHseOn = 1u << 16, kCrHseRdy = 1u << 17;
constexpr std::uint32_t kCrPllOn = 1u << 24, kCrPllRdy = 1u << 25;
constexpr std::uint32_t kPllCfgrReserved = 0xF0BC8000;  // bits 15, 18-21, 23, 28-31: keep
constexpr std::uint32_t kCfgrSwMask = 3u << 0, kCfgrSwPll = 2u << 0;
constexpr std::uint32_t kCfgrSwsMask = 3u << 2, kCfgrSwsPll = 2u << 2;
constexpr std::uint32_t kCfgrHpreMask = 0xFu << 4;                             // AHB /1 = 0
constexpr std::uint32_t kCfgrPpre1Mask = 7u << 10, kCfgrPpre1Div4 = 5u << 10;  // APB1 /4
constexpr std::uint32_t kCfgrPpre2Mask = 7u << 13, kCfgrPpre2Div2 = 4u << 13;  // APB2 /2
constexpr std::uint32_t kAhb1GpioA = 1u << 0, kAhb1GpioB = 1u << 1, kAhb1GpioD = 1u << 3,
                        kAhb1GpioE = 1u << 4, kAhb1Dma2 = 1u << 22;
constexpr std::uint32_t kApb1Tim2 = 1u << 0, kApb1Tim3 = 1u << 1, kApb1Tim5 = 1u << 3,
                        kApb1Usart2 = 1u << 17;
constexpr std::uint32_t kApb2Tim1 = 1u << 0, kApb2Adc1 = 1u << 8;
// Polls of a ready flag before giving up. HSE start-up is ~2 ms typical; at the 16 MHz HSI a
// poll takes a few cycles, so this is some 50-100 ms: long enough for any crystal, short enough
// that a board without one still comes up on the HSI.
constexpr std::uint32_t kReadyPolls = 400000;

// FLASH_ACR, §3.9.1.
constexpr std::uint32_t kFlashAcr = kFlashIf + 0x00;
constexpr std::uint32_t kAcrLatencyMask = 7u << 0;
constexpr std::uint32_t kAcrPrftEn = 1u << 8, kAcrIcEn = 1u << 9, kAcrDcEn = 1u << 10;

// GPIO, §8.4.
constexpr std::uint32_t kModer = 0x00, kPupdr = 0x0C, kOspeedr = 0x08, kBsrr = 0x18, kAfrl = 0x20,
                        kAfrh = 0x24;
enum class PinMode : std::uint32_t { kInput = 0, kOutput = 1, kAlternate = 2, kAnalog = 3 };
enum class Pull : std::uint32_t { kNone = 0, kUp = 1 };
constexpr std::uint32_t kSpeedHigh = 2;

// Timers: TIM1 §17.4, TIM2-5 §18.4 (same offsets where the registers exist).
constexpr std::uint32_t kTimCr1 = 0x00, kTimSmcr = 0x08, kTimDier = 0x0C, kTimSr = 0x10,
                        kTimEgr = 0x14, kTimCcmr1 = 0x18, kTimCcer = 0x20, kTimCnt = 0x24,
                        kTimPsc = 0x28, kTimArr = 0x2C, kTimCcr1 = 0x34, kTimCcr2 = 0x38,
                        kTimBdtr = 0x44;
constexpr std::uint32_t kCr1Cen = 1u << 0, kCr1Arpe = 1u << 7;
constexpr std::uint32_t kDierUie = 1u << 0, kEgrUg = 1u << 0;
constexpr std::uint32_t kTimFreeRunning = 0xFFFFFFFFu;  // TIM2/TIM5 ARR: the 32-bit range
constexpr std::uint32_t kSmcrEncoderMode3 = 3u << 0;  // SMS = 011: count on TI1 and TI2 edges
// CCMR1 input: CC1S = 01 (IC1 on TI1), CC2S = 01 (IC2 on TI2), IC1F = IC2F = 0011 (f_CK_INT,
// N = 8: 95 ns at 84 MHz, far below the 34 us between edges at the rig's top speed).
constexpr std::uint32_t kCcmr1EncoderInputs = (1u << 0) | (3u << 4) | (1u << 8) | (3u << 12);
// CCMR1 output: OC1M = 110 (PWM mode 1), OC1PE (CCR1 preloaded, updates at the period end);
// channel 2, the ADC's trigger: OC2M = 111 (PWM mode 2: the reference rises at CCR2), OC2PE.
constexpr std::uint32_t kCcmr1Pwm1 = (6u << 4) | (1u << 3);
constexpr std::uint32_t kCcmr1AdcTrigger = (7u << 12) | (1u << 11);
constexpr std::uint32_t kCcerCc1e = 1u << 0, kCcerCc2e = 1u << 4;

// ADC, §13.13: ADC1's registers and the common control register (ADC_CCR, base + 0x304).
constexpr std::uint32_t kAdcCr1 = 0x04, kAdcCr2 = 0x08, kAdcSmpr2 = 0x10, kAdcSqr1 = 0x2C,
                        kAdcSqr3 = 0x34, kAdcDr = 0x4C;
constexpr std::uint32_t kAdcCcr = kAdcCommon + 0x04;
constexpr std::uint32_t kAdcCcrPrescalerShift = 16;
constexpr std::uint32_t kAdcChannelCurrent = 8, kAdcChannelSupply = 9;  // PB0, PB1
// The ADC's reference: VREF+ = VDD = 3 V on the Discovery board; 12-bit results.
constexpr float kAdcReferenceVolts = 3.0f;
constexpr std::uint32_t kAdcBits = 12;

// DMA, §10.5: DMA2's interrupt status and clear registers, stream 0's registers.
constexpr std::uint32_t kDmaLisr = kDma2 + 0x00, kDmaLifcr = kDma2 + 0x08;
constexpr std::uint32_t kDmaS0Cr = kDma2 + 0x10, kDmaS0Ndtr = kDma2 + 0x14,
                        kDmaS0Par = kDma2 + 0x18, kDmaS0M0ar = kDma2 + 0x1C;
constexpr std::uint32_t kDmaAdc1Channel = 0;  // DMA2 stream 0 channel 0, §10.3.3 Table 43
constexpr std::uint32_t kBdtrMoe = 1u << 15;  // TIM1/8 only: main output enable

// IWDG, §21.4: KR keys, PR (prescaler), RLR (reload).
constexpr std::uint32_t kIwdgKr = kIwdg + 0x00, kIwdgPr = kIwdg + 0x04, kIwdgRlr = kIwdg + 0x08;
constexpr std::uint32_t kKeyUnlock = 0x5555, kKeyReload = 0xAAAA, kKeyStart = 0xCCCC;
// LSI ~32 kHz / 32 (PR = 3) = ~1 ms per count; 100 counts = ~100 ms (68-188 ms over the LSI's
// 17-47 kHz spread): five missed control ticks at worst.
constexpr std::uint32_t kIwdgPrDiv32 = 3, kIwdgReload = 100;

// Pins.
constexpr unsigned kPinUsartTx = 2, kPinUsartRx = 3;  // GPIOA, AF7
constexpr unsigned kPinEncA = 4, kPinEncB = 5;        // GPIOB, AF2 (TIM3)
constexpr unsigned kPinPwm = 9;                       // GPIOE, AF1 (TIM1_CH1)
constexpr unsigned kPinSenseCurrent = 0, kPinSenseSupply = 1;  // GPIOB, analog (ADC12_IN8/9)
constexpr unsigned kPinDir = 11, kPinEnable = 13;     // GPIOE outputs
constexpr unsigned kPinLedFirst = 12;                 // GPIOD 12..15
constexpr std::uint32_t kAfUsart2 = 7, kAfTim3 = 2, kAfTim1 = 1;

// Priorities (0 = most urgent): no byte lost while the tick runs; the ADC's half-buffer is summed
// within the millisecond before DMA comes back to it.
constexpr std::uint8_t kUsartPriority = 1;
constexpr std::uint8_t kSensePriority = 1;
constexpr std::uint8_t kTickPriority = 2;

void pinMode(std::uint32_t port, unsigned pin, PinMode mode, Pull pull = Pull::kNone) {
  reg(port + kModer) =
      (reg(port + kModer) & ~(3u << (2 * pin))) | (static_cast<std::uint32_t>(mode) << (2 * pin));
  reg(port + kPupdr) =
      (reg(port + kPupdr) & ~(3u << (2 * pin))) | (static_cast<std::uint32_t>(pull) << (2 * pin));
}
void pinAlternate(std::uint32_t port, unsigned pin, std::uint32_t af, Pull pull = Pull::kNone) {
  const std::uint32_t afr = port + (pin < 8 ? kAfrl : kAfrh);
  const unsigned shift = 4 * (pin % 8);
  reg(afr) = (reg(afr) & ~(0xFu << shift)) | (af << shift);
  reg(port + kOspeedr) = (reg(port + kOspeedr) & ~(3u << (2 * pin))) | (kSpeedHigh << (2 * pin));
  pinMode(port, pin, PinMode::kAlternate, pull);
}
void pinWrite(std::uint32_t port, unsigned pin, bool high) {
  reg(port + kBsrr) = high ? (1u << pin) : (1u << (pin + 16));  // atomic set/reset
}
bool waitFor(std::uint32_t address, std::uint32_t mask, std::uint32_t value) {
  for (std::uint32_t i = 0; i < kReadyPolls; ++i) {
    if ((reg(address) & mask) == value) return true;
  }
  return false;
}

}  // namespace

disco::ClockSource DiscoBoard::startClocks() {
  // After reset the core runs on the 16 MHz HSI, so HSIRDY reads 1 on every chip; 0 means no
  // RCC is there at all (QEMU): its clocks are fixed, nothing to start.
  if ((reg(kRccCr) & kCrHsiRdy) == 0) return disco::ClockSource::kNoRcc;
  // Try the 8 MHz HSE; fall back to the HSI as PLL input if it does not start, and stay on the
  // bare HSI if the PLL does not lock.
  setBits(kRccCr, kCrHseOn);
  const bool hse = waitFor(kRccCr, kCrHseRdy, kCrHseRdy);
  if (!hse) clearBits(kRccCr, kCrHseOn);
  const disco::PllConfig pll = disco::pll168MHz(hse ? 8000000u : 16000000u);
  reg(kRccPllCfgr) = (reg(kRccPllCfgr) & kPllCfgrReserved) | disco::pllcfgrFields(pll, hse);
  setBits(kRccCr, kCrPllOn);
  if (!waitFor(kRccCr, kCrPllRdy, kCrPllRdy)) {
    clearBits(kRccCr, kCrPllOn);
    return disco::ClockSource::kHsi;
  }
  // Wait states before the clock goes up (§3.5.1); the new latency must read back first.
  // The voltage scale is already scale 1 out of reset (PWR_CR.VOS = 1, §5.4.1), as 168 MHz needs.
  const std::uint32_t latency = disco::flashWaitStates(168000000u);
  reg(kFlashAcr) = (reg(kFlashAcr) & ~kAcrLatencyMask) | latency | kAcrPrftEn | kAcrIcEn | kAcrDcEn;
  if (!waitFor(kFlashAcr, kAcrLatencyMask, latency)) return disco::ClockSource::kHsi;
  reg(kRccCfgr) = (reg(kRccCfgr) & ~(kCfgrHpreMask | kCfgrPpre1Mask | kCfgrPpre2Mask)) |
                  kCfgrPpre1Div4 | kCfgrPpre2Div2;
  reg(kRccCfgr) = (reg(kRccCfgr) & ~kCfgrSwMask) | kCfgrSwPll;
  if (!waitFor(kRccCfgr, kCfgrSwsMask, kCfgrSwsPll)) {
    // Still on the HSI: undo the prescalers so the bus clocks are what ClockTree says.
    clearBits(kRccCfgr, kCfgrSwMask | kCfgrPpre1Mask | kCfgrPpre2Mask);
    return disco::ClockSource::kHsi;
  }
  return hse ? disco::ClockSource::kHsePll : disco::ClockSource::kHsiPll;
}

void DiscoBoard::start() {
  faultStop();
  clocks_ = disco::clockTree(startClocks());

  setBits(kRccAhb1Enr, kAhb1GpioA | kAhb1GpioB | kAhb1GpioD | kAhb1GpioE | kAhb1Dma2);
  setBits(kRccApb1Enr, kApb1Tim2 | kApb1Tim3 | kApb1Tim5 | kApb1Usart2);
  setBits(kRccApb2Enr, kApb2Tim1 | kApb2Adc1);
  cm4::dataSyncBarrier();  // the enables take effect before the first peripheral write

  // LEDs and the bridge's control pins: outputs, low (bridge disabled).
  for (unsigned i = 0; i < 4; ++i) {
    pinWrite(kGpioD, kPinLedFirst + i, false);
    pinMode(kGpioD, kPinLedFirst + i, PinMode::kOutput);
  }
  pinWrite(kGpioE, kPinDir, false);
  pinWrite(kGpioE, kPinEnable, false);
  pinMode(kGpioE, kPinDir, PinMode::kOutput);
  pinMode(kGpioE, kPinEnable, PinMode::kOutput);

  // PWM: TIM1 CH1, edge-aligned PWM mode 1, 0 % until the device logic sets a duty.
  const disco::PwmTiming pwm = disco::pwmTiming(clocks_.apb2TimerHz, kPwmHz);
  pwmReload_ = pwm.reload;
  reg(kTim1 + kTimPsc) = pwm.prescaler;
  reg(kTim1 + kTimArr) = pwm.reload;
  reg(kTim1 + kTimCcr1) = 0;
  reg(kTim1 + kTimCcr2) = disco::senseCompare(0, pwm.reload);
  reg(kTim1 + kTimCcmr1) = kCcmr1Pwm1 | kCcmr1AdcTrigger;
  reg(kTim1 + kTimCcer) = kCcerCc1e | kCcerCc2e;
  reg(kTim1 + kTimEgr) = kEgrUg;  // load PSC/ARR/CCR1 now
  reg(kTim1 + kTimBdtr) = kBdtrMoe;
  reg(kTim1 + kTimCr1) = kCr1Arpe | kCr1Cen;
  pinAlternate(kGpioE, kPinPwm, kAfTim1);  // the bridge stays disabled until a run

  // Encoder: TIM3 in encoder mode 3 over the full 16-bit range; pull-ups for open-collector
  // encoder outputs.
  reg(kTim3 + kTimArr) = 0xFFFF;
  reg(kTim3 + kTimCcmr1) = kCcmr1EncoderInputs;
  reg(kTim3 + kTimSmcr) = kSmcrEncoderMode3;
  reg(kTim3 + kTimCr1) = kCr1Cen;
  pinAlternate(kGpioB, kPinEncA, kAfTim3, Pull::kUp);
  pinAlternate(kGpioB, kPinEncB, kAfTim3, Pull::kUp);
  encoder_ = disco::EncoderUnwrapper(static_cast<std::uint16_t>(reg(kTim3 + kTimCnt)));

  // Current and supply sensing: ADC1 at every PWM period, DMA2 into the circular buffer.
  if (clocks_.source != disco::ClockSource::kNoRcc) startSensing();

  // USART2 on PA2/PA3 (RX pulled up so an unconnected line reads idle).
  pinAlternate(kGpioA, kPinUsartTx, kAfUsart2);
  pinAlternate(kGpioA, kPinUsartRx, kAfUsart2, Pull::kUp);
  usart_.start(disco::usartBrr(clocks_.apb1Hz, kBaud), kUsartPriority);

  // The microsecond clock: TIM5 free-running over 32 bits at the APB1 timer clock (PSC 0).
  reg(kTim5 + kTimArr) = kTimFreeRunning;
  reg(kTim5 + kTimCr1) = kCr1Cen;
  clock_ = common::MicrosecondClock(clocks_.apb1TimerHz / 1000000u, reg(kTim5 + kTimCnt));

  // DWT cycle counter for the control step's solve time, where it runs.
  setBits(cm4::kDemcr, cm4::kDemcrTrcEna);
  reg(cm4::kDwtCycCnt) = 0;
  setBits(cm4::kDwtCtrl, cm4::kDwtCtrlCycCntEna);
  const std::uint32_t before = reg(cm4::kDwtCycCnt);
  cm4::dataSyncBarrier();
  cycleCounter_ = reg(cm4::kDwtCycCnt) != before;

  // 50 Hz tick: TIM2's update every ARR + 1 counts (PSC 0). The ARR write comes last: it arms
  // QEMU's model, which needs the interrupt and the counter enabled by then.
  reg(kTim2 + kTimSr) = 0;
  reg(kTim2 + kTimDier) = kDierUie;
  cm4::nvicEnable(kTim2Irq, kTickPriority);
  reg(kTim2 + kTimCr1) = kCr1Cen;
  tickReload_ = disco::tickReload(clocks_.apb1TimerHz, kTickHz);
  reg(kTim2 + kTimArr) = tickReload_;

  // Watchdog last: from here a control step must run at least every ~100 ms.
  reg(kIwdgKr) = kKeyUnlock;
  reg(kIwdgPr) = kIwdgPrDiv32;
  reg(kIwdgRlr) = kIwdgReload;
  reg(kIwdgKr) = kKeyStart;
}

void DiscoBoard::startSensing() {
  pinMode(kGpioB, kPinSenseCurrent, PinMode::kAnalog);
  pinMode(kGpioB, kPinSenseSupply, PinMode::kAnalog);
  reg(kAdcCcr) = (reg(kAdcCcr) & ~(3u << kAdcCcrPrescalerShift)) |
                 (disco::adcPrescalerField(clocks_.apb2Hz) << kAdcCcrPrescalerShift);
  reg(kAdc1 + kAdcCr1) = disco::kAdcCr1Scan;  // 12 bits
  reg(kAdc1 + kAdcSmpr2) = disco::adcSampleTimeField(kAdcChannelCurrent, disco::kAdcSampleCode) |
                           disco::adcSampleTimeField(kAdcChannelSupply, disco::kAdcSampleCode);
  reg(kAdc1 + kAdcSqr1) = disco::adcSqr1Length(2);
  reg(kAdc1 + kAdcSqr3) = disco::adcSqr3(kAdcChannelCurrent, kAdcChannelSupply);
  // DMA2 stream 0 (disabled at reset): ADC1_DR -> the buffer, circular, both halves interrupt.
  reg(kDmaLifcr) = disco::kDmaStream0All;
  reg(kDmaS0Par) = kAdc1 + kAdcDr;
  reg(kDmaS0M0ar) = reinterpret_cast<std::uint32_t>(&senseBuffer_[0]);
  reg(kDmaS0Ndtr) = sizeof senseBuffer_ / sizeof senseBuffer_[0];
  reg(kDmaS0Cr) = disco::dmaStreamConfig(kDmaAdc1Channel);
  setBits(kDmaS0Cr, disco::kDmaSxCrEn);
  cm4::nvicEnable(kDma2Stream0Irq, kSensePriority);
  // The ADC last: from here each TIM1 compare 2 converts the pair.
  reg(kAdc1 + kAdcCr2) = disco::kAdcCr2TriggeredScan;
  sensing_ = true;
}

void DiscoBoard::onSenseDma() {
  const std::uint32_t status = reg(kDmaLisr) & disco::kDmaStream0All;
  reg(kDmaLifcr) = status;
  if ((status & disco::kDmaStream0Errors) != 0) {
    // A transfer error disables the stream (§10.3.16): the readings stop, the estimator that
    // needs them faults on the missing reading.
    sensing_ = false;
    return;
  }
  // The half DMA has just finished, while it fills the other.
  constexpr std::uint32_t kHalf = 2u * kSensePairsPerHalf;
  if ((status & disco::kDmaStream0Half) != 0) sense_.add(&senseBuffer_[0], kSensePairsPerHalf);
  if ((status & disco::kDmaStream0Complete) != 0)
    sense_.add(&senseBuffer_[kHalf], kSensePairsPerHalf);
}

bool DiscoBoard::readSense(hal::SenseReading& reading) {
  cm4::disableIrq();
  const bool ok = sensing_ && sense_.take(kAdcReferenceVolts, kAdcBits, reading.currentVolts,
                                          reading.supplyVolts, reading.currentClipped);
  cm4::enableIrq();
  return ok;
}

void DiscoBoard::faultStop() {
  reg(kGpioE + kBsrr) = 1u << (kPinEnable + 16);
  reg(kTim1 + kTimCcr1) = 0;
  clearBits(kTim1 + kTimBdtr, kBdtrMoe);
}

void DiscoBoard::onTick() {
  reg(kTim2 + kTimSr) = 0;  // clear UIF (rc_w0)
  const auto now = static_cast<std::uint32_t>(reg(kTim5 + kTimCnt));
  const std::uint32_t tick = ticks_.fetch_add(1, std::memory_order_release) + 1;
  // Keep the tick in phase with the microsecond clock. TIM2 and TIM5 count the same APB1 timer
  // clock, so on silicon the phase stays within the interrupt latency and ARR is never written.
  // QEMU 7.2 re-arms TIM2 from the moment its timer callback ran, plus its counter offset, so
  // each of its periods comes out long by a varying amount: the reload is shortened by the
  // phase error, which keeps the rate at 50 Hz with bounded jitter instead of drifting slow.
  const std::uint32_t period = tickReload_ + 1u;
  if (tick == 1) {
    tickEpoch_ = now - period;
    return;
  }
  const auto phase = static_cast<std::int32_t>(now - (tickEpoch_ + tick * period));
  const auto tolerance = static_cast<std::int32_t>(period / 1000u);  // 0.1 %: 20 us
  const auto limit = static_cast<std::int32_t>(period / 4u);         // ARR stays above CNT
  if (phase > tolerance || phase < -tolerance) {
    const std::int32_t correction = phase > limit ? limit : (phase < -limit ? -limit : phase);
    reg(kTim2 + kTimArr) =
        static_cast<std::uint32_t>(static_cast<std::int32_t>(tickReload_) - correction);
  }
}

std::uint64_t DiscoBoard::timeUs() {
  // From the main loop and the USART interrupt alike: one reader at a time.
  cm4::disableIrq();
  const std::uint64_t us = clock_.update(reg(kTim5 + kTimCnt));
  cm4::enableIrq();
  return us;
}

std::uint32_t DiscoBoard::cycleCount() {
  return cycleCounter_ ? reg(cm4::kDwtCycCnt) : reg(kTim5 + kTimCnt);
}

std::uint32_t DiscoBoard::cyclesPerUs() {
  return (cycleCounter_ ? clocks_.sysclkHz : clocks_.apb1TimerHz) / 1000000u;
}

void DiscoBoard::setBridgeEnabled(bool on) {
  pinWrite(kGpioE, kPinEnable, on);
}

void DiscoBoard::setDuty(float percent) {
  const disco::BridgeCommand c = disco::bridgeCommand(percent, pwmReload_);
  pinWrite(kGpioE, kPinDir, c.reverse);
  reg(kTim1 + kTimCcr1) = c.compare;  // preloaded: takes effect at the next PWM period
  reg(kTim1 + kTimCcr2) = disco::senseCompare(c.compare, pwmReload_);  // in the new on-time
}

std::int32_t DiscoBoard::encoderCounts() {
  // QEMU has no encoder interface (its TIM3 counts time): the wheel reads as at rest.
  if (clocks_.source == disco::ClockSource::kNoRcc) return 0;
  return encoder_.update(static_cast<std::uint16_t>(reg(kTim3 + kTimCnt)));
}

void DiscoBoard::kickWatchdog() {
  reg(kIwdgKr) = kKeyReload;
}

void DiscoBoard::setLed(hal::Led led, bool on) {
  const auto index = static_cast<unsigned>(led);
  if (index < 4) pinWrite(kGpioD, kPinLedFirst + index, on);
}

}  // namespace motorlab::firmware
