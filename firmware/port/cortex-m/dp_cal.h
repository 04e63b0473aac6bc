/**
 * @file dp_cal.h
 * @brief Calibration routines of known instruction count (dp_cal.S) and the measured-call helpers.
 */
#ifndef DP_CAL_H
#define DP_CAL_H

#include <stdint.h>

void dp_cal_empty(void);
void dp_cal_nop1000(void);
void dp_cal_nop2000(void);
void dp_cal_loop(uint32_t n);
void dp_cal_loop100(void);
void dp_cal_mix(void);

/** Counter calibration: raw counts of an empty call and of calls to 1000 / 2000 nops (same call pattern). */
typedef struct {
    uint32_t empty;
    uint32_t nop1000;
    uint32_t nop2000;
} dp_cal_t;

/** Measure the calibration routines (each once, after one warm-up call). */
void dp_cal_run(dp_cal_t *cal);

/** Raw counter difference around one call of f (same code shape as the calibration). */
uint32_t dp_cal_measure(void (*f)(void));

#endif /* DP_CAL_H */
