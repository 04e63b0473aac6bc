/* Helpers shared by the C unit tests: see helpers.h. */
#include "helpers.h"

#include <string.h>

dp_real_t tu_nan(void)
{
    volatile dp_real_t z = DP_R(0.0);
    return z / z;
}

void tu_set3(dp_vec3_t v, const double *x)
{
    v[0] = (dp_real_t)x[0];
    v[1] = (dp_real_t)x[1];
    v[2] = (dp_real_t)x[2];
}

void tu_paper_model_fill(dp_model_t *m)
{
    memset(m, 0, sizeof(*m));
    m->M[0][0] = DP_R(1.610242e6);
    m->M[1][1] = DP_R(2.18685e6);
    m->M[2][2] = DP_R(4.2522e8);
    m->D[0][0] = DP_R(6.59397e2);
    m->D[1][1] = DP_R(1.018375e3);
    m->D[1][2] = DP_R(3.501e4);
    m->D[2][1] = DP_R(2.187e4);
    m->D[2][2] = DP_R(3.3566e5);
}

static void set3v(dp_vec3_t v, double a, double b, double c)
{
    v[0] = (dp_real_t)a;
    v[1] = (dp_real_t)b;
    v[2] = (dp_real_t)c;
}

void tu_paper_law_cfg(dp_law_cfg_t *c, dp_law_kind_t kind)
{
    memset(c, 0, sizeof(*c));
    c->kind = kind;
    set3v(c->K1, 0.055, 0.045, 0.035);
    set3v(c->eps1, 0.01, 0.01, 0.01);
    c->r1 = DP_R(0.6);
    set3v(c->lambda, 0.05, 0.05, 0.05);
    c->rho = DP_R(0.8);
    set3v(c->K2, 0.031, 0.023, 0.035);
    set3v(c->eps2, 0.03, 0.03, 0.012);
    c->r2 = DP_R(0.6);
    c->phidot_mode = DP_PHIDOT_REGULARISED;
    set3v(c->phidot_delta, 0.05, 0.05, 0.001);
    c->phidot_tau_s = DP_R(0.5);
    c->theta_mode = DP_THETA_REGULARISED;
    set3v(c->theta_delta, 0.01, 0.01, 0.001);
    set3v(c->nitsm_k1, 0.1, 0.1, 0.1);
    set3v(c->nitsm_k2, 1e-3, 1e-3, 1e-3);
    set3v(c->nitsm_k3, 0.1, 0.1, 0.1);
    set3v(c->nitsm_k4, 1.0, 1.0, 1.0);
    c->nitsm_sign = DP_NITSM_CORRECTED;
    set3v(c->tau_max, 1.0e6, 1.0e6, 1.0e8);
    set3v(c->int_max, 1.0e3, 1.0e3, 1.0e3);
}
