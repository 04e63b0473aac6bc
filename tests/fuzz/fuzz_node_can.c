/* libFuzzer: the node's CAN input path (dp_node_rx_can) interleaved with ticks, nav and mode changes.
 * Input = records. op % 4: 0 a CAN frame (id selector, length, 8 data bytes, and a flag asking the harness to
 * write the correct CRC so that the fuzzer also reaches the counter, range and status logic); 1 a tick; 2 a nav
 * fix; 3 a mode request, a setpoint or (op bits 0xF4 all set) dp_node_stop. Invariants: fz_check_and_drain(). */
#include "fuzz_common.h"
#include "dp_node_priv.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t k = 0;
    uint64_t t = 1000u;
    fz_init(0);
    while (k < size) {
        const uint8_t op = data[k++];
        if ((op & 3u) == 0u) {
            uint8_t d[8] = {0};
            uint32_t id;
            uint8_t len;
            if (k + 10 > size) {
                break;
            }
            id = (op & 0x80u) ? ((uint32_t)data[k] | ((uint32_t)data[k + 1] << 8)) & 0x7FFu
                              : 0x120u + (uint32_t)(data[k] % 10u);
            len = (uint8_t)(data[k + 1] % 10u); /* 9 is invalid on purpose */
            if (op & 0x40u) {
                len = 8u;
            }
            memcpy(d, data + k + 2, 8);
            k += 10;
            if (op & 0x20u) {
                d[0] = dp_node_crc8(id, d);
            }
            (void)dp_node_rx_can(&g_fz_node, id, len > 8u ? NULL : d, len, t);
        } else if ((op & 3u) == 1u) {
            t += (op & 0x80u) ? 1000000u : 100000u;
            (void)dp_node_tick(&g_fz_node, t);
            fz_check_and_drain();
        } else if ((op & 3u) == 2u) {
            if (k + 2 > size) {
                break;
            }
            (void)dp_node_nav_position(&g_fz_node, 595000000 + (int8_t)data[k] * 100, 105000000, 0, 0, t);
            (void)dp_node_nav_attitude(&g_fz_node, (dp_real_t)((int8_t)data[k + 1]) * DP_R(0.02), 0, t);
            k += 2;
        } else {
            if ((op & 0xF4u) == 0xF4u) {
                /* stop: exactly one disabled zero-thrust command per thruster, whatever was queued */
                dp_can_frame_t fr[DP_NODE_CAN_TXQ_LEN];
                size_t i;
                size_t n;
                if (dp_node_stop(&g_fz_node) != DP_OK || g_fz_node.mode != DP_NODE_MODE_STANDBY) {
                    abort();
                }
                n = dp_node_tx_can(&g_fz_node, fr, DP_NODE_CAN_TXQ_LEN);
                if (n != g_fz_node.cfg.ctrl.alloc.n_thr) {
                    abort();
                }
                for (i = 0; i < n; ++i) {
                    /* bytes 2-3: THRUST_SP, byte 1 bit 4: ENABLE (docs/node.md) */
                    if (fr[i].id != 0x110u + i || dp_node_crc8(fr[i].id, fr[i].data) != fr[i].data[0] ||
                        (fr[i].data[1] & 0x10u) || fr[i].data[2] || fr[i].data[3]) {
                        abort();
                    }
                }
                fz_check_and_drain();
            } else if (op & 0x04u) {
                (void)dp_node_set_mode(&g_fz_node, (op & 0x08u) ? DP_NODE_MODE_AUTO : DP_NODE_MODE_STANDBY, t);
            } else if (k < size) {
                (void)dp_node_set_setpoint(&g_fz_node, (dp_real_t)(int8_t)data[k], (dp_real_t)(op >> 4), 0);
                k++;
            }
        }
    }
    t += 100000u;
    (void)dp_node_tick(&g_fz_node, t);
    fz_check_and_drain();
    return 0;
}
