/**
 * @file dp_node_core.c
 * @brief The node core: configuration rules, modes, setpoint, nav (datum and local NED), thruster watchdogs,
 *        alarms, the parameter write path and the control tick. See dp_node.h for the contract and docs/node.md
 *        for the wire.
 *
 * Layering (no file calls one above it): dp_node_param.c (the parameter table, pure) <- this core (and the CAN
 * receive path in dp_node_can.c, next to the CAN codec) <- the CAN and MAVLink adapters (dp_node_can.c transmit
 * side, dp_node_mav.c), which announce changes by comparing with what they last announced <- dp_node.c, the thin
 * facade of the public entry points. The core never calls an adapter.
 *
 * The node calls the core's dp_ctrl_step (paper Figure 2 loop: observer eqs. 7, 8, 16 -> law eqs. 25-34 ->
 * ADS eq. 29 -> allocation eqs. 42-44) once per tick; it implements no equation of the paper itself.
 * Its own numerics are the local-NED conversion (WGS-84 radii of curvature) and the setpoint rate limit.
 */
#include "dp_node_priv.h"
#include "dp_math.h"

#include <string.h>

/* WGS-84 ellipsoid. */
#define WGS84_A_M DP_R(6378137.0)
#define WGS84_E2 DP_R(6.69437999014e-3)

#define US_PER_S 1000000u

int dp_node_time_ok(dp_node_t *self, uint64_t t_us)
{
    if (t_us < self->t_last_us) {
        dp_count(&self->n_time_backwards);
        return 0;
    }
    self->t_last_us = t_us;
    return 1;
}

/** Entry checks of the calls that take only the node and a time: NULL, initialised, time not backwards. */
dp_status_t dp_node_enter(dp_node_t *self, uint64_t t_us)
{
    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    return dp_node_time_ok(self, t_us) ? DP_OK : DP_ERR_INVAL;
}

static int real_in(dp_real_t x, dp_real_t lo, dp_real_t hi)
{
    return dp_isfinite(x) && x >= lo && x <= hi;
}

dp_status_t dp_node_validate_cfg(const dp_node_cfg_t *cfg)
{
    const dp_real_t dt = cfg->ctrl.dt_s;
    uint32_t dt_us;
    unsigned i;
    if (!real_in(dt, DP_R(1e-3), DP_R(10.0))) {
        return DP_ERR_INVAL;
    }
    dt_us = (uint32_t)(dt * DP_R(1e6));
    if (cfg->nav_stale_us < dt_us || cfg->nav_timeout_us < cfg->nav_stale_us || cfg->nav_timeout_us > 60000000u) {
        return DP_ERR_INVAL;
    }
    if (cfg->est_max_us > 600000000u || cfg->pos_lag_us > 10000000u || cfg->hdg_lag_us > 10000000u) {
        return DP_ERR_INVAL;
    }
    if (cfg->fb_timeout_us < dt_us || cfg->fb_timeout_us > 10000000u) {
        return DP_ERR_INVAL;
    }
    if (cfg->fb_recover_n < 1u || cfg->fb_recover_n > 100u || cfg->cnt_max_delta < 1u || cfg->cnt_max_delta > 14u) {
        return DP_ERR_INVAL;
    }
    if (!real_in(cfg->sp_speed_m_s, DP_R(0.0), DP_R(5.0)) || !real_in(cfg->sp_yaw_rate_rad_s, DP_R(0.0), DP_R(0.5))) {
        return DP_ERR_INVAL;
    }
    if (!real_in(cfg->sp_max_dist_m, DP_R(1e-3), cfg->ctrl.limits.pos_err_max_m) ||
        !real_in(cfg->nav_max_dist_m, DP_R(1.0), DP_R(1.0e5))) {
        return DP_ERR_INVAL;
    }
    if (cfg->sysid == 0u || cfg->compid == 0u) {
        return DP_ERR_INVAL;
    }
    if (cfg->sign_require > 1u || cfg->sign_outgoing > 1u || cfg->sign_key_set > 1u ||
        ((cfg->sign_require || cfg->sign_outgoing) && !cfg->sign_key_set)) {
        return DP_ERR_INVAL;
    }
    if (cfg->sign_setup > 1u || cfg->arming_check != 1u || cfg->alarm_set_us > 60000000u ||
        cfg->alarm_clear_us > 600000000u || cfg->alarm_repeat_us > 600000000u) {
        return DP_ERR_INVAL;
    }
    if (cfg->sign_nav > 1u || (cfg->sign_nav && !cfg->sign_require)) {
        return DP_ERR_INVAL; /* SIGN_NAV needs the signature check of SIGN_REQUIRE */
    }
    if (cfg->tel_fast_div < 1u || cfg->tel_fast_div > 100u || cfg->tel_slow_div < 1u || cfg->tel_slow_div > 100u) {
        return DP_ERR_INVAL;
    }
    if (cfg->datum_set > 1u ||
        (cfg->datum_set && (cfg->datum_lat_e7 < -DP_NODE_DATUM_LAT_E7_MAX ||
                            cfg->datum_lat_e7 > DP_NODE_DATUM_LAT_E7_MAX ||
                            cfg->datum_lon_e7 < -DP_NODE_LON_E7_MAX || cfg->datum_lon_e7 > DP_NODE_LON_E7_MAX))) {
        return DP_ERR_INVAL;
    }
    if (cfg->ctrl.alloc.n_thr < 1u || cfg->ctrl.alloc.n_thr > DP_N_THR_MAX) {
        return DP_ERR_INVAL;
    }
    for (i = 0u; i < cfg->ctrl.alloc.n_thr; ++i) {
        /* the CAN codec must carry the thruster's range: commands within [f_min, f_max], feedback up to the
         * monitor's implausibility limit 1.5 max(f_max, -f_min) (MON-4); a DBC for another vessel comes from
         * tools/codegen/gen_dbc.py (docs/vessels.md) */
        const dp_thruster_cfg_t *t = &cfg->ctrl.alloc.thr[i];
        const dp_real_t reach = (t->f_max_N > -t->f_min_N) ? t->f_max_N : -t->f_min_N;
        float lo;
        float hi;
        if (dp_node_can_thrust_range(i, &lo, &hi) != 0 || !((dp_real_t)hi >= DP_R(1.5) * reach) ||
            !((dp_real_t)lo <= DP_R(-1.5) * reach)) {
            return DP_ERR_RANGE;
        }
    }
    if (dp_mon_check_cfg(&cfg->mon) != DP_OK) { /* monitors (dp_mon.h) */
        return DP_ERR_INVAL;
    }
    if (dp_node_navsel_check_cfg(cfg) != DP_OK) { /* a second nav source (dp_node_navsel.h) */
        return DP_ERR_INVAL;
    }
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Geodesy                                                                                                           */
/* ---------------------------------------------------------------------------------------------------------------- */

static void set_datum(dp_node_t *self, int32_t lat_e7, int32_t lon_e7)
{
    /* WGS-84 radii of curvature at the datum latitude phi0:
     *   R_M = a (1 - e^2) / (1 - e^2 sin^2 phi0)^(3/2)    (meridian)
     *   R_N = a / sqrt(1 - e^2 sin^2 phi0)                 (prime vertical)
     * metres per 1e-7 deg: north R_M * pi/180 * 1e-7, east R_N cos(phi0) * pi/180 * 1e-7. */
    const dp_real_t deg_e7_to_rad = DP_PI / DP_R(180.0) * DP_R(1e-7);
    const dp_real_t phi0 = (dp_real_t)lat_e7 * deg_e7_to_rad;
    const dp_real_t s = DP_SIN(phi0);
    const dp_real_t w = DP_R(1.0) - WGS84_E2 * s * s;
    const dp_real_t sw = DP_SQRT(w);
    const dp_real_t r_m = WGS84_A_M * (DP_R(1.0) - WGS84_E2) / (w * sw);
    const dp_real_t r_n = WGS84_A_M / sw;
    self->datum_lat_e7 = lat_e7;
    self->datum_lon_e7 = lon_e7;
    self->m_per_e7_lat = r_m * deg_e7_to_rad;
    self->m_per_e7_lon = r_n * DP_COS(phi0) * deg_e7_to_rad;
    self->datum_valid = 1u;
}

int dp_node_latlon_ok(int32_t lat_e7, int32_t lon_e7)
{
    return lat_e7 >= -DP_NODE_LAT_E7_MAX && lat_e7 <= DP_NODE_LAT_E7_MAX && lon_e7 >= -DP_NODE_LON_E7_MAX &&
           lon_e7 <= DP_NODE_LON_E7_MAX;
}

static int64_t wrap_lon_e7(int64_t d)
{
    /* longitude difference to [-180e7, 180e7) */
    if (d >= DP_NODE_LON_E7_MAX) {
        d -= 2 * (int64_t)DP_NODE_LON_E7_MAX;
    } else if (d < -DP_NODE_LON_E7_MAX) {
        d += 2 * (int64_t)DP_NODE_LON_E7_MAX;
    }
    return d;
}

void dp_node_geo_to_local(const dp_node_t *self, int32_t lat_e7, int32_t lon_e7, dp_real_t *x_m, dp_real_t *y_m)
{
    /* The differences are formed exactly in integers first; float32 then only scales numbers below 2^24
     * (185 km), so the conversion loses nothing to the magnitude of lat/lon (docs/node.md, D-NODE-2). */
    const int64_t dlat = (int64_t)lat_e7 - (int64_t)self->datum_lat_e7;
    const int64_t dlon = wrap_lon_e7((int64_t)lon_e7 - (int64_t)self->datum_lon_e7);
    *x_m = (dp_real_t)dlat * self->m_per_e7_lat;
    *y_m = (dp_real_t)dlon * self->m_per_e7_lon;
}

static int32_t round_to_i32(dp_real_t x)
{
    const dp_real_t r = DP_FLOOR(x + DP_R(0.5));
    if (r > DP_R(2.0e9)) {
        return 2000000000;
    }
    if (r < DP_R(-2.0e9)) {
        return -2000000000;
    }
    return (int32_t)r;
}

void dp_node_geo_from_local(const dp_node_t *self, dp_real_t x_m, dp_real_t y_m, int32_t *lat_e7, int32_t *lon_e7)
{
    const int64_t lat = (int64_t)self->datum_lat_e7 + round_to_i32(x_m / self->m_per_e7_lat);
    const int64_t lon = (int64_t)self->datum_lon_e7 + round_to_i32(y_m / self->m_per_e7_lon);
    *lat_e7 = (int32_t)lat;
    *lon_e7 = (int32_t)wrap_lon_e7(lon);
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Nav                                                                                                               */
/* ---------------------------------------------------------------------------------------------------------------- */

static void nav_invalid(dp_node_t *self, uint8_t bit, int bad)
{
    self->nav_invalid = (uint8_t)(bad ? (self->nav_invalid | bit) : (self->nav_invalid & ~bit));
    if (self->nav_invalid) {
        self->alarms |= DP_NODE_ALARM_NAV_INVALID;
    } else {
        self->alarms &= ~DP_NODE_ALARM_NAV_INVALID;
    }
}


/* ---------------------------------------------------------------------------------------------------------------- */
/* Monitor hooks (dp_mon.h): the core feeds the monitors and applies their verdicts; the rules live in dp_mon.c    */
/* ---------------------------------------------------------------------------------------------------------------- */

static void set_alarm(dp_node_t *self, uint32_t bit, int on)
{
    self->alarms = on ? (self->alarms | bit) : (self->alarms & ~bit);
}

/** 1: the controller runs the navigation estimator (dp_nav.h, WAVE_FILTER): it gets samples, not a state. */
int dp_node_est_mode(const dp_node_t *self)
{
    return self->cfg.ctrl.nav.mode == DP_NAV_MODE_WAVE_FILTER;
}

static void mon_nav_alarms(dp_node_t *self)
{
    const dp_mon_t *m = &self->mon;
    set_alarm(self, DP_NODE_ALARM_NAV_JUMP, m->pos.jump || m->att.jump);
    set_alarm(self, DP_NODE_ALARM_NAV_FROZEN, m->pos.frozen || m->att.frozen);
    /* WAVE_FILTER: nothing is dead-reckoned (mon_nav_tick); the estimator's EST_STALE tells the gap */
    set_alarm(self, DP_NODE_ALARM_NAV_DR, !dp_node_est_mode(self) && (m->pos.rejecting || m->att.rejecting));
}

/** A well-formed position sample: DP_OK to use it, DP_ERR_RANGE if the monitor rejected it (counted). */
static dp_status_t mon_nav_pos(dp_node_t *self, dp_real_t x, dp_real_t y, dp_real_t vn, dp_real_t ve, int32_t lat_e7,
                               int32_t lon_e7, uint64_t t_us)
{
    int32_t raw[4];
    dp_mon_nav_verdict_t v;
    raw[0] = lat_e7;
    raw[1] = lon_e7;
    raw[2] = (int32_t)DP_FLOOR(vn * DP_R(100.0) + DP_R(0.5)); /* the cm/s of GLOBAL_POSITION_INT */
    raw[3] = (int32_t)DP_FLOOR(ve * DP_R(100.0) + DP_R(0.5));
    dp_mon_nav_set_active(&self->mon, self->mode == DP_NODE_MODE_AUTO); /* samples are judged in AUTO only */
    self->mon.live_sensors = (uint8_t)dp_node_est_mode(self);           /* real sensors never repeat a fix */
    v = dp_mon_nav_pos(&self->mon, x, y, vn, ve, raw, t_us);
    mon_nav_alarms(self);
    if (v != DP_MON_NAV_ACCEPT) {
        dp_count(&self->n_nav_rejected);
        return DP_ERR_RANGE;
    }
    return DP_OK;
}

/** A well-formed attitude sample: as mon_nav_pos. */
static dp_status_t mon_nav_att(dp_node_t *self, dp_real_t yaw, dp_real_t r, uint64_t t_us)
{
    int32_t raw[2];
    float f[2];
    dp_mon_nav_verdict_t v;
    f[0] = (float)yaw; /* ATTITUDE carries floats: compare their bit images */
    f[1] = (float)r;
    memcpy(raw, f, sizeof(raw));
    dp_mon_nav_set_active(&self->mon, self->mode == DP_NODE_MODE_AUTO);
    v = dp_mon_nav_att(&self->mon, yaw, r, raw, t_us);
    mon_nav_alarms(self);
    if (v != DP_MON_NAV_ACCEPT) {
        dp_count(&self->n_nav_rejected);
        return DP_ERR_RANGE;
    }
    return DP_OK;
}

/** Per tick, before the freshness check: while a source's samples are rejected and its dead reckoning is valid,
 *  the reckoned state stands in for it (and keeps it fresh); then the reckoning advances one period.
 *  WAVE_FILTER: the reckoning never stands in. A reckoned state is not a measurement; the estimator predicts
 *  a rejected sample's gap on its own model and raises its staleness (EST_STALE) at its own age (D-NODE-13). */
static void mon_nav_tick(dp_node_t *self, uint64_t t_us)
{
    dp_mon_t *m = &self->mon;
    const int own = !dp_node_est_mode(self);
    const int dr_pos = own && self->nav.have_pos && dp_mon_dr_valid(m, &m->pos, t_us);
    const int dr_att = own && self->nav.have_att && dp_mon_dr_valid(m, &m->att, t_us);
    if (dp_node_navsel_count(self) > 1u) {
        dp_node_navsel_tick(self, t_us); /* two sources: their monitors and the selection */
        return;
    }
    if (dr_pos) {
        dp_vec3_t v_ned;
        dp_rot_mul(v_ned, m->eta_dr[2], m->nu_dr);
        self->nav.x_m = m->eta_dr[0];
        self->nav.y_m = m->eta_dr[1];
        self->nav.vn_m_s = v_ned[0];
        self->nav.ve_m_s = v_ned[1];
        self->nav.t_pos_us = t_us;
    }
    if (dr_att) {
        self->nav.psi_rad = m->eta_dr[2];
        self->nav.r_rad_s = m->nu_dr[2];
        self->nav.t_att_us = t_us;
    }
    if (dr_pos || dr_att) {
        dp_node_nav_body_speed(self);
    }
    mon_nav_alarms(self);
    dp_mon_nav_tick(m, &self->ctrl.model, self->out.tau_T, self->out.d_hat);
}

/** Thruster monitors, once per tick after the watchdogs: the previous period's commands as the drives execute
 *  them, the feedback now. Returns 1 if a thruster was newly excluded (the caller re-evaluates avail_mask). */
static int mon_thr_tick(dp_node_t *self)
{
    dp_mon_thr_in_t in[DP_N_THR_MAX];
    uint32_t newly = 0u;
    uint32_t faults;
    unsigned i;
    const unsigned n = self->cfg.ctrl.alloc.n_thr;
    for (i = 0u; i < n; ++i) {
        const dp_node_thr_t *th = &self->thr[i];
        const dp_thruster_cfg_t *lim = &self->cfg.ctrl.alloc.thr[i];
        in[i].track = th->available;
        in[i].f_cmd_N = th->cmd_enable ? th->f_cmd_N : DP_R(0.0);
        in[i].alpha_cmd_rad = th->alpha_cmd_rad;
        in[i].f_fb_N = th->f_fb_N;
        in[i].alpha_fb_rad = th->alpha_fb_rad;
        in[i].f_max_N = lim->f_max_N;
        in[i].f_min_N = lim->f_min_N;
        in[i].df_up_N_s = lim->df_up_N_s;
        in[i].df_dn_N_s = lim->df_dn_N_s;
        in[i].dalpha_max_rad_s = lim->dalpha_max_rad_s;
    }
    faults = dp_mon_thr_step(&self->mon, in, n, &newly);
    set_alarm(self, DP_NODE_ALARM_THR_MON, faults != 0u);
    return newly != 0u;
}

dp_status_t dp_node_mon_reset(dp_node_t *self, uint32_t thr_mask)
{
    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    dp_mon_thr_reset(&self->mon, thr_mask);
    set_alarm(self, DP_NODE_ALARM_THR_MON, dp_mon_thr_faults(&self->mon) != 0u);
    return DP_OK;
}

dp_status_t dp_node_nav_position(dp_node_t *self, int32_t lat_e7, int32_t lon_e7, dp_real_t vn_m_s,
                                 dp_real_t ve_m_s, uint64_t t_us)
{
    return dp_node_nav_position_src(self, 0u, lat_e7, lon_e7, vn_m_s, ve_m_s, t_us);
}

dp_status_t dp_node_nav_position_src(dp_node_t *self, unsigned k, int32_t lat_e7, int32_t lon_e7, dp_real_t vn_m_s,
                                     dp_real_t ve_m_s, uint64_t t_us)
{
    dp_real_t x;
    dp_real_t y;
    const dp_real_t vmax = self->cfg.ctrl.limits.speed_max_m_s;
    if (!dp_node_latlon_ok(lat_e7, lon_e7)) {
        dp_count(&self->n_nav_rejected);
        nav_invalid(self, 1u, 1);
        return DP_ERR_RANGE;
    }
    if (!dp_isfinite(vn_m_s) || !dp_isfinite(ve_m_s)) {
        dp_count(&self->n_nav_rejected);
        nav_invalid(self, 1u, 1);
        return DP_ERR_NANINF;
    }
    if (DP_FABS(vn_m_s) > vmax || DP_FABS(ve_m_s) > vmax) {
        dp_count(&self->n_nav_rejected);
        nav_invalid(self, 1u, 1);
        return DP_ERR_RANGE;
    }
    if (!self->datum_valid) {
        if (lat_e7 < -890000000 || lat_e7 > 890000000) {
            dp_count(&self->n_nav_rejected);
            nav_invalid(self, 1u, 1);
            return DP_ERR_RANGE;
        }
        set_datum(self, lat_e7, lon_e7);
    }
    dp_node_geo_to_local(self, lat_e7, lon_e7, &x, &y);
    if (!(DP_FABS(x) <= self->cfg.nav_max_dist_m) || !(DP_FABS(y) <= self->cfg.nav_max_dist_m)) {
        dp_count(&self->n_nav_rejected);
        nav_invalid(self, 1u, 1);
        return DP_ERR_RANGE;
    }
    if (dp_node_navsel_count(self) > 1u) { /* two sources: that source's monitor, then the selection */
        const dp_status_t st = dp_node_navsel_pos(self, k, x, y, vn_m_s, ve_m_s, lat_e7, lon_e7, t_us);
        if (st == DP_OK) {
            dp_count(&self->n_nav_ok);
            nav_invalid(self, 1u, 0);
        }
        return st;
    }
    if (mon_nav_pos(self, x, y, vn_m_s, ve_m_s, lat_e7, lon_e7, t_us) != DP_OK) { /* monitor hook */
        return DP_ERR_RANGE;
    }
    self->nav.x_m = x;
    self->nav.y_m = y;
    self->nav.vn_m_s = vn_m_s;
    self->nav.ve_m_s = ve_m_s;
    self->nav.lat_e7 = lat_e7;
    self->nav.lon_e7 = lon_e7;
    self->nav.t_pos_us = t_us;
    self->nav.have_pos = 1u;
    dp_node_nav_body_speed(self);
    dp_count(&self->n_nav_ok);
    nav_invalid(self, 1u, 0);
    return DP_OK;
}

dp_status_t dp_node_nav_attitude(dp_node_t *self, dp_real_t yaw_rad, dp_real_t yawspeed_rad_s, uint64_t t_us)
{
    return dp_node_nav_attitude_src(self, 0u, yaw_rad, yawspeed_rad_s, t_us);
}

dp_status_t dp_node_nav_attitude_src(dp_node_t *self, unsigned k, dp_real_t yaw_rad, dp_real_t yawspeed_rad_s,
                                     uint64_t t_us)
{
    if (!dp_isfinite(yaw_rad) || !dp_isfinite(yawspeed_rad_s)) {
        dp_count(&self->n_nav_rejected);
        nav_invalid(self, 2u, 1);
        return DP_ERR_NANINF;
    }
    if (DP_FABS(yaw_rad) > DP_R(2.0) * DP_PI || DP_FABS(yawspeed_rad_s) > self->cfg.ctrl.limits.yaw_rate_max_rad_s) {
        dp_count(&self->n_nav_rejected);
        nav_invalid(self, 2u, 1);
        return DP_ERR_RANGE;
    }
    if (dp_node_navsel_count(self) > 1u) {
        const dp_status_t st = dp_node_navsel_att(self, k, yaw_rad, yawspeed_rad_s, t_us);
        if (st == DP_OK) {
            dp_count(&self->n_nav_ok);
            nav_invalid(self, 2u, 0);
        }
        return st;
    }
    if (mon_nav_att(self, yaw_rad, yawspeed_rad_s, t_us) != DP_OK) { /* monitor hook */
        return DP_ERR_RANGE;
    }
    self->nav.psi_rad = dp_wrap_pi(yaw_rad);
    self->nav.r_rad_s = yawspeed_rad_s;
    self->nav.t_att_us = t_us;
    self->nav.have_att = 1u;
    dp_node_nav_body_speed(self);
    dp_count(&self->n_nav_ok);
    nav_invalid(self, 2u, 0);
    return DP_OK;
}

uint64_t dp_node_nav_age_us(const dp_node_t *self, uint64_t t_us)
{
    uint64_t t_old;
    if (!self->nav.have_pos || !self->nav.have_att || !self->datum_valid) {
        return UINT64_MAX;
    }
    t_old = (self->nav.t_pos_us < self->nav.t_att_us) ? self->nav.t_pos_us : self->nav.t_att_us;
    return (t_us >= t_old) ? (t_us - t_old) : 0u;
}

int dp_node_nav_fresh(const dp_node_t *self, uint64_t t_us)
{
    return dp_node_nav_age_us(self, t_us) <= self->cfg.nav_stale_us;
}


/* ---------------------------------------------------------------------------------------------------------------- */
/* Thrusters                                                                                                         */
/* ---------------------------------------------------------------------------------------------------------------- */

void dp_node_thr_eval(dp_node_t *self, unsigned i, uint64_t t_us)
{
    dp_node_thr_t *th = &self->thr[i];
    dp_node_thr_reason_t why;
    if (!th->have_counter || th->t_fb_us == 0u) {
        why = DP_NODE_THR_NEVER_SEEN;
    } else if (t_us > th->t_fb_us && t_us - th->t_fb_us > self->cfg.fb_timeout_us) {
        why = DP_NODE_THR_TIMEOUT;
        th->f_fb_N = DP_R(0.0); /* actual thrust unknown; the drive zeros it on its command timeout */
        th->good_run = 0u;
    } else if (th->status & DP_NODE_FB_FAULT) {
        why = DP_NODE_THR_FAULT;
    } else if (th->status & DP_NODE_FB_LOCAL) {
        why = DP_NODE_THR_LOCAL;
    } else if (!(th->status & DP_NODE_FB_READY)) {
        why = DP_NODE_THR_NOT_READY;
    } else if (dp_mon_thr_faults(&self->mon) & (1u << i)) {
        why = DP_NODE_THR_MONITOR; /* monitor hook: latched tracking / implausible-feedback fault */
    } else if (!th->available && th->good_run < self->cfg.fb_recover_n) {
        why = DP_NODE_THR_RECOVERING;
    } else {
        why = DP_NODE_THR_OK;
    }
    if (why != th->reason) {
        if (why == DP_NODE_THR_TIMEOUT) {
            dp_count(&th->n_timeouts);
        } else if (why == DP_NODE_THR_FAULT || why == DP_NODE_THR_LOCAL || why == DP_NODE_THR_NOT_READY ||
                   why == DP_NODE_THR_MONITOR) {
            dp_count(&th->n_faults);
        }
    }
    th->reason = why;
    th->available = (why == DP_NODE_THR_OK) ? 1u : 0u;
    if (th->available) {
        self->avail_mask |= (1u << i);
    } else {
        self->avail_mask &= ~(1u << i);
    }
}

/** Watchdogs of every configured thruster; avail_mask bits of thrusters beyond n_thr (left by a lowered
 *  ALC_N_THR) are cleared, so the mask never names a thruster the allocator does not have. */
static void thr_eval_all(dp_node_t *self, uint64_t t_us)
{
    unsigned i;
    self->avail_mask &= (1u << self->cfg.ctrl.alloc.n_thr) - 1u;
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        dp_node_thr_eval(self, i, t_us);
    }
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Init, modes, setpoint                                                                                             */
/* ---------------------------------------------------------------------------------------------------------------- */

dp_status_t dp_node_core_init(dp_node_t *self, const dp_node_cfg_t *cfg, uint64_t t_us)
{
    dp_status_t st;
    unsigned i;
    if (self == NULL || cfg == NULL) {
        return DP_ERR_INVAL;
    }
    memset(self, 0, sizeof(*self));
    st = dp_node_validate_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    self->cfg = *cfg;
    st = dp_ctrl_init(&self->ctrl, &self->cfg.ctrl);
    if (st != DP_OK) {
        memset(self, 0, sizeof(*self));
        return st;
    }
    st = dp_mon_init(&self->mon, &self->cfg.mon, self->cfg.ctrl.dt_s);
    if (st != DP_OK) {
        memset(self, 0, sizeof(*self));
        return st;
    }
    dp_node_navsel_init(self);
    self->mode = DP_NODE_MODE_STANDBY;
    self->t_last_us = t_us;
    self->t_init_us = t_us;
    self->ctrl_status = DP_OK;
    for (i = 0u; i < DP_N_THR_MAX; ++i) {
        self->thr[i].reason = DP_NODE_THR_NEVER_SEEN;
    }
    if (cfg->datum_set) {
        set_datum(self, cfg->datum_lat_e7, cfg->datum_lon_e7);
    }
    self->param_stream_idx = 0xFFFFu;
    self->mode_announced = DP_NODE_MODE_STANDBY;
    self->sign_time_trusted = (cfg->sign_timestamp0 != 0u) ? 1u : 0u;
    return DP_OK;
}

/**
 * A sample's age at this tick, s: the time it waited in the node since it arrived plus its sensor's latency, at
 * most the estimator's lag_max_s. In AUTO a sample is handed over at the first tick after it arrived (waited < dt);
 * only the engage may take one up to stale_pos_s old (est_fresh), and the estimator is initialised from its value
 * whatever its age: counted as lag_max_s, its staleness then starts at most that early.
 */
static dp_real_t sample_lag_s(const dp_node_t *self, uint64_t t_us, uint64_t t_arrival_us, uint32_t sensor_lag_us)
{
    const uint64_t waited = (t_us > t_arrival_us) ? (t_us - t_arrival_us) : 0u;
    const dp_real_t lag = (dp_real_t)(waited + sensor_lag_us) * DP_R(1e-6);
    return (lag < self->cfg.ctrl.nav.lag_max_s) ? lag : self->cfg.ctrl.nav.lag_max_s;
}

/** WAVE_FILTER engage: position and heading no older than the estimator's own stale_pos_s / stale_hdg_s (a 1 Hz
 *  GNSS is never within nav_stale_us all the time; the estimator is initialised from these samples). */
static int est_fresh(const dp_node_t *self, uint64_t t_us)
{
    const dp_real_t us = DP_R(1e6);
    if (!self->nav.have_pos || !self->nav.have_att || !self->datum_valid || t_us < self->nav.t_pos_us ||
        t_us < self->nav.t_att_us) {
        return 0;
    }
    return ((dp_real_t)(t_us - self->nav.t_pos_us) <= self->cfg.ctrl.nav.stale_pos_s * us) &&
           ((dp_real_t)(t_us - self->nav.t_att_us) <= self->cfg.ctrl.nav.stale_hdg_s * us);
}


static void fill_ctrl_in(const dp_node_t *self, dp_ctrl_in_t *in, uint64_t t_us)
{
    unsigned i;
    memset(in, 0, sizeof(*in));
    dp_node_nav_eta_nu(self, in->eta, in->nu);
    if (dp_node_est_mode(self)) {
        /* WAVE_FILTER: flag only the kinds with a sample newer than the one last handed over (dp_ctrl.h
         * meas_flags); the node's own nu (differenced speeds) is not a velocity sensor and is never flagged.
         * Lag: the node time-stamps a sample when it arrives; its age is that wait plus the sensor's latency
         * (EST_LAG_POS_MS / EST_LAG_HDG_MS). */
        if (self->nav.have_pos && self->nav.t_pos_us != self->t_pos_fed_us) {
            in->meas_flags |= DP_MEAS_POS;
            in->pos_lag_s = sample_lag_s(self, t_us, self->nav.t_pos_us, self->cfg.pos_lag_us);
        }
        if (self->nav.have_att && self->nav.t_att_us != self->t_att_fed_us) {
            in->meas_flags |= DP_MEAS_HDG;
            in->hdg_lag_s = sample_lag_s(self, t_us, self->nav.t_att_us, self->cfg.hdg_lag_us);
        }
    }
    dp_vcopy(in->eta_d, self->sp);
    dp_vcopy(in->eta_d_dot, self->sp_rate);
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        /* a thruster whose feedback timed out contributes nothing to tau_T (its drive has stopped, D-NODE-5),
         * and any unavailable thruster's feedback is not passed on: its range is not the step's business
         * (a faulted drive reporting 1.5 f_max must not refuse the step for every thruster; D-NODE-11) */
        in->f_fb_N[i] = self->thr[i].available ? self->thr[i].f_fb_N : DP_R(0.0);
        in->alpha_fb_rad[i] = self->thr[i].alpha_fb_rad;
    }
    in->avail_mask = self->avail_mask;
}

static void go_standby(dp_node_t *self)
{
    if (self->mode != DP_NODE_MODE_STANDBY) {
        self->mode = DP_NODE_MODE_STANDBY;
        dp_count(&self->n_mode_changes);
        dp_vzero(self->sp_rate);
        self->t_no_thr_us = 0u;
        self->t_rej_start_us = 0u;
        self->alarms &= ~(DP_NODE_ALARM_SATURATED | DP_NODE_ALARM_CONSEQ); /* no allocation runs in STANDBY */
        self->t_sat_change_us = 0u;
    }
}

dp_status_t dp_node_set_mode(dp_node_t *self, dp_node_mode_t mode, uint64_t t_us)
{
    dp_ctrl_in_t in;
    dp_status_t st = dp_node_enter(self, t_us);
    unsigned i;
    if (st != DP_OK) {
        return st;
    }
    if (mode != DP_NODE_MODE_STANDBY && mode != DP_NODE_MODE_AUTO) {
        return DP_ERR_INVAL;
    }
    if (mode == self->mode) {
        return DP_OK;
    }
    if (mode == DP_NODE_MODE_STANDBY) {
        go_standby(self);
        return DP_OK;
    }
    thr_eval_all(self, t_us);
    if (dp_node_engage_check(self, t_us) != DP_NODE_ENGAGE_OK) {
        return DP_ERR_STATE;
    }
    /* bumpless engage: hold where we are, controller seeded from the feedback */
    fill_ctrl_in(self, &in, t_us);
    dp_vcopy(in.eta_d, in.eta);
    dp_vzero(in.eta_d_dot);
    st = dp_ctrl_reset(&self->ctrl, &in);
    if (st != DP_OK) {
        return DP_ERR_STATE;
    }
    self->t_pos_fed_us = self->nav.t_pos_us; /* the estimator is initialised from these samples */
    self->t_att_fed_us = self->nav.t_att_us;
    for (i = 0u; i < dp_node_navsel_count(self); ++i) {
        /* a fresh estimator (or none): no gate floor left from the last engagement (est_anchor_monitors) */
        dp_node_navsel_mon(self, i)->pos_gate_floor_m = DP_R(0.0);
        dp_node_navsel_mon(self, i)->yaw_gate_floor_rad = DP_R(0.0);
    }
    dp_vcopy(self->sp, in.eta);
    dp_vcopy(self->sp_target, in.eta);
    dp_vzero(self->sp_rate);
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        self->thr[i].f_cmd_N = in.f_fb_N[i];
        self->thr[i].alpha_cmd_rad = in.alpha_fb_rad[i];
    }
    self->mode = DP_NODE_MODE_AUTO;
    self->auto_kind = DP_NODE_AUTO_HOLD;
    dp_count(&self->n_mode_changes);
    self->t_no_thr_us = 0u;
    self->t_rej_start_us = 0u;
    self->alarms &= ~(DP_NODE_ALARM_NAV_TIMEOUT | DP_NODE_ALARM_CTRL_REJECT);
    return DP_OK;
}

dp_node_engage_t dp_node_engage_check(const dp_node_t *self, uint64_t t_us)
{
    if (!self->datum_valid) {
        return DP_NODE_ENGAGE_NO_DATUM;
    }
    if (dp_node_navsel_count(self) <= 1u && (self->mon.pos.frozen || self->mon.att.frozen)) {
        return DP_NODE_ENGAGE_NAV_FROZEN; /* the one source is frozen: its dead reckoning is no fix to engage on */
    }
    if (!(dp_node_est_mode(self) ? est_fresh(self, t_us) : dp_node_nav_fresh(self, t_us))) {
        return DP_NODE_ENGAGE_NO_NAV;
    }
    if (self->avail_mask == 0u) {
        return DP_NODE_ENGAGE_NO_THRUSTER;
    }
    return DP_NODE_ENGAGE_OK;
}

dp_status_t dp_node_set_auto(dp_node_t *self, dp_node_auto_t kind, uint64_t t_us)
{
    dp_status_t st;
    if (self == NULL || (kind != DP_NODE_AUTO_HOLD && kind != DP_NODE_AUTO_GUIDED)) {
        return DP_ERR_INVAL;
    }
    st = dp_node_set_mode(self, DP_NODE_MODE_AUTO, t_us);
    if (st != DP_OK) {
        return st;
    }
    if (kind == DP_NODE_AUTO_HOLD && self->auto_kind != DP_NODE_AUTO_HOLD) {
        /* hold where the setpoint is now: a move in progress stops there, heading included */
        dp_vcopy(self->sp_target, self->sp);
        dp_vzero(self->sp_rate);
    }
    self->auto_kind = kind;
    return DP_OK;
}

dp_status_t dp_node_set_setpoint(dp_node_t *self, dp_real_t x_m, dp_real_t y_m, dp_real_t psi_rad)
{
    dp_real_t dx;
    dp_real_t dy;
    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised || self->mode != DP_NODE_MODE_AUTO) {
        return DP_ERR_STATE;
    }
    if (!dp_isfinite(x_m) || !dp_isfinite(y_m) || !dp_isfinite(psi_rad)) {
        return DP_ERR_NANINF;
    }
    dx = x_m - self->nav.x_m;
    dy = y_m - self->nav.y_m;
    if (DP_SQRT(dx * dx + dy * dy) > self->cfg.sp_max_dist_m || DP_FABS(psi_rad) > DP_R(4.0) * DP_PI) {
        return DP_ERR_RANGE;
    }
    self->sp_target[0] = x_m;
    self->sp_target[1] = y_m;
    self->sp_target[2] = dp_wrap_pi(psi_rad);
    self->auto_kind = DP_NODE_AUTO_GUIDED;
    return DP_OK;
}

/** Move the setpoint toward its target (D-NODE-4): |d sp_xy| <= sp_speed dt, |d sp_psi| <= sp_yaw_rate dt;
 *  the rate is the law's eta_d_dot (eq. 27). */
static void setpoint_step(dp_node_t *self)
{
    const dp_real_t dt = self->cfg.ctrl.dt_s;
    const dp_real_t dx = self->sp_target[0] - self->sp[0];
    const dp_real_t dy = self->sp_target[1] - self->sp[1];
    const dp_real_t dist = DP_SQRT(dx * dx + dy * dy);
    const dp_real_t step = self->cfg.sp_speed_m_s * dt;
    const dp_real_t dpsi = dp_wrap_pi(self->sp_target[2] - self->sp[2]);
    const dp_real_t pstep = self->cfg.sp_yaw_rate_rad_s * dt;
    if (!(step > DP_R(0.0)) || dist <= step) {
        self->sp[0] = self->sp_target[0];
        self->sp[1] = self->sp_target[1];
        self->sp_rate[0] = DP_R(0.0);
        self->sp_rate[1] = DP_R(0.0);
    } else {
        self->sp[0] += dx / dist * step;
        self->sp[1] += dy / dist * step;
        self->sp_rate[0] = dx / dist * self->cfg.sp_speed_m_s;
        self->sp_rate[1] = dy / dist * self->cfg.sp_speed_m_s;
    }
    if (!(pstep > DP_R(0.0)) || DP_FABS(dpsi) <= pstep) {
        self->sp[2] = self->sp_target[2];
        self->sp_rate[2] = DP_R(0.0);
    } else {
        self->sp[2] = dp_wrap_pi(self->sp[2] + (dpsi > DP_R(0.0) ? pstep : -pstep));
        self->sp_rate[2] = dpsi > DP_R(0.0) ? self->cfg.sp_yaw_rate_rad_s : -self->cfg.sp_yaw_rate_rad_s;
    }
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Tick                                                                                                              */
/* ---------------------------------------------------------------------------------------------------------------- */

/** STANDBY: thrust ramps to zero at the fall-rate limit df_dn (eq. 44's own limit), enable kept until 0 (D-NODE-8). */
static void ramp_down(dp_node_t *self)
{
    unsigned i;
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        dp_node_thr_t *th = &self->thr[i];
        const dp_real_t df = self->cfg.ctrl.alloc.thr[i].df_dn_N_s * self->cfg.ctrl.dt_s;
        if (th->f_cmd_N > df) {
            th->f_cmd_N -= df;
        } else if (th->f_cmd_N < -df) {
            th->f_cmd_N += df;
        } else {
            th->f_cmd_N = DP_R(0.0);
        }
        th->cmd_enable = (th->available && DP_FABS(th->f_cmd_N) > DP_R(0.0)) ? 1u : 0u;
    }
}

/**
 * Hysteresis of the saturation alarm (a transient of a seaway, issue 12): raised once the allocator has been
 * saturated for alarm_set_us without a break, cleared once it has been unsaturated for alarm_clear_us. A step
 * flips sat_now and restarts the run; the alarm follows the run that has lasted long enough.
 */
static void saturation_alarm(dp_node_t *self, uint8_t sat, uint64_t t_us)
{
    if (sat != self->sat_now || self->t_sat_change_us == 0u) {
        self->sat_now = sat;
        self->t_sat_change_us = (t_us == 0u) ? 1u : t_us;
    }
    if (sat && t_us - self->t_sat_change_us >= self->cfg.alarm_set_us) {
        self->alarms |= DP_NODE_ALARM_SATURATED;
    } else if (!sat && t_us - self->t_sat_change_us >= self->cfg.alarm_clear_us) {
        self->alarms &= ~DP_NODE_ALARM_SATURATED;
    }
}

/**
 * WAVE_FILTER: a nav monitor whose source has had no accepted sample for longer than the estimator's own stale
 * age (a gap, or samples its jump gate refuses) judges the next one against the estimator's prediction of the
 * measurement, eta_hat + xi2 (LF pose plus the wave model's motion) and nu_hat, instead of a reckoning left to run
 * from the last fix: that reckoning, with no heading and no fix, drifts faster than its gate grows and refused the
 * good fixes after a 10 s total nav loss until the node gave up (docs/node.md). Between fixes it runs as before
 * (its frozen test needs it).
 */
static void est_anchor_monitors(dp_node_t *self, uint64_t t_us)
{
    const dp_nav_est_t *e = &self->ctrl.nav.est;
    const dp_real_t us = DP_R(1e6);
    dp_vec3_t y;
    dp_real_t g_pos;
    dp_real_t g_hdg;
    unsigned k;
    if (!dp_nav_pos_initialised(&self->ctrl.nav)) {
        return;
    }
    for (k = 0u; k < DP_DOF; ++k) {
        y[k] = e->eta_hat[k] + e->xi[k][1];
    }
    g_pos = dp_nav_gate(&self->ctrl.nav, DP_NAV_POS);
    g_hdg = dp_nav_gate(&self->ctrl.nav, DP_NAV_HDG);
    for (k = 0u; k < dp_node_navsel_count(self); ++k) {
        dp_mon_t *m = dp_node_navsel_mon(self, k);
        const int pos = m->pos.have && ((dp_real_t)(t_us - m->pos.t_acc_us) > self->cfg.ctrl.nav.stale_pos_s * us);
        const int att = m->att.have && ((dp_real_t)(t_us - m->att.t_acc_us) > self->cfg.ctrl.nav.stale_hdg_s * us);
        if (pos || att) {
            dp_mon_nav_anchor(m, y, e->nu_hat, pos, att);
        }
        /* judged against the estimate, the monitor's gate is no tighter than the estimator's own (with its
         * catch-up gate): else after a gap the drifted estimate's monitor refuses what the estimator would take */
        m->pos_gate_floor_m = (pos || dp_nav_catching_up(&self->ctrl.nav, DP_NAV_POS)) ? g_pos : DP_R(0.0);
        m->yaw_gate_floor_rad = (att || dp_nav_catching_up(&self->ctrl.nav, DP_NAV_HDG)) ? g_hdg : DP_R(0.0);
    }
}

static dp_status_t run_auto(dp_node_t *self, uint64_t t_us)
{
    dp_ctrl_in_t in;
    dp_status_t st;
    unsigned i;
    setpoint_step(self);
    fill_ctrl_in(self, &in, t_us);
    st = dp_ctrl_step(&self->ctrl, &in, &self->out);
    self->ctrl_status = st;
    if (dp_node_est_mode(self)) {
        /* each sample is handed over once, accepted or refused (a refused one must not refuse every tick) */
        self->t_pos_fed_us = self->nav.t_pos_us;
        self->t_att_fed_us = self->nav.t_att_us;
        set_alarm(self, DP_NODE_ALARM_EST_STALE,
                  (self->out.nav_flags & (DP_NAV_FLAG_POS_STALE | DP_NAV_FLAG_HDG_STALE)) != 0u);
        est_anchor_monitors(self, t_us);
    }
    if (st == DP_OK || st == DP_ERR_NANINF || st == DP_ERR_RANGE) {
        /* DP_OK: this input's command (events in out.flags); NANINF/RANGE: the core's safe command (held) */
        for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
            self->thr[i].f_cmd_N = self->out.f_cmd_N[i];
            self->thr[i].alpha_cmd_rad = self->out.alpha_cmd_rad[i];
            self->thr[i].cmd_enable = self->thr[i].available;
        }
    }
    if (st == DP_ERR_NANINF || st == DP_ERR_RANGE || st == DP_ERR_STATE || st == DP_ERR_INVAL) {
        self->alarms |= DP_NODE_ALARM_CTRL_REJECT;
        if (self->t_rej_start_us == 0u) {
            self->t_rej_start_us = (t_us == 0u) ? 1u : t_us;
        } else if (t_us - self->t_rej_start_us > self->cfg.nav_timeout_us) {
            go_standby(self); /* the controller has refused its input for too long: stop */
        }
    } else {
        self->alarms &= ~DP_NODE_ALARM_CTRL_REJECT;
        self->t_rej_start_us = 0u;
    }
    saturation_alarm(self, (self->out.flags & DP_CTRL_FLAG_SATURATED) ? 1u : 0u, t_us);
    /* consequence analysis: the core's own hysteresis (util_on / util_off over whole sweeps) */
    if (self->out.conseq_alarm != 0u) {
        self->alarms |= DP_NODE_ALARM_CONSEQ;
    } else {
        self->alarms &= ~DP_NODE_ALARM_CONSEQ;
    }
    return st;
}

dp_status_t dp_node_core_tick(dp_node_t *self, uint64_t t_us)
{
    dp_status_t st = DP_OK;
    unsigned i;
    uint64_t age;
    unsigned n_thr;
    n_thr = self->cfg.ctrl.alloc.n_thr;
    dp_count(&self->n_ticks);

    /* 1. thruster watchdogs, then the thruster monitors (hook: dp_mon, may exclude a thruster at once) */
    thr_eval_all(self, t_us);
    if (mon_thr_tick(self)) {
        thr_eval_all(self, t_us);
    }
    if (self->avail_mask != ((1u << n_thr) - 1u)) {
        self->alarms |= DP_NODE_ALARM_THR_LOST;
    } else {
        self->alarms &= ~DP_NODE_ALARM_THR_LOST;
    }
    if (self->avail_mask == 0u) {
        self->alarms |= DP_NODE_ALARM_NO_THRUSTER;
    } else {
        self->alarms &= ~DP_NODE_ALARM_NO_THRUSTER;
    }

    /* 2. nav monitor (hook: dead reckoning stands in for rejected samples), nav freshness */
    mon_nav_tick(self, t_us);
    age = dp_node_nav_age_us(self, t_us);
    if (dp_node_est_mode(self) && age != UINT64_MAX) {
        /* WAVE_FILTER: the estimator predicts through a gap (EST_STALE from its stale_pos_s / stale_hdg_s); the
         * hold / STANDBY chain below starts est_max_us after the last sample */
        age = (age > self->cfg.est_max_us) ? (age - self->cfg.est_max_us) : 0u;
        if (self->mode != DP_NODE_MODE_AUTO && est_fresh(self, t_us)) {
            self->alarms &= ~DP_NODE_ALARM_EST_STALE; /* STANDBY: cleared once nav is fresh again */
        }
    }
    if (age <= self->cfg.nav_stale_us) {
        self->alarms &= ~(DP_NODE_ALARM_NAV_STALE | DP_NODE_ALARM_NAV_TIMEOUT);
    } else {
        self->alarms |= DP_NODE_ALARM_NAV_STALE;
    }

    /* 3. mode */
    if (self->mode == DP_NODE_MODE_AUTO) {
        if (age > self->cfg.nav_timeout_us) {
            self->alarms |= DP_NODE_ALARM_NAV_TIMEOUT;
            go_standby(self);
        } else if (self->avail_mask == 0u) {
            if (self->t_no_thr_us == 0u) {
                self->t_no_thr_us = (t_us == 0u) ? 1u : t_us;
            } else if (t_us - self->t_no_thr_us > self->cfg.nav_timeout_us) {
                go_standby(self);
            }
        } else {
            self->t_no_thr_us = 0u;
        }
    }
    if (self->mode == DP_NODE_MODE_AUTO) {
        if (age <= self->cfg.nav_stale_us) {
            st = run_auto(self, t_us);
        } else {
            /* nav stale but not timed out: hold the previous commands (dp_ctrl.h: the node decides; D-NODE-1) */
            dp_count(&self->n_nav_stale_ticks);
            for (i = 0u; i < n_thr; ++i) {
                self->thr[i].cmd_enable = self->thr[i].available;
            }
        }
    } else {
        ramp_down(self);
    }

    /* 4. the refused-write alarm clears after 10 s without another */
    if (self->alarms & DP_NODE_ALARM_AUTH) {
        if (t_us - self->t_auth_fail_us > 10u * (uint64_t)US_PER_S) {
            self->alarms &= ~DP_NODE_ALARM_AUTH;
        }
    }
    return st;
}

void dp_node_core_stop(dp_node_t *self)
{
    unsigned i;
    go_standby(self);
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        self->thr[i].f_cmd_N = DP_R(0.0);
        self->thr[i].cmd_enable = 0u;
    }
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Parameter writes                                                                                                  */
/* ---------------------------------------------------------------------------------------------------------------- */

static dp_status_t param_set_checked(dp_node_t *self, uint16_t idx, float value)
{
    uint8_t old[DP_NODE_PARAM_FIELD_MAX];
    size_t nb;
    int cold = 0;
    dp_status_t st = dp_node_param_check(idx, value, &cold);
    if (st != DP_OK) {
        return st;
    }
    if (cold && self->mode != DP_NODE_MODE_STANDBY) {
        return DP_ERR_STATE;
    }
    /* write in place, keep the old bytes: a refused write restores them (no staging copy of the configuration) */
    nb = dp_node_param_store(&self->cfg, idx, value, old);
    st = dp_node_validate_cfg(&self->cfg);
    if (st == DP_OK) {
        if (self->mode == DP_NODE_MODE_STANDBY) {
            /* cold fields may change: validate, then re-initialise (cannot fail for a configuration it accepted) */
            st = dp_ctrl_check_cfg(&self->cfg.ctrl);
            if (st == DP_OK) {
                st = dp_ctrl_init(&self->ctrl, &self->cfg.ctrl);
            }
        } else {
            /* AUTO (D-NODE-6): the core applies the hot field and re-derives what it invalidates; states kept */
            st = dp_ctrl_retune(&self->ctrl, &self->cfg.ctrl);
        }
    }
    if (st != DP_OK) {
        dp_node_param_restore(&self->cfg, idx, old, nb);
        return st;
    }
    (void)dp_mon_retune(&self->mon, &self->cfg.mon); /* validated above by dp_node_validate_cfg */
    if (self->cfg.mon_reset_mask != 0u) {
        /* MON_RESET, an action: the operator reset of the thruster monitors in the mask written, then reads 0 */
        (void)dp_node_mon_reset(self, self->cfg.mon_reset_mask);
        self->cfg.mon_reset_mask = 0u;
    }
    return DP_OK;
}

dp_status_t dp_node_param_set_idx(dp_node_t *self, uint16_t idx, float value)
{
    dp_status_t st;
    if (idx >= dp_node_param_count()) {
        dp_count(&self->n_param_set_rejected);
        return DP_ERR_INVAL;
    }
    st = param_set_checked(self, idx, value);
    dp_count((st == DP_OK) ? &self->n_param_set_ok : &self->n_param_set_rejected);
    if (st == DP_OK) {
        self->param_gen++; /* the store saves when this differs from the generation it saved (wraps) */
    }
    return st;
}

dp_status_t dp_node_param_set(dp_node_t *self, const char *name, float value)
{
    int k;
    if (self == NULL || name == NULL) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    k = dp_node_param_find(name, DP_NODE_PARAM_NAME_LEN + 1u);
    if (k < 0) {
        dp_count(&self->n_param_set_rejected);
        return DP_ERR_INVAL;
    }
    return dp_node_param_set_idx(self, (uint16_t)k, value);
}
