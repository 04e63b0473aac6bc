/**
 * @file test_law.c
 * @brief White-box tests of dp_law.c: FTC (eqs. 25-34), SFTC (eq. 46) and NITSM (eq. 47) against the numpy
 *        reference (tests/vectors/law.txt: every phi_dot and Theta mode, both NITSM signs), purity of
 *        dp_law_compute, the state updates and their counters, configuration validation, the analytic phi_dot
 *        against a finite difference of phi along the motion, the Theta cancellation identity s_v^T Theta = 1,
 *        and the evidence of docs/deviations.md:
 *          D-LAW-1   the printed phi_dot is unbounded as e_eta -> 0 (sweep), and what it does in a closed loop;
 *          D-LAW-2   the printed Theta term when s_v crosses zero in a closed loop;
 *          D-NITSM-1 eq. (47) as printed (+k1 sigma) is unstable; with -k1 sigma the loop converges.
 *        The closed loops use the paper's ship and gains (section 4.1, station keeping from eta(0) = (20 m, 20 m,
 *        0) to eta_d = (10 m, 10 m, 10 deg), tau_T = tau_c, no environment) on a plant integrated in double.
 *
 * Vector tolerances: |got - ref| <= rtol * (|ref| + scale), with rtol 1e-10 (double) / 2e-5 (float) and scale the
 * row's magnitude of the quantity's inputs: 1 for kinematic signals; |tau_0| + |tau_1| + |D nu| + |d_hat| + 1 N for
 * forces (so a float cancellation between large terms is judged against those terms).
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
#include "vec_reader.h"
#include "helpers.h"

#if DP_REAL_DOUBLE
#define LAW_RTOL 1e-10
#else
#define LAW_RTOL 2e-5
#endif

#define PI_D 3.14159265358979323846

static vec_t vec;

static void set3c(dp_vec3_t v, double a, double b, double c)
{
    v[0] = (dp_real_t)a;
    v[1] = (dp_real_t)b;
    v[2] = (dp_real_t)c;
}

/* K_chi of the eq. (34) term: the ADS's (paper section 4.2), or the vector file's. */
static dp_vec3_t g_kchi = {DP_R(0.58), DP_R(0.45), DP_R(0.25)};

/* dp_law_compute with its inputs as separate vectors (K_chi = g_kchi). */
static void law_eval(const dp_law_t *law, const dp_vec3_t eta, const dp_vec3_t nu, const dp_vec3_t eta_d,
                     const dp_vec3_t eta_d_dot, const dp_vec3_t eta_d_ddot, const dp_vec3_t s_do,
                     const dp_vec3_t d_hat, const dp_vec3_t chi, const dp_vec3_t tau_T, dp_real_t dt_s,
                     dp_law_signals_t *sig)
{
    dp_law_in_t in;
    memcpy(in.eta, eta, sizeof(in.eta));
    memcpy(in.nu, nu, sizeof(in.nu));
    memcpy(in.eta_d, eta_d, sizeof(in.eta_d));
    memcpy(in.eta_d_dot, eta_d_dot, sizeof(in.eta_d_dot));
    memcpy(in.eta_d_ddot, eta_d_ddot, sizeof(in.eta_d_ddot));
    memcpy(in.s_do, s_do, sizeof(in.s_do));
    memcpy(in.d_hat, d_hat, sizeof(in.d_hat));
    memcpy(in.chi, chi, sizeof(in.chi));
    memcpy(in.K_chi, g_kchi, sizeof(in.K_chi));
    memcpy(in.tau_T, tau_T, sizeof(in.tau_T));
    in.dt_s = dt_s;
    dp_law_compute(law, &in, sig);
}

static void paper_model(dp_model_t *m)
{
    tu_paper_model_fill(m);
    assert_int_equal(dp_model_init(m), DP_OK);
}

/* ---- reference vectors ----------------------------------------------------------------------------------- */

typedef struct {
    const char *name;
    double worst; /* worst |got - ref| / (|ref| + scale) */
} err_t;

static int cmp3(err_t *e, const dp_vec3_t got, const double *ref, const double *scale, int row)
{
    int i;
    int ok = 1;
    for (i = 0; i < 3; ++i) {
        const double s = fabs(ref[i]) + scale[i];
        const double d = fabs((double)got[i] - ref[i]);
        e->worst = fmax(e->worst, d / s);
        if (!(d <= LAW_RTOL * s)) {
            fprintf(stderr, "law.txt row %d: %s[%d] = %.12g, ref %.12g\n", row, e->name, i, (double)got[i], ref[i]);
            ok = 0;
        }
    }
    return ok;
}

static void test_law_vectors(void **state)
{
    static dp_model_t model;
    dp_law_cfg_t cfg;
    dp_law_t law;
    int n = 0;
    int i, k;
    int n_bad = 0;
    const double *p;
    const double one[3] = {1.0, 1.0, 1.0};
    err_t errs[18] = {{"e_eta", 0}, {"phi", 0}, {"phi_dot", 0}, {"e_v", 0}, {"e_v_tilde", 0}, {"s_v", 0},
                      {"theta", 0}, {"tau0", 0}, {"tau1", 0}, {"tau_c", 0}, {"e_v_dot", 0}, {"int_sgn'", 0},
                      {"phi_prev'", 0}, {"phi_dot_filt'", 0}, {"tau_s'", 0}, {"nitsm_int'", 0}, {"", 0}, {"", 0}};
    const char *sig_cols[11] = {"e_eta0", "phi0", "phi_dot0", "e_v0", "e_v_tilde0", "s_v0", "theta0", "tau00",
                                "tau10", "tau_c0", "e_v_dot0"};
    const char *st_next[5] = {"int_sgn_next0", "phi_prev_next0", "phi_dot_filt_next0", "tau_s_next0",
                              "nitsm_int_next0"};
    int per_kind[3] = {0, 0, 0};
    (void)state;

    assert_int_equal(vec_load(&vec, "tests/vectors/law.txt"), 0);
    memset(&model, 0, sizeof(model));
    p = vec_param(&vec, "M", &n);
    assert_int_equal(n, 9);
    for (i = 0; i < 9; ++i) {
        model.M[i / 3][i % 3] = (dp_real_t)p[i];
    }
    p = vec_param(&vec, "D", &n);
    for (i = 0; i < 9; ++i) {
        model.D[i / 3][i % 3] = (dp_real_t)p[i];
    }
    assert_int_equal(dp_model_init(&model), DP_OK);
    memset(&cfg, 0, sizeof(cfg));
    tu_set3(cfg.K1, vec_param(&vec, "K1", &n));
    tu_set3(cfg.eps1, vec_param(&vec, "eps1", &n));
    cfg.r1 = (dp_real_t)vec_param1(&vec, "r1");
    tu_set3(cfg.lambda, vec_param(&vec, "lambda", &n));
    cfg.rho = (dp_real_t)vec_param1(&vec, "rho");
    tu_set3(cfg.K2, vec_param(&vec, "K2", &n));
    tu_set3(cfg.eps2, vec_param(&vec, "eps2", &n));
    cfg.r2 = (dp_real_t)vec_param1(&vec, "r2");
    tu_set3(g_kchi, vec_param(&vec, "K_chi", &n));
    tu_set3(cfg.phidot_delta, vec_param(&vec, "phidot_delta", &n));
    cfg.phidot_tau_s = (dp_real_t)vec_param1(&vec, "phidot_tau_s");
    tu_set3(cfg.theta_delta, vec_param(&vec, "theta_delta", &n));
    tu_set3(cfg.nitsm_k1, vec_param(&vec, "k1", &n));
    tu_set3(cfg.nitsm_k2, vec_param(&vec, "k2", &n));
    tu_set3(cfg.nitsm_k3, vec_param(&vec, "k3", &n));
    tu_set3(cfg.nitsm_k4, vec_param(&vec, "k4", &n));
    tu_set3(cfg.tau_max, vec_param(&vec, "tau_max", &n));
    tu_set3(cfg.int_max, vec_param(&vec, "int_max", &n));

    for (k = 0; k < vec.n_rows; ++k) {
        const double *row = vec.data[k];
        dp_vec3_t in[9];
        const char *in_cols[9] = {"eta0", "nu0", "eta_d0", "eta_d_dot0", "eta_d_ddot0", "s_do0", "d_hat0", "chi0",
                                  "tau_T0"};
        dp_law_signals_t sig;
        dp_law_t before;
        const dp_real_t dt = (dp_real_t)row[vec_col_req(&vec, "dt")];
        double fscale[3];
        int ok = 1;
        int j;
        uint32_t c_th, c_pd, c_tc, c_int;

        cfg.kind = (dp_law_kind_t)(int)row[vec_col_req(&vec, "kind")];
        cfg.phidot_mode = (dp_phidot_mode_t)(int)row[vec_col_req(&vec, "phidot_mode")];
        cfg.theta_mode = (dp_theta_mode_t)(int)row[vec_col_req(&vec, "theta_mode")];
        cfg.nitsm_sign = (dp_nitsm_sign_t)(int)row[vec_col_req(&vec, "nitsm_sign")];
        assert_int_equal(dp_law_init(&law, &cfg, &model), DP_OK);
        ++per_kind[cfg.kind];
        for (j = 0; j < 9; ++j) {
            tu_set3(in[j], row + vec_col_req(&vec, in_cols[j]));
        }
        law.have_prev = (int)row[vec_col_req(&vec, "have_prev")];
        tu_set3(law.int_sgn, row + vec_col_req(&vec, "int_sgn0"));
        tu_set3(law.phi_prev, row + vec_col_req(&vec, "phi_prev0"));
        tu_set3(law.phi_dot_filt, row + vec_col_req(&vec, "phi_dot_filt0"));
        tu_set3(law.tau_s, row + vec_col_req(&vec, "tau_s0"));
        tu_set3(law.nitsm_int, row + vec_col_req(&vec, "nitsm_int0"));
        before = law;
        law_eval(&law, in[0], in[1], in[2], in[3], in[4], in[5], in[6], in[7], in[8], dt, &sig);
        /* pure: the state is bit-identical after compute */
        assert_memory_equal(&before, &law, sizeof(law));
        {
            const double *tau0 = row + vec_col_req(&vec, "tau00");
            const double *tau1 = row + vec_col_req(&vec, "tau10");
            for (i = 0; i < 3; ++i) {
                double dnu = 0.0;
                for (j = 0; j < 3; ++j) {
                    dnu += fabs((double)model.D[i][j] * (double)in[1][j]);
                }
                fscale[i] = fabs(tau0[i]) + fabs(tau1[i]) + dnu + fabs((double)in[6][i]) + 1.0;
            }
        }
        {
            /*
             * Theta = 1/(3 s) (or s/(3 delta^2)) amplifies the rounding of s_v, a sum of terms of size s_scale:
             * its scale is s_scale |dTheta/ds|, and the force scale carries that times |e^T J e_v|.
             */
            const double *ref_s = row + vec_col_req(&vec, "s_v0");
            const double *ref_evt = row + vec_col_req(&vec, "e_v_tilde0");
            const double *ref_e = row + vec_col_req(&vec, "e_eta0");
            const double *ref_ev = row + vec_col_req(&vec, "e_v0");
            const double psi = (double)in[0][2];
            const double q = ref_e[0] * (cos(psi) * ref_ev[0] - sin(psi) * ref_ev[1]) +
                             ref_e[1] * (sin(psi) * ref_ev[0] + cos(psi) * ref_ev[1]) + ref_e[2] * ref_ev[2];
            double tscale[3];
            const dp_real_t *got[11] = {sig.e_eta, sig.phi, sig.phi_dot, sig.e_v, sig.e_v_tilde, sig.s_v, sig.theta,
                                        sig.tau0, sig.tau1, sig.tau_c, sig.e_v_dot};
            for (i = 0; i < 3; ++i) {
                const double s_scale = fabs(ref_evt[i]) + fabs((double)cfg.lambda[i] * (double)law.int_sgn[i]) +
                                       fabs((double)in[5][i]) + 1.0;
                const double d = (double)cfg.theta_delta[i];
                const double deriv = (cfg.theta_mode == DP_THETA_REGULARISED && fabs(ref_s[i]) < d)
                                         ? 1.0 / (3.0 * d * d)
                                         : 1.0 / (3.0 * ref_s[i] * ref_s[i] + 1e-300);
                tscale[i] = cfg.theta_mode == DP_THETA_OFF ? 1.0 : s_scale * deriv + 1.0;
                fscale[i] += tscale[i] * fabs(q);
            }
            for (j = 0; j < 11; ++j) {
                const int force = (j >= 7 && j <= 9);
                ok &= cmp3(&errs[j], got[j], row + vec_col_req(&vec, sig_cols[j]),
                           force ? fscale : (j == 6 ? tscale : one), k);
            }
        }
        ok &= sig.tau_clamped == (int)row[vec_col_req(&vec, "tau_clamped")];
        ok &= sig.theta_reg == (int)row[vec_col_req(&vec, "theta_reg")];
        ok &= sig.phidot_reg == (int)row[vec_col_req(&vec, "phidot_reg")];
        if (!ok) {
            fprintf(stderr, "law.txt row %d (kind %d phidot %d theta %d sign %d): flags tc %d/%g th %d/%g pd %d/%g\n",
                    k, cfg.kind, cfg.phidot_mode, cfg.theta_mode, cfg.nitsm_sign, sig.tau_clamped,
                    row[vec_col_req(&vec, "tau_clamped")], sig.theta_reg, row[vec_col_req(&vec, "theta_reg")],
                    sig.phidot_reg, row[vec_col_req(&vec, "phidot_reg")]);
        }
        /* update from the C signals, then compare the states with the reference's */
        c_th = law.n_theta_reg;
        c_pd = law.n_phidot_reg;
        c_tc = law.n_tau_clamped;
        c_int = law.n_int_clamped;
        dp_law_update(&law, &sig, dt);
        {
            const dp_real_t *got[5] = {law.int_sgn, law.phi_prev, law.phi_dot_filt, law.tau_s, law.nitsm_int};
            for (j = 0; j < 5; ++j) {
                if (j == 1 || j == 2) {
                    if (cfg.phidot_mode != DP_PHIDOT_DIFF) {
                        continue; /* the reference leaves them; the C update does not touch them either */
                    }
                }
                ok &= cmp3(&errs[11 + j], got[j], row + vec_col_req(&vec, st_next[j]), j == 3 ? fscale : one, k);
            }
        }
        ok &= (law.n_int_clamped - c_int) == (uint32_t)row[vec_col_req(&vec, "int_clamped")];
        ok &= (law.n_theta_reg - c_th) == (uint32_t)sig.theta_reg;
        ok &= (law.n_phidot_reg - c_pd) == (uint32_t)sig.phidot_reg;
        ok &= (law.n_tau_clamped - c_tc) == (uint32_t)sig.tau_clamped;
        ok &= law.have_prev == (cfg.phidot_mode == DP_PHIDOT_DIFF ? 1 : before.have_prev);
        if (!ok) {
            ++n_bad;
        }
    }
    printf("law.txt: %d rows (FTC %d, SFTC %d, NITSM %d); worst relative error per signal:\n", vec.n_rows,
           per_kind[0], per_kind[1], per_kind[2]);
    for (i = 0; i < 16; ++i) {
        printf("  %-14s %.3g\n", errs[i].name, errs[i].worst);
    }
    assert_int_equal(n_bad, 0);
}

/* ---- configuration --------------------------------------------------------------------------------------- */

static void test_init_validation(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_t l;
    (void)state;
    paper_model(&m);
    tu_paper_law_cfg(&c, DP_LAW_FTC);
    assert_int_equal(dp_law_init(NULL, &c, &m), DP_ERR_INVAL);
    assert_int_equal(dp_law_init(&l, NULL, &m), DP_ERR_INVAL);
    assert_int_equal(dp_law_init(&l, &c, NULL), DP_ERR_INVAL);
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
#define EXPECT(stmt, kind, status)                                                                                 \
    do {                                                                                                           \
        tu_paper_law_cfg(&c, kind);                                                                                       \
        stmt;                                                                                                      \
        assert_int_equal(dp_law_init(&l, &c, &m), status);                                                         \
    } while (0)
    EXPECT(c.kind = (dp_law_kind_t)4, DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.phidot_mode = (dp_phidot_mode_t)3, DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.theta_mode = (dp_theta_mode_t)-1, DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.nitsm_sign = (dp_nitsm_sign_t)2, DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.K1[0] = DP_R(0.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.K1[0] = DP_R(100.0), DP_LAW_FTC, DP_OK);
    EXPECT(c.K1[0] = DP_R(100.5), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.K1[2] = tu_nan(), DP_LAW_FTC, DP_ERR_NANINF);
    EXPECT(c.eps1[1] = DP_R(-0.1), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.eps1[1] = DP_R(0.0), DP_LAW_FTC, DP_OK);
    EXPECT(c.eps1[1] = DP_R(101.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.r1 = DP_R(0.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.r1 = DP_R(1.0), DP_LAW_FTC, DP_OK);
    EXPECT(c.r1 = DP_R(1.5), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.r1 = tu_nan(), DP_LAW_FTC, DP_ERR_NANINF);
    EXPECT(c.lambda[2] = DP_R(-1.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.lambda[2] = DP_R(200.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.rho = DP_R(0.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.rho = DP_R(1.01), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.K2[1] = DP_R(0.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.K2[1] = DP_R(1e3), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.eps2[0] = DP_R(-1.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.eps2[0] = tu_nan(), DP_LAW_FTC, DP_ERR_NANINF);
    EXPECT(c.r2 = DP_R(-0.5), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.r2 = DP_R(2.0), DP_LAW_FTC, DP_ERR_INVAL);
    /* mode-specific fields: range-checked when used, finite always */
    EXPECT(c.phidot_delta[1] = DP_R(0.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT((c.phidot_mode = DP_PHIDOT_PRINTED, c.phidot_delta[1] = DP_R(0.0)), DP_LAW_FTC, DP_OK);
    EXPECT((c.phidot_mode = DP_PHIDOT_PRINTED, c.phidot_delta[1] = tu_nan()), DP_LAW_FTC, DP_ERR_NANINF);
    EXPECT((c.phidot_mode = DP_PHIDOT_DIFF, c.phidot_tau_s = DP_R(-0.1)), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT((c.phidot_mode = DP_PHIDOT_DIFF, c.phidot_tau_s = DP_R(0.0)), DP_LAW_FTC, DP_OK);
    EXPECT(c.phidot_tau_s = DP_R(-0.1), DP_LAW_FTC, DP_OK);
    EXPECT(c.theta_delta[2] = DP_R(-0.001), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT((c.theta_mode = DP_THETA_OFF, c.theta_delta[2] = DP_R(-0.001)), DP_LAW_FTC, DP_OK);
    EXPECT(c.nitsm_k4[0] = DP_R(0.0), DP_LAW_NITSM, DP_ERR_INVAL);
    EXPECT(c.nitsm_k4[0] = DP_R(0.0), DP_LAW_FTC, DP_OK);
    EXPECT(c.nitsm_k1[0] = DP_R(-0.1), DP_LAW_NITSM, DP_ERR_INVAL);
    EXPECT(c.nitsm_k2[1] = DP_R(101.0), DP_LAW_NITSM, DP_ERR_INVAL);
    EXPECT(c.nitsm_k3[2] = DP_R(-1.0), DP_LAW_NITSM, DP_ERR_INVAL);
    EXPECT(c.nitsm_k1[0] = DP_R(0.0), DP_LAW_NITSM, DP_OK);
    EXPECT(c.nitsm_k3[0] = tu_nan(), DP_LAW_FTC, DP_ERR_NANINF);
    EXPECT(c.tau_max[2] = DP_R(0.0), DP_LAW_FTC, DP_ERR_INVAL);
    EXPECT(c.tau_max[2] = tu_nan(), DP_LAW_FTC, DP_ERR_NANINF);
    EXPECT(c.int_max[0] = DP_R(-1.0), DP_LAW_SFTC, DP_ERR_INVAL);
#undef EXPECT
}

/* ---- structural properties ------------------------------------------------------------------------------- */

static void test_sftc_ignores_chi_and_ftc_matches_at_zero(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_t ftc, sftc;
    dp_law_signals_t a, b, z;
    const dp_vec3_t eta = {DP_R(20.0), DP_R(20.0), DP_R(0.0)};
    const dp_vec3_t nu = {DP_R(0.1), DP_R(-0.05), DP_R(0.002)};
    const dp_vec3_t eta_d = {DP_R(10.0), DP_R(10.0), DP_R(0.17453293)};
    const dp_vec3_t zero = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    const dp_vec3_t chi = {DP_R(0.2), DP_R(-0.1), DP_R(0.01)};
    const dp_vec3_t d_hat = {DP_R(1e3), DP_R(-2e3), DP_R(5e4)};
    (void)state;
    /* compared with memcmp: clear the padding first */
    memset(&a, 0, sizeof(a));
    memset(&b, 0, sizeof(b));
    memset(&z, 0, sizeof(z));
    paper_model(&m);
    tu_paper_law_cfg(&c, DP_LAW_SFTC);
    assert_int_equal(dp_law_init(&sftc, &c, &m), DP_OK);
    c.kind = DP_LAW_FTC;
    assert_int_equal(dp_law_init(&ftc, &c, &m), DP_OK);
    law_eval(&sftc, eta, nu, eta_d, zero, zero, zero, d_hat, chi, zero, DP_R(0.1), &a);
    law_eval(&sftc, eta, nu, eta_d, zero, zero, zero, d_hat, zero, zero, DP_R(0.1), &b);
    law_eval(&ftc, eta, nu, eta_d, zero, zero, zero, d_hat, zero, zero, DP_R(0.1), &z);
    /* eq. (46) is eq. (34) with chi = 0: SFTC ignores chi, FTC at chi = 0 is SFTC */
    assert_memory_equal(&a, &b, sizeof(a));
    assert_memory_equal(&a, &z, sizeof(a));
    /* FTC does use chi: e_v_tilde = e_v - chi */
    law_eval(&ftc, eta, nu, eta_d, zero, zero, zero, d_hat, chi, zero, DP_R(0.1), &z);
    assert_true(fabs((double)(z.e_v_tilde[0] - (z.e_v[0] - chi[0]))) < 1e-6);
    /* e_psi is wrapped */
    {
        const dp_vec3_t eta2 = {DP_R(0.0), DP_R(0.0), DP_R(3.0)};
        const dp_vec3_t eta_d2 = {DP_R(0.0), DP_R(0.0), DP_R(-3.0)};
        law_eval(&ftc, eta2, nu, eta_d2, zero, zero, zero, d_hat, chi, zero, DP_R(0.1), &z);
        assert_true(fabs((double)z.e_eta[2] - (6.0 - 2.0 * PI_D)) < 1e-5);
    }
}

/*
 * The analytic phi_dot (REGULARISED outside the floor equals PRINTED) against a central difference of
 * dp_law_virtual along the motion eta(t) = eta + t J(psi) nu (first order), eta_d(t) = eta_d + t eta_d_dot +
 * t^2/2 eta_d_ddot, with psi(t) = psi + t r. Checks eq. (27) differentiated by hand, incl. the dJ^T/dt term.
 */
static void test_phidot_matches_finite_difference(void **state)
{
    dp_law_cfg_t c;
    const double h = 1e-4;
    int k, i, mode;
    double worst = 0.0;
    (void)state;
    tu_paper_law_cfg(&c, DP_LAW_SFTC);
    for (mode = 0; mode < 2; ++mode) {
        c.phidot_mode = mode == 0 ? DP_PHIDOT_PRINTED : DP_PHIDOT_REGULARISED;
        for (k = 0; k < 20; ++k) {
            /* deterministic pseudo-random pose, all |e_i| well above the floor */
            const double psi = -3.0 + 0.3 * k;
            const double eta[3] = {5.0 + k, -7.0 - 0.5 * k, psi};
            const double nu[3] = {0.4 - 0.03 * k, -0.2 + 0.02 * k, 0.01 * (k % 5 - 2)};
            const double etad[3] = {1.0, 2.0, psi - 0.3 - 0.02 * k};
            const double etad_dot[3] = {0.05, -0.02, 0.001 * (k % 3)};
            const double etad_ddot[3] = {0.001, 0.002, -0.0001};
            dp_vec3_t phi_p, phi_m, e_p, e_m, ed_dot_p, ed_dot_m, zero3 = {0, 0, 0};
            dp_vec3_t eta_r, nu_r, ed_r, edd_r, eddd_r;
            double fd[3];
            dp_law_signals_t sig;
            dp_law_t law;
            static dp_model_t m;
            const double cps = cos(psi), sps = sin(psi);
            const double etadot[3] = {cps * nu[0] - sps * nu[1], sps * nu[0] + cps * nu[1], nu[2]};
            int sgn;
            if (DP_REAL_DOUBLE == 0) {
                /* the central difference needs double resolution; the float build is covered by the vectors */
                break;
            }
            for (sgn = -1; sgn <= 1; sgn += 2) {
                const double t = sgn * h;
                dp_real_t psi_t = (dp_real_t)(psi + t * nu[2]);
                dp_vec3_t *e = sgn > 0 ? &e_p : &e_m;
                dp_vec3_t *edd = sgn > 0 ? &ed_dot_p : &ed_dot_m;
                for (i = 0; i < 3; ++i) {
                    (*e)[i] = (dp_real_t)((eta[i] + t * etadot[i]) -
                                          (etad[i] + t * etad_dot[i] + 0.5 * t * t * etad_ddot[i]));
                    (*edd)[i] = (dp_real_t)(etad_dot[i] + t * etad_ddot[i]);
                }
                dp_law_virtual(&c, psi_t, *e, *edd, sgn > 0 ? phi_p : phi_m);
            }
            for (i = 0; i < 3; ++i) {
                fd[i] = ((double)phi_p[i] - (double)phi_m[i]) / (2.0 * h);
                eta_r[i] = (dp_real_t)eta[i];
                nu_r[i] = (dp_real_t)nu[i];
                ed_r[i] = (dp_real_t)etad[i];
                edd_r[i] = (dp_real_t)etad_dot[i];
                eddd_r[i] = (dp_real_t)etad_ddot[i];
            }
            paper_model(&m);
            assert_int_equal(dp_law_init(&law, &c, &m), DP_OK);
            law_eval(&law, eta_r, nu_r, ed_r, edd_r, eddd_r, zero3, zero3, zero3, zero3, DP_R(0.1), &sig);
            assert_int_equal(sig.phidot_reg, 0);
            for (i = 0; i < 3; ++i) {
                const double err = fabs((double)sig.phi_dot[i] - fd[i]);
                worst = fmax(worst, err);
                assert_true(err < 1e-7 + 1e-5 * fabs(fd[i]));
            }
        }
    }
    if (DP_REAL_DOUBLE) {
        printf("phi_dot analytic vs central difference of phi: worst abs error %.3g\n", worst);
    }
}

/* Theta (eq. 34) is built so that s_v^T Theta = 1 (the cancellation of eq. 36-38); regularised == printed outside. */
static void test_theta_identity(void **state)
{
    dp_law_cfg_t c;
    const dp_vec3_t s = {DP_R(0.3), DP_R(-0.02), DP_R(0.5)};
    const dp_vec3_t s_small = {DP_R(0.003), DP_R(0.0), DP_R(-2e-4)};
    dp_vec3_t th_p, th_r;
    (void)state;
    tu_paper_law_cfg(&c, DP_LAW_SFTC);
    c.theta_mode = DP_THETA_PRINTED;
    assert_int_equal(dp_law_theta(&c, s, th_p), 0);
    assert_true(fabs((double)dp_vdot(s, th_p) - 1.0) < 1e-6);
    c.theta_mode = DP_THETA_REGULARISED;
    assert_int_equal(dp_law_theta(&c, s, th_r), 0);
    assert_memory_equal(th_p, th_r, sizeof(th_p));
    /* inside the floor: s / (3 delta^2), continuous at |s| = delta, and 0 at s = 0 */
    assert_int_equal(dp_law_theta(&c, s_small, th_r), 1);
    assert_true(fabs((double)th_r[0] - 0.003 / (3.0 * 1e-4)) < 1e-3);
    assert_true(th_r[1] == DP_R(0.0));
    assert_true(fabs((double)th_r[2] + 2e-4 / (3.0 * 1e-6)) < 1e-1);
    /* printed at exactly 0: 0 (flagged); at a tiny s: saturated, never Inf */
    c.theta_mode = DP_THETA_PRINTED;
    assert_int_equal(dp_law_theta(&c, s_small, th_p), 1);
    assert_true(th_p[1] == DP_R(0.0));
    {
        volatile dp_real_t tiny = DP_R(1e-30);
        dp_vec3_t st = {DP_R(1.0), DP_R(1.0), DP_R(1.0)};
        st[0] = tiny * DP_R(1e-8);
        assert_int_equal(dp_law_theta(&c, st, th_p), 1);
        assert_true(dp_isfinite(th_p[0]) && th_p[0] == DP_R(1.0e30));
    }
    c.theta_mode = DP_THETA_OFF;
    assert_int_equal(dp_law_theta(&c, s, th_p), 0);
    assert_true(th_p[0] == DP_R(0.0) && th_p[1] == DP_R(0.0) && th_p[2] == DP_R(0.0));
}

static void test_update_reject_and_clamps(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_t l, keep;
    dp_law_signals_t sig;
    const dp_vec3_t eta = {DP_R(20.0), DP_R(20.0), DP_R(0.0)};
    const dp_vec3_t nu = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    const dp_vec3_t eta_d = {DP_R(10.0), DP_R(10.0), DP_R(0.17453293)};
    const dp_vec3_t zero = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    int k;
    (void)state;
    paper_model(&m);
    tu_paper_law_cfg(&c, DP_LAW_SFTC);
    c.int_max[0] = DP_R(0.5);
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
    law_eval(&l, eta, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sig);
    keep = l;
    assert_int_equal(dp_law_update(&l, NULL, DP_R(0.1)), DP_ERR_INVAL);
    assert_int_equal(dp_law_update(&l, &sig, DP_R(0.0)), DP_ERR_INVAL);
    assert_int_equal(dp_law_update(&l, &sig, tu_nan()), DP_ERR_INVAL);
    sig.e_v_tilde[1] = tu_nan();
    assert_int_equal(dp_law_update(&l, &sig, DP_R(0.1)), DP_ERR_NANINF);
    /* the integrand dp_law_compute formed (eq. 32) is checked as well */
    law_eval(&l, eta, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sig);
    sig.sg_e_v[0] = tu_nan();
    assert_int_equal(dp_law_update(&l, &sig, DP_R(0.1)), DP_ERR_NANINF);
    assert_int_equal(l.n_rejected, 5u);
    keep.n_rejected = 5u;
    assert_memory_equal(&l, &keep, sizeof(l));
    /* the eq. (32) integral stops at int_max and counts */
    for (k = 0; k < 200; ++k) {
        law_eval(&l, eta, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sig);
        dp_law_update(&l, &sig, DP_R(0.1));
    }
    assert_true(fabs((double)l.int_sgn[0]) == 0.5);
    assert_true(l.n_int_clamped > 0u);
    /* reset zeroes every state */
    dp_law_reset(&l);
    assert_true(l.int_sgn[0] == DP_R(0.0) && l.have_prev == 0 && l.tau_s[2] == DP_R(0.0));
    /* the tau_max clamp acts and is counted */
    c.tau_max[0] = DP_R(10.0);
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
    law_eval(&l, eta, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sig);
    assert_int_equal(sig.tau_clamped, 1);
    assert_true(fabs((double)sig.tau_c[0]) == 10.0);
    dp_law_update(&l, &sig, DP_R(0.1));
    assert_int_equal(l.n_tau_clamped, 1u);
    /* DIFF: the first step after reset gives phi_dot = 0, the second a difference */
    c.phidot_mode = DP_PHIDOT_DIFF;
    assert_int_equal(dp_law_init(&l, &c, &m), DP_OK);
    law_eval(&l, eta, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sig);
    assert_true(sig.phi_dot[0] == DP_R(0.0) && sig.phi_dot[1] == DP_R(0.0) && sig.phi_dot[2] == DP_R(0.0));
    dp_law_update(&l, &sig, DP_R(0.1));
    {
        const dp_vec3_t eta2 = {DP_R(19.9), DP_R(20.0), DP_R(0.0)};
        dp_vec3_t phi1;
        dp_vcopy(phi1, sig.phi);
        law_eval(&l, eta2, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sig);
        /* y = a (phi_k - phi_{k-1}) / dt with a = dt / (tau_s + dt) = 1/6 */
        assert_true(fabs((double)sig.phi_dot[0] - ((double)(sig.phi[0] - phi1[0]) / 0.1) / 6.0) < 1e-5);
        assert_true(sig.phi_dot[0] > DP_R(0.0));
    }
}

/* ---- D-LAW-1: printed phi_dot near e_eta = 0 -------------------------------------------------------------- */

static void test_phidot_printed_unbounded_sweep(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    dp_law_t lp, lr;
    const dp_vec3_t zero = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    /* station keeping, surge speed 0.1 m/s through the setpoint */
    const dp_vec3_t nu = {DP_R(0.1), DP_R(0.0), DP_R(0.0)};
    const dp_vec3_t eta_d = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    double prev = 0.0;
    int k;
    (void)state;
    paper_model(&m);
    tu_paper_law_cfg(&c, DP_LAW_SFTC);
    c.phidot_mode = DP_PHIDOT_PRINTED;
    assert_int_equal(dp_law_init(&lp, &c, &m), DP_OK);
    c.phidot_mode = DP_PHIDOT_REGULARISED;
    assert_int_equal(dp_law_init(&lr, &c, &m), DP_OK);
    printf("D-LAW-1 sweep (u = 0.1 m/s, e_x -> 0, paper gains: K1 = 0.055, eps1 = 0.01, r1 = 0.6; M11 = 1.61e6 kg)\n");
    printf("  %-10s %-16s %-16s %-16s %-12s\n", "e_x [m]", "PRINTED phidot", "M11 phidot [N]", "REGUL. phidot",
           "REGUL. [N]");
    for (k = 0; k <= 12; ++k) {
        /* e_x = 10^-k m */
        const dp_vec3_t eta = {(dp_real_t)pow(10.0, -k), DP_R(0.0), DP_R(0.0)};
        dp_law_signals_t sp, sr;
        double a;
        law_eval(&lp, eta, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sp);
        law_eval(&lr, eta, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sr);
        a = fabs((double)sp.phi_dot[0]);
        printf("  %-10.0e %-16.6g %-16.6g %-16.6g %-12.6g\n", pow(10.0, -k), (double)sp.phi_dot[0],
               1.610242e6 * (double)sp.phi_dot[0], (double)sr.phi_dot[0], 1.610242e6 * (double)sr.phi_dot[0]);
        /* regularised: bounded by (K1 + eps1 r1 delta^(r1-1)) |e_dot| */
        assert_true(fabs((double)sr.phi_dot[0]) <= (0.055 + 0.01 * 0.6 * pow(0.05, -0.4)) * 0.1 * (1.0 + 1e-5));
        if (k >= 6) {
            /* printed: grows by 10^(1 - r1) = 2.512 per decade once the r1 |e|^(r1-1) term dominates */
            assert_true(a / prev > 2.3 && a / prev < 2.6);
        }
        prev = a;
    }
    /* at e == 0 exactly the printed slope is +Inf: the numerical guard saturates phi_dot and flags it */
    {
        dp_law_signals_t sp;
        law_eval(&lp, eta_d, nu, eta_d, zero, zero, zero, zero, zero, zero, DP_R(0.1), &sp);
        printf("  e_x = 0:   PRINTED phi_dot = %.6g (guard DP_LAW_PHIDOT_MAX), phidot_reg = %d, tau_c = %.6g N "
               "(clamped %d)\n", (double)sp.phi_dot[0], sp.phidot_reg, (double)sp.tau_c[0], sp.tau_clamped);
        assert_true(fabs((double)sp.phi_dot[0]) == 1e6);
        assert_int_equal(sp.phidot_reg, 1);
        assert_true(dp_isfinite(sp.tau_c[0]));
        assert_int_equal(sp.tau_clamped, 1);
    }
}

/* ---- closed loops: D-LAW-1, D-LAW-2, D-NITSM-1 ------------------------------------------------------------ */

typedef struct {
    double e_final[3];      /* |e_eta| at the end */
    double e_max_late[3];   /* max |e_eta| over the last quarter */
    double phidot_max_late; /* max |phi_dot_i| after 100 s */
    double theta_term[3];   /* max |Theta_i e^T J e_v| per axis (N, N, N m) over the run */
    double theta_term_late[3]; /* the same after 100 s */
    double tau_late[3];     /* max |tau_c_i| after 100 s (N, N, N m) */
    double tau_all[3];      /* max |tau_c_i| over the run */
    double sigma_max;       /* max |s_v| (sigma) over the run */
    uint32_t n_sv_cross;    /* sign changes of any s_v element */
    uint32_t n_tau_clamped;
    uint32_t n_theta_reg;
    uint32_t n_phidot_reg;
    int finite;
} loop_t;

/*
 * Section 4.1 station keeping: plant M nu_dot = tau_c - D nu (tau_T = tau_c, d = 0, observer off: s_do = d_hat =
 * 0), eta_dot = J(psi) nu, 10 RK-free Euler substeps per control period in double. T seconds at dt = 0.1 s.
 */
static void closed_loop(const dp_law_cfg_t *c, double T, loop_t *res)
{
    static dp_model_t m;
    dp_law_t law;
    const double dt = 0.1;
    const int n = (int)(T / dt + 0.5);
    double eta[3] = {20.0, 20.0, 0.0};
    double nu[3] = {0.0, 0.0, 0.0};
    const dp_vec3_t eta_d = {DP_R(10.0), DP_R(10.0), DP_R(0.17453292519943295)};
    const dp_vec3_t zero = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    dp_vec3_t tau_prev = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    double sv_prev[3] = {0, 0, 0};
    int k, i, j, sub;

    memset(res, 0, sizeof(*res));
    res->finite = 1;
    paper_model(&m);
    assert_int_equal(dp_law_init(&law, c, &m), DP_OK);
    for (k = 0; k < n; ++k) {
        dp_vec3_t eta_r, nu_r;
        dp_law_signals_t sig;
        const double t = k * dt;
        double q;
        for (i = 0; i < 3; ++i) {
            eta_r[i] = (dp_real_t)eta[i];
            nu_r[i] = (dp_real_t)nu[i];
        }
        law_eval(&law, eta_r, nu_r, eta_d, zero, zero, zero, zero, zero, tau_prev, (dp_real_t)dt, &sig);
        dp_law_update(&law, &sig, (dp_real_t)dt);
        if (!dp_all_finite(sig.tau_c, 3)) {
            res->finite = 0;
            break;
        }
        {
            const double cp = cos(eta[2]), sp = sin(eta[2]);
            const double Jev[3] = {cp * (double)sig.e_v[0] - sp * (double)sig.e_v[1],
                                   sp * (double)sig.e_v[0] + cp * (double)sig.e_v[1], (double)sig.e_v[2]};
            q = (double)sig.e_eta[0] * Jev[0] + (double)sig.e_eta[1] * Jev[1] + (double)sig.e_eta[2] * Jev[2];
        }
        for (i = 0; i < 3; ++i) {
            res->theta_term[i] = fmax(res->theta_term[i], fabs((double)sig.theta[i] * q));
            res->tau_all[i] = fmax(res->tau_all[i], fabs((double)sig.tau_c[i]));
            res->sigma_max = fmax(res->sigma_max, fabs((double)sig.s_v[i]));
            if (k > 0 && ((sv_prev[i] > 0.0 && sig.s_v[i] < DP_R(0.0)) ||
                          (sv_prev[i] < 0.0 && sig.s_v[i] > DP_R(0.0)))) {
                ++res->n_sv_cross;
            }
            sv_prev[i] = (double)sig.s_v[i];
            if (t >= 100.0) {
                res->phidot_max_late = fmax(res->phidot_max_late, fabs((double)sig.phi_dot[i]));
                res->tau_late[i] = fmax(res->tau_late[i], fabs((double)sig.tau_c[i]));
                res->theta_term_late[i] = fmax(res->theta_term_late[i], fabs((double)sig.theta[i] * q));
            }
            if (k >= (3 * n) / 4) {
                const double e = fabs((double)sig.e_eta[i]);
                res->e_max_late[i] = fmax(res->e_max_late[i], e);
            }
            res->e_final[i] = fabs((double)sig.e_eta[i]);
        }
        dp_vcopy(tau_prev, sig.tau_c);
        for (sub = 0; sub < 10; ++sub) {
            const double h = dt / 10.0;
            double f[3];
            const double cp = cos(eta[2]), sp = sin(eta[2]);
            for (i = 0; i < 3; ++i) {
                f[i] = (double)sig.tau_c[i];
                for (j = 0; j < 3; ++j) {
                    f[i] -= (double)m.D[i][j] * nu[j];
                }
            }
            eta[0] += h * (cp * nu[0] - sp * nu[1]);
            eta[1] += h * (sp * nu[0] + cp * nu[1]);
            eta[2] += h * nu[2];
            for (i = 0; i < 3; ++i) {
                nu[i] += h * f[i] / (double)m.M[i][i];
            }
        }
    }
    res->n_tau_clamped = law.n_tau_clamped;
    res->n_theta_reg = law.n_theta_reg;
    res->n_phidot_reg = law.n_phidot_reg;
}

static void print_loop(const char *name, const loop_t *r)
{
    printf("  %-24s late |e| (%.1e %.1e %.1e) |phidot|>100s %.2g |Theta q| (%.2g %.2g %.2g) >100s (%.2g %.2g %.2g) "
           "|tau| (%.3g %.3g %.3g) >100s (%.3g %.3g %.3g) s_v x %u clamp %u th_reg %u pd_reg %u\n",
           name, r->e_max_late[0], r->e_max_late[1], r->e_max_late[2], r->phidot_max_late, r->theta_term[0],
           r->theta_term[1], r->theta_term[2], r->theta_term_late[0], r->theta_term_late[1], r->theta_term_late[2],
           r->tau_all[0], r->tau_all[1], r->tau_all[2], r->tau_late[0], r->tau_late[1], r->tau_late[2],
           (unsigned)r->n_sv_cross, (unsigned)r->n_tau_clamped, (unsigned)r->n_theta_reg,
           (unsigned)r->n_phidot_reg);
}

static void test_closed_loop_phidot_theta_modes(void **state)
{
    dp_law_cfg_t c;
    loop_t r[3][3];
    int pm, tm;
    const char *pn[3] = {"PRINTED", "REGULARISED", "DIFF"};
    const char *tn[3] = {"PRINTED", "REGULARISED", "OFF"};
    (void)state;
    printf("SFTC closed loop, section 4.1 station keeping, 400 s (phi_dot mode / Theta mode):\n");
    for (pm = 0; pm < 3; ++pm) {
        for (tm = 0; tm < 3; ++tm) {
            char name[64];
            tu_paper_law_cfg(&c, DP_LAW_SFTC);
            c.phidot_mode = (dp_phidot_mode_t)pm;
            c.theta_mode = (dp_theta_mode_t)tm;
            closed_loop(&c, 400.0, &r[pm][tm]);
            snprintf(name, sizeof(name), "%s / %s", pn[pm], tn[tm]);
            print_loop(name, &r[pm][tm]);
            assert_true(r[pm][tm].finite);
        }
    }
    /* the default (REGULARISED / REGULARISED) settles: position within 1 cm, heading within 1e-3 rad */
    assert_true(r[1][1].e_max_late[0] < 1e-2 && r[1][1].e_max_late[1] < 1e-2 && r[1][1].e_max_late[2] < 1e-3);
    assert_int_equal(r[1][1].n_tau_clamped, 0u);
    /* D-LAW-2: the printed Theta term spikes where s_v crosses zero, >= 10x the regularised one on every axis */
    for (pm = 0; pm < 3; ++pm) {
        int i;
        for (i = 0; i < 3; ++i) {
            assert_true(r[pm][0].theta_term[i] > 10.0 * r[pm][1].theta_term[i]);
        }
    }
#if !DP_REAL_DOUBLE
    /* D-LAW-1, float32: e_eta reaches exactly 0.0f, the printed slope is +Inf and tau_c hits tau_max */
    for (tm = 0; tm < 3; ++tm) {
        assert_true(r[0][tm].n_phidot_reg > 0u && r[0][tm].n_tau_clamped > 0u);
        assert_true(r[0][tm].e_max_late[0] > 1e-2);
    }
#endif
}

static void test_nitsm_printed_sign_unstable(void **state)
{
    dp_law_cfg_t c;
    loop_t rc, rp;
    (void)state;
    printf("NITSM closed loop (eq. 47), section 4.1 gains k1 = 0.1, k2 = 1e-3, k3 = 0.1, k4 = 1, 400 s:\n");
    tu_paper_law_cfg(&c, DP_LAW_NITSM);
    c.nitsm_sign = DP_NITSM_CORRECTED;
    closed_loop(&c, 400.0, &rc);
    print_loop("CORRECTED (-k1 sigma)", &rc);
    c.nitsm_sign = DP_NITSM_PRINTED;
    closed_loop(&c, 400.0, &rp);
    print_loop("PRINTED (+k1 sigma)", &rp);
    assert_true(rc.finite && rp.finite);
    /* corrected: converges */
    assert_true(rc.e_max_late[0] < 1e-2 && rc.e_max_late[1] < 1e-2 && rc.e_max_late[2] < 1e-3);
    assert_int_equal(rc.n_tau_clamped, 0u);
    /* printed: sigma grows as exp(k1 t) and the ship is driven away from the setpoint */
    assert_true(rp.e_max_late[0] > 100.0 || rp.e_max_late[1] > 100.0);
    assert_true(rp.sigma_max > 100.0 * rc.sigma_max);
}

/*
 * D-NITSM-1 on one axis, linear: surge only, eps1 = 0, k2 = 0. With the model e_v_dot estimate exact (tau_T = tau_c,
 * no disturbance) sigma obeys sigma_dot = s k1 sigma (s = -1 corrected, +1 printed). Measure the growth rate of
 * |sigma| from a small initial offset: it must match +k1 = 0.1 /s (printed) and decay (corrected).
 */
static void test_nitsm_sigma_growth_rate(void **state)
{
    static dp_model_t m;
    dp_law_cfg_t c;
    int sign;
    (void)state;
    paper_model(&m);
    for (sign = 0; sign < 2; ++sign) {
        dp_law_t law;
        const double dt = 0.1;
        double x = 0.01;
        double u = 0.0;
        double s_at_20 = 0.0;
        double s_at_60 = 0.0;
        dp_vec3_t tau_prev = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
        const dp_vec3_t zero = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
        int k, sub;
        double rate;
        tu_paper_law_cfg(&c, DP_LAW_NITSM);
        c.nitsm_sign = sign ? DP_NITSM_PRINTED : DP_NITSM_CORRECTED;
        set3c(c.eps1, 0.0, 0.0, 0.0);
        set3c(c.nitsm_k2, 0.0, 0.0, 0.0);
        c.phidot_mode = DP_PHIDOT_PRINTED; /* eps1 = 0: exact and linear */
        set3c(c.tau_max, 1e12, 1e12, 1e12);
        set3c(c.int_max, 1e12, 1e12, 1e12);
        assert_int_equal(dp_law_init(&law, &c, &m), DP_OK);
        for (k = 0; k <= 600; ++k) {
            const dp_vec3_t eta = {(dp_real_t)x, DP_R(0.0), DP_R(0.0)};
            const dp_vec3_t nu = {(dp_real_t)u, DP_R(0.0), DP_R(0.0)};
            dp_law_signals_t sig;
            law_eval(&law, eta, nu, zero, zero, zero, zero, zero, zero, tau_prev, (dp_real_t)dt, &sig);
            dp_law_update(&law, &sig, (dp_real_t)dt);
            if (k == 200) {
                s_at_20 = fabs((double)sig.s_v[0]);
            }
            if (k == 600) {
                s_at_60 = fabs((double)sig.s_v[0]);
            }
            dp_vcopy(tau_prev, sig.tau_c);
            for (sub = 0; sub < 10; ++sub) {
                const double h = dt / 10.0;
                x += h * u;
                u += h * ((double)sig.tau_c[0] - (double)m.D[0][0] * u) / (double)m.M[0][0];
            }
        }
        rate = log(s_at_60 / s_at_20) / 40.0;
        printf("NITSM 1-DOF linear, %s: |sigma| %.3e at 20 s, %.3e at 60 s: growth rate %.4f /s (k1 = 0.1)\n",
               sign ? "PRINTED +k1" : "CORRECTED -k1", s_at_20, s_at_60, rate);
        if (sign) {
            assert_true(rate > 0.09 && rate < 0.11);
        } else {
            assert_true(rate < 0.0);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_law_vectors),
        cmocka_unit_test(test_init_validation),
        cmocka_unit_test(test_sftc_ignores_chi_and_ftc_matches_at_zero),
        cmocka_unit_test(test_phidot_matches_finite_difference),
        cmocka_unit_test(test_theta_identity),
        cmocka_unit_test(test_update_reject_and_clamps),
        cmocka_unit_test(test_phidot_printed_unbounded_sweep),
        cmocka_unit_test(test_closed_loop_phidot_theta_modes),
        cmocka_unit_test(test_nitsm_printed_sign_unstable),
        cmocka_unit_test(test_nitsm_sigma_growth_rate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
