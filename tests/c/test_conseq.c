/**
 * @file test_conseq.c
 * @brief Tests of dp_conseq.c (docs/equations.md C-1, C-2): closed-form utilisations, the certified bracket,
 *        degenerate sets, the round-robin schedule and its per-period iteration bound, the alarm hysteresis,
 *        validation (refused configurations change nothing), and, black-box through dp_ctrl_step, that the analysis
 *        observes only (the commands are bit-identical with it on and off). The scipy cross-check of arbitrary
 *        loads is tests/python/test_conseq.py.
 *
 * Closed form (reference ship, four 65 kN azimuths at (+-23, +-7) m): a pure surge load X is shared equally by all
 * four at the optimum, u = |X| / (4 f_max). Tolerance: 2e-3 (double) / 5e-3 (float) relative, the bracket's own
 * closure after 64 iterations.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "dp_ctrl.h"
#include "dp_conseq.h"
#include "dp_math.h"
#include "helpers.h"

#if DP_REAL_DOUBLE
#define U_RTOL 2e-3
#else
#define U_RTOL 5e-3
#endif

static void ref_cfg(dp_ctrl_cfg_t *cfg)
{
    dp_ctrl_default_cfg(cfg);
    assert_int_equal(cfg->alloc.n_thr, 4);
}

static void util(const dp_ctrl_cfg_t *cfg, uint32_t mask, double x, double y, double n, dp_real_t *lo, dp_real_t *up)
{
    dp_vec3_t tau;
    const double t[3] = {x, y, n};
    tu_set3(tau, t);
    assert_int_equal(dp_conseq_util(&cfg->alloc, mask, tau, 64u, lo, up), DP_OK);
}

/* Intact, pure surge: by symmetry each thruster carries X / 4 along x, u = X / (4 f_max) exactly. */
static void test_closed_form_intact(void **state)
{
    dp_ctrl_cfg_t cfg;
    dp_real_t lo;
    dp_real_t up;
    (void)state;
    ref_cfg(&cfg);
    util(&cfg, 0xFu, 1.3e5, 0.0, 0.0, &lo, &up);
    assert_true(fabs((double)up - 0.5) <= U_RTOL * 0.5);
    assert_true((double)lo <= (double)up);
    assert_true(fabs((double)lo - 0.5) <= U_RTOL * 0.5);
    /* the utilisation is homogeneous of degree one in the load */
    util(&cfg, 0xFu, 2.6e5, 0.0, 0.0, &lo, &up);
    assert_true(fabs((double)up - 1.0) <= U_RTOL);
}

/* Removing a thruster never lowers the utilisation (the remaining set is a subset); the bracket holds. */
static void test_failure_monotone(void **state)
{
    dp_ctrl_cfg_t cfg;
    dp_real_t lo0;
    dp_real_t up0;
    unsigned k;
    (void)state;
    ref_cfg(&cfg);
    util(&cfg, 0xFu, 4.0e4, -3.0e4, 1.5e6, &lo0, &up0);
    for (k = 0u; k < 4u; ++k) {
        dp_real_t lo;
        dp_real_t up;
        util(&cfg, 0xFu & ~(1u << k), 4.0e4, -3.0e4, 1.5e6, &lo, &up);
        assert_true((double)lo <= (double)up * (1.0 + 1e-6));
        assert_true((double)up >= (double)lo0 * (1.0 - U_RTOL));
        assert_true((double)up - (double)lo <= 1e-2 * (double)up);
    }
}

static void test_degenerate(void **state)
{
    dp_ctrl_cfg_t cfg;
    dp_real_t lo;
    dp_real_t up;
    dp_vec3_t tau;
    (void)state;
    ref_cfg(&cfg);
    util(&cfg, 0xFu, 0.0, 0.0, 0.0, &lo, &up);
    assert_true((double)up == 0.0 && (double)lo == 0.0);
    util(&cfg, 0x0u, 1.0e4, 0.0, 0.0, &lo, &up);
    assert_true((double)up == (double)DP_CONSEQ_UTIL_MAX);
    util(&cfg, 0x1u, 1.0e4, 1.0e3, 1.0e5, &lo, &up); /* one azimuth: rank 2 */
    assert_true((double)up == (double)DP_CONSEQ_UTIL_MAX);
    tau[0] = tu_nan();
    tau[1] = tau[2] = DP_R(0.0);
    assert_int_equal(dp_conseq_util(&cfg.alloc, 0xFu, tau, 8u, &lo, &up), DP_ERR_NANINF);
    assert_int_equal(dp_conseq_util(&cfg.alloc, 0xFu, tau, 0u, &lo, &up), DP_ERR_INVAL);
    assert_int_equal(dp_conseq_util(NULL, 0xFu, tau, 8u, &lo, &up), DP_ERR_INVAL);
}

static void conseq_cfg(dp_conseq_cfg_t *c)
{
    c->enable = 1;
    c->tau_f_s = DP_R(1.0);
    c->margin = DP_R(0.0);
    c->util_on = DP_R(1.0);
    c->util_off = DP_R(0.8);
    c->n_iter = 4u;
    c->iter_case = 24u;
}

static void test_validation(void **state)
{
    dp_conseq_cfg_t c;
    dp_conseq_cfg_t bad;
    dp_conseq_t s;
    dp_conseq_t before;
    (void)state;
    conseq_cfg(&c);
    assert_int_equal(dp_conseq_check_cfg(&c, DP_R(0.1)), DP_OK);
    assert_int_equal(dp_conseq_init(&s, &c, DP_R(0.1)), DP_OK);
    assert_int_equal(s.out.worst, DP_CONSEQ_NONE);
    memcpy(&before, &s, sizeof(s));
#define REFUSE(field, val, err)                                                                                       \
    do {                                                                                                              \
        bad = c;                                                                                                      \
        bad.field = (val);                                                                                            \
        assert_int_equal(dp_conseq_check_cfg(&bad, DP_R(0.1)), (err));                                                \
        assert_int_equal(dp_conseq_retune(&s, &bad), (err));                                                          \
        assert_memory_equal(&s, &before, sizeof(s));                                                                  \
    } while (0)
    REFUSE(enable, 2, DP_ERR_INVAL);
    REFUSE(tau_f_s, DP_R(0.05), DP_ERR_INVAL); /* below dt */
    REFUSE(tau_f_s, tu_nan(), DP_ERR_NANINF);
    REFUSE(margin, DP_R(-0.1), DP_ERR_INVAL);
    REFUSE(margin, DP_R(11.0), DP_ERR_INVAL);
    REFUSE(util_on, DP_R(0.0), DP_ERR_INVAL);
    REFUSE(util_off, DP_R(1.1), DP_ERR_INVAL);
    REFUSE(n_iter, 0u, DP_ERR_INVAL);
    REFUSE(n_iter, (uint16_t)(DP_CONSEQ_ITER_MAX + 1), DP_ERR_INVAL);
    REFUSE(iter_case, 3u, DP_ERR_INVAL); /* < n_iter */
    REFUSE(iter_case, (uint16_t)(DP_CONSEQ_ITER_MAX + 1), DP_ERR_INVAL);
#undef REFUSE
    assert_int_equal(dp_conseq_check_cfg(NULL, DP_R(0.1)), DP_ERR_INVAL);
    assert_int_equal(dp_conseq_check_cfg(&c, DP_R(0.0)), DP_ERR_INVAL);
}

/* Constant load: every sweep ends within (n + 1) iter_case / n_iter periods and names the same worst failure; the
 * latched value equals dp_conseq_util's for that failure; the alarm follows util_on / util_off. */
static void test_schedule_and_alarm(void **state)
{
    dp_ctrl_cfg_t cfg;
    dp_conseq_cfg_t c;
    dp_conseq_t s;
    dp_conseq_out_t o;
    dp_vec3_t d;
    dp_real_t lo;
    dp_real_t up;
    dp_real_t worst_ref = DP_R(0.0);
    const double load[3] = {-3.0e4, 5.0e4, -1.0e6}; /* d_hat: the thrusters must produce its negative */
    double scale;
    unsigned k;
    unsigned it;
    (void)state;
    ref_cfg(&cfg);
    conseq_cfg(&c);
    for (k = 0u; k < 4u; ++k) {
        util(&cfg, 0xFu & ~(1u << k), -load[0], -load[1], -load[2], &lo, &up);
        worst_ref = (up > worst_ref) ? up : worst_ref;
    }
    assert_true(worst_ref > DP_R(0.0));
    assert_int_equal(dp_conseq_init(&s, &c, DP_R(0.1)), DP_OK);
    dp_conseq_set_thrusters(&s, &cfg.alloc);
    {
        /* levels: 0.5, 1.2, 0.9 (inside the band: held), 0.6 of the alarm threshold */
        const double lv[4] = {0.5, 1.2, 0.9, 0.6};
        const unsigned want[4] = {0u, 1u, 1u, 0u};
        unsigned j;
        for (j = 0u; j < 4u; ++j) {
            scale = lv[j] / (double)worst_ref;
            d[0] = (dp_real_t)(load[0] * scale);
            d[1] = (dp_real_t)(load[1] * scale);
            d[2] = (dp_real_t)(load[2] * scale);
            for (it = 0u; it < 300u; ++it) { /* 30 s = 30 filter time constants */
                const uint32_t n_before = s.n_cases;
                dp_conseq_step(&s, d, 0xFu, &o);
                assert_true(s.n_cases - n_before <= 2u); /* a case ends per period at most (+ a zero-load one) */
            }
            assert_int_equal(o.alarm, want[j]);
            assert_true(o.worst < 4u);
            assert_true(fabs((double)o.util_worst - lv[j]) <= U_RTOL * lv[j]);
            assert_true((double)o.util_worst_lo <= (double)o.util_worst);
        }
    }
    assert_int_equal(s.n_alarm, 1u);
    /* disabled: the report is cleared, nothing runs */
    c.enable = 0;
    assert_int_equal(dp_conseq_retune(&s, &c), DP_OK);
    dp_conseq_step(&s, d, 0xFu, &o);
    assert_int_equal(o.worst, DP_CONSEQ_NONE);
    assert_true((double)o.util_worst == 0.0);
}

/* Black box: dp_ctrl_step's commands and every pre-existing output are identical with the analysis on and off. */
static void test_observes_only(void **state)
{
    static dp_ctrl_t a;
    static dp_ctrl_t b;
    dp_ctrl_cfg_t cfg;
    dp_ctrl_in_t in;
    dp_ctrl_out_t oa;
    dp_ctrl_out_t ob;
    unsigned k;
    unsigned i;
    (void)state;
    ref_cfg(&cfg);
    cfg.conseq.enable = 1;
    assert_int_equal(dp_ctrl_init(&a, &cfg), DP_OK);
    cfg.conseq.enable = 0;
    assert_int_equal(dp_ctrl_init(&b, &cfg), DP_OK);
    memset(&in, 0, sizeof(in));
    in.eta[0] = DP_R(4.0);
    in.eta[1] = DP_R(-3.0);
    in.eta[2] = DP_R(0.1);
    in.avail_mask = 0xFu;
    for (k = 0u; k < 400u; ++k) {
        in.avail_mask = (k < 200u) ? 0xFu : 0x7u; /* a real failure half way */
        assert_int_equal(dp_ctrl_step(&a, &in, &oa), DP_OK);
        assert_int_equal(dp_ctrl_step(&b, &in, &ob), DP_OK);
        assert_memory_equal(oa.f_cmd_N, ob.f_cmd_N, sizeof(oa.f_cmd_N));
        assert_memory_equal(oa.alpha_cmd_rad, ob.alpha_cmd_rad, sizeof(oa.alpha_cmd_rad));
        assert_memory_equal(oa.tau_c, ob.tau_c, sizeof(oa.tau_c));
        assert_memory_equal(oa.d_hat, ob.d_hat, sizeof(oa.d_hat));
        assert_int_equal(oa.flags, ob.flags);
        for (i = 0u; i < 4u; ++i) {
            in.f_fb_N[i] = oa.f_cmd_N[i];
            in.alpha_fb_rad[i] = oa.alpha_cmd_rad[i];
        }
    }
    assert_int_equal(ob.conseq_worst, DP_CONSEQ_NONE);
    assert_true(oa.conseq_worst < 3u); /* thruster 3 has failed: one of the others is the worst next failure */
    assert_true(a.conseq.n_cases > 0u);
    assert_int_equal(b.conseq.n_cases, 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_closed_form_intact),
        cmocka_unit_test(test_failure_monotone),
        cmocka_unit_test(test_degenerate),
        cmocka_unit_test(test_validation),
        cmocka_unit_test(test_schedule_and_alarm),
        cmocka_unit_test(test_observes_only),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
