/* Black-box tests of the node with the navigation estimator (ctrl.nav.mode = WAVE_FILTER, dp_nav.h): fresh samples
 * flagged once (meas_flags), the estimator's staleness as the EST_STALE alarm with its STATUSTEXT, a GNSS gap
 * bridged in AUTO, and past est_max_us the hold -> STANDBY chain (docs/node.md "The navigation estimator in the
 * node"). Nav goes in as MAVLink bytes, as from a GNSS/compass gateway. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "dp_node.h"
#include "node_support.h"
#include "common/mavlink.h"

#define DT_US 100000u

static dp_node_t g_node; /* static, as on the target */

static void send(dp_node_t *n, const mavlink_message_t *msg, uint64_t t_us)
{
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    const uint16_t len = mavlink_msg_to_send_buffer(buf, msg);
    (void)dp_node_rx_mavlink(n, buf, len, t_us);
}

/* One GNSS fix (GLOBAL_POSITION_INT) and/or one heading (ATTITUDE) from sysid 42 at t_us. */
static void nav_in(dp_node_t *n, int pos, int att, uint64_t t_us)
{
    mavlink_message_t msg;
    mavlink_status_t st;
    memset(&st, 0, sizeof(st));
    if (pos) {
        mavlink_msg_global_position_int_pack_status(42, 220, &st, &msg, (uint32_t)(t_us / 1000), TS_LAT0, TS_LON0,
                                                    0, 0, 0, 0, 0, 0);
        send(n, &msg, t_us);
    }
    if (att) {
        mavlink_msg_attitude_pack_status(42, 220, &st, &msg, (uint32_t)(t_us / 1000), 0, 0, 0.3f, 0, 0, 0);
        send(n, &msg, t_us);
    }
}

/* One GNSS fix dlat_e7 north of the datum (a jumped receiver: 4500 e-7 deg = 50 m). */
static void fix_at(dp_node_t *n, int32_t dlat_e7, uint64_t t_us)
{
    mavlink_message_t msg;
    mavlink_status_t st;
    memset(&st, 0, sizeof(st));
    mavlink_msg_global_position_int_pack_status(42, 220, &st, &msg, (uint32_t)(t_us / 1000), TS_LAT0 + dlat_e7,
                                                TS_LON0, 0, 0, 0, 0, 0, 0);
    send(n, &msg, t_us);
}

/* STATUSTEXTs queued since the last call: 1 if one equals want. */
static int statustext_seen(dp_node_t *n, const char *want)
{
    uint8_t buf[DP_NODE_MAV_TXBUF_LEN];
    dp_can_frame_t fr[DP_NODE_CAN_TXQ_LEN];
    mavlink_message_t msg;
    mavlink_status_t st;
    int found = 0;
    size_t len;
    memset(&st, 0, sizeof(st));
    while (dp_node_tx_can(n, fr, DP_NODE_CAN_TXQ_LEN) > 0) {
    }
    while ((len = dp_node_tx_mavlink(n, buf, sizeof(buf))) > 0) {
        for (size_t k = 0; k < len; ++k) {
            if (mavlink_parse_char(MAVLINK_COMM_1, buf[k], &msg, &st) && msg.msgid == MAVLINK_MSG_ID_STATUSTEXT) {
                char text[51] = {0};
                mavlink_msg_statustext_get_text(&msg, text);
                if (strcmp(text, want) == 0) {
                    found = 1;
                }
            }
        }
    }
    return found;
}

/* A node in WAVE_FILTER mode with est_max_us, engaged in AUTO after 1 s of 10 Hz nav; returns the time reached. */
static uint64_t engaged(dp_node_t **out, uint32_t est_max_us)
{
    dp_node_cfg_t cfg;
    uint64_t t = 1000u;
    dp_node_default_cfg(&cfg);
    cfg.ctrl.nav.mode = DP_NAV_MODE_WAVE_FILTER;
    cfg.est_max_us = est_max_us;
    assert_int_equal(dp_node_init(&g_node, &cfg, t), DP_OK);
    dp_node_t *n = &g_node;
    for (unsigned k = 0; k < 10; ++k) {
        t += DT_US;
        nav_in(n, 1, 1, t);
        ts_fb_all(n, (uint8_t)k, NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
    }
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    (void)statustext_seen(n, "");
    *out = n;
    return t;
}

static void test_est_max_range_checked(void **state)
{
    (void)state;
    dp_node_cfg_t cfg;
    dp_node_default_cfg(&cfg);
    assert_int_equal(cfg.est_max_us, 30000000u);
    cfg.est_max_us = 600000001u;
    assert_int_equal(dp_node_init(&g_node, &cfg, 1000u), DP_ERR_INVAL);
    cfg.est_max_us = 600000000u;
    assert_int_equal(dp_node_init(&g_node, &cfg, 1000u), DP_OK);
}

/* Each sample reaches the estimator once: a 1 Hz fix is accepted once per second, not on every 10 Hz tick. */
static void test_fresh_samples_flagged_once(void **state)
{
    (void)state;
    dp_node_t *n;
    uint64_t t = engaged(&n, 30000000u);
    const uint32_t pos0 = n->ctrl.nav.n_accepted[DP_NAV_POS];
    const uint32_t hdg0 = n->ctrl.nav.n_accepted[DP_NAV_HDG];
    for (unsigned k = 1; k <= 50; ++k) {
        t += DT_US;
        nav_in(n, (k % 10u) == 0u, 1, t);
        ts_fb_all(n, (uint8_t)(10 + k), NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
        assert_int_equal(n->ctrl_status, DP_OK);
    }
    assert_int_equal(n->ctrl.nav.n_accepted[DP_NAV_POS] - pos0, 5u);
    /* every 10 Hz heading used (one may be held back by the estimator's re-acquisition right after engage) */
    assert_in_range(n->ctrl.nav.n_accepted[DP_NAV_HDG] - hdg0, 49u, 50u);
    assert_false(n->alarms & DP_NODE_ALARM_EST_STALE);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
}

/* A 10 s GNSS gap (heading live): EST_STALE at the estimator's stale_pos_s (2 s), with its STATUSTEXT; AUTO and
 * the controller keep running on the prediction (no hold); the alarm clears after the re-acquisition. */
static void test_gnss_gap_alarm_and_bridge(void **state)
{
    (void)state;
    dp_node_t *n;
    uint64_t t = engaged(&n, 30000000u);
    const uint64_t t_last_fix = t;
    const uint32_t held0 = n->n_nav_stale_ticks;
    unsigned k;
    int texted = 0;
    uint64_t t_raised = 0u;
    for (k = 1; k <= 100; ++k) { /* 10 s without a fix */
        t += DT_US;
        nav_in(n, 0, 1, t);
        ts_fb_all(n, (uint8_t)(10 + k), NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
        assert_int_equal(n->ctrl_status, DP_OK);
        assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
        if ((n->alarms & DP_NODE_ALARM_EST_STALE) && t_raised == 0u) {
            t_raised = t;
        }
        texted |= statustext_seen(n, "nav estimator stale: predicting");
    }
    /* raised at the first step whose fix age exceeds stale_pos_s = 2 s */
    assert_true(t_raised > t_last_fix + 2000000u);
    assert_true(t_raised <= t_last_fix + 2000000u + 2u * DT_US);
    assert_true(texted);
    assert_int_equal(n->n_nav_stale_ticks, held0); /* never held: the estimator bridged the gap */
    assert_false(n->alarms & (DP_NODE_ALARM_NAV_STALE | DP_NODE_ALARM_NAV_TIMEOUT | DP_NODE_ALARM_CTRL_REJECT));
    /* fixes again at 1 Hz: cleared once re-acquired (reacq_n = 3 in-gate fixes) */
    int cleared = 0;
    for (k = 1; k <= 50; ++k) {
        t += DT_US;
        nav_in(n, (k % 10u) == 0u, 1, t);
        ts_fb_all(n, (uint8_t)(k + 3u), NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
        cleared |= statustext_seen(n, "cleared: nav estimator stale: predicting");
    }
    assert_false(n->alarms & DP_NODE_ALARM_EST_STALE);
    assert_true(cleared);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
}

/* Past est_max_us the node's nav chain takes over: hold thrust after nav_stale_us more, STANDBY after
 * nav_timeout_us more (defaults 0.3 s, 2 s). est_max_us = 3 s here. */
static void test_gap_past_limit_holds_then_standby(void **state)
{
    (void)state;
    dp_node_t *n;
    uint64_t t = engaged(&n, 3000000u);
    const uint64_t t0 = t;
    const uint32_t held0 = n->n_nav_stale_ticks;
    uint64_t t_hold = 0u, t_standby = 0u;
    int texted = 0;
    for (unsigned k = 1; k <= 80 && t_standby == 0u; ++k) {
        t += DT_US;
        nav_in(n, 0, 1, t);
        ts_fb_all(n, (uint8_t)(10 + k), NULL, NULL, t);
        (void)dp_node_tick(n, t);
        texted |= statustext_seen(n, "nav timeout: standby");
        if (t_hold == 0u && n->n_nav_stale_ticks > held0) {
            t_hold = t;
            assert_true(n->alarms & DP_NODE_ALARM_NAV_STALE);
            assert_true(n->alarms & DP_NODE_ALARM_EST_STALE);
        }
        if (n->mode == DP_NODE_MODE_STANDBY) {
            t_standby = t;
        }
    }
    /* nav age counts from the older of the two sources: the last fix at t0 */
    assert_true(t_hold > t0 + 3000000u + 300000u && t_hold <= t0 + 3000000u + 300000u + DT_US);
    assert_true(t_standby > t0 + 3000000u + 2000000u && t_standby <= t0 + 3000000u + 2000000u + DT_US);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_TIMEOUT);
    assert_true(texted);
    /* fresh nav in STANDBY clears both */
    t += DT_US;
    nav_in(n, 1, 1, t);
    (void)dp_node_tick(n, t);
    assert_false(n->alarms & (DP_NODE_ALARM_EST_STALE | DP_NODE_ALARM_NAV_TIMEOUT));
    assert_int_equal(n->mode, DP_NODE_MODE_STANDBY);
}

/* est_max_us = 0: no bridging, the MEASURED chain (hold at 0.3 s, STANDBY at 2 s after the last fix). */
static void test_no_bridge_is_the_measured_chain(void **state)
{
    (void)state;
    dp_node_t *n;
    uint64_t t = engaged(&n, 0u);
    const uint64_t t0 = t;
    uint64_t t_standby = 0u;
    for (unsigned k = 1; k <= 40 && t_standby == 0u; ++k) {
        t += DT_US;
        nav_in(n, 0, 1, t);
        ts_fb_all(n, (uint8_t)(10 + k), NULL, NULL, t);
        (void)dp_node_tick(n, t);
        if (n->mode == DP_NODE_MODE_STANDBY) {
            t_standby = t;
        }
    }
    assert_true(t_standby > t0 + 2000000u && t_standby <= t0 + 2000000u + DT_US);
}

/* Engage in WAVE_FILTER: a fix up to stale_pos_s (2 s) old is enough (a 1 Hz GNSS is older than nav_stale_us most
 * of the time); an older one is refused. */
static void test_engage_with_a_1hz_fix(void **state)
{
    (void)state;
    dp_node_cfg_t cfg;
    uint64_t t = 1000u;
    dp_node_default_cfg(&cfg);
    cfg.ctrl.nav.mode = DP_NAV_MODE_WAVE_FILTER;
    assert_int_equal(dp_node_init(&g_node, &cfg, t), DP_OK);
    dp_node_t *n = &g_node;
    for (unsigned k = 0; k < 9; ++k) {
        t += DT_US;
        nav_in(n, k == 0u, 1, t); /* the only fix at the first tick */
        ts_fb_all(n, (uint8_t)k, NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
    }
    assert_int_equal(dp_node_engage_check(n, t), DP_NODE_ENGAGE_OK); /* fix 0.8 s old */
    for (unsigned k = 9; k < 30; ++k) {
        t += DT_US;
        nav_in(n, 0, 1, t);
        ts_fb_all(n, (uint8_t)k, NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
    }
    assert_int_equal(dp_node_engage_check(n, t), DP_NODE_ENGAGE_NO_NAV); /* 2.9 s old */
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_ERR_STATE);
    t += DT_US;
    nav_in(n, 1, 1, t);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    assert_int_equal(n->ctrl.nav.n_accepted[DP_NAV_POS], 1u); /* initialised from the latest fix */
}

/* A 50 m GNSS jump for 10 s: the node's jump gate refuses every jumped fix (NAV_JUMP) and none reaches the
 * estimator, which the node's dead reckoning does not stand in for either (no NAV_DR): the estimator predicts,
 * EST_STALE at its stale_pos_s, AUTO throughout; the fixes back on station re-acquire and both alarms clear. */
static void test_jumped_fixes_are_refused_and_not_reckoned(void **state)
{
    (void)state;
    dp_node_t *n;
    uint64_t t = engaged(&n, 30000000u);
    const uint32_t pos0 = n->ctrl.nav.n_accepted[DP_NAV_POS];
    const uint32_t gate0 = n->ctrl.nav.n_rejected[DP_NAV_POS];
    const uint32_t rej0 = n->n_nav_rejected;
    const uint32_t held0 = n->n_nav_stale_ticks;
    uint64_t t_stale = 0u;
    int jump_text = 0;
    for (unsigned k = 1; k <= 100; ++k) {
        t += DT_US;
        if ((k % 10u) == 0u) {
            fix_at(n, 4500, t);
        }
        nav_in(n, 0, 1, t);
        ts_fb_all(n, (uint8_t)(10 + k), NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
        assert_int_equal(n->ctrl_status, DP_OK);
        assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
        assert_false(n->alarms & DP_NODE_ALARM_NAV_DR);
        if (k >= 10u) {
            assert_true(n->alarms & DP_NODE_ALARM_NAV_JUMP);
        }
        if ((n->alarms & DP_NODE_ALARM_EST_STALE) && t_stale == 0u) {
            t_stale = t;
        }
        jump_text |= statustext_seen(n, "nav jump rejected");
    }
    assert_true(jump_text);
    assert_int_equal(n->n_nav_rejected - rej0, 10u);
    assert_int_equal(n->ctrl.nav.n_accepted[DP_NAV_POS], pos0);      /* not one reckoned sample handed over */
    assert_int_equal(n->ctrl.nav.n_rejected[DP_NAV_POS], gate0);     /* nor a jumped one */
    assert_true(t_stale > 0u && t_stale <= t - 7u * 1000000u);       /* 2 s after the last good fix */
    assert_int_equal(n->n_nav_stale_ticks, held0);
    for (unsigned k = 1; k <= 50; ++k) { /* on station again at 1 Hz */
        t += DT_US;
        if ((k % 10u) == 0u) {
            fix_at(n, 0, t);
        }
        nav_in(n, 0, 1, t);
        ts_fb_all(n, (uint8_t)(k + 3u), NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
    }
    assert_false(n->alarms & (DP_NODE_ALARM_NAV_JUMP | DP_NODE_ALARM_EST_STALE | DP_NODE_ALARM_NAV_DR));
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
}

/* The operator's path (MAVLink parameters, docs/node.md): a node built MEASURED is switched to the wave filter in
 * STANDBY (EST_MODE, cold), given the sea's peak frequency (EST_W0 below EST_WC, else refused and kept), engaged
 * on a 1 Hz fix, and retuned in AUTO (EST_K4, hot: the gain re-derived, the estimate kept); EST_MODE is refused
 * in AUTO and EST_MAX_MS sets the bridge. */
static void test_the_estimator_is_switched_on_and_tuned_by_parameters(void **state)
{
    (void)state;
    dp_node_cfg_t cfg;
    uint64_t t = 1000u;
    float v = 0.0f;
    dp_node_default_cfg(&cfg);
    assert_int_equal(cfg.ctrl.nav.mode, DP_NAV_MODE_MEASURED);
    assert_int_equal(dp_node_init(&g_node, &cfg, t), DP_OK);
    dp_node_t *n = &g_node;
    assert_int_equal(dp_node_param_set(n, "EST_MODE", 1.0f), DP_OK);
    assert_int_equal(n->ctrl.nav.mode, DP_NAV_MODE_WAVE_FILTER);
    /* w0 must stay below w_c (dp_nav_check): refused, the old value kept */
    assert_int_equal(dp_node_param_get(n, "EST_WC_X", &v, NULL), DP_OK);
    const float wc0 = v;
    assert_int_not_equal(dp_node_param_set(n, "EST_W0_X", wc0 + 0.05f), DP_OK);
    assert_int_equal(dp_node_param_get(n, "EST_W0_X", &v, NULL), DP_OK);
    assert_float_equal(v, 0.7, 1e-6);
    /* a w_c the 0.5 s injection step cannot take (dp_nav_check's Jury test) is refused too */
    assert_int_not_equal(dp_node_param_set(n, "EST_WC_X", 0.85f), DP_OK);
    assert_float_equal(n->cfg.ctrl.nav.omega_c_rad_s[0], wc0, 1e-6);
    /* a shorter sea: T1 6.7 s, w0 = 4.85 / T1 */
    assert_int_equal(dp_node_param_set(n, "EST_W0_X", 0.72f), DP_OK);
    assert_float_equal(n->cfg.ctrl.nav.omega0_rad_s[0], 0.72, 1e-6);
    /* bad values: NaN, infinity, out of the table's range, a fraction for an integer: refused, nothing changed */
    const double w0_before = n->cfg.ctrl.nav.omega0_rad_s[1];
    assert_int_not_equal(dp_node_param_set(n, "EST_W0_Y", NAN), DP_OK);
    assert_int_not_equal(dp_node_param_set(n, "EST_W0_Y", INFINITY), DP_OK);
    assert_int_not_equal(dp_node_param_set(n, "EST_W0_Y", 5.0f), DP_OK);
    assert_int_not_equal(dp_node_param_set(n, "EST_REACQ_N", 2.5f), DP_OK);
    assert_int_not_equal(dp_node_param_set(n, "EST_EXPL", 8.0f), DP_OK);
    assert_float_equal(n->cfg.ctrl.nav.omega0_rad_s[1], w0_before, 0.0);
    assert_int_equal(n->cfg.ctrl.nav.reacq_n, 3u);
    assert_int_equal(n->cfg.ctrl.nav.explicit_gains, 0u);
    assert_int_equal(dp_node_param_set(n, "EST_MAX_MS", 3000.0f), DP_OK);
    assert_int_equal(n->cfg.est_max_us, 3000000u);
    assert_int_not_equal(dp_node_param_set(n, "EST_MAX_MS", 700000.0f), DP_OK);
    assert_int_equal(n->cfg.est_max_us, 3000000u);
    for (unsigned k = 0; k < 10; ++k) { /* a 1 Hz fix and a 10 Hz heading */
        t += DT_US;
        nav_in(n, k == 0u, 1, t);
        ts_fb_all(n, (uint8_t)k, NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
    }
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    const uint32_t pos0 = n->ctrl.nav.n_accepted[DP_NAV_POS];
    for (unsigned k = 1; k <= 20; ++k) {
        t += DT_US;
        nav_in(n, (k % 10u) == 0u, 1, t);
        ts_fb_all(n, (uint8_t)(10 + k), NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
        assert_int_equal(n->ctrl_status, DP_OK);
    }
    assert_int_equal(n->ctrl.nav.n_accepted[DP_NAV_POS] - pos0, 2u); /* the estimator runs: one per fix */
    assert_int_equal(dp_node_param_set(n, "EST_MODE", 0.0f), DP_ERR_STATE);
    assert_int_equal(n->ctrl.nav.mode, DP_NAV_MODE_WAVE_FILTER);
    const double k4_0 = n->ctrl.nav.K4[2];
    const dp_nav_est_t est0 = n->ctrl.nav.est;
    assert_int_equal(dp_node_param_set(n, "EST_K4_N", 0.3f), DP_OK);
    assert_float_equal(n->ctrl.nav.K4[2], 3.0 * k4_0, 1e-6 * k4_0); /* default 0.1 -> 0.3 per unit mass */
    assert_memory_equal(&n->ctrl.nav.est, &est0, sizeof(est0));
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
}

/* Sample ages (dp_ctrl_in_t.pos_lag_s / hdg_lag_s): the time a sample waited in the node since it arrived plus
 * its sensor's latency (EST_LAG_POS_MS / EST_LAG_HDG_MS); the estimator keeps the age of the last one it took. */
static void test_sample_lags_are_the_wait_plus_the_sensor_latency(void **state)
{
    (void)state;
    dp_node_t *n;
    uint64_t t = engaged(&n, 30000000u);
    assert_int_equal(dp_node_param_set(n, "EST_LAG_POS_MS", 200.0f), DP_OK);
    assert_int_equal(dp_node_param_set(n, "EST_LAG_HDG_MS", 20.0f), DP_OK);
    assert_int_not_equal(dp_node_param_set(n, "EST_LAG_POS_MS", 10001.0f), DP_OK);
    assert_int_equal(n->cfg.pos_lag_us, 200000u);
    for (unsigned k = 1; k < 10; ++k) {              /* 1 Hz GNSS: the next fix a second after the engage's */
        t += DT_US;
        nav_in(n, 0, 1, t);
        ts_fb_all(n, (uint8_t)k, NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK);
    }
    const uint32_t acc0 = n->ctrl.nav.n_accepted[DP_NAV_POS];
    t += DT_US;
    nav_in(n, 1, 0, t - 50000u);                     /* the fix arrived 50 ms before the tick */
    nav_in(n, 0, 1, t);                              /* the heading at the tick */
    ts_fb_all(n, 10u, NULL, NULL, t);
    assert_int_equal(dp_node_tick(n, t), DP_OK);
    assert_int_equal(n->ctrl_status, DP_OK);
    assert_int_equal(n->ctrl.nav.n_accepted[DP_NAV_POS], acc0 + 1u);
    assert_float_equal(n->ctrl.nav.lag_s[DP_NAV_POS], 0.25, 1e-6);
    assert_float_equal(n->ctrl.nav.lag_s[DP_NAV_HDG], 0.02, 1e-6);
    /* a fix claiming to be older than the last one taken (a latency raised past the gap) is out of order: the
     * core refuses that step's samples (counted), the estimate is kept and predicts on */
    assert_int_equal(dp_node_param_set(n, "EST_LAG_POS_MS", 900.0f), DP_OK);
    const uint32_t acc1 = n->ctrl.nav.n_accepted[DP_NAV_POS];
    t += DT_US;
    nav_in(n, 1, 1, t);                              /* 0.1 s after the last fix, measured 0.65 s before it */
    ts_fb_all(n, 11u, NULL, NULL, t);
    (void)dp_node_tick(n, t);
    assert_int_equal(n->ctrl.nav.n_accepted[DP_NAV_POS], acc1);
    assert_true(isfinite(n->out.eta_hat[0]) && isfinite(n->out.eta_hat[1]));
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_est_max_range_checked),
        cmocka_unit_test(test_fresh_samples_flagged_once),
        cmocka_unit_test(test_gnss_gap_alarm_and_bridge),
        cmocka_unit_test(test_gap_past_limit_holds_then_standby),
        cmocka_unit_test(test_no_bridge_is_the_measured_chain),
        cmocka_unit_test(test_engage_with_a_1hz_fix),
        cmocka_unit_test(test_jumped_fixes_are_refused_and_not_reckoned),
        cmocka_unit_test(test_the_estimator_is_switched_on_and_tuned_by_parameters),
        cmocka_unit_test(test_sample_lags_are_the_wait_plus_the_sensor_latency),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
