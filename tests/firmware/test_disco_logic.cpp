// The Discovery board's pure logic on the host (firmware/boards/stm32f407-disco/disco_logic.hpp):
// the numbers that end up in RCC, TIM and USART registers, checked against RM0090's worked
// values and the limits the reference manual states.
#include <gtest/gtest.h>

#include <cstdint>

#include "firmware/boards/common/microsecond_clock.hpp"
#include "firmware/boards/stm32f407-disco/disco_logic.hpp"

namespace disco = motorlab::firmware::disco;

TEST(DiscoClocks, PllGives168MHzAnd48MHzFromHseAndHsi) {
  for (std::uint32_t in : {8000000u, 16000000u}) {
    const disco::PllConfig c = disco::pll168MHz(in);
    ASSERT_NE(c.m, 0u);
    EXPECT_EQ(in / c.m, 1000000u);  // VCO input in 1..2 MHz
    const std::uint32_t vco = in / c.m * c.n;
    EXPECT_GE(vco, 100000000u);
    EXPECT_LE(vco, 432000000u);
    EXPECT_EQ(disco::pllOutputHz(in, c), 168000000u);
    EXPECT_EQ(vco / c.q, 48000000u);  // USB OTG FS needs exactly 48 MHz
  }
  EXPECT_EQ(disco::pll168MHz(12500000u).m, 0u);  // not whole MHz: refused
}

TEST(DiscoClocks, PllcfgrFieldsMatchRm0090Layout) {
  // HSE 8 MHz: M = 8, N = 336, P = 2 (field 0), Q = 7, PLLSRC = 1.
  EXPECT_EQ(disco::pllcfgrFields(disco::pll168MHz(8000000u), true),
            8u | (336u << 6) | (0u << 16) | (1u << 22) | (7u << 24));
  // The reset value's fields (M = 16, N = 192, P = 2, Q = 4, HSI) would encode as 0x04003010.
  EXPECT_EQ(disco::pllcfgrFields(disco::PllConfig{16, 192, 2, 4}, false), 0x04003010u);
}

TEST(DiscoClocks, BusAndTimerClocks) {
  const disco::ClockTree pll = disco::clockTree(disco::ClockSource::kHsePll);
  EXPECT_EQ(pll.sysclkHz, 168000000u);
  EXPECT_EQ(pll.apb1Hz, 42000000u);         // APB1 maximum
  EXPECT_EQ(pll.apb2Hz, 84000000u);         // APB2 maximum
  EXPECT_EQ(pll.apb1TimerHz, 84000000u);    // x2 when the APB prescaler is not 1
  EXPECT_EQ(pll.apb2TimerHz, 168000000u);
  const disco::ClockTree hsi = disco::clockTree(disco::ClockSource::kHsi);
  EXPECT_EQ(hsi.sysclkHz, 16000000u);
  EXPECT_EQ(hsi.apb1TimerHz, 16000000u);  // prescaler 1: not doubled
  // QEMU 7.2's netduinoplus2: no RCC, the core at 168 MHz, TIM2-5 at 1 GHz.
  const disco::ClockTree qemu = disco::clockTree(disco::ClockSource::kNoRcc);
  EXPECT_EQ(qemu.sysclkHz, 168000000u);
  EXPECT_EQ(qemu.apb1TimerHz, 1000000000u);
  EXPECT_EQ(disco::flashWaitStates(168000000u), 5u);  // RM0090 Table 10, 2.7-3.6 V
  EXPECT_EQ(disco::flashWaitStates(30000000u), 0u);
  EXPECT_EQ(disco::flashWaitStates(30000001u), 1u);
}

TEST(DiscoUsart, BaudRateRegister) {
  // 115200 baud from APB1 = 42 MHz: USARTDIV 22.786 -> mantissa 22, fraction 13 (0x16D).
  EXPECT_EQ(disco::usartBrr(42000000u, 115200u), 0x16Du);
  // fPCLK = 16 MHz (the HSI fallback), 115200 baud: USARTDIV 8.6875 = 8 + 11/16 (0x8B).
  EXPECT_EQ(disco::usartBrr(16000000u, 115200u), 0x8Bu);
}

TEST(DiscoPwm, TwentyKilohertzTiming) {
  const disco::PwmTiming t = disco::pwmTiming(168000000u, 20000u);
  EXPECT_EQ(t.prescaler, 0u);
  EXPECT_EQ(t.reload, 8399u);  // 8400 counts per 50 us period
  const disco::PwmTiming slow = disco::pwmTiming(16000000u, 20000u);
  EXPECT_EQ(slow.reload, 799u);
  // A frequency a 16-bit counter cannot reach at prescaler 1 gets a prescaler.
  const disco::PwmTiming low = disco::pwmTiming(168000000u, 1000u);
  EXPECT_GT(low.prescaler, 0u);
  EXPECT_LE(low.reload, 0xFFFFu);
  EXPECT_EQ((low.prescaler + 1) * (low.reload + 1), 168000u);
}

TEST(DiscoPwm, DutyToCompareAndDirection) {
  const std::uint32_t arr = 8399;
  EXPECT_EQ(disco::bridgeCommand(0.0f, arr).compare, 0u);
  EXPECT_FALSE(disco::bridgeCommand(0.0f, arr).reverse);
  EXPECT_EQ(disco::bridgeCommand(50.0f, arr).compare, 4200u);
  EXPECT_EQ(disco::bridgeCommand(100.0f, arr).compare, 8400u);  // CCR > ARR: always high
  EXPECT_EQ(disco::bridgeCommand(-25.0f, arr).compare, 2100u);
  EXPECT_TRUE(disco::bridgeCommand(-25.0f, arr).reverse);
  EXPECT_EQ(disco::bridgeCommand(150.0f, arr).compare, 8400u);  // clipped
  EXPECT_EQ(disco::bridgeCommand(-150.0f, arr).compare, 8400u);
  EXPECT_EQ(disco::bridgeCommand(0.006f, arr).compare, 1u);  // rounded to the nearest count
  EXPECT_EQ(disco::bridgeCommand(0.005f, arr).compare, 0u);
  const disco::BridgeCommand nan = disco::bridgeCommand(__builtin_nanf(""), arr);
  EXPECT_EQ(nan.compare, 0u);
  EXPECT_FALSE(nan.reverse);
}

TEST(DiscoTick, ReloadGivesFiftyHertzOnEveryClock) {
  // An update every ARR + 1 counts of the prescaler-1 timer clock.
  EXPECT_EQ(disco::tickReload(84000000u, 50u), 1679999u);     // PLL: 84 MHz APB1 timers
  EXPECT_EQ(disco::tickReload(16000000u, 50u), 319999u);      // bare HSI
  EXPECT_EQ(disco::tickReload(1000000000u, 50u), 19999999u);  // QEMU's 1 GHz model
}

TEST(DiscoTick, MicrosecondClockExtendsTheCounterAcrossItsWrap) {
  motorlab::firmware::common::MicrosecondClock c(84, 0xFFFFFF00u);  // 84 counts per us, near the 32-bit wrap
  EXPECT_EQ(c.update(0xFFFFFF00u), 0u);
  EXPECT_EQ(c.update(0x00000054u), 4u);  // 0x100 + 0x54 = 340 counts = 4.05 us, wrapped
  std::uint32_t raw = 0x54u;
  for (int i = 0; i < 200; ++i) {  // 200 periods of 20 ms: 336 M counts, past the next wrap
    raw += 1680000u;
    c.update(raw);
  }
  EXPECT_EQ(c.update(raw), (340u + 200u * 1680000u) / 84u);
  motorlab::firmware::common::MicrosecondClock qemu(1000, 0);
  EXPECT_EQ(qemu.update(20000000u), 20000u);  // 20 ms at 1 GHz
  // Readings that each leave a remainder: the remainders carry, as one division of the total.
  motorlab::firmware::common::MicrosecondClock odd(84, 0);
  std::uint64_t total = 0;
  std::uint32_t at = 0;
  for (std::uint32_t i = 1; i <= 1000; ++i) {
    const std::uint32_t step = 83u * i + 41u;  // never a whole number of microseconds
    at += step;
    total += step;
    ASSERT_EQ(odd.update(at), total / 84u) << "reading " << i;
  }
}

TEST(DiscoEncoder, UnwrapsThe16BitCounterBothWays) {
  disco::EncoderUnwrapper e(65000);
  EXPECT_EQ(e.update(65000), 0);
  EXPECT_EQ(e.update(65535), 535);
  EXPECT_EQ(e.update(200), 535 + 1 + 200);  // forward across the wrap
  EXPECT_EQ(e.update(65000), 0);            // and back across it
  EXPECT_EQ(e.update(64000), -1000);
}

TEST(DiscoEncoder, LongRunsAccumulateBeyond16Bits) {
  // 10 minutes at the rig's top speed (14 467 counts/s) read at 50 Hz: 8.68 M counts.
  disco::EncoderUnwrapper e(0);
  std::uint16_t raw = 0;
  std::int32_t total = 0;
  for (int i = 0; i < 30000; ++i) {
    raw = static_cast<std::uint16_t>(raw + 289);
    total = e.update(raw);
  }
  EXPECT_EQ(total, 30000 * 289);
  for (int i = 0; i < 30000; ++i) {
    raw = static_cast<std::uint16_t>(raw - 289);
    total = e.update(raw);
  }
  EXPECT_EQ(total, 0);
}

TEST(DiscoEncoder, WrapsLikeA32BitCounter) {
  disco::EncoderUnwrapper e(0);
  std::uint16_t raw = 0;
  std::int32_t total = 0;
  // Drive the total past INT32_MAX in 30 000-count steps: it wraps to negative, no UB.
  for (std::int64_t done = 0; done <= 2147483647LL; done += 30000) {
    raw = static_cast<std::uint16_t>(raw + 30000);
    total = e.update(raw);
  }
  EXPECT_LT(total, 0);
}

// ---- Current and supply sensing: ADC1 + DMA2 (RM0090 §13, §10) ----------------------------------

TEST(DiscoSense, AdcClockStaysWithin36MHz) {
  // ADCPRE (ADC_CCR 17:16): PCLK2 / 2, 4, 6, 8.
  EXPECT_EQ(disco::adcPrescalerField(84000000u), 1u);  // /4: 21 MHz
  EXPECT_EQ(disco::adcClockHz(84000000u), 21000000u);
  EXPECT_EQ(disco::adcPrescalerField(16000000u), 0u);  // the HSI fallback: /2, 8 MHz
  EXPECT_EQ(disco::adcPrescalerField(72000000u), 0u);  // /2: exactly 36 MHz
  EXPECT_EQ(disco::adcPrescalerField(200000000u), 2u);  // /6: 33 MHz
  EXPECT_EQ(disco::adcPrescalerField(300000000u), 3u);  // beyond /8's reach: the largest divider
}

TEST(DiscoSense, RegularSequenceOfTwoChannels) {
  // SQR1.L = 1 (two conversions), SQR3: SQ1 = IN8 (PB0, the current), SQ2 = IN9 (PB1, supply).
  EXPECT_EQ(disco::adcSqr1Length(2), 0x00100000u);
  EXPECT_EQ(disco::adcSqr3(8, 9), 8u | (9u << 5));
  // SMPR2 holds channels 0-9 at 3 bits each (SMP8 at 26:24, SMP9 at 29:27); SMPR1 10-18.
  EXPECT_EQ(disco::adcSampleTimeField(8, 4), 4u << 24);
  EXPECT_EQ(disco::adcSampleTimeField(9, 4), 4u << 27);
  EXPECT_EQ(disco::adcSampleTimeField(11, 4), 4u << 3);
  EXPECT_EQ(disco::kAdcSampleCycles[disco::kAdcSampleCode], 84u);
  EXPECT_EQ(disco::adcConversionCycles(disco::kAdcSampleCode), 96u);  // + 12 at 12 bits
}

TEST(DiscoSense, ControlBitsForTriggeredScanWithCircularDma) {
  // CR1: SCAN (8), RES = 00. CR2: ADON (0), DMA (8), DDS (9), EXTSEL = 0001 TIM1_CC2 (27:24),
  // EXTEN = 01 rising (29:28); SWSTART and CONT stay 0 (the timer starts each scan).
  EXPECT_EQ(disco::kAdcCr1Scan, 0x00000100u);
  EXPECT_EQ(disco::kAdcCr2TriggeredScan, 0x11000301u);
  // DMA_SxCR: CHSEL 0 (ADC1 on DMA2 stream 0), PL high (10), MSIZE = PSIZE = 16 bits, MINC,
  // CIRC, DIR peripheral-to-memory (00), TCIE, HTIE; EN apart.
  EXPECT_EQ(disco::dmaStreamConfig(0), 0x00022D18u);
  EXPECT_EQ(disco::dmaStreamConfig(1) - disco::dmaStreamConfig(0), 1u << 25);
  EXPECT_EQ(disco::dmaStreamConfig(0) & disco::kDmaSxCrEn, 0u);
  // LISR/LIFCR stream 0: FEIF0 0, DMEIF0 2, TEIF0 3, HTIF0 4, TCIF0 5 (bit 1 reserved).
  EXPECT_EQ(disco::kDmaStream0All, 0x3Du);
  EXPECT_EQ(disco::kDmaStream0Errors | disco::kDmaStream0Half | disco::kDmaStream0Complete,
            disco::kDmaStream0All);
}

TEST(DiscoSense, ThePairConvertsWithinAPwmPeriod) {
  // 2 x 96 cycles at 21 MHz = 9.1 us < 50 us at 20 kHz: the next trigger finds the ADC idle.
  EXPECT_TRUE(disco::adcPairFitsPwmPeriod(84000000u, 20000u, disco::kAdcSampleCode));
  EXPECT_TRUE(disco::adcPairFitsPwmPeriod(16000000u, 20000u, disco::kAdcSampleCode));  // 24 us
  // 480-cycle sampling at the HSI's 8 MHz ADC clock would take 123 us: too slow.
  EXPECT_FALSE(disco::adcPairFitsPwmPeriod(16000000u, 20000u, 7));
}

TEST(DiscoSense, TriggerSitsInTheMiddleOfTheOnTime) {
  const std::uint32_t arr = 8399;
  EXPECT_EQ(disco::senseCompare(disco::bridgeCommand(50.0f, arr).compare, arr), 2100u);
  EXPECT_EQ(disco::senseCompare(disco::bridgeCommand(100.0f, arr).compare, arr), 4200u);
  EXPECT_EQ(disco::senseCompare(840, arr), 420u);  // 10 %: at 2.5 us of its 5 us on-time
  // No on-time (0 %, or 1 count): the middle of the period, never 0 (a PWM mode 2 reference at
  // CCR2 = 0 never rises, so nothing would convert).
  EXPECT_EQ(disco::senseCompare(0, arr), 4200u);
  EXPECT_EQ(disco::senseCompare(1, arr), 4200u);
  EXPECT_GE(disco::senseCompare(2, arr), 1u);
}

TEST(DiscoSense, AccumulatorAveragesBothHalvesIntoPinVolts) {
  disco::SenseAccumulator a;
  float current = -1, supply = -1;
  bool clipped = true;
  EXPECT_FALSE(a.take(3.0f, 12, current, supply, clipped));  // nothing converted yet
  EXPECT_EQ(current, -1.0f);
  // Interleaved (current, supply) as DMA writes them: two halves of two pairs.
  const volatile std::uint16_t first[] = {2048, 3276, 2050, 3278};
  const volatile std::uint16_t second[] = {2046, 3280, 2052, 3274};
  a.add(first, 2);
  a.add(second, 2);
  ASSERT_TRUE(a.take(3.0f, 12, current, supply, clipped));
  // Means 2049 and 3277 codes at 3 V / 4096.
  EXPECT_FLOAT_EQ(current, 2049.0f * 3.0f / 4096.0f);
  EXPECT_FLOAT_EQ(supply, 3277.0f * 3.0f / 4096.0f);
  EXPECT_FALSE(clipped);
  EXPECT_FALSE(a.take(3.0f, 12, current, supply, clipped));  // taken: a new period begins
  // A whole 20 ms period at full scale (400 pairs of 4095) fits the sums.
  const volatile std::uint16_t full[] = {4095, 4095};
  for (int i = 0; i < 400; ++i) a.add(full, 1);
  ASSERT_TRUE(a.take(3.0f, 12, current, supply, clipped));
  EXPECT_FLOAT_EQ(current, 4095.0f * 3.0f / 4096.0f);
  EXPECT_TRUE(clipped);
}

// The current sensor clipped when any of the period's current conversions read a rail of the
// 12-bit result (RM0090 §13.13.3, right-aligned: 0 and 4095), in either half of the buffer; the
// supply's rails do not count, and the next period starts unclipped.
TEST(DiscoSense, AccumulatorFlagsACurrentConversionAtEitherRail) {
  EXPECT_EQ(disco::kAdcFullScaleCode, (1u << 12) - 1u);
  disco::SenseAccumulator a;
  float current = 0, supply = 0;
  bool clipped = false;
  const volatile std::uint16_t inside[] = {1, 2000, 4094, 2000};
  const volatile std::uint16_t top[] = {3000, 2000, 4095, 2000};
  const volatile std::uint16_t bottom[] = {0, 2000, 10, 2000};
  const volatile std::uint16_t supplyAtRails[] = {2000, 0, 2000, 4095};
  a.add(inside, 2);
  a.add(inside, 2);
  ASSERT_TRUE(a.take(3.0f, 12, current, supply, clipped));
  EXPECT_FALSE(clipped) << "1 and 4094 are inside the range";
  a.add(inside, 2);
  a.add(top, 2);  // the second half's last conversion at full scale
  ASSERT_TRUE(a.take(3.0f, 12, current, supply, clipped));
  EXPECT_TRUE(clipped);
  a.add(bottom, 2);
  a.add(inside, 2);
  ASSERT_TRUE(a.take(3.0f, 12, current, supply, clipped));
  EXPECT_TRUE(clipped);
  a.add(supplyAtRails, 2);
  ASSERT_TRUE(a.take(3.0f, 12, current, supply, clipped));
  EXPECT_FALSE(clipped) << "the supply's rails are not the current's";
}
