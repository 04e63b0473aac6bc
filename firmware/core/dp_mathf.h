/**
 * @file dp_mathf.h
 * @brief holdfast's own single-precision elementary functions: sin, cos, atan, atan2, pow, exp, log in float32.
 *
 * Why: the float build of the controller (the host's float module, the Cortex-M images, the PIL board) must give
 * the same bits on every target. The C libraries do not: glibc's sinf/powf and newlib's differ in the last bit,
 * and the sliding-mode closed loop amplifies a last-bit difference into a different trajectory (docs/pil.md,
 * D-PIL-2). These functions use only float32 additions, multiplications, divisions, integer operations and
 * int <-> float conversions, each rounded once to nearest as IEEE 754 says, in a fixed order (the core builds with
 * -std=c99, so no multiply-add is fused), so any IEEE single-precision target without flush-to-zero computes the
 * same result bit for bit. dp_types.h maps DP_SIN, DP_COS, DP_ATAN, DP_ATAN2, DP_POW, DP_EXP and DP_LOG to them
 * in the float build; the double build keeps the C library's sin, pow, ... (the paper's scenarios are unchanged).
 * sqrt, fabs, floor and fmod stay the C library's: IEEE 754 and C99 make them exact.
 *
 * Contract, every function: no double-precision arithmetic, no table beyond the 256 bits of 2/pi the argument
 * reduction reads and atan's four breakpoint values (float pairs), no state, no loop (cost bounded by a fixed
 * number of operations, stated per function), no errno, no floating-point exception is relied on. Accuracy over every finite input is measured against the C
 * library's double functions by tests/c/test_mathf.c (docs/pil.md gives the figures). A NaN input returns that
 * NaN made quiet (its payload kept); an invalid operation (sin(+-Inf), pow(-2, 0.5), log(-1)) returns the
 * positive quiet NaN 0x7fc00000, whichever target computes it. Infinities, signed zeros and overflow follow C99
 * Annex F (listed per function).
 *
 * Coefficients: tools/codegen/mathf_coeffs.py (minimax fits, rounded to float32).
 */
#ifndef DP_MATHF_H
#define DP_MATHF_H

/**
 * sin(x), x in rad, any finite x. Exact argument reduction (x 2/pi mod 4 in 96-bit integer arithmetic, Payne and
 * Hanek), then a degree-7 odd polynomial on |r| <= pi/4. sin(+-0) = +-0, sin(+-Inf) = NaN.
 * Cost: about 60 integer and 12 float operations, one int-to-float conversion (|x| < pi/4: 6 float operations).
 */
float dp_sinf(float x);

/** cos(x), x in rad, any finite x; reduction as dp_sinf, degree-8 even polynomial. cos(+-Inf) = NaN. */
float dp_cosf(float x);

/**
 * atan(x) in [-pi/2, pi/2]. Reduction of |x| to |t| <= 7/16 by one of atan(1/2), pi/4, atan(3/2), pi/2 (each a
 * float pair hi + lo) and one division, then a degree-11 odd polynomial. atan(+-0) = +-0, atan(+-Inf) = +-pi/2.
 * Cost: at most one division and 16 float operations.
 */
float dp_atanf(float x);

/**
 * atan2(y, x) in [-pi, pi]: atan(|y / x|) moved to the quadrant of (x, y) with pi = hi + lo. Every special case of
 * C99 F.9.1.4: atan2(+-0, +0) = +-0, atan2(+-0, -0) = +-pi, atan2(+-0, x < 0) = +-pi, atan2(y != 0, +-0) = +-pi/2,
 * atan2(+-y, +Inf) = +-0, atan2(+-y, -Inf) = +-pi, atan2(+-Inf, finite) = +-pi/2, atan2(+-Inf, +Inf) = +-pi/4,
 * atan2(+-Inf, -Inf) = +-3pi/4. Cost: dp_atanf plus one division and 3 float operations.
 */
float dp_atan2f(float y, float x);

/**
 * pow(x, y) = 2^(y log2 x). log2 x as a float pair (hi + lo, about 2^-29 relative: log m = 2 atanh s with s a
 * float pair, a degree-9 odd polynomial in s), y log2 x as a float pair (Dekker's exact product), 2^w by exp's
 * kernel and an exact scaling. Every special case of C99 F.9.4.4 (pow(x, +-0) = 1, pow(1, y) = 1 even for NaN,
 * zeros and infinities by the sign and parity of y, a negative x with an integer y, NaN for a negative x with a
 * non-integer y); overflow gives +-Inf, underflow +-0 or a subnormal. Cost: two divisions, about 80 float and 20
 * integer operations.
 */
float dp_powf(float x, float y);

/**
 * exp(x): n = round(x / ln 2), r = x - n ln 2 (Cody and Waite, ln 2 in two parts, the first exact times any n of
 * the float range), e^r by a degree-6 polynomial on |r| <= 0.35, times 2^n exactly. exp(+Inf) = +Inf,
 * exp(-Inf) = +0, x > 88.72 gives +Inf, x < -103.98 gives +0. Cost: about 20 float operations.
 */
float dp_expf(float x);

/**
 * log(x) (natural): x = 2^k m with m in [sqrt(2)/2, sqrt(2)], log m from the float pair of dp_powf's kernel, plus
 * k ln 2 (two parts). log(+-0) = -Inf, log(x < 0) = NaN, log(+Inf) = +Inf, log(1) = +0. Cost: one division and
 * about 40 float operations.
 */
float dp_logf(float x);

#endif /* DP_MATHF_H */
