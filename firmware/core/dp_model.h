/**
 * @file dp_model.h
 * @brief The vessel model of eq. (1) as the controller sees it: inertia M (incl. added mass) and linear damping D.
 *
 *   eta_dot = J(psi) nu,      M nu_dot + D nu = tau_T + d          (eq. 1, 2)
 *
 * Units: M in kg (surge, sway) and kg m^2 (yaw); D in N s/m, N s, N m s. nu = [u m/s, v m/s, r rad/s].
 * The reference ship's values are section 4 of the paper (config/holdfast.toml [model]).
 */
#ifndef DP_MODEL_H
#define DP_MODEL_H

#include "dp_types.h"

/** Vessel model. Fill M and D, then call dp_model_init, which computes Minv. */
typedef struct {
    dp_mat3_t M;    /**< inertia matrix incl. added mass; symmetric, M_ii >= 1, |M_ij| <= 1e13, invertible */
    dp_mat3_t D;    /**< linear damping matrix; |D_ij| <= 1e13 */
    dp_mat3_t Minv; /**< M^-1, computed by dp_model_init */
} dp_model_t;

/**
 * Validate M and D and compute Minv.
 * @return DP_OK; DP_ERR_INVAL if self is NULL; DP_ERR_NANINF if any entry is not finite; DP_ERR_RANGE if a
 *         diagonal entry of M is < 1, an entry of M or D exceeds 1e13 in magnitude, or M is not symmetric
 *         (relative 1e-6); DP_ERR_SINGULAR if M is singular.
 */
dp_status_t dp_model_init(dp_model_t *self);

#endif /* DP_MODEL_H */
