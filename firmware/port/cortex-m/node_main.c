/**
 * @file node_main.c
 * @brief The DP node linked as a board links it (core + node + this port), run in QEMU: the image the link
 *        checks and the stack analysis use for the node, and a first cost figure for the node's own work.
 *
 * It initialises the node with its defaults and runs DP_NODE_IMAGE_TICKS control periods without wire traffic
 * (no nav, no thruster feedback: the node stays in STANDBY, raises its alarms and emits its command, status and
 * telemetry traffic), draining both output queues each period, and prints per tick:
 *
 *     NODE tick|tx_can|tx_mav K TICKS
 *
 * tools/wcet/wcet.py converts the ticks (same calibration as the replay, CAL lines first). The controller step is
 * not run in STANDBY, so these figures are the node's overhead around dp_ctrl_step, not a WCET of the node with
 * traffic (docs/wcet.md).
 */
#include "dp_board.h"
#include "dp_cal.h"
#include "dp_node.h"
#include "dp_semihost.h"

#ifndef DP_NODE_IMAGE_TICKS
#define DP_NODE_IMAGE_TICKS 50
#endif

static dp_node_t g_node;
static dp_node_cfg_t g_cfg;
static dp_can_frame_t g_frames[DP_NODE_CAN_TXQ_LEN];
static uint8_t g_mav[DP_NODE_MAV_TXBUF_LEN];

static void line(const char *what, uint32_t k, uint32_t ticks)
{
    dp_sh_puts("NODE ");
    dp_sh_puts(what);
    dp_sh_puts(" ");
    dp_sh_putu(k);
    dp_sh_puts(" ");
    dp_sh_putu(ticks);
    dp_sh_puts("\n");
}

int main(void)
{
    dp_cal_t cal;
    uint32_t k;
    uint32_t dt_us;
    uint64_t t_us = 1000000u;

    dp_board_init();
    dp_cal_run(&cal);
    dp_sh_puts("CAL empty ");
    dp_sh_putu(cal.empty);
    dp_sh_puts("\nCAL nop1000 ");
    dp_sh_putu(cal.nop1000);
    dp_sh_puts("\nCAL nop2000 ");
    dp_sh_putu(cal.nop2000);
    dp_sh_puts("\n");
    dp_node_default_cfg(&g_cfg);
    if (dp_node_init(&g_node, &g_cfg, t_us) != DP_OK) {
        dp_sh_puts("node: dp_node_init refused the default configuration\n");
        dp_board_halt(6);
    }
    /* float -> uint32 is one VCVT; a float -> uint64 cast would call libgcc's __aeabi_f2ulz (soft double) */
    dt_us = (uint32_t)(g_cfg.ctrl.dt_s * 1.0e6f);
    for (k = 0u; k < DP_NODE_IMAGE_TICKS; ++k) {
        uint32_t t0;
        uint32_t t1;
        t_us += dt_us;
        t0 = dp_board_count();
        (void)dp_node_tick(&g_node, t_us);
        t1 = dp_board_count();
        line("tick", k, dp_board_elapsed(t0, t1));
        t0 = dp_board_count();
        (void)dp_node_tx_can(&g_node, g_frames, DP_NODE_CAN_TXQ_LEN);
        t1 = dp_board_count();
        line("tx_can", k, dp_board_elapsed(t0, t1));
        t0 = dp_board_count();
        (void)dp_node_tx_mavlink(&g_node, g_mav, sizeof(g_mav));
        t1 = dp_board_count();
        line("tx_mav", k, dp_board_elapsed(t0, t1));
    }
    dp_board_halt(0);
}
