/* Shared by the node fuzzers: a node in a defined state and the invariants every output must meet. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#include "dp_node.h"

static dp_node_t g_fz_node;

/* The node right after dp_node_init, per (sign, nav2_compid) kind: every input starts from a copy of it. The node
 * has static memory only, so a byte copy of the initialised g_fz_node back into g_fz_node is that node exactly
 * (any internal reference points into g_fz_node itself) at a fraction of dp_node_init's cost (the controller's
 * initialisation: model inverse, allocator set-up, parameter defaults). */
#define FZ_KINDS 8
static dp_node_t g_fz_pristine[FZ_KINDS];
static uint8_t g_fz_have[FZ_KINDS];

static void fz_init_nav_fresh(uint8_t sign, uint8_t nav2_compid);

/* nav2_compid: 0, or the component of a second nav source (dp_node_navsel.h) */
static void fz_init_nav(uint8_t sign, uint8_t nav2_compid)
{
    const unsigned kind = (unsigned)(sign & 3u) | (nav2_compid ? 4u : 0u);
    static uint8_t nav2_of[FZ_KINDS];
    if (g_fz_have[kind] && nav2_of[kind] == nav2_compid) {
        memcpy(&g_fz_node, &g_fz_pristine[kind], sizeof(g_fz_node));
        return;
    }
    fz_init_nav_fresh(sign, nav2_compid);
    memcpy(&g_fz_pristine[kind], &g_fz_node, sizeof(g_fz_node));
    g_fz_have[kind] = 1u;
    nav2_of[kind] = nav2_compid;
}

static void fz_init_nav_fresh(uint8_t sign, uint8_t nav2_compid)
{
    dp_node_cfg_t cfg;
    dp_node_default_cfg(&cfg);
    cfg.nav2_compid = nav2_compid;
    cfg.datum_set = 1;
    cfg.datum_lat_e7 = 595000000;
    cfg.datum_lon_e7 = 105000000;
    if (sign) {
        memset(cfg.sign_key, 0x5A, sizeof(cfg.sign_key));
        cfg.sign_key_set = 1;
        cfg.sign_require = 1;
        cfg.sign_outgoing = (uint8_t)(sign > 1);
    }
    if (dp_node_init(&g_fz_node, &cfg, 1000u) != DP_OK) {
        abort();
    }
}

static void fz_init(uint8_t sign)
{
    fz_init_nav(sign, 0u);
}

/* Every frame and byte the node emits: CAN frames with the right CRC and bounded values; MAVLink whole packets. */
static void fz_check_and_drain(void)
{
    dp_can_frame_t fr[DP_NODE_CAN_TXQ_LEN];
    uint8_t buf[DP_NODE_MAV_TXBUF_LEN];
    size_t n;
    unsigned i;
    n = dp_node_tx_can(&g_fz_node, fr, DP_NODE_CAN_TXQ_LEN);
    for (i = 0; i < n; ++i) {
        if (fr[i].len != 8 || dp_node_crc8(fr[i].id, fr[i].data) != fr[i].data[0]) {
            abort();
        }
    }
    for (i = 0; i < g_fz_node.cfg.ctrl.alloc.n_thr; ++i) {
        const double f = (double)g_fz_node.thr[i].f_cmd_N;
        if (!isfinite(f) || f < -1.0 || f > (double)g_fz_node.cfg.ctrl.alloc.thr[i].f_max_N + 1.0 ||
            !isfinite((double)g_fz_node.thr[i].alpha_cmd_rad)) {
            abort();
        }
    }
    if (g_fz_node.avail_mask >> g_fz_node.cfg.ctrl.alloc.n_thr) {
        abort();
    }
    while ((n = dp_node_tx_mavlink(&g_fz_node, buf, sizeof(buf))) > 0) {
        if (buf[0] != 0xFD) {
            abort();
        }
    }
}

#endif
