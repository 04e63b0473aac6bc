/**
 * @file dp_node_mav.c
 * @brief MAVLink 2 side of the node, on the C library mavgen generates at build time from the pinned pymavlink's
 *        common.xml: parser and signing (HMAC-style SHA-256 signature of the MAVLink 2 spec, checked by the
 *        library), nav input, parameter protocol, commands, telemetry and STATUSTEXT alarms.
 *
 * Messages and why: docs/node.md. Everything the library needs lives in the node's opaque mav_priv storage (no
 * channel globals of the library are referenced).
 */
#include "dp_node_priv.h"
#include "dp_math.h"

#include <string.h>

#include "common/mavlink.h"

typedef struct {
    mavlink_status_t rx_status;
    mavlink_status_t rx_rstatus;
    mavlink_message_t rx_buf;
    mavlink_message_t rx_msg;
    mavlink_status_t tx_status;
    mavlink_message_t tx_msg;
    mavlink_signing_t signing;
    mavlink_signing_streams_t streams;
    uint8_t applied_require;  /**< signing settings last applied (the adapter compares cfg with them) */
    uint8_t applied_outgoing;
    uint8_t applied_key_set;
    uint8_t applied_link_id;
    uint8_t rx_verified; /* 1: the packet being handled carried a signature that checked (key and timestamp) */
} mav_priv_t;

DP_STATIC_ASSERT(sizeof(mav_priv_t) <= DP_NODE_MAV_PRIV_LEN, mav_priv_fits);
DP_STATIC_ASSERT(MAVLINK_MAX_PACKET_LEN <= 280, max_packet_len);
DP_STATIC_ASSERT(MAVLINK_MAX_SIGNING_STREAMS == DP_NODE_SIGN_STREAMS_MAX, sign_streams_max);

/*
 * Modes as a stock GCS shows them (docs/gcs.md): HEARTBEAT autopilot MAV_AUTOPILOT_ARDUPILOTMEGA, type
 * MAV_TYPE_SURFACE_BOAT, and ArduPilot Rover's custom-mode numbers for the DP meanings, so that MAVProxy
 * (pymavlink's mode_mapping_rover) and QGroundControl (its ArduPilot Rover plugin) name them and set them.
 */
#define GCS_MODE_MANUAL 0u  /* STANDBY: DP off, thrust ramps down */
#define GCS_MODE_HOLD 4u    /* AUTO, hold position and heading */
#define GCS_MODE_GUIDED 15u /* AUTO, move to a setpoint */
/* MAVLink FTP (FILE_TRANSFER_PROTOCOL payload): the node serves no files; every request gets a NAK */
#define FTP_OP_NAK 129u
#define FTP_OP_OPEN_RO 4u
#define FTP_OP_OPEN_WO 11u
#define FTP_OP_CREATE 6u
#define FTP_ERR_UNKNOWN_COMMAND 7u
#define FTP_ERR_FILE_NOT_FOUND 10u
/* AUTOPILOT_VERSION.flight_sw_version (major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE) */
#define HOLDFAST_SW_VERSION ((0u << 24) | (12u << 16) | (0u << 8) | (uint32_t)FIRMWARE_VERSION_TYPE_DEV)
#define DEG_PER_RAD DP_R(57.295779513082320876798)

static mav_priv_t *priv(dp_node_t *self)
{
    return (mav_priv_t *)(void *)self->mav_priv.raw;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Output buffer                                                                                                     */
/* ---------------------------------------------------------------------------------------------------------------- */

/** Length of the packet starting at p (MAVLink 2: 10 header + payload + 2 CRC [+ 13 signature]). */
static size_t packet_len(const uint8_t *p)
{
    size_t n = (size_t)MAVLINK_NUM_NON_PAYLOAD_BYTES + p[1];
    if (p[2] & MAVLINK_IFLAG_SIGNED) {
        n += MAVLINK_SIGNATURE_BLOCK_LEN;
    }
    return n;
}

static void signing_time(dp_node_t *self)
{
    mav_priv_t *m = priv(self);
    /* 10 us units since 2015-01-01: the configured base plus the monotonic time since init */
    const uint64_t now = self->cfg.sign_timestamp0 + (self->t_last_us - self->t_init_us) / 10u;
    if (now > m->signing.timestamp) {
        m->signing.timestamp = now;
    }
}

/** Serialise priv->tx_msg (already packed and finalised) into the output buffer. */
static void push_msg(dp_node_t *self)
{
    mav_priv_t *m = priv(self);
    uint8_t buf[MAVLINK_MAX_PACKET_LEN];
    const uint16_t len = mavlink_msg_to_send_buffer(buf, &m->tx_msg);
    if ((size_t)self->mav_tail + len > DP_NODE_MAV_TXBUF_LEN && self->mav_head > 0u) {
        const uint16_t used = (uint16_t)(self->mav_tail - self->mav_head);
        memmove(self->mav_tx, self->mav_tx + self->mav_head, used);
        self->mav_head = 0u;
        self->mav_tail = used;
    }
    if ((size_t)self->mav_tail + len > DP_NODE_MAV_TXBUF_LEN) {
        dp_count(&self->n_mav_tx_full);
        return;
    }
    memcpy(self->mav_tx + self->mav_tail, buf, len);
    self->mav_tail = (uint16_t)(self->mav_tail + len);
}

static size_t tx_free(const dp_node_t *self)
{
    return DP_NODE_MAV_TXBUF_LEN - (size_t)(self->mav_tail - self->mav_head);
}

size_t dp_node_tx_mavlink(dp_node_t *self, uint8_t *buf, size_t cap)
{
    size_t n = 0u;
    if (self == NULL || buf == NULL || !self->initialised) {
        return 0u;
    }
    while (self->mav_head < self->mav_tail) {
        const size_t len = packet_len(self->mav_tx + self->mav_head);
        if (n + len > cap) {
            break;
        }
        memcpy(buf + n, self->mav_tx + self->mav_head, len);
        n += len;
        self->mav_head = (uint16_t)(self->mav_head + len);
    }
    if (self->mav_head == self->mav_tail) {
        self->mav_head = 0u;
        self->mav_tail = 0u;
    }
    return n;
}

#define SYS self->cfg.sysid, self->cfg.compid, &priv(self)->tx_status, &priv(self)->tx_msg
static void sync_signing(dp_node_t *self);
/* every packet sent follows the signing settings in force (a store load may have set a key since the last tick) */
#define BEGIN_TX() (sync_signing(self), signing_time(self))

/* ---------------------------------------------------------------------------------------------------------------- */
/* Signing                                                                                                           */
/* ---------------------------------------------------------------------------------------------------------------- */

/** Writes (state-changing messages) must be signed when SIGN_REQUIRE = 1; everything else may come unsigned. */
static int is_write(uint32_t msgid)
{
    return msgid == MAVLINK_MSG_ID_COMMAND_LONG || msgid == MAVLINK_MSG_ID_COMMAND_INT ||
           msgid == MAVLINK_MSG_ID_PARAM_SET || msgid == MAVLINK_MSG_ID_SET_MODE ||
           msgid == MAVLINK_MSG_ID_MISSION_ITEM_INT;
}

/* SIGN_REQUIRE = 1: an unsigned PARAM_SET / SET_MODE is refused by the framing; a COMMAND_LONG / COMMAND_INT and
 * SETUP_SIGNING pass it and are judged by their content (a read-only command such as REQUEST_MESSAGE is answered
 * unsigned, without an alarm: is_write_command, handle_setup_signing). */
static bool accept_unsigned_reads(const mavlink_status_t *status, uint32_t msgid)
{
    (void)status;
    return !is_write(msgid) || msgid == MAVLINK_MSG_ID_COMMAND_LONG || msgid == MAVLINK_MSG_ID_COMMAND_INT;
}

/* a key is set but SIGN_REQUIRE = 0: signatures are checked (a key change must be signed), nothing is refused */
static bool accept_unsigned_all(const mavlink_status_t *status, uint32_t msgid)
{
    (void)status;
    (void)msgid;
    return true;
}

/**
 * 1 if msg, the packet being handled, carried a signature that the present key verified and that the receive
 * loop accepted (dp_node_mav_rx: rx_verified; a new stream before a trusted time is not verified).
 */
static int authentic(dp_node_t *self, const mavlink_message_t *msg)
{
    const mav_priv_t *m = priv(self);
    return (msg == &m->rx_msg) && (m->rx_verified != 0u);
}

/** Commands that change the node: refused unsigned while SIGN_REQUIRE = 1 (the others are reads or unsupported
 *  and are answered as usual). */
static int is_write_command(uint16_t cmd)
{
    return cmd == MAV_CMD_DO_SET_MODE || cmd == MAV_CMD_COMPONENT_ARM_DISARM || cmd == MAV_CMD_DO_REPOSITION;
}

static void apply_signing(dp_node_t *self)
{
    mav_priv_t *m = priv(self);
    m->applied_require = self->cfg.sign_require;
    m->applied_outgoing = self->cfg.sign_outgoing;
    m->applied_key_set = self->cfg.sign_key_set;
    m->applied_link_id = self->cfg.sign_link_id;
    memcpy(m->signing.secret_key, self->cfg.sign_key, DP_NODE_SIGN_KEY_LEN);
    m->signing.link_id = self->cfg.sign_link_id;
    m->signing.flags = self->cfg.sign_outgoing ? MAVLINK_SIGNING_FLAG_SIGN_OUTGOING : 0u;
    m->signing.accept_unsigned_callback = self->cfg.sign_require ? accept_unsigned_reads : accept_unsigned_all;
    m->rx_status.signing = self->cfg.sign_key_set ? &m->signing : NULL;
    m->rx_status.signing_streams = &m->streams;
    m->tx_status.signing = (self->cfg.sign_outgoing && self->cfg.sign_key_set) ? &m->signing : NULL;
    m->tx_status.signing_streams = &m->streams;
}

/*
 * The MAVLink adapter follows the configuration's signing settings by comparing them with the ones it last applied
 * (a SIGN_REQUIRE write in the parameter table calls nothing up here). Called before every received byte, so a
 * packet after a PARAM_SET of SIGN_REQUIRE in the same buffer is already judged by the new setting, and before
 * every packet sent. The key itself changes only through dp_node_set_signing, which applies it at once, and the
 * parameter store's load, which sets one only where none was (key_set 0 -> 1, seen here).
 */
static void sync_signing(dp_node_t *self)
{
    mav_priv_t *m = priv(self);
    if ((m->applied_require != self->cfg.sign_require) || (m->applied_outgoing != self->cfg.sign_outgoing) ||
        (m->applied_key_set != self->cfg.sign_key_set) || (m->applied_link_id != self->cfg.sign_link_id)) {
        apply_signing(self);
    }
}

void dp_node_mav_init(dp_node_t *self)
{
    mav_priv_t *m = priv(self);
    memset(m, 0, sizeof(*m));
    m->rx_status.parse_state = MAVLINK_PARSE_STATE_IDLE;
    m->signing.timestamp = self->cfg.sign_timestamp0;
    apply_signing(self);
}

dp_status_t dp_node_set_signing(dp_node_t *self, const uint8_t key[DP_NODE_SIGN_KEY_LEN], uint8_t require,
                                uint8_t outgoing)
{
    if (self == NULL) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    if ((require || outgoing) && key == NULL) {
        return DP_ERR_INVAL;
    }
    if (key != NULL) {
        memcpy(self->cfg.sign_key, key, DP_NODE_SIGN_KEY_LEN);
        self->cfg.sign_key_set = 1u;
    } else {
        memset(self->cfg.sign_key, 0, DP_NODE_SIGN_KEY_LEN);
        self->cfg.sign_key_set = 0u;
    }
    self->cfg.sign_require = require ? 1u : 0u;
    self->cfg.sign_outgoing = outgoing ? 1u : 0u;
    self->sign_key_gen++;
    apply_signing(self);
    self->param_gen++; /* the key is persisted with the parameters (a generation: wraps, never saturates) */
    return DP_OK;
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Telemetry                                                                                                         */
/* ---------------------------------------------------------------------------------------------------------------- */

static uint32_t boot_ms(const dp_node_t *self)
{
    return (uint32_t)((self->t_last_us - self->t_init_us) / 1000u);
}

/** HEARTBEAT.custom_mode: the node's mode on ArduPilot Rover's numbers. */
static uint32_t gcs_mode(const dp_node_t *self)
{
    if (self->mode != DP_NODE_MODE_AUTO) {
        return GCS_MODE_MANUAL;
    }
    return (self->auto_kind == DP_NODE_AUTO_GUIDED) ? GCS_MODE_GUIDED : GCS_MODE_HOLD;
}

static void send_heartbeat(dp_node_t *self)
{
    uint8_t base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    uint8_t state = MAV_STATE_STANDBY;
    if (self->mode == DP_NODE_MODE_AUTO) {
        base = (uint8_t)(base | MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_GUIDED_ENABLED |
                         MAV_MODE_FLAG_STABILIZE_ENABLED);
        state = MAV_STATE_ACTIVE;
    }
    if (self->alarms & (DP_NODE_ALARM_NAV_TIMEOUT | DP_NODE_ALARM_NO_THRUSTER)) {
        state = MAV_STATE_CRITICAL;
    }
    BEGIN_TX();
    (void)mavlink_msg_heartbeat_pack_status(SYS, MAV_TYPE_SURFACE_BOAT, MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                            gcs_mode(self), state);
    push_msg(self);
}

static uint16_t sat16(uint32_t x)
{
    return (x > 0xFFFFu) ? (uint16_t)0xFFFFu : (uint16_t)x;
}

static void send_sys_status(dp_node_t *self)
{
    const uint32_t present = MAV_SYS_STATUS_SENSOR_GPS | MAV_SYS_STATUS_SENSOR_3D_MAG |
                             MAV_SYS_STATUS_SENSOR_YAW_POSITION | MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL |
                             MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    uint32_t enabled = MAV_SYS_STATUS_SENSOR_GPS | MAV_SYS_STATUS_SENSOR_3D_MAG |
                       MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    uint32_t health = 0u;
    uint32_t can_crc = 0u;
    uint32_t mav_err;
    uint32_t can_seq = 0u;
    unsigned i;
    const uint32_t all = (1u << self->cfg.ctrl.alloc.n_thr) - 1u;
    if (self->mode == DP_NODE_MODE_AUTO) {
        enabled |= MAV_SYS_STATUS_SENSOR_YAW_POSITION | MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL;
    }
    if (self->nav.have_pos && self->t_last_us - self->nav.t_pos_us <= self->cfg.nav_stale_us) {
        health |= MAV_SYS_STATUS_SENSOR_GPS;
    }
    if (self->nav.have_att && self->t_last_us - self->nav.t_att_us <= self->cfg.nav_stale_us) {
        health |= MAV_SYS_STATUS_SENSOR_3D_MAG;
    }
    if (self->avail_mask == all) {
        health |= MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    }
    /* no geofence, no pre-arm sensor: neither present nor enabled, reported healthy so that a GCS that compares
     * health bits alone (MAVProxy's fence module: "fence breach") raises nothing */
    health |= MAV_SYS_STATUS_GEOFENCE;
    if (!(self->alarms & (DP_NODE_ALARM_CTRL_REJECT | DP_NODE_ALARM_SATURATED | DP_NODE_ALARM_NAV_STALE))) {
        health |= MAV_SYS_STATUS_SENSOR_YAW_POSITION | MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL;
    }
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        dp_count_n(&can_crc, self->thr[i].n_fb_crc);
        dp_count_n(&can_seq, self->thr[i].n_fb_seq);
    }
    mav_err = self->n_mav_crc;
    dp_count_n(&mav_err, self->n_mav_parse_err);
    BEGIN_TX();
    /* errors_comm: MAVLink CRC + framing errors; errors_count1..4: CAN CRC, CAN counter, refused unsigned writes,
     * rejected nav messages (docs/node.md) */
    (void)mavlink_msg_sys_status_pack_status(SYS, present, enabled, health, 0u, UINT16_MAX, -1, -1, 0u,
                                             sat16(mav_err), sat16(can_crc),
                                             sat16(can_seq), sat16(self->n_auth_refused), sat16(self->n_nav_rejected),
                                             0u, 0u, 0u);
    push_msg(self);
}

static void send_pose(dp_node_t *self)
{
    dp_vec3_t eta;
    dp_vec3_t nu;
    dp_real_t hdg_deg;
    uint16_t hdg;
    if (!self->nav.have_pos || !self->nav.have_att || !self->datum_valid) {
        return;
    }
    eta[0] = self->nav.x_m;
    eta[1] = self->nav.y_m;
    eta[2] = self->nav.psi_rad;
    (void)nu;
    hdg_deg = self->nav.psi_rad * DEG_PER_RAD;
    if (hdg_deg < DP_R(0.0)) {
        hdg_deg += DP_R(360.0);
    }
    hdg = (uint16_t)(DP_FLOOR(hdg_deg * DP_R(100.0) + DP_R(0.5)));
    if (hdg >= 36000u) {
        hdg = 0u;
    }
    BEGIN_TX();
    (void)mavlink_msg_global_position_int_pack_status(
        SYS, boot_ms(self), self->nav.lat_e7, self->nav.lon_e7, 0, 0,
        (int16_t)DP_FLOOR(self->nav.vn_m_s * DP_R(100.0) + DP_R(0.5)),
        (int16_t)DP_FLOOR(self->nav.ve_m_s * DP_R(100.0) + DP_R(0.5)), 0, hdg);
    push_msg(self);
    BEGIN_TX();
    (void)mavlink_msg_attitude_pack_status(SYS, boot_ms(self), 0.0f, 0.0f, (float)eta[2], 0.0f, 0.0f,
                                           (float)self->nav.r_rad_s);
    push_msg(self);
    BEGIN_TX();
    (void)mavlink_msg_local_position_ned_pack_status(SYS, boot_ms(self), (float)eta[0], (float)eta[1], 0.0f,
                                                     (float)self->nav.vn_m_s, (float)self->nav.ve_m_s, 0.0f);
    push_msg(self);
}

static void send_setpoint(dp_node_t *self)
{
    /* ignore z, vz, accelerations and yaw rate: x, y, vx, vy, yaw are the DP setpoint */
    const uint16_t mask = POSITION_TARGET_TYPEMASK_Z_IGNORE | POSITION_TARGET_TYPEMASK_VZ_IGNORE |
                          POSITION_TARGET_TYPEMASK_AX_IGNORE | POSITION_TARGET_TYPEMASK_AY_IGNORE |
                          POSITION_TARGET_TYPEMASK_AZ_IGNORE | POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
    int32_t lat;
    int32_t lon;
    if (self->mode != DP_NODE_MODE_AUTO) {
        return;
    }
    BEGIN_TX();
    (void)mavlink_msg_position_target_local_ned_pack_status(
        SYS, boot_ms(self), MAV_FRAME_LOCAL_NED, mask, (float)self->sp[0], (float)self->sp[1], 0.0f,
        (float)self->sp_rate[0], (float)self->sp_rate[1], 0.0f, 0.0f, 0.0f, 0.0f, (float)self->sp[2], 0.0f);
    push_msg(self);
    dp_node_geo_from_local(self, self->sp[0], self->sp[1], &lat, &lon);
    BEGIN_TX();
    (void)mavlink_msg_position_target_global_int_pack_status(
        SYS, boot_ms(self), MAV_FRAME_GLOBAL_INT, mask, lat, lon, 0.0f, (float)self->sp_rate[0],
        (float)self->sp_rate[1], 0.0f, 0.0f, 0.0f, 0.0f, (float)self->sp[2], 0.0f);
    push_msg(self);
}

static void send_actuators(dp_node_t *self)
{
    /* actuator[i] thrust command N, [8+i] azimuth command rad, [16+i] thrust feedback N, [24+i] azimuth
     * feedback rad, for thruster i (0-based); active: one bit per used slot */
    float act[32];
    uint32_t active = 0u;
    unsigned i;
    memset(act, 0, sizeof(act));
    for (i = 0u; i < self->cfg.ctrl.alloc.n_thr; ++i) {
        act[i] = self->thr[i].cmd_enable ? (float)self->thr[i].f_cmd_N : 0.0f;
        act[8u + i] = (float)self->thr[i].alpha_cmd_rad;
        act[16u + i] = (float)self->thr[i].f_fb_N;
        act[24u + i] = (float)self->thr[i].alpha_fb_rad;
        active |= (1u << i) | (1u << (8u + i)) | (1u << (16u + i)) | (1u << (24u + i));
    }
    BEGIN_TX();
    (void)mavlink_msg_actuator_output_status_pack_status(SYS, self->t_last_us - self->t_init_us, active, act);
    push_msg(self);
}

static void send_vect(dp_node_t *self, const char *name, const dp_vec3_t v)
{
    /* the library copies all 10 bytes of the name field: pad the literal */
    char nm[MAVLINK_MSG_DEBUG_VECT_FIELD_NAME_LEN];
    size_t k = 0u;
    memset(nm, 0, sizeof(nm));
    while (k < sizeof(nm) && name[k] != '\0') {
        nm[k] = name[k];
        k++;
    }
    BEGIN_TX();
    (void)mavlink_msg_debug_vect_pack_status(SYS, nm, self->t_last_us - self->t_init_us, (float)v[0],
                                             (float)v[1], (float)v[2]);
    push_msg(self);
}

static void send_internals(dp_node_t *self)
{
    if (self->mode != DP_NODE_MODE_AUTO) {
        return;
    }
    send_vect(self, "d_hat", self->out.d_hat);
    send_vect(self, "L_hat", self->out.L_hat);
    send_vect(self, "s_v", self->out.s_v);
    send_vect(self, "chi", self->out.chi);
    send_vect(self, "tau_c", self->out.tau_c);
}

/* The node's severity on the MAVLink scale. */
static uint8_t mav_severity(dp_node_severity_t sev)
{
    switch (sev) {
    case DP_NODE_SEV_CRITICAL:
        return MAV_SEVERITY_CRITICAL;
    case DP_NODE_SEV_ERROR:
        return MAV_SEVERITY_ERROR;
    case DP_NODE_SEV_WARNING:
        return MAV_SEVERITY_WARNING;
    default:
        return MAV_SEVERITY_INFO;
    }
}

void dp_node_mav_statustext(dp_node_t *self, dp_node_severity_t severity, const char *text)
{
    char t[MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN];
    size_t n = 0u;
    memset(t, 0, sizeof(t));
    while (n < sizeof(t) && text[n] != '\0') {
        t[n] = text[n];
        n++;
    }
    BEGIN_TX();
    (void)mavlink_msg_statustext_pack_status(SYS, mav_severity(severity), t, 0u, 0u);
    push_msg(self);
}

static void send_param(dp_node_t *self, uint16_t idx)
{
    char name[DP_NODE_PARAM_NAME_LEN + 1];
    uint8_t type = 0u;
    if (dp_node_param_info(idx, name, &type) != DP_OK) {
        return;
    }
    BEGIN_TX();
    (void)mavlink_msg_param_value_pack_status(SYS, name, dp_node_param_value(&self->cfg, idx), type,
                                              dp_node_param_count(), idx);
    push_msg(self);
}

static void send_ack(dp_node_t *self, uint16_t cmd, uint8_t result, const mavlink_message_t *req)
{
    if (result == MAV_RESULT_ACCEPTED) {
        dp_count(&self->n_cmd_ok);
    } else {
        dp_count(&self->n_cmd_rejected);
    }
    BEGIN_TX();
    (void)mavlink_msg_command_ack_pack_status(SYS, cmd, result, 0u, 0, req->sysid, req->compid);
    push_msg(self);
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Alarms                                                                                                            */
/* ---------------------------------------------------------------------------------------------------------------- */

static const char *const k_alarm_text[DP_NODE_ALARM_COUNT] = {
    "nav stale: holding thrust", "nav timeout: standby", "nav input rejected", "thruster lost",
    "no thruster available", "control input rejected", "thrust saturated", "unsigned write refused",
    "parameter store fault", "thruster monitor: fault latched", "nav jump rejected", "nav frozen",
    "nav dead reckoning", "consequence: a single failure would not hold",
    "nav estimator stale: predicting", "nav sources disagree",
};
/* severity by meaning (docs/gcs.md): CRITICAL = DP has stopped or cannot hold (nav timeout -> standby, no
 * thruster); ERROR = DP holds on a degraded basis (control input refused: safe command held); WARNING = degraded
 * but holding (nav stale, a nav message rejected, a thruster lost with others left, thrust saturated, a refused
 * unsigned write) */
static const dp_node_severity_t k_alarm_sev[DP_NODE_ALARM_COUNT] = {
    DP_NODE_SEV_WARNING, DP_NODE_SEV_CRITICAL, DP_NODE_SEV_WARNING, DP_NODE_SEV_WARNING,
    DP_NODE_SEV_CRITICAL, DP_NODE_SEV_ERROR, DP_NODE_SEV_WARNING, DP_NODE_SEV_WARNING,
    DP_NODE_SEV_CRITICAL, DP_NODE_SEV_ERROR, DP_NODE_SEV_WARNING, DP_NODE_SEV_ERROR,
    DP_NODE_SEV_WARNING, DP_NODE_SEV_WARNING, DP_NODE_SEV_WARNING, DP_NODE_SEV_WARNING,
};
static const char *const k_reason_text[] = {"ok", "never seen", "timeout", "fault", "local control",
                                            "not ready", "recovering", "monitor"};

static void put_str(char *dst, size_t cap, size_t *n, const char *s)
{
    while (*s != '\0' && *n + 1u < cap) {
        dst[(*n)++] = *s++;
    }
    dst[*n] = '\0';
}

/* Unsigned decimal (at most 5 digits: the values here are capped). */
static void put_uint(char *dst, size_t cap, size_t *n, unsigned v)
{
    char d[6];
    unsigned k = 0u;
    do {
        d[k++] = (char)('0' + (v % 10u));
        v /= 10u;
    } while ((v != 0u) && (k < sizeof(d)));
    while (k > 0u && *n + 1u < cap) {
        dst[(*n)++] = d[--k];
    }
    dst[*n] = '\0';
}

/* "consequence: loss of THR<k> -> <u> %": the worst single failure and its utilisation (dp_ctrl_out_t). */
static void conseq_text(const dp_node_t *self, char *text, size_t cap)
{
    size_t n = 0u;
    const dp_real_t u = self->out.conseq_util * DP_R(100.0) + DP_R(0.5);
    put_str(text, cap, &n, "consequence: loss of THR");
    put_uint(text, cap, &n, (self->out.conseq_worst == DP_CONSEQ_NONE) ? 0u : (unsigned)self->out.conseq_worst + 1u);
    put_str(text, cap, &n, " -> ");
    put_uint(text, cap, &n, (u >= DP_R(99999.0)) ? 99999u : (unsigned)u);
    put_str(text, cap, &n, " %");
}

/* Mode changes since the last announcement (the core changes modes; it never announces them). */
static void announce_mode(dp_node_t *self)
{
    if (self->mode != self->mode_announced) {
        dp_node_mav_statustext(self, DP_NODE_SEV_INFO,
                               self->mode == DP_NODE_MODE_AUTO ? "DP engaged (auto-position)"
                                                               : "DP standby (disengaged)");
        self->mode_announced = self->mode;
    }
}

/*
 * Rate limit of alarm texts (issue 12): a raise of a non-critical alarm is announced at most once per
 * alarm_repeat_us; a raise inside the interval is held back and announced when it ends if the alarm still holds
 * (a flap inside it is never announced). Critical alarms and every clear are announced at once.
 */
static int raise_held_back(const dp_node_t *self, unsigned b)
{
    const uint64_t t_last = self->t_alarm_text_us[b];
    if (k_alarm_sev[b] == DP_NODE_SEV_CRITICAL || t_last == 0u) {
        return 0;
    }
    return (self->t_last_us - t_last) < self->cfg.alarm_repeat_us;
}

/* Per-source conditions of two nav sources (dp_node_navsel.h), named: "nav A frozen", "nav B in use", ...; at most
 * one announcement per source per DP_NAVSEL_TEXT_US (a flapping source cannot flood the link). */
static const char *const k_navsrc_on[4] = {"frozen", "jump rejected", "out of use", "disagrees"};
static const char *const k_navsrc_off[4] = {"no longer frozen", "jump cleared", "in use", "agrees"};

static void announce_nav_sources(dp_node_t *self)
{
    unsigned k;
    unsigned b;
    for (k = 0u; k < DP_NAVSEL_MAX; ++k) {
        dp_navsel_src_t *s = &self->navsel.src[k];
        const uint8_t changed = (uint8_t)(s->flags ^ s->flags_announced);
        if (changed == 0u || (s->t_text_us != 0u && self->t_last_us - s->t_text_us < DP_NAVSEL_TEXT_US)) {
            continue; /* nothing new, or inside the interval: announced when it ends */
        }
        for (b = 0u; b < 4u; ++b) {
            if (changed & (1u << b)) {
                char text[64];
                size_t n = 0u;
                const char name[2] = {(char)('A' + k), '\0'};
                const int on = (s->flags & (1u << b)) != 0u;
                put_str(text, sizeof(text), &n, "nav ");
                put_str(text, sizeof(text), &n, name);
                put_str(text, sizeof(text), &n, " ");
                put_str(text, sizeof(text), &n, on ? k_navsrc_on[b] : k_navsrc_off[b]);
                dp_node_mav_statustext(self, on ? DP_NODE_SEV_WARNING : DP_NODE_SEV_INFO, text);
            }
        }
        s->flags_announced = s->flags;
        s->t_text_us = (self->t_last_us == 0u) ? 1u : self->t_last_us;
    }
}

static void announce_alarms(dp_node_t *self)
{
    const uint32_t changed = self->alarms ^ self->alarms_prev;
    const uint32_t lost = self->avail_prev & ~self->avail_mask;
    const uint32_t back = self->avail_mask & ~self->avail_prev;
    char text[64];
    unsigned b;
    uint32_t pending = 0u;
    for (b = 0u; b < DP_NODE_ALARM_COUNT; ++b) {
        const uint32_t bit = 1u << b;
        if (!(changed & bit)) {
            continue;
        }
        if (self->alarms & bit) {
            if (raise_held_back(self, b)) {
                pending |= bit; /* announced when its interval ends, if it still holds */
                continue;
            }
            if (bit == DP_NODE_ALARM_CONSEQ) {
                conseq_text(self, text, sizeof(text));
                dp_node_mav_statustext(self, k_alarm_sev[b], text);
            } else {
                dp_node_mav_statustext(self, k_alarm_sev[b], k_alarm_text[b]);
            }
            self->t_alarm_text_us[b] = (self->t_last_us == 0u) ? 1u : self->t_last_us;
        } else {
            size_t n = 0u;
            put_str(text, sizeof(text), &n, "cleared: ");
            put_str(text, sizeof(text), &n, k_alarm_text[b]);
            dp_node_mav_statustext(self, DP_NODE_SEV_INFO, text);
        }
    }
    for (b = 0u; b < self->cfg.ctrl.alloc.n_thr; ++b) {
        if ((lost | back) & (1u << b)) {
            size_t n = 0u;
            char num[2] = {(char)('1' + b), '\0'};
            put_str(text, sizeof(text), &n, "THR");
            put_str(text, sizeof(text), &n, num);
            if (lost & (1u << b)) {
                put_str(text, sizeof(text), &n, " unavailable: ");
                put_str(text, sizeof(text), &n, k_reason_text[self->thr[b].reason]);
                dp_node_mav_statustext(self, DP_NODE_SEV_ERROR, text);
            } else {
                put_str(text, sizeof(text), &n, " available");
                dp_node_mav_statustext(self, DP_NODE_SEV_INFO, text);
            }
        }
    }
    self->alarms_prev = self->alarms & ~pending;
    self->alarms_announced = self->alarms_prev;
    self->avail_prev = self->avail_mask;
    announce_nav_sources(self);
}

void dp_node_mav_announce(dp_node_t *self)
{
    announce_mode(self);
    announce_alarms(self);
}

void dp_node_mav_tick(dp_node_t *self, uint64_t t_us)
{
    unsigned k;
    (void)t_us;
    sync_signing(self);
    if (self->n_ticks % self->cfg.tel_slow_div == 1u % self->cfg.tel_slow_div) {
        send_heartbeat(self);
        send_sys_status(self);
    }
    if (self->n_ticks % self->cfg.tel_fast_div == 0u) {
        send_pose(self);
        send_setpoint(self);
        send_actuators(self);
        send_internals(self);
    }
    dp_node_mav_announce(self);
    for (k = 0u; k < DP_NODE_PARAM_BURST && self->param_stream_idx != 0xFFFFu; ++k) {
        if (tx_free(self) < 2u * MAVLINK_MAX_PACKET_LEN) {
            break;
        }
        send_param(self, self->param_stream_idx);
        self->param_stream_idx++;
        if (self->param_stream_idx >= dp_node_param_count()) {
            self->param_stream_idx = 0xFFFFu;
        }
    }
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Receive                                                                                                           */
/* ---------------------------------------------------------------------------------------------------------------- */

static void send_home_position(dp_node_t *self);
static void send_autopilot_version(dp_node_t *self);

static int for_me(const dp_node_t *self, uint8_t sys, uint8_t comp)
{
    return (sys == 0u || sys == self->cfg.sysid) && (comp == 0u || comp == self->cfg.compid);
}

static uint8_t result_of(dp_status_t st)
{
    switch (st) {
    case DP_OK:
        return MAV_RESULT_ACCEPTED;
    case DP_ERR_STATE:
        return MAV_RESULT_TEMPORARILY_REJECTED;
    default:
        return MAV_RESULT_DENIED;
    }
}

static int send_by_id(dp_node_t *self, uint32_t id)
{
    switch (id) {
    case MAVLINK_MSG_ID_HEARTBEAT:
        send_heartbeat(self);
        return 1;
    case MAVLINK_MSG_ID_SYS_STATUS:
        send_sys_status(self);
        return 1;
    case MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
    case MAVLINK_MSG_ID_ATTITUDE:
    case MAVLINK_MSG_ID_LOCAL_POSITION_NED:
        send_pose(self);
        return 1;
    case MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS:
        send_actuators(self);
        return 1;
    case MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        send_autopilot_version(self);
        return 1;
    case MAVLINK_MSG_ID_HOME_POSITION:
        if (!self->datum_valid) {
            return 0;
        }
        send_home_position(self);
        return 1;
    default:
        return 0;
    }
}

static const char *const k_engage_text[] = {"", "Engage refused: no datum (no position fix yet)",
                                            "Engage refused: nav not fresh (position/heading)",
                                            "Engage refused: no thruster available",
                                            "Engage refused: controller could not be seeded",
                                            "Engage refused: nav frozen (the fix repeats)"};

/** A refused engage says why (STATUSTEXT next to the COMMAND_ACK). */
static void explain_engage_refusal(dp_node_t *self, uint64_t t_us)
{
    dp_node_engage_t why = dp_node_engage_check(self, t_us);
    if (why == DP_NODE_ENGAGE_OK) {
        why = DP_NODE_ENGAGE_CTRL;
    }
    dp_node_mav_statustext(self, DP_NODE_SEV_WARNING, k_engage_text[why]);
}

/** A mode by its GCS number (MANUAL, HOLD, GUIDED: ArduPilot Rover's). DP_ERR_INVAL for any other number. */
static dp_status_t set_gcs_mode(dp_node_t *self, uint32_t custom, uint64_t t_us)
{
    const dp_node_mode_t before = self->mode;
    dp_status_t st;
    switch (custom) {
    case GCS_MODE_MANUAL:
        return dp_node_set_mode(self, DP_NODE_MODE_STANDBY, t_us);
    case GCS_MODE_HOLD:
        st = dp_node_set_auto(self, DP_NODE_AUTO_HOLD, t_us);
        break;
    case GCS_MODE_GUIDED:
        st = dp_node_set_auto(self, DP_NODE_AUTO_GUIDED, t_us);
        break;
    default:
        dp_count(&self->n_mav_bad_payload);
        return DP_ERR_INVAL;
    }
    if (st == DP_ERR_STATE && before == DP_NODE_MODE_STANDBY) {
        explain_engage_refusal(self, t_us);
    }
    return st;
}

/** MAV_CMD_COMPONENT_ARM_DISARM: arm = engage DP (HOLD, the pre-engage checks), disarm = STANDBY. */
static uint8_t arm_disarm(dp_node_t *self, float arm, uint64_t t_us)
{
    if (arm >= 1.0f && arm <= 1.0f) {
        if (self->mode == DP_NODE_MODE_AUTO) {
            return MAV_RESULT_ACCEPTED;
        }
        return result_of(set_gcs_mode(self, GCS_MODE_HOLD, t_us));
    }
    if (arm >= 0.0f && arm <= 0.0f) {
        return result_of(dp_node_set_mode(self, DP_NODE_MODE_STANDBY, t_us));
    }
    dp_count(&self->n_mav_bad_payload);
    return MAV_RESULT_DENIED;
}

static void send_home_position(dp_node_t *self)
{
    /* the DP origin (datum); the local frame's origin is the datum, so x = y = z = 0 */
    const float q[4] = {1.0f, 0.0f, 0.0f, 0.0f};
    BEGIN_TX();
    (void)mavlink_msg_home_position_pack_status(SYS, self->datum_lat_e7, self->datum_lon_e7, 0, 0.0f, 0.0f, 0.0f, q,
                                                0.0f, 0.0f, 0.0f, self->t_last_us - self->t_init_us);
    push_msg(self);
}

static void send_autopilot_version(dp_node_t *self)
{
    const uint8_t zero8[8] = {0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u};
    const uint8_t zero18[18] = {0u};
    const uint64_t caps = (uint64_t)MAV_PROTOCOL_CAPABILITY_MAVLINK2 | (uint64_t)MAV_PROTOCOL_CAPABILITY_COMMAND_INT |
                          (uint64_t)MAV_PROTOCOL_CAPABILITY_MISSION_INT |
                          (uint64_t)MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST;
    BEGIN_TX();
    (void)mavlink_msg_autopilot_version_pack_status(SYS, caps, HOLDFAST_SW_VERSION, 0u, 0u, 0u, zero8, zero8, zero8,
                                                    0u, 0u, 0u, zero18);
    push_msg(self);
}

/** MISSION_REQUEST_LIST (any mission type: mission, fence, rally): the node keeps no mission; count 0 ends the
 *  GCS's download at once instead of letting it time out. */
static void handle_mission_request_list(dp_node_t *self, const mavlink_message_t *msg)
{
    mavlink_mission_request_list_t r;
    mavlink_msg_mission_request_list_decode(msg, &r);
    if (!for_me(self, r.target_system, r.target_component)) {
        return;
    }
    BEGIN_TX();
    (void)mavlink_msg_mission_count_pack_status(SYS, msg->sysid, msg->compid, 0u, r.mission_type);
    push_msg(self);
}

/**
 * FILE_TRANSFER_PROTOCOL: the node serves no files. Every request is answered with a NAK (opening a file: file
 * not found, anything else: unknown command), so a GCS that tries FTP first (MAVProxy's parameter download,
 * QGroundControl's) falls back to PARAM_REQUEST_LIST at once instead of after its retries.
 */
static void handle_ftp(dp_node_t *self, const mavlink_message_t *msg)
{
    mavlink_file_transfer_protocol_t f;
    uint8_t pl[MAVLINK_MSG_FILE_TRANSFER_PROTOCOL_FIELD_PAYLOAD_LEN];
    uint16_t seq;
    uint8_t op;
    mavlink_msg_file_transfer_protocol_decode(msg, &f);
    if (!for_me(self, f.target_system, f.target_component)) {
        return;
    }
    /* payload header: seq u16, session u8, opcode u8, size u8, req_opcode u8, burst_complete u8, padding u8,
     * offset u32, data[] */
    seq = (uint16_t)(f.payload[0] | (f.payload[1] << 8));
    seq = (uint16_t)(seq + 1u);
    op = f.payload[3];
    memset(pl, 0, sizeof(pl));
    pl[0] = (uint8_t)(seq & 0xFFu);
    pl[1] = (uint8_t)(seq >> 8);
    pl[2] = f.payload[2];
    pl[3] = FTP_OP_NAK;
    pl[4] = 1u;
    pl[5] = op;
    pl[12] = (op == FTP_OP_OPEN_RO || op == FTP_OP_OPEN_WO || op == FTP_OP_CREATE) ? FTP_ERR_FILE_NOT_FOUND
                                                                                 : FTP_ERR_UNKNOWN_COMMAND;
    BEGIN_TX();
    (void)mavlink_msg_file_transfer_protocol_pack_status(SYS, 0u, msg->sysid, msg->compid, pl);
    push_msg(self);
}

/**
 * SETUP_SIGNING from a GCS (MAVProxy's "signing setup"), docs/gcs.md. Accepted when signed with the present key
 * (a key change; an all-zero key removes signing), or, with SIGN_SETUP = 1, unsigned while no key is set (the
 * first key). An accepted key goes through dp_node_set_signing (require and sign outgoing; sign_key_gen + 1: a
 * port that keeps the key with the parameters stores it), and the signing clock moves up to the GCS's timestamp.
 * Anything else is refused, counted (n_sign_setup_refused) and said in a STATUSTEXT.
 */
static void handle_setup_signing(dp_node_t *self, const mavlink_message_t *msg)
{
    mavlink_setup_signing_t ss;
    unsigned i;
    uint8_t any = 0u;
    mavlink_msg_setup_signing_decode(msg, &ss);
    if (!for_me(self, ss.target_system, ss.target_component)) {
        return;
    }
    if (!authentic(self, msg) && !(self->cfg.sign_key_set == 0u && self->cfg.sign_setup == 1u)) {
        dp_count(&self->n_sign_setup_refused);
        dp_node_mav_statustext(self, DP_NODE_SEV_WARNING,
                               self->cfg.sign_key_set ? "signing setup refused: not signed with the key"
                                                      : "signing setup refused: SIGN_SETUP is 0");
        return;
    }
    for (i = 0u; i < DP_NODE_SIGN_KEY_LEN; ++i) {
        any |= ss.secret_key[i];
    }
    if (!any) {
        (void)dp_node_set_signing(self, NULL, 0u, 0u);
        dp_node_mav_statustext(self, DP_NODE_SEV_INFO, "signing removed");
        return;
    }
    (void)dp_node_set_signing(self, ss.secret_key, 1u, 1u);
    /* timestamps follow the GCS's clock, and that clock is trusted: the GCS was allowed to set the key, so its
     * signed streams are accepted from now on (dp_node_sign_set_time; a zero or out-of-range timestamp leaves the
     * node's own time as it was) */
    (void)dp_node_sign_set_time(self, ss.initial_timestamp);
    dp_node_mav_statustext(self, DP_NODE_SEV_INFO, "signing key set: writes must be signed");
}

/**
 * Move the setpoint target (DO_REPOSITION by COMMAND_INT, a guided MISSION_ITEM_INT): x, y in 1e-7 deg for the
 * GLOBAL frames, m * 1e4 for MAV_FRAME_LOCAL_NED; heading yaw_deg, where NaN or 0 keeps the present heading target
 * (0 is what MAVProxy's "guided" and ArduPilot's planes send for "no yaw"; north is 360). Returns a MAV_RESULT.
 */
static uint8_t reposition(dp_node_t *self, uint8_t frame, int32_t x, int32_t y, float yaw_deg)
{
    dp_real_t xs;
    dp_real_t ys;
    dp_real_t psi = self->sp_target[2];
    uint8_t res;
    if (frame == MAV_FRAME_LOCAL_NED) {
        xs = (dp_real_t)x * DP_R(1e-4);
        ys = (dp_real_t)y * DP_R(1e-4);
    } else if (frame == MAV_FRAME_GLOBAL || frame == MAV_FRAME_GLOBAL_INT || frame == MAV_FRAME_GLOBAL_RELATIVE_ALT ||
               frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) {
        if (!self->datum_valid || !dp_node_latlon_ok(x, y)) {
            dp_count(&self->n_mav_bad_payload);
            return MAV_RESULT_DENIED;
        }
        dp_node_geo_to_local(self, x, y, &xs, &ys);
    } else {
        dp_count(&self->n_mav_bad_payload);
        return MAV_RESULT_DENIED;
    }
    if (dp_isfinite((dp_real_t)yaw_deg) && (yaw_deg < 0.0f || yaw_deg > 0.0f)) {
        psi = (dp_real_t)yaw_deg / DEG_PER_RAD;
    }
    res = result_of(dp_node_set_setpoint(self, xs, ys, psi));
    if (res == MAV_RESULT_DENIED) {
        dp_count(&self->n_mav_bad_payload);
    }
    return res;
}

/**
 * MISSION_ITEM_INT with current = 2: ArduPilot's guided "go to" (QGroundControl's and older GCSs' "fly to here",
 * MAVProxy's guided with guided_use_reposition off): a NAV_WAYPOINT there is a reposition (param4 = yaw, same
 * rule), answered with MISSION_ACK. Any other mission item: the node keeps no mission (MAV_MISSION_UNSUPPORTED).
 */
static void handle_mission_item_int(dp_node_t *self, const mavlink_message_t *msg)
{
    mavlink_mission_item_int_t it;
    uint8_t ack = MAV_MISSION_UNSUPPORTED;
    mavlink_msg_mission_item_int_decode(msg, &it);
    if (!for_me(self, it.target_system, it.target_component)) {
        return;
    }
    if (it.current == 2u && it.command == MAV_CMD_NAV_WAYPOINT && it.mission_type == MAV_MISSION_TYPE_MISSION) {
        const uint8_t res = reposition(self, it.frame, it.x, it.y, it.param4);
        ack = (res == MAV_RESULT_ACCEPTED) ? (uint8_t)MAV_MISSION_ACCEPTED
              : (res == MAV_RESULT_TEMPORARILY_REJECTED) ? (uint8_t)MAV_MISSION_DENIED : (uint8_t)MAV_MISSION_ERROR;
        if (res == MAV_RESULT_ACCEPTED) {
            dp_count(&self->n_cmd_ok);
        } else {
            dp_count(&self->n_cmd_rejected);
        }
    }
    BEGIN_TX();
    (void)mavlink_msg_mission_ack_pack_status(SYS, msg->sysid, msg->compid, ack, it.mission_type);
    push_msg(self);
}

/** COMMAND_LONG (is_int = 0) and COMMAND_INT (is_int = 1). */
static void handle_command(dp_node_t *self, const mavlink_message_t *msg, uint16_t cmd, const float p[7], int32_t x,
                           int32_t y, uint8_t frame, int is_int, uint64_t t_us)
{
    uint8_t res = MAV_RESULT_UNSUPPORTED;
    switch (cmd) {
    case MAV_CMD_DO_SET_MODE: {
        const float base = p[0];
        const float custom = p[1];
        if (!dp_isfinite((dp_real_t)base) || !dp_isfinite((dp_real_t)custom) || base < 0.0f || base > 255.0f ||
            !(((unsigned)base) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) || !(custom >= 0.0f && custom <= 255.0f) ||
            (float)(unsigned)custom < custom) {
            res = MAV_RESULT_DENIED;
            dp_count(&self->n_mav_bad_payload);
        } else {
            res = result_of(set_gcs_mode(self, (uint32_t)custom, t_us));
        }
        break;
    }
    case MAV_CMD_COMPONENT_ARM_DISARM:
        res = arm_disarm(self, p[0], t_us);
        break;
    case MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        send_autopilot_version(self);
        res = MAV_RESULT_ACCEPTED;
        break;
    case MAV_CMD_GET_HOME_POSITION:
        res = self->datum_valid ? MAV_RESULT_ACCEPTED : MAV_RESULT_TEMPORARILY_REJECTED;
        if (self->datum_valid) {
            send_home_position(self);
        }
        break;
    case MAV_CMD_DO_REPOSITION:
        if (!is_int) {
            res = MAV_RESULT_UNSUPPORTED; /* lat/lon as float lose ~1 m: COMMAND_INT required (docs/node.md) */
            break;
        }
        res = reposition(self, frame, x, y, p[3]);
        break;
    case MAV_CMD_REQUEST_MESSAGE:
        if (dp_isfinite((dp_real_t)p[0]) && p[0] >= 0.0f && p[0] < 16777216.0f) {
            res = send_by_id(self, (uint32_t)p[0]) ? MAV_RESULT_ACCEPTED : MAV_RESULT_UNSUPPORTED;
        } else {
            res = MAV_RESULT_DENIED;
        }
        break;
    default:
        res = MAV_RESULT_UNSUPPORTED;
        break;
    }
    send_ack(self, cmd, res, msg);
}

static void handle_param_set(dp_node_t *self, const mavlink_param_set_t *ps)
{
    const int k = dp_node_param_find(ps->param_id, DP_NODE_PARAM_NAME_LEN);
    if (k < 0) {
        dp_count(&self->n_param_set_rejected);
        return; /* unknown name: no PARAM_VALUE (there is none to send) */
    }
    (void)dp_node_param_set_idx(self, (uint16_t)k, ps->param_value);
    send_param(self, (uint16_t)k); /* the value now in force: the new one, or the old one if refused */
}

static void refuse_unsigned(dp_node_t *self, const mavlink_message_t *msg, uint64_t t_us)
{
    dp_count(&self->n_auth_refused);
    self->alarms |= DP_NODE_ALARM_AUTH;
    self->t_auth_fail_us = t_us;
    if (msg->msgid == MAVLINK_MSG_ID_COMMAND_LONG) {
        mavlink_command_long_t c;
        mavlink_msg_command_long_decode(msg, &c);
        if (for_me(self, c.target_system, c.target_component)) {
            send_ack(self, c.command, MAV_RESULT_DENIED, msg);
        }
    } else if (msg->msgid == MAVLINK_MSG_ID_COMMAND_INT) {
        mavlink_command_int_t c;
        mavlink_msg_command_int_decode(msg, &c);
        if (for_me(self, c.target_system, c.target_component)) {
            send_ack(self, c.command, MAV_RESULT_DENIED, msg);
        }
    } else if (msg->msgid == MAVLINK_MSG_ID_PARAM_SET) {
        mavlink_param_set_t ps;
        int k;
        mavlink_msg_param_set_decode(msg, &ps);
        k = dp_node_param_find(ps.param_id, DP_NODE_PARAM_NAME_LEN);
        dp_count(&self->n_param_set_rejected);
        if (k >= 0 && for_me(self, ps.target_system, ps.target_component)) {
            send_param(self, (uint16_t)k);
        }
    } else if (msg->msgid == MAVLINK_MSG_ID_MISSION_ITEM_INT) {
        mavlink_mission_item_int_t it;
        mavlink_msg_mission_item_int_decode(msg, &it);
        if (for_me(self, it.target_system, it.target_component)) {
            BEGIN_TX();
            (void)mavlink_msg_mission_ack_pack_status(SYS, msg->sysid, msg->compid, MAV_MISSION_DENIED,
                                                      it.mission_type);
            push_msg(self);
        }
    }
}

/**
 * With SIGN_REQUIRE = 1 an unsigned (or not verified) command that would change the node is refused like any
 * unsigned write (counted, alarm, COMMAND_ACK DENIED); a read-only or unsupported one is answered as usual and
 * only counted (n_auth_reads), so a GCS's background requests raise no alarm. Returns 1 if refused.
 */
static int unsigned_write_command(dp_node_t *self, const mavlink_message_t *msg, uint16_t cmd, uint64_t t_us)
{
    if (!self->cfg.sign_require || authentic(self, msg)) {
        return 0;
    }
    if (!is_write_command(cmd)) {
        dp_count(&self->n_auth_reads);
        return 0;
    }
    refuse_unsigned(self, msg, t_us);
    return 1;
}

/**
 * Nav source and signature gate (before any decoding): from the bound source (nav_sysid, nav_compid, 0 = any),
 * and signed with a checked signature when SIGN_NAV = 1, or when signing is required and this fix would set the
 * datum (sets_datum). A refusal is counted in n_nav_rejected and n_nav_source / n_nav_unsigned; an unsigned one
 * also raises the authentication alarm. Returns the source (0: A, 1: B from NAV2_COMPID, dp_node_navsel.h) or -1.
 */
static int nav_admitted(dp_node_t *self, const mavlink_message_t *msg, int sets_datum, uint64_t t_us)
{
    const int k = dp_node_navsel_source(self, msg->sysid, msg->compid);
    if (k < 0) {
        dp_count(&self->n_nav_source);
        dp_count(&self->n_nav_rejected);
        return -1;
    }
    if (!priv(self)->rx_verified && (self->cfg.sign_nav || (self->cfg.sign_require && sets_datum))) {
        dp_count(&self->n_nav_unsigned);
        dp_count(&self->n_nav_rejected);
        self->alarms |= DP_NODE_ALARM_AUTH;
        self->t_auth_fail_us = t_us;
        return -1;
    }
    return k;
}

static void handle_msg(dp_node_t *self, const mavlink_message_t *msg, uint64_t t_us)
{
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_HEARTBEAT:
        break;
    case MAVLINK_MSG_ID_GLOBAL_POSITION_INT: {
        mavlink_global_position_int_t g;
        const int k = nav_admitted(self, msg, !self->datum_valid, t_us);
        if (k < 0) {
            break;
        }
        mavlink_msg_global_position_int_decode(msg, &g);
        (void)dp_node_nav_position_src(self, (unsigned)k, g.lat, g.lon, (dp_real_t)g.vx * DP_R(0.01),
                                       (dp_real_t)g.vy * DP_R(0.01), t_us);
        break;
    }
    case MAVLINK_MSG_ID_ATTITUDE: {
        mavlink_attitude_t a;
        const int k = nav_admitted(self, msg, 0, t_us);
        if (k < 0) {
            break;
        }
        mavlink_msg_attitude_decode(msg, &a);
        (void)dp_node_nav_attitude_src(self, (unsigned)k, (dp_real_t)a.yaw, (dp_real_t)a.yawspeed, t_us);
        break;
    }
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST: {
        mavlink_param_request_list_t r;
        mavlink_msg_param_request_list_decode(msg, &r);
        if (for_me(self, r.target_system, r.target_component)) {
            self->param_stream_idx = 0u;
        }
        break;
    }
    case MAVLINK_MSG_ID_PARAM_REQUEST_READ: {
        mavlink_param_request_read_t r;
        int k;
        mavlink_msg_param_request_read_decode(msg, &r);
        if (!for_me(self, r.target_system, r.target_component)) {
            break;
        }
        k = (r.param_index >= 0) ? ((r.param_index < (int)dp_node_param_count()) ? r.param_index : -1)
                                 : dp_node_param_find(r.param_id, DP_NODE_PARAM_NAME_LEN);
        if (k >= 0) {
            send_param(self, (uint16_t)k);
        } else {
            dp_count(&self->n_mav_bad_payload);
        }
        break;
    }
    case MAVLINK_MSG_ID_PARAM_SET: {
        mavlink_param_set_t ps;
        mavlink_msg_param_set_decode(msg, &ps);
        if (for_me(self, ps.target_system, ps.target_component)) {
            handle_param_set(self, &ps);
        }
        break;
    }
    case MAVLINK_MSG_ID_COMMAND_LONG: {
        mavlink_command_long_t c;
        float p[7];
        mavlink_msg_command_long_decode(msg, &c);
        if (!for_me(self, c.target_system, c.target_component)) {
            break;
        }
        p[0] = c.param1; p[1] = c.param2; p[2] = c.param3; p[3] = c.param4;
        p[4] = c.param5; p[5] = c.param6; p[6] = c.param7;
        if (unsigned_write_command(self, msg, c.command, t_us)) {
            break;
        }
        handle_command(self, msg, c.command, p, 0, 0, 0u, 0, t_us);
        break;
    }
    case MAVLINK_MSG_ID_COMMAND_INT: {
        mavlink_command_int_t c;
        float p[7];
        mavlink_msg_command_int_decode(msg, &c);
        if (!for_me(self, c.target_system, c.target_component)) {
            break;
        }
        p[0] = c.param1; p[1] = c.param2; p[2] = c.param3; p[3] = c.param4;
        p[4] = 0.0f; p[5] = 0.0f; p[6] = c.z;
        if (unsigned_write_command(self, msg, c.command, t_us)) {
            break;
        }
        handle_command(self, msg, c.command, p, c.x, c.y, c.frame, 1, t_us);
        break;
    }
    case MAVLINK_MSG_ID_SET_MODE: {
        mavlink_set_mode_t sm;
        mavlink_msg_set_mode_decode(msg, &sm);
        if (sm.target_system != self->cfg.sysid) {
            break;
        }
        if (!(sm.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)) {
            dp_count(&self->n_mav_bad_payload);
            break;
        }
        (void)set_gcs_mode(self, sm.custom_mode, t_us);
        break;
    }
    case MAVLINK_MSG_ID_MISSION_REQUEST_LIST:
        handle_mission_request_list(self, msg);
        break;
    case MAVLINK_MSG_ID_MISSION_ITEM_INT:
        handle_mission_item_int(self, msg);
        break;
    case MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL:
        handle_ftp(self, msg);
        break;
    case MAVLINK_MSG_ID_SETUP_SIGNING:
        handle_setup_signing(self, msg);
        break;
    default:
        dp_count(&self->n_mav_unhandled);
        break;
    }
}

void dp_node_mav_rx(dp_node_t *self, const uint8_t *buf, size_t n, uint64_t t_us)
{
    mav_priv_t *m = priv(self);
    size_t k;
    for (k = 0u; k < n; ++k) {
        uint8_t before;
        uint64_t ts_before;
        uint16_t ns_before;
        uint8_t r;
        sync_signing(self);
        before = (uint8_t)m->rx_status.parse_state;
        if (m->rx_status.signing != NULL) {
            signing_time(self);
        }
        ts_before = m->signing.timestamp;
        ns_before = m->streams.num_signing_streams;
        r = mavlink_frame_char_buffer(&m->rx_buf, &m->rx_status, buf[k], &m->rx_msg, &m->rx_rstatus);
        dp_count_n(&self->n_mav_parse_err, m->rx_rstatus.packet_rx_drop_count); /* = this byte's parse errors */
        if (r == MAVLINK_FRAMING_INCOMPLETE) {
            if ((before == MAVLINK_PARSE_STATE_IDLE || before == MAVLINK_PARSE_STATE_UNINIT) &&
                m->rx_status.parse_state == MAVLINK_PARSE_STATE_IDLE) {
                dp_count(&self->n_mav_parse_err); /* a byte outside any packet */
            }
            continue;
        }
        if (r == MAVLINK_FRAMING_BAD_CRC) {
            dp_count(&self->n_mav_crc);
            continue;
        }
        if (r != MAVLINK_FRAMING_OK && r != MAVLINK_FRAMING_BAD_SIGNATURE) {
            continue;
        }
        m->rx_verified = (m->rx_status.signing != NULL && (m->rx_msg.incompat_flags & MAVLINK_IFLAG_SIGNED) &&
                          m->signing.last_status == MAVLINK_SIGNING_STATUS_OK) ? 1u : 0u;
        if (m->rx_status.signing != NULL && (m->rx_msg.incompat_flags & MAVLINK_IFLAG_SIGNED) &&
            (m->signing.last_status == MAVLINK_SIGNING_STATUS_REPLAY ||
             m->signing.last_status == MAVLINK_SIGNING_STATUS_OLD_TIMESTAMP)) {
            /* a replay, whether the framing refused it (a write) or let it through as unsigned (a command, judged
             * by unsigned_write_command): counted once here */
            dp_count(&self->n_sign_replay);
        }
        if (m->rx_verified && m->streams.num_signing_streams != ns_before && !self->sign_time_trusted) {
            /* a new stream before a trusted time: its timestamp cannot be judged (a recording would pass) */
            m->streams.num_signing_streams = ns_before;
            m->signing.timestamp = ts_before;
            m->rx_verified = 0u;
            dp_count(&self->n_sign_no_time);
            if (is_write(m->rx_msg.msgid)) {
                r = MAVLINK_FRAMING_BAD_SIGNATURE;
            }
        }
        if (r == MAVLINK_FRAMING_BAD_SIGNATURE) {
            refuse_unsigned(self, &m->rx_msg, t_us);
            continue;
        }
        dp_count(&self->n_mav_rx_msgs);
        handle_msg(self, &m->rx_msg, t_us);
        announce_mode(self); /* a mode command is announced with its reply, not a tick later */
        if (m->rx_verified && (is_write(m->rx_msg.msgid) || m->streams.num_signing_streams != ns_before)) {
            self->sign_gen++; /* the store persists the streams: a restart cannot replay this write (wraps) */
        }
        m->rx_verified = 0u;
    }
}

/* ---------------------------------------------------------------------------------------------------------------- */
/* Signing state for the parameter store                                                                            */
/* ---------------------------------------------------------------------------------------------------------------- */

#define TS48_MAX 0xFFFFFFFFFFFFull

static uint64_t ts48_get(const uint8_t b[6])
{
    uint64_t v = 0u;
    unsigned i;
    for (i = 0u; i < 6u; ++i) {
        v |= (uint64_t)b[i] << (8u * i);
    }
    return v;
}

static void ts48_put(uint8_t b[6], uint64_t v)
{
    unsigned i;
    for (i = 0u; i < 6u; ++i) {
        b[i] = (uint8_t)(v >> (8u * i));
    }
}

dp_status_t dp_node_sign_get_state(dp_node_t *self, dp_node_sign_state_t *st)
{
    mav_priv_t *m;
    unsigned i;
    if (self == NULL || st == NULL) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    m = priv(self);
    signing_time(self);
    memset(st, 0, sizeof(*st));
    st->timestamp = m->signing.timestamp;
    st->n_streams = (uint8_t)m->streams.num_signing_streams;
    for (i = 0u; i < st->n_streams && i < DP_NODE_SIGN_STREAMS_MAX; ++i) {
        st->stream[i].sysid = m->streams.stream[i].sysid;
        st->stream[i].compid = m->streams.stream[i].compid;
        st->stream[i].link_id = m->streams.stream[i].link_id;
        st->stream[i].timestamp = ts48_get(m->streams.stream[i].timestamp_bytes);
    }
    return DP_OK;
}

dp_status_t dp_node_sign_set_time(dp_node_t *self, uint64_t timestamp)
{
    mav_priv_t *m;
    if (self == NULL || timestamp == 0u || timestamp > TS48_MAX) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    m = priv(self);
    signing_time(self);
    if (timestamp > m->signing.timestamp) {
        m->signing.timestamp = timestamp;
    }
    /* the clock base follows, so signing_time() never pulls the timestamp below it later */
    if (timestamp > self->cfg.sign_timestamp0 + (self->t_last_us - self->t_init_us) / 10u) {
        self->cfg.sign_timestamp0 = timestamp - (self->t_last_us - self->t_init_us) / 10u;
    }
    self->sign_time_trusted = 1u;
    return DP_OK;
}

dp_status_t dp_node_sign_restore(dp_node_t *self, const dp_node_sign_state_t *st, uint64_t margin)
{
    mav_priv_t *m;
    unsigned i;
    uint64_t ts;
    if (self == NULL || st == NULL || st->n_streams > DP_NODE_SIGN_STREAMS_MAX || st->timestamp > TS48_MAX ||
        margin > TS48_MAX) {
        return DP_ERR_INVAL;
    }
    if (!self->initialised) {
        return DP_ERR_STATE;
    }
    for (i = 0u; i < st->n_streams; ++i) {
        if (st->stream[i].timestamp > TS48_MAX) {
            return DP_ERR_INVAL;
        }
    }
    m = priv(self);
    for (i = 0u; i < st->n_streams; ++i) {
        /* a stored stream keeps its last accepted timestamp: anything recorded before is a replay */
        m->streams.stream[i].sysid = st->stream[i].sysid;
        m->streams.stream[i].compid = st->stream[i].compid;
        m->streams.stream[i].link_id = st->stream[i].link_id;
        ts48_put(m->streams.stream[i].timestamp_bytes, st->stream[i].timestamp);
    }
    m->streams.num_signing_streams = st->n_streams;
    signing_time(self);
    if (self->sign_time_trusted && m->signing.timestamp >= st->timestamp) {
        return DP_OK; /* a trusted clock already past everything stored: no margin (it would only run ahead) */
    }
    ts = st->timestamp + margin;
    if (ts > TS48_MAX) {
        ts = TS48_MAX;
    }
    if (ts == 0u) {
        return DP_OK; /* nothing was ever stored: the time stays untrusted */
    }
    return dp_node_sign_set_time(self, ts);
}
