/**
 * @file dp_mon.h
 * @brief Single-failure monitors of the DP node: per-thruster tracking (thrust and azimuth against a model of the
 *        drive) and navigation plausibility (jumps, frozen solutions) with model-based dead reckoning.
 *
 * A pure module: no I/O, no clock, caller-owned state (dp_mon_t), configuration validated by dp_mon_check_cfg /
 * dp_mon_init, constant cost per call (loops bounded by DP_N_THR_MAX). The node (dp_node.c) feeds it once per tick
 * and applies its verdicts: a latched thruster fault clears that thruster's bit of avail_mask, a rejected or frozen
 * fix is replaced by the dead-reckoned state. docs/node.md "Monitors and single failures" states every rule, every
 * threshold and the detection times; docs/equations.md lists the equations (MON-1 .. MON-7).
 *
 * Thruster tracking (per thruster i, every period dt, only while the thruster is otherwise available):
 *   drive model (MON-1), the first-order lag with rate limits the SIL's drives and a real propeller speed loop have:
 *     f_hat_dot = sat((clamp(f_cmd, 0, f_max) - f_hat) / T_f, -df_dn, +df_up)
 *     a_hat_dot = sat(wrap(a_cmd - a_hat) / T_a, -dalpha_max, +dalpha_max)
 *   time-scaled band (MON-2): b_f = f_band + f_band_rel |f_hat| + band_t |f_hat_dot|,
 *                             b_a = a_band + band_t |a_hat_dot|
 *   CUSUM of the excess (MON-3): S_f <- max(0, S_f + (|f_fb - f_hat| - b_f) dt); fault when S_f >= f_cusum
 *                                (same for the azimuth with wrap(a_fb - a_hat), b_a, a_cusum)
 *   implausible feedback (MON-4): |f_fb| > fb_max_rel max(f_max, f_hat) or non-finite: fault at once.
 *   A fault is latched (the thruster stays out of the allocation) until dp_mon_thr_reset (operator reset).
 *
 * Nav plausibility (on every GLOBAL_POSITION_INT / ATTITUDE sample the node accepted as well-formed):
 *   dead-reckoned state (MON-5): nu_dot = M^-1 (tau_T + d_f - D nu), eta_dot = J(psi) nu, Euler with dt, reset to
 *     every accepted sample; d_f is the observer's d_hat low-pass filtered (time constant d_tau_s) while nav is
 *     trusted, frozen while it is not;
 *   jump gate (MON-6): a fix is rejected when |p - p_dr| > max(pos_gate + pos_gate_rate a, pos_gate_floor) (a =
 *     age of the last accepted fix), or its velocity differs from the dead-reckoned one by more than vel_gate +
 *     accel_max a; heading likewise with max(yaw_gate + yaw_gate_rate a, yaw_gate_floor);
 *   frozen: every field of the sample (lat, lon, vn, ve / yaw, yaw rate) identical while thrust acts (sum |f_fb| of
 *     the available thrusters >= freeze_f_N): attitude after freeze_s; position after freeze_s when the attitude is
 *     frozen too, the reckoning has left the repeated fix by freeze_dx_m, another nav source moved (peer_live) or
 *     the source is a real sensor (live_sensors) and has repeated DP_MON_LIVE_REPEATS times, else after
 *     freeze_long_s; a frozen source's samples are rejected until one differs, judged or not (in STANDBY too:
 *     an engage never takes a frozen fix);
 *   dead reckoning stands in for rejected samples for up to dr_max_s; after that the node lets nav go stale
 *     (hold thrust) and time out (STANDBY), and the monitor re-anchors on the next well-formed sample.
 */
#ifndef DP_MON_H
#define DP_MON_H

#include "dp_types.h"
#include "dp_model.h"

/**
 * Repeats that make a run of identical positions from a real sensor (dp_mon_t.live_sensors) frozen once it has
 * also lasted freeze_s: three identical fixes. A live receiver at sea (0.2 m of noise, the hull's wave motion)
 * repeats its fix to the 1e-7 deg of GLOBAL_POSITION_INT about once in 10^4 fixes; twice in a row, once in 10^8.
 */
#define DP_MON_LIVE_REPEATS 2u

/** Monitor configuration (node parameters MON_*; dp_mon_default_cfg gives the documented defaults). */
typedef struct {
    uint8_t thr_enable;        /**< (MON_THR_EN) 1: thruster tracking monitors on; 0, 1; default 1 */
    dp_real_t T_f_s;           /**< (MON_TF) drive thrust lag of the model, s, [0, 30]; 0: rate limit only;
                                    default 1.0 (D-SHIP-2) */
    dp_real_t T_a_s;           /**< (MON_TA) azimuth servo lag of the model, s, [0, 30]; default 0.5 */
    dp_real_t f_band_N;        /**< (MON_FBAND) static thrust band b_f at rest, N, [0, 1e7]; default 1000 */
    dp_real_t f_band_rel;      /**< (MON_FBAND_REL) band part proportional to |f_hat|, [0, 1]; default 0.05 */
    dp_real_t band_t_s;        /**< (MON_BAND_T) time scale of the rate term of both bands (lag and timing
                                    uncertainty), s, [0, 10]; default 0.2 */
    dp_real_t a_band_rad;      /**< (MON_ABAND) static azimuth band b_a, rad, [0, pi]; default 0.0349 (2 deg) */
    dp_real_t f_cusum_Ns;      /**< (MON_FCUSUM) CUSUM threshold of the thrust excess, N s, (0, 1e8];
                                    default 3000 (6 kN excess: 0.5 s) */
    dp_real_t a_cusum_rad_s;   /**< (MON_ACUSUM) CUSUM threshold of the azimuth excess, rad s, (0, 100];
                                    default 0.0873 (5 deg s: 10 deg excess in 0.5 s) */
    dp_real_t fb_max_rel;      /**< (MON_FB_MAXREL) feedback above fb_max_rel max(f_max, f_hat) is implausible,
                                    [1, 10]; default 1.5 (the core's own bound) */
    uint8_t nav_enable;        /**< (MON_NAV_EN) 1: nav plausibility on; 0, 1; default 1 */
    dp_real_t accel_max_m_s2;  /**< (MON_ACC_MAX) largest acceleration of the vessel, m/s^2, (0, 10];
                                    default 0.3 */
    dp_real_t pos_gate_m;      /**< (MON_POS_GATE) position innovation gate at age 0, m, (0, 1000]; default 2 */
    dp_real_t pos_gate_rate_m_s; /**< (MON_POS_GRATE) growth of the gate with the age of the last accepted fix,
                                    m/s, [0, 10]; default 0.1 */
    dp_real_t vel_gate_m_s;    /**< (MON_VEL_GATE) velocity innovation gate at age 0, m/s, (0, 50]; default 0.5 */
    dp_real_t yaw_gate_rad;    /**< (MON_YAW_GATE) heading innovation gate at age 0, rad, (0, pi]; default 0.1 */
    dp_real_t yaw_gate_rate_rad_s; /**< (MON_YAW_GRATE) its growth with age, rad/s, [0, 1]; default 0.01 */
    dp_real_t freeze_s;        /**< (MON_FREEZE_S) identical samples for this long while thrust acts: frozen,
                                    s, [0.2, 60]; default 1.0 */
    dp_real_t freeze_dx_m;     /**< (MON_FREEZE_DX) a run of identical positions is frozen after freeze_s only
                                    when the attitude is frozen too or the dead reckoning has moved this far from
                                    the repeated fix ("innovations that stop moving"), m, (0, 100]; default 0.5 */
    dp_real_t freeze_long_s;   /**< (MON_FREEZE_LONG) identical positions for this long while thrust acts are
                                    frozen whatever else, s, [freeze_s, 600]; default 20 (a still, noise-free
                                    position repeats for up to 5.2 s in the SIL at station) */
    dp_real_t freeze_f_N;      /**< (MON_FREEZE_F) "thrust acts": sum |f_fb| of available thrusters >= this, N,
                                    [0, 1e8]; default 5000 */
    dp_real_t dr_max_s;        /**< (MON_DR_MAX_S) longest dead reckoning in place of rejected samples, s,
                                    [0, 600]; default 60 */
    dp_real_t d_tau_s;         /**< (MON_D_TAU) low-pass time constant of the disturbance the dead reckoning
                                    uses, s, [0.1, 1000]; default 10 */
} dp_mon_cfg_t;

/** Latched thruster fault bits (dp_mon_thr_t.fault). */
#define DP_MON_THR_F_TRACK   (1u << 0) /**< thrust does not follow its command (MON-3) */
#define DP_MON_THR_A_TRACK   (1u << 1) /**< azimuth does not follow its command (MON-3) */
#define DP_MON_THR_IMPLAUS   (1u << 2) /**< implausible feedback (MON-4) */

/** Per-thruster monitor state. */
typedef struct {
    dp_real_t f_hat_N;         /**< model thrust, N */
    dp_real_t a_hat_rad;       /**< model azimuth, rad in [-pi, pi) */
    dp_real_t s_f_Ns;          /**< thrust CUSUM, N s, in [0, f_cusum] */
    dp_real_t s_a_rad_s;       /**< azimuth CUSUM, rad s */
    dp_real_t e_f_N;           /**< last thrust residual f_fb - f_hat, N (telemetry, tests) */
    dp_real_t e_a_rad;         /**< last azimuth residual, rad */
    uint8_t synced;            /**< 1: the model has been seeded from feedback */
    uint8_t fault;             /**< DP_MON_THR_* latched */
    uint32_t n_trips;          /**< times a fault was latched */
} dp_mon_thr_t;

/** Inputs of one thruster for one period. */
typedef struct {
    uint8_t track;             /**< 1: the thruster is otherwise available (fresh, healthy): monitor it;
                                    0: resynchronise the model to the feedback, no verdict */
    dp_real_t f_cmd_N;         /**< thrust command of the previous period as the drive executes it (0 when
                                    disabled), N */
    dp_real_t alpha_cmd_rad;   /**< azimuth command of the previous period, rad */
    dp_real_t f_fb_N;          /**< feedback now, N */
    dp_real_t alpha_fb_rad;    /**< feedback now, rad */
    dp_real_t f_max_N;         /**< the thruster's limits now (eq. 44; hot writes are picked up) */
    dp_real_t f_min_N;         /**< < 0: reverse thrust down to f_min_N (reversible azimuth, tunnel: D-ALLOC-10);
                                    >= 0: unidirectional, the model's floor is 0 */
    dp_real_t df_up_N_s, df_dn_N_s, dalpha_max_rad_s;
} dp_mon_thr_in_t;

/** Verdict on one nav sample (dp_mon_nav_pos / dp_mon_nav_att). */
typedef enum {
    DP_MON_NAV_ACCEPT = 0,     /**< plausible: use it (the dead reckoning has been reset to it) */
    DP_MON_NAV_JUMP = 1,       /**< outside the gate: rejected */
    DP_MON_NAV_FROZEN = 2      /**< part of a frozen run: rejected */
} dp_mon_nav_verdict_t;

/** Nav monitor state for one source (position or attitude). */
typedef struct {
    uint8_t have;              /**< 1: an accepted sample exists */
    uint8_t frozen;            /**< 1: the current run of identical samples is declared frozen */
    uint8_t jump;              /**< 1: the last sample was rejected by the gate */
    uint8_t rejecting;         /**< 1: the last sample was rejected (jump or frozen) */
    uint64_t t_acc_us;         /**< time of the last accepted sample */
    uint64_t t_same_us;        /**< start of the current run of identical samples (0: none) */
    uint8_t n_same;            /**< samples of the current run identical to the one before it (saturating) */
    int32_t raw[4];            /**< last sample's fields (position: lat, lon, vn cm/s, ve cm/s; attitude: the bit
                                    images of yaw and yaw rate as float) */
    uint32_t n_jump;           /**< samples rejected by the gate */
    uint32_t n_frozen;         /**< samples rejected as frozen */
    uint32_t n_freeze_events;  /**< frozen runs declared */
} dp_mon_src_t;

/** Monitor state. Caller allocates; dp_mon_init fills it. */
typedef struct {
    dp_mon_cfg_t cfg;
    dp_real_t dt_s;
    dp_mon_thr_t thr[DP_N_THR_MAX];
    dp_mon_src_t pos;
    dp_mon_src_t att;
    dp_vec3_t eta_dr;          /**< dead-reckoned [x m, y m, psi rad] */
    dp_vec3_t nu_dr;           /**< dead-reckoned [u m/s, v m/s, r rad/s] */
    dp_vec3_t d_f;             /**< filtered disturbance used by the dead reckoning, N, N, N m */
    uint8_t d_init;            /**< 1: d_f seeded */
    uint8_t thrust_acts;       /**< 1: the last thruster step saw sum |f_fb| >= freeze_f_N */
    uint8_t nav_active;        /**< 1: samples are judged (the node: in AUTO); 0: every sample is accepted and
                                    re-anchors the reckoning (dp_mon_nav_set_active) */
    uint32_t n_dr_ticks;       /**< ticks with a source rejecting (the reckoning runs on the model alone) */
    uint8_t peer_live;         /**< set by the caller before dp_mon_nav_pos when the node has another nav source:
                                    1 when another source in use has delivered a position different from its
                                    previous one since this source's last distinct accepted position; a run of
                                    identical positions is then frozen after freeze_s (the cross-check of two
                                    references). 0 with one source (the default) */
    uint8_t live_sensors;      /**< set by the caller: 1 when the samples come from real sensors, whose noise and
                                    the hull's first-order wave motion never repeat a fix (the node: while its
                                    controller runs the wave-filtering estimator, WAVE_FILTER); a run of identical
                                    positions is then frozen after DP_MON_LIVE_REPEATS repeats and freeze_s. 0
                                    (the default): a noise-free source
                                    may repeat at rest, and freeze_long_s decides when nothing else does */
    dp_real_t pos_gate_floor_m;   /**< set by the caller: the position gate of MON-6 is never below this, m (0:
                                       none). The node sets the estimator's own gate (dp_nav_gate) while the monitor
                                       is anchored on the estimate (WAVE_FILTER, a gap longer than the stale age) or
                                       the estimator catches up after one */
    dp_real_t yaw_gate_floor_rad; /**< the same for the heading gate, rad */
    int initialised;
} dp_mon_t;

/** The documented defaults. Never fails. */
void dp_mon_default_cfg(dp_mon_cfg_t *cfg);

/** Check every field of cfg against its documented range. @return DP_OK, DP_ERR_INVAL (NULL, out of range),
 *  DP_ERR_NANINF. Pure. */
dp_status_t dp_mon_check_cfg(const dp_mon_cfg_t *cfg);

/** Validate cfg and dt_s (in [1e-3, 10]) and start with no thruster synced, no fault, no nav reference.
 *  @return DP_OK or the error of dp_mon_check_cfg (self then not initialised). */
dp_status_t dp_mon_init(dp_mon_t *self, const dp_mon_cfg_t *cfg, dp_real_t dt_s);

/** Apply a new configuration (parameter write) keeping the states. @return as dp_mon_check_cfg; nothing
 *  changes on error. */
dp_status_t dp_mon_retune(dp_mon_t *self, const dp_mon_cfg_t *cfg);

/**
 * One period of the thruster monitors (MON-1 .. MON-4) for thrusters 0..n-1. Cost: n x (constant, 2 divisions).
 * @param in     n inputs
 * @param newly  out (may be NULL): bit i set when thruster i's fault was latched in this call
 * @return the latched fault mask (bit i: thruster i has a DP_MON_THR_* fault); 0 if self/in NULL or n too large.
 */
uint32_t dp_mon_thr_step(dp_mon_t *self, const dp_mon_thr_in_t *in, unsigned n, uint32_t *newly);

/** Operator reset: clear the latched faults of the thrusters in mask and resynchronise their models. */
void dp_mon_thr_reset(dp_mon_t *self, uint32_t mask);

/** Latched fault mask (bit i: thruster i). */
uint32_t dp_mon_thr_faults(const dp_mon_t *self);

/**
 * Judge one position sample (already range-checked by the node) in local NED: x, y m; NED velocity vn, ve m/s;
 * the raw fields for the frozen test. On ACCEPT the dead reckoning is reset to it.
 * Cost: constant.
 */
dp_mon_nav_verdict_t dp_mon_nav_pos(dp_mon_t *self, dp_real_t x_m, dp_real_t y_m, dp_real_t vn_m_s,
                                    dp_real_t ve_m_s, const int32_t raw[4], uint64_t t_us);

/** Judge one attitude sample (yaw rad, yaw rate rad/s, raw bit images). On ACCEPT the dead reckoning's heading and
 *  yaw rate are reset to it. Cost: constant. */
dp_mon_nav_verdict_t dp_mon_nav_att(dp_mon_t *self, dp_real_t yaw_rad, dp_real_t r_rad_s, const int32_t raw[2],
                                    uint64_t t_us);

/**
 * Propagate the dead reckoning by one period (MON-5) with the vessel model, the force the thrusters deliver
 * (tau_T, from feedback) and the observer's disturbance estimate d_hat (filtered into d_f while nav is trusted).
 * Cost: two 3x3 products.
 */
void dp_mon_nav_tick(dp_mon_t *self, const dp_model_t *model, const dp_vec3_t tau_T, const dp_vec3_t d_hat);

/** Judge nav samples (on = 1, the node does so in AUTO) or follow the stream (0: every sample accepted, frozen runs
 *  and rejections cleared). */
void dp_mon_nav_set_active(dp_mon_t *self, int on);

/** A nav-only monitor of a further nav source (dp_node_navsel.h) follows the node's main monitor: its
 *  configuration and the "thrust acts" verdict of the thruster step. Pure copy; NULL is ignored. */
void dp_mon_nav_follow(dp_mon_t *self, const dp_mon_t *lead);

/** Re-anchor the dead reckoning on a better solution (the node's blend of other nav sources, dp_node_navsel.h):
 *  pos: position [x, y] of eta and body velocity [u, v] of nu; att: heading eta[2] and yaw rate nu[2]. No sample is
 *  accepted: the age of the last accepted one (and so the gate's growth, dr_max_s) runs on. NULL is ignored. */
void dp_mon_nav_anchor(dp_mon_t *self, const dp_vec3_t eta, const dp_vec3_t nu, int pos, int att);

/** 1 while the source's samples are being rejected and its dead reckoning may stand in for them at t_us (age of
 *  the last accepted sample <= dr_max_s). */
int dp_mon_dr_valid(const dp_mon_t *self, const dp_mon_src_t *src, uint64_t t_us);

#endif /* DP_MON_H */
