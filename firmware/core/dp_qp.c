/**
 * @file dp_qp.c
 * @brief The generic box-constrained convex QP solver of holdfast: min 1/2 z^T H z + g^T z, lb <= z <= ub, by a
 *        bounded primal active-set method on a packed Cholesky factor with row updates (docs/allocation.md).
 *
 * This file knows nothing about thrusters: dp_alloc.c builds the thrust allocation problem (eqs. 42-44) as a
 * dp_qp_t and calls dp_qp_solve. Bounds on work: n <= DP_QP_N_MAX, iterations <= max_iter <= DP_QP_ITER_MAX. No
 * allocation, no recursion, no VLAs.
 */
#include "dp_qp.h"
#include "dp_math.h"

/**
 * Multiplier tolerance of the active-set KKT test, relative to sum_j |H_ij z_j| + |g_i|: n eps times that sum is
 * the a-priori bound on the round-off of the gradient entry (a dot product of n <= DP_QP_N_MAX terms; D-ALLOC-5).
 */
#define DP_QP_KKT_REL ((dp_real_t)DP_QP_N_MAX * DP_REAL_EPS)
/** Cholesky pivot floor, relative to the pivot's diagonal entry: smaller pivots mean "not positive definite". */
#define DP_QP_PIVOT_REL (DP_R(16.0) * DP_REAL_EPS)

/* The workspace size the header states (at the reference dimension). */
#if DP_N_THR_MAX == 8
#if DP_REAL_DOUBLE
DP_STATIC_ASSERT(sizeof(dp_qp_work_t) == 1376u, qp_work_1376_bytes_double);
#else
DP_STATIC_ASSERT(sizeof(dp_qp_work_t) == 704u, qp_work_704_bytes_float);
#endif
#endif

/* ---- dense kernels ------------------------------------------------------------------------------------------------- */

/*
 * The factor L of the reduced Hessian H_FF = L L^T is stored packed by rows (dp_qp_work_t.L): row r of L,
 * entries 0..r, starts at r (r + 1) / 2. Row r belongs to the free variable fidx[r] (the free list's order).
 */

/*
 * dp_sat (x < lo: lo, x > hi: hi, else x; NaN passes), a copy the compiler inlines into the solver's loops: the
 * call to dp_math.c's cost 33 instructions per QP iteration and 110 on the step's bound (make wcet, M4F). dp_sat
 * cannot become an inline function of dp_math.h, whose declarations are the SIL's cffi cdef.
 */
static dp_real_t qp_sat(dp_real_t x, dp_real_t lo, dp_real_t hi)
{
    if (x < lo) {
        return lo;
    }
    if (x > hi) {
        return hi;
    }
    return x;
}

/* Start of packed row r. */
static unsigned qp_tri(unsigned r)
{
    return (r * (r + 1u)) / 2u;
}

/**
 * Append variable k as row nf of the factor (one step of Cholesky by rows): with H_FF = L L^T and F' = F + {k},
 *   L' = [L 0; l^T d],  L l = H_Fk  (forward substitution),  d = sqrt(H_kk - l^T l).
 * hk is row k of H (H symmetric: H_{f_j k} = hk[fidx[j]]). The caller then sets fidx[nf] = k.
 * Returns 0, or -1 if d^2 is not positive beyond DP_QP_PIVOT_REL of H_kk (rows 0..nf-1 untouched).
 * O(nf^2 / 2); nf appends from nf = 0 are the full factorisation, O(nf^3 / 6).
 */
static int qp_chol_append(dp_real_t *l, const uint8_t *fidx, uint8_t nf, const dp_real_t *hk, uint8_t k)
{
    dp_real_t *row = &l[qp_tri(nf)];
    dp_real_t d = hk[k];
    unsigned j;
    unsigned c;
    for (j = 0; j < nf; ++j) {
        const dp_real_t *lj = &l[qp_tri(j)];
        /* l_j = (H_{f_j k} - sum_{c<j} L_jc l_c) / L_jj */
        dp_real_t s = hk[fidx[j]];
        for (c = 0; c < j; ++c) {
            s -= lj[c] * row[c];
        }
        s /= lj[j];
        row[j] = s;
        d -= s * s;
    }
    if (!(d > DP_QP_PIVOT_REL * DP_FABS(hk[k]))) {
        return -1;
    }
    row[nf] = DP_SQRT(d);
    return 0;
}

/**
 * Delete row q (variable fidx[q]) from the factor and from fidx; returns nf - 1. Deleting row q of L leaves
 * L~ ((nf - 1) x nf, H_F'F' = L~ L~^T) whose rows q..nf-2 carry one entry right of the diagonal. For k = q..nf-2
 * a Givens rotation on columns (k, k+1) zeroes L~_{k,k+1}:
 *   a = L~_kk, b = L~_{k,k+1} (> 0: an old diagonal entry),  r = sqrt(a^2 + b^2),  c = a / r,  s = b / r,
 *   [L~_ik, L~_{i,k+1}] <- [c L~_ik + s L~_{i,k+1}, c L~_{i,k+1} - s L~_ik],   i = k..nf-2,
 * which keeps L~ L~^T (the rotation is orthogonal) and leaves L~ lower triangular with diagonal r > 0.
 * Row by row: new row i (old row i + 1) takes rotations q..i-1 in order, then gives rotation i from its own
 * entries (each row sees exactly the operations of the rotation-by-rotation order, so the factor is bitwise the
 * same), and is written straight to its packed place: columns < q copied, q..i from the rotations. Old row i + 1
 * is read after old row i (the destination) has been consumed. rc, rs: scratch for the nf - 1 rotations (the
 * solver passes its p and v, dead at that point). O(nf^2): at most nf - 1 rotations, no division by zero.
 */
static uint8_t qp_chol_delete(dp_real_t *l, uint8_t *fidx, uint8_t nf, uint8_t q, dp_real_t *rc, dp_real_t *rs)
{
    const unsigned m = (unsigned)nf - 1u;
    unsigned i;
    unsigned k;
    for (i = q; i < m; ++i) {
        const dp_real_t *src = &l[qp_tri(i + 1u)]; /* old row i + 1 */
        dp_real_t *dst = &l[qp_tri(i)];            /* new row i */
        dp_real_t x;
        dp_real_t y;
        dp_real_t r;
        for (k = 0; k < q; ++k) {
            dst[k] = src[k];
        }
        /* rotations q..i-1 on columns (k, k+1); x carries column k's running value */
        x = src[q];
        for (k = q; k < i; ++k) {
            y = src[k + 1u];
            dst[k] = rc[k] * x + rs[k] * y;
            x = rc[k] * y - rs[k] * x;
        }
        /* rotation i from (x, src[i + 1]) = (L~_ii, L~_{i,i+1}) */
        y = src[i + 1u];
        r = DP_SQRT(x * x + y * y);
        rc[i] = x / r;
        rs[i] = y / r;
        dst[i] = r;
        fidx[i] = fidx[i + 1u];
    }
    return (uint8_t)m;
}

/* Solve L L^T x = b in place (b <- x), L packed (qp_chol_append). Forward then back substitution, O(nf^2). */
static void qp_chol_solve(const dp_real_t *l, uint8_t nf, dp_real_t *b)
{
    unsigned j;
    unsigned k;
    for (j = 0; j < nf; ++j) {
        /* L y = b:  y_j = (b_j - sum_{k<j} L_jk y_k) / L_jj */
        const dp_real_t *lj = &l[qp_tri(j)];
        dp_real_t s = b[j];
        for (k = 0; k < j; ++k) {
            s -= lj[k] * b[k];
        }
        b[j] = s / lj[j];
    }
    for (j = nf; j > 0u; --j) {
        /* L^T x = y by rows of L (packed rows are contiguous):  x_j = y_j / L_jj,  y_k -= L_jk x_j  (k < j) */
        const unsigned jj = j - 1u;
        const dp_real_t *lj = &l[qp_tri(jj)];
        const dp_real_t x = b[jj] / lj[jj];
        b[jj] = x;
        for (k = 0; k < jj; ++k) {
            b[k] -= lj[k] * x;
        }
    }
}

/* Variable i fixed by its box (lb == ub, written without ==: -Wfloat-equal). */
static int qp_fixed(const dp_qp_t *qp, uint8_t i)
{
    return !(qp->lb[i] < qp->ub[i]);
}

/**
 * Warm start: project z onto the box; fixed variables join the working set at lb; a variable hinted at a bound
 * by ws (-1 / +1) is moved onto that bound (always feasible); anything else is free (ws = 0). O(n).
 */
static void qp_ws_start(const dp_qp_t *qp, dp_real_t *z, int8_t *ws)
{
    uint8_t i;
    for (i = 0; (i < qp->n) && (i < DP_QP_N_MAX); ++i) {
        if (!dp_isfinite(z[i])) {
            z[i] = DP_R(0.0);
        }
        z[i] = qp_sat(z[i], qp->lb[i], qp->ub[i]);
        if (qp_fixed(qp, i)) {
            ws[i] = -1;
            z[i] = qp->lb[i];
        } else if (ws[i] < 0) {
            ws[i] = -1;
            z[i] = qp->lb[i];
        } else if (ws[i] > 0) {
            ws[i] = 1;
            z[i] = qp->ub[i];
        } else {
            ws[i] = 0;
        }
    }
}

/**
 * Ratio test along p from z over the free variables: largest t in [0, 1] keeping lb <= z + t p <= ub.
 * Returns the index of the first blocking variable (ties: lowest index) and its side in *side (-1 lb, +1 ub),
 * or n if the full step is feasible (*t = 1). O(n).
 */
static uint8_t qp_ratio(const dp_qp_t *qp, const dp_real_t *z, const dp_real_t *p, const int8_t *ws,
                        dp_real_t *t, int8_t *side)
{
    uint8_t i;
    uint8_t blk = qp->n;
    dp_real_t tmin = DP_R(1.0);
    *side = 0;
    for (i = 0; (i < qp->n) && (i < DP_QP_N_MAX); ++i) {
        dp_real_t ti;
        int8_t si;
        if (ws[i] != 0) {
            continue;
        }
        if (p[i] < DP_R(0.0)) {
            ti = (qp->lb[i] - z[i]) / p[i];
            si = -1;
        } else if (p[i] > DP_R(0.0)) {
            ti = (qp->ub[i] - z[i]) / p[i];
            si = 1;
        } else {
            continue;
        }
        ti = ((ti > DP_R(0.0)) ? ti : DP_R(0.0));
        if (ti < tmin) {
            tmin = ti;
            blk = i;
            *side = si;
        }
    }
    *t = tmin;
    return blk;
}

/**
 * KKT test at a stationary point of the working set: gradient gr = H z + g; a bound in ws is right if its
 * multiplier is >= -tol_i (lower: lambda = gr_i, upper: lambda = -gr_i), tol_i = DP_QP_KKT_REL times the
 * magnitude |g_i| + sum_j |H_ij z_j| that bounds the round-off of gr_i (D-ALLOC-5). Returns the variable with the
 * most negative multiplier below -tol_i (never a fixed variable), or n if z is optimal. O(n^2).
 */
static uint8_t qp_most_negative(const dp_qp_t *qp, const dp_real_t *z, const int8_t *ws)
{
    uint8_t i;
    uint8_t j;
    uint8_t worst = qp->n;
    dp_real_t lmin = DP_R(0.0);
    for (i = 0; (i < qp->n) && (i < DP_QP_N_MAX); ++i) {
        dp_real_t gr;
        dp_real_t mag;
        dp_real_t lam;
        if ((ws[i] == 0) || qp_fixed(qp, i)) {
            continue;
        }
        /* gr_i = (H z + g)_i */
        gr = qp->g[i];
        mag = DP_FABS(qp->g[i]);
        for (j = 0; j < qp->n; ++j) {
            gr += qp->H[i][j] * z[j];
            mag += DP_FABS(qp->H[i][j] * z[j]);
        }
        lam = (ws[i] < 0) ? gr : -gr;
        if ((lam < -DP_QP_KKT_REL * mag) && (lam < lmin)) {
            lmin = lam;
            worst = i;
        }
    }
    return worst;
}

/* ---- solver ---------------------------------------------------------------------------------------------------- */

/*
 * Primal active-set method for min 1/2 z^T H z + g^T z, lb <= z <= ub (Nocedal & Wright, Algorithm 16.3, with
 * bounds as the only constraints). Per iteration: reduced minimiser on the free set F with the working set W
 * held at its bounds,  H_FF z*_F = -(g_F + H_FW z_W),  then either a blocked step (ratio test, the blocking
 * bound joins W) or, at the full step, the KKT test (the most negative multiplier leaves W).
 * Each iteration changes F by one variable, so the Cholesky factor of H_FF is factored once at the start and
 * then updated (Gill, Golub, Murray & Saunders 1974): a bound joining W deletes a row (qp_chol_delete, Givens),
 * a bound leaving W appends one (qp_chol_append). The right-hand side is recomputed from z at every iteration
 * (O(|F| |W|)), so round-off in z never accumulates into the step.
 * The iteration count is capped, not bounded a priori (D-ALLOC-7): at the cap the current iterate, which is
 * feasible, is returned with DP_OK and res->converged = 0 (one status rule: z is a valid, feasible output).
 */
dp_status_t dp_qp_solve(const dp_qp_t *qp, uint16_t max_iter, dp_real_t *z, int8_t *ws, dp_qp_result_t *res,
                        dp_qp_work_t *work)
{
    dp_real_t *l;
    dp_real_t *v;
    dp_real_t *p;
    uint8_t *fidx;
    uint8_t *widx;
    uint16_t it = 0;
    uint16_t cap;
    uint8_t n;
    uint8_t nf = 0;
    uint8_t i;

    if ((qp == NULL) || (z == NULL) || (ws == NULL) || (res == NULL) || (work == NULL) || (qp->n == 0u) ||
        (qp->n > DP_QP_N_MAX)) {
        return DP_ERR_INVAL;
    }
    res->iterations = 0u;
    res->converged = 0u;
    res->singular = 0u;
    l = work->L;
    v = work->v;
    p = work->p;
    fidx = work->fidx;
    widx = work->widx;
    n = qp->n;
    cap = (max_iter > DP_QP_ITER_MAX) ? (uint16_t)DP_QP_ITER_MAX : max_iter;
    qp_ws_start(qp, z, ws);
    /* factor of the starting free set: H_FF = L L^T, row by row */
    for (i = 0; i < n; ++i) {
        if (ws[i] == 0) {
            if (qp_chol_append(l, fidx, nf, qp->H[i], i) != 0) {
                res->singular = 1u;
                return DP_OK;
            }
            fidx[nf] = i;
            ++nf;
        }
    }

    while (it < cap) {
        uint8_t nw = 0;
        uint8_t blk;
        uint8_t q;
        int8_t side;
        dp_real_t t;
        unsigned k;
        unsigned j;
        ++it;
        res->iterations = it;
        /* W list, then the reduced system  H_FF z*_F = -(g_F + H_FW z_W)  with the current factor */
        for (i = 0; i < n; ++i) {
            p[i] = DP_R(0.0);
            if (ws[i] != 0) {
                widx[nw] = i;
                ++nw;
            }
        }
        for (k = 0; k < nf; ++k) {
            const dp_real_t *hf = qp->H[fidx[k]];
            dp_real_t r = -qp->g[fidx[k]];
            for (j = 0; j < nw; ++j) {
                r -= hf[widx[j]] * z[widx[j]];
            }
            v[k] = r;
        }
        qp_chol_solve(l, nf, v);
        /* p = z* - z on F, 0 on W */
        for (k = 0; k < nf; ++k) {
            p[fidx[k]] = v[k] - z[fidx[k]];
        }
        blk = qp_ratio(qp, z, p, ws, &t, &side);
        if (blk < n) {
            /* blocked step: z <- z + t p (kept inside the box against round-off), blocking bound joins W */
            q = 0;
            for (k = 0; k < nf; ++k) {
                const uint8_t fi = fidx[k];
                z[fi] = qp_sat(z[fi] + t * p[fi], qp->lb[fi], qp->ub[fi]);
                if (fi == blk) {
                    q = (uint8_t)k;
                }
            }
            z[blk] = (side < 0) ? qp->lb[blk] : qp->ub[blk];
            ws[blk] = side;
            nf = qp_chol_delete(l, fidx, nf, q, p, v); /* p and v are recomputed before their next use */
            continue;
        }
        /* full step: stationary on W */
        for (k = 0; k < nf; ++k) {
            const uint8_t fi = fidx[k];
            z[fi] = qp_sat(v[k], qp->lb[fi], qp->ub[fi]);
        }
        blk = qp_most_negative(qp, z, ws);
        if (blk >= n) {
            res->converged = 1u;
            return DP_OK;
        }
        /* the bound with the most negative multiplier leaves W: its variable is appended to the factor */
        if (qp_chol_append(l, fidx, nf, qp->H[blk], blk) != 0) {
            res->singular = 1u;
            return DP_OK;
        }
        fidx[nf] = blk;
        ++nf;
        ws[blk] = 0;
    }
    return DP_OK; /* cap reached: z feasible, res->converged = 0 */
}

