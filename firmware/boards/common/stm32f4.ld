/* Memory map of the STM32F405/407 (RM0090 §2.3 Table 1, §2.3.1): 1 MiB flash at 0x08000000,
 * 128 KiB SRAM (SRAM1 112 KiB + SRAM2 16 KiB, contiguous) at 0x20000000, 64 KiB CCM data RAM at
 * 0x10000000 (CPU only, no DMA). QEMU 7.2's netduinoplus2 (STM32F405) maps flash and SRAM but
 * not CCM, so the images leave CCM unused.
 *
 * The main stack lives at the bottom of SRAM and grows down towards 0x1FFFFFFF (system memory,
 * read-only, then reserved): an overflow faults instead of overwriting .data/.bss. Its size is
 * fixed here and counts against the 32 KiB RAM budget (DESIGN.md "Budgets"). */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

/* Main stack. The deepest path is a retune from the main loop: poll -> handleFrame ->
 * apply(SET_MODEL) -> Mpc::setup (2.7 KiB frame) -> buildPredictionMatrices, about 4.6 KiB by
 * -fstack-usage (GCC 12, -Os), plus the USART and tick interrupts on top with their FPU
 * context (~0.3 KiB). Measured: 4 320 bytes high-water (the painted stack read through QEMU's
 * monitor after tests/e2e's HELLO, excitation, SET_MODEL/SET_MPC and closed loop). 6 KiB
 * leaves ~1.8 KiB. */
__stack_size = 6K;

SECTIONS
{
  .isr_vector : ALIGN(4)
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text : ALIGN(4)
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  .init_array : ALIGN(4)
  {
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .stack (NOLOAD) : ALIGN(8)
  {
    _sstack = .;
    . += __stack_size;
    _estack = .;
  } > RAM

  _sidata = LOADADDR(.data);
  .data : ALIGN(4)
  {
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH

  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM AT > RAM  /* no load address in flash: QEMU's ELF loader would zero-fill it there */

  /* No heap: nothing defines end/_end, so an sbrk-based allocator cannot link. */
  /DISCARD/ : { *(.note.GNU-stack) *(.gnu_debuglink) }
}
