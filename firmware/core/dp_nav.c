/**
 * @file dp_nav.c
 * @brief Navigation estimator (wave filter): Fossen and Strand's nonlinear passive observer (T. I. Fossen and
 *        J. P. Strand, "Passive nonlinear observer design for ships using Lyapunov methods: full-scale experiments
 *        with a supply vessel", Automatica 35(1), 1999, 3-16), discretised for a fixed control period with
 *        asynchronous position and heading samples. The equations are in dp_nav.h; docs/nav.md gives the choice
 *        and the tuning, docs/deviations.md D-NAV-* the interpretations, docs/equations.md the rows.
 *
 * The paper (Zhang et al., JMSE 2022, 10, 1034) feeds its observer (eq. 7) and law (eqs. 25-34) the true eta and
 * nu; in WAVE_FILTER mode dp_ctrl.c feeds them eta_hat and nu_hat from this module instead.
 */
#include "dp_nav.h"

#include "dp_math.h"

#include <string.h>

#define NAV_POS_ABS_MAX_M DP_R(1.0e7)
#define NAV_PSI_ABS_MAX_RAD DP_R(1.0e5)
#define NAV_SPEED_ABS_MAX_M_S DP_R(100.0)
#define NAV_RATE_ABS_MAX_RAD_S DP_R(10.0)
/* bound of |K11|, |K12| and of K2 in (0, bound] for explicit gains, 1/s (dp_nav.h) */
#define NAV_K_EXPLICIT_MAX DP_R(1.0e3)

/* exp(x) as e^x through pow, which the observer already links: no second libm member in the image (flash) */
#define NAV_E DP_R(2.71828182845904523536)
#define NAV_EXP(x) DP_POW(NAV_E, (x))

/* Code size (the core's flash budget, tools/wcet/budget.toml): helpers called from two places stay out of line. */
/* Init-time code (configuration check, derivation, reset) is marked cold: GCC optimises it for size. */
#if defined(__GNUC__)
#define NAV_NOINLINE __attribute__((noinline))
#define NAV_COLD __attribute__((cold))
#else
#define NAV_NOINLINE
#define NAV_COLD
#endif

#define ST_INIT(k) ((uint8_t)(1u << (k)))       /* kind k initialised */
#define ST_LOCK(k) ((uint8_t)(4u << (k)))       /* kind k locked (not re-acquiring) */
#define ST_BOTH_INIT ((uint8_t)(ST_INIT(DP_NAV_POS) | ST_INIT(DP_NAV_HDG)))

/** DP_MEAS_* flag of each kind. */
static const uint32_t kind_flag[2] = {DP_MEAS_POS, DP_MEAS_HDG};

DP_STATIC_ASSERT(DP_NAV_CHECK_N <= 65535u, nav_check_n_fits_u16);
DP_STATIC_ASSERT(sizeof(dp_nav_est_t) == 18u * sizeof(dp_real_t), nav_est_is_contiguous);

/* ---------------------------------------------------------------------------------------------------------------- */
/* Configuration                                                                                                     */
/* ---------------------------------------------------------------------------------------------------------------- */

/** Mass scale of the injections: m = ((M00 + M11) / 2, (M00 + M11) / 2, M22) (rotation-invariant in x, y). */
static void mass_scale(const dp_model_t *model, dp_vec3_t m)
{
    const dp_real_t mh = DP_R(0.5) * (model->M[0][0] + model->M[1][1]);
    m[0] = mh;
    m[1] = mh;
    m[2] = model->M[2][2];
}

/**
 * Phi = expm(A_w dt), A_w = [[0, 1], [-w0^2, -2 lam w0]] (underdamped, lam < 1): with s = lam w0,
 * wd = w0 sqrt(1 - lam^2), e = exp(-s dt), c = cos(wd dt), n = sin(wd dt):
 *   Phi = e [[c + s/wd n, n/wd], [-w0^2/wd n, c - s/wd n]].  Cost: 1 exp, 1 sin, 1 cos, 1 sqrt.
 */
NAV_NOINLINE NAV_COLD static void wave_phi(dp_real_t w0, dp_real_t lam, dp_real_t dt_s, dp_real_t phi[4])
{
    const dp_real_t s = lam * w0;
    const dp_real_t wd = w0 * DP_SQRT(DP_R(1.0) - lam * lam);
    const dp_real_t e = NAV_EXP(-s * dt_s);
    const dp_real_t c = DP_COS(wd * dt_s);
    const dp_real_t n = DP_SIN(wd * dt_s);
    phi[0] = e * (c + (s / wd) * n);
    phi[1] = e * (n / wd);
    phi[2] = -e * ((w0 * w0) / wd) * n;
    phi[3] = e * (c - (s / wd) * n);
}

/** Passive gains: K11 = -2 (zeta_n - lam) w_c / w0, K12 = 2 w0 (zeta_n - lam), K2 = w_c (Fossen 2011, 11.4.2). */
NAV_NOINLINE NAV_COLD static void wave_gains(dp_real_t w0, dp_real_t lam, dp_real_t zeta, dp_real_t wc, dp_real_t *K11, dp_real_t *K12,
                       dp_real_t *K2)
{
    *K11 = DP_R(-2.0) * (zeta - lam) * wc / w0;
    *K12 = DP_R(2.0) * w0 * (zeta - lam);
    *K2 = wc;
}

/**
 * Jury test of the discrete wave/position loop over one sample interval, x+ = (I - h K C) Phi3 x with
 * x = (xi1, xi2, eta), Phi3 = blockdiag(Phi_n, 1), K = (K11, K12, K2), C = (0, 1, 1). Characteristic polynomial
 * z^3 + a2 z^2 + a1 z + a0 with a2 = -tr F, a1 = sum of the principal 2x2 minors, a0 = -det F; stable iff
 * p(1) > 0, -p(-1) > 0, |a0| < 1, |a0^2 - 1| > |a0 a2 - a1|. Cost: about 60 flops.
 */
NAV_NOINLINE NAV_COLD static int loop_stable(const dp_real_t p[4], dp_real_t h, dp_real_t K11, dp_real_t K12, dp_real_t K2)
{
    dp_real_t F[3][3];
    dp_real_t tr;
    dp_real_t m2;
    dp_real_t det;
    dp_real_t a2;
    dp_real_t a1;
    dp_real_t a0;

    F[0][0] = p[0] - h * K11 * p[2];
    F[0][1] = p[1] - h * K11 * p[3];
    F[0][2] = -h * K11;
    F[1][0] = (DP_R(1.0) - h * K12) * p[2];
    F[1][1] = (DP_R(1.0) - h * K12) * p[3];
    F[1][2] = -h * K12;
    F[2][0] = -h * K2 * p[2];
    F[2][1] = -h * K2 * p[3];
    F[2][2] = DP_R(1.0) - h * K2;
    tr = F[0][0] + F[1][1] + F[2][2];
    m2 = (F[0][0] * F[1][1] - F[0][1] * F[1][0]) + (F[0][0] * F[2][2] - F[0][2] * F[2][0]) +
         (F[1][1] * F[2][2] - F[1][2] * F[2][1]);
    det = F[0][0] * (F[1][1] * F[2][2] - F[1][2] * F[2][1]) - F[0][1] * (F[1][0] * F[2][2] - F[1][2] * F[2][0]) +
          F[0][2] * (F[1][0] * F[2][1] - F[1][1] * F[2][0]);
    a2 = -tr;
    a1 = m2;
    a0 = -det;
    if (!(DP_R(1.0) + a2 + a1 + a0 > DP_R(0.0))) {
        return 0;
    }
    if (!(DP_R(1.0) - a2 + a1 - a0 > DP_R(0.0))) {
        return 0;
    }
    if (!(DP_FABS(a0) < DP_R(1.0))) {
        return 0;
    }
    return DP_FABS(a0 * a0 - DP_R(1.0)) > DP_FABS(a0 * a2 - a1);
}

/* The n x n matrices of the stability checks (n = 5: explicit gains, n = 6: velocity aiding), row-major and flat:
 * a 2-D array is passed as &m[0][0] (C99 cannot pass one to a pointer-to-const-array parameter without a cast). */
typedef dp_real_t nav_m5_t[5][5];
typedef dp_real_t nav_m6_t[6][6];

/** out = a b, n x n (out distinct from a and b). */
NAV_NOINLINE NAV_COLD static void mat_mul_n(dp_real_t *out, const dp_real_t *a, const dp_real_t *b, int n)
{
    int r, c, k;
    for (r = 0; r < n; ++r) {
        for (c = 0; c < n; ++c) {
            dp_real_t acc = DP_R(0.0);
            for (k = 0; k < n; ++k) {
                acc += a[r * n + k] * b[k * n + c];
            }
            out[r * n + c] = acc;
        }
    }
}

/** ||a||_inf (largest row sum of |a_rc|), n x n; NaN if an entry is NaN. */
NAV_NOINLINE NAV_COLD static dp_real_t mat_norm_n(const dp_real_t *a, int n)
{
    dp_real_t worst = DP_R(0.0);
    int r, c;
    for (r = 0; r < n; ++r) {
        dp_real_t row = DP_R(0.0);
        for (c = 0; c < n; ++c) {
            row += DP_FABS(a[r * n + c]);
        }
        if (!(row <= worst)) {
            worst = row; /* a NaN row is taken, and stays (no comparison with NaN is true) */
        }
    }
    return worst;
}

/** 1 iff ||S^(2^DP_NAV_CHECK_SQ)||_inf < 1/2, n x n (n <= 6; S is overwritten): DP_NAV_CHECK_SQ squarings, stopped
 *  early when the power has vanished (every further one is smaller still) or is growing (or NaN: unstable). */
NAV_NOINLINE NAV_COLD static int powers_vanish_n(dp_real_t *S, int n)
{
    dp_real_t T[36];
    uint32_t q;
    for (q = 0u; q < DP_NAV_CHECK_SQ; ++q) {
        const dp_real_t norm = mat_norm_n(S, n);
        if (!(norm < DP_R(1.0e30))) {
            return 0;
        }
        if (norm < DP_R(1.0e-30)) {
            break;
        }
        mat_mul_n(T, S, S, n);
        memcpy(S, T, (size_t)(n * n) * sizeof(dp_real_t));
    }
    return mat_norm_n(S, n) < DP_R(0.5);
}

/**
 * Stability of one explicit-gain DOF's error loop, x = (xi1, xi2, eta, nu, b) at psi = 0 (file comment of
 * dp_nav.h), for every constant sample interval n dt, n = 1 .. n_max:
 *   one period   A: xi+ = Phi xi,  eta+ = eta + dt nu,  nu+ = nu + dt mi (b - di nu),  b+ = beta b
 *   correction   x += dt K (y - xi2 - eta),  K = (K11, K12, K2, mi K4, K3)  (a per-sample gain)
 *   G_n = A^n (I - dt K C),  C = (0, 1, 1, 0, 0);  accepted iff ||G_n^(2^DP_NAV_CHECK_SQ)||_inf < 1/2.
 * mi = (M^-1)_ii, di = D_ii: the diagonal of the coupled kinetics. Cost: per n, 1 + DP_NAV_CHECK_SQ products
 * (fewer when the power vanishes first) and a rank-one update.
 */
NAV_NOINLINE NAV_COLD static int loop5_stable(const dp_real_t phi[4], dp_real_t dt_s, dp_real_t mi, dp_real_t di,
                                              dp_real_t beta, const dp_real_t K[5], uint32_t n_max)
{
    nav_m5_t A;
    nav_m5_t An;
    nav_m5_t S;
    nav_m5_t T;
    uint32_t n;
    int r, c;

    memset(A, 0, sizeof(A));
    A[0][0] = phi[0];
    A[0][1] = phi[1];
    A[1][0] = phi[2];
    A[1][1] = phi[3];
    A[2][2] = DP_R(1.0);
    A[2][3] = dt_s;
    A[3][3] = DP_R(1.0) - dt_s * mi * di;
    A[3][4] = dt_s * mi;
    A[4][4] = beta;
    memcpy(An, A, sizeof(An));
    for (n = 1u; n <= n_max; ++n) {
        const dp_real_t h = dt_s;
        dp_real_t AK[5];
        /* S = G_n = A^n - h (A^n K) C, C picks columns 1 (xi2) and 2 (eta) */
        for (r = 0; r < 5; ++r) {
            AK[r] = DP_R(0.0);
            for (c = 0; c < 5; ++c) {
                AK[r] += An[r][c] * K[c];
            }
        }
        memcpy(S, An, sizeof(S));
        for (r = 0; r < 5; ++r) {
            S[r][1] -= h * AK[r];
            S[r][2] -= h * AK[r];
        }
        if (!powers_vanish_n(&S[0][0], 5)) {
            return 0;
        }
        /* A^(n+1) = A A^n */
        mat_mul_n(&T[0][0], &A[0][0], &An[0][0], 5);
        memcpy(An, T, sizeof(An));
    }
    return 1;
}

/**
 * Stability of a velocity-aided DOF's six-state error loop, x = (xi1, xi2, xi3, eta, nu, b) at psi = 0 (D-NAV-14),
 * for every constant position interval n = 1 .. n_max, with a velocity sample every period ("dense") and with one
 * at each position sample only ("sparse"):
 *   one period   A: the wave block expm(A_w3 dt) (phi, and the drive column vc = (c1, c2, exp(-a dt))), eta, nu, b
 *                as loop5_stable
 *   corrections  Pv = I - Lv Cv,  Cv = (vwc0, vwc1, 1, 0, 1, 0) (the wave velocity and nu);
 *                Pp = I - Lp Cp,  Cp = (0, 1, 0, 1, 0, 0), the velocity first (dp_nav.h step 3)
 *   dense  G_n = (A Pv)^(n-1) A Pp Pv,   sparse  G_n = A^n Pp Pv;  accepted iff both ||G_n^(2^SQ)||_inf < 1/2.
 * Lp, Lv as dp_nav_t stores them, with the nu component premultiplied by mi. Cost: per n and family 1-2 products
 * and at most DP_NAV_CHECK_SQ squarings of 6 x 6.
 */
NAV_NOINLINE NAV_COLD static int loop6_stable(const dp_real_t phi[4], const dp_real_t vc[3], const dp_real_t vwc[2],
                                              dp_real_t dt_s, dp_real_t mi, dp_real_t di, dp_real_t beta,
                                              const dp_real_t Lp[6], const dp_real_t Lv[6], uint32_t n_max)
{
    static const dp_real_t cp[6] = {DP_R(0.0), DP_R(1.0), DP_R(0.0), DP_R(1.0), DP_R(0.0), DP_R(0.0)};
    const dp_real_t cv[6] = {vwc[0], vwc[1], DP_R(1.0), DP_R(0.0), DP_R(1.0), DP_R(0.0)};
    nav_m6_t A;
    nav_m6_t PpPv; /* Pp Pv */
    nav_m6_t APv;  /* A Pv */
    nav_m6_t Dn;   /* (A Pv)^(n-1) */
    nav_m6_t An;   /* A^n */
    nav_m6_t S;
    nav_m6_t T;
    uint32_t n;
    int r, c;

    memset(A, 0, sizeof(A));
    A[0][0] = phi[0];
    A[0][1] = phi[1];
    A[0][2] = vc[0];
    A[1][0] = phi[2];
    A[1][1] = phi[3];
    A[1][2] = vc[1];
    A[2][2] = vc[2];
    A[3][3] = DP_R(1.0);
    A[3][4] = dt_s;
    A[4][4] = DP_R(1.0) - dt_s * mi * di;
    A[4][5] = dt_s * mi;
    A[5][5] = beta;
    /* Pv = I - Lv cv^T; Pp Pv = Pv - Lp (cp^T Pv) */
    for (r = 0; r < 6; ++r) {
        for (c = 0; c < 6; ++c) {
            S[r][c] = ((r == c) ? DP_R(1.0) : DP_R(0.0)) - Lv[r] * cv[c];
        }
    }
    for (c = 0; c < 6; ++c) {
        dp_real_t row = DP_R(0.0);
        for (r = 0; r < 6; ++r) {
            row += cp[r] * S[r][c];
        }
        for (r = 0; r < 6; ++r) {
            PpPv[r][c] = S[r][c] - Lp[r] * row;
        }
    }
    mat_mul_n(&APv[0][0], &A[0][0], &S[0][0], 6);
    memset(Dn, 0, sizeof(Dn));
    for (r = 0; r < 6; ++r) {
        Dn[r][r] = DP_R(1.0);
    }
    memcpy(An, A, sizeof(An));
    for (n = 1u; n <= n_max; ++n) {
        /* dense: (A Pv)^(n-1) A Pp Pv */
        mat_mul_n(&T[0][0], &A[0][0], &PpPv[0][0], 6);
        mat_mul_n(&S[0][0], &Dn[0][0], &T[0][0], 6);
        if (!powers_vanish_n(&S[0][0], 6)) {
            return 0;
        }
        /* sparse: A^n Pp Pv */
        mat_mul_n(&S[0][0], &An[0][0], &PpPv[0][0], 6);
        if (!powers_vanish_n(&S[0][0], 6)) {
            return 0;
        }
        mat_mul_n(&T[0][0], &APv[0][0], &Dn[0][0], 6);
        memcpy(Dn, T, sizeof(Dn));
        mat_mul_n(&T[0][0], &A[0][0], &An[0][0], 6);
        memcpy(An, T, sizeof(An));
    }
    return 1;
}

/**
 * The wave drive's column of expm(A_w3 dt) (D-NAV-14), A_w3 = [[0, 1, 0], [-w0^2, -2 lam w0, 1], [0, 0, -a]]:
 * with g = (A_w + a I)^-1 e2 = (-1, a) / (a^2 - 2 lam w0 a + w0^2), (c1, c2) = (Phi - exp(-a dt) I) g, and
 * c3 = exp(-a dt) (A_w commutes with Phi; the determinant is positive for lam < 1).
 */
NAV_NOINLINE NAV_COLD static void drive_column(dp_real_t w0, dp_real_t lam, dp_real_t a, dp_real_t dt_s,
                                               const dp_real_t phi[4], dp_real_t vc[3])
{
    const dp_real_t e = NAV_EXP(-a * dt_s);
    const dp_real_t det = a * a - DP_R(2.0) * lam * w0 * a + w0 * w0;
    const dp_real_t g0 = DP_R(-1.0) / det;
    const dp_real_t g1 = a / det;
    vc[0] = (phi[0] - e) * g0 + phi[1] * g1;
    vc[1] = phi[2] * g0 + (phi[3] - e) * g1;
    vc[2] = e;
}

/** The aided gains of DOF i as dp_nav_t stores them: (xi1, xi2, xi3, eta, m L_nu, m L_b), position and velocity. */
NAV_NOINLINE NAV_COLD static void vel_gains(const dp_nav_cfg_t *cfg, int i, dp_real_t m, dp_real_t Lp[6],
                                            dp_real_t Lv[6])
{
    Lp[0] = cfg->L_p_xi1[i];
    Lp[1] = cfg->L_p_xi2[i];
    Lp[2] = cfg->L_p_xi3[i];
    Lp[3] = cfg->L_p_eta[i];
    Lp[4] = m * cfg->L_p_nu[i];
    Lp[5] = m * cfg->L_p_b[i];
    Lv[0] = cfg->L_v_xi1[i];
    Lv[1] = cfg->L_v_xi2[i];
    Lv[2] = cfg->L_v_xi3[i];
    Lv[3] = cfg->L_v_eta[i];
    Lv[4] = m * cfg->L_v_nu[i];
    Lv[5] = m * cfg->L_v_b[i];
}

/*
 * The velocity-aiding fields (D-NAV-14), read only with vel_aid != 0: vel_aid <= 7; gate_vel_m_s (0, 100],
 * gate_vel_rad_s (0, 10], stale_vel_s (0, 60]; per aided DOF vel_drive_rad_s [0.01, 100], its twelve gains finite
 * and |.| <= 1e3, and its six-state loop stable (loop6_stable) for every position interval up to its kind's
 * staleness. Called after the rest of the configuration has been judged.
 */
NAV_NOINLINE NAV_COLD static dp_status_t check_vel(const dp_nav_cfg_t *cfg, const dp_model_t *model, dp_real_t dt_s)
{
    const dp_real_t sc[3] = {cfg->gate_vel_m_s, cfg->gate_vel_rad_s, cfg->stale_vel_s};
    static const dp_real_t hi[3] = {DP_R(100.0), DP_R(10.0), DP_R(60.0)};
    dp_vec3_t m;
    int i, j;

    if (cfg->vel_aid == 0u) {
        return DP_OK;
    }
    if (cfg->vel_aid > 7u) {
        return DP_ERR_INVAL;
    }
    if (!dp_all_finite(sc, 3u)) {
        return DP_ERR_NANINF;
    }
    for (j = 0; j < 3; ++j) {
        if (!(sc[j] > DP_R(0.0)) || !(sc[j] <= hi[j])) {
            return DP_ERR_INVAL;
        }
    }
    mass_scale(model, m);
    for (i = 0; i < DP_DOF; ++i) {
        dp_real_t Lp[6];
        dp_real_t Lv[6];
        dp_real_t p1[4];
        dp_real_t vc[3];
        const dp_real_t a = cfg->vel_drive_rad_s[i];
        const dp_real_t n_stale = ((i < 2) ? cfg->stale_pos_s : cfg->stale_hdg_s) / dt_s;
        uint32_t n_max = DP_NAV_CHECK_N;
        if ((cfg->vel_aid & (1u << i)) == 0u) {
            continue;
        }
        vel_gains(cfg, i, DP_R(1.0), Lp, Lv);
        if (!dp_isfinite(a) || !dp_all_finite(Lp, 6u) || !dp_all_finite(Lv, 6u)) {
            return DP_ERR_NANINF;
        }
        if (!(a >= DP_R(0.01)) || !(a <= DP_R(100.0))) {
            return DP_ERR_INVAL;
        }
        for (j = 0; j < 6; ++j) {
            if (!(DP_FABS(Lp[j]) <= NAV_K_EXPLICIT_MAX) || !(DP_FABS(Lv[j]) <= NAV_K_EXPLICIT_MAX)) {
                return DP_ERR_INVAL;
            }
        }
        if (n_stale < (dp_real_t)DP_NAV_CHECK_N) {
            n_max = (uint32_t)n_stale;
            n_max += ((dp_real_t)n_max < n_stale) ? 1u : 0u; /* ceil */
        }
        vel_gains(cfg, i, m[i], Lp, Lv);
        Lp[4] *= model->Minv[i][i];
        Lv[4] *= model->Minv[i][i];
        wave_phi(cfg->omega0_rad_s[i], cfg->lambda[i], dt_s, p1);
        drive_column(cfg->omega0_rad_s[i], cfg->lambda[i], a, dt_s, p1, vc);
        {
            const dp_real_t vwc[2] = {-cfg->omega0_rad_s[i] * cfg->omega0_rad_s[i],
                                      DP_R(-2.0) * cfg->lambda[i] * cfg->omega0_rad_s[i]};
            if (!loop6_stable(p1, vc, vwc, dt_s, model->Minv[i][i], model->D[i][i], NAV_EXP(-dt_s / cfg->T_b_s[i]),
                              Lp, Lv, n_max)) {
                return DP_ERR_INVAL;
            }
        }
    }
    return DP_OK;
}

static int in_range(dp_real_t x, dp_real_t lo, dp_real_t hi)
{
    return (x >= lo) && (x <= hi);
}

/*
 * Validation order: NULL -> INVAL; mode -> INVAL; (WAVE_FILTER only) any non-finite real -> NANINF; then the
 * ranges of dp_nav.h, Fossen's ordering and the Jury test (explicit-gain DOFs: their ranges and loop5_stable)
 * -> INVAL.
 */
NAV_COLD dp_status_t dp_nav_check(const dp_nav_cfg_t *cfg, const dp_model_t *model, dp_real_t dt_s)
{
    dp_real_t sc[9];
    dp_real_t n_real;
    uint32_t n_corr;
    int i;

    if ((cfg == NULL) || (model == NULL)) {
        return DP_ERR_INVAL;
    }
    if ((cfg->mode != DP_NAV_MODE_MEASURED) && (cfg->mode != DP_NAV_MODE_WAVE_FILTER)) {
        return DP_ERR_INVAL;
    }
    if (cfg->mode == DP_NAV_MODE_MEASURED) {
        return DP_OK;
    }
    sc[0] = cfg->gate_pos_m;
    sc[1] = cfg->gate_pos_rate_m_s;
    sc[2] = cfg->gate_hdg_rad;
    sc[3] = cfg->gate_hdg_rate_rad_s;
    sc[4] = cfg->stale_pos_s;
    sc[5] = cfg->stale_hdg_s;
    sc[6] = cfg->corr_dt_max_s;
    sc[7] = cfg->lag_max_s;
    sc[8] = dt_s;
    if (!dp_all_finite(cfg->omega0_rad_s, DP_DOF) || !dp_all_finite(cfg->lambda, DP_DOF) ||
        !dp_all_finite(cfg->zeta_n, DP_DOF) || !dp_all_finite(cfg->omega_c_rad_s, DP_DOF) ||
        !dp_all_finite(cfg->T_b_s, DP_DOF) || !dp_all_finite(cfg->k3, DP_DOF) || !dp_all_finite(cfg->k4, DP_DOF) ||
        !dp_all_finite(cfg->K11, DP_DOF) || !dp_all_finite(cfg->K12, DP_DOF) || !dp_all_finite(cfg->K2, DP_DOF) ||
        !dp_all_finite(sc, 9u)) {
        return DP_ERR_NANINF;
    }
    if (!(dt_s > DP_R(0.0)) || (dt_s > DP_R(10.0)) || (cfg->explicit_gains > 7u)) {
        return DP_ERR_INVAL;
    }
    /* ranges (dp_nav.h): per DOF [w0, lam, zeta_n, w_c, T_b, k3, k4], then the scalars of sc[] (lo open: >) */
    for (i = 0; i < DP_DOF; ++i) {
        static const dp_real_t lo[7] = {DP_R(0.1), DP_R(0.01), DP_R(0.0), DP_R(0.0), DP_R(1.0), DP_R(0.0),
                                        DP_R(0.0)};
        static const dp_real_t hi[7] = {DP_R(3.0), DP_R(0.9), DP_R(2.0), DP_R(10.0), DP_R(1.0e5), DP_R(1.0e3),
                                        DP_R(1.0e3)};
        const dp_real_t v[7] = {cfg->omega0_rad_s[i], cfg->lambda[i], cfg->zeta_n[i], cfg->omega_c_rad_s[i],
                                cfg->T_b_s[i], cfg->k3[i], cfg->k4[i]};
        const dp_real_t kmax = NAV_K_EXPLICIT_MAX;
        int j;
        if ((cfg->explicit_gains & (1u << i)) != 0u) {
            /* explicit: w0, lam, T_b closed; k3, k4 > 0; |K11|, |K12| <= kmax, K2 in (0, kmax]; stability below */
            for (j = 0; j < 7; ++j) {
                if ((j != 2) && (j != 3) && (!(v[j] >= lo[j]) || !(v[j] <= hi[j]))) {
                    return DP_ERR_INVAL;
                }
            }
            if (!(v[5] > DP_R(0.0)) || !(v[6] > DP_R(0.0)) || !(DP_FABS(cfg->K11[i]) <= kmax) ||
                !(DP_FABS(cfg->K12[i]) <= kmax) || !(cfg->K2[i] > DP_R(0.0)) || !(cfg->K2[i] <= kmax)) {
                return DP_ERR_INVAL;
            }
            continue;
        }
        for (j = 0; j < 7; ++j) {
            /* zeta_n > lam, w_c > w0 and k3, k4 > 0 are strict (below); the others closed */
            if (!(v[j] >= lo[j]) || !(v[j] <= hi[j])) {
                return DP_ERR_INVAL;
            }
        }
        /* zeta_n > lam, w_c > w0, and Fossen's passivity ordering 1 / T_b < k3 / k4 < w0 (so k3, k4 > 0) */
        if (!(v[2] > v[1]) || !(v[3] > v[0]) || !(v[5] > v[6] / v[4]) || !(v[5] < v[6] * v[0])) {
            return DP_ERR_INVAL;
        }
    }
    for (i = 0; i < 8; ++i) {
        /* gate_pos (0, 1e3], rate [0, 100], gate_hdg (0, pi], rate [0, 1], stale (0, 3600] x2, -, lag [0, 10] */
        static const dp_real_t lo[8] = {DP_R(0.0), DP_R(0.0), DP_R(0.0), DP_R(0.0), DP_R(0.0), DP_R(0.0),
                                        DP_R(0.0), DP_R(0.0)};
        static const dp_real_t hi[8] = {DP_R(1.0e3), DP_R(100.0), DP_PI, DP_R(1.0), DP_R(3600.0), DP_R(3600.0),
                                        DP_R(1.0e9), DP_R(10.0)};
        static const uint8_t open_lo[8] = {1u, 0u, 1u, 0u, 1u, 1u, 0u, 0u};
        if (!(sc[i] >= lo[i]) || !(sc[i] <= hi[i]) || ((open_lo[i] != 0u) && !(sc[i] > lo[i]))) {
            return DP_ERR_INVAL;
        }
    }
    if ((cfg->reacq_n < 1u) || (cfg->reacq_n > 1000u)) {
        return DP_ERR_INVAL;
    }
    /* corr_dt_max_s in [dt, 64 dt] (relative slack 1e-4 for the float rounding of a multiple of dt) */
    n_real = cfg->corr_dt_max_s / dt_s;
    if (!(n_real >= DP_R(0.9999)) || !(n_real <= DP_R(64.0) * DP_R(1.0001))) {
        return DP_ERR_INVAL;
    }
    n_corr = (uint32_t)(n_real + DP_R(0.5));
    /* Jury stability of the wave/position loop for every constant sample interval n dt, n = 1 .. DP_NAV_CHECK_N;
     * a DOF with explicit gains: its whole five-state loop (loop5_stable) */
    for (i = 0; i < DP_DOF; ++i) {
        dp_real_t p1[4];
        dp_real_t pn[4];
        dp_real_t K11;
        dp_real_t K12;
        dp_real_t K2;
        uint32_t n;
        wave_phi(cfg->omega0_rad_s[i], cfg->lambda[i], dt_s, p1);
        if ((cfg->explicit_gains & (1u << i)) != 0u) {
            /* the kind's staleness in periods: position for DOFs 0, 1, heading for 2 */
            const dp_real_t n_stale = ((i < 2) ? cfg->stale_pos_s : cfg->stale_hdg_s) / dt_s;
            uint32_t n_max = DP_NAV_CHECK_N;
            dp_vec3_t m;
            dp_real_t K[5];
            if (n_stale < (dp_real_t)DP_NAV_CHECK_N) {
                n_max = (uint32_t)n_stale;
                n_max += ((dp_real_t)n_max < n_stale) ? 1u : 0u; /* ceil */
            }
            mass_scale(model, m);
            K[0] = cfg->K11[i];
            K[1] = cfg->K12[i];
            K[2] = cfg->K2[i];
            K[3] = model->Minv[i][i] * m[i] * cfg->k4[i];
            K[4] = m[i] * cfg->k3[i];
            if (!loop5_stable(p1, dt_s, model->Minv[i][i], model->D[i][i], NAV_EXP(-dt_s / cfg->T_b_s[i]), K,
                              n_max)) {
                return DP_ERR_INVAL;
            }
            continue;
        }
        wave_gains(cfg->omega0_rad_s[i], cfg->lambda[i], cfg->zeta_n[i], cfg->omega_c_rad_s[i], &K11, &K12, &K2);
        memcpy(pn, p1, sizeof(pn));
        for (n = 1u; n <= DP_NAV_CHECK_N; ++n) {
            const dp_real_t h = (dp_real_t)((n < n_corr) ? n : n_corr) * dt_s;
            dp_real_t q[4];
            if (!loop_stable(pn, h, K11, K12, K2)) {
                return DP_ERR_INVAL;
            }
            /* Phi_(n+1) = Phi_1 Phi_n */
            q[0] = p1[0] * pn[0] + p1[1] * pn[2];
            q[1] = p1[0] * pn[1] + p1[1] * pn[3];
            q[2] = p1[2] * pn[0] + p1[3] * pn[2];
            q[3] = p1[2] * pn[1] + p1[3] * pn[3];
            memcpy(pn, q, sizeof(pn));
        }
    }
    return check_vel(cfg, model, dt_s);
}

/* The coefficients derived from a checked WAVE_FILTER configuration (init and retune); the estimates are kept. */
NAV_COLD static void nav_derive(dp_nav_t *self, const dp_nav_cfg_t *cfg)
{
    dp_vec3_t m;
    int i;

    mass_scale(self->model, m);
    for (i = 0; i < DP_DOF; ++i) {
        wave_phi(cfg->omega0_rad_s[i], cfg->lambda[i], self->dt_s, self->phi[i]);
        if ((cfg->explicit_gains & (1u << i)) != 0u) {
            self->K11[i] = cfg->K11[i];
            self->K12[i] = cfg->K12[i];
            self->K2[i] = cfg->K2[i];
        } else {
            wave_gains(cfg->omega0_rad_s[i], cfg->lambda[i], cfg->zeta_n[i], cfg->omega_c_rad_s[i], &self->K11[i],
                       &self->K12[i], &self->K2[i]);
        }
        /* K3 = m o k3, K4 = m o k4 */
        self->K3[i] = m[i] * cfg->k3[i];
        self->K4[i] = m[i] * cfg->k4[i];
        /* beta = exp(-dt / T_b): exact step of b_dot = -T_b^-1 b */
        self->beta[i] = NAV_EXP(-self->dt_s / cfg->T_b_s[i]);
        /* velocity aiding (D-NAV-14): the drive column, the wave velocity's coefficients, the gains; a DOF that is
         * not aided keeps xi3 = 0 (a retune that removes its bit drops its drive) */
        if ((cfg->vel_aid & (1u << i)) != 0u) {
            drive_column(cfg->omega0_rad_s[i], cfg->lambda[i], cfg->vel_drive_rad_s[i], self->dt_s, self->phi[i],
                         self->vcoup[i]);
            self->vwc[i][0] = -cfg->omega0_rad_s[i] * cfg->omega0_rad_s[i];
            self->vwc[i][1] = DP_R(-2.0) * cfg->lambda[i] * cfg->omega0_rad_s[i];
            vel_gains(cfg, i, m[i], self->Lp[i], self->Lv[i]);
        } else {
            memset(self->vcoup[i], 0, sizeof(self->vcoup[i]));
            memset(self->vwc[i], 0, sizeof(self->vwc[i]));
            memset(self->Lp[i], 0, sizeof(self->Lp[i]));
            memset(self->Lv[i], 0, sizeof(self->Lv[i]));
            self->est.xi[i][2] = DP_R(0.0);
        }
    }
    self->vel_bits = (uint8_t)cfg->vel_aid;
    self->gate_vel[0] = cfg->gate_vel_m_s;
    self->gate_vel[1] = cfg->gate_vel_rad_s;
    self->stale_vel_s = cfg->stale_vel_s;
    self->gate0[DP_NAV_POS] = cfg->gate_pos_m;
    self->gate_rate[DP_NAV_POS] = cfg->gate_pos_rate_m_s;
    self->gate0[DP_NAV_HDG] = cfg->gate_hdg_rad;
    self->gate_rate[DP_NAV_HDG] = cfg->gate_hdg_rate_rad_s;
    self->stale_s[DP_NAV_POS] = cfg->stale_pos_s;
    self->stale_s[DP_NAV_HDG] = cfg->stale_hdg_s;
    self->lag_max_s = cfg->lag_max_s;
    self->n_corr_max = (uint16_t)(cfg->corr_dt_max_s / self->dt_s + DP_R(0.5));
    self->reacq_n = (uint16_t)cfg->reacq_n;
    self->explicit_bits = (uint8_t)cfg->explicit_gains;
}

NAV_COLD dp_status_t dp_nav_init(dp_nav_t *self, const dp_nav_cfg_t *cfg, const dp_model_t *model, dp_real_t dt_s)
{
    dp_status_t st;

    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    memset(self, 0, sizeof(*self));
    st = dp_nav_check(cfg, model, dt_s);
    if (st != DP_OK) {
        return st;
    }
    self->model = model;
    self->dt_s = dt_s;
    self->mode = (uint8_t)cfg->mode;
    self->n_vel = UINT32_MAX; /* no velocity sample yet */
    if (cfg->mode == DP_NAV_MODE_WAVE_FILTER) {
        nav_derive(self, cfg);
    }
    return DP_OK;
}

NAV_COLD dp_status_t dp_nav_retune(dp_nav_t *self, const dp_nav_cfg_t *cfg)
{
    dp_status_t st;

    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    st = dp_nav_check(cfg, self->model, self->dt_s);
    if (st != DP_OK) {
        return st;
    }
    if ((uint8_t)cfg->mode != self->mode) {
        return DP_ERR_COLD;
    }
    if (cfg->mode == DP_NAV_MODE_WAVE_FILTER) {
        nav_derive(self, cfg);
    }
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Measurements                                                                                                      */
/* ---------------------------------------------------------------------------------------------------------------- */

/* age = n dt + lag of the last accepted sample of kind k */
static dp_real_t age_of(const dp_nav_t *self, int k)
{
    return (dp_real_t)self->n[k] * self->dt_s + self->lag_s[k];
}

dp_status_t dp_nav_check_meas(const dp_nav_t *self, const dp_nav_meas_t *meas)
{
    /* the flagged fields, their magnitude limits and lags: [x, y, psi, u, v, r], (pos lag, hdg lag) */
    static const dp_real_t lim[6] = {NAV_POS_ABS_MAX_M, NAV_POS_ABS_MAX_M, NAV_PSI_ABS_MAX_RAD, NAV_SPEED_ABS_MAX_M_S,
                                     NAV_SPEED_ABS_MAX_M_S, NAV_RATE_ABS_MAX_RAD_S};
    const uint32_t f = meas->flags;
    const dp_real_t v[6] = {meas->eta[0], meas->eta[1], meas->eta[2], meas->nu[0], meas->nu[1], meas->nu[2]};
    const dp_real_t lag[2] = {meas->pos_lag_s, meas->hdg_lag_s};
    /* field i is read if its kind's flag is set: 0, 1 -> POS; 2 -> HDG; 3..5 -> VEL */
    static const uint32_t kind[6] = {DP_MEAS_POS, DP_MEAS_POS, DP_MEAS_HDG, DP_MEAS_VEL, DP_MEAS_VEL, DP_MEAS_VEL};
    int range_bad = 0;
    int i;

    for (i = 0; i < 6; ++i) {
        if ((f & kind[i]) != 0u) {
            if (!dp_isfinite(v[i])) {
                return DP_ERR_NANINF;
            }
            range_bad |= DP_FABS(v[i]) > lim[i];
        }
    }
    for (i = 0; i < 2; ++i) {
        if ((f & kind_flag[i]) != 0u) {
            if (!dp_isfinite(lag[i])) {
                return DP_ERR_NANINF;
            }
            range_bad |= !in_range(lag[i], DP_R(0.0), self->lag_max_s);
            /* out of order: not newer than the last accepted sample of its kind, lag >= age (n > 0) */
            range_bad |= ((self->status_bits & ST_INIT(i)) != 0u) && (self->n[i] > 0u) && (lag[i] >= age_of(self, i));
        }
    }
    if (range_bad) {
        return DP_ERR_RANGE;
    }
    return DP_OK;
}

/** Initialise kind k from its sample: position eta[0..1] (wave states of x, y zeroed) or heading eta[2]. */
NAV_NOINLINE static void init_kind(dp_nav_t *self, int k, const dp_nav_meas_t *meas)
{
    const dp_real_t lag[2] = {meas->pos_lag_s, meas->hdg_lag_s};
    int i;
    for (i = (k == DP_NAV_POS) ? 0 : 2; i < ((k == DP_NAV_POS) ? 2 : 3); ++i) {
        self->est.eta_hat[i] = (i == 2) ? dp_wrap_pi(meas->eta[2]) : meas->eta[i];
        self->est.xi[i][0] = DP_R(0.0);
        self->est.xi[i][1] = DP_R(0.0);
        self->est.xi[i][2] = DP_R(0.0);
    }
    self->n[k] = 0u;
    self->lag_s[k] = lag[k];
    self->run[k] = 0u;
    self->gate_hold[k] = DP_R(0.0);
    self->status_bits = (uint8_t)(self->status_bits | ST_INIT(k) | ST_LOCK(k));
    dp_count(&self->n_accepted[k]);
}

/** Initialise every flagged kind (and nu_hat from a velocity sample). */
static void init_flagged(dp_nav_t *self, const dp_nav_meas_t *meas)
{
    int k;
    for (k = 0; k < 2; ++k) {
        if ((meas->flags & kind_flag[k]) != 0u) {
            init_kind(self, k, meas);
        }
    }
    if ((meas->flags & DP_MEAS_VEL) != 0u) {
        dp_vcopy(self->est.nu_hat, meas->nu);
    }
}

NAV_COLD dp_status_t dp_nav_reset(dp_nav_t *self, const dp_nav_meas_t *meas)
{
    dp_status_t st;

    if ((self == NULL) || (meas == NULL) || (self->model == NULL) ||
        (self->mode != (uint8_t)DP_NAV_MODE_WAVE_FILTER)) {
        return DP_ERR_INVAL;
    }
    /* a reset starts a new track: no order check against the previous one (status bits cleared first; they are
     * restored if the measurement is refused, so a refused reset changes nothing) */
    {
        const uint8_t bits = self->status_bits;
        self->status_bits = 0u;
        st = dp_nav_check_meas(self, meas);
        if (st != DP_OK) {
            self->status_bits = bits;
            return st;
        }
    }
    dp_vzero(self->est.b_hat);
    dp_vzero(self->est.nu_hat);
    memset(self->est.xi, 0, sizeof(self->est.xi));
    self->n[DP_NAV_POS] = 0u;
    self->n[DP_NAV_HDG] = 0u;
    self->gate_hold[DP_NAV_POS] = DP_R(0.0); /* a new track has nothing to catch up with */
    self->gate_hold[DP_NAV_HDG] = DP_R(0.0);
    self->n_vel = UINT32_MAX;
    init_flagged(self, meas);
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Step                                                                                                              */
/* ---------------------------------------------------------------------------------------------------------------- */

static int both_init(const dp_nav_t *self)
{
    return (self->status_bits & ST_BOTH_INIT) == ST_BOTH_INIT;
}

/** Ages at this step, and the STALE / INIT flags (out->flags is overwritten). */
NAV_NOINLINE static void nav_ages(const dp_nav_t *self, dp_nav_out_t *out)
{
    /* DP_NAV_FLAG_POS_STALE = 1 << DP_NAV_POS, DP_NAV_FLAG_HDG_STALE = 1 << DP_NAV_HDG */
    dp_real_t age[2];
    int k;

    out->flags = both_init(self) ? 0u : DP_NAV_FLAG_INIT;
    for (k = 0; k < 2; ++k) {
        age[k] = age_of(self, k);
        if (((self->status_bits & ST_INIT(k)) == 0u) || (age[k] > self->stale_s[k])) {
            out->flags |= 1u << k;
        }
    }
    out->pos_age_s = age[DP_NAV_POS];
    out->hdg_age_s = age[DP_NAV_HDG];
}

int dp_nav_pos_initialised(const dp_nav_t *self)
{
    return (self->status_bits & ST_INIT(DP_NAV_POS)) != 0u;
}

dp_real_t dp_nav_gate(const dp_nav_t *self, int k)
{
    return self->gate0[k] + self->gate_rate[k] * age_of(self, k) + self->gate_hold[k];
}

int dp_nav_catching_up(const dp_nav_t *self, int k)
{
    return self->gate_hold[k] > DP_R(0.0);
}

void dp_nav_peek(const dp_nav_t *self, dp_nav_out_t *out)
{
    int i;

    dp_vcopy(out->eta_hat, self->est.eta_hat);
    dp_vcopy(out->nu_hat, self->est.nu_hat);
    dp_vcopy(out->b_hat, self->est.b_hat);
    for (i = 0; i < DP_DOF; ++i) {
        out->eta_wf[i] = self->est.xi[i][1];
    }
    nav_ages(self, out);
}

/*
 * Catch-up gate (D-NAV-13): after the sample that completes a re-acquisition (open = 1), or any accepted sample
 * while the hold is open, hold = |y~| if that exceeds the age-0 gate, else 0 (closed: the estimate is back).
 */
static void gate_catch_up(dp_nav_t *self, int k, dp_real_t innov2, int open)
{
    const dp_real_t g0 = self->gate0[k];
    if ((open || (self->gate_hold[k] > DP_R(0.0))) && (innov2 > g0 * g0)) {
        self->gate_hold[k] = DP_SQRT(innov2);
    } else {
        self->gate_hold[k] = DP_R(0.0);
    }
}

/*
 * Gate and re-acquisition of one sample of kind k (step 2 of dp_nav.h). innov2 is |y~|^2 (position) or y~^2
 * (heading). Returns 0 (not used), 1 (used) or 2 (used: the sample that completes a re-acquisition; its
 * injection step is one period, not the gap, so that the recovery never jumps). Updates lock/run, the catch-up
 * gate and counters.
 */
NAV_NOINLINE static int gate_sample(dp_nav_t *self, int k, dp_real_t innov2, uint32_t *flags)
{
    const dp_real_t age = age_of(self, k);
    /* g = gate0 + rate age + hold;  accept iff |y~|^2 <= g^2 (hold: the catch-up gate, 0 but after a gap) */
    const dp_real_t g = self->gate0[k] + self->gate_rate[k] * age + self->gate_hold[k];
    if (!(innov2 <= g * g)) {
        dp_count(&self->n_rejected[k]);
        *flags |= DP_NAV_FLAG_OUTLIER;
        self->status_bits = (uint8_t)(self->status_bits & (uint8_t)~ST_LOCK(k));
        self->run[k] = 0u;
        return 0;
    }
    if (age > self->stale_s[k]) {
        self->status_bits = (uint8_t)(self->status_bits & (uint8_t)~ST_LOCK(k));
    }
    if ((self->status_bits & ST_LOCK(k)) == 0u) {
        if (self->run[k] < UINT16_MAX) {
            ++self->run[k];
        }
        if (self->run[k] < self->reacq_n) {
            *flags |= DP_NAV_FLAG_REACQ; /* held back: neither used nor counted */
            return 0;
        }
        self->run[k] = 0u;
        self->status_bits = (uint8_t)(self->status_bits | ST_LOCK(k));
        dp_count(&self->n_accepted[k]);
        gate_catch_up(self, k, innov2, 1);
        return 2;
    }
    dp_count(&self->n_accepted[k]);
    gate_catch_up(self, k, innov2, 0);
    return 1;
}

static void count_period(uint32_t *n)
{
    if (*n < UINT32_MAX) {
        ++*n;
    }
}

dp_status_t dp_nav_step(dp_nav_t *self, const dp_nav_meas_t *meas, const dp_vec3_t tau_T, dp_nav_out_t *out)
{
    dp_status_t st;
    uint32_t flags = 0u;
    uint32_t f;
    uint32_t used = 0u; /* bit k: a sample of kind k was used this period */
    int vel_used = 0;   /* a velocity sample was used this period (D-NAV-14) */
    dp_vec3_t w = {DP_R(0.0), DP_R(0.0), DP_R(0.0)};

    if ((self == NULL) || (meas == NULL) || (tau_T == NULL) || (out == NULL) || (self->model == NULL) ||
        (self->mode != (uint8_t)DP_NAV_MODE_WAVE_FILTER)) {
        return DP_ERR_INVAL;
    }
    /* 1. refuse bad input: nothing but the refusal counter changes */
    st = dp_nav_check_meas(self, meas);
    if ((st == DP_OK) && !dp_all_finite(tau_T, DP_DOF)) {
        st = DP_ERR_NANINF;
    }
    if (st != DP_OK) {
        dp_count((st == DP_ERR_NANINF) ? &self->n_refused_naninf : &self->n_refused_range);
        dp_nav_peek(self, out);
        return st;
    }
    f = meas->flags;

    if (!both_init(self)) {
        /* not yet initialised: every sample (re)initialises its kind, nothing is predicted */
        init_flagged(self, meas);
        dp_nav_peek(self, out);
        count_period(&self->n[DP_NAV_POS]);
        count_period(&self->n[DP_NAV_HDG]);
        count_period(&self->n_vel);
        return both_init(self) ? DP_OK : DP_ERR_STATE;
    }

    {
        dp_nav_est_t x = self->est; /* corrected estimates at k */
        dp_nav_est_t p;             /* predicted estimates at k+1 */
        dp_vec3_t v;
        dp_vec3_t q;
        dp_vec3_t rhs;
        dp_vec3_t e;
        dp_real_t c;
        dp_real_t s;
        uint32_t aided = 0u; /* bit i: DOF i runs on the velocity-aided gains this period (D-NAV-14) */
        int i;

        /* 2v. velocity aiding (D-NAV-14), first: the earth-frame innovation e_v = R(psi^) (nu_m - nu^) - v_wf
         *     (yaw: r_m - r^ - v_wf), v_wf = vwc o (xi1, xi2) + xi3; gated (horizontal, yaw rate); an accepted part
         *     corrects its DOFs' states with L_v (b += m o L_v_b e_v; the nu part, m o L_v_nu e_v, is gathered in
         *     v and applied with the position's below: nu does not enter y^) */
        dp_vzero(v);
        c = DP_R(1.0);
        s = DP_R(0.0);
        if ((self->vel_bits != 0u) && ((f & DP_MEAS_VEL) != 0u)) {
            uint32_t ok = 0u;
            dp_real_t dn[2];
            c = DP_COS(x.eta_hat[2]);
            s = DP_SIN(x.eta_hat[2]);
            dn[0] = meas->nu[0] - x.nu_hat[0];
            dn[1] = meas->nu[1] - x.nu_hat[1];
            e[0] = c * dn[0] - s * dn[1];
            e[1] = s * dn[0] + c * dn[1];
            e[2] = meas->nu[2] - x.nu_hat[2];
            for (i = 0; i < DP_DOF; ++i) {
                e[i] -= self->vwc[i][0] * x.xi[i][0] + self->vwc[i][1] * x.xi[i][1] + x.xi[i][2];
            }
            if (((self->vel_bits & 3u) != 0u) &&
                (e[0] * e[0] + e[1] * e[1] <= self->gate_vel[0] * self->gate_vel[0])) {
                ok |= self->vel_bits & 3u;
            }
            if (((self->vel_bits & 4u) != 0u) && (e[2] * e[2] <= self->gate_vel[1] * self->gate_vel[1])) {
                ok |= 4u;
            }
            if (ok != (uint32_t)self->vel_bits) {
                dp_count(&self->n_vel_rejected);
                flags |= DP_NAV_FLAG_VEL_OUTLIER;
            }
            if (ok != 0u) {
                dp_count(&self->n_vel_accepted);
                vel_used = 1;
                for (i = 0; i < DP_DOF; ++i) {
                    const dp_real_t *L = self->Lv[i];
                    const dp_real_t ei = (((ok >> (uint32_t)i) & 1u) != 0u) ? e[i] : DP_R(0.0);
                    x.xi[i][0] += L[0] * ei;
                    x.xi[i][1] += L[1] * ei;
                    x.xi[i][2] += L[2] * ei;
                    x.eta_hat[i] += L[3] * ei;
                    x.b_hat[i] += L[5] * ei;
                    v[i] = L[4] * ei;
                }
            }
        }
        if ((self->vel_bits != 0u) && (vel_used || ((dp_real_t)self->n_vel * self->dt_s <= self->stale_vel_s))) {
            aided = self->vel_bits;
            flags |= DP_NAV_FLAG_VEL_AIDED;
        }

        /* 2. innovations against y^ = eta^ + xi2 (after the velocity correction; psi^ unwrapped until step 3's
         *    end, y~_psi is wrapped) and the gates; n == 0: the reset's own sample again (skip) */
        /* y~ = y - (eta^ + xi2);  y~_psi = wrap(psi_m - (psi^ + xi2_psi)) */
        e[0] = meas->eta[0] - (x.eta_hat[0] + x.xi[0][1]);
        e[1] = meas->eta[1] - (x.eta_hat[1] + x.xi[1][1]);
        e[2] = dp_wrap_pi(meas->eta[2] - (x.eta_hat[2] + x.xi[2][1]));
        {
            int k;
            for (k = 0; k < 2; ++k) {
                int use;
                if (((f & kind_flag[k]) == 0u) || (self->n[k] == 0u)) {
                    continue;
                }
                use = gate_sample(self, k, (k == DP_NAV_POS) ? (e[0] * e[0] + e[1] * e[1]) : (e[2] * e[2]), &flags);
                if (use != 0) {
                    /* w = h y~, h = min(n, n_corr_max) dt (h = dt for the sample that completes a re-acquisition,
                     * and for a DOF with explicit, per-sample gains); an aided DOF takes L_p y~ below */
                    const uint32_t n = (use == 2) ? 1u : self->n[k];
                    const dp_real_t h = (dp_real_t)((n < self->n_corr_max) ? n : self->n_corr_max) * self->dt_s;
                    for (i = (k == DP_NAV_POS) ? 0 : 2; i < ((k == DP_NAV_POS) ? 2 : 3); ++i) {
                        const int expl = (((uint32_t)self->explicit_bits >> (uint32_t)i) & 1u) != 0u;
                        w[i] = expl ? self->dt_s * e[i] : h * e[i];
                    }
                    used |= 1u << k;
                }
            }
        }

        /* 3. correction (Euler step h of the injection terms):
         *    xi1 += K11 w,  xi2 += K12 w,  eta += K2 w,  b += K3 o w,  nu += M^-1 R^T(psi^) (K4 o w);
         *    an aided DOF instead (xi1, xi2, xi3, eta) += L_p y~, b += m o L_p_b y~, nu += ... (m o L_p_nu y~);
         *    R(psi^) of the predicted heading for the velocity's and the position's nu parts alike */
        if (used != 0u) {
            if (!vel_used) {
                c = DP_COS(x.eta_hat[2]);
                s = DP_SIN(x.eta_hat[2]);
            }
            for (i = 0; i < DP_DOF; ++i) {
                if ((((aided >> (uint32_t)i) & 1u) != 0u)) {
                    const dp_real_t *L = self->Lp[i];
                    const dp_real_t ei = (((used >> ((i < 2) ? 0u : 1u)) & 1u) != 0u) ? e[i] : DP_R(0.0);
                    x.xi[i][0] += L[0] * ei;
                    x.xi[i][1] += L[1] * ei;
                    x.xi[i][2] += L[2] * ei;
                    x.eta_hat[i] += L[3] * ei;
                    x.b_hat[i] += L[5] * ei;
                    v[i] += L[4] * ei;
                    continue;
                }
                x.xi[i][0] += self->K11[i] * w[i];
                x.xi[i][1] += self->K12[i] * w[i];
                x.eta_hat[i] += self->K2[i] * w[i];
                x.b_hat[i] += self->K3[i] * w[i];
                v[i] += self->K4[i] * w[i];
            }
        }
        if ((used != 0u) || vel_used) {
            /* nu += M^-1 R^T(psi^) v */
            q[0] = c * v[0] + s * v[1];
            q[1] = -s * v[0] + c * v[1];
            q[2] = v[2];
            dp_mat3_mul_vec(v, self->model->Minv, q);
            dp_vadd(x.nu_hat, x.nu_hat, v);
            x.eta_hat[2] = dp_wrap_pi(x.eta_hat[2]);
        }

        /* 5. prediction to k+1 with tau_T:
         *    nu+  = nu + dt M^-1 (tau_T - D nu + R^T(psi) b)       (forward Euler, D-NAV-1)
         *    eta+ = eta + dt R(psi) nu
         *    xi+  = Phi xi,  b+ = beta o b                         (exact) */
        c = DP_COS(x.eta_hat[2]);
        s = DP_SIN(x.eta_hat[2]);
        dp_mat3_mul_vec(v, self->model->D, x.nu_hat);
        rhs[0] = tau_T[0] - v[0] + (c * x.b_hat[0] + s * x.b_hat[1]);
        rhs[1] = tau_T[1] - v[1] + (-s * x.b_hat[0] + c * x.b_hat[1]);
        rhs[2] = tau_T[2] - v[2] + x.b_hat[2];
        dp_mat3_mul_vec(q, self->model->Minv, rhs);
        dp_vaxpy(p.nu_hat, x.nu_hat, self->dt_s, q);
        p.eta_hat[0] = x.eta_hat[0] + self->dt_s * (c * x.nu_hat[0] - s * x.nu_hat[1]);
        p.eta_hat[1] = x.eta_hat[1] + self->dt_s * (s * x.nu_hat[0] + c * x.nu_hat[1]);
        p.eta_hat[2] = dp_wrap_pi(x.eta_hat[2] + self->dt_s * x.nu_hat[2]);
        for (i = 0; i < DP_DOF; ++i) {
            const dp_real_t *ph = self->phi[i];
            p.xi[i][0] = ph[0] * x.xi[i][0] + ph[1] * x.xi[i][1];
            p.xi[i][1] = ph[2] * x.xi[i][0] + ph[3] * x.xi[i][1];
            p.xi[i][2] = DP_R(0.0);
            if ((((uint32_t)self->vel_bits >> (uint32_t)i) & 1u) != 0u) {
                /* the wave drive of an aided DOF (D-NAV-14): exact step of the third state and its coupling */
                const dp_real_t *vc = self->vcoup[i];
                p.xi[i][0] += vc[0] * x.xi[i][2];
                p.xi[i][1] += vc[1] * x.xi[i][2];
                p.xi[i][2] = vc[2] * x.xi[i][2];
            }
            p.b_hat[i] = self->beta[i] * x.b_hat[i];
        }
        if (!dp_all_finite(&p.eta_hat[0], sizeof(p) / sizeof(dp_real_t))) {
            /* 5'. refuse: keep the state as it was before this call (sample bookkeeping included) */
            dp_count(&self->n_upd_rejected);
            dp_nav_peek(self, out);
            out->flags |= flags | DP_NAV_FLAG_UPD_REJECTED;
            return DP_OK;
        }
        /* 4. output at k: the corrected estimates */
        dp_vcopy(out->eta_hat, x.eta_hat);
        dp_vcopy(out->nu_hat, x.nu_hat);
        dp_vcopy(out->b_hat, x.b_hat);
        for (i = 0; i < DP_DOF; ++i) {
            out->eta_wf[i] = x.xi[i][1];
        }
        self->est = p;
    }

    /* sample bookkeeping: an accepted sample restarts its age */
    if ((used & (1u << DP_NAV_POS)) != 0u) {
        self->n[DP_NAV_POS] = 0u;
        self->lag_s[DP_NAV_POS] = meas->pos_lag_s;
    }
    if ((used & (1u << DP_NAV_HDG)) != 0u) {
        self->n[DP_NAV_HDG] = 0u;
        self->lag_s[DP_NAV_HDG] = meas->hdg_lag_s;
    }
    if (vel_used) {
        self->n_vel = 0u;
    }
    /* ages and staleness at k (before the period count advances) */
    nav_ages(self, out);
    out->flags |= flags;
    count_period(&self->n[DP_NAV_POS]);
    count_period(&self->n[DP_NAV_HDG]);
    count_period(&self->n_vel);
    return DP_OK;
}
