/**
 * @file dp_node_navsel.c
 * @brief Two nav sources: per-source monitors and the selection rule (see dp_node_navsel.h for the rule,
 *        docs/node.md "Two nav sources" for the parameters and the measured figures).
 *
 * Core level (dp_node_priv.h): called by the core's nav handlers and tick when NAV2_COMPID is set; never calls
 * an adapter (the MAVLink adapter announces the per-source flags by comparing them with what it announced).
 */
#include "dp_node_priv.h"
#include "dp_math.h"

#include <string.h>

void dp_node_nav_eta_nu(const dp_node_t *self, dp_vec3_t eta, dp_vec3_t nu)
{
    eta[0] = self->nav.x_m;
    eta[1] = self->nav.y_m;
    eta[2] = self->nav.psi_rad;
    nu[0] = self->nav.u_m_s;
    nu[1] = self->nav.v_m_s;
    nu[2] = self->nav.r_rad_s;
}

void dp_node_nav_body_speed(dp_node_t *self)
{
    dp_vec3_t v_ned;
    dp_vec3_t nu;
    v_ned[0] = self->nav.vn_m_s;
    v_ned[1] = self->nav.ve_m_s;
    v_ned[2] = self->nav.r_rad_s;
    dp_rot_tmul(nu, self->nav.psi_rad, v_ned);
    self->nav.u_m_s = nu[0];
    self->nav.v_m_s = nu[1];
}

#define MASK_DR 0x80u /* "set" of the dead-reckoned output */

dp_mon_t *dp_node_navsel_mon(dp_node_t *self, unsigned k)
{
    return (k == 0u) ? &self->mon : &self->navsel.mon_b[k - 1u];
}

static void set_alarm(dp_node_t *self, uint32_t bit, int on)
{
    self->alarms = on ? (self->alarms | bit) : (self->alarms & ~bit);
}

static int real_in(dp_real_t x, dp_real_t lo, dp_real_t hi)
{
    return dp_isfinite(x) && x >= lo && x <= hi;
}

unsigned dp_node_navsel_count(const dp_node_t *self)
{
    return (self->cfg.nav2_compid != 0u) ? 2u : 1u;
}

int dp_node_navsel_source(const dp_node_t *self, uint8_t sysid, uint8_t compid)
{
    if (self->cfg.nav_sysid != 0u && sysid != self->cfg.nav_sysid) {
        return -1;
    }
    if (self->cfg.nav2_compid != 0u && compid == self->cfg.nav2_compid) {
        return 1;
    }
    if (self->cfg.nav_compid != 0u && compid != self->cfg.nav_compid) {
        return -1;
    }
    return 0;
}

void dp_node_navsel_last(const dp_node_t *self, unsigned k, uint64_t *t_pos_us, uint64_t *t_att_us)
{
    if (dp_node_navsel_count(self) > 1u && self->navsel.n_src > 1u) {
        const dp_navsel_src_t *s = &self->navsel.src[(k < DP_NAVSEL_MAX) ? k : 0u];
        *t_pos_us = s->have_pos ? s->t_pos_us : 0u;
        *t_att_us = s->have_att ? s->t_att_us : 0u;
    } else {
        *t_pos_us = self->nav.have_pos ? self->nav.t_pos_us : 0u;
        *t_att_us = self->nav.have_att ? self->nav.t_att_us : 0u;
    }
}

void dp_navsel_default_cfg(dp_navsel_cfg_t *cfg)
{
    cfg->dis_m = DP_R(3.0);
    cfg->dis_yaw_rad = DP_R(0.0524);
    cfg->ramp_m_s = DP_R(0.1);
    cfg->ramp_yaw_rad_s = DP_R(0.0035);
}

dp_status_t dp_node_navsel_check_cfg(const dp_node_cfg_t *cfg)
{
    const dp_navsel_cfg_t *c = &cfg->navsel;
    if (cfg->nav2_compid != 0u && cfg->nav2_compid == cfg->nav_compid) {
        return DP_ERR_INVAL; /* the two sources must be different components */
    }
    if (!real_in(c->dis_m, DP_R(0.01), DP_R(1000.0)) || !real_in(c->dis_yaw_rad, DP_R(1e-3), DP_PI) ||
        !real_in(c->ramp_m_s, DP_R(1e-3), DP_R(10.0)) || !real_in(c->ramp_yaw_rad_s, DP_R(1e-4), DP_R(1.0))) {
        return DP_ERR_INVAL;
    }
    return DP_OK;
}

void dp_node_navsel_init(dp_node_t *self)
{
    unsigned k;
    memset(&self->navsel, 0, sizeof(self->navsel));
    for (k = 0u; k + 1u < DP_NAVSEL_MAX; ++k) {
        /* the main monitor accepted this configuration and period */
        (void)dp_mon_init(&self->navsel.mon_b[k], &self->cfg.mon, self->cfg.ctrl.dt_s);
    }
    self->mon.peer_live = 0u;
    self->navsel.n_src = (uint8_t)dp_node_navsel_count(self);
}

/** NAV2_COMPID is structural (STANDBY only): a change of the number of sources starts the selection afresh. */
static void sync(dp_node_t *self)
{
    if (self->navsel.n_src != dp_node_navsel_count(self)) {
        dp_node_navsel_init(self);
    }
}

static dp_real_t age_s(uint64_t t_us, uint64_t t0_us)
{
    return (t_us > t0_us) ? (dp_real_t)(t_us - t0_us) * DP_R(1e-6) : DP_R(0.0);
}

/** The offsets ramp to 0 at the configured rates, |b| shrinking by rate * (time since the last ramp). */
static void ramp(dp_navsel_t *ns, const dp_navsel_cfg_t *c, uint64_t t_us)
{
    const dp_real_t dt = (ns->t_ramp_us != 0u) ? age_s(t_us, ns->t_ramp_us) : DP_R(0.0);
    const dp_real_t b = DP_SQRT(ns->b_x_m * ns->b_x_m + ns->b_y_m * ns->b_y_m);
    const dp_real_t step = c->ramp_m_s * dt;
    const dp_real_t step_psi = c->ramp_yaw_rad_s * dt;
    if (b <= step) {
        ns->b_x_m = DP_R(0.0);
        ns->b_y_m = DP_R(0.0);
    } else {
        ns->b_x_m -= ns->b_x_m * (step / b);
        ns->b_y_m -= ns->b_y_m * (step / b);
    }
    if (DP_FABS(ns->b_psi_rad) <= step_psi) {
        ns->b_psi_rad = DP_R(0.0);
    } else {
        ns->b_psi_rad -= (ns->b_psi_rad > DP_R(0.0)) ? step_psi : -step_psi;
    }
    ns->t_ramp_us = (t_us == 0u) ? 1u : t_us;
}

/** Age past which a source is out of the blend: nav_stale_us (MEASURED: a state every period), or in WAVE_FILTER
 *  mode the estimator's own stale_pos_s / stale_hdg_s (a 1 Hz fix is a normal sample, not a stale one). */
static dp_real_t src_stale_s(const dp_node_t *self, unsigned kind)
{
    if (dp_node_est_mode(self)) {
        return (kind == DP_NAV_POS) ? self->cfg.ctrl.nav.stale_pos_s : self->cfg.ctrl.nav.stale_hdg_s;
    }
    return (dp_real_t)self->cfg.nav_stale_us * DP_R(1e-6);
}

/** Position part of the selection: which sources are in the blend, the output, the offset; 1 if it moved. */
static int select_pos(dp_node_t *self, uint64_t t_us)
{
    dp_navsel_t *ns = &self->navsel;
    const dp_navsel_cfg_t *c = &self->cfg.navsel;
    const unsigned n = ns->n_src;
    const dp_real_t stale_s = src_stale_s(self, DP_NAV_POS);
    uint8_t usable = 0u;
    uint8_t mask = 0u;
    uint8_t held = 0u;
    unsigned k;
    unsigned m = 0u;
    dp_real_t x = DP_R(0.0), y = DP_R(0.0), vn = DP_R(0.0), ve = DP_R(0.0);
    uint64_t t_new = 0u;
    for (k = 0u; k < n; ++k) {
        dp_navsel_src_t *s = &ns->src[k];
        if (s->have_pos && !dp_node_navsel_mon(self, k)->pos.rejecting && age_s(t_us, s->t_pos_us) <= stale_s) {
            usable |= (uint8_t)(1u << k);
        } else {
            s->in_pos = 0u;
        }
        if (s->in_pos) {
            mask |= (uint8_t)(1u << k);
        }
    }
    /* enter: every usable source when none is in; else one that agrees with the output */
    for (k = 0u; k < n; ++k) {
        dp_navsel_src_t *s = &ns->src[k];
        if (!(usable & (1u << k)) || s->in_pos) {
            continue;
        }
        if (mask == 0u || !ns->have_out_pos ||
            DP_SQRT((s->x_m - ns->out_x_m) * (s->x_m - ns->out_x_m) + (s->y_m - ns->out_y_m) * (s->y_m - ns->out_y_m)) <=
                c->dis_m) {
            s->in_pos = 1u;
        } else {
            held |= (uint8_t)(1u << k);
        }
    }
    for (k = 0u; k < n; ++k) {
        const dp_navsel_src_t *s = &ns->src[k];
        if (s->in_pos) {
            x += s->x_m;
            y += s->y_m;
            vn += s->vn_m_s;
            ve += s->ve_m_s;
            t_new = (s->t_pos_us > t_new) ? s->t_pos_us : t_new;
            m++;
        }
    }
    mask = 0u;
    for (k = 0u; k < n; ++k) {
        mask |= (uint8_t)(ns->src[k].in_pos << k);
    }
    if (m > 0u) {
        const dp_real_t w = DP_R(1.0) / (dp_real_t)m;
        x *= w;
        y *= w;
        vn *= w;
        ve *= w;
    } else {
        /* no source: the reckoning of the source accepted last, while it is valid (never in WAVE_FILTER mode: the
         * estimator predicts the gap itself, D-NODE-13) */
        int best = -1;
        uint64_t t_best = 0u;
        for (k = 0u; k < n; ++k) {
            const dp_mon_t *mk = dp_node_navsel_mon(self, k);
            if (!dp_node_est_mode(self) && ns->src[k].have_pos && dp_mon_dr_valid(mk, &mk->pos, t_us) &&
                mk->pos.t_acc_us >= t_best) {
                best = (int)k;
                t_best = mk->pos.t_acc_us;
            }
        }
        if (best < 0) {
            ns->dr_pos = 0u;
            ns->mask_pos = 0u; /* nothing to give: nav goes stale; the first source back is taken as it is */
            return 0;
        } else {
            const dp_mon_t *mk = dp_node_navsel_mon(self, (unsigned)best);
            dp_vec3_t v_ned;
            dp_rot_mul(v_ned, mk->eta_dr[2], mk->nu_dr);
            x = mk->eta_dr[0];
            y = mk->eta_dr[1];
            vn = v_ned[0];
            ve = v_ned[1];
            t_new = t_us;
            mask = MASK_DR;
        }
    }
    /* bumpless: a change of the set moves the offset, not the output (back from the reckoning or from no output:
     * none, the fixes are taken as they are) */
    if (ns->have_out_pos && mask != ns->mask_pos) {
        if (ns->mask_pos == MASK_DR || ns->mask_pos == 0u) {
            ns->b_x_m = DP_R(0.0);
            ns->b_y_m = DP_R(0.0);
        } else {
            ns->b_x_m = ns->out_x_m - x;
            ns->b_y_m = ns->out_y_m - y;
        }
        ns->n_switch++;
    }
    ns->mask_pos = mask;
    ns->dr_pos = (mask == MASK_DR) ? 1u : 0u;
    ns->out_x_m = x + ns->b_x_m;
    ns->out_y_m = y + ns->b_y_m;
    ns->have_out_pos = 1u;
    /* disagreement: two sources in the blend apart, or one held out */
    ns->disagree = (uint8_t)(ns->disagree & ~1u);
    if (held != 0u) {
        ns->disagree |= 1u;
    }
    if (n == 2u && ns->src[0].in_pos && ns->src[1].in_pos) {
        const dp_real_t dx = ns->src[0].x_m - ns->src[1].x_m;
        const dp_real_t dy = ns->src[0].y_m - ns->src[1].y_m;
        if (DP_SQRT(dx * dx + dy * dy) > c->dis_m) {
            ns->disagree |= 1u;
            held |= 3u;
        }
    }
    ns->held_pos = held;
    self->nav.x_m = ns->out_x_m;
    self->nav.y_m = ns->out_y_m;
    self->nav.vn_m_s = vn;
    self->nav.ve_m_s = ve;
    self->nav.t_pos_us = t_new;
    self->nav.have_pos = 1u;
    dp_node_geo_from_local(self, ns->out_x_m, ns->out_y_m, &self->nav.lat_e7, &self->nav.lon_e7);
    return 1;
}

/** Heading part: as select_pos, angles wrapped (the mean about the first source in the blend). */
static int select_att(dp_node_t *self, uint64_t t_us)
{
    dp_navsel_t *ns = &self->navsel;
    const dp_navsel_cfg_t *c = &self->cfg.navsel;
    const unsigned n = ns->n_src;
    const dp_real_t stale_s = src_stale_s(self, DP_NAV_HDG);
    uint8_t usable = 0u;
    uint8_t mask = 0u;
    uint8_t held = 0u;
    unsigned k;
    unsigned m = 0u;
    dp_real_t ref = DP_R(0.0);
    dp_real_t d = DP_R(0.0), r = DP_R(0.0), psi;
    uint64_t t_new = 0u;
    for (k = 0u; k < n; ++k) {
        dp_navsel_src_t *s = &ns->src[k];
        if (s->have_att && !dp_node_navsel_mon(self, k)->att.rejecting && age_s(t_us, s->t_att_us) <= stale_s) {
            usable |= (uint8_t)(1u << k);
        } else {
            s->in_att = 0u;
        }
        if (s->in_att) {
            mask |= (uint8_t)(1u << k);
        }
    }
    for (k = 0u; k < n; ++k) {
        dp_navsel_src_t *s = &ns->src[k];
        if (!(usable & (1u << k)) || s->in_att) {
            continue;
        }
        if (mask == 0u || !ns->have_out_att || DP_FABS(dp_wrap_pi(s->psi_rad - ns->out_psi_rad)) <= c->dis_yaw_rad) {
            s->in_att = 1u;
        } else {
            held |= (uint8_t)(1u << k);
        }
    }
    for (k = 0u; k < n; ++k) {
        const dp_navsel_src_t *s = &ns->src[k];
        if (s->in_att) {
            if (m == 0u) {
                ref = s->psi_rad;
            }
            d += dp_wrap_pi(s->psi_rad - ref);
            r += s->r_rad_s;
            t_new = (s->t_att_us > t_new) ? s->t_att_us : t_new;
            m++;
        }
    }
    mask = 0u;
    for (k = 0u; k < n; ++k) {
        mask |= (uint8_t)(ns->src[k].in_att << k);
    }
    if (m > 0u) {
        psi = dp_wrap_pi(ref + d / (dp_real_t)m);
        r /= (dp_real_t)m;
    } else {
        int best = -1;
        uint64_t t_best = 0u;
        for (k = 0u; k < n; ++k) {
            const dp_mon_t *mk = dp_node_navsel_mon(self, k);
            if (!dp_node_est_mode(self) && ns->src[k].have_att && dp_mon_dr_valid(mk, &mk->att, t_us) &&
                mk->att.t_acc_us >= t_best) {
                best = (int)k;
                t_best = mk->att.t_acc_us;
            }
        }
        if (best < 0) {
            ns->dr_att = 0u;
            ns->mask_att = 0u;
            return 0;
        }
        psi = dp_node_navsel_mon(self, (unsigned)best)->eta_dr[2];
        r = dp_node_navsel_mon(self, (unsigned)best)->nu_dr[2];
        t_new = t_us;
        mask = MASK_DR;
    }
    if (ns->have_out_att && mask != ns->mask_att) {
        const int fresh_start = ns->mask_att == MASK_DR || ns->mask_att == 0u;
        ns->b_psi_rad = fresh_start ? DP_R(0.0) : dp_wrap_pi(ns->out_psi_rad - psi);
        ns->n_switch++;
    }
    ns->mask_att = mask;
    ns->dr_att = (mask == MASK_DR) ? 1u : 0u;
    ns->out_psi_rad = dp_wrap_pi(psi + ns->b_psi_rad);
    ns->have_out_att = 1u;
    ns->disagree = (uint8_t)(ns->disagree & ~2u);
    if (held != 0u) {
        ns->disagree |= 2u;
    }
    if (n == 2u && ns->src[0].in_att && ns->src[1].in_att &&
        DP_FABS(dp_wrap_pi(ns->src[0].psi_rad - ns->src[1].psi_rad)) > c->dis_yaw_rad) {
        ns->disagree |= 2u;
        held |= 3u;
    }
    ns->held_att = held;
    self->nav.psi_rad = ns->out_psi_rad;
    self->nav.r_rad_s = r;
    self->nav.t_att_us = t_new;
    self->nav.have_att = 1u;
    return 1;
}

/** Recompute the output (ramp, selection, body speed) and the alarms and per-source flags. */
static void update(dp_node_t *self, uint64_t t_us)
{
    dp_navsel_t *ns = &self->navsel;
    unsigned k;
    int jump = 0;
    int frozen = 0;
    const uint8_t disagree_before = ns->disagree;
    ramp(ns, &self->cfg.navsel, t_us);
    if ((select_pos(self, t_us) | select_att(self, t_us)) != 0) {
        dp_node_nav_body_speed(self);
    }
    for (k = 0u; k < ns->n_src; ++k) {
        const dp_mon_t *mk = dp_node_navsel_mon(self, k);
        dp_navsel_src_t *s = &ns->src[k];
        uint8_t f = 0u;
        if (mk->pos.frozen || mk->att.frozen) {
            f |= DP_NAVSEL_F_FROZEN;
        }
        if (mk->pos.jump || mk->att.jump) {
            f |= DP_NAVSEL_F_JUMP;
        }
        if ((s->have_pos || s->have_att) && (!s->in_pos || !s->in_att)) {
            f |= DP_NAVSEL_F_OUT;
        }
        if (((ns->held_pos | ns->held_att) & (1u << k)) != 0u) {
            f |= DP_NAVSEL_F_DISAGREE;
        }
        s->flags = f;
        jump = jump || (f & DP_NAVSEL_F_JUMP) != 0u;
        frozen = frozen || (f & DP_NAVSEL_F_FROZEN) != 0u;
    }
    if (ns->disagree != 0u && disagree_before == 0u) {
        ns->n_disagree++;
    }
    set_alarm(self, DP_NODE_ALARM_NAV_JUMP, jump);
    set_alarm(self, DP_NODE_ALARM_NAV_FROZEN, frozen);
    set_alarm(self, DP_NODE_ALARM_NAV_DR, ns->dr_pos || ns->dr_att);
    set_alarm(self, DP_NODE_ALARM_NAV_DISAGREE, ns->disagree != 0u);
}

/** peer_live of source k: another source in the blend has moved (a position different from its previous one,
 *  both in the blend: a source coming back is no motion) since k's last distinct accepted position. */
static uint8_t peer_live(dp_node_t *self, unsigned k)
{
    unsigned j;
    const uint64_t t_k = dp_node_navsel_mon(self, k)->pos.t_acc_us;
    for (j = 0u; j < self->navsel.n_src; ++j) {
        if (j != k && self->navsel.src[j].in_pos && self->navsel.src[j].t_move_us > t_k) {
            return 1u;
        }
    }
    return 0u;
}

dp_status_t dp_node_navsel_pos(dp_node_t *self, unsigned k, dp_real_t x, dp_real_t y, dp_real_t vn, dp_real_t ve,
                               int32_t lat_e7, int32_t lon_e7, uint64_t t_us)
{
    dp_mon_t *m;
    dp_navsel_src_t *s;
    int32_t raw[4];
    dp_mon_nav_verdict_t v;
    sync(self);
    if (k >= self->navsel.n_src) {
        dp_count(&self->n_nav_rejected);
        return DP_ERR_INVAL;
    }
    m = dp_node_navsel_mon(self, k);
    s = &self->navsel.src[k];
    raw[0] = lat_e7; /* the raw fields of the frozen test, as the core's single-source hook (mon_nav_pos) */
    raw[1] = lon_e7;
    raw[2] = (int32_t)DP_FLOOR(vn * DP_R(100.0) + DP_R(0.5));
    raw[3] = (int32_t)DP_FLOOR(ve * DP_R(100.0) + DP_R(0.5));
    m->peer_live = peer_live(self, k);
    m->live_sensors = (uint8_t)dp_node_est_mode(self);
    dp_mon_nav_set_active(m, self->mode == DP_NODE_MODE_AUTO);
    v = dp_mon_nav_pos(m, x, y, vn, ve, raw, t_us);
    if (v != DP_MON_NAV_ACCEPT) {
        dp_count(&s->n_rejected);
        dp_count(&self->n_nav_rejected);
        update(self, t_us);
        return DP_ERR_RANGE;
    }
    if (s->have_pos && s->in_pos && (lat_e7 != s->lat_e7 || lon_e7 != s->lon_e7)) {
        s->t_move_us = t_us; /* moved while in use (for the other source's frozen cross-check) */
    }
    s->lat_e7 = lat_e7;
    s->lon_e7 = lon_e7;
    s->x_m = x;
    s->y_m = y;
    s->vn_m_s = vn;
    s->ve_m_s = ve;
    s->t_pos_us = t_us;
    s->have_pos = 1u;
    dp_count(&s->n_ok);
    update(self, t_us);
    return DP_OK;
}

dp_status_t dp_node_navsel_att(dp_node_t *self, unsigned k, dp_real_t yaw, dp_real_t r, uint64_t t_us)
{
    dp_mon_t *m;
    dp_navsel_src_t *s;
    int32_t raw[2];
    float f[2];
    dp_mon_nav_verdict_t v;
    sync(self);
    if (k >= self->navsel.n_src) {
        dp_count(&self->n_nav_rejected);
        return DP_ERR_INVAL;
    }
    m = dp_node_navsel_mon(self, k);
    s = &self->navsel.src[k];
    f[0] = (float)yaw; /* ATTITUDE carries floats: their bit images (as mon_nav_att) */
    f[1] = (float)r;
    memcpy(raw, f, sizeof(raw));
    dp_mon_nav_set_active(m, self->mode == DP_NODE_MODE_AUTO);
    v = dp_mon_nav_att(m, yaw, r, raw, t_us);
    if (v != DP_MON_NAV_ACCEPT) {
        dp_count(&s->n_rejected);
        dp_count(&self->n_nav_rejected);
        update(self, t_us);
        return DP_ERR_RANGE;
    }
    s->psi_rad = dp_wrap_pi(yaw);
    s->r_rad_s = r;
    s->t_att_us = t_us;
    s->have_att = 1u;
    dp_count(&s->n_ok);
    update(self, t_us);
    return DP_OK;
}

/** A source out of the blend (rejected by its monitor, or silent) while other sources give the output: its
 *  reckoning follows the output, so that its gate judges it against the other references when it comes back (not
 *  against a model that has run alone since it left). A source held out because it disagrees keeps its own. */
static void anchor_out_of_use(dp_node_t *self)
{
    const dp_navsel_t *ns = &self->navsel;
    const int pos_ok = ns->mask_pos != 0u && ns->mask_pos != MASK_DR;
    const int att_ok = ns->mask_att != 0u && ns->mask_att != MASK_DR;
    dp_vec3_t eta;
    dp_vec3_t nu;
    unsigned k;
    dp_node_nav_eta_nu(self, eta, nu);
    for (k = 0u; k < ns->n_src; ++k) {
        const int pos = pos_ok && ns->src[k].have_pos && !ns->src[k].in_pos && !(ns->held_pos & (1u << k));
        const int att = att_ok && ns->src[k].have_att && !ns->src[k].in_att && !(ns->held_att & (1u << k));
        if (pos || att) {
            dp_mon_nav_anchor(dp_node_navsel_mon(self, k), eta, nu, pos, att);
        }
    }
}

void dp_node_navsel_tick(dp_node_t *self, uint64_t t_us)
{
    unsigned k;
    sync(self);
    for (k = 1u; k < self->navsel.n_src; ++k) {
        dp_mon_nav_follow(dp_node_navsel_mon(self, k), &self->mon);
    }
    update(self, t_us);
    anchor_out_of_use(self);
    for (k = 0u; k < self->navsel.n_src; ++k) {
        dp_mon_nav_tick(dp_node_navsel_mon(self, k), &self->ctrl.model, self->out.tau_T, self->out.d_hat);
    }
}
