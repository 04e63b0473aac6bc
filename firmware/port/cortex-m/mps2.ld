/*
 * QEMU mps2-an386 (Cortex-M4F) and mps2-an500 (Cortex-M7): both map ZBT SSRAM1 at 0x00000000 (4 MiB, code;
 * QEMU loads the ELF there and takes SP and PC from the vector table at 0) and ZBT SSRAM2/3 at 0x20000000
 * (4 MiB, data).
 */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
INCLUDE cortex-m.ld
