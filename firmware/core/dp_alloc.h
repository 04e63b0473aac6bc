/**
 * @file dp_alloc.h
 * @brief Thrust allocation for n azimuth thrusters, section 3.3, eqs. (42)-(44), as a bounded convex QP per step.
 *
 * The paper's problem (nonlinear in alpha):
 *   min  f^T Q f + (alpha - alpha0)^T U (alpha - alpha0) + s^T W s                         (eq. 42)
 *   s.t. s + B(alpha) f = tau_c                                                             (eq. 43)
 *        f_min <= f <= f_max,  df_min <= f - f0 <= df_max,
 *        alpha_min <= alpha <= alpha_max,  dalpha_min <= alpha - alpha0 <= dalpha_max       (eq. 44)
 * with, for thruster i at (x_i, y_i) in body axes, column i of B(alpha) f:
 *   [f_i cos a_i,  f_i sin a_i,  f_i (x_i sin a_i - y_i cos a_i)]^T.
 *
 * Convex form solved here (docs/allocation.md): linearise B(alpha) f about (alpha0, f_lin) as in Johansen et al.
 * (ref. [34]), B(alpha) f ~= B(alpha0) f + G(alpha0, f_lin) dalpha, G_i = f_lin_i dB_i/da_i. The slack is
 * eliminated, s = tau_c - A z, giving a strictly convex QP in z = [f/f_ref ; dalpha] with box bounds only:
 *   min 1/2 z^T H z + g^T z,  lb <= z <= ub,
 *   H = 2 (diag(Q, U) + A^T W A),  g = -2 A^T W tau,   (weights act on scaled quantities, see dp_alloc_cfg_t)
 * where the box is the intersection of every limit of eq. (44) for this step (magnitude, rate, azimuth rate,
 * azimuth range / forbidden sectors). It is solved by a primal active-set method warm-started from the previous
 * step's working set; each iterate is feasible, so whatever the iteration count the returned command meets every
 * limit. Unavailable thrusters get f = 0 at once and hold their azimuth.
 *
 * Idle thrusters (f0 < f_turn): a thruster at zero thrust has no azimuth sensitivity (G_i = 0), so no single-step
 * optimum ever turns it. Its dalpha is instead pinned to a rate-limited step toward the direction in which the
 * unconstrained minimum-norm extended-thrust solution wants its force (D-ALLOC-2).
 *
 * Cost: building the QP is O(n^2); the solver factors the starting free block once (Cholesky, O(n_free^3/6))
 * and then updates the factor, one row appended or deleted per iteration, so an iteration costs O(n^2);
 * iterations <= max_iter <= DP_ALLOC_ITER_MAX. No allocation, no recursion.
 */
#ifndef DP_ALLOC_H
#define DP_ALLOC_H

#include "dp_types.h"
#include "dp_qp.h"

/** A forbidden azimuth sector [lo, hi] in rad, measured counter-clockwise from lo to hi (wrap allowed). */
typedef struct {
    dp_real_t lo_rad;
    dp_real_t hi_rad;
} dp_sector_t;

/**
 * Thruster kinds (D-ALLOC-10). The paper's thrusters are DP_THR_AZIMUTH. A reversible or tunnel thruster has
 * f_min_N < 0: the largest reverse (astern) thrust is -f_min_N, which may differ from f_max_N (asymmetric).
 */
typedef enum {
    DP_THR_AZIMUTH = 0,     /**< azimuth, unidirectional thrust: 0 <= f_min < f_max */
    DP_THR_AZIMUTH_REV = 1, /**< azimuth, reversible thrust: f_min <= 0 < f_max */
    DP_THR_TUNNEL = 2       /**< fixed direction alpha_fixed_rad, bidirectional thrust f_min <= 0 < f_max; no
                                 azimuth motion (dalpha_max_rad_s and sectors unused, n_sectors must be 0) */
} dp_thr_kind_t;

/** One thruster: kind, geometry and limits (eq. 44). */
typedef struct {
    dp_real_t x_m;               /**< longitudinal position from the body origin, m (+ forward), |x| <= 1e3 */
    dp_real_t y_m;               /**< lateral position, m (+ starboard), |y| <= 1e3 */
    dp_real_t alpha_fixed_rad;   /**< DP_THR_TUNNEL: direction of positive thrust, rad in [-pi, pi]; else unused */
    dp_real_t f_min_N;           /**< minimum thrust, N: >= 0 for DP_THR_AZIMUTH, in [-1e7, 0] for the others
                                      (reverse thrust limit -f_min_N) */
    dp_real_t f_max_N;           /**< maximum thrust, N, in (f_min_N, 1e7] (reference ship: 65e3) */
    dp_real_t df_up_N_s;         /**< thrust rise rate limit, N/s, > 0 */
    dp_real_t df_dn_N_s;         /**< thrust fall rate limit, N/s, > 0 */
    dp_real_t dalpha_max_rad_s;  /**< azimuth slew rate limit, rad/s, > 0 (tunnel: unused, >= 0) */
    uint8_t kind;                /**< dp_thr_kind_t (next to n_sectors: no padding of its own) */
    uint8_t n_sectors;           /**< forbidden sectors, 0..DP_N_SECTOR_MAX */
    dp_sector_t sectors[DP_N_SECTOR_MAX];
} dp_thruster_cfg_t;

/** Allocator configuration. Every field is checked by dp_alloc_init. */
typedef struct {
    uint8_t n_thr;                            /**< number of thrusters, 1..DP_N_THR_MAX */
    dp_thruster_cfg_t thr[DP_N_THR_MAX];
    dp_real_t dt_s;                           /**< control period, s, in (0, 10] */
    dp_real_t f_ref_N;                        /**< thrust scale: z_f = f / f_ref; in (0, 1e7] (default max f_max) */
    dp_real_t l_ref_m;                        /**< moment arm scale: tau_ref = (f_ref, f_ref, f_ref l_ref); (0, 1e3] */
    dp_real_t Q[DP_N_THR_MAX];                /**< eq. 42 Q (diagonal) on (f/f_ref)^2, each in (0, 1e6] */
    dp_real_t U[DP_N_THR_MAX];                /**< eq. 42 U (diagonal) on dalpha^2 (rad^2), each in (0, 1e6] */
    dp_real_t W[DP_DOF];                      /**< eq. 42 W (diagonal) on (s/tau_ref)^2, each in (0, 1e9] */
    uint16_t max_iter;                        /**< active-set iteration cap, 1..DP_ALLOC_ITER_MAX */
    dp_real_t f_turn_N;                       /**< idle threshold and linearisation floor f_lin, N, in [0, min f_max) */
    /*
     * Thrust biasing and power cost (holdfast, not in the paper; D-ALLOC-9, docs/allocation.md section 10). With
     * f_bias_N = U_bias = Q_pow = 0 the cost is the paper's eq. (42) exactly (the paper profile). Bias factor of
     * a step: b = sat((bias_util_off - u) / (bias_util_off - bias_util_on), 0, 1), u = max_i |u_i| f_ref / f_max_i
     * the demand's utilisation (u = B_ext^+ tau_s, section 5). Eq. (42) gains, per thruster i,
     *   Q_i (f_i/f_ref - b f_bias/f_ref)^2  in place of Q_i (f_i/f_ref)^2,
     *   b U_bias wrap(alpha_i - alpha_bias_i)^2,   Q_pow |f_i/f_ref|^1.5 (second-order model about f0).
     */
    dp_real_t f_bias_N;                       /**< bias thrust at full bias, N, in [0, min f_max]; 0: no thrust bias */
    dp_real_t U_bias;                         /**< weight on wrap(alpha - alpha_bias)^2 (rad^2) at b = 1, [0, 1e6] */
    dp_real_t alpha_bias_rad[DP_N_THR_MAX];   /**< bias azimuth of thruster i, rad, in [-pi, pi] (net force ~ 0) */
    dp_real_t bias_util_on;                   /**< full bias (b = 1) at utilisation u <= this, [0, 10) (if biased) */
    dp_real_t bias_util_off;                  /**< no bias (b = 0) at u >= this, (bias_util_on, 10] (if biased) */
    dp_real_t Q_pow;                          /**< power weight on |f/f_ref|^1.5 (fixed-pitch P ~ f^1.5), [0, 1e6] */
    dp_real_t T_hold_s;                       /**< 0: the U_bias pull is toward alpha_bias (fixed pattern); > 0: toward
                                                   alpha_ref, a first-order low-pass of the commanded azimuth with this
                                                   time constant, s, in [dt_s, 1e4] (azimuth hold, no pattern) */
} dp_alloc_cfg_t;

/**
 * The QP of one step, exposed so that independent solvers can check the allocator (tests/). dp_alloc_build_qp
 * writes box.H, box.g, box.lb, box.ub for indices < n only (A in full); entries beyond n are left as they were.
 * box is the generic problem dp_qp_solve takes (box.n = 2 n_thr; box.H symmetric positive definite); the rest is
 * the thruster problem it came from.
 */
typedef struct {
    dp_qp_t box;                              /**< 1/2 z^T H z + g^T z, lb <= z <= ub (lb <= ub always) */
    dp_real_t A[DP_DOF][DP_QP_N_MAX];         /**< linearised, scaled B: tau/tau_ref ~= A z */
    dp_real_t tau_s[DP_DOF];                  /**< scaled demand tau_c/tau_ref */
    dp_real_t c0;                             /**< constant term: full cost = 1/2 z^T H z + g^T z + c0 */
    dp_real_t f_lo_N[DP_N_THR_MAX];           /**< this step's thrust box in N (lb, ub of z_f before scaling) */
    dp_real_t f_hi_N[DP_N_THR_MAX];           /**< (kept so the final clamp uses the very same limits) */
    dp_real_t bias;                           /**< bias factor b of this step, [0, 1] (0 in the paper profile) */
} dp_alloc_qp_t;

/** Bits of dp_alloc_info_t.flags: events of a valid output (one status rule: DP_OK plus flags). */
#define DP_ALLOC_FLAG_CAP      (1u << 0) /**< the QP solver stopped at max_iter (or singular): best feasible iterate */
#define DP_ALLOC_FLAG_SINGULAR (1u << 1) /**< a reduced Hessian was not positive definite (D-ALLOC-5; with CAP) */
#define DP_ALLOC_FLAG_NO_THR   (1u << 2) /**< no thruster available: all f = 0, azimuths held */

/** Result details of one allocation. */
typedef struct {
    uint16_t iterations;     /**< active-set iterations used, <= max_iter */
    uint8_t converged;       /**< 1 if the KKT conditions hold at the returned point (optimal for the QP) */
    dp_real_t cost;          /**< QP cost at the returned point (eq. 42 with the linearised eq. 43) */
    dp_vec3_t tau_achieved;  /**< B(alpha_cmd) f_cmd, exact (nonlinear), N, N, N m */
    dp_vec3_t residual;      /**< tau_c - tau_achieved */
    uint8_t saturated;       /**< 1 if |residual| > 1 % of tau_ref on some axis (n_saturated) */
    uint8_t flags;           /**< DP_ALLOC_FLAG_* */
    dp_real_t bias;          /**< thrust-bias factor b used, [0, 1] (D-ALLOC-9) */
} dp_alloc_info_t;

/** Allocator state. Caller allocates (sizeof: the size report of tools/wcet, per target). */
typedef struct {
    dp_alloc_cfg_t cfg;
    dp_real_t f_prev_N[DP_N_THR_MAX];         /**< f0: previous command (eq. 44), N */
    dp_real_t alpha_prev_rad[DP_N_THR_MAX];   /**< alpha0: previous command, rad in [-pi, pi) */
    int8_t ws[DP_QP_N_MAX];                   /**< working set: -1 at lb, +1 at ub, 0 free (warm start) */
    dp_real_t z_prev[DP_QP_N_MAX];            /**< previous solution (warm start of the free variables) */
    dp_alloc_qp_t qp;                         /**< scratch: the current QP */
    dp_qp_work_t work;                        /**< scratch: the QP solver's workspace */
    dp_real_t bext_pinv[DP_QP_N_MAX][DP_DOF]; /**< B_ext^+ (scaled), set by init: idle-thruster steering */
    dp_real_t trig_alpha_rad[DP_N_THR_MAX];   /**< angle of the kept cos/sin (a memo: alpha0 after init, reset and
                                                   solve; a pinned azimuth's alpha0 + dalpha after build_qp) */
    dp_real_t cos_alpha[DP_N_THR_MAX];        /**< cos(trig_alpha_rad), reused where the same angle comes again */
    dp_real_t sin_alpha[DP_N_THR_MAX];        /**< sin(trig_alpha_rad) */
    dp_real_t alpha_ref_rad[DP_N_THR_MAX];    /**< azimuth hold reference (T_hold_s > 0), rad in [-pi, pi) */
    uint32_t n_calls;                         /**< successful solves */
    uint32_t n_cap_hits;                      /**< solves that hit max_iter (returned best feasible iterate) */
    uint32_t n_rejected;                      /**< calls rejected for non-finite input */
    uint32_t n_saturated;                     /**< solves whose residual exceeded 1 % of tau_ref on some axis */
    uint16_t iter_max_seen;                   /**< largest iteration count seen */
} dp_alloc_t;

/**
 * Validate every field of cfg (the ranges above, sector overlap, the conditioning guard of D-ALLOC-5). Pure.
 * Returns DP_OK, DP_ERR_INVAL (NULL, range) or DP_ERR_NANINF.
 */
dp_status_t dp_alloc_check_cfg(const dp_alloc_cfg_t *cfg);

/**
 * dp_alloc_check_cfg, then set the previous command to (f0_N, alpha0_rad) (NULL: zero thrust, azimuth 0).
 * f0 is clamped to [0, f_max] (below f_min it rises at the rise rate), alpha0 wrapped. Returns DP_OK,
 * DP_ERR_INVAL or DP_ERR_NANINF.
 */
dp_status_t dp_alloc_init(dp_alloc_t *self, const dp_alloc_cfg_t *cfg, const dp_real_t *f0_N,
                          const dp_real_t *alpha0_rad);

/**
 * Replace the configuration of a running allocator, keeping the previous command and the warm start.
 * Cold (refused with DP_ERR_COLD): n_thr, dt_s, each thruster's x_m, y_m and sectors. Hot: everything else.
 * Re-derived: B_ext^+ (from l_ref_m) and the thrust part of the warm start (from f_ref_N). A lowered f_max or a
 * raised f_min takes effect through the thrust box, one rate step per period (al_thr_box_N, D-ALLOC-3).
 * @return DP_OK; DP_ERR_INVAL / DP_ERR_NANINF (dp_alloc_check_cfg); DP_ERR_COLD; nothing changes on error.
 */
dp_status_t dp_alloc_retune(dp_alloc_t *self, const dp_alloc_cfg_t *cfg);

/** Re-seed the previous command (e.g. from thruster feedback at engage) and clear the warm start. */
dp_status_t dp_alloc_reset(dp_alloc_t *self, const dp_real_t *f0_N, const dp_real_t *alpha0_rad);

/**
 * Build this step's QP into self->qp (also usable alone, for tests). avail_mask bit i set = thruster i usable.
 * Returns DP_OK, DP_ERR_NANINF (tau_c not finite; qp untouched).
 */
dp_status_t dp_alloc_build_qp(dp_alloc_t *self, const dp_vec3_t tau_c_N, uint32_t avail_mask);

/**
 * Allocate tau_c to the thrusters: build the QP, solve it, turn the solution into commands, remember them as the
 * next step's (f0, alpha0). Commands always meet every limit of eq. (44) for this step.
 * @param tau_c_N    demanded generalised force [X N, Y N, N N m]
 * @param avail_mask bit i set = thruster i available
 * @param f_cmd_N    out: n_thr thrust commands, N
 * @param alpha_cmd_rad out: n_thr azimuth commands, rad in [-pi, pi)
 * @param info       out (may be NULL): iterations, convergence, achieved force, residual
 * @return DP_OK whenever the commands are this demand's allocation, with the events in info->flags: cap hit
 *         (best feasible iterate, counted in n_cap_hits), singular reduced Hessian (last feasible iterate; unreachable
 *         for a configuration dp_alloc_check_cfg accepted, D-ALLOC-5), no thruster (all f = 0); DP_ERR_NANINF (tau_c
 *         not finite: output = previous command ramped toward zero at the fall-rate limit, azimuth held, the safe
 *         command of a rejected demand; counted in n_rejected); DP_ERR_INVAL (NULL, not initialised).
 */
dp_status_t dp_alloc_solve(dp_alloc_t *self, const dp_vec3_t tau_c_N, uint32_t avail_mask, dp_real_t *f_cmd_N,
                           dp_real_t *alpha_cmd_rad, dp_alloc_info_t *info);

/** tau = B(alpha) f (eq. 43 without slack), exact; used for thruster feedback -> tau_T. Pure. */
void dp_alloc_tau(const dp_alloc_cfg_t *cfg, const dp_real_t *f_N, const dp_real_t *alpha_rad, dp_vec3_t tau);

#endif /* DP_ALLOC_H */
