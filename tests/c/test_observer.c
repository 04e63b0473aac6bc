/**
 * @file test_observer.c
 * @brief White-box tests of dp_observer.c: SMDO (eqs. 7, 8) and ADO (eqs. 7, 8, 16) against the numpy reference
 *        sequences (tests/vectors/obs_*.txt), configuration validation, the L_hat clamp (D-OBS-2), rejection of bad
 *        input, bumpless reset, and the paper's Theorem 1 property on a plant with a constant disturbance.
 *
 * Tolerances. Step check (state re-synchronised to the reference before every step, so a sign flip of a chattering
 * s_do cannot carry over): relative 1e-9 (double) / 1e-4 of the signal scale (float). Free run (the C observer
 * integrates its own state over 300 steps): double only, relative 1e-7 of the signal scale; in float the
 * discontinuous sgn(s_do) lets the two trajectories separate, so only the 50-step mean of d_hat is compared (5 %).
 * Elements whose reference |s_do| is below 1e-6 m/s (a sign float rounding may flip) are checked against the bound
 * |d_hat_i| <= L_i + eps0_i |s_do_i|^r instead.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "dp_math.h"
#include "dp_model.h"
#include "dp_observer.h"
#include "vec_reader.h"
#include "helpers.h"

#if DP_REAL_DOUBLE
#define STEP_RTOL 1e-9
#else
#define STEP_RTOL 1e-4
#endif

static vec_t vec;

static void load_model(dp_model_t *m, const vec_t *v)
{
    int n = 0;
    int i;
    const double *M = vec_param(v, "M", &n);
    const double *D;
    assert_non_null(M);
    assert_int_equal(n, 9);
    D = vec_param(v, "D", &n);
    assert_non_null(D);
    for (i = 0; i < 9; ++i) {
        m->M[i / 3][i % 3] = (dp_real_t)M[i];
        m->D[i / 3][i % 3] = (dp_real_t)D[i];
    }
    assert_int_equal(dp_model_init(m), DP_OK);
}

static void load_cfg(dp_obs_cfg_t *c, const vec_t *v)
{
    int n = 0;
    memset(c, 0, sizeof(*c));
    c->kind = (dp_obs_kind_t)(int)vec_param1(v, "kind");
    tu_set3(c->L_d, vec_param(v, "L_d", &n));
    tu_set3(c->eps0, vec_param(v, "eps0", &n));
    c->r = (dp_real_t)vec_param1(v, "r");
    tu_set3(c->K0, vec_param(v, "K0", &n));
    tu_set3(c->L_hat0, vec_param(v, "L_hat0", &n));
    tu_set3(c->L_hat_max, vec_param(v, "L_hat_max", &n));
}

static void paper_cfg(dp_obs_cfg_t *c, dp_obs_kind_t kind)
{
    const dp_vec3_t Ld = {DP_R(1.3e4), DP_R(0.2e4), DP_R(1.0e4)};
    const dp_vec3_t lmax = {DP_R(5.0e5), DP_R(5.0e5), DP_R(2.0e7)};
    int i;
    memset(c, 0, sizeof(*c));
    c->kind = kind;
    for (i = 0; i < 3; ++i) {
        c->L_d[i] = Ld[i];
        c->eps0[i] = DP_R(8.0);
        c->K0[i] = DP_R(1.5);
        c->L_hat_max[i] = lmax[i];
    }
    c->r = DP_R(0.6);
}

static void paper_model(dp_model_t *m)
{
    tu_paper_model_fill(m);
    assert_int_equal(dp_model_init(m), DP_OK);
}

/* |got - want| <= rtol * scale (+ a tiny absolute floor) */
static int close_scaled(double got, double want, double scale, double rtol)
{
    return fabs(got - want) <= rtol * scale + 1e-300;
}

/* ---- reference sequences --------------------------------------------------------------------------------- */

static void run_sequence(const char *path)
{
    static dp_model_t model;
    dp_obs_cfg_t cfg;
    dp_obs_t obs;
    int c_nu, c_tau, c_xi, c_L, c_s, c_d, c_xin, c_Ln, c_cl;
    int k, i;
    int n_bad = 0;
    int n_sign_masked = 0;
    uint32_t n_clamp_ref = 0;
    double worst_step = 0.0;
    double d_scale = 0.0;
    double xi_scale = 0.0;
    double L_scale = 0.0;

    assert_int_equal(vec_load(&vec, path), 0);
    load_model(&model, &vec);
    load_cfg(&cfg, &vec);
    assert_int_equal(dp_obs_init(&obs, &cfg, &model), DP_OK);
    c_nu = vec_col_req(&vec, "nu0");
    c_tau = vec_col_req(&vec, "tau_T0");
    c_xi = vec_col_req(&vec, "xi0");
    c_L = vec_col_req(&vec, "L_hat0");
    c_s = vec_col_req(&vec, "s_do0");
    c_d = vec_col_req(&vec, "d_hat0");
    c_xin = vec_col_req(&vec, "xi_next0");
    c_Ln = vec_col_req(&vec, "L_hat_next0");
    c_cl = vec_col_req(&vec, "clamped");
    for (k = 0; k < vec.n_rows; ++k) {
        for (i = 0; i < 3; ++i) {
            d_scale = fmax(d_scale, fabs(vec.data[k][c_d + i]));
            xi_scale = fmax(xi_scale, fabs(vec.data[k][c_xin + i]));
            L_scale = fmax(L_scale, fabs(vec.data[k][c_Ln + i]));
        }
    }
    L_scale = fmax(L_scale, 1.0);

    /* step check: state taken from the reference before every step */
    for (k = 0; k < vec.n_rows; ++k) {
        const double *row = vec.data[k];
        dp_vec3_t nu, tau, s, d;
        uint32_t before = obs.n_lhat_clamped;
        tu_set3(nu, row + c_nu);
        tu_set3(tau, row + c_tau);
        tu_set3(obs.xi, row + c_xi);
        tu_set3(obs.L_hat, row + c_L);
        dp_obs_output(&obs, nu, s, d);
        dp_obs_update(&obs, nu, tau, (dp_real_t)vec_param1(&vec, "dt"));
        for (i = 0; i < 3; ++i) {
            const double L = cfg.kind == DP_OBS_ADO ? row[c_L + i] : (double)cfg.L_d[i];
            int ok = close_scaled((double)s[i], row[c_s + i], xi_scale, STEP_RTOL);
            if (fabs(row[c_s + i]) < 1e-6) {
                /* sign may legitimately differ: bound check instead */
                ok = ok && fabs((double)d[i]) <= L + (double)cfg.eps0[i] * pow(fabs(row[c_s + i]) + 1e-6, 0.6) + 1e-3;
                ++n_sign_masked;
            } else {
                ok = ok && close_scaled((double)d[i], row[c_d + i], d_scale, STEP_RTOL);
                ok = ok && close_scaled((double)obs.xi[i], row[c_xin + i], xi_scale, STEP_RTOL);
                ok = ok && close_scaled((double)obs.L_hat[i], row[c_Ln + i], L_scale, STEP_RTOL);
                worst_step = fmax(worst_step, fabs((double)d[i] - row[c_d + i]) / d_scale);
            }
            if (!ok) {
                fprintf(stderr, "%s step %d axis %d: s %.9g/%.9g d %.9g/%.9g xi %.9g/%.9g L %.9g/%.9g\n", path, k, i,
                        (double)s[i], row[c_s + i], (double)d[i], row[c_d + i], (double)obs.xi[i], row[c_xin + i],
                        (double)obs.L_hat[i], row[c_Ln + i]);
                ++n_bad;
            }
        }
        if (row[c_cl] > 0.5) {
            ++n_clamp_ref;
            assert_int_equal(obs.n_lhat_clamped, before + 1u);
        } else if (fabs(row[c_s]) > 1e-6 && fabs(row[c_s + 1]) > 1e-6 && fabs(row[c_s + 2]) > 1e-6) {
            assert_int_equal(obs.n_lhat_clamped, before);
        }
    }
    printf("%s: %d steps, step check worst |d_hat| error %.3g of scale %.3g N, %d sign-masked elements, "
           "%u clamp steps\n", path, vec.n_rows, worst_step, d_scale, n_sign_masked, (unsigned)n_clamp_ref);
    assert_int_equal(n_bad, 0);

    /* free run from the initial state */
    assert_int_equal(dp_obs_init(&obs, &cfg, &model), DP_OK);
    {
        double worst_free = 0.0;
        double mean_c[3] = {0, 0, 0};
        double mean_r[3] = {0, 0, 0};
        const int n_mean = 50;
        for (k = 0; k < vec.n_rows; ++k) {
            const double *row = vec.data[k];
            dp_vec3_t nu, tau, s, d;
            tu_set3(nu, row + c_nu);
            tu_set3(tau, row + c_tau);
            dp_obs_output(&obs, nu, s, d);
            dp_obs_update(&obs, nu, tau, (dp_real_t)vec_param1(&vec, "dt"));
            for (i = 0; i < 3; ++i) {
                worst_free = fmax(worst_free, fabs((double)d[i] - row[c_d + i]) / d_scale);
                if (k >= vec.n_rows - n_mean) {
                    mean_c[i] += (double)d[i] / n_mean;
                    mean_r[i] += row[c_d + i] / n_mean;
                }
            }
        }
        printf("%s: free run worst |d_hat| error %.3g of scale; last-%d-step mean d_hat C (%.6g %.6g %.6g) "
               "ref (%.6g %.6g %.6g)\n", path, worst_free, n_mean, mean_c[0], mean_c[1], mean_c[2], mean_r[0],
               mean_r[1], mean_r[2]);
#if DP_REAL_DOUBLE
        assert_true(worst_free < 1e-7);
#else
        for (i = 0; i < 3; ++i) {
            assert_true(fabs(mean_c[i] - mean_r[i]) <= 0.05 * fabs(mean_r[i]) + 0.02 * d_scale);
        }
#endif
    }
}

static void test_smdo_vectors(void **state)
{
    (void)state;
    run_sequence("tests/vectors/obs_smdo.txt");
}

static void test_ado_vectors(void **state)
{
    (void)state;
    run_sequence("tests/vectors/obs_ado.txt");
}

static void test_ado_clamp_vectors(void **state)
{
    (void)state;
    run_sequence("tests/vectors/obs_ado_clamp.txt");
}

/* ---- configuration --------------------------------------------------------------------------------------- */

static void test_init_validation(void **state)
{
    static dp_model_t m;
    dp_obs_cfg_t c;
    dp_obs_t o;
    (void)state;
    paper_model(&m);
    paper_cfg(&c, DP_OBS_ADO);
    assert_int_equal(dp_obs_init(NULL, &c, &m), DP_ERR_INVAL);
    assert_int_equal(dp_obs_init(&o, NULL, &m), DP_ERR_INVAL);
    assert_int_equal(dp_obs_init(&o, &c, NULL), DP_ERR_INVAL);
    assert_int_equal(dp_obs_init(&o, &c, &m), DP_OK);
    assert_true(o.L_hat[0] == DP_R(0.0) && o.xi[2] == DP_R(0.0));
    paper_cfg(&c, DP_OBS_SMDO);
    assert_int_equal(dp_obs_init(&o, &c, &m), DP_OK);
    assert_true(o.L_hat[0] == c.L_d[0]);

#define EXPECT(field_stmt, kind, status)                                                                          \
    do {                                                                                                          \
        paper_cfg(&c, kind);                                                                                      \
        field_stmt;                                                                                               \
        memset(&o, 0xA5, sizeof(o));                                                                              \
        assert_int_equal(dp_obs_init(&o, &c, &m), status);                                                        \
    } while (0)
    EXPECT(c.kind = (dp_obs_kind_t)3, DP_OBS_ADO, DP_ERR_INVAL);
    EXPECT(c.kind = (dp_obs_kind_t)-1, DP_OBS_ADO, DP_ERR_INVAL);
    EXPECT(c.L_d[1] = DP_R(-1.0), DP_OBS_SMDO, DP_ERR_INVAL);
    EXPECT(c.L_d[1] = DP_R(1.1e9), DP_OBS_SMDO, DP_ERR_INVAL);
    EXPECT(c.L_d[1] = DP_R(1.0e9), DP_OBS_SMDO, DP_OK);
    EXPECT(c.L_d[1] = DP_R(0.0), DP_OBS_SMDO, DP_OK);
    EXPECT(c.L_d[0] = tu_nan(), DP_OBS_SMDO, DP_ERR_NANINF);
    EXPECT(c.eps0[2] = DP_R(-1e-6), DP_OBS_SMDO, DP_ERR_INVAL);
    EXPECT(c.eps0[2] = DP_R(2e12), DP_OBS_SMDO, DP_ERR_INVAL);
    EXPECT(c.eps0[2] = tu_nan(), DP_OBS_SMDO, DP_ERR_NANINF);
    EXPECT(c.r = DP_R(0.0), DP_OBS_SMDO, DP_ERR_INVAL);
    EXPECT(c.r = DP_R(1.0), DP_OBS_SMDO, DP_OK);
    EXPECT(c.r = DP_R(1.0001), DP_OBS_SMDO, DP_ERR_INVAL);
    EXPECT(c.r = tu_nan(), DP_OBS_SMDO, DP_ERR_NANINF);
    EXPECT(c.K0[0] = DP_R(0.0), DP_OBS_ADO, DP_ERR_INVAL);
    EXPECT(c.K0[0] = DP_R(0.0), DP_OBS_SMDO, DP_OK); /* K0 only used by ADO */
    EXPECT(c.K0[0] = DP_R(1.1e3), DP_OBS_ADO, DP_ERR_INVAL);
    EXPECT(c.K0[0] = tu_nan(), DP_OBS_SMDO, DP_ERR_NANINF);
    EXPECT(c.L_hat0[1] = DP_R(-1.0), DP_OBS_ADO, DP_ERR_INVAL);
    EXPECT(c.L_hat0[1] = DP_R(6.0e5), DP_OBS_ADO, DP_ERR_INVAL); /* above L_hat_max */
    EXPECT(c.L_hat_max[2] = DP_R(0.0), DP_OBS_ADO, DP_ERR_INVAL);
    EXPECT(c.L_hat_max[2] = tu_nan(), DP_OBS_ADO, DP_ERR_NANINF);
#undef EXPECT
}

/* ---- behaviour ------------------------------------------------------------------------------------------- */

static void test_none_kind(void **state)
{
    static dp_model_t m;
    dp_obs_cfg_t c;
    dp_obs_t o;
    const dp_vec3_t nu = {DP_R(0.3), DP_R(-0.1), DP_R(0.01)};
    const dp_vec3_t tau = {DP_R(1e4), DP_R(2e4), DP_R(3e5)};
    dp_vec3_t s, d;
    (void)state;
    paper_model(&m);
    paper_cfg(&c, DP_OBS_NONE);
    assert_int_equal(dp_obs_init(&o, &c, &m), DP_OK);
    dp_obs_update(&o, nu, tau, DP_R(0.1));
    dp_obs_output(&o, nu, s, d);
    assert_true(s[0] == DP_R(0.0) && s[1] == DP_R(0.0) && s[2] == DP_R(0.0));
    assert_true(d[0] == DP_R(0.0) && d[1] == DP_R(0.0) && d[2] == DP_R(0.0));
    assert_true(o.xi[0] == DP_R(0.0));
}

static void test_reset_and_reject(void **state)
{
    static dp_model_t m;
    dp_obs_cfg_t c;
    dp_obs_t o;
    dp_obs_t keep;
    const dp_vec3_t nu = {DP_R(0.3), DP_R(-0.1), DP_R(0.01)};
    dp_vec3_t bad = {DP_R(0.3), DP_R(-0.1), DP_R(0.01)};
    const dp_vec3_t tau = {DP_R(1e4), DP_R(2e4), DP_R(3e5)};
    dp_vec3_t s, d;
    (void)state;
    paper_model(&m);
    paper_cfg(&c, DP_OBS_ADO);
    c.L_hat0[0] = DP_R(100.0);
    assert_int_equal(dp_obs_init(&o, &c, &m), DP_OK);
    dp_obs_update(&o, nu, tau, DP_R(0.1));
    /* bumpless: after reset s_do = 0, so d_hat = 0 whatever L_hat */
    dp_obs_reset(&o, nu);
    dp_obs_output(&o, nu, s, d);
    assert_true(s[0] == DP_R(0.0) && s[1] == DP_R(0.0) && s[2] == DP_R(0.0));
    assert_true(d[0] == DP_R(0.0) && d[1] == DP_R(0.0) && d[2] == DP_R(0.0));
    assert_true(o.L_hat[0] > DP_R(0.0)); /* reset keeps L_hat */
    /* bad input: nothing changes, counted */
    keep = o;
    bad[1] = tu_nan();
    assert_int_equal(dp_obs_update(&o, bad, tau, DP_R(0.1)), DP_ERR_NANINF);
    assert_int_equal(dp_obs_update(&o, nu, bad, DP_R(0.1)), DP_ERR_NANINF);
    assert_int_equal(dp_obs_update(&o, nu, tau, DP_R(0.0)), DP_ERR_INVAL);
    assert_int_equal(dp_obs_update(&o, nu, tau, DP_R(-0.1)), DP_ERR_INVAL);
    assert_int_equal(dp_obs_update(&o, nu, tau, tu_nan()), DP_ERR_INVAL);
    dp_obs_reset(&o, bad);
    assert_int_equal(o.n_rejected, 6u);
    assert_memory_equal(o.xi, keep.xi, sizeof(o.xi));
    assert_memory_equal(o.L_hat, keep.L_hat, sizeof(o.L_hat));
}

/* dp_obs_update_out from this sample's output: bit for bit dp_obs_update; a bad output is refused, nothing changes */
static void test_update_out_equals_update_and_refuses_bad_output(void **state)
{
    static dp_model_t m;
    dp_obs_cfg_t c;
    dp_obs_t a;
    dp_obs_t b;
    dp_obs_t keep;
    dp_vec3_t nu = {DP_R(0.3), DP_R(-0.1), DP_R(0.01)};
    const dp_vec3_t tau = {DP_R(1e4), DP_R(2e4), DP_R(3e5)};
    dp_vec3_t s, d, bad;
    int k;
    (void)state;
    paper_model(&m);
    paper_cfg(&c, DP_OBS_ADO);
    assert_int_equal(dp_obs_init(&a, &c, &m), DP_OK);
    b = a;
    for (k = 0; k < 200; ++k) {
        nu[0] = DP_R(0.3) + DP_R(0.001) * (dp_real_t)(k % 17);
        assert_int_equal(dp_obs_update(&a, nu, tau, DP_R(0.1)), DP_OK);
        dp_obs_output(&b, nu, s, d);
        assert_int_equal(dp_obs_update_out(&b, nu, s, d, tau, DP_R(0.1)), DP_OK);
        assert_memory_equal(a.xi, b.xi, sizeof(a.xi));
        assert_memory_equal(a.L_hat, b.L_hat, sizeof(a.L_hat));
    }
    keep = b;
    memcpy(bad, d, sizeof(bad));
    bad[2] = tu_nan();
    assert_int_equal(dp_obs_update_out(&b, nu, s, bad, tau, DP_R(0.1)), DP_ERR_NANINF);
    assert_int_equal(dp_obs_update_out(&b, nu, bad, d, tau, DP_R(0.1)), DP_ERR_NANINF);
    assert_int_equal(dp_obs_update_out(&b, nu, NULL, d, tau, DP_R(0.1)), DP_ERR_INVAL);
    assert_int_equal(dp_obs_update_out(&b, nu, s, NULL, tau, DP_R(0.1)), DP_ERR_INVAL);
    assert_int_equal(b.n_rejected, keep.n_rejected + 4u);
    assert_memory_equal(b.xi, keep.xi, sizeof(b.xi));
    assert_memory_equal(b.L_hat, keep.L_hat, sizeof(b.L_hat));
}

static void test_lhat_clamp_bounds(void **state)
{
    static dp_model_t m;
    dp_obs_cfg_t c;
    dp_obs_t o;
    dp_vec3_t nu = {DP_R(1.0), DP_R(1.0), DP_R(0.1)};
    const dp_vec3_t tau = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    int k;
    (void)state;
    paper_model(&m);
    paper_cfg(&c, DP_OBS_ADO);
    assert_int_equal(dp_obs_init(&o, &c, &m), DP_OK);
    /* a huge |s_do| drives M |s_do| far beyond L_hat_max: the clamp holds it, and counts */
    for (k = 0; k < 20; ++k) {
        dp_obs_update(&o, nu, tau, DP_R(0.1));
        assert_true(o.L_hat[0] >= DP_R(0.0) && o.L_hat[0] <= c.L_hat_max[0]);
        assert_true(o.L_hat[2] >= DP_R(0.0) && o.L_hat[2] <= c.L_hat_max[2]);
    }
    assert_true(o.L_hat[0] == c.L_hat_max[0]);
    assert_true(o.n_lhat_clamped > 0u);
    /* K0 dt > 1 would drive L_hat negative by Euler overshoot: clamped at 0 */
    paper_cfg(&c, DP_OBS_ADO);
    c.K0[0] = DP_R(1.0e3);
    c.L_hat0[0] = DP_R(1.0e3);
    assert_int_equal(dp_obs_init(&o, &c, &m), DP_OK);
    dp_obs_reset(&o, nu);
    dp_obs_update(&o, nu, tau, DP_R(0.1));
    assert_true(o.L_hat[0] == DP_R(0.0));
    assert_int_equal(o.n_lhat_clamped, 1u);
}

/*
 * Theorem 1 (SMDO): with L_d > |d| the estimate error converges. On the plant M nu_dot = tau - D nu + d with a
 * constant d, after the reaching phase |s_do| stays in the discrete band dt (L + |d| + ...) / M and the mean of
 * d_hat equals d.
 */
static void test_smdo_converges_on_constant_disturbance(void **state)
{
    static dp_model_t m;
    dp_obs_cfg_t c;
    dp_obs_t o;
    const double dist[3] = {8.0e3, -1.5e3, 6.0e3};
    double nu[3] = {0.1, 0.0, 0.0};
    double mean[3] = {0, 0, 0};
    double max_s[3] = {0, 0, 0};
    const double dt = 0.1;
    int k, i, sub;
    (void)state;
    paper_model(&m);
    paper_cfg(&c, DP_OBS_SMDO);
    assert_int_equal(dp_obs_init(&o, &c, &m), DP_OK);
    for (k = 0; k < 3000; ++k) {
        dp_vec3_t nu_r, s, d;
        const dp_vec3_t tau = {DP_R(-2.0e3), DP_R(1.0e3), DP_R(0.0)};
        for (i = 0; i < 3; ++i) {
            nu_r[i] = (dp_real_t)nu[i];
        }
        dp_obs_output(&o, nu_r, s, d);
        dp_obs_update(&o, nu_r, tau, (dp_real_t)dt);
        if (k >= 2000) {
            for (i = 0; i < 3; ++i) {
                mean[i] += (double)d[i] / 1000.0;
                max_s[i] = fmax(max_s[i], fabs((double)s[i]));
            }
        }
        for (sub = 0; sub < 10; ++sub) {
            double f[3];
            for (i = 0; i < 3; ++i) {
                f[i] = (double)tau[i] + dist[i] - ((double)m.D[i][0] * nu[0] + (double)m.D[i][1] * nu[1] +
                                                   (double)m.D[i][2] * nu[2]);
            }
            for (i = 0; i < 3; ++i) {
                nu[i] += dt / 10.0 * f[i] / (double)m.M[i][i];
            }
        }
    }
    printf("SMDO constant d: mean d_hat (%.1f %.1f %.1f) vs d (%.1f %.1f %.1f), max |s_do| (%.2e %.2e %.2e)\n",
           mean[0], mean[1], mean[2], dist[0], dist[1], dist[2], max_s[0], max_s[1], max_s[2]);
    for (i = 0; i < 2; ++i) {
        /* L_d = 1.3e4, 2e3 > |d_i|: mean estimate within 2 % */
        assert_true(fabs(mean[i] - dist[i]) < 0.02 * fabs(dist[i]));
        /* discrete sliding band: dt (L + |d| + eps0) / M */
        assert_true(max_s[i] < 2.0 * dt * ((double)c.L_d[i] + fabs(dist[i]) + 8.0) / (double)m.M[i][i]);
    }
    /* yaw: L_d3 = 1e4 > 6e3 also holds; the estimate is within 2 % too */
    assert_true(fabs(mean[2] - dist[2]) < 0.02 * fabs(dist[2]));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_smdo_vectors),
        cmocka_unit_test(test_ado_vectors),
        cmocka_unit_test(test_ado_clamp_vectors),
        cmocka_unit_test(test_init_validation),
        cmocka_unit_test(test_none_kind),
        cmocka_unit_test(test_reset_and_reject),
        cmocka_unit_test(test_update_out_equals_update_and_refuses_bad_output),
        cmocka_unit_test(test_lhat_clamp_bounds),
        cmocka_unit_test(test_smdo_converges_on_constant_disturbance),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
