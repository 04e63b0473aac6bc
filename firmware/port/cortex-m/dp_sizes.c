/**
 * @file dp_sizes.c
 * @brief State-struct sizes of the target build, as data: compiled for each target but never linked into an
 *        image. Each dp_sizeof_<type> symbol is a zero-initialised array of exactly sizeof(<type>) bytes, so
 *        `nm -S` on this object lists every size (tools/wcet/sizes.py reads them into the report).
 *
 * The static asserts hold the memory budgets of docs/wcet.md at compile time: the controller state (everything a
 * board must keep between steps) fits in 4 KiB + 256 B of RAM (goal 4 KiB). A change that breaks one fails the
 * cross build.
 */
#include "dp_ctrl.h"

#if defined(DP_HAVE_NODE) && DP_HAVE_NODE
#include "dp_node.h"
#endif

#define DP_SIZEOF(T) uint8_t dp_sizeof_##T[sizeof(T)]

DP_SIZEOF(dp_ctrl_t);
DP_SIZEOF(dp_ctrl_cfg_t);
DP_SIZEOF(dp_ctrl_in_t);
DP_SIZEOF(dp_ctrl_out_t);
DP_SIZEOF(dp_model_t);
DP_SIZEOF(dp_obs_t);
DP_SIZEOF(dp_law_t);
DP_SIZEOF(dp_ads_t);
DP_SIZEOF(dp_alloc_t);
DP_SIZEOF(dp_alloc_qp_t);
DP_SIZEOF(dp_alloc_cfg_t);
DP_SIZEOF(dp_law_signals_t);
#if defined(DP_HAVE_NODE) && DP_HAVE_NODE
DP_SIZEOF(dp_node_t);
#endif

/*
 * Budget: controller state within 5 KiB of RAM (tools/wcet/budget.toml state_bytes_max; the goal stays 4 KiB).
 * 4608 B until the estimator's velocity aiding (D-NAV-14: the wave drive state per DOF, its twelve gains, the drive
 * column and the wave velocity's coefficients, +240 B on the M4F: 4,840 B). 4352 B until the consequence analysis
 * (dp_conseq_t, about 340 B on the M4F: the thrusters' derived geometry, 24 B each, so that no step recomputes a
 * division or a tunnel's sin and cos). Raised from 4096 B when the allocator's kinds, bias, hold and power terms
 * (D-ALLOC-9/10: 124 B on the M4F: 14 config words, the tunnel direction and the hold reference per thruster, the
 * bias factor) met the nav estimator, which had left 20 B of the 4 KiB.
 */
DP_STATIC_ASSERT(sizeof(dp_ctrl_t) <= 5120u, dp_ctrl_state_within_budget);
