/**
 * @file selftest_main.c
 * @brief Self-test of the cost counter: measures routines whose instruction count is known by construction
 *        (dp_cal.S) with the same code shape as the replay, and prints one line per case:
 *
 *     CAL empty|nop1000|nop2000 TICKS
 *     CASE name TICKS EXPECTED_INSTRUCTIONS
 *
 * tools/wcet/qemu.py --selftest converts the ticks with the replay's conversion and fails unless every case is
 * exact and repeatable. This is the evidence that a QEMU instruction count means what docs/wcet.md says.
 */
#include "dp_board.h"
#include "dp_cal.h"
#include "dp_semihost.h"

static void line(const char *tag, const char *name, uint32_t ticks, uint32_t expected)
{
    dp_sh_puts(tag);
    dp_sh_puts(" ");
    dp_sh_puts(name);
    dp_sh_puts(" ");
    dp_sh_putu(ticks);
    if (expected != 0u) {
        dp_sh_puts(" ");
        dp_sh_putu(expected);
    }
    dp_sh_puts("\n");
}

int main(void)
{
    dp_cal_t cal;
    int rep;

    dp_board_init();
    dp_cal_run(&cal);
    line("CAL", "empty", cal.empty, 0u);
    line("CAL", "nop1000", cal.nop1000, 0u);
    line("CAL", "nop2000", cal.nop2000, 0u);
    for (rep = 0; rep < 2; ++rep) {
        line("CASE", "empty", dp_cal_measure(dp_cal_empty), 1u);
        line("CASE", "nop1000", dp_cal_measure(dp_cal_nop1000), 1001u);
        line("CASE", "nop2000", dp_cal_measure(dp_cal_nop2000), 2001u);
        line("CASE", "loop100", dp_cal_measure(dp_cal_loop100), 203u);
        line("CASE", "mix", dp_cal_measure(dp_cal_mix), 124u);
    }
    dp_board_halt(0);
}
