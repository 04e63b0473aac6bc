/**
 * @file dp_observer.c
 * @brief Disturbance observers of Zhang et al., JMSE 2022, 10, 1034, section 3.1: the sliding-mode disturbance
 *        observer (SMDO, eqs. 7, 8) and the adaptive disturbance observer (ADO, eqs. 7, 8 with the adaptive
 *        bound of eq. 16).
 *
 * Discretisation (docs/deviations.md D-OBS-1): forward Euler at the control period. At sample k the output
 * (s_do, d_hat) is formed from the state (xi_k, L_hat_k) and the measured nu_k; the update then advances
 *   xi_{k+1}    = xi_k + dt M^-1 (-L_k o sgn(s_do) - eps0 sgn^r(s_do) + tau_T - D nu_k)
 *   L_hat_{k+1} = clamp(L_hat_k + dt (-K0 L_hat_k + M |s_do|), 0, L_hat_max)            (ADO, D-OBS-2)
 * with both right-hand sides evaluated at the old state.
 */
#include "dp_observer.h"

#include "dp_math.h"

/** Upper end of the accepted L_hat_max, N (N m): keeps d_hat and M^-1 d_hat dt far inside float range. */
#define DP_OBS_LHAT_MAX DP_R(1.0e12)

/*
 * Validation order: NULL -> INVAL; any non-finite real -> NANINF; then ranges (dp_observer.h) -> INVAL:
 * kind in {NONE, SMDO, ADO}; L_d in [0, 1e9]; eps0 in [0, 1e12]; r in (0, 1]; L_hat_max in (0, 1e12];
 * L_hat0 in [0, L_hat_max]; K0 in (0, 1e3] (ADO only). Pure; dp_obs_init writes self only on DP_OK.
 */
dp_status_t dp_obs_check_cfg(const dp_obs_cfg_t *cfg)
{
    int i;

    if (cfg == NULL) {
        return DP_ERR_INVAL;
    }
    if (!dp_all_finite(cfg->L_d, DP_DOF) || !dp_all_finite(cfg->eps0, DP_DOF) || !dp_isfinite(cfg->r) ||
        !dp_all_finite(cfg->K0, DP_DOF) || !dp_all_finite(cfg->L_hat0, DP_DOF) ||
        !dp_all_finite(cfg->L_hat_max, DP_DOF)) {
        return DP_ERR_NANINF;
    }
    if (cfg->kind != DP_OBS_NONE && cfg->kind != DP_OBS_SMDO && cfg->kind != DP_OBS_ADO) {
        return DP_ERR_INVAL;
    }
    if (!dp_vin(cfg->L_d, DP_R(0.0), DP_R(1.0e9)) || !dp_vin(cfg->eps0, DP_R(0.0), DP_R(1.0e12)) ||
        !(cfg->r > DP_R(0.0) && cfg->r <= DP_R(1.0))) {
        return DP_ERR_INVAL;
    }
    for (i = 0; i < DP_DOF; ++i) {
        if (!(cfg->L_hat_max[i] > DP_R(0.0)) || !(cfg->L_hat_max[i] <= DP_OBS_LHAT_MAX) ||
            !(cfg->L_hat0[i] >= DP_R(0.0)) ||
            !(cfg->L_hat0[i] <= cfg->L_hat_max[i])) {
            return DP_ERR_INVAL;
        }
        if (cfg->kind == DP_OBS_ADO && !(cfg->K0[i] > DP_R(0.0) && cfg->K0[i] <= DP_R(1.0e3))) {
            return DP_ERR_INVAL;
        }
    }
    return DP_OK;
}

dp_status_t dp_obs_init(dp_obs_t *self, const dp_obs_cfg_t *cfg, const dp_model_t *model)
{
    dp_status_t st;

    if (self == NULL || cfg == NULL || model == NULL) {
        return DP_ERR_INVAL;
    }
    st = dp_obs_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    self->cfg = *cfg;
    self->model = model;
    self->n_lhat_clamped = 0u;
    self->n_rejected = 0u;
    /* paper section 4: xi(0) = 0 */
    dp_vzero(self->xi);
    if (cfg->kind == DP_OBS_ADO) {
        dp_vcopy(self->L_hat, cfg->L_hat0);
    } else {
        dp_vcopy(self->L_hat, cfg->L_d);
    }
    return DP_OK;
}

/*
 * Hot retune: kind is cold (it decides which states exist). Derived: SMDO L_hat = L_d (telemetry copy); ADO L_hat
 * clamped to the new [0, L_hat_max] (D-OBS-2). xi is kept.
 */
dp_status_t dp_obs_retune(dp_obs_t *self, const dp_obs_cfg_t *cfg)
{
    dp_status_t st;
    int i;

    if (self == NULL || cfg == NULL) {
        return DP_ERR_INVAL;
    }
    st = dp_obs_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    if (cfg->kind != self->cfg.kind) {
        return DP_ERR_COLD;
    }
    self->cfg = *cfg;
    if (cfg->kind == DP_OBS_ADO) {
        for (i = 0; i < DP_DOF; ++i) {
            self->L_hat[i] = dp_sat(self->L_hat[i], DP_R(0.0), cfg->L_hat_max[i]);
        }
    } else {
        dp_vcopy(self->L_hat, cfg->L_d);
    }
    return DP_OK;
}

/* xi = nu, so that s_do = xi - nu = 0 at the next output. Non-finite nu: no change, counted. */
void dp_obs_reset(dp_obs_t *self, const dp_vec3_t nu)
{
    if (self == NULL) {
        return;
    }
    if (!dp_all_finite(nu, DP_DOF)) {
        dp_count(&self->n_rejected);
        return;
    }
    dp_vcopy(self->xi, nu);
}

/*
 * eq. (7) first line and eq. (8). L is L_d (SMDO) or L_hat (ADO; L_hat == L_d is kept for SMDO by init).
 * Cost: 3 pow. Pure.
 */
void dp_obs_output(const dp_obs_t *self, const dp_vec3_t nu, dp_vec3_t s_do, dp_vec3_t d_hat)
{
    int i;

    if (self->cfg.kind == DP_OBS_NONE) {
        dp_vzero(s_do);
        dp_vzero(d_hat);
        return;
    }
    for (i = 0; i < DP_DOF; ++i) {
        const dp_real_t L = (self->cfg.kind == DP_OBS_ADO) ? self->L_hat[i] : self->cfg.L_d[i];
        /* s_do = xi - nu                                    (eq. 7) */
        const dp_real_t s = self->xi[i] - nu[i];
        s_do[i] = s;
        /* d_hat = -L o sgn(s_do) - eps0 sgn^r(s_do)          (eq. 8) */
        d_hat[i] = -L * dp_sgn(s) - self->cfg.eps0[i] * dp_sgnr(s, self->cfg.r);
    }
}

/*
 * One forward-Euler step of eq. (7) and, for ADO, eq. (16). Rejected (no state change, n_rejected counted):
 * non-finite nu or tau_T, dt_s not in (0, +inf), or a step whose new xi or L_hat would not be finite (the
 * explicit Euler step of eq. (7) is unstable for eps0 dt M^-1 > 2 when r = 1, and would otherwise run xi to
 * Inf and then NaN, D-OBS-5). Cost: 3 pow, three 3x3 mat-vec (two for SMDO).
 */
dp_status_t dp_obs_update(dp_obs_t *self, const dp_vec3_t nu, const dp_vec3_t tau_T, dp_real_t dt_s)
{
    dp_vec3_t s_do;
    dp_vec3_t d_hat;

    if ((self == NULL) || (nu == NULL)) {
        return DP_ERR_INVAL;
    }
    if (self->cfg.kind == DP_OBS_NONE) {
        return DP_OK;
    }
    dp_obs_output(self, nu, s_do, d_hat);
    return dp_obs_update_out(self, nu, s_do, d_hat, tau_T, dt_s);
}

/* dp_obs_update's step from this sample's output (eq. 7 second line, eq. 16); the checks are dp_obs_update's. */
dp_status_t dp_obs_update_out(dp_obs_t *self, const dp_vec3_t nu, const dp_vec3_t s_do, const dp_vec3_t d_hat,
                              const dp_vec3_t tau_T, dp_real_t dt_s)
{
    dp_vec3_t rhs;
    dp_vec3_t Dnu;
    dp_vec3_t xi_dot;
    dp_vec3_t xi_new;
    dp_vec3_t L_new;
    int i;
    int clamped = 0;

    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    if (self->cfg.kind == DP_OBS_NONE) {
        return DP_OK;
    }
    if ((nu == NULL) || (s_do == NULL) || (d_hat == NULL) || (tau_T == NULL) || !dp_isfinite(dt_s) ||
        !(dt_s > DP_R(0.0))) {
        dp_count(&self->n_rejected);
        return DP_ERR_INVAL;
    }
    if (!dp_all_finite(nu, DP_DOF) || !dp_all_finite(tau_T, DP_DOF) || !dp_all_finite(s_do, DP_DOF) ||
        !dp_all_finite(d_hat, DP_DOF)) {
        dp_count(&self->n_rejected);
        return DP_ERR_NANINF;
    }

    /* M xi_dot = -L o sgn(s_do) - eps0 sgn^r(s_do) + tau_T - D nu = d_hat + tau_T - D nu      (eq. 7) */
    dp_mat3_mul_vec(Dnu, self->model->D, nu);
    for (i = 0; i < DP_DOF; ++i) {
        rhs[i] = d_hat[i] + tau_T[i] - Dnu[i];
    }
    dp_mat3_mul_vec(xi_dot, self->model->Minv, rhs);
    /* xi_{k+1} = xi_k + dt xi_dot   (forward Euler, D-OBS-1) */
    dp_vaxpy(xi_new, self->xi, dt_s, xi_dot);

    dp_vcopy(L_new, self->L_hat);
    if (self->cfg.kind == DP_OBS_ADO) {
        dp_vec3_t abs_s;
        dp_vec3_t M_abs_s;
        dp_vabs(abs_s, s_do);
        /* L_hat_dot = -K0 L_hat + M |s_do|   (M times the elementwise |s_do| vector)           (eq. 16) */
        dp_mat3_mul_vec(M_abs_s, self->model->M, abs_s);
        for (i = 0; i < DP_DOF; ++i) {
            /* L_hat_{k+1} = L_hat_k + dt L_hat_dot */
            dp_real_t L = self->L_hat[i] + dt_s * (-self->cfg.K0[i] * self->L_hat[i] + M_abs_s[i]);
            /* D-OBS-2: 0 <= L_hat <= L_hat_max (a NaN from Inf - Inf is caught below, not here) */
            if (L < DP_R(0.0)) {
                L = DP_R(0.0);
                clamped = 1;
            } else if (L > self->cfg.L_hat_max[i]) {
                L = self->cfg.L_hat_max[i];
                clamped = 1;
            }
            L_new[i] = L;
        }
    }
    if (!dp_all_finite(xi_new, DP_DOF) || !dp_all_finite(L_new, DP_DOF)) {
        dp_count(&self->n_rejected);
        return DP_ERR_NANINF;
    }
    if (clamped) {
        dp_count(&self->n_lhat_clamped);
    }
    dp_vcopy(self->xi, xi_new);
    dp_vcopy(self->L_hat, L_new);
    return DP_OK;
}
