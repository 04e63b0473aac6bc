/**
 * @file dp_node_param.c
 * @brief The parameter table: MAVLink parameter names (<= 16 chars) mapped onto the fields of dp_node_cfg_t
 *        (gains, limits, thruster geometry, node timeouts), each with a type and a range. Defaults are the
 *        values of dp_node_default_cfg() (for the controller: config/holdfast.toml through dp_ctrl_default_cfg).
 *
 * A pure table: it reads and writes fields of a dp_node_cfg_t and calls nothing of the node. The write path
 * (dp_node_param_set, in dp_node_core.c) checks a value here (type, integrality, range), stores it in place
 * (the old bytes of the one field are kept), has the node's rules and the core judge the new configuration
 * (dp_ctrl_check_cfg in STANDBY, dp_ctrl_retune in AUTO) and restores the field if either refuses.
 * Axis suffixes: _X surge, _Y sway, _N yaw. Thrusters are numbered from 1 (THR1 = index 0 = CAN id 0x110).
 */
#include "dp_node_priv.h"
#include "dp_math.h"

#include <string.h>

typedef enum {
    PT_REAL = 0, /* dp_real_t */
    PT_U8 = 1,   /* uint8_t */
    PT_U16 = 2,  /* uint16_t */
    PT_U32MS = 3,/* uint32_t in us, parameter in ms */
    PT_INT = 4   /* int or enum (enum size is the ABI's: 1 byte on arm-none-eabi, 4 on the host) */
} ptype_t;

#define PF_COLD 0x01u /* structural: STANDBY only (the cold fields of dp_ctrl_retune, and node geometry) */

typedef struct {
    char name[DP_NODE_PARAM_NAME_LEN + 1];
    uint8_t type;
    uint8_t flags;
    uint16_t off;
    uint8_t size;  /* bytes of the field (PT_INT: 1, 2 or 4) */
    float min;
    float max;
} pdef_t;

DP_STATIC_ASSERT(sizeof(dp_obs_kind_t) <= 4 && sizeof(dp_law_kind_t) <= 4 && sizeof(dp_phidot_mode_t) <= 4 &&
                 sizeof(dp_theta_mode_t) <= 4 && sizeof(dp_nav_mode_t) <= 4 && sizeof(int) <= 4,
                 int_fields_fit_4_bytes);
DP_STATIC_ASSERT(sizeof(dp_node_cfg_t) < 65535u, cfg_offsets_fit_u16);

#define OFF(fld) ((uint16_t)offsetof(dp_node_cfg_t, fld))
#define SZ(fld) ((uint8_t)sizeof(((const dp_node_cfg_t *)0)->fld))
#define P(nm, ty, fl, fld, lo, hi) { nm, ty, fl, OFF(fld), SZ(fld), lo, hi }
#define PR(nm, fld, lo, hi, fl) P(nm, PT_REAL, fl, fld, lo, hi)
#define PV3(pre, fld, lo, hi, fl) PR(pre "_X", fld[0], lo, hi, fl), PR(pre "_Y", fld[1], lo, hi, fl), \
                                  PR(pre "_N", fld[2], lo, hi, fl)
/* Thrust limits: the table's bounds are wide (+-2 MN); what the node's CAN codec can carry decides
 * (dp_node_validate_cfg: 1.5 max(f_max, -f_min) within the thruster's THRUST_SP / THRUST range, +-163835 N in the
 * shipped holdfast.dbc, the vessel's own scaling in a vessel build: docs/vessels.md). */
#define PTHR(i)                                                                                                    \
    PR("THR" #i "_X", ctrl.alloc.thr[i - 1].x_m, -500.0f, 500.0f, PF_COLD),                                        \
    PR("THR" #i "_Y", ctrl.alloc.thr[i - 1].y_m, -500.0f, 500.0f, PF_COLD),                                        \
    PR("THR" #i "_FMIN", ctrl.alloc.thr[i - 1].f_min_N, -2.0e6f, 2.0e6f, 0u),                                      \
    PR("THR" #i "_FMAX", ctrl.alloc.thr[i - 1].f_max_N, 0.0f, 2.0e6f, 0u),                                         \
    PR("THR" #i "_DFUP", ctrl.alloc.thr[i - 1].df_up_N_s, 0.0f, 1e7f, 0u),                                         \
    PR("THR" #i "_DFDN", ctrl.alloc.thr[i - 1].df_dn_N_s, 0.0f, 1e7f, 0u),                                         \
    PR("THR" #i "_DAMAX", ctrl.alloc.thr[i - 1].dalpha_max_rad_s, 0.0f, 10.0f, 0u),                                \
    PR("THR" #i "_Q", ctrl.alloc.Q[i - 1], 0.0f, 1e6f, 0u),                                                        \
    PR("THR" #i "_U", ctrl.alloc.U[i - 1], 0.0f, 1e6f, 0u)
/* ---- allocator kinds, bias, hold, power (D-ALLOC-9/10): per-thruster rows of the block in k_params ---- */
/* THRk_FMIN < 0 (above) is the reverse thrust limit of a reversible or tunnel thruster (D-ALLOC-10). */
#define PTHR_ALC(i)                                                                                                \
    P("THR" #i "_KIND", PT_U8, PF_COLD, ctrl.alloc.thr[i - 1].kind, 0.0f, 2.0f),                                  \
    PR("THR" #i "_AFIX", ctrl.alloc.thr[i - 1].alpha_fixed_rad, -3.1415927f, 3.1415927f, PF_COLD),                 \
    PR("THR" #i "_ABIAS", ctrl.alloc.alpha_bias_rad[i - 1], -3.1415927f, 3.1415927f, 0u)

static const pdef_t k_params[] = {
    /* node */
    P("NAV_STALE_MS", PT_U32MS, 0u, nav_stale_us, 1.0f, 60000.0f),
    P("NAV_TMO_MS", PT_U32MS, 0u, nav_timeout_us, 1.0f, 60000.0f),
    P("FB_TMO_MS", PT_U32MS, 0u, fb_timeout_us, 1.0f, 10000.0f),
    P("FB_RECOVER_N", PT_U8, 0u, fb_recover_n, 1.0f, 100.0f),
    P("CNT_MAX_DELTA", PT_U8, 0u, cnt_max_delta, 1.0f, 14.0f),
    PR("SP_SPEED", sp_speed_m_s, 0.0f, 5.0f, 0u),
    PR("SP_YAWRATE", sp_yaw_rate_rad_s, 0.0f, 0.5f, 0u),
    PR("SP_MAX_DIST", sp_max_dist_m, 0.0f, 1e5f, 0u),
    PR("NAV_MAX_DIST", nav_max_dist_m, 1.0f, 1e5f, PF_COLD),
    P("SIGN_REQUIRE", PT_U8, 0u, sign_require, 0.0f, 1.0f),
    P("SIGN_NAV", PT_U8, 0u, sign_nav, 0.0f, 1.0f),
    P("NAV_SYSID", PT_U8, PF_COLD, nav_sysid, 0.0f, 255.0f),
    P("NAV_COMPID", PT_U8, PF_COLD, nav_compid, 0.0f, 255.0f),
    /* a second nav source and the selection (dp_node_navsel.h, docs/node.md "Two nav sources") */
    P("NAV2_COMPID", PT_U8, PF_COLD, nav2_compid, 0.0f, 255.0f),
    PR("NAV_DIS_M", navsel.dis_m, 0.01f, 1000.0f, 0u),
    PR("NAV_DIS_YAW", navsel.dis_yaw_rad, 1e-3f, 3.14159f, 0u),
    PR("NAV_RAMP", navsel.ramp_m_s, 1e-3f, 10.0f, 0u),
    PR("NAV_YRAMP", navsel.ramp_yaw_rad_s, 1e-4f, 1.0f, 0u),
    P("TEL_FAST_DIV", PT_U8, 0u, tel_fast_div, 1.0f, 100.0f),
    P("TEL_SLOW_DIV", PT_U8, 0u, tel_slow_div, 1.0f, 100.0f),
    P("SIGN_SETUP", PT_U8, 0u, sign_setup, 0.0f, 1.0f),
    P("ARMING_CHECK", PT_U8, 0u, arming_check, 1.0f, 1.0f),
    P("ALM_SET_MS", PT_U32MS, 0u, alarm_set_us, 0.0f, 60000.0f),
    P("ALM_CLR_MS", PT_U32MS, 0u, alarm_clear_us, 0.0f, 600000.0f),
    P("ALM_REPEAT_MS", PT_U32MS, 0u, alarm_repeat_us, 0.0f, 600000.0f),
    /* monitors (dp_mon.h, docs/node.md "Monitors and single failures") */
    /* MON_RESET is an action: the core runs dp_node_mon_reset on the mask written and puts the field back to 0 */
    P("MON_RESET", PT_U8, 0u, mon_reset_mask, 0.0f, 255.0f),
    P("MON_THR_EN", PT_U8, 0u, mon.thr_enable, 0.0f, 1.0f),
    PR("MON_TF", mon.T_f_s, 0.0f, 30.0f, 0u),
    PR("MON_TA", mon.T_a_s, 0.0f, 30.0f, 0u),
    PR("MON_FBAND", mon.f_band_N, 0.0f, 1e7f, 0u),
    PR("MON_FBAND_REL", mon.f_band_rel, 0.0f, 1.0f, 0u),
    PR("MON_BAND_T", mon.band_t_s, 0.0f, 10.0f, 0u),
    PR("MON_ABAND", mon.a_band_rad, 0.0f, 3.14159f, 0u),
    PR("MON_FCUSUM", mon.f_cusum_Ns, 1e-3f, 1e8f, 0u),
    PR("MON_ACUSUM", mon.a_cusum_rad_s, 1e-6f, 100.0f, 0u),
    PR("MON_FB_MAXREL", mon.fb_max_rel, 1.0f, 10.0f, 0u),
    P("MON_NAV_EN", PT_U8, 0u, mon.nav_enable, 0.0f, 1.0f),
    PR("MON_ACC_MAX", mon.accel_max_m_s2, 1e-3f, 10.0f, 0u),
    PR("MON_POS_GATE", mon.pos_gate_m, 1e-3f, 1000.0f, 0u),
    PR("MON_POS_GRATE", mon.pos_gate_rate_m_s, 0.0f, 10.0f, 0u),
    PR("MON_VEL_GATE", mon.vel_gate_m_s, 1e-3f, 50.0f, 0u),
    PR("MON_YAW_GATE", mon.yaw_gate_rad, 1e-4f, 3.14159f, 0u),
    PR("MON_YAW_GRATE", mon.yaw_gate_rate_rad_s, 0.0f, 1.0f, 0u),
    PR("MON_FREEZE_S", mon.freeze_s, 0.2f, 60.0f, 0u),
    PR("MON_FREEZE_DX", mon.freeze_dx_m, 1e-3f, 100.0f, 0u),
    PR("MON_FREEZE_LONG", mon.freeze_long_s, 0.2f, 600.0f, 0u),
    PR("MON_FREEZE_F", mon.freeze_f_N, 0.0f, 1e8f, 0u),
    PR("MON_DR_MAX_S", mon.dr_max_s, 0.0f, 600.0f, 0u),
    PR("MON_D_TAU", mon.d_tau_s, 0.1f, 1000.0f, 0u),
    /* navigation estimator (dp_nav.h, D-NAV-*): the wave filter switched on in STANDBY, the sea's peak frequency
     * entered by the operator (D-NAV-10: w0 = 2 pi / Tp), its low-pass, bias and velocity injections, the
     * staleness alarm ages; dp_nav_check judges the set (w0 < w_c, Fossen's 1/T_b < k3/k4 < w0) */
    P("EST_MODE", PT_INT, PF_COLD, ctrl.nav.mode, 0.0f, 1.0f), /* 1: DP_NAV_MODE_WAVE_FILTER */
    PV3("EST_W0", ctrl.nav.omega0_rad_s, 0.1f, 3.0f, 0u),
    PV3("EST_WC", ctrl.nav.omega_c_rad_s, 0.0f, 10.0f, 0u),
    PV3("EST_K3", ctrl.nav.k3, 0.0f, 1e3f, 0u),
    PV3("EST_K4", ctrl.nav.k4, 0.0f, 1e3f, 0u),
    PV3("EST_LAM", ctrl.nav.lambda, 0.0f, 1.0f, 0u),
    PV3("EST_ZETA", ctrl.nav.zeta_n, 0.0f, 2.0f, 0u),
    PV3("EST_TB", ctrl.nav.T_b_s, 0.0f, 1e5f, 0u),
    /* explicit (e.g. Kalman-designed) gains of the DOFs whose bit is set in EST_EXPL (D-NAV-12) */
    P("EST_EXPL", PT_INT, 0u, ctrl.nav.explicit_gains, 0.0f, 7.0f),
    PV3("EST_K11", ctrl.nav.K11, -1e3f, 1e3f, 0u),
    PV3("EST_K12", ctrl.nav.K12, -1e3f, 1e3f, 0u),
    PV3("EST_K2", ctrl.nav.K2, 0.0f, 1e3f, 0u),
    /* innovation gates, re-acquisition, injection step, largest sample age */
    PR("EST_GATE_POS", ctrl.nav.gate_pos_m, 0.0f, 1e3f, 0u),
    PR("EST_GATE_PRATE", ctrl.nav.gate_pos_rate_m_s, 0.0f, 100.0f, 0u),
    PR("EST_GATE_HDG", ctrl.nav.gate_hdg_rad, 0.0f, 3.1415927f, 0u),
    PR("EST_GATE_HRATE", ctrl.nav.gate_hdg_rate_rad_s, 0.0f, 1.0f, 0u),
    P("EST_REACQ_N", PT_INT, 0u, ctrl.nav.reacq_n, 1.0f, 1000.0f),
    PR("EST_CORR_DT", ctrl.nav.corr_dt_max_s, 0.0f, 640.0f, 0u),
    PR("EST_LAG_MAX", ctrl.nav.lag_max_s, 0.0f, 10.0f, 0u),
    PR("EST_STALE_POS", ctrl.nav.stale_pos_s, 0.0f, 3600.0f, 0u),
    PR("EST_STALE_HDG", ctrl.nav.stale_hdg_s, 0.0f, 3600.0f, 0u),
    P("EST_MAX_MS", PT_U32MS, 0u, est_max_us, 0.0f, 600000.0f), /* the hold / STANDBY chain's delay (D-NODE-13) */
    P("EST_LAG_POS_MS", PT_U32MS, 0u, pos_lag_us, 0.0f, 10000.0f), /* the position reference's latency */
    P("EST_LAG_HDG_MS", PT_U32MS, 0u, hdg_lag_us, 0.0f, 10000.0f), /* the heading sensor's latency */
    /* observer, eqs. (7), (8), (16) */
    P("OBS_KIND", PT_INT, PF_COLD, ctrl.obs.kind, 0.0f, 2.0f),
    PV3("OBS_LD", ctrl.obs.L_d, 0.0f, 1e9f, 0u),
    PV3("OBS_EPS0", ctrl.obs.eps0, 0.0f, 1e12f, 0u),
    PR("OBS_R", ctrl.obs.r, 0.0f, 1.0f, 0u),
    PV3("OBS_K0", ctrl.obs.K0, 0.0f, 1e3f, 0u),
    PV3("OBS_LMAX", ctrl.obs.L_hat_max, 0.0f, 1e12f, 0u),
    /* law, eqs. (25)-(34), (46), (47) */
    P("LAW_KIND", PT_INT, PF_COLD, ctrl.law.kind, 0.0f, 3.0f), /* 3: DP_LAW_PID (D-LAW-6) */
    PV3("LAW_K1", ctrl.law.K1, 0.0f, 100.0f, 0u),
    PV3("LAW_EPS1", ctrl.law.eps1, 0.0f, 100.0f, 0u),
    PR("LAW_R1", ctrl.law.r1, 0.0f, 1.0f, 0u),
    PV3("LAW_LAM", ctrl.law.lambda, 0.0f, 100.0f, 0u),
    PR("LAW_RHO", ctrl.law.rho, 0.0f, 1.0f, 0u),
    PV3("LAW_K2", ctrl.law.K2, 0.0f, 100.0f, 0u),
    PV3("LAW_EPS2", ctrl.law.eps2, 0.0f, 100.0f, 0u),
    PR("LAW_R2", ctrl.law.r2, 0.0f, 1.0f, 0u),
    P("LAW_PHIDOT", PT_INT, PF_COLD, ctrl.law.phidot_mode, 0.0f, 2.0f),
    P("LAW_THETA", PT_INT, PF_COLD, ctrl.law.theta_mode, 0.0f, 2.0f),
    PV3("LAW_TAUMAX", ctrl.law.tau_max, 0.0f, 1e12f, 0u),
    PV3("NIT_K1", ctrl.law.nitsm_k1, 0.0f, 100.0f, 0u),
    PV3("NIT_K2", ctrl.law.nitsm_k2, 0.0f, 100.0f, 0u),
    PV3("NIT_K3", ctrl.law.nitsm_k3, 0.0f, 100.0f, 0u),
    PV3("NIT_K4", ctrl.law.nitsm_k4, 0.0f, 100.0f, 0u),
    PV3("LAW_INTMAX", ctrl.law.int_max, 0.0f, 1e12f, 0u),
    /* the DP PID (LAW_KIND 3; D-LAW-6): tau_c = -R^T (Kp e + Ki z) - Kd nu - PID_FF R^T b_hat */
    PV3("PID_KP", ctrl.law.pid_Kp, 0.0f, 1e12f, 0u),
    PV3("PID_KI", ctrl.law.pid_Ki, 0.0f, 1e12f, 0u),
    PV3("PID_KD", ctrl.law.pid_Kd, 0.0f, 1e12f, 0u),
    PR("PID_FF", ctrl.law.pid_ff, 0.0f, 1.0f, 0u),
    /* ADS, eq. (29) */
    P("ADS_ENABLE", PT_INT, PF_COLD, ctrl.ads.enable, 0.0f, 1.0f),
    PV3("ADS_KCHI", ctrl.ads.K_chi, 0.0f, 1e3f, 0u),
    PV3("ADS_CHIMAX", ctrl.ads.chi_max, 0.0f, 1e3f, 0u),
    /* allocation, eqs. (42)-(44) */
    P("ALC_ENABLE", PT_INT, PF_COLD, ctrl.alloc_enable, 0.0f, 1.0f),
    P("ALC_N_THR", PT_U8, PF_COLD, ctrl.alloc.n_thr, 1.0f, (float)DP_N_THR_MAX),
    P("ALC_MAX_ITER", PT_U16, 0u, ctrl.alloc.max_iter, 1.0f, (float)DP_ALLOC_ITER_MAX),
    PV3("ALC_W", ctrl.alloc.W, 0.0f, 1e9f, 0u),
    PR("ALC_FTURN", ctrl.alloc.f_turn_N, 0.0f, 1e6f, 0u),
    PR("ALC_FREF", ctrl.alloc.f_ref_N, 0.0f, 1e7f, 0u),
    PR("ALC_LREF", ctrl.alloc.l_ref_m, 0.0f, 1e3f, 0u),
#if DP_N_THR_MAX >= 1
    PTHR(1),
#endif
#if DP_N_THR_MAX >= 2
    PTHR(2),
#endif
#if DP_N_THR_MAX >= 3
    PTHR(3),
#endif
#if DP_N_THR_MAX >= 4
    PTHR(4),
#endif
#if DP_N_THR_MAX >= 5
    PTHR(5),
#endif
#if DP_N_THR_MAX >= 6
    PTHR(6),
#endif
#if DP_N_THR_MAX >= 7
    PTHR(7),
#endif
#if DP_N_THR_MAX >= 8
    PTHR(8),
#endif
    /* ---- begin block: allocator kinds, bias, hold, power (D-ALLOC-9/10; 6 + 3 per thruster = 30 rows) ---- */
    /* ALC_UBIAS = 0 and ALC_FBIAS = 0 switch the bias off; all six 0: the paper's cost */
    PR("ALC_FBIAS", ctrl.alloc.f_bias_N, 0.0f, 1e7f, 0u),
    PR("ALC_UBIAS", ctrl.alloc.U_bias, 0.0f, 1e6f, 0u),
    PR("ALC_BIAS_ON", ctrl.alloc.bias_util_on, 0.0f, 10.0f, 0u),
    PR("ALC_BIAS_OFF", ctrl.alloc.bias_util_off, 0.0f, 10.0f, 0u),
    PR("ALC_QPOW", ctrl.alloc.Q_pow, 0.0f, 1e6f, 0u),
    PR("ALC_THOLD", ctrl.alloc.T_hold_s, 0.0f, 1e4f, 0u),
#if DP_N_THR_MAX >= 1
    PTHR_ALC(1),
#endif
#if DP_N_THR_MAX >= 2
    PTHR_ALC(2),
#endif
#if DP_N_THR_MAX >= 3
    PTHR_ALC(3),
#endif
#if DP_N_THR_MAX >= 4
    PTHR_ALC(4),
#endif
#if DP_N_THR_MAX >= 5
    PTHR_ALC(5),
#endif
#if DP_N_THR_MAX >= 6
    PTHR_ALC(6),
#endif
#if DP_N_THR_MAX >= 7
    PTHR_ALC(7),
#endif
#if DP_N_THR_MAX >= 8
    PTHR_ALC(8),
#endif
    /* ---- end block: allocator kinds, bias, hold, power (D-ALLOC-9/10) ---- */
    /* input limits of dp_ctrl_step */
    PR("LIM_POS_ERR", ctrl.limits.pos_err_max_m, 0.0f, 1e5f, 0u),
    PR("LIM_SPEED", ctrl.limits.speed_max_m_s, 0.0f, 100.0f, 0u),
    PR("LIM_YAWRATE", ctrl.limits.yaw_rate_max_rad_s, 0.0f, 10.0f, 0u),
    /* online consequence analysis (dp_conseq.h): all hot; dp_conseq_check_cfg checks tau >= dt, off <= on,
     * n_iter <= iter_case */
    P("CSQ_ENABLE", PT_INT, 0u, ctrl.conseq.enable, 0.0f, 1.0f),
    PR("CSQ_TAU", ctrl.conseq.tau_f_s, 0.0f, 1e4f, 0u),
    PR("CSQ_MARGIN", ctrl.conseq.margin, 0.0f, 10.0f, 0u),
    PR("CSQ_UTIL_ON", ctrl.conseq.util_on, 0.0f, 10.0f, 0u),
    PR("CSQ_UTIL_OFF", ctrl.conseq.util_off, 0.0f, 10.0f, 0u),
    P("CSQ_NITER", PT_U16, 0u, ctrl.conseq.n_iter, 1.0f, 64.0f),
    P("CSQ_ITCASE", PT_U16, 0u, ctrl.conseq.iter_case, 1.0f, 64.0f),
};

#define N_PARAMS (sizeof(k_params) / sizeof(k_params[0]))
DP_STATIC_ASSERT(N_PARAMS < 0xFFFFu, param_count_fits);

uint16_t dp_node_param_count(void)
{
    return (uint16_t)N_PARAMS;
}

static uint8_t mav_type(uint8_t t)
{
    switch (t) {
    case PT_U8:
        return 1u; /* MAV_PARAM_TYPE_UINT8 */
    case PT_U16:
        return 3u; /* MAV_PARAM_TYPE_UINT16 */
    case PT_U32MS:
        return 5u; /* MAV_PARAM_TYPE_UINT32 */
    case PT_INT:
        return 6u; /* MAV_PARAM_TYPE_INT32 */
    default:
        return 9u; /* MAV_PARAM_TYPE_REAL32 */
    }
}

dp_status_t dp_node_param_info(uint16_t idx, char *name, uint8_t *type)
{
    if (idx >= N_PARAMS || name == NULL) {
        return DP_ERR_INVAL;
    }
    memcpy(name, k_params[idx].name, DP_NODE_PARAM_NAME_LEN + 1);
    if (type != NULL) {
        *type = mav_type(k_params[idx].type);
    }
    return DP_OK;
}

int dp_node_param_find(const char *name, size_t maxlen)
{
    size_t len = 0u;
    size_t k;
    if (name == NULL) {
        return -1;
    }
    if (maxlen > DP_NODE_PARAM_NAME_LEN) {
        maxlen = DP_NODE_PARAM_NAME_LEN + 1u; /* a longer C string cannot match */
    }
    while (len < maxlen && name[len] != '\0') {
        len++;
    }
    if (len == 0u || len > DP_NODE_PARAM_NAME_LEN) {
        return -1;
    }
    for (k = 0u; k < N_PARAMS; ++k) {
        if (strncmp(k_params[k].name, name, len) == 0 && k_params[k].name[len] == '\0') {
            return (int)k;
        }
    }
    return -1;
}

/* Integer fields of 1, 2 or 4 bytes (ints and enums; enum values here are small and non-negative). */
static int32_t read_int(const unsigned char *p, uint8_t size)
{
    if (size == 1u) {
        int8_t v;
        memcpy(&v, p, 1u);
        return v;
    }
    if (size == 2u) {
        int16_t v;
        memcpy(&v, p, 2u);
        return v;
    }
    {
        int32_t v;
        memcpy(&v, p, 4u);
        return v;
    }
}

static void write_int(unsigned char *p, uint8_t size, int32_t value)
{
    if (size == 1u) {
        const int8_t v = (int8_t)value;
        memcpy(p, &v, 1u);
    } else if (size == 2u) {
        const int16_t v = (int16_t)value;
        memcpy(p, &v, 2u);
    } else {
        memcpy(p, &value, 4u);
    }
}

float dp_node_param_value(const dp_node_cfg_t *cfg, uint16_t idx)
{
    const unsigned char *p = (const unsigned char *)cfg + k_params[idx].off;
    switch (k_params[idx].type) {
    case PT_U8: {
        uint8_t v;
        memcpy(&v, p, sizeof(v));
        return (float)v;
    }
    case PT_U16: {
        uint16_t v;
        memcpy(&v, p, sizeof(v));
        return (float)v;
    }
    case PT_U32MS: {
        uint32_t v;
        memcpy(&v, p, sizeof(v));
        return (float)(v / 1000u);
    }
    case PT_INT:
        return (float)read_int(p, k_params[idx].size);
    default: {
        dp_real_t v;
        memcpy(&v, p, sizeof(v));
        return (float)v;
    }
    }
}

static void write_field(dp_node_cfg_t *cfg, uint16_t off, uint8_t type, uint8_t size, float value)
{
    unsigned char *p = (unsigned char *)cfg + off;
    switch (type) {
    case PT_U8: {
        const uint8_t v = (uint8_t)value;
        memcpy(p, &v, sizeof(v));
        break;
    }
    case PT_U16: {
        const uint16_t v = (uint16_t)value;
        memcpy(p, &v, sizeof(v));
        break;
    }
    case PT_U32MS: {
        const uint32_t v = (uint32_t)value * 1000u;
        memcpy(p, &v, sizeof(v));
        break;
    }
    case PT_INT:
        write_int(p, size, (int32_t)value);
        break;
    default: {
        const dp_real_t v = (dp_real_t)value;
        memcpy(p, &v, sizeof(v));
        break;
    }
    }
}

dp_status_t dp_node_param_range(uint16_t idx, float *min, float *max, float *def)
{
    dp_node_cfg_t cfg;
    if (idx >= N_PARAMS) {
        return DP_ERR_INVAL;
    }
    if (min != NULL) {
        *min = k_params[idx].min;
    }
    if (max != NULL) {
        *max = k_params[idx].max;
    }
    if (def != NULL) {
        dp_node_default_cfg(&cfg);
        *def = dp_node_param_value(&cfg, idx);
    }
    return DP_OK;
}

dp_status_t dp_node_param_get(const dp_node_t *self, const char *name, float *value, uint16_t *idx)
{
    int k;
    if (self == NULL || value == NULL) {
        return DP_ERR_INVAL;
    }
    k = dp_node_param_find(name, DP_NODE_PARAM_NAME_LEN + 1u);
    if (k < 0) {
        return DP_ERR_INVAL;
    }
    *value = dp_node_param_value(&self->cfg, (uint16_t)k);
    if (idx != NULL) {
        *idx = (uint16_t)k;
    }
    return DP_OK;
}

DP_STATIC_ASSERT(sizeof(dp_real_t) <= DP_NODE_PARAM_FIELD_MAX && sizeof(uint32_t) <= DP_NODE_PARAM_FIELD_MAX,
                 field_fits_backup);

/* Bytes a field of type t occupies (PT_INT: its table size). */
static size_t field_bytes(const pdef_t *d)
{
    switch (d->type) {
    case PT_U8:
        return 1u;
    case PT_U16:
        return 2u;
    case PT_U32MS:
        return 4u;
    case PT_INT:
        return d->size;
    default:
        return sizeof(dp_real_t);
    }
}

dp_status_t dp_node_param_check(uint16_t idx, float value, int *cold)
{
    const pdef_t *d = &k_params[idx];
    *cold = (d->flags & PF_COLD) ? 1 : 0;
    if (!dp_isfinite((dp_real_t)value)) {
        return DP_ERR_NANINF;
    }
    if (d->type != PT_REAL && DP_FABS((dp_real_t)value - DP_FLOOR((dp_real_t)value)) > DP_R(0.0)) {
        return DP_ERR_RANGE;
    }
    if (value < d->min || value > d->max) {
        return DP_ERR_RANGE;
    }
    return DP_OK;
}

size_t dp_node_param_store(dp_node_cfg_t *cfg, uint16_t idx, float value, uint8_t old[DP_NODE_PARAM_FIELD_MAX])
{
    const pdef_t *d = &k_params[idx];
    const size_t nb = field_bytes(d);
    memcpy(old, (const unsigned char *)cfg + d->off, nb);
    write_field(cfg, d->off, d->type, d->size, value);
    return nb;
}

void dp_node_param_restore(dp_node_cfg_t *cfg, uint16_t idx, const uint8_t old[DP_NODE_PARAM_FIELD_MAX], size_t n)
{
    memcpy((unsigned char *)cfg + k_params[idx].off, old, n);
}

/* The defaults of every parameter (the controller's: config/holdfast.toml through dp_ctrl_default_cfg). */
void dp_node_default_cfg(dp_node_cfg_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    memset(cfg, 0, sizeof(*cfg));
    dp_ctrl_default_cfg(&cfg->ctrl);
    cfg->nav_stale_us = 300000u;
    cfg->nav_timeout_us = 2000000u;
    cfg->est_max_us = 30000000u;
    cfg->pos_lag_us = 0u;
    cfg->hdg_lag_us = 0u;
    cfg->fb_timeout_us = 300000u;
    cfg->fb_recover_n = 5u;
    cfg->cnt_max_delta = 3u;
    cfg->sp_speed_m_s = DP_R(0.5);
    cfg->sp_yaw_rate_rad_s = DP_R(0.02);
    cfg->sp_max_dist_m = DP_R(100.0);
    cfg->nav_max_dist_m = DP_R(1.0e4);
    cfg->sysid = 1u;
    cfg->compid = 1u;
    cfg->nav_sysid = 0u;
    cfg->nav_compid = 0u;
    cfg->nav2_compid = 0u;
    dp_navsel_default_cfg(&cfg->navsel);
    cfg->sign_nav = 0u;
    cfg->sign_require = 0u;
    cfg->sign_outgoing = 0u;
    cfg->sign_link_id = 0u;
    cfg->sign_key_set = 0u;
    cfg->sign_timestamp0 = 0u;
    cfg->tel_fast_div = 1u;
    cfg->tel_slow_div = 10u;
    cfg->sign_setup = 0u;
    cfg->arming_check = 1u;
    cfg->alarm_set_us = 3000000u;
    cfg->alarm_clear_us = 10000000u;
    cfg->alarm_repeat_us = 30000000u;
    cfg->datum_set = 0u;
    dp_mon_default_cfg(&cfg->mon);
    cfg->mon_reset_mask = 0u;
}

dp_status_t dp_node_param_stage(dp_node_cfg_t *cfg, uint16_t idx, float value)
{
    uint8_t old[DP_NODE_PARAM_FIELD_MAX];
    int cold = 0;
    dp_status_t st;
    if (cfg == NULL || idx >= N_PARAMS) {
        return DP_ERR_INVAL;
    }
    /* the same table checks as a parameter write (dp_node_param_set); the node's rules judge the whole set */
    st = dp_node_param_check(idx, value, &cold);
    if (st == DP_OK) {
        (void)dp_node_param_store(cfg, idx, value, old);
    }
    return st;
}
