/**
 * @file dp_board.h
 * @brief Board layer of the Cortex-M port: a free-running cost counter and a halt. Two implementations:
 *
 *  - dp_board_dwt.c: the DWT cycle counter (CYCCNT, 32 bit, core clock) of a real Cortex-M3/M4/M7. QEMU does not
 *    implement the DWT (CYCCNT reads 0), so this one is for hardware only.
 *  - dp_board_qemu.c: SysTick on the processor clock, 24 bit. Under QEMU -icount shift=N,align=off,sleep=off
 *    virtual time advances 2^N ns per executed instruction, so a SysTick difference is an exact, repeatable
 *    instruction count times (2^N ns x SYSCLK); the replay calibrates the ratio at start-up (tools/wcet).
 *
 * Both count up: elapsed = dp_board_elapsed(start, end) handles one wrap of the counter's width.
 */
#ifndef DP_BOARD_H
#define DP_BOARD_H

#include <stdint.h>

/** What the counter counts (reported in the replay's output header). */
typedef enum {
    DP_BOARD_COUNTER_ICOUNT = 1, /**< QEMU SysTick under -icount: ticks proportional to instructions */
    DP_BOARD_COUNTER_CYCLES = 2  /**< DWT CYCCNT: core clock cycles on real hardware */
} dp_board_counter_t;

/** Halt reasons (exit status under semihosting). */
#define DP_BOARD_HALT_RETURNED 120 /**< main() returned */
#define DP_BOARD_HALT_FAULT 121    /**< an unexpected exception (HardFault, ...) */

/** Start the counter. Call once before the first dp_board_count(). */
void dp_board_init(void);

/** Current counter value (counts up; wraps at dp_board_counter_mask()). Inline-cheap: one load and one op. */
uint32_t dp_board_count(void);

/** Counter wrap mask: 0xFFFFFF (SysTick) or 0xFFFFFFFF (CYCCNT). */
uint32_t dp_board_counter_mask(void);

/** Counter kind. */
dp_board_counter_t dp_board_counter_kind(void);

/** Nominal counter frequency in Hz as configured (SysTick: the machine's SYSCLK; DWT: the core clock). */
uint32_t dp_board_counter_hz(void);

/** Stop: exit the emulator (semihosting) with code, or on hardware breakpoint and spin. Does not return. */
void dp_board_halt(int32_t code) __attribute__((noreturn));

/** end - start modulo the counter width. Valid if less than one full wrap elapsed. */
static inline uint32_t dp_board_elapsed(uint32_t start, uint32_t end)
{
    return (end - start) & dp_board_counter_mask();
}

#endif /* DP_BOARD_H */
