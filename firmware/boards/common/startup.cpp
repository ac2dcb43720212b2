// Start-up code and vector table shared by the STM32F4 images (STM32F407 Discovery, and the
// STM32F405 that QEMU's netduinoplus2 emulates: the same core and the same vector layout).
//
// Reset: copy .data from flash, zero .bss, enable the FPU, run the static constructors,
// motorlab_main(). The FPU must be on before any code that may touch an FP register: everything
// after the CPACR write is compiled with -mfloat-abi=hard, so Reset_Handler itself does only
// integer work.
//
// Interrupts are weak aliases of Default_Handler; a board defines the ones it uses. An
// unexpected exception (a fault, an interrupt nobody enabled) stops the motor through the
// board's motorlab_fault_stop() and spins: on the Discovery board the independent watchdog then
// resets the MCU, in QEMU the image stays stopped for the debugger.
#include <cstdint>

#include "firmware/boards/common/cortex_m4.hpp"

namespace {
constexpr std::uint32_t kStackPaint = 0xDEADBEEF;
}

extern "C" {
// Linker script symbols (firmware/boards/common/stm32f4.ld).
extern std::uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sstack, _estack;
extern void (*__preinit_array_start[])();
extern void (*__preinit_array_end[])();
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();

// The board's firmware entry (C++ forbids calling main()): sets up and runs the main loop.
[[noreturn]] void motorlab_main();
// Provided by each board: puts the motor output in its safe state from any context.
void motorlab_fault_stop();

void Default_Handler() {
  motorlab_fault_stop();
  for (;;) {
  }
}

#define MOTORLAB_WEAK_HANDLER(name) void name() __attribute__((weak, alias("Default_Handler")))
MOTORLAB_WEAK_HANDLER(NMI_Handler);
MOTORLAB_WEAK_HANDLER(HardFault_Handler);
MOTORLAB_WEAK_HANDLER(MemManage_Handler);
MOTORLAB_WEAK_HANDLER(BusFault_Handler);
MOTORLAB_WEAK_HANDLER(UsageFault_Handler);
MOTORLAB_WEAK_HANDLER(SVC_Handler);
MOTORLAB_WEAK_HANDLER(DebugMon_Handler);
MOTORLAB_WEAK_HANDLER(PendSV_Handler);
MOTORLAB_WEAK_HANDLER(SysTick_Handler);
MOTORLAB_WEAK_HANDLER(USART2_IRQHandler);
MOTORLAB_WEAK_HANDLER(TIM2_IRQHandler);
MOTORLAB_WEAK_HANDLER(DMA2_Stream0_IRQHandler);
#undef MOTORLAB_WEAK_HANDLER

void Reset_Handler() {
  for (std::uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (std::uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  // Paint the unused stack so a debugger (or QEMU's monitor, `xp`) can read the high-water mark:
  // the lowest word that is no longer kStackPaint. The 6 KiB in stm32f4.ld were checked so.
  std::uint32_t* sp = nullptr;
  __asm volatile("mov %0, sp" : "=r"(sp));
  for (std::uint32_t* dst = &_sstack; dst < sp;) *dst++ = kStackPaint;
  // CPACR: CP10 and CP11 full access (PM0214 §4.6.1), then DSB/ISB so the next instruction
  // sees the FPU enabled.
  motorlab::firmware::cm4::setBits(motorlab::firmware::cm4::kScbCpacr,
                                   motorlab::firmware::cm4::kCpacrCp10Cp11Full);
  motorlab::firmware::cm4::dataSyncBarrier();
  for (auto f = __preinit_array_start; f < __preinit_array_end; ++f) (*f)();
  for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
  motorlab_main();
}

// The firmware never exits, so static destructors never run: registering them (which the
// compiler does for function-local statics with a destructor) is a no-op instead of newlib's
// atexit list.
void* __dso_handle = nullptr;
int __aeabi_atexit(void*, void (*)(void*), void*) {
  return 0;
}
// A pure virtual call is a firmware bug: treat it as a fault (libsupc++'s version would pull in
// abort() and the exit machinery).
void __cxa_pure_virtual() {
  Default_Handler();
}
}

// Nothing is ever deleted (no heap, DESIGN.md), but a class with a virtual destructor (hal::Board)
// gets a deleting destructor that names operator delete; this definition keeps newlib's free()
// out of the image. Reaching it is a bug, handled as a fault.
void operator delete(void*) noexcept {
  Default_Handler();
}
void operator delete(void*, unsigned int) noexcept {
  Default_Handler();
}

namespace {

using Handler = void (*)();
constexpr unsigned kIrqCount = 82;  // STM32F405/407 vector table, RM0090 §12.2 Table 61

struct VectorTable {
  const void* initialStack;
  Handler core[15];
  Handler irq[kIrqCount];
};

constexpr VectorTable makeTable() {
  VectorTable t{&_estack,
                {Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler, BusFault_Handler,
                 UsageFault_Handler, nullptr, nullptr, nullptr, nullptr, SVC_Handler,
                 DebugMon_Handler, nullptr, PendSV_Handler, SysTick_Handler},
                {}};
  for (auto& h : t.irq) h = Default_Handler;
  t.irq[28] = TIM2_IRQHandler;    // TIM2 global interrupt
  t.irq[38] = USART2_IRQHandler;  // USART2 global interrupt
  t.irq[56] = DMA2_Stream0_IRQHandler;  // DMA2 stream 0 (the ADC1 results)
  return t;
}

}  // namespace

// Placed at the start of flash (0x08000000, aliased at 0 on boot) by the linker script.
extern "C" __attribute__((section(".isr_vector"), used)) const VectorTable g_vectors = makeTable();
