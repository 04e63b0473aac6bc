/**
 * @file dp_board_dwt.c
 * @brief Board layer for real Cortex-M3/M4/M7 hardware: DWT CYCCNT as the cost counter (core clock cycles).
 *
 * DWT (ARMv7-M ARM, C1.8): set DEMCR.TRCENA, unlock the DWT where a lock access register is implemented
 * (Cortex-M7), zero CYCCNT and set DWT_CTRL.CYCCNTENA. CYCCNT is 32 bit: at 216 MHz it wraps after 19.9 s,
 * far longer than one control step.
 *
 * Halt: with DP_BOARD_SEMIHOST=1 (the replay under a debug probe with semihosting on, e.g. OpenOCD
 * "arm semihosting enable") it exits through semihosting so the host script gets the status; otherwise it
 * stops at a breakpoint and spins.
 * DP_BOARD_CORE_HZ states the core clock for the report (default 168 MHz).
 */
#include "dp_board.h"

#ifndef DP_BOARD_SEMIHOST
#define DP_BOARD_SEMIHOST 1
#endif
#if DP_BOARD_SEMIHOST
#include "dp_semihost.h"
#endif

#ifndef DP_BOARD_CORE_HZ
#define DP_BOARD_CORE_HZ 168000000u
#endif

#define DEMCR (*(volatile uint32_t *)0xE000EDFCu)
#define DEMCR_TRCENA (1u << 24)
#define DWT_CTRL (*(volatile uint32_t *)0xE0001000u)
#define DWT_CTRL_CYCCNTENA (1u << 0)
#define DWT_CYCCNT (*(volatile uint32_t *)0xE0001004u)
#define DWT_LAR (*(volatile uint32_t *)0xE0001FB0u)
#define DWT_LAR_KEY 0xC5ACCE55u

void dp_board_init(void)
{
    DEMCR |= DEMCR_TRCENA;
    DWT_LAR = DWT_LAR_KEY; /* write-ignored where no lock is implemented */
    DWT_CYCCNT = 0u;
    DWT_CTRL |= DWT_CTRL_CYCCNTENA;
}

uint32_t dp_board_count(void)
{
    return DWT_CYCCNT;
}

uint32_t dp_board_counter_mask(void)
{
    return 0xFFFFFFFFu;
}

dp_board_counter_t dp_board_counter_kind(void)
{
    return DP_BOARD_COUNTER_CYCLES;
}

uint32_t dp_board_counter_hz(void)
{
    return DP_BOARD_CORE_HZ;
}

void dp_board_halt(int32_t code)
{
#if DP_BOARD_SEMIHOST
    dp_sh_exit(code);
#else
    (void)code;
    for (;;) {
        __asm__ volatile("bkpt 0");
    }
#endif
}
