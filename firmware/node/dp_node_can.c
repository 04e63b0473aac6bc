/**
 * @file dp_node_can.c
 * @brief CAN thruster protocol: wrappers over the codec that cantools generates from holdfast.dbc, the CRC-8,
 *        the feedback receive path and the output queue. Frame layout, ids and rates: docs/node.md.
 *
 * The generated codec has one struct and one pack/unpack pair per frame (THR1_CMD .. THR8_CMD, ...). The
 * per-thruster switch below is spelled out by a macro over the DBC's thruster numbers so that a thruster index
 * always reaches the codec of its own frame, never a look-alike.
 */
#include "dp_node_priv.h"
#include "dp_math.h"
#include "holdfast_can.h"

#include <string.h>

/* The ids in dp_node_priv.h must be the DBC's. */
DP_STATIC_ASSERT(HOLDFAST_CAN_NODE_STATUS_FRAME_ID == DP_NODE_CAN_ID_STATUS, status_id_matches_dbc);
DP_STATIC_ASSERT(HOLDFAST_CAN_THR1_CMD_FRAME_ID == DP_NODE_CAN_ID_CMD0, cmd_id_matches_dbc);
DP_STATIC_ASSERT(HOLDFAST_CAN_THR8_CMD_FRAME_ID == DP_NODE_CAN_ID_CMD0 + 7u, cmd8_id_matches_dbc);
DP_STATIC_ASSERT(HOLDFAST_CAN_THR1_FB_FRAME_ID == DP_NODE_CAN_ID_FB0, fb_id_matches_dbc);
DP_STATIC_ASSERT(HOLDFAST_CAN_THR8_FB_FRAME_ID == DP_NODE_CAN_ID_FB0 + 7u, fb8_id_matches_dbc);
DP_STATIC_ASSERT(HOLDFAST_CAN_THR1_CMD_LENGTH == 8u && HOLDFAST_CAN_THR1_FB_LENGTH == 8u, frames_are_8_bytes);

/* Physical ranges of the DBC signals (the generated *_is_in_range checks the raw values on receive). */
#define CMD_F_MIN_N (-163840.0f)
#define CMD_F_MAX_N (163835.0f)
#define CMD_A_MAX_RAD (3.1416f)

uint8_t dp_node_crc8(uint32_t id, const uint8_t data[8])
{
    /* CRC-8 SAE J1850: poly x^8 + x^4 + x^3 + x^2 + 1 (0x1D), init 0xFF, MSB first, final xor 0xFF, over
     * [id & 0xFF, (id >> 8) & 0xFF, data[1], ..., data[7]]  (docs/node.md; check value "123456789" -> 0x4B). */
    uint8_t crc = 0xFFu;
    uint8_t bytes[9];
    unsigned k;
    unsigned b;
    bytes[0] = (uint8_t)(id & 0xFFu);
    bytes[1] = (uint8_t)((id >> 8) & 0xFFu);
    for (k = 1u; k < 8u; ++k) {
        bytes[k + 1u] = data[k];
    }
    for (k = 0u; k < 9u; ++k) {
        crc = (uint8_t)(crc ^ bytes[k]);
        for (b = 0u; b < 8u; ++b) {
            const uint8_t shifted = (uint8_t)((unsigned)crc << 1);
            crc = (crc & 0x80u) ? (uint8_t)(shifted ^ 0x1Du) : shifted;
        }
    }
    return (uint8_t)(crc ^ 0xFFu);
}

static float clampf(float x, float lo, float hi)
{
    if (!(x >= lo)) { /* also maps NaN to lo */
        return lo;
    }
    return (x > hi) ? hi : x;
}

#define DP_NODE_THR_LIST(X) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8)

void dp_node_can_pack_cmd(unsigned i, uint8_t counter, uint8_t enable, float f_N, float alpha_rad, uint8_t out[8])
{
    const float f = clampf(f_N, CMD_F_MIN_N, CMD_F_MAX_N);
    const float a = clampf(alpha_rad, -CMD_A_MAX_RAD, CMD_A_MAX_RAD);
    memset(out, 0, 8);
    switch (i + 1u) {
#define DP_NODE_PACK_CMD(n)                                                                                 \
    case n: {                                                                                               \
        struct holdfast_can_thr##n##_cmd_t m;                                                               \
        (void)holdfast_can_thr##n##_cmd_init(&m);                                                           \
        m.counter = holdfast_can_thr##n##_cmd_counter_encode((float)(counter & 0x0Fu));                     \
        m.enable = holdfast_can_thr##n##_cmd_enable_encode(enable ? 1.0f : 0.0f);                           \
        m.thrust_sp = holdfast_can_thr##n##_cmd_thrust_sp_encode(f);                                        \
        m.azimuth_sp = holdfast_can_thr##n##_cmd_azimuth_sp_encode(a);                                      \
        m.crc = 0u;                                                                                         \
        (void)holdfast_can_thr##n##_cmd_pack(out, &m, 8u);                                                  \
        m.crc = dp_node_crc8(HOLDFAST_CAN_THR##n##_CMD_FRAME_ID, out);                                      \
        (void)holdfast_can_thr##n##_cmd_pack(out, &m, 8u);                                                  \
        break;                                                                                              \
    }
        DP_NODE_THR_LIST(DP_NODE_PACK_CMD)
#undef DP_NODE_PACK_CMD
    default:
        break;
    }
}

int dp_node_can_unpack_fb(unsigned i, const uint8_t data[8], dp_node_fb_t *fb)
{
    int in_range = 0;
    memset(fb, 0, sizeof(*fb));
    switch (i + 1u) {
#define DP_NODE_UNPACK_FB(n)                                                                                \
    case n: {                                                                                               \
        struct holdfast_can_thr##n##_fb_t m;                                                                \
        if (holdfast_can_thr##n##_fb_unpack(&m, data, 8u) != 0) {                                           \
            return -1;                                                                                      \
        }                                                                                                   \
        in_range = holdfast_can_thr##n##_fb_thrust_is_in_range(m.thrust) &&                                 \
                   holdfast_can_thr##n##_fb_azimuth_is_in_range(m.azimuth) &&                               \
                   holdfast_can_thr##n##_fb_rpm_is_in_range(m.rpm);                                         \
        fb->crc = m.crc;                                                                                    \
        fb->counter = m.counter;                                                                            \
        fb->status = (uint8_t)((m.ready ? DP_NODE_FB_READY : 0u) | (m.fault ? DP_NODE_FB_FAULT : 0u) |      \
                               (m.local_ctrl ? DP_NODE_FB_LOCAL : 0u) | (m.running ? DP_NODE_FB_RUNNING : 0u)); \
        fb->f_N = holdfast_can_thr##n##_fb_thrust_decode(m.thrust);                                         \
        fb->alpha_rad = holdfast_can_thr##n##_fb_azimuth_decode(m.azimuth);                                 \
        fb->rpm = holdfast_can_thr##n##_fb_rpm_decode(m.rpm);                                               \
        break;                                                                                              \
    }
        DP_NODE_THR_LIST(DP_NODE_UNPACK_FB)
#undef DP_NODE_UNPACK_FB
    default:
        return -1;
    }
    return in_range ? 0 : -1;
}

void dp_node_can_pack_status(uint8_t counter, uint8_t mode, uint8_t avail_mask, uint8_t alarms, float nav_age_s,
                             uint8_t ctrl_flags, uint8_t alloc_iter, uint8_t n_thr, uint8_t out[8])
{
    struct holdfast_can_node_status_t m;
    memset(out, 0, 8);
    (void)holdfast_can_node_status_init(&m);
    m.counter = holdfast_can_node_status_counter_encode((float)(counter & 0x0Fu));
    m.mode = holdfast_can_node_status_mode_encode((float)(mode & 0x0Fu));
    m.avail_mask = avail_mask;
    m.alarms = alarms;
    m.nav_age = holdfast_can_node_status_nav_age_encode(clampf(nav_age_s, 0.0f, 2.55f));
    m.ctrl_flags = ctrl_flags;
    m.alloc_iter = alloc_iter;
    m.n_thr = holdfast_can_node_status_n_thr_encode((float)(n_thr & 0x0Fu));
    m.crc = 0u;
    (void)holdfast_can_node_status_pack(out, &m, 8u);
    m.crc = dp_node_crc8(HOLDFAST_CAN_NODE_STATUS_FRAME_ID, out);
    (void)holdfast_can_node_status_pack(out, &m, 8u);
}

dp_status_t dp_node_can_push(dp_node_t *self, uint32_t id, const uint8_t data[8])
{
    dp_can_frame_t *fr;
    if (self->can_count >= DP_NODE_CAN_TXQ_LEN) {
        self->n_can_txq_full++;
        return DP_ERR_FULL;
    }
    fr = &self->can_txq[(self->can_head + self->can_count) % DP_NODE_CAN_TXQ_LEN];
    fr->id = id;
    fr->len = 8u;
    memcpy(fr->data, data, 8);
    self->can_count++;
    return DP_OK;
}

size_t dp_node_tx_can(dp_node_t *self, dp_can_frame_t *frames, size_t max)
{
    size_t n = 0u;
    if (self == NULL || frames == NULL || !self->initialised) {
        return 0u;
    }
    while (n < max && self->can_count > 0u) {
        frames[n] = self->can_txq[self->can_head];
        self->can_head = (uint16_t)((self->can_head + 1u) % DP_NODE_CAN_TXQ_LEN);
        self->can_count--;
        n++;
    }
    return n;
}
