/**
 * @file dp_ctrl.c
 * @brief The control step of holdfast: nav in -> observer -> law -> ADS -> allocator -> thruster commands out.
 *
 * Zhang et al., JMSE 2022, 10, 1034, Figure 2 (structure of the DP system). The equations themselves live in the
 * modules this file chains: dp_observer.c (7, 8, 16), dp_law.c (25-34, 46, 47), dp_ads.c (29, 30),
 * dp_alloc.c (42-44). This file owns only the order, the input validation and the safe command.
 *
 * WAVE_FILTER mode (dp_nav.h, not in the paper): the navigation estimator runs after tau_T is formed and before the
 * observer; the observer and the law then take eta_hat, nu_hat where the paper has the measured eta, nu
 * (docs/deviations.md D-NAV-3). MEASURED mode calls exactly what it called before the estimator existed.
 *
 * tau_T (the "thruster system's actual control vector" of eq. 1) is taken from thruster feedback, B(alpha_fb) f_fb
 * over the available thrusters, for both the observer (eq. 7) and the ADS (eq. 29); with allocation off it is the
 * previous tau_c (section 4.1: tau_T = tau_c). See docs/deviations.md D-CTRL-1.
 *
 * Phase marks: DP_PHASE_MARK(id) is empty unless a measurement build defines it (tools/wcet), so the marks cost
 * nothing in a production build.
 */
#include "dp_ctrl.h"
#include "dp_math.h"
#include "dp_phase.h"

#include <string.h>

/** Upper ends of the accepted input limits (dp_ctrl_limits_t); the node's parameter table uses the same. */
#define DP_CTRL_POS_ERR_MAX_M DP_R(1.0e5)
#define DP_CTRL_SPEED_MAX_M_S DP_R(100.0)
#define DP_CTRL_YAW_RATE_MAX_RAD_S DP_R(10.0)
#define DP_CTRL_ANGLE_MAX_RAD DP_R(1.0e5)

/*
 * Host bound, both variants. 9728 B (9.5 KiB) since the estimator's velocity aiding (D-NAV-14); 9216 B (9 KiB)
 * since the consequence analysis (dp_conseq_t); 8448 B (8 KiB + 256 B)
 * before it, since the allocator's kinds, bias and hold (D-ALLOC-9/10)
 * joined the nav estimator: the double build (host reference only, never on a target) needs 8240 B; the target's
 * float state is held to its own budget (firmware/port/cortex-m/dp_sizes.c, tools/wcet/budget.toml).
 */
DP_STATIC_ASSERT(sizeof(dp_ctrl_t) <= 9728u, ctrl_state_fits_9k5);

/* ---------------------------------------------------------------------------------------------------------------- */

static uint32_t thr_mask(uint8_t n_thr)
{
    return (n_thr >= 32u) ? 0xFFFFFFFFu : ((1u << n_thr) - 1u);
}

static int rel_equal(dp_real_t a, dp_real_t b)
{
    return DP_FABS(a - b) <= DP_R(1e-6) * (DP_FABS(a) + DP_FABS(b));
}

static dp_status_t check_limits(const dp_ctrl_limits_t *lim)
{
    const dp_real_t v[4] = {lim->pos_err_max_m, lim->speed_max_m_s, lim->yaw_rate_max_rad_s, lim->angle_max_rad};
    if (!dp_all_finite(v, 4u)) {
        return DP_ERR_NANINF;
    }
    if (!(lim->pos_err_max_m > DP_R(0.0)) || (lim->pos_err_max_m > DP_CTRL_POS_ERR_MAX_M) ||
        !(lim->speed_max_m_s > DP_R(0.0)) || (lim->speed_max_m_s > DP_CTRL_SPEED_MAX_M_S) ||
        !(lim->yaw_rate_max_rad_s > DP_R(0.0)) || (lim->yaw_rate_max_rad_s > DP_CTRL_YAW_RATE_MAX_RAD_S) ||
        !(lim->angle_max_rad >= DP_PI) || (lim->angle_max_rad > DP_CTRL_ANGLE_MAX_RAD)) {
        return DP_ERR_INVAL;
    }
    return DP_OK;
}

/*
 * The explicit Euler step of eq. (7) moves s_do by dt M^-1 eps0 sgn^r(s_do) per period (diagonal part). With
 * c_i = dt eps0_i (M^-1)_ii <= 1 the overshoot band of that term is |s_do_i| <= (c_i / 2)^(1 / (1 - r)) < 1 m/s
 * (rad/s) for r < 1, and for r = 1 the step is a contraction; above it (r = 1, c_i > 2) xi diverges
 * geometrically. Refused: c_i > 1 for an observer that runs (D-OBS-6). Cost: 3 multiplies.
 */
static dp_status_t check_obs_step(const dp_model_t *model, const dp_obs_cfg_t *obs, dp_real_t dt_s)
{
    int i;
    if (obs->kind == DP_OBS_NONE) {
        return DP_OK;
    }
    for (i = 0; i < DP_DOF; ++i) {
        /* c_i = dt eps0_i (M^-1)_ii <= 1 */
        if (dt_s * obs->eps0[i] * DP_FABS(model->Minv[i][i]) > DP_R(1.0)) {
            return DP_ERR_INVAL;
        }
    }
    return DP_OK;
}

/*
 * Validation of everything but the model, whose M^-1 (computed by the caller from cfg->model) the observer's step
 * bound needs. Order of the first error: dt / alloc_enable, limits, (model), observer, observer step, law, ADS,
 * consequence analysis, allocator.
 */
static dp_status_t check_modules(const dp_ctrl_cfg_t *cfg, const dp_model_t *model)
{
    dp_status_t st = dp_nav_check(&cfg->nav, model, cfg->dt_s);
    if (st == DP_OK) {
        st = dp_obs_check_cfg(&cfg->obs);
    }
    if (st == DP_OK) {
        st = check_obs_step(model, &cfg->obs, cfg->dt_s);
    }
    if (st == DP_OK) {
        st = dp_law_check_cfg(&cfg->law);
    }
    if (st == DP_OK) {
        st = dp_ads_check_cfg(&cfg->ads);
    }
    if (st == DP_OK) {
        st = dp_conseq_check_cfg(&cfg->conseq, cfg->dt_s);
    }
    if ((st == DP_OK) && (cfg->alloc_enable != 0)) {
        if (!rel_equal(cfg->alloc.dt_s, cfg->dt_s)) {
            return DP_ERR_INVAL;
        }
        st = dp_alloc_check_cfg(&cfg->alloc);
    }
    return st;
}

/* dt_s, alloc_enable and the limits. */
static dp_status_t check_top(const dp_ctrl_cfg_t *cfg)
{
    if (!dp_isfinite(cfg->dt_s)) {
        return DP_ERR_NANINF;
    }
    if (!(cfg->dt_s > DP_R(0.0)) || (cfg->dt_s > DP_R(10.0)) ||
        ((cfg->alloc_enable != 0) && (cfg->alloc_enable != 1))) {
        return DP_ERR_INVAL;
    }
    return check_limits(&cfg->limits);
}

dp_status_t dp_ctrl_check_cfg(const dp_ctrl_cfg_t *cfg)
{
    dp_model_t model;
    dp_status_t st;

    if (cfg == NULL) {
        return DP_ERR_INVAL;
    }
    st = check_top(cfg);
    if (st != DP_OK) {
        return st;
    }
    model = cfg->model;
    st = dp_model_init(&model);
    if (st != DP_OK) {
        return st;
    }
    return check_modules(cfg, &model);
}

/* Feedback plausibility margin (D-ALLOC-3): |f_fb_i| <= 1.5 (f_max_i + f_fb_excess_N). A hot lowering of f_max
 * raises the margin to the largest drop (the thrust the drives report is still where the old limit let it be);
 * each accepted step brings it down by the smallest df_dn dt of the thrusters, the slowest the thrust may follow
 * the command's ramp-down; so a write of f_max below 2/3 of the running thrust does not make the feedback "out of
 * range". With f_max fixed (every paper scenario) the margin is 0. */
static dp_real_t fb_excess_after(const dp_ctrl_t *self, const dp_alloc_cfg_t *acfg)
{
    unsigned i;
    dp_real_t e = self->f_fb_excess_N;
    for (i = 0u; (i < acfg->n_thr) && (i < self->alloc.cfg.n_thr) && (i < (unsigned)DP_N_THR_MAX); ++i) {
        const dp_real_t drop = self->alloc.cfg.thr[i].f_max_N - acfg->thr[i].f_max_N;
        if (drop > e) {
            e = drop;
        }
    }
    return e;
}

static void fb_excess_step(dp_ctrl_t *self)
{
    unsigned i;
    dp_real_t rate = DP_R(0.0);
    if (!(self->f_fb_excess_N > DP_R(0.0))) {
        return;
    }
    for (i = 0u; (i < self->alloc.cfg.n_thr) && (i < (unsigned)DP_N_THR_MAX); ++i) {
        const dp_real_t dn = self->alloc.cfg.thr[i].df_dn_N_s;
        rate = ((i == 0u) || (dn < rate)) ? dn : rate;
    }
    self->f_fb_excess_N -= rate * self->dt_s;
    if (!(self->f_fb_excess_N > DP_R(0.0))) {
        self->f_fb_excess_N = DP_R(0.0);
    }
}

dp_status_t dp_ctrl_init(dp_ctrl_t *self, const dp_ctrl_cfg_t *cfg)
{
    dp_status_t st;

    if ((self == NULL) || (cfg == NULL)) {
        return DP_ERR_INVAL;
    }
    memset(self, 0, sizeof(*self));
    st = check_top(cfg);
    if (st != DP_OK) {
        return st;
    }
    self->model = cfg->model;
    st = dp_model_init(&self->model);
    if (st != DP_OK) {
        return st;
    }
    st = check_modules(cfg, &self->model);
    if (st != DP_OK) {
        return st;
    }
    /* every configuration is valid: the module inits below cannot fail */
    st = dp_nav_init(&self->nav, &cfg->nav, &self->model, cfg->dt_s);
    if (st == DP_OK) {
        st = dp_obs_init(&self->obs, &cfg->obs, &self->model);
    }
    if (st == DP_OK) {
        st = dp_law_init(&self->law, &cfg->law, &self->model);
    }
    if (st == DP_OK) {
        st = dp_ads_init(&self->ads, &cfg->ads, &self->model);
    }
    if (st == DP_OK) {
        st = dp_conseq_init(&self->conseq, &cfg->conseq, cfg->dt_s);
    }
    if ((st == DP_OK) && (cfg->alloc_enable != 0)) {
        st = dp_alloc_init(&self->alloc, &cfg->alloc, NULL, NULL);
        dp_conseq_set_thrusters(&self->conseq, &self->alloc.cfg);
    }
    if (st != DP_OK) {
        return st;
    }
    self->dt_s = cfg->dt_s;
    self->alloc_enable = cfg->alloc_enable;
    self->limits = cfg->limits;
    self->initialised = 1;
    return DP_OK;
}

/* Exact equality of two reals without ==: -Wfloat-equal. */
static int same_real(dp_real_t a, dp_real_t b)
{
    return (a <= b) && (a >= b);
}

/* Cold fields of the controller level (dp_ctrl.h table): dt_s, the model, alloc_enable. */
static int cold_differs(const dp_ctrl_t *self, const dp_ctrl_cfg_t *cfg)
{
    int i;
    int j;
    if (!same_real(self->dt_s, cfg->dt_s) || (self->alloc_enable != cfg->alloc_enable)) {
        return 1;
    }
    for (i = 0; i < DP_DOF; ++i) {
        for (j = 0; j < DP_DOF; ++j) {
            if (!same_real(self->model.M[i][j], cfg->model.M[i][j]) ||
                !same_real(self->model.D[i][j], cfg->model.D[i][j])) {
                return 1;
            }
        }
    }
    return ((uint8_t)cfg->nav.mode != self->nav.mode) || (cfg->obs.kind != self->obs.cfg.kind) || (cfg->law.kind != self->law.cfg.kind) ||
           (cfg->law.phidot_mode != self->law.cfg.phidot_mode) || (cfg->law.theta_mode != self->law.cfg.theta_mode) ||
           (cfg->law.nitsm_sign != self->law.cfg.nitsm_sign) || (cfg->ads.enable != self->ads.cfg.enable);
}

/*
 * All checks first (nothing changes on error), then each module's retune, which applies its hot fields and
 * re-derives what they invalidate (PX4's parameters_updated pattern): the module retunes cannot fail here because
 * their configurations were validated and their cold fields compared above, except the allocator's geometry,
 * which dp_alloc_retune compares itself before it changes anything (and which is applied first for that reason).
 * Cost: dp_ctrl_check_cfg (one 3x3 inverse of the new M) plus one 3x3 pseudo-inverse when allocating.
 */
dp_status_t dp_ctrl_retune(dp_ctrl_t *self, const dp_ctrl_cfg_t *cfg)
{
    dp_status_t st;

    if ((self == NULL) || (cfg == NULL)) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    /* validation first (an invalid value is reported as such, cold or not), then the cold fields */
    st = dp_ctrl_check_cfg(cfg);
    if (st != DP_OK) {
        return st;
    }
    if (cold_differs(self, cfg)) {
        return DP_ERR_COLD;
    }
    if (cfg->alloc_enable != 0) {
        const dp_real_t excess = fb_excess_after(self, &cfg->alloc); /* against the limits still in force */
        st = dp_alloc_retune(&self->alloc, &cfg->alloc);
        if (st != DP_OK) {
            return st; /* DP_ERR_COLD: geometry; nothing has changed yet */
        }
        self->f_fb_excess_N = excess;
        dp_conseq_set_thrusters(&self->conseq, &self->alloc.cfg); /* derived: the reach follows f_min, f_max */
    }
    (void)dp_nav_retune(&self->nav, &cfg->nav);
    (void)dp_obs_retune(&self->obs, &cfg->obs);
    (void)dp_law_retune(&self->law, &cfg->law);
    (void)dp_ads_retune(&self->ads, &cfg->ads);
    (void)dp_conseq_retune(&self->conseq, &cfg->conseq);
    self->limits = cfg->limits;
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */

static uint8_t n_thr_of(const dp_ctrl_t *self)
{
    return (self->alloc_enable != 0) ? self->alloc.cfg.n_thr : 0u;
}

static int wave_filter(const dp_ctrl_t *self)
{
    return self->nav.mode == (uint8_t)DP_NAV_MODE_WAVE_FILTER;
}

static uint32_t meas_flags_of(const dp_ctrl_t *self, const dp_ctrl_in_t *in)
{
    return wave_filter(self) ? in->meas_flags : (DP_MEAS_POS | DP_MEAS_HDG | DP_MEAS_VEL);
}

/** Finite check of every input the step reads (MEASURED: all of eta, nu; WAVE_FILTER: the flagged fields). */
static int inputs_finite(const dp_ctrl_t *self, const dp_ctrl_in_t *in)
{
    const uint8_t n = n_thr_of(self);
    const uint32_t mf = meas_flags_of(self, in);
    return (((mf & DP_MEAS_POS) == 0u) || dp_all_finite(in->eta, 2u)) &&
           (((mf & DP_MEAS_HDG) == 0u) || dp_isfinite(in->eta[2])) &&
           (((mf & DP_MEAS_VEL) == 0u) || dp_all_finite(in->nu, DP_DOF)) && dp_all_finite(in->eta_d, DP_DOF) &&
           dp_all_finite(in->eta_d_dot, DP_DOF) && dp_all_finite(in->eta_d_ddot, DP_DOF) &&
           dp_all_finite(in->f_fb_N, n) && dp_all_finite(in->alpha_fb_rad, n);
}

/**
 * Range check of finite inputs against cfg.limits (eta_d_ddot: |a| dt <= the rate limit) and the thrusters'
 * magnitude limits (feedback up to 1.5 (f_max + f_fb_excess_N), the margin falling after a lowered f_max).
 */
static int inputs_in_range(const dp_ctrl_t *self, const dp_ctrl_in_t *in)
{
    const dp_ctrl_limits_t *lim = &self->limits;
    const uint8_t n = n_thr_of(self);
    const uint32_t mf = meas_flags_of(self, in);
    uint8_t i;

    if (((mf & DP_MEAS_POS) != 0u) && ((DP_FABS(in->eta[0] - in->eta_d[0]) > lim->pos_err_max_m) ||
                                       (DP_FABS(in->eta[1] - in->eta_d[1]) > lim->pos_err_max_m))) {
        return 0;
    }
    if (((mf & DP_MEAS_POS) == 0u) && wave_filter(self) && dp_nav_pos_initialised(&self->nav)) {
        /* no fresh position: the setpoint is checked against the position the law will run on, the estimate
         * (also while only the heading is missing: this step's heading sample may complete the initialisation).
         * Before the position is initialised the step holds its command and uses no setpoint. Without this a
         * finite but absurd setpoint (5.6e37 m, found by tests/fuzz/fuzz_core_step.c) overflowed e_eta. */
        dp_nav_out_t est;
        dp_nav_peek(&self->nav, &est);
        if ((DP_FABS(est.eta_hat[0] - in->eta_d[0]) > lim->pos_err_max_m) ||
            (DP_FABS(est.eta_hat[1] - in->eta_d[1]) > lim->pos_err_max_m)) {
            return 0;
        }
    }
    if (((mf & DP_MEAS_VEL) != 0u) &&
        ((DP_FABS(in->nu[0]) > lim->speed_max_m_s) || (DP_FABS(in->nu[1]) > lim->speed_max_m_s) ||
         (DP_FABS(in->nu[2]) > lim->yaw_rate_max_rad_s))) {
        return 0;
    }
    if ((DP_FABS(in->eta_d_dot[0]) > lim->speed_max_m_s) || (DP_FABS(in->eta_d_dot[1]) > lim->speed_max_m_s) ||
        (DP_FABS(in->eta_d_dot[2]) > lim->yaw_rate_max_rad_s)) {
        return 0;
    }
    /* a setpoint acceleration that takes its rate from 0 to the rate limit in less than one period */
    if ((DP_FABS(in->eta_d_ddot[0]) * self->dt_s > lim->speed_max_m_s) ||
        (DP_FABS(in->eta_d_ddot[1]) * self->dt_s > lim->speed_max_m_s) ||
        (DP_FABS(in->eta_d_ddot[2]) * self->dt_s > lim->yaw_rate_max_rad_s)) {
        return 0;
    }
    if ((((mf & DP_MEAS_HDG) != 0u) && (DP_FABS(in->eta[2]) > lim->angle_max_rad)) ||
        (DP_FABS(in->eta_d[2]) > lim->angle_max_rad)) {
        return 0;
    }
    for (i = 0u; i < n; ++i) {
        /* 1.5 (f_max + margin): the margin is 0 but after a hot lowering of f_max (fb_excess_step) */
        const dp_real_t fmax = self->alloc.cfg.thr[i].f_max_N + self->f_fb_excess_N;
        if ((DP_FABS(in->f_fb_N[i]) > DP_R(1.5) * fmax) || (DP_FABS(in->alpha_fb_rad[i]) > lim->angle_max_rad)) {
            return 0;
        }
    }
    return 1;
}

/** The estimator's part of the telemetry (WAVE_FILTER mode). */
static void nav_telemetry(const dp_nav_out_t *nav, dp_ctrl_out_t *out)
{
    dp_vcopy(out->eta_hat, nav->eta_hat);
    dp_vcopy(out->nu_hat, nav->nu_hat);
    dp_vcopy(out->eta_wf, nav->eta_wf);
    out->nav_pos_age_s = nav->pos_age_s;
    out->nav_hdg_age_s = nav->hdg_age_s;
    out->nav_flags = nav->flags;
}

/** The consequence analysis's latched report (dp_conseq.h) into the step's output. */
static void conseq_telemetry(const dp_conseq_out_t *c, dp_ctrl_out_t *out)
{
    out->conseq_util = c->util_worst;
    out->conseq_util_lo = c->util_worst_lo;
    out->conseq_util_now = c->util_now;
    out->conseq_worst = c->worst;
    out->conseq_alarm = c->alarm;
}

/** Safe command for a rejected input: hold the previous command; report the states as they stand. */
static void safe_output(const dp_ctrl_t *self, dp_ctrl_out_t *out)
{
    memset(out, 0, sizeof(*out));
    memcpy(out->f_cmd_N, self->f_cmd_prev_N, sizeof(out->f_cmd_N));
    memcpy(out->alpha_cmd_rad, self->alpha_cmd_prev_rad, sizeof(out->alpha_cmd_rad));
    dp_vcopy(out->tau_c, self->tau_c_prev);
    dp_vcopy(out->chi, self->ads.chi);
    dp_vcopy(out->L_hat, self->obs.L_hat);
    out->flags = DP_CTRL_FLAG_REJECTED;
    conseq_telemetry(&self->conseq.out, out);
    if (wave_filter(self)) {
        dp_nav_out_t nav;
        dp_nav_peek(&self->nav, &nav);
        nav_telemetry(&nav, out);
    }
}

/** The estimator's view of this period's measurements. */
static void nav_meas(const dp_ctrl_in_t *in, dp_nav_meas_t *m)
{
    m->flags = in->meas_flags;
    dp_vcopy(m->eta, in->eta);
    dp_vcopy(m->nu, in->nu);
    m->pos_lag_s = in->pos_lag_s;
    m->hdg_lag_s = in->hdg_lag_s;
}

/** tau_T from feedback over the available thrusters (eq. 43 with the actual f, alpha). */
static void tau_from_feedback(const dp_ctrl_t *self, const dp_ctrl_in_t *in, uint32_t mask, dp_vec3_t tau_T)
{
    dp_real_t f[DP_N_THR_MAX];
    uint8_t i;
    const uint8_t n = self->alloc.cfg.n_thr;

    for (i = 0u; i < n; ++i) {
        f[i] = ((mask >> i) & 1u) ? in->f_fb_N[i] : DP_R(0.0);
    }
    dp_alloc_tau(&self->alloc.cfg, f, in->alpha_fb_rad, tau_T);
}

dp_status_t dp_ctrl_step(dp_ctrl_t *self, const dp_ctrl_in_t *in, dp_ctrl_out_t *out)
{
    dp_vec3_t tau_T;
    dp_law_in_t lin;
    dp_law_signals_t sig;
    dp_alloc_info_t info;
    dp_status_t ast;
    dp_status_t st;
    uint32_t mask;
    int use_ads;
    dp_nav_out_t nav;
    dp_nav_meas_t meas;
    const dp_real_t *eta; /* what the observer and law run on: measured (MEASURED) or estimated (WAVE_FILTER) */
    const dp_real_t *nu;

    if ((self == NULL) || (in == NULL) || (out == NULL)) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    use_ads = (self->law.cfg.kind == DP_LAW_FTC) && (self->ads.cfg.enable != 0);

    /* 1. validate: a rejected input changes no state and yields the safe command */
    DP_PHASE_MARK(DP_PHASE_VALIDATE);
    if (!inputs_finite(self, in)) {
        dp_count(&self->n_rej_naninf);
        safe_output(self, out);
        return DP_ERR_NANINF;
    }
    if (!inputs_in_range(self, in)) {
        dp_count(&self->n_rej_range);
        safe_output(self, out);
        return DP_ERR_RANGE;
    }
    if (wave_filter(self)) {
        nav_meas(in, &meas);
        st = dp_nav_check_meas(&self->nav, &meas);
        if (st != DP_OK) {
            dp_count((st == DP_ERR_NANINF) ? &self->n_rej_naninf : &self->n_rej_range);
            safe_output(self, out);
            return st;
        }
    }
    if (self->alloc_enable != 0) {
        fb_excess_step(self); /* the input is accepted: the feedback margin falls one period */
    }
    memset(out, 0, sizeof(*out));
    eta = in->eta;
    nu = in->nu;
    mask = in->avail_mask & thr_mask(n_thr_of(self));

    /* 2. tau_T: thruster feedback (section 4.2) or the previous command (section 4.1, tau_T = tau_c) */
    if (self->alloc_enable != 0) {
        tau_from_feedback(self, in, mask, tau_T);
    } else {
        dp_vcopy(tau_T, self->tau_c_prev);
    }

    /* 2a. navigation estimator (WAVE_FILTER): correct with this period's samples, predict with tau_T */
    if (wave_filter(self)) {
        st = dp_nav_step(&self->nav, &meas, tau_T, &nav);
        if (st != DP_OK) {
            /* not initialised yet (DP_ERR_STATE): hold the previous command; the estimator has taken its sample */
            dp_count(&self->n_nav_wait);
            safe_output(self, out);
            out->flags |= DP_CTRL_FLAG_NAV_WAIT;
            return st;
        }
        eta = nav.eta_hat;
        nu = nav.nu_hat;
    }

    /* 3. observer output, eqs. (7), (8) */
    DP_PHASE_MARK(DP_PHASE_OBSERVER);
    dp_obs_output(&self->obs, nu, lin.s_do, lin.d_hat);

    /* 4. control law, eqs. (25)-(34) / (46) / (47); chi = 0 unless FTC with ADS; K_chi is the ADS's (eq. 29) */
    DP_PHASE_MARK(DP_PHASE_LAW);
    dp_vcopy(lin.eta, eta);
    dp_vcopy(lin.nu, nu);
    dp_vcopy(lin.eta_d, in->eta_d);
    dp_vcopy(lin.eta_d_dot, in->eta_d_dot);
    dp_vcopy(lin.eta_d_ddot, in->eta_d_ddot);
    if (use_ads) {
        dp_vcopy(lin.chi, self->ads.chi);
    } else {
        dp_vzero(lin.chi);
    }
    dp_vcopy(lin.K_chi, self->ads.cfg.K_chi);
    dp_vcopy(lin.tau_T, tau_T);
    /* the estimator's bias, for the PID's feed-forward (D-LAW-6); none without the estimator */
    if (wave_filter(self)) {
        dp_vcopy(lin.b_hat, nav.b_hat);
    } else {
        dp_vzero(lin.b_hat);
    }
    lin.dt_s = self->dt_s;
    dp_law_compute(&self->law, &lin, &sig);

    /* 5. allocation, eqs. (42)-(44) */
    DP_PHASE_MARK(DP_PHASE_ALLOC);
    if (self->alloc_enable != 0) {
        ast = dp_alloc_solve(&self->alloc, sig.tau_c, mask, out->f_cmd_N, out->alpha_cmd_rad, &info);
        if (ast != DP_OK) {
            /* DP_ERR_INVAL / DP_ERR_NANINF: unreachable (tau_c is clamped and finite); hold as for bad input */
            dp_count(&self->n_rej_naninf);
            safe_output(self, out);
            return ast;
        }
        out->alloc_iter = info.iterations;
        out->alloc_converged = info.converged;
        dp_vcopy(out->tau_alloc, info.tau_achieved);
        if ((info.flags & DP_ALLOC_FLAG_CAP) != 0u) {
            /* the allocator returned its last feasible iterate (and has adopted it as f0, alpha0): emit it */
            dp_count(&self->n_alloc_cap);
            out->flags |= DP_CTRL_FLAG_ALLOC_CAP;
        }
        if ((info.flags & DP_ALLOC_FLAG_NO_THR) != 0u) {
            dp_count(&self->n_no_thruster);
            out->flags |= DP_CTRL_FLAG_NO_THR;
        }
        if (info.saturated != 0u) {
            out->flags |= DP_CTRL_FLAG_SATURATED;
            if (self->law.cfg.kind == DP_LAW_PID) {
                /* PID anti-windup: hold the axes whose integral would grow into the residual (D-LAW-6) */
                sig.int_hold = dp_law_pid_hold(&sig, eta[2], info.residual);
            }
        }
    } else {
        dp_vcopy(out->tau_alloc, sig.tau_c);
    }
    if (sig.tau_clamped) {
        out->flags |= DP_CTRL_FLAG_TAU_CLAMP;
    }

    /* 6. state updates: observer (eqs. 7, 16), ADS (eq. 29), law integrals (eqs. 32, 47; PID z) */
    DP_PHASE_MARK(DP_PHASE_UPDATE);
    {
        /* a module that refuses its update (non-finite internal signal) holds its state: flag and count it;
           the observer steps from the output of step 3 (same nu, no state change since: eq. 8 once) */
        int upd_ok = (dp_obs_update_out(&self->obs, nu, lin.s_do, lin.d_hat, tau_T, self->dt_s) == DP_OK);
        if (use_ads) {
            upd_ok &= (dp_ads_update(&self->ads, tau_T, sig.tau_c, self->dt_s) == DP_OK);
        }
        upd_ok &= (dp_law_update(&self->law, &sig, self->dt_s) == DP_OK);
        if (!upd_ok) {
            dp_count(&self->n_upd_rejected);
            out->flags |= DP_CTRL_FLAG_UPD_REJECTED;
        }
    }

    dp_vcopy(self->tau_c_prev, sig.tau_c);
    memcpy(self->f_cmd_prev_N, out->f_cmd_N, sizeof(self->f_cmd_prev_N));
    memcpy(self->alpha_cmd_prev_rad, out->alpha_cmd_rad, sizeof(self->alpha_cmd_prev_rad));
    dp_count(&self->n_steps);

    /* 7. telemetry */
    dp_vcopy(out->tau_c, sig.tau_c);
    dp_vcopy(out->tau_T, tau_T);
    dp_vcopy(out->d_hat, lin.d_hat);
    dp_vcopy(out->L_hat, self->obs.L_hat);
    dp_vcopy(out->s_do, lin.s_do);
    dp_vcopy(out->s_v, sig.s_v);
    dp_vcopy(out->chi, self->ads.chi);
    dp_vcopy(out->e_eta, sig.e_eta);
    dp_vcopy(out->e_v, sig.e_v);
    dp_vcopy(out->e_v_tilde, sig.e_v_tilde);
    if (wave_filter(self)) {
        nav_telemetry(&nav, out);
        if (((nav.flags & DP_NAV_FLAG_UPD_REJECTED) != 0u) && ((out->flags & DP_CTRL_FLAG_UPD_REJECTED) == 0u)) {
            dp_count(&self->n_upd_rejected);
            out->flags |= DP_CTRL_FLAG_UPD_REJECTED;
        }
    } else {
        dp_vcopy(out->eta_hat, in->eta);
        dp_vcopy(out->nu_hat, in->nu);
    }

    /* 8. consequence analysis (observes d_hat and the availability; the commands above are final) */
    if (self->alloc_enable != 0) {
        dp_conseq_out_t co;
        dp_conseq_step(&self->conseq, lin.d_hat, mask, &co);
        conseq_telemetry(&co, out);
    } else {
        conseq_telemetry(&self->conseq.out, out);
    }
    DP_PHASE_MARK(DP_PHASE_END);
    return DP_OK;
}

dp_status_t dp_ctrl_reset(dp_ctrl_t *self, const dp_ctrl_in_t *in)
{
    if ((self == NULL) || (in == NULL)) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    if (!inputs_finite(self, in)) {
        return DP_ERR_NANINF;
    }
    if (!inputs_in_range(self, in)) {
        return DP_ERR_RANGE;
    }
    if (wave_filter(self)) {
        dp_nav_meas_t meas;
        dp_status_t st;
        nav_meas(in, &meas);
        st = dp_nav_reset(&self->nav, &meas);
        if (st != DP_OK) {
            return st;
        }
        dp_obs_reset(&self->obs, self->nav.est.nu_hat);
    } else {
        dp_obs_reset(&self->obs, in->nu);
    }
    dp_ads_reset(&self->ads);
    dp_law_reset(&self->law);
    dp_vzero(self->tau_c_prev);
    memset(self->f_cmd_prev_N, 0, sizeof(self->f_cmd_prev_N));
    memset(self->alpha_cmd_prev_rad, 0, sizeof(self->alpha_cmd_prev_rad));
    if (self->alloc_enable != 0) {
        const uint8_t n = self->alloc.cfg.n_thr;
        uint8_t i;
        dp_real_t f0[DP_N_THR_MAX];
        for (i = 0u; i < n; ++i) {
            f0[i] = ((in->avail_mask >> i) & 1u) ? in->f_fb_N[i] : DP_R(0.0);
        }
        (void)dp_alloc_reset(&self->alloc, f0, in->alpha_fb_rad);
        memcpy(self->f_cmd_prev_N, self->alloc.f_prev_N, sizeof(self->f_cmd_prev_N));
        memcpy(self->alpha_cmd_prev_rad, self->alloc.alpha_prev_rad, sizeof(self->alpha_cmd_prev_rad));
    }
    return DP_OK;
}
