/**
 * @file helpers.h
 * @brief Small helpers shared by the C unit tests (linked into every test binary by mk/core.mk).
 */
#ifndef HELPERS_H
#define HELPERS_H

#include "dp_law.h"
#include "dp_model.h"

/** A quiet NaN of the build's real type, made at run time (the compiler cannot fold it away). */
dp_real_t tu_nan(void);

/** v = (dp_real_t)x[0..2]. */
void tu_set3(dp_vec3_t v, const double *x);

/** The paper's M and D (section 4) into m, everything else zero; Minv is not computed (call dp_model_init). */
void tu_paper_model_fill(dp_model_t *m);

/** The law configuration of section 4 (config/holdfast.toml's [law]) with the given kind, everything else zero. */
void tu_paper_law_cfg(dp_law_cfg_t *c, dp_law_kind_t kind);

#endif /* HELPERS_H */
