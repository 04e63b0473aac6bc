/*
 * White-box tests of the QP solver's factor updates (dp_qp.c: qp_chol_append, qp_chol_delete, qp_chol_solve):
 * after any sequence of appended and deleted variables the packed factor L must satisfy L L^T = H_FF of the
 * current free list, checked against the product formed here in double, over random SPD matrices of every size
 * up to DP_QP_N_MAX and deletions at every position. Also: a deletion keeps the diagonal positive, and the
 * row-by-row deletion gives bitwise the factor of the rotation-by-rotation order it replaced (ref_delete).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>

#include "dp_qp.c" /* white-box: static functions of the module under test */

#if DP_REAL_DOUBLE
#define UPD_TOL 1e-11
#else
#define UPD_TOL 2e-4
#endif

static uint32_t rng_state = 12345u;

static double urand(void)
{
    /* xorshift32, uniform in [-1, 1) */
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return (double)rng_state / 2147483648.0 - 1.0;
}

/* H = R R^T + n I (SPD, condition ~ 10), symmetric exactly */
static void rand_spd(dp_real_t h[DP_QP_N_MAX][DP_QP_N_MAX], unsigned n)
{
    double r[DP_QP_N_MAX][DP_QP_N_MAX];
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = 0; j < n; ++j) {
            r[i][j] = urand();
        }
    }
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = 0; j <= i; ++j) {
            double s = (i == j) ? (double)n : 0.0;
            for (unsigned k = 0; k < n; ++k) {
                s += r[i][k] * r[j][k];
            }
            h[i][j] = (dp_real_t)s;
            h[j][i] = (dp_real_t)s;
        }
    }
}

/* max |(L L^T)_ab - H_{f_a f_b}| / max |H_FF|, and every diagonal entry of L positive */
static double factor_error(const dp_real_t *l, const uint8_t *fidx, uint8_t nf,
                           dp_real_t h[DP_QP_N_MAX][DP_QP_N_MAX])
{
    double err = 0.0;
    double hmax = 0.0;
    for (unsigned a = 0; a < nf; ++a) {
        assert_true(l[qp_tri(a) + a] > DP_R(0.0));
        for (unsigned b = 0; b <= a; ++b) {
            double s = 0.0;
            for (unsigned k = 0; k <= b; ++k) {
                s += (double)l[qp_tri(a) + k] * (double)l[qp_tri(b) + k];
            }
            err = fmax(err, fabs(s - (double)h[fidx[a]][fidx[b]]));
            hmax = fmax(hmax, fabs((double)h[fidx[a]][fidx[b]]));
        }
    }
    return (hmax > 0.0) ? err / hmax : err;
}

static void test_append_delete_sequences(void **state)
{
    (void)state;
    dp_real_t h[DP_QP_N_MAX][DP_QP_N_MAX];
    dp_qp_work_t w;
    for (unsigned n = 1; n <= DP_QP_N_MAX; ++n) {
        for (unsigned trial = 0; trial < 20u; ++trial) {
            uint8_t in_f[DP_QP_N_MAX] = {0};
            uint8_t nf = 0;
            rand_spd(h, n);
            memset(&w, 0x7f, sizeof(w));
            /* 4 n random moves: append a variable not in F, or delete a random row */
            for (unsigned mv = 0; mv < 4u * n; ++mv) {
                const int add = (nf == 0u) || ((nf < n) && (urand() > 0.0));
                if (add) {
                    uint8_t k;
                    do {
                        k = (uint8_t)((urand() + 1.0) * 0.5 * (double)n);
                    } while ((k >= n) || in_f[k]);
                    assert_int_equal(qp_chol_append(w.L, w.fidx, nf, h[k], k), 0);
                    w.fidx[nf] = k;
                    ++nf;
                    in_f[k] = 1u;
                } else {
                    uint8_t q = (uint8_t)((urand() + 1.0) * 0.5 * (double)nf);
                    if (q >= nf) {
                        q = (uint8_t)(nf - 1u);
                    }
                    in_f[w.fidx[q]] = 0u;
                    nf = qp_chol_delete(w.L, w.fidx, nf, q, w.p, w.v);
                }
                assert_true(factor_error(w.L, w.fidx, nf, h) < UPD_TOL);
            }
        }
    }
}

/* deleting every position of a full factor, one at a time from a fresh factor: L L^T = H minus that row/col */
static void test_delete_each_position_and_solve(void **state)
{
    (void)state;
    dp_real_t h[DP_QP_N_MAX][DP_QP_N_MAX];
    dp_qp_work_t w;
    const uint8_t n = 8u;
    rand_spd(h, n);
    for (uint8_t q = 0; q < n; ++q) {
        double x[DP_QP_N_MAX];
        uint8_t nf = 0;
        for (uint8_t k = 0; k < n; ++k) {
            assert_int_equal(qp_chol_append(w.L, w.fidx, nf, h[k], k), 0);
            w.fidx[nf] = k;
            ++nf;
        }
        nf = qp_chol_delete(w.L, w.fidx, nf, q, w.p, w.v);
        assert_int_equal(nf, n - 1u);
        for (uint8_t a = 0; a < nf; ++a) {
            assert_int_equal(w.fidx[a], (a < q) ? a : a + 1u);
        }
        assert_true(factor_error(w.L, w.fidx, nf, h) < UPD_TOL);
        /* the updated factor solves H_FF x = b for b = H_FF x_ref */
        for (uint8_t a = 0; a < nf; ++a) {
            x[a] = urand();
        }
        for (uint8_t a = 0; a < nf; ++a) {
            double s = 0.0;
            for (uint8_t b = 0; b < nf; ++b) {
                s += (double)h[w.fidx[a]][w.fidx[b]] * x[b];
            }
            w.v[a] = (dp_real_t)s;
        }
        qp_chol_solve(w.L, nf, w.v);
        for (uint8_t a = 0; a < nf; ++a) {
            assert_true(fabs((double)w.v[a] - x[a]) < 10.0 * UPD_TOL);
        }
    }
}

/*
 * The deletion as first written: all rows through rotation k, then rotation k + 1, ..., in place, then the rows
 * packed down one place. qp_chol_delete must give the same bits (the solver's results did not change with it).
 */
static uint8_t ref_delete(dp_real_t *l, uint8_t *fidx, uint8_t nf, uint8_t q)
{
    const unsigned m = (unsigned)nf - 1u;
    for (unsigned k = q; k < m; ++k) {
        dp_real_t *rk = &l[qp_tri(k + 1u)];
        const dp_real_t a = rk[k];
        const dp_real_t b = rk[k + 1u];
        const dp_real_t r = DP_SQRT(a * a + b * b);
        const dp_real_t c = a / r;
        const dp_real_t s = b / r;
        rk[k] = r;
        for (unsigned i = k + 1u; i < m; ++i) {
            dp_real_t *ri = &l[qp_tri(i + 1u)];
            const dp_real_t x = ri[k];
            const dp_real_t y = ri[k + 1u];
            ri[k] = c * x + s * y;
            ri[k + 1u] = c * y - s * x;
        }
    }
    for (unsigned i = q; i < m; ++i) {
        for (unsigned k = 0; k <= i; ++k) {
            l[qp_tri(i) + k] = l[qp_tri(i + 1u) + k];
        }
        fidx[i] = fidx[i + 1u];
    }
    return (uint8_t)m;
}

static void test_delete_bitwise_as_rotation_order(void **state)
{
    (void)state;
    dp_real_t h[DP_QP_N_MAX][DP_QP_N_MAX];
    dp_qp_work_t w;
    dp_qp_work_t r;
    unsigned cases = 0;
    for (unsigned n = 1; n <= DP_QP_N_MAX; ++n) {
        for (unsigned trial = 0; trial < 10u; ++trial) {
            uint8_t nf = 0;
            rand_spd(h, n);
            for (uint8_t k = 0; k < n; ++k) {
                assert_int_equal(qp_chol_append(w.L, w.fidx, nf, h[k], k), 0);
                w.fidx[nf] = k;
                ++nf;
            }
            /* delete down to one row at random positions, the reference on a copy of every intermediate factor */
            while (nf > 1u) {
                uint8_t q = (uint8_t)((urand() + 1.0) * 0.5 * (double)nf);
                uint8_t nr;
                if (q >= nf) {
                    q = (uint8_t)(nf - 1u);
                }
                memcpy(&r, &w, sizeof(r));
                nr = ref_delete(r.L, r.fidx, nf, q);
                nf = qp_chol_delete(w.L, w.fidx, nf, q, w.p, w.v);
                assert_int_equal(nf, nr);
                assert_memory_equal(w.L, r.L, (size_t)qp_tri(nf) * sizeof(dp_real_t));
                assert_memory_equal(w.fidx, r.fidx, nf);
                ++cases;
            }
        }
    }
    assert_true(cases > 1000u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_append_delete_sequences),
        cmocka_unit_test(test_delete_each_position_and_solve),
        cmocka_unit_test(test_delete_bitwise_as_rotation_order),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
