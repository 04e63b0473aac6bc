/**
 * @file dp_node_priv.h
 * @brief Internal interfaces between the node's modules. Not part of the node API: ports and tests use dp_node.h.
 *
 * The modules form a DAG; each may call only the ones below it:
 *   dp_node.c        thin facade of the public entry points (init, tick, rx, stop)
 *   (dp_pstore.c     the parameter store, beside the facade: called by the port, never by the node)
 *   dp_node_mav.c    MAVLink adapter (telemetry, commands, parameters, STATUSTEXT on change)
 *   dp_node_can.c    CAN codec, receive path (core level) and transmit adapter
 *   dp_node_core.c   node core: configuration rules, modes, nav, watchdogs, setpoint, parameter writes, tick
 *   dp_node_param.c  the parameter table (pure: names, types, ranges, fields of dp_node_cfg_t)
 * The core never calls an adapter: the adapters compare the core's state with what they last announced.
 */
#ifndef DP_NODE_PRIV_H
#define DP_NODE_PRIV_H

#include "dp_node.h"

/** The DBC (holdfast.dbc) defines frames for 8 thrusters. */
#define DP_NODE_DBC_N_THR 8
#if DP_N_THR_MAX > DP_NODE_DBC_N_THR
#error "holdfast.dbc defines frames for 8 thrusters: DP_N_THR_MAX must be <= 8 for the node"
#endif

/** CAN identifiers (the generated codec's *_FRAME_ID macros are checked against these in dp_node_can.c). */
#define DP_NODE_CAN_ID_STATUS 0x130u
#define DP_NODE_CAN_ID_CMD0   0x110u
#define DP_NODE_CAN_ID_FB0    0x120u

/** Thruster feedback status bits (dp_node_thr_t.status). */
#define DP_NODE_FB_READY   (1u << 0)
#define DP_NODE_FB_FAULT   (1u << 1)
#define DP_NODE_FB_LOCAL   (1u << 2)
#define DP_NODE_FB_RUNNING (1u << 3)

/** One decoded feedback frame. */
typedef struct {
    uint8_t crc;
    uint8_t counter;
    uint8_t status;      /**< DP_NODE_FB_* */
    float f_N;
    float alpha_rad;
    float rpm;
} dp_node_fb_t;

/* ---- dp_node_can.c: generated-codec wrappers ---- */

/** Pack the command frame of thruster i (0-based) with its CRC. Values are clamped to the DBC ranges. */
/** Physical thrust range (N) of thruster i's CAN signals (command and feedback, the narrower); -1 for i >= 8.
 *  The node refuses a configuration whose thruster limits (x 1.5 for the feedback, MON-4) do not fit. */
int dp_node_can_thrust_range(unsigned i, float *lo_N, float *hi_N);
void dp_node_can_pack_cmd(unsigned i, uint8_t counter, uint8_t enable, float f_N, float alpha_rad, uint8_t out[8]);

/** Unpack the feedback frame of thruster i. Returns 0, or -1 if a raw value is outside the DBC range. */
int dp_node_can_unpack_fb(unsigned i, const uint8_t data[8], dp_node_fb_t *fb);

/** Pack the node status frame with its CRC. */
void dp_node_can_pack_status(uint8_t counter, uint8_t mode, uint8_t avail_mask, uint8_t alarms, float nav_age_s,
                             uint8_t ctrl_flags, uint8_t alloc_iter, uint8_t n_thr, uint8_t out[8]);

/** Queue one CAN frame. DP_OK or DP_ERR_FULL (dropped, counted). */
dp_status_t dp_node_can_push(dp_node_t *self, uint32_t id, const uint8_t data[8]);

/** Severity of a node event as the node sees it; the MAVLink adapter maps it onto MAV_SEVERITY. */
typedef enum {
    DP_NODE_SEV_INFO = 0,
    DP_NODE_SEV_WARNING = 1,
    DP_NODE_SEV_ERROR = 2,
    DP_NODE_SEV_CRITICAL = 3
} dp_node_severity_t;

/** Receive path of one CAN frame (dp_node_rx_can's contract; self initialised and not NULL). */
dp_status_t dp_node_can_rx(dp_node_t *self, uint32_t id, const uint8_t *data, uint8_t len, uint64_t t_us);
/** Transmit adapter: queue this tick's command frames and the node status frame. */
void dp_node_can_tick(dp_node_t *self, uint64_t t_us);
/** Transmit adapter: drop what is queued and queue one stop command per thruster (after dp_node_core_stop). */
void dp_node_can_stop(dp_node_t *self);

/* ---- dp_node_mav.c ---- */

/** Initialise the parser, the signing state and the tx status from self->cfg. */
void dp_node_mav_init(dp_node_t *self);
/** Queue the telemetry due at this tick, a parameter burst, and STATUSTEXT for alarm changes. */
void dp_node_mav_tick(dp_node_t *self, uint64_t t_us);
/** Queue one STATUSTEXT, text truncated to 50 characters. */
void dp_node_mav_statustext(dp_node_t *self, dp_node_severity_t severity, const char *text);
/** STATUSTEXT for every mode, alarm and availability change since the last announcement (compare, not callback). */
void dp_node_mav_announce(dp_node_t *self);
/** Parse bytes (time already validated). */
void dp_node_mav_rx(dp_node_t *self, const uint8_t *buf, size_t n, uint64_t t_us);

/* ---- dp_node_param.c (pure table) ---- */

/** Largest field the table writes, bytes (a dp_real_t in a double build). */
#define DP_NODE_PARAM_FIELD_MAX 8u
/** Find a parameter by name (up to 16 chars, need not be NUL-terminated at 16). -1 if unknown. */
int dp_node_param_find(const char *name, size_t maxlen);
/** Value of parameter idx in cfg, as a float. */
float dp_node_param_value(const dp_node_cfg_t *cfg, uint16_t idx);
/**
 * Table checks of a write (idx valid): finite (DP_ERR_NANINF), integral for integer types and within the table's
 * range (DP_ERR_RANGE). *cold = 1 for a structural parameter (STANDBY only). Pure.
 */
dp_status_t dp_node_param_check(uint16_t idx, float value, int *cold);
/** Write value into the field of parameter idx in cfg; the field's old bytes go to old (returns their count). */
size_t dp_node_param_store(dp_node_cfg_t *cfg, uint16_t idx, float value, uint8_t old[DP_NODE_PARAM_FIELD_MAX]);
/** Put back the bytes dp_node_param_store saved. */
void dp_node_param_restore(dp_node_cfg_t *cfg, uint16_t idx, const uint8_t old[DP_NODE_PARAM_FIELD_MAX], size_t n);

/* ---- dp_node_core.c ---- */

/** The write path shared by dp_node_param_set and PARAM_SET. */
dp_status_t dp_node_param_set_idx(dp_node_t *self, uint16_t idx, float value);
/** Entry checks of the calls that take only the node and a time: NULL, initialised, time not backwards. */
dp_status_t dp_node_enter(dp_node_t *self, uint64_t t_us);
/** Core of dp_node_init: validate, initialise the controller and the node state (no adapter). */
dp_status_t dp_node_core_init(dp_node_t *self, const dp_node_cfg_t *cfg, uint64_t t_us);
/** Core of dp_node_tick (time already validated): watchdogs, nav freshness, mode, control step. */
dp_status_t dp_node_core_tick(dp_node_t *self, uint64_t t_us);
/** Core of dp_node_stop: STANDBY, every command zero thrust and disabled, azimuth held. */
void dp_node_core_stop(dp_node_t *self);
/** Watchdog of thruster i: reason, availability, avail_mask bit (the receive path calls it on every frame). */
void dp_node_thr_eval(dp_node_t *self, unsigned i, uint64_t t_us);
/** 1 if (lat_e7, lon_e7) lies within +-DP_NODE_LAT_E7_MAX, +-DP_NODE_LON_E7_MAX. */
int dp_node_latlon_ok(int32_t lat_e7, int32_t lon_e7);


/** 1 and t_last_us = t_us if t_us is not earlier than the latest time seen; else 0, counted in n_time_backwards. */
int dp_node_time_ok(dp_node_t *self, uint64_t t_us);
/** Node-level checks of a configuration (not the controller's): DP_OK or DP_ERR_INVAL. */
dp_status_t dp_node_validate_cfg(const dp_node_cfg_t *cfg);
/** Nav handlers (from dp_node_mav.c). Return DP_OK, DP_ERR_NANINF or DP_ERR_RANGE (counted). */
dp_status_t dp_node_nav_position(dp_node_t *self, int32_t lat_e7, int32_t lon_e7, dp_real_t vn_m_s,
                                 dp_real_t ve_m_s, uint64_t t_us);
dp_status_t dp_node_nav_attitude(dp_node_t *self, dp_real_t yaw_rad, dp_real_t yawspeed_rad_s, uint64_t t_us);
/** Nav handlers of one source k (0: A, 1: B; dp_node_navsel.h); dp_node_nav_position / _attitude are source A. */
dp_status_t dp_node_nav_position_src(dp_node_t *self, unsigned k, int32_t lat_e7, int32_t lon_e7, dp_real_t vn_m_s,
                                     dp_real_t ve_m_s, uint64_t t_us);
dp_status_t dp_node_nav_attitude_src(dp_node_t *self, unsigned k, dp_real_t yaw_rad, dp_real_t yawspeed_rad_s,
                                     uint64_t t_us);

/* ---- dp_node_navsel.c (core level: two nav sources, dp_node_navsel.h) ---- */

/** Body surge/sway speed from the node's NED velocity and heading: [u, v, r] = J(psi)^T [vn, ve, r] (eq. 1), the
 *  nu the controller is given (D-NODE-3); refreshed whenever a nav sample is accepted (one source or the blend). */
void dp_node_nav_body_speed(dp_node_t *self);
/** eta and nu from the node's nav (one source or the blend): nu = [u, v, r] as kept by dp_node_nav_body_speed. */
void dp_node_nav_eta_nu(const dp_node_t *self, dp_vec3_t eta, dp_vec3_t nu);
/** Nav sources configured: 1, or 2 when NAV2_COMPID is set. */
unsigned dp_node_navsel_count(const dp_node_t *self);
/** The nav monitor of source k (0: A, dp_node_t.mon; 1: B, navsel.mon_b[0]); k < dp_node_navsel_count. */
dp_mon_t *dp_node_navsel_mon(dp_node_t *self, unsigned k);
/** 1 in WAVE_FILTER mode (the controller's estimator gets samples, not a state; docs/node.md). */
int dp_node_est_mode(const dp_node_t *self);
/** Source of a nav message from (sysid, compid): 0 (A), 1 (B), or -1 (not a nav source of this node: the
 *  NAV_SYSID / NAV_COMPID binding, unchanged with one source). */
int dp_node_navsel_source(const dp_node_t *self, uint8_t sysid, uint8_t compid);
/** Times of the last samples of source k its monitor accepted (0: none); with one source, the node's nav. */
void dp_node_navsel_last(const dp_node_t *self, unsigned k, uint64_t *t_pos_us, uint64_t *t_att_us);
/** The documented defaults of the selection parameters. */
void dp_navsel_default_cfg(dp_navsel_cfg_t *cfg);
/** Node rules of NAV2_COMPID and the selection parameters: DP_OK or DP_ERR_INVAL. */
dp_status_t dp_node_navsel_check_cfg(const dp_node_cfg_t *cfg);
/** Set up the selection state and the monitors of the further sources (after dp_mon_init of the main one). */
void dp_node_navsel_init(dp_node_t *self);
/** A well-formed position / attitude sample of source k (range, datum checked): judged by its monitor, then the
 *  output recomputed. DP_OK (accepted), DP_ERR_RANGE (rejected by the monitor, counted), DP_ERR_INVAL (k). */
dp_status_t dp_node_navsel_pos(dp_node_t *self, unsigned k, dp_real_t x, dp_real_t y, dp_real_t vn, dp_real_t ve,
                               int32_t lat_e7, int32_t lon_e7, uint64_t t_us);
dp_status_t dp_node_navsel_att(dp_node_t *self, unsigned k, dp_real_t yaw, dp_real_t r, uint64_t t_us);
/** Per tick, in place of the single-source monitor hook: output (offset ramp, dead reckoning), alarms, then every
 *  source's reckoning advances one period. */
void dp_node_navsel_tick(dp_node_t *self, uint64_t t_us);

/** Geodesy: datum-relative local NED (north, east) in m of a position in deg * 1e7, and back. */
void dp_node_geo_to_local(const dp_node_t *self, int32_t lat_e7, int32_t lon_e7, dp_real_t *x_m, dp_real_t *y_m);
void dp_node_geo_from_local(const dp_node_t *self, dp_real_t x_m, dp_real_t y_m, int32_t *lat_e7,
                            int32_t *lon_e7);
/** 1 when position and attitude are both present and no older than nav_stale_us at t_us. */
int dp_node_nav_fresh(const dp_node_t *self, uint64_t t_us);
/** Age of the nav solution at t_us (the older of position and attitude), us; UINT64_MAX if never received. */
uint64_t dp_node_nav_age_us(const dp_node_t *self, uint64_t t_us);

#endif /* DP_NODE_PRIV_H */
