/**
 * @file dp_conseq.c
 * @brief Online consequence analysis (holdfast, not in the paper; docs/capability.md "Online consequence
 *        analysis", docs/equations.md C-1, C-2): the utilisation the thrusters left after each single failure
 *        would need to hold the present, filtered environmental load.
 *
 * Observes only: it reads d_hat (Zhang et al., JMSE 2022, eq. 8), the availability mask and the allocator's
 * thruster limits, and writes nothing but its own state and report.
 */
#include "dp_conseq.h"
#include "dp_math.h"

#include <string.h>

/** Early stop of a case: up - lo <= DP_CONSEQ_GAP up. */
#define DP_CONSEQ_GAP DP_R(1.0e-3)
/** IRLS weight floor relative to the largest |B_i^T lambda| (keeps A finite, Weiszfeld's singular point). */
#if DP_REAL_DOUBLE
#define DP_CONSEQ_C_FLOOR 1.0e-6
#else
#define DP_CONSEQ_C_FLOOR 1.0e-4f
#endif
/** The IRLS map is homogeneous of degree 1 in c (the weights' scale cancels in every utilisation and bound), so
 *  nothing fixes c's scale: over a case's iterations it drifts (to 1e4 on the supply vessel's tunnels,
 *  docs/vessels.md). Past this the new weights are divided by their largest, which changes no result and keeps
 *  c within [-1e3, 1e3] (the declared range, docs/fixedpoint.md); the paper ship never reaches it. */
#define DP_CONSEQ_C_RENORM DP_R(1.0e3)
/** A is treated as singular when det(A) <= this x A00 A11 A22 (Hadamard: det <= the diagonal product). */
#if DP_REAL_DOUBLE
#define DP_CONSEQ_DET_REL 1.0e-9
#else
#define DP_CONSEQ_DET_REL 1.0e-5f
#endif

/* ---------------------------------------------------------------------------------------------------------------- */

static int in_range(dp_real_t v, dp_real_t lo, dp_real_t hi)
{
    return (v >= lo) && (v <= hi);
}

dp_status_t dp_conseq_check_cfg(const dp_conseq_cfg_t *cfg, dp_real_t dt_s)
{
    if (cfg == NULL) {
        return DP_ERR_INVAL;
    }
    {
        const dp_real_t v[5] = {cfg->tau_f_s, cfg->margin, cfg->util_on, cfg->util_off, dt_s};
        if (!dp_all_finite(v, 5u)) {
            return DP_ERR_NANINF;
        }
    }
    if (((cfg->enable != 0) && (cfg->enable != 1)) || !(dt_s > DP_R(0.0)) ||
        !in_range(cfg->tau_f_s, dt_s, DP_R(1.0e4)) || !in_range(cfg->margin, DP_R(0.0), DP_R(10.0)) ||
        !(cfg->util_on > DP_R(0.0)) || (cfg->util_on > DP_R(10.0)) ||
        !in_range(cfg->util_off, DP_R(0.0), cfg->util_on) || (cfg->n_iter < 1u) ||
        (cfg->n_iter > (uint16_t)DP_CONSEQ_ITER_MAX) || (cfg->iter_case < cfg->n_iter) ||
        (cfg->iter_case > (uint16_t)DP_CONSEQ_ITER_MAX)) {
        return DP_ERR_INVAL;
    }
    return DP_OK;
}

static void clear_report(dp_conseq_out_t *o)
{
    memset(o, 0, sizeof(*o));
    o->worst = DP_CONSEQ_NONE;
}

/* Start a sweep at case 0 with the given availability (the results latched in self->out are kept). */
static void start_sweep(dp_conseq_t *self, uint32_t avail)
{
    self->avail_case = avail;
    self->k = 0u;
    self->it = 0u;
    self->sweep_util = DP_R(0.0);
    self->sweep_lo = DP_R(0.0);
    self->sweep_worst = DP_CONSEQ_NONE;
}

dp_status_t dp_conseq_init(dp_conseq_t *self, const dp_conseq_cfg_t *cfg, dp_real_t dt_s)
{
    dp_status_t st;
    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    st = dp_conseq_check_cfg(cfg, dt_s);
    if (st != DP_OK) {
        return st;
    }
    memset(self, 0, sizeof(*self));
    self->cfg = *cfg;
    self->dt_s = dt_s;
    clear_report(&self->out);
    start_sweep(self, 0u);
    return DP_OK;
}

dp_status_t dp_conseq_retune(dp_conseq_t *self, const dp_conseq_cfg_t *cfg)
{
    dp_status_t st;
    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    st = dp_conseq_check_cfg(cfg, self->dt_s);
    if (st != DP_OK) {
        return st;
    }
    if ((self->cfg.enable == 0) && (cfg->enable != 0)) {
        /* restart, keeping the derived thruster geometry */
        dp_conseq_geo_t geo[DP_N_THR_MAX];
        const uint8_t n = self->n_thr;
        const dp_real_t f_ref = self->f_ref_N;
        const dp_real_t l_ref = self->l_ref_m;
        memcpy(geo, self->geo, sizeof(geo));
        (void)dp_conseq_init(self, cfg, self->dt_s);
        memcpy(self->geo, geo, sizeof(geo));
        self->n_thr = n;
        self->f_ref_N = f_ref;
        self->l_ref_m = l_ref;
        return DP_OK;
    }
    if ((cfg->n_iter != self->cfg.n_iter) || (cfg->iter_case != self->cfg.iter_case)) {
        self->it = 0u; /* restart the current case with the new budget */
    }
    self->cfg = *cfg;
    if (cfg->enable == 0) {
        clear_report(&self->out);
    }
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* The utilisation of one thruster set: (C-1) by the IRLS of (C-2)                                                  */

/* Scaled geometry and reach of thruster i (dp_conseq_geo_t): one division, and a tunnel's one sin and cos. */
static void thr_geo(const dp_alloc_cfg_t *acfg, unsigned i, dp_conseq_geo_t *g)
{
    const dp_thruster_cfg_t *t = &acfg->thr[i];
    const dp_real_t inv_f = DP_R(1.0) / acfg->f_ref_N;
    const dp_real_t X = t->x_m / acfg->l_ref_m;
    const dp_real_t Y = t->y_m / acfg->l_ref_m;
    g->tunnel = (t->kind == (uint8_t)DP_THR_TUNNEL) ? 1u : 0u;
    if (g->tunnel != 0u) {
        const dp_real_t ca = DP_COS(t->alpha_fixed_rad);
        const dp_real_t sa = DP_SIN(t->alpha_fixed_rad);
        g->p[0] = ca;
        g->p[1] = sa;
        g->p[2] = X * sa - Y * ca;
        g->r_pos = t->f_max_N * inv_f;
        g->r_neg = -t->f_min_N * inv_f;
    } else {
        /* AZIMUTH_REV: thrust astern at -f_min covers the disk of that radius too */
        const dp_real_t r = ((t->kind == (uint8_t)DP_THR_AZIMUTH_REV) && (-t->f_min_N > t->f_max_N)) ? -t->f_min_N
                                                                                                     : t->f_max_N;
        g->p[0] = X;
        g->p[1] = Y;
        g->p[2] = DP_R(0.0);
        g->r_pos = r * inv_f;
        g->r_neg = g->r_pos;
    }
}

static void geo_all(const dp_alloc_cfg_t *acfg, dp_conseq_geo_t *geo)
{
    unsigned i;
    for (i = 0u; (i < acfg->n_thr) && (i < (unsigned)DP_N_THR_MAX); ++i) {
        thr_geo(acfg, i, &geo[i]);
    }
}

void dp_conseq_set_thrusters(dp_conseq_t *self, const dp_alloc_cfg_t *acfg)
{
    if ((self == NULL) || (acfg == NULL) || (acfg->n_thr < 1u) || (acfg->n_thr > (uint8_t)DP_N_THR_MAX) ||
        !(acfg->f_ref_N > DP_R(0.0)) || !(acfg->l_ref_m > DP_R(0.0))) {
        return;
    }
    geo_all(acfg, self->geo);
    self->n_thr = acfg->n_thr;
    self->l_ref_m = acfg->l_ref_m;
    self->f_ref_N = acfg->f_ref_N;
}

/** Upper triangle of a symmetric 3x3 matrix. */
typedef struct {
    dp_real_t a00, a01, a02, a11, a12, a22;
} sym3_t;

/* lambda = A^-1 tau for symmetric A by cofactors; 0 if A is (numerically) singular. */
static int solve3_sym(const sym3_t *A, const dp_vec3_t tau, dp_vec3_t lam)
{
    const dp_real_t c00 = A->a11 * A->a22 - A->a12 * A->a12;
    const dp_real_t c01 = A->a02 * A->a12 - A->a01 * A->a22;
    const dp_real_t c02 = A->a01 * A->a12 - A->a02 * A->a11;
    const dp_real_t c11 = A->a00 * A->a22 - A->a02 * A->a02;
    const dp_real_t c12 = A->a01 * A->a02 - A->a00 * A->a12;
    const dp_real_t c22 = A->a00 * A->a11 - A->a01 * A->a01;
    const dp_real_t det = A->a00 * c00 + A->a01 * c01 + A->a02 * c02;
    dp_real_t inv;
    if (!(det > DP_CONSEQ_DET_REL * A->a00 * A->a11 * A->a22)) {
        return 0;
    }
    inv = DP_R(1.0) / det;
    lam[0] = inv * (c00 * tau[0] + c01 * tau[1] + c02 * tau[2]);
    lam[1] = inv * (c01 * tau[0] + c11 * tau[1] + c12 * tau[2]);
    lam[2] = inv * (c02 * tau[0] + c12 * tau[1] + c22 * tau[2]);
    return 1;
}

/*
 * One IRLS iteration of (C-2) on the scaled load tau (|tau| > 0) over the set mask, weights c (updated):
 *   A = sum_i (r_i / |c_i|) B_i B_i^T,  lambda = A^-1 tau,  g_i = B_i^T lambda,
 *   up = max_i |g_i| / c_i   (f_i = (r_i / c_i) g_i produces tau; |f_i| / r_i = |g_i| / c_i),
 *   (a tunnel: c_i signed, r_i its forward or astern reach by the sign of c_i; |f_i| over the reach of f_i's side)
 *   lo = lambda.tau / sum_i h_i(lambda),  h_i = r_i |g_i| (tunnel: r_pos or r_neg by the sign of g_i),
 *   c_i <- max(|g_i|, C_FLOOR max_j |g_j|).
 * Returns 0 when A is singular (the set cannot produce a general load: up = UTIL_MAX). Cost: n (12 multiply-adds +
 * 1 sqrt) + a 3x3 cofactor solve (1 division) + n divisions.
 */
static int irls_iter(const dp_conseq_geo_t *geo, unsigned n, uint32_t mask, const dp_vec3_t tau, dp_real_t *c,
                     dp_real_t *up, dp_real_t *lo)
{
    sym3_t A = {DP_R(0.0), DP_R(0.0), DP_R(0.0), DP_R(0.0), DP_R(0.0), DP_R(0.0)};
    dp_real_t g[DP_N_THR_MAX];
    dp_vec3_t lam;
    dp_real_t u_max = DP_R(0.0);
    dp_real_t h_sum = DP_R(0.0);
    dp_real_t g_max = DP_R(0.0);
    unsigned i;

    for (i = 0u; i < n; ++i) {
        if (((mask >> i) & 1u) == 0u) {
            continue;
        }
        const dp_conseq_geo_t *gg = &geo[i];
        if (gg->tunnel != 0u) {
            /* w b b^T; the majoriser's reach is the side the last iterate used (c_i carries its sign) */
            const dp_real_t w = (c[i] >= DP_R(0.0)) ? (gg->r_pos / c[i]) : (gg->r_neg / -c[i]);
            A.a00 += w * gg->p[0] * gg->p[0];
            A.a01 += w * gg->p[0] * gg->p[1];
            A.a02 += w * gg->p[0] * gg->p[2];
            A.a11 += w * gg->p[1] * gg->p[1];
            A.a12 += w * gg->p[1] * gg->p[2];
            A.a22 += w * gg->p[2] * gg->p[2];
        } else {
            /* w B_i B_i^T, B_i B_i^T = [1 0 -Y; 0 1 X; -Y X X^2 + Y^2] */
            const dp_real_t w = gg->r_pos / c[i];
            A.a00 += w;
            A.a02 -= w * gg->p[1];
            A.a11 += w;
            A.a12 += w * gg->p[0];
            A.a22 += w * (gg->p[0] * gg->p[0] + gg->p[1] * gg->p[1]);
        }
    }
    if (!solve3_sym(&A, tau, lam)) {
        return 0;
    }
    for (i = 0u; i < n; ++i) {
        dp_real_t gi;
        dp_real_t r;
        const dp_conseq_geo_t *gg;
        if (((mask >> i) & 1u) == 0u) {
            continue;
        }
        gg = &geo[i];
        if (gg->tunnel != 0u) {
            const dp_real_t s = gg->p[0] * lam[0] + gg->p[1] * lam[1] + gg->p[2] * lam[2];
            const dp_real_t w = (c[i] >= DP_R(0.0)) ? (gg->r_pos / c[i]) : (gg->r_neg / -c[i]);
            gi = DP_FABS(s);
            /* f_i = w s: its own limit is f_max ahead, -f_min astern */
            r = (s >= DP_R(0.0)) ? gg->r_pos : gg->r_neg;
            if (r > DP_R(0.0)) {
                const dp_real_t ui = w * gi / r;
                u_max = (ui > u_max) ? ui : u_max;
            } else if ((w > DP_R(0.0)) && (gi > DP_R(0.0))) {
                u_max = DP_CONSEQ_UTIL_MAX; /* thrust on a side it has none of */
            }
            h_sum += r * gi;
            gi = (s >= DP_R(0.0)) ? gi : -gi; /* signed: the side for the next weight */
        } else {
            /* g_i = B_i^T lambda = (l0 - Y l2, l1 + X l2) */
            const dp_real_t gx = lam[0] - gg->p[1] * lam[2];
            const dp_real_t gy = lam[1] + gg->p[0] * lam[2];
            gi = DP_SQRT(gx * gx + gy * gy);
            {
                const dp_real_t ui = gi / c[i];
                u_max = (ui > u_max) ? ui : u_max;
            }
            h_sum += gg->r_pos * gi;
        }
        g[i] = gi;
        g_max = (DP_FABS(gi) > g_max) ? DP_FABS(gi) : g_max;
    }
    if (!(g_max > DP_R(0.0)) || !(h_sum > DP_R(0.0))) {
        return 0;
    }
    *up = (u_max < *up) ? u_max : *up;
    {
        /* weak duality: lambda / H(lambda) is dual feasible, its objective a lower bound */
        const dp_real_t l = (lam[0] * tau[0] + lam[1] * tau[1] + lam[2] * tau[2]) / h_sum;
        *lo = (l > *lo) ? l : *lo;
    }
    for (i = 0u; i < n; ++i) {
        if (((mask >> i) & 1u) != 0u) {
            /* c_i = |g_i| floored; a tunnel's keeps the sign of b.lambda (its side); divided by g_max past the
             * renormalisation threshold (scale-free: DP_CONSEQ_C_RENORM) */
            const dp_real_t fl = DP_CONSEQ_C_FLOOR * g_max;
            const dp_real_t m = DP_FABS(g[i]);
            dp_real_t ci = (m > fl) ? m : fl;
            if (g_max > DP_CONSEQ_C_RENORM) {
                ci /= g_max;
            }
            c[i] = (g[i] < DP_R(0.0)) ? -ci : ci;
        }
    }
    return 1;
}

/** Scaled load of the tau in N, N, N m. */
static void scale_load(dp_real_t f_ref_N, dp_real_t l_ref_m, const dp_vec3_t tau_N, dp_real_t gain, dp_vec3_t tau_s)
{
    const dp_real_t inv_f = gain / f_ref_N;
    tau_s[0] = tau_N[0] * inv_f;
    tau_s[1] = tau_N[1] * inv_f;
    tau_s[2] = tau_N[2] * inv_f / l_ref_m;
}

static int is_zero3(const dp_vec3_t v)
{
    return !(DP_FABS(v[0]) > DP_R(0.0)) && !(DP_FABS(v[1]) > DP_R(0.0)) && !(DP_FABS(v[2]) > DP_R(0.0));
}

/* Start a case: uniform weights, empty bracket. Returns 1 if the case is already decided (zero load, no set). */
static int case_start(unsigned n, uint32_t mask, const dp_vec3_t tau_s, dp_real_t *c, dp_real_t *up, dp_real_t *lo)
{
    unsigned i;
    for (i = 0u; i < (unsigned)DP_N_THR_MAX; ++i) {
        c[i] = DP_R(1.0);
    }
    *lo = DP_R(0.0);
    if (is_zero3(tau_s)) {
        *up = DP_R(0.0);
        return 1;
    }
    *up = DP_CONSEQ_UTIL_MAX;
    return (mask & ((n >= 32u) ? 0xFFFFFFFFu : ((1u << n) - 1u))) == 0u;
}

/*
 * A singular A: at the first iteration (uniform weights, no bound yet) the set cannot produce a general load,
 * u = UTIL_MAX; later, the weights of thrusters the optimum leaves idle have grown to the floor's inverse and the
 * bracket found so far stands (each bound is valid on its own).
 */
static void singular_end(dp_real_t *up, dp_real_t *lo)
{
    if (!(*up < DP_CONSEQ_UTIL_MAX)) {
        *up = DP_CONSEQ_UTIL_MAX;
        *lo = DP_R(0.0);
    }
}

/* up - lo <= GAP up (or decided). */
static int case_converged(dp_real_t up, dp_real_t lo)
{
    return (up - lo) <= DP_CONSEQ_GAP * up;
}

dp_status_t dp_conseq_util(const dp_alloc_cfg_t *acfg, uint32_t mask, const dp_vec3_t tau_N, uint16_t n_iter,
                           dp_real_t *lo, dp_real_t *up)
{
    dp_real_t c[DP_N_THR_MAX];
    dp_conseq_geo_t geo[DP_N_THR_MAX];
    dp_vec3_t tau_s;
    uint16_t it;
    if ((acfg == NULL) || (tau_N == NULL) || (lo == NULL) || (up == NULL) || (n_iter < 1u) ||
        (n_iter > (uint16_t)DP_CONSEQ_ITER_MAX) || (acfg->n_thr < 1u) || (acfg->n_thr > (uint8_t)DP_N_THR_MAX) ||
        !(acfg->f_ref_N > DP_R(0.0)) || !(acfg->l_ref_m > DP_R(0.0))) {
        return DP_ERR_INVAL;
    }
    if (!dp_all_finite(tau_N, DP_DOF)) {
        return DP_ERR_NANINF;
    }
    geo_all(acfg, geo);
    scale_load(acfg->f_ref_N, acfg->l_ref_m, tau_N, DP_R(1.0), tau_s);
    if (case_start(acfg->n_thr, mask, tau_s, c, up, lo)) {
        return DP_OK;
    }
    for (it = 0u; it < n_iter; ++it) {
        if (!irls_iter(geo, acfg->n_thr, mask, tau_s, c, up, lo)) {
            singular_end(up, lo);
            return DP_OK;
        }
        if (case_converged(*up, *lo)) {
            break;
        }
    }
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* The schedule                                                                                                      */

static uint32_t case_mask(const dp_conseq_t *self, unsigned n)
{
    return (self->k < n) ? (self->avail_case & ~(1u << self->k)) : self->avail_case;
}

/* Sweep end (case n done): latch the worst failure and the present utilisation, alarm with hysteresis. */
static void sweep_end(dp_conseq_t *self)
{
    dp_conseq_out_t *o = &self->out;
    o->util_now = self->up;
    o->util_worst = self->sweep_util;
    o->util_worst_lo = self->sweep_lo;
    o->worst = self->sweep_worst;
    if ((o->alarm == 0u) && (o->util_worst > self->cfg.util_on)) {
        o->alarm = 1u;
        dp_count(&self->n_alarm);
    } else if ((o->alarm != 0u) && (o->util_worst < self->cfg.util_off)) {
        o->alarm = 0u;
    }
}

/* Case k done: fold it into the sweep, go to the next case (or end the sweep: returns 1). */
static int case_end(dp_conseq_t *self, unsigned n)
{
    int swept = 0;
    dp_count(&self->n_cases);
    if (self->k < n) {
        if ((self->sweep_worst == DP_CONSEQ_NONE) || (self->up > self->sweep_util)) {
            self->sweep_util = self->up;
            self->sweep_lo = self->lo;
            self->sweep_worst = self->k;
        }
        self->k = (uint8_t)(self->k + 1u);
    } else {
        sweep_end(self);
        start_sweep(self, self->avail_case);
        swept = 1;
    }
    self->it = 0u;
    return swept;
}

void dp_conseq_step(dp_conseq_t *self, const dp_vec3_t d_hat, uint32_t avail_mask, dp_conseq_out_t *out)
{
    const unsigned n = self->n_thr;
    const uint32_t avail = avail_mask & ((n >= 32u) ? 0xFFFFFFFFu : ((1u << n) - 1u));
    unsigned budget = self->cfg.n_iter;
    unsigned guard;

    if ((self->cfg.enable == 0) || (n == 0u)) {
        clear_report(out);
        return;
    }
    if (dp_all_finite(d_hat, DP_DOF)) {
        /* d_f += (dt / tau_f) (d_hat - d_f) */
        const dp_real_t a = self->dt_s / self->cfg.tau_f_s;
        int j;
        for (j = 0; j < DP_DOF; ++j) {
            self->d_f[j] += a * (d_hat[j] - self->d_f[j]);
        }
    }
    if (avail != self->avail_case) {
        start_sweep(self, avail); /* a real change of availability: the sweep so far is stale */
    }
    /* each pass spends an iteration or ends a case; at most one sweep ends per period (a zero load decides every
     * case at once), so at most n + 1 passes spend nothing */
    for (guard = 0u; (budget > 0u) && (guard < (unsigned)(DP_CONSEQ_ITER_MAX + 2 * DP_N_THR_MAX + 2)); ++guard) {
        const uint32_t mask = case_mask(self, n);
        if (self->it == 0u) {
            if ((self->k < n) && (((self->avail_case >> self->k) & 1u) == 0u)) {
                self->k = (uint8_t)(self->k + 1u); /* thruster k is already out: no such failure */
                continue;
            }
            /* the case's load, frozen: tau_req = -(1 + m) d_f (scaled) */
            scale_load(self->f_ref_N, self->l_ref_m, self->d_f, -(DP_R(1.0) + self->cfg.margin), self->tau_s);
            if (case_start(n, mask, self->tau_s, self->c, &self->up, &self->lo)) {
                if (case_end(self, n)) {
                    break;
                }
                continue;
            }
        }
        --budget;
        self->it = (uint16_t)(self->it + 1u);
        if (!irls_iter(self->geo, n, mask, self->tau_s, self->c, &self->up, &self->lo)) {
            singular_end(&self->up, &self->lo);
            if (case_end(self, n)) {
                break;
            }
        } else if (case_converged(self->up, self->lo) || (self->it >= self->cfg.iter_case)) {
            if (case_end(self, n)) {
                break;
            }
        }
    }
    *out = self->out;
}
