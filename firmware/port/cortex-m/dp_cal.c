/**
 * @file dp_cal.c
 * @brief Counter calibration: every measurement in the replay has the shape t0 = count(); call; t1 = count(),
 *        so the overhead (the counter reads and the call) is the count of the same shape around dp_cal_empty.
 */
#include "dp_cal.h"
#include "dp_board.h"

uint32_t dp_cal_measure(void (*f)(void))
{
    uint32_t t0;
    uint32_t t1;
    t0 = dp_board_count();
    f();
    t1 = dp_board_count();
    return dp_board_elapsed(t0, t1);
}

void dp_cal_run(dp_cal_t *cal)
{
    (void)dp_cal_measure(dp_cal_empty);
    cal->empty = dp_cal_measure(dp_cal_empty);
    (void)dp_cal_measure(dp_cal_nop1000);
    cal->nop1000 = dp_cal_measure(dp_cal_nop1000);
    (void)dp_cal_measure(dp_cal_nop2000);
    cal->nop2000 = dp_cal_measure(dp_cal_nop2000);
}
