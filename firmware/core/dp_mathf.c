/**
 * @file dp_mathf.c
 * @brief Deterministic single-precision sin, cos, atan, atan2, pow, exp and log (see dp_mathf.h for the contract).
 *
 * Every operation below is a float32 +, -, *, / or an integer operation, written in the order it is evaluated:
 * nothing here may be compiled with -ffast-math or with floating-point contraction (the core builds with
 * -std=c99, which turns contraction off in GCC; tools/wcet/symcheck.py finds any fused multiply-add in the Cortex-M
 * objects). Float pairs (hi + lo) carry extra precision where a result needs it: Dekker's exact product and
 * Knuth's and Dekker's exact sums, which are exact for round-to-nearest binary arithmetic without a fused
 * multiply-add. The structure of the reductions follows FDLIBM (atan's breakpoints, cos's 1 - z/2 correction);
 * the polynomials are this project's own minimax fits (tools/codegen/mathf_coeffs.py).
 */
#include "dp_mathf.h"

#include <stdint.h>
#include <string.h>

#if defined(__FAST_MATH__)
#error "dp_mathf.c relies on IEEE 754 evaluation order: do not build it with -ffast-math"
#endif

/* ---- bits ---------------------------------------------------------------------------------------------------- */

static uint32_t mf_bits(float x)
{
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static float mf_float(uint32_t u)
{
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

#define MF_ABS_MASK 0x7fffffffu
#define MF_SIGN_BIT 0x80000000u
#define MF_INF_BITS 0x7f800000u
#define MF_QUIET_BIT 0x00400000u
/** the one NaN an invalid operation returns, on every target (x86 would make 0xffc00000, Arm 0x7fc00000) */
#define MF_NAN_BITS 0x7fc00000u

/* a NaN input, made quiet, payload kept: the same bits on every target (hardware NaN propagation differs) */
static float mf_quiet(uint32_t bits)
{
    return mf_float(bits | MF_QUIET_BIT);
}

static float mf_nan(void)
{
    return mf_float(MF_NAN_BITS);
}

/* 2^n for n in [-126, 127], exactly */
static float mf_pow2i(int32_t n)
{
    return mf_float((uint32_t)(n + 127) << 23);
}

/* p 2^n for p in [0.5, 2] and n in [-152, 129], rounded once (overflow gives Inf, underflow 0 or a subnormal) */
static float mf_scale(float p, int32_t n)
{
    if (n > 127) {
        return (p * mf_pow2i(127)) * mf_pow2i(n - 127);
    }
    if (n < -126) {
        /* p 2^(n + 64) is a normal number, exactly; the second product rounds once */
        return (p * mf_pow2i(n + 64)) * mf_pow2i(-64);
    }
    return p * mf_pow2i(n);
}

/* count of leading zero bits of v != 0, by halving (5 fixed steps) */
static uint32_t mf_clz32(uint32_t v)
{
    uint32_t n = 0u;
    if ((v & 0xffff0000u) == 0u) {
        n += 16u;
        v <<= 16;
    }
    if ((v & 0xff000000u) == 0u) {
        n += 8u;
        v <<= 8;
    }
    if ((v & 0xf0000000u) == 0u) {
        n += 4u;
        v <<= 4;
    }
    if ((v & 0xc0000000u) == 0u) {
        n += 2u;
        v <<= 2;
    }
    if ((v & 0x80000000u) == 0u) {
        n += 1u;
    }
    return n;
}

/* nearest integer of |v| < 2^22 as a float, ties to even: adding and removing 1.5 2^23 rounds at the unit */
#define MF_ROUND_MAGIC 0x1.8p23f

static float mf_round(float v)
{
    return (v + MF_ROUND_MAGIC) - MF_ROUND_MAGIC;
}

/* ---- float pairs --------------------------------------------------------------------------------------------- */

/* Veltkamp's split: a = hi + lo, hi with 12 significant bits, lo with the other 12 (|a| < 2^115) */
static void mf_split(float a, float *hi, float *lo)
{
    const float c = 4097.0f * a; /* 2^12 + 1 */
    const float h = c - (c - a);
    *hi = h;
    *lo = a - h;
}

/* Dekker's exact product: a b = p + e exactly (no overflow, no underflow) */
static void mf_two_prod(float a, float b, float *p, float *e)
{
    float ah;
    float al;
    float bh;
    float bl;
    *p = a * b;
    mf_split(a, &ah, &al);
    mf_split(b, &bh, &bl);
    *e = (((ah * bh - *p) + ah * bl) + al * bh) + al * bl;
}

/* Knuth's exact sum: a + b = s + e exactly */
static void mf_two_sum(float a, float b, float *s, float *e)
{
    const float t = a + b;
    const float bb = t - a;
    *e = (a - (t - bb)) + (b - bb);
    *s = t;
}

/* Dekker's exact sum for |a| >= |b| (or a == 0) */
static void mf_fast_two_sum(float a, float b, float *s, float *e)
{
    const float t = a + b;
    *e = b - (t - a);
    *s = t;
}

/* ---- sin, cos ------------------------------------------------------------------------------------------------ */

/*
 * 2/pi = 0.A2F9836E 4E441529 ... (hex), preceded by one zero word: bit b of the table (b = 0 the top bit of
 * word 0) is bit b - 31 of 2/pi's fraction. 224 bits of 2/pi: the reduction of the largest float reads 96 bits
 * from bit 134 on, plus the next word for the shift.
 */
static const uint32_t mf_two_over_pi[8] = {
    0x00000000u, 0xA2F9836Eu, 0x4E441529u, 0xFC2757D1u, 0xF534DDC0u, 0xDB629599u, 0x3C439041u, 0xFE5163ABu,
};

/* pi/2 2^31, rounded (error 0.13 units, 2^-34.6 relative) */
#define MF_PIO2_Q31 0xC90FDAA2u

/* 32 bits of the table from bit b (b + 63 < 256) */
static uint32_t mf_tpi_word(uint32_t b)
{
    const uint32_t q = b >> 5;
    const uint32_t sh = b & 31u;
    const uint64_t two = ((uint64_t)mf_two_over_pi[q] << 32) | (uint64_t)mf_two_over_pi[q + 1u];
    return (uint32_t)(two >> (32u - sh));
}

/*
 * Payne-Hanek reduction of |x| = m 2^(e-150) >= pi/4 (finite; ix = its bits): returns n mod 4 and r (|r| <= pi/4)
 * with |x| = n pi/2 + r. y = |x| 2/pi mod 4 is m times a 96-bit window of 2/pi, mod 2^96 (the window's bits above
 * it give multiples of 4, those below it change y by less than 2^-70): the top 2 bits of the product are n, the
 * other 94 the fraction f. Rounded to the nearest quadrant (f >= 1/2: n + 1, f - 1), |f| normalised to 32 bits,
 * r = f pi/2 as one 32 x 32 -> 64 bit product, converted to float once. Over every float, |f| >= 2^-29.9 (continued
 * fractions of 2^k 2/pi; worst exponent e = 222), so the 94 bits leave more than 60 exact ones: r is within
 * 0.51 ulp of the exact remainder.
 */
static uint32_t mf_rem_pio2(uint32_t ix, float *r)
{
    const uint32_t e = ix >> 23;                      /* 126 .. 254 */
    const uint32_t m = (ix & 0x007fffffu) | 0x00800000u;
    const uint32_t b0 = e - 120u;                     /* table bit of 2/pi's bit e - 151 */
    const uint32_t w2 = mf_tpi_word(b0);
    const uint32_t w1 = mf_tpi_word(b0 + 32u);
    const uint32_t w0 = mf_tpi_word(b0 + 64u);
    const uint64_t p0 = (uint64_t)m * w0;
    const uint64_t p1 = (uint64_t)m * w1;
    const uint64_t t = (p0 >> 32) + (uint64_t)(uint32_t)p1;
    const uint32_t v2 = m * w2 + (uint32_t)(p1 >> 32) + (uint32_t)(t >> 32); /* mod 2^32 */
    const uint32_t v1 = (uint32_t)t;
    const uint32_t v0 = (uint32_t)p0;
    uint32_t n = v2 >> 30;
    /* the fraction f as a 96-bit two's complement value h:l in units of 2^-96 */
    uint64_t h = ((uint64_t)((v2 << 2) | (v1 >> 30)) << 32) | (uint64_t)((v1 << 2) | (v0 >> 30));
    uint32_t l = v0 << 2;
    uint32_t neg = 0u;
    uint32_t lz;
    uint32_t mant;
    uint64_t q;
    uint32_t qh;
    float a;

    if ((h >> 63) != 0u) {
        /* f >= 1/2: the nearest quadrant is the next one, r = (f - 1) pi/2 */
        n += 1u;
        neg = 1u;
        l = ~l + 1u;
        h = ~h + ((l == 0u) ? 1u : 0u);
    }
    if (h == 0u) {
        /* |f| < 2^-64: cannot happen for a float (|f| >= 2^-29.9, above); kept total */
        *r = 0.0f;
        return n & 3u;
    }
    lz = ((h >> 32) != 0u) ? mf_clz32((uint32_t)(h >> 32)) : 32u + mf_clz32((uint32_t)h);
    /* top 32 bits of |f| (|f| >= 2^-29.9 keeps lz <= 30, so h alone has them) */
    mant = (uint32_t)((h << lz) >> 32);
    q = (uint64_t)mant * MF_PIO2_Q31;                 /* in [2^62, 2^64) */
    qh = (uint32_t)(q >> 32);
    /* r = qh 2^32 2^-31 2^(-32 - lz) = qh 2^(-31 - lz) */
    a = (float)qh * mf_pow2i(-31 - (int32_t)lz);
    *r = neg ? -a : a;
    return n & 3u;
}

/* minimax coefficients (tools/codegen/mathf_coeffs.py): sin r = r + r^3 (S0 + S1 z + S2 z^2), |r| <= pi/4,
 * approximation error 0.033 ulp */
#define MF_S0 (-0x1.555546p-3f)
#define MF_S1 (0x1.110778p-7f)
#define MF_S2 (-0x1.995408p-13f)
/* cos r = 1 - z/2 + z^2 (C0 + C1 z + C2 z^2), 0.001 ulp */
#define MF_C0 (0x1.55554ap-5f)
#define MF_C1 (-0x1.6c0c28p-10f)
#define MF_C2 (0x1.99e80cp-16f)

/* sin r, |r| <= pi/4 + 1 ulp */
static float mf_sin_kernel(float r)
{
    const float z = r * r;
    return r + (r * z) * (MF_S0 + z * (MF_S1 + z * MF_S2));
}

/* cos r, |r| <= pi/4 + 1 ulp: w = 1 - z/2 with its rounding error ((1 - w) - z/2, exact) added back */
static float mf_cos_kernel(float r)
{
    const float z = r * r;
    const float hz = 0.5f * z;
    const float w = 1.0f - hz;
    return w + (((1.0f - w) - hz) + (z * z) * (MF_C0 + z * (MF_C1 + z * MF_C2)));
}

/* bits of 2^-12 and of the largest float below pi/4 */
#define MF_TINY_TRIG 0x39800000u
#define MF_PIO4_BELOW 0x3f490fdau

float dp_sinf(float x)
{
    const uint32_t bits = mf_bits(x);
    const uint32_t ix = bits & MF_ABS_MASK;
    float r;
    float s;
    uint32_t n;

    if (ix >= MF_INF_BITS) {
        return (ix > MF_INF_BITS) ? mf_quiet(bits) : mf_nan();
    }
    if (ix < MF_TINY_TRIG) {
        /* |x| < 2^-12: sin x = x (x^3 / 6 is below half an ulp); keeps +-0 and subnormals */
        return x;
    }
    if (ix <= MF_PIO4_BELOW) {
        return mf_sin_kernel(x);
    }
    n = mf_rem_pio2(ix, &r);
    /* sin(n pi/2 + r) */
    if (n == 0u) {
        s = mf_sin_kernel(r);
    } else if (n == 1u) {
        s = mf_cos_kernel(r);
    } else if (n == 2u) {
        s = -mf_sin_kernel(r);
    } else {
        s = -mf_cos_kernel(r);
    }
    /* sin is odd */
    return ((bits & MF_SIGN_BIT) != 0u) ? -s : s;
}

float dp_cosf(float x)
{
    const uint32_t bits = mf_bits(x);
    const uint32_t ix = bits & MF_ABS_MASK;
    float r;
    uint32_t n;

    if (ix >= MF_INF_BITS) {
        return (ix > MF_INF_BITS) ? mf_quiet(bits) : mf_nan();
    }
    if (ix < MF_TINY_TRIG) {
        /* |x| < 2^-12: cos x rounds to 1 */
        return 1.0f;
    }
    if (ix <= MF_PIO4_BELOW) {
        return mf_cos_kernel(x);
    }
    /* cos is even: reduce |x| */
    n = mf_rem_pio2(ix, &r);
    /* cos(n pi/2 + r) */
    if (n == 0u) {
        return mf_cos_kernel(r);
    }
    if (n == 1u) {
        return -mf_sin_kernel(r);
    }
    if (n == 2u) {
        return -mf_cos_kernel(r);
    }
    return mf_sin_kernel(r);
}

/* ---- atan, atan2 --------------------------------------------------------------------------------------------- */

/* atan t = t - t^3 (A0 + A1 z + ... + A4 z^4), |t| <= 7/16, approximation error 0.011 ulp */
#define MF_A0 (0x1.555542p-2f)
#define MF_A1 (-0x1.998df8p-3f)
#define MF_A2 (0x1.236f16p-3f)
#define MF_A3 (-0x1.add6b4p-4f)
#define MF_A4 (0x1.dd3c7ep-5f)

/* atan(1/2), atan(1) = pi/4, atan(3/2), pi/2: hi (float) + lo (the rest, rounded) */
static const float mf_atan_hi[4] = {0x1.dac670p-2f, 0x1.921fb6p-1f, 0x1.f730bep-1f, 0x1.921fb6p+0f};
static const float mf_atan_lo[4] = {0x1.586ed4p-28f, -0x1.777a5cp-26f, -0x1.afc12cp-26f, -0x1.777a5cp-25f};

/* bits of 7/16, 11/16, 19/16, 39/16 and 2^26 */
#define MF_AT_7_16 0x3ee00000u
#define MF_AT_11_16 0x3f300000u
#define MF_AT_19_16 0x3f980000u
#define MF_AT_39_16 0x401c0000u
#define MF_AT_BIG 0x4c800000u

/* atan of a finite or infinite non-negative a, ia its bits */
static float mf_atan_pos(float a, uint32_t ia)
{
    float t;
    float z;
    float s;
    uint32_t id;

    if (ia >= MF_AT_BIG) {
        /* a >= 2^26 or +Inf: pi/2 - 1/a rounds to pi/2 */
        return mf_atan_hi[3] + mf_atan_lo[3];
    }
    if (ia < MF_AT_7_16) {
        if (ia < MF_TINY_TRIG) {
            /* a < 2^-12: atan a = a (a^3 / 3 is below half an ulp) */
            return a;
        }
        z = a * a;
        s = z * (MF_A0 + z * (MF_A1 + z * (MF_A2 + z * (MF_A3 + z * MF_A4))));
        return a - a * s;
    }
    if (ia < MF_AT_11_16) {
        /* atan a = atan(1/2) + atan((2a - 1) / (2 + a)); 2a - 1 is exact */
        id = 0u;
        t = (2.0f * a - 1.0f) / (2.0f + a);
    } else if (ia < MF_AT_19_16) {
        /* atan a = pi/4 + atan((a - 1) / (a + 1)) */
        id = 1u;
        t = (a - 1.0f) / (a + 1.0f);
    } else if (ia < MF_AT_39_16) {
        /* atan a = atan(3/2) + atan((a - 3/2) / (1 + 3a/2)) */
        id = 2u;
        t = (a - 1.5f) / (1.0f + 1.5f * a);
    } else {
        /* atan a = pi/2 + atan(-1/a) */
        id = 3u;
        t = -1.0f / a;
    }
    z = t * t;
    s = z * (MF_A0 + z * (MF_A1 + z * (MF_A2 + z * (MF_A3 + z * MF_A4))));
    /* hi + (lo + t - t s), the small terms first */
    return mf_atan_hi[id] - ((t * s - mf_atan_lo[id]) - t);
}

float dp_atanf(float x)
{
    const uint32_t bits = mf_bits(x);
    const uint32_t ix = bits & MF_ABS_MASK;
    float a;

    if (ix > MF_INF_BITS) {
        return mf_quiet(bits);
    }
    /* atan is odd */
    a = mf_atan_pos(mf_float(ix), ix);
    return ((bits & MF_SIGN_BIT) != 0u) ? -a : a;
}

/* pi = hi + lo */
#define MF_PI_HI 0x1.921fb6p+1f
#define MF_PI_LO (-0x1.777a5cp-24f)
/* 3 pi / 4, rounded */
#define MF_3PIO4 0x1.2d97c8p+1f

float dp_atan2f(float y, float x)
{
    const uint32_t bx = mf_bits(x);
    const uint32_t by = mf_bits(y);
    const uint32_t ix = bx & MF_ABS_MASK;
    const uint32_t iy = by & MF_ABS_MASK;
    const uint32_t ysign = by & MF_SIGN_BIT;
    const uint32_t xneg = bx & MF_SIGN_BIT;
    float z;
    int32_t k;

    if (ix > MF_INF_BITS) {
        return mf_quiet(bx);
    }
    if (iy > MF_INF_BITS) {
        return mf_quiet(by);
    }
    if (iy == 0u) {
        /* y = +-0: +-0 for x >= +0, +-pi for x <= -0 */
        if (xneg == 0u) {
            return y;
        }
        z = MF_PI_HI;
    } else if (ix == 0u) {
        /* x = +-0, y != 0: +-pi/2 */
        z = mf_atan_hi[3];
    } else if (ix == MF_INF_BITS) {
        if (iy == MF_INF_BITS) {
            /* +-pi/4 (x = +Inf), +-3pi/4 (x = -Inf) */
            z = (xneg == 0u) ? mf_atan_hi[1] : MF_3PIO4;
        } else {
            /* finite y: +-0 (x = +Inf), +-pi (x = -Inf) */
            z = (xneg == 0u) ? 0.0f : MF_PI_HI;
        }
    } else if (iy == MF_INF_BITS) {
        z = mf_atan_hi[3];
    } else {
        k = (int32_t)(iy >> 23) - (int32_t)(ix >> 23);
        if (k > 26) {
            /* |y/x| > 2^26: pi/2 */
            z = mf_atan_hi[3] + mf_atan_lo[3];
        } else if ((xneg != 0u) && (k < -26)) {
            /* |y/x| < 2^-26 and x < 0: pi - |y/x| rounds to pi */
            z = 0.0f;
        } else {
            const float q = mf_float(iy) / mf_float(ix);
            z = mf_atan_pos(q, mf_bits(q));
        }
        if (xneg != 0u) {
            /* pi - z, pi as hi + lo */
            z = MF_PI_HI - (z - MF_PI_LO);
        }
    }
    return (ysign != 0u) ? -z : z;
}

/* ---- exp, log, pow ------------------------------------------------------------------------------------------- */

/* e^r = 1 + r + r^2 (E0 + E1 r + ... + E4 r^4), |r| <= 0.35, approximation error 0.028 ulp */
#define MF_E0 (0x1.fffffcp-2f)
#define MF_E1 (0x1.55548cp-3f)
#define MF_E2 (0x1.5558b8p-5f)
#define MF_E3 (0x1.123e58p-7f)
#define MF_E4 (0x1.6a4dbep-10f)

/* e^r for |r| <= 0.35 (in [0.70, 1.42]) */
static float mf_exp_kernel(float r)
{
    return 1.0f + (r + (r * r) * (MF_E0 + r * (MF_E1 + r * (MF_E2 + r * (MF_E3 + r * MF_E4)))));
}

/* ln 2 = LN2_C1 + LN2_C2: C1 with 16 significant bits (n C1 exact for |n| < 2^8), C2 the rest, rounded */
#define MF_LN2_C1 0x1.62e4p-1f
#define MF_LN2_C2 0x1.7f7d1cp-20f
/* log2(e) = hi + lo, ln 2 = hi + lo (float pairs) */
#define MF_LOG2E_HI 0x1.715476p+0f
#define MF_LOG2E_LO 0x1.4ae0c0p-26f
#define MF_LN2_HI 0x1.62e430p-1f
#define MF_LN2_LO (-0x1.05c610p-29f)

/* thresholds: e^x overflows above ln(FLT_MAX) = 88.7228, rounds to 0 below ln(2^-150) = -103.972 */
#define MF_EXP_OVER 0x1.62e42ep+6f
#define MF_EXP_UNDER (-0x1.9fe368p+6f)

float dp_expf(float x)
{
    const uint32_t bits = mf_bits(x);
    const uint32_t ix = bits & MF_ABS_MASK;
    float nf;
    float r;

    if (ix >= MF_INF_BITS) {
        if (ix > MF_INF_BITS) {
            return mf_quiet(bits);
        }
        return ((bits & MF_SIGN_BIT) != 0u) ? 0.0f : x;
    }
    if (x > MF_EXP_OVER) {
        return mf_float(MF_INF_BITS);
    }
    if (x < MF_EXP_UNDER) {
        return 0.0f;
    }
    /* n = round(x log2 e); r = x - n ln 2, the first product exact */
    nf = mf_round(x * MF_LOG2E_HI);
    r = (x - nf * MF_LN2_C1) - nf * MF_LN2_C2;
    return mf_scale(mf_exp_kernel(r), (int32_t)nf);
}

/* log m = 2s + 2s^3 (L0 + L1 z + L2 z^2 + L3 z^3), s = (m - 1)/(m + 1), |s| <= 0.1716, error 0.0002 ulp */
#define MF_L0 (0x1.555554p-2f)
#define MF_L1 (0x1.999c26p-3f)
#define MF_L2 (0x1.23d3cep-3f)
#define MF_L3 (0x1.f140fcp-4f)

/*
 * x = 2^k m (x > 0 finite, ix its bits), m in [sqrt(2)/2, sqrt(2)): returns k and log m as hi + lo with
 * |lo| <= ulp(hi), about 2^-29 relative. s = f / (2 + f) (f = m - 1, exact) as a float pair: 2 + f = v_hi + v_lo
 * (exact sum), s_hi = f / v_hi, s_lo = (f - s_hi v_hi - s_hi v_lo) / v_hi with s_hi v_hi an exact product.
 */
static int32_t mf_log_kernel(uint32_t ix, float *hi, float *lo)
{
    int32_t k = 0;
    uint32_t mb;
    float f;
    float vh;
    float vl;
    float sh;
    float sl;
    float p;
    float pe;
    float z;
    float tail;

    if (ix < 0x00800000u) {
        /* subnormal: scale by 2^24 (exact) */
        ix = mf_bits(mf_float(ix) * 0x1p24f);
        k = -24;
    }
    k += (int32_t)(ix >> 23) - 127;
    mb = (ix & 0x007fffffu) | 0x3f800000u;            /* m in [1, 2) */
    if (mb > 0x3fb504f3u) {
        /* m > sqrt(2): m / 2 */
        mb -= 0x00800000u;
        k += 1;
    }
    f = mf_float(mb) - 1.0f;                          /* exact (Sterbenz) */
    mf_fast_two_sum(2.0f, f, &vh, &vl);
    sh = f / vh;
    mf_two_prod(sh, vh, &p, &pe);
    sl = (((f - p) - pe) - sh * vl) / vh;
    z = sh * sh;
    tail = (2.0f * sh) * z * (MF_L0 + z * (MF_L1 + z * (MF_L2 + z * MF_L3)));
    mf_fast_two_sum(2.0f * sh, 2.0f * sl + tail, hi, lo);
    return k;
}

float dp_logf(float x)
{
    const uint32_t bits = mf_bits(x);
    float lh;
    float ll;
    float kf;
    float h;
    float e;
    int32_t k;

    if ((bits & MF_ABS_MASK) == 0u) {
        return mf_float(MF_SIGN_BIT | MF_INF_BITS); /* log(+-0) = -Inf */
    }
    if (bits >= MF_INF_BITS) {
        /* NaN, +Inf, or any negative number */
        if ((bits & MF_ABS_MASK) > MF_INF_BITS) {
            return mf_quiet(bits);
        }
        return (bits == MF_INF_BITS) ? x : mf_nan();
    }
    k = mf_log_kernel(bits, &lh, &ll);
    kf = (float)k;
    /* k ln 2 + log m: k C1 exact (|k| <= 150), the small terms summed first */
    mf_two_sum(kf * MF_LN2_C1, lh, &h, &e);
    return h + (e + (ll + kf * MF_LN2_C2));
}

/* y's kind: 0 not an integer, 1 an odd integer, 2 an even integer (y finite and nonzero, iy = |y|'s bits) */
static uint32_t mf_int_kind(uint32_t iy)
{
    const uint32_t e = iy >> 23;
    uint32_t sh;
    uint32_t sig;
    if (e < 127u) {
        return 0u; /* 0 < |y| < 1 */
    }
    if (e > 150u) {
        return 2u; /* |y| >= 2^24: even */
    }
    /* |y| = sig 2^-sh: the low sh bits of sig are the fraction, the next one the parity */
    sh = 150u - e;
    sig = (iy & 0x007fffffu) | 0x00800000u;
    if ((sig & ((1u << sh) - 1u)) != 0u) {
        return 0u;
    }
    return (((sig >> sh) & 1u) != 0u) ? 1u : 2u;
}

float dp_powf(float x, float y)
{
    const uint32_t bx = mf_bits(x);
    const uint32_t by = mf_bits(y);
    const uint32_t ix = bx & MF_ABS_MASK;
    const uint32_t iy = by & MF_ABS_MASK;
    const uint32_t yneg = by & MF_SIGN_BIT;
    uint32_t kind;
    uint32_t rneg = 0u;
    float lh;
    float ll;
    float g_hi;
    float g_lo;
    float kf;
    float wh;
    float wl;
    float e;
    float nf;
    float g;
    float p;
    int32_t k;

    /* pow(x, +-0) = 1 and pow(+1, y) = 1, even for a NaN */
    if (iy == 0u || bx == 0x3f800000u) {
        return 1.0f;
    }
    if (ix > MF_INF_BITS) {
        return mf_quiet(bx);
    }
    if (iy > MF_INF_BITS) {
        return mf_quiet(by);
    }
    if (iy == MF_INF_BITS) {
        /* |x| = 1 gives 1 (pow(-1, +-Inf) = 1); |x| < 1 with +Inf or |x| > 1 with -Inf gives +0, else +Inf */
        if (ix == 0x3f800000u) {
            return 1.0f;
        }
        return ((ix < 0x3f800000u) == (yneg != 0u)) ? mf_float(MF_INF_BITS) : 0.0f;
    }
    kind = mf_int_kind(iy);
    if ((bx & MF_SIGN_BIT) != 0u) {
        /* x < 0 (or -0, -Inf): an odd y gives the negative result, a non-integer y a NaN (a finite x) */
        if (kind == 0u && ix < MF_INF_BITS && ix != 0u) {
            return mf_nan();
        }
        rneg = (kind == 1u) ? MF_SIGN_BIT : 0u;
    }
    if (ix == 0u || ix == MF_INF_BITS) {
        /* zero: +Inf for y < 0, +0 for y > 0; infinity the other way round; signed by an odd y */
        const uint32_t inf = ((ix == 0u) == (yneg != 0u)) ? MF_INF_BITS : 0u;
        return mf_float(inf | rneg);
    }
    if (iy > 0x4f000000u) {
        /* |y| > 2^31 (an even integer): x = -1 gives 1, any other |x| has |y log2 |x|| > 2^7, so 0 or Inf */
        if (ix == 0x3f800000u) {
            return 1.0f;
        }
        return ((ix < 0x3f800000u) == (yneg != 0u)) ? mf_float(MF_INF_BITS) : 0.0f;
    }
    /* log2|x| = k + log(m) log2(e), a float pair */
    k = mf_log_kernel(ix, &lh, &ll);
    kf = (float)k;
    mf_two_prod(lh, MF_LOG2E_HI, &g_hi, &g_lo);
    g_lo += lh * MF_LOG2E_LO + ll * MF_LOG2E_HI;
    mf_two_sum(kf, g_hi, &g_hi, &e);
    mf_fast_two_sum(g_hi, e + g_lo, &g_hi, &g_lo);
    /* w = y log2|x| = wh + wl */
    mf_two_prod(y, g_hi, &wh, &wl);
    wl += y * g_lo;
    if (wh > 129.0f) {
        return mf_float(MF_INF_BITS | rneg);
    }
    if (wh < -152.0f) {
        return mf_float(rneg);
    }
    /* 2^w = 2^n e^(g ln 2), n = round(wh), |g| <= 1/2 + 2^-20 */
    nf = mf_round(wh);
    g = (wh - nf) + wl;                               /* wh - nf is exact */
    p = mf_exp_kernel(g * MF_LN2_HI + g * MF_LN2_LO);
    p = mf_scale(p, (int32_t)nf);
    return mf_float(mf_bits(p) | rneg);
}
