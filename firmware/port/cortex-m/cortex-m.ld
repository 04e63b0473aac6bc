/*
 * holdfast Cortex-M section layout. INCLUDEd after a MEMORY block that defines the regions FLASH and RAM
 * (mps2.ld for the QEMU mps2-an386 / mps2-an500 machines; a board project supplies its own, see board-example.ld).
 * DP_STACK_SIZE is the main stack reserved at the top of RAM; the replay paints it to measure the step's
 * high-water mark, so it must be larger than the step's stack (the budget is 1.5 KiB).
 */
DP_STACK_SIZE = DEFINED(DP_STACK_SIZE) ? DP_STACK_SIZE : 0x2000;

ENTRY(Reset_Handler)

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
        *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
        . = ALIGN(4);
    } > FLASH

    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > FLASH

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
    } > RAM

    .stack (NOLOAD) : ALIGN(8)
    {
        _sstack = .;
        . = . + DP_STACK_SIZE;
        . = ALIGN(8);
        _estack = .;
    } > RAM

    /* No heap: holdfast allocates nothing. A reference to sbrk or malloc fails the link checks (tools/wcet). */

    /DISCARD/ : { *(.init) *(.fini) *(.init_array*) *(.fini_array*) *(.preinit_array*) }

    .ARM.attributes 0 : { *(.ARM.attributes) }
}
