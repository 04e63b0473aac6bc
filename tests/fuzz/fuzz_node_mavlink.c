/* libFuzzer: the node's MAVLink input path (dp_node_rx_mavlink). The first byte picks the mode:
 *  bit 0 = 0: raw bytes, fed in chunks whose sizes come from the input (the parser sees any split);
 *  bit 0 = 1: records [msgid selector, payload length, payload...] framed by the harness into valid MAVLink 2
 *             packets (right CRC-extra), so the fuzzer reaches every handler (nav, params, commands, set mode);
 *  bits 1-2: signing off / required / required + outgoing (unsigned writes must then be refused);
 *  bit 3: two nav sources (NAV2_COMPID = 191: framed records whose selector byte has bit 7 set come from
 *         component 191, source B; the others from 190, source A).
 * Ticks are interleaved; invariants: fz_check_and_drain(). */
#include "fuzz_common.h"
#include "common/mavlink.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const uint32_t k_ids[] = {
    MAVLINK_MSG_ID_HEARTBEAT, MAVLINK_MSG_ID_GLOBAL_POSITION_INT, MAVLINK_MSG_ID_ATTITUDE,
    MAVLINK_MSG_ID_PARAM_REQUEST_LIST, MAVLINK_MSG_ID_PARAM_REQUEST_READ, MAVLINK_MSG_ID_PARAM_SET,
    MAVLINK_MSG_ID_COMMAND_LONG, MAVLINK_MSG_ID_COMMAND_INT, MAVLINK_MSG_ID_SET_MODE, MAVLINK_MSG_ID_SYS_STATUS,
    MAVLINK_MSG_ID_MISSION_REQUEST_LIST, MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL, MAVLINK_MSG_ID_SETUP_SIGNING,
    MAVLINK_MSG_ID_MISSION_ITEM_INT,
};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t k = 1;
    uint64_t t = 1000u;
    uint8_t mode;
    mavlink_status_t st;
    mavlink_message_t msg;
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    if (size < 1) {
        return 0;
    }
    mode = data[0];
    fz_init_nav((uint8_t)((mode >> 1) % 3u), (mode & 8u) ? 191u : 0u);
    memset(&st, 0, sizeof(st));
    while (k < size) {
        if (!(mode & 1u)) {
            size_t chunk = (size_t)(data[k] % 64u) + 1u;
            k++;
            if (chunk > size - k) {
                chunk = size - k;
            }
            (void)dp_node_rx_mavlink(&g_fz_node, data + k, chunk, t);
            k += chunk;
        } else {
            const mavlink_msg_entry_t *e;
            uint8_t len;
            uint8_t compid;
            if (k + 2 > size) {
                break;
            }
            memset(&msg, 0, sizeof(msg));
            msg.msgid = k_ids[data[k] % (sizeof(k_ids) / sizeof(k_ids[0]))];
            compid = (data[k] & 0x80u) ? 191u : 190u;
            len = data[k + 1];
            k += 2;
            if (len > size - k) {
                len = (uint8_t)(size - k);
            }
            e = mavlink_get_msg_entry(msg.msgid);
            if (e == NULL) {
                abort();
            }
            if (len > e->max_msg_len) {
                len = e->max_msg_len;
            }
            memcpy(_MAV_PAYLOAD_NON_CONST(&msg), data + k, len);
            k += len;
            (void)mavlink_finalize_message_buffer(&msg, 255, compid, &st, len, len, e->crc_extra);
            const uint16_t n = mavlink_msg_to_send_buffer(buf, &msg);
            (void)dp_node_rx_mavlink(&g_fz_node, buf, n, t);
        }
        t += 50000u;
        (void)dp_node_tick(&g_fz_node, t);
        fz_check_and_drain();
    }
    /* signing required: no unsigned write may ever be accepted (an accepted command can only be an unsigned
     * read-only one, counted in n_auth_reads), and no unsigned SETUP_SIGNING may change the key */
    if ((mode >> 1) % 3u != 0u && (g_fz_node.n_param_set_ok != 0u || g_fz_node.n_cmd_ok > g_fz_node.n_auth_reads ||
                                   g_fz_node.sign_key_gen != 0u)) {
        abort();
    }
    return 0;
}
