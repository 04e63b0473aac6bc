/*
 * hf_plant.c - see hf_plant.h. Each function names the Python method it mirrors; the expressions are that
 * method's, in its order (left-to-right sums), so that IEEE double gives the same bits.
 */
#include "hf_plant.h"

#include <math.h>
#include <stddef.h>

#define HF_PI 3.141592653589793
#define HF_2PI 6.283185307179586
#define HF_RAD2DEG 57.29577951308232

/* One direction look-up (Environment.load): g = from - psi_deg wrapped to [0, 360), index and fraction. */
static int32_t hf_dir(double from_deg, double psi_deg, int64_t n_ld, int64_t *i, double *fr)
{
    double g = from_deg - psi_deg;
    if (!(0.0 < g && g < 360.0)) {
        g = g - 360.0 * floor(g / 360.0);
    }
    *i = (int64_t)g; /* g >= 0: truncation is Python's int() */
    *fr = g - (double)*i;
    return (*i >= 0 && *i < n_ld) ? 0 : HF_ERR_GRID;
}

void hf_plant_load(hf_plant_t *p, double t, double psi, double out[3])
{
    out[0] = 0.0;
    out[1] = 0.0;
    out[2] = 0.0;
    if (!p->env_on) {
        return;
    }
    int64_t k = (int64_t)(t * p->inv_dt + 0.5);
    if (k < 0 || k >= p->n_grid) {
        p->err = HF_ERR_GRID;
        return;
    }
    double psi_deg = psi * HF_RAD2DEG;
    int64_t i;
    double fr;
    if (hf_dir(p->wf, psi_deg, p->n_ld, &i, &fr) != 0) {
        p->err = HF_ERR_GRID;
        return;
    }
    const double *a = p->wind_ld + 6 * i;
    double qw = p->qw[k];
    double wx = qw * (a[0] + fr * a[3]);
    double wy = qw * (a[1] + fr * a[4]);
    double wn = qw * (a[2] + fr * a[5]);
    if (!p->same_cw && hf_dir(p->cf, psi_deg, p->n_ld, &i, &fr) != 0) {
        p->err = HF_ERR_GRID;
        return;
    }
    a = p->cur_ld + 6 * i;
    double qc = p->qc;
    double cx = qc * (a[0] + fr * a[3]);
    double cy = qc * (a[1] + fr * a[4]);
    double cn = qc * (a[2] + fr * a[5]);
    if (!p->same_ac && hf_dir(p->af, psi_deg, p->n_ld, &i, &fr) != 0) {
        p->err = HF_ERR_GRID;
        return;
    }
    a = p->dir_ld + 6 * i;
    out[0] = wx + cx + (a[0] + fr * a[3]) * p->Ex[k];
    out[1] = wy + cy + (a[1] + fr * a[4]) * p->Ey[k];
    out[2] = (wn + cn) * p->L + (a[2] + fr * a[5]) * p->En[k];
    if (p->g2 != NULL) {
        /* growing weather (Environment._setup_ramp): g * x, g * y, g * n */
        const double g = p->g2[k];
        out[0] = g * out[0];
        out[1] = g * out[1];
        out[2] = g * out[2];
    }
}

void hf_plant_tau(const hf_plant_t *p, double out[3])
{
    double X = 0.0;
    double Y = 0.0;
    double N = 0.0;
    for (int32_t i = 0; i < p->n_thr; i++) {
        double fi = p->f[i];
        double c = cos(p->alpha[i]);
        double s = sin(p->alpha[i]);
        X += fi * c;
        Y += fi * s;
        /* N_i = f_i (x_i sin a_i - y_i cos a_i) (eq. 43) */
        N += fi * (p->x[i] * s - p->y[i] * c);
    }
    out[0] = X;
    out[1] = Y;
    out[2] = N;
}

void hf_plant_apply_faults(hf_plant_t *p, double t)
{
    while (p->next_fault < p->n_faults && p->fault_t[p->next_fault] <= t + 1e-12) {
        int32_t k = p->next_fault++;
        int32_t i = p->fault_thr[k];
        if (p->fault_kind[k] == HF_FAULT_FAIL_ZERO) {
            p->dead[i] = 1;
            p->f[i] = 0.0;
        } else if (p->fault_kind[k] == HF_FAULT_STUCK_AZIMUTH) {
            p->stuck[i] = 1;
        } else {
            p->fmax[i] = p->fmax0[i] * p->fault_factor[k];
            p->fmin[i] = p->fmin0[i] * p->fault_factor[k];
            /* max(min(f, fmax), fmin) with Python's tie rules (min/max keep the first argument on a tie) */
            double m = (p->fmax[i] < p->f[i]) ? p->fmax[i] : p->f[i];
            p->f[i] = (p->fmin[i] > m) ? p->fmin[i] : m;
        }
    }
}

/* One RK4 stage (Vessel.deriv without the positions, which eq. (1)'s right-hand side does not read): k = f(t, s)
 * for the stage heading ps and velocity (u, v, r) with tau held; k = (x_dot, y_dot, psi_dot, u_dot, v_dot, r_dot). */
static void hf_stage(hf_plant_t *p, double t, const double tau[3], double ps, double u, double v, double r,
                     double k[6])
{
    const double *mi = p->Minv;
    const double *a = p->A;
    double d[3];
    hf_plant_load(p, t, ps, d);
    const double c = cos(ps);
    const double sn = sin(ps);
    /* eq. (2): total force = tau_T + d */
    const double fx = tau[0] + d[0];
    const double fy = tau[1] + d[1];
    const double fn = tau[2] + d[2];
    /* eq. (1): eta_dot = J(psi) nu;  nu_dot = M^-1 (tau - D nu) */
    k[0] = c * u - sn * v;
    k[1] = sn * u + c * v;
    k[2] = r;
    k[3] = mi[0] * fx + mi[1] * fy + mi[2] * fn + a[0] * u + a[1] * v + a[2] * r;
    k[4] = mi[3] * fx + mi[4] * fy + mi[5] * fn + a[3] * u + a[4] * v + a[5] * r;
    k[5] = mi[6] * fx + mi[7] * fy + mi[8] * fn + a[6] * u + a[7] * v + a[8] * r;
}

/* Vessel.step: k1 = f(t, s0), k2 = f(t + h/2, s0 + h/2 k1), k3 = f(t + h/2, s0 + h/2 k2), k4 = f(t + h, s0 + h k3),
 * s(t + h) = s(t) + h/6 (k1 + 2 k2 + 2 k3 + k4); every expression in the Python order. */
void hf_plant_hull_step(hf_plant_t *p, double h, const double tau[3])
{
    const double s0[6] = {p->eta[0], p->eta[1], p->eta[2], p->nu[0], p->nu[1], p->nu[2]};
    const double t = p->t;
    const double hh = 0.5 * h;
    double k1[6], k2[6], k3[6], k4[6];
    hf_stage(p, t, tau, s0[2], s0[3], s0[4], s0[5], k1);
    hf_stage(p, t + hh, tau, s0[2] + hh * k1[2], s0[3] + hh * k1[3], s0[4] + hh * k1[4], s0[5] + hh * k1[5], k2);
    hf_stage(p, t + hh, tau, s0[2] + hh * k2[2], s0[3] + hh * k2[3], s0[4] + hh * k2[4], s0[5] + hh * k2[5], k3);
    hf_stage(p, t + h, tau, s0[2] + h * k3[2], s0[3] + h * k3[3], s0[4] + h * k3[4], s0[5] + h * k3[5], k4);
    const double h6 = h / 6.0;
    double s1[6];
    for (int i = 0; i < 6; i++) {
        s1[i] = s0[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    p->eta[0] = s1[0];
    p->eta[1] = s1[1];
    p->eta[2] = s1[2];
    p->nu[0] = s1[3];
    p->nu[1] = s1[4];
    p->nu[2] = s1[5];
    p->t = t + h;
}

/* Thrusters.step */
void hf_plant_thr_step(hf_plant_t *p, double h, const double *f_cmd, const double *alpha_cmd)
{
    for (int32_t i = 0; i < p->n_thr; i++) {
        if (p->dead[i]) {
            p->f[i] = 0.0;
            continue;
        }
        const double fmax = p->fmax[i];
        const double f_min = p->fmin[i];
        double fc = f_cmd[i];
        if (fc > fmax) {
            fc = fmax;
            p->n_saturated++;
        } else if (fc < f_min) {
            fc = f_min;
        }
        /* f_dot = sat((f_cmd - f)/T_f, -df_dn, df_up) */
        double rate = (fc - p->f[i]) / p->T_f[i];
        if (rate > p->df_up[i]) {
            rate = p->df_up[i];
        } else if (rate < -p->df_dn[i]) {
            rate = -p->df_dn[i];
        }
        const double fi = p->f[i] + h * rate;
        p->f[i] = (fi > fmax) ? fmax : ((fi < f_min) ? f_min : fi);
        if (p->stuck[i] || p->tunnel[i]) {
            continue;
        }
        /* alpha_dot = sat(wrap(alpha_cmd - alpha)/T_a, -dalpha_max, dalpha_max) */
        const double d = alpha_cmd[i] - p->alpha[i];
        double w = (d - HF_2PI * floor((d + HF_PI) / HF_2PI)) / p->T_a[i];
        if (w > p->wmax[i]) {
            w = p->wmax[i];
        } else if (w < -p->wmax[i]) {
            w = -p->wmax[i];
        }
        double al = p->alpha[i] + h * w;
        if (al >= HF_PI) {
            al -= HF_2PI;
        } else if (al < -HF_PI) {
            al += HF_2PI;
        }
        p->alpha[i] = al;
    }
}

int32_t hf_plant_period(hf_plant_t *p, int32_t n_sub, double h, int32_t use_thr, const double tau0[3],
                        const double *f_cmd, const double *alpha_cmd)
{
    double tau[3] = {tau0[0], tau0[1], tau0[2]};
    p->err = 0;
    for (int32_t j = 0; j < n_sub; j++) {
        if (use_thr && j) {
            hf_plant_apply_faults(p, p->t);
            hf_plant_tau(p, tau);
        }
        hf_plant_hull_step(p, h, tau);
        if (p->err) {
            return p->err;
        }
        if (use_thr) {
            hf_plant_thr_step(p, h, f_cmd, alpha_cmd);
        }
    }
    return 0;
}

/* glibc's sincos gives the bits of its sin and cos (checked by tests/python/test_sil_plant_c.py) */
/* (sincos: declared by math.h under _GNU_SOURCE) */

void hf_env_phasors(const double *t, int64_t n_t, const double *w, const double *eps, int32_t n_w, double *ph)
{
    for (int64_t i = 0; i < n_t; i++) {
        const double ti = t[i];
        double *row = ph + 2 * i * n_w;
        for (int32_t j = 0; j < n_w; j++) {
            /* x = omega_j t + eps_j, as numpy forms wj * tt + epsj; e^{ix} = cos x + i sin x */
            sincos(w[j] * ti + eps[j], &row[2 * j + 1], &row[2 * j]);
        }
    }
}

void hf_env_cos(const double *t, int64_t n_t, const double *w, const double *phi, int32_t n_w, const double *amp,
                double *out)
{
    for (int64_t i = 0; i < n_t; i++) {
        const double ti = t[i];
        double *oi = out + i * n_w;
        for (int32_t j = 0; j < n_w; j++) {
            /* amp_j cos(w_j t + phi_j), as numpy forms ak * np.cos(2 pi fk * tt + phik) with w_j = 2 pi f_k */
            oi[j] = amp[j] * cos(w[j] * ti + phi[j]);
        }
    }
}
