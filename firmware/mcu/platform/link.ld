/* Memory of the MCU images (firmware/mcu). The regions ARE the budget of docs/mcu.md: code and
 * constants in 256 KiB of flash, static data (.data, .bss, TLS) in 64 KiB of RAM, the stack in its
 * own 16 KiB. The linker refuses an image that does not fit. On qemu's mps2-an386 flash is its
 * SSRAM1 at 0x0, RAM its SSRAM2 at 0x20000000. There is no heap region: nothing may allocate. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   (rw)  : ORIGIN = 0x20000000, LENGTH = 64K
  STACK (rw)  : ORIGIN = 0x20010000, LENGTH = 16K
}
ENTRY(uwb_mcu_reset)

SECTIONS
{
  .text : {
    KEEP(*(.vectors))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT_BY_INIT_PRIORITY(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH
  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  /* .data then .tdata: one block copied from flash at reset. */
  .data : ALIGN(8) {
    __data_start = .;
    *(.data .data.*)
  } > RAM AT > FLASH
  .tdata : ALIGN(8) {
    __tls_base = .;
    *(.tdata .tdata.*)
    __data_end = .;
  } > RAM AT > FLASH
  __data_source = LOADADDR(.data);
  /* .tbss then .bss: one block zeroed at reset. ld does not advance the location counter over a
   * .tbss section (thread-local zero data takes no room in the static image), so .tbss_space
   * reserves its bytes. picolibc's _set_tls wants __arm32_tls_tcb_offset: the 8-byte ARM TCB,
   * rounded up to the TLS alignment. */
  .tbss (NOLOAD) : ALIGN(8) {
    __bss_start = .;
    *(.tbss .tbss.*)
  } > RAM
  __arm32_tls_tcb_offset = MAX(8, MAX(ALIGNOF(.tdata), ALIGNOF(.tbss)));
  .tbss_space (NOLOAD) : {
    . = ADDR(.tbss) + SIZEOF(.tbss);
  } > RAM
  .bss (NOLOAD) : ALIGN(8) {
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > RAM

  .stack (NOLOAD) : {
    __stack_bottom = .;
    . = ORIGIN(STACK) + LENGTH(STACK);
    __stack_top = .;
  } > STACK

  /DISCARD/ : { *(.ARM.attributes.discarded) }
}
