/**
 * @file dp_semihost.h
 * @brief ARM semihosting (BKPT 0xAB) for the QEMU replay image: console text, host files, command line, exit code.
 *
 * Semihosting traps into the debugger or emulator; on a board without a debugger attached the BKPT faults, so
 * only the QEMU image (and a board under a debug probe) links this file. None of it is part of the firmware.
 *
 * Every call is synchronous and costs one trap; the replay buffers its I/O so that traps stay outside the
 * measured regions.
 */
#ifndef DP_SEMIHOST_H
#define DP_SEMIHOST_H

#include <stdint.h>
#include <stddef.h>

/** Open modes of SYS_OPEN (ISO C fopen equivalents). */
#define DP_SH_MODE_RB 1u /**< "rb" */
#define DP_SH_MODE_WB 5u /**< "wb" */

/** Write a NUL-terminated string to the host console (SYS_WRITE0). */
void dp_sh_puts(const char *s);

/** Write an unsigned decimal number to the host console. */
void dp_sh_putu(uint32_t v);

/** Open a host file (SYS_OPEN). Returns the handle (>= 0) or -1. */
int32_t dp_sh_open(const char *path, uint32_t mode);

/** Read up to len bytes (SYS_READ). Returns the number of bytes read (0 at end of file), or -1 on error. */
int32_t dp_sh_read(int32_t fd, void *buf, size_t len);

/** Write len bytes (SYS_WRITE). Returns 0 on success, -1 on error. */
int32_t dp_sh_write(int32_t fd, const void *buf, size_t len);

/** Close a host file (SYS_CLOSE). */
void dp_sh_close(int32_t fd);

/**
 * Copy the command line (SYS_GET_CMDLINE; QEMU: the -semihosting-config arg=... words joined by spaces) into
 * buf. Returns its length, or -1 on error.
 */
int32_t dp_sh_cmdline(char *buf, size_t len);

/** Stop the emulator with an exit status (SYS_EXIT_EXTENDED: QEMU exits with code). Does not return. */
void dp_sh_exit(int32_t code) __attribute__((noreturn));

#endif /* DP_SEMIHOST_H */
