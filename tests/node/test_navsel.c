/* Tests of two nav sources (dp_node_navsel.h) through the node API: sources A (component 220, NAV_COMPID) and B
 * (221, NAV2_COMPID) on MAVLink, drives that follow the node's commands (the SIL's drive model, as test_mon.c).
 * The selection rule: a frozen source, a jumping source, two sources that disagree, one that disappears and comes
 * back, both lost; the output never jumps (a change of the sources in use ramps at NAV_RAMP), and every change is
 * alarmed and named. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "common/mavlink.h"
#include "dp_node.h"
#include "node_support.h"

#define DT_US 100000u
#define PI 3.14159265358979323846
#define M_PER_E7_LAT 0.01113 /* metres north per 1e-7 deg of latitude at 59.5 deg (WGS-84, to 1e-4) */
#define RAMP_STEP 0.01       /* NAV_RAMP (0.1 m/s) x dt */
#define JITTER 0.012         /* the live last digit of the sources (1e-7 deg) */

static dp_node_t g_node;

static double wrap(double a)
{
    return a - 2.0 * PI * floor((a + PI) / (2.0 * PI));
}

typedef struct {
    double f, a;
} drive_t;

/* The SIL's drive (sil/holdfast_sil/thrusters.py): rate-limited first-order lag, T_f 1 s, T_a 0.5 s, 50 Hz. */
static void drive_step(drive_t *d, double f_cmd, double a_cmd)
{
    for (int k = 0; k < 5; ++k) {
        double rf = (f_cmd - d->f) / 1.0;
        double ra = wrap(a_cmd - d->a) / 0.5;
        const double am = 10.0 * PI / 180.0;
        rf = rf > 10e3 ? 10e3 : (rf < -10e3 ? -10e3 : rf);
        ra = ra > am ? am : (ra < -am ? -am : ra);
        d->f += 0.02 * rf;
        d->f = d->f < 0.0 ? 0.0 : (d->f > 65e3 ? 65e3 : d->f);
        d->a = wrap(d->a + 0.02 * ra);
    }
}

/* Two nav sources with a live last digit, each with its own offset and faults. */
typedef struct {
    drive_t d[4];
    uint8_t cnt;
    uint64_t t;
    int32_t off[2];   /* latitude offset of A, B, 1e-7 deg */
    int frozen[2];    /* position and heading repeated */
    int pos_frozen[2];/* position repeated, heading live */
    int silent[2];    /* sends nothing */
    char texts[4096]; /* STATUSTEXTs since the last clear, '|'-separated */
    size_t used;
} world_t;

static void collect_texts(dp_node_t *n, world_t *w)
{
    static uint8_t buf[DP_NODE_MAV_TXBUF_LEN];
    mavlink_message_t msg;
    mavlink_status_t st;
    size_t len;
    dp_can_frame_t fr[DP_NODE_CAN_TXQ_LEN];
    while (dp_node_tx_can(n, fr, DP_NODE_CAN_TXQ_LEN) > 0) {
    }
    memset(&st, 0, sizeof(st));
    while ((len = dp_node_tx_mavlink(n, buf, sizeof(buf))) > 0) {
        for (size_t k = 0; k < len; ++k) {
            if (mavlink_parse_char(MAVLINK_COMM_2, buf[k], &msg, &st) && msg.msgid == MAVLINK_MSG_ID_STATUSTEXT) {
                char text[51] = {0};
                mavlink_msg_statustext_get_text(&msg, text);
                if (w->used + 60 < sizeof(w->texts)) {
                    w->used += (size_t)snprintf(w->texts + w->used, sizeof(w->texts) - w->used, "%s|", text);
                }
            }
        }
    }
}

static int said(const world_t *w, const char *text)
{
    char pat[64];
    snprintf(pat, sizeof(pat), "%s|", text);
    return strstr(w->texts, pat) != NULL;
}

static void world_tick(dp_node_t *n, world_t *w)
{
    double f[4], a[4];
    const int32_t j = (int32_t)((w->t / DT_US) & 1u);
    w->t += DT_US;
    for (unsigned i = 0; i < 4; ++i) {
        drive_step(&w->d[i], n->thr[i].cmd_enable ? (double)n->thr[i].f_cmd_N : 0.0, (double)n->thr[i].alpha_cmd_rad);
        f[i] = w->d[i].f;
        a[i] = w->d[i].a;
    }
    for (unsigned s = 0; s < 2; ++s) {
        const uint8_t compid = (uint8_t)(220 + s);
        if (w->silent[s]) {
            continue;
        }
        if (w->frozen[s]) {
            ts_nav_src(n, compid, TS_LAT0 + w->off[s], TS_LON0, 0, 0, 0.3, 0, w->t);
        } else {
            ts_nav_src(n, compid, TS_LAT0 + w->off[s] + (w->pos_frozen[s] ? 0 : j), TS_LON0, 0, 0,
                       0.3 + 1e-4 * (double)j, 0, w->t);
        }
    }
    ts_fb_all(n, w->cnt, f, a, w->t);
    w->cnt = (uint8_t)((w->cnt + 1u) & 0x0Fu);
    assert_int_equal(dp_node_tick(n, w->t), DP_OK);
    collect_texts(n, w);
}

/* Node with two sources, engaged on a setpoint 30 m north (the controller pushes: thrust acts; this world's nav
 * does not move, so every change of the node's position is the selection's). B reads off_b north of A. */
static dp_node_t *engage_two(world_t *w, int32_t off_b)
{
    dp_node_cfg_t cfg;
    dp_node_t *n = &g_node;
    dp_node_default_cfg(&cfg);
    cfg.nav_compid = 220;
    cfg.nav2_compid = 221;
    assert_int_equal(dp_node_init(n, &cfg, 1000u), DP_OK);
    memset(w, 0, sizeof(*w));
    w->t = 1000u;
    w->off[1] = off_b;
    for (int k = 0; k < 8; ++k) {
        world_tick(n, w);
    }
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, w->t), DP_OK);
    assert_int_equal(dp_node_set_setpoint(n, 30.0f, 0.0f, 0.3f), DP_OK);
    for (int k = 0; k < 100; ++k) {
        world_tick(n, w);
    }
    assert_int_equal(n->avail_mask, 0xFu);
    assert_int_equal(n->alarms & (DP_NODE_ALARM_NAV_FROZEN | DP_NODE_ALARM_NAV_JUMP | DP_NODE_ALARM_NAV_DR |
                                  DP_NODE_ALARM_NAV_DISAGREE | DP_NODE_ALARM_THR_MON),
                     0u);
    assert_true(n->navsel.src[0].in_pos && n->navsel.src[1].in_pos);
    assert_true(n->navsel.src[0].in_att && n->navsel.src[1].in_att);
    w->used = 0;
    w->texts[0] = '\0';
    return n;
}

/* Run k ticks; return the largest change of the node's position from one tick to the next. */
static double run_max_step(dp_node_t *n, world_t *w, int k)
{
    double step = 0.0;
    for (int i = 0; i < k; ++i) {
        const double x0 = (double)n->nav.x_m;
        world_tick(n, w);
        step = fmax(step, fabs((double)n->nav.x_m - x0));
    }
    return step;
}

static double x_of(const world_t *w, unsigned s)
{
    return (double)w->off[s] * M_PER_E7_LAT;
}

/* ---- configuration: one source unchanged, two checked ---- */

static void test_config(void **state)
{
    (void)state;
    dp_node_cfg_t cfg;
    dp_node_t *n = &g_node;
    dp_node_default_cfg(&cfg);
    assert_int_equal(cfg.nav2_compid, 0);
    cfg.nav_compid = 220;
    cfg.nav2_compid = 220; /* the same component twice */
    assert_int_equal(dp_node_init(n, &cfg, 1000u), DP_ERR_INVAL);
    cfg.nav2_compid = 221;
    cfg.navsel.dis_m = 0.0;
    assert_int_equal(dp_node_init(n, &cfg, 1000u), DP_ERR_INVAL);
    /* one source (the default): a message of component 221 is refused by the NAV_COMPID binding, as before */
    dp_node_default_cfg(&cfg);
    cfg.nav_compid = 220;
    assert_int_equal(dp_node_init(n, &cfg, 1000u), DP_OK);
    ts_nav_src(n, 221, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, 2000u);
    assert_int_equal(n->n_nav_source, 2u);
    assert_int_equal(n->nav.have_pos, 0);
    /* NAV2_COMPID is structural; a write in STANDBY takes the component as source B */
    assert_int_equal(dp_node_param_set(n, "NAV2_COMPID", 221.0f), DP_OK);
    assert_int_equal(dp_node_param_set(n, "NAV2_COMPID", 220.0f), DP_ERR_INVAL);
    ts_nav_src(n, 221, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, 3000u);
    assert_int_equal(n->n_nav_source, 2u);
    assert_int_equal(n->navsel.n_src, 2);
    assert_int_equal(n->navsel.src[1].have_pos, 1);
    assert_int_equal(n->navsel.src[0].have_pos, 0);
    assert_int_equal(n->nav.have_pos, 1);
    /* in AUTO: refused */
    world_t w;
    n = engage_two(&w, 0);
    assert_int_equal(dp_node_param_set(n, "NAV2_COMPID", 0.0f), DP_ERR_STATE);
}

/* Two sources 0.3 m apart: the output is their mean, no alarm. */
static void test_blend_is_the_mean(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 27);
    const double mean = 0.5 * (x_of(&w, 0) + x_of(&w, 1));
    assert_float_equal((double)n->nav.x_m, mean, JITTER);
    assert_float_equal((double)n->nav.psi_rad, 0.3, 1e-3);
    assert_int_equal(n->navsel.src[0].flags | n->navsel.src[1].flags, 0);
}

/* A frozen (position and heading repeated): detected within 1.2 s, A out of use, the output ramps to B without a
 * jump, AUTO and fresh nav kept; A live again: back in use. */
static void test_frozen_source_excluded(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 27);
    int k;
    double step = 0.0;
    w.frozen[0] = 1;
    for (k = 1; k <= 30 && !(n->alarms & DP_NODE_ALARM_NAV_FROZEN); ++k) {
        step = fmax(step, run_max_step(n, &w, 1));
    }
    assert_true(k <= 13);
    assert_true(n->navsel.src[0].flags & DP_NAVSEL_F_FROZEN);
    assert_false(n->navsel.src[0].in_pos);
    assert_true(said(&w, "nav frozen") && said(&w, "nav A frozen") && said(&w, "nav A out of use"));
    step = fmax(step, run_max_step(n, &w, 100));
    assert_true(step <= RAMP_STEP + JITTER);
    assert_float_equal((double)n->nav.x_m, x_of(&w, 1), JITTER);
    assert_int_equal(n->alarms & (DP_NODE_ALARM_NAV_DR | DP_NODE_ALARM_NAV_STALE), 0u);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    w.frozen[0] = 0;
    step = run_max_step(n, &w, 30);
    assert_true(step <= RAMP_STEP + JITTER);
    assert_true(n->navsel.src[0].in_pos && n->navsel.src[0].in_att);
    assert_int_equal(n->alarms & DP_NODE_ALARM_NAV_FROZEN, 0u);
    assert_true(said(&w, "nav A no longer frozen") && said(&w, "nav A in use"));
    assert_false(said(&w, "nav B frozen"));
}

/* GNSS A frozen, its gyro live: with one source this waits for the reckoning to depart or for MON_FREEZE_LONG
 * (20 s); with B moving it is declared after MON_FREEZE_S (the cross-check of two references). */
static void test_gnss_frozen_cross_check(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 0);
    int k;
    w.pos_frozen[0] = 1;
    for (k = 1; k <= 50 && !(n->alarms & DP_NODE_ALARM_NAV_FROZEN); ++k) {
        world_tick(n, &w);
    }
    assert_true(k <= 13);
    assert_false(n->navsel.src[0].in_pos);
    assert_true(n->navsel.src[0].in_att); /* its heading stays in use */
    assert_true(n->navsel.src[1].in_pos);
}

/* A +50 m: every jumped fix rejected by A's gate, B carries the output (no dead reckoning, no jump); A back. */
static void test_jump_source_excluded(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 27);
    double step;
    w.off[0] = 4500;
    world_tick(n, &w);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_JUMP);
    assert_true(said(&w, "nav A jump rejected"));
    step = run_max_step(n, &w, 50);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_JUMP);
    assert_int_equal(n->alarms & (DP_NODE_ALARM_NAV_DR | DP_NODE_ALARM_NAV_DISAGREE), 0u);
    assert_true(step <= RAMP_STEP + JITTER);
    assert_float_equal((double)n->nav.x_m, x_of(&w, 1), JITTER);
    w.off[0] = 0;
    step = run_max_step(n, &w, 30);
    assert_true(step <= RAMP_STEP + JITTER);
    assert_true(n->navsel.src[0].in_pos);
    assert_int_equal(n->alarms & DP_NODE_ALARM_NAV_JUMP, 0u);
    assert_true(said(&w, "nav A jump cleared") && said(&w, "nav A in use"));
}

/* B drifts away slowly (inside its own gate): beyond NAV_DIS_M the disagreement is alarmed and both stay in use
 * (the mean). B disappears: the output ramps to A. B back 3.3 m off: held out (disagrees). B back in agreement:
 * in use again. Never a jump. */
static void test_disagree_disappear_reappear(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 0);
    double step = 0.0;
    int k;
    for (k = 0; k < 400 && !(n->alarms & DP_NODE_ALARM_NAV_DISAGREE); ++k) {
        w.off[1] += 1; /* 0.11 m/s */
        step = fmax(step, run_max_step(n, &w, 1));
    }
    assert_true(n->alarms & DP_NODE_ALARM_NAV_DISAGREE);
    assert_float_equal(x_of(&w, 1), 3.0, 0.05); /* raised as it crosses the limit */
    assert_true(n->navsel.src[0].in_pos && n->navsel.src[1].in_pos);
    assert_float_equal((double)n->nav.x_m, 0.5 * x_of(&w, 1), 2 * JITTER);
    assert_true(said(&w, "nav sources disagree") && said(&w, "nav B disagrees") && said(&w, "nav A disagrees"));
    assert_true(step <= 0.5 * M_PER_E7_LAT + JITTER);
    /* B disappears: out after NAV_STALE_MS, the output ramps from the mean to A */
    w.silent[1] = 1;
    step = run_max_step(n, &w, 250);
    assert_true(step <= RAMP_STEP + JITTER);
    assert_false(n->navsel.src[1].in_pos);
    assert_float_equal((double)n->nav.x_m, x_of(&w, 0), JITTER);
    assert_int_equal(n->alarms & (DP_NODE_ALARM_NAV_DISAGREE | DP_NODE_ALARM_NAV_DR | DP_NODE_ALARM_NAV_STALE), 0u);
    assert_true(said(&w, "nav B out of use") && said(&w, "cleared: nav sources disagree"));
    /* B comes back 3.3 m off: held out, alarmed, the output stays on A */
    w.silent[1] = 0;
    w.off[1] = 300;
    w.used = 0;
    w.texts[0] = '\0';
    step = run_max_step(n, &w, 20);
    assert_true(step <= JITTER);
    assert_false(n->navsel.src[1].in_pos);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_DISAGREE);
    assert_true(n->navsel.src[1].flags & DP_NAVSEL_F_DISAGREE);
    /* B comes back in agreement (0.5 m off): in use, the output ramps to the mean */
    w.off[1] = 45;
    step = run_max_step(n, &w, 100);
    assert_true(step <= RAMP_STEP + JITTER);
    assert_true(n->navsel.src[1].in_pos);
    assert_int_equal(n->alarms & DP_NODE_ALARM_NAV_DISAGREE, 0u);
    assert_float_equal((double)n->nav.x_m, 0.5 * (x_of(&w, 0) + x_of(&w, 1)), JITTER);
    assert_true(said(&w, "nav B in use") && said(&w, "nav B agrees"));
}

/* A disappears, B carries on; later A comes back while B disappears: the output follows without a jump. */
static void test_one_disappears_other_reappears(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 45);
    double step;
    w.silent[0] = 1;
    step = run_max_step(n, &w, 100);
    assert_true(step <= RAMP_STEP + JITTER);
    assert_float_equal((double)n->nav.x_m, x_of(&w, 1), JITTER);
    assert_true(said(&w, "nav A out of use"));
    w.silent[0] = 0;
    w.silent[1] = 1;
    step = run_max_step(n, &w, 100);
    assert_true(step <= RAMP_STEP + JITTER);
    assert_float_equal((double)n->nav.x_m, x_of(&w, 0), JITTER);
    assert_int_equal(n->alarms & (DP_NODE_ALARM_NAV_DR | DP_NODE_ALARM_NAV_STALE | DP_NODE_ALARM_NAV_DISAGREE), 0u);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    assert_true(said(&w, "nav A in use") && said(&w, "nav B out of use"));
}

/* Both frozen: the reckoning of the source accepted last stands in (NAV_DR) for MON_DR_MAX_S, then nav goes
 * stale and times out, as with one source. */
static void test_both_frozen_dead_reckoning(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 27);
    int k;
    assert_int_equal(dp_node_param_set(n, "MON_DR_MAX_S", 3.0f), DP_OK);
    w.frozen[0] = w.frozen[1] = 1;
    for (k = 1; k <= 30 && !(n->alarms & DP_NODE_ALARM_NAV_DR); ++k) {
        world_tick(n, &w);
    }
    assert_true(k <= 13);
    world_tick(n, &w); /* the position is declared frozen with the heading, on its next sample */
    assert_true(n->navsel.dr_pos && n->navsel.dr_att);
    assert_int_equal(n->alarms & DP_NODE_ALARM_NAV_STALE, 0u);
    for (k = 1; k <= 80 && n->mode == DP_NODE_MODE_AUTO; ++k) {
        world_tick(n, &w);
    }
    assert_int_equal(n->mode, DP_NODE_MODE_STANDBY);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_TIMEOUT);
}

/* Both sources silent until nav times out (STANDBY), then back 5 m further north: the first sample back (A's) is
 * taken as it is (no offset carried over from the last output before the loss), B then joins bumplessly. */
static void test_total_loss_no_stale_offset(void **state)
{
    (void)state;
    world_t w;
    dp_node_t *n = engage_two(&w, 27);
    w.silent[0] = w.silent[1] = 1;
    for (int k = 0; k < 30; ++k) {
        world_tick(n, &w);
    }
    assert_int_equal(n->mode, DP_NODE_MODE_STANDBY);
    w.silent[0] = w.silent[1] = 0;
    w.off[0] += 450;
    w.off[1] += 450;
    world_tick(n, &w);
    assert_float_equal((double)n->nav.x_m, x_of(&w, 0), JITTER);
    assert_true(n->navsel.src[0].in_pos && n->navsel.src[1].in_pos);
    assert_true(run_max_step(n, &w, 30) <= RAMP_STEP + JITTER);
    assert_float_equal((double)n->nav.x_m, 0.5 * (x_of(&w, 0) + x_of(&w, 1)), JITTER);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config),
        cmocka_unit_test(test_blend_is_the_mean),
        cmocka_unit_test(test_frozen_source_excluded),
        cmocka_unit_test(test_gnss_frozen_cross_check),
        cmocka_unit_test(test_jump_source_excluded),
        cmocka_unit_test(test_disagree_disappear_reappear),
        cmocka_unit_test(test_one_disappears_other_reappears),
        cmocka_unit_test(test_both_frozen_dead_reckoning),
        cmocka_unit_test(test_total_loss_no_stale_offset),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
