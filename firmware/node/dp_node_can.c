/**
 * @file dp_node_can.c
 * @brief CAN thruster protocol: wrappers over the codec that cantools generates from holdfast.dbc, the CRC-8,
 *        the feedback receive path (next to the codec it uses; it calls only the core's watchdog) and the transmit
 *        adapter (each tick's command and status frames from the core's state, the output queue).
 *        Frame layout, ids and rates: docs/node.md.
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

/* Physical range of the azimuth signals (the generated *_is_in_range checks the raw values on receive). The
 * thrust signals' ranges are per thruster: the DBC is generated for the vessel (tools/codegen/gen_dbc.py), and
 * dp_node_can_thrust_range reads them back from the generated codec. */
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

int dp_node_can_thrust_range(unsigned i, float *lo_N, float *hi_N)
{
    /* the physical values of the 16-bit signed raw extremes, the narrower of the command and feedback signal */
    switch (i + 1u) {
#define DP_NODE_THRUST_RANGE(n)                                                                             \
    case n: {                                                                                               \
        const float c_lo = holdfast_can_thr##n##_cmd_thrust_sp_decode((int16_t)INT16_MIN);                  \
        const float c_hi = holdfast_can_thr##n##_cmd_thrust_sp_decode((int16_t)INT16_MAX);                  \
        const float f_lo = holdfast_can_thr##n##_fb_thrust_decode((int16_t)INT16_MIN);                      \
        const float f_hi = holdfast_can_thr##n##_fb_thrust_decode((int16_t)INT16_MAX);                      \
        *lo_N = (c_lo > f_lo) ? c_lo : f_lo;                                                                \
        *hi_N = (c_hi < f_hi) ? c_hi : f_hi;                                                                \
        return 0;                                                                                           \
    }
        DP_NODE_THR_LIST(DP_NODE_THRUST_RANGE)
#undef DP_NODE_THRUST_RANGE
    default:
        break;
    }
    *lo_N = 0.0f;
    *hi_N = 0.0f;
    return -1;
}

void dp_node_can_pack_cmd(unsigned i, uint8_t counter, uint8_t enable, float f_N, float alpha_rad, uint8_t out[8])
{
    float f_lo;
    float f_hi;
    float f;
    const float a = clampf(alpha_rad, -CMD_A_MAX_RAD, CMD_A_MAX_RAD);
    (void)dp_node_can_thrust_range(i, &f_lo, &f_hi);
    f = clampf(f_N, f_lo, f_hi);
    memset(out, 0, 8);
    switch (i + 1u) {
#define DP_NODE_PACK_CMD(n)                                                                                 \
    case n: {                                                                                               \
        struct holdfast_can_thr##n##_cmd_t m;                                                               \
        (void)holdfast_can_thr##n##_cmd_init(&m);                                                           \
        m.counter = holdfast_can_thr##n##_cmd_counter_encode((float)(counter & DP_NODE_CNT_MASK));                     \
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
    m.counter = holdfast_can_node_status_counter_encode((float)(counter & DP_NODE_CNT_MASK));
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

/* ---------------------------------------------------------------------------------------------------------------- */
/* Receive path (node core level: it updates the thruster state and calls only the core's watchdog)               */
/* ---------------------------------------------------------------------------------------------------------------- */

/* Alive-counter step from a to b (4-bit counters, docs/node.md). */
static uint8_t cnt_delta(uint8_t b, uint8_t a)
{
    return (uint8_t)((unsigned)(b - a) & DP_NODE_CNT_MASK);
}

dp_status_t dp_node_can_rx(dp_node_t *self, uint32_t id, const uint8_t *data, uint8_t len, uint64_t t_us)
{
    dp_node_fb_t fb;
    dp_node_thr_t *th;
    unsigned i;
    uint8_t delta;
    const int is_fb = (id >= DP_NODE_CAN_ID_FB0) && (id < DP_NODE_CAN_ID_FB0 + self->cfg.ctrl.alloc.n_thr);
    if ((data == NULL && len > 0u) || id > 0x7FFu) {
        return DP_ERR_INVAL;
    }
    if (!dp_node_time_ok(self, t_us)) {
        return DP_ERR_INVAL;
    }
    dp_count(&self->n_can_rx);
    if (len > 8u) {
        /* no classic CAN frame is longer: counted (and per thruster for a feedback id), nothing else changes */
        dp_count(&self->n_can_bad_len);
        if (is_fb) {
            dp_count(&self->thr[id - DP_NODE_CAN_ID_FB0].n_fb_len);
        }
        return DP_ERR_INVAL;
    }
    if (!is_fb) {
        dp_count(&self->n_can_ignored);
        return DP_OK;
    }
    i = (unsigned)(id - DP_NODE_CAN_ID_FB0);
    th = &self->thr[i];
    if (len != 8u) {
        dp_count(&th->n_fb_len);
        th->good_run = 0u;
        return DP_ERR_INVAL;
    }
    if (th->have_counter && (memcmp(data, th->last_fb, 8u) == 0)) {
        /* an exact repeat of the last accepted frame (a duplicating bus or gateway): dropped and counted; it
         * neither resets the good-frame run nor moves the counter reference */
        dp_count(&th->n_fb_dup);
        return DP_ERR_SEQ;
    }
    if (dp_node_crc8(id, data) != data[0]) {
        dp_count(&th->n_fb_crc);
        th->good_run = 0u;
        return DP_ERR_CRC;
    }
    if (dp_node_can_unpack_fb(i, data, &fb) != 0) {
        dp_count(&th->n_fb_range);
        th->good_run = 0u;
        return DP_ERR_RANGE;
    }
    if (th->have_counter) {
        delta = cnt_delta(fb.counter, th->last_counter);
        if (delta == 0u || delta > self->cfg.cnt_max_delta) {
            /* out of sequence (repeated counter with other data, or too far ahead). Resynchronise only on two
             * agreeing frames: this one is accepted if it follows, in sequence, the out-of-sequence frame before
             * it; otherwise it is refused and becomes that candidate. */
            const uint8_t dc = cnt_delta(fb.counter, th->resync_counter);
            if (!(th->have_resync && dc != 0u && dc <= self->cfg.cnt_max_delta)) {
                th->resync_counter = fb.counter;
                th->have_resync = 1u;
                dp_count(&th->n_fb_seq);
                th->good_run = 0u;
                return DP_ERR_SEQ;
            }
        }
    }
    th->have_resync = 0u;
    th->have_counter = 1u;
    th->last_counter = fb.counter;
    memcpy(th->last_fb, data, 8u);
    th->t_fb_us = (t_us == 0u) ? 1u : t_us;
    th->f_fb_N = (dp_real_t)fb.f_N;
    th->alpha_fb_rad = (dp_real_t)fb.alpha_rad;
    th->rpm_fb = (dp_real_t)fb.rpm;
    th->status = fb.status;
    dp_count(&th->n_fb_ok);
    if ((fb.status & (DP_NODE_FB_READY | DP_NODE_FB_FAULT | DP_NODE_FB_LOCAL)) == DP_NODE_FB_READY) {
        if (th->good_run < 255u) {
            th->good_run++;
        }
    } else {
        th->good_run = 0u;
    }
    dp_node_thr_eval(self, i, t_us); /* a fault bit takes the thruster out of the allocation at once */
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Transmit adapter: the command and status frames of each tick, the output queue                                 */
/* ---------------------------------------------------------------------------------------------------------------- */

/** Queue the command frame of thruster i from its command state (thrust only while enabled); advance its counter. */
static void queue_cmd(dp_node_t *self, unsigned i)
{
    uint8_t data[8];
    dp_node_thr_t *th = &self->thr[i];
    dp_node_can_pack_cmd(i, th->cmd_counter, th->cmd_enable, (float)(th->cmd_enable ? th->f_cmd_N : DP_R(0.0)),
                         (float)dp_wrap_pi(th->alpha_cmd_rad), data);
    th->cmd_counter = (uint8_t)((th->cmd_counter + 1u) & DP_NODE_CNT_MASK);
    (void)dp_node_can_push(self, DP_NODE_CAN_ID_CMD0 + i, data);
}

void dp_node_can_tick(dp_node_t *self, uint64_t t_us)
{
    uint8_t data[8];
    unsigned i;
    uint64_t age = dp_node_nav_age_us(self, t_us);
    float age_s = (age > 2550000u) ? 2.55f : (float)age * 1e-6f;
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        queue_cmd(self, i);
    }
    dp_node_can_pack_status(self->status_counter, (uint8_t)self->mode, (uint8_t)(self->avail_mask & 0xFFu),
                            (uint8_t)(self->alarms & 0xFFu), age_s, (uint8_t)(self->out.flags & 0xFFu),
                            (uint8_t)(self->out.alloc_iter > 255u ? 255u : self->out.alloc_iter),
                            self->cfg.ctrl.alloc.n_thr, data);
    self->status_counter = (uint8_t)((self->status_counter + 1u) & DP_NODE_CNT_MASK);
    (void)dp_node_can_push(self, DP_NODE_CAN_ID_STATUS, data);
}

void dp_node_can_stop(dp_node_t *self)
{
    unsigned i;
    /* frames still queued are superseded by the stop frames; dropping them guarantees the stop frames fit */
    self->can_head = 0u;
    self->can_count = 0u;
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        queue_cmd(self, i);
    }
}

dp_status_t dp_node_can_push(dp_node_t *self, uint32_t id, const uint8_t data[8])
{
    dp_can_frame_t *fr;
    if (self->can_count >= DP_NODE_CAN_TXQ_LEN) {
        dp_count(&self->n_can_txq_full);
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
