/**
 * @file dp_law.h
 * @brief Control laws of section 3.2 and 4.1: the backstepping finite-time terminal-sliding-mode law.
 *
 *   e_eta = eta - eta_d   (e_psi wrapped to [-pi, pi))                                          (eq. 25)
 *   e_eta_dot = J(psi) nu - eta_d_dot                                                           (eq. 26)
 *   phi = J(psi)^T [ -K1 e_eta - eps1 sgn^r1(e_eta) + eta_d_dot ]                               (eq. 27)
 *   e_v = nu - phi,   e_v_tilde = e_v - chi                                                     (eq. 28, 30)
 *   s_v = e_v_tilde + lambda int_0^t sgn^rho(e_v_tilde) + s_do                                  (eq. 32)
 *   s_v_dot = -K2 s_v - eps2 sgn^r2(s_v)          (fast exponential reaching law)               (eq. 33)
 *   tau_c = tau_0 + tau_1                                                                       (eq. 34)
 *   tau_0 = -M K2 s_v - M eps2 sgn^r2(s_v)
 *   tau_1 = D nu - d_hat + M [ phi_dot - lambda sgn^rho(e_v_tilde) - K_chi atan(chi) ] - Theta e_eta^T J(psi) e_v
 *   Theta = [1/s_v1, 1/s_v2, 1/s_v3]^T / 3
 *
 * DP_LAW_SFTC is eq. (46): the same law with chi == 0 (no ADS), e_v_tilde = e_v.
 * DP_LAW_NITSM is the comparison baseline of eq. (47):
 *   tau_c = D nu + M phi_dot + tau_s - d_hat
 *   M^-1 tau_s_dot = -k1 sigma - k2 sgn(sigma) - k3 (e_v_dot + k4 e_v) - k4 e_v_dot   (k1 sign: see D-NITSM-1)
 *   sigma = e_v_dot + k4 e_v + k3 int_0^t (e_v_dot + k4 e_v) + s_do
 *
 * DP_LAW_PID is not the paper's: the nonlinear DP PID of Fossen (Handbook of Marine Craft Hydrodynamics and Motion
 * Control, 2011, section 12.2.6) with feed-forward of the navigation estimator's bias, the at-sea law on eta_hat,
 * nu_hat (docs/nav.md "The DP PID at sea", D-LAW-6):
 *   e = eta - eta_d   (e_psi wrapped to [-pi, pi)),    z = int_0^t e dt  (|z_i| <= int_max_i; z_i held while
 *                     the allocator saturates and the integral would push further into the residual: dp_law_pid_hold)
 *   tau_c = -R^T(psi) (Kp e + Ki z) - Kd (nu - R^T(psi) eta_d_dot) - g_ff R^T(psi) b_hat  (Kp, Ki, Kd diagonal,
 *           g_ff in [0, 1]; for station keeping the derivative term is -Kd nu)
 * b_hat is dp_nav's earth-fixed bias (M nu_dot = -D nu + R^T b + tau): -R^T b_hat cancels it.
 *
 * Two printed terms need care, each selectable (docs/deviations.md):
 *  - phi_dot contains d/dt sgn^r1(e_eta) = r1 |e_eta|^(r1-1) e_eta_dot, unbounded as e_eta -> 0 (D-LAW-1);
 *  - Theta divides by s_v (D-LAW-2).
 *
 * Cost: constant; dp_law_compute at most 12 pow, one sin/cos pair, 3 atan; dp_law_update 3 pow more (FTC/SFTC).
 * PID: one sin/cos pair, one dp_wrap_pi, about 40 multiply-adds; no pow, no division.
 */
#ifndef DP_LAW_H
#define DP_LAW_H

#include "dp_types.h"
#include "dp_model.h"

/** Control law selection. */
typedef enum {
    DP_LAW_FTC = 0,  /**< eq. (34): finite-time law with ADS term (chi supplied by dp_ads) */
    DP_LAW_SFTC = 1, /**< eq. (46): simplified law, chi forced to 0 */
    DP_LAW_NITSM = 2, /**< eq. (47): nonsingular integral TSM baseline of ref. [10] */
    DP_LAW_PID = 3    /**< not the paper's: nonlinear DP PID with bias feed-forward (Fossen 2011, 12.2; D-LAW-6) */
} dp_law_kind_t;

/** Treatment of phi_dot (time derivative of the virtual law, eq. 27). */
typedef enum {
    DP_PHIDOT_PRINTED = 0,     /**< analytic, slope r|e|^(r-1) unregularised (saturated at DP_REAL_MAX at e == 0) */
    DP_PHIDOT_REGULARISED = 1, /**< analytic, slope r max(|e|, delta)^(r-1): bounded by r delta^(r-1) */
    DP_PHIDOT_DIFF = 2         /**< backward difference of phi, first-order low-pass with time constant tau_s */
} dp_phidot_mode_t;

/** Treatment of Theta = [1/s_v1, 1/s_v2, 1/s_v3]^T / 3 (eq. 34). */
typedef enum {
    DP_THETA_PRINTED = 0,     /**< 1/(3 s_vi); s_vi == 0 gives 0 (limit undefined) */
    DP_THETA_REGULARISED = 1, /**< s_vi / (3 max(s_vi^2, delta_i^2)): equals the printed form for |s_vi| >= delta_i */
    DP_THETA_OFF = 2          /**< Theta = 0 (drops the cross-coupling cancellation term) */
} dp_theta_mode_t;

/** Sign of the k1 sigma term of eq. (47). */
typedef enum {
    DP_NITSM_CORRECTED = 0, /**< -k1 sigma (stable) */
    DP_NITSM_PRINTED = 1    /**< +k1 sigma as printed (unstable: tests/c/test_law.c shows it) */
} dp_nitsm_sign_t;

/**
 * Law configuration. Paper values in section 4 (config/holdfast.toml [law]). Ranges are checked by
 * dp_law_check_cfg (called by dp_law_init and dp_law_retune). The K_chi of the eq. (34) term K_chi atan(chi) is not
 * a law field: it is the ADS's K_chi (eq. 29), passed in dp_law_in_t, one parameter with one source.
 */
typedef struct {
    dp_law_kind_t kind;
    dp_vec3_t K1;      /**< eq. 27, diagonal, 1/s, each in (0, 100] */
    dp_vec3_t eps1;    /**< eq. 27, diagonal, each in [0, 100] */
    dp_real_t r1;      /**< eq. 27 exponent, (0, 1] */
    dp_vec3_t lambda;  /**< eq. 32, diagonal, each in [0, 100] */
    dp_real_t rho;     /**< eq. 32 exponent, (0, 1] */
    dp_vec3_t K2;      /**< eq. 33, diagonal, 1/s, each in (0, 100] */
    dp_vec3_t eps2;    /**< eq. 33, diagonal, each in [0, 100] */
    dp_real_t r2;      /**< eq. 33 exponent, (0, 1] */
    dp_phidot_mode_t phidot_mode;
    dp_vec3_t phidot_delta; /**< REGULARISED: floor on |e_eta_i|, m, m, rad; each > 0 */
    dp_real_t phidot_tau_s; /**< DIFF: low-pass time constant, s, >= 0 (0: raw difference) */
    dp_theta_mode_t theta_mode;
    dp_vec3_t theta_delta;  /**< REGULARISED: floor on |s_v_i|; each > 0 */
    dp_vec3_t nitsm_k1, nitsm_k2, nitsm_k3, nitsm_k4; /**< eq. 47 gains, each in [0, 100] (k4 > 0) */
    dp_nitsm_sign_t nitsm_sign;
    dp_vec3_t tau_max;  /**< safety clamp |tau_c_i| <= tau_max_i, N, N, N m; each in (0, 1e12] */
    dp_vec3_t int_max;  /**< clamp on the integral states (eq. 32 / 47; PID: z, m s, m s, rad s), each in (0, 1e12] */
    dp_vec3_t pid_Kp;   /**< PID proportional gain, N/m, N/m, N m/rad, each in [0, 1e12] (kind PID) */
    dp_vec3_t pid_Ki;   /**< PID integral gain, N/(m s), N/(m s), N m/(rad s), each in [0, 1e12] (kind PID) */
    dp_vec3_t pid_Kd;   /**< PID derivative gain on nu, N s/m, N s/m, N m s/rad, each in [0, 1e12] (kind PID) */
    dp_real_t pid_ff;   /**< PID bias feed-forward gain g_ff, [0, 1] (kind PID; 0: none, 1: all of b_hat) */
} dp_law_cfg_t;

/** Inputs of one evaluation of the law (dp_law_compute). */
typedef struct {
    dp_vec3_t eta;        /**< measured pose [x m, y m, psi rad] */
    dp_vec3_t nu;         /**< measured body velocity [u m/s, v m/s, r rad/s] */
    dp_vec3_t eta_d;      /**< setpoint [x_d m, y_d m, psi_d rad] */
    dp_vec3_t eta_d_dot;  /**< setpoint rate (0 for station keeping) */
    dp_vec3_t eta_d_ddot; /**< setpoint acceleration (0 for station keeping) */
    dp_vec3_t s_do;       /**< observer sliding variable (dp_obs_output) */
    dp_vec3_t d_hat;      /**< disturbance estimate (dp_obs_output), N, N, N m */
    dp_vec3_t chi;        /**< ADS state (ignored, taken as 0, for SFTC and NITSM) */
    dp_vec3_t K_chi;      /**< eq. 34 gain of K_chi atan(chi): the ADS's K_chi (FTC only), 1/s */
    dp_vec3_t tau_T;      /**< force produced over the last period (NITSM e_v_dot estimate only), N, N, N m */
    dp_vec3_t b_hat;      /**< PID only: dp_nav's earth-fixed bias estimate, N, N, N m (0 without the estimator) */
    dp_real_t dt_s;       /**< control period (DIFF phi_dot, NITSM), s */
} dp_law_in_t;

/** Every intermediate signal of one evaluation of the law (telemetry and tests). */
typedef struct {
    dp_vec3_t e_eta;     /**< eq. 25, m, m, rad */
    dp_vec3_t phi;       /**< eq. 27, m/s, m/s, rad/s */
    dp_vec3_t phi_dot;   /**< d/dt of eq. 27 (per phidot_mode) */
    dp_vec3_t e_v;       /**< e_v = nu - phi */
    dp_vec3_t e_v_tilde; /**< eq. 30 */
    dp_vec3_t s_v;       /**< eq. 32 (FTC/SFTC), sigma (NITSM) or the integral z (PID) */
    dp_vec3_t theta;     /**< Theta of eq. 34 (per theta_mode) */
    dp_vec3_t tau0;      /**< eq. 34 tau_0 (NITSM: tau_s; PID: the feedback -R^T (Kp e + Ki z) - Kd nu) */
    dp_vec3_t tau1;      /**< eq. 34 tau_1 (NITSM: D nu + M phi_dot - d_hat; PID: -g_ff R^T b_hat) */
    dp_vec3_t tau_c;     /**< commanded generalised force after the safety clamp, N, N, N m */
    dp_vec3_t e_v_dot;   /**< NITSM only: model estimate of e_v_dot */
    dp_vec3_t sg_e_v;    /**< FTC/SFTC: sgn^rho(e_v_tilde), eq. 32's integrand (dp_law_update integrates it) */
    int tau_clamped;     /**< 1 if the safety clamp acted on any axis */
    int theta_reg;       /**< 1 if the Theta regularisation changed any element */
    int phidot_reg;      /**< 1 if the phi_dot floor (or the PRINTED saturation) acted on any axis */
    int int_hold;        /**< PID anti-windup: 0 from dp_law_compute; before dp_law_update the caller may set
                              bit i (dp_law_pid_hold) to hold z_i this step */
} dp_law_signals_t;

/** Law state. Caller allocates. */
typedef struct {
    dp_law_cfg_t cfg;
    const dp_model_t *model; /**< borrowed */
    dp_vec3_t int_sgn;       /**< eq. 32: int_0^t sgn^rho(e_v_tilde) dt */
    dp_vec3_t phi_prev;      /**< DIFF: phi at the previous step */
    dp_vec3_t phi_dot_filt;  /**< DIFF: filtered phi_dot */
    int have_prev;           /**< DIFF: phi_prev valid */
    dp_vec3_t tau_s;         /**< NITSM: tau_s state */
    dp_vec3_t nitsm_int;     /**< NITSM: int_0^t (e_v_dot + k4 e_v) dt */
    dp_vec3_t pid_z;         /**< PID: z = int_0^t e dt, m s, m s, rad s */
    uint32_t n_theta_reg;    /**< steps where the Theta regularisation changed the value */
    uint32_t n_phidot_reg;   /**< steps where the phi_dot floor acted */
    uint32_t n_tau_clamped;  /**< steps where the tau_max clamp acted */
    uint32_t n_int_clamped;  /**< steps where an integral clamp acted */
    uint32_t n_rejected;     /**< updates refused (non-finite signal or dt_s <= 0): state unchanged */
} dp_law_t;

/**
 * Validate every field of cfg (ranges above); pure. DP_OK, DP_ERR_INVAL (NULL/range) or DP_ERR_NANINF.
 * Mode-specific fields are range-checked when their mode uses them and only required finite otherwise.
 */
dp_status_t dp_law_check_cfg(const dp_law_cfg_t *cfg);

/** dp_law_check_cfg, then zero all states. DP_OK, DP_ERR_INVAL (NULL/range) or DP_ERR_NANINF. */
dp_status_t dp_law_init(dp_law_t *self, const dp_law_cfg_t *cfg, const dp_model_t *model);

/**
 * Replace the configuration of a running law, keeping its states. Cold fields (kind, phidot_mode, theta_mode,
 * nitsm_sign: they select which states exist) must be unchanged. Re-derived: the integral states are clamped to
 * the new int_max and the NITSM tau_s to the new tau_max (what the next update would do anyway).
 * @return DP_OK; DP_ERR_INVAL / DP_ERR_NANINF (dp_law_check_cfg); DP_ERR_COLD (a cold field differs); nothing
 *         changes on error.
 */
dp_status_t dp_law_retune(dp_law_t *self, const dp_law_cfg_t *cfg);

/**
 * PID anti-windup by conditional integration (D-LAW-6): given the allocator's residual r = tau_c - tau_achieved
 * (body frame) of a saturated allocation, the mask of the earth-frame axes i whose integral step -Ki_i e_i dt
 * would grow the command further into the unmet part, (R(psi) r)_i e_i < 0: bit i set = hold z_i. Pure. Cost:
 * one sin/cos pair, 6 multiply-adds.
 */
int dp_law_pid_hold(const dp_law_signals_t *sig, dp_real_t psi_rad, const dp_vec3_t residual);

/** Zero all integral and filter states (bumpless engage; PID: z = 0). */
void dp_law_reset(dp_law_t *self);

/** eq. 27: phi = J^T(psi)[-K1 e - eps1 sgn^r1(e) + eta_d_dot]. Pure. */
void dp_law_virtual(const dp_law_cfg_t *cfg, dp_real_t psi_rad, const dp_vec3_t e_eta, const dp_vec3_t eta_d_dot,
                    dp_vec3_t phi);

/** Theta of eq. 34 per cfg->theta_mode; returns 1 if the regularisation changed any element. Pure. */
int dp_law_theta(const dp_law_cfg_t *cfg, const dp_vec3_t s_v, dp_vec3_t theta);

/**
 * Evaluate the configured law at this sample without changing state.
 * @param in   measurements, setpoint, observer output, ADS state and gain, tau_T, dt (dp_law_in_t)
 * @param sig  out: all signals, tau_c included
 */
void dp_law_compute(const dp_law_t *self, const dp_law_in_t *in, dp_law_signals_t *sig);

/**
 * Advance the law's states (integral of eq. 32, DIFF filter, NITSM tau_s and integral, PID z unless
 * sig->int_hold) using sig. Counts clamps.
 * @return DP_OK; DP_ERR_INVAL (NULL, dt_s not in (0, +inf)) or DP_ERR_NANINF (a non-finite signal): the update is
 *         refused, the state unchanged and n_rejected counted.
 */
dp_status_t dp_law_update(dp_law_t *self, const dp_law_signals_t *sig, dp_real_t dt_s);

#endif /* DP_LAW_H */
