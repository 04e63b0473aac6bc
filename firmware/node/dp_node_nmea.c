/**
 * @file dp_node_nmea.c
 * @brief Nav samples into the node (dp_node_rx_nav_sample) and the NMEA 0183 adapter (dp_node_rx_nmea).
 *        See dp_node_nmea.h and docs/node.md "NMEA 0183 input".
 */
#include "dp_node_nmea.h"
#include "dp_node_priv.h"
#include "dp_math.h"

#include <string.h>

/* rad per 1e-4 deg: pi / (180 * 1e4) */
#define RAD_PER_DEG_E4 DP_R(1.7453292519943295e-6)

static dp_status_t nav_sample(dp_node_t *self, const dp_node_nav_sample_t *s, uint64_t t_us)
{
    const uint32_t fl = s->flags;
    const uint64_t t_meas = (s->t_meas_us != 0u) ? s->t_meas_us : t_us;
    dp_status_t st = DP_OK;
    uint64_t t_pos;
    uint64_t t_att;
    if ((fl & ~DP_NODE_NAV_ALL) != 0u || (fl & (DP_NODE_NAV_POS | DP_NODE_NAV_HDG)) == 0u ||
        ((fl & DP_NODE_NAV_VEL) != 0u && (fl & DP_NODE_NAV_POS) == 0u) ||
        ((fl & DP_NODE_NAV_RATE) != 0u && (fl & DP_NODE_NAV_HDG) == 0u)) {
        dp_count(&self->n_nav_rejected);
        return DP_ERR_INVAL;
    }
    if (t_meas > t_us || t_us - t_meas > (uint64_t)self->cfg.nav_stale_us) {
        dp_count(&self->n_nav_rejected);
        return DP_ERR_RANGE;
    }
    dp_node_navsel_last(self, 0u, &t_pos, &t_att); /* this input is nav source A */
    if (((fl & DP_NODE_NAV_POS) != 0u && t_pos != 0u && t_meas < t_pos) ||
        ((fl & DP_NODE_NAV_HDG) != 0u && t_att != 0u && t_meas < t_att)) {
        dp_count(&self->n_nav_rejected);
        return DP_ERR_SEQ;
    }
    /* heading first, so that the body velocity J(psi)^T [vn, ve] of the position part uses the new heading */
    if ((fl & DP_NODE_NAV_HDG) != 0u) {
        const dp_real_t r = ((fl & DP_NODE_NAV_RATE) != 0u) ? s->r_rad_s : self->nav.r_rad_s;
        st = dp_node_nav_attitude(self, s->psi_rad, r, t_meas);
    }
    if ((fl & DP_NODE_NAV_POS) != 0u) {
        const int vel = (fl & DP_NODE_NAV_VEL) != 0u;
        const dp_status_t sp = dp_node_nav_position(self, s->lat_e7, s->lon_e7, vel ? s->vn_m_s : self->nav.vn_m_s,
                                                    vel ? s->ve_m_s : self->nav.ve_m_s, t_meas);
        if (st == DP_OK) {
            st = sp;
        }
    }
    return st;
}

dp_status_t dp_node_rx_nav_sample(dp_node_t *self, const dp_node_nav_sample_t *sample, uint64_t t_us)
{
    if (self == NULL || sample == NULL) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    if (!dp_node_time_ok(self, t_us)) {
        return DP_ERR_INVAL;
    }
    return nav_sample(self, sample, t_us);
}

int dp_node_nmea_to_sample(const dp_nmea_fix_t *fix, dp_node_nav_sample_t *sample)
{
    if (fix == NULL || sample == NULL || fix->verdict != DP_NMEA_ACCEPTED ||
        (fix->flags & (DP_NMEA_HAVE_POS | DP_NMEA_HAVE_HDG)) == 0u) {
        return 0;
    }
    memset(sample, 0, sizeof(*sample));
    sample->t_meas_us = fix->t_rx_us;
    if ((fix->flags & DP_NMEA_HAVE_POS) != 0u) {
        sample->flags |= DP_NODE_NAV_POS;
        sample->lat_e7 = fix->lat_e7;
        sample->lon_e7 = fix->lon_e7;
        if ((fix->flags & DP_NMEA_HAVE_VEL) != 0u) {
            /* [vn, ve] = sog [cos chi, sin chi], chi = course over ground (true) */
            const dp_real_t sog = (dp_real_t)fix->sog_mm_s * DP_R(1e-3);
            const dp_real_t chi = (dp_real_t)fix->cog_e4 * RAD_PER_DEG_E4;
            sample->flags |= DP_NODE_NAV_VEL;
            sample->vn_m_s = sog * DP_COS(chi);
            sample->ve_m_s = sog * DP_SIN(chi);
        }
    }
    if ((fix->flags & DP_NMEA_HAVE_HDG) != 0u) {
        /* psi = wrap(hdg_deg * pi / 180): NMEA heading is 0..360 deg clockwise from true north, as psi */
        sample->flags |= DP_NODE_NAV_HDG;
        sample->psi_rad = dp_wrap_pi((dp_real_t)fix->hdg_e4 * RAD_PER_DEG_E4);
    }
    return 1;
}

dp_status_t dp_node_rx_nmea(dp_node_t *self, dp_nmea_t *nmea, const uint8_t *buf, size_t n, uint64_t t_us)
{
    size_t i;
    if (self == NULL || nmea == NULL || (buf == NULL && n > 0u)) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised || !nmea->initialised) {
        return DP_ERR_STATE;
    }
    if (!dp_node_time_ok(self, t_us)) {
        return DP_ERR_INVAL;
    }
    for (i = 0u; i < n; ++i) {
        dp_nmea_fix_t fix;
        dp_node_nav_sample_t s;
        if (dp_nmea_push(nmea, buf[i], t_us, &fix) && dp_node_nmea_to_sample(&fix, &s)) {
            (void)nav_sample(self, &s, t_us); /* refusals counted in n_nav_rejected */
        }
    }
    return DP_OK;
}
