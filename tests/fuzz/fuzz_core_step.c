/* libFuzzer: the core's control step (dp_ctrl_step) on a fuzzed configuration and a fuzzed input sequence.
 *
 * Input: a 12-byte configuration header (observer, law and allocator kinds, ADS on/off, iteration cap, nav mode,
 * six gains log-scaled over and beyond their documented ranges), then step records of 36 bytes: a selector byte
 * (bit 0: the values are raw IEEE bit patterns - NaN, Inf, denormals, anything - else plausible values scaled from
 * 16-bit fractions; bit 1: dp_ctrl_reset instead of a step; bits 2-4: meas_flags), the mask byte, and the values.
 * A refused configuration is a valid outcome (the next input). The invariants are tests/python/test_ctrl_fuzz.py's
 * check_step, asserted with abort():
 *   - the status is DP_OK, DP_ERR_NANINF or DP_ERR_RANGE, or in WAVE_FILTER mode DP_ERR_STATE before the
 *     estimator is initialised (NAV_WAIT flag, commands held);
 *   - a refused step raises the rejected flag, counts exactly one rejection and changes no other byte of the
 *     state, and the commands are the previous ones;
 *   - an accepted step: every telemetry vector and every carried state finite, |tau_c| <= tau_max, every command
 *     finite, azimuth in [-pi, pi), an unavailable thruster at 0 N and its azimuth held, thrust inside the
 *     magnitude range within the rate window (or one rate step toward it, D-ALLOC-3), azimuth within its rate.
 * Float build (the target's arithmetic), like the node targets. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dp_ctrl.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define FZ_CFG_BYTES 12u
#define FZ_STEP_BYTES 36u

static dp_ctrl_t g_ctrl;
static dp_ctrl_t g_before;
static dp_nav_mode_t g_nav_mode;

static float fz_u16(const uint8_t *p) { return (float)((uint32_t)p[0] | ((uint32_t)p[1] << 8)) / 65535.0f; }

/* a plausible value in [lo, hi], or (raw) the 16 bits placed in the high half of an IEEE single: any class */
static dp_real_t fz_val(const uint8_t *p, int raw, float lo, float hi)
{
    if (raw) {
        uint32_t bits = ((uint32_t)p[0] << 16) | ((uint32_t)p[1] << 24) | ((uint32_t)p[0] ^ p[1]);
        float f;
        memcpy(&f, &bits, sizeof f);
        return (dp_real_t)f;
    }
    return (dp_real_t)(lo + (hi - lo) * fz_u16(p));
}

/* 10^(e) with e from a byte over [lo_e, hi_e] decades: gains over and a little beyond their ranges */
static dp_real_t fz_logu(uint8_t b, float lo_e, float hi_e)
{
    return (dp_real_t)powf(10.0f, lo_e + (hi_e - lo_e) * (float)b / 255.0f);
}

static int fz_finite3(const dp_vec3_t v) { return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]); }

static void fz_check_state(const dp_ctrl_t *c)
{
    const dp_real_t *vecs[] = {c->obs.xi, c->obs.L_hat, c->ads.chi, c->law.int_sgn, c->law.phi_prev,
                               c->law.phi_dot_filt, c->law.tau_s, c->law.nitsm_int, c->tau_c_prev};
    for (size_t k = 0; k < sizeof vecs / sizeof vecs[0]; ++k) {
        if (!fz_finite3(vecs[k])) {
            abort();
        }
    }
    if (c->alloc_enable) {
        for (unsigned i = 0; i < c->alloc.cfg.n_thr; ++i) {
            if (!isfinite(c->alloc.f_prev_N[i]) || !isfinite(c->alloc.alpha_prev_rad[i]) ||
                !isfinite(c->alloc.z_prev[i]) || !isfinite(c->alloc.z_prev[c->alloc.cfg.n_thr + i])) {
                abort();
            }
        }
    }
}

static void fz_check_step(dp_status_t st, const dp_ctrl_in_t *in, const dp_ctrl_out_t *out,
                          const dp_real_t *f_prev, const dp_real_t *a_prev)
{
    const dp_ctrl_t *c = &g_ctrl;
    const unsigned n = c->alloc_enable ? c->alloc.cfg.n_thr : 0u;
    if (st == DP_ERR_NANINF || st == DP_ERR_RANGE) {
        if (!(out->flags & DP_CTRL_FLAG_REJECTED)) {
            abort();
        }
        /* exactly one rejection counted, nothing else in the state changed */
        g_before.n_rej_naninf += (st == DP_ERR_NANINF) ? 1u : 0u;
        g_before.n_rej_range += (st == DP_ERR_RANGE) ? 1u : 0u;
        if (memcmp(&g_before, c, sizeof g_before) != 0) {
            abort();
        }
        for (unsigned i = 0; i < n; ++i) {
            if (out->f_cmd_N[i] != f_prev[i] || out->alpha_cmd_rad[i] != a_prev[i]) {
                abort();
            }
        }
        return;
    }
    if (st == DP_ERR_STATE) {
        /* WAVE_FILTER before the estimator's first position and heading: it took its sample, the command is held */
        if (!(out->flags & DP_CTRL_FLAG_NAV_WAIT) || g_nav_mode != DP_NAV_MODE_WAVE_FILTER) {
            abort();
        }
        for (unsigned i = 0; i < n; ++i) {
            if (out->f_cmd_N[i] != f_prev[i] || out->alpha_cmd_rad[i] != a_prev[i]) {
                abort();
            }
        }
        fz_check_state(c);
        return;
    }
    if (st != DP_OK || (out->flags & DP_CTRL_FLAG_REJECTED)) {
        abort();
    }
    const dp_real_t *tel[] = {out->tau_c, out->tau_T, out->tau_alloc, out->d_hat, out->L_hat, out->s_do,
                              out->s_v, out->chi, out->e_eta, out->e_v, out->e_v_tilde};
    for (size_t k = 0; k < sizeof tel / sizeof tel[0]; ++k) {
        if (!fz_finite3(tel[k])) {
            fprintf(stderr, "fuzz_core_step: telemetry vector %u not finite: %g %g %g (flags 0x%x)\n", (unsigned)k,
                    (double)tel[k][0], (double)tel[k][1], (double)tel[k][2], (unsigned)out->flags);
            fprintf(stderr, "  eta_hat %g %g %g nu_hat %g %g %g e_eta %g %g %g e_v %g %g %g in.eta %g %g %g\n",
                    (double)out->eta_hat[0], (double)out->eta_hat[1], (double)out->eta_hat[2],
                    (double)out->nu_hat[0], (double)out->nu_hat[1], (double)out->nu_hat[2],
                    (double)out->e_eta[0], (double)out->e_eta[1], (double)out->e_eta[2],
                    (double)out->e_v[0], (double)out->e_v[1], (double)out->e_v[2],
                    (double)in->eta[0], (double)in->eta[1], (double)in->eta[2]);
            abort();
        }
    }
    fz_check_state(c);
    for (int i = 0; i < 3; ++i) {
        if (fabsf((float)out->tau_c[i]) > (float)c->law.cfg.tau_max[i]) {
            abort();
        }
    }
    const float dt = (float)c->alloc.cfg.dt_s;
    for (unsigned i = 0; i < n; ++i) {
        const dp_thruster_cfg_t *t = &c->alloc.cfg.thr[i];
        const float f = (float)out->f_cmd_N[i];
        const float a = (float)out->alpha_cmd_rad[i];
        if (!isfinite(f) || !isfinite(a) || a < -(float)DP_PI || a >= (float)DP_PI) {
            abort();
        }
        if (!((in->avail_mask >> i) & 1u)) {
            if (f != 0.0f || a != (float)a_prev[i]) {
                abort();
            }
            continue;
        }
        const float tol = 1e-5f * (float)t->f_max_N;
        const float fp = (float)f_prev[i];
        const float up = fp + (float)t->df_up_N_s * dt;
        const float dn = fp - (float)t->df_dn_N_s * dt;
        float lo = fmaxf((float)t->f_min_N, dn);
        float hi = fminf((float)t->f_max_N, up);
        if (hi < lo) {
            lo = hi = (fp < (float)t->f_min_N) ? fminf((float)t->f_min_N, up) : fmaxf((float)t->f_max_N, dn);
        }
        if (f < lo - tol || f > hi + tol) {
            abort();
        }
        float da = a - (float)a_prev[i];
        da = da - 6.2831853f * floorf((da + 3.14159265f) / 6.2831853f);
        if (fabsf(da) > (float)t->dalpha_max_rad_s * dt * (1.0f + 1e-5f) + 1e-5f) {
            abort();
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < FZ_CFG_BYTES) {
        return 0;
    }
    dp_ctrl_cfg_t cfg;
    dp_ctrl_default_cfg(&cfg);
    cfg.obs.kind = (dp_obs_kind_t)(data[0] % 3u);
    cfg.law.kind = (dp_law_kind_t)(data[1] % 3u);
    cfg.ads.enable = data[2] & 1u;
    cfg.alloc.max_iter = (uint16_t)(1u + data[3] % 64u);
    cfg.nav.mode = (data[4] & 1u) ? DP_NAV_MODE_WAVE_FILTER : DP_NAV_MODE_MEASURED;
    for (int i = 0; i < 3; ++i) {
        cfg.law.K1[i] = fz_logu(data[5], -3.5f, 2.5f);
        cfg.law.K2[i] = fz_logu(data[6], -3.5f, 2.5f);
        cfg.law.eps1[i] = fz_logu(data[7], -3.5f, 2.5f);
        cfg.law.tau_max[i] = fz_logu(data[8], 0.0f, 12.5f);
        cfg.ads.K_chi[i] = fz_logu(data[9], -3.5f, 3.5f);
    }
    for (unsigned i = 0; i < DP_N_THR_MAX; ++i) {
        cfg.alloc.Q[i] = fz_logu(data[10], -3.5f, 6.5f);
        cfg.alloc.U[i] = fz_logu(data[11], -3.5f, 6.5f);
    }
    g_nav_mode = cfg.nav.mode;
    if (dp_ctrl_init(&g_ctrl, &cfg) != DP_OK) {
        return 0; /* a refused configuration: nothing to step */
    }
    fz_check_state(&g_ctrl);
    for (size_t k = FZ_CFG_BYTES; k + FZ_STEP_BYTES <= size; k += FZ_STEP_BYTES) {
        const uint8_t *p = data + k;
        const int raw = p[0] & 1u;
        dp_ctrl_in_t in;
        dp_ctrl_out_t out;
        memset(&in, 0, sizeof in);
        /* 2 bytes each: eta 3, nu 3, eta_d 3, f_fb 4, alpha_fb 4 = 34 bytes after the selector and the mask */
        const uint8_t *v = p + 2;
        for (int i = 0; i < 3; ++i) {
            in.eta[i] = fz_val(v + 2 * i, raw, -60.0f, 60.0f);
            in.nu[i] = fz_val(v + 6 + 2 * i, raw, -3.0f, 3.0f);
            in.eta_d[i] = fz_val(v + 12 + 2 * i, raw, -50.0f, 50.0f);
        }
        const unsigned n = g_ctrl.alloc_enable ? g_ctrl.alloc.cfg.n_thr : 0u;
        for (unsigned i = 0; i < n && i < 4u; ++i) {
            in.f_fb_N[i] = (p[1] & 0x80u) ? g_ctrl.f_cmd_prev_N[i] : fz_val(v + 18 + 2 * i, raw, -1e4f, 1.2e5f);
            in.alpha_fb_rad[i] = (p[1] & 0x80u) ? g_ctrl.alpha_cmd_prev_rad[i]
                                                : fz_val(v + 26 + 2 * i, raw, -10.0f, 10.0f);
        }
        in.avail_mask = (p[1] & 0x40u) ? 0xFFFFFFFFu : (uint32_t)(p[1] & 0x0Fu);
        in.meas_flags = (uint32_t)((p[0] >> 2) & 7u);
        in.pos_lag_s = (dp_real_t)((p[0] >> 5) & 3u) * DP_R(0.1);
        in.hdg_lag_s = in.pos_lag_s;
        if (p[0] & 2u) {
            const dp_status_t rs = dp_ctrl_reset(&g_ctrl, &in);
            if (rs != DP_OK && rs != DP_ERR_NANINF && rs != DP_ERR_RANGE) {
                abort();
            }
            fz_check_state(&g_ctrl);
            continue;
        }
        dp_real_t f_prev[DP_N_THR_MAX];
        dp_real_t a_prev[DP_N_THR_MAX];
        memcpy(f_prev, g_ctrl.f_cmd_prev_N, sizeof f_prev);
        memcpy(a_prev, g_ctrl.alpha_cmd_prev_rad, sizeof a_prev);
        memcpy(&g_before, &g_ctrl, sizeof g_before);
        const dp_status_t st = dp_ctrl_step(&g_ctrl, &in, &out);
        fz_check_step(st, &in, &out, f_prev, a_prev);
    }
    return 0;
}
