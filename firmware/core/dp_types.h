/**
 * @file dp_types.h
 * @brief holdfast core: the controller's real type, status codes and compile-time dimensions.
 *
 * Every core module includes this file first. It fixes three things for the whole firmware:
 *  - dp_real_t, the one scalar type of the controller (float32 by default, double with -DDP_REAL_DOUBLE=1),
 *    with the matching math functions (DP_SIN, DP_SQRT, ...) and the literal macro DP_R(): in double the C
 *    library's; in float the C library's sqrtf, fabsf, floorf, fmodf (exact by IEEE 754 / C99) and holdfast's own
 *    dp_sinf, dp_cosf, dp_atanf, dp_atan2f, dp_powf, dp_expf, dp_logf (dp_mathf.h), which give the same bits on
 *    every IEEE single-precision target where the C libraries differ in the last bit;
 *  - dp_status_t, the one status type: 0 is success, each negative value a distinct error;
 *  - the compile-time maxima that size every static array (no malloc, no VLAs anywhere in the core).
 *
 * Reference: Zhang et al., "Finite-Time Controller Design for the Dynamic Positioning of Ships Considering
 * Disturbances and Actuator Constraints", J. Mar. Sci. Eng. 2022, 10, 1034.
 */
#ifndef DP_TYPES_H
#define DP_TYPES_H

#include <stdint.h>
#include <stddef.h>
#include <math.h>

#include "dp_mathf.h"

/* ---------------------------------------------------------------------------------------------------------------- */
/* Scalar type                                                                                                       */
/* ---------------------------------------------------------------------------------------------------------------- */

#ifndef DP_REAL_DOUBLE
#define DP_REAL_DOUBLE 0
#endif

#if DP_REAL_DOUBLE
typedef double dp_real_t;
#define DP_R(x) (x)
#define DP_SIN sin
#define DP_COS cos
#define DP_ATAN atan
#define DP_ATAN2 atan2
#define DP_SQRT sqrt
#define DP_FABS fabs
#define DP_POW pow
#define DP_EXP exp
#define DP_LOG log
#define DP_FLOOR floor
#define DP_FMOD fmod
#define DP_REAL_EPS 2.220446049250313e-16
#define DP_REAL_MAX 1.7976931348623157e308
#else
typedef float dp_real_t;
#define DP_R(x) (x##f)
/* the functions IEEE 754 does not round exactly are holdfast's own (dp_mathf.h): the same bits on every target */
#define DP_SIN dp_sinf
#define DP_COS dp_cosf
#define DP_ATAN dp_atanf
#define DP_ATAN2 dp_atan2f
#define DP_SQRT sqrtf
#define DP_FABS fabsf
#define DP_POW dp_powf
#define DP_EXP dp_expf
#define DP_LOG dp_logf
#define DP_FLOOR floorf
#define DP_FMOD fmodf
#define DP_REAL_EPS 1.1920929e-07f
#define DP_REAL_MAX 3.40282347e+38f
#endif

#define DP_PI DP_R(3.14159265358979323846)

/* ---------------------------------------------------------------------------------------------------------------- */
/* Status                                                                                                            */
/* ---------------------------------------------------------------------------------------------------------------- */

/**
 * The one status type of holdfast, with one rule: DP_OK whenever the call's output is valid, with every event of a
 * valid output (saturation, an iteration cap reached, no thruster available, a clamp) reported as a flag of that
 * output and counted in the state struct of the module that saw it; an error (negative, distinct) only when the
 * output is not valid for this call (a rejected input yields the documented safe command, not a result). A state
 * update that refuses returns an error too, so a caller never has to watch a counter to learn of it.
 * -5 and -7 are retired (an iteration cap and "no thruster" are flags now); the numbers are not reused.
 */
typedef enum {
    DP_OK = 0,                 /**< success */
    DP_ERR_INVAL = -1,         /**< a configuration or argument value is out of its documented range, or NULL */
    DP_ERR_NANINF = -2,        /**< an input contains NaN or +-Inf */
    DP_ERR_RANGE = -3,         /**< an input is finite but outside its documented physical range */
    DP_ERR_SINGULAR = -4,      /**< a matrix that must be invertible is not (e.g. the inertia matrix M) */
    DP_ERR_STATE = -6,         /**< call made in the wrong state (e.g. step before a successful init) */
    DP_ERR_CRC = -8,           /**< node: a received frame's checksum or CRC does not match (frame dropped) */
    DP_ERR_SEQ = -9,           /**< node: a frame's alive counter is repeated or out of sequence (frame dropped) */
    DP_ERR_AUTH = -10,         /**< node: a command or parameter write is unsigned or wrongly signed (refused) */
    DP_ERR_FULL = -11,         /**< node: an output queue is full (the item is dropped and counted) */
    DP_ERR_COLD = -12          /**< retune: a cold (structural) field differs; only a re-init may change it */
} dp_status_t;

/* ---------------------------------------------------------------------------------------------------------------- */
/* Compile-time dimensions                                                                                           */
/* ---------------------------------------------------------------------------------------------------------------- */

/** Degrees of freedom of the horizontal-plane model (surge, sway, yaw): fixed by the paper's eq. (1). */
#define DP_DOF 3

/** Maximum number of azimuth thrusters the allocator is sized for (the reference ship has 4). */
#ifndef DP_N_THR_MAX
#define DP_N_THR_MAX 8
#endif
#if (DP_N_THR_MAX < 1) || (DP_N_THR_MAX > 16)
#error "DP_N_THR_MAX must be in 1..16"
#endif

/** Maximum number of forbidden azimuth sectors per thruster. */
#ifndef DP_N_SECTOR_MAX
#define DP_N_SECTOR_MAX 2
#endif
#if (DP_N_SECTOR_MAX < 0) || (DP_N_SECTOR_MAX > 4)
#error "DP_N_SECTOR_MAX must be in 0..4"
#endif

/** Allocator QP dimension: per thruster one thrust magnitude and one azimuth increment. */
#define DP_QP_N_MAX (2 * DP_N_THR_MAX)

/** Hard cap on the allocator's active-set iterations (the configured max_iter must not exceed it). */
#ifndef DP_ALLOC_ITER_MAX
#define DP_ALLOC_ITER_MAX 64
#endif
#if (DP_ALLOC_ITER_MAX < 1) || (DP_ALLOC_ITER_MAX > 256)
#error "DP_ALLOC_ITER_MAX must be in 1..256"
#endif

/** C99 static assertion (no C11 _Static_assert needed). */
#define DP_STATIC_ASSERT(cond, name) typedef char dp_static_assert_##name[(cond) ? 1 : -1]

/** A 3-vector in the paper's (surge, sway, yaw) or (north, east, heading) order. */
typedef dp_real_t dp_vec3_t[DP_DOF];
/** A 3x3 matrix, row-major. */
typedef dp_real_t dp_mat3_t[DP_DOF][DP_DOF];

#endif /* DP_TYPES_H */
