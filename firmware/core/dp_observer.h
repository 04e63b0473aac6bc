/**
 * @file dp_observer.h
 * @brief Disturbance observers of section 3.1: SMDO (eqs. 7, 8) and ADO (eqs. 7, 8 with the adaptive bound 16).
 *
 *   s_do  = xi - nu                                                              (eq. 7, first line)
 *   M xi_dot = -L o sgn(s_do) - eps0 sgn^r(s_do) + tau_T - D nu                  (eq. 7, second line)
 *   d_hat = -L o sgn(s_do) - eps0 sgn^r(s_do)                                    (eq. 8)
 *   L_hat_dot = -K0 L_hat + M |s_do|                                             (eq. 16, ADO only; L := L_hat)
 *
 * SMDO uses the fixed bound L = L_d; ADO replaces it by the adapted estimate L_hat. Kind NONE yields
 * s_do = 0 and d_hat = 0 (the paper's "without environmental action" runs).
 *
 * Discretisation: forward Euler at the control period dt, xi and L_hat advanced after the output is formed
 * (docs/deviations.md, D-OBS-1). L_hat is clamped to [0, L_hat_max] (D-OBS-2).
 *
 * Cost: constant; 3 pow() calls per output, 3 more per update (it forms the output again).
 */
#ifndef DP_OBSERVER_H
#define DP_OBSERVER_H

#include "dp_types.h"
#include "dp_model.h"

/** Observer selection (run time). */
typedef enum {
    DP_OBS_NONE = 0, /**< no observer: d_hat = 0, s_do = 0 */
    DP_OBS_SMDO = 1, /**< sliding-mode disturbance observer, eqs. (7), (8) */
    DP_OBS_ADO = 2   /**< adaptive disturbance observer, eqs. (7), (8), (16) */
} dp_obs_kind_t;

/** Observer configuration. Paper values (section 4): L_d = (1.3e4, 0.2e4, 1e4), eps0 = 8 I, r = 0.6, K0 = 1.5 I. */
typedef struct {
    dp_obs_kind_t kind; /**< DP_OBS_NONE, _SMDO or _ADO */
    dp_vec3_t L_d;      /**< SMDO bound l_i on |d_i|, N, N, N m; each in [0, 1e9] */
    dp_vec3_t eps0;     /**< diagonal of eps0, N/(m/s)^r etc.; each in [0, 1e12] */
    dp_real_t r;        /**< exponent of sgn^r, in (0, 1] */
    dp_vec3_t K0;       /**< ADO leakage diagonal, 1/s; each in (0, 1e3] when kind == ADO */
    dp_vec3_t L_hat0;   /**< ADO initial bound estimate, >= 0 (paper: not stated; default 0) */
    dp_vec3_t L_hat_max;/**< ADO clamp on L_hat, in (0, 1e12] (a real actuator can never cancel more) */
} dp_obs_cfg_t;

/** Observer state. Caller allocates; dp_obs_init fills it. */
typedef struct {
    dp_obs_cfg_t cfg;
    const dp_model_t *model; /**< borrowed; must outlive the observer */
    dp_vec3_t xi;            /**< auxiliary variable xi of eq. (7), m/s, rad/s */
    dp_vec3_t L_hat;         /**< ADO bound estimate (eq. 16); equals L_d for SMDO */
    uint32_t n_lhat_clamped; /**< times the L_hat clamp acted */
    uint32_t n_rejected;     /**< updates/resets refused (non-finite input, dt_s <= 0, or a non-finite result):
                                  state unchanged */
} dp_obs_t;

/** Validate every field of cfg (ranges above). Pure. DP_OK, DP_ERR_INVAL (NULL, range) or DP_ERR_NANINF. */
dp_status_t dp_obs_check_cfg(const dp_obs_cfg_t *cfg);

/**
 * dp_obs_check_cfg, then set xi = 0 (paper: xi(0) = 0), L_hat = L_hat0 (ADO) or L_d (SMDO).
 * @return DP_OK; DP_ERR_INVAL for NULL or a field out of range; DP_ERR_NANINF for a non-finite field.
 */
dp_status_t dp_obs_init(dp_obs_t *self, const dp_obs_cfg_t *cfg, const dp_model_t *model);

/**
 * Replace the configuration of a running observer, keeping xi. kind is cold. Re-derived: SMDO L_hat = L_d; ADO
 * L_hat clamped to the new [0, L_hat_max].
 * @return DP_OK; DP_ERR_INVAL / DP_ERR_NANINF (dp_obs_check_cfg); DP_ERR_COLD (kind differs); nothing changes on
 *         error.
 */
dp_status_t dp_obs_retune(dp_obs_t *self, const dp_obs_cfg_t *cfg);

/** Set xi = nu so that s_do = 0 (bumpless engage). L_hat is kept. */
void dp_obs_reset(dp_obs_t *self, const dp_vec3_t nu);

/**
 * Observer output at the current sample (eq. 7 first line and eq. 8), without changing state.
 * @param nu    measured body velocity [u, v, r]
 * @param s_do  out: auxiliary sliding variable
 * @param d_hat out: disturbance estimate, N, N, N m
 */
void dp_obs_output(const dp_obs_t *self, const dp_vec3_t nu, dp_vec3_t s_do, dp_vec3_t d_hat);

/**
 * Advance xi (eq. 7) and, for ADO, L_hat (eq. 16) by one forward-Euler step of dt_s. Refused (state unchanged,
 * n_rejected counted): non-finite nu or tau_T, dt_s not in (0, +inf), or a new xi or L_hat that is not finite
 * (the explicit step diverges for r = 1 with eps0 dt M^-1 > 2). Cost: 3 pow, three 3x3 mat-vec.
 * @param nu    measured body velocity at this sample
 * @param tau_T thruster force acting over the coming period, N, N, N m
 * @return DP_OK (also for kind NONE, a no-op); DP_ERR_INVAL (NULL self, dt_s not in (0, +inf)) or DP_ERR_NANINF
 *         (non-finite input or result): refused, state unchanged, n_rejected counted (not for NULL self).
 */
dp_status_t dp_obs_update(dp_obs_t *self, const dp_vec3_t nu, const dp_vec3_t tau_T, dp_real_t dt_s);

/**
 * dp_obs_update with this sample's output given: s_do and d_hat are what dp_obs_output(self, nu, ...) returned
 * at this sample, with no state change in between (the controller's order: output, law, update). The same
 * result as dp_obs_update, bit for bit, without evaluating eq. (8) twice. Cost: three 3x3 mat-vec, no pow.
 * @return as dp_obs_update; DP_ERR_INVAL also for a NULL s_do or d_hat, DP_ERR_NANINF for a non-finite one.
 */
dp_status_t dp_obs_update_out(dp_obs_t *self, const dp_vec3_t nu, const dp_vec3_t s_do, const dp_vec3_t d_hat,
                              const dp_vec3_t tau_T, dp_real_t dt_s);

#endif /* DP_OBSERVER_H */
