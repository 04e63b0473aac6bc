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
