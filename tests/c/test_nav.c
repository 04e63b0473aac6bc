/**
 * @file test_nav.c
 * @brief Tests of the navigation estimator (dp_nav.c) and of its WAVE_FILTER integration in dp_ctrl_step:
 *        numpy reference sequences (tests/vectors/nav_*.txt, tests/ref/nav_ref.py), configuration validation,
 *        outlier rejection and re-acquisition, prediction through a dropout, heading wrap, refusal of NaN,
 *        out-of-range, too old and out-of-order samples with the state unchanged byte for byte, a refused
 *        non-finite prediction, and the controller's MEASURED / WAVE_FILTER behaviour.
 *
 * Tolerances (free run over the whole file, the C estimator integrating its own state): double, 1e-9 of each
 * quantity's scale (max |value| over the file, at least 1 m, 1 m/s, 1 rad, 1 N); float, 2e-4 of the scale for
 * positions and the bias and 1e-3 for velocities (a float32 position near 10 m carries 1e-6 m of rounding, which
 * the injection gains carry into nu and b each sample). Status, flags and counters must be equal.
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
#include "dp_math.h"
#include "dp_nav.h"
#include "helpers.h"
#include "vec_reader.h"

#if DP_REAL_DOUBLE
#define POS_RTOL 1e-9
#define VEL_RTOL 1e-9
#else
#define POS_RTOL 2e-4
#define VEL_RTOL 1e-3
#endif

#define PI_D 3.14159265358979323846

static vec_t vec;

static void default_nav_cfg(dp_nav_cfg_t *c)
{
    dp_ctrl_cfg_t cfg;
    dp_ctrl_default_cfg(&cfg);
    *c = cfg.nav;
    c->mode = DP_NAV_MODE_WAVE_FILTER;
}

static void paper_model(dp_model_t *m)
{
    tu_paper_model_fill(m);
    assert_int_equal(dp_model_init(m), DP_OK);
}

static void cfg_from_vec(dp_nav_cfg_t *c, const vec_t *v)
{
    int n = 0;
    memset(c, 0, sizeof(*c));
    c->mode = DP_NAV_MODE_WAVE_FILTER;
    tu_set3(c->omega0_rad_s, vec_param(v, "omega0_rad_s", &n));
    tu_set3(c->lambda, vec_param(v, "lambda", &n));
    tu_set3(c->zeta_n, vec_param(v, "zeta_n", &n));
    tu_set3(c->omega_c_rad_s, vec_param(v, "omega_c_rad_s", &n));
    tu_set3(c->T_b_s, vec_param(v, "T_b_s", &n));
    tu_set3(c->k3, vec_param(v, "k3", &n));
    tu_set3(c->k4, vec_param(v, "k4", &n));
    c->gate_pos_m = (dp_real_t)vec_param1(v, "gate_pos_m");
    c->gate_pos_rate_m_s = (dp_real_t)vec_param1(v, "gate_pos_rate_m_s");
    c->gate_hdg_rad = (dp_real_t)vec_param1(v, "gate_hdg_rad");
    c->gate_hdg_rate_rad_s = (dp_real_t)vec_param1(v, "gate_hdg_rate_rad_s");
    c->reacq_n = (uint32_t)vec_param1(v, "reacq_n");
    c->stale_pos_s = (dp_real_t)vec_param1(v, "stale_pos_s");
    c->stale_hdg_s = (dp_real_t)vec_param1(v, "stale_hdg_s");
    c->corr_dt_max_s = (dp_real_t)vec_param1(v, "corr_dt_max_s");
    c->lag_max_s = (dp_real_t)vec_param1(v, "lag_max_s");
    c->explicit_gains = (uint32_t)vec_param1(v, "explicit_gains");
    tu_set3(c->K11, vec_param(v, "K11", &n));
    tu_set3(c->K12, vec_param(v, "K12", &n));
    tu_set3(c->K2, vec_param(v, "K2", &n));
    if (vec_param(v, "vel_aid", &n) != NULL) {
        /* velocity aiding (D-NAV-14): nav_vel.txt */
        c->vel_aid = (uint32_t)vec_param1(v, "vel_aid");
        tu_set3(c->vel_drive_rad_s, vec_param(v, "vel_drive_rad_s", &n));
        tu_set3(c->L_p_xi1, vec_param(v, "L_p_xi1", &n));
        tu_set3(c->L_p_xi2, vec_param(v, "L_p_xi2", &n));
        tu_set3(c->L_p_xi3, vec_param(v, "L_p_xi3", &n));
        tu_set3(c->L_p_eta, vec_param(v, "L_p_eta", &n));
        tu_set3(c->L_p_nu, vec_param(v, "L_p_nu", &n));
        tu_set3(c->L_p_b, vec_param(v, "L_p_b", &n));
        tu_set3(c->L_v_xi1, vec_param(v, "L_v_xi1", &n));
        tu_set3(c->L_v_xi2, vec_param(v, "L_v_xi2", &n));
        tu_set3(c->L_v_xi3, vec_param(v, "L_v_xi3", &n));
        tu_set3(c->L_v_eta, vec_param(v, "L_v_eta", &n));
        tu_set3(c->L_v_nu, vec_param(v, "L_v_nu", &n));
        tu_set3(c->L_v_b, vec_param(v, "L_v_b", &n));
        c->gate_vel_m_s = (dp_real_t)vec_param1(v, "gate_vel_m_s");
        c->gate_vel_rad_s = (dp_real_t)vec_param1(v, "gate_vel_rad_s");
        c->stale_vel_s = (dp_real_t)vec_param1(v, "stale_vel_s");
    }
}

static double wrapd(double x)
{
    return x - 2.0 * PI_D * floor((x + PI_D) / (2.0 * PI_D));
}

/* ---- reference sequences -------------------------------------------------------------------------------------- */

static void run_sequence(const char *path)
{
    static const char *est[4] = {"eta_hat0", "nu_hat0", "eta_wf0", "b_hat0"};
    static const char *cnt[6] = {"n_pos_acc", "n_pos_rej", "n_hdg_acc", "n_hdg_rej", "n_ref_nan", "n_ref_rng"};
    dp_model_t model;
    dp_nav_cfg_t cfg;
    dp_nav_t nav;
    int n = 0;
    int c_est[4];
    int c_cnt[6];
    double scale[4][3];
    double worst[4] = {0.0, 0.0, 0.0, 0.0};
    int k, q, i;
    const double *M;
    const double *D;
    const double dt = 0.1;

    assert_int_equal(vec_load(&vec, path), 0);
    memset(&model, 0, sizeof(model));
    M = vec_param(&vec, "M", &n);
    D = vec_param(&vec, "D", &n);
    for (i = 0; i < 9; ++i) {
        model.M[i / 3][i % 3] = (dp_real_t)M[i];
        model.D[i / 3][i % 3] = (dp_real_t)D[i];
    }
    assert_int_equal(dp_model_init(&model), DP_OK);
    cfg_from_vec(&cfg, &vec);
    assert_int_equal(dp_nav_init(&nav, &cfg, &model, (dp_real_t)vec_param1(&vec, "dt")), DP_OK);
    for (q = 0; q < 4; ++q) {
        c_est[q] = vec_col_req(&vec, est[q]);
        for (i = 0; i < 3; ++i) {
            double s = 1.0; /* at least 1 m, 1 m/s, 1 rad, 1 N */
            for (k = 0; k < vec.n_rows; ++k) {
                s = fmax(s, fabs(vec.data[k][c_est[q] + i]));
            }
            scale[q][i] = s;
        }
    }
    for (q = 0; q < 6; ++q) {
        c_cnt[q] = vec_col_req(&vec, cnt[q]);
    }
    for (k = 0; k < vec.n_rows; ++k) {
        const double *row = vec.data[k];
        dp_nav_meas_t m;
        dp_nav_out_t out;
        dp_vec3_t tau;
        dp_status_t st;
        memset(&m, 0, sizeof(m));
        m.flags = (uint32_t)row[vec_col_req(&vec, "flags")];
        tu_set3(m.eta, row + vec_col_req(&vec, "y0"));
        m.pos_lag_s = (dp_real_t)row[vec_col_req(&vec, "pos_lag")];
        m.hdg_lag_s = (dp_real_t)row[vec_col_req(&vec, "hdg_lag")];
        if (vec_col(&vec, "nu0") >= 0) {
            tu_set3(m.nu, row + vec_col(&vec, "nu0"));
        }
        tu_set3(tau, row + vec_col_req(&vec, "tau_T0"));
        st = dp_nav_step(&nav, &m, tau, &out);
        assert_int_equal((int)st, (int)row[vec_col_req(&vec, "status")]);
        assert_int_equal(out.flags, (uint32_t)row[vec_col_req(&vec, "out_flags")]);
        if (vec_col(&vec, "n_vel_acc") >= 0) {
            assert_int_equal(nav.n_vel_accepted, (uint32_t)row[vec_col(&vec, "n_vel_acc")]);
            assert_int_equal(nav.n_vel_rejected, (uint32_t)row[vec_col(&vec, "n_vel_rej")]);
        }
        {
            const uint32_t got[6] = {nav.n_accepted[DP_NAV_POS], nav.n_rejected[DP_NAV_POS], nav.n_accepted[DP_NAV_HDG],
                                     nav.n_rejected[DP_NAV_HDG], nav.n_refused_naninf, nav.n_refused_range};
            for (q = 0; q < 6; ++q) {
                assert_int_equal(got[q], (uint32_t)row[c_cnt[q]]);
            }
        }
        assert_true(fabs((double)out.pos_age_s - row[vec_col_req(&vec, "pos_age")]) < 1e-4 + 1e-5 * k * dt);
        assert_true(fabs((double)out.hdg_age_s - row[vec_col_req(&vec, "hdg_age")]) < 1e-4 + 1e-5 * k * dt);
        {
            const dp_real_t *g[4] = {out.eta_hat, out.nu_hat, out.eta_wf, out.b_hat};
            for (q = 0; q < 4; ++q) {
                const double rtol = (q == 1 || q == 3) ? VEL_RTOL : POS_RTOL;
                for (i = 0; i < 3; ++i) {
                    double d = (double)g[q][i] - row[c_est[q] + i];
                    if (q == 0 && i == 2) {
                        d = wrapd(d); /* heading: compare on the circle (either side of +-pi) */
                    }
                    worst[q] = fmax(worst[q], fabs(d) / scale[q][i]);
                    if (!(fabs(d) <= rtol * scale[q][i])) {
                        fail_msg("%s row %d %s[%d]: got %.9g want %.9g (scale %.3g)", path, k, est[q], i,
                                 (double)g[q][i], row[c_est[q] + i], scale[q][i]);
                    }
                }
            }
        }
    }
    printf("%s: %d rows, worst |err|/scale eta %.2e nu %.2e wf %.2e b %.2e\n", path, vec.n_rows, worst[0], worst[1],
           worst[2], worst[3]);
}

static void test_nav_vectors_seq(void **state)
{
    (void)state;
    run_sequence("tests/vectors/nav_seq.txt");
}

static void test_nav_vectors_gen(void **state)
{
    (void)state;
    run_sequence("tests/vectors/nav_gen.txt");
}

static void test_nav_vectors_explicit(void **state)
{
    (void)state;
    run_sequence("tests/vectors/nav_explicit.txt");
}

/* The catch-up gate (D-NAV-13): after a 20 s GNSS dropout the fixes return 8.5 m from the estimate (inside the gate
 * grown with the gap, outside its age-0 size) and after a 10 s gyro gap 12.6 deg off; the estimate is brought to
 * them with no rejection (the numpy reference without the catch-up gate rejects 247 fixes and never returns). */
static void test_nav_vectors_catchup(void **state)
{
    (void)state;
    run_sequence("tests/vectors/nav_catchup.txt");
}

/* Velocity aiding (D-NAV-14) in all three DOFs with a 5 Hz Doppler log and rate gyro: a 3 m/s spike rejected, a
 * 10 s log dropout (the aided DOFs fall back to their own gains after stale_vel_s), a NaN sample refused, a yaw-rate
 * spike whose part alone is rejected; with the GNSS and gyro events of nav_seq.txt. */
static void test_nav_vectors_vel(void **state)
{
    (void)state;
    run_sequence("tests/vectors/nav_vel.txt");
}

/* ---- configuration ----------------------------------------------------------------------------------------- */

/* In the configuration tests: one field of base set to value, and both the check and init return want (the
 * tests' own locals c, base, m, nav and dt). */
#define BAD(field, value, want)                                                                                     \
    do {                                                                                                            \
        c = base;                                                                                                   \
        c.field = (value);                                                                                          \
        assert_int_equal(dp_nav_check(&c, &m, dt), (want));                                                         \
        assert_int_equal(dp_nav_init(&nav, &c, &m, dt), (want));                                                    \
    } while (0)

/* The velocity-aiding fields (D-NAV-14): read only with vel_aid != 0; each out of its range, non-finite, or a design
 * whose six-state loop is unstable, refused; a NaN velocity sample refused with the state unchanged but its
 * counter. */
static void test_nav_check_vel(void **state)
{
    dp_model_t m;
    dp_nav_cfg_t base;
    dp_nav_cfg_t c;
    dp_nav_t nav;
    const dp_real_t dt = DP_R(0.1);
    (void)state;
    assert_int_equal(vec_load(&vec, "tests/vectors/nav_vel.txt"), 0);
    paper_model(&m);
    cfg_from_vec(&base, &vec);
    assert_int_equal(dp_nav_check(&base, &m, dt), DP_OK);
    /* not read without vel_aid */
    c = base;
    c.vel_aid = 0u;
    c.gate_vel_m_s = DP_R(-1.0);
    c.L_v_nu[0] = DP_R(1.0e9);
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_OK);
    BAD(vel_aid, 8u, DP_ERR_INVAL);
    BAD(gate_vel_m_s, DP_R(0.0), DP_ERR_INVAL);
    BAD(gate_vel_m_s, DP_R(101.0), DP_ERR_INVAL);
    BAD(gate_vel_rad_s, DP_R(0.0), DP_ERR_INVAL);
    BAD(stale_vel_s, DP_R(61.0), DP_ERR_INVAL);
    BAD(stale_vel_s, (dp_real_t)NAN, DP_ERR_NANINF);
    BAD(vel_drive_rad_s[1], DP_R(0.001), DP_ERR_INVAL);
    BAD(L_p_eta[2], (dp_real_t)NAN, DP_ERR_NANINF);
    BAD(L_v_xi3[0], DP_R(2.0e3), DP_ERR_INVAL);
    /* unstable: a velocity gain into nu above 2 overshoots every sample (1 - L_v_nu < -1) */
    BAD(L_v_nu[0], DP_R(2.5), DP_ERR_INVAL);
    /* unstable: the position gain into eta negative (the position loop runs away) */
    BAD(L_p_eta[1], DP_R(-0.5), DP_ERR_INVAL);
    /* a NaN velocity sample: refused, the state unchanged but the refusal counter */
    {
        dp_nav_meas_t meas;
        dp_nav_out_t out;
        dp_nav_t before;
        const dp_vec3_t tau = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};
        int k;
        assert_int_equal(dp_nav_init(&nav, &base, &m, dt), DP_OK);
        memset(&meas, 0, sizeof(meas));
        meas.flags = DP_MEAS_POS | DP_MEAS_HDG | DP_MEAS_VEL;
        meas.eta[0] = DP_R(1.0);
        meas.nu[0] = DP_R(0.1);
        for (k = 0; k < 20; ++k) {
            assert_int_equal(dp_nav_step(&nav, &meas, tau, &out), DP_OK);
        }
        assert_true((out.flags & DP_NAV_FLAG_VEL_AIDED) != 0u);
        assert_true(nav.n_vel_accepted > 0u);
        before = nav;
        meas.nu[1] = (dp_real_t)NAN;
        assert_int_equal(dp_nav_step(&nav, &meas, tau, &out), DP_ERR_NANINF);
        assert_int_equal(nav.n_refused_naninf, before.n_refused_naninf + 1u);
        nav.n_refused_naninf = before.n_refused_naninf;
        assert_memory_equal(&nav, &before, sizeof(nav));
        /* the log stops: the aided gains hold for stale_vel_s, then the DOFs fall back */
        meas.flags = DP_MEAS_POS | DP_MEAS_HDG;
        for (k = 0; k < 10; ++k) {
            assert_int_equal(dp_nav_step(&nav, &meas, tau, &out), DP_OK);
        }
        assert_true((out.flags & DP_NAV_FLAG_VEL_AIDED) != 0u);
        for (k = 0; k < 2; ++k) {
            assert_int_equal(dp_nav_step(&nav, &meas, tau, &out), DP_OK);
        }
        assert_true((out.flags & DP_NAV_FLAG_VEL_AIDED) == 0u);
    }
}

static void test_nav_check(void **state)
{
    dp_model_t m;
    dp_nav_cfg_t base;
    dp_nav_cfg_t c;
    dp_nav_t nav;
    const dp_real_t dt = DP_R(0.1);
    (void)state;
    paper_model(&m);
    default_nav_cfg(&base);
    assert_int_equal(dp_nav_check(&base, &m, dt), DP_OK);
    assert_int_equal(dp_nav_init(&nav, &base, &m, dt), DP_OK);
    assert_int_equal(dp_nav_check(NULL, &m, dt), DP_ERR_INVAL);
    assert_int_equal(dp_nav_check(&base, NULL, dt), DP_ERR_INVAL);
    /* MEASURED: only mode is read (a zeroed configuration is valid) */
    memset(&c, 0, sizeof(c));
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_OK);
    c.mode = (dp_nav_mode_t)2;
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_ERR_INVAL);
    BAD(omega0_rad_s[0], DP_R(0.05), DP_ERR_INVAL);
    BAD(omega0_rad_s[1], DP_R(3.5), DP_ERR_INVAL);
    BAD(omega0_rad_s[2], tu_nan(), DP_ERR_NANINF);
    BAD(lambda[0], DP_R(0.0), DP_ERR_INVAL);
    BAD(lambda[1], DP_R(0.95), DP_ERR_INVAL);
    BAD(zeta_n[0], DP_R(0.1), DP_ERR_INVAL);  /* zeta_n > lambda */
    BAD(zeta_n[2], DP_R(2.5), DP_ERR_INVAL);
    BAD(omega_c_rad_s[0], DP_R(0.7), DP_ERR_INVAL); /* w_c > w0 */
    BAD(omega_c_rad_s[1], DP_R(11.0), DP_ERR_INVAL);
    BAD(T_b_s[0], DP_R(0.5), DP_ERR_INVAL);
    BAD(T_b_s[2], DP_R(2.0e5), DP_ERR_INVAL);
    BAD(k3[0], DP_R(0.0), DP_ERR_INVAL);
    BAD(k4[1], DP_R(-1.0), DP_ERR_INVAL);
    BAD(k3[2], DP_R(0.08), DP_ERR_INVAL);    /* k3 / k4 = 0.8 > w0 = 0.7 */
    BAD(k3[0], DP_R(5.0e-5), DP_ERR_INVAL);  /* k3 / k4 = 5e-4 < 1 / T_b = 1e-3 */
    BAD(gate_pos_m, DP_R(0.0), DP_ERR_INVAL);
    BAD(gate_pos_m, DP_R(2.0e3), DP_ERR_INVAL);
    BAD(gate_pos_rate_m_s, DP_R(-0.1), DP_ERR_INVAL);
    BAD(gate_hdg_rad, DP_R(4.0), DP_ERR_INVAL);
    BAD(gate_hdg_rate_rad_s, DP_R(2.0), DP_ERR_INVAL);
    BAD(gate_hdg_rate_rad_s, tu_nan(), DP_ERR_NANINF);
    BAD(reacq_n, 0u, DP_ERR_INVAL);
    BAD(reacq_n, 1001u, DP_ERR_INVAL);
    BAD(stale_pos_s, DP_R(0.0), DP_ERR_INVAL);
    BAD(stale_hdg_s, DP_R(4000.0), DP_ERR_INVAL);
    BAD(corr_dt_max_s, DP_R(0.05), DP_ERR_INVAL); /* < dt */
    BAD(corr_dt_max_s, DP_R(7.0), DP_ERR_INVAL);  /* > 64 dt */
    BAD(lag_max_s, DP_R(-1.0), DP_ERR_INVAL);
    BAD(lag_max_s, DP_R(11.0), DP_ERR_INVAL);
    assert_int_equal(dp_nav_check(&base, &m, DP_R(0.0)), DP_ERR_INVAL);
    /* Jury: a fast cut-off with long injection steps is an unstable discrete loop and is refused */
    c = base;
    c.omega0_rad_s[0] = DP_R(2.5);
    c.omega_c_rad_s[0] = DP_R(9.0);
    c.corr_dt_max_s = DP_R(1.0);
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_ERR_INVAL);
    c.corr_dt_max_s = DP_R(0.1);
    c.omega_c_rad_s[0] = DP_R(2.75);
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_OK);
}

/* Explicit gains: a Kalman design in yaw (tests/ref/nav_ref.py EXPLICIT_YAW) is accepted with its w_c and zeta_n
 * invalid (an explicit DOF does not read them), and also where it breaks the passivity ordering (T_b 4.7 s); the
 * derived gains are the configured ones, and the whole-loop check refuses what would be unstable. */
static void test_nav_check_explicit(void **state)
{
    dp_model_t m;
    dp_nav_cfg_t base;
    dp_nav_cfg_t c;
    dp_nav_t nav;
    const dp_real_t dt = DP_R(0.1);
    (void)state;
    paper_model(&m);
    default_nav_cfg(&base);
    base.explicit_gains = 4u;
    base.K11[2] = DP_R(-4.754);
    base.K12[2] = DP_R(1.623);
    base.K2[2] = DP_R(3.008);
    base.k3[2] = DP_R(0.1101);
    base.k4[2] = DP_R(0.8492);
    base.T_b_s[2] = DP_R(20.0);
    base.zeta_n[2] = DP_R(0.0);        /* unread for an explicit DOF */
    base.omega_c_rad_s[2] = DP_R(0.0); /* unread */
    assert_int_equal(dp_nav_check(&base, &m, dt), DP_OK);
    assert_int_equal(dp_nav_init(&nav, &base, &m, dt), DP_OK);
    assert_true(nav.K11[2] == base.K11[2] && nav.K12[2] == base.K12[2] && nav.K2[2] == base.K2[2]);
    assert_true(nav.K11[0] < DP_R(0.0) && nav.K2[0] == base.omega_c_rad_s[0]); /* DOF 0: passive, as before */
    /* the same gains without the bit: the passive checks read zeta_n = w_c = 0 and refuse */
    c = base;
    c.explicit_gains = 0u;
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_ERR_INVAL);
    /* the passivity ordering is not required of an explicit DOF: at T_b = 4.7 s (the fitted load time) k3 / k4 =
     * 0.13 < 1 / T_b = 0.21 would be refused for a passive one; this loop is stable (numpy: spectral radius 0.988) */
    c = base;
    c.T_b_s[2] = DP_R(4.7);
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_OK);
    BAD(explicit_gains, 8u, DP_ERR_INVAL);              /* no DOF 3 */
    BAD(K2[2], DP_R(0.0), DP_ERR_INVAL);                /* K2 > 0 */
    BAD(K2[2], DP_R(1.5e3), DP_ERR_INVAL);              /* K2 <= 1e3 */
    BAD(K11[2], DP_R(-1.5e3), DP_ERR_INVAL);
    BAD(K12[2], tu_nan(), DP_ERR_NANINF);
    BAD(K11[0], tu_nan(), DP_ERR_NANINF);               /* read for finiteness even where unused */
    BAD(k3[2], DP_R(0.0), DP_ERR_INVAL);
    BAD(k4[2], DP_R(-0.1), DP_ERR_INVAL);
    BAD(T_b_s[2], DP_R(0.5), DP_ERR_INVAL);
    BAD(lambda[2], DP_R(0.95), DP_ERR_INVAL);
    /* in range, but unstable loops (numpy spectral radius over n = 1 .. 10 in brackets): a fast position injection
     * (K2 30: 2.36), a wave injection of the wrong sign (K12 -3: 1.04; K11 +4.754: 1.09), too much velocity or
     * bias injection (k4 30: 1.24; k3 5: 1.20; k3 0.42: 1.04) */
    BAD(K2[2], DP_R(30.0), DP_ERR_INVAL);
    BAD(K12[2], DP_R(-3.0), DP_ERR_INVAL);
    BAD(K11[2], DP_R(4.754), DP_ERR_INVAL);
    BAD(k4[2], DP_R(30.0), DP_ERR_INVAL);
    BAD(k3[2], DP_R(5.0), DP_ERR_INVAL);
    BAD(k3[2], DP_R(0.42), DP_ERR_INVAL);
    /* K2 15 is still stable (0.995) */
    c = base;
    c.K2[2] = DP_R(15.0);
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_OK);
    /* explicit in north too (bits 0 and 2): the yaw design's wave gains with the default k3, k4, T_b, checked on
     * the position's intervals n = 1 .. 20 (stale_pos_s 2 s): stable (0.998) */
    c = base;
    c.explicit_gains = 5u;
    c.K11[0] = DP_R(-4.754);
    c.K12[0] = DP_R(1.623);
    c.K2[0] = DP_R(3.008);
    assert_int_equal(dp_nav_check(&c, &m, dt), DP_OK);
    assert_int_equal(dp_nav_init(&nav, &c, &m, dt), DP_OK);
    assert_int_equal(nav.explicit_bits, 5);
}
#undef BAD

/* ---- behaviour ---------------------------------------------------------------------------------------------- */

/* A ship at rest at (x0, y0, psi0) with no thrust and no disturbance, first-order wave motion of amplitude a_m
 * (a_rad) at 0.7 rad/s superposed; samples pos every 2nd period, heading every period. */
typedef struct {
    dp_nav_t nav;
    dp_model_t model;
    dp_nav_meas_t m;
    dp_nav_out_t out;
    dp_vec3_t tau;
    int k;
} rig_t;

static void rig_init(rig_t *r)
{
    dp_nav_cfg_t c;
    memset(r, 0, sizeof(*r));
    paper_model(&r->model);
    default_nav_cfg(&c);
    assert_int_equal(dp_nav_init(&r->nav, &c, &r->model, DP_R(0.1)), DP_OK);
}

static void rig_meas(rig_t *r, double x, double y, double psi, double a_m, double a_rad)
{
    const double t = 0.1 * r->k;
    memset(&r->m, 0, sizeof(r->m));
    r->m.flags = DP_MEAS_HDG | ((r->k % 2 == 0) ? DP_MEAS_POS : 0u);
    r->m.eta[0] = (dp_real_t)(x + a_m * sin(0.7 * t));
    r->m.eta[1] = (dp_real_t)(y + a_m * cos(0.7 * t + 0.3));
    r->m.eta[2] = (dp_real_t)wrapd(psi + a_rad * sin(0.7 * t + 1.0));
}

static dp_status_t rig_step(rig_t *r)
{
    const dp_status_t st = dp_nav_step(&r->nav, &r->m, r->tau, &r->out);
    r->k++;
    return st;
}

static void test_nav_outlier_rejected(void **state)
{
    rig_t r;
    int j;
    int n_reacq = 0;
    double max_jump = 0.0;
    dp_real_t prev_x;
    (void)state;
    rig_init(&r);
    for (j = 0; j < 600; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        assert_int_equal(rig_step(&r), DP_OK);
    }
    assert_true(fabs((double)r.out.eta_hat[0] - 10.0) < 0.1);
    prev_x = r.out.eta_hat[0];
    /* a persistent 50 m GNSS jump for 20 s: every sample rejected, flagged, the estimate does not follow */
    for (j = 0; j < 200; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        r.m.eta[0] = (dp_real_t)((double)r.m.eta[0] + 50.0);
        assert_int_equal(rig_step(&r), DP_OK);
        if ((r.m.flags & DP_MEAS_POS) != 0u) {
            assert_true((r.out.flags & DP_NAV_FLAG_OUTLIER) != 0u);
        }
        max_jump = fmax(max_jump, fabs((double)(r.out.eta_hat[0] - prev_x)));
        prev_x = r.out.eta_hat[0];
        assert_true(fabs((double)r.out.eta_hat[0] - 10.0) < 0.5);
    }
    assert_int_equal(r.nav.n_rejected[DP_NAV_POS], 100u);
    assert_true((r.out.flags & DP_NAV_FLAG_POS_STALE) != 0u);
    /* recovery: re-acquired after reacq_n consistent samples, no jump */
    for (j = 0; j < 300; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        assert_int_equal(rig_step(&r), DP_OK);
        if (j < 4) {
            n_reacq += (r.out.flags & DP_NAV_FLAG_REACQ) != 0u;
        }
        max_jump = fmax(max_jump, fabs((double)(r.out.eta_hat[0] - prev_x)));
        prev_x = r.out.eta_hat[0];
    }
    assert_int_equal(n_reacq, 2); /* reacq_n = 3: two in-gate samples held back, the third used */
    assert_true((r.out.flags & (DP_NAV_FLAG_POS_STALE | DP_NAV_FLAG_OUTLIER | DP_NAV_FLAG_REACQ)) == 0u);
    assert_true(fabs((double)r.out.eta_hat[0] - 10.0) < 0.1);
    printf("50 m jump: largest change of eta_hat_x in one period %.4f m\n", max_jump);
    assert_true(max_jump < 0.05);
}

static void test_nav_dropout_prediction(void **state)
{
    rig_t r;
    int j;
    int first_stale = -1;
    double err = 0.0;
    double max_jump = 0.0;
    dp_real_t prev[2];
    (void)state;
    rig_init(&r);
    for (j = 0; j < 600; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        assert_int_equal(rig_step(&r), DP_OK);
    }
    prev[0] = r.out.eta_hat[0];
    prev[1] = r.out.eta_hat[1];
    /* 10 s without GNSS: the estimate is predicted; the stale flag rises once the age passes stale_pos_s = 2 s */
    for (j = 0; j < 100; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        r.m.flags &= ~DP_MEAS_POS;
        assert_int_equal(rig_step(&r), DP_OK);
        if (first_stale < 0 && (r.out.flags & DP_NAV_FLAG_POS_STALE) != 0u) {
            first_stale = j;
            assert_true(r.out.pos_age_s > DP_R(2.0));
            assert_true(r.out.pos_age_s < DP_R(2.15));
        }
        err = fmax(err, hypot((double)r.out.eta_hat[0] - 10.0, (double)r.out.eta_hat[1] + 5.0));
        max_jump = fmax(max_jump, hypot((double)(r.out.eta_hat[0] - prev[0]), (double)(r.out.eta_hat[1] - prev[1])));
        prev[0] = r.out.eta_hat[0];
        prev[1] = r.out.eta_hat[1];
    }
    assert_true(first_stale >= 18 && first_stale <= 21);
    assert_true(r.out.pos_age_s > DP_R(10.0));
    /* recovery */
    for (j = 0; j < 300; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        assert_int_equal(rig_step(&r), DP_OK);
        err = fmax(err, hypot((double)r.out.eta_hat[0] - 10.0, (double)r.out.eta_hat[1] + 5.0));
        max_jump = fmax(max_jump, hypot((double)(r.out.eta_hat[0] - prev[0]), (double)(r.out.eta_hat[1] - prev[1])));
        prev[0] = r.out.eta_hat[0];
        prev[1] = r.out.eta_hat[1];
    }
    printf("10 s dropout: max LF error %.3f m, largest change in one period %.4f m\n", err, max_jump);
    assert_true(err < 0.3);
    assert_true(max_jump < 0.05);
    assert_true((r.out.flags & DP_NAV_FLAG_POS_STALE) == 0u);
}

static void test_nav_heading_wrap(void **state)
{
    rig_t r;
    int j;
    double err = 0.0;
    (void)state;
    rig_init(&r);
    /* the ship turns at 0.5 deg/s through +-pi (at about 177 s) under the yaw moment the turn needs; the gyro
     * reports [-pi, pi); engaged in the turn (reset with the turn rate) */
    memset(&r.m, 0, sizeof(r.m));
    r.m.flags = DP_MEAS_POS | DP_MEAS_HDG | DP_MEAS_VEL;
    r.m.eta[2] = DP_R(1.6);
    r.m.nu[2] = (dp_real_t)(0.5 * PI_D / 180.0);
    assert_int_equal(dp_nav_reset(&r.nav, &r.m), DP_OK);
    r.k = 1;
    for (j = 1; j < 3000; ++j) {
        const double rate = 0.5 * PI_D / 180.0;
        const double psi = 1.6 + rate * 0.1 * j;
        rig_meas(&r, 0.0, 0.0, psi, 0.0, 0.002);
        r.tau[1] = (dp_real_t)(3.501e4 * rate);   /* D v r-coupling: keeps v = 0 */
        r.tau[2] = (dp_real_t)(3.3566e5 * rate);  /* D r: the moment the turn needs */
        assert_int_equal(rig_step(&r), DP_OK);
        assert_true(r.out.eta_hat[2] >= -DP_PI && r.out.eta_hat[2] < DP_PI);
        if (j > 600) {
            err = fmax(err, fabs(wrapd((double)r.out.eta_hat[2] - psi)));
        }
    }
    printf("heading through +-pi: max |wrap(psi_hat - psi)| %.4f rad, rejected %u\n", err,
           (unsigned)r.nav.n_rejected[DP_NAV_HDG]);
    assert_int_equal(r.nav.n_rejected[DP_NAV_HDG], 0u);
    assert_true(err < 0.01);
}

static void expect_refused(rig_t *r, dp_status_t want, int which)
{
    dp_nav_t before = r->nav;
    dp_status_t st;
    if (which == 0) {
        before.n_refused_naninf++;
    } else {
        before.n_refused_range++;
    }
    st = dp_nav_step(&r->nav, &r->m, r->tau, &r->out);
    assert_int_equal(st, want);
    assert_memory_equal(&before, &r->nav, sizeof(before));
}

static void test_nav_refusals_state_unchanged(void **state)
{
    rig_t r;
    int j;
    (void)state;
    rig_init(&r);
    for (j = 0; j < 50; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        assert_int_equal(rig_step(&r), DP_OK);
    }
    rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
    r.m.flags = DP_MEAS_POS | DP_MEAS_HDG;
    r.m.eta[1] = tu_nan();
    expect_refused(&r, DP_ERR_NANINF, 0);
    rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
    r.m.eta[2] = tu_nan();
    expect_refused(&r, DP_ERR_NANINF, 0);
    rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
    r.m.flags |= DP_MEAS_VEL;
    r.m.nu[2] = tu_nan();
    expect_refused(&r, DP_ERR_NANINF, 0);
    rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
    r.tau[0] = tu_nan();
    expect_refused(&r, DP_ERR_NANINF, 0);
    r.tau[0] = DP_R(0.0);
    /* out of order: a position older than the last accepted fix (age 0.1 or 0.2 s here) */
    rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
    r.m.flags = DP_MEAS_POS;
    r.m.pos_lag_s = DP_R(0.5);
    expect_refused(&r, DP_ERR_RANGE, 1);
    /* too old for lag_max_s = 1 s, negative lag, positions beyond 1e7 m */
    r.m.pos_lag_s = DP_R(1.5);
    expect_refused(&r, DP_ERR_RANGE, 1);
    r.m.pos_lag_s = DP_R(-0.1);
    expect_refused(&r, DP_ERR_RANGE, 1);
    r.m.pos_lag_s = DP_R(0.0);
    r.m.eta[0] = DP_R(2.0e7);
    expect_refused(&r, DP_ERR_RANGE, 1);
    /* an unflagged NaN is not read */
    rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
    r.m.flags = DP_MEAS_HDG;
    r.m.eta[0] = tu_nan();
    r.m.nu[0] = tu_nan();
    assert_int_equal(rig_step(&r), DP_OK);
    assert_int_equal(r.nav.n_refused_naninf, 4u);
    assert_int_equal(r.nav.n_refused_range, 4u);
    assert_true(dp_all_finite(r.nav.est.eta_hat, 3u));
}

static void test_nav_nonfinite_prediction_refused(void **state)
{
    rig_t r;
    dp_nav_t before;
    int j;
    (void)state;
    rig_init(&r);
    for (j = 0; j < 20; ++j) {
        rig_meas(&r, 10.0, -5.0, 0.3, 0.3, 0.005);
        assert_int_equal(rig_step(&r), DP_OK);
    }
    /* white box: a velocity whose damping term overflows; no sample this period */
    r.nav.est.nu_hat[0] = DP_REAL_MAX;
    memset(&r.m, 0, sizeof(r.m));
    before = r.nav;
    before.n_upd_rejected++;
    assert_int_equal(dp_nav_step(&r.nav, &r.m, r.tau, &r.out), DP_OK);
    assert_true((r.out.flags & DP_NAV_FLAG_UPD_REJECTED) != 0u);
    assert_memory_equal(&before, &r.nav, sizeof(before));
}

static void test_nav_init_and_reset(void **state)
{
    rig_t r;
    dp_nav_meas_t m;
    (void)state;
    rig_init(&r);
    /* nothing yet: INIT and both stale */
    memset(&m, 0, sizeof(m));
    assert_int_equal(dp_nav_step(&r.nav, &m, r.tau, &r.out), DP_ERR_STATE);
    assert_int_equal(r.out.flags, DP_NAV_FLAG_INIT | DP_NAV_FLAG_POS_STALE | DP_NAV_FLAG_HDG_STALE);
    /* heading first: still waiting for a position */
    m.flags = DP_MEAS_HDG;
    m.eta[2] = DP_R(7.0); /* any branch: wrapped */
    assert_int_equal(dp_nav_step(&r.nav, &m, r.tau, &r.out), DP_ERR_STATE);
    assert_true(fabs((double)r.out.eta_hat[2] - wrapd(7.0)) < 1e-6);
    assert_int_equal(r.out.flags, DP_NAV_FLAG_INIT | DP_NAV_FLAG_POS_STALE);
    m.flags = DP_MEAS_POS;
    m.eta[0] = DP_R(3.0);
    m.eta[1] = DP_R(4.0);
    assert_int_equal(dp_nav_step(&r.nav, &m, r.tau, &r.out), DP_OK);
    assert_true((r.out.flags & DP_NAV_FLAG_INIT) == 0u);
    assert_true(r.out.eta_hat[0] == DP_R(3.0) && r.out.eta_hat[1] == DP_R(4.0));
    /* reset from a full set (the caller's first step repeats the same sample: ignored, no refusal) */
    m.flags = DP_MEAS_POS | DP_MEAS_HDG | DP_MEAS_VEL;
    m.eta[0] = DP_R(-1.0);
    m.nu[0] = DP_R(0.2);
    assert_int_equal(dp_nav_reset(&r.nav, &m), DP_OK);
    assert_true(r.nav.est.eta_hat[0] == DP_R(-1.0) && r.nav.est.nu_hat[0] == DP_R(0.2));
    assert_int_equal(dp_nav_step(&r.nav, &m, r.tau, &r.out), DP_OK);
    assert_true(r.out.eta_hat[0] == DP_R(-1.0));
    m.eta[0] = tu_nan();
    assert_int_equal(dp_nav_reset(&r.nav, &m), DP_ERR_NANINF);
}

/* ---- the controller in both modes ------------------------------------------------------------------------------ */

static void test_ctrl_modes(void **state)
{
    static dp_ctrl_t ctrl;
    static dp_ctrl_t ctrl2;
    dp_ctrl_cfg_t cfg;
    dp_ctrl_in_t in;
    dp_ctrl_out_t out;
    dp_ctrl_out_t out2;
    int j;
    (void)state;
    dp_ctrl_default_cfg(&cfg);
    assert_int_equal(cfg.nav.mode, DP_NAV_MODE_MEASURED);
    memset(&in, 0, sizeof(in));
    in.eta[0] = DP_R(20.0);
    in.eta[1] = DP_R(20.0);
    in.eta_d[0] = DP_R(10.0);
    in.eta_d[1] = DP_R(10.0);
    in.avail_mask = 0xFu;
    /* MEASURED: meas_flags and lags are ignored; eta_hat = eta */
    assert_int_equal(dp_ctrl_init(&ctrl, &cfg), DP_OK);
    assert_int_equal(dp_ctrl_init(&ctrl2, &cfg), DP_OK);
    in.meas_flags = 0u;
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_OK);
    in.meas_flags = DP_MEAS_POS;
    in.pos_lag_s = tu_nan();
    assert_int_equal(dp_ctrl_step(&ctrl2, &in, &out2), DP_OK);
    assert_memory_equal(out.f_cmd_N, out2.f_cmd_N, sizeof(out.f_cmd_N));
    assert_true(out.eta_hat[0] == in.eta[0] && out.nav_flags == 0u);
    in.pos_lag_s = DP_R(0.0);

    /* WAVE_FILTER: no sample yet -> DP_ERR_STATE, safe command, NAV_WAIT */
    cfg.nav.mode = DP_NAV_MODE_WAVE_FILTER;
    assert_int_equal(dp_ctrl_init(&ctrl, &cfg), DP_OK);
    in.meas_flags = 0u;
    in.nu[0] = tu_nan(); /* not flagged: not read */
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_STATE);
    assert_true((out.flags & (DP_CTRL_FLAG_NAV_WAIT | DP_CTRL_FLAG_REJECTED)) ==
                (DP_CTRL_FLAG_NAV_WAIT | DP_CTRL_FLAG_REJECTED));
    assert_true((out.nav_flags & DP_NAV_FLAG_INIT) != 0u);
    assert_int_equal(ctrl.n_nav_wait, 1u);
    /* reset from position + heading, then steps with heading only (GNSS lost) stay valid and flag staleness */
    in.meas_flags = DP_MEAS_POS | DP_MEAS_HDG;
    assert_int_equal(dp_ctrl_reset(&ctrl, &in), DP_OK);
    for (j = 0; j < 40; ++j) {
        in.meas_flags = DP_MEAS_HDG;
        assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_OK);
        assert_true(dp_all_finite(out.f_cmd_N, 4u));
    }
    assert_true((out.nav_flags & DP_NAV_FLAG_POS_STALE) != 0u);
    assert_true(out.nav_pos_age_s > DP_R(3.85));
    /* a flagged NaN is refused like any bad input: safe command, counted, nav state unchanged */
    {
        dp_nav_t nav_before = ctrl.nav;
        const uint32_t n_rej = ctrl.n_rej_naninf;
        in.meas_flags = DP_MEAS_VEL;
        assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_NANINF);
        assert_int_equal(ctrl.n_rej_naninf, n_rej + 1u);
        assert_memory_equal(&nav_before, &ctrl.nav, sizeof(nav_before));
    }
    /* a flagged position out of the controller's range is refused */
    in.meas_flags = DP_MEAS_POS;
    in.eta[0] = DP_R(5000.0);
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_RANGE);
    /* no fresh position: the setpoint is checked against the estimate (an absurd one overflowed e_eta before;
     * found by tests/fuzz/fuzz_core_step.c), and the refusal is counted, nothing else */
    {
        const uint32_t n_rej = ctrl.n_rej_range;
        in.meas_flags = DP_MEAS_HDG;
        in.eta_d[0] = DP_R(5.6e37);
        assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_RANGE);
        assert_int_equal(ctrl.n_rej_range, n_rej + 1u);
        in.eta_d[0] = DP_R(1030.0); /* |20 - 1030| m > pos_err_max_m (1000) against an estimate near 20 m */
        assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_RANGE);
        in.eta_d[0] = DP_R(10.0);
    }
    /* GNSS back: re-acquired after reacq_n samples; then a sample older than the last fix is out of order */
    in.eta[0] = DP_R(20.0);
    for (j = 0; j < 6; ++j) {
        in.meas_flags = DP_MEAS_POS | DP_MEAS_HDG;
        assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_OK);
    }
    assert_true((out.nav_flags & DP_NAV_FLAG_POS_STALE) == 0u);
    in.meas_flags = DP_MEAS_POS;
    in.pos_lag_s = DP_R(0.15);
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_RANGE);
    in.pos_lag_s = DP_R(0.05);
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_OK);
    /* the same when this step's heading completes the initialisation (the position came first): the setpoint is
     * checked against the position estimate already (the fuzzer's second finding) */
    assert_int_equal(dp_ctrl_init(&ctrl, &cfg), DP_OK);
    in.eta[0] = DP_R(20.0);
    in.eta_d[0] = DP_R(10.0);
    in.meas_flags = DP_MEAS_POS;
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_STATE); /* position only: waiting for a heading */
    in.meas_flags = DP_MEAS_HDG;
    in.eta_d[1] = DP_R(2.7e38);
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_ERR_RANGE);
    in.eta_d[1] = DP_R(10.0);
    assert_int_equal(dp_ctrl_step(&ctrl, &in, &out), DP_OK); /* the heading now completes it */
    assert_true(dp_all_finite(out.s_v, 3u) && dp_all_finite(out.e_eta, 3u));
    /* an invalid estimator configuration is refused by dp_ctrl_init */
    cfg.nav.gate_pos_m = DP_R(0.0);
    assert_int_equal(dp_ctrl_init(&ctrl, &cfg), DP_ERR_INVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nav_vectors_seq),
        cmocka_unit_test(test_nav_vectors_gen),
        cmocka_unit_test(test_nav_vectors_explicit),
        cmocka_unit_test(test_nav_vectors_catchup),
        cmocka_unit_test(test_nav_vectors_vel),
        cmocka_unit_test(test_nav_check_vel),
        cmocka_unit_test(test_nav_check),
        cmocka_unit_test(test_nav_check_explicit),
        cmocka_unit_test(test_nav_outlier_rejected),
        cmocka_unit_test(test_nav_dropout_prediction),
        cmocka_unit_test(test_nav_heading_wrap),
        cmocka_unit_test(test_nav_refusals_state_unchanged),
        cmocka_unit_test(test_nav_nonfinite_prediction_refused),
        cmocka_unit_test(test_nav_init_and_reset),
        cmocka_unit_test(test_ctrl_modes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
