/* Black-box tests of the DP node through dp_node.h only: frames and MAVLink bytes in, frames and bytes out.
 * Frames are built and decoded by hand from docs/node.md (node_support.c), not with the generated codec. */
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

static dp_node_t *fresh(void)
{
    dp_node_cfg_t cfg;
    dp_node_default_cfg(&cfg);
    assert_int_equal(dp_node_init(&g_node, &cfg, 1000u), DP_OK);
    return &g_node;
}

/* Bring the node to a state with nav and all thrusters available; returns the time reached. */
static uint64_t warm_up(dp_node_t *n, uint64_t t)
{
    for (unsigned k = 0; k < 8; ++k) {
        t += DT_US;
        ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
        ts_fb_all(n, (uint8_t)k, NULL, NULL, t);
        assert_int_equal(dp_node_tick(n, t), DP_OK); /* STANDBY: the controller does not run */
    }
    ts_drain(n);
    return t;
}

static void test_crc_check_value(void **state)
{
    (void)state;
    /* CRC-8/SAE-J1850 check value: "123456789" -> 0x4B. The id supplies "12" (little-endian), data[1..7] the rest. */
    uint8_t d[8] = {0, '3', '4', '5', '6', '7', '8', '9'};
    assert_int_equal(dp_node_crc8(0x3231u, d), 0x4B);
    const uint8_t s[] = "123456789";
    assert_int_equal(ts_crc8(s, 9), 0x4B);
}

static void test_init_refuses_bad_cfg(void **state)
{
    (void)state;
    dp_node_cfg_t cfg;
    dp_node_default_cfg(&cfg);
    cfg.sign_require = 1; /* no key */
    assert_int_equal(dp_node_init(&g_node, &cfg, 0), DP_ERR_INVAL);
    assert_int_equal(dp_node_tick(&g_node, 1), DP_ERR_STATE);
    dp_node_default_cfg(&cfg);
    cfg.nav_stale_us = cfg.nav_timeout_us + 1u;
    assert_int_equal(dp_node_init(&g_node, &cfg, 0), DP_ERR_INVAL);
    dp_node_default_cfg(&cfg);
    cfg.ctrl.alloc.n_thr = 0;
    assert_int_equal(dp_node_init(&g_node, &cfg, 0), DP_ERR_INVAL);
    dp_node_default_cfg(&cfg);
    cfg.ctrl.law.K1[0] = -1.0f; /* refused by the core */
    assert_true(dp_node_init(&g_node, &cfg, 0) != DP_OK);
    assert_int_equal(dp_node_init(NULL, &cfg, 0), DP_ERR_INVAL);
}

static void test_feedback_checks(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint8_t d[8];
    uint64_t t = 10000u;
    ts_fb_frame(d, 1, 5, 1, 0, 0, 1, 20000.0, 0.5, 100.0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_OK);
    assert_int_equal(n->thr[1].n_fb_ok, 1);
    assert_float_equal(n->thr[1].f_fb_N, 20000.0, 2.5);
    assert_float_equal(n->thr[1].alpha_fb_rad, 0.5, 1e-4);
    assert_float_equal(n->thr[1].rpm_fb, 100.0, 0.05);
    /* corrupted: one bit flipped in the thrust */
    ts_fb_frame(d, 1, 6, 1, 0, 0, 1, 30000.0, 0.5, 0.0);
    d[3] ^= 0x04;
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_ERR_CRC);
    assert_int_equal(n->thr[1].n_fb_crc, 1);
    assert_float_equal(n->thr[1].f_fb_N, 20000.0, 2.5); /* unchanged */
    /* a valid frame sent on another thruster's id fails the CRC (the id is part of it) */
    ts_fb_frame(d, 2, 6, 1, 0, 0, 1, 30000.0, 0.5, 0.0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_ERR_CRC);
    /* repeated counter (stale) */
    ts_fb_frame(d, 1, 5, 1, 0, 0, 1, 30000.0, 0.5, 0.0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_ERR_SEQ);
    assert_float_equal(n->thr[1].f_fb_N, 20000.0, 2.5);
    /* 2 lost frames: accepted (cnt_max_delta 3) */
    ts_fb_frame(d, 1, 8, 1, 0, 0, 1, 30000.0, 0.5, 0.0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_OK);
    /* jump of 5: refused, resynchronised, the next in sequence accepted */
    ts_fb_frame(d, 1, 13, 1, 0, 0, 1, 31000.0, 0.5, 0.0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_ERR_SEQ);
    ts_fb_frame(d, 1, 14, 1, 0, 0, 1, 32000.0, 0.5, 0.0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_OK);
    assert_float_equal(n->thr[1].f_fb_N, 32000.0, 2.5);
    /* counter wraps 15 -> 0 */
    ts_fb_frame(d, 1, 15, 1, 0, 0, 1, 0, 0, 0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_OK);
    ts_fb_frame(d, 1, 0, 1, 0, 0, 1, 0, 0, 0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_OK);
    assert_int_equal(n->thr[1].n_fb_seq, 2);
    /* wrong length, bad args, azimuth outside the DBC range, unknown id, time backwards */
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 7, t), DP_ERR_INVAL);
    assert_int_equal(dp_node_rx_can(n, 0x121, NULL, 8, t), DP_ERR_INVAL);
    assert_int_equal(dp_node_rx_can(n, 0x800, d, 8, t), DP_ERR_INVAL);
    ts_fb_frame(d, 1, 1, 1, 0, 0, 1, 0, 3.2, 0);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t), DP_ERR_RANGE);
    assert_int_equal(n->thr[1].n_fb_range, 1);
    assert_int_equal(dp_node_rx_can(n, 0x7FF, d, 8, t), DP_OK);
    assert_int_equal(dp_node_rx_can(n, 0x124, d, 8, t), DP_OK); /* thruster 5 is not configured (n_thr 4) */
    assert_int_equal(n->n_can_ignored, 2);
    assert_int_equal(dp_node_rx_can(n, 0x121, d, 8, t - 1), DP_ERR_INVAL);
    assert_int_equal(n->n_time_backwards, 1);
}

/*
 * Duplicated frames (a bus or gateway that repeats a frame) and one wild counter: an exact repeat of the last
 * accepted frame is dropped without breaking the good-frame run; one out-of-sequence frame does not move the
 * counter reference (only two agreeing frames do); a frame with len > 8 is counted.
 */
static void test_feedback_duplicates_and_resync(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint8_t d[8];
    uint8_t big[12];
    uint64_t t = 10000u;
    for (uint8_t c = 0; c < 4; ++c) {
        ts_fb_frame(d, 2, c, 1, 0, 0, 1, 1000.0 * c, 0.1, 50.0);
        assert_int_equal(dp_node_rx_can(n, 0x122, d, 8, t), DP_OK);
        /* every frame arrives twice */
        assert_int_equal(dp_node_rx_can(n, 0x122, d, 8, t), DP_ERR_SEQ);
    }
    assert_int_equal(n->thr[2].n_fb_ok, 4);
    assert_int_equal(n->thr[2].n_fb_dup, 4);
    assert_int_equal(n->thr[2].n_fb_seq, 0);
    assert_int_equal(n->thr[2].good_run, 4); /* the duplicates did not reset the run */
    /* one wild counter (3 -> 12): refused; the reference stays at 3, so 4 is accepted */
    ts_fb_frame(d, 2, 12, 1, 0, 0, 1, 0.0, 0.1, 50.0);
    assert_int_equal(dp_node_rx_can(n, 0x122, d, 8, t), DP_ERR_SEQ);
    assert_int_equal(n->thr[2].last_counter, 3);
    ts_fb_frame(d, 2, 4, 1, 0, 0, 1, 4000.0, 0.1, 50.0);
    assert_int_equal(dp_node_rx_can(n, 0x122, d, 8, t), DP_OK);
    assert_int_equal(n->thr[2].last_counter, 4);
    /* a sender that really restarted: two agreeing frames (9, 10) resynchronise, the first is refused */
    ts_fb_frame(d, 2, 9, 1, 0, 0, 1, 900.0, 0.1, 50.0);
    assert_int_equal(dp_node_rx_can(n, 0x122, d, 8, t), DP_ERR_SEQ);
    ts_fb_frame(d, 2, 10, 1, 0, 0, 1, 1000.0, 0.1, 50.0);
    assert_int_equal(dp_node_rx_can(n, 0x122, d, 8, t), DP_OK);
    assert_int_equal(n->thr[2].last_counter, 10);
    assert_float_equal(n->thr[2].f_fb_N, 1000.0, 2.5);
    assert_int_equal(n->thr[2].n_fb_seq, 2);
    /* len > 8: refused and counted, per node and per thruster for a feedback id; other state unchanged */
    memset(big, 0, sizeof(big));
    memcpy(big, d, 8);
    const uint32_t ok_before = n->thr[2].n_fb_ok;
    assert_int_equal(dp_node_rx_can(n, 0x122, big, 12, t), DP_ERR_INVAL);
    assert_int_equal(dp_node_rx_can(n, 0x300, big, 9, t), DP_ERR_INVAL);
    assert_int_equal(n->n_can_bad_len, 2);
    assert_int_equal(n->thr[2].n_fb_len, 1);
    assert_int_equal(n->thr[2].n_fb_ok, ok_before);
    assert_int_equal(n->thr[2].last_counter, 10);
}

static void test_availability_fault_timeout(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint8_t d[8];
    uint64_t t = 1000u;
    /* fb_recover_n = 5 good frames before a thruster is used */
    for (uint8_t k = 0; k < 5; ++k) {
        t += DT_US;
        ts_fb_all(n, k, NULL, NULL, t);
        assert_int_equal(n->avail_mask, k < 4 ? 0u : 0xFu);
        dp_node_tick(n, t);
    }
    assert_int_equal(n->avail_mask, 0xF);
    /* fault bit on thruster 3: unavailable at once, on receipt */
    ts_fb_frame(d, 2, 5, 1, 1, 0, 0, 0, 0, 0);
    assert_int_equal(dp_node_rx_can(n, 0x122, d, 8, t), DP_OK);
    assert_int_equal(n->avail_mask, 0xB);
    assert_int_equal(n->thr[2].reason, DP_NODE_THR_FAULT);
    /* local control on thruster 4 */
    ts_fb_frame(d, 3, 5, 1, 0, 1, 0, 0, 0, 0);
    assert_int_equal(dp_node_rx_can(n, 0x123, d, 8, t), DP_OK);
    assert_int_equal(n->avail_mask, 0x3);
    assert_int_equal(n->thr[3].reason, DP_NODE_THR_LOCAL);
    /* thruster 1 stops answering: unavailable once its feedback is older than fb_timeout (300 ms) */
    for (int k = 0; k < 3; ++k) {
        t += DT_US;
        ts_fb_frame(d, 1, (uint8_t)(6 + k), 1, 0, 0, 1, 0, 0, 0);
        dp_node_rx_can(n, 0x121, d, 8, t);
        dp_node_tick(n, t);
        assert_true(n->avail_mask & 1u);
    }
    t += DT_US;
    dp_node_tick(n, t);
    assert_int_equal(n->avail_mask, 0x2);
    assert_int_equal(n->thr[0].reason, DP_NODE_THR_TIMEOUT);
    assert_int_equal(n->thr[0].n_timeouts, 1);
    assert_true(n->alarms & DP_NODE_ALARM_THR_LOST);
    /* the fault clears: 5 good frames before it is used again */
    for (uint8_t k = 0; k < 5; ++k) {
        ts_fb_frame(d, 2, (uint8_t)(6 + k), 1, 0, 0, 1, 0, 0, 0);
        dp_node_rx_can(n, 0x122, d, 8, t);
        assert_int_equal((n->avail_mask >> 2) & 1u, k < 4 ? 0u : 1u);
    }
}

static void test_engage_hold_dropout(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint64_t t = 1000u;
    dp_can_frame_t fr[DP_NODE_CAN_TXQ_LEN];
    /* this test's drives answer with thrust = command at once and azimuth 0: not drives the thruster monitor
     * accepts (tests/node/test_mon.c tests it with the SIL's drive model) */
    assert_int_equal(dp_node_param_set(n, "MON_THR_EN", 0.0f), DP_OK);
    /* no nav, no thrusters: refused */
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_ERR_STATE);
    t = warm_up(n, t);
    assert_int_equal(n->avail_mask, 0xF);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    /* bumpless: the setpoint is where we are */
    assert_float_equal(n->sp[0], 0.0, 1e-6);
    assert_float_equal(n->sp[2], 0.3, 1e-6);
    /* move the setpoint 20 m north, vessel 0.5 m off in east: the controller must push */
    assert_int_equal(dp_node_set_setpoint(n, 20.0f, 0.0f, 0.3f), DP_OK);
    assert_int_equal(dp_node_set_setpoint(n, 500.0f, 0.0f, 0.3f), DP_ERR_RANGE); /* > sp_max_dist */
    assert_int_equal(dp_node_set_setpoint(n, NAN, 0.0f, 0.3f), DP_ERR_NANINF);
    double f[4] = {0, 0, 0, 0};
    for (unsigned k = 0; k < 30; ++k) {
        t += DT_US;
        /* a live sensor: its last digit moves (identical samples while thrust acts are a frozen solution, which
         * the nav monitor rejects: tests/node/test_mon.c) */
        ts_nav(n, TS_LAT0 + (int32_t)(k & 1u), TS_LON0, 0, 0, 0.3 + 1e-4 * (double)(k & 1u), 0, t);
        ts_fb_all(n, (uint8_t)(8 + k), f, NULL, t);
        dp_status_t st = dp_node_tick(n, t);
        assert_int_equal(st, DP_OK);
        size_t m = dp_node_tx_can(n, fr, DP_NODE_CAN_TXQ_LEN);
        assert_int_equal(m, 5); /* 4 commands + node status */
        for (unsigned i = 0; i < 4; ++i) {
            uint8_t c;
            int en;
            double fc, ac;
            assert_int_equal(fr[i].id, 0x110 + i);
            assert_int_equal(ts_cmd_decode(&fr[i], &c, &en, &fc, &ac), 0);
            assert_int_equal(en, 1);
            assert_true(fc >= -2.5 && fc <= 65000.0 + 2.5);
            assert_float_equal(fc, n->thr[i].f_cmd_N, 2.5);
            f[i] = fc; /* the thruster does what it is told */
        }
        assert_int_equal(fr[4].id, 0x130);
        ts_drain(n);
    }
    /* the setpoint moved toward the target at sp_speed = 0.5 m/s: 30 ticks -> 1.5 m */
    assert_float_equal(n->sp[0], 1.5, 0.11);
    assert_true(n->out.tau_c[0] > 0.0f); /* pushing north */
    /* nav dropout: still used while no older than 300 ms, then stale -> commands held */
    double held[4];
    uint32_t stale0 = n->n_nav_stale_ticks;
    for (unsigned k = 0; k < 4; ++k) {
        t += DT_US;
        ts_fb_all(n, (uint8_t)(38 + k), f, NULL, t);
        dp_node_tick(n, t);
        ts_drain(n);
        assert_int_equal(n->n_nav_stale_ticks, stale0 + (k == 3 ? 1u : 0u));
    }
    for (unsigned i = 0; i < 4; ++i) {
        held[i] = n->thr[i].f_cmd_N;
    }
    for (unsigned k = 4; k < 19; ++k) {
        t += DT_US;
        ts_fb_all(n, (uint8_t)(38 + k), f, NULL, t);
        dp_node_tick(n, t);
        ts_drain(n);
    }
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    assert_true(n->n_nav_stale_ticks > stale0);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_STALE);
    for (unsigned i = 0; i < 4; ++i) {
        assert_float_equal(n->thr[i].f_cmd_N, held[i], 1e-3);
    }
    /* timeout after 2 s: standby, alarm, thrust ramps down at 10 kN/s */
    for (unsigned k = 0; k < 3; ++k) {
        t += DT_US;
        ts_fb_all(n, (uint8_t)(57 + k), f, NULL, t);
        dp_node_tick(n, t);
    }
    assert_int_equal(n->mode, DP_NODE_MODE_STANDBY);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_TIMEOUT);
    double fmax = 0;
    for (unsigned i = 0; i < 4; ++i) {
        fmax = fmax > n->thr[i].f_cmd_N ? fmax : n->thr[i].f_cmd_N;
    }
    for (unsigned k = 0; k < 80; ++k) {
        t += DT_US;
        ts_fb_all(n, (uint8_t)(60 + k), NULL, NULL, t);
        dp_node_tick(n, t);
    }
    ts_drain(n);
    t += DT_US;
    dp_node_tick(n, t);
    size_t m = dp_node_tx_can(n, fr, DP_NODE_CAN_TXQ_LEN);
    assert_int_equal(m, 5);
    for (unsigned i = 0; i < 4; ++i) {
        uint8_t c;
        int en;
        double fc, ac;
        assert_int_equal(ts_cmd_decode(&fr[i], &c, &en, &fc, &ac), 0);
        assert_int_equal(en, 0);
        assert_float_equal(fc, 0.0, 1e-9);
    }
    /* the nav timeout alarm stays latched in standby until fresh nav arrives; no automatic re-engage */
    assert_true(n->alarms & DP_NODE_ALARM_NAV_TIMEOUT);
    t += DT_US;
    ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
    dp_node_tick(n, t);
    assert_false(n->alarms & DP_NODE_ALARM_NAV_TIMEOUT);
    assert_int_equal(n->mode, DP_NODE_MODE_STANDBY);
}

static void test_thruster_lost_in_auto_excluded_at_once(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint64_t t = warm_up(n, 1000u);
    uint8_t d[8];
    /* the drives report f = 0 while pushed: a silent failure to the thruster monitor, off here (test_mon.c) */
    assert_int_equal(dp_node_param_set(n, "MON_THR_EN", 0.0f), DP_OK);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    assert_int_equal(dp_node_set_setpoint(n, 10.0f, 5.0f, 0.3f), DP_OK);
    for (unsigned k = 0; k < 20; ++k) {
        t += DT_US;
        ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
        ts_fb_all(n, (uint8_t)(8 + k), NULL, NULL, t);
        dp_node_tick(n, t);
        ts_drain(n);
    }
    assert_true(n->thr[1].f_cmd_N > 0.0f);
    /* thruster 2 faults: the very next step allocates nothing to it */
    t += DT_US;
    ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
    for (unsigned i = 0; i < 4; ++i) {
        ts_fb_frame(d, i, (uint8_t)(28), 1, i == 1, 0, 1, 0, 0, 0);
        dp_node_rx_can(n, 0x120 + i, d, 8, t);
    }
    dp_node_tick(n, t);
    assert_int_equal(n->avail_mask, 0xD);
    assert_float_equal(n->out.f_cmd_N[1], 0.0, 1e-9);
    assert_int_equal(n->thr[1].cmd_enable, 0);
    assert_true(n->alarms & DP_NODE_ALARM_THR_LOST);
    /* the STATUSTEXT says which and why */
    uint8_t buf[DP_NODE_MAV_TXBUF_LEN];
    size_t len = dp_node_tx_mavlink(n, buf, sizeof(buf));
    mavlink_message_t msg;
    mavlink_status_t st;
    memset(&st, 0, sizeof(st));
    int found = 0;
    for (size_t k = 0; k < len; ++k) {
        if (mavlink_parse_char(MAVLINK_COMM_0, buf[k], &msg, &st) && msg.msgid == MAVLINK_MSG_ID_STATUSTEXT) {
            char text[51] = {0};
            mavlink_msg_statustext_get_text(&msg, text);
            if (strcmp(text, "THR2 unavailable: fault") == 0) {
                found = 1;
            }
        }
    }
    assert_true(found);
}

/* The consequence alarm (DP_NODE_ALARM_CONSEQ): thresholds lowered so that the step's own load trips it; the
 * STATUSTEXT names the worst failure's thruster and its utilisation; STANDBY clears it. */
static void test_consequence_alarm(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint64_t t = warm_up(n, 1000u);
    int found = 0;
    assert_int_equal(dp_node_param_set(n, "CSQ_UTIL_OFF", 0.0f), DP_OK);
    assert_int_equal(dp_node_param_set(n, "CSQ_UTIL_ON", 0.001f), DP_OK);
    assert_int_equal(dp_node_param_set(n, "CSQ_TAU", 0.1f), DP_OK);
    assert_int_equal(dp_node_param_set(n, "CSQ_UTIL_ON", 20.0f), DP_ERR_RANGE);  /* out of the table's range */
    assert_int_equal(dp_node_param_set(n, "CSQ_UTIL_OFF", 0.5f), DP_ERR_INVAL);  /* above util_on: dp_conseq_check_cfg */
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    assert_int_equal(dp_node_set_setpoint(n, 10.0f, 5.0f, 0.3f), DP_OK);
    for (unsigned k = 0; k < 100 && !found; ++k) {
        uint8_t buf[DP_NODE_MAV_TXBUF_LEN];
        size_t len;
        mavlink_message_t msg;
        mavlink_status_t st;
        double f[4];
        double a[4];
        for (unsigned i = 0; i < 4; ++i) { /* the drives follow: the held-still hull is an environmental load */
            f[i] = (double)n->out.f_cmd_N[i];
            a[i] = (double)n->out.alpha_cmd_rad[i];
        }
        t += DT_US;
        ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
        ts_fb_all(n, (uint8_t)(8 + k), f, a, t);
        dp_node_tick(n, t);
        len = dp_node_tx_mavlink(n, buf, sizeof(buf));
        memset(&st, 0, sizeof(st));
        for (size_t j = 0; j < len; ++j) {
            if (mavlink_parse_char(MAVLINK_COMM_0, buf[j], &msg, &st) && msg.msgid == MAVLINK_MSG_ID_STATUSTEXT) {
                char text[51] = {0};
                mavlink_msg_statustext_get_text(&msg, text);
                if (strncmp(text, "consequence: loss of THR", 24) == 0) {
                    found = 1;
                    assert_true(text[24] >= '1' && text[24] <= '4');
                    assert_non_null(strstr(text, " -> "));
                    assert_non_null(strstr(text, " %"));
                }
            }
        }
        ts_drain(n);
    }
    assert_true(found);
    assert_true(n->alarms & DP_NODE_ALARM_CONSEQ);
    assert_true(n->out.conseq_worst < 4u);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_STANDBY, t), DP_OK);
    assert_false(n->alarms & DP_NODE_ALARM_CONSEQ);
}

static void test_params(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    float v;
    float lo, hi, def;
    uint16_t idx;
    char name[DP_NODE_PARAM_NAME_LEN + 1];
    uint8_t type;
    /* every name is unique, <= 16 chars, and its default is the configured value */
    for (uint16_t k = 0; k < dp_node_param_count(); ++k) {
        assert_int_equal(dp_node_param_info(k, name, &type), DP_OK);
        assert_true(strlen(name) >= 1 && strlen(name) <= 16);
        assert_int_equal(dp_node_param_get(n, name, &v, &idx), DP_OK);
        assert_int_equal(idx, k);
        assert_int_equal(dp_node_param_range(k, &lo, &hi, &def), DP_OK);
        assert_true(lo <= def && def <= hi);
        assert_float_equal(v, def, 0.0);
    }
    assert_int_equal(dp_node_param_get(n, "LAW_K1_X", &v, NULL), DP_OK);
    assert_float_equal(v, 0.055, 1e-6);
    /* out of the table's range, NaN, non-integral integer, unknown: refused, nothing changes */
    assert_int_equal(dp_node_param_set(n, "LAW_K1_X", 1000.0f), DP_ERR_RANGE);
    assert_int_equal(dp_node_param_set(n, "LAW_K1_X", NAN), DP_ERR_NANINF);
    assert_int_equal(dp_node_param_set(n, "FB_RECOVER_N", 2.5f), DP_ERR_RANGE);
    assert_int_equal(dp_node_param_set(n, "NO_SUCH_PARAM", 1.0f), DP_ERR_INVAL);
    /* in range for the table, refused by the core (K1 must be > 0; f_min must be below f_max) */
    assert_true(dp_node_param_set(n, "LAW_K1_X", 0.0f) != DP_OK);
    assert_true(dp_node_param_set(n, "THR1_FMIN", 70000.0f) != DP_OK);
    /* refused by the node: stale timeout longer than the nav timeout; signing without a key */
    assert_int_equal(dp_node_param_set(n, "NAV_STALE_MS", 5000.0f), DP_ERR_INVAL);
    assert_int_equal(dp_node_param_set(n, "SIGN_REQUIRE", 1.0f), DP_ERR_INVAL);
    assert_int_equal(n->n_param_set_rejected, 8);
    assert_int_equal(dp_node_param_get(n, "LAW_K1_X", &v, NULL), DP_OK);
    assert_float_equal(v, 0.055, 1e-6);
    /* accepted */
    assert_int_equal(dp_node_param_set(n, "LAW_K1_X", 0.06f), DP_OK);
    assert_float_equal(n->ctrl.law.cfg.K1[0], 0.06, 1e-6);
    assert_int_equal(dp_node_param_set(n, "NAV_TMO_MS", 3000.0f), DP_OK);
    assert_int_equal(n->cfg.nav_timeout_us, 3000000u);
    /* ADS K_chi is the one K_chi of eqs. 29 and 34 */
    assert_int_equal(dp_node_param_set(n, "ADS_KCHI_Y", 0.4f), DP_OK);
    assert_float_equal(n->ctrl.ads.cfg.K_chi[1], 0.4, 1e-6);
    /* the DP PID law kind (D-LAW-6): its kind, gains, feed-forward and integral clamp are parameters */
    assert_int_equal(dp_node_param_set(n, "PID_KP_X", 2.0e4f), DP_OK);
    assert_float_equal(n->ctrl.law.cfg.pid_Kp[0], 2.0e4, 1e-3);
    assert_int_equal(dp_node_param_set(n, "PID_KD_N", 9.0e7f), DP_OK);
    assert_float_equal(n->ctrl.law.cfg.pid_Kd[2], 9.0e7, 1.0);
    assert_int_equal(dp_node_param_set(n, "PID_KI_Y", 300.0f), DP_OK);
    assert_int_equal(dp_node_param_set(n, "LAW_INTMAX_X", 500.0f), DP_OK);
    assert_true(dp_node_param_set(n, "PID_FF", 1.5f) != DP_OK); /* outside [0, 1] */
    assert_true(dp_node_param_set(n, "PID_KI_X", -1.0f) != DP_OK);
    assert_int_equal(dp_node_param_set(n, "PID_FF", 0.5f), DP_OK);
    assert_int_equal(dp_node_param_set(n, "LAW_KIND", 3.0f), DP_OK); /* DP_LAW_PID */
    assert_int_equal((int)n->ctrl.law.cfg.kind, (int)DP_LAW_PID);
    assert_true(dp_node_param_set(n, "LAW_KIND", 4.0f) != DP_OK);
    assert_int_equal(dp_node_param_get(n, "PID_FF", &v, NULL), DP_OK);
    assert_float_equal(v, 0.5, 1e-6);
    assert_int_equal(dp_node_param_set(n, "LAW_KIND", 0.0f), DP_OK); /* back to FTC for the AUTO part below */
    /* in AUTO: structural parameters refused, gains hot without resetting states */
    uint64_t t = warm_up(n, 1000u);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    for (unsigned k = 0; k < 5; ++k) {
        t += DT_US;
        ts_nav(n, TS_LAT0 + 1000, TS_LON0, 0.1, 0, 0.3, 0, t);
        ts_fb_all(n, (uint8_t)(8 + k), NULL, NULL, t);
        dp_node_tick(n, t);
    }
    assert_int_equal(dp_node_param_set(n, "THR1_X", 20.0f), DP_ERR_STATE);
    assert_int_equal(dp_node_param_set(n, "LAW_KIND", 1.0f), DP_ERR_STATE);
    /* a refused write in AUTO restores the field (the core refuses f_min >= f_max) */
    assert_int_equal(dp_node_param_get(n, "THR1_FMIN", &v, NULL), DP_OK);
    assert_true(dp_node_param_set(n, "THR1_FMIN", 70000.0f) != DP_OK);
    {
        float v2;
        assert_int_equal(dp_node_param_get(n, "THR1_FMIN", &v2, NULL), DP_OK);
        assert_float_equal(v2, v, 0.0);
        assert_float_equal(n->ctrl.alloc.cfg.thr[0].f_min_N, v, 0.0);
    }
    dp_vec3_t xi;
    memcpy(xi, n->ctrl.obs.xi, sizeof(xi));
    assert_int_equal(dp_node_param_set(n, "LAW_K2_X", 0.04f), DP_OK);
    assert_float_equal(n->ctrl.law.cfg.K2[0], 0.04, 1e-6);
    assert_memory_equal(xi, n->ctrl.obs.xi, sizeof(xi));
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
}

static void test_geodesy(void **state)
{
    (void)state;
    /* Length of one degree (published WGS-84 values): latitude 110574.3 m at 0 deg, 111132.9 m at 45 deg,
     * 111412.3 m at 60 deg; longitude 111319.5 m at 0, 78847 m at 45, 55800 m at 60 deg. */
    const int32_t lat[3] = {0, 450000000, 600000000};
    const double dlat_m[3] = {110574.3, 111132.9, 111412.3};
    const double dlon_m[3] = {111319.5, 78846.8, 55800.0};
    for (int k = 0; k < 3; ++k) {
        dp_node_cfg_t cfg;
        dp_node_default_cfg(&cfg);
        cfg.datum_set = 1;
        cfg.datum_lat_e7 = lat[k];
        cfg.datum_lon_e7 = 100000000;
        assert_int_equal(dp_node_init(&g_node, &cfg, 0), DP_OK);
        /* 1 mdeg north and east: 1e4 units of 1e-7 deg */
        ts_nav(&g_node, lat[k] + 10000, 100000000 + 10000, 0, 0, 0, 0, 10);
        assert_float_equal(g_node.nav.x_m, dlat_m[k] * 1e-3, 2e-3);
        assert_float_equal(g_node.nav.y_m, dlon_m[k] * 1e-3, 2e-3);
        /* 1e-7 deg resolution survives float32 at 5 km from the datum */
        ts_nav(&g_node, lat[k] + 450000, 100000000, 0, 0, 0, 0, 20);
        double x0 = g_node.nav.x_m;
        ts_nav(&g_node, lat[k] + 450001, 100000000, 0, 0, 0, 0, 30);
        assert_float_equal(g_node.nav.x_m - x0, dlat_m[k] * 1e-7, 2e-3);
    }
    /* across the antimeridian */
    dp_node_cfg_t cfg;
    dp_node_default_cfg(&cfg);
    cfg.datum_set = 1;
    cfg.datum_lat_e7 = 0;
    cfg.datum_lon_e7 = 1799999000;
    assert_int_equal(dp_node_init(&g_node, &cfg, 0), DP_OK);
    ts_nav(&g_node, 0, -1799999000, 0, 0, 0, 0, 10);
    assert_float_equal(g_node.nav.y_m, 111319.5 * 2e-4, 2e-3);
    /* out of range and too far from the datum: rejected, counted */
    ts_nav(&g_node, 20000000, 1799999000, 0, 0, 0, 0, 20);
    assert_true(g_node.n_nav_rejected >= 1);
    assert_true(g_node.alarms & DP_NODE_ALARM_NAV_INVALID);
}

static void test_mavlink_garbage_and_commands(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint8_t junk[2000];
    uint32_t x = 12345u;
    for (size_t k = 0; k < sizeof(junk); ++k) {
        x = x * 1103515245u + 12345u;
        junk[k] = (uint8_t)(x >> 16);
    }
    assert_int_equal(dp_node_rx_mavlink(n, junk, sizeof(junk), 2000), DP_OK);
    assert_true(n->n_mav_parse_err + n->n_mav_crc > 0);
    assert_int_equal(dp_node_rx_mavlink(n, NULL, 5, 2000), DP_ERR_INVAL);
    /* a DO_SET_MODE to HOLD (custom mode 4: engage) without nav: TEMPORARILY_REJECTED */
    mavlink_message_t msg;
    mavlink_status_t st;
    uint8_t buf[300];
    memset(&st, 0, sizeof(st));
    ts_drain(n);
    mavlink_msg_command_long_pack_status(255, 190, &st, &msg, 1, 1, MAV_CMD_DO_SET_MODE, 0,
                                         MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 0, 0, 0, 0, 0);
    uint16_t len = mavlink_msg_to_send_buffer(buf, &msg);
    /* the parser may still be inside a garbage "packet" (up to 280 bytes): copies are swallowed until it resyncs */
    for (int k = 0; k < 8; ++k) {
        assert_int_equal(dp_node_rx_mavlink(n, buf, len, 3000), DP_OK);
    }
    uint8_t out[DP_NODE_MAV_TXBUF_LEN];
    size_t m = dp_node_tx_mavlink(n, out, sizeof(out));
    mavlink_status_t rs;
    memset(&rs, 0, sizeof(rs));
    int got = 0;
    for (size_t k = 0; k < m; ++k) {
        if (mavlink_parse_char(MAVLINK_COMM_1, out[k], &msg, &rs) && msg.msgid == MAVLINK_MSG_ID_COMMAND_ACK) {
            assert_int_equal(mavlink_msg_command_ack_get_command(&msg), MAV_CMD_DO_SET_MODE);
            assert_int_equal(mavlink_msg_command_ack_get_result(&msg), MAV_RESULT_TEMPORARILY_REJECTED);
            assert_int_equal(mavlink_msg_command_ack_get_target_system(&msg), 255);
            got++;
        }
    }
    assert_true(got >= 1);
    assert_true(n->n_cmd_rejected >= 1 && n->n_cmd_rejected <= 8);
    assert_int_equal((uint32_t)got, n->n_cmd_rejected);
}

static void test_tx_whole_packets(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint64_t t = warm_up(n, 1000u);
    (void)t;
    uint8_t b[300];
    /* ticks queued telemetry; a 280-byte buffer always takes at least one whole packet */
    for (int k = 0; k < 5; ++k) {
        t += DT_US;
        dp_node_tick(n, t);
    }
    size_t total = 0, m;
    /* a 5-byte buffer takes no packet while packets are queued (checked before the queue is drained) */
    assert_int_equal(dp_node_tx_mavlink(n, b, 5), 0);
    while ((m = dp_node_tx_mavlink(n, b, 280)) > 0) {
        assert_int_equal(b[0], 0xFD);
        total += m;
    }
    assert_true(total > 0);
    assert_int_equal(dp_node_tx_mavlink(n, b, 280), 0); /* drained */
}

/*
 * A hot allocator parameter written in AUTO re-derives the allocator's derived state exactly as a fresh init on the
 * same configuration does: B_ext^+ depends on l_ref (ALC_LREF) and the thrust part of the warm start on f_ref
 * (ALC_FREF). (Before dp_ctrl_retune, the node copied the module configuration and kept the stale B_ext^+.)
 */
static void test_hot_alloc_param_rederives(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    static dp_ctrl_t fresh_ctrl;
    uint64_t t = warm_up(n, 1000u);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    for (unsigned k = 0; k < 5; ++k) {
        t += DT_US;
        ts_nav(n, TS_LAT0 + 1000, TS_LON0, 0.1, 0, 0.3, 0, t);
        ts_fb_all(n, (uint8_t)(8 + k), NULL, NULL, t);
        dp_node_tick(n, t);
    }
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    const dp_real_t lref0 = n->ctrl.alloc.cfg.l_ref_m;
    assert_int_equal(dp_node_param_set(n, "ALC_LREF", (float)(lref0 * DP_R(2.0))), DP_OK);
    assert_int_equal(dp_node_param_set(n, "ALC_FREF", 50000.0f), DP_OK);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    assert_int_equal(dp_ctrl_init(&fresh_ctrl, &n->cfg.ctrl), DP_OK);
    assert_true(n->ctrl.alloc.cfg.l_ref_m > lref0);
    assert_memory_equal(&fresh_ctrl.alloc.cfg, &n->ctrl.alloc.cfg, sizeof(fresh_ctrl.alloc.cfg));
    assert_memory_equal(fresh_ctrl.alloc.bext_pinv, n->ctrl.alloc.bext_pinv, sizeof(fresh_ctrl.alloc.bext_pinv));
    for (uint8_t i = 0; i < n->ctrl.alloc.cfg.n_thr; ++i) {
        assert_true(n->ctrl.alloc.z_prev[i] == n->ctrl.alloc.f_prev_N[i] / n->ctrl.alloc.cfg.f_ref_N);
    }
    /* the running states were kept (bumpless) */
    assert_true(n->ctrl.n_steps >= 5u);
}

/* dp_node_stop: exactly one disabled zero-thrust command per thruster, azimuth held, next alive counters, whatever
 * was queued; STANDBY afterwards, and later ticks keep the thrusters stopped. */
static void test_stop(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint64_t t = 1000u;
    dp_can_frame_t fr[DP_NODE_CAN_TXQ_LEN];
    assert_int_equal(dp_node_param_set(n, "MON_THR_EN", 0.0f), DP_OK); /* fixed feedback: see above */
    double f[4] = {20000.0, 20000.0, 20000.0, 20000.0};
    double az[4] = {0.5, -0.5, 1.0, -1.0};
    uint8_t next_cnt[4];
    double alpha[4];
    assert_int_equal(dp_node_stop(NULL), DP_ERR_INVAL);
    t = warm_up(n, t);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, t), DP_OK);
    assert_int_equal(dp_node_set_setpoint(n, 20.0f, 0.0f, 0.3f), DP_OK);
    for (unsigned k = 0; k < 10; ++k) {
        t += DT_US;
        ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
        ts_fb_all(n, (uint8_t)(8 + k), f, az, t);
        (void)dp_node_tick(n, t); /* not drained: the stop must still fit */
    }
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    for (unsigned i = 0; i < 4; ++i) {
        next_cnt[i] = n->thr[i].cmd_counter;
        alpha[i] = n->thr[i].alpha_cmd_rad;
    }
    assert_true(n->thr[0].cmd_enable);
    assert_int_equal(dp_node_stop(n), DP_OK);
    assert_int_equal(n->mode, DP_NODE_MODE_STANDBY);
    size_t m = dp_node_tx_can(n, fr, DP_NODE_CAN_TXQ_LEN);
    assert_int_equal(m, 4);
    for (unsigned i = 0; i < 4; ++i) {
        uint8_t c;
        int en;
        double fc, ac;
        assert_int_equal(fr[i].id, 0x110 + i);
        assert_int_equal(fr[i].len, 8);
        assert_int_equal(ts_cmd_decode(&fr[i], &c, &en, &fc, &ac), 0);
        assert_int_equal(en, 0);
        assert_float_equal(fc, 0.0, 0.0);
        assert_float_equal(ac, alpha[i], 1e-4);
        assert_int_equal(c, next_cnt[i]);
    }
    /* the next tick (STANDBY, no ramp left): still disabled and zero, counters continue */
    t += DT_US;
    ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
    assert_int_equal(dp_node_tick(n, t), DP_OK);
    m = dp_node_tx_can(n, fr, DP_NODE_CAN_TXQ_LEN);
    assert_int_equal(m, 5);
    for (unsigned i = 0; i < 4; ++i) {
        uint8_t c;
        int en;
        double fc, ac;
        assert_int_equal(ts_cmd_decode(&fr[i], &c, &en, &fc, &ac), 0);
        assert_int_equal(en, 0);
        assert_float_equal(fc, 0.0, 0.0);
        assert_int_equal(c, (next_cnt[i] + 1u) & 0x0Fu);
    }
    /* an uninitialised node queues nothing */
    dp_node_cfg_t cfg;
    dp_node_default_cfg(&cfg);
    cfg.ctrl.alloc.n_thr = 0u;
    assert_int_not_equal(dp_node_init(n, &cfg, 0u), DP_OK);
    assert_int_equal(dp_node_stop(n), DP_ERR_STATE);
    assert_int_equal(n->can_count, 0); /* the refused stop queued nothing (tx_can alone could not tell) */
    /* and an uninitialised node hands out nothing even with a frame in its queue */
    n->can_count = 1u;
    assert_int_equal(dp_node_tx_can(n, fr, DP_NODE_CAN_TXQ_LEN), 0);
    n->can_count = 0u;
}

/* nav.u_m_s, v_m_s: the NED velocity rotated into the body frame by the latest heading (eq. 1), refreshed by
 * either message; reference written out with cos/sin in double. */
static void test_nav_body_speed(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    const double vn = 1.2, ve = -0.7;
    ts_nav(n, TS_LAT0, TS_LON0, vn, ve, 0.9, 0.01, 2000u);
    assert_float_equal(n->nav.u_m_s, cos(0.9) * vn + sin(0.9) * ve, 1e-5);
    assert_float_equal(n->nav.v_m_s, -sin(0.9) * vn + cos(0.9) * ve, 1e-5);
    ts_nav(n, TS_LAT0, TS_LON0, vn, ve, -2.5, 0.01, 3000u);
    assert_float_equal(n->nav.u_m_s, cos(-2.5) * vn + sin(-2.5) * ve, 1e-5);
    assert_float_equal(n->nav.v_m_s, -sin(-2.5) * vn + cos(-2.5) * ve, 1e-5);
}

/* Lowering ALC_N_THR leaves no availability bit for a thruster the allocator no longer has. */
static void test_n_thr_lowered(void **state)
{
    (void)state;
    dp_node_t *n = fresh();
    uint64_t t = warm_up(n, 1000u);
    assert_int_equal(n->avail_mask, 0xF);
    assert_int_equal(dp_node_param_set(n, "ALC_N_THR", 3.0f), DP_OK);
    t += DT_US;
    ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, t);
    ts_fb_all(n, 8u, NULL, NULL, t);
    assert_int_equal(dp_node_tick(n, t), DP_OK);
    assert_int_equal(n->avail_mask, 0x7);
    assert_false(n->alarms & DP_NODE_ALARM_THR_LOST);
}

/* A clock that starts at 0: feedback received at t = 0 is fresh at t = 0, not timed out. */
static void test_feedback_at_time_zero(void **state)
{
    (void)state;
    dp_node_cfg_t cfg;
    uint8_t d[8];
    dp_node_default_cfg(&cfg);
    assert_int_equal(dp_node_init(&g_node, &cfg, 0u), DP_OK);
    ts_fb_frame(d, 0, 0, 1, 0, 0, 1, 0, 0, 0);
    assert_int_equal(dp_node_rx_can(&g_node, 0x120, d, 8, 0u), DP_OK);
    assert_int_equal(dp_node_tick(&g_node, 0u), DP_OK);
    assert_int_equal(g_node.thr[0].reason, DP_NODE_THR_RECOVERING);
    assert_int_equal(g_node.thr[0].n_timeouts, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc_check_value),
        cmocka_unit_test(test_init_refuses_bad_cfg),
        cmocka_unit_test(test_feedback_checks),
        cmocka_unit_test(test_feedback_duplicates_and_resync),
        cmocka_unit_test(test_availability_fault_timeout),
        cmocka_unit_test(test_engage_hold_dropout),
        cmocka_unit_test(test_thruster_lost_in_auto_excluded_at_once),
        cmocka_unit_test(test_params),
        cmocka_unit_test(test_geodesy),
        cmocka_unit_test(test_mavlink_garbage_and_commands),
        cmocka_unit_test(test_tx_whole_packets),
        cmocka_unit_test(test_stop),
        cmocka_unit_test(test_hot_alloc_param_rederives),
        cmocka_unit_test(test_nav_body_speed),
        cmocka_unit_test(test_n_thr_lowered),
        cmocka_unit_test(test_feedback_at_time_zero),
        cmocka_unit_test(test_consequence_alarm),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
