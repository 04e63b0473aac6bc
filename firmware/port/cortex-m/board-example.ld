/*
 * Example MEMORY block for a real board (an STM32F407-class Cortex-M4F: 1 MiB flash at 0x08000000, 128 KiB
 * SRAM at 0x20000000). Copy it, set the regions of your part, and link your board project with
 * -T board.ld -L firmware/port/cortex-m. Keep DP_STACK_SIZE at least twice the measured step stack.
 */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
DP_STACK_SIZE = 0x1000;
INCLUDE cortex-m.ld
