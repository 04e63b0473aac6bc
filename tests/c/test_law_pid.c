/**
 * @file test_law_pid.c
 * @brief Tests of the DP PID law kind of dp_law.c (DP_LAW_PID, D-LAW-6; docs/equations.md "DP PID"):
 *          tau_c = -R^T(psi) (Kp e + Ki z) - Kd (nu - R^T eta_d_dot) - g_ff R^T(psi) b_hat,  z = int e dt
 *        against an independent double-precision evaluation of the same formula, the heading wrap, the
 *        configuration refusal (state untouched), the anti-windup (clamp, hold mask of dp_law_pid_hold) and a
 *        closed loop on the paper's ship under a constant earth-fixed load: the integral removes the offset
 *        without the feed-forward, and an exact feed-forward of the load removes it with Ki = 0.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "dp_law.h"
#include "dp_math.h"
#include "dp_model.h"
#include "helpers.h"

#if DP_REAL_DOUBLE
#define PID_RTOL 1e-12
#else
#define PID_RTOL 2e-6
#endif

static void set3(dp_vec3_t v, double a, double b, double c)
{
    v[0] = (dp_real_t)a;
    v[1] = (dp_real_t)b;
    v[2] = (dp_real_t)c;
}

/* The paper's ship (section 4). */
static void paper_model(dp_model_t *m)
{
    tu_paper_model_fill(m);
    assert_int_equal(dp_model_init(m), DP_OK);
}

/* A valid PID configuration: the paper's gains in the paper's fields, the default PID gains (holdfast.toml). */
static void pid_cfg(dp_law_cfg_t *c)
{
    tu_paper_law_cfg(c, DP_LAW_PID);
    set3(c->tau_max, 1.0e7, 1.0e7, 1.0e9);
    set3(c->pid_Kp, 3.623e4, 4.920e4, 2.658e7);
    set3(c->pid_Ki, 1.630e2, 2.214e2, 1.993e5);
    set3(c->pid_Kd, 9.655e5, 1.311e6, 4.249e8);
    c->pid_ff = DP_R(0.8);
}

/* Reference: the formula of dp_law.h in double, written out element by element. */
static void pid_ref(const dp_law_cfg_t *c, const double *eta, const double *nu, const double *eta_d,
                    const double *eta_d_dot, const double *b, const double *z, double *tau)
{
    const double cs = cos(eta[2]);
    const double sn = sin(eta[2]);
    double e[3];
    double p[3];
    double ev[3];
    int i;
    e[0] = eta[0] - eta_d[0];
    e[1] = eta[1] - eta_d[1];
    e[2] = fmod(eta[2] - eta_d[2] + 3.0 * 3.14159265358979323846, 2.0 * 3.14159265358979323846) -
           3.14159265358979323846;
    for (i = 0; i < 3; ++i) {
        p[i] = (double)c->pid_Kp[i] * e[i] + (double)c->pid_Ki[i] * z[i];
    }
    ev[0] = nu[0] - (cs * eta_d_dot[0] + sn * eta_d_dot[1]);
    ev[1] = nu[1] - (-sn * eta_d_dot[0] + cs * eta_d_dot[1]);
    ev[2] = nu[2] - eta_d_dot[2];
    tau[0] = -(cs * p[0] + sn * p[1]) - (double)c->pid_Kd[0] * ev[0] - (double)c->pid_ff * (cs * b[0] + sn * b[1]);
    tau[1] = -(-sn * p[0] + cs * p[1]) - (double)c->pid_Kd[1] * ev[1] - (double)c->pid_ff * (-sn * b[0] + cs * b[1]);
    tau[2] = -p[2] - (double)c->pid_Kd[2] * ev[2] - (double)c->pid_ff * b[2];
}

static void fill_in(dp_law_in_t *in, const double *eta, const double *nu, const double *eta_d, const double *eta_d_dot,
                    const double *b)
{
    memset(in, 0, sizeof(*in));
    set3(in->eta, eta[0], eta[1], eta[2]);
    set3(in->nu, nu[0], nu[1], nu[2]);
    set3(in->eta_d, eta_d[0], eta_d[1], eta_d[2]);
    set3(in->eta_d_dot, eta_d_dot[0], eta_d_dot[1], eta_d_dot[2]);
    set3(in->b_hat, b[0], b[1], b[2]);
    in->dt_s = DP_R(0.1);
}

static void test_pid_against_reference(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_t l;
    dp_law_in_t in;
    dp_law_signals_t sig;
    double z[3] = {0.0, 0.0, 0.0};
    int k;
    int i;
    (void)state;
    paper_model(&m);
    pid_cfg(&c);
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
    for (k = 0; k < 60; ++k) {
        /* deterministic sweep: headings over the whole circle (the error wraps), setpoint moving every other row */
        const double th = 0.37 * k;
        const double eta[3] = {10.0 + 3.0 * sin(th), -4.0 + 2.0 * cos(1.3 * th), remainder(th, 6.283185307179586)};
        const double nu[3] = {0.2 * cos(th), -0.15 * sin(0.7 * th), 0.004 * sin(th)};
        const double eta_d[3] = {9.0, -3.5, remainder(2.9 - th, 6.283185307179586)};
        const double eta_d_dot[3] = {(k % 2) ? 0.1 : 0.0, (k % 2) ? -0.05 : 0.0, 0.0};
        const double b[3] = {2.0e4 * cos(0.2 * th), -1.0e4, 3.0e5 * sin(th)};
        double want[3];
        double e2;
        fill_in(&in, eta, nu, eta_d, eta_d_dot, b);
        dp_law_compute(&l, &in, &sig);
        pid_ref(&c, eta, nu, eta_d, eta_d_dot, b, z, want);
        for (i = 0; i < 3; ++i) {
            /* scale: the largest term summed into tau_c_i */
            const double scale = fabs((double)c.pid_Kp[i]) * 4.0 + fabs((double)c.pid_Kd[i]) * 0.3 + 3.0e5 + 1.0;
            if (!(fabs((double)sig.tau_c[i] - want[i]) <= PID_RTOL * (fabs(want[i]) + scale))) {
                fprintf(stderr, "row %d tau_c[%d] = %.12g, ref %.12g\n", k, i, (double)sig.tau_c[i], want[i]);
                fail();
            }
            assert_float_equal((double)sig.s_v[i], z[i], 0.0); /* s_v reports z */
        }
        /* e_psi wrapped to [-pi, pi) */
        e2 = (double)sig.e_eta[2];
        assert_true(e2 >= -3.1416 && e2 <= 3.1416);
        assert_int_equal(sig.int_hold, 0);
        assert_int_equal(sig.tau_clamped, 0);
        assert_int_equal(dp_law_update(&l, &sig, DP_R(0.1)), DP_OK);
        for (i = 0; i < 3; ++i) {
            z[i] += 0.1 * (double)sig.e_eta[i];
            assert_float_equal((double)l.pid_z[i], z[i], 1e-4 * (fabs(z[i]) + 1.0));
            z[i] = (double)l.pid_z[i]; /* follow the float state */
        }
    }
}

static void test_pid_config_refused_state_untouched(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_cfg_t bad;
    dp_law_t l;
    dp_law_t before;
    (void)state;
    paper_model(&m);
    pid_cfg(&c);
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
    set3(l.pid_z, 1.0, -2.0, 0.25);
    memcpy(&before, &l, sizeof(l));
#define REFUSE(stmt, status)                                                                                      \
    do {                                                                                                          \
        bad = c;                                                                                                  \
        stmt;                                                                                                     \
        assert_int_equal(dp_law_check_cfg(&bad), status);                                                         \
        assert_int_equal(dp_law_retune(&l, &bad), status);                                                        \
        assert_memory_equal(&l, &before, sizeof(l));                                                              \
    } while (0)
    REFUSE(bad.pid_Kp[0] = tu_nan(), DP_ERR_NANINF);
    REFUSE(bad.pid_Ki[2] = tu_nan(), DP_ERR_NANINF);
    REFUSE(bad.pid_ff = tu_nan(), DP_ERR_NANINF);
    REFUSE(bad.pid_Kp[1] = DP_R(-1.0), DP_ERR_INVAL);
    REFUSE(bad.pid_Ki[0] = DP_R(-1e-3), DP_ERR_INVAL);
    REFUSE(bad.pid_Kd[2] = DP_R(2.0e12), DP_ERR_INVAL);
    REFUSE(bad.pid_ff = DP_R(1.01), DP_ERR_INVAL);
    REFUSE(bad.pid_ff = DP_R(-0.01), DP_ERR_INVAL);
    REFUSE(bad.int_max[1] = DP_R(0.0), DP_ERR_INVAL);
    bad = c;
    bad.kind = DP_LAW_FTC; /* valid, but the kind is cold: a running PID is not retuned into the paper's law */
    assert_int_equal(dp_law_check_cfg(&bad), DP_OK);
    assert_int_equal(dp_law_retune(&l, &bad), DP_ERR_COLD);
    assert_memory_equal(&l, &before, sizeof(l));
    REFUSE(bad.kind = (dp_law_kind_t)4, DP_ERR_INVAL);
    /* range-checked only for kind PID (finite always); the paper's kinds accept them */
    bad = c;
    bad.kind = DP_LAW_FTC;
    bad.pid_Kp[1] = DP_R(-1.0);
    bad.pid_ff = DP_R(3.0);
    assert_int_equal(dp_law_check_cfg(&bad), DP_OK);
    bad.pid_Kd[0] = tu_nan();
    assert_int_equal(dp_law_check_cfg(&bad), DP_ERR_NANINF);
    /* bounds are accepted */
    bad = c;
    set3(bad.pid_Ki, 0.0, 0.0, 0.0);
    bad.pid_ff = DP_R(1.0);
    assert_int_equal(dp_law_check_cfg(&bad), DP_OK);
    /* a lowered clamp applies at once */
    bad = c;
    set3(bad.int_max, 0.5, 0.5, 0.1);
    assert_int_equal(dp_law_retune(&l, &bad), DP_OK);
    assert_float_equal((double)l.pid_z[0], 0.5, 0.0);
    assert_float_equal((double)l.pid_z[1], -0.5, 0.0);
    assert_float_equal((double)l.pid_z[2], 0.1, 1e-7);
#undef REFUSE
}

static void test_pid_antiwindup(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_t l;
    dp_law_in_t in;
    dp_law_signals_t sig;
    const double eta[3] = {12.0, 7.0, 0.5};
    const double zero[3] = {0.0, 0.0, 0.0};
    const double eta_d[3] = {10.0, 10.0, 0.4};
    dp_vec3_t r;
    int k;
    int mask;
    (void)state;
    paper_model(&m);
    pid_cfg(&c);
    set3(c.int_max, 5.0, 5.0, 1.0);
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
    fill_in(&in, eta, zero, eta_d, zero, zero);
    /* e = (2, -3, 0.1); the residual r (body) at psi = 0.5: r_e = R(0.5) r */
    dp_law_compute(&l, &in, &sig);
    set3(r, 1.0e4, 0.0, -1.0e5);
    /* r_e = (cos 0.5 * 1e4, sin 0.5 * 1e4, -1e5): e_x r_x > 0 (no hold), e_y r_y < 0 (hold), e_psi r_psi < 0 (hold) */
    mask = dp_law_pid_hold(&sig, DP_R(0.5), r);
    assert_int_equal(mask, 6);
    set3(r, -1.0e4, 0.0, 1.0e5);
    assert_int_equal(dp_law_pid_hold(&sig, DP_R(0.5), r), 1);
    set3(r, 0.0, 0.0, 0.0);
    assert_int_equal(dp_law_pid_hold(&sig, DP_R(0.5), r), 0);
    /* held axes do not integrate */
    sig.int_hold = 6;
    assert_int_equal(dp_law_update(&l, &sig, DP_R(0.1)), DP_OK);
    assert_float_equal((double)l.pid_z[0], 0.2, 1e-6);
    assert_float_equal((double)l.pid_z[1], 0.0, 0.0);
    assert_float_equal((double)l.pid_z[2], 0.0, 0.0);
    /* the clamp bounds z and is counted */
    for (k = 0; k < 100; ++k) {
        dp_law_compute(&l, &in, &sig);
        assert_int_equal(dp_law_update(&l, &sig, DP_R(0.1)), DP_OK);
    }
    assert_float_equal((double)l.pid_z[0], 5.0, 0.0);
    assert_float_equal((double)l.pid_z[1], -5.0, 0.0);
    assert_true(l.n_int_clamped > 0u);
    /* a non-finite error is refused: state unchanged */
    sig.e_eta[1] = tu_nan();
    assert_int_equal(dp_law_update(&l, &sig, DP_R(0.1)), DP_ERR_NANINF);
    assert_float_equal((double)l.pid_z[1], -5.0, 0.0);
    dp_law_reset(&l);
    assert_float_equal((double)l.pid_z[0], 0.0, 0.0);
}

/*
 * Closed loop on the paper's ship (eq. 1, M nu_dot + D nu = tau + R^T(psi) b, semi-implicit Euler at 0.1 s) under a
 * constant earth-fixed load b: the integral removes the offset (g_ff = 0), and so does the exact feed-forward of b
 * with Ki = 0; with neither the offset is b / Kp.
 */
static double closed_loop(double ki_scale, double ff, double b_hat_scale)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_t l;
    dp_law_in_t in;
    dp_law_signals_t sig;
    double eta[3] = {12.0, 8.0, 0.3};
    double nu[3] = {0.0, 0.0, 0.0};
    const double eta_d[3] = {10.0, 10.0, 0.2};
    const double zero[3] = {0.0, 0.0, 0.0};
    const double b[3] = {2.0e4, -1.5e4, 5.0e5};
    const double bh[3] = {b_hat_scale * b[0], b_hat_scale * b[1], b_hat_scale * b[2]};
    int k;
    int i;
    int j;
    paper_model(&m);
    pid_cfg(&c);
    for (i = 0; i < 3; ++i) {
        c.pid_Ki[i] = (dp_real_t)(ki_scale * (double)c.pid_Ki[i]);
    }
    c.pid_ff = (dp_real_t)ff;
    set3(c.int_max, 1.0e4, 1.0e4, 1.0e4);
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
    for (k = 0; k < 6000; ++k) { /* 600 s */
        const double cs = cos(eta[2]);
        const double sn = sin(eta[2]);
        double f[3];
        double acc[3];
        fill_in(&in, eta, nu, eta_d, zero, bh);
        dp_law_compute(&l, &in, &sig);
        assert_int_equal(dp_law_update(&l, &sig, DP_R(0.1)), DP_OK);
        /* f = tau + R^T b - D nu */
        f[0] = (double)sig.tau_c[0] + cs * b[0] + sn * b[1];
        f[1] = (double)sig.tau_c[1] - sn * b[0] + cs * b[1];
        f[2] = (double)sig.tau_c[2] + b[2];
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                f[i] -= (double)m.D[i][j] * nu[j];
            }
        }
        for (i = 0; i < 3; ++i) {
            acc[i] = 0.0;
            for (j = 0; j < 3; ++j) {
                acc[i] += (double)m.Minv[i][j] * f[j];
            }
            nu[i] += 0.1 * acc[i];
        }
        eta[0] += 0.1 * (cs * nu[0] - sn * nu[1]);
        eta[1] += 0.1 * (sn * nu[0] + cs * nu[1]);
        eta[2] += 0.1 * nu[2];
    }
    return sqrt((eta[0] - eta_d[0]) * (eta[0] - eta_d[0]) + (eta[1] - eta_d[1]) * (eta[1] - eta_d[1])) +
           fabs(eta[2] - eta_d[2]);
}

static void test_pid_closed_loop_rejects_a_constant_load(void **state)
{
    double e_int;
    double e_ff;
    double e_none;
    (void)state;
    e_int = closed_loop(1.0, 0.0, 0.0);  /* the integral alone */
    e_ff = closed_loop(0.0, 1.0, 1.0);   /* exact feed-forward alone */
    e_none = closed_loop(0.0, 0.0, 0.0); /* neither: offset b / Kp = (0.55, 0.30 m, 0.019 rad) */
    printf("PID closed loop, constant load (20, -15 kN, 500 kN m), 600 s: |e| integral %.3g, feed-forward %.3g, "
           "neither %.3g\n", e_int, e_ff, e_none);
    assert_true(e_none > 0.5);
    assert_true(e_int < 0.05);
    assert_true(e_ff < 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pid_against_reference),
        cmocka_unit_test(test_pid_config_refused_state_untouched),
        cmocka_unit_test(test_pid_antiwindup),
        cmocka_unit_test(test_pid_closed_loop_rejects_a_constant_load),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
