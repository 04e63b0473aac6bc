/**
 * @file dp_model.c
 * @brief Validation of the vessel model of eq. (1) of Zhang et al., JMSE 2022, 10, 1034: M nu_dot + D nu =
 *        tau_T + d. M (inertia incl. added mass) must be finite, symmetric, with a positive diagonal and
 *        invertible; D (linear damping) must be finite. Minv is computed once here and borrowed by the observer
 *        (eq. 7), the ADS (eq. 29) and the NITSM e_v_dot estimate.
 */
#include "dp_model.h"

#include "dp_math.h"

/** Relative symmetry tolerance of M: |M_ij - M_ji| <= 1e-6 max(|M_ij|, |M_ji|). */
#define DP_MODEL_SYM_RTOL DP_R(1.0e-6)
/** Range of M_ii (kg, kg m^2): the 57.6 m reference ship has 1.6e6 kg and 4.3e8 kg m^2; a 400 m hull ~1e12. */
#define DP_MODEL_M_DIAG_MIN DP_R(1.0)
/** Largest |M_ij| and |D_ij| accepted: M times any clamped law signal stays far inside float range. */
#define DP_MODEL_ENTRY_MAX DP_R(1.0e13)

/*
 * Checks in the documented order (first failure wins): NULL -> INVAL, non-finite entry of M or D -> NANINF,
 * M_ii < 1, an |M_ij| or |D_ij| above 1e13, or M asymmetric -> RANGE, singular -> SINGULAR. Minv is written only
 * on DP_OK. Cost: 18 finiteness tests, 18 magnitude tests, 3 comparisons of pairs, one 3x3 inverse.
 */
dp_status_t dp_model_init(dp_model_t *self)
{
    dp_mat3_t inv;
    int i;
    int j;

    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    for (i = 0; i < DP_DOF; ++i) {
        if (!dp_all_finite(self->M[i], DP_DOF) || !dp_all_finite(self->D[i], DP_DOF)) {
            return DP_ERR_NANINF;
        }
    }
    for (i = 0; i < DP_DOF; ++i) {
        if (!(self->M[i][i] >= DP_MODEL_M_DIAG_MIN)) {
            return DP_ERR_RANGE;
        }
        for (j = 0; j < DP_DOF; ++j) {
            if ((DP_FABS(self->M[i][j]) > DP_MODEL_ENTRY_MAX) || (DP_FABS(self->D[i][j]) > DP_MODEL_ENTRY_MAX)) {
                return DP_ERR_RANGE;
            }
        }
        for (j = i + 1; j < DP_DOF; ++j) {
            const dp_real_t a = self->M[i][j];
            const dp_real_t b = self->M[j][i];
            const dp_real_t scale = (DP_FABS(a) > DP_FABS(b)) ? DP_FABS(a) : DP_FABS(b);
            /* |M_ij - M_ji| <= rtol max(|M_ij|, |M_ji|) */
            if (DP_FABS(a - b) > DP_MODEL_SYM_RTOL * scale) {
                return DP_ERR_RANGE;
            }
        }
    }
    if (dp_mat3_inv(inv, (const dp_real_t(*)[DP_DOF])self->M) != DP_OK) {
        return DP_ERR_SINGULAR;
    }
    for (i = 0; i < DP_DOF; ++i) {
        for (j = 0; j < DP_DOF; ++j) {
            self->Minv[i][j] = inv[i][j];
        }
    }
    return DP_OK;
}
