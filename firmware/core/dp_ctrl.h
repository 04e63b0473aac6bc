/**
 * @file dp_ctrl.h
 * @brief The control step: one call per control period chains nav in -> observer -> law -> ADS -> allocator ->
 *        thruster commands out (paper Figure 2).
 *
 * Order inside dp_ctrl_step (all at sample k, period dt):
 *   1. validate every input (finite, in range; dp_ctrl_limits_t); on failure: no state changes, output = safe
 *      command (below). In WAVE_FILTER mode only the measurement fields flagged in meas_flags are read and
 *      validated (plus the estimator's lag and order checks, dp_nav_check_meas);
 *   2. tau_T = B(alpha_fb) f_fb from thruster feedback (eq. 43), or the previous tau_c when allocation is off
 *      (section 4.1: tau_T = tau_c);
 *   2a. WAVE_FILTER mode only: the navigation estimator (dp_nav.h) corrects with this period's samples and
 *      predicts over the coming period with this tau_T; steps 3-6 then use eta_hat, nu_hat in place of eta, nu.
 *      While it is not initialised (no position or no heading yet) the step returns DP_ERR_STATE with the safe
 *      command (n_nav_wait counted). MEASURED mode (the paper) uses eta, nu as given, exactly as without it;
 *   3. observer output s_do, d_hat (eqs. 7, 8);
 *   4. law tau_c (eqs. 25-34, 46 or 47) using chi;
 *   5. allocation (eqs. 42-44) -> f_cmd, alpha_cmd (skipped when allocation is off);
 *   6. state updates: observer xi, L_hat (eqs. 7, 16) with tau_T; ADS chi (eq. 29) with (tau_T, tau_c);
 *      law integrals (eq. 32 / 47);
 *   7. consequence analysis (dp_conseq.h, alloc_enable = 1 and conseq.enable = 1): filter this step's d_hat and
 *      run at most conseq.n_iter iterations of the single-failure utilisation; it reads and changes nothing the
 *      commands depend on (the commands are those of steps 1-6 whatever it finds).
 *
 * Safe command on a rejected input: every thruster holds its previous command (thrust and azimuth), tau_c is
 * the previous tau_c; the state is untouched and a counter incremented. The node's watchdogs decide when holding
 * becomes stopping (a nav timeout), the core never guesses.
 *
 * Cost: bounded: constant work plus the allocator's max_iter iterations plus conseq.n_iter iterations. No
 * allocation, no recursion, no I/O.
 */
#ifndef DP_CTRL_H
#define DP_CTRL_H

#include "dp_types.h"
#include "dp_model.h"
#include "dp_observer.h"
#include "dp_law.h"
#include "dp_ads.h"
#include "dp_alloc.h"
#include "dp_nav.h"
#include "dp_conseq.h"

/** Input ranges: finite values outside these are rejected with DP_ERR_RANGE. */
typedef struct {
    dp_real_t pos_err_max_m;  /**< max |x - x_d|, |y - y_d|, m, in (0, 1e5] (default 1e3) */
    dp_real_t speed_max_m_s;  /**< max |u|, |v|, |x_d_dot|, |y_d_dot|, and dt |x_d_ddot|, dt |y_d_ddot|, m/s,
                                   in (0, 100] (default 20) */
    dp_real_t yaw_rate_max_rad_s; /**< max |r|, |psi_d_dot| and dt |psi_d_ddot|, rad/s, in (0, 10] (default 1) */
    dp_real_t angle_max_rad;  /**< max |psi|, |psi_d|, |alpha_fb|, rad, in [pi, 1e5] (default 1e3: unwrapped ok) */
} dp_ctrl_limits_t;

/** Complete controller configuration. */
typedef struct {
    dp_real_t dt_s;          /**< control period, s, in (0, 10] (reference: 0.1) */
    dp_model_t model;        /**< M, D (Minv is computed by dp_ctrl_init) */
    dp_obs_cfg_t obs;
    dp_law_cfg_t law;        /**< eq. (34) takes its K_chi from ads.K_chi (one parameter, one source) */
    dp_ads_cfg_t ads;
    int alloc_enable;        /**< 1: allocate to thrusters (section 4.2); 0: tau_T = tau_c (section 4.1) */
    dp_alloc_cfg_t alloc;    /**< alloc.dt_s must equal dt_s */
    dp_ctrl_limits_t limits;
    dp_nav_cfg_t nav;        /**< navigation estimator; nav.mode = DP_NAV_MODE_MEASURED (0) is the paper */
    dp_conseq_cfg_t conseq;  /**< online consequence analysis (dp_conseq.h; observes only; runs when
                                  alloc_enable = 1 and conseq.enable = 1) */
} dp_ctrl_cfg_t;

/** Inputs of one step. */
typedef struct {
    dp_vec3_t eta;          /**< measured [x m (north), y m (east), psi rad] */
    dp_vec3_t nu;           /**< measured [u m/s, v m/s, r rad/s] */
    dp_vec3_t eta_d;        /**< setpoint [x_d m, y_d m, psi_d rad] */
    dp_vec3_t eta_d_dot;    /**< setpoint rate (0 for station keeping) */
    dp_vec3_t eta_d_ddot;   /**< setpoint acceleration (0 for station keeping) */
    dp_real_t f_fb_N[DP_N_THR_MAX];       /**< feedback: actual thrust of each thruster, N */
    dp_real_t alpha_fb_rad[DP_N_THR_MAX]; /**< feedback: actual azimuth of each thruster, rad */
    uint32_t avail_mask;    /**< bit i set: thruster i available (node: ready, fresh, not faulted) */
    uint32_t meas_flags;    /**< DP_MEAS_POS / _HDG / _VEL: which of eta[0..1], eta[2], nu hold a fresh sample
                                 this period; ignored in MEASURED mode (eta and nu always read there) */
    dp_real_t pos_lag_s;    /**< WAVE_FILTER: age of the position sample at this step, s (0 if unknown) */
    dp_real_t hdg_lag_s;    /**< WAVE_FILTER: age of the heading sample at this step, s (0 if unknown) */
} dp_ctrl_in_t;

/** Bits of dp_ctrl_out_t.flags. */
#define DP_CTRL_FLAG_REJECTED   (1u << 0) /**< input rejected, safe command output */
#define DP_CTRL_FLAG_ALLOC_CAP  (1u << 1) /**< allocator hit its iteration cap or a singular reduced Hessian (output
                                               is its best feasible iterate) */
#define DP_CTRL_FLAG_SATURATED  (1u << 2) /**< allocation residual > 1 % of tau_ref on some axis */
#define DP_CTRL_FLAG_TAU_CLAMP  (1u << 3) /**< law safety clamp acted */
#define DP_CTRL_FLAG_NO_THR     (1u << 4) /**< no thruster available */
#define DP_CTRL_FLAG_UPD_REJECTED (1u << 5) /**< observer, ADS or law refused its state update (non-finite
                                               internal signal): that module's state was held this step */
#define DP_CTRL_FLAG_NAV_WAIT   (1u << 6) /**< WAVE_FILTER: estimator not initialised yet (DP_ERR_STATE) */

/** Outputs of one step: commands plus every internal signal for telemetry. */
typedef struct {
    dp_real_t f_cmd_N[DP_N_THR_MAX];       /**< thrust commands, N */
    dp_real_t alpha_cmd_rad[DP_N_THR_MAX]; /**< azimuth commands, rad in [-pi, pi) */
    dp_vec3_t tau_c;     /**< commanded generalised force, N, N, N m */
    dp_vec3_t tau_T;     /**< force used as tau_T this step (feedback or previous tau_c) */
    dp_vec3_t tau_alloc; /**< B(alpha_cmd) f_cmd: what the commands produce if executed */
    dp_vec3_t d_hat;     /**< disturbance estimate */
    dp_vec3_t L_hat;     /**< bound estimate (ADO) or L_d (SMDO) */
    dp_vec3_t s_do;      /**< observer sliding variable */
    dp_vec3_t s_v;       /**< TSM surface (or NITSM sigma) */
    dp_vec3_t chi;       /**< ADS state after this step */
    dp_vec3_t e_eta;     /**< position error, e_psi wrapped */
    dp_vec3_t e_v;       /**< velocity error */
    dp_vec3_t e_v_tilde; /**< compensated velocity error */
    uint16_t alloc_iter; /**< allocator iterations this step */
    uint8_t alloc_converged; /**< 1 if the allocator reached the QP optimum */
    uint32_t flags;      /**< DP_CTRL_FLAG_* */
    dp_vec3_t eta_hat;   /**< pose the observer and law ran on: eta (MEASURED) or the LF estimate (WAVE_FILTER) */
    dp_vec3_t nu_hat;    /**< velocity the observer and law ran on: nu or the LF estimate */
    dp_vec3_t eta_wf;    /**< wave-frequency pose estimate (0 in MEASURED mode) */
    dp_real_t nav_pos_age_s; /**< time since the last accepted position sample, s (0 in MEASURED mode) */
    dp_real_t nav_hdg_age_s; /**< time since the last accepted heading sample, s (0 in MEASURED mode) */
    uint32_t nav_flags;  /**< DP_NAV_FLAG_* (0 in MEASURED mode) */
    dp_real_t conseq_util;    /**< consequence analysis (dp_conseq.h), latched at its last sweep: utilisation the
                                   thrusters left after the worst single failure need for the filtered load plus
                                   margin (upper bound; 0 when off) */
    dp_real_t conseq_util_lo; /**< certified lower bound of the same */
    dp_real_t conseq_util_now; /**< utilisation of the present thruster set (no further failure) */
    uint8_t conseq_worst;     /**< thruster whose failure is worst, DP_CONSEQ_NONE (0xFF) if none/off */
    uint8_t conseq_alarm;     /**< 1: conseq_util > conseq.util_on (clears below util_off); not in flags, so the
                                   paper's recorded flags stay as they were */
} dp_ctrl_out_t;

/** Controller state. Caller allocates (static); sized at compile time. */
typedef struct {
    dp_model_t model;        /**< vessel model; the observer, law and ADS borrow it */
    dp_real_t dt_s;
    int alloc_enable;
    dp_ctrl_limits_t limits;
    dp_obs_t obs;
    dp_law_t law;
    dp_ads_t ads;
    dp_alloc_t alloc;
    dp_vec3_t tau_c_prev;
    dp_real_t f_cmd_prev_N[DP_N_THR_MAX];
    dp_real_t alpha_cmd_prev_rad[DP_N_THR_MAX];
    dp_real_t f_fb_excess_N; /**< feedback check |f_fb| <= 1.5 (f_max + this): 0, or after dp_ctrl_retune lowered
                                  an f_max the largest drop, falling min(df_dn) dt per accepted step */
    int initialised;
    uint32_t n_steps;         /**< accepted steps */
    uint32_t n_rej_naninf;    /**< steps rejected: non-finite input */
    uint32_t n_rej_range;     /**< steps rejected: finite input out of range */
    uint32_t n_alloc_cap;     /**< steps where the allocator hit its cap (or a singular reduced Hessian) */
    uint32_t n_no_thruster;   /**< steps with no thruster available */
    uint32_t n_upd_rejected;  /**< steps where a module refused its state update (DP_CTRL_FLAG_UPD_REJECTED) */
    dp_nav_t nav;             /**< navigation estimator (WAVE_FILTER mode; zeroed in MEASURED mode) */
    uint32_t n_nav_wait;      /**< steps refused because the estimator was not initialised (DP_ERR_STATE) */
    dp_conseq_t conseq;       /**< online consequence analysis (observes d_hat and the availability only) */
} dp_ctrl_t;

/**
 * Validate every field of cfg without touching any state: dt_s, limits, the model (M symmetric, invertible),
 * each module's dp_<module>_check_cfg (cfg.alloc only when alloc_enable = 1, since it is unused otherwise),
 * alloc.dt_s == dt_s, and the observer's Euler step bound dt eps0_i (M^-1)_ii <= 1 (D-OBS-6). Pure; stack: one
 * dp_model_t (the M^-1 the step bound needs).
 * @return DP_OK or the first error found (DP_ERR_INVAL, DP_ERR_NANINF, DP_ERR_RANGE, DP_ERR_SINGULAR).
 */
dp_status_t dp_ctrl_check_cfg(const dp_ctrl_cfg_t *cfg);

/**
 * dp_ctrl_check_cfg, then initialise all states as the paper does (xi = 0, chi = 0, integrals 0). The previous
 * command is zero thrust, azimuth 0 (a thruster with f_min > 0 then rises to f_min at its rise rate).
 * @return DP_OK or the first error found (DP_ERR_INVAL, DP_ERR_NANINF, DP_ERR_RANGE, DP_ERR_SINGULAR);
 *         on error self is left not initialised (dp_ctrl_step returns DP_ERR_STATE).
 */
dp_status_t dp_ctrl_init(dp_ctrl_t *self, const dp_ctrl_cfg_t *cfg);

/**
 * Change the configuration of a running controller without losing its states (xi, L_hat, chi, integrals,
 * previous command, warm start): validate cfg as dp_ctrl_check_cfg does, refuse any change of a cold field, then
 * apply the hot fields and re-derive what each invalidates.
 *
 *   field                                         | kind | re-derived on change
 *   ----------------------------------------------|------|---------------------------------------------------
 *   dt_s, model (M, D), alloc_enable              | cold | (M^-1, every Euler step)
 *   obs.kind, law.kind, law.phidot_mode,          | cold | (which states exist)
 *   law.theta_mode, law.nitsm_sign, ads.enable    |      |
 *   alloc.n_thr, alloc.dt_s, thr[i].x_m, .y_m,    | cold | (geometry)
 *   thr[i].n_sectors, thr[i].sectors              |      |
 *   thr[i].kind, thr[i].alpha_fixed_rad           | cold | (thruster kind, tunnel direction: D-ALLOC-10)
 *   obs.L_d, eps0, r, K0, L_hat0, L_hat_max       | hot  | SMDO: L_hat = L_d; ADO: L_hat clamped to L_hat_max
 *   law gains, exponents, deltas, tau_s, nitsm_*  | hot  | -
 *   law.tau_max, law.int_max                      | hot  | integrals clamped to int_max, NITSM tau_s to tau_max
 *   ads.K_chi                                     | hot  | - (eq. 34 reads it from the ADS every step)
 *   ads.chi_max                                   | hot  | chi clamped to chi_max
 *   alloc.l_ref_m                                 | hot  | B_ext^+ (idle-thruster steering, D-ALLOC-2)
 *   alloc.f_ref_N                                 | hot  | B_ext^+ scale, warm start z_f = f_prev / f_ref
 *   alloc.Q, U, W, max_iter, f_turn_N             | hot  | - (the QP is built every step)
 *   alloc.f_bias_N, U_bias, alpha_bias_rad,       | hot  | - (bias and power terms of the QP, D-ALLOC-9)
 *   bias_util_on, bias_util_off, Q_pow            |      |
 *   alloc.T_hold_s                                | hot  | hold reference = present azimuth when switched on
 *   thr[i].f_min_N, f_max_N                       | hot  | - (the thrust box moves one rate step per period
 *                                                 |      |    toward a raised f_min or a lowered f_max;
 *                                                 |      |    signed for f_min < 0: reverse thrust rises)
 *   thr[i].df_up_N_s, df_dn_N_s, dalpha_max_rad_s | hot  | -
 *   limits                                        | hot  | -
 *   conseq (every field)                          | hot  | enable 0 -> 1 restarts it; n_iter, iter_case: the
 *                                                 |      |    current case restarts
 *
 * With alloc_enable = 0, cfg->alloc is ignored, as in dp_ctrl_init. Cost: as dp_ctrl_check_cfg plus one 3x3
 * pseudo-inverse (dp_math) when the allocator is enabled.
 * @return DP_OK; DP_ERR_STATE (not initialised); DP_ERR_COLD (a cold field differs); a validation error of
 *         dp_ctrl_check_cfg; DP_ERR_INVAL (NULL). Nothing changes on error.
 */
dp_status_t dp_ctrl_retune(dp_ctrl_t *self, const dp_ctrl_cfg_t *cfg);

/**
 * Bumpless engage: observer xi = nu, chi = 0, law states zeroed, previous command = thruster feedback.
 * WAVE_FILTER mode: the estimator is first initialised from the flagged samples (dp_nav_reset) and xi = nu_hat.
 * The input is validated as in dp_ctrl_step. Counters are kept.
 * @return DP_OK, DP_ERR_STATE, DP_ERR_INVAL (NULL), DP_ERR_NANINF or DP_ERR_RANGE (nothing changed).
 */
dp_status_t dp_ctrl_reset(dp_ctrl_t *self, const dp_ctrl_in_t *in);

/**
 * One control period. See the file comment for the order and the safe command.
 * Every accepted step's commands are finite and meet every thruster limit of eq. (44); a non-finite internal
 * signal never reaches a state (the module refuses its update: DP_CTRL_FLAG_UPD_REJECTED).
 * One status rule: DP_OK whenever the output is this input's command, with every event as a flag in out->flags
 * (allocator cap hit or singular reduced Hessian: DP_CTRL_FLAG_ALLOC_CAP, its last feasible iterate; no thruster:
 * DP_CTRL_FLAG_NO_THR, all f = 0; saturation, clamp, a module's refused update); an error only when it is not.
 * @return DP_OK; DP_ERR_NANINF / DP_ERR_RANGE (input rejected, safe command, state unchanged); DP_ERR_STATE;
 *         DP_ERR_INVAL.
 */
dp_status_t dp_ctrl_step(dp_ctrl_t *self, const dp_ctrl_in_t *in, dp_ctrl_out_t *out);

/**
 * Fill cfg with the paper's reference ship, gains and holdfast's default limits (generated from
 * config/holdfast.toml by tools/gen_config.py).
 */
void dp_ctrl_default_cfg(dp_ctrl_cfg_t *cfg);

#endif /* DP_CTRL_H */
