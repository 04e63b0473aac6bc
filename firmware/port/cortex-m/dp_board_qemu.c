/**
 * @file dp_board_qemu.c
 * @brief Board layer for QEMU mps2-an386 (Cortex-M4F) / mps2-an500 (Cortex-M7): SysTick as the cost counter,
 *        semihosting exit as the halt.
 *
 * SysTick (ARMv7-M ARM, B3.3) runs from the processor clock (CLKSOURCE = 1), reload 0xFFFFFF, no interrupt.
 * It counts down; dp_board_count() returns the up-counting complement so that all boards count the same way.
 * On the mps2 machines SYSCLK is 25 MHz; under -icount shift=N one instruction is 2^N ns, i.e.
 * 2^N * 25e6 / 1e9 ticks (3.2 at N = 7, the shift the tools use): no rounding loss once divided back.
 */
#include "dp_board.h"
#include "dp_semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_CLKSOURCE (1u << 2)
#define SYST_MASK 0x00FFFFFFu
#define MPS2_SYSCLK_HZ 25000000u

void dp_board_init(void)
{
    SYST_CSR = 0u;
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u; /* any write clears the counter; it reloads on the next tick */
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_CLKSOURCE;
}

uint32_t dp_board_count(void)
{
    return SYST_MASK - SYST_CVR;
}

uint32_t dp_board_counter_mask(void)
{
    return SYST_MASK;
}

dp_board_counter_t dp_board_counter_kind(void)
{
    return DP_BOARD_COUNTER_ICOUNT;
}

uint32_t dp_board_counter_hz(void)
{
    return MPS2_SYSCLK_HZ;
}

void dp_board_halt(int32_t code)
{
    dp_sh_exit(code);
}
