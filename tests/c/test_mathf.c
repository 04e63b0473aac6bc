/**
 * @file test_mathf.c
 * @brief Accuracy and special values of dp_mathf.c (holdfast's own float32 sin, cos, atan, atan2, pow, exp, log)
 *        against the C library's double-precision functions as the independent reference.
 *
 * The reference is glibc's double sin, cos, atan, atan2, pow, exp, log of the float input, exact to well below a
 * float32 ulp (2^-29 relative at worst), so the error measured is the float function's own. Error unit: the ulp of
 * float32 at the reference value (2^-149 below FLT_MIN). Each sweep reports its largest error (printed) and must
 * stay within MAX_ULP_*: dense sweeps over the controller's ranges (angles |x| <= 1e4 rad, pow with the law's
 * exponents r and r - 1 over every float magnitude), random magnitudes over the whole float range, the floats
 * closest to multiples of pi/2 (the reduction's hardest cases, among them 16367173 2^72, the worst of all floats),
 * both sides of every breakpoint, and C99 Annex F's special values bit for bit (signed zeros, infinities, NaN).
 *
 * dp_mathf.c is float-only and built into every variant of the core library, so this runs in all four (float,
 * double, ASan+UBSan): the double build does not call it, but it is the same code.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "dp_mathf.h"

/* the bounds each sweep must meet (measured maxima are printed; docs/pil.md lists them) */
#define MAX_ULP_SIN 1.6
#define MAX_ULP_ATAN 1.0
#define MAX_ULP_ATAN2 1.5
#define MAX_ULP_POW 1.2
/* |y log2 x| near the float range with |y| up to 250: log2 x carries about 2^-29 relative, times |y| */
#define MAX_ULP_POW_BIG_Y 4.0
#define MAX_ULP_EXP 1.0
#define MAX_ULP_LOG 0.75

static uint32_t bits_of(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static float float_of(uint32_t u)
{
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* deterministic 32-bit generator (xorshift32) */
static uint32_t rng_state = 0x2545f491u;

static uint32_t rng(void)
{
    uint32_t x = rng_state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    rng_state = x;
    return x;
}

/* uniform in [0, 1) */
static double rng_unit(void)
{
    return (double)rng() / 4294967296.0;
}

/* a float of random mantissa and sign with 2^lo <= |x| < 2^hi (log-uniform) */
static float rng_logu(int lo, int hi)
{
    const double e = lo + (hi - lo) * rng_unit();
    float x = (float)exp2(e);
    return (rng() & 1u) ? -x : x;
}

/* error of got against ref in float32 ulps of ref; NaN/Inf must match exactly (0 or HUGE_VAL) */
static double ulp_err(float got, double ref)
{
    int e;
    if (isnan(ref)) {
        return isnan(got) ? 0.0 : HUGE_VAL;
    }
    if (isinf((float)ref)) {
        /* the reference overflows float: Inf, or FLT_MAX as 1 ulp */
        if ((double)got == (double)(float)ref) {
            return 0.0;
        }
        return (fabs((double)got) == (double)FLT_MAX && signbit(got) == signbit(ref)) ? 1.0 : HUGE_VAL;
    }
    if (isnan(got) || isinf(got)) {
        return HUGE_VAL;
    }
    if (ref == 0.0) {
        return fabs((double)got) / ldexp(1.0, -149);
    }
    e = ilogb(ref);
    if (e < -126) {
        e = -126;
    }
    return fabs((double)got - ref) / ldexp(1.0, e - 23);
}

typedef struct {
    const char *name;
    double max;
    float at_x;
    float at_y;
    long n;
} acc_t;

static void acc_add(acc_t *a, float got, double ref, float x, float y)
{
    const double err = ulp_err(got, ref);
    a->n++;
    if (err > a->max || isnan(err)) {
        a->max = err;
        a->at_x = x;
        a->at_y = y;
    }
}

static void acc_check(const acc_t *a, double bound)
{
    print_message("%-34s %9ld points, max %.3f ulp (at x = %.9g, y = %.9g)\n", a->name, a->n, a->max,
                  (double)a->at_x, (double)a->at_y);
    assert_true(a->max <= bound);
}

static void check_bits(float got, float want)
{
    if (bits_of(got) != bits_of(want)) {
        print_message("got 0x%08x (%.9g), want 0x%08x (%.9g)\n", (unsigned)bits_of(got), (double)got,
                      (unsigned)bits_of(want), (double)want);
    }
    assert_int_equal(bits_of(got), bits_of(want));
}

#define NAN_CANON 0x7fc00000u

static float inf_f(void)
{
    return float_of(0x7f800000u);
}

/* ---- sin, cos ------------------------------------------------------------------------------------------------ */

static void sincos_point(acc_t *s, acc_t *c, float x)
{
    acc_add(s, dp_sinf(x), sin((double)x), x, 0.0f);
    acc_add(c, dp_cosf(x), cos((double)x), x, 0.0f);
}

static void test_sincos_controller_range(void **state)
{
    acc_t s = {"sin |x| <= 1e4 (dense)", 0.0, 0.0f, 0.0f, 0};
    acc_t c = {"cos |x| <= 1e4 (dense)", 0.0, 0.0f, 0.0f, 0};
    const long n = 400000;
    long i;
    (void)state;
    for (i = -n; i <= n; i++) {
        sincos_point(&s, &c, (float)(1.0e4 * (double)i / (double)n));
    }
    /* every float in [-4, 4] near the kernel's boundary pi/4 and the small-argument switch 2^-12 */
    for (i = -2000; i <= 2000; i++) {
        sincos_point(&s, &c, float_of((uint32_t)(0x3f490fdb + i)));
        sincos_point(&s, &c, float_of((uint32_t)(0x39800000 + i)));
    }
    acc_check(&s, MAX_ULP_SIN);
    acc_check(&c, MAX_ULP_SIN);
}

static void test_sincos_hard_and_huge(void **state)
{
    acc_t s = {"sin near k pi/2, all magnitudes", 0.0, 0.0f, 0.0f, 0};
    acc_t c = {"cos near k pi/2, all magnitudes", 0.0, 0.0f, 0.0f, 0};
    /* the three floats closest to a multiple of pi/2 (continued fractions of 2^k 2/pi) */
    const uint32_t worst[] = {0x6f79be45u, 0x50a3e87fu, 0x437ce5f1u, 0x6ff9be45u, 0x5123e87fu};
    long k;
    int j;
    size_t w;
    (void)state;
    for (k = 1; k <= 100000; k++) {
        const float x0 = (float)((double)k * 1.57079632679489661923);
        sincos_point(&s, &c, x0);
        sincos_point(&s, &c, nextafterf(x0, 0.0f));
        sincos_point(&s, &c, nextafterf(x0, 1e30f));
    }
    for (w = 0; w < sizeof worst / sizeof worst[0]; w++) {
        for (j = -3; j <= 3; j++) {
            sincos_point(&s, &c, float_of(worst[w] + (uint32_t)j));
            sincos_point(&s, &c, -float_of(worst[w] + (uint32_t)j));
        }
    }
    for (k = 0; k < 300000; k++) {
        sincos_point(&s, &c, rng_logu(-20, 128));
    }
    sincos_point(&s, &c, FLT_MAX);
    sincos_point(&s, &c, -FLT_MAX);
    acc_check(&s, MAX_ULP_SIN);
    acc_check(&c, MAX_ULP_SIN);
}

static void test_sincos_special(void **state)
{
    (void)state;
    check_bits(dp_sinf(0.0f), 0.0f);
    check_bits(dp_sinf(-0.0f), -0.0f);
    check_bits(dp_cosf(-0.0f), 1.0f);
    check_bits(dp_sinf(float_of(1u)), float_of(1u)); /* smallest subnormal */
    check_bits(dp_sinf(inf_f()), float_of(NAN_CANON));
    check_bits(dp_sinf(-inf_f()), float_of(NAN_CANON));
    check_bits(dp_cosf(inf_f()), float_of(NAN_CANON));
    /* a NaN keeps its sign and payload, made quiet */
    check_bits(dp_sinf(float_of(0x7f800123u)), float_of(0x7fc00123u));
    check_bits(dp_cosf(float_of(0xffc00042u)), float_of(0xffc00042u));
    /* symmetry, exactly */
    check_bits(dp_sinf(-2.5f), -dp_sinf(2.5f));
    check_bits(dp_cosf(-1234.5f), dp_cosf(1234.5f));
}

/* ---- atan, atan2 --------------------------------------------------------------------------------------------- */

static void test_atan_sweeps(void **state)
{
    acc_t a = {"atan", 0.0, 0.0f, 0.0f, 0};
    const uint32_t brk[] = {0x3ee00000u, 0x3f300000u, 0x3f980000u, 0x401c0000u, 0x4c800000u, 0x39800000u};
    const long n = 400000;
    long i;
    size_t b;
    (void)state;
    for (i = -n; i <= n; i++) {
        const float x = (float)(50.0 * (double)i / (double)n);
        acc_add(&a, dp_atanf(x), atan((double)x), x, 0.0f);
    }
    for (b = 0; b < sizeof brk / sizeof brk[0]; b++) {
        for (i = -3000; i <= 3000; i++) {
            const float x = float_of(brk[b] + (uint32_t)i);
            acc_add(&a, dp_atanf(x), atan((double)x), x, 0.0f);
        }
    }
    for (i = 0; i < 300000; i++) {
        const float x = rng_logu(-140, 128);
        acc_add(&a, dp_atanf(x), atan((double)x), x, 0.0f);
    }
    acc_check(&a, MAX_ULP_ATAN);
    check_bits(dp_atanf(0.0f), 0.0f);
    check_bits(dp_atanf(-0.0f), -0.0f);
    check_bits(dp_atanf(inf_f()), (float)(3.14159265358979323846 / 2.0));
    check_bits(dp_atanf(-inf_f()), -(float)(3.14159265358979323846 / 2.0));
    check_bits(dp_atanf(float_of(0xff800001u)), float_of(0xffc00001u));
    check_bits(dp_atanf(-7.5f), -dp_atanf(7.5f));
}

static void test_atan2_sweeps(void **state)
{
    acc_t a = {"atan2 (all quadrants, magnitudes)", 0.0, 0.0f, 0.0f, 0};
    acc_t d = {"atan2 (controller: |x|,|y| <= 1e3)", 0.0, 0.0f, 0.0f, 0};
    long i;
    (void)state;
    for (i = 0; i < 400000; i++) {
        const float y = rng_logu(-100, 100);
        const float x = rng_logu(-100, 100);
        acc_add(&a, dp_atan2f(y, x), atan2((double)y, (double)x), y, x);
    }
    /* near the axes and the diagonals: |y| / |x| = 1 +- a few ulp, and 2^+-26 */
    for (i = 0; i < 100000; i++) {
        const float x = rng_logu(-20, 20);
        const int sh = (int)(rng() % 7u) - 3;
        const float y = ldexpf(x * (1.0f + (float)((int)(rng() % 9u) - 4) * FLT_EPSILON), (i & 1) ? 0 : 26 * sh / 3);
        acc_add(&a, dp_atan2f(y, x), atan2((double)y, (double)x), y, x);
        acc_add(&a, dp_atan2f(-y, -x), atan2((double)-y, (double)-x), -y, -x);
    }
    for (i = 0; i < 400000; i++) {
        const float y = (float)(2000.0 * rng_unit() - 1000.0);
        const float x = (float)(2000.0 * rng_unit() - 1000.0);
        acc_add(&d, dp_atan2f(y, x), atan2((double)y, (double)x), y, x);
    }
    acc_check(&a, MAX_ULP_ATAN2);
    acc_check(&d, MAX_ULP_ATAN2);
}

static void test_atan2_special(void **state)
{
    const float pi = (float)3.14159265358979323846;
    const float pi2 = (float)(3.14159265358979323846 / 2.0);
    const float pi4 = (float)(3.14159265358979323846 / 4.0);
    const float pi34 = (float)(3.0 * 3.14159265358979323846 / 4.0);
    const float inf = inf_f();
    (void)state;
    /* C99 F.9.1.4 */
    check_bits(dp_atan2f(0.0f, 0.0f), 0.0f);
    check_bits(dp_atan2f(-0.0f, 0.0f), -0.0f);
    check_bits(dp_atan2f(0.0f, -0.0f), pi);
    check_bits(dp_atan2f(-0.0f, -0.0f), -pi);
    check_bits(dp_atan2f(0.0f, -3.0f), pi);
    check_bits(dp_atan2f(-0.0f, -3.0f), -pi);
    check_bits(dp_atan2f(0.0f, 3.0f), 0.0f);
    check_bits(dp_atan2f(-0.0f, 3.0f), -0.0f);
    check_bits(dp_atan2f(-2.0f, 0.0f), -pi2);
    check_bits(dp_atan2f(-2.0f, -0.0f), -pi2);
    check_bits(dp_atan2f(2.0f, 0.0f), pi2);
    check_bits(dp_atan2f(2.0f, -0.0f), pi2);
    check_bits(dp_atan2f(2.0f, -inf), pi);
    check_bits(dp_atan2f(-2.0f, -inf), -pi);
    check_bits(dp_atan2f(2.0f, inf), 0.0f);
    check_bits(dp_atan2f(-2.0f, inf), -0.0f);
    check_bits(dp_atan2f(inf, 5.0f), pi2);
    check_bits(dp_atan2f(-inf, -5.0f), -pi2);
    check_bits(dp_atan2f(inf, -inf), pi34);
    check_bits(dp_atan2f(-inf, -inf), -pi34);
    check_bits(dp_atan2f(inf, inf), pi4);
    check_bits(dp_atan2f(-inf, inf), -pi4);
    check_bits(dp_atan2f(float_of(0x7fc00005u), 1.0f), float_of(0x7fc00005u));
    check_bits(dp_atan2f(1.0f, float_of(0x7f800007u)), float_of(0x7fc00007u));
    /* one each side of -pi: the quadrant move keeps the result in [-pi, pi] */
    check_bits(dp_atan2f(-1e-30f, -1.0f), -pi);
    check_bits(dp_atan2f(1e-30f, -1.0f), pi);
}

/* ---- pow ----------------------------------------------------------------------------------------------------- */

static void pow_point(acc_t *a, float x, float y)
{
    acc_add(a, dp_powf(x, y), pow((double)x, (double)y), x, y);
}

static void test_pow_law(void **state)
{
    acc_t a = {"pow |x|^r, r in (0, 1], all |x|", 0.0, 0.0f, 0.0f, 0};
    acc_t s = {"pow |x|^(r-1) (slope), all |x|", 0.0, 0.0f, 0.0f, 0};
    const float law_r[] = {0.5f, 0.6f, 2.0f / 3.0f, 0.7f, 0.75f, 0.8f, 0.9f, 0.95f, 0.99f};
    size_t j;
    long i;
    (void)state;
    /* the configured exponents of sgn^r (law, observer) and their slopes r - 1, over every float magnitude */
    for (j = 0; j < sizeof law_r / sizeof law_r[0]; j++) {
        for (i = 0; i < 40000; i++) {
            const float x = fabsf(rng_logu(-149, 128));
            pow_point(&a, x, law_r[j]);
            pow_point(&s, x, law_r[j] - 1.0f);
        }
    }
    /* any r in (0, 1] over the controller's signal range */
    for (i = 0; i < 300000; i++) {
        const float x = fabsf(rng_logu(-30, 20));
        const float r = (float)(0.02 + 0.98 * rng_unit());
        pow_point(&a, x, r);
        pow_point(&s, x, r - 1.0f);
    }
    /* x within a few thousand ulp of 1 */
    for (i = -5000; i <= 5000; i++) {
        pow_point(&a, float_of((uint32_t)(0x3f800000 + i)), 0.7f);
    }
    /* e^t as the estimator's init forms it: pow(e, -dt / T) */
    for (i = 1; i <= 20000; i++) {
        pow_point(&a, 2.71828182845904523536f, -(float)i * 1e-4f);
    }
    acc_check(&a, MAX_ULP_POW);
    acc_check(&s, MAX_ULP_POW);
}

static void test_pow_general(void **state)
{
    acc_t a = {"pow x in [1e-3, 1e3], |y| <= 10", 0.0, 0.0f, 0.0f, 0};
    acc_t b = {"pow near overflow/underflow", 0.0, 0.0f, 0.0f, 0};
    acc_t c = {"pow x < 0, integer y", 0.0, 0.0f, 0.0f, 0};
    long i;
    (void)state;
    for (i = 0; i < 300000; i++) {
        const float x = fabsf(rng_logu(-10, 10));
        const float y = (float)(20.0 * rng_unit() - 10.0);
        pow_point(&a, x, y);
    }
    /* y log2 x close to 128 and to -149 */
    for (i = 0; i < 100000; i++) {
        const float x = fabsf(rng_logu(-60, 60));
        const double l2 = log2((double)x);
        const double target = (i & 1) ? 127.0 + 2.0 * rng_unit() : -151.0 + 4.0 * rng_unit();
        const float y = (float)(target / l2);
        if (fabs(l2) > 0.5) {
            pow_point(&b, x, y);
        }
    }
    for (i = 0; i < 100000; i++) {
        const float x = -fabsf(rng_logu(-4, 4));
        const float y = (float)((int)(rng() % 41u) - 20);
        pow_point(&c, x, y);
    }
    acc_check(&a, MAX_ULP_POW);
    acc_check(&b, MAX_ULP_POW_BIG_Y);
    acc_check(&c, MAX_ULP_POW);
}

static void test_pow_special(void **state)
{
    const float inf = inf_f();
    const float qnan = float_of(0x7fc00011u);
    (void)state;
    /* C99 F.9.4.4 */
    check_bits(dp_powf(qnan, 0.0f), 1.0f);
    check_bits(dp_powf(qnan, -0.0f), 1.0f);
    check_bits(dp_powf(1.0f, qnan), 1.0f);
    check_bits(dp_powf(1.0f, inf), 1.0f);
    check_bits(dp_powf(qnan, 2.0f), qnan);
    check_bits(dp_powf(2.0f, qnan), qnan);
    check_bits(dp_powf(0.0f, -3.0f), inf);
    check_bits(dp_powf(-0.0f, -3.0f), -inf);
    check_bits(dp_powf(-0.0f, -2.0f), inf);
    check_bits(dp_powf(-0.0f, -0.5f), inf);
    check_bits(dp_powf(0.0f, 3.0f), 0.0f);
    check_bits(dp_powf(-0.0f, 3.0f), -0.0f);
    check_bits(dp_powf(-0.0f, 0.5f), 0.0f);
    check_bits(dp_powf(-0.0f, 4.0f), 0.0f);
    check_bits(dp_powf(-1.0f, inf), 1.0f);
    check_bits(dp_powf(-1.0f, -inf), 1.0f);
    check_bits(dp_powf(0.5f, -inf), inf);
    check_bits(dp_powf(2.0f, -inf), 0.0f);
    check_bits(dp_powf(0.5f, inf), 0.0f);
    check_bits(dp_powf(-2.0f, inf), inf);
    check_bits(dp_powf(-inf, -3.0f), -0.0f);
    check_bits(dp_powf(-inf, -2.0f), 0.0f);
    check_bits(dp_powf(-inf, 3.0f), -inf);
    check_bits(dp_powf(-inf, 2.5f), inf);
    check_bits(dp_powf(inf, -0.5f), 0.0f);
    check_bits(dp_powf(inf, 0.5f), inf);
    check_bits(dp_powf(-2.0f, 0.5f), float_of(NAN_CANON));
    check_bits(dp_powf(-2.0f, 3.0f), -8.0f);
    check_bits(dp_powf(-2.0f, -2.0f), 0.25f);
    check_bits(dp_powf(-1.0f, 1e20f), 1.0f);
    check_bits(dp_powf(-3.0f, 16777215.0f), -inf);
    check_bits(dp_powf(1.5f, 1e10f), inf);
    check_bits(dp_powf(1.5f, -1e10f), 0.0f);
    check_bits(dp_powf(2.0f, 128.0f), inf);
    check_bits(dp_powf(2.0f, 127.0f), ldexpf(1.0f, 127));
    check_bits(dp_powf(2.0f, -149.0f), float_of(1u));
    check_bits(dp_powf(2.0f, -150.5f), 0.0f);
    check_bits(dp_powf(float_of(1u), 0.5f), (float)sqrt(ldexp(1.0, -149)));
    check_bits(dp_powf(float_of(1u), -0.5f), (float)(1.0 / sqrt(ldexp(1.0, -149))));
    check_bits(dp_powf(4.0f, 0.5f), 2.0f);
    check_bits(dp_powf(9.0f, 1.5f), 27.0f);
}

/* ---- exp, log ------------------------------------------------------------------------------------------------ */

static void test_exp(void **state)
{
    acc_t a = {"exp [-104, 89]", 0.0, 0.0f, 0.0f, 0};
    const long n = 600000;
    long i;
    (void)state;
    for (i = 0; i <= n; i++) {
        const float x = (float)(-104.0 + 193.0 * (double)i / (double)n);
        acc_add(&a, dp_expf(x), exp((double)x), x, 0.0f);
    }
    for (i = 0; i < 100000; i++) {
        const float x = rng_logu(-140, 7);
        acc_add(&a, dp_expf(x), exp((double)x), x, 0.0f);
    }
    for (i = -200; i <= 200; i++) {
        const float hi = float_of((uint32_t)(0x42b17218 + i)); /* ln FLT_MAX */
        const float lo = float_of((uint32_t)(0xc2cff1b5 + i)); /* ln 2^-150 */
        acc_add(&a, dp_expf(hi), exp((double)hi), hi, 0.0f);
        acc_add(&a, dp_expf(lo), exp((double)lo), lo, 0.0f);
    }
    acc_check(&a, MAX_ULP_EXP);
    check_bits(dp_expf(0.0f), 1.0f);
    check_bits(dp_expf(-0.0f), 1.0f);
    check_bits(dp_expf(inf_f()), inf_f());
    check_bits(dp_expf(-inf_f()), 0.0f);
    check_bits(dp_expf(89.0f), inf_f());
    check_bits(dp_expf(-105.0f), 0.0f);
    check_bits(dp_expf(float_of(0x7fa00000u)), float_of(0x7fe00000u));
}

static void test_log(void **state)
{
    acc_t a = {"log (0, FLT_MAX]", 0.0, 0.0f, 0.0f, 0};
    long i;
    (void)state;
    for (i = 0; i < 300000; i++) {
        const float x = fabsf(rng_logu(-149, 128));
        acc_add(&a, dp_logf(x), log((double)x), x, 0.0f);
    }
    for (i = -100000; i <= 100000; i++) {
        const float x = float_of((uint32_t)(0x3f800000 + 10 * i));
        acc_add(&a, dp_logf(x), log((double)x), x, 0.0f);
    }
    acc_check(&a, MAX_ULP_LOG);
    check_bits(dp_logf(1.0f), 0.0f);
    check_bits(dp_logf(0.0f), -inf_f());
    check_bits(dp_logf(-0.0f), -inf_f());
    check_bits(dp_logf(-1.0f), float_of(NAN_CANON));
    check_bits(dp_logf(-inf_f()), float_of(NAN_CANON));
    check_bits(dp_logf(inf_f()), inf_f());
    check_bits(dp_logf(float_of(0xffc00003u)), float_of(0xffc00003u));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sincos_controller_range),
        cmocka_unit_test(test_sincos_hard_and_huge),
        cmocka_unit_test(test_sincos_special),
        cmocka_unit_test(test_atan_sweeps),
        cmocka_unit_test(test_atan2_sweeps),
        cmocka_unit_test(test_atan2_special),
        cmocka_unit_test(test_pow_law),
        cmocka_unit_test(test_pow_general),
        cmocka_unit_test(test_pow_special),
        cmocka_unit_test(test_exp),
        cmocka_unit_test(test_log),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
