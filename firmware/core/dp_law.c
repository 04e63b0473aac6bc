/**
 * @file dp_law.c
 * @brief Control laws of Zhang et al., JMSE 2022, 10, 1034: the backstepping finite-time TSM law (eqs. 25-34,
 *        FTC), its simplified form without the ADS (eq. 46, SFTC) and the NITSM comparison baseline (eq. 47);
 *        beside them, not the paper's, the nonlinear DP PID with bias feed-forward of Fossen, Handbook of Marine
 *        Craft Hydrodynamics and Motion Control (2011), section 12.2.6 (PID, D-LAW-6): the at-sea law.
 *
 * dp_law_compute evaluates the law at one sample from the current states (pure); dp_law_update then advances
 * the states with forward Euler: the integral of eq. (32), the DIFF phi_dot filter, and the NITSM tau_s and
 * integral of eq. (47). The treatments of the two singular printed terms (phi_dot near e_eta = 0, Theta near
 * s_v = 0) and the sign of k1 in eq. (47) are selectable and documented in docs/deviations.md (D-LAW-1, D-LAW-2,
 * D-NITSM-1, D-NITSM-2).
 *
 * Numerical guards (never active for physically meaningful signals; counted when they act, D-LAW-3):
 *  - the slope r1 |e|^(r1-1) is capped at DP_LAW_SLOPE_CAP inside the phi_dot product (PRINTED at e == 0);
 *  - every phi_dot element is saturated to +-DP_LAW_PHIDOT_MAX (NaN from an overflowing product -> 0);
 *  - every Theta element is saturated to +-DP_LAW_THETA_MAX;
 *  - tau_c is clamped to +-tau_max (a NaN element, impossible for finite inputs, becomes 0 and is flagged).
 */
#include "dp_law.h"

#include "dp_math.h"

/** Cap on the sgn^r slope inside the phi_dot product: keeps eps1 * slope * e_dot finite in float. */
#define DP_LAW_SLOPE_CAP DP_R(1.0e30)
/** Saturation of each phi_dot element, m/s^2, m/s^2, rad/s^2 (1e5 g: a numerical guard, not a regularisation). */
#define DP_LAW_PHIDOT_MAX DP_R(1.0e6)
/** Saturation of each Theta element (1/s_v for |s_v| down to 3e-31). */
#define DP_LAW_THETA_MAX DP_R(1.0e30)
/** Largest accepted tau_max, N / N m: tau_c, tau_s and tau_T - tau_c (eq. 29) stay far inside float range. */
#define DP_LAW_TAU_MAX DP_R(1.0e12)
/** Largest accepted int_max (integral states of eqs. 32, 47). */
#define DP_LAW_INT_MAX DP_R(1.0e12)
/** Largest accepted PID gain (Kp, Ki, Kd): with |e|, |z|, |nu| in range the products stay inside float range. */
#define DP_LAW_GAIN_MAX DP_R(1.0e12)

static int vec_pos(const dp_vec3_t v, dp_real_t hi)
{
    int i;
    for (i = 0; i < DP_DOF; ++i) {
        if (!(v[i] > DP_R(0.0) && v[i] <= hi)) {
            return 0;
        }
    }
    return 1;
}

/* Every real field finite. */
static int cfg_finite(const dp_law_cfg_t *c)
{
    return dp_all_finite(c->K1, DP_DOF) && dp_all_finite(c->eps1, DP_DOF) && dp_isfinite(c->r1) &&
           dp_all_finite(c->lambda, DP_DOF) && dp_isfinite(c->rho) && dp_all_finite(c->K2, DP_DOF) &&
           dp_all_finite(c->eps2, DP_DOF) && dp_isfinite(c->r2) &&
           dp_all_finite(c->phidot_delta, DP_DOF) && dp_isfinite(c->phidot_tau_s) &&
           dp_all_finite(c->theta_delta, DP_DOF) && dp_all_finite(c->nitsm_k1, DP_DOF) &&
           dp_all_finite(c->nitsm_k2, DP_DOF) && dp_all_finite(c->nitsm_k3, DP_DOF) &&
           dp_all_finite(c->nitsm_k4, DP_DOF) && dp_all_finite(c->tau_max, DP_DOF) &&
           dp_all_finite(c->int_max, DP_DOF) && dp_all_finite(c->pid_Kp, DP_DOF) &&
           dp_all_finite(c->pid_Ki, DP_DOF) && dp_all_finite(c->pid_Kd, DP_DOF) && dp_isfinite(c->pid_ff);
}

/*
 * Validation order: NULL -> INVAL; any non-finite real -> NANINF; then every range of dp_law.h -> INVAL.
 * Mode-specific fields are range-checked when their mode uses them (phidot_delta: REGULARISED; phidot_tau_s:
 * DIFF; theta_delta: REGULARISED; nitsm_*: kind NITSM; pid_*: kind PID) and only required finite otherwise. The
 * paper's fields are range-checked for every kind (a PID configuration keeps valid paper gains). Pure.
 */
dp_status_t dp_law_check_cfg(const dp_law_cfg_t *cfg)
{
    const dp_real_t one = DP_R(1.0);
    const dp_real_t hundred = DP_R(100.0);

    if (cfg == NULL) {
        return DP_ERR_INVAL;
    }
    if (!cfg_finite(cfg)) {
        return DP_ERR_NANINF;
    }
    if (cfg->kind != DP_LAW_FTC && cfg->kind != DP_LAW_SFTC && cfg->kind != DP_LAW_NITSM && cfg->kind != DP_LAW_PID) {
        return DP_ERR_INVAL;
    }
    if (cfg->phidot_mode != DP_PHIDOT_PRINTED && cfg->phidot_mode != DP_PHIDOT_REGULARISED &&
        cfg->phidot_mode != DP_PHIDOT_DIFF) {
        return DP_ERR_INVAL;
    }
    if (cfg->theta_mode != DP_THETA_PRINTED && cfg->theta_mode != DP_THETA_REGULARISED &&
        cfg->theta_mode != DP_THETA_OFF) {
        return DP_ERR_INVAL;
    }
    if (cfg->nitsm_sign != DP_NITSM_CORRECTED && cfg->nitsm_sign != DP_NITSM_PRINTED) {
        return DP_ERR_INVAL;
    }
    if (!vec_pos(cfg->K1, hundred) || !dp_vin(cfg->eps1, DP_R(0.0), hundred) || !(cfg->r1 > DP_R(0.0)) ||
        !(cfg->r1 <= one) || !dp_vin(cfg->lambda, DP_R(0.0), hundred) || !(cfg->rho > DP_R(0.0)) ||
        !(cfg->rho <= one) || !vec_pos(cfg->K2, hundred) || !dp_vin(cfg->eps2, DP_R(0.0), hundred) ||
        !(cfg->r2 > DP_R(0.0)) || !(cfg->r2 <= one) || !vec_pos(cfg->tau_max, DP_LAW_TAU_MAX) ||
        !vec_pos(cfg->int_max, DP_LAW_INT_MAX)) {
        return DP_ERR_INVAL;
    }
    if (cfg->phidot_mode == DP_PHIDOT_REGULARISED && !vec_pos(cfg->phidot_delta, DP_REAL_MAX)) {
        return DP_ERR_INVAL;
    }
    if (cfg->phidot_mode == DP_PHIDOT_DIFF && !(cfg->phidot_tau_s >= DP_R(0.0))) {
        return DP_ERR_INVAL;
    }
    if (cfg->theta_mode == DP_THETA_REGULARISED && !vec_pos(cfg->theta_delta, DP_REAL_MAX)) {
        return DP_ERR_INVAL;
    }
    if (cfg->kind == DP_LAW_NITSM &&
        (!dp_vin(cfg->nitsm_k1, DP_R(0.0), hundred) || !dp_vin(cfg->nitsm_k2, DP_R(0.0), hundred) ||
         !dp_vin(cfg->nitsm_k3, DP_R(0.0), hundred) || !vec_pos(cfg->nitsm_k4, hundred))) {
        return DP_ERR_INVAL;
    }
    if (cfg->kind == DP_LAW_PID &&
        (!dp_vin(cfg->pid_Kp, DP_R(0.0), DP_LAW_GAIN_MAX) || !dp_vin(cfg->pid_Ki, DP_R(0.0), DP_LAW_GAIN_MAX) ||
         !dp_vin(cfg->pid_Kd, DP_R(0.0), DP_LAW_GAIN_MAX) || !(cfg->pid_ff >= DP_R(0.0)) || !(cfg->pid_ff <= one))) {
        return DP_ERR_INVAL;
    }
    return DP_OK;
}

dp_status_t dp_law_init(dp_law_t *self, const dp_law_cfg_t *cfg, const dp_model_t *model)
{
    dp_status_t st;

    if (self == NULL || cfg == NULL || model == NULL) {
        return DP_ERR_INVAL;
    }
    st = dp_law_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    self->cfg = *cfg;
    self->model = model;
    self->n_theta_reg = 0u;
    self->n_phidot_reg = 0u;
    self->n_tau_clamped = 0u;
    self->n_int_clamped = 0u;
    self->n_rejected = 0u;
    dp_law_reset(self);
    return DP_OK;
}

/* Clamp each element of x to [-m_i, m_i] (retune: a lowered clamp applies at once). */
static void law_clamp3(dp_vec3_t x, const dp_vec3_t m)
{
    int i;
    for (i = 0; i < DP_DOF; ++i) {
        x[i] = dp_sat(x[i], -m[i], m[i]);
    }
}

dp_status_t dp_law_retune(dp_law_t *self, const dp_law_cfg_t *cfg)
{
    dp_status_t st;

    if (self == NULL || cfg == NULL) {
        return DP_ERR_INVAL;
    }
    st = dp_law_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    if (cfg->kind != self->cfg.kind || cfg->phidot_mode != self->cfg.phidot_mode ||
        cfg->theta_mode != self->cfg.theta_mode || cfg->nitsm_sign != self->cfg.nitsm_sign) {
        return DP_ERR_COLD;
    }
    self->cfg = *cfg;
    /* derived: the states live inside the new clamps (eq. 32 / 47 integrals, NITSM tau_s) */
    law_clamp3(self->int_sgn, cfg->int_max);
    law_clamp3(self->nitsm_int, cfg->int_max);
    law_clamp3(self->tau_s, cfg->tau_max);
    law_clamp3(self->pid_z, cfg->int_max);
    return DP_OK;
}

void dp_law_reset(dp_law_t *self)
{
    if (self == NULL) {
        return;
    }
    dp_vzero(self->int_sgn);
    dp_vzero(self->phi_prev);
    dp_vzero(self->phi_dot_filt);
    self->have_prev = 0;
    dp_vzero(self->tau_s);
    dp_vzero(self->nitsm_int);
    dp_vzero(self->pid_z);
}

/* w = -K1 e_eta - eps1 sgn^r1(e_eta) + eta_d_dot (the bracket of eq. 27). 3 pow. */
static void law_w(const dp_law_cfg_t *cfg, const dp_vec3_t e_eta, const dp_vec3_t eta_d_dot, dp_vec3_t w)
{
    int i;
    for (i = 0; i < DP_DOF; ++i) {
        /* w = -K1 e_eta - eps1 sgn^r1(e_eta) + eta_d_dot */
        w[i] = -cfg->K1[i] * e_eta[i] - cfg->eps1[i] * dp_sgnr(e_eta[i], cfg->r1) + eta_d_dot[i];
    }
}

/*
 * eq. (27), the one implementation (dp_law_virtual and dp_law_compute): w is the bracket (law_w), c, s the cos and
 * sin of psi. Pure.
 */
static void law_phi(dp_real_t c, dp_real_t s, const dp_vec3_t w, dp_vec3_t phi)
{
    /* phi = J^T(psi) w                                                                   (eq. 27) */
    phi[0] = c * w[0] + s * w[1];
    phi[1] = -s * w[0] + c * w[1];
    phi[2] = w[2];
}

/*
 * eq. (27). Cost: 3 pow, one sin/cos pair. Pure.
 */
void dp_law_virtual(const dp_law_cfg_t *cfg, dp_real_t psi_rad, const dp_vec3_t e_eta, const dp_vec3_t eta_d_dot,
                    dp_vec3_t phi)
{
    dp_vec3_t w;

    law_w(cfg, e_eta, eta_d_dot, w);
    law_phi(DP_COS(psi_rad), DP_SIN(psi_rad), w, phi);
}

/*
 * Theta of eq. (34), elementwise, per theta_mode. Returns 1 if any element differs from the printed 1/(3 s_vi):
 * REGULARISED with |s_vi| < delta_i, PRINTED with s_vi == 0 (set to 0) or |1/(3 s_vi)| > DP_LAW_THETA_MAX
 * (saturated). OFF returns 0 (Theta = 0 is the mode, not an event). Cost: 3 divisions (6 when regularised). Pure.
 */
int dp_law_theta(const dp_law_cfg_t *cfg, const dp_vec3_t s_v, dp_vec3_t theta)
{
    int reg = 0;
    int i;

    for (i = 0; i < DP_DOF; ++i) {
        const dp_real_t s = s_v[i];
        dp_real_t t;
        if (cfg->theta_mode == DP_THETA_OFF) {
            t = DP_R(0.0);
        } else if (cfg->theta_mode == DP_THETA_REGULARISED && DP_FABS(s) < cfg->theta_delta[i]) {
            const dp_real_t d = cfg->theta_delta[i];
            /* Theta_i = s / (3 delta^2), written (s / delta) / (3 delta) so that delta^2 cannot underflow */
            t = (s / d) / (DP_R(3.0) * d);
            reg = 1;
        } else if (s > DP_R(0.0) || s < DP_R(0.0)) {
            /* Theta_i = 1 / (3 s_vi)                                                         (eq. 34) */
            t = DP_R(1.0) / (DP_R(3.0) * s);
        } else {
            /* s_vi == 0: the printed 1/s_vi has no limit; 0 keeps tau_1 finite */
            t = DP_R(0.0);
            reg = 1;
        }
        if (t > DP_LAW_THETA_MAX) {
            t = DP_LAW_THETA_MAX;
            reg = 1;
        } else if (t < -DP_LAW_THETA_MAX) {
            t = -DP_LAW_THETA_MAX;
            reg = 1;
        }
        theta[i] = t;
    }
    return reg;
}

/*
 * Analytic phi_dot (PRINTED / REGULARISED), eq. (27) differentiated along eq. (26):
 *   phi = J^T(psi) w,  w = -K1 e - eps1 sgn^r1(e) + eta_d_dot
 *   phi_dot = r dJ^T/dpsi w + J^T w_dot,   w_dot = -K1 e_dot - eps1 slope(e) e_dot + eta_d_ddot,
 *   e_dot = J(psi) nu - eta_d_dot                                                          (eq. 26)
 * c, s: cos, sin of psi; w: the bracket of eq. (27) at this sample. Returns 1 if the floor (REGULARISED) or the
 * slope cap (PRINTED) acted. 3 pow.
 */
static int law_phidot_analytic(const dp_law_cfg_t *cfg, dp_real_t c, dp_real_t s, const dp_vec3_t nu,
                               const dp_vec3_t e_eta, const dp_vec3_t w, const dp_vec3_t eta_d_dot,
                               const dp_vec3_t eta_d_ddot, dp_vec3_t phi_dot)
{
    dp_vec3_t e_dot;
    dp_vec3_t w_dot;
    const dp_real_t r = nu[2];
    int reg = 0;
    int i;

    /* e_dot = J(psi) nu - eta_d_dot                                                          (eq. 26) */
    e_dot[0] = c * nu[0] - s * nu[1] - eta_d_dot[0];
    e_dot[1] = s * nu[0] + c * nu[1] - eta_d_dot[1];
    e_dot[2] = nu[2] - eta_d_dot[2];
    for (i = 0; i < DP_DOF; ++i) {
        dp_real_t slope;
        if (cfg->phidot_mode == DP_PHIDOT_REGULARISED) {
            /* slope = r1 max(|e|, delta)^(r1 - 1)   (D-LAW-1) */
            slope = dp_sgnr_slope(e_eta[i], cfg->r1, cfg->phidot_delta[i]);
            if (cfg->r1 < DP_R(1.0) && DP_FABS(e_eta[i]) < cfg->phidot_delta[i] && cfg->eps1[i] > DP_R(0.0)) {
                reg = 1;
            }
        } else {
            /* slope = r1 |e|^(r1 - 1)   (printed; DP_REAL_MAX at e == 0) */
            slope = dp_sgnr_slope(e_eta[i], cfg->r1, DP_R(0.0));
        }
        if (slope > DP_LAW_SLOPE_CAP) {
            slope = DP_LAW_SLOPE_CAP;
            if (cfg->eps1[i] > DP_R(0.0)) {
                reg = 1;
            }
        }
        /* w_dot = -K1 e_dot - eps1 r1 |e|^(r1-1) e_dot + eta_d_ddot */
        w_dot[i] = -cfg->K1[i] * e_dot[i] - (cfg->eps1[i] * slope) * e_dot[i] + eta_d_ddot[i];
    }
    /* phi_dot = r [[-s, c, 0], [-c, -s, 0], [0, 0, 0]] w + [[c, s, 0], [-s, c, 0], [0, 0, 1]] w_dot */
    phi_dot[0] = r * (-s * w[0] + c * w[1]) + (c * w_dot[0] + s * w_dot[1]);
    phi_dot[1] = r * (-c * w[0] - s * w[1]) + (-s * w_dot[0] + c * w_dot[1]);
    phi_dot[2] = w_dot[2];
    return reg;
}

/* Clamp x to [-m, m]; NaN -> 0. Sets *flag when the value changed. */
static dp_real_t law_clamp(dp_real_t x, dp_real_t m, int *flag)
{
    if (x > m) {
        *flag = 1;
        return m;
    }
    if (x < -m) {
        *flag = 1;
        return -m;
    }
    if (!(x <= m && x >= -m)) {
        *flag = 1;
        return DP_R(0.0);
    }
    return x;
}

/*
 * The DP PID (kind PID, D-LAW-6; Fossen 2011, section 12.2.6), with the bias feed-forward:
 *   e = eta - eta_d (e_psi wrapped),  e_v = nu - R^T(psi) eta_d_dot  (= nu for station keeping)
 *   tau_c = -R^T(psi) (Kp e + Ki z) - Kd e_v - g_ff R^T(psi) b_hat,  clamped to +-tau_max
 * c, s: cos, sin of psi; sig->e_eta already holds e. Signals of the paper's law that PID has no use for are 0;
 * s_v carries z, phi the desired body velocity R^T eta_d_dot, tau0 the feedback and tau1 the feed-forward.
 * Cost: about 40 multiply-adds. Pure.
 */
static void law_pid(const dp_law_t *self, const dp_law_in_t *in, dp_real_t c, dp_real_t s, dp_law_signals_t *sig)
{
    const dp_law_cfg_t *cfg = &self->cfg;
    dp_vec3_t p;
    int tau_clamped = 0;
    int i;

    /* phi = R^T(psi) eta_d_dot,  e_v = nu - phi */
    law_phi(c, s, in->eta_d_dot, sig->phi);
    dp_vsub(sig->e_v, in->nu, sig->phi);
    dp_vcopy(sig->e_v_tilde, sig->e_v);
    dp_vzero(sig->phi_dot);
    dp_vzero(sig->theta);
    dp_vzero(sig->e_v_dot);
    dp_vzero(sig->sg_e_v);
    dp_vcopy(sig->s_v, self->pid_z);
    for (i = 0; i < DP_DOF; ++i) {
        /* p = Kp e + Ki z   (earth frame) */
        p[i] = cfg->pid_Kp[i] * sig->e_eta[i] + cfg->pid_Ki[i] * self->pid_z[i];
    }
    /* tau0 = -R^T(psi) p - Kd e_v */
    law_phi(c, s, p, sig->tau0);
    /* tau1 = -g_ff R^T(psi) b_hat   (dp_nav: M nu_dot = -D nu + R^T b + tau, so -R^T b_hat cancels the bias) */
    law_phi(c, s, in->b_hat, sig->tau1);
    for (i = 0; i < DP_DOF; ++i) {
        sig->tau0[i] = -sig->tau0[i] - cfg->pid_Kd[i] * sig->e_v[i];
        sig->tau1[i] = -cfg->pid_ff * sig->tau1[i];
        /* tau_c = tau0 + tau1, safety clamp |tau_c_i| <= tau_max_i */
        sig->tau_c[i] = law_clamp(sig->tau0[i] + sig->tau1[i], cfg->tau_max[i], &tau_clamped);
    }
    sig->tau_clamped = tau_clamped;
    sig->theta_reg = 0;
    sig->phidot_reg = 0;
    sig->int_hold = 0;
}

/*
 * Conditional integration (D-LAW-6): r_e = R(psi) r is the residual in the earth frame of z; the integral step
 * -Ki_i e_i dt adds to the command along r_e,i (winds up) when r_e,i e_i < 0 (Ki_i >= 0). Pure.
 */
int dp_law_pid_hold(const dp_law_signals_t *sig, dp_real_t psi_rad, const dp_vec3_t residual)
{
    const dp_real_t c = DP_COS(psi_rad);
    const dp_real_t s = DP_SIN(psi_rad);
    dp_vec3_t r_e;
    int mask = 0;
    int i;

    /* r_e = R(psi) r */
    r_e[0] = c * residual[0] - s * residual[1];
    r_e[1] = s * residual[0] + c * residual[1];
    r_e[2] = residual[2];
    for (i = 0; i < DP_DOF; ++i) {
        if (r_e[i] * sig->e_eta[i] < DP_R(0.0)) {
            mask |= 1 << i;
        }
    }
    return mask;
}

/*
 * One evaluation of the configured law; see dp_law.h for the equations. Pure (self is const).
 * Cost: at most 12 pow (FTC/SFTC; NITSM 6), one sin/cos pair, 3 atan (FTC/SFTC), at most 9 divisions (Theta,
 * DIFF), four 3x3 mat-vec. Never writes Inf or NaN for finite inputs (guards above).
 */
void dp_law_compute(const dp_law_t *self, const dp_law_in_t *in, dp_law_signals_t *sig)
{
    const dp_law_cfg_t *cfg = &self->cfg;
    const dp_model_t *mdl = self->model;
    const dp_real_t *eta = in->eta;
    const dp_real_t *nu = in->nu;
    const dp_real_t *eta_d = in->eta_d;
    const dp_real_t *eta_d_dot = in->eta_d_dot;
    const dp_real_t *s_do = in->s_do;
    const dp_real_t *d_hat = in->d_hat;
    const dp_real_t dt_s = in->dt_s;
    const dp_real_t psi = eta[2];
    const dp_real_t c = DP_COS(psi);
    const dp_real_t s = DP_SIN(psi);
    dp_vec3_t w;
    dp_vec3_t chi_eff;
    dp_vec3_t Dnu;
    dp_vec3_t tmp;
    dp_vec3_t Mtmp;
    int phidot_reg = 0;
    int tau_clamped = 0;
    int i;

    /* e_eta = eta - eta_d, e_psi wrapped to [-pi, pi)                                        (eq. 25) */
    sig->e_eta[0] = eta[0] - eta_d[0];
    sig->e_eta[1] = eta[1] - eta_d[1];
    sig->e_eta[2] = dp_wrap_pi(eta[2] - eta_d[2]);
    if (cfg->kind == DP_LAW_PID) {
        law_pid(self, in, c, s, sig);
        return;
    }

    /* phi = J^T(psi) w,  w = -K1 e_eta - eps1 sgn^r1(e_eta) + eta_d_dot                      (eq. 27) */
    law_w(cfg, sig->e_eta, eta_d_dot, w);
    law_phi(c, s, w, sig->phi);

    /* phi_dot: analytic (PRINTED / REGULARISED) or filtered backward difference (DIFF)       (D-LAW-1) */
    if (cfg->phidot_mode == DP_PHIDOT_DIFF) {
        if (self->have_prev && dp_isfinite(dt_s) && dt_s > DP_R(0.0)) {
            /* a = dt / (tau_s + dt): backward-Euler discretised first-order low-pass */
            const dp_real_t a = dt_s / (cfg->phidot_tau_s + dt_s);
            for (i = 0; i < DP_DOF; ++i) {
                /* y_k = y_{k-1} + a ((phi_k - phi_{k-1}) / dt - y_{k-1}) */
                const dp_real_t raw = (sig->phi[i] - self->phi_prev[i]) / dt_s;
                sig->phi_dot[i] = self->phi_dot_filt[i] + a * (raw - self->phi_dot_filt[i]);
            }
        } else {
            /* first step after reset: no previous phi */
            dp_vzero(sig->phi_dot);
        }
    } else {
        phidot_reg = law_phidot_analytic(cfg, c, s, nu, sig->e_eta, w, eta_d_dot, in->eta_d_ddot, sig->phi_dot);
    }
    for (i = 0; i < DP_DOF; ++i) {
        sig->phi_dot[i] = law_clamp(sig->phi_dot[i], DP_LAW_PHIDOT_MAX, &phidot_reg);
    }

    /* e_v = nu - phi                                                                         (eq. 28) */
    dp_vsub(sig->e_v, nu, sig->phi);
    /* chi is used by FTC only; SFTC (eq. 46) and NITSM (eq. 47) take chi = 0 */
    if (cfg->kind == DP_LAW_FTC) {
        dp_vcopy(chi_eff, in->chi);
    } else {
        dp_vzero(chi_eff);
    }
    /* e_v_tilde = e_v - chi                                                                  (eq. 30) */
    dp_vsub(sig->e_v_tilde, sig->e_v, chi_eff);
    dp_mat3_mul_vec(Dnu, mdl->D, nu);

    if (cfg->kind == DP_LAW_NITSM) {
        /* e_v_dot = M^-1 (tau_T - D nu + d_hat) - phi_dot     (model estimate, D-NITSM-2) */
        for (i = 0; i < DP_DOF; ++i) {
            tmp[i] = in->tau_T[i] - Dnu[i] + d_hat[i];
        }
        dp_mat3_mul_vec(Mtmp, mdl->Minv, tmp);
        for (i = 0; i < DP_DOF; ++i) {
            sig->e_v_dot[i] = Mtmp[i] - sig->phi_dot[i];
            /* sigma = e_v_dot + k4 e_v + k3 int_0^t (e_v_dot + k4 e_v) + s_do                 (eq. 47) */
            sig->s_v[i] = sig->e_v_dot[i] + cfg->nitsm_k4[i] * sig->e_v[i] + cfg->nitsm_k3[i] * self->nitsm_int[i] +
                          s_do[i];
        }
        dp_vzero(sig->theta);
        dp_vzero(sig->sg_e_v);
        sig->theta_reg = 0;
        /* tau_c = D nu + M phi_dot + tau_s - d_hat                                           (eq. 47) */
        dp_mat3_mul_vec(Mtmp, mdl->M, sig->phi_dot);
        for (i = 0; i < DP_DOF; ++i) {
            sig->tau0[i] = self->tau_s[i];
            sig->tau1[i] = Dnu[i] + Mtmp[i] - d_hat[i];
        }
    } else {
        dp_vec3_t Je_v;
        dp_vec3_t Mt0;
        dp_real_t q;
        dp_vzero(sig->e_v_dot);
        for (i = 0; i < DP_DOF; ++i) {
            /* s_v = e_v_tilde + lambda int_0^t sgn^rho(e_v_tilde) + s_do                        (eq. 32) */
            sig->s_v[i] = sig->e_v_tilde[i] + cfg->lambda[i] * self->int_sgn[i] + s_do[i];
        }
        sig->theta_reg = dp_law_theta(cfg, sig->s_v, sig->theta);
        /* tau_0 = -M K2 s_v - M eps2 sgn^r2(s_v) = -M (K2 s_v + eps2 sgn^r2(s_v))                (eq. 34) */
        for (i = 0; i < DP_DOF; ++i) {
            tmp[i] = cfg->K2[i] * sig->s_v[i] + cfg->eps2[i] * dp_sgnr(sig->s_v[i], cfg->r2);
        }
        dp_mat3_mul_vec(Mt0, mdl->M, tmp);
        /* q = e_eta^T J(psi) e_v (scalar) */
        Je_v[0] = c * sig->e_v[0] - s * sig->e_v[1];
        Je_v[1] = s * sig->e_v[0] + c * sig->e_v[1];
        Je_v[2] = sig->e_v[2];
        q = dp_vdot(sig->e_eta, Je_v);
        /* tau_1 = D nu - d_hat + M [phi_dot - lambda sgn^rho(e_v_tilde) - K_chi atan(chi)] - Theta q  (eq. 34) */
        for (i = 0; i < DP_DOF; ++i) {
            sig->sg_e_v[i] = dp_sgnr(sig->e_v_tilde[i], cfg->rho);
            tmp[i] = sig->phi_dot[i] - cfg->lambda[i] * sig->sg_e_v[i] - in->K_chi[i] * DP_ATAN(chi_eff[i]);
        }
        dp_mat3_mul_vec(Mtmp, mdl->M, tmp);
        for (i = 0; i < DP_DOF; ++i) {
            sig->tau0[i] = -Mt0[i];
            sig->tau1[i] = Dnu[i] - d_hat[i] + Mtmp[i] - sig->theta[i] * q;
        }
    }
    /* tau_c = tau_0 + tau_1, safety clamp |tau_c_i| <= tau_max_i                             (eq. 34) */
    for (i = 0; i < DP_DOF; ++i) {
        sig->tau_c[i] = law_clamp(sig->tau0[i] + sig->tau1[i], cfg->tau_max[i], &tau_clamped);
    }
    sig->tau_clamped = tau_clamped;
    sig->phidot_reg = phidot_reg;
    sig->int_hold = 0;
}

/* Forward-Euler integral state with clamp: x += dt f, |x| <= m. Returns 1 if the clamp acted. */
static int law_integrate(dp_real_t *x, dp_real_t f, dp_real_t dt_s, dp_real_t m)
{
    int flag = 0;
    *x = law_clamp(*x + dt_s * f, m, &flag);
    return flag;
}

/*
 * Advance the states from the signals of this sample (forward Euler):
 *   FTC/SFTC: I_{k+1} = I_k + dt sgn^rho(e_v_tilde)  (sig->sg_e_v, from dp_law_compute)       (eq. 32)
 *   NITSM:    tau_s_{k+1} = tau_s_k + dt M [-+k1 sigma - k2 sgn(sigma) - k3 (e_v_dot + k4 e_v) - k4 e_v_dot]
 *             J_{k+1} = J_k + dt (e_v_dot + k4 e_v)                                            (eq. 47)
 *   PID:      z_{k+1} = z_k + dt e_k, z_i held where bit i of sig->int_hold is set      (D-LAW-6)
 *   DIFF:     phi_prev = phi, filter = phi_dot, have_prev = 1.
 * Clamps: integrals (PID z included) to +-int_max, tau_s to +-tau_max (D-NITSM-2), counted once per step in
 * n_int_clamped.
 * Counts the sig flags. Rejected (nothing changes, n_rejected counted): NULL sig, dt_s not in (0, +inf), a
 * non-finite signal used here. Cost: no pow (FTC/SFTC integrate sig->sg_e_v), one 3x3 mat-vec (NITSM).
 */
dp_status_t dp_law_update(dp_law_t *self, const dp_law_signals_t *sig, dp_real_t dt_s)
{
    const dp_law_cfg_t *cfg;
    int clamped = 0;
    int i;

    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    if (sig == NULL || !dp_isfinite(dt_s) || !(dt_s > DP_R(0.0))) {
        dp_count(&self->n_rejected);
        return DP_ERR_INVAL;
    }
    if (!dp_all_finite(sig->phi, DP_DOF) || !dp_all_finite(sig->phi_dot, DP_DOF) ||
        !dp_all_finite(sig->e_v, DP_DOF) || !dp_all_finite(sig->e_v_tilde, DP_DOF) ||
        !dp_all_finite(sig->s_v, DP_DOF) || !dp_all_finite(sig->e_v_dot, DP_DOF) ||
        !dp_all_finite(sig->sg_e_v, DP_DOF) ||
        (self->cfg.kind == DP_LAW_PID && !dp_all_finite(sig->e_eta, DP_DOF))) {
        dp_count(&self->n_rejected);
        return DP_ERR_NANINF;
    }
    cfg = &self->cfg;
    if (cfg->kind == DP_LAW_NITSM) {
        dp_vec3_t g;
        dp_vec3_t Mg;
        const dp_real_t k1_sign = (cfg->nitsm_sign == DP_NITSM_PRINTED) ? DP_R(1.0) : DP_R(-1.0);
        for (i = 0; i < DP_DOF; ++i) {
            const dp_real_t w = sig->e_v_dot[i] + cfg->nitsm_k4[i] * sig->e_v[i];
            /* M^-1 tau_s_dot = -+k1 sigma - k2 sgn(sigma) - k3 (e_v_dot + k4 e_v) - k4 e_v_dot   (eq. 47, D-NITSM-1) */
            g[i] = k1_sign * cfg->nitsm_k1[i] * sig->s_v[i] - cfg->nitsm_k2[i] * dp_sgn(sig->s_v[i]) -
                   cfg->nitsm_k3[i] * w - cfg->nitsm_k4[i] * sig->e_v_dot[i];
            /* int_0^t (e_v_dot + k4 e_v) */
            clamped |= law_integrate(&self->nitsm_int[i], w, dt_s, cfg->int_max[i]);
        }
        dp_mat3_mul_vec(Mg, self->model->M, g);
        for (i = 0; i < DP_DOF; ++i) {
            clamped |= law_integrate(&self->tau_s[i], Mg[i], dt_s, cfg->tau_max[i]);
        }
    } else if (cfg->kind == DP_LAW_PID) {
        for (i = 0; i < DP_DOF; ++i) {
            if ((sig->int_hold & (1 << i)) == 0) {
                /* z = int_0^t e dt, |z_i| <= int_max_i   (anti-windup: clamped, and held by dp_law_pid_hold) */
                clamped |= law_integrate(&self->pid_z[i], sig->e_eta[i], dt_s, cfg->int_max[i]);
            }
        }
    } else {
        for (i = 0; i < DP_DOF; ++i) {
            /* int_0^t sgn^rho(e_v_tilde)                                                          (eq. 32) */
            clamped |= law_integrate(&self->int_sgn[i], sig->sg_e_v[i], dt_s, cfg->int_max[i]);
        }
    }
    if (cfg->phidot_mode == DP_PHIDOT_DIFF) {
        dp_vcopy(self->phi_prev, sig->phi);
        dp_vcopy(self->phi_dot_filt, sig->phi_dot);
        self->have_prev = 1;
    }
    if (clamped) {
        dp_count(&self->n_int_clamped);
    }
    if (sig->theta_reg) {
        dp_count(&self->n_theta_reg);
    }
    if (sig->phidot_reg) {
        dp_count(&self->n_phidot_reg);
    }
    if (sig->tau_clamped) {
        dp_count(&self->n_tau_clamped);
    }
    return DP_OK;
}
