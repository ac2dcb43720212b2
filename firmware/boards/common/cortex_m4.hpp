// Cortex-M4 core peripherals shared by the STM32F4 boards: SysTick, NVIC, SCB (CPACR, ICSR)
// and the DWT cycle counter. Addresses and bits from ST PM0214 (STM32F4 programming manual)
// and the ARMv7-M Architecture Reference Manual (ARM DDI 0403), cited per block.
#pragma once

#include <cstdint>

namespace motorlab::firmware::cm4 {

// A memory-mapped 32-bit register.
inline volatile std::uint32_t& reg(std::uint32_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

// Read-modify-write without C++20's deprecated compound assignment on volatile.
inline void setBits(std::uint32_t address, std::uint32_t bits) {
  reg(address) = reg(address) | bits;
}
inline void clearBits(std::uint32_t address, std::uint32_t bits) {
  reg(address) = reg(address) & ~bits;
}

// SysTick, PM0214 §4.5 (STK_CTRL, STK_LOAD, STK_VAL).
inline constexpr std::uint32_t kSysTickCtrl = 0xE000E010;
inline constexpr std::uint32_t kSysTickLoad = 0xE000E014;
inline constexpr std::uint32_t kSysTickVal = 0xE000E018;
inline constexpr std::uint32_t kSysTickEnable = 1u << 0;
inline constexpr std::uint32_t kSysTickTickInt = 1u << 1;
inline constexpr std::uint32_t kSysTickClkSourceCpu = 1u << 2;  // processor clock, not HCLK/8
inline constexpr std::uint32_t kSysTickMaxLoad = 0x00FFFFFF;    // 24-bit reload value

// NVIC, PM0214 §4.3: ISER0..7 (set-enable), IPR0..59 (one priority byte per IRQ; the STM32F4
// implements the top 4 bits).
inline constexpr std::uint32_t kNvicIser = 0xE000E100;
inline constexpr std::uint32_t kNvicIpr = 0xE000E400;
inline void nvicEnable(unsigned irq, std::uint8_t priority) {
  *reinterpret_cast<volatile std::uint8_t*>(kNvicIpr + irq) =
      static_cast<std::uint8_t>(priority << 4);
  reg(kNvicIser + 4u * (irq / 32u)) = 1u << (irq % 32u);
}

// SCB, PM0214 §4.4: ICSR (PENDSTSET: a SysTick exception is pending), SHPR3 (SysTick priority
// in bits 31:24), CPACR (§4.6.1: CP10/CP11 full access enables the FPU).
inline constexpr std::uint32_t kScbIcsr = 0xE000ED04;
inline constexpr std::uint32_t kIcsrPendStSet = 1u << 26;
inline constexpr std::uint32_t kScbShpr3 = 0xE000ED20;
inline constexpr std::uint32_t kScbCpacr = 0xE000ED88;
inline constexpr std::uint32_t kCpacrCp10Cp11Full = (3u << 20) | (3u << 22);

// Debug: DEMCR.TRCENA (ARMv7-M ARM §C1.6.5) powers the DWT; DWT_CTRL.CYCCNTENA starts
// DWT_CYCCNT, DWT_CTRL.NOCYCCNT says the counter is not implemented (§C1.8.7).
inline constexpr std::uint32_t kDemcr = 0xE000EDFC;
inline constexpr std::uint32_t kDemcrTrcEna = 1u << 24;
inline constexpr std::uint32_t kDwtCtrl = 0xE0001000;
inline constexpr std::uint32_t kDwtCycCnt = 0xE0001004;
inline constexpr std::uint32_t kDwtCtrlCycCntEna = 1u << 0;
inline constexpr std::uint32_t kDwtCtrlNoCycCnt = 1u << 25;

inline void disableIrq() {
  __asm volatile("cpsid i" ::: "memory");
}
inline void enableIrq() {
  __asm volatile("cpsie i" ::: "memory");
}
// Sleeps until an interrupt is pending; with PRIMASK set the interrupt wakes the core but runs
// only after enableIrq(), which closes the check-then-sleep race of the main loop.
inline void waitForInterrupt() {
  __asm volatile("wfi" ::: "memory");
}
inline void dataSyncBarrier() {
  __asm volatile("dsb 0xF\n isb 0xF" ::: "memory");
}

}  // namespace motorlab::firmware::cm4
