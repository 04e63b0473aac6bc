/* Tests of the node's single-failure monitors (dp_mon.h): white-box through the module's own API (configuration,
 * the drive model, the bands, the CUSUM, the nav gate, frozen runs, the reckoning), then black-box through
 * dp_node.h (a thruster that fails silently is excluded and alarmed, an implausible feedback excludes one thruster
 * and never refuses the step, a GNSS jump and a frozen solution are rejected and dead-reckoned over). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>
#include <cmocka.h>

#include "dp_mon.h"
#include "dp_node.h"
#include "node_support.h"

#define DT 0.1
#define DT_US 100000u
#define PI 3.14159265358979323846

static dp_mon_t g_mon;
static dp_node_t g_node;

static double wrap(double a)
{
    return a - 2.0 * PI * floor((a + PI) / (2.0 * PI));
}

/* The SIL's drive (sil/holdfast_sil/thrusters.py), written again here: rate-limited first-order lag, Euler at
 * 50 Hz for one control period. */
typedef struct {
    double f, a, T_f, T_a;
} drive_t;

static void drive_step(drive_t *d, double f_cmd, double a_cmd)
{
    for (int k = 0; k < 5; ++k) {
        double rf = (f_cmd - d->f) / d->T_f;
        double ra = wrap(a_cmd - d->a) / d->T_a;
        const double am = 10.0 * PI / 180.0;
        rf = rf > 10e3 ? 10e3 : (rf < -10e3 ? -10e3 : rf);
        ra = ra > am ? am : (ra < -am ? -am : ra);
        d->f += 0.02 * rf;
        d->f = d->f < 0.0 ? 0.0 : (d->f > 65e3 ? 65e3 : d->f);
        d->a = wrap(d->a + 0.02 * ra);
    }
}

static dp_mon_thr_in_t thr_in(double f_cmd, double a_cmd, double f_fb, double a_fb, int track)
{
    dp_mon_thr_in_t in;
    memset(&in, 0, sizeof(in));
    in.track = (uint8_t)track;
    in.f_cmd_N = (dp_real_t)f_cmd;
    in.alpha_cmd_rad = (dp_real_t)a_cmd;
    in.f_fb_N = (dp_real_t)f_fb;
    in.alpha_fb_rad = (dp_real_t)a_fb;
    in.f_max_N = (dp_real_t)65e3;
    in.df_up_N_s = (dp_real_t)10e3;
    in.df_dn_N_s = (dp_real_t)10e3;
    in.dalpha_max_rad_s = (dp_real_t)(10.0 * PI / 180.0);
    return in;
}

static dp_mon_t *mon_fresh(void)
{
    dp_mon_cfg_t cfg;
    dp_mon_default_cfg(&cfg);
    assert_int_equal(dp_mon_init(&g_mon, &cfg, (dp_real_t)DT), DP_OK);
    return &g_mon;
}

/* ---- configuration ---- */

static void test_cfg_checked(void **state)
{
    (void)state;
    dp_mon_cfg_t c;
    dp_mon_default_cfg(&c);
    assert_int_equal(dp_mon_check_cfg(&c), DP_OK);
    assert_int_equal(dp_mon_check_cfg(NULL), DP_ERR_INVAL);
    c.T_f_s = (dp_real_t)NAN;
    assert_int_equal(dp_mon_check_cfg(&c), DP_ERR_NANINF);
    dp_mon_default_cfg(&c);
    c.T_f_s = (dp_real_t)-1.0;
    assert_int_equal(dp_mon_check_cfg(&c), DP_ERR_INVAL);
    dp_mon_default_cfg(&c);
    c.freeze_long_s = c.freeze_s * (dp_real_t)0.5; /* must be >= freeze_s */
    assert_int_equal(dp_mon_check_cfg(&c), DP_ERR_INVAL);
    dp_mon_default_cfg(&c);
    c.fb_max_rel = (dp_real_t)0.9;
    assert_int_equal(dp_mon_check_cfg(&c), DP_ERR_INVAL);
    dp_mon_default_cfg(&c);
    c.thr_enable = 2u;
    assert_int_equal(dp_mon_check_cfg(&c), DP_ERR_INVAL);
    dp_mon_default_cfg(&c);
    assert_int_equal(dp_mon_init(&g_mon, &c, (dp_real_t)0.0), DP_ERR_INVAL);
    assert_int_equal(g_mon.initialised, 0);
    assert_int_equal(dp_mon_thr_step(&g_mon, NULL, 1u, NULL), 0u);
    /* retune refuses and keeps the old configuration */
    mon_fresh();
    c.f_cusum_Ns = (dp_real_t)-5.0;
    assert_int_equal(dp_mon_retune(&g_mon, &c), DP_ERR_INVAL);
    assert_true(g_mon.cfg.f_cusum_Ns > (dp_real_t)0.0);
    /* the node refuses a bad monitor configuration */
    dp_node_cfg_t nc;
    dp_node_default_cfg(&nc);
    nc.mon.pos_gate_m = (dp_real_t)0.0;
    assert_int_equal(dp_node_init(&g_node, &nc, 0u), DP_ERR_INVAL);
}

/* ---- thruster tracking ---- */

/* A healthy drive, even one 50 % slower than the model (T_f 1.5 s, T_a 0.75 s), through steps and sweeps of the
 * command: no trip, and the CUSUM stays below half its threshold. */
static void test_healthy_drive_never_trips(void **state)
{
    (void)state;
    const double tf[2] = {1.0, 1.5};
    for (int v = 0; v < 2; ++v) {
        dp_mon_t *m = mon_fresh();
        drive_t d = {0.0, 0.0, tf[v], tf[v] * 0.5};
        double f_cmd = 0.0, a_cmd = 0.0, s_max = 0.0, sa_max = 0.0;
        for (int k = 0; k < 3000; ++k) {
            const double t = k * DT;
            dp_mon_thr_in_t in = thr_in(f_cmd, a_cmd, d.f, d.a, 1);
            assert_int_equal(dp_mon_thr_step(m, &in, 1u, NULL), 0u);
            s_max = fmax(s_max, (double)m->thr[0].s_f_Ns);
            sa_max = fmax(sa_max, (double)m->thr[0].s_a_rad_s);
            /* the next command: steps every 20 s between 0, 65 kN and 20 kN; azimuth sweeps and jumps */
            f_cmd = (((int)(t / 20.0)) % 3 == 1) ? 65e3 : ((((int)(t / 20.0)) % 3 == 2) ? 20e3 : 0.0);
            a_cmd = wrap(((int)(t / 30.0) % 2) ? 2.5 : 0.4 * sin(0.05 * t));
            drive_step(&d, f_cmd, a_cmd);
        }
        assert_true(s_max < 0.5 * (double)m->cfg.f_cusum_Ns);
        assert_true(sa_max < 0.5 * (double)m->cfg.a_cusum_rad_s);
    }
}

/* The silent failure: drive READY, f = 0 while 65 kN is commanded. Latched within 0.5 s. */
static void test_silent_thrust_failure_trips_fast(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    drive_t d = {0.0, 0.0, 1.0, 0.5};
    int k;
    uint32_t newly = 0u;
    for (k = 0; k < 100; ++k) { /* run up to 65 kN */
        dp_mon_thr_in_t in = thr_in(65e3, 0.0, d.f, d.a, 1);
        assert_int_equal(dp_mon_thr_step(m, &in, 1u, NULL), 0u);
        drive_step(&d, 65e3, 0.0);
    }
    for (k = 1; k <= 20; ++k) { /* fails: f = 0 */
        dp_mon_thr_in_t in = thr_in(65e3, 0.0, 0.0, d.a, 1);
        if (dp_mon_thr_step(m, &in, 1u, &newly) != 0u) {
            break;
        }
    }
    assert_true(k <= 5); /* 65 kN error - 9.5 kN band: S reaches 15 kN s in 3 periods */
    assert_int_equal(newly, 1u);
    assert_int_equal(m->thr[0].fault, DP_MON_THR_F_TRACK);
    assert_int_equal(m->thr[0].n_trips, 1u);
    /* latched: a good feedback does not clear it; only the operator reset does */
    dp_mon_thr_in_t good = thr_in(0.0, 0.0, 0.0, 0.0, 1);
    assert_int_equal(dp_mon_thr_step(m, &good, 1u, &newly), 1u);
    assert_int_equal(newly, 0u);
    dp_mon_thr_reset(m, 1u);
    assert_int_equal(dp_mon_thr_faults(m), 0u);
    assert_int_equal(dp_mon_thr_step(m, &good, 1u, NULL), 0u);
}

/* A reversible or tunnel thruster (f_min < 0, D-ALLOC-10): astern commands are followed by the model (it once
 * floored them at 0 and excluded every tunnel thruster the first time it pushed to port), and a silent failure
 * while running astern still trips. The drive is the SIL's, symmetric +-200 kN, 40 kN/s. */
static void test_reverse_thrust_followed_and_failure_trips(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    double f = 0.0;
    double s_max = 0.0;
    int k;
    uint32_t newly = 0u;
    double f_cmd = 0.0; /* the previous period's command, which the drive has just executed */
    for (k = 0; k < 1200; ++k) {
        const double t = k * DT;
        dp_mon_thr_in_t in = thr_in(f_cmd, PI / 2, f, PI / 2, 1);
        in.f_max_N = (dp_real_t)200e3;
        in.f_min_N = (dp_real_t)-200e3;
        in.df_up_N_s = in.df_dn_N_s = (dp_real_t)40e3;
        in.dalpha_max_rad_s = (dp_real_t)0.0;
        assert_int_equal(dp_mon_thr_step(m, &in, 1u, NULL), 0u);
        s_max = fmax(s_max, (double)m->thr[0].s_f_Ns);
        f_cmd = 70e3 * sin(0.05 * t) - ((((int)(t / 25.0)) % 2) ? 120e3 : 0.0); /* within +-190 kN */
        for (int j = 0; j < 5; ++j) { /* lag T_f = 1 s, rate 40 kN/s, Euler at 50 Hz */
            double r = (f_cmd - f) / 1.0;
            r = r > 40e3 ? 40e3 : (r < -40e3 ? -40e3 : r);
            f += 0.02 * r;
        }
    }
    assert_true(s_max < 0.5 * (double)m->cfg.f_cusum_Ns);
    for (k = 1; k <= 20; ++k) { /* fails silently while commanded astern: feedback 0 */
        dp_mon_thr_in_t in = thr_in(-150e3, PI / 2, 0.0, PI / 2, 1);
        in.f_max_N = (dp_real_t)200e3;
        in.f_min_N = (dp_real_t)-200e3;
        in.df_up_N_s = in.df_dn_N_s = (dp_real_t)40e3;
        in.dalpha_max_rad_s = (dp_real_t)0.0;
        if (dp_mon_thr_step(m, &in, 1u, &newly) != 0u) {
            break;
        }
    }
    assert_true(k <= 10);
    assert_int_equal(m->thr[0].fault, DP_MON_THR_F_TRACK);
    /* a unidirectional thruster's model still floors at 0: an astern command it cannot follow is not a fault */
    dp_mon_t *u = mon_fresh();
    for (k = 0; k < 200; ++k) {
        dp_mon_thr_in_t in = thr_in(-30e3, 0.0, 0.0, 0.0, 1);
        assert_int_equal(dp_mon_thr_step(u, &in, 1u, NULL), 0u);
    }
}

/* A thrust that reaches only a part of a small command stays inside the band: the monitor is not a thrust
 * regulator (a drive at 4 kN of 5 kN is not a failure). */
static void test_small_errors_inside_band(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    for (int k = 0; k < 600; ++k) {
        dp_mon_thr_in_t in = thr_in(5e3, 0.0, k < 5 ? 0.0 : 4e3, 0.0, 1);
        assert_int_equal(dp_mon_thr_step(m, &in, 1u, NULL), 0u);
    }
}

/* A stuck azimuth: the command swings away at the slew limit; detected once the error leaves the band. */
static void test_stuck_azimuth_trips(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    double a_cmd = 0.0;
    int k;
    for (k = 0; k < 10; ++k) {
        dp_mon_thr_in_t in = thr_in(20e3, 0.0, 20e3, 0.0, 1);
        assert_int_equal(dp_mon_thr_step(m, &in, 1u, NULL), 0u);
    }
    for (k = 1; k <= 100; ++k) { /* the command turns at 10 deg/s, the azimuth stays at 0 */
        dp_mon_thr_in_t in = thr_in(20e3, a_cmd, 20e3, 0.0, 1);
        if (dp_mon_thr_step(m, &in, 1u, NULL) != 0u) {
            break;
        }
        a_cmd += 10.0 * PI / 180.0 * DT;
    }
    /* the model lags the command by T_a = 0.5 s at 10 deg/s; band 2 deg + 0.2 s x 10 deg/s = 4 deg: the error
     * 10 (t - 0.5) deg leaves it at t = 0.9 s, the excess integrates to 5 deg s at t = 1.9 s */
    assert_true(k >= 18 && k <= 22);
    assert_int_equal(m->thr[0].fault, DP_MON_THR_A_TRACK);
}

/* Implausible feedback (> 1.5 f_max, or non-finite) is a fault at once; an untracked thruster is never judged. */
static void test_implausible_and_untracked(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    dp_mon_thr_in_t in[2];
    uint32_t newly;
    in[0] = thr_in(10e3, 0.0, 10e3, 0.0, 1);
    in[1] = thr_in(10e3, 0.0, 10e3, 0.0, 1);
    assert_int_equal(dp_mon_thr_step(m, in, 2u, NULL), 0u);
    in[1].f_fb_N = (dp_real_t)100e3; /* 1.54 f_max */
    assert_int_equal(dp_mon_thr_step(m, in, 2u, &newly), 2u);
    assert_int_equal(newly, 2u);
    assert_int_equal(m->thr[1].fault, DP_MON_THR_IMPLAUS);
    dp_mon_thr_reset(m, 2u);
    in[1].f_fb_N = (dp_real_t)NAN;
    assert_int_equal(dp_mon_thr_step(m, in, 2u, NULL), 2u);
    /* not tracked (unavailable for another reason): any feedback, no verdict, the model follows it */
    dp_mon_thr_reset(m, 3u);
    in[0] = thr_in(65e3, 1.0, 150e3, -2.0, 0);
    in[1] = thr_in(65e3, 0.0, 0.0, 0.0, 0);
    for (int k = 0; k < 50; ++k) {
        assert_int_equal(dp_mon_thr_step(m, in, 2u, NULL), 0u);
    }
    assert_float_equal(m->thr[0].f_hat_N, 150e3, 1e-6);
    /* off: never judges */
    m->cfg.thr_enable = 0u;
    in[0] = thr_in(65e3, 0.0, 0.0, 0.0, 1);
    for (int k = 0; k < 50; ++k) {
        assert_int_equal(dp_mon_thr_step(m, in, 1u, NULL), 0u);
    }
    assert_int_equal(dp_mon_thr_step(m, in, DP_N_THR_MAX + 1u, NULL), 0u);
}

/* ---- nav ---- */

static void raw_pos(int32_t raw[4], int32_t lat, int32_t lon)
{
    raw[0] = lat;
    raw[1] = lon;
    raw[2] = 0;
    raw[3] = 0;
}

static void test_nav_gate_and_reckoning(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    dp_model_t model;
    dp_vec3_t tau = {0, 0, 0}, d = {0, 0, 0};
    int32_t raw[4];
    uint64_t t = 1000000u;
    memset(&model, 0, sizeof(model));
    for (int i = 0; i < 3; ++i) {
        model.M[i][i] = (dp_real_t)1e6;
        model.Minv[i][i] = (dp_real_t)1e-6;
        model.D[i][i] = (dp_real_t)1e4;
    }
    dp_mon_nav_set_active(m, 1);
    /* moving north at 1 m/s: every fix consistent */
    for (int k = 0; k < 50; ++k, t += DT_US) {
        raw_pos(raw, k, 0);
        assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)(0.1 * k), 0, 1, 0, raw, t), DP_MON_NAV_ACCEPT);
        tau[0] = (dp_real_t)1e4; /* balances D u at 1 m/s */
        dp_mon_nav_tick(m, &model, tau, d);
    }
    /* +50 m for 1 s: rejected; the reckoning carries on at 1 m/s */
    for (int k = 50; k < 60; ++k, t += DT_US) {
        raw_pos(raw, k + 5000, 0);
        assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)(0.1 * k + 50.0), 0, 1, 0, raw, t), DP_MON_NAV_JUMP);
        assert_true(dp_mon_dr_valid(m, &m->pos, t));
        dp_mon_nav_tick(m, &model, tau, d);
    }
    assert_float_equal(m->eta_dr[0], 6.0, 0.05);
    assert_int_equal(m->pos.n_jump, 10u);
    /* back: accepted */
    raw_pos(raw, 60, 0);
    assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)6.0, 0, 1, 0, raw, t), DP_MON_NAV_ACCEPT);
    assert_int_equal(m->pos.rejecting, 0);
    /* a velocity jump (500 m/s implied, velocity consistent) and a velocity inconsistent with the reckoning */
    t += DT_US;
    raw_pos(raw, 61, 0);
    assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)6.1, 0, 3, 0, raw, t), DP_MON_NAV_JUMP);
    /* heading: a 30 deg jump is rejected, a 1 deg change accepted */
    int32_t ra[2] = {1, 0};
    assert_int_equal(dp_mon_nav_att(m, (dp_real_t)0.0, 0, ra, t), DP_MON_NAV_ACCEPT);
    ra[0] = 2;
    assert_int_equal(dp_mon_nav_att(m, (dp_real_t)0.52, 0, ra, t + DT_US), DP_MON_NAV_JUMP);
    ra[0] = 3;
    assert_int_equal(dp_mon_nav_att(m, (dp_real_t)0.017, 0, ra, t + DT_US), DP_MON_NAV_ACCEPT);
    /* not judging (STANDBY): everything accepted */
    dp_mon_nav_set_active(m, 0);
    raw_pos(raw, 99999, 0);
    assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)1000.0, 0, 0, 0, raw, t + 2 * DT_US), DP_MON_NAV_ACCEPT);
}

/* Identical samples while thrust acts: attitude frozen after freeze_s, position with it; without thrust never. */
static void test_nav_frozen(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    dp_mon_thr_in_t in = thr_in(20e3, 0.0, 20e3, 0.0, 1);
    int32_t raw[4];
    int32_t ra[2] = {7, 0};
    uint64_t t = 1000000u;
    int k;
    dp_mon_nav_set_active(m, 1);
    raw_pos(raw, 10, 10);
    /* no thrust: identical samples for 30 s are no freeze */
    in.f_fb_N = 0;
    in.f_cmd_N = 0;
    for (k = 0; k < 300; ++k, t += DT_US) {
        (void)dp_mon_thr_step(m, &in, 1u, NULL);
        assert_int_equal(dp_mon_nav_pos(m, 0, 0, 0, 0, raw, t), DP_MON_NAV_ACCEPT);
        assert_int_equal(dp_mon_nav_att(m, (dp_real_t)0.1, 0, ra, t), DP_MON_NAV_ACCEPT);
    }
    /* thrust acts (a drive at 20 kN: its model re-seeded so it tracks): frozen within freeze_s (+ one period) */
    in = thr_in(20e3, 0.0, 20e3, 0.0, 1);
    dp_mon_thr_reset(m, 1u);
    for (k = 1; k <= 30; ++k, t += DT_US) {
        (void)dp_mon_thr_step(m, &in, 1u, NULL);
        dp_mon_nav_verdict_t vp = dp_mon_nav_pos(m, 0, 0, 0, 0, raw, t);
        dp_mon_nav_verdict_t va = dp_mon_nav_att(m, (dp_real_t)0.1, 0, ra, t);
        if (va == DP_MON_NAV_FROZEN) {
            break;
        }
        assert_int_equal(vp, DP_MON_NAV_ACCEPT);
    }
    assert_true(k <= 11);
    assert_int_equal(m->att.frozen, 1);
    t += DT_US;
    assert_int_equal(dp_mon_nav_pos(m, 0, 0, 0, 0, raw, t), DP_MON_NAV_FROZEN); /* the position with it */
    assert_int_equal(m->att.n_freeze_events, 1u);
    /* a live sample ends the frozen run */
    ra[0] = 8;
    t += DT_US;
    assert_int_equal(dp_mon_nav_att(m, (dp_real_t)0.1001, 0, ra, t), DP_MON_NAV_ACCEPT);
    raw[0] = 11;
    assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)0.01, 0, 0, 0, raw, t), DP_MON_NAV_ACCEPT);
    /* position alone frozen while the attitude lives: only after freeze_long_s */
    for (k = 1; k <= 400; ++k, t += DT_US) {
        (void)dp_mon_thr_step(m, &in, 1u, NULL);
        ra[0] = 100 + k;
        (void)dp_mon_nav_att(m, (dp_real_t)(0.1 + 1e-5 * k), 0, ra, t);
        if (dp_mon_nav_pos(m, (dp_real_t)0.01, 0, 0, 0, raw, t) == DP_MON_NAV_FROZEN) {
            break;
        }
    }
    assert_true(k >= 199 && k <= 202);
}

/*
 * Real sensors (live_sensors, the node in WAVE_FILTER): a 1 Hz fix repeated twice (three identical fixes) is
 * frozen while the attitude lives, where a noise-free source needs freeze_long_s; one repeat is not (a live
 * receiver repeats a fix about once in 10^4). A declared frozen run stays refused while nothing is judged
 * (STANDBY), until a sample differs.
 */
static void test_nav_frozen_live_sensors(void **state)
{
    (void)state;
    dp_mon_t *m = mon_fresh();
    dp_mon_thr_in_t in = thr_in(20e3, 0.0, 20e3, 0.0, 1);
    int32_t raw[4];
    int32_t ra[2] = {0, 0};
    uint64_t t = 1000000u;
    int k;
    int fix = 0;
    int frozen_at = -1;
    dp_mon_nav_set_active(m, 1);
    m->live_sensors = 1u;
    raw_pos(raw, 10, 10);
    assert_int_equal(dp_mon_nav_pos(m, 0, 0, 0, 0, raw, t), DP_MON_NAV_ACCEPT);
    /* one repeat among live fixes is no freeze: fixes 1 and 2 equal, then live again */
    for (k = 1; k <= 100; ++k, t += DT_US) {
        (void)dp_mon_thr_step(m, &in, 1u, NULL);
        ra[0] = k;
        assert_int_equal(dp_mon_nav_att(m, (dp_real_t)(1e-5 * k), 0, ra, t), DP_MON_NAV_ACCEPT);
        if (k % 10 == 0) { /* 1 Hz */
            ++fix;
            raw_pos(raw, 10 + ((fix == 2) ? 1 : fix), 10);
            assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)(0.01 * fix), 0, 0, 0, raw, t), DP_MON_NAV_ACCEPT);
        }
    }
    assert_int_equal(m->pos.n_freeze_events, 0u);
    /* then the receiver freezes: the fix of second 10 again and again */
    for (k = 1; k <= 100; ++k, t += DT_US) {
        (void)dp_mon_thr_step(m, &in, 1u, NULL);
        ra[0] = 1000 + k;
        (void)dp_mon_nav_att(m, (dp_real_t)(1e-3 + 1e-5 * k), 0, ra, t);
        if (k % 10 == 0) {
            const dp_mon_nav_verdict_t v = dp_mon_nav_pos(m, (dp_real_t)0.1, 0, 0, 0, raw, t);
            if (frozen_at < 0 && v == DP_MON_NAV_FROZEN) {
                frozen_at = k / 10;
            }
            if (frozen_at < 0) {
                assert_int_equal(v, DP_MON_NAV_ACCEPT);
            }
        }
    }
    assert_int_equal(frozen_at, 2); /* the second repeat */
    assert_int_equal(m->pos.frozen, 1);
    assert_int_equal(m->pos.n_freeze_events, 1u);
    /* STANDBY: the frozen run goes on and stays refused; a differing fix is taken and ends it */
    dp_mon_nav_set_active(m, 0);
    t += DT_US;
    assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)0.1, 0, 0, 0, raw, t), DP_MON_NAV_FROZEN);
    assert_int_equal(m->pos.frozen, 1);
    raw_pos(raw, 500, 10);
    t += DT_US;
    assert_int_equal(dp_mon_nav_pos(m, (dp_real_t)5.0, 0, 0, 0, raw, t), DP_MON_NAV_ACCEPT);
    assert_int_equal(m->pos.frozen, 0);
    /* the same frozen receiver from a noise-free source (live_sensors 0): only at freeze_long_s (20 s) */
    dp_mon_nav_set_active(m, 1);
    m->live_sensors = 0u;
    frozen_at = -1;
    for (k = 1; k <= 300; ++k, t += DT_US) {
        (void)dp_mon_thr_step(m, &in, 1u, NULL);
        ra[0] = 5000 + k;
        (void)dp_mon_nav_att(m, (dp_real_t)(2e-3 + 1e-5 * k), 0, ra, t);
        if (k % 10 == 0 && dp_mon_nav_pos(m, (dp_real_t)5.0, 0, 0, 0, raw, t) == DP_MON_NAV_FROZEN && frozen_at < 0) {
            frozen_at = k / 10;
        }
    }
    assert_int_equal(frozen_at, 21); /* the first repeat 0.9 s after the distinct fix: 20.9 s >= freeze_long_s */
}

/* ---- black box: the node ---- */

static dp_node_t *node_fresh(void)
{
    dp_node_cfg_t cfg;
    dp_node_default_cfg(&cfg);
    assert_int_equal(dp_node_init(&g_node, &cfg, 1000u), DP_OK);
    return &g_node;
}

/* A small world: drives that follow the node's commands (unless dead), nav with a live last digit. */
typedef struct {
    drive_t d[4];
    int dead[4];
    uint8_t cnt;
    uint64_t t;
    int32_t lat_off;
    int frozen;
} world_t;

static dp_status_t world_tick(dp_node_t *n, world_t *w)
{
    double f[4], a[4];
    dp_status_t st;
    w->t += DT_US;
    for (unsigned i = 0; i < 4; ++i) {
        drive_step(&w->d[i], n->thr[i].cmd_enable ? (double)n->thr[i].f_cmd_N : 0.0, (double)n->thr[i].alpha_cmd_rad);
        f[i] = w->dead[i] ? 0.0 : w->d[i].f;
        a[i] = w->d[i].a;
    }
    if (w->frozen) {
        ts_nav(n, TS_LAT0, TS_LON0, 0, 0, 0.3, 0, w->t);
    } else {
        const int32_t j = (int32_t)((w->t / DT_US) & 1u);
        ts_nav(n, TS_LAT0 + w->lat_off + j, TS_LON0, 0, 0, 0.3 + 1e-4 * (double)j, 0, w->t);
    }
    ts_fb_all(n, w->cnt, f, a, w->t);
    w->cnt = (uint8_t)((w->cnt + 1u) & 0x0Fu);
    st = dp_node_tick(n, w->t);
    ts_drain(n);
    return st;
}

static void world_engage(dp_node_t *n, world_t *w, float sp_north_m)
{
    memset(w, 0, sizeof(*w));
    w->t = 1000u;
    for (unsigned i = 0; i < 4; ++i) {
        w->d[i].T_f = 1.0;
        w->d[i].T_a = 0.5;
    }
    for (int k = 0; k < 8; ++k) {
        (void)world_tick(n, w);
    }
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, w->t), DP_OK);
    /* 30 m north: the controller pushes and thrust acts (the nav of this world does not move: only for tests that
     * need thrust, not a consistent vessel); 0: hold where we are */
    assert_int_equal(dp_node_set_setpoint(n, sp_north_m, 0.0f, 0.3f), DP_OK);
    for (int k = 0; k < 100; ++k) {
        dp_status_t st = world_tick(n, w);
        assert_int_equal(st, DP_OK); /* allocator events are output flags (one status rule) */
    }
    assert_int_equal(n->avail_mask, 0xFu);
    assert_int_equal(n->alarms & (DP_NODE_ALARM_THR_MON | DP_NODE_ALARM_NAV_JUMP | DP_NODE_ALARM_NAV_FROZEN), 0u);
}

/* Both forward drives fail silently (READY, f = 0): excluded and alarmed within 0.5 s; the reset re-admits. */
static void test_node_silent_failure_excluded(void **state)
{
    (void)state;
    dp_node_t *n = node_fresh();
    world_t w;
    world_engage(n, &w, 30.0f);
    assert_true(n->thr[0].f_cmd_N > 5e3f || n->thr[1].f_cmd_N > 5e3f);
    w.dead[0] = w.dead[1] = 1;
    int k;
    for (k = 1; k <= 30; ++k) {
        (void)world_tick(n, &w);
        if ((n->avail_mask & 3u) == 0u) {
            break;
        }
    }
    assert_true(k <= 5);
    assert_int_equal(n->thr[0].reason, DP_NODE_THR_MONITOR);
    assert_int_equal(n->thr[1].reason, DP_NODE_THR_MONITOR);
    assert_true(n->alarms & DP_NODE_ALARM_THR_MON);
    assert_true(n->alarms & DP_NODE_ALARM_THR_LOST);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    for (k = 0; k < 20; ++k) {
        (void)world_tick(n, &w);
    }
    assert_int_equal(n->avail_mask & 3u, 0u); /* latched */
    w.dead[0] = w.dead[1] = 0;
    /* the operator resets THR1 over the parameter protocol (MON_RESET = 1), THR2 through the API */
    assert_int_equal(dp_node_param_set(n, "MON_RESET", 1.0f), DP_OK);
    float v = -1.0f;
    assert_int_equal(dp_node_param_get(n, "MON_RESET", &v, NULL), DP_OK);
    assert_true(v == 0.0f);
    (void)world_tick(n, &w);
    assert_int_equal(n->avail_mask, 0xDu);
    assert_int_equal(dp_node_mon_reset(n, 2u), DP_OK);
    (void)world_tick(n, &w);
    assert_int_equal(n->avail_mask, 0xFu);
    assert_int_equal(n->alarms & DP_NODE_ALARM_THR_MON, 0u);
    assert_int_equal(dp_node_mon_reset(NULL, 1u), DP_ERR_INVAL);
}

/* A feedback of 1.5 f_max (DBC-valid) after the drive reported FAULT, and on a healthy one: that one thruster is
 * unavailable, the step is never refused (today's main refused the whole step: DP_ERR_RANGE, STANDBY). */
static void test_node_implausible_feedback_one_thruster(void **state)
{
    (void)state;
    dp_node_t *n = node_fresh();
    world_t w;
    uint8_t d[8];
    world_engage(n, &w, 30.0f);
    for (int k = 0; k < 40; ++k) {
        /* thruster 2 reports FAULT with 100 kN; from k = 20 thruster 3 reports 100 kN with READY */
        dp_status_t st;
        w.t += DT_US;
        ts_nav(n, TS_LAT0 + (int32_t)(k & 1), TS_LON0, 0, 0, 0.3 + 1e-4 * (double)(k & 1), 0, w.t);
        for (unsigned i = 0; i < 4; ++i) {
            drive_step(&w.d[i], n->thr[i].cmd_enable ? (double)n->thr[i].f_cmd_N : 0.0,
                       (double)n->thr[i].alpha_cmd_rad);
            if (i == 2) {
                ts_fb_frame(d, i, w.cnt, 0, 1, 0, 0, 100e3, 0.0, 0.0);
            } else if (i == 3 && k >= 20) {
                ts_fb_frame(d, i, w.cnt, 1, 0, 0, 1, 100e3, w.d[i].a, 0.0);
            } else {
                ts_fb_frame(d, i, w.cnt, 1, 0, 0, 1, w.d[i].f, w.d[i].a, 0.0);
            }
            assert_int_equal(dp_node_rx_can(n, 0x120u + i, d, 8, w.t), DP_OK);
        }
        w.cnt = (uint8_t)((w.cnt + 1u) & 0x0Fu);
        st = dp_node_tick(n, w.t);
        ts_drain(n);
        assert_int_equal(st, DP_OK); /* allocator events are output flags (one status rule) */
        assert_int_equal(n->alarms & DP_NODE_ALARM_CTRL_REJECT, 0u);
        assert_int_equal((n->avail_mask >> 2) & 1u, 0u);
        if (k >= 20) {
            assert_int_equal((n->avail_mask >> 3) & 1u, 0u); /* excluded in the same tick */
            assert_int_equal(n->thr[3].reason, DP_NODE_THR_MONITOR);
        }
    }
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    assert_int_equal(n->ctrl.n_rej_range, 0u);
    assert_true(n->alarms & DP_NODE_ALARM_THR_MON);
}

/* GNSS +50 m for 10 s: every jumped fix rejected and alarmed, the reckoning stands in (nav fresh, AUTO kept), the
 * real fixes are accepted again afterwards and the alarms clear. */
static void test_node_gnss_jump(void **state)
{
    (void)state;
    dp_node_t *n = node_fresh();
    world_t w;
    world_engage(n, &w, 0.0f);
    const dp_real_t x0 = n->nav.x_m;
    const uint32_t rej0 = n->n_nav_rejected;
    w.lat_off = 4500; /* 1e-7 deg units: 50 m north */
    for (int k = 0; k < 100; ++k) {
        dp_status_t st = world_tick(n, &w);
        assert_int_equal(st, DP_OK); /* allocator events are output flags (one status rule) */
        assert_true(n->alarms & DP_NODE_ALARM_NAV_JUMP);
        assert_true(n->alarms & DP_NODE_ALARM_NAV_DR);
        assert_int_equal(n->alarms & DP_NODE_ALARM_NAV_STALE, 0u);
        assert_true(fabs((double)(n->nav.x_m - x0)) < 2.0);
    }
    assert_int_equal(n->n_nav_rejected - rej0, 100u);
    assert_int_equal(n->mode, DP_NODE_MODE_AUTO);
    w.lat_off = 0;
    (void)world_tick(n, &w);
    assert_int_equal(n->alarms & (DP_NODE_ALARM_NAV_JUMP | DP_NODE_ALARM_NAV_DR), 0u);
    assert_int_equal(n->n_nav_rejected - rej0, 100u);
}

/* A frozen nav solution (GLOBAL_POSITION_INT and ATTITUDE repeated) while thrust acts: detected within 1.1 s,
 * dead reckoning for MON_DR_MAX_S (3 s here), then nav stale (hold) and nav timeout (STANDBY). */
static void test_node_nav_frozen_chain(void **state)
{
    (void)state;
    dp_node_t *n = node_fresh();
    world_t w;
    int k;
    world_engage(n, &w, 30.0f);
    assert_int_equal(dp_node_param_set(n, "MON_DR_MAX_S", 3.0f), DP_OK);
    w.frozen = 1;
    for (k = 1; k <= 30; ++k) {
        (void)world_tick(n, &w);
        if (n->alarms & DP_NODE_ALARM_NAV_FROZEN) {
            break;
        }
    }
    assert_true(k <= 12);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_DR);
    int k_stale = 0, k_standby = 0;
    for (k = 1; k <= 80 && !k_standby; ++k) {
        (void)world_tick(n, &w);
        if (!k_stale && (n->alarms & DP_NODE_ALARM_NAV_STALE)) {
            k_stale = k;
        }
        if (n->mode == DP_NODE_MODE_STANDBY) {
            k_standby = k;
        }
    }
    /* dead reckoning ends 3 s after the last accepted sample (the start of the frozen run, about 1 s before the
     * detection); stale 0.3 s later; STANDBY at nav_timeout (2 s) */
    assert_true(k_stale >= 18 && k_stale <= 26);
    assert_true(k_standby >= k_stale + 16 && k_standby <= k_stale + 19);
    assert_true(n->alarms & DP_NODE_ALARM_NAV_TIMEOUT);
    /* in STANDBY the frozen run stays refused: no engage on it, and the reason given; a live fix ends it */
    for (k = 0; k < 20; ++k) {
        (void)world_tick(n, &w);
    }
    assert_true(n->mon.pos.frozen);
    assert_int_equal(dp_node_engage_check(n, w.t), DP_NODE_ENGAGE_NAV_FROZEN);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, w.t), DP_ERR_STATE);
    assert_int_equal(n->mode, DP_NODE_MODE_STANDBY);
    w.frozen = 0;
    for (k = 0; k < 3; ++k) {
        (void)world_tick(n, &w);
    }
    assert_false(n->mon.pos.frozen);
    assert_int_equal(dp_node_engage_check(n, w.t), DP_NODE_ENGAGE_OK);
    assert_int_equal(dp_node_set_mode(n, DP_NODE_MODE_AUTO, w.t), DP_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cfg_checked),
        cmocka_unit_test(test_healthy_drive_never_trips),
        cmocka_unit_test(test_silent_thrust_failure_trips_fast),
        cmocka_unit_test(test_small_errors_inside_band),
        cmocka_unit_test(test_reverse_thrust_followed_and_failure_trips),
        cmocka_unit_test(test_stuck_azimuth_trips),
        cmocka_unit_test(test_implausible_and_untracked),
        cmocka_unit_test(test_nav_gate_and_reckoning),
        cmocka_unit_test(test_nav_frozen),
        cmocka_unit_test(test_nav_frozen_live_sensors),
        cmocka_unit_test(test_node_silent_failure_excluded),
        cmocka_unit_test(test_node_implausible_feedback_one_thruster),
        cmocka_unit_test(test_node_gnss_jump),
        cmocka_unit_test(test_node_nav_frozen_chain),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
