/**
 * @file dp_mon.c
 * @brief Thruster tracking and nav plausibility monitors (see dp_mon.h for the rules, docs/node.md for the
 *        thresholds and detection times, docs/equations.md MON-1 .. MON-6).
 */
#include "dp_mon.h"
#include "dp_math.h"

#include <string.h>

void dp_mon_default_cfg(dp_mon_cfg_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    memset(cfg, 0, sizeof(*cfg));
    cfg->thr_enable = 1u;
    cfg->T_f_s = DP_R(1.0);
    cfg->T_a_s = DP_R(0.5);
    cfg->f_band_N = DP_R(1000.0);
    cfg->f_band_rel = DP_R(0.05);
    cfg->band_t_s = DP_R(0.2);
    cfg->a_band_rad = DP_R(0.0349);
    cfg->f_cusum_Ns = DP_R(3000.0);
    cfg->a_cusum_rad_s = DP_R(0.0873);
    cfg->fb_max_rel = DP_R(1.5);
    cfg->nav_enable = 1u;
    cfg->accel_max_m_s2 = DP_R(0.3);
    cfg->pos_gate_m = DP_R(2.0);
    cfg->pos_gate_rate_m_s = DP_R(0.1);
    cfg->vel_gate_m_s = DP_R(0.5);
    cfg->yaw_gate_rad = DP_R(0.1);
    cfg->yaw_gate_rate_rad_s = DP_R(0.01);
    cfg->freeze_s = DP_R(1.0);
    cfg->freeze_dx_m = DP_R(0.5);
    cfg->freeze_long_s = DP_R(20.0);
    cfg->freeze_f_N = DP_R(5000.0);
    cfg->dr_max_s = DP_R(60.0);
    cfg->d_tau_s = DP_R(10.0);
}

static int in_range(dp_real_t x, dp_real_t lo, dp_real_t hi)
{
    return x >= lo && x <= hi;
}

dp_status_t dp_mon_check_cfg(const dp_mon_cfg_t *c)
{
    if (c == NULL) {
        return DP_ERR_INVAL;
    }
    if (!dp_isfinite(c->T_f_s) || !dp_isfinite(c->T_a_s) || !dp_isfinite(c->f_band_N) ||
        !dp_isfinite(c->f_band_rel) || !dp_isfinite(c->band_t_s) || !dp_isfinite(c->a_band_rad) ||
        !dp_isfinite(c->f_cusum_Ns) || !dp_isfinite(c->a_cusum_rad_s) || !dp_isfinite(c->fb_max_rel) ||
        !dp_isfinite(c->accel_max_m_s2) || !dp_isfinite(c->pos_gate_m) || !dp_isfinite(c->pos_gate_rate_m_s) ||
        !dp_isfinite(c->vel_gate_m_s) || !dp_isfinite(c->yaw_gate_rad) || !dp_isfinite(c->yaw_gate_rate_rad_s) ||
        !dp_isfinite(c->freeze_s) || !dp_isfinite(c->freeze_f_N) || !dp_isfinite(c->freeze_dx_m) ||
        !dp_isfinite(c->freeze_long_s) || !dp_isfinite(c->dr_max_s) ||
        !dp_isfinite(c->d_tau_s)) {
        return DP_ERR_NANINF;
    }
    if (c->thr_enable > 1u || c->nav_enable > 1u || !in_range(c->T_f_s, DP_R(0.0), DP_R(30.0)) ||
        !in_range(c->T_a_s, DP_R(0.0), DP_R(30.0)) || !in_range(c->f_band_N, DP_R(0.0), DP_R(1e7)) ||
        !in_range(c->f_band_rel, DP_R(0.0), DP_R(1.0)) || !in_range(c->band_t_s, DP_R(0.0), DP_R(10.0)) ||
        !in_range(c->a_band_rad, DP_R(0.0), DP_PI) || !in_range(c->f_cusum_Ns, DP_R(1e-3), DP_R(1e8)) ||
        !in_range(c->a_cusum_rad_s, DP_R(1e-6), DP_R(100.0)) || !in_range(c->fb_max_rel, DP_R(1.0), DP_R(10.0)) ||
        !in_range(c->accel_max_m_s2, DP_R(1e-3), DP_R(10.0)) || !in_range(c->pos_gate_m, DP_R(1e-3), DP_R(1000.0)) ||
        !in_range(c->pos_gate_rate_m_s, DP_R(0.0), DP_R(10.0)) ||
        !in_range(c->vel_gate_m_s, DP_R(1e-3), DP_R(50.0)) || !in_range(c->yaw_gate_rad, DP_R(1e-4), DP_PI) ||
        !in_range(c->yaw_gate_rate_rad_s, DP_R(0.0), DP_R(1.0)) || !in_range(c->freeze_s, DP_R(0.2), DP_R(60.0)) ||
        !in_range(c->freeze_f_N, DP_R(0.0), DP_R(1e8)) || !in_range(c->freeze_dx_m, DP_R(1e-3), DP_R(100.0)) ||
        !in_range(c->freeze_long_s, c->freeze_s, DP_R(600.0)) || !in_range(c->dr_max_s, DP_R(0.0), DP_R(600.0)) ||
        !in_range(c->d_tau_s, DP_R(0.1), DP_R(1000.0))) {
        return DP_ERR_INVAL;
    }
    return DP_OK;
}

dp_status_t dp_mon_init(dp_mon_t *self, const dp_mon_cfg_t *cfg, dp_real_t dt_s)
{
    dp_status_t st;
    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    memset(self, 0, sizeof(*self));
    st = dp_mon_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    if (!dp_isfinite(dt_s) || !in_range(dt_s, DP_R(1e-3), DP_R(10.0))) {
        return DP_ERR_INVAL;
    }
    self->cfg = *cfg;
    self->dt_s = dt_s;
    self->initialised = 1;
    return DP_OK;
}

dp_status_t dp_mon_retune(dp_mon_t *self, const dp_mon_cfg_t *cfg)
{
    dp_status_t st;
    if (self == NULL || !self->initialised) {
        return DP_ERR_INVAL;
    }
    st = dp_mon_check_cfg(cfg);
    if (st == DP_OK) {
        self->cfg = *cfg;
    }
    return st;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Thrusters                                                                                                         */
/* ---------------------------------------------------------------------------------------------------------------- */

/** MON-1: one Euler step of the rate-limited first-order lag; returns the rate used. T = 0: rate limit only. */
static dp_real_t lag_rate(dp_real_t err, dp_real_t T_s, dp_real_t dt, dp_real_t dn, dp_real_t up)
{
    /* x_dot = dp_sat(err / T, -dn, up); with T = 0 the step reaches the target within the limits: err / dt */
    const dp_real_t r = (T_s > DP_R(0.0)) ? err / T_s : err / dt;
    return dp_sat(r, -dn, up);
}

static void thr_resync(dp_mon_thr_t *m, const dp_mon_thr_in_t *in)
{
    m->f_hat_N = dp_isfinite(in->f_fb_N) ? in->f_fb_N : DP_R(0.0);
    m->a_hat_rad = dp_isfinite(in->alpha_fb_rad) ? dp_wrap_pi(in->alpha_fb_rad) : DP_R(0.0);
    m->s_f_Ns = DP_R(0.0);
    m->s_a_rad_s = DP_R(0.0);
    m->e_f_N = DP_R(0.0);
    m->e_a_rad = DP_R(0.0);
}

uint32_t dp_mon_thr_step(dp_mon_t *self, const dp_mon_thr_in_t *in, unsigned n, uint32_t *newly)
{
    uint32_t trips = 0u;
    unsigned i;
    dp_real_t f_sum = DP_R(0.0);
    if (newly != NULL) {
        *newly = 0u;
    }
    if (self == NULL || in == NULL || !self->initialised || n > DP_N_THR_MAX) {
        return 0u;
    }
    for (i = 0u; i < n; ++i) {
        const dp_mon_cfg_t *c = &self->cfg;
        const dp_mon_thr_in_t *x = &in[i];
        dp_mon_thr_t *m = &self->thr[i];
        const dp_real_t dt = self->dt_s;
        dp_real_t fc;
        dp_real_t fdot;
        dp_real_t adot;
        dp_real_t band;
        dp_real_t lim;
        uint8_t before = m->fault;
        if (!x->track || m->fault || !c->thr_enable) {
            /* not available for another reason, latched, or monitoring off: follow the feedback, no verdict */
            thr_resync(m, x);
            m->synced = 0u;
            continue;
        }
        f_sum += DP_FABS(x->f_fb_N);
        /* MON-4: implausible feedback |f_fb| > fb_max_rel max(f_max, -f_min, |f_hat|), or non-finite */
        lim = (x->f_max_N > -x->f_min_N) ? x->f_max_N : -x->f_min_N;
        lim = c->fb_max_rel * ((lim > DP_FABS(m->f_hat_N)) ? lim : DP_FABS(m->f_hat_N));
        if (!dp_isfinite(x->f_fb_N) || !dp_isfinite(x->alpha_fb_rad) || DP_FABS(x->f_fb_N) > lim) {
            m->fault |= DP_MON_THR_IMPLAUS;
        } else if (!m->synced) {
            thr_resync(m, x); /* first period of tracking: seed the model from the feedback */
            m->synced = 1u;
        } else {
            /* MON-1 thrust: f_hat += dt dp_sat((clamp(f_cmd, min(f_min, 0), f_max) - f_hat) / T_f, -df_dn, df_up)
             * (a reversible or tunnel thruster follows its astern commands; a unidirectional one floors at 0) */
            fc = dp_sat(x->f_cmd_N, (x->f_min_N < DP_R(0.0)) ? x->f_min_N : DP_R(0.0),
                        x->f_max_N > DP_R(0.0) ? x->f_max_N : DP_R(0.0));
            fdot = lag_rate(fc - m->f_hat_N, c->T_f_s, dt, x->df_dn_N_s, x->df_up_N_s);
            m->f_hat_N += dt * fdot;
            /* MON-2, MON-3: b_f = f_band + f_band_rel |f_hat| + band_t |f_hat_dot|;
             *               S_f = max(0, S_f + (|f_fb - f_hat| - b_f) dt) */
            m->e_f_N = x->f_fb_N - m->f_hat_N;
            band = c->f_band_N + c->f_band_rel * DP_FABS(m->f_hat_N) + c->band_t_s * DP_FABS(fdot);
            m->s_f_Ns += (DP_FABS(m->e_f_N) - band) * dt;
            m->s_f_Ns = (m->s_f_Ns > DP_R(0.0)) ? m->s_f_Ns : DP_R(0.0);
            /* MON-1 azimuth: a_hat += dt dp_sat(wrap(a_cmd - a_hat) / T_a, -dalpha_max, dalpha_max) */
            adot = lag_rate(dp_wrap_pi(x->alpha_cmd_rad - m->a_hat_rad), c->T_a_s, dt, x->dalpha_max_rad_s,
                            x->dalpha_max_rad_s);
            m->a_hat_rad = dp_wrap_pi(m->a_hat_rad + dt * adot);
            /* b_a = a_band + band_t |a_hat_dot|; S_a = max(0, S_a + (|wrap(a_fb - a_hat)| - b_a) dt) */
            m->e_a_rad = dp_wrap_pi(x->alpha_fb_rad - m->a_hat_rad);
            band = c->a_band_rad + c->band_t_s * DP_FABS(adot);
            m->s_a_rad_s += (DP_FABS(m->e_a_rad) - band) * dt;
            m->s_a_rad_s = (m->s_a_rad_s > DP_R(0.0)) ? m->s_a_rad_s : DP_R(0.0);
            if (m->s_f_Ns >= c->f_cusum_Ns) {
                m->fault |= DP_MON_THR_F_TRACK;
            }
            if (m->s_a_rad_s >= c->a_cusum_rad_s) {
                m->fault |= DP_MON_THR_A_TRACK;
            }
        }
        if (m->fault && !before) {
            m->n_trips++;
            trips |= 1u << i;
        }
    }
    self->thrust_acts = (f_sum >= self->cfg.freeze_f_N && f_sum > DP_R(0.0)) ? 1u : 0u;
    if (newly != NULL) {
        *newly = trips;
    }
    return dp_mon_thr_faults(self);
}

void dp_mon_thr_reset(dp_mon_t *self, uint32_t mask)
{
    unsigned i;
    if (self == NULL) {
        return;
    }
    for (i = 0u; i < DP_N_THR_MAX; ++i) {
        if (mask & (1u << i)) {
            self->thr[i].fault = 0u;
            self->thr[i].synced = 0u;
            self->thr[i].s_f_Ns = DP_R(0.0);
            self->thr[i].s_a_rad_s = DP_R(0.0);
        }
    }
}

uint32_t dp_mon_thr_faults(const dp_mon_t *self)
{
    uint32_t mask = 0u;
    unsigned i;
    if (self == NULL) {
        return 0u;
    }
    for (i = 0u; i < DP_N_THR_MAX; ++i) {
        if (self->thr[i].fault) {
            mask |= 1u << i;
        }
    }
    return mask;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Nav                                                                                                               */
/* ---------------------------------------------------------------------------------------------------------------- */

static dp_real_t age_s(uint64_t t_us, uint64_t t0_us)
{
    return (t_us > t0_us) ? (dp_real_t)(t_us - t0_us) * DP_R(1e-6) : DP_R(0.0);
}

/** Frozen test of one source (MON-7): returns 1 when the sample is part of a declared frozen run. Identical samples
 *  start a run at the previous accepted sample's time; the run counts only while thrust acts. It is declared
 *  after freeze_s if cond holds, or if live and the sample has repeated DP_MON_LIVE_REPEATS times in a row, and
 *  after long_s regardless. */
static int frozen_test(dp_mon_t *self, dp_mon_src_t *s, const int32_t *raw, unsigned n, uint64_t t_us,
                       uint64_t t_prev_us, int cond, int live, dp_real_t long_s)
{
    if (s->have && memcmp(s->raw, raw, n * sizeof(raw[0])) == 0) {
        if (s->n_same < UINT8_MAX) {
            s->n_same++;
        }
        if (!self->thrust_acts) {
            s->t_same_us = t_us; /* the run only counts while thrust acts: restart it */
            s->n_same = 0u;
        } else if (s->t_same_us == 0u) {
            s->t_same_us = (t_prev_us == 0u) ? 1u : t_prev_us;
        }
        if (!s->frozen && self->thrust_acts) {
            const dp_real_t run_s = age_s(t_us, s->t_same_us);
            if ((run_s >= self->cfg.freeze_s && (cond || (live && s->n_same >= DP_MON_LIVE_REPEATS))) ||
                run_s >= long_s) {
                s->frozen = 1u;
                s->n_freeze_events++;
            }
        }
    } else {
        s->t_same_us = 0u;
        s->n_same = 0u;
        s->frozen = 0u;
    }
    memcpy(s->raw, raw, n * sizeof(raw[0]));
    return s->frozen;
}

void dp_mon_nav_set_active(dp_mon_t *self, int on)
{
    if (self == NULL) {
        return;
    }
    self->nav_active = on ? 1u : 0u;
}

void dp_mon_nav_follow(dp_mon_t *self, const dp_mon_t *lead)
{
    if (self == NULL || lead == NULL || !self->initialised) {
        return;
    }
    self->cfg = lead->cfg;
    self->thrust_acts = lead->thrust_acts;
}

void dp_mon_nav_anchor(dp_mon_t *self, const dp_vec3_t eta, const dp_vec3_t nu, int pos, int att)
{
    if (self == NULL || eta == NULL || nu == NULL || !self->initialised) {
        return;
    }
    if (pos) {
        self->eta_dr[0] = eta[0];
        self->eta_dr[1] = eta[1];
        self->nu_dr[0] = nu[0];
        self->nu_dr[1] = nu[1];
    }
    if (att) {
        self->eta_dr[2] = dp_wrap_pi(eta[2]);
        self->nu_dr[2] = nu[2];
    }
}

int dp_mon_dr_valid(const dp_mon_t *self, const dp_mon_src_t *src, uint64_t t_us)
{
    if (self == NULL || src == NULL || !src->have || !src->rejecting) {
        return 0;
    }
    return age_s(t_us, src->t_acc_us) <= self->cfg.dr_max_s;
}

static dp_mon_nav_verdict_t reject(dp_mon_src_t *s, dp_mon_nav_verdict_t v)
{
    s->rejecting = 1u;
    s->jump = (v == DP_MON_NAV_JUMP) ? 1u : 0u;
    if (v == DP_MON_NAV_JUMP) {
        s->n_jump++;
    } else {
        s->n_frozen++;
    }
    return v;
}

/** Accept a position sample: the reckoning's position and velocity are reset to it. */
static dp_mon_nav_verdict_t pos_accept(dp_mon_t *self, dp_real_t x_m, dp_real_t y_m, dp_real_t vn_m_s,
                                       dp_real_t ve_m_s, uint64_t t_us)
{
    dp_mon_src_t *s = &self->pos;
    dp_vec3_t v_ned;
    dp_vec3_t nu;
    v_ned[0] = vn_m_s;
    v_ned[1] = ve_m_s;
    v_ned[2] = self->nu_dr[2];
    dp_rot_tmul(nu, self->eta_dr[2], v_ned);
    self->nu_dr[0] = nu[0];
    self->nu_dr[1] = nu[1];
    self->eta_dr[0] = x_m;
    self->eta_dr[1] = y_m;
    s->have = 1u;
    s->rejecting = 0u;
    s->jump = 0u;
    s->t_acc_us = (t_us == 0u) ? 1u : t_us;
    return DP_MON_NAV_ACCEPT;
}

/** Accept an attitude sample: heading and yaw rate reset, the NED velocity of the reckoning kept. */
static dp_mon_nav_verdict_t att_accept(dp_mon_t *self, dp_real_t yaw_rad, dp_real_t r_rad_s, uint64_t t_us)
{
    dp_mon_src_t *s = &self->att;
    dp_vec3_t v_ned;
    dp_vec3_t nu;
    dp_rot_mul(v_ned, self->eta_dr[2], self->nu_dr);
    self->eta_dr[2] = dp_wrap_pi(yaw_rad);
    self->nu_dr[2] = r_rad_s;
    v_ned[2] = r_rad_s;
    dp_rot_tmul(nu, self->eta_dr[2], v_ned);
    self->nu_dr[0] = nu[0];
    self->nu_dr[1] = nu[1];
    s->have = 1u;
    s->rejecting = 0u;
    s->jump = 0u;
    s->t_acc_us = (t_us == 0u) ? 1u : t_us;
    return DP_MON_NAV_ACCEPT;
}

dp_mon_nav_verdict_t dp_mon_nav_pos(dp_mon_t *self, dp_real_t x_m, dp_real_t y_m, dp_real_t vn_m_s,
                                    dp_real_t ve_m_s, const int32_t raw[4], uint64_t t_us)
{
    dp_mon_src_t *s;
    dp_real_t a;
    dp_real_t dx;
    dp_real_t dy;
    dp_real_t g;
    dp_vec3_t v_ned;
    int same;
    if (self == NULL || raw == NULL || !self->initialised) {
        return DP_MON_NAV_ACCEPT;
    }
    s = &self->pos;
    same = s->have && memcmp(s->raw, raw, 4u * sizeof(raw[0])) == 0;
    if (!self->cfg.nav_enable || !s->have || !self->nav_active) {
        if (self->cfg.nav_enable && s->frozen && same) {
            /* not judging, but a declared frozen run goes on: its samples stay refused until one differs */
            return reject(s, DP_MON_NAV_FROZEN);
        }
        /* not judging: follow the stream */
        s->t_same_us = 0u;
        s->n_same = 0u;
        s->frozen = 0u;
        memcpy(s->raw, raw, 4u * sizeof(raw[0]));
        return pos_accept(self, x_m, y_m, vn_m_s, ve_m_s, t_us);
    }
    dx = x_m - self->eta_dr[0];
    dy = y_m - self->eta_dr[1];
    if (frozen_test(self, s, raw, 4u, t_us, s->t_acc_us,
                    self->att.frozen || DP_SQRT(dx * dx + dy * dy) > self->cfg.freeze_dx_m || self->peer_live,
                    self->live_sensors, self->cfg.freeze_long_s)) {
        return reject(s, DP_MON_NAV_FROZEN);
    }
    a = age_s(t_us, s->t_acc_us);
    if (s->rejecting && a > self->cfg.dr_max_s) {
        /* dead reckoning expired: re-anchor on the stream (the node has gone to STANDBY) */
        return pos_accept(self, x_m, y_m, vn_m_s, ve_m_s, t_us);
    }
    /* MON-6: |p - p_dr| > max(pos_gate + pos_gate_rate a, floor), or |v - J(psi_dr) nu_dr| > vel_gate + accel_max a */
    dp_rot_mul(v_ned, self->eta_dr[2], self->nu_dr);
    g = self->cfg.pos_gate_m + self->cfg.pos_gate_rate_m_s * a;
    g = (self->pos_gate_floor_m > g) ? self->pos_gate_floor_m : g;
    if (DP_SQRT(dx * dx + dy * dy) > g ||
        DP_SQRT((vn_m_s - v_ned[0]) * (vn_m_s - v_ned[0]) + (ve_m_s - v_ned[1]) * (ve_m_s - v_ned[1])) >
            self->cfg.vel_gate_m_s + self->cfg.accel_max_m_s2 * a) {
        return reject(s, DP_MON_NAV_JUMP);
    }
    if (same) {
        /* an identical sample inside the gate, not (yet) a frozen run: usable, but no reset of the reckoning */
        s->rejecting = 0u;
        s->jump = 0u;
        return DP_MON_NAV_ACCEPT;
    }
    return pos_accept(self, x_m, y_m, vn_m_s, ve_m_s, t_us);
}

dp_mon_nav_verdict_t dp_mon_nav_att(dp_mon_t *self, dp_real_t yaw_rad, dp_real_t r_rad_s, const int32_t raw[2],
                                    uint64_t t_us)
{
    dp_mon_src_t *s;
    dp_real_t a;
    dp_real_t g;
    int same;
    if (self == NULL || raw == NULL || !self->initialised) {
        return DP_MON_NAV_ACCEPT;
    }
    s = &self->att;
    same = s->have && memcmp(s->raw, raw, 2u * sizeof(raw[0])) == 0;
    if (!self->cfg.nav_enable || !s->have || !self->nav_active) {
        if (self->cfg.nav_enable && s->frozen && same) {
            return reject(s, DP_MON_NAV_FROZEN); /* a declared frozen run goes on (as dp_mon_nav_pos) */
        }
        /* not judging: follow the stream */
        s->t_same_us = 0u;
        s->n_same = 0u;
        s->frozen = 0u;
        memcpy(s->raw, raw, 2u * sizeof(raw[0]));
        return att_accept(self, yaw_rad, r_rad_s, t_us);
    }
    if (frozen_test(self, s, raw, 2u, t_us, s->t_acc_us, 1, 0, self->cfg.freeze_s)) {
        return reject(s, DP_MON_NAV_FROZEN);
    }
    a = age_s(t_us, s->t_acc_us);
    if (s->rejecting && a > self->cfg.dr_max_s) {
        return att_accept(self, yaw_rad, r_rad_s, t_us);
    }
    /* MON-6 heading: |wrap(psi - psi_dr)| > max(yaw_gate + yaw_gate_rate a, floor) */
    g = self->cfg.yaw_gate_rad + self->cfg.yaw_gate_rate_rad_s * a;
    g = (self->yaw_gate_floor_rad > g) ? self->yaw_gate_floor_rad : g;
    if (DP_FABS(dp_wrap_pi(yaw_rad - self->eta_dr[2])) > g) {
        return reject(s, DP_MON_NAV_JUMP);
    }
    if (same) {
        s->rejecting = 0u;
        s->jump = 0u;
        return DP_MON_NAV_ACCEPT;
    }
    return att_accept(self, yaw_rad, r_rad_s, t_us);
}

void dp_mon_nav_tick(dp_mon_t *self, const dp_model_t *model, const dp_vec3_t tau_T, const dp_vec3_t d_hat)
{
    const dp_real_t dt = (self != NULL) ? self->dt_s : DP_R(0.0);
    dp_vec3_t f;
    dp_vec3_t Dnu;
    dp_vec3_t acc;
    dp_vec3_t v_ned;
    unsigned k;
    int trusted;
    if (self == NULL || model == NULL || tau_T == NULL || d_hat == NULL || !self->initialised) {
        return;
    }
    /* trusted: nothing rejected and no run of identical samples under way (a frozen source not yet declared must
     * not teach the filter: the observer is then fed a vessel that does not move) */
    trusted = !self->pos.rejecting && !self->att.rejecting && self->pos.t_same_us == 0u && self->att.t_same_us == 0u;
    if (trusted && dp_all_finite(d_hat, DP_DOF)) {
        /* d_f += dt / d_tau (d_hat - d_f): first-order low pass of the observer's estimate while nav is trusted */
        if (!self->d_init) {
            dp_vcopy(self->d_f, d_hat);
            self->d_init = 1u;
        } else {
            for (k = 0u; k < DP_DOF; ++k) {
                self->d_f[k] += dt / self->cfg.d_tau_s * (d_hat[k] - self->d_f[k]);
            }
        }
    }
    if (!trusted) {
        self->n_dr_ticks++;
    }
    if (!dp_all_finite(tau_T, DP_DOF)) {
        return;
    }
    /* MON-5: nu_dot = M^-1 (tau_T + d_f - D nu),  eta_dot = J(psi) nu  (eq. 1), explicit Euler */
    dp_mat3_mul_vec(Dnu, model->D, self->nu_dr);
    for (k = 0u; k < DP_DOF; ++k) {
        f[k] = tau_T[k] + self->d_f[k] - Dnu[k];
    }
    dp_mat3_mul_vec(acc, model->Minv, f);
    dp_rot_mul(v_ned, self->eta_dr[2], self->nu_dr);
    for (k = 0u; k < DP_DOF; ++k) {
        self->eta_dr[k] += dt * v_ned[k];
        self->nu_dr[k] += dt * acc[k];
    }
    self->eta_dr[2] = dp_wrap_pi(self->eta_dr[2]);
}
