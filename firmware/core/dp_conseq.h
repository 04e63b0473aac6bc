/**
 * @file dp_conseq.h
 * @brief Online consequence analysis (holdfast, not in the paper): can the thrusters that remain after any single
 *        further thruster failure still hold the present environmental load?
 *
 * Load: the observer's disturbance estimate d_hat (eq. 8, body axes), low-pass filtered with time constant tau_f_s,
 *   d_f(k+1) = d_f(k) + (dt / tau_f) (d_hat(k) - d_f(k)),
 * and the force the thrusters must produce to hold it, with a margin m: tau_req = -(1 + m) d_f.
 *
 * Utilisation of a thruster set S for a load tau (the quasi-static capability question of docs/capability.md, in
 * its min-max form): the smallest u such that some forces f_i, |f_i| <= u r_i, i in S, produce tau:
 *   u*(S, tau) = min_f max_{i in S} |f_i| / r_i   s.t.  sum_{i in S} B_i f_i = tau                 (C-1)
 * equivalently 1 / s* with s* = max s such that s tau is producible at |f_i| <= r_i (the scipy cross-check's
 * linprog form). An azimuth thruster at (x, y) is a disk of radius r_i = f_max (AZIMUTH) or max(f_max, -f_min)
 * (AZIMUTH_REV) in (F_x, F_y), B_i = [1 0; 0 1; -y x]; a tunnel thruster a segment along b_i = (cos a, sin a,
 * x sin a - y cos a) with limits f_max forward, -f_min astern. Forbidden sectors, a positive f_min and the rate
 * limits are ignored (quasi-static; docs/capability.md "Online consequence analysis").
 *
 * Solver (C-2): the dual of (C-1) is max lambda.tau s.t. H(lambda) = sum_i h_i(lambda) <= 1, h_i the support
 * function of thruster i (r_i |B_i^T lambda| for an azimuth). It is solved by iteratively reweighted least
 * squares (a Weiszfeld majorise-minimise step on H with lambda.tau = 1):
 *   A = sum_i (r_i / c_i) B_i B_i^T,   lambda = A^-1 tau,   f_i = (r_i / c_i) B_i^T lambda,   c_i <- |B_i^T lambda|
 * Every iterate gives a certified bracket lo <= u* <= up: the forces f_i produce tau exactly (sum B_i f_i =
 * A lambda = tau), so up = max_i |f_i| / r_i is achievable; and lambda is dual feasible after scaling, so
 * lo = lambda.tau / H(lambda) (weak duality). The reported utilisation is the best up (conservative), the gap
 * up - lo is reported with it. A singular A (the set cannot produce an arbitrary 3-DOF load, e.g. one azimuth
 * thruster) gives u = DP_CONSEQ_UTIL_MAX.
 *
 * Schedule (bounded cost): the cases are k = 0..n-1 (thruster k fails; only a thruster available now) and k = n
 * (no further failure: the present utilisation). One case at a time, round robin; each period runs at most
 * n_iter iterations of the current case (its load frozen at the case's start), a case ends after iter_case
 * iterations or when up - lo <= 1e-3 up. After each case the worst failure (largest u over the failure cases
 * computed with the present availability) and the alarm are updated: alarm on when u_worst > util_on, off when
 * u_worst < util_off (hysteresis).
 *
 * Cost per period: the filter (3 multiply-adds) plus n_iter iterations, each one 3x3 symmetric build
 * (n thrusters), one 3x3 solve by cofactors (1 division), n square roots. No libm call but sqrt.
 */
#ifndef DP_CONSEQ_H
#define DP_CONSEQ_H

#include "dp_types.h"
#include "dp_alloc.h"

/** Hard cap on the iterations of one case (iter_case) and of one period (n_iter). */
#define DP_CONSEQ_ITER_MAX 64
/** Utilisation reported for a set that cannot produce the load at all (singular A, no thruster). */
#define DP_CONSEQ_UTIL_MAX DP_R(100.0)
/** Worst-failure index when none is known yet (or the analysis is off). */
#define DP_CONSEQ_NONE 0xFFu

/** Configuration. Every field is hot (dp_conseq_retune); enable 0 -> 1 restarts the analysis. */
typedef struct {
    int enable;          /**< 1: run the analysis (needs the allocator's thrusters, alloc_enable = 1); 0: off */
    dp_real_t tau_f_s;   /**< time constant of the d_hat low-pass, s, in [dt_s, 1e4] (default 60) */
    dp_real_t margin;    /**< load margin m: tau_req = -(1 + m) d_f, in [0, 10] (default 2.0: docs/capability.md) */
    dp_real_t util_on;   /**< alarm when the worst failure's utilisation exceeds this, in (0, 10] (default 1.0) */
    dp_real_t util_off;  /**< alarm clears below this, in [0, util_on] (default 0.9) */
    uint16_t n_iter;     /**< iterations per control period, 1..DP_CONSEQ_ITER_MAX (default 4) */
    uint16_t iter_case;  /**< iterations per case, n_iter..DP_CONSEQ_ITER_MAX (default 24) */
} dp_conseq_cfg_t;

/** What one period reports (latched values of the last completed cases). */
typedef struct {
    dp_real_t util_worst;    /**< utilisation after the worst single failure (upper bound), incl. margin; 0: none */
    dp_real_t util_worst_lo; /**< lower bound of the same (certified: u* in [lo, util_worst]) */
    dp_real_t util_now;      /**< utilisation of the present thruster set (no further failure), incl. margin */
    uint8_t worst;           /**< index of the worst failure's thruster, DP_CONSEQ_NONE if none yet */
    uint8_t alarm;           /**< 1: util_worst > util_on (until it falls below util_off) */
} dp_conseq_out_t;

/** Scaled geometry and reach of one thruster (derived from the allocator's configuration). */
typedef struct {
    dp_real_t p[3];   /**< azimuth: (x / l_ref, y / l_ref, 0); tunnel: its column b = (cos a, sin a, x sin a - y cos a)
                           in the scaled units */
    dp_real_t r_pos;  /**< reach / f_ref: azimuth disk radius; tunnel forward limit */
    dp_real_t r_neg;  /**< tunnel astern limit -f_min / f_ref (azimuth: = r_pos) */
    uint8_t tunnel;   /**< 1: tunnel (a segment), 0: azimuth (a disk) */
} dp_conseq_geo_t;

/** State. Caller allocates; part of dp_ctrl_t. */
typedef struct {
    dp_conseq_cfg_t cfg;
    dp_real_t dt_s;
    dp_conseq_geo_t geo[DP_N_THR_MAX];    /**< thrusters, from dp_conseq_set_thrusters */
    dp_real_t f_ref_N;                    /**< force scale (the allocator's f_ref_N) */
    dp_real_t l_ref_m;                    /**< moment arm scale (the allocator's l_ref_m) */
    uint8_t n_thr;                        /**< thrusters; 0 until dp_conseq_set_thrusters (the step reports nothing) */
    dp_vec3_t d_f;                        /**< filtered d_hat, N, N, N m */
    dp_real_t c[DP_N_THR_MAX];            /**< current case: IRLS weights |B_i^T lambda| (tunnel: signed) */
    dp_vec3_t tau_s;                      /**< current case: scaled load (tau / f_ref, moment / (f_ref l_ref)) */
    dp_real_t up;                         /**< current case: best upper bound so far */
    dp_real_t lo;                         /**< current case: best lower bound so far */
    dp_real_t sweep_util;                 /**< this sweep so far: worst failure's utilisation */
    dp_real_t sweep_lo;                   /**< its lower bound */
    dp_conseq_out_t out;                  /**< latched report of the last completed sweep */
    uint32_t avail_case;                  /**< availability the current sweep runs with */
    uint32_t n_cases;                     /**< completed cases */
    uint32_t n_alarm;                     /**< alarm rising edges */
    uint16_t it;                          /**< current case: iterations done */
    uint8_t k;                            /**< current case index, 0..n */
    uint8_t sweep_worst;                  /**< this sweep so far: worst failure's index (DP_CONSEQ_NONE) */
} dp_conseq_t;

/**
 * Validate every field of cfg against the ranges above (tau_f_s against dt_s). Pure.
 * @return DP_OK, DP_ERR_INVAL (NULL, range) or DP_ERR_NANINF.
 */
dp_status_t dp_conseq_check_cfg(const dp_conseq_cfg_t *cfg, dp_real_t dt_s);

/** dp_conseq_check_cfg, then clear the state (no result yet: worst = DP_CONSEQ_NONE, alarm 0). */
dp_status_t dp_conseq_init(dp_conseq_t *self, const dp_conseq_cfg_t *cfg, dp_real_t dt_s);

/**
 * Apply a new configuration (all fields hot). The filter state and the results are kept; a change of n_iter or
 * iter_case restarts the current case; enable 0 -> 1 restarts everything (as dp_conseq_init). The alarm is
 * re-evaluated against the new thresholds at the next completed case.
 * @return DP_OK or a dp_conseq_check_cfg error (nothing changed).
 */
dp_status_t dp_conseq_retune(dp_conseq_t *self, const dp_conseq_cfg_t *cfg);

/**
 * Derive the thruster geometry and reach from the allocator's configuration (call after init and after every
 * change of the thrusters' limits: dp_ctrl_init and dp_ctrl_retune do). Ignores an invalid acfg (keeps the old).
 * Cost: n divisions pairs, a tunnel's sin and cos.
 */
void dp_conseq_set_thrusters(dp_conseq_t *self, const dp_alloc_cfg_t *acfg);

/**
 * One control period: filter d_hat, run at most cfg.n_iter iterations, update the report (self->out, copied to
 * *out). Observes only: changes nothing but its own state. A non-finite d_hat is not filtered (the period is
 * skipped). When cfg.enable = 0 it clears *out (worst = DP_CONSEQ_NONE) and returns.
 * @param d_hat      observer output of this period, N, N, N m (body axes)
 * @param avail_mask bit i: thruster i available now
 * Cost: see the file comment (at most n_iter iterations).
 */
void dp_conseq_step(dp_conseq_t *self, const dp_vec3_t d_hat, uint32_t avail_mask, dp_conseq_out_t *out);

/**
 * The utilisation bracket of (C-1) for thruster set mask and load tau_N (N, N, N m) after n_iter iterations of
 * (C-2) from uniform weights (stops early at up - lo <= 1e-3 up). Pure; used by the step and by the tests.
 * *up = DP_CONSEQ_UTIL_MAX, *lo = 0 when the set cannot produce the load (singular A; empty set and tau != 0);
 * both 0 for tau = 0.
 * @return DP_OK; DP_ERR_INVAL (NULL, n_iter out of 1..DP_CONSEQ_ITER_MAX); DP_ERR_NANINF (tau not finite).
 */
dp_status_t dp_conseq_util(const dp_alloc_cfg_t *acfg, uint32_t mask, const dp_vec3_t tau_N, uint16_t n_iter,
                           dp_real_t *lo, dp_real_t *up);

#endif /* DP_CONSEQ_H */
