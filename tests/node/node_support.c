#include "node_support.h"

#include <math.h>
#include <string.h>

#include "common/mavlink.h"

uint8_t ts_crc8(const uint8_t *bytes, size_t n)
{
    static uint8_t table[256];
    static int built = 0;
    uint8_t crc = 0xFF;
    size_t k;
    if (!built) {
        for (int v = 0; v < 256; ++v) {
            uint8_t c = (uint8_t)v;
            for (int b = 0; b < 8; ++b) {
                c = (uint8_t)((c & 0x80) ? ((c << 1) ^ 0x1D) : (c << 1));
            }
            table[v] = c;
        }
        built = 1;
    }
    for (k = 0; k < n; ++k) {
        crc = table[crc ^ bytes[k]];
    }
    return (uint8_t)(crc ^ 0xFF);
}

static void put_i16(uint8_t *p, long v)
{
    const uint16_t u = (uint16_t)(int16_t)v;
    p[0] = (uint8_t)(u & 0xFF);
    p[1] = (uint8_t)(u >> 8);
}

static int16_t get_i16(const uint8_t *p)
{
    return (int16_t)(uint16_t)(p[0] | (p[1] << 8));
}

static uint8_t frame_crc(uint32_t id, const uint8_t d[8])
{
    uint8_t b[9];
    b[0] = (uint8_t)(id & 0xFF);
    b[1] = (uint8_t)(id >> 8);
    memcpy(b + 2, d + 1, 7);
    return ts_crc8(b, 9);
}

void ts_fb_frame(uint8_t out[8], unsigned i, uint8_t counter, int ready, int fault, int local, int running,
                 double f_N, double alpha_rad, double rpm)
{
    memset(out, 0, 8);
    out[1] = (uint8_t)((counter & 0x0F) | (ready ? 0x10 : 0) | (fault ? 0x20 : 0) | (local ? 0x40 : 0) |
                       (running ? 0x80 : 0));
    put_i16(out + 2, lround(f_N / 5.0));
    put_i16(out + 4, lround(alpha_rad / 1e-4));
    put_i16(out + 6, lround(rpm / 0.1));
    out[0] = frame_crc(0x120u + i, out);
}

int ts_cmd_decode(const dp_can_frame_t *fr, uint8_t *counter, int *enable, double *f_N, double *alpha_rad)
{
    *counter = fr->data[1] & 0x0F;
    *enable = (fr->data[1] >> 4) & 1;
    *f_N = get_i16(fr->data + 2) * 5.0;
    *alpha_rad = get_i16(fr->data + 4) * 1e-4;
    return (fr->len == 8 && frame_crc(fr->id, fr->data) == fr->data[0]) ? 0 : -1;
}

static void send_msg(dp_node_t *node, mavlink_message_t *msg, uint64_t t_us)
{
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    const uint16_t n = mavlink_msg_to_send_buffer(buf, msg);
    (void)dp_node_rx_mavlink(node, buf, n, t_us);
}

void ts_nav_src(dp_node_t *node, uint8_t compid, int32_t lat_e7, int32_t lon_e7, double vn, double ve, double yaw,
                double r, uint64_t t_us)
{
    mavlink_message_t msg;
    mavlink_status_t st;
    memset(&st, 0, sizeof(st));
    mavlink_msg_global_position_int_pack_status(42, compid, &st, &msg, (uint32_t)(t_us / 1000), lat_e7, lon_e7, 0,
                                                0, (int16_t)lround(vn * 100), (int16_t)lround(ve * 100), 0, 0);
    send_msg(node, &msg, t_us);
    mavlink_msg_attitude_pack_status(42, compid, &st, &msg, (uint32_t)(t_us / 1000), 0, 0, (float)yaw, 0, 0,
                                     (float)r);
    send_msg(node, &msg, t_us);
}

void ts_nav(dp_node_t *node, int32_t lat_e7, int32_t lon_e7, double vn, double ve, double yaw, double r,
            uint64_t t_us)
{
    ts_nav_src(node, 220, lat_e7, lon_e7, vn, ve, yaw, r, t_us);
}

void ts_fb_all(dp_node_t *node, uint8_t counter, const double *f_N, const double *alpha, uint64_t t_us)
{
    uint8_t d[8];
    for (unsigned i = 0; i < node->cfg.ctrl.alloc.n_thr; ++i) {
        ts_fb_frame(d, i, counter, 1, 0, 0, 1, f_N ? f_N[i] : 0.0, alpha ? alpha[i] : 0.0, 0.0);
        (void)dp_node_rx_can(node, 0x120u + i, d, 8, t_us);
    }
}

void ts_drain(dp_node_t *node)
{
    dp_can_frame_t fr[DP_NODE_CAN_TXQ_LEN];
    uint8_t buf[DP_NODE_MAV_TXBUF_LEN];
    while (dp_node_tx_can(node, fr, DP_NODE_CAN_TXQ_LEN) > 0) {
    }
    while (dp_node_tx_mavlink(node, buf, sizeof(buf)) > 0) {
    }
}
