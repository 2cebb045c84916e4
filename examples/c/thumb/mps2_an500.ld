/* QEMU mps2-an500 (Cortex-M7): code in SSRAM1 at 0x0 (4 MB), data in SSRAM2/3 at 0x20000000
 * (4 MB). QEMU loads every ELF segment where it lies, so .data needs no copy at start. The C
 * library is newlib with semihosting (--specs=rdimon.specs): its crt0 clears .bss, sets up
 * the heap (`end` up to the stack) and calls main. */
ENTRY(Reset_Handler)

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

__stack_size = 64K;

SECTIONS
{
    .vectors : { KEEP(*(.vectors)) } > CODE
    .text :
    {
        *(.text .text.*)
        KEEP(*(.init)) KEEP(*(.fini))
    } > CODE
    .rodata : { *(.rodata .rodata.*) } > CODE
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > CODE
    .init_array :
    {
        PROVIDE_HIDDEN(__preinit_array_start = .);
        KEEP(*(.preinit_array))
        PROVIDE_HIDDEN(__preinit_array_end = .);
        PROVIDE_HIDDEN(__init_array_start = .);
        KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array))
        PROVIDE_HIDDEN(__init_array_end = .);
        PROVIDE_HIDDEN(__fini_array_start = .);
        KEEP(*(SORT(.fini_array.*))) KEEP(*(.fini_array))
        PROVIDE_HIDDEN(__fini_array_end = .);
    } > CODE
    .data : { *(.data .data.*) } > RAM
    .bss (NOLOAD) :
    {
        __bss_start__ = .;
        *(.bss .bss.*) *(COMMON)
        . = ALIGN(8);
        __bss_end__ = .;
    } > RAM
    end = .;
    _end = .;
    __end__ = .;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
    __stack = __stack_top;
    __heap_limit = __stack_top - __stack_size;
}
