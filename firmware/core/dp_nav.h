/**
 * @file dp_nav.h
 * @brief Navigation estimator (wave filter) ahead of the paper's observer: the nonlinear passive observer of
 *        Fossen and Strand (1999) with a second-order wave model per DOF, an earth-fixed bias and the vessel's
 *        M, D, driven by tau_T. It separates the measured pose into a low-frequency (LF) part, which the law and
 *        the paper's observer run on, and a wave-frequency (WF) part, which the thrusters must not counter, and it
 *        estimates the LF velocity nu, which real sensors rarely measure. docs/nav.md: choice, tuning, ranges.
 *
 * Model (continuous time; i = 0, 1, 2 for north, east, heading; all gains diagonal):
 *   xi1_dot = xi2 + K11 y~                         xi2_dot = -w0^2 xi1 - 2 lam w0 xi2 + K12 y~      (wave model)
 *   eta_dot = R(psi) nu + K2 y~                                                                    (kinematics)
 *   b_dot   = -T_b^-1 b + K3 y~                                                                    (bias)
 *   M nu_dot = -D nu + R^T(psi) b + tau_T + R^T(psi) K4 y~                                          (kinetics)
 *   y^ = eta + xi2,    y~ = y - y^  (y~_psi wrapped to [-pi, pi))                                   (output)
 * with the passive notch/low-pass gains (Fossen 2011, Handbook, section 11.4.2)
 *   K11 = -2 (zeta_n - lam) w_c / w0,  K12 = 2 w0 (zeta_n - lam),  K2 = w_c,
 *   K3 = m o k3,  K4 = m o k4,  m = ((M00 + M11)/2, (M00 + M11)/2, M22)  (rotation-invariant mass scale).
 * The linear LF/WF response is  eta^/y = w_c (s^2 + 2 lam w0 s + w0^2) / ((s^2 + 2 zeta_n w0 s + w0^2)(s + w_c)):
 * a notch of depth lam / zeta_n at w0 and a first-order low pass at w_c.
 * Explicit gains (bit i of explicit_gains): DOF i takes K11, K12, K2 as configured (e.g. a steady-state Kalman
 * design, tools/nav_gain_trial.py), with K3 = m k3, K4 = m k4 and T_b as above; zeta_n and omega_c are not read for
 * it, and the passivity ordering is replaced by the stability of the DOF's whole linearised error loop (below).
 * Such a gain is a per-sample gain (a Kalman gain L at its design rate, K = L / dt): each accepted sample of the
 * DOF is injected with h = dt, whatever the interval since the previous one.
 *
 * Discretisation at the control period dt (docs/deviations.md D-NAV-1): the wave and bias dynamics are advanced
 * exactly (Phi = expm(A_w dt), beta = exp(-dt / T_b), computed once at init); the kinematics and kinetics by
 * forward Euler like the paper's observer (D-OBS-1). The output injection is applied only when a sample is
 * accepted, as an Euler step of length h = min(n, n_corr_max) dt, n the periods since the previous accepted sample
 * of that kind (so a 2 Hz GNSS gets the same loop gain per second as a 10 Hz one). Between samples the estimator
 * predicts from the model and tau_T. dp_nav_check proves, with a Jury test on the discrete wave/position loop,
 * that every constant sample interval n dt, n = 1 .. DP_NAV_CHECK_N, gives a stable loop. For a DOF with explicit
 * gains it proves instead that the DOF's five-state error loop x = (xi1, xi2, eta, nu, b), linearised at psi = 0
 * with the diagonal of M^-1 and D, G_n = A^n (I - dt K C), is stable for every constant interval up to its kind's
 * staleness, n = 1 .. min(DP_NAV_CHECK_N, ceil(stale_s / dt)): ||G_n^(2^20)||_inf < 1/2 (by 20 squarings), which
 * implies a spectral radius below 1 and, unlike a characteristic polynomial, keeps its meaning in float32 for the
 * slow poles of a bias loop (a loop slower than about 1e6 samples is refused). A fixed per-sample gain cannot be
 * stable for every interval (between samples eta, nu, b integrate open loop); slower than the staleness limit the
 * kind is flagged stale and re-acquires, which the check does not cover (docs/nav.md).
 *
 * Velocity aiding (bit i of vel_aid, D-NAV-14; off by default): a Doppler log or other velocity sensor (DP_MEAS_VEL,
 * body axes, the hull's total velocity) is a second measurement of DOF i. Its wave model then carries a third state,
 * the coloured drive of the wave motion, so that the wave velocity is a state combination:
 *   xi1_dot = xi2,   xi2_dot = -w0^2 xi1 - 2 lam w0 xi2 + xi3,   xi3_dot = -a xi3            (a = vel_drive_rad_s)
 *   y^_v = R^T(psi) (R(psi) nu + v_wf)  with  v_wf = -w0^2 xi1 - 2 lam w0 xi2 + xi3  (earth frame; yaw: r + v_wf,2)
 * The velocity innovation, in the earth frame, e_v = R(psi^) (nu_m - nu^) - v_wf (yaw: r_m - r^ - v_wf,2), corrects
 * the six states of each aided DOF with the per-sample gains L_v_*; while the velocity is fresh (an accepted sample
 * no older than stale_vel_s) that DOF's position (heading) innovations use the per-sample gains L_p_* instead of
 * its own, and the velocity correction comes first (the position innovation is taken after it). Both sets are
 * Kalman gains at the sensors' rates (tools/nav_vel_design.py). The nu and b components are per unit mass (m o L,
 * like K4, K3). When the velocity goes stale the DOF falls back to its own (passive or explicit) gains, and xi3
 * decays as exp(-a t): the fallback loop is the unaided one, which the checks above cover. dp_nav_check proves
 * the aided DOF's six-state error loop (xi1, xi2, xi3, eta, nu, b) stable for every constant position interval
 * n = 1 .. min(DP_NAV_CHECK_N, ceil(stale_s / dt)), both with a velocity sample every period and with one at each
 * position sample only. A velocity innovation beyond gate_vel_m_s (horizontal) or gate_vel_rad_s (yaw rate) is
 * rejected (counted, DP_NAV_FLAG_VEL_OUTLIER); a DOF without its bit, and every DOF when vel_aid = 0, is exactly
 * the estimator above (bit for bit: xi3 stays 0 and is never read).
 *
 * Per call (dp_nav_step), in this order, all at sample k:
 *   1. refuse the call (state unchanged except one refusal counter) for a non-finite or out-of-range flagged
 *      sample, an out-of-order sample (older than the last accepted one of its kind) or a non-finite tau_T;
 *   2. gate each flagged sample: |y~_xy| <= gate_pos_m + gate_pos_rate_m_s age_pos, |y~_psi| <= gate_hdg_rad
 *      + gate_hdg_rate_rad_s age_hdg; a sample outside is rejected (counted, DP_NAV_FLAG_OUTLIER) and the track
 *      must re-acquire: after a rejection, or when the kind is stale, reacq_n consecutive in-gate samples are
 *      needed before samples are used again (DP_NAV_FLAG_REACQ meanwhile), so a lone good-looking sample amid
 *      garbage is never followed; the sample that completes a re-acquisition is injected with h = dt (not the
 *      length of the gap), so a recovery never jumps; a re-acquisition whose innovation exceeds the age-0 gate
 *      (the estimate drifted in the gap) widens the gate by that innovation, |y~| of each accepted sample, until
 *      one falls inside gate_pos_m / gate_hdg_rad again (the catch-up gate, D-NAV-13): the estimate is brought
 *      to the returned reference, not locked out of it when the gate shrinks back to its age-0 size;
 *   3. correction with the accepted samples (the first sample of a kind initialises that kind instead); an
 *      accepted velocity sample of an aided DOF corrects first, and the position innovation is taken after it;
 *   4. output (the corrected LF estimates the law uses at k);
 *   5. prediction to k+1 with tau_T (the force acting over the coming period), once position and heading are
 *      both initialised; a non-finite result is refused (state held, counted, DP_NAV_FLAG_UPD_REJECTED).
 *
 * Cost per dp_nav_step: 2 sin + 2 cos (rotation before and after the correction), 3 dp_wrap_pi (1 floor each),
 * no sqrt (the gate compares squares; one per kind while a catch-up gate is open), 3 3x3 mat-vec and about 100
 * further multiply-adds; no loop longer than DP_DOF (measured: about 1,300 host instructions per call,
 * docs/nav.md). dp_nav_check/init (cold): 6 pow (for exp), 6 sin, 6 cos, 6 sqrt and at most 3 DP_NAV_CHECK_N Jury
 * tests (about 60 flops each); per DOF with explicit gains instead DP_NAV_CHECK_N x (DP_NAV_CHECK_SQ + 2) 5x5
 * matrix products (about 2,800 multiply-adds per n); per velocity-aided DOF also, for each n up to its kind's
 * staleness, 2 x (DP_NAV_CHECK_SQ + 2) 6x6 products (about 9,500 multiply-adds per n). Velocity aiding adds to a
 * step with a velocity sample about 60 multiply-adds and the gates, no trigonometry (it shares the correction's
 * rotation; measured on the M4F: docs/wcet.md).
 */
#ifndef DP_NAV_H
#define DP_NAV_H

#include "dp_types.h"
#include "dp_model.h"

/** Largest sample interval (in control periods) covered by the stability check of dp_nav_check. */
#define DP_NAV_CHECK_N 64u
/** Squarings of the explicit-gain stability check: ||G^(2^DP_NAV_CHECK_SQ)||_inf < 1/2 (dp_nav_check). */
#define DP_NAV_CHECK_SQ 20u

/** Where the controller's eta and nu come from. */
typedef enum {
    DP_NAV_MODE_MEASURED = 0,   /**< the paper: eta and nu of dp_ctrl_in_t used as they are (no estimator) */
    DP_NAV_MODE_WAVE_FILTER = 1 /**< this estimator: the law and the observer run on eta_hat, nu_hat */
} dp_nav_mode_t;

/** Bits of dp_ctrl_in_t.meas_flags / dp_nav_meas_t.flags: which fields hold a fresh sample this period. */
#define DP_MEAS_POS (1u << 0) /**< eta[0..1]: position north, east, m */
#define DP_MEAS_HDG (1u << 1) /**< eta[2]: heading, rad (any branch; wrapped internally) */
#define DP_MEAS_VEL (1u << 2) /**< nu: body velocity; validated; initialises nu_hat (D-NAV-4); a measurement of the
                                   velocity-aided DOFs (D-NAV-14) */

/** Index of the per-kind arrays of dp_nav_t. */
#define DP_NAV_POS 0 /**< position (DP_MEAS_POS) */
#define DP_NAV_HDG 1 /**< heading (DP_MEAS_HDG) */

/** Bits of dp_nav_out_t.flags (and dp_ctrl_out_t.nav_flags). */
#define DP_NAV_FLAG_POS_STALE (1u << 0)     /**< no accepted position for more than stale_pos_s (or never) */
#define DP_NAV_FLAG_HDG_STALE (1u << 1)     /**< no accepted heading for more than stale_hdg_s (or never) */
#define DP_NAV_FLAG_OUTLIER (1u << 2)       /**< a sample was rejected by the innovation gate this period */
#define DP_NAV_FLAG_INIT (1u << 3)          /**< position or heading not yet initialised: estimates not usable */
#define DP_NAV_FLAG_REACQ (1u << 4)         /**< an in-gate sample was held back: re-acquiring (reacq_n) */
#define DP_NAV_FLAG_UPD_REJECTED (1u << 5)  /**< the prediction gave a non-finite value: state held */
#define DP_NAV_FLAG_VEL_AIDED (1u << 6)     /**< an aided DOF ran on the velocity-aided gains this period (D-NAV-14) */
#define DP_NAV_FLAG_VEL_OUTLIER (1u << 7)   /**< a velocity sample (or its yaw rate) was rejected by its gate */

/**
 * Estimator configuration. Every field is checked by dp_nav_check (in WAVE_FILTER mode; in MEASURED mode only
 * mode is read). Defaults: config/holdfast.toml [nav]. Per-DOF vectors are (north, east, heading).
 */
typedef struct {
    dp_nav_mode_t mode;        /**< DP_NAV_MODE_MEASURED (0, the paper) or DP_NAV_MODE_WAVE_FILTER (1) */
    dp_vec3_t omega0_rad_s;    /**< wave peak frequency w0, rad/s, each in [0.1, 3] (default 0.7: Table 2 case 2,
                                    ITTC T1 = 7 s -> w_p = 4.85 / T1); fixed, not adapted (D-NAV-2) */
    dp_vec3_t lambda;          /**< wave model relative damping lam, each in [0.01, 0.9] (default 0.1) */
    dp_vec3_t zeta_n;          /**< notch damping zeta_n, each in (lam, 2] (default 1.0) */
    dp_vec3_t omega_c_rad_s;   /**< low-pass cut-off w_c, rad/s, each in (w0, 10] (default 1.1 w0) */
    dp_vec3_t T_b_s;           /**< bias time constant T_b, s, each in [1, 1e5] (default 1000) */
    dp_vec3_t k3;              /**< bias injection per unit mass, 1/s^3, each in (0, 1e3]; with k4 it must obey
                                    Fossen's passivity ordering 1/T_b < k3/k4 < w0 (checked) */
    dp_vec3_t k4;              /**< velocity injection per unit mass, 1/s^2, each in (0, 1e3] */
    dp_real_t gate_pos_m;      /**< position innovation gate at age 0, m, in (0, 1e3] (default 5) */
    dp_real_t gate_pos_rate_m_s; /**< growth of the position gate with the age of the last accepted fix, m/s,
                                      in [0, 100] (default 0.2) */
    dp_real_t gate_hdg_rad;    /**< heading innovation gate at age 0, rad, in (0, pi] (default 0.175: 10 deg) */
    dp_real_t gate_hdg_rate_rad_s; /**< growth of the heading gate, rad/s, in [0, 1] (default 0.005) */
    uint32_t reacq_n;          /**< consecutive in-gate samples needed after a rejection or staleness, in
                                    [1, 1000] (default 3) */
    dp_real_t stale_pos_s;     /**< position age above which DP_NAV_FLAG_POS_STALE is set, s, in (0, 3600]
                                    (default 2) */
    dp_real_t stale_hdg_s;     /**< heading age for DP_NAV_FLAG_HDG_STALE, s, in (0, 3600] (default 1) */
    dp_real_t corr_dt_max_s;   /**< longest injection step h, s, in [dt, 64 dt] (default 0.5) */
    dp_real_t lag_max_s;       /**< largest accepted sample latency (dp_nav_meas_t *_lag_s), s, in [0, 10]
                                    (default 1); an older sample is refused as stale */
    uint32_t explicit_gains;   /**< bit i (i < 3): DOF i takes K11, K12, K2 below instead of the passive ones
                                    (zeta_n, omega_c unread; stability checked on the whole loop); default 0 */
    dp_vec3_t K11;             /**< explicit wave injection into xi1, 1/s, |.| <= 1e3 (finite in every DOF) */
    dp_vec3_t K12;             /**< explicit wave injection into xi2, 1/s, |.| <= 1e3 (finite in every DOF) */
    dp_vec3_t K2;              /**< explicit position injection, 1/s, in (0, 1e3] for an explicit DOF */
    uint32_t vel_aid;          /**< bit i (i < 3): DOF i is aided by the velocity sensor (D-NAV-14); default 0 */
    dp_vec3_t vel_drive_rad_s; /**< pole a of the wave drive xi3 of an aided DOF, rad/s, in [0.01, 100] */
    /* per-sample gains of an aided DOF (all |.| <= 1e3, finite in every DOF): into xi1, xi2, xi3, eta (state per
     * unit innovation), nu and b (per unit mass: nu += M^-1 R^T (m o L_nu e), b += m o L_b e) */
    dp_vec3_t L_p_xi1;         /**< of a position (heading) innovation while aided, - */
    dp_vec3_t L_p_xi2;         /**< -, as L_p_xi1 */
    dp_vec3_t L_p_xi3;         /**< 1/s */
    dp_vec3_t L_p_eta;         /**< - */
    dp_vec3_t L_p_nu;          /**< 1/s */
    dp_vec3_t L_p_b;           /**< 1/s^2 */
    dp_vec3_t L_v_xi1;         /**< of a velocity innovation (earth frame; yaw: rate), s */
    dp_vec3_t L_v_xi2;         /**< s */
    dp_vec3_t L_v_xi3;         /**< - */
    dp_vec3_t L_v_eta;         /**< s */
    dp_vec3_t L_v_nu;          /**< - */
    dp_vec3_t L_v_b;           /**< 1/s */
    dp_real_t gate_vel_m_s;    /**< horizontal velocity innovation gate, m/s, in (0, 100] (default 1) */
    dp_real_t gate_vel_rad_s;  /**< yaw-rate innovation gate, rad/s, in (0, 10] (default 0.05) */
    dp_real_t stale_vel_s;     /**< age of the last accepted velocity sample above which aided DOFs fall back to
                                    their own gains, s, in (0, 60] (default 1) */
} dp_nav_cfg_t;

/** One period's measurements. Only the fields whose flag is set are read. */
typedef struct {
    uint32_t flags;      /**< DP_MEAS_* bits (others ignored) */
    dp_vec3_t eta;       /**< [x m north, y m east, psi rad]; |x|, |y| <= 1e7 m, |psi| <= 1e5 rad */
    dp_vec3_t nu;        /**< [u m/s, v m/s, r rad/s] (DP_MEAS_VEL); |u|, |v| <= 100, |r| <= 10 */
    dp_real_t pos_lag_s; /**< age of the position sample at this step, s, in [0, lag_max_s] (0: unknown/none) */
    dp_real_t hdg_lag_s; /**< age of the heading sample at this step, s, in [0, lag_max_s] */
} dp_nav_meas_t;

/** Estimator output at sample k. */
typedef struct {
    dp_vec3_t eta_hat;   /**< LF pose estimate [m, m, rad], psi wrapped to [-pi, pi) */
    dp_vec3_t nu_hat;    /**< LF body velocity estimate [m/s, m/s, rad/s] */
    dp_vec3_t eta_wf;    /**< WF pose estimate xi2 [m, m, rad] */
    dp_vec3_t b_hat;     /**< earth-fixed bias estimate [N, N, N m] */
    dp_real_t pos_age_s; /**< time since the last accepted position sample was valid, s */
    dp_real_t hdg_age_s; /**< time since the last accepted heading sample was valid, s */
    uint32_t flags;      /**< DP_NAV_FLAG_* */
} dp_nav_out_t;

/** The estimator's 18 states (contiguous, so that one finiteness test covers them). */
typedef struct {
    dp_vec3_t eta_hat;          /**< LF pose [m, m, rad], psi in [-pi, pi) */
    dp_vec3_t nu_hat;           /**< LF body velocity [m/s, m/s, rad/s] */
    dp_vec3_t b_hat;            /**< earth-fixed bias [N, N, N m] */
    dp_real_t xi[DP_DOF][3];    /**< wave states (xi1, xi2, xi3) per DOF; eta_wf = xi2; xi3 (the wave drive) only
                                     for a velocity-aided DOF, else 0 */
} dp_nav_est_t;

/**
 * Estimator state. Caller allocates (static). Holds only derived coefficients, not the configuration (the
 * controller's state must fit 4 KiB on the Cortex-M, tools/wcet/budget.toml).
 */
typedef struct {
    const dp_model_t *model; /**< borrowed: M, Minv, D; must outlive the estimator */
    dp_real_t dt_s;
    /* derived at init */
    dp_real_t phi[DP_DOF][4];   /**< expm(A_w dt) per DOF, row-major [p11 p12 p21 p22] */
    dp_vec3_t K11, K12, K2;     /**< wave and position injection gains (file comment) */
    dp_vec3_t K3, K4;           /**< m o k3, m o k4: bias and velocity injection, N/(m s), N/m (rad for yaw) */
    dp_vec3_t beta;             /**< exp(-dt / T_b) */
    dp_real_t gate0[2];         /**< [DP_NAV_POS] gate_pos_m, [DP_NAV_HDG] gate_hdg_rad */
    dp_real_t gate_rate[2];     /**< gate_pos_rate_m_s, gate_hdg_rate_rad_s */
    dp_real_t stale_s[2];       /**< stale_pos_s, stale_hdg_s */
    dp_real_t lag_max_s;
    uint16_t n_corr_max;        /**< round(corr_dt_max_s / dt) */
    uint16_t reacq_n;
    dp_nav_est_t est;           /**< the estimates (the predicted state at the next step) */
    /* sample bookkeeping, per kind [DP_NAV_POS], [DP_NAV_HDG] */
    uint32_t n[2];              /**< periods since the last accepted sample (saturating) */
    dp_real_t lag_s[2];         /**< latency of the last accepted sample */
    uint16_t run[2];            /**< consecutive in-gate samples while re-acquiring */
    dp_real_t vcoup[DP_DOF][3]; /**< aided DOF: the wave drive's column of expm(A_w3 dt) (into xi1, xi2) and
                                     exp(-a dt) */
    dp_real_t vwc[DP_DOF][2];   /**< -w0^2, -2 lam w0: the wave velocity v_wf = vwc o (xi1, xi2) + xi3 */
    dp_real_t Lp[DP_DOF][6];    /**< aided position gains (xi1, xi2, xi3, eta, m o L_p_nu, m o L_p_b) */
    dp_real_t Lv[DP_DOF][6];    /**< velocity gains (xi1, xi2, xi3, eta, m o L_v_nu, m o L_v_b) */
    dp_real_t gate_vel[2];      /**< gate_vel_m_s, gate_vel_rad_s */
    dp_real_t stale_vel_s;
    uint32_t n_vel;             /**< periods since the last accepted velocity sample (UINT32_MAX: none yet) */
    dp_real_t gate_hold[2];     /**< catch-up gate (step 2): |y~| of the last accepted sample while a re-acquisition
                                     beyond the age-0 gate is being caught up, else 0; m (position), rad (heading) */
    uint8_t status_bits;        /**< internal: bit k kind k initialised, bit 2 + k kind k locked (not re-acquiring) */
    uint8_t mode;               /**< dp_nav_mode_t of the configuration */
    uint8_t explicit_bits;      /**< explicit_gains of the configuration: those DOFs inject with h = dt */
    uint8_t vel_bits;           /**< vel_aid of the configuration */
    /* counters (saturating) */
    uint32_t n_accepted[2];     /**< samples used per kind (including the initialising one) */
    uint32_t n_rejected[2];     /**< samples rejected by the gate per kind */
    uint32_t n_refused_naninf;  /**< calls refused: non-finite flagged sample or tau_T */
    uint32_t n_refused_range;   /**< calls refused: out-of-range, too old (lag) or out-of-order sample */
    uint32_t n_upd_rejected;    /**< predictions refused (non-finite result): state held */
    uint32_t n_vel_accepted;    /**< velocity samples used by an aided DOF */
    uint32_t n_vel_rejected;    /**< velocity samples with a part rejected by its gate */
} dp_nav_t;

/**
 * Validate cfg for a controller period dt_s with the vessel model (Minv computed). Pure.
 * MEASURED: only mode is checked. WAVE_FILTER: every field's range (dp_nav_cfg_t), Fossen's ordering
 * 1/T_b < k3/k4 < w0 < w_c, and the Jury stability of the discrete wave/position loop for every constant sample
 * interval n dt, n = 1 .. DP_NAV_CHECK_N (injection step min(n, n_corr_max) dt); a DOF with explicit gains
 * (explicit_gains bit) instead: the ranges of w0, lam, T_b, k3, k4 and of its K11, K12, K2, and the stability of
 * its five-state error loop for the same intervals (file comment). explicit_gains must have no bit above 2. With
 * vel_aid != 0 also the aiding's fields (dp_nav_cfg_t) and each aided DOF's six-state loop (file comment).
 * @return DP_OK; DP_ERR_INVAL (NULL, out of range, unstable); DP_ERR_NANINF (non-finite field).
 */
dp_status_t dp_nav_check(const dp_nav_cfg_t *cfg, const dp_model_t *model, dp_real_t dt_s);

/**
 * dp_nav_check, then derive the coefficients and set the state to "not initialised" (DP_NAV_FLAG_INIT), all
 * estimates 0, counters 0. In MEASURED mode the state is zeroed and dp_nav_step must not be called.
 * @return as dp_nav_check; self is written only on DP_OK (zeroed otherwise).
 */
dp_status_t dp_nav_init(dp_nav_t *self, const dp_nav_cfg_t *cfg, const dp_model_t *model, dp_real_t dt_s);

/**
 * Apply a new configuration to a running estimator (dp_ctrl_retune): validate it as dp_nav_check does with the
 * estimator's model and period, refuse a change of mode (cold: DP_ERR_COLD), then re-derive the coefficients from
 * the hot fields (gains, wave model, gates, staleness, lags). The estimates and the sample bookkeeping are kept, so
 * a retune never jumps the estimate. Cost: as the derivation in dp_nav_init (cold code).
 * @return DP_OK, DP_ERR_INVAL (NULL or a field out of range), DP_ERR_NANINF, DP_ERR_COLD (nothing changed).
 */
dp_status_t dp_nav_retune(dp_nav_t *self, const dp_nav_cfg_t *cfg);

/**
 * Validate a measurement set against self without changing anything (what dp_nav_step refuses). Pure.
 * @return DP_OK; DP_ERR_NANINF (a flagged field non-finite); DP_ERR_RANGE (a flagged field out of its range,
 *         a lag outside [0, lag_max_s], or a sample not newer than the last accepted one of its kind).
 */
dp_status_t dp_nav_check_meas(const dp_nav_t *self, const dp_nav_meas_t *meas);

/**
 * Initialise from the flagged samples (bumpless engage): position from eta[0..1] if DP_MEAS_POS, heading from
 * eta[2] if DP_MEAS_HDG, nu_hat from nu if DP_MEAS_VEL (else 0); wave states and bias 0. A kind that is not
 * flagged is left not initialised (its first sample in dp_nav_step initialises it). Counters are kept.
 * @return DP_OK, DP_ERR_INVAL (NULL), or dp_nav_check_meas's refusal (nothing changed).
 */
dp_status_t dp_nav_reset(dp_nav_t *self, const dp_nav_meas_t *meas);

/**
 * One period (file comment, steps 1-5). out is always written (on a refusal: the current estimates, flags).
 * @param tau_T thruster force acting over the coming period, body axes, N, N, N m
 * @return DP_OK (estimates valid: position and heading initialised); DP_ERR_STATE (not yet initialised:
 *         DP_NAV_FLAG_INIT; a flagged sample may have initialised one kind); DP_ERR_NANINF / DP_ERR_RANGE (call
 *         refused, state unchanged except n_refused_*); DP_ERR_INVAL (NULL or MEASURED mode).
 */
dp_status_t dp_nav_step(dp_nav_t *self, const dp_nav_meas_t *meas, const dp_vec3_t tau_T, dp_nav_out_t *out);

/** The current estimates, ages and flags without changing state (telemetry of a refused step). Pure. */
void dp_nav_peek(const dp_nav_t *self, dp_nav_out_t *out);

/** 1 when the position has been initialised (eta_hat[0..1] is an estimate, even while the heading is not), else
 *  0. Pure. (The controller checks a setpoint against it on a step without a fresh position.) */
int dp_nav_pos_initialised(const dp_nav_t *self);

/** The innovation gate a sample of kind k (DP_NAV_POS: m, DP_NAV_HDG: rad) taken at the next step meets: gate0 +
 *  rate x its age then (lag 0) + the catch-up gate (step 2). Pure. (The node keeps its own monitor's gate no
 *  tighter than this while the monitor is anchored on the estimate, so that it never refuses what the estimator
 *  would take back.) */
dp_real_t dp_nav_gate(const dp_nav_t *self, int k);

/** 1 while kind k's catch-up gate is open (a re-acquisition beyond the age-0 gate not yet caught up), else 0.
 *  Pure. */
int dp_nav_catching_up(const dp_nav_t *self, int k);

#endif /* DP_NAV_H */
