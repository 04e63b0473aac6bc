/**
 * @file dp_alloc.c
 * @brief Thrust allocation, Zhang et al., JMSE 2022, 10, 1034, section 3.3, eqs. (42)-(44), solved per control
 *        period as a box-constrained convex QP by a bounded primal active-set method (docs/allocation.md).
 *
 * One step:
 *   1. box of eq. (44) for this step, per thruster (thrust magnitude and rate; azimuth rate and forbidden
 *      sectors), with the idle-thruster steering pin (D-ALLOC-2) and the sector exit pin (D-ALLOC-4);
 *   2. linearised, scaled configuration matrix A (Johansen et al., ref. [34]; D-ALLOC-1), H, g, c0;
 *   3. primal active-set solve from the previous step's working set (every iterate feasible, <= max_iter);
 *   4. clamp to the limits in physical units (removes round-off), commands, exact B(alpha) f, counters.
 *
 * Bounds on work (all compile-time): thrusters <= DP_N_THR_MAX, variables <= DP_QP_N_MAX, sectors per thruster
 * <= DP_N_SECTOR_MAX, active-set iterations <= max_iter <= DP_ALLOC_ITER_MAX, Jacobi sweeps of the pseudo-inverse in
 * init and retune <= DP_MATH_JACOBI_SWEEPS (dp_math). No allocation, no recursion, no VLAs.
 */
#include "dp_alloc.h"
#include "dp_math.h"
#include "dp_qp.h"

#include <string.h>

#define AL_TWO_PI DP_R(6.28318530717958647692)

/** Conditioning guard of init: kappa_bound * n * eps must not exceed this (D-ALLOC-5). */
#define DP_ALLOC_KAPPA_GUARD DP_R(0.25)
/** Saturation counter threshold: |residual_j| > this fraction of tau_ref_j. */
#define DP_ALLOC_SAT_FRAC DP_R(0.01)
/** Range of thruster coordinates accepted by init, m. */
#define DP_ALLOC_XY_MAX_M DP_R(1000.0)
/** Largest thrust accepted by init, N. */
#define DP_ALLOC_F_MAX_N DP_R(1.0e7)
/** Floor of the power model's expansion point |f0| / f_ref: curvature 0.75 Q_pow / sqrt(z) <= 7.5 Q_pow (D-ALLOC-9). */
#define DP_ALLOC_POW_ZMIN DP_R(0.01)
/** Largest utilisation threshold of the bias schedule accepted by init. */
#define DP_ALLOC_UTIL_MAX DP_R(10.0)

/* ---- small helpers ------------------------------------------------------------------------------------------ */

/* Angle to [0, 2pi). A value that rounds up to 2pi is returned as 0 (the conservative side for a distance). */
static dp_real_t al_wrap_2pi(dp_real_t x_rad)
{
    dp_real_t r = dp_wrap_pi(x_rad);
    if (r < DP_R(0.0)) {
        r += AL_TWO_PI;
    }
    if (r >= AL_TWO_PI) {
        r = DP_R(0.0);
    }
    return r;
}

static dp_real_t al_min(dp_real_t a, dp_real_t b)
{
    return (a < b) ? a : b;
}

static dp_real_t al_max(dp_real_t a, dp_real_t b)
{
    return (a > b) ? a : b;
}

/* Clamp x to [lo, hi] (lo <= hi); NaN maps to lo (dp_sat passes NaN through). */
static dp_real_t al_sat_box(dp_real_t x, dp_real_t lo, dp_real_t hi)
{
    if (!(x >= lo)) {
        return lo;
    }
    return (x > hi) ? hi : x;
}

/* Thruster i usable: bit i of the availability mask (bits >= n_thr are ignored). */
static int al_avail(uint32_t mask, uint8_t i)
{
    return ((mask >> i) & 1u) != 0u;
}

/* ---- forbidden sectors -------------------------------------------------------------------------------------- */

/**
 * Position of alpha relative to sector s: width w = (hi - lo) mod 2pi, a = (alpha - lo) mod 2pi.
 * alpha is strictly inside iff 0 < a < w (edges are allowed positions). Returns 1 if inside.
 * Outputs (rad, >= 0): inside: d_lo = a (cw to lo), d_hi = w - a (ccw to hi);
 * outside: d_lo = ccw travel until lo is reached (2pi - a, 0 at lo), d_hi = cw travel until hi is reached.
 */
static int al_sector_pos(dp_real_t alpha_rad, const dp_sector_t *s, dp_real_t *d_lo, dp_real_t *d_hi)
{
    const dp_real_t w = al_wrap_2pi(s->hi_rad - s->lo_rad);
    dp_real_t a = al_wrap_2pi(alpha_rad - s->lo_rad);
    if ((a > DP_R(0.0)) && (a < w)) {
        *d_lo = a;
        *d_hi = w - a;
        return 1;
    }
    if (!(a > DP_R(0.0))) {
        a = AL_TWO_PI; /* exactly at lo: ccw 0 to lo, cw the whole free arc to hi */
    }
    *d_lo = AL_TWO_PI - a;
    *d_hi = a - w;
    return 0;
}

/**
 * Azimuth box of thruster i for this step (eq. 44, alpha range as forbidden sectors, D-ALLOC-4):
 * [-dalpha_max dt, dalpha_max dt], shortened to the free travel before the nearest sector edge each way.
 * If alpha0 is inside a sector, only motion toward that sector's nearest edge is allowed (*exit_dir = -1 toward
 * lo, +1 toward hi; 0 if alpha0 is outside every sector). Always lb <= 0 <= ub. Cost: O(DP_N_SECTOR_MAX).
 */
static void al_az_box(const dp_alloc_t *self, uint8_t i, dp_real_t *lb, dp_real_t *ub, int *exit_dir)
{
    const dp_thruster_cfg_t *t = &self->cfg.thr[i];
    const dp_real_t step = t->dalpha_max_rad_s * self->cfg.dt_s;
    const dp_real_t a0 = self->alpha_prev_rad[i];
    dp_real_t lo = -step;
    dp_real_t hi = step;
    uint8_t k;
    *exit_dir = 0;
    if (t->kind == (uint8_t)DP_THR_TUNNEL) {
        /* tunnel thruster: fixed direction (D-ALLOC-10) */
        *lb = DP_R(0.0);
        *ub = DP_R(0.0);
        return;
    }
    for (k = 0; (k < t->n_sectors) && (k < DP_N_SECTOR_MAX); ++k) {
        dp_real_t d_lo;
        dp_real_t d_hi;
        if (al_sector_pos(a0, &t->sectors[k], &d_lo, &d_hi) != 0) {
            /* inside: move only toward the nearest edge; the first sector found inside decides */
            if (*exit_dir == 0) {
                *exit_dir = (d_lo <= d_hi) ? -1 : 1;
            }
        } else {
            hi = al_min(hi, d_lo);
            lo = al_max(lo, -d_hi);
        }
    }
    if (*exit_dir < 0) {
        hi = al_min(hi, DP_R(0.0));
    } else if (*exit_dir > 0) {
        lo = al_max(lo, DP_R(0.0));
    }
    *lb = lo;
    *ub = hi;
}

/**
 * Thrust box of thruster i in N for this step (eq. 44): [max(f_min, f0 - df_dn dt), min(f_max, f0 + df_up dt)].
 * Unavailable: [0, 0]. Inside a forbidden sector: upper end min(., f0) (thrust may only fall). If the rate window
 * misses [f_min, f_max] the rate limit wins: the box is the point one rate step from f0 toward the magnitude
 * range (D-ALLOC-3). Computed once per step in dp_alloc_build_qp and kept in qp.f_lo_N/f_hi_N,
 * so the QP box and the final clamp use the very same limits.
 */
static void al_thr_box_N(const dp_alloc_t *self, uint8_t i, int avail, int inside, dp_real_t *lo, dp_real_t *hi)
{
    const dp_thruster_cfg_t *t = &self->cfg.thr[i];
    const dp_real_t f0 = self->f_prev_N[i];
    dp_real_t l;
    dp_real_t h;
    if (!avail) {
        *lo = DP_R(0.0);
        *hi = DP_R(0.0);
        return;
    }
    /* f_min <= f <= f_max,  df_min <= f - f0 <= df_max  (eq. 44) */
    l = al_max(t->f_min_N, f0 - t->df_dn_N_s * self->cfg.dt_s);
    h = al_min(t->f_max_N, f0 + t->df_up_N_s * self->cfg.dt_s);
    if (inside && (t->f_min_N < DP_R(0.0))) {
        /* reversible (D-ALLOC-10): |f| may only fall, f keeps its sign (f_min < 0 <= f_max, so 0 is in range) */
        if (f0 >= DP_R(0.0)) {
            l = al_max(l, DP_R(0.0));
            h = al_min(h, f0);
        } else {
            l = al_max(l, f0);
            h = al_min(h, DP_R(0.0));
        }
    } else if (inside) {
        h = al_min(h, al_max(f0, l));
    }
    if (h < l) {
        /*
         * The rate window misses the magnitude range (D-ALLOC-3): f0 below f_min (a thruster back from unavailable,
         * the first command after init, a raised f_min) rises toward f_min at its rise rate; f0 above f_max (a
         * lowered f_max) falls toward it at its fall rate. Never a jump in one period.
         */
        if (f0 < t->f_min_N) {
            l = al_min(t->f_min_N, f0 + t->df_up_N_s * self->cfg.dt_s);
        } else {
            l = al_max(t->f_max_N, f0 - t->df_dn_N_s * self->cfg.dt_s);
        }
        h = l;
    }
    *lo = l;
    *hi = h;
}

/**
 * Idle-thruster steering (D-ALLOC-2): the pinned azimuth step of an idle thruster. The target direction is that
 * of thruster i's force in u = B_ext^+ tau_s (minimum-norm extended thrust); if |u_i| f_ref <= f_turn it holds
 * (returns 0). The rotation sense is the shorter one unless a forbidden sector lies on that way before the target
 * and the other way is free. The result is clamped to [lb, ub] (rate and sector box). Cost: O(DP_DOF + sectors).
 */
static dp_real_t al_steer(const dp_alloc_t *self, uint8_t i, const dp_real_t *tau_s, dp_real_t lb, dp_real_t ub)
{
    const dp_thruster_cfg_t *t = &self->cfg.thr[i];
    const dp_real_t a0 = self->alpha_prev_rad[i];
    dp_real_t ux = DP_R(0.0);
    dp_real_t uy = DP_R(0.0);
    dp_real_t e_ccw;
    dp_real_t e_cw;
    dp_real_t free_ccw = AL_TWO_PI;
    dp_real_t free_cw = AL_TWO_PI;
    dp_real_t step;
    int ok_ccw;
    int ok_cw;
    int j;
    uint8_t k;
    /* u = B_ext^+ tau_s  (rows 2i, 2i+1: Fx_i, Fy_i in units of f_ref) */
    for (j = 0; j < DP_DOF; ++j) {
        ux += self->bext_pinv[2u * i][j] * tau_s[j];
        uy += self->bext_pinv[2u * i + 1u][j] * tau_s[j];
    }
    if (!(DP_SQRT(ux * ux + uy * uy) * self->cfg.f_ref_N > self->cfg.f_turn_N)) {
        return DP_R(0.0);
    }
    /* e_ccw = (atan2(uy, ux) - alpha0) mod 2pi, e_cw = 2pi - e_ccw */
    e_ccw = al_wrap_2pi(DP_ATAN2(uy, ux) - a0);
    if ((t->kind == (uint8_t)DP_THR_AZIMUTH_REV) && (e_ccw > DP_R(0.5) * DP_PI) && (e_ccw < DP_R(1.5) * DP_PI)) {
        /* reversible (D-ALLOC-10): the force's direction is met as well by reverse thrust at the opposite azimuth */
        e_ccw = al_wrap_2pi(e_ccw - DP_PI);
    }
    e_cw = AL_TWO_PI - e_ccw;
    for (k = 0; (k < t->n_sectors) && (k < DP_N_SECTOR_MAX); ++k) {
        dp_real_t d_lo;
        dp_real_t d_hi;
        if (al_sector_pos(a0, &t->sectors[k], &d_lo, &d_hi) == 0) {
            free_ccw = al_min(free_ccw, d_lo);
            free_cw = al_min(free_cw, d_hi);
        }
    }
    ok_ccw = e_ccw <= free_ccw;
    ok_cw = e_cw <= free_cw;
    if (ok_ccw && ok_cw) {
        step = (e_ccw <= e_cw) ? e_ccw : -e_cw;
    } else if (ok_ccw) {
        step = e_ccw;
    } else if (ok_cw) {
        step = -e_cw;
    } else {
        /* target inside a sector: the shorter way, stopping at the sector edge (the box stops it) */
        step = (e_ccw <= e_cw) ? e_ccw : -e_cw;
    }
    return dp_sat(step, lb, ub);
}

/**
 * B_ext^+ = B_ext^T pinv(B_ext B_ext^T), B_ext the scaled 3 x 2n matrix of extended thrust (Fx_i, Fy_i):
 * column Fx_i = [1, 0, -y_i / l_ref], column Fy_i = [0, 1, x_i / l_ref] (tau / tau_ref = B_ext u / f_ref).
 */
static void al_bext_pinv(dp_alloc_t *self)
{
    dp_real_t bt[DP_QP_N_MAX][DP_DOF];
    dp_real_t m[DP_DOF][DP_DOF];
    dp_real_t mp[DP_DOF][DP_DOF];
    const uint8_t n = self->cfg.n_thr;
    const dp_real_t l = self->cfg.l_ref_m;
    uint8_t i;
    int p;
    int q;
    memset(bt, 0, sizeof(bt));
    for (i = 0; i < n; ++i) {
        const dp_thruster_cfg_t *t = &self->cfg.thr[i];
        if (t->kind == (uint8_t)DP_THR_TUNNEL) {
            /* tunnel (D-ALLOC-10): one column, its fixed direction: [c, s, (x s - y c) / l_ref]; Fy_i column 0 */
            const dp_real_t c = DP_COS(t->alpha_fixed_rad);
            const dp_real_t sn = DP_SIN(t->alpha_fixed_rad);
            bt[2u * i][0] = c;
            bt[2u * i][1] = sn;
            bt[2u * i][2] = (t->x_m * sn - t->y_m * c) / l;
            continue;
        }
        bt[2u * i][0] = DP_R(1.0);
        bt[2u * i][2] = -self->cfg.thr[i].y_m / l;
        bt[2u * i + 1u][1] = DP_R(1.0);
        bt[2u * i + 1u][2] = self->cfg.thr[i].x_m / l;
    }
    for (p = 0; p < DP_DOF; ++p) {
        for (q = 0; q < DP_DOF; ++q) {
            dp_real_t acc = DP_R(0.0);
            for (i = 0; i < 2u * n; ++i) {
                acc += bt[i][p] * bt[i][q];
            }
            m[p][q] = acc;
        }
    }
    dp_mat3_pinv_sym(mp, (const dp_real_t(*)[DP_DOF])m);
    memset(self->bext_pinv, 0, sizeof(self->bext_pinv));
    for (i = 0; i < 2u * n; ++i) {
        for (q = 0; q < DP_DOF; ++q) {
            dp_real_t acc = DP_R(0.0);
            for (p = 0; p < DP_DOF; ++p) {
                acc += bt[i][p] * mp[p][q];
            }
            self->bext_pinv[i][q] = acc;
        }
    }
}

/* ---- configuration --------------------------------------------------------------------------------------------- */

static int al_in(dp_real_t x, dp_real_t lo_excl, dp_real_t hi_incl)
{
    return (x > lo_excl) && (x <= hi_incl);
}

/* Validate cfg (ranges of dp_alloc.h). DP_ERR_NANINF for a non-finite value, DP_ERR_INVAL for a range. Pure. */
dp_status_t dp_alloc_check_cfg(const dp_alloc_cfg_t *cfg)
{
    uint8_t i;
    uint8_t k;
    int j;
    dp_real_t dmin = DP_REAL_MAX;
    dp_real_t dmax = DP_R(0.0);
    dp_real_t wmax = DP_R(0.0);
    dp_real_t af2 = DP_R(0.0);
    dp_real_t fmax_min = DP_REAL_MAX;
    dp_real_t kappa;

    if (cfg == NULL) {
        return DP_ERR_INVAL;
    }
    if ((cfg->n_thr < 1u) || (cfg->n_thr > DP_N_THR_MAX) || (cfg->max_iter < 1u) ||
        (cfg->max_iter > DP_ALLOC_ITER_MAX)) {
        return DP_ERR_INVAL;
    }
    if (!dp_isfinite(cfg->dt_s) || !dp_isfinite(cfg->f_ref_N) || !dp_isfinite(cfg->l_ref_m) ||
        !dp_isfinite(cfg->f_turn_N) || !dp_isfinite(cfg->f_bias_N) || !dp_isfinite(cfg->U_bias) ||
        !dp_isfinite(cfg->bias_util_on) || !dp_isfinite(cfg->bias_util_off) || !dp_isfinite(cfg->Q_pow) ||
        !dp_isfinite(cfg->T_hold_s)) {
        return DP_ERR_NANINF;
    }
    for (j = 0; j < DP_DOF; ++j) {
        if (!dp_isfinite(cfg->W[j])) {
            return DP_ERR_NANINF;
        }
    }
    for (i = 0; i < cfg->n_thr; ++i) {
        const dp_thruster_cfg_t *t = &cfg->thr[i];
        if (!dp_isfinite(cfg->Q[i]) || !dp_isfinite(cfg->U[i]) || !dp_isfinite(cfg->alpha_bias_rad[i]) ||
            !dp_isfinite(t->x_m) || !dp_isfinite(t->y_m) ||
            !dp_isfinite(t->f_min_N) || !dp_isfinite(t->f_max_N) || !dp_isfinite(t->df_up_N_s) ||
            !dp_isfinite(t->df_dn_N_s) || !dp_isfinite(t->dalpha_max_rad_s) || !dp_isfinite(t->alpha_fixed_rad)) {
            return DP_ERR_NANINF;
        }
        if (t->n_sectors > DP_N_SECTOR_MAX) {
            return DP_ERR_INVAL;
        }
        for (k = 0; k < t->n_sectors; ++k) {
            if (!dp_isfinite(t->sectors[k].lo_rad) || !dp_isfinite(t->sectors[k].hi_rad)) {
                return DP_ERR_NANINF;
            }
        }
    }
    if (!al_in(cfg->dt_s, DP_R(0.0), DP_R(10.0)) || !al_in(cfg->f_ref_N, DP_R(0.0), DP_ALLOC_F_MAX_N) ||
        !al_in(cfg->l_ref_m, DP_R(0.0), DP_ALLOC_XY_MAX_M) || !(cfg->f_turn_N >= DP_R(0.0))) {
        return DP_ERR_INVAL;
    }
    /* bias and power cost (D-ALLOC-9): 0 <= f_bias <= min f_max (below), U_bias, Q_pow in [0, 1e6]; with a bias
       configured (f_bias > 0 or U_bias > 0) 0 <= util_on < util_off <= 10, else the thresholds are not used */
    if (!(cfg->f_bias_N >= DP_R(0.0)) || !(cfg->U_bias >= DP_R(0.0)) || (cfg->U_bias > DP_R(1.0e6)) ||
        !(cfg->Q_pow >= DP_R(0.0)) || (cfg->Q_pow > DP_R(1.0e6)) || !(cfg->T_hold_s >= DP_R(0.0)) ||
        (cfg->T_hold_s > DP_R(1.0e4)) || ((cfg->T_hold_s > DP_R(0.0)) && (cfg->T_hold_s < cfg->dt_s))) {
        return DP_ERR_INVAL;
    }
    if (((cfg->f_bias_N > DP_R(0.0)) || (cfg->U_bias > DP_R(0.0))) &&
        (!(cfg->bias_util_on >= DP_R(0.0)) || !(cfg->bias_util_off > cfg->bias_util_on) ||
         (cfg->bias_util_off > DP_ALLOC_UTIL_MAX))) {
        return DP_ERR_INVAL;
    }
    for (j = 0; j < DP_DOF; ++j) {
        if (!al_in(cfg->W[j], DP_R(0.0), DP_R(1.0e9))) {
            return DP_ERR_INVAL;
        }
        wmax = al_max(wmax, cfg->W[j]);
    }
    for (i = 0; i < cfg->n_thr; ++i) {
        const dp_thruster_cfg_t *t = &cfg->thr[i];
        dp_real_t fr;
        dp_real_t rr;
        if (!al_in(cfg->Q[i], DP_R(0.0), DP_R(1.0e6)) || !al_in(cfg->U[i], DP_R(0.0), DP_R(1.0e6)) ||
            (DP_FABS(cfg->alpha_bias_rad[i]) > DP_PI)) {
            return DP_ERR_INVAL;
        }
        if ((DP_FABS(t->x_m) > DP_ALLOC_XY_MAX_M) || (DP_FABS(t->y_m) > DP_ALLOC_XY_MAX_M) ||
            !(t->f_max_N > t->f_min_N) || (t->f_max_N > DP_ALLOC_F_MAX_N) ||
            !(t->df_up_N_s > DP_R(0.0)) || !(t->df_dn_N_s > DP_R(0.0))) {
            return DP_ERR_INVAL;
        }
        /* kind (D-ALLOC-10): unidirectional f_min >= 0; reversible and tunnel -1e7 <= f_min <= 0; a tunnel has a
           fixed direction and no sectors; an azimuth needs a slew rate */
        if (t->kind == (uint8_t)DP_THR_AZIMUTH) {
            if (!(t->f_min_N >= DP_R(0.0)) || !(t->dalpha_max_rad_s > DP_R(0.0))) {
                return DP_ERR_INVAL;
            }
        } else if (t->kind == (uint8_t)DP_THR_AZIMUTH_REV) {
            if (!(t->f_min_N <= DP_R(0.0)) || (t->f_min_N < -DP_ALLOC_F_MAX_N) || !(t->dalpha_max_rad_s > DP_R(0.0))) {
                return DP_ERR_INVAL;
            }
        } else if (t->kind == (uint8_t)DP_THR_TUNNEL) {
            if (!(t->f_min_N <= DP_R(0.0)) || (t->f_min_N < -DP_ALLOC_F_MAX_N) || (t->n_sectors != 0u) ||
                (DP_FABS(t->alpha_fixed_rad) > DP_PI) || !(t->dalpha_max_rad_s >= DP_R(0.0))) {
                return DP_ERR_INVAL;
            }
        } else {
            return DP_ERR_INVAL;
        }
        for (k = 0; k < t->n_sectors; ++k) {
            const dp_sector_t *s = &t->sectors[k];
            const dp_real_t w = al_wrap_2pi(s->hi_rad - s->lo_rad);
            /* edges in [-pi, pi], width in (0, 2pi) */
            if ((DP_FABS(s->lo_rad) > DP_PI) || (DP_FABS(s->hi_rad) > DP_PI) || !(w > DP_R(0.0))) {
                return DP_ERR_INVAL;
            }
        }
        /* sectors of one thruster must not overlap (two arcs overlap iff one starts inside the other) */
        for (k = 0; k < t->n_sectors; ++k) {
            uint8_t m;
            for (m = 0; m < t->n_sectors; ++m) {
                const dp_sector_t *sk = &t->sectors[k];
                const dp_sector_t *sm = &t->sectors[m];
                if ((m != k) &&
                    (al_wrap_2pi(sm->lo_rad - sk->lo_rad) < al_wrap_2pi(sk->hi_rad - sk->lo_rad))) {
                    return DP_ERR_INVAL;
                }
            }
        }
        fmax_min = al_min(fmax_min, t->f_max_N);
        dmin = al_min(dmin, al_min(cfg->Q[i], cfg->U[i]));
        /* largest diagonal weight: Q + power curvature (<= 0.75 Q_pow / sqrt(POW_ZMIN)), U + U_bias */
        dmax = al_max(dmax, al_max(cfg->Q[i] + DP_R(0.75) * cfg->Q_pow / DP_SQRT(DP_ALLOC_POW_ZMIN),
                                   cfg->U[i] + cfg->U_bias));
        /* ||A||_F^2 bound: thrust column + azimuth column (f_lin <= f_max) of thruster i */
        fr = al_max(t->f_max_N, -t->f_min_N) / cfg->f_ref_N;
        rr = (t->x_m * t->x_m + t->y_m * t->y_m) / (cfg->l_ref_m * cfg->l_ref_m);
        af2 += (DP_R(1.0) + fr * fr) * (DP_R(1.0) + rr);
    }
    if (!(cfg->f_turn_N < fmax_min) || (cfg->f_bias_N > fmax_min)) {
        return DP_ERR_INVAL;
    }
    /* kappa(H) <= (max(Q,U) + max(W) ||A||_F^2) / min(Q,U): Cholesky must not fail in dp_real_t (D-ALLOC-5) */
    kappa = (dmax + wmax * af2) / dmin;
    if (!(kappa * DP_R(2.0) * (dp_real_t)cfg->n_thr * DP_REAL_EPS <= DP_ALLOC_KAPPA_GUARD)) {
        return DP_ERR_INVAL;
    }
    return DP_OK;
}

/*
 * Seed f_prev / alpha_prev (NULL: 0) and clear the warm start. Arrays already validated finite. f0 is clamped to
 * [min(f_min, 0), f_max], not to f_min: a thruster seeded below a positive f_min rises to it at its rise rate
 * (al_thr_box_N); a tunnel thruster's azimuth is its alpha_fixed_rad whatever alpha0 says.
 */
static void al_seed(dp_alloc_t *self, const dp_real_t *f0_N, const dp_real_t *alpha0_rad)
{
    uint8_t i;
    memset(self->f_prev_N, 0, sizeof(self->f_prev_N));
    memset(self->alpha_prev_rad, 0, sizeof(self->alpha_prev_rad));
    memset(self->ws, 0, sizeof(self->ws));
    memset(self->z_prev, 0, sizeof(self->z_prev));
    for (i = 0; i < self->cfg.n_thr; ++i) {
        const dp_thruster_cfg_t *t = &self->cfg.thr[i];
        const dp_real_t f = (f0_N != NULL) ? f0_N[i] : DP_R(0.0);
        /* [0, f_max]; a reversible or tunnel thruster (f_min < 0, D-ALLOC-10) may be seeded astern: [f_min, f_max] */
        self->f_prev_N[i] = dp_sat(f, al_min(t->f_min_N, DP_R(0.0)), t->f_max_N);
        self->alpha_prev_rad[i] = (alpha0_rad != NULL) ? dp_wrap_pi(alpha0_rad[i]) : DP_R(0.0);
        if (t->kind == (uint8_t)DP_THR_TUNNEL) {
            /* a tunnel thruster points where it is built (D-ALLOC-10) */
            self->alpha_prev_rad[i] = dp_wrap_pi(t->alpha_fixed_rad);
        }
        self->trig_alpha_rad[i] = self->alpha_prev_rad[i];
        self->cos_alpha[i] = DP_COS(self->alpha_prev_rad[i]);
        self->sin_alpha[i] = DP_SIN(self->alpha_prev_rad[i]);
        self->alpha_ref_rad[i] = self->alpha_prev_rad[i];
        self->z_prev[i] = self->f_prev_N[i] / self->cfg.f_ref_N;
    }
}

dp_status_t dp_alloc_init(dp_alloc_t *self, const dp_alloc_cfg_t *cfg, const dp_real_t *f0_N,
                          const dp_real_t *alpha0_rad)
{
    dp_status_t st;
    if ((self == NULL) || (cfg == NULL)) {
        return DP_ERR_INVAL;
    }
    st = dp_alloc_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    if (((f0_N != NULL) && !dp_all_finite(f0_N, cfg->n_thr)) ||
        ((alpha0_rad != NULL) && !dp_all_finite(alpha0_rad, cfg->n_thr))) {
        return DP_ERR_NANINF;
    }
    memset(self, 0, sizeof(*self));
    self->cfg = *cfg;
    al_seed(self, f0_N, alpha0_rad);
    al_bext_pinv(self);
    return DP_OK;
}

/* Cold fields of dp_alloc_retune: the problem's structure and geometry, and the thruster kinds (D-ALLOC-10). */
static int al_cold_differs(const dp_alloc_cfg_t *a, const dp_alloc_cfg_t *b)
{
    uint8_t i;
    uint8_t k;
    if ((a->n_thr != b->n_thr) || !(a->dt_s <= b->dt_s && a->dt_s >= b->dt_s)) {
        return 1;
    }
    for (i = 0; i < a->n_thr; ++i) {
        const dp_thruster_cfg_t *ta = &a->thr[i];
        const dp_thruster_cfg_t *tb = &b->thr[i];
        if (!(ta->x_m <= tb->x_m && ta->x_m >= tb->x_m) || !(ta->y_m <= tb->y_m && ta->y_m >= tb->y_m) ||
            (ta->n_sectors != tb->n_sectors) || (ta->kind != tb->kind) ||
            !(ta->alpha_fixed_rad <= tb->alpha_fixed_rad && ta->alpha_fixed_rad >= tb->alpha_fixed_rad)) {
            return 1;
        }
        for (k = 0; (k < ta->n_sectors) && (k < DP_N_SECTOR_MAX); ++k) {
            const dp_sector_t *sa = &ta->sectors[k];
            const dp_sector_t *sb = &tb->sectors[k];
            if (!(sa->lo_rad <= sb->lo_rad && sa->lo_rad >= sb->lo_rad) ||
                !(sa->hi_rad <= sb->hi_rad && sa->hi_rad >= sb->hi_rad)) {
                return 1;
            }
        }
    }
    return 0;
}

dp_status_t dp_alloc_retune(dp_alloc_t *self, const dp_alloc_cfg_t *cfg)
{
    dp_status_t st;
    uint8_t i;
    int hold_on;
    if ((self == NULL) || (cfg == NULL)) {
        return DP_ERR_INVAL;
    }
    st = dp_alloc_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    if (al_cold_differs(&self->cfg, cfg)) {
        return DP_ERR_COLD;
    }
    /* azimuth hold switched on (D-ALLOC-9): its reference starts at the present azimuth, not a stale one */
    hold_on = !(self->cfg.T_hold_s > DP_R(0.0)) && (cfg->T_hold_s > DP_R(0.0));
    self->cfg = *cfg;
    /* derived: B_ext^+ (depends on l_ref), the thrust part of the warm start (scaled by f_ref) */
    al_bext_pinv(self);
    for (i = 0; i < cfg->n_thr; ++i) {
        self->z_prev[i] = self->f_prev_N[i] / cfg->f_ref_N;
        if (hold_on) {
            self->alpha_ref_rad[i] = self->alpha_prev_rad[i];
        }
    }
    return DP_OK;
}

dp_status_t dp_alloc_reset(dp_alloc_t *self, const dp_real_t *f0_N, const dp_real_t *alpha0_rad)
{
    if ((self == NULL) || (self->cfg.n_thr < 1u) || (self->cfg.n_thr > DP_N_THR_MAX)) {
        return DP_ERR_INVAL;
    }
    if (((f0_N != NULL) && !dp_all_finite(f0_N, self->cfg.n_thr)) ||
        ((alpha0_rad != NULL) && !dp_all_finite(alpha0_rad, self->cfg.n_thr))) {
        return DP_ERR_NANINF;
    }
    al_seed(self, f0_N, alpha0_rad);
    return DP_OK;
}

/*
 * The kept cos and sin of thruster i (trig_alpha_rad, cos_alpha, sin_alpha: one angle and its two values) made
 * those of angle a: unchanged when a is exactly the kept angle, else computed. The keep is a memo, so every
 * value read from it is bitwise what DP_COS, DP_SIN give. It saves two libm calls where the same angle comes
 * twice: alpha0 (the last command) in build_qp, a pinned azimuth's alpha0 + dalpha from build_qp to the
 * command, an azimuth the solve left where it was.
 */
static void al_trig(dp_alloc_t *self, uint8_t i, dp_real_t a)
{
    const dp_real_t k = self->trig_alpha_rad[i];
    if (!((a <= k) && (a >= k))) {
        self->trig_alpha_rad[i] = a;
        self->cos_alpha[i] = DP_COS(a);
        self->sin_alpha[i] = DP_SIN(a);
    }
}

/* ---- QP construction ------------------------------------------------------------------------------------------- */

/* Bias or power cost configured (D-ALLOC-9); all zero is the paper profile, whose QP is built exactly as before. */
static int al_extra_cost(const dp_alloc_cfg_t *cfg)
{
    return (cfg->f_bias_N > DP_R(0.0)) || (cfg->U_bias > DP_R(0.0)) || (cfg->Q_pow > DP_R(0.0));
}

/**
 * Bias factor of this step (D-ALLOC-9): utilisation u = max_i |u_i| f_ref / f_max_i of the minimum-norm extended
 * thrust u = B_ext^+ tau_s (section 5), b = sat((util_off - u) / (util_off - util_on), 0, 1): full bias at low
 * demand, none when the demand needs the thrust, linear in between (no switching). 0 when no bias is configured.
 * Cost: 6 n_thr multiply-adds, one sqrt.
 */
static dp_real_t al_bias_factor(const dp_alloc_t *self, const dp_real_t *tau_s)
{
    const dp_alloc_cfg_t *c = &self->cfg;
    dp_real_t u2 = DP_R(0.0);
    dp_real_t u;
    uint8_t i;
    int j;
    if (!((c->f_bias_N > DP_R(0.0)) || (c->U_bias > DP_R(0.0)))) {
        return DP_R(0.0);
    }
    for (i = 0; i < c->n_thr; ++i) {
        dp_real_t ux = DP_R(0.0);
        dp_real_t uy = DP_R(0.0);
        const dp_real_t r = c->f_ref_N / c->thr[i].f_max_N;
        for (j = 0; j < DP_DOF; ++j) {
            ux += self->bext_pinv[2u * i][j] * tau_s[j];
            uy += self->bext_pinv[2u * i + 1u][j] * tau_s[j];
        }
        u2 = al_max(u2, (ux * ux + uy * uy) * r * r);
    }
    u = DP_SQRT(u2);
    /* b = sat((u_off - u) / (u_off - u_on), 0, 1) */
    return dp_sat((c->bias_util_off - u) / (c->bias_util_off - c->bias_util_on), DP_R(0.0), DP_R(1.0));
}

/**
 * Separable cost of thruster i beyond the paper's (D-ALLOC-9), written as dq (z - zc)^2 + k per variable:
 *   thrust   Q (z - z_b)^2 + Q_pow p(z),  z_b = b f_bias / f_ref,  p(z) ~= |z|^1.5 by its second-order expansion
 *            about z_l = sign(f0) max(|f0| / f_ref, POW_ZMIN):  p ~= s^3 + 1.5 s (z - z_l) sgn + 0.375 / s (z - z_l)^2
 *            with s = sqrt(|z_l|), i.e. 0.375 / s z^2 + 0.75 s sgn z - 0.125 s^3;
 *   azimuth  U dalpha^2 + b U_bias (e + dalpha)^2,  e = wrap(alpha0 - alpha_bias).
 * Writes dq[i], zc[i], dq[n_thr + i], zc[n_thr + i], adds the constants to *kq. Cost: one sqrt, one wrap.
 * A function of the configuration, f0, alpha0 (alpha_ref) and b only, formed once per step (al_build); al_cost
 * reads the same values.
 */
static void al_extra_terms(const dp_alloc_t *self, uint8_t i, dp_real_t b, dp_real_t *dq, dp_real_t *zc,
                           dp_real_t *kq)
{
    const dp_alloc_cfg_t *c = &self->cfg;
    const uint8_t ia = (uint8_t)(c->n_thr + i);
    const dp_real_t f0 = self->f_prev_N[i];
    const dp_real_t sg = (f0 < DP_R(0.0)) ? DP_R(-1.0) : DP_R(1.0);
    const dp_real_t zl = al_max(DP_FABS(f0) / c->f_ref_N, DP_ALLOC_POW_ZMIN);
    const dp_real_t sq = DP_SQRT(zl);
    const dp_real_t zb = b * c->f_bias_N / c->f_ref_N;
    const dp_real_t tgt = (c->T_hold_s > DP_R(0.0)) ? self->alpha_ref_rad[i] : c->alpha_bias_rad[i];
    const dp_real_t e = dp_wrap_pi(self->alpha_prev_rad[i] - tgt);
    const dp_real_t ub = b * c->U_bias;
    dp_real_t a2;
    dp_real_t a1;
    dp_real_t a0;
    /* thrust: a2 z^2 + a1 z + a0 */
    a2 = c->Q[i] + DP_R(0.375) * c->Q_pow / sq;
    a1 = DP_R(-2.0) * c->Q[i] * zb + DP_R(0.75) * c->Q_pow * sq * sg;
    a0 = c->Q[i] * zb * zb - DP_R(0.125) * c->Q_pow * sq * zl;
    dq[i] = a2;
    zc[i] = -a1 / (DP_R(2.0) * a2);
    *kq += a0 - a2 * zc[i] * zc[i];
    /* azimuth: (U + ub) dalpha^2 + 2 ub e dalpha + ub e^2 */
    a2 = c->U[i] + ub;
    dq[ia] = a2;
    zc[ia] = -(ub * e) / a2;
    *kq += ub * e * e - a2 * zc[ia] * zc[ia];
}

/*
 * dp_alloc_build_qp with the separable cost's terms left to the caller (d: dq of al_extra_terms, or Q, U; zc and
 * *kq: written when bias or power terms are configured), so that dp_alloc_solve's al_cost reads the very values
 * the QP was built from instead of forming them again.
 */
static dp_status_t al_build(dp_alloc_t *self, const dp_vec3_t tau_c_N, uint32_t avail_mask, dp_real_t *d,
                            dp_real_t *zc, dp_real_t *kq_out)
{
    dp_alloc_qp_t *qp;
    dp_real_t tref[DP_DOF];
    dp_real_t kq = DP_R(0.0);
    dp_real_t b;
    uint8_t nt;
    uint8_t n;
    uint8_t i;
    uint8_t j;
    int r;
    int extra;

    if ((self == NULL) || (tau_c_N == NULL) || (self->cfg.n_thr < 1u) || (self->cfg.n_thr > DP_N_THR_MAX)) {
        return DP_ERR_INVAL;
    }
    if (!dp_all_finite(tau_c_N, DP_DOF)) {
        return DP_ERR_NANINF;
    }
    qp = &self->qp;
    nt = self->cfg.n_thr;
    n = (uint8_t)(2u * nt);
    /* only A needs clearing (pinned azimuth columns stay 0); H, g, lb, ub are written for every index < n */
    memset(qp->A, 0, sizeof(qp->A));
    qp->box.n = n;
    /* tau_ref = (f_ref, f_ref, f_ref l_ref);  tau_s = tau_c / tau_ref */
    tref[0] = self->cfg.f_ref_N;
    tref[1] = self->cfg.f_ref_N;
    tref[2] = self->cfg.f_ref_N * self->cfg.l_ref_m;
    for (r = 0; r < DP_DOF; ++r) {
        qp->tau_s[r] = tau_c_N[r] / tref[r];
    }
    extra = al_extra_cost(&self->cfg);
    b = extra ? al_bias_factor(self, qp->tau_s) : DP_R(0.0);
    qp->bias = b;

    for (i = 0; i < nt; ++i) {
        const dp_thruster_cfg_t *t = &self->cfg.thr[i];
        const int av = al_avail(avail_mask, i);
        const dp_real_t f0 = self->f_prev_N[i];
        const uint8_t ia = (uint8_t)(nt + i);
        dp_real_t flo;
        dp_real_t fhi;
        dp_real_t alb;
        dp_real_t aub;
        dp_real_t a;
        dp_real_t ca;
        dp_real_t sa;
        int exit_dir;
        int pinned;

        /* azimuth box: rate and sectors (eq. 44) */
        al_az_box(self, i, &alb, &aub, &exit_dir);
        al_thr_box_N(self, i, av, exit_dir != 0, &flo, &fhi);
        if (!av) {
            /* unavailable: f = 0 at once, azimuth held */
            alb = DP_R(0.0);
            aub = DP_R(0.0);
        } else if (exit_dir != 0) {
            /* inside a forbidden sector: full rate toward the nearest edge (D-ALLOC-4) */
            const dp_real_t s = (exit_dir < 0) ? alb : aub;
            alb = s;
            aub = s;
        } else if ((t->kind != (uint8_t)DP_THR_TUNNEL) &&
                   (((t->kind == (uint8_t)DP_THR_AZIMUTH_REV) ? DP_FABS(f0) : f0) < self->cfg.f_turn_N) &&
                   !((b > DP_R(0.0)) && (self->cfg.U_bias > DP_R(0.0)))) {
            /* idle: pinned steering step (D-ALLOC-2); under an azimuth bias its cost steers it instead (D-ALLOC-9) */
            const dp_real_t s = al_steer(self, i, qp->tau_s, alb, aub);
            alb = s;
            aub = s;
        }
        qp->f_lo_N[i] = flo;
        qp->f_hi_N[i] = fhi;
        qp->box.lb[i] = flo / self->cfg.f_ref_N;
        qp->box.ub[i] = fhi / self->cfg.f_ref_N;
        qp->box.lb[ia] = alb;
        qp->box.ub[ia] = aub;
        d[i] = self->cfg.Q[i];
        d[ia] = self->cfg.U[i];
        if (extra) {
            /* bias and power terms (D-ALLOC-9): d, zc, kq */
            al_extra_terms(self, i, b, d, zc, &kq);
        }

        pinned = !(alb < aub);
        /*
         * Thrust column: tau_i / tau_ref = [cos a, sin a, (x sin a - y cos a) / l_ref] z_f  (eq. 43), evaluated at
         * a = alpha0 + dalpha for a pinned azimuth (exact), else at alpha0 (linearisation point, D-ALLOC-1).
         */
        a = pinned ? (self->alpha_prev_rad[i] + alb) : self->alpha_prev_rad[i];
        al_trig(self, i, a);
        ca = self->cos_alpha[i];
        sa = self->sin_alpha[i];
        qp->A[0][i] = ca;
        qp->A[1][i] = sa;
        qp->A[2][i] = (t->x_m * sa - t->y_m * ca) / self->cfg.l_ref_m;
        if (!pinned) {
            /* G_i = f_lin dB_i/da = f_lin [-sin a, cos a, x cos a + y sin a],  f_lin = max(f0, f_turn)  (D-ALLOC-1) */
            /* signed for reverse thrust (D-ALLOC-10): f_lin = min(f0, -f_turn) when f0 < 0 */
            const dp_real_t fl = ((f0 < DP_R(0.0)) ? al_min(f0, -self->cfg.f_turn_N) : al_max(f0, self->cfg.f_turn_N)) /
                                 self->cfg.f_ref_N;
            qp->A[0][ia] = -fl * sa;
            qp->A[1][ia] = fl * ca;
            qp->A[2][ia] = fl * (t->x_m * ca + t->y_m * sa) / self->cfg.l_ref_m;
        }
    }

    /*
     * eq. (42) with s = tau_s - A z from eq. (43):  J = z^T diag(Q, U) z + (tau_s - A z)^T W (tau_s - A z)
     *   = 1/2 z^T H z + g^T z + c0,  H = 2 (diag(Q, U) + A^T W A),  g = -2 A^T W tau_s,  c0 = tau_s^T W tau_s
     */
    for (i = 0; i < n; ++i) {
        /* (A^T W)_i = (A_0i W_0, A_1i W_1, A_2i W_2): W diagonal, A has DP_DOF = 3 rows */
        const dp_real_t aw0 = qp->A[0][i] * self->cfg.W[0];
        const dp_real_t aw1 = qp->A[1][i] * self->cfg.W[1];
        const dp_real_t aw2 = qp->A[2][i] * self->cfg.W[2];
        dp_real_t *hi = qp->box.H[i];
        /* H_ij = 2 (d_i delta_ij + sum_r A_ri W_r A_rj),  j <= i, mirrored */
        for (j = 0; j < i; ++j) {
            const dp_real_t h = DP_R(2.0) * (aw0 * qp->A[0][j] + aw1 * qp->A[1][j] + aw2 * qp->A[2][j]);
            hi[j] = h;
            qp->box.H[j][i] = h;
        }
        hi[i] = DP_R(2.0) * ((aw0 * qp->A[0][i] + aw1 * qp->A[1][i] + aw2 * qp->A[2][i]) + d[i]);
        /* g_i = -2 sum_r A_ri W_r tau_s_r */
        qp->box.g[i] = DP_R(-2.0) * (aw0 * qp->tau_s[0] + aw1 * qp->tau_s[1] + aw2 * qp->tau_s[2]);
    }
    qp->c0 = DP_R(0.0);
    for (r = 0; r < DP_DOF; ++r) {
        qp->c0 += self->cfg.W[r] * qp->tau_s[r] * qp->tau_s[r];
    }
    if (extra) {
        /* dq_i (z_i - zc_i)^2 = dq_i z_i^2 - 2 dq_i zc_i z_i + dq_i zc_i^2:  g_i -= 2 dq_i zc_i,  c0 += dq zc^2 + kq */
        for (i = 0; i < n; ++i) {
            qp->box.g[i] -= DP_R(2.0) * d[i] * zc[i];
            qp->c0 += d[i] * zc[i] * zc[i];
        }
        qp->c0 += kq;
    }
    *kq_out = kq;
    return DP_OK;
}

dp_status_t dp_alloc_build_qp(dp_alloc_t *self, const dp_vec3_t tau_c_N, uint32_t avail_mask)
{
    dp_real_t d[DP_QP_N_MAX];
    dp_real_t zc[DP_QP_N_MAX];
    dp_real_t kq;
    return al_build(self, tau_c_N, avail_mask, d, zc, &kq);
}

/* ---- forces ---------------------------------------------------------------------------------------------------- */

/*
 * eq. (43) with s = 0, the one implementation (feedback tau_T and the achieved force of a solve):
 *   tau = sum_i f_i [cos a_i, sin a_i, x_i sin a_i - y_i cos a_i]
 * with c_i = cos a_i and s_i = sin a_i given (a solve keeps them for the next step's build_qp). Pure.
 */
static void al_tau_cs(const dp_alloc_cfg_t *cfg, const dp_real_t *f_N, const dp_real_t *c, const dp_real_t *s,
                      dp_vec3_t tau)
{
    uint8_t i;
    tau[0] = DP_R(0.0);
    tau[1] = DP_R(0.0);
    tau[2] = DP_R(0.0);
    for (i = 0; (i < cfg->n_thr) && (i < DP_N_THR_MAX); ++i) {
        tau[0] += f_N[i] * c[i];
        tau[1] += f_N[i] * s[i];
        tau[2] += f_N[i] * (cfg->thr[i].x_m * s[i] - cfg->thr[i].y_m * c[i]);
    }
}

/* tau = B(alpha) f  (eq. 43, s = 0) */
void dp_alloc_tau(const dp_alloc_cfg_t *cfg, const dp_real_t *f_N, const dp_real_t *alpha_rad, dp_vec3_t tau)
{
    dp_real_t c[DP_N_THR_MAX];
    dp_real_t s[DP_N_THR_MAX];
    uint8_t i;
    for (i = 0; (i < cfg->n_thr) && (i < DP_N_THR_MAX); ++i) {
        c[i] = DP_COS(alpha_rad[i]);
        s[i] = DP_SIN(alpha_rad[i]);
    }
    al_tau_cs(cfg, f_N, c, s, tau);
}

/*
 * eq. (42) at z with s = tau_s - A z: sum Q z_f^2 + sum U dalpha^2 + sum W s^2 (direct form: no cancellation);
 * with the bias and power terms (D-ALLOC-9) the separable part is sum dq (z - zc)^2 + kq (paper: zc = 0, kq = 0),
 * dq, zc, kq as al_build formed them for this QP (al_extra_terms of f0, alpha0, alpha_ref and b).
 */
static dp_real_t al_cost(const dp_alloc_t *self, const dp_real_t *z, const dp_real_t *dq, const dp_real_t *zc,
                         dp_real_t kq)
{
    const dp_alloc_qp_t *qp = &self->qp;
    const uint8_t nt = self->cfg.n_thr;
    dp_real_t c = DP_R(0.0);
    uint8_t i;
    int r;
    if (al_extra_cost(&self->cfg)) {
        for (i = 0; i < nt; ++i) {
            const dp_real_t ef = z[i] - zc[i];
            const dp_real_t ea = z[nt + i] - zc[nt + i];
            c += dq[i] * ef * ef + dq[nt + i] * ea * ea;
        }
        c += kq;
    } else {
        for (i = 0; i < nt; ++i) {
            c += self->cfg.Q[i] * z[i] * z[i] + self->cfg.U[i] * z[nt + i] * z[nt + i];
        }
    }
    for (r = 0; r < DP_DOF; ++r) {
        dp_real_t s = qp->tau_s[r];
        for (i = 0; i < qp->box.n; ++i) {
            s -= qp->A[r][i] * z[i];
        }
        c += self->cfg.W[r] * s * s;
    }
    return c;
}

/* Commanded azimuth alpha0 + dalpha, wrapped; a result inside a forbidden sector by round-off snaps to the edge. */
static dp_real_t al_alpha_cmd(const dp_alloc_t *self, uint8_t i, dp_real_t dalpha)
{
    const dp_thruster_cfg_t *t = &self->cfg.thr[i];
    dp_real_t a = dp_wrap_pi(self->alpha_prev_rad[i] + dalpha);
    uint8_t k;
    for (k = 0; (k < t->n_sectors) && (k < DP_N_SECTOR_MAX); ++k) {
        dp_real_t d_lo;
        dp_real_t d_hi;
        dp_real_t d0_lo;
        dp_real_t d0_hi;
        /* snap only if alpha0 itself was outside (inside, the exit step may still be inside) */
        if ((al_sector_pos(a, &t->sectors[k], &d_lo, &d_hi) != 0) &&
            (al_sector_pos(self->alpha_prev_rad[i], &t->sectors[k], &d0_lo, &d0_hi) == 0)) {
            a = dp_wrap_pi((d_lo <= d_hi) ? t->sectors[k].lo_rad : t->sectors[k].hi_rad);
        }
    }
    return a;
}

static void al_fill_info(dp_alloc_info_t *info, const dp_vec3_t tau_c, const dp_vec3_t tau_a, uint16_t it,
                         uint8_t conv, dp_real_t cost)
{
    int r;
    if (info == NULL) {
        return;
    }
    info->iterations = it;
    info->converged = conv;
    info->saturated = 0u;
    info->flags = 0u;
    info->cost = cost;
    info->bias = DP_R(0.0);
    for (r = 0; r < DP_DOF; ++r) {
        info->tau_achieved[r] = tau_a[r];
        info->residual[r] = dp_isfinite(tau_c[r]) ? (tau_c[r] - tau_a[r]) : DP_R(0.0);
    }
}

dp_status_t dp_alloc_solve(dp_alloc_t *self, const dp_vec3_t tau_c_N, uint32_t avail_mask, dp_real_t *f_cmd_N,
                           dp_real_t *alpha_cmd_rad, dp_alloc_info_t *info)
{
    dp_real_t z[DP_QP_N_MAX];
    dp_real_t dq[DP_QP_N_MAX]; /* the QP's separable cost terms (al_build), for al_cost */
    dp_real_t zc[DP_QP_N_MAX];
    dp_real_t kq = DP_R(0.0);
    int8_t ws[DP_QP_N_MAX];
    dp_vec3_t tau_a;
    dp_real_t tref[DP_DOF];
    dp_qp_result_t res;
    dp_status_t st;
    uint16_t it = 0;
    uint8_t nt;
    uint8_t n;
    uint8_t i;
    int r;
    int sat = 0;
    uint32_t used;

    if ((self == NULL) || (tau_c_N == NULL) || (f_cmd_N == NULL) || (alpha_cmd_rad == NULL) ||
        (self->cfg.n_thr < 1u) || (self->cfg.n_thr > DP_N_THR_MAX)) {
        return DP_ERR_INVAL;
    }
    nt = self->cfg.n_thr;
    n = (uint8_t)(2u * nt);
    used = avail_mask & ((nt >= 32u) ? 0xFFFFFFFFu : ((1u << nt) - 1u));

    if (!dp_all_finite(tau_c_N, DP_DOF)) {
        /*
         * Rejected demand (D-ALLOC-6): each available thruster ramps toward zero at its fall rate, not below
         * f_min (one already below f_min, i.e. at 0 after an outage, stays), unavailable ones stop, azimuths
         * hold. f_prev follows the emitted command (the next step's rate limits refer to it); the QP, warm
         * start, alpha_prev and solve counters are untouched.
         */
        for (i = 0; i < nt; ++i) {
            const dp_thruster_cfg_t *t = &self->cfg.thr[i];
            const dp_real_t f0 = self->f_prev_N[i];
            /* f = max(f0 - df_dn dt, min(f0, f_min)); reverse thrust (f0 < 0, D-ALLOC-10): min(f0 + df_up dt, 0) */
            if (f0 < DP_R(0.0)) {
                f_cmd_N[i] = al_avail(used, i) ? al_min(f0 + t->df_up_N_s * self->cfg.dt_s, DP_R(0.0)) : DP_R(0.0);
            } else {
                const dp_real_t fl = al_min(f0, al_max(t->f_min_N, DP_R(0.0)));
                f_cmd_N[i] = al_avail(used, i) ? al_max(f0 - t->df_dn_N_s * self->cfg.dt_s, fl) : DP_R(0.0);
            }
            alpha_cmd_rad[i] = self->alpha_prev_rad[i];
            self->f_prev_N[i] = f_cmd_N[i];
        }
        dp_count(&self->n_rejected);
        dp_alloc_tau(&self->cfg, f_cmd_N, alpha_cmd_rad, tau_a);
        al_fill_info(info, tau_c_N, tau_a, 0u, 0u, DP_R(0.0));
        return DP_ERR_NANINF;
    }
    if (used == 0u) {
        /* no thruster: all stop at once, azimuths hold */
        for (i = 0; i < nt; ++i) {
            f_cmd_N[i] = DP_R(0.0);
            alpha_cmd_rad[i] = self->alpha_prev_rad[i];
            self->f_prev_N[i] = DP_R(0.0);
        }
        dp_alloc_tau(&self->cfg, f_cmd_N, alpha_cmd_rad, tau_a);
        al_fill_info(info, tau_c_N, tau_a, 0u, 0u, DP_R(0.0));
        if (info != NULL) {
            info->flags = DP_ALLOC_FLAG_NO_THR;
        }
        return DP_OK;
    }

    st = al_build(self, tau_c_N, used, dq, zc, &kq);
    if (st != DP_OK) {
        return st;
    }
    for (i = 0; i < n; ++i) {
        z[i] = self->z_prev[i];
        ws[i] = self->ws[i];
    }
    st = dp_qp_solve(&self->qp.box, self->cfg.max_iter, z, ws, &res, &self->work);
    if (st != DP_OK) {
        return st; /* DP_ERR_INVAL: unreachable (the QP was just built with 1 <= n <= DP_QP_N_MAX) */
    }
    it = res.iterations;

    /*
     * commands: clamp to the limits in N (removes round-off of z f_ref), alpha = wrap(alpha0 + dalpha). The clamp
     * maps a non-finite z (unreachable for an accepted configuration and finite demand) to the lower bound, so
     * the commands meet every limit of eq. (44) whatever the solver returned.
     */
    for (i = 0; i < nt; ++i) {
        const int av = al_avail(used, i);
        z[nt + i] = al_sat_box(z[nt + i], self->qp.box.lb[nt + i], self->qp.box.ub[nt + i]);
        f_cmd_N[i] = al_sat_box(z[i] * self->cfg.f_ref_N, self->qp.f_lo_N[i], self->qp.f_hi_N[i]);
        alpha_cmd_rad[i] = av ? al_alpha_cmd(self, i, z[nt + i]) : self->alpha_prev_rad[i];
    }
    /*
     * tau_a = B(alpha_cmd) f_cmd (eq. 43, s = 0, al_tau_cs); the cos/sin of alpha_cmd are kept (al_trig): alpha_cmd
     * is the next step's alpha0, whose thrust columns (build_qp) need exactly these values.
     */
    for (i = 0; i < nt; ++i) {
        al_trig(self, i, alpha_cmd_rad[i]);
    }
    al_tau_cs(&self->cfg, f_cmd_N, self->cos_alpha, self->sin_alpha, tau_a);
    al_fill_info(info, tau_c_N, tau_a, it, res.converged, al_cost(self, z, dq, zc, kq));
    if (info != NULL) {
        info->bias = self->qp.bias;
    }

    /* state for the next step: (f0, alpha0), warm start (fixed variables are not hints), counters */
    tref[0] = self->cfg.f_ref_N;
    tref[1] = self->cfg.f_ref_N;
    tref[2] = self->cfg.f_ref_N * self->cfg.l_ref_m;
    for (r = 0; r < DP_DOF; ++r) {
        if (DP_FABS(tau_c_N[r] - tau_a[r]) > DP_ALLOC_SAT_FRAC * tref[r]) {
            sat = 1;
        }
    }
    for (i = 0; i < nt; ++i) {
        self->f_prev_N[i] = f_cmd_N[i];
        self->alpha_prev_rad[i] = alpha_cmd_rad[i];
        if (self->cfg.T_hold_s > DP_R(0.0)) {
            /* azimuth hold reference (D-ALLOC-9): alpha_ref += dt / T_hold wrap(alpha_cmd - alpha_ref) */
            self->alpha_ref_rad[i] = dp_wrap_pi(self->alpha_ref_rad[i] + (self->cfg.dt_s / self->cfg.T_hold_s) *
                                                dp_wrap_pi(alpha_cmd_rad[i] - self->alpha_ref_rad[i]));
        }
    }
    for (i = 0; i < n; ++i) {
        self->z_prev[i] = z[i];
        self->ws[i] = !(self->qp.box.lb[i] < self->qp.box.ub[i]) ? (int8_t)0 : ws[i];
    }
    dp_count(&self->n_calls);
    if (res.converged == 0u) {
        dp_count(&self->n_cap_hits);
        if (info != NULL) {
            info->flags = (uint8_t)(DP_ALLOC_FLAG_CAP | ((res.singular != 0u) ? DP_ALLOC_FLAG_SINGULAR : 0u));
        }
    }
    if (sat) {
        dp_count(&self->n_saturated);
        if (info != NULL) {
            info->saturated = 1u;
        }
    }
    if (it > self->iter_max_seen) {
        self->iter_max_seen = it;
    }
    return DP_OK;
}
